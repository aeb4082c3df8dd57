"""Design study of any rotary Stewart platform (:mod:`hexarot.rus6`): score a layout on your
own paths, and search a better one.

:func:`score_description` judges a :class:`~hexarot.rus6.Rus6Description` on every pose of
every path with the criteria of :mod:`hexarot.design`, computed for any leg layout:

* **admissibility** per leg (a path that breaks one names the leg and the reason): reach
  ratio < 1, motor reading inside the leg's ``limits``, rod inside the leg's ``ball_cone``
  when the file gives one (:func:`hexarot.rus6.inverse_kinematics`);
* **reach ratio** per leg (1 = crank and rod aligned, the leg's serial singularity) against
  ``max_reach_ratio``, and the **motor headroom** (rad from the nearer limit) against
  ``min_headroom``;
* **conditioning** of the map from motor rates to the task frame's twist (angular rows
  scaled by ``length_scale``; :func:`hexarot.workspace.jacobians`), its path mean inverse
  (the global conditioning index, below), and the **sign of det J_x** along each path (a
  change between samples is a parallel singularity crossed) and against the reference pose's
  (a path in another assembly mode cannot be reached without crossing one);
* the **universal-joint cross angle** (the rod out of the crank's plane of motion; checked
  only for ``rod_ends = "universal_spherical"``), the **elbow angle** between crank and rod,
  the **ball cone** (rod against its socket axis, platform frame: by default the rod's mean
  direction over the paths, where a socket centres its cone, as :mod:`hexarot.design`; a
  ``ball_cone`` in the file is about the rod's reference direction and bounds admissibility)
  and the **clearance** between any two link axes that share no joint
  (:func:`hexarot.design.link_figures`).

:func:`search_description` optimises a layout from a start description ``desc0``:

* ``mode="symmetric"``: six legs generated from nine parameters
  (:data:`SYMMETRIC_PARAMETERS`, :func:`symmetric_description`) with 3-fold symmetry about
  the vertical axis, legs in mirror pairs (the whole machine mirror-symmetric when
  ``platform_rotation`` is 0: pass ``fixed={"platform_rotation": 0.0}``); the start point is
  :func:`fit_symmetric` of ``desc0``; seeded :func:`scipy.optimize.differential_evolution`
  with the start in its first population.
* ``mode="asymmetric"``: per leg, the motor origin's position and its yaw about the base's
  vertical and the anchor's position, each offset from ``desc0``'s
  (:func:`asymmetric_description`); Nelder-Mead from ``desc0`` (deterministic) or seeded
  differential evolution.

**Objective** (smaller is better), :func:`objective`::

    J = 1000 P + (worst reach ratio) + (1 - GCI)

``P`` sums the normalised violations of the limits (:func:`hexarot.design.path_penalty`: a
reach ratio above its limit per 0.05, a decade of condition beyond it, each det J_x sign
change, 0.1 rad of joint angle, 0.01 m of clearance; here also 0.1 rad of motor headroom
short and one unit for a path off the reference's assembly mode); a path that is not
admissible adds ``100 + 10 (worst excess + fraction of samples not admissible)``, so any
admissible layout beats any other.
``GCI`` is the global conditioning index of Gosselin & Angeles (1991), the mean of
``1 / condition`` over the workspace (here over the samples of the paths, the poses the user
needs): "A global performance index for the kinematic optimization of robotic manipulators",
ASME J. Mech. Des. 113(3):220-226. Among feasible layouts it trades the reach margin
against the conditioning along the whole path, not only at its worst sample.

Motor readings of a generated layout: its ``angle_offset`` keeps ``desc0``'s reading at the
reference pose (asymmetric), or makes legs 1 and 2 read 0 there (symmetric: odd legs take
leg 1's offset, even legs leg 2's, so the three-fold turn maps readings to readings);
``limits`` are ``desc0``'s relative to that reading (symmetric: the range every leg of
``desc0`` allows). Masses, rod ends, reference pose and task offset are ``desc0``'s.

The study is a package, one concept a module: :mod:`.limits` (:class:`FamilyLimits`),
:mod:`.report` (the scores and the objective), :mod:`.paths` (the paths and path files),
:mod:`.scoring` (:func:`score_description`), :mod:`.layouts` (the symmetric and asymmetric
layouts), :mod:`.search` (:func:`search_description`) and :mod:`.cli` (the ``hexarot design``
command); everything public is re-exported here.
"""

from __future__ import annotations

from .cli import cli_design
from .layouts import (
    ASYMMETRIC_VARIABLES,
    SYMMETRIC_PARAMETERS,
    asymmetric_description,
    fit_symmetric,
    symmetric_description,
)
from .limits import SCALED_LIMITS, FamilyLimits
from .paths import PATH_COLUMNS, as_paths, read_path_csv
from .report import FAMILY_COLUMNS, LegFailure, Rus6DesignReport, Rus6PathScore, objective
from .scoring import score_description
from .search import MODES, SearchResult, search_description, summary

__all__ = [
    "FamilyLimits",
    "SCALED_LIMITS",
    "LegFailure",
    "Rus6PathScore",
    "Rus6DesignReport",
    "SearchResult",
    "SYMMETRIC_PARAMETERS",
    "MODES",
    "PATH_COLUMNS",
    "as_paths",
    "read_path_csv",
    "score_description",
    "objective",
    "symmetric_description",
    "fit_symmetric",
    "asymmetric_description",
    "search_description",
    "summary",
    "cli_design",
    "ASYMMETRIC_VARIABLES",
    "FAMILY_COLUMNS",
]
