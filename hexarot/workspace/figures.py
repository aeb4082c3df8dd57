"""Figures of the workspace analysis (matplotlib; see :mod:`hexarot.workspace`)."""

from __future__ import annotations

import math

import numpy as np

from .admissible import AXES, LENGTH_SCALE
from .conditioning import PathConditioning
from .orientation import OrientationWorkspace
from .ranges import AxisRanges
from .volume import Slice


# ---- figures and the CLI hook -----------------------------------------------------------------
def plot_axis_ranges(ranges: AxisRanges):
    """Bar chart: travel each way per axis (mm, deg), labelled with what stops it."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(10, 4.5), layout="constrained")
    for col, (ks, scale, unit) in enumerate((((0, 1, 2), 1e3, "mm"),
                                             ((3, 4, 5), 180 / math.pi, "deg"))):
        ax = fig.add_subplot(1, 2, col + 1)
        for row, k in enumerate(ks):
            for d, colour in ((-1, "tab:blue"), (1, "tab:orange")):
                lim = ranges.limit(AXES[k], d)
                v = lim.travel * scale
                ax.barh(row, v, color=colour, label=("minus" if d < 0 else "plus")
                        if row == 0 else None)
                why = lim.reason + ("" if lim.leg is None else f" {lim.leg}")
                ax.text(v, row, f" {v:.1f} {why} " if d > 0 else f" {why} {v:.1f} ",
                        va="center", ha="left" if d > 0 else "right", fontsize=7)
        ax.set_yticks(range(3), [AXES[k] for k in ks])
        ax.axvline(0.0, color="k", lw=0.8)
        ax.set_xlabel(f"travel from the start pose ({unit})")
        lim_x = max(abs(ranges.limit(AXES[k], d).travel) * scale for k in ks for d in (-1, 1))
        ax.set_xlim(-2.0 * lim_x, 2.0 * lim_x)
        ax.legend(loc="lower right", fontsize=7)
    fig.suptitle(f"per-axis ranges (condition < {ranges.max_condition:g})")
    return fig


def plot_slice(sl: Slice):
    """Two panels over the slice: worst reach ratio, and log10 condition number; the
    admissible region outlined."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(10, 4.5), layout="constrained")
    ext = (sl.x[0] * 1e3, sl.x[-1] * 1e3, sl.y[0] * 1e3, sl.y[-1] * 1e3)
    cond = np.log10(np.where(np.isfinite(sl.condition), sl.condition, np.nan))
    for i, (data, label) in enumerate(((np.minimum(sl.reach_ratio, 1.5), "worst reach ratio"),
                                       (np.where(sl.reach_ratio < 1, cond, np.nan),
                                        "log10 condition number"))):
        ax = fig.add_subplot(1, 2, i + 1)
        im = ax.imshow(data, origin="lower", extent=ext, aspect="equal", cmap="viridis")
        ax.contour(sl.x * 1e3, sl.y * 1e3, sl.ok.astype(float), levels=[0.5], colors="w")
        fig.colorbar(im, ax=ax, label=label)
        ax.set_xlabel("x (mm)")
        ax.set_ylabel("y (mm)")
    fig.suptitle(f"constant-orientation slice z = {sl.z:.3f} m, orientation "
                 f"{np.round(sl.orientation, 4).tolist()} rad (white: admissible boundary)")
    return fig


_REASON_COLOURS = {"reach": "tab:red", "motor_limit": "tab:orange", "ball_cone": "tab:purple",
                   "singularity": "k", "condition": "tab:blue", "span": "tab:gray"}


def plot_orientation_workspace(ow: OrientationWorkspace):
    """Polar plot of the max tilt (deg) against its azimuth, each point coloured by what
    stops it, and (with a box) the admissible theta-phi cells at the box's middle psi."""
    from matplotlib.figure import Figure

    deg = 180.0 / math.pi
    fig = Figure(figsize=(10, 4.8), layout="constrained")
    ax = fig.add_subplot(1, 2, 1, projection="polar")
    az = np.append(ow.azimuth, ow.azimuth[:1])
    ax.plot(az, np.append(ow.max_tilt, ow.max_tilt[:1]) * deg, color="0.5", lw=0.8)
    for why in dict.fromkeys(ow.tilt_reason):
        m = np.array([r == why for r in ow.tilt_reason])
        ax.scatter(ow.azimuth[m], ow.max_tilt[m] * deg, s=10, color=_REASON_COLOURS[why],
                   label=why, zorder=3)
    ax.set_title(f"max tilt (deg) vs azimuth, torsion {ow.torsion * deg:.0f} deg", fontsize=9)
    ax.legend(loc="lower left", bbox_to_anchor=(-0.15, -0.15), fontsize=7)
    lo, hi = ow.torsion_limits
    ax2 = fig.add_subplot(1, 2, 2)
    if ow.box is not None:
        b = ow.box
        k = b.n[2] // 2
        ext = (b.axes[0][0] * deg, b.axes[0][-1] * deg, b.axes[1][0] * deg, b.axes[1][-1] * deg)
        ax2.imshow(b.ok[:, :, k].T.astype(float), origin="lower", extent=ext, aspect="auto",
                   cmap="Greens", vmin=0, vmax=1.3)
        ax2.set_xlabel("theta (deg)")
        ax2.set_ylabel("phi (deg)")
        ax2.set_title(f"admissible at psi = {b.axes[2][k] * deg:.1f} deg (green); box "
                      f"{100 * b.fraction:.1f} %, {100 * b.so3_fraction:.1f} % of SO(3)",
                      fontsize=9)
    else:
        ax2.axis("off")
    fig.suptitle(f"orientation workspace at {np.round(ow.position, 4).tolist()} m "
                 f"(condition < {ow.max_condition:g}); torsion at zero tilt "
                 f"{lo.travel * deg:.1f} to +{hi.travel * deg:.1f} deg")
    return fig


def plot_conditioning_maps(panels, length_scale: float = LENGTH_SCALE):
    """One panel per ``(title, ConditioningMap, {name: (N, 6) poses})``: log10 condition
    number (grey: out of reach), the admissible region's boundary (white), the traced
    ``det J_x = 0`` points (red) and each path projected onto the plane (dashed where it
    leaves the plane by more than 1 mm in the :meth:`ConditioningMap.project` metric)."""
    from matplotlib.figure import Figure

    panels = list(panels)
    fig = Figure(figsize=(5.2 * len(panels), 4.6), layout="constrained")
    for i, (title, cm, paths) in enumerate(panels):
        ax = fig.add_subplot(1, len(panels), i + 1)
        lc = np.where(cm.reachable & np.isfinite(cm.condition),
                      np.log10(np.where(np.isfinite(cm.condition), cm.condition, 1.0)), np.nan)
        ax.set_facecolor("0.85")
        im = ax.pcolormesh(cm.s, cm.t, lc, shading="nearest", cmap="viridis", vmin=0.0,
                           vmax=math.log10(cm.max_condition) + 1.0)
        if cm.ok.any() and not cm.ok.all():
            ax.contour(cm.s, cm.t, cm.ok.astype(float), levels=[0.5], colors="w",
                       linewidths=1.0)
        if cm.singular.size:
            ax.plot(cm.singular[:, 0], cm.singular[:, 1], ".", color="r", ms=2,
                    label="det J_x = 0")
        for j, (name, poses) in enumerate(paths.items()):
            s, t, off = cm.project(poses, length_scale)
            colour = f"C{(j + 1) % 10}"
            on = off <= 1e-3
            ax.plot(np.where(on, s, np.nan), np.where(on, t, np.nan), "-", color=colour,
                    lw=1.6, label=name)
            if not on.all():
                ax.plot(s, t, "--", color=colour, lw=0.9,
                        label=None if on.any() else f"{name} (projected)")
        ax.set_xlim(cm.s[0], cm.s[-1])
        ax.set_ylim(cm.t[0], cm.t[-1])
        ax.set_xlabel(cm.labels[0])
        ax.set_ylabel(cm.labels[1])
        ax.set_title(title, fontsize=9)
        ax.legend(fontsize=6, loc="upper right")
        fig.colorbar(im, ax=ax, label="log10 condition number")
    fig.suptitle("conditioning and the parallel-singularity trace (red); white: admissible "
                 "boundary")
    return fig


def plot_path_conditioning(results: dict[str, PathConditioning]):
    """Along each path (x: fraction of its samples): log10 condition number, det_ratio with
    its sign changes marked, and the first-order distance to det J_x = 0 (mm)."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(10, 7), layout="constrained")
    axes = [fig.add_subplot(3, 1, k + 1) for k in range(3)]
    for j, (name, pc) in enumerate(results.items()):
        x = np.linspace(0.0, 1.0, pc.parameter.size)
        c = f"C{j}"
        axes[0].plot(x, np.log10(np.where(np.isfinite(pc.condition), pc.condition, np.nan)),
                     color=c, label=name)
        axes[1].plot(x, pc.det_ratio, color=c)
        axes[2].plot(x, np.where(np.isfinite(pc.distance), pc.distance * 1e3, np.nan), color=c)
        for cr in pc.crossings:
            axes[1].axvline(cr.index / max(pc.parameter.size - 1, 1), color=c, ls=":")
    axes[0].set_ylabel("log10 condition")
    axes[0].legend(fontsize=7)
    axes[1].axhline(0.0, color="k", lw=0.8)
    axes[1].set_ylabel("det ratio (signed)")
    axes[2].set_ylabel("distance to det J_x = 0 (mm)")
    axes[2].set_yscale("log")
    axes[2].set_xlabel("fraction of the path (circle, rotation: of 4 s)")
    fig.suptitle("conditioning along the studies' paths")
    return fig


