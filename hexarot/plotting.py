"""Figures in the style of the paper's Figs. 2-10 (matplotlib, PNG files).

The figures of one run (:func:`plot_path`, :func:`plot_errors`, :func:`plot_torques`,
:func:`save_scenario_figures`) take a run of any machine (a
:class:`~hexarot.run_data.ClosedLoopResult` of the paper's loop or of
:func:`~hexarot.control.mechanism_loop.run_mechanism_loop`): they read ``t``, ``pose`` and
``desired`` (the task coordinates, positions first), ``error``, ``tau``, ``controller`` and
``rate``, and name the coordinates and motors by ``task_names`` and ``motor_names`` where the
run has them (else the paper's X Y Z theta phi psi and motor 1-6).

Importing this module does not choose a matplotlib backend: in an interactive session the
figures show with ``plt.show()``; without a display matplotlib falls back to Agg by itself.
The ``hexarot`` command selects Agg before importing it. Each ``plot_*`` function returns a
pyplot figure; :func:`save_figure` writes one and closes it.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.ticker import ScalarFormatter

from .closed_loop import POSE_NAMES, ClosedLoopResult
from .errors import InvalidInputError

__all__ = [
    "plot_path",
    "plot_errors",
    "plot_torques",
    "plot_mass_sweep",
    "plot_torque_profile",
    "plot_compare",
    "plot_error_magnitude",
    "plot_switching",
    "save_figure",
    "save_scenario_figures",
    "SCENARIO_FIGURES",
    "transient_label",
    "angle_unit",
]

_POSITION = (0, 1, 2)
#: prefixes of the angle axes, largest first: the one that brings the figure's peak into [1, 1000)
_ANGLE_UNITS = (("rad", 1.0), ("mrad", 1e3), ("µrad", 1e6), ("nrad", 1e9))
#: how each switching function is drawn in :func:`plot_switching`: sat wide and underneath,
#: tanh dashed on top, so that both stay visible where they coincide
_SWITCH_STYLE = {
    "sign": dict(color="0.55", lw=0.5, ls="-", zorder=1),
    "sat": dict(color="tab:orange", lw=3.0, ls="-", zorder=2),
    "tanh": dict(color="tab:blue", lw=1.1, ls="--", zorder=3),
}


def transient_label(transient: float) -> str:
    """Legend text of the shaded transient window."""
    return f"transient (excluded from the metrics): 0-{transient:g} s"


def angle_unit(peak: float) -> tuple[str, float]:
    """The unit and scale from rad of an angle axis whose largest magnitude is ``peak`` rad."""
    if not np.isfinite(peak) or peak <= 0.0:
        return _ANGLE_UNITS[0]
    for unit, scale in _ANGLE_UNITS:
        if scale * peak >= 1.0:
            return unit, scale
    return _ANGLE_UNITS[-1]


def _peak(arrays: Iterable[np.ndarray]) -> float:
    finite = [np.abs(a[np.isfinite(a)]) for a in arrays]
    finite = [a for a in finite if a.size]
    return max((float(a.max()) for a in finite), default=0.0)


def _units(coordinates, results: Iterable[ClosedLoopResult]) -> dict[int, tuple[str, float]]:
    """mm for positions; one angle unit for every orientation coordinate of the figure."""
    results = list(results)
    angles = [i for i in coordinates if i not in _POSITION]
    unit = angle_unit(_peak(r.error[:, i] for r in results for i in angles))
    return {i: ("mm", 1e3) if i in _POSITION else unit for i in coordinates}


def _plain(ax) -> None:
    """Ticks as plain decimals: no offset, no exponent (the unit carries the scale)."""
    fmt = ScalarFormatter(useOffset=False)
    fmt.set_scientific(False)
    ax.yaxis.set_major_formatter(fmt)


def _shade(ax, transient: float | None, label: bool, runs: Iterable[ClosedLoopResult]) -> None:
    """Shade the transient window, up to the end of the longest run (a run shorter than the
    window is all transient: the axis is not stretched past its data)."""
    if transient:
        end = max((float(r.t[-1]) for r in runs if len(r.t)), default=transient)
        ax.axvspan(0.0, min(transient, end), color="0.9", zorder=-1,
                   label=transient_label(transient) if label else None)


def _names(result) -> tuple[str, ...]:
    """The run's task coordinate names (the paper's pose for a paper run)."""
    return tuple(getattr(result, "task_names", POSE_NAMES))


def _coordinate(coordinate: int, names=POSE_NAMES) -> None:
    if not (isinstance(coordinate, (int, np.integer)) and 0 <= coordinate < len(names)):
        raise InvalidInputError(f"coordinate {coordinate!r} is not one of 0-{len(names) - 1} "
                                f"({', '.join(names)})")


def _plant(result) -> str:
    """The plant in a title: its platform mass (the paper's runs) or its name."""
    mass = getattr(result, "platform_mass", None)
    return f"plant {mass:g} kg" if mass is not None else f"plant {result.plant}"


def _motor_label(result, i: int) -> str:
    names = getattr(result, "motor_names", None)
    return f"motor {i + 1}" if names is None else str(names[i])


def plot_path(result: ClosedLoopResult, ax=None):
    """Fig. 2: desired and actual paths of the platform frame in 3-D."""
    if ax is None:
        fig = plt.figure(figsize=(5.5, 5))
        ax = fig.add_subplot(projection="3d")
    ax.plot(*result.desired[:, :3].T, "--", color="tab:blue", label="desired")
    ax.plot(*result.pose[:, :3].T, color="tab:red", lw=1.0, label="actual")
    ax.set_xlabel("X (m)")
    ax.set_ylabel("Y (m)")
    ax.set_zlabel("Z (m)")
    ax.legend(loc="upper left")
    ax.set_title("desired and actual motion")
    return ax.figure


def plot_errors(result: ClosedLoopResult, coordinates=(0, 1, 2), transient: float | None = None):
    """Figs. 3-4: tracking error per coordinate against time; ``transient`` (s) is shaded."""
    names = _names(result)
    for i in coordinates:
        _coordinate(i, names)
    units = _units(coordinates, [result])
    fig, axes = plt.subplots(len(coordinates), 1, figsize=(6, 1.9 * len(coordinates) + 0.3),
                             sharex=True, squeeze=False, layout="constrained")
    for k, (ax, i) in enumerate(zip(axes[:, 0], coordinates, strict=True)):
        unit, scale = units[i]
        ax.plot(result.t, scale * result.error[:, i], lw=1.0)
        ax.set_ylabel(f"e_{names[i]} ({unit})")
        ax.grid(alpha=0.3)
        _plain(ax)
        _shade(ax, transient, k == 0, [result])
    axes[-1, 0].set_xlabel("t (s)")
    axes[0, 0].set_title(f"tracking errors ({result.controller}, "
                         f"{_rate_label(result.rate)}, {_plant(result)})")
    if transient:
        # below the panels, where it covers no curve
        fig.legend(loc="outside lower center", fontsize=8, frameon=False)
    return fig


def _rate_label(rate) -> str:
    return "continuous" if rate is None else f"{rate:g} Hz"


def plot_torques(result: ClosedLoopResult, transient: float | None = None):
    """Motor torques against time. With ``transient`` (s), the window is shaded and a second
    panel shows the steady part alone, so the reaching phase's opening spike does not flatten
    it."""
    steady = result.t >= transient if transient else np.zeros(result.t.shape, bool)
    # a panel needs a span of time: a run that ends at the window's end has one steady sample
    zoom = bool(np.count_nonzero(steady) > 1)
    fig, axes = plt.subplots(2 if zoom else 1, 1, figsize=(6, 5.6 if zoom else 3.4),
                             squeeze=False, layout="constrained")
    ax = axes[0, 0]
    n = result.tau.shape[1]
    for i in range(n):
        ax.plot(result.t, result.tau[:, i], lw=0.8, label=_motor_label(result, i))
    _shade(ax, transient, True, [result])
    ax.set_ylabel("torque (N m)")
    ax.set_title(f"motor torques ({result.controller}, {_rate_label(result.rate)}, "
                 f"{_plant(result)})")
    fig.legend(loc="outside lower center", ncol=4, fontsize=7, frameon=False)
    if zoom:
        z = axes[1, 0]
        for i in range(n):
            z.plot(result.t[steady], result.tau[steady, i], lw=0.8)
        z.set_xlim(transient, result.t[-1])
        z.set_title(f"steady part, t >= {transient:g} s (zoomed: the opening spike is off "
                    "this scale)", fontsize=9)
        z.set_ylabel("torque (N m)")
    for a in axes[:, 0]:
        a.grid(alpha=0.3)
        _plain(a)
    axes[-1, 0].set_xlabel("t (s)")
    return fig


def plot_torque_profile(profile: Mapping, title: str = ""):
    """Inverse-dynamics torques of a study (issue: motor sizing)."""
    fig, ax = plt.subplots(figsize=(6, 3))
    for i in range(6):
        ax.plot(profile["t"], profile["tau"][:, i], lw=0.9, label=f"motor {i + 1}")
    ax.set_xlabel("t (s)")
    ax.set_ylabel("torque (N m)")
    ax.set_title(title)
    ax.grid(alpha=0.3)
    _plain(ax)
    ax.legend(ncol=3, fontsize=7)
    fig.tight_layout()
    return fig


def plot_mass_sweep(results: Mapping[float, ClosedLoopResult], coordinate: int,
                    transient: float | None = None):
    """Figs. 5-10: the error of one coordinate for each plant mass; ``transient`` is shaded."""
    _coordinate(coordinate)
    unit, scale = _units([coordinate], results.values())[coordinate]
    fig, ax = plt.subplots(figsize=(6, 3))
    for mass, res in sorted(results.items()):
        label = f"{mass:g} kg" + ("" if res.ok else f" (stopped at {res.failure_time:.2f} s)")
        ax.plot(res.t, scale * res.error[:, coordinate], lw=1.0, label=label)
    _shade(ax, transient, True, results.values())
    ax.set_xlabel("t (s)")
    ax.set_ylabel(f"e_{POSE_NAMES[coordinate]} ({unit})")
    ax.grid(alpha=0.3)
    _plain(ax)
    ax.legend(fontsize=7)
    ax.set_title(f"error of {POSE_NAMES[coordinate]} for each platform mass")
    fig.tight_layout()
    return fig


def plot_compare(results: Mapping[str, ClosedLoopResult], coordinate: int | None,
                 title: str = "", torque: int | None = None, transient: float | None = None):
    """Several runs on one axis: the error of ``coordinate``, or motor ``torque``'s torque."""
    if torque is None:
        _coordinate(coordinate)
        unit, scale = _units([coordinate], results.values())[coordinate]
    fig, ax = plt.subplots(figsize=(6, 3))
    for label, res in results.items():
        y = res.tau[:, torque] if torque is not None else scale * res.error[:, coordinate]
        if not res.ok:
            label += f" (stopped at {res.failure_time:.2f} s)"
        ax.plot(res.t, y, lw=0.9, label=label)
    _shade(ax, transient, True, results.values())
    ax.set_xlabel("t (s)")
    ax.set_ylabel(f"tau{torque + 1} (N m)" if torque is not None
                  else f"e_{POSE_NAMES[coordinate]} ({unit})")
    ax.set_title(title)
    ax.grid(alpha=0.3)
    _plain(ax)
    ax.legend(fontsize=7)
    fig.tight_layout()
    return fig


def plot_error_magnitude(results: Mapping[str, ClosedLoopResult], coordinate: int,
                         title: str = "", transient: float | None = None):
    """Several runs' ``|error|`` of one coordinate on a log axis (errors that differ by
    orders of magnitude, e.g. a sagging law beside an integral one)."""
    _coordinate(coordinate)
    unit, scale = _units([coordinate], results.values())[coordinate]
    fig, ax = plt.subplots(figsize=(6, 3))
    for label, res in results.items():
        if not res.ok:
            label += f" (stopped at {res.failure_time:.2f} s)"
        # (a floor keeps exact zeros on the log axis)
        ax.semilogy(res.t, np.maximum(scale * np.abs(res.error[:, coordinate]), 1e-12),
                    lw=0.9, label=label)
    _shade(ax, transient, True, results.values())
    ax.set_xlabel("t (s)")
    ax.set_ylabel(f"|e_{POSE_NAMES[coordinate]}| ({unit})")
    ax.set_title(title, fontsize=9)
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=6, ncol=2)
    fig.tight_layout()
    return fig


def plot_switching(results: Mapping[str, ClosedLoopResult], motor: int = 0,
                   transient: float | None = None, title: str = ""):
    """One motor's torque under each switching function (keys: "sign", "sat", "tanh").

    Panels: sign against sat (sign's chattering dwarfs the others); sat and tanh (sat wide and
    underneath, tanh dashed on top); ``|tanh - sat|`` on a log axis, which shows where the two
    continuous laws differ (the reaching phase) and by how little elsewhere.
    """
    unknown = sorted(set(results) - set(_SWITCH_STYLE))
    if unknown or "sat" not in results:
        raise InvalidInputError(f"switching runs {sorted(results)}: keys must be among "
                                f"{', '.join(_SWITCH_STYLE)} and include sat"
                                + (f" (unknown: {', '.join(unknown)})" if unknown else ""))
    if not (isinstance(motor, (int, np.integer)) and 0 <= motor < 6):
        raise InvalidInputError(f"motor {motor!r} is not one of 0-5")
    diff = "tanh" in results
    panels = [["sign", "sat"]] if "sign" in results else []
    panels.append(["sat", "tanh"] if diff else ["sat"])
    n = len(panels) + diff
    fig, axes = plt.subplots(n, 1, figsize=(6, 2.3 * n), sharex=True, squeeze=False)
    for k, (ax, keys) in enumerate(zip(axes[:len(panels), 0], panels, strict=True)):
        for key in keys:
            res = results[key]
            label = f"{key}" + ("" if res.ok else f" (stopped at {res.failure_time:.2f} s)")
            ax.plot(res.t, res.tau[:, motor], label=label, **_SWITCH_STYLE[key])
        ax.set_ylabel(f"tau{motor + 1} (N m)")
        # the window is named in the last torque panel, whose right side is quiet
        _shade(ax, transient, k == len(panels) - 1, results.values())
        ax.legend(fontsize=7, loc="upper right")
    if diff:
        sat, tanh = results["sat"], results["tanh"]
        m = min(len(sat.t), len(tanh.t))
        ax = axes[-1, 0]
        delta = np.abs(tanh.tau[:m, motor] - sat.tau[:m, motor])
        ax.semilogy(sat.t[:m], np.where(delta > 0.0, delta, np.nan), color="k", lw=0.8,
                    label="|tanh - sat|")
        ax.set_ylabel(f"|d tau{motor + 1}| (N m)")
        _shade(ax, transient, False, results.values())
        ax.legend(fontsize=7, loc="upper right")
    for ax in axes[:, 0]:
        ax.grid(alpha=0.3)
        if ax.get_yscale() == "linear":
            _plain(ax)
    axes[0, 0].set_title(title)
    axes[-1, 0].set_xlabel("t (s)")
    fig.tight_layout()
    return fig


def save_figure(fig, path: str | Path, dpi: int = 110) -> Path:
    """Write ``fig`` to ``path`` and close it (figures held by pyplot are released)."""
    path = Path(path)
    try:
        fig.savefig(path, dpi=dpi)
    finally:
        plt.close(fig)
    return path


#: the figures of one run, as :func:`save_scenario_figures` names them
SCENARIO_FIGURES = ("path.png", "position_errors.png", "orientation_errors.png", "torques.png")


def save_scenario_figures(result: ClosedLoopResult, out: str | Path, transient: float | None = None,
                          names: Iterable[str] = SCENARIO_FIGURES) -> list[Path]:
    """Write the figures of one run (``names``, a subset of :data:`SCENARIO_FIGURES`) into
    ``out``; returns the paths in the order of ``names``. A run of a position task has no
    orientation: ``orientation_errors.png`` is then refused by name."""
    out = Path(out)
    makers = {
        "path.png": lambda: plot_path(result),
        "position_errors.png": lambda: plot_errors(result, (0, 1, 2), transient),
        "orientation_errors.png": lambda: plot_errors(result, (3, 4, 5), transient),
        "torques.png": lambda: plot_torques(result, transient),
    }
    names = list(names)
    if len(_names(result)) < 6:
        makers.pop("orientation_errors.png")
        if names == list(SCENARIO_FIGURES):
            names.remove("orientation_errors.png")
    unknown = [n for n in names if n not in makers]
    if unknown:
        raise InvalidInputError(f"no figure named {', '.join(map(repr, unknown))}; the figures "
                                f"of this run are {', '.join(makers)}")
    out.mkdir(parents=True, exist_ok=True)
    # one figure open at a time
    return [save_figure(makers[name](), out / name) for name in names]


def close_all() -> None:
    """Close every pyplot figure (the user's too): prefer :func:`save_figure`."""
    plt.close("all")
