"""Every real assembly mode of a Stewart-Gough platform, and of a 6-RUS with its motors held.

With its cranks locked a 6-RUS is a 6-SS platform: six rods of fixed length between the crank
tips (fixed base points ``b_i``) and the platform anchors ``p_i``. Its forward problem
``|R p_i + t - b_i| = L_i`` has at most 40 complex solutions (Raghavan 1993; Ronga and Vust
1995; Lazard; Mourrain), all 40 of which can be real (Dietmaier 1998).

Method (:func:`stewart_forward_all`): multi-start Levenberg-Marquardt on the polynomial
residuals ``f_i = |R p_i + t - b_i|^2 - L_i^2``, all starts at once (batched 6x6 solves),
with the rotation updated multiplicatively, ``R <- exp([w]) R``: the search variable is the
increment ``(dt, w)`` about the current pose, so no parametrisation singularity is ever met.
Starts: uniform random rotations and translations in a box that holds every reachable
platform origin. Converged points are polished by Newton and de-duplicated (a solution
already found is dropped), and the search goes on in rounds until ``patience`` rounds in a
row bring nothing new, ``max_solutions`` (40) are found or the ``starts`` budget is spent:
"de-duplicate and keep searching". (Residual deflation, ``f prod_k (1/d_k^2 + 1)``, was
tried: on Dietmaier's instance it found 33-37 of the 40 where this finds all 40, and was 5x
slower per start; measured, not analysed.) It is a search, not a proof of completeness: a
count below 40 means no other was found, not that none exists.

:func:`forward_kinematics_all` does this for a :mod:`hexarot.rus6` description at given motor
readings and returns task poses ``[x y z theta phi psi]`` (``R = Rx Ry Rz``).

The sign of ``det J_x`` of a solution: ``J_x`` rows ``[u_i, (R p_i) x u_i]``, ``u_i`` the unit
rod direction from the base point to the anchor (the convention of
:func:`hexarot.leg_kinematics.jx_determinant` up to positive row scales, so the same sign).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from .errors import InvalidInputError
from .geometry import read_only, rotation_to_euler

__all__ = ["StewartSolutions", "AssemblyModes", "stewart_forward_all", "forward_kinematics_all",
           "MAX_SOLUTIONS"]

#: the most isolated solutions a Stewart-Gough forward problem has (complex, so real too)
MAX_SOLUTIONS = 40
#: LM iterations per round; converged residual (|f_i| / scale^2); Newton polish steps
_ITERATIONS, _CONVERGED, _POLISH = 150, 1e-10, 4
#: two solutions are one when |dt| / scale + |R - R'|_F is below this (polished to ~1e-13)
_SAME = 1e-7


@dataclass(frozen=True)
class StewartSolutions:
    """Real solutions of a Stewart-Gough forward problem (arrays read-only, ``K`` solutions).

    Attributes:
        rotations: ``(K, 3, 3)`` platform rotations; translations: ``(K, 3)`` origins.
        residuals: ``(K,)`` ``max_i | |R p_i + t - b_i| - L_i |`` (length unit of the input).
        det_signs: ``(K,)`` sign of ``det J_x`` (+1, -1; 0 only at a singularity).
        det_jx: ``(K,)`` ``det J_x`` with unit rod directions (distance from singularity).
        count: ``K``; starts: starts used; rounds: search rounds; wall_time: seconds.
    Sorted by ``(x, y, z)`` of the translation, then the rotation vector (rounded to 1e-9).
    """

    rotations: np.ndarray
    translations: np.ndarray
    residuals: np.ndarray
    det_signs: np.ndarray
    det_jx: np.ndarray
    count: int
    starts: int
    rounds: int
    wall_time: float

    @property
    def transforms(self) -> np.ndarray:
        """``(K, 4, 4)`` homogeneous platform-to-base transforms."""
        out = np.tile(np.eye(4), (self.count, 1, 1))
        out[:, :3, :3] = self.rotations
        out[:, :3, 3] = self.translations
        return out


@dataclass(frozen=True)
class AssemblyModes:
    """Every assembly mode found of a 6-RUS at fixed motor readings (``K`` modes).

    Attributes:
        poses: ``(K, 6)`` task poses ``[x y z theta phi psi]`` (m, rad; ``R = Rx Ry Rz``),
            sorted lexicographically (rounded to 1e-9).
        residuals: ``(K,)`` rod-length residual (m) of the Stewart solve.
        closure: ``(K,)`` ``max_i | |anchor_i - tip_i| - rod_i |`` (m), the anchors from
            :func:`hexarot.rus6.inverse_kinematics` at the pose, the tips from the motors.
        det_signs, det_jx: as :class:`StewartSolutions`.
        on_branches: ``(K,)`` the description's elbow branches give back these motors at the
            pose (IK with ``branch`` returns them): the modes the description's IK reaches.
        count, wall_time: ``K`` and seconds (the whole call); stewart: the raw solve.
    """

    poses: np.ndarray
    residuals: np.ndarray
    closure: np.ndarray
    det_signs: np.ndarray
    det_jx: np.ndarray
    on_branches: np.ndarray
    count: int
    wall_time: float
    stewart: StewartSolutions


# ---- batched kinematics ----------------------------------------------------------------------
def _exp(w: np.ndarray) -> np.ndarray:
    """Rodrigues, ``(M, 3) -> (M, 3, 3)``, exact near 0 (series for sin x / x)."""
    th = np.linalg.norm(w, axis=1)
    small = th < 1e-6
    ths = np.where(small, 1.0, th)
    a = np.where(small, 1.0 - th**2 / 6.0, np.sin(ths) / ths)
    b = np.where(small, 0.5 - th**2 / 24.0, (1.0 - np.cos(ths)) / ths**2)
    k = np.zeros((w.shape[0], 3, 3))
    k[:, 0, 1], k[:, 0, 2], k[:, 1, 2] = -w[:, 2], w[:, 1], -w[:, 0]
    k[:, 1, 0], k[:, 2, 0], k[:, 2, 1] = w[:, 2], -w[:, 1], w[:, 0]
    return np.eye(3)[None] + a[:, None, None] * k + b[:, None, None] * (k @ k)


def _log(r: np.ndarray) -> np.ndarray:
    """Rotation vectors of ``(M, 3, 3)`` rotations (for sorting only: the angle near pi is
    taken from the symmetric part)."""
    c = np.clip((np.trace(r, axis1=1, axis2=2) - 1.0) / 2.0, -1.0, 1.0)
    th = np.arccos(c)
    v = np.stack([r[:, 2, 1] - r[:, 1, 2], r[:, 0, 2] - r[:, 2, 0], r[:, 1, 0] - r[:, 0, 1]], 1)
    s = np.sin(th)
    out = np.where((s > 1e-6)[:, None], v * (th / np.where(s > 1e-6, 2.0 * s, 1.0))[:, None],
                   v / 2.0)
    near_pi = (th > math.pi - 1e-3)
    if near_pi.any():
        for n in np.flatnonzero(near_pi):
            vals, vecs = np.linalg.eigh((r[n] + r[n].T) / 2.0)
            axis = vecs[:, np.argmax(vals)]
            if axis @ v[n] < 0:
                axis = -axis
            out[n] = th[n] * axis
    return out


def _residual(rot, t, base, plat, l2):
    q = np.einsum("mij,kj->mki", rot, plat)  # (M, 6, 3) R p_i
    d = q + t[:, None, :] - base[None]
    f = np.einsum("mki,mki->mk", d, d) - l2[None]
    return f, d, q


def _jacobian(d, q):
    """d f / d(dt, w) of ``f_i = |d_i|^2 - L_i^2`` for ``R <- exp([w]) R``: rows
    ``2 [d_i, q_i x d_i]``."""
    return 2.0 * np.concatenate([d, np.cross(q, d)], axis=-1)


def _step(rot, t, dx):
    return _exp(dx[:, 3:]) @ rot, t + dx[:, :3]


def _lm(rot, t, base, plat, l2, iterations):
    """Batched Levenberg-Marquardt (per-start damping: x3 down on success, x4 up else)."""
    m = rot.shape[0]
    f, d, q = _residual(rot, t, base, plat, l2)
    cost = np.einsum("mk,mk->m", f, f)
    mu = np.full(m, 1e-2)
    eye = np.eye(6)[None]
    for _ in range(iterations):
        j = _jacobian(d, q)
        a = np.swapaxes(j, 1, 2) @ j
        g = np.einsum("mki,mk->mi", j, f)
        scale = np.trace(a, axis1=1, axis2=2) / 6.0 + 1e-300
        dx = -np.linalg.solve(a + (mu * scale)[:, None, None] * eye, g[..., None])[..., 0]
        # a trust cap: the scaled problem has unit size, no useful step is longer than 1
        n = np.linalg.norm(dx, axis=1)
        dx *= np.minimum(1.0, 1.0 / np.maximum(n, 1e-300))[:, None]
        r2, t2 = _step(rot, t, dx)
        f2, d2, q2 = _residual(r2, t2, base, plat, l2)
        c2 = np.einsum("mk,mk->m", f2, f2)
        ok = np.isfinite(c2) & (c2 < cost)
        rot[ok], t[ok], f[ok], d[ok], q[ok], cost[ok] = r2[ok], t2[ok], f2[ok], d2[ok], q2[ok], \
            c2[ok]
        mu = np.where(ok, np.maximum(mu / 3.0, 1e-12), np.minimum(mu * 4.0, 1e8))
    return rot, t, f


def _newton(rot, t, base, plat, l2, steps):
    for _ in range(steps):
        f, d, q = _residual(rot, t, base, plat, l2)
        j = _jacobian(d, q)
        try:
            dx = -np.linalg.solve(j, f[..., None])[..., 0]
        except np.linalg.LinAlgError:
            dx = -np.array([np.linalg.lstsq(jj, ff, rcond=None)[0]
                            for jj, ff in zip(j, f, strict=True)])
        r2, t2 = _step(rot, t, dx)
        f2 = _residual(r2, t2, base, plat, l2)[0]
        ok = np.abs(f2).max(axis=1) <= np.abs(f).max(axis=1)
        rot[ok], t[ok] = r2[ok], t2[ok]
    return rot, t


def _random_rotations(rng: np.random.Generator, m: int) -> np.ndarray:
    qu = rng.normal(size=(m, 4))
    qu /= np.linalg.norm(qu, axis=1, keepdims=True)
    w, x, y, z = qu.T
    return np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
        np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
        np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1)], 1)


def _points(v, name: str) -> np.ndarray:
    try:
        a = np.asarray(v, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InvalidInputError(f"{name} must be numbers, got {v!r}") from exc
    if a.shape != (6, 3):
        raise InvalidInputError(f"{name} must be six 3-D points, shape (6, 3); got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise InvalidInputError(f"{name} contains non-finite values")
    return a


def _count(v, name: str, low: int) -> int:
    if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < low:
        raise InvalidInputError(f"{name} must be an integer >= {low}, got {v!r}")
    return int(v)


def stewart_forward_all(base_points, platform_points, lengths, starts: int = 20000,
                        seed: int = 0, batch: int = 1000, patience: int = 8,
                        max_solutions: int = MAX_SOLUTIONS) -> StewartSolutions:
    """Every real pose found with ``|R p_i + t - b_i| = L_i`` (see the module's method).

    Args:
        base_points: ``(6, 3)`` ``b_i`` in the base frame; platform_points: ``(6, 3)``
            ``p_i`` in the platform frame; lengths: ``(6,)`` ``L_i > 0``.
        starts: the most starts in all; batch: starts per round; patience: stop after this
            many rounds in a row with nothing new; max_solutions: stop when this many are
            found (40, the bound for a finite solution set); seed: the starts' generator.
    """
    t0 = time.perf_counter()
    base, plat = _points(base_points, "base_points"), _points(platform_points, "platform_points")
    try:
        lens = np.asarray(lengths, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InvalidInputError(f"lengths must be numbers, got {lengths!r}") from exc
    if lens.shape != (6,) or not np.all(np.isfinite(lens)) or np.any(lens <= 0):
        raise InvalidInputError(f"lengths must be six finite values > 0, got {lengths!r}")
    starts, batch = _count(starts, "starts", 1), _count(batch, "batch", 1)
    patience, max_solutions = _count(patience, "patience", 1), _count(max_solutions,
                                                                       "max_solutions", 1)
    # work in units of the machine's size (conditioning; the tolerances are then relative)
    centre = base.mean(axis=0)
    scale = max(float(np.abs(base - centre).max()), float(np.abs(plat).max()),
                float(lens.max()))
    b, p, l2 = (base - centre) / scale, plat / scale, (lens / scale) ** 2
    # any solution's origin t = b_i + L_i u - R p_i lies within |b| + L + |p| of the centre
    reach = float(np.linalg.norm(b, axis=1).max() + np.sqrt(l2).max()
                  + np.linalg.norm(p, axis=1).max())
    rng = np.random.default_rng(seed)
    found_r: list[np.ndarray] = []
    found_t: list[np.ndarray] = []
    used = rounds = idle = 0
    while used < starts and idle < patience and len(found_r) < max_solutions:
        m = min(batch, starts - used)
        used += m
        rounds += 1
        rot = _random_rotations(rng, m)
        t = rng.uniform(-reach, reach, size=(m, 3))
        rot, t, f = _lm(rot, t, b, p, l2, _ITERATIONS)
        ok = np.abs(f).max(axis=1) < 1e-6  # near a root: Newton converges from here
        rot, t = _newton(rot[ok], t[ok], b, p, l2, _POLISH)
        f = _residual(rot, t, b, p, l2)[0]
        ok = np.abs(f).max(axis=1) < _CONVERGED
        new = 0
        for r_k, t_k in zip(rot[ok], t[ok], strict=True):
            if any(np.linalg.norm(t_k - tt) + np.linalg.norm(r_k - rr) < _SAME
                   for rr, tt in zip(found_r, found_t, strict=True)):
                continue
            found_r.append(r_k)
            found_t.append(t_k)
            new += 1
        idle = 0 if new else idle + 1
    k = len(found_r)
    rot = np.array(found_r).reshape(k, 3, 3)
    t = np.array(found_t).reshape(k, 3)
    _, d, q = _residual(rot, t, b, p, l2)
    dist = np.linalg.norm(d, axis=-1)
    res = np.abs(dist - np.sqrt(l2)[None]).max(axis=1) * scale if k else np.zeros(0)
    u = d / dist[..., None]
    det = np.linalg.det(np.concatenate([u, np.cross(q, u)], axis=-1)) if k else np.zeros(0)
    trans = t * scale + centre
    keys = np.round(np.concatenate([trans, _log(rot)], axis=1), 9) if k else np.zeros((0, 6))
    order = np.lexsort(keys.T[::-1]) if k else np.zeros(0, dtype=int)
    return StewartSolutions(
        rotations=read_only(rot[order]), translations=read_only(trans[order]),
        residuals=read_only(res[order]), det_signs=read_only(np.sign(det[order])),
        det_jx=read_only(det[order]), count=k, starts=used, rounds=rounds,
        wall_time=time.perf_counter() - t0)


# ---- 6-RUS -----------------------------------------------------------------------------------
def crank_tips(desc, motors) -> np.ndarray:
    """``(6, 3)`` crank tips (world) at motor readings ``(6,)``: ``origin + l (cos a x +
    sin a y)``, ``a = theta + angle_offset``, x, y the motor frame's axes (:mod:`hexarot.rus6`)."""
    try:
        th = np.asarray(motors, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InvalidInputError(f"motors must be numbers, got {motors!r}") from exc
    if th.shape != (6,) or not np.all(np.isfinite(th)):
        raise InvalidInputError(f"motors must be six finite readings (rad), got {motors!r}")
    m = desc.motor_matrices
    a = th + np.array([leg.angle_offset for leg in desc.legs])
    crank = np.cos(a)[:, None] * m[:, :3, 0] + np.sin(a)[:, None] * m[:, :3, 1]
    return m[:, :3, 3] + np.array(desc.crank_length)[:, None] * crank


def forward_kinematics_all(desc, motors, starts: int = 20000, seed: int = 0,
                           **search) -> AssemblyModes:
    """Every assembly mode found of the 6-RUS ``desc`` (a :class:`hexarot.rus6.
    Rus6Description`) with its motors held at ``motors`` (rad): the 6-SS platform between
    the crank tips and the anchors, solved by :func:`stewart_forward_all` (``starts``,
    ``seed`` and ``search``: its options); poses are task poses, each checked against the
    rod-length equation through :func:`hexarot.rus6.inverse_kinematics`."""
    from .rus6 import inverse_kinematics

    t0 = time.perf_counter()
    tips = crank_tips(desc, motors)
    lp = np.array(desc.rod_length, dtype=float) * np.ones(6)
    sol = stewart_forward_all(tips, desc.anchors, lp, starts=starts, seed=seed, **search)
    o = desc.task_matrix
    r_task = sol.rotations @ o[:3, :3]  # T_task = T_platform O
    t_task = sol.translations + sol.rotations @ o[:3, 3]
    poses = np.concatenate([t_task, rotation_to_euler(r_task)], axis=1).reshape(sol.count, 6)
    if sol.count:
        ik = inverse_kinematics(desc, poses, check=False)
        closure = np.abs(np.linalg.norm(ik.anchors - tips[None], axis=-1) - lp[None]).max(1)
        gap = (ik.angles - np.asarray(motors, float)[None] + np.pi) % (2 * np.pi) - np.pi
        # a leg on its branch gives back its motor exactly (round-off ~1e-12 rad); the other
        # elbow is a finite angle away unless the leg is at its serial singularity
        on = np.abs(gap).max(axis=1) < 1e-6
    else:
        closure, on = np.zeros(0), np.zeros(0, dtype=bool)
    keys = np.round(poses, 9)
    order = np.lexsort(keys.T[::-1]) if sol.count else np.zeros(0, dtype=int)
    on_b = np.array(on[order], dtype=bool)
    on_b.setflags(write=False)
    return AssemblyModes(
        poses=read_only(poses[order]), residuals=read_only(sol.residuals[order]),
        closure=read_only(closure[order]), det_signs=read_only(sol.det_signs[order]),
        det_jx=read_only(sol.det_jx[order]), on_branches=on_b, count=sol.count,
        wall_time=time.perf_counter() - t0, stewart=sol)
