"""Workspace of any rotary Stewart platform (:mod:`hexarot.rus6`): per-axis ranges, slices, volume,
the orientation workspace at a point (tilt-and-torsion angles), conditioning maps with the
parallel-singularity surface's trace, and conditioning along paths (the paper's studies).

A pose is *admissible* when, with the closed-form IK (:func:`hexarot.rus6.inverse_kinematics`),

* every leg is within reach (reach ratio < 1),
* every motor is within its limits (headroom >= 0),
* every rod is inside its ball-joint cone (when the leg gives one),
* the motor-to-pose map is well conditioned (condition number < ``max_condition``; the map
  from motor rates to the task frame's twist ``[v; omega]``, angular rows scaled by
  ``length_scale`` m as in :mod:`hexarot.design`), and
* ``det J_x`` keeps the sign it has at the reference pose (crossing a parallel singularity
  is a different assembly mode even if no sample lands on it).

The Jacobian is closed form for any layout: leg ``i``'s closure ``|a_i - t_i|^2 = l'^2``
(``a`` the anchor, ``t`` the crank tip) differentiates to ``n . (v + omega x r) = n . (z x (t -
b)) alpha_dot`` with ``n = a - t``, ``r = a - p`` (``p`` the task origin), ``z`` the motor
axis and ``b`` its origin: ``J_x [v; omega] = J_q alpha_dot``, ``J_x`` rows ``[n, r x n]``,
``J_q = diag(n . (z x (t - b)))``.

Everything is vectorised over poses: :func:`admissibility` checks 10^6 poses in seconds.

The analysis is a package, one concept a module: :mod:`.admissible` (admissibility, Jacobians,
the machine's scale), :mod:`.ranges` (per-axis ranges), :mod:`.volume` (slices and volume),
:mod:`.orientation` (the orientation workspace at a point), :mod:`.conditioning` (maps, the
singularity surface, paths and the paper's studies), :mod:`.figures` and :mod:`.cli` (the
study maps and the ``hexarot workspace`` command); everything public is re-exported here.
"""

from __future__ import annotations

from .admissible import (
    AXES,
    LENGTH_SCALE,
    REASONS,
    STUDY_SCALINGS,
    VOLUME_WARNING,
    Admissibility,
    admissibility,
    jacobians,
    machine_scale,
)
from .cli import (
    cli_workspace,
    study_maps,
)
from .conditioning import (
    ConditioningMap,
    Crossing,
    PathConditioning,
    PathExit,
    conditioning_map,
    det_ratio,
    path_conditioning,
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
from .orientation import (
    OrientationBox,
    OrientationWorkspace,
    orientation_box,
    orientation_workspace,
    rotation_to_pose_angles,
    rotation_to_tilt_torsion,
    tilt_torsion_to_rotation,
)
from .ranges import (
    AxisLimit,
    AxisRanges,
    axis_ranges,
)
from .volume import (
    Slice,
    Volume,
    constant_orientation_slice,
    format_volume,
    position_bounds,
    workspace_volume,
)

__all__ = [
    "LENGTH_SCALE",
    "AXES",
    "REASONS",
    "Admissibility",
    "AxisLimit",
    "AxisRanges",
    "Slice",
    "Volume",
    "jacobians",
    "admissibility",
    "axis_ranges",
    "constant_orientation_slice",
    "workspace_volume",
    "position_bounds",
    "plot_axis_ranges",
    "plot_slice",
    "tilt_torsion_to_rotation",
    "rotation_to_tilt_torsion",
    "rotation_to_pose_angles",
    "OrientationBox",
    "OrientationWorkspace",
    "orientation_box",
    "orientation_workspace",
    "det_ratio",
    "ConditioningMap",
    "conditioning_map",
    "xy_conditioning_map",
    "path_plane_map",
    "Crossing",
    "PathConditioning",
    "path_conditioning",
    "study_conditioning",
    "study_poses",
    "STUDY_SCALINGS",
    "PathExit",
    "machine_scale",
    "format_volume",
    "VOLUME_WARNING",
    "plot_orientation_workspace",
    "plot_conditioning_maps",
    "plot_path_conditioning",
    "study_maps",
    "cli_workspace",
]
