"""Design study: score a geometry on a set of paths, and search for a good one.

A geometry is judged on every pose of every path by

* **reach ratio** per leg (1 = the leg's reach limit, a serial singularity);
* **conditioning** of the 6x6 map from motor rates to platform twist (angular rows scaled by
  ``length_scale``);
* **sign of det J_x** along each path (a change between samples is a parallel singularity
  crossed, even if no sample is ill-conditioned);
* universal-joint cross angle ``|gamma|`` and elbow angle (crank to upper link);
* spherical-joint cone angle (upper link against the socket axis, fixed in the platform as
  the link's mean direction over the studies);
* clearance: the smallest distance between any two link axes that share no joint.

The robustness study (the step) makes a heavier platform sag (NOTES.md: up to ~35 mm in Z at
60 kg), so :func:`study_paths` also returns the step shifted down by ``sag`` (other studies on
request).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from .geometry import Geometry, euler_to_rotation
from .leg_kinematics import check_poses, platform_conditioning, solve_legs
from .trajectories import STEP_START, STEP_TARGET, Circle, Rotation

__all__ = [
    "DesignLimits",
    "PathScore",
    "DesignReport",
    "score_geometry",
    "study_paths",
    "segment_distances",
    "search_geometry",
    "ScoreSet",
    "TABLE_COLUMNS",
    "score_table",
    "link_figures",
    "path_penalty",
]



@dataclass(frozen=True)
class DesignLimits:
    """Limits a geometry must respect on every pose (SI units, angles in rad)."""

    max_reach_ratio: float = 0.95
    max_condition: float = 1000.0
    max_universal_angle: float = np.deg2rad(60.0)  # |gamma|, cross angle of the U-joint fork
    min_elbow_angle: float = np.deg2rad(15.0)  # crank to upper link, both ends
    # the studies need large-angle spherical joints (docs/design.md): +-80 deg cone allowed
    max_spherical_angle: float = np.deg2rad(80.0)  # cone half-angle of the ball joints
    min_clearance: float = 0.03  # m between link axes (2 x link radius + 6 mm)
    length_scale: float = 0.2  # m, scales angular rows in the condition number


@dataclass(frozen=True)
class PathScore:
    """Worst-case figures of one geometry along one path."""

    name: str
    samples: int
    reachable: bool
    max_reach_ratio: float
    max_reach_ratio_per_leg: tuple[float, ...]
    max_condition: float
    det_sign_changes: int
    max_universal_angle: float
    min_elbow_angle: float
    max_elbow_angle: float
    max_spherical_angle: float
    min_clearance: float
    alpha_range: tuple[float, float]
    beta_range: tuple[float, float]

    def violations(self, limits: DesignLimits) -> list[str]:
        """Human-readable list of the limits this path breaks (empty when it passes)."""
        out = []
        if not self.reachable:
            out.append(f"{self.name}: unreachable (reach ratio {self.max_reach_ratio:.3f})")
            return out
        checks = [
            (self.max_reach_ratio > limits.max_reach_ratio, "reach ratio",
             self.max_reach_ratio, limits.max_reach_ratio),
            (self.max_condition > limits.max_condition, "condition number",
             self.max_condition, limits.max_condition),
            (self.det_sign_changes > 0, "det(J_x) sign changes", self.det_sign_changes, 0),
            (self.max_universal_angle > limits.max_universal_angle, "universal angle (deg)",
             np.rad2deg(self.max_universal_angle), np.rad2deg(limits.max_universal_angle)),
            (self.min_elbow_angle < limits.min_elbow_angle, "min elbow angle (deg)",
             np.rad2deg(self.min_elbow_angle), np.rad2deg(limits.min_elbow_angle)),
            (self.max_elbow_angle > np.pi - limits.min_elbow_angle, "max elbow angle (deg)",
             np.rad2deg(self.max_elbow_angle), 180 - np.rad2deg(limits.min_elbow_angle)),
            (self.max_spherical_angle > limits.max_spherical_angle, "spherical angle (deg)",
             np.rad2deg(self.max_spherical_angle), np.rad2deg(limits.max_spherical_angle)),
            (self.min_clearance < limits.min_clearance, "clearance (m)",
             self.min_clearance, limits.min_clearance),
        ]
        minima = {"min elbow angle (deg)", "clearance (m)"}
        for bad, what, value, limit in checks:
            if bad:
                word = "below minimum" if what in minima else "beyond limit"
                out.append(f"{self.name}: {what} {value:.4g} {word} {limit:.4g}")
        return out


class ScoreSet:
    """Shared by the reports of :mod:`hexarot.design` and :mod:`hexarot.rus6_design`: a
    report holds ``limits`` and ``paths`` (scores with ``name`` and ``violations(limits)``)."""

    limits: DesignLimits
    paths: tuple

    @property
    def violations(self) -> list[str]:
        return [v for p in self.paths for v in p.violations(self.limits)]

    @property
    def feasible(self) -> bool:
        return not self.violations

    def __getitem__(self, name: str):
        for p in self.paths:
            if p.name == name:
                return p
        raise KeyError(f"no path {name!r}; available names are {[p.name for p in self.paths]}")


#: the columns of :meth:`DesignReport.table`: (header, cell of a PathScore)
TABLE_COLUMNS: tuple = (
    ("path", lambda p: p.name),
    ("reach ratio (worst leg)", lambda p: f"{p.max_reach_ratio:.3f}"),
    ("cond.", lambda p: f"{p.max_condition:.0f}"),
    ("det sign changes", lambda p: f"{p.det_sign_changes}"),
    ("|gamma| max (deg)", lambda p: f"{np.rad2deg(p.max_universal_angle):.1f}"),
    ("elbow (deg)", lambda p: f"{np.rad2deg(p.min_elbow_angle):.0f}-"
                              f"{np.rad2deg(p.max_elbow_angle):.0f}"),
    ("ball cone (deg)", lambda p: f"{np.rad2deg(p.max_spherical_angle):.1f}"),
    ("clearance (mm)", lambda p: f"{1e3 * p.min_clearance:.0f}"),
)


def score_table(paths, columns=TABLE_COLUMNS) -> str:
    """Markdown table, one row per path score, of ``columns`` ((header, cell) pairs)."""
    rows = ["| " + " | ".join(h for h, _ in columns) + " |",
            "| " + " | ".join("---" for _ in columns) + " |"]
    rows += ["| " + " | ".join(cell(p) for _, cell in columns) + " |" for p in paths]
    return "\n".join(rows)


@dataclass(frozen=True)
class DesignReport(ScoreSet):
    """Scores of one geometry on a set of paths."""

    geometry: Geometry
    limits: DesignLimits
    paths: tuple[PathScore, ...]

    def table(self) -> str:
        """Markdown table of the figures, one row per path."""
        return score_table(self.paths)


def study_paths(samples: int = 801, sag: float = 0.04,
                sagged: tuple[str, ...] = ("step",)) -> dict[str, np.ndarray]:
    """Poses of the paper's three studies (section V), and each again sagged by ``sag`` in Z.

    ``circle`` is Table II over 4 s, ``rotation`` Table III over 4 s, ``step`` the straight
    line from ``[0 0 0.55 0 0 0]`` to ``[0.3 0.3 0.8 pi/6 pi/6 pi/6]`` (the path a decoupled
    controller with equal gains per coordinate follows).
    """
    _, circle = Circle().sample(4.0, samples)
    _, rotation = Rotation().sample(4.0, samples)
    s = np.linspace(0.0, 1.0, samples)[:, None]
    step = STEP_START + s * (STEP_TARGET - STEP_START)
    paths = {"circle": circle, "rotation": rotation, "step": step}
    if sag:
        for name in sagged:
            sagged = paths[name].copy()
            sagged[:, 2] -= sag
            paths[f"{name} (sag {1e3 * sag:.0f} mm)"] = sagged
    return paths


def segment_distances(p0: np.ndarray, p1: np.ndarray, q0: np.ndarray, q1: np.ndarray) -> np.ndarray:
    """Distance between segments ``[p0, p1]`` and ``[q0, q1]`` (arrays ``(..., 3)``), vectorised.

    Closest points by minimising over the two segment parameters (Ericson, Real-Time
    Collision Detection, 5.1.9), with both parameters clamped to [0, 1].
    """
    d1, d2, r = p1 - p0, q1 - q0, p0 - q0
    a = np.einsum("...i,...i", d1, d1)
    e = np.einsum("...i,...i", d2, d2)
    f = np.einsum("...i,...i", d2, r)
    c = np.einsum("...i,...i", d1, r)
    b = np.einsum("...i,...i", d1, d2)
    denom = a * e - b * b
    with np.errstate(divide="ignore", invalid="ignore"):
        s = np.where(denom > 1e-14, np.clip((b * f - c * e) / denom, 0.0, 1.0), 0.0)
        t = (b * s + f) / e
        s = np.where(t < 0.0, np.clip(-c / a, 0.0, 1.0),
                     np.where(t > 1.0, np.clip((b - c) / a, 0.0, 1.0), s))
    t = np.clip(t, 0.0, 1.0)
    diff = (p0 + s[..., None] * d1) - (q0 + t[..., None] * d2)
    return np.linalg.norm(diff, axis=-1)


def _pairs() -> tuple[np.ndarray, np.ndarray]:
    # segments 0-5 cranks, 6-11 upper links; crank i and link i share the elbow joint
    i, j = np.triu_indices(12, k=1)
    keep = ~((j - i == 6) & (i < 6))
    return i[keep], j[keep]


_PAIR_I, _PAIR_J = _pairs()


def link_figures(bases: np.ndarray, tips: np.ndarray, joints: np.ndarray, rot: np.ndarray,
                 socket: np.ndarray, rod_length) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(elbow (N, 6), cone (N, 6), clearance (N,))`` of six cranks (``bases`` ``(6, 3)``
    to ``tips`` ``(N, 6, 3)``) and upper links (``tips`` to ``joints``), world frame, at
    platform rotations ``rot`` ``(N, 3, 3)``: the elbow angle between crank and link, the
    link's angle (platform axes, divided by ``rod_length``, one or ``(6,)``) from the
    ``socket`` axis ``(6, 3)``, and the smallest distance between two segments that share no
    joint."""
    crank = tips - bases[None]
    link = joints - tips
    cosang = np.einsum("nki,nki->nk", crank, link) / (
        np.linalg.norm(crank, axis=-1) * np.linalg.norm(link, axis=-1)
    )
    elbow = np.arccos(np.clip(cosang, -1, 1))
    # ball joint cone: upper link in platform axes against the socket axis
    link_pf = np.einsum("nji,nkj->nki", rot, link) / np.asarray(rod_length, dtype=float)[..., None]
    cone = np.arccos(np.clip(np.einsum("nki,ki->nk", link_pf, socket), -1, 1))
    segs0 = np.concatenate([np.broadcast_to(bases, crank.shape), tips], 1)
    segs1 = np.concatenate([tips, joints], 1)
    dist = segment_distances(
        segs0[:, _PAIR_I], segs1[:, _PAIR_I], segs0[:, _PAIR_J], segs1[:, _PAIR_J]
    )
    return elbow, cone, dist.min(axis=1)


def _score_path(
    geometry: Geometry, name: str, poses: np.ndarray, limits: DesignLimits, socket: np.ndarray
) -> PathScore:
    sol = solve_legs(geometry, poses)
    ratio = sol.reach_ratio
    nan = float("nan")
    if not sol.reachable.all():
        return PathScore(name, len(poses), False, float(ratio.max()),
                         tuple(ratio.max(axis=0)), np.inf, 0, nan, nan, nan, nan, nan,
                         (nan, nan), (nan, nan))
    cond, det = platform_conditioning(geometry, poses, sol, limits.length_scale)
    sign = np.sign(det)
    changes = int(np.count_nonzero(np.diff(sign)))
    elbow, cone, dist = link_figures(geometry.base_points, sol.crank_tips, sol.joints_world,
                                     euler_to_rotation(poses[:, 3:]), socket,
                                     geometry.upper_link_length)
    return PathScore(
        name=name,
        samples=len(poses),
        reachable=True,
        max_reach_ratio=float(ratio.max()),
        max_reach_ratio_per_leg=tuple(float(x) for x in ratio.max(axis=0)),
        max_condition=float(cond.max()),
        det_sign_changes=changes,
        max_universal_angle=float(np.abs(sol.gamma).max()),
        min_elbow_angle=float(elbow.min()),
        max_elbow_angle=float(elbow.max()),
        max_spherical_angle=float(cone.max()),
        min_clearance=float(dist.min()),
        alpha_range=(float(sol.alpha.min()), float(sol.alpha.max())),
        beta_range=(float(sol.beta.min()), float(sol.beta.max())),
    )


def socket_axes(geometry: Geometry, poses: np.ndarray | None = None) -> np.ndarray:
    """``(6, 3)`` ball-socket axes in the platform frame.

    Each socket is mounted along the mean direction (platform axes) of its upper link over
    ``poses`` (default: the three studies, 121 samples each), which centres the cone the ball
    joint must allow. Falls back to straight down when no pose is reachable.
    """
    poses = np.vstack(list(study_paths(121, sag=0.0).values())) if poses is None else poses
    poses = check_poses(poses)
    sol = solve_legs(geometry, poses)
    ok = sol.reachable
    if not ok.any():
        return np.tile([0.0, 0.0, -1.0], (6, 1))
    link = (sol.joints_world - sol.crank_tips)[ok] / geometry.upper_link_length
    rot = euler_to_rotation(poses[ok, 3:])
    mean = np.einsum("nji,nkj->ki", rot, link)
    return mean / np.linalg.norm(mean, axis=-1, keepdims=True)


def score_geometry(
    geometry: Geometry,
    paths: Mapping[str, np.ndarray] | None = None,
    limits: DesignLimits | None = None,
) -> DesignReport:
    """Score ``geometry`` on ``paths`` (default :func:`study_paths`)."""
    paths = study_paths() if paths is None else paths
    limits = DesignLimits() if limits is None else limits
    socket = socket_axes(geometry)
    scores = tuple(
        _score_path(geometry, name, check_poses(poses), limits, socket)
        for name, poses in paths.items()
    )
    return DesignReport(geometry, limits, scores)


# ---- search ---------------------------------------------------------------------------

#: Design variables of the search and their bounds (SI units, rad).
SEARCH_BOUNDS: dict[str, tuple[float, float]] = {
    "base_radius": (0.05, 0.30),
    "base_half_angle": (np.deg2rad(3.0), np.deg2rad(57.0)),
    "platform_radius": (0.05, 0.25),
    "platform_half_angle": (np.deg2rad(3.0), np.deg2rad(57.0)),
    "platform_rotation": (np.deg2rad(-40.0), np.deg2rad(40.0)),
    "motor_yaw": (np.deg2rad(-60.0), np.deg2rad(60.0)),
    "motor_tilt": (np.deg2rad(-30.0), np.deg2rad(30.0)),
    "joint_depth": (0.0, 0.35),
    "base_height": (-0.2, 0.3),
}


def path_penalty(p: PathScore, lim: DesignLimits, penalty: float = 0.0) -> float:
    """``penalty`` plus the sum of a reachable path's violations of ``lim``, each normalised
    by a scale of its own (0.05 of reach ratio, a decade of condition, one sign change,
    0.1 rad of angle, 0.01 m of clearance); nothing added when it passes."""
    penalty += max(0.0, p.max_reach_ratio - lim.max_reach_ratio) / 0.05
    penalty += max(0.0, np.log10(p.max_condition / lim.max_condition))
    penalty += p.det_sign_changes
    penalty += max(0.0, p.max_universal_angle - lim.max_universal_angle) / 0.1
    penalty += max(0.0, lim.min_elbow_angle - p.min_elbow_angle) / 0.1
    penalty += max(0.0, p.max_elbow_angle - (np.pi - lim.min_elbow_angle)) / 0.1
    penalty += max(0.0, p.max_spherical_angle - lim.max_spherical_angle) / 0.1
    penalty += max(0.0, lim.min_clearance - p.min_clearance) / 0.01
    return float(penalty)


def _objective(report: DesignReport) -> float:
    """Smaller is better. Every limit is a hard constraint (a penalty of 1000 per unit of
    normalised violation); among feasible geometries the worst reach ratio counts most, then
    the worst log-condition number and the ball-joint cone."""
    lim = report.limits
    penalty, worst_reach, worst_cond, worst_cone = 0.0, 0.0, 1.0, 0.0
    for p in report.paths:
        if not p.reachable:  # worse than any violation of a reachable geometry
            penalty += 100.0 + 10.0 * (p.max_reach_ratio - 1.0)
            continue
        worst_reach = max(worst_reach, p.max_reach_ratio)
        worst_cond = max(worst_cond, p.max_condition)
        worst_cone = max(worst_cone, p.max_spherical_angle)
        penalty = path_penalty(p, lim, penalty)
    return float(1000.0 * penalty + worst_reach + 0.1 * np.log10(worst_cond) + 0.1 * worst_cone)


def search_geometry(
    start: Geometry | None = None,
    elbow: int = 1,
    samples: int = 121,
    seed: int = 0,
    maxiter: int = 60,
    workers: int = 1,
    limits: DesignLimits | None = None,
    sag: float = 0.04,
    sagged: tuple[str, ...] = ("step",),
) -> tuple[Geometry, DesignReport]:
    """Differential-evolution search over :data:`SEARCH_BOUNDS` for one elbow branch.

    Scores on ``samples`` poses per path during the search; the returned report re-scores the
    winner on the dense default paths (801 poses each).
    """
    from scipy.optimize import differential_evolution

    start = Geometry() if start is None else start
    start = dataclasses.replace(start, elbow=elbow)
    limits = DesignLimits() if limits is None else limits
    paths = study_paths(samples, sag, sagged)
    names = list(SEARCH_BOUNDS)

    def make(x: np.ndarray) -> Geometry:
        return dataclasses.replace(start, **dict(zip(names, map(float, x), strict=True)))

    def cost(x: np.ndarray) -> float:
        return _objective(score_geometry(make(x), paths, limits))

    res = differential_evolution(
        cost, list(SEARCH_BOUNDS.values()), seed=seed, maxiter=maxiter, popsize=20,
        tol=1e-8, polish=True, workers=workers,
        updating="deferred" if workers != 1 else "immediate",
    )
    best = make(res.x)
    return best, score_geometry(best, study_paths(801, sag, sagged), limits=limits)
