"""Figures in the style of the paper's Figs. 2-10 (matplotlib, Agg backend, PNG files)."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from .closed_loop import POSE_NAMES, ClosedLoopResult  # noqa: E402

__all__ = [
    "plot_path",
    "plot_errors",
    "plot_torques",
    "plot_mass_sweep",
    "plot_torque_profile",
    "plot_compare",
    "save_scenario_figures",
]

_UNITS = ("mm", "mm", "mm", "rad", "rad", "rad")
_SCALE = (1e3, 1e3, 1e3, 1.0, 1.0, 1.0)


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
    """Figs. 3-4: tracking error per coordinate against time."""
    fig, axes = plt.subplots(len(coordinates), 1, figsize=(6, 1.9 * len(coordinates)),
                             sharex=True, squeeze=False)
    for ax, i in zip(axes[:, 0], coordinates, strict=True):
        ax.plot(result.t, _SCALE[i] * result.error[:, i], lw=1.0)
        ax.set_ylabel(f"e_{POSE_NAMES[i]} ({_UNITS[i]})")
        ax.grid(alpha=0.3)
        if transient:
            ax.axvspan(0, transient, color="0.9", zorder=-1)
    axes[-1, 0].set_xlabel("t (s)")
    axes[0, 0].set_title(f"tracking errors ({result.controller}, "
                         f"{_rate_label(result.rate)}, plant {result.platform_mass:g} kg)")
    fig.tight_layout()
    return fig


def _rate_label(rate) -> str:
    return "continuous" if rate is None else f"{rate:g} Hz"


def plot_torques(result: ClosedLoopResult):
    """Motor torques against time."""
    fig, ax = plt.subplots(figsize=(6, 3))
    for i in range(6):
        ax.plot(result.t, result.tau[:, i], lw=0.8, label=f"motor {i + 1}")
    ax.set_xlabel("t (s)")
    ax.set_ylabel("torque (N m)")
    ax.grid(alpha=0.3)
    ax.legend(ncol=3, fontsize=7)
    fig.tight_layout()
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
    ax.legend(ncol=3, fontsize=7)
    fig.tight_layout()
    return fig


def plot_mass_sweep(results: Mapping[float, ClosedLoopResult], coordinate: int):
    """Figs. 5-10: the error of one coordinate for each plant mass."""
    fig, ax = plt.subplots(figsize=(6, 3))
    for mass, res in sorted(results.items()):
        label = f"{mass:g} kg" + ("" if res.ok else f" (stopped at {res.failure_time:.2f} s)")
        ax.plot(res.t, _SCALE[coordinate] * res.error[:, coordinate], lw=1.0, label=label)
    ax.set_xlabel("t (s)")
    ax.set_ylabel(f"e_{POSE_NAMES[coordinate]} ({_UNITS[coordinate]})")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    ax.set_title(f"error of {POSE_NAMES[coordinate]} for each platform mass")
    fig.tight_layout()
    return fig


def plot_compare(results: Mapping[str, ClosedLoopResult], coordinate: int | None,
                 title: str = "", torque: int | None = None):
    """Several runs on one axis: the error of ``coordinate``, or motor ``torque``'s torque."""
    fig, ax = plt.subplots(figsize=(6, 3))
    for label, res in results.items():
        if torque is not None:
            y = res.tau[:, torque]
        else:
            y = _SCALE[coordinate] * res.error[:, coordinate]
        if not res.ok:
            label += f" (stopped at {res.failure_time:.2f} s)"
        ax.plot(res.t, y, lw=0.9, label=label)
    ax.set_xlabel("t (s)")
    ax.set_ylabel(f"tau{torque + 1} (N m)" if torque is not None
                  else f"e_{POSE_NAMES[coordinate]} ({_UNITS[coordinate]})")
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    return fig


def save_scenario_figures(result: ClosedLoopResult, out: str | Path, transient: float | None = None
                          ) -> list[Path]:
    """Write the figures of one run into ``out``; returns the paths."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    figs = {
        "path.png": plot_path(result),
        "position_errors.png": plot_errors(result, (0, 1, 2), transient),
        "orientation_errors.png": plot_errors(result, (3, 4, 5), transient),
        "torques.png": plot_torques(result),
    }
    paths = []
    for name, fig in figs.items():
        p = out / name
        fig.savefig(p, dpi=110)
        plt.close(fig)
        paths.append(p)
    return paths


def close_all() -> None:
    plt.close("all")

