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
"""

from __future__ import annotations

import csv
import dataclasses
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from . import rus6, workspace
from .design import (
    TABLE_COLUMNS,
    DesignLimits,
    PathScore,
    ScoreSet,
    link_figures,
    path_penalty,
    score_table,
    study_paths,
)
from .errors import DescriptionError, InvalidInputError, OutputError
from .trajectories import Trajectory
from .workspace.admissible import _condition, _reference_det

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

#: the search's modes (``none``: score only, the CLI's default)
MODES = ("symmetric", "asymmetric")
#: columns of a path file (``--paths``), any order, any case; others (e.g. ``t``) ignored
PATH_COLUMNS = ("X", "Y", "Z", "theta", "phi", "psi")
#: the symmetric layout's parameters (m, rad). Pair p's centre is at polar angle
#: ``pair_angle + 120 p turn`` deg (both fitted, not searched; ``turn`` +-1 the numbering's
#: sense); its "+" leg (2p + 1) has its motor origin at polar angle ``centre +
#: base_half_angle``, radius ``base_radius``, height ``base_z``, the motor axis
#: ``cos(tilt) (-cos(yaw) t + sin(yaw) r) + sin(tilt) k`` (r radial, t tangential, k up; as
#: hexarot.Geometry); the "-" leg is its mirror image through the pair's centre plane;
#: anchors at polar angles ``centre + platform_rotation -+ platform_half_angle``, radius
#: ``platform_radius``, height ``anchor_z`` (platform frame).
SYMMETRIC_PARAMETERS = ("base_radius", "base_half_angle", "base_z", "motor_yaw", "motor_tilt",
                        "platform_radius", "platform_half_angle", "platform_rotation",
                        "anchor_z")
_REASON_TEXT = {"reach": "out of reach", "motor_limit": "beyond its motor limits",
                "ball_cone": "past its ball-joint cone"}
#: cost of a candidate layout that cannot even assemble at the reference pose
_UNBUILDABLE = 1e7


#: the limits that are lengths: the paper machine's absolute sizes, scaled with a machine
#: by :meth:`FamilyLimits.for_description`
SCALED_LIMITS = ("min_clearance", "length_scale")


@dataclass(frozen=True)
class FamilyLimits(DesignLimits):
    """:class:`~hexarot.design.DesignLimits` plus the motor headroom (rad) a layout must keep
    from its limits on every pose (0: only inside them). The class defaults are the paper
    machine's; :meth:`for_description` scales the lengths among them to a machine."""

    min_headroom: float = 0.0

    @classmethod
    def for_description(cls, desc: rus6.Rus6Description, **changes) -> FamilyLimits:
        """The defaults for ``desc``: :data:`SCALED_LIMITS` (clearance 30 mm, length scale
        0.2 m on the paper's machine) times :func:`hexarot.workspace.machine_scale` (mean
        crank + rod length over the paper's: 1.0 exactly there, so its limits are the
        paper's), the angles, reach ratio and condition as they are; then ``changes``
        (field names of this class) replace any of them."""
        bad = sorted(set(changes) - {f.name for f in dataclasses.fields(cls)})
        if bad:
            raise InvalidInputError(f"unknown limits {bad}; valid names are "
                                    f"{[f.name for f in dataclasses.fields(cls)]}")
        k = workspace.machine_scale(desc)
        base = cls()
        scaled = {name: getattr(base, name) * k for name in SCALED_LIMITS}
        for name, value in changes.items():
            if value is None:
                continue
            if not (isinstance(value, (int, float)) and not isinstance(value, bool)
                    and math.isfinite(value) and value >= 0):
                raise InvalidInputError(f"limit {name} must be a finite number >= 0, got "
                                        f"{value!r}")
            scaled[name] = float(value)
        if not scaled["length_scale"] > 0:
            raise InvalidInputError(f"limit length_scale must be > 0 (m), got "
                                    f"{scaled['length_scale']!r}")
        return dataclasses.replace(base, **scaled)


def _family_limits(limits: DesignLimits | None,
                   desc: rus6.Rus6Description | None = None) -> FamilyLimits:
    if limits is None:
        return FamilyLimits() if desc is None else FamilyLimits.for_description(desc)
    if isinstance(limits, FamilyLimits):
        return limits
    if not isinstance(limits, DesignLimits):
        raise InvalidInputError(f"limits must be a DesignLimits or FamilyLimits, got "
                                f"{type(limits).__name__}")
    return FamilyLimits(**dataclasses.asdict(limits))


@dataclass(frozen=True)
class LegFailure:
    """A leg that breaks admissibility on a path: ``leg`` 1-6, ``reason`` one of "reach",
    "motor_limit", "ball_cone", at ``samples`` samples (the first ``first``), by up to
    ``excess`` (reach ratio - 1, or rad)."""

    leg: int
    reason: str
    samples: int
    first: int
    excess: float

    def describe(self) -> str:
        unit = "of reach ratio" if self.reason == "reach" else "rad"
        return (f"leg {self.leg} {_REASON_TEXT[self.reason]} at {self.samples} sample(s) "
                f"(first sample {self.first}, by up to {self.excess:.4g} {unit})")


@dataclass(frozen=True)
class Rus6PathScore(PathScore):
    """:class:`~hexarot.design.PathScore` of a rus6 layout on one path, plus: ``reachable``
    means admissible (no :class:`LegFailure`); the motor headroom (rad, worst and per leg),
    the path's global conditioning index ``gci`` (mean of 1 / condition), the samples whose
    det J_x sign differs from the reference pose's, whether the universal-joint angle is a
    joint's (``rod_ends`` universal_spherical), the failures and the number of samples with
    one (``inadmissible``). ``alpha_range`` is the
    motor readings' range, ``beta_range`` the rod's turn about the motor-axis direction (the
    universal joint's first angle). Figures other than reach ratio and failures are taken
    over the samples where every leg reaches (if none does: the nearest configurations,
    with the condition infinite, GCI 0 and no sign changes)."""

    min_headroom: float
    min_headroom_per_leg: tuple[float, ...]
    gci: float
    off_reference_mode: int
    universal: bool
    failures: tuple[LegFailure, ...]
    inadmissible: int

    def _limits(self, limits: DesignLimits) -> DesignLimits:
        # a ball joint at the crank tip has no cross angle to bound
        return limits if self.universal else dataclasses.replace(limits,
                                                                 max_universal_angle=math.inf)

    def violations(self, limits: DesignLimits) -> list[str]:
        """The limits this path breaks: a maximum exceeded reads "beyond limit", a minimum
        not met "below minimum"."""
        if self.failures:
            return [f"{self.name}: not admissible: {f.describe()}" for f in self.failures]
        lim = self._limits(limits)
        deg = np.rad2deg
        # (broken, what, value, bound, the bound is a minimum)
        checks = (
            (self.max_reach_ratio > lim.max_reach_ratio, "reach ratio", self.max_reach_ratio,
             lim.max_reach_ratio, False),
            (self.max_condition > lim.max_condition, "condition number", self.max_condition,
             lim.max_condition, False),
            (self.det_sign_changes > 0, "det(J_x) sign changes", self.det_sign_changes, 0,
             False),
            (self.max_universal_angle > lim.max_universal_angle, "universal angle (deg)",
             deg(self.max_universal_angle), deg(lim.max_universal_angle), False),
            (self.min_elbow_angle < lim.min_elbow_angle, "min elbow angle (deg)",
             deg(self.min_elbow_angle), deg(lim.min_elbow_angle), True),
            (self.max_elbow_angle > np.pi - lim.min_elbow_angle, "max elbow angle (deg)",
             deg(self.max_elbow_angle), 180 - deg(lim.min_elbow_angle), False),
            (self.max_spherical_angle > lim.max_spherical_angle, "spherical angle (deg)",
             deg(self.max_spherical_angle), deg(lim.max_spherical_angle), False),
            (self.min_clearance < lim.min_clearance, "clearance (m)", self.min_clearance,
             lim.min_clearance, True))
        out = [f"{self.name}: {what} {value:.4g} "
               f"{'below minimum' if minimum else 'beyond limit'} {bound:.4g}"
               for bad, what, value, bound, minimum in checks if bad]
        if self.off_reference_mode:
            out.append(f"{self.name}: {self.off_reference_mode} sample(s) with det(J_x) of the "
                       "other sign than at the reference pose (another assembly mode)")
        need = getattr(limits, "min_headroom", 0.0)
        if self.min_headroom < need:
            out.append(f"{self.name}: motor headroom {self.min_headroom:.4g} rad below minimum "
                       f"{need:.4g} (leg {int(np.argmin(self.min_headroom_per_leg)) + 1})")
        return out

    def penalty(self, limits: FamilyLimits) -> float:
        """This path's term of ``P`` in :func:`objective`."""
        if self.failures:
            return 100.0 + 10.0 * (max(f.excess for f in self.failures)
                                   + self.inadmissible / self.samples)
        pen = path_penalty(self, self._limits(limits))
        pen += max(0.0, limits.min_headroom - self.min_headroom) / 0.1
        return pen + (1.0 if self.off_reference_mode else 0.0)


def _cells(p: Rus6PathScore) -> str:
    if not p.failures:
        return "yes"
    legs = {r: " ".join(str(f.leg) for f in p.failures if f.reason == r) for r in _REASON_TEXT}
    return "no: " + "; ".join(f"{r} legs {v}" for r, v in legs.items() if v)


#: the columns of :meth:`Rus6DesignReport.table`
FAMILY_COLUMNS = (TABLE_COLUMNS[0], ("admissible", _cells), *TABLE_COLUMNS[1:],
                  ("headroom (deg)", lambda p: f"{np.rad2deg(p.min_headroom):.1f}"),
                  ("GCI", lambda p: f"{p.gci:.3f}"))


def _finite(v):
    """JSON-safe: non-finite floats as None, tuples as lists."""
    if isinstance(v, float):
        return v if math.isfinite(v) else None
    if isinstance(v, (tuple, list)):
        return [_finite(x) for x in v]
    if isinstance(v, dict):
        return {k: _finite(x) for k, x in v.items()}
    return v


@dataclass(frozen=True)
class Rus6DesignReport(ScoreSet):
    """Scores of one description on a set of paths (``report[name]`` is a path's)."""

    description: rus6.Rus6Description
    limits: FamilyLimits
    paths: tuple[Rus6PathScore, ...]

    @property
    def objective(self) -> float:
        return objective(self)

    @property
    def gci(self) -> float:
        """Sample-weighted mean of the paths' GCI."""
        n = np.array([p.samples for p in self.paths], dtype=float)
        return float(np.dot(n, [p.gci for p in self.paths]) / n.sum())

    def table(self) -> str:
        """Markdown table of the figures, one row per path."""
        return score_table(self.paths, FAMILY_COLUMNS)

    def to_dict(self) -> dict:
        """JSON-ready summary (non-finite numbers as null)."""
        return _finite({
            "description": self.description.name, "rod_ends": self.description.rod_ends,
            "limits": dataclasses.asdict(self.limits), "objective": self.objective,
            "gci": self.gci, "feasible": self.feasible, "violations": self.violations,
            "paths": [dataclasses.asdict(p) for p in self.paths]})


# ---- paths ---------------------------------------------------------------------------------
def as_paths(paths, duration: float = 4.0, samples: int = 801,
             desc: rus6.Rus6Description | None = None, sag: float = 0.04
             ) -> dict[str, np.ndarray]:
    """``{name: (N, 6) poses}`` from a mapping of names to ``(N, 6)`` poses, to
    :class:`~hexarot.trajectories.Trajectory` objects (sampled at ``samples`` times over
    ``duration`` s) or to ``(trajectory, duration)`` pairs; None: the paper's studies
    (:func:`hexarot.design.study_paths`, the step also sagged by ``sag`` m), with ``desc``
    about its reference pose and scaled to it (:func:`hexarot.workspace.study_poses`: the
    paper's studies themselves on the paper's machine)."""
    if paths is None:
        if desc is None:
            return study_paths(samples, sag)
        return workspace.study_poses(desc, samples, sag, "scaled")
    if not isinstance(paths, Mapping) or not paths:
        raise InvalidInputError("paths must be a non-empty mapping of names to (N, 6) poses or "
                                f"Trajectory objects, got {type(paths).__name__}")
    out = {}
    for name, value in paths.items():
        if not isinstance(name, str):
            raise InvalidInputError(f"path names must be strings, got {name!r}")
        if isinstance(value, tuple) and len(value) == 2 and isinstance(value[0], Trajectory):
            value = value[0].sample(float(value[1]), samples)[1]
        elif isinstance(value, Trajectory):
            value = value.sample(duration, samples)[1]
        try:
            out[name] = rus6._poses(value)
        except InvalidInputError as exc:
            raise InvalidInputError(f"path {name!r}: {exc}") from None
    return out


def read_path_csv(path: str | Path) -> tuple[str, np.ndarray]:
    """``(name, (N, 6) poses)`` of a path file: a CSV with a header naming the columns
    :data:`PATH_COLUMNS` (m, rad; any order and case, other columns ignored); the name is the
    file's stem. InvalidInputError names the file, and the row or column at fault."""
    path = Path(path)
    try:
        with path.open(newline="") as f:
            rows = list(csv.reader(f))
    except (OSError, UnicodeDecodeError) as exc:
        raise InvalidInputError(f"cannot read the path file {path}: {exc}") from None
    if not rows:
        raise InvalidInputError(f"{path} is empty; a path file has a header "
                                f"{','.join(PATH_COLUMNS)} and one pose per row")
    header = [h.strip().lower() for h in rows[0]]
    missing = [c for c in PATH_COLUMNS if c.lower() not in header]
    if missing:
        raise InvalidInputError(f"{path}: the header lacks the column(s) {missing}; a path file "
                                f"has the columns {list(PATH_COLUMNS)} (found {rows[0]})")
    cols = [header.index(c.lower()) for c in PATH_COLUMNS]
    poses = []
    for k, row in enumerate(rows[1:], start=2):
        if not any(cell.strip() for cell in row):
            continue
        try:
            poses.append([float(row[c]) for c in cols])
        except (IndexError, ValueError):
            raise InvalidInputError(f"{path}, line {k}: expected numbers in the columns "
                                    f"{list(PATH_COLUMNS)}, got {row}") from None
    if not poses:
        raise InvalidInputError(f"{path} has a header but no poses")
    try:
        return path.stem, rus6._poses(poses)
    except InvalidInputError as exc:
        raise InvalidInputError(f"{path}: {exc}") from None


# ---- scoring -------------------------------------------------------------------------------
def _admissible(desc: rus6.Rus6Description, sol: rus6.Rus6IK) -> np.ndarray:
    cones = np.array([np.inf if leg.ball_cone is None else leg.ball_cone for leg in desc.legs])
    return ~np.any((sol.reach_ratio >= 1.0) | (sol.headroom < 0.0) | (sol.cone_angle > cones),
                   axis=1)


def _failures(desc: rus6.Rus6Description, sol: rus6.Rus6IK) -> tuple[LegFailure, ...]:
    cones = np.array([np.inf if leg.ball_cone is None else leg.ball_cone for leg in desc.legs])
    tests = (("reach", sol.reach_ratio >= 1.0, sol.reach_ratio - 1.0),
             ("motor_limit", sol.headroom < 0.0, -sol.headroom),
             ("ball_cone", sol.cone_angle > cones, sol.cone_angle - cones))
    out = []
    for i in range(6):
        for reason, bad, excess in tests:
            hit = np.flatnonzero(bad[:, i])
            if hit.size:
                out.append(LegFailure(i + 1, reason, int(hit.size), int(hit[0]),
                                      float(excess[hit, i].max())))
    return tuple(out)


def _score_path(desc: rus6.Rus6Description, name: str, poses: np.ndarray, lim: FamilyLimits,
                socket: np.ndarray, ref_sign: float) -> Rus6PathScore:
    sol = rus6.inverse_kinematics(desc, poses, check=False)
    ratio = sol.reach_ratio
    ok = np.all(ratio < 1.0, axis=1)
    use = ok if ok.any() else np.ones_like(ok)  # no leg reaches: the nearest configurations
    p, tips, anchors = poses[use], sol.crank_tips[use], sol.anchors[use]
    jx, jq = workspace.jacobians(desc, p, dataclasses.replace(
        sol, **{f: getattr(sol, f)[use] for f in ("angles", "reach_ratio", "headroom",
                                                  "cone_angle", "anchors", "crank_tips")}))
    cond, det, _ = _condition(jx, jq, lim.length_scale)
    if not ok.any():  # the nearest configurations are no assembly: no conditioning
        cond, det = np.full(cond.shape, np.inf), np.full(det.shape, ref_sign)
    sign = np.sign(det)
    m = desc.motor_matrices
    bases, axes = m[:, :3, 3], m[:, :3, 2]
    # the rod's direction against the crank basis: gamma out of the crank's plane of motion,
    # beta about the motor-axis direction (the universal joint's angles, hexarot.geometry)
    rod = (anchors - tips) / np.linalg.norm(anchors - tips, axis=-1, keepdims=True)
    crank = (tips - bases[None]) / np.array(desc.crank_length)[None, :, None]
    gamma = np.arcsin(np.clip(np.einsum("nki,ki->nk", rod, axes), -1.0, 1.0))
    beta = np.arctan2(-np.einsum("nki,nki->nk", rod, crank),
                      np.einsum("nki,nki->nk", rod, np.cross(axes[None], crank)))
    rot, _ = rus6._platform(desc, p)
    elbow, cone, clearance = link_figures(bases, tips, anchors, rot, socket,
                                          np.array(desc.rod_length))
    head = sol.headroom[use]
    fails = _failures(desc, sol)
    return Rus6PathScore(
        name=name, samples=len(poses), reachable=not fails,
        max_reach_ratio=float(ratio.max()),
        max_reach_ratio_per_leg=tuple(float(x) for x in ratio.max(axis=0)),
        max_condition=float(cond.max()),
        det_sign_changes=int(np.count_nonzero(np.diff(sign))),
        max_universal_angle=float(np.abs(gamma).max()),
        min_elbow_angle=float(elbow.min()), max_elbow_angle=float(elbow.max()),
        max_spherical_angle=float(cone.max()), min_clearance=float(clearance.min()),
        alpha_range=(float(sol.angles[use].min()), float(sol.angles[use].max())),
        beta_range=(float(beta.min()), float(beta.max())),
        min_headroom=float(head.min()),
        min_headroom_per_leg=tuple(float(x) for x in head.min(axis=0)),
        gci=float(np.mean(1.0 / cond)),
        off_reference_mode=int(np.count_nonzero(sign != ref_sign)),
        universal=desc.rod_ends == "universal_spherical", failures=fails,
        inadmissible=int(np.count_nonzero(~_admissible(desc, sol))))


def _mean_rod_directions(desc: rus6.Rus6Description, paths: Mapping[str, np.ndarray]
                         ) -> np.ndarray:
    """``(6, 3)`` unit mean rod directions (crank tip to anchor), platform frame, over the
    samples of ``paths`` where every leg reaches (the reference's if none does): the socket
    axes that centre the cones (as :func:`hexarot.design.socket_axes`)."""
    poses = np.vstack(list(paths.values()))
    sol = rus6.inverse_kinematics(desc, poses, check=False)
    ok = np.all(sol.reach_ratio < 1.0, axis=1)
    if not ok.any():
        return rus6._reference_rod_directions(desc)
    rot, _ = rus6._platform(desc, poses[ok])
    rod = sol.anchors[ok] - sol.crank_tips[ok]
    rod /= np.linalg.norm(rod, axis=-1, keepdims=True)
    mean = np.einsum("nji,nkj->ki", rot, rod)
    return mean / np.linalg.norm(mean, axis=-1, keepdims=True)


def score_description(desc: rus6.Rus6Description, paths=None, limits: DesignLimits | None = None,
                      socket=None, duration: float = 4.0, samples: int = 801,
                      socket_paths=None) -> Rus6DesignReport:
    """Score ``desc`` on ``paths`` (:func:`as_paths`: poses or trajectories; default the
    paper's studies about its reference pose, scaled to it) against ``limits``
    (:class:`FamilyLimits`; default :meth:`FamilyLimits.for_description`, the paper's limits
    with the lengths scaled to the machine; a DesignLimits gets ``min_headroom`` 0).
    ``socket``: the ball sockets' axes, platform frame: "mean" (the default) the rods' mean
    directions over the paths, where a builder mounts a socket to
    centre its cone (:func:`hexarot.design.socket_axes` does so over the studies);
    "reference" their directions at the reference pose, the axis of the file's
    ``ball_cone`` (which always bounds the leg's admissibility); or ``(6, 3)`` axes.
    ``socket_paths``: the poses the mean is taken over (:func:`as_paths`; default the
    scored paths, or with no ``paths`` the studies at 121 samples without sag, as
    :func:`hexarot.design.socket_axes`, so that the paper's machine scores as there)."""
    if not isinstance(desc, rus6.Rus6Description):
        raise InvalidInputError(f"desc must be a Rus6Description, got {type(desc).__name__}")
    lim = _family_limits(limits, desc)
    named = as_paths(paths, duration, samples, desc)
    if socket is None or (isinstance(socket, str) and socket == "mean"):
        if socket_paths is None:  # the studies: over the poses design.socket_axes takes
            socket_paths = named if paths is not None else as_paths(None, samples=121,
                                                                    desc=desc, sag=0.0)
        socket = _mean_rod_directions(desc, as_paths(socket_paths, duration, samples))
    elif isinstance(socket, str) and socket == "reference":
        socket = rus6._reference_rod_directions(desc)
    elif isinstance(socket, str):
        raise InvalidInputError(f"socket {socket!r} is not known; valid values are 'mean', "
                                "'reference' or six axes, shape (6, 3)")
    socket = np.asarray(socket, dtype=float)
    if socket.shape != (6, 3) or not np.all(np.isfinite(socket)) or np.any(
            np.linalg.norm(socket, axis=1) == 0.0):
        raise InvalidInputError(f"socket must be six non-zero axes, shape (6, 3), got "
                                f"{np.shape(socket)}")
    socket = socket / np.linalg.norm(socket, axis=1, keepdims=True)
    ref_sign = float(np.sign(_reference_det(desc, lim.length_scale)))
    return Rus6DesignReport(desc, lim, tuple(
        _score_path(desc, name, poses, lim, socket, ref_sign) for name, poses in named.items()))


def objective(report: Rus6DesignReport) -> float:
    """``1000 P + worst reach ratio + (1 - GCI)`` (module docstring)."""
    pen = sum(p.penalty(report.limits) for p in report.paths)
    reach = max(p.max_reach_ratio for p in report.paths)
    return float(1000.0 * pen + reach + (1.0 - report.gci))


# ---- generated layouts ---------------------------------------------------------------------
def _frame(x: np.ndarray, z: np.ndarray, origin: np.ndarray) -> np.ndarray:
    t = np.eye(4)
    t[:3, :3] = np.column_stack([x, np.cross(z, x), z])
    t[:3, 3] = origin
    return t


def _polar(angle: float) -> tuple[np.ndarray, np.ndarray]:
    """Radial and tangential unit vectors at a polar angle."""
    c, s = math.cos(angle), math.sin(angle)
    return np.array([c, s, 0.0]), np.array([-s, c, 0.0])


def _with_offsets(desc0: rus6.Rus6Description, frames, anchors, branches, readings, limits,
                  cones, name: str) -> rus6.Rus6Description:
    """A description with ``desc0``'s other fields whose legs read ``readings`` at the
    reference pose (the offsets from one provisional IK there). DescriptionError if a leg
    cannot assemble there."""
    legs = [rus6.Rus6Leg(f, a, b) for f, a, b in zip(frames, anchors, branches, strict=True)]
    trial = dataclasses.replace(desc0, legs=tuple(legs), name=name)
    phi = rus6.inverse_kinematics(trial, np.array(desc0.reference_pose), check=False).angles[0]
    legs = [rus6.Rus6Leg(f, a, b, float(ph - r), tuple(lim), c) for f, a, b, ph, r, lim, c
            in zip(frames, anchors, branches, phi, readings, limits, cones, strict=True)]
    return dataclasses.replace(desc0, legs=tuple(legs), name=name)


def _reference_readings(desc: rus6.Rus6Description) -> np.ndarray:
    return rus6.inverse_kinematics(desc, np.array(desc.reference_pose), check=False).angles[0]


def _wrap(a):
    return (np.asarray(a) + np.pi) % (2.0 * np.pi) - np.pi


def fit_symmetric(desc: rus6.Rus6Description) -> dict:
    """The symmetric layout nearest ``desc`` (legs taken in pairs 1-2, 3-4, 5-6), as the
    parameters of :func:`symmetric_description`: :data:`SYMMETRIC_PARAMETERS` (pair means)
    plus ``pair_angle``, ``turn`` (+1: pairs numbered counter-clockwise seen from above, -1
    clockwise), ``branch`` and ``limits`` (readings relative to the reference, the
    range every leg allows), and the lengths' means. Exact for a layout of the family, e.g.
    ``rus6.paper_description()``. A motor whose axis points against the family's convention
    (the "+" leg's axis along ``-t`` at zero yaw) counts with its axis, reading and branch
    reversed."""
    m = desc.motor_matrices
    b, z = m[:, :3, 3], m[:, :3, 2]
    pol = np.arctan2(b[:, 1], b[:, 0])
    ref = _reference_readings(desc)
    centres, halves, yaws, tilts, flips = [], [], [], [], []
    for i in range(6):
        r, t = _polar(pol[i])
        # the '-' leg's axis is the mirror of the '+' leg's, reversed: along -t too, its
        # yaw and tilt of the other sign
        sign = 1.0 if i % 2 == 1 else -1.0
        flip = float(z[i] @ -t) < 0.0
        zi = -z[i] if flip else z[i]
        flips.append(flip)
        tilts.append(sign * math.asin(max(-1.0, min(1.0, float(zi[2])))))
        yaws.append(sign * math.atan2(float(zi @ r), float(zi @ -t)))
    raw = []
    for p in range(3):
        d = float(_wrap(pol[2 * p + 1] - pol[2 * p]))
        raw.append(pol[2 * p] + d / 2.0)
        halves.append(d / 2.0)
    # pairs numbered counter-clockwise (turn +1) or clockwise (-1) seen from above
    turn = 1 if float(_wrap(raw[1] - raw[0])) > 0.0 else -1
    centres = [c - turn * 2.0 * math.pi * p / 3.0 for p, c in enumerate(raw)]
    pair_angle = float(math.atan2(np.mean(np.sin(centres)), np.mean(np.cos(centres))))
    a = desc.anchors
    apol = np.arctan2(a[:, 1], a[:, 0])
    ahalf = [float(_wrap(apol[2 * p + 1] - apol[2 * p])) / 2.0 for p in range(3)]
    arot = [float(_wrap(apol[2 * p] + ahalf[p] - pair_angle - turn * 2.0 * math.pi * p / 3.0))
            for p in range(3)]
    branches = [(-leg.branch if f else leg.branch) for leg, f in zip(desc.legs, flips,
                                                                       strict=True)]
    lo, hi = -math.inf, math.inf
    for leg, f, th in zip(desc.legs, flips, ref, strict=True):
        rel = (leg.limits[0] - th, leg.limits[1] - th)
        rel = (-rel[1], -rel[0]) if f else rel
        lo, hi = max(lo, rel[0]), min(hi, rel[1])
    return {
        "base_radius": float(np.mean(np.hypot(b[:, 0], b[:, 1]))),
        "base_half_angle": float(np.mean(halves)), "base_z": float(np.mean(b[:, 2])),
        "motor_yaw": float(np.mean(yaws)), "motor_tilt": float(np.mean(tilts)),
        "platform_radius": float(np.mean(np.hypot(a[:, 0], a[:, 1]))),
        "platform_half_angle": float(np.mean(ahalf)), "platform_rotation": float(np.mean(arot)),
        "anchor_z": float(np.mean(a[:, 2])), "pair_angle": pair_angle, "turn": turn,
        "branch": int(np.sign(sum(branches))) or branches[1],  # the majority; a tie: leg 2's
        "limits": (lo, hi), "crank_length": float(np.mean(desc.crank_length)),
        "rod_length": float(np.mean(desc.rod_length))}


def symmetric_description(desc0: rus6.Rus6Description, params: Mapping | None = None,
                          name: str | None = None) -> rus6.Rus6Description:
    """The symmetric layout of ``params`` (:data:`SYMMETRIC_PARAMETERS`, and optionally
    ``pair_angle``, ``turn``, ``branch``, ``limits``, ``crank_length``, ``rod_length``;
    missing ones from :func:`fit_symmetric` of ``desc0``), with ``desc0``'s bodies, rod
    ends, reference pose and task offset. One branch and range for all legs; legs 1 and 2
    read 0 at the reference pose, the other odd legs take leg 1's offset, the even legs leg
    2's. DescriptionError if a leg cannot assemble at the reference pose."""
    par = fit_symmetric(desc0)
    unknown = sorted(set(params or {}) - set(par))
    if unknown:
        raise InvalidInputError(f"unknown symmetric layout parameters {unknown}; valid names "
                                f"are {sorted(par)}")
    par.update(params or {})
    frames, anchors = [], []
    for p in range(3):
        c = par["pair_angle"] + par["turn"] * 2.0 * math.pi * p / 3.0
        r, t = _polar(c + par["base_half_angle"])
        ct = math.cos(par["motor_tilt"])
        z = ct * (-math.cos(par["motor_yaw"]) * t + math.sin(par["motor_yaw"]) * r)
        z = z + math.sin(par["motor_tilt"]) * np.array([0.0, 0.0, 1.0])
        z /= np.linalg.norm(z)
        x = r - (r @ z) * z
        norm = float(np.linalg.norm(x))
        if norm < 1e-9:
            raise DescriptionError(f"motor_yaw {par['motor_yaw']!r} rad turns the motor axis "
                                   "radial: the crank's zero (outward) is undefined")
        x /= norm
        origin = par["base_radius"] * r + np.array([0.0, 0.0, par["base_z"]])
        n = np.array([-math.sin(c), math.cos(c), 0.0])  # normal of the pair's centre plane
        mirror = np.eye(3) - 2.0 * np.outer(n, n)
        # the '-' leg: the mirror image, axis reversed to keep the frame right-handed
        frames += [_frame(mirror @ x, -(mirror @ z), mirror @ origin), _frame(x, z, origin)]
        for s in (-1.0, 1.0):
            ra, _ = _polar(c + par["platform_rotation"] + s * par["platform_half_angle"])
            anchors.append(par["platform_radius"] * ra + np.array([0.0, 0.0, par["anchor_z"]]))
    cones = [leg.ball_cone for leg in desc0.legs if leg.ball_cone is not None]
    cone = min(cones) if cones else None
    desc0 = dataclasses.replace(desc0, crank_length=par["crank_length"],
                                rod_length=par["rod_length"])
    trial = _with_offsets(desc0, frames, anchors, [par["branch"]] * 6, [0.0] * 6,
                          [(-math.pi, math.pi)] * 6, [None] * 6, "trial")
    # one offset per orbit of the 3-fold turn (legs 1 3 5, legs 2 4 6): legs 1 and 2 read 0
    # at the reference (all do when it is on the axis; the two offsets are equal when the
    # layout is also mirror-symmetric, platform_rotation 0)
    off = [trial.legs[k % 2].angle_offset for k in range(6)]
    legs = tuple(rus6.Rus6Leg(f, a, par["branch"], o, tuple(par["limits"]), cone)
                 for f, a, o in zip(frames, anchors, off, strict=True))
    return dataclasses.replace(desc0, legs=legs,
                               name=name or f"{desc0.name}_symmetric")


#: per-leg variables of the asymmetric layout, in order: motor origin dx dy dz (m), its yaw
#: about the base's vertical (rad), anchor dx dy dz (m)
ASYMMETRIC_VARIABLES = ("motor_dx", "motor_dy", "motor_dz", "motor_yaw", "anchor_dx",
                        "anchor_dy", "anchor_dz")


def asymmetric_description(desc0: rus6.Rus6Description, offsets, name: str | None = None
                           ) -> rus6.Rus6Description:
    """``desc0`` with each leg moved by ``offsets`` ``(6, 7)`` (:data:`ASYMMETRIC_VARIABLES`:
    the motor frame shifted and turned about the vertical through its origin, the anchor
    shifted); each leg keeps its branch, limits, cone and its reading at the reference pose.
    DescriptionError if a leg cannot assemble at the reference pose."""
    off = np.asarray(offsets, dtype=float)
    if off.shape != (6, len(ASYMMETRIC_VARIABLES)) or not np.all(np.isfinite(off)):
        raise InvalidInputError(f"offsets must be finite, shape (6, {len(ASYMMETRIC_VARIABLES)}) "
                                f"({', '.join(ASYMMETRIC_VARIABLES)} per leg), got "
                                f"{np.shape(offsets)}")
    frames, anchors = [], []
    for leg, d in zip(desc0.legs, off, strict=True):
        t = leg.motor_matrix.copy()
        c, s = math.cos(d[3]), math.sin(d[3])
        t[:3, :3] = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]) @ t[:3, :3]
        t[:3, 3] += d[:3]
        frames.append(t)
        anchors.append(np.array(leg.platform_anchor) + d[4:])
    return _with_offsets(desc0, frames, anchors, [leg.branch for leg in desc0.legs],
                         _reference_readings(desc0), [leg.limits for leg in desc0.legs],
                         [leg.ball_cone for leg in desc0.legs],
                         name or f"{desc0.name}_asymmetric")


# ---- search --------------------------------------------------------------------------------
@dataclass(frozen=True)
class SearchResult:
    """The best layout found (``description``, savable by :func:`hexarot.rus6.write`) and
    its ``report`` on the full paths; ``start`` the start layout's report on them;
    ``parameters`` the winner's variables (symmetric: by name; asymmetric: per leg, by
    :data:`ASYMMETRIC_VARIABLES`); ``evaluations`` of the objective during the search."""

    mode: str
    method: str
    description: rus6.Rus6Description
    report: Rus6DesignReport
    start: Rus6DesignReport
    parameters: Mapping
    evaluations: int

    @property
    def objective(self) -> float:
        return self.report.objective

    @property
    def start_objective(self) -> float:
        return self.start.objective


def _subsample(paths: Mapping[str, np.ndarray], n: int | None) -> dict[str, np.ndarray]:
    if n is None:
        return dict(paths)
    return {k: v[np.unique(np.linspace(0, len(v) - 1, min(n, len(v))).round().astype(int))]
            for k, v in paths.items()}


def _symmetric_bounds(fit: Mapping, scale: float, fixed: Mapping) -> dict:
    deg = math.radians
    box = {"base_radius": (0.05 * scale, 0.5 * scale), "base_half_angle": (deg(-57), deg(57)),
           "base_z": (fit["base_z"] - 0.5 * scale, fit["base_z"] + 0.5 * scale),
           "motor_yaw": (deg(-75), deg(75)), "motor_tilt": (deg(-45), deg(45)),
           "platform_radius": (0.05 * scale, 0.5 * scale),
           "platform_half_angle": (deg(-57), deg(57)),
           "platform_rotation": (deg(-60), deg(60)),
           "anchor_z": (fit["anchor_z"] - 0.3 * scale, fit["anchor_z"] + 0.3 * scale)}
    # widened to hold the start
    return {k: (min(lo, fit[k]), max(hi, fit[k])) for k, (lo, hi) in box.items()
            if k not in fixed}


def search_description(desc0: rus6.Rus6Description, paths=None, mode: str = "symmetric",
                       limits: DesignLimits | None = None, method: str | None = None,
                       seed: int = 0, maxiter: int = 30, popsize: int = 10,
                       samples: int | None = 61, fixed: Mapping | None = None,
                       bounds: Mapping | None = None, span: float = 0.1,
                       yaw_span: float = math.radians(15.0), init: str = "around",
                       workers: int = 1, name: str | None = None,
                       socket_paths=None) -> SearchResult:
    """Optimise the layout of ``desc0`` for :func:`objective` on ``paths`` (module docstring).

    ``mode`` "symmetric" (variables :data:`SYMMETRIC_PARAMETERS` less ``fixed``, a mapping
    of name to value; ``bounds`` a mapping of name to (lo, hi) replacing the defaults:
    radii 0.05-0.5 s with s the mean crank + rod length, heights +-0.5 s (base) and +-0.3 s
    (anchors) about the start, half-angles +-57 deg, yaw +-75 deg, tilt +-45 deg, rotation
    +-60 deg) or "asymmetric" (per leg offsets within +-``span`` s and +-``yaw_span`` rad).
    ``method`` "differential_evolution" (default for symmetric; seeded by ``seed``,
    ``maxiter`` generations of ``popsize`` x variables; ``init`` "around": the first
    population is the start and uniform draws within a quarter of each range about it,
    "latinhypercube": the whole box, with the start)
    or "nelder-mead" (default for asymmetric; ``maxiter`` x 20 evaluations at most, from the
    start, initial steps a tenth of each range). Scores on ``samples`` poses per path
    during the search (None: all); the result's reports use all. Ball sockets: the rods'
    mean directions over ``socket_paths`` (as :func:`score_description`)."""
    from scipy.optimize import differential_evolution, minimize

    if mode not in MODES:
        raise InvalidInputError(f"mode {mode!r} is not known; valid modes are {list(MODES)}")
    method = method or ("differential_evolution" if mode == "symmetric" else "nelder-mead")
    if method not in ("differential_evolution", "nelder-mead"):
        raise InvalidInputError(f"method {method!r} is not known; valid methods are "
                                "['differential_evolution', 'nelder-mead']")
    lim = _family_limits(limits, desc0)
    full = as_paths(paths, desc=desc0)
    coarse = _subsample(full, samples)
    if socket_paths is None:
        socket_paths = full if paths is not None else as_paths(None, samples=121, desc=desc0,
                                                               sag=0.0)
    socket_paths = as_paths(socket_paths)
    socket_coarse = _subsample(socket_paths, samples)
    scale = float(np.mean(np.add(desc0.crank_length, desc0.rod_length)))
    name = name or f"{desc0.name}_{mode}"
    if mode == "symmetric":
        fit = fit_symmetric(desc0)
        fixed = dict(fixed or {})
        bad = sorted(set(fixed) - set(SYMMETRIC_PARAMETERS))
        if bad:
            raise InvalidInputError(f"fixed names {bad} are not symmetric layout parameters; "
                                    f"valid names are {list(SYMMETRIC_PARAMETERS)}")
        box = _symmetric_bounds(fit, scale, fixed)
        for k, v in (bounds or {}).items():
            if k not in box:
                raise InvalidInputError(f"bounds name {k!r} is not a searched parameter; "
                                        f"searched are {list(box)}")
            box[k] = (float(v[0]), float(v[1]))
        names = list(box)
        x0 = np.array([min(max(fit[k], box[k][0]), box[k][1]) for k in names])
        x0 = np.array([fixed.get(k, v) for k, v in zip(names, x0, strict=True)])

        def make(x):
            return symmetric_description(desc0, {**fixed, **dict(zip(names, map(float, x),
                                                                    strict=True))}, name)

        def params(x):
            return {**{k: fit[k] for k in SYMMETRIC_PARAMETERS}, **fixed,
                    **dict(zip(names, map(float, x), strict=True))}
    else:
        nv = len(ASYMMETRIC_VARIABLES)
        per = [(-span * scale, span * scale)] * 3 + [(-yaw_span, yaw_span)] + \
              [(-span * scale, span * scale)] * 3
        box = {f"leg{i + 1}_{v}": per[j] for i in range(6) for j, v in
               enumerate(ASYMMETRIC_VARIABLES)}
        names = list(box)
        x0 = np.zeros(len(names))

        def make(x):
            return asymmetric_description(desc0, np.reshape(x, (6, nv)), name)

        def params(x):
            return {f"leg{i + 1}": dict(zip(ASYMMETRIC_VARIABLES, map(float, row), strict=True))
                    for i, row in enumerate(np.reshape(x, (6, nv)))}
    lo, hi = np.array([box[k] for k in names]).T
    if not np.all(hi > lo):
        raise InvalidInputError(f"every search range needs lo < hi, got {box}")
    count = [0]

    def cost(x) -> float:
        count[0] += 1
        try:
            return objective(score_description(make(x), coarse, lim,
                                               socket_paths=socket_coarse))
        except DescriptionError:  # cannot assemble at the reference pose
            return _UNBUILDABLE
    if method == "differential_evolution":
        if init == "around":  # the start and its neighbourhood: a small budget refines it
            rng = np.random.default_rng(seed)
            pop = x0 + rng.uniform(-0.25, 0.25, (max(5, popsize * len(names)), len(names))) * (
                hi - lo)
            pop[0] = x0
            start = np.clip(pop, lo, hi)
        elif init == "latinhypercube":
            start = "latinhypercube"
        else:
            raise InvalidInputError(f"init {init!r} is not known; valid values are "
                                    "['around', 'latinhypercube']")
        res = differential_evolution(cost, list(zip(lo, hi, strict=True)), x0=x0, seed=seed,
                                     maxiter=maxiter, popsize=popsize, tol=1e-8, polish=False,
                                     init=start, workers=workers,
                                     updating="deferred" if workers != 1 else "immediate")
    else:
        step = 0.1 * (hi - lo)
        simplex = np.vstack([x0, x0 + np.diag(step)])
        res = minimize(cost, x0, method="Nelder-Mead", bounds=list(zip(lo, hi, strict=True)),
                       options={"initial_simplex": simplex, "maxfev": 20 * maxiter,
                                "xatol": 1e-6 * scale, "fatol": 1e-9})
    x = res.x if cost(res.x) <= cost(x0) else x0  # never worse than the start
    best = make(x)
    return SearchResult(mode, method, best,
                        score_description(best, full, lim, socket_paths=socket_paths),
                        score_description(desc0, full, lim, socket_paths=socket_paths),
                        params(x), count[0])


def summary(result: SearchResult) -> str:
    """Text of a search: the objective before and after, and the best layout's table."""
    return (f"{result.mode} search ({result.method}, {result.evaluations} evaluations): "
            f"objective {result.start_objective:.6g} -> {result.objective:.6g} "
            f"(GCI {result.start.gci:.3f} -> {result.report.gci:.3f})\n{result.report.table()}")



def _limits_line(desc: rus6.Rus6Description, lim: FamilyLimits, clearance, length_scale
                 ) -> str:
    k = workspace.machine_scale(desc)
    how = ("the paper machine's" if k == 1.0 else
           f"the paper machine's 30 mm and 0.2 m scaled by {k:.4g}, this machine's mean "
           "crank + rod over the paper's")
    given = [n for n, v in (("clearance", clearance), ("length scale", length_scale))
             if v is not None]
    return (f"limits: clearance >= {lim.min_clearance * 1e3:.3g} mm, length scale "
            f"{lim.length_scale:.4g} m ({how}" + (f"; {' and '.join(given)} given" if given
                                                 else "") + ")")


def cli_design(path: str | Path | None, path_files: Sequence[str | Path] | None = None,
               search: str = "none", out: str | Path | None = None, samples: int = 801,
               seed: int = 0, maxiter: int = 30, min_clearance: float | None = None,
               length_scale: float | None = None) -> int:
    """``hexarot design [FILE] [--paths CSV...] [--search MODE] [--out FILE]
    [--min-clearance M] [--length-scale M]``: score FILE (a hexarot-rus6/1 description;
    None: the paper's machine) on the path files (default the paper's studies about its
    reference pose, scaled to it, ``samples`` poses each), print the limits, the table and
    the violations; with a search, print the start's and the best layout's and write the
    best to ``out`` (default ``results/design/NAME.rus6.json``). ``min_clearance`` and
    ``length_scale`` (m) replace :meth:`FamilyLimits.for_description`'s. Returns 0."""
    desc = rus6.paper_description() if path is None else rus6.read(path)
    lim = FamilyLimits.for_description(desc, min_clearance=min_clearance,
                                       length_scale=length_scale)
    paths = None
    if path_files:
        paths = {}
        for f in path_files:
            name, poses = read_path_csv(f)
            if name in paths:
                raise InvalidInputError(f"two path files are named {name!r} (the path's name "
                                        "is the file's stem); rename one")
            paths[name] = poses
    if search == "none":
        if out is not None:
            raise InvalidInputError("--out names the description a --search writes; give "
                                    f"--search {' or '.join(MODES)}")
        rep = score_description(desc, paths, lim, samples=samples)
        print(_limits_line(desc, lim, min_clearance, length_scale))
        print(f"{desc.name}: objective {rep.objective:.6g}, GCI {rep.gci:.3f}")
        print(rep.table())
        print("violations: " + ("none" if rep.feasible else "; ".join(rep.violations)))
        return 0
    socket_paths = None
    if paths is None:  # the studies, sockets as hexarot.design's
        paths = as_paths(None, samples=samples, desc=desc)
        socket_paths = as_paths(None, samples=121, desc=desc, sag=0.0)
    res = search_description(desc, paths, search, lim, seed=seed, maxiter=maxiter,
                             socket_paths=socket_paths)
    print(_limits_line(desc, lim, min_clearance, length_scale))
    print(f"start {desc.name}:")
    print(res.start.table())
    print(summary(res))
    print("violations: " + ("none" if res.report.feasible else
                            "; ".join(res.report.violations)))
    target = Path(out) if out is not None else (Path("results") / "design" /
                                                f"{res.description.name}.rus6.json")
    try:
        rus6.write(res.description, target)
    except OSError as exc:
        raise OutputError(f"cannot write {target}: {exc}") from None
    print(f"wrote {target}")
    return 0
