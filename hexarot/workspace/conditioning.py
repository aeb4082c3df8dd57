"""Conditioning maps, the parallel-singularity surface's trace and conditioning along paths
(the paper's studies; see :mod:`hexarot.workspace`)."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from .. import rus6
from ..errors import InvalidInputError
from ..geometry import euler_to_rotation
from .admissible import (
    LENGTH_SCALE,
    STUDY_SCALINGS,
    _condition,
    _reference_det,
    admissibility,
    jacobians,
    machine_scale,
)
from .orientation import _finite, rotation_to_pose_angles
from .volume import _orientation, position_bounds


# ---- conditioning maps and the parallel-singularity surface ----------------------------------
def det_ratio(jx: np.ndarray, length_scale: float = LENGTH_SCALE) -> np.ndarray:
    """``(N,)`` ``det J_x`` over the product of its row norms (Hadamard's bound), the angular
    columns divided by ``length_scale``: in ``[-1, 1]``, 0 exactly on the parallel-singularity
    surface (the six rod lines ``[n, r x n]`` linearly dependent), +-1 when they are mutually
    orthogonal; dimensionless and unchanged by the rods' lengths."""
    j = np.array(jx, dtype=float)
    j[..., 3:] /= length_scale
    return np.linalg.det(j) / np.maximum(np.prod(np.linalg.norm(j, axis=-1), axis=-1), 1e-300)


def _det_and_reach(desc, poses, length_scale):
    sol = rus6.inverse_kinematics(desc, poses, check=False)
    return det_ratio(jacobians(desc, poses, sol)[0], length_scale), sol.reachable


def _refine_zero(desc, a: np.ndarray, b: np.ndarray, length_scale: float, iterations: int = 45
                 ) -> tuple[np.ndarray, np.ndarray]:
    """Bisect ``det J_x`` on the segments ``a[k] -> b[k]`` (poses, linear in the pose
    coordinates) whose ends have opposite signs: ``(lam (k,), valid (k,))``, ``lam`` the
    fraction of the way to ``b`` (bracket ``2^-iterations`` wide); ``valid`` False where a
    midpoint left reach (the sign change is then the reach boundary's, not a singularity)."""
    lo = np.zeros(a.shape[0])
    hi = np.ones(a.shape[0])
    sa = np.sign(_det_and_reach(desc, a, length_scale)[0])
    valid = np.ones(a.shape[0], dtype=bool)
    for _ in range(iterations):
        mid = 0.5 * (lo + hi)
        d, reach = _det_and_reach(desc, a + mid[:, None] * (b - a), length_scale)
        valid &= reach
        same = np.sign(d) == sa
        lo = np.where(same, mid, lo)
        hi = np.where(same, hi, mid)
    return 0.5 * (lo + hi), valid


@dataclass(frozen=True)
class ConditioningMap:
    """Conditioning over a plane of pose space: the poses ``origin + s u + t v`` on the grid
    ``s`` (ns,) x ``t`` (nt,); ``(nt, ns)`` arrays ``condition`` (inf where singular or out
    of reach), ``det_ratio`` (:func:`det_ratio`; only meaningful where ``reachable``),
    ``reachable`` (every leg within reach), ``ok`` (admissible). ``singular`` ``(k, 2)``
    ``(s, t)`` points of ``det J_x = 0``: on every grid edge whose reachable ends have opposite
    signs, bisected to ``2^-45`` of the edge -- the parallel-singularity surface's trace.
    ``labels`` name ``s`` and ``t`` (with units)."""

    origin: tuple[float, ...]
    u: tuple[float, ...]
    v: tuple[float, ...]
    s: np.ndarray
    t: np.ndarray
    labels: tuple[str, str]
    max_condition: float
    condition: np.ndarray
    det_ratio: np.ndarray
    reachable: np.ndarray
    ok: np.ndarray
    singular: np.ndarray

    def poses(self, s, t) -> np.ndarray:
        """``(N, 6)`` poses at plane coordinates ``s``, ``t`` (arrays of one shape)."""
        s, t = np.broadcast_arrays(np.ravel(s), np.ravel(t))
        return (np.array(self.origin)[None] + s[:, None] * np.array(self.u)[None]
                + t[:, None] * np.array(self.v)[None])

    def project(self, poses, length_scale: float = LENGTH_SCALE
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(s, t, off)`` of poses: the plane's nearest point, angles weighted by
        ``length_scale`` m/rad, and the distance off the plane in that metric (m)."""
        p = rus6._poses(poses) - np.array(self.origin)[None]
        w = np.array([1.0, 1.0, 1.0, length_scale, length_scale, length_scale])
        a = np.column_stack([np.array(self.u) * w, np.array(self.v) * w])
        st, *_ = np.linalg.lstsq(a, (p * w).T, rcond=None)
        off = np.linalg.norm((p * w).T - a @ st, axis=0)
        return st[0], st[1], off

    def to_dict(self) -> dict:
        fin = self.reachable & np.isfinite(self.condition)
        lc = np.log10(self.condition[fin]) if fin.any() else np.array([np.inf])
        return {"origin": list(self.origin), "u": list(self.u), "v": list(self.v),
                "labels": list(self.labels),
                "s": [float(self.s[0]), float(self.s[-1]), int(self.s.size)],
                "t": [float(self.t[0]), float(self.t[-1]), int(self.t.size)],
                "max_condition": _finite(self.max_condition),
                "admissible_fraction": float(self.ok.mean()),
                "reachable_fraction": float(self.reachable.mean()),
                "log10_condition_range": [_finite(float(lc.min())), _finite(float(lc.max()))],
                "singular_points": int(self.singular.shape[0]),
                "singular": [[float(a), float(b)] for a, b in self.singular]}


def conditioning_map(desc: rus6.Rus6Description, origin, u, v, s_range=(-1.0, 1.0),
                     t_range=(-1.0, 1.0), grid=(121, 121), labels=("s", "t"),
                     max_condition: float = 1e3, length_scale: float = LENGTH_SCALE
                     ) -> ConditioningMap:
    """The :class:`ConditioningMap` of the plane ``origin + s u + t v`` (6-vectors, pose
    coordinates) over ``s_range`` x ``t_range`` on ``grid`` ``(ns, nt)`` points."""
    o, uu, vv = (rus6._poses(a)[0] for a in (origin, u, v))
    ns, nt = (int(g) for g in grid)
    if ns < 2 or nt < 2:
        raise InvalidInputError(f"grid needs >= 2 points per axis, got {grid!r}")
    if np.linalg.matrix_rank(np.stack([uu, vv])) < 2:
        raise InvalidInputError(f"u {uu.tolist()} and v {vv.tolist()} must span a plane")
    if not (s_range[1] > s_range[0] and t_range[1] > t_range[0]):
        raise InvalidInputError(f"s_range {s_range!r} and t_range {t_range!r} must be "
                                "(low, high) with low < high")
    if not max_condition > 1.0:
        raise InvalidInputError(f"max_condition must be > 1, got {max_condition!r}")
    s = np.linspace(s_range[0], s_range[1], ns)
    t = np.linspace(t_range[0], t_range[1], nt)
    gs, gt = np.meshgrid(s, t)
    poses = o[None] + gs.ravel()[:, None] * uu[None] + gt.ravel()[:, None] * vv[None]
    adm = admissibility(desc, poses, max_condition, length_scale)
    ratio, reach = _det_and_reach(desc, poses, length_scale)
    ratio, reach = ratio.reshape(nt, ns), reach.reshape(nt, ns)
    pts = []
    for ax in (0, 1):  # edges along t, then along s
        sl_a = (slice(None, -1), slice(None)) if ax == 0 else (slice(None), slice(None, -1))
        sl_b = (slice(1, None), slice(None)) if ax == 0 else (slice(None), slice(1, None))
        cross = (reach[sl_a] & reach[sl_b]
                 & (np.sign(ratio[sl_a]) * np.sign(ratio[sl_b]) < 0))
        ia, ja = np.nonzero(cross)
        if ia.size == 0:
            continue
        ib, jb = (ia + 1, ja) if ax == 0 else (ia, ja + 1)
        a = np.column_stack([s[ja], t[ia]])
        b = np.column_stack([s[jb], t[ib]])
        lam, ok = _refine_zero(desc, o + a[:, :1] * uu + a[:, 1:] * vv,
                               o + b[:, :1] * uu + b[:, 1:] * vv, length_scale)
        pts.append((a + lam[:, None] * (b - a))[ok])
    sing = np.concatenate(pts) if pts else np.zeros((0, 2))
    return ConditioningMap(tuple(map(float, o)), tuple(map(float, uu)), tuple(map(float, vv)),
                           s, t, (str(labels[0]), str(labels[1])), float(max_condition),
                           adm.condition.reshape(nt, ns), ratio, reach, adm.ok.reshape(nt, ns),
                           sing)


def xy_conditioning_map(desc: rus6.Rus6Description, z: float | None = None, orientation=None,
                        bounds=None, grid=(121, 121), max_condition: float = 1e3,
                        length_scale: float = LENGTH_SCALE) -> ConditioningMap:
    """Constant-orientation x-y plane at height ``z`` (default the reference's) and
    ``orientation`` (default the reference's) over ``bounds`` ``((x0, x1), (y0, y1))`` m
    (default :func:`position_bounds`'s); ``s`` = x, ``t`` = y (m)."""
    o = _orientation(desc, orientation)
    z = float(desc.reference_pose[2] if z is None else z)
    box = position_bounds(desc)[:2] if bounds is None else np.asarray(bounds, dtype=float)
    return conditioning_map(desc, [0.0, 0.0, z, *o], np.eye(6)[0], np.eye(6)[1], box[0],
                            box[1], grid, ("x (m)", "y (m)"), max_condition, length_scale)


def path_plane_map(desc: rus6.Rus6Description, start, end, normal=(0, 0, 1, 0, 0, 0),
                   s_range=(-0.25, 1.25), t_range=(-0.15, 0.15), grid=(121, 121),
                   max_condition: float = 1e3, length_scale: float = LENGTH_SCALE
                   ) -> ConditioningMap:
    """The plane holding the straight path ``start -> end`` (poses) and the direction
    ``normal`` (default z, m): ``s`` the fraction of the path, ``t`` the offset along
    ``normal`` (so the same path shifted along ``normal``, e.g. a sag in z, lies in it too)."""
    a, b = rus6._poses(start)[0], rus6._poses(end)[0]
    return conditioning_map(desc, a, b - a, normal, s_range, t_range, grid,
                            ("fraction of the path", "offset along the normal (m, rad)"),
                            max_condition, length_scale)


@dataclass(frozen=True)
class Crossing:
    """A change of sign of ``det J_x`` between samples ``index`` and ``index + 1``, located by
    bisection on the straight segment between them: its ``parameter`` and ``pose``."""

    index: int
    parameter: float
    pose: tuple[float, ...]


_EXIT_TEXT = {"reach": "out of reach", "motor_limit": "beyond its motor limits",
              "ball_cone": "past its ball-joint cone"}


@dataclass(frozen=True)
class PathExit:
    """Where a path first leaves the workspace: sample ``index`` (at ``parameter``), the
    ``reason`` ("reach", "motor_limit", "ball_cone": the first that fails there, in that
    order, as :data:`REASONS`) and the ``leg`` (1-6) furthest past that limit, by ``excess``
    (reach ratio - 1, or rad); ``samples`` of the path are outside in all."""

    index: int
    parameter: float
    reason: str
    leg: int
    excess: float
    samples: int

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)


def _path_exit(sol: rus6.Rus6IK, par: np.ndarray) -> tuple[np.ndarray, PathExit | None]:
    """``(admissible (N,), first exit or None)``: reach, motor limits and ball cones per leg
    (conditioning is not a limit here: the path's figures report it)."""
    tests = sol.limit_tests()
    bad = ~sol.feasible
    if not bad.any():
        return ~bad, None
    i = int(np.argmax(bad))
    reason, b, excess = next(t for t in tests if t[1][i].any())
    leg = int(np.argmax(np.where(b[i], excess[i], -np.inf)))
    return ~bad, PathExit(i, float(par[i]), reason, leg + 1, float(excess[i, leg]),
                          int(bad.sum()))


@dataclass(frozen=True)
class PathConditioning:
    """Conditioning along a sampled path (``(N,)`` arrays): ``parameter`` (``parameter_name``:
    time s, path fraction, or sample index), ``condition`` (inf out of reach or singular),
    ``det_jx``, ``det_ratio`` (:func:`det_ratio`), ``distance`` (m: first-order distance to
    ``det J_x = 0``, ``|det| / |grad det|`` over the six twist directions, rotation weighted
    by ``length_scale`` m/rad; inf out of reach), ``reach_ratio`` (worst leg), ``reachable``.
    ``reference_sign`` is det J_x's sign at the description's reference pose (its assembly
    mode), ``crossings`` every sign change between reachable samples. A double crossing
    between two samples is invisible to signs: ``distance`` and ``det_ratio`` dipping to the
    sampling scale warn of one. ``admissible`` ``(N,)``: every leg in reach, inside its motor
    limits and ball cone; ``exit`` where the path first leaves that workspace (None: never).
    det J_x is evaluated only where ``reachable``: ``fully_evaluated`` says it was on every
    sample."""

    parameter_name: str
    parameter: np.ndarray
    condition: np.ndarray
    det_jx: np.ndarray
    det_ratio: np.ndarray
    distance: np.ndarray
    reach_ratio: np.ndarray
    reachable: np.ndarray
    reference_sign: int
    crossings: tuple[Crossing, ...]
    admissible: np.ndarray
    exit: PathExit | None

    @property
    def first_crossing(self) -> Crossing | None:
        return self.crossings[0] if self.crossings else None

    @property
    def fully_evaluated(self) -> bool:
        return bool(self.reachable.all())

    def describe(self) -> str:
        """One line: where the path leaves the workspace (leg and reason), det J_x's sign
        changes -- "no sign change" only when every sample was evaluated --, and the
        closest approach to ``det J_x = 0``."""
        n, pname = int(self.parameter.size), self.parameter_name
        parts = []
        e = self.exit
        if e is not None:
            by = (f"reach ratio {1.0 + e.excess:.4g}" if e.reason == "reach" else
                  f"by {e.excess:.4g} rad")
            parts.append(f"out of the workspace from {pname} {e.parameter:.4f} (sample "
                         f"{e.index} of {n}): leg {e.leg} {_EXIT_TEXT[e.reason]} ({by}); "
                         f"{e.samples} of {n} samples outside")
        inside = int(self.reachable.sum())
        if self.crossings:
            parts.append(f"det J_x changes sign at {pname} {self.crossings[0].parameter:.4f}")
        elif inside == n:
            parts.append("no sign change of det J_x")
        elif inside == 0:
            parts.append("det J_x not evaluated (no sample in reach)")
        else:
            parts.append(f"det J_x keeps its sign on the {inside} of {n} samples in reach "
                         "(not evaluated on the others)")
        c = self.to_dict().get("closest_approach")
        near = ("" if c is None else f"; closest to det J_x = 0 at {pname} "
                f"{c['parameter']:.3f}: ~{c['distance_m'] * 1e3:.1f} mm, condition "
                f"{c['condition']:.1f}")
        return "; ".join(parts) + near

    def _at(self, i: int) -> dict:
        return {"index": i, "parameter": float(self.parameter[i]),
                "condition": _finite(float(self.condition[i])),
                "det_ratio": float(self.det_ratio[i]),
                "distance_m": _finite(float(self.distance[i])),
                "reach_ratio": float(self.reach_ratio[i])}

    def to_dict(self, arrays: bool = False) -> dict:
        reach = np.flatnonzero(self.reachable)
        out_of_reach = np.flatnonzero(~self.reachable)
        d = {"parameter_name": self.parameter_name, "samples": int(self.parameter.size),
             "reference_sign": self.reference_sign,
             "start_sign": int(np.sign(self.det_jx[0])),
             "crossings": [{"index": c.index, "parameter": c.parameter, "pose": list(c.pose)}
                           for c in self.crossings],
             "first_unreachable": (None if out_of_reach.size == 0
                                   else self._at(int(out_of_reach[0]))),
             "fully_evaluated": self.fully_evaluated,
             "first_outside": None if self.exit is None else self.exit.to_dict(),
             "samples_outside": int(np.count_nonzero(~self.admissible))}
        if reach.size:
            d["max_condition"] = self._at(int(reach[np.argmax(self.condition[reach])]))
            d["min_abs_det_ratio"] = self._at(int(reach[np.argmin(np.abs(
                self.det_ratio[reach]))]))
            d["closest_approach"] = self._at(int(reach[np.argmin(self.distance[reach])]))
        if arrays:
            d["arrays"] = {k: [_finite(float(v)) for v in getattr(self, k)]
                           for k in ("parameter", "condition", "det_jx", "det_ratio",
                                     "distance", "reach_ratio")}
        return d


#: central-difference step (m, rad) of det J_x's gradient: truncation ~ h^2, round-off
#: ~ 1e-16 / h relative, both ~1e-10 of the gradient
_GRAD_STEP = 1e-6


def _det_gradient(desc, poses: np.ndarray, length_scale: float) -> np.ndarray:
    """``(N, 6)`` gradient of det J_x over twists ``[dx; L domega]`` (world-frame rotations
    about the task origin), by central differences."""
    rot = euler_to_rotation(poses[:, 3:])
    g = np.zeros((poses.shape[0], 6))
    for k in range(6):
        pp = []
        for sgn in (1.0, -1.0):
            q = poses.copy()
            if k < 3:
                q[:, k] += sgn * _GRAD_STEP
            else:
                ang = np.zeros(3)
                ang[k - 3] = sgn * _GRAD_STEP / length_scale
                # a small world-frame turn about axis k: Rx / Ry / Rz of the angle
                q[:, 3:] = rotation_to_pose_angles(euler_to_rotation(ang) @ rot)
            pp.append(q)
        both = np.concatenate(pp)
        det = np.linalg.det(jacobians(desc, both)[0])
        g[:, k] = (det[:poses.shape[0]] - det[poses.shape[0]:]) / (2 * _GRAD_STEP)
    return g


def path_conditioning(desc: rus6.Rus6Description, poses, parameter=None,
                      parameter_name: str | None = None,
                      length_scale: float = LENGTH_SCALE) -> PathConditioning:
    """Condition number, det J_x, its sign changes and the closest approach to ``det J_x =
    0`` along ``(N, 6)`` sampled poses (:class:`PathConditioning`). ``parameter`` ``(N,)``
    (e.g. time; default the sample index) locates the crossings, interpolated linearly."""
    p = rus6._poses(poses)
    n = p.shape[0]
    if parameter is None:
        par, name = np.arange(n, dtype=float), parameter_name or "index"
    else:
        par = np.asarray(parameter, dtype=float)
        name = parameter_name or "parameter"
        if par.shape != (n,) or not np.all(np.isfinite(par)):
            raise InvalidInputError(f"parameter must be {n} finite values (one per pose), got "
                                    f"shape {par.shape}")
    sol = rus6.inverse_kinematics(desc, p, check=False)
    jx, jq = jacobians(desc, p, sol)
    cond, det, _ = _condition(jx, jq, length_scale)
    reach = sol.reachable
    cond = np.where(reach, cond, np.inf)
    ratio = det_ratio(jx, length_scale)
    grad = _det_gradient(desc, p, length_scale)
    gn = np.linalg.norm(grad, axis=1)
    dist = np.where(reach & (gn > 0), np.abs(det) / np.maximum(gn, 1e-300), np.inf)
    idx = np.flatnonzero(reach[:-1] & reach[1:] & (np.sign(det[:-1]) * np.sign(det[1:]) < 0))
    crossings: list[Crossing] = []
    if idx.size:
        lam, ok = _refine_zero(desc, p[idx], p[idx + 1], length_scale)
        for i, a, good in zip(idx, lam, ok, strict=True):
            if good:
                crossings.append(Crossing(int(i), float(par[i] + a * (par[i + 1] - par[i])),
                                          tuple(float(v) for v in p[i] + a * (p[i + 1] - p[i]))))
    adm, exit_ = _path_exit(sol, par)
    return PathConditioning(name, par, cond, det, ratio, dist, sol.reach_ratio.max(axis=1),
                            reach, int(np.sign(_reference_det(desc, length_scale))),
                            tuple(crossings), adm, exit_)


def _scaling(desc: rus6.Rus6Description, scaling: str) -> float:
    if scaling not in STUDY_SCALINGS:
        raise InvalidInputError(f"scaling {scaling!r} is not known; valid values are "
                                f"{list(STUDY_SCALINGS)}")
    return machine_scale(desc) if scaling == "scaled" else 1.0


def _about(desc: rus6.Rus6Description, k: float):
    """Poses ``(N, 6)`` -> their position offsets from the reference times ``k`` (identity,
    bit for bit, at ``k`` = 1)."""
    ref = np.array(desc.reference_pose[:3])

    def f(q):
        q = np.array(q, dtype=float)
        if k != 1.0:
            q[..., :3] = ref + k * (q[..., :3] - ref)
        return q
    return f


def study_poses(desc: rus6.Rus6Description, samples: int = 801, sag: float = 0.035,
                scaling: str = "scaled") -> dict[str, np.ndarray]:
    """The paper's studies (:func:`hexarot.design.study_paths`, the step also sagged by
    ``sag`` m) on ``desc``: moved by its reference pose minus the paper's start ``[0 0 0.55
    0 0 0]`` (on another machine the studies are taken about its own home) and, ``scaling``
    "scaled" (default), their position offsets from the reference multiplied by
    :func:`machine_scale` -- the circle's radius, heights, the step's travel and the sag;
    angles unchanged, so a machine similar to the paper's follows the similar paths and
    scores the same --; "unscaled": the paper's amplitudes (m) as they are. A scaled sag is
    named by its scaled size. On the paper's machine both are the paper's studies, bit for
    bit."""
    from ..design import study_paths
    from ..trajectories import STEP_START

    k = _scaling(desc, scaling)
    move = _about(desc, k)
    shift = np.array(desc.reference_pose) - STEP_START
    out = {}
    for name, poses in study_paths(samples, sag).items():
        if k != 1.0 and name.startswith("step ("):
            name = f"step (sag {1e3 * sag * k:.1f} mm)"
        out[name] = move(poses + shift)
    return out


def study_conditioning(desc: rus6.Rus6Description | None = None, samples: int = 801,
                       sag: float = 0.035, length_scale: float | None = None,
                       scaling: str = "scaled") -> dict[str, PathConditioning]:
    """:func:`path_conditioning` of the paper's three studies (:func:`study_poses`: circle
    and rotation over 4 s, parameter the time; the step as the straight line, parameter the
    fraction) and the step sagged by ``sag`` m in z (0.035: the sliding-mode law's sag at 60
    kg, :func:`hexarot.studies.sag_estimate`), about the description's reference pose and,
    ``scaling`` "scaled", scaled to the machine (:func:`study_poses`). ``length_scale``
    default :data:`LENGTH_SCALE` times :func:`machine_scale` (the paper's 0.2 m on its
    machine)."""
    desc = rus6.paper_description() if desc is None else desc
    length_scale = LENGTH_SCALE * machine_scale(desc) if length_scale is None else length_scale
    out = {}
    for name, poses in study_poses(desc, samples, sag, scaling).items():
        if name.startswith("step"):
            par, pname = np.linspace(0.0, 1.0, poses.shape[0]), "fraction"
        else:
            par, pname = np.linspace(0.0, 4.0, poses.shape[0]), "time (s)"
        out[name] = path_conditioning(desc, poses, par, pname, length_scale)
    return out


