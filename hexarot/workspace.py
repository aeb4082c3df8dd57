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
"""

from __future__ import annotations

import dataclasses
import functools
import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from . import rus6
from .errors import InvalidInputError
from .geometry import euler_to_rotation

__all__ = [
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

AXES = ("x", "y", "z", "theta", "phi", "psi")
_UNITS = ("m", "m", "m", "rad", "rad", "rad")
#: why an axis stops, in the order a tie is reported
REASONS = ("reach", "motor_limit", "ball_cone", "singularity", "condition", "span")
#: a condition stop with a leg's reach ratio above 1 - SERIAL_BAND is that leg's serial
#: singularity (the condition number grows as 1 / sqrt(1 - ratio): 1e3 at ~1e-5 from 1)
SERIAL_BAND = 1e-3
#: angular rows of the Jacobian are scaled by this length (m) before the condition number
#: (the paper machine's; :func:`machine_scale` times it for another machine)
LENGTH_SCALE = 0.2
#: how the paper's studies are put on a machine (:func:`study_poses`)
STUDY_SCALINGS = ("scaled", "unscaled")
#: a volume's sampling error scale above this share of it is warned of (:func:`format_volume`)
VOLUME_WARNING = 0.2


def _leg_size(desc: rus6.Rus6Description) -> float:
    return float(np.mean(np.add(desc.crank_length, desc.rod_length)))


@functools.lru_cache(maxsize=1)
def _paper_size() -> float:
    return _leg_size(rus6.paper_description())


def machine_scale(desc: rus6.Rus6Description) -> float:
    """The machine's size against the paper's: mean ``crank + rod`` length over the paper
    machine's (0.31 + 0.53 m), both by the same expression, so exactly 1.0 on the paper's
    machine. Lengths that are the paper machine's absolute sizes (:data:`LENGTH_SCALE`, the
    studies' amplitudes, :class:`hexarot.rus6_design.FamilyLimits`' clearance) are multiplied
    by it: a machine geometrically similar to the paper's then gets the same reach ratios,
    condition numbers and verdicts."""
    return _leg_size(desc) / _paper_size()


# ---- Jacobians and admissibility -------------------------------------------------------------
def jacobians(desc: rus6.Rus6Description, poses, sol: rus6.Rus6IK | None = None
              ) -> tuple[np.ndarray, np.ndarray]:
    """``(J_x (N, 6, 6), J_q (N, 6))`` at task poses: ``J_x [v; omega] = diag(J_q) alpha_dot``
    (``v`` the task origin's velocity, ``omega`` world frame; module docstring)."""
    p = np.atleast_2d(np.asarray(poses, dtype=float))
    sol = rus6.inverse_kinematics(desc, p, check=False) if sol is None else sol
    m = desc.motor_matrices
    n = sol.anchors - sol.crank_tips
    r = sol.anchors - p[:, None, :3]
    jx = np.concatenate([n, np.cross(r, n)], axis=-1)
    jq = np.einsum("nki,nki->nk", n, np.cross(m[None, :, :3, 2], sol.crank_tips
                                              - m[None, :, :3, 3]))
    return jx, jq


def _condition(jx: np.ndarray, jq: np.ndarray, length_scale: float,
               threshold: float = np.inf) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(condition, det J_x, serial leg or -1) of J = J_x^-1 diag(J_q), angular rows scaled;
    the serial leg only where the condition reaches ``threshold`` (the SVD's vectors cost)."""
    det = np.linalg.det(jx)
    cond = np.full(det.shape, np.inf)
    leg = np.full(det.shape, -1)
    ok = np.flatnonzero(np.abs(det) > 1e-300)
    if ok.size:
        jac = np.linalg.solve(jx[ok], jq[ok][:, None, :] * np.eye(6)[None])
        jac[:, 3:] *= length_scale
        sv = np.linalg.svd(jac, compute_uv=False)
        c = sv[:, 0] / np.maximum(sv[:, -1], 1e-300)
        cond[ok] = np.where(np.isfinite(c), c, np.inf)
        high = np.flatnonzero(cond[ok] >= threshold)
        if high.size:
            # a serial singularity is one motor moving nothing: the weakest right singular
            # vector is (nearly) that motor alone
            v = np.abs(np.linalg.svd(jac[high])[2][:, -1, :])
            leg[ok[high]] = np.where(v.max(axis=1) > 0.9, v.argmax(axis=1), -1)
    return cond, det, leg


@dataclass(frozen=True)
class Admissibility:
    """Per pose ``(N,)`` unless noted: ``ok`` all tests pass; ``reach_ratio`` the worst leg's;
    ``condition`` (inf where J_x is singular, or not computed: NaN-free); ``det_jx``; and per
    leg ``(N, 6)`` booleans ``reach``, ``motor_limit``, ``ball_cone`` (True = violated),
    ``serial_leg`` the leg (0-5) a high condition number's weakest direction isolates, -1
    none; ``leg_reach`` ``(N, 6)`` every leg's reach ratio."""

    ok: np.ndarray
    reach_ratio: np.ndarray
    condition: np.ndarray
    det_jx: np.ndarray
    reach: np.ndarray
    motor_limit: np.ndarray
    ball_cone: np.ndarray
    serial_leg: np.ndarray
    leg_reach: np.ndarray


def _reference_det(desc: rus6.Rus6Description, length_scale: float) -> float:
    jx, jq = jacobians(desc, np.array(desc.reference_pose))
    return float(np.linalg.det(jx)[0])


def admissibility(desc: rus6.Rus6Description, poses, max_condition: float | None = 1e3,
                  length_scale: float = LENGTH_SCALE, chunk: int = 200_000) -> Admissibility:
    """Check every ``(N, 6)`` task pose (module docstring). ``max_condition`` None: skip the
    Jacobians (reach, limits and cones only; ~5x faster). Works in chunks of ``chunk``
    poses to bound memory."""
    poses = rus6._poses(poses)
    if max_condition is not None and not max_condition > 1.0:
        raise InvalidInputError(f"max_condition must be > 1, got {max_condition!r}")
    cones = np.array([np.inf if leg.ball_cone is None else leg.ball_cone for leg in desc.legs])
    ref_sign = np.sign(_reference_det(desc, length_scale))
    parts = []
    for s in range(0, poses.shape[0], chunk):
        p = poses[s:s + chunk]
        sol = rus6.inverse_kinematics(desc, p, check=False)
        reach = sol.reach_ratio >= 1.0
        lim = sol.headroom < 0.0
        cone = sol.cone_angle > cones
        ok = ~(reach.any(axis=1) | lim.any(axis=1) | cone.any(axis=1))
        if max_condition is None:
            cond = np.full(p.shape[0], np.inf)
            det = np.full(p.shape[0], np.inf)
            leg = np.full(p.shape[0], -1)
        else:
            cond, det, leg = _condition(*jacobians(desc, p, sol), length_scale, max_condition)
            ok &= (cond < max_condition) & (np.sign(det) == ref_sign)
        parts.append((ok, sol.reach_ratio.max(axis=1), cond, det, reach, lim, cone, leg,
                      sol.reach_ratio))
    return Admissibility(*(np.concatenate(a) for a in zip(*parts, strict=True)))


# ---- per-axis ranges --------------------------------------------------------------------------
@dataclass(frozen=True)
class AxisLimit:
    """How far one axis goes in one direction: ``value`` the limit coordinate (m or rad,
    absolute), ``travel`` = ``value - start`` (signed), ``reason`` one of :data:`REASONS`
    ("span": nothing stopped it within the search span), ``leg`` 1-6 or None."""

    axis: str
    direction: int
    value: float
    travel: float
    reason: str
    leg: int | None


@dataclass(frozen=True)
class AxisRanges:
    """Per-axis ranges from ``pose``: ``limits`` 12 :class:`AxisLimit` (axis order
    :data:`AXES`, negative direction first)."""

    pose: tuple[float, ...]
    max_condition: float
    tolerance: float
    limits: tuple[AxisLimit, ...]

    def limit(self, axis: str, direction: int) -> AxisLimit:
        for lim in self.limits:
            if lim.axis == axis and lim.direction == direction:
                return lim
        raise InvalidInputError(f"no limit for axis {axis!r} direction {direction!r}; axes "
                                f"are {list(AXES)}, directions -1 and +1")

    def describe(self) -> str:
        """A text table: per axis, the travel each way (mm or deg) and what stops it."""
        rows = [f"axis ranges from {np.round(self.pose, 6).tolist()} (condition < "
                f"{self.max_condition:g})",
                f"{'axis':<6} {'minus':>12} {'stopped by':<20} {'plus':>12} {'stopped by':<20}"]
        for k, axis in enumerate(AXES):
            cells = []
            for d in (-1, 1):
                lim = self.limit(axis, d)
                scale, unit = (1e3, "mm") if k < 3 else (180.0 / math.pi, "deg")
                why = lim.reason + ("" if lim.leg is None else f" leg {lim.leg}")
                cells.append(f"{lim.travel * scale:>8.2f} {unit:<3} {why:<20}")
            rows.append(f"{axis:<6} " + " ".join(cells))
        return "\n".join(rows)

    def to_dict(self) -> dict:
        return {"pose": list(self.pose), "max_condition": self.max_condition,
                "tolerance": self.tolerance,
                "limits": [{"axis": a.axis, "direction": a.direction, "value": a.value,
                            "travel": a.travel, "reason": a.reason, "leg": a.leg}
                           for a in self.limits]}


def _reason(desc, adm: Admissibility, i: int, ref_sign: float, max_condition: float | None
            ) -> tuple[str, int | None]:
    for name, arr in (("reach", adm.reach), ("motor_limit", adm.motor_limit),
                      ("ball_cone", adm.ball_cone)):
        if arr[i].any():
            return name, int(np.argmax(arr[i])) + 1
    if max_condition is not None and np.sign(adm.det_jx[i]) != ref_sign:
        return "singularity", None
    # a serial singularity: the legs near full reach (several at once on a symmetric
    # machine's axis) -- the nearest is named; else the motor the weakest direction isolates
    if adm.leg_reach[i].max() > 1.0 - SERIAL_BAND:
        return "condition", int(np.argmax(adm.leg_reach[i])) + 1
    leg = int(adm.serial_leg[i])
    return "condition", (leg + 1 if leg >= 0 else None)


def axis_ranges(desc: rus6.Rus6Description, pose=None, max_condition: float | None = 1e3,
                step: tuple[float, float] = (2e-3, 2e-3), span: tuple[float, float] | None = None,
                tolerance: float = 1e-6, length_scale: float = LENGTH_SCALE) -> AxisRanges:
    """How far each of x, y, z, theta, phi, psi goes alone, both ways, from ``pose`` (default
    the reference pose) before the pose stops being admissible (module docstring).

    Coarse samples every ``step`` (m, rad) up to ``span`` (m, rad; default: translation
    ``2 max(l + l')`` -- beyond it no leg reaches --, rotation pi), then bisection of the
    first failing interval to ``tolerance`` (m or rad). The limit's ``value`` is the last
    admissible coordinate found: admissible at ``value``, not at ``value +- tolerance``.
    Raises InvalidInputError if ``pose`` itself is not admissible."""
    p0 = np.array(desc.reference_pose if pose is None else pose, dtype=float)
    p0 = rus6._poses(p0)[0]
    if span is None:
        span = (2.0 * max(a + b for a, b in zip(desc.crank_length, desc.rod_length,
                                               strict=True)), math.pi)
    if not (step[0] > 0 and step[1] > 0 and tolerance > 0 and span[0] > 0 and span[1] > 0):
        raise InvalidInputError(f"step {step}, span {span} and tolerance {tolerance} must be > 0")
    adm0 = admissibility(desc, p0, max_condition, length_scale)
    if not adm0.ok[0]:
        why, leg = _reason(desc, adm0, 0, np.sign(_reference_det(desc, length_scale)),
                           max_condition)
        raise InvalidInputError(f"the start pose {p0.tolist()} is not admissible: {why}"
                                + ("" if leg is None else f" (leg {leg})"))
    ref_sign = np.sign(_reference_det(desc, length_scale))
    limits = []
    for k, axis in enumerate(AXES):
        st, sp = (step[0], span[0]) if k < 3 else (step[1], span[1])
        t = np.arange(1, int(math.ceil(sp / st)) + 1) * st
        t = np.minimum(t, sp)
        for d in (-1, 1):
            poses = np.repeat(p0[None], t.size, axis=0)
            poses[:, k] += d * t
            adm = admissibility(desc, poses, max_condition, length_scale)
            bad = np.flatnonzero(~adm.ok)
            if bad.size == 0:
                limits.append(AxisLimit(axis, d, float(p0[k] + d * sp), float(d * sp), "span",
                                        None))
                continue
            j = int(bad[0])
            lo, hi = (0.0 if j == 0 else float(t[j - 1])), float(t[j])
            while hi - lo > tolerance:  # lo admissible, hi not
                mid = 0.5 * (lo + hi)
                q = p0.copy()
                q[k] += d * mid
                if admissibility(desc, q, max_condition, length_scale).ok[0]:
                    lo = mid
                else:
                    hi = mid
            q = p0.copy()
            q[k] += d * hi
            why, leg = _reason(desc, admissibility(desc, q, max_condition, length_scale), 0,
                               ref_sign, max_condition)
            limits.append(AxisLimit(axis, d, float(p0[k] + d * lo), float(d * lo), why, leg))
    return AxisRanges(tuple(float(x) for x in p0),
                      float("inf") if max_condition is None else float(max_condition),
                      float(tolerance), tuple(limits))


# ---- slices and volume ------------------------------------------------------------------------
@dataclass(frozen=True)
class Slice:
    """A constant-orientation slice at height ``z``: ``x`` (nx,), ``y`` (ny,) grid, and
    ``(ny, nx)`` arrays ``ok``, ``reach_ratio`` (worst leg), ``condition``."""

    z: float
    orientation: tuple[float, float, float]
    x: np.ndarray
    y: np.ndarray
    ok: np.ndarray
    reach_ratio: np.ndarray
    condition: np.ndarray


def _orientation(desc, orientation) -> np.ndarray:
    o = np.array(desc.reference_pose[3:] if orientation is None else orientation, dtype=float)
    if o.shape != (3,) or not np.all(np.isfinite(o)):
        raise InvalidInputError(f"orientation is [theta phi psi] (rad), got {orientation!r}")
    return o


def constant_orientation_slice(desc: rus6.Rus6Description, z: float | None = None,
                               orientation=None, grid=(101, 101),
                               bounds: tuple[tuple[float, float], tuple[float, float]] | None
                               = None, max_condition: float | None = 1e3,
                               length_scale: float = LENGTH_SCALE) -> Slice:
    """Admissible poses on an x-y grid at height ``z`` (default the reference's) and fixed
    ``orientation`` (default the reference's). ``grid`` ``(nx, ny)``; ``bounds`` ``((x0, x1),
    (y0, y1))`` m, default :func:`position_bounds`'s. One vectorised IK over the grid."""
    o = _orientation(desc, orientation)
    z = float(desc.reference_pose[2] if z is None else z)
    box = position_bounds(desc) if bounds is None else np.asarray(bounds, dtype=float)
    nx, ny = (int(g) for g in grid)
    if nx < 2 or ny < 2:
        raise InvalidInputError(f"grid needs >= 2 points per axis, got {grid!r}")
    x = np.linspace(box[0][0], box[0][1], nx)
    y = np.linspace(box[1][0], box[1][1], ny)
    gx, gy = np.meshgrid(x, y)
    poses = np.column_stack([gx.ravel(), gy.ravel(), np.full(gx.size, z),
                             np.broadcast_to(o, (gx.size, 3))])
    adm = admissibility(desc, poses, max_condition, length_scale)
    return Slice(z, tuple(float(v) for v in o), x, y, adm.ok.reshape(ny, nx),
                 adm.reach_ratio.reshape(ny, nx), adm.condition.reshape(ny, nx))


def position_bounds(desc: rus6.Rus6Description) -> np.ndarray:
    """``(3, 2)`` box holding every reachable task origin, at any orientation: the anchor is
    within ``l + l'`` of its motor origin and the task origin within ``|anchor - task|`` of
    it, so each leg confines the origin to a ball; the box is the intersection of theirs."""
    m = desc.motor_matrices
    off = desc.task_matrix[:3, 3]
    rad = (np.array(desc.crank_length) + np.array(desc.rod_length)
           + np.linalg.norm(desc.anchors - off, axis=1))
    lo = (m[:, :3, 3] - rad[:, None]).max(axis=0)
    hi = (m[:, :3, 3] + rad[:, None]).min(axis=0)
    return np.column_stack([lo, hi])


@dataclass(frozen=True)
class Volume:
    """Constant-orientation workspace volume by grid count: ``volume`` = admissible cell
    centres x cell volume (m^3); ``error`` the sampling error's scale: half the cells on
    the boundary (admissible with an inadmissible face neighbour, or the reverse: each
    crossing marks two) times the cell volume -- every cell the boundary cuts may be
    counted wholly in or out. It bounds the error when the grid resolves the boundary
    (no feature thinner than a cell); it shrinks as 1/n. ``fitted``: ``bounds`` is a box
    fitted to the region by a first pass (:func:`workspace_volume`'s ``fit``)."""

    volume: float
    error: float
    cells: int
    boundary_cells: int
    n: tuple[int, int, int]
    bounds: tuple[tuple[float, float], ...]
    orientation: tuple[float, float, float]
    fitted: bool = False

    @property
    def relative_error(self) -> float:
        """``error / volume`` (inf for an empty region)."""
        return self.error / self.volume if self.volume > 0 else math.inf


def workspace_volume(desc: rus6.Rus6Description, orientation=None, bounds=None, n=40,
                     max_condition: float | None = 1e3, length_scale: float = LENGTH_SCALE,
                     connected: bool = True, fit: bool = False) -> Volume:
    """Volume of the admissible task origins at fixed ``orientation`` (default the
    reference's) inside ``bounds`` (``(3, 2)`` m, default :func:`position_bounds`), on a grid
    of ``n`` (or ``(nx, ny, nz)``) cell centres. ``connected``: only the cells face-connected
    to the one holding the reference position (the region the machine can move through
    without leaving the workspace; collisions are not modelled, and e.g. the platform
    passing below its motors is a separate region); no cells if that is outside
    ``bounds``.

    ``fit``: when the counted region spans less than half of ``bounds`` along some axis (a
    small machine, or one its motor limits confine, in its reach box), count again with the
    same ``n`` in the region's bounding box grown by one cell each way (within ``bounds``):
    cells at least twice as fine along that axis, so at least half the error scale, for one
    more pass. Parts of the region thinner than a first-pass cell beyond that box are lost."""
    o = _orientation(desc, orientation)
    box = position_bounds(desc) if bounds is None else np.asarray(bounds, dtype=float)
    if box.shape != (3, 2) or not np.all(box[:, 1] > box[:, 0]):
        raise InvalidInputError(f"bounds must be [[x0, x1], [y0, y1], [z0, z1]] with x0 < x1..."
                                f", got {np.asarray(bounds).tolist()}")
    ns = (int(n),) * 3 if np.ndim(n) == 0 else tuple(int(v) for v in n)
    if len(ns) != 3 or min(ns) < 2:
        raise InvalidInputError(f"n must be >= 2 (or three such), got {n!r}")
    vol = _count_volume(desc, o, box, ns, max_condition, length_scale, connected)
    if not (fit and vol[0].any()):
        return vol[1]
    ok, h = vol[0], (box[:, 1] - box[:, 0]) / np.array(ns)
    idx = np.argwhere(ok)
    lo, hi = idx.min(axis=0), idx.max(axis=0) + 1
    if not np.any(hi - lo < 0.5 * np.array(ns)):
        return vol[1]
    lo, hi = np.maximum(lo - 1, 0), np.minimum(hi + 1, ns)
    fitted = np.column_stack([np.where(lo == 0, box[:, 0], box[:, 0] + lo * h),
                              np.where(hi == np.array(ns), box[:, 1], box[:, 0] + hi * h)])
    return dataclasses.replace(_count_volume(desc, o, fitted, ns, max_condition,
                                             length_scale, connected)[1], fitted=True)


def _count_volume(desc, o, box, ns, max_condition, length_scale, connected
                  ) -> tuple[np.ndarray, Volume]:
    """``(ok cells, Volume)`` of one grid count (:func:`workspace_volume`)."""
    h = (box[:, 1] - box[:, 0]) / np.array(ns)
    axes = [box[i, 0] + (np.arange(ns[i]) + 0.5) * h[i] for i in range(3)]
    g = np.meshgrid(*axes, indexing="ij")
    poses = np.column_stack([g[0].ravel(), g[1].ravel(), g[2].ravel(),
                             np.broadcast_to(o, (g[0].size, 3))])
    ok = admissibility(desc, poses, max_condition, length_scale).ok.reshape(ns)
    if connected:
        from scipy.ndimage import label

        home = np.floor((np.array(desc.reference_pose[:3]) - box[:, 0]) / h).astype(int)
        labels, _ = label(ok)
        inside = np.all((home >= 0) & (home < np.array(ns)))
        ok = (labels == labels[tuple(home)]) & ok if inside else np.zeros(ns, dtype=bool)
    edge = np.zeros(ns, dtype=bool)
    for ax in range(3):
        diff = np.diff(ok, axis=ax)
        sl_a = [slice(None)] * 3
        sl_b = [slice(None)] * 3
        sl_a[ax] = slice(None, -1)
        sl_b[ax] = slice(1, None)
        edge[tuple(sl_a)] |= diff
        edge[tuple(sl_b)] |= diff
    dv = float(np.prod(h))
    cells, nb = int(ok.sum()), int(edge.sum())
    return ok, Volume(cells * dv, 0.5 * nb * dv, cells, nb, ns,
                      tuple(map(tuple, box.tolist())), tuple(float(v) for v in o))


def format_volume(vol: Volume, what: str = "volume") -> str:
    """``what: V unit (sampling error scale E, n^3 grid[, in a box fitted to the region])``,
    in litres from 1 litre, else cm^3 (mm^3 below 1 cm^3); a second line warns when the
    error scale exceeds :data:`VOLUME_WARNING` of the volume."""
    v, e = vol.volume, vol.error
    grid = f"{vol.n[0]}^3" if len(set(vol.n)) == 1 else "x".join(map(str, vol.n))
    if v >= 1e-3:
        text = f"{what}: {v * 1e3:.1f} litres (sampling error scale {e * 1e3:.1f}, {grid} grid"
    else:
        f, unit = (1e6, "cm^3") if v >= 1e-6 else (1e9, "mm^3")
        text = (f"{what}: {v * f:.1f} {unit} (sampling error scale {e * f:.1f} {unit}, {grid} "
                "grid")
    if vol.fitted:
        size = "x".join(f"{d:.0f}" for d in np.ptp(np.array(vol.bounds), axis=1) * 1e3)
        text += f", in a {size} mm box fitted to the region"
    text += ")"
    if vol.relative_error > VOLUME_WARNING:
        rel = ("no admissible cell" if vol.volume == 0 else
               f"the sampling error scale is {100 * vol.relative_error:.0f} % of the volume")
        text += (f"\nwarning: {rel} (over {100 * VOLUME_WARNING:.0f} %): the grid resolves "
                 "this region coarsely; more cells per side (--n) shrink the scale as 1/n")
    return text


# ---- orientation workspace at a point ---------------------------------------------------------
def tilt_torsion_to_rotation(azimuth, tilt, torsion) -> np.ndarray:
    """Rotation(s) ``(..., 3, 3)`` of tilt-and-torsion angles (rad; Bonev & Ryu, "A new approach
    to orientation workspace analysis of 6-DOF parallel manipulators", Mech. Mach. Theory 36
    (2001) 15-28; Bonev, Zlatanov & Gosselin, "Advantages of the modified Euler angles in the
    design and control of PKMs", PKM 2002): ``R = Rz(azimuth) Ry(tilt) Rz(torsion - azimuth)``.

    ``R = T Rz(torsion)`` with ``T`` the turn by ``tilt`` about the horizontal axis
    ``(-sin azimuth, cos azimuth, 0)``: the platform turns by ``torsion`` about its own normal,
    then its normal tilts by ``tilt`` towards ``(cos azimuth, sin azimuth, 0)``."""
    a, t, s = np.broadcast_arrays(*(np.asarray(v, dtype=float) for v in (azimuth, tilt, torsion)))
    z = np.zeros_like(a)
    rz = euler_to_rotation(np.stack([z, z, a], axis=-1))
    ry = euler_to_rotation(np.stack([z, t, z], axis=-1))
    rs = euler_to_rotation(np.stack([z, z, s - a], axis=-1))
    return rz @ ry @ rs


def rotation_to_tilt_torsion(rotation) -> np.ndarray:
    """``(..., 3)`` ``[azimuth, tilt, torsion]`` of rotation(s): tilt in ``[0, pi]``, azimuth
    and torsion in ``(-pi, pi]``; at zero tilt the azimuth is 0 (it is undefined)."""
    r = np.asarray(rotation, dtype=float)
    tilt = np.arccos(np.clip(r[..., 2, 2], -1.0, 1.0))
    flat = np.hypot(r[..., 0, 2], r[..., 1, 2]) < 1e-12
    az = np.where(flat, 0.0, np.arctan2(r[..., 1, 2], r[..., 0, 2]))
    tor = np.where(flat, np.arctan2(r[..., 1, 0], r[..., 0, 0]),
                   az + np.arctan2(r[..., 2, 1], -r[..., 2, 0]))
    tor = np.pi - (np.pi - tor) % (2.0 * np.pi)
    return np.stack([az, tilt, tor], axis=-1)


def rotation_to_pose_angles(rotation) -> np.ndarray:
    """``(..., 3)`` pose angles ``[theta phi psi]`` (``R = Rx Ry Rz``) of rotation(s), ``|phi| <=
    pi/2``; at ``phi = +-pi/2`` (gimbal lock: only ``theta +- psi`` is defined) ``theta = 0``.
    ``euler_to_rotation`` of the result gives the rotation back to round-off everywhere."""
    r = np.asarray(rotation, dtype=float)
    phi = np.arcsin(np.clip(r[..., 0, 2], -1.0, 1.0))
    lock = np.hypot(r[..., 1, 2], r[..., 2, 2]) < 1e-9
    theta = np.where(lock, 0.0, np.arctan2(-r[..., 1, 2], r[..., 2, 2]))
    psi = np.where(lock, np.arctan2(r[..., 1, 0], r[..., 1, 1]),
                   np.arctan2(-r[..., 0, 1], r[..., 0, 0]))
    return np.stack([theta, phi, psi], axis=-1)


def _march(desc, pose_of, n_rays: int, span: float, step: float, tolerance: float,
           max_condition, length_scale: float, block: int = 128):
    """First inadmissible parameter along ``n_rays`` rays ``pose_of(ray (k,), t (k,)) -> (k, 6)``
    that start admissible at ``t = 0``: samples every ``step`` up to ``span`` (blocks of
    ``block`` samples, rays dropped once they fail), then bisection of every first failing
    interval at once to ``tolerance`` -- the same samples and bisection as
    :func:`axis_ranges`. Returns ``(lo (n,), reasons, legs)``: ``lo`` the last admissible
    parameter found (``span`` and reason "span" where nothing failed)."""
    t = np.minimum(np.arange(1, int(math.ceil(span / step)) + 1) * step, span)
    first = np.full(n_rays, -1)
    alive = np.arange(n_rays)
    for b0 in range(0, t.size, block):
        tb = t[b0:b0 + block]
        ok = admissibility(desc, pose_of(np.repeat(alive, tb.size), np.tile(tb, alive.size)),
                           max_condition, length_scale).ok.reshape(alive.size, tb.size)
        hit = ~ok.all(axis=1)
        first[alive[hit]] = b0 + np.argmin(ok[hit], axis=1)
        alive = alive[~hit]
        if alive.size == 0:
            break
    act = np.flatnonzero(first >= 0)
    lo = np.full(n_rays, float(span))
    hi = np.full(n_rays, float(span))
    lo[act] = np.where(first[act] > 0, t[np.maximum(first[act] - 1, 0)], 0.0)
    hi[act] = t[first[act]]
    while True:  # lo admissible, hi not
        w = act[hi[act] - lo[act] > tolerance]
        if w.size == 0:
            break
        mid = 0.5 * (lo[w] + hi[w])
        ok = admissibility(desc, pose_of(w, mid), max_condition, length_scale).ok
        lo[w[ok]] = mid[ok]
        hi[w[~ok]] = mid[~ok]
    reasons: list[str] = ["span"] * n_rays
    legs: list[int | None] = [None] * n_rays
    if act.size:
        adm = admissibility(desc, pose_of(act, hi[act]), max_condition, length_scale)
        ref_sign = np.sign(_reference_det(desc, length_scale))
        for j, ray in enumerate(act):
            reasons[ray], legs[ray] = _reason(desc, adm, j, ref_sign, max_condition)
    return lo, tuple(reasons), tuple(legs)


@dataclass(frozen=True)
class OrientationBox:
    """Admissible orientations at a fixed position in a box of pose angles ``[theta phi psi]``
    (``R = Rx Ry Rz``) about ``center``, ``n`` cell centres per axis.

    ``fraction`` is the admissible share of the cells; ``volume`` that share of
    ``box_volume`` (rad^3, in these angles), ``error`` half the boundary cells' volume (as
    :class:`Volume`). ``so3_fraction``: the admissible orientations' share of all rotations
    under the invariant (Haar) measure, ``cos(phi) dtheta dphi dpsi`` for these angles over
    ``8 pi^2`` -- independent of the angle convention, unlike ``volume`` --, ``so3_error``
    its sampling error scale (half the boundary cells' measure). ``connected``: only the
    cells joined to the centre's were counted. ``ok`` ``n``-shaped,
    indexed ``[theta, phi, psi]``; ``axes`` the three cell-centre arrays."""

    position: tuple[float, float, float]
    center: tuple[float, float, float]
    half_width: tuple[float, float, float]
    n: tuple[int, int, int]
    connected: bool
    fraction: float
    box_volume: float
    volume: float
    error: float
    boundary_cells: int
    so3_fraction: float
    so3_error: float
    ok: np.ndarray
    axes: tuple[np.ndarray, np.ndarray, np.ndarray]

    def to_dict(self) -> dict:
        return {"position": list(self.position), "center": list(self.center),
                "half_width": list(self.half_width), "n": list(self.n),
                "connected": self.connected,
                "fraction": self.fraction, "box_volume_rad3": self.box_volume,
                "volume_rad3": self.volume, "error_rad3": self.error,
                "boundary_cells": self.boundary_cells, "so3_fraction": self.so3_fraction,
                "so3_error": self.so3_error}


def _position(desc, position) -> np.ndarray:
    x = np.array(desc.reference_pose[:3] if position is None else position, dtype=float)
    if x.shape != (3,) or not np.all(np.isfinite(x)):
        raise InvalidInputError(f"position is [x y z] (m), got {position!r}")
    return x


def orientation_box(desc: rus6.Rus6Description, position=None, center=None,
                    half_width=None, n=21, max_condition: float | None = 1e3,
                    length_scale: float = LENGTH_SCALE, connected: bool = True
                    ) -> OrientationBox:
    """Admissible orientations at ``position`` (default the reference's) on an ``n`` (or
    ``(n_theta, n_phi, n_psi)``) cell-centred grid of pose angles ``center +- half_width``
    (``half_width`` default ``(pi, pi/2 - |phi_c|, pi)`` about the reference orientation:
    every orientation once when its phi is 0, so ``so3_fraction`` is the share of all
    orientations the machine takes there). The phi range must stay within +-pi/2 and
    theta's and psi's within +-pi of the centre, so that no orientation is counted twice.
    ``connected``: only the cells face-connected to the one holding ``center`` (the
    orientations reachable by turning without leaving the workspace; the box's faces at
    +-pi are not joined, and collisions are not modelled)."""
    x = _position(desc, position)
    c = _orientation(desc, center)
    if half_width is None:
        half_width = (math.pi, max(math.pi / 2 - abs(float(c[1])), 1e-9), math.pi)
    hw = np.broadcast_to(np.asarray(half_width, dtype=float), (3,)).copy()
    ns = (int(n),) * 3 if np.ndim(n) == 0 else tuple(int(v) for v in n)
    if not (np.all(np.isfinite(hw)) and np.all(hw > 0) and hw[0] <= math.pi
            and hw[2] <= math.pi and abs(c[1]) + hw[1] <= math.pi / 2 + 1e-12):
        raise InvalidInputError(
            f"half_width {hw.tolist()} about {c.tolist()}: each > 0, theta and psi <= pi, and "
            "|phi centre| + phi half-width <= pi/2 (beyond, the angles cover orientations twice)")
    if len(ns) != 3 or min(ns) < 1:
        raise InvalidInputError(f"n must be >= 1 (or three such), got {n!r}")
    h = 2.0 * hw / np.array(ns)
    axes = tuple(c[i] - hw[i] + (np.arange(ns[i]) + 0.5) * h[i] for i in range(3))
    g = np.meshgrid(*axes, indexing="ij")
    poses = np.column_stack([np.broadcast_to(x, (g[0].size, 3)), g[0].ravel(), g[1].ravel(),
                             g[2].ravel()])
    ok = admissibility(desc, poses, max_condition, length_scale).ok.reshape(ns)
    if connected:
        from scipy.ndimage import label

        home = tuple(min(int((c[i] - axes[i][0]) / h[i] + 0.5), ns[i] - 1) for i in range(3))
        labels, _ = label(ok)
        ok = (labels == labels[home]) & ok
    edge = np.zeros(ns, dtype=bool)
    for ax in range(3):
        if ns[ax] < 2:
            continue
        diff = np.diff(ok, axis=ax)
        a = [slice(None)] * 3
        b = [slice(None)] * 3
        a[ax], b[ax] = slice(None, -1), slice(1, None)
        edge[tuple(a)] |= diff
        edge[tuple(b)] |= diff
    cell = float(np.prod(h))
    # the invariant measure of a cell, exactly: h_theta h_psi (sin phi_hi - sin phi_lo)
    w_phi = np.sin(axes[1] + h[1] / 2) - np.sin(axes[1] - h[1] / 2)
    so3 = 8.0 * math.pi**2
    haar = float((ok.sum(axis=(0, 2)) * w_phi).sum() * h[0] * h[2]) / so3
    haar_err = 0.5 * float((edge.sum(axis=(0, 2)) * w_phi).sum() * h[0] * h[2]) / so3
    box = float(np.prod(2.0 * hw))
    frac = float(ok.mean())
    return OrientationBox(tuple(float(v) for v in x), tuple(float(v) for v in c),
                          tuple(float(v) for v in hw), ns, bool(connected), frac, box,
                          frac * box, 0.5 * int(edge.sum()) * cell, int(edge.sum()), haar,
                          haar_err, ok, axes)


@dataclass(frozen=True)
class OrientationWorkspace:
    """Orientations admissible at a fixed ``position``, in tilt-and-torsion angles
    (:func:`tilt_torsion_to_rotation`) about the orientation ``R0`` (pose angles
    ``orientation``): ``R = R0 Rz(az) Ry(tilt) Rz(torsion - az)``.

    ``max_tilt[i]`` (rad) is how far the platform tilts towards ``azimuth[i]`` at torsion
    ``torsion`` before the pose stops being admissible, stopped by ``tilt_reason[i]`` (one of
    :data:`REASONS`) at leg ``tilt_leg[i]`` (1-6 or None); ``torsion_limits`` the two
    :class:`AxisLimit` (axis "torsion", ``travel`` signed, ``value`` absolute pose angle psi)
    of torsion alone at zero tilt; ``box`` an :class:`OrientationBox` (or None)."""

    position: tuple[float, float, float]
    orientation: tuple[float, float, float]
    torsion: float
    max_condition: float
    tolerance: float
    azimuth: np.ndarray
    max_tilt: np.ndarray
    tilt_reason: tuple[str, ...]
    tilt_leg: tuple[int | None, ...]
    torsion_limits: tuple[AxisLimit, AxisLimit]
    box: OrientationBox | None

    @property
    def min_tilt(self) -> tuple[float, float]:
        """``(tilt, azimuth)``: the tilt reachable towards every sampled azimuth, and where
        it is least."""
        i = int(np.argmin(self.max_tilt))
        return float(self.max_tilt[i]), float(self.azimuth[i])

    def describe(self) -> str:
        deg = 180.0 / math.pi
        t, a = self.min_tilt
        i = int(np.argmax(self.max_tilt))
        lo, hi = self.torsion_limits
        why = {r: self.tilt_reason.count(r) for r in dict.fromkeys(self.tilt_reason)}
        rows = [f"orientation workspace at {np.round(self.position, 6).tolist()} m "
                f"(condition < {self.max_condition:g}), tilt-and-torsion angles:",
                f"  max tilt at torsion {self.torsion * deg:.1f} deg: {t * deg:.2f} deg in every "
                f"direction (least towards azimuth {a * deg:.0f} deg), up to "
                f"{self.max_tilt[i] * deg:.2f} deg towards {self.azimuth[i] * deg:.0f} deg; "
                f"stopped by {', '.join(f'{k} x{v}' for k, v in why.items())}",
                f"  torsion at zero tilt: {lo.travel * deg:.2f} deg ({lo.reason}"
                + ("" if lo.leg is None else f" leg {lo.leg}") + f") to +{hi.travel * deg:.2f} "
                f"deg ({hi.reason}" + ("" if hi.leg is None else f" leg {hi.leg}") + ")"]
        if self.box is not None:
            b = self.box
            hw = np.round(np.array(b.half_width) * deg, 1).tolist()
            rows.append(f"  box of pose angles +-{hw} deg: {100 * b.fraction:.1f} % admissible "
                        f"({b.volume:.4f} rad^3 of "
                        f"{b.box_volume:.4f}), {100 * b.so3_fraction:.2f} % of all orientations")
        return "\n".join(rows)

    def to_dict(self) -> dict:
        t, a = self.min_tilt
        return {"position": list(self.position), "orientation": list(self.orientation),
                "convention": "tilt-and-torsion, R = R0 Rz(azimuth) Ry(tilt) Rz(torsion - "
                              "azimuth) (Bonev & Ryu 2001)",
                "torsion": self.torsion, "max_condition": _finite(self.max_condition),
                "tolerance": self.tolerance,
                "min_max_tilt": {"tilt": t, "azimuth": a},
                "tilt": [{"azimuth": float(az), "max_tilt": float(mt), "reason": r, "leg": g}
                         for az, mt, r, g in zip(self.azimuth, self.max_tilt, self.tilt_reason,
                                                 self.tilt_leg, strict=True)],
                "torsion_limits": [{"direction": lim.direction, "value": lim.value,
                                    "travel": lim.travel, "reason": lim.reason, "leg": lim.leg}
                                   for lim in self.torsion_limits],
                "box": None if self.box is None else self.box.to_dict()}


def _finite(v: float) -> float | None:
    """JSON has no infinity: None stands for it."""
    return float(v) if math.isfinite(v) else None


def orientation_workspace(desc: rus6.Rus6Description, position=None, orientation=None,
                          azimuths: int = 72, torsion: float = 0.0,
                          max_condition: float | None = 1e3, step: float = 2e-3,
                          tolerance: float = 1e-6, box: dict | None = None,
                          length_scale: float = LENGTH_SCALE) -> OrientationWorkspace:
    """Which orientations are admissible at ``position`` (default the reference's), about
    ``orientation`` (pose angles, default the reference's): the max tilt towards each of
    ``azimuths`` evenly spaced directions at ``torsion`` (rad), the torsion range at zero
    tilt, and an :func:`orientation_box` (``box``: its keyword arguments; default its
    defaults about ``orientation``; ``{"n": 0}``: none). Rays are sampled every ``step`` rad
    and bisected to ``tolerance`` rad as in :func:`axis_ranges` (at the reference
    orientation of the paper's machine, tilting towards azimuth 0 / 90 / 180 / 270 deg is
    phi+ / theta- / phi- / theta+ and torsion is psi, so the two agree). Raises
    InvalidInputError if the start orientation (zero tilt, ``torsion``) is not admissible."""
    x = _position(desc, position)
    o = _orientation(desc, orientation)
    if not (int(azimuths) >= 1 and step > 0 and tolerance > 0 and math.isfinite(torsion)):
        raise InvalidInputError(f"azimuths {azimuths!r} must be >= 1, step {step!r} and "
                                f"tolerance {tolerance!r} > 0, torsion {torsion!r} finite")
    r0 = euler_to_rotation(o)
    for tor in (torsion, 0.0):
        start = np.concatenate([x, rotation_to_pose_angles(r0 @ tilt_torsion_to_rotation(
            0.0, 0.0, tor))])
        adm = admissibility(desc, start, max_condition, length_scale)
        if not adm.ok[0]:
            why, leg = _reason(desc, adm, 0, np.sign(_reference_det(desc, length_scale)),
                               max_condition)
            raise InvalidInputError(f"the start pose {start.tolist()} (zero tilt, torsion "
                                    f"{tor:g} rad) is not admissible: {why}"
                                    + ("" if leg is None else f" (leg {leg})"))
    az = np.arange(int(azimuths)) * (2.0 * math.pi / int(azimuths))

    def tilted(k, t):
        rot = r0 @ tilt_torsion_to_rotation(az[k], t, torsion)
        return np.column_stack([np.broadcast_to(x, (k.size, 3)), rotation_to_pose_angles(rot)])

    tilt, reasons, legs = _march(desc, tilted, az.size, math.pi, step, tolerance,
                                 max_condition, length_scale)
    # torsion at zero tilt is R0 Rz(s) = Rx(theta0) Ry(phi0) Rz(psi0 + s): psi alone
    sgn = np.array([-1.0, 1.0])

    def twisted(k, t):
        p = np.repeat(np.concatenate([x, o])[None], k.size, axis=0)
        p[:, 5] += sgn[k] * t
        return p

    tor, tr, tl = _march(desc, twisted, 2, math.pi, step, tolerance, max_condition,
                         length_scale)
    tlim = tuple(AxisLimit("torsion", int(d), float(o[2] + d * v), float(d * v), r, g)
                 for d, v, r, g in zip(sgn, tor, tr, tl, strict=True))
    kw = {} if box is None else dict(box)
    ob = (None if kw.get("n", 1) == 0 else
          orientation_box(desc, x, kw.pop("center", o), max_condition=max_condition,
                          length_scale=length_scale, **kw))
    return OrientationWorkspace(tuple(float(v) for v in x), tuple(float(v) for v in o),
                                float(torsion),
                                float("inf") if max_condition is None else float(max_condition),
                                float(tolerance), az, tilt, reasons, legs, tlim, ob)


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


def _path_exit(desc, sol: rus6.Rus6IK, par: np.ndarray) -> tuple[np.ndarray, PathExit | None]:
    """``(admissible (N,), first exit or None)``: reach, motor limits and ball cones per leg
    (conditioning is not a limit here: the path's figures report it)."""
    cones = np.array([np.inf if leg.ball_cone is None else leg.ball_cone for leg in desc.legs])
    tests = (("reach", sol.reach_ratio - 1.0, sol.reach_ratio >= 1.0),
             ("motor_limit", -sol.headroom, sol.headroom < 0.0),
             ("ball_cone", sol.cone_angle - cones, sol.cone_angle > cones))
    bad = np.zeros(sol.reach_ratio.shape[0], dtype=bool)
    for _, _, b in tests:
        bad |= b.any(axis=1)
    if not bad.any():
        return ~bad, None
    i = int(np.argmax(bad))
    reason, excess, b = next(t for t in tests if t[2][i].any())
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
    adm, exit_ = _path_exit(desc, sol, par)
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
    from .design import study_paths
    from .trajectories import STEP_START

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
    from .trajectories import STEP_START, STEP_TARGET, Rotation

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
    from .errors import OutputError
    from .plotting import save_figure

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
    study_note = {"scaled": f"position offsets from the reference pose x {factor:.6g} (mean "
                            f"crank + rod {_leg_size(desc):.6g} m against the paper's "
                            f"{_paper_size():.6g} m), angles as the paper's",
                  "unscaled": "the paper's amplitudes (m, rad) about the reference pose",
                  "none": "skipped"}[studies]
    summary = {"description": desc.name, "source": str(path) if path else "paper",
               "machine_scale": k, "length_scale_m": ls,
               "axis_ranges": ranges.to_dict(),
               "volume": {"m3": vol.volume, "error_m3": vol.error, "cells": vol.cells,
                          "boundary_cells": vol.boundary_cells, "n": list(vol.n),
                          "bounds": [list(b) for b in vol.bounds],
                          "orientation": list(vol.orientation),
                          "box": "fitted to the region" if vol.fitted else "reach",
                          "reach_bounds": box.tolist(),
                          "relative_error": _finite(vol.relative_error),
                          "warning": vol.relative_error > VOLUME_WARNING},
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
    save_figure(plot_axis_ranges(ranges), out / "axis_ranges.png")
    save_figure(plot_slice(sl), out / "slice.png")
    save_figure(plot_orientation_workspace(ow), out / "orientation_workspace.png")
    figures = ["axis_ranges.png", "slice.png", "orientation_workspace.png"]
    if studies != "none":
        save_figure(plot_conditioning_maps(xy, ls), out / "conditioning_xy.png")
        save_figure(plot_conditioning_maps(planes, ls), out / "conditioning_paths.png")
        save_figure(plot_path_conditioning(results), out / "path_conditioning.png")
        figures += ["conditioning_xy.png", "conditioning_paths.png", "path_conditioning.png"]
    print(ranges.describe())
    print(format_volume(vol, "volume at the reference orientation, above the motors"))
    print(ow.describe())
    if studies == "none" or k != 1.0:
        print(f"the paper's studies ({studies}): {study_note}")
    for name, pc in results.items():
        print(f"study {name}: {pc.describe()}")
    print(f"wrote {out / 'workspace.json'}, " + ", ".join(figures))
    return 0
