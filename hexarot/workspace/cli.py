"""The study maps and the ``hexarot workspace`` command's work (see :mod:`hexarot.workspace`)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from .. import rus6
from ..errors import InvalidInputError
from .admissible import (
    LENGTH_SCALE,
    STUDY_SCALINGS,
    VOLUME_WARNING,
    _leg_size,
    _paper_size,
    machine_scale,
)
from .conditioning import (
    _about,
    _scaling,
    path_plane_map,
    study_conditioning,
    study_poses,
    xy_conditioning_map,
)
from .figures import (
    plot_axis_ranges,
    plot_conditioning_maps,
    plot_orientation_workspace,
    plot_path_conditioning,
    plot_slice,
)
from .orientation import _finite, orientation_workspace
from .ranges import axis_ranges
from .volume import constant_orientation_slice, format_volume, position_bounds, workspace_volume


def study_maps(desc: rus6.Rus6Description, grid: int = 101, max_condition: float = 1e3,
               sag: float = 0.035, samples: int = 801, length_scale: float | None = None,
               scaling: str = "scaled") -> tuple[list, list]:
    """The conditioning maps crossing the paper's studies (about the description's reference
    pose and scaled to the machine as :func:`study_conditioning`): ``(xy_panels,
    path_panels)`` for :func:`plot_conditioning_maps`. ``xy_panels``: constant-orientation x-y
    planes at the circle's lowest, middle and highest z, the circle projected onto each;
    ``path_panels``: the plane of the step and z (the step and the step sagged by ``sag`` lie
    in it), and the plane of the rotation study's straight line through orientation space
    and z (z offsets +-0.15 m times the scale)."""
    from ..trajectories import STEP_START, STEP_TARGET, Rotation

    k = _scaling(desc, scaling)
    move = _about(desc, k)
    length_scale = LENGTH_SCALE * machine_scale(desc) if length_scale is None else length_scale
    shift = np.array(desc.reference_pose) - STEP_START
    paths = study_poses(desc, samples, sag, scaling)
    z0 = float(desc.reference_pose[2])
    xy = []
    for dz in (-0.2, 0.0, 0.2):
        z = z0 + dz if k == 1.0 else z0 + k * dz
        cm = xy_conditioning_map(desc, z, grid=(grid, grid), max_condition=max_condition,
                                 length_scale=length_scale)
        xy.append((f"x-y at z = {z:.3f} m, reference orientation", cm,
                   {"circle": paths["circle"]}))
    steps = {key: v for key, v in paths.items() if key.startswith("step")}
    tr = (-0.15 * k, 0.15 * k)
    step = path_plane_map(desc, move(STEP_START + shift), move(STEP_TARGET + shift),
                          t_range=tr, grid=(grid, grid), max_condition=max_condition,
                          length_scale=length_scale)
    amp = Rotation().amplitude
    rot = path_plane_map(desc, shift + STEP_START - [0, 0, 0, amp, amp, amp],
                         shift + STEP_START + [0, 0, 0, amp, amp, amp], s_range=(-0.3, 1.3),
                         t_range=tr, grid=(grid, grid), max_condition=max_condition,
                         length_scale=length_scale)
    return xy, [("plane of the step and z (t: z offset, m)", step, steps),
                ("plane of the rotation study and z (s: -pi/6 .. pi/6, t: z offset, m)", rot,
                 {"rotation": paths["rotation"]})]


def cli_workspace(path: str | Path | None, out_dir: str | Path, max_condition: float = 1e3,
                  grid: int = 201, n: int = 40, map_grid: int = 101, studies: str = "scaled",
                  length_scale: float | None = None) -> int:
    """``hexarot workspace [FILE]``: the per-axis ranges from the reference pose, a slice and
    the volume at the reference orientation (above the highest motor origin; the box fitted
    to the region when it fills little of the reach box, :func:`workspace_volume`'s
    ``fit``), the orientation workspace at the reference position, conditioning maps with
    the parallel-singularity trace and the paper's studies (about the reference pose), and
    the conditioning along those studies, for FILE (a hexarot-rus6/1 description; None: the
    paper's). ``studies``: "scaled" (default; :func:`study_poses`: their position offsets
    times :func:`machine_scale`, 1 on the paper's machine), "unscaled" (the paper's
    amplitudes) or "none" (skipped: no conditioning maps or study figures). ``length_scale``
    (m) of the condition numbers: default :data:`LENGTH_SCALE` times :func:`machine_scale`.
    Writes ``workspace.json``, ``axis_ranges.png``, ``slice.png``,
    ``orientation_workspace.png`` and, with the studies, ``conditioning_xy.png``,
    ``conditioning_paths.png``, ``path_conditioning.png`` into ``out_dir``; prints the
    tables. Returns 0."""
    from ..errors import OutputError

    if studies not in (*STUDY_SCALINGS, "none"):
        raise InvalidInputError(f"studies {studies!r} is not known; valid values are "
                                f"{[*STUDY_SCALINGS, 'none']}")
    desc = rus6.read(rus6.paper_path() if path is None else path)
    k = machine_scale(desc)
    ls = LENGTH_SCALE * k if length_scale is None else float(length_scale)
    if not (math.isfinite(ls) and ls > 0):
        raise InvalidInputError(f"length_scale must be a positive length (m), got "
                                f"{length_scale!r}")
    out = Path(out_dir)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OutputError(f"cannot create the output folder {out}: {exc}") from exc
    ranges = axis_ranges(desc, max_condition=max_condition, length_scale=ls)
    sl = constant_orientation_slice(desc, grid=(grid, grid), max_condition=max_condition,
                                    length_scale=ls)
    # the platform above its motors: below, the folded legs admit a mirror region that
    # joins this one round the sides (no collision model), not a usable workspace
    box = position_bounds(desc)
    box[2, 0] = max(box[2, 0], float(desc.motor_matrices[:, 2, 3].max()))
    vol = workspace_volume(desc, bounds=box, n=n, max_condition=max_condition,
                           length_scale=ls, fit=True)
    ow = orientation_workspace(desc, max_condition=max_condition, length_scale=ls)
    if studies == "none":
        xy, planes, results = [], [], {}
    else:
        xy, planes = study_maps(desc, map_grid, max_condition, length_scale=ls,
                                scaling=studies)
        results = study_conditioning(desc, length_scale=ls, scaling=studies)
    factor = k if studies == "scaled" else 1.0
    study_note = _study_note(desc, studies, factor)
    summary = {"description": desc.name, "source": str(path) if path else "paper",
               "machine_scale": k, "length_scale_m": ls,
               "axis_ranges": ranges.to_dict(),
               "volume": _volume_dict(vol, box),
               "slice": {"z": sl.z, "grid": [grid, grid],
                         "admissible_fraction": float(sl.ok.mean())},
               "orientation_workspace": ow.to_dict(),
               "studies": {"scaling": studies, "factor": factor, "note": study_note,
                           "about": list(desc.reference_pose)},
               "conditioning_maps": {title: cm.to_dict() for title, cm, _ in xy + planes},
               "study_conditioning": {name: v.to_dict() for name, v in results.items()}}
    try:
        (out / "workspace.json").write_text(json.dumps(summary, indent=2) + "\n")
    except OSError as exc:
        raise OutputError(f"cannot write {out / 'workspace.json'}: {exc}") from exc
    figures = _save_figures(out, ranges, sl, ow, xy, planes, results, ls, studies)
    print(ranges.describe())
    print(format_volume(vol, "volume at the reference orientation, above the motors"))
    print(ow.describe())
    if studies == "none" or k != 1.0:
        print(f"the paper's studies ({studies}): {study_note}")
    for name, pc in results.items():
        print(f"study {name}: {pc.describe()}")
    print(f"wrote {out / 'workspace.json'}, " + ", ".join(figures))
    return 0


def _study_note(desc: rus6.Rus6Description, studies: str, factor: float) -> str:
    """How the paper's studies were placed on the machine (``workspace.json``'s note)."""
    return {"scaled": f"position offsets from the reference pose x {factor:.6g} (mean "
                      f"crank + rod {_leg_size(desc):.6g} m against the paper's "
                      f"{_paper_size():.6g} m), angles as the paper's",
            "unscaled": "the paper's amplitudes (m, rad) about the reference pose",
            "none": "skipped"}[studies]


def _volume_dict(vol, box: np.ndarray) -> dict:
    """``workspace.json``'s volume: the estimate ``vol`` (:func:`workspace_volume`) within
    the reach bounds ``box``."""
    return {"m3": vol.volume, "error_m3": vol.error, "cells": vol.cells,
            "boundary_cells": vol.boundary_cells, "n": list(vol.n),
            "bounds": [list(b) for b in vol.bounds],
            "orientation": list(vol.orientation),
            "box": "fitted to the region" if vol.fitted else "reach",
            "reach_bounds": box.tolist(),
            "relative_error": _finite(vol.relative_error),
            "warning": vol.relative_error > VOLUME_WARNING}


def _save_figures(out: Path, ranges, sl, ow, xy, planes, results, ls: float,
                  studies: str) -> list[str]:
    """The workspace's figures in ``out`` (with the studies unless ``studies`` is "none");
    returns their file names."""
    from ..plotting import save_figure

    save_figure(plot_axis_ranges(ranges), out / "axis_ranges.png")
    save_figure(plot_slice(sl), out / "slice.png")
    save_figure(plot_orientation_workspace(ow), out / "orientation_workspace.png")
    figures = ["axis_ranges.png", "slice.png", "orientation_workspace.png"]
    if studies != "none":
        save_figure(plot_conditioning_maps(xy, ls), out / "conditioning_xy.png")
        save_figure(plot_conditioning_maps(planes, ls), out / "conditioning_paths.png")
        save_figure(plot_path_conditioning(results), out / "path_conditioning.png")
        figures += ["conditioning_xy.png", "conditioning_paths.png", "path_conditioning.png"]
    return figures
