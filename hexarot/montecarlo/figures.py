"""The figures of a sweep: the error CDFs and the failures against each drawn parameter
(see :mod:`hexarot.montecarlo`)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from .rows import COMPLETED, ENDED_EARLY
from .sampling import DRAWN

_UNITS = {"platform_mass": "kg", "com_offset_x": "m", "com_offset_y": "m",
          "platform_inertia_scale": "x nominal", "lower_link_mass": "kg",
          "upper_link_mass": "kg", "lower_link_length": "m", "upper_link_length": "m",
          "damping": "N m s/rad", "pose_noise": "m, rad", "rate_noise": "m/s, rad/s",
          "delay": "samples"}


def _log_scale(ax, which: str, lo: float, hi: float) -> None:
    """Put the ``which`` ("x" or "y") axis of values on ``[lo, hi]`` (``lo > 0``) on a log
    scale with at least two labelled ticks in view: any interval spanning a factor 100 holds
    two powers of ten, one of 5 two ticks of 1-2-5 (the widest pair of steps, 2 -> 5 -> 10,
    spans 5x), one of 3 two of 1..9 (1 -> 2 -> 3); a spread under 3x stays linear."""
    from matplotlib.ticker import FuncFormatter, LogLocator, NullFormatter

    ratio = hi / lo
    if ratio < 3:
        return
    getattr(ax, f"set_{which}scale")("log")
    axis = ax.xaxis if which == "x" else ax.yaxis
    if ratio < 100:
        axis.set_major_locator(LogLocator(base=10, subs=(1.0, 2.0, 5.0) if ratio >= 5
                                          else tuple(range(1, 10)), numticks=30))
        axis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
    axis.set_minor_formatter(NullFormatter())


def _cdf_figure(rows: Sequence[dict], title: str):
    """The error CDFs of :func:`write_figures` (a matplotlib Figure, not saved)."""
    from matplotlib.figure import Figure  # (no pyplot: no backend, no window)

    done = [r for r in rows if r["status"] == COMPLETED]
    fig = Figure(figsize=(9, 3.8), layout="constrained")
    for ax, (col, label, scale) in zip(fig.subplots(1, 2),
                                       (("max_position_error_m", "max position error [mm]", 1e3),
                                        ("max_orientation_error_rad",
                                         "max orientation error [mrad]", 1e3)),
                                       strict=True):
        x = np.sort([scale * r[col] for r in done if r[col] is not None])
        if x.size:
            ax.step(x, np.arange(1, x.size + 1) / x.size, where="post")
            if x[0] > 0:
                _log_scale(ax, "x", x[0], x[-1])
        ax.set_xlabel(label + " (after the transient)")
        ax.set_ylabel(f"fraction of the {len(done)} completed runs")
        ax.set_ylim(0, 1.02)
        ax.grid(True, alpha=0.3)
    fig.suptitle(title)
    return fig


def write_figures(rows: Sequence[dict], out: Path, scenario: str = "",
                  controller: str = "") -> list[Path]:
    """``error_cdf.png``: the empirical CDFs of the max position and orientation errors over
    the completed runs; ``failures.png``: the max position error of each run against each
    drawn parameter, the runs that ended early marked on a band above."""
    from matplotlib.figure import Figure  # (no pyplot: no backend, no window)
    from matplotlib.ticker import MaxNLocator

    done = [r for r in rows if r["status"] == COMPLETED]
    failed = [r for r in rows if r["status"] == ENDED_EARLY]
    title = f"{scenario} / {controller}: {len(done)} completed, {len(failed)} ended early"
    paths = [out / "error_cdf.png"]
    _cdf_figure(rows, title).savefig(paths[-1], dpi=110)

    ncol = 4
    nrow = -(-len(DRAWN) // ncol)
    fig = Figure(figsize=(3.2 * ncol, 2.6 * nrow), layout="constrained")
    axes = fig.subplots(nrow, ncol, squeeze=False).ravel()
    err = [1e3 * r["max_position_error_m"] for r in done if r["max_position_error_m"]]
    top = max(err) * 3 if err else 1.0
    for ax, col in zip(axes, DRAWN, strict=False):
        xs = [r[col] for r in done if r["max_position_error_m"]]
        ax.scatter(xs, err, s=6, alpha=0.6, label="completed")
        if failed:
            ax.scatter([r[col] for r in failed], [top] * len(failed), marker="x", color="red",
                       s=16, label="ended early")
        if err and min(err) > 0:
            _log_scale(ax, "y", min(err), top if failed else max(err))
        # (4 ticks: labels of 5 digits overlap at 6; the delay takes whole samples)
        ax.xaxis.set_major_locator(MaxNLocator(4, integer=col == "delay"))
        ax.set_xlabel(f"{col.replace('_', ' ')} [{_UNITS[col]}]")
        ax.set_ylabel("max pos. error [mm]")
        ax.grid(True, alpha=0.3)
    for ax in axes[len(DRAWN):]:
        ax.set_visible(False)
    if failed:
        axes[0].legend(fontsize=7)
    fig.suptitle(title + " (x: ended early)")
    paths.append(out / "failures.png")
    fig.savefig(paths[-1], dpi=110)
    return paths

