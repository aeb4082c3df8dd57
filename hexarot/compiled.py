"""The two inner loops that run once per 1 ms step, compiled with numba.

A closed-loop step is one Pinocchio ``constraintDynamics`` call and a back-solve (~17 us, the
model both the controller and the plant need) plus a few dozen operations on 6- and
24-vectors. In numpy those operations cost ~0.3 us each, i.e. more than the dynamics; compiled,
they cost ~1 us per call. Each kernel is the single implementation of its formula (the numpy
classes call it), and the tests check it against the equations written out in numpy.
Compiled and cached by :func:`hexarot.core.jit.kernel` (its docstring says where).
"""

from __future__ import annotations

import numpy as np

from .core.integrators import ab2_update
from .core.jit import announce_compilation, cache_directory, kernel

__all__ = ["SWITCH_MODES", "sliding_mode_torque", "solve_with_det", "ab2_update", "clip_torque",
           "project_closure", "LOOP_KERNELS", "cache_directory", "announce_compilation"]


@kernel
def clip_torque(tau, limit):
    """``clip(tau, -limit, limit)``: the torque limit of a closed loop's every sample
    (numpy's two array calls cost ~4 us here; the saturated samples are counted on the
    record, :mod:`hexarot.control.mechanism_loop`)."""
    out = tau.copy()
    for i in range(tau.shape[0]):  # (comparisons, not min/max: a NaN torque stays NaN)
        if out[i] > limit[i]:
            out[i] = limit[i]
        elif out[i] < -limit[i]:
            out[i] = -limit[i]
    return out


#: switching functions of the sliding-mode law, by the code the kernel takes
SWITCH_MODES = {"sign": 0, "sat": 1, "tanh": 2}


@kernel
def sliding_mode_torque(pose, pose_rate, des, des_rate, des_acc, a0, g, lam, k, phi, mode,
                        s_out):
    """Eqs. (15)-(22) from the model's affine task dynamics ``x_ddot = a0 + g tau`` (any
    number n of task coordinates: the paper machine's six, a mechanism's own; ``lam``, ``k``,
    ``phi`` one per coordinate).

    ``S = Lambda (x - x_des) + (x_dot - x_dot_des)`` is written to ``s_out``; the torque solves
    ``g tau = x_ddot_des - Lambda e_dot - K sw(S) - a0``. Returns ``(tau, det g)``; raises
    ``numpy.linalg.LinAlgError`` if ``g`` is exactly singular.
    """
    n = pose.shape[0]
    rhs = np.empty(n)
    for i in range(n):
        e_dot = pose_rate[i] - des_rate[i]
        s = lam[i] * (pose[i] - des[i]) + e_dot
        s_out[i] = s
        if mode == 0:
            sw = np.sign(s)
        elif mode == 1:  # (written so that a NaN surface stays NaN, as in numpy's clip)
            x = s / phi[i]
            sw = 1.0 if x > 1.0 else (-1.0 if x < -1.0 else x)
        else:
            sw = np.tanh(s / phi[i])
        rhs[i] = des_acc[i] - lam[i] * e_dot - k[i] * sw - a0[i]
    return solve_with_det(g, rhs)


@kernel
def solve_with_det(a, b):
    """``(x, det a)`` for the small square system ``a x = b``: Gaussian elimination with
    partial pivoting, one factorisation for both (LAPACK's dgesv does the same, but numpy
    exposes no call that also returns the determinant). Raises
    ``numpy.linalg.LinAlgError`` at an exactly singular ``a``."""
    n = b.shape[0]
    lu = a.copy()
    x = b.copy()
    det = 1.0
    for c in range(n):
        p = c
        for r in range(c + 1, n):
            if abs(lu[r, c]) > abs(lu[p, c]):
                p = r
        if lu[p, c] == 0.0:
            raise np.linalg.LinAlgError("singular matrix")
        if p != c:
            det = -det
            for j in range(n):
                lu[c, j], lu[p, j] = lu[p, j], lu[c, j]
            x[c], x[p] = x[p], x[c]
        det *= lu[c, c]
        for r in range(c + 1, n):
            f = lu[r, c] / lu[c, c]
            for j in range(c + 1, n):
                lu[r, j] -= f * lu[c, j]
            x[r] -= f * x[c]
    for r in range(n - 1, -1, -1):
        acc = x[r]
        for j in range(r + 1, n):
            acc -= lu[r, j] * x[j]
        x[r] = acc / lu[r, r]
    return x, det


@kernel
def project_closure(q, v, jac, gaps, leg_joints, worst):
    """One Newton step onto the closure moving only the leg joints, and ``v`` onto ``J v = 0``.

    ``jac`` (18, nv) is the closures' Jacobian and ``gaps`` (18,) their residuals, 3 rows per
    leg; ``leg_joints`` (18,) the indices in ``v`` of each leg's three joints, whose 3x3 block
    of ``jac`` is the leg's ``J_d``. ``worst`` (6,) is raised to each leg's residual norm
    (m). Returns the projected ``(q, v)`` and the largest residual norm met (m; NaN if
    any is not finite); a leg whose data are not finite gets NaN joints
    (the caller reports the divergence); raises ``numpy.linalg.LinAlgError`` if a leg's
    block is exactly singular.
    """
    q_new = q.copy()
    v_new = v.copy()
    largest = 0.0
    block = np.empty((3, 3))
    rhs = np.empty((3, 2))
    gap_rhs = np.empty(3)
    rate_rhs = np.empty(3)
    for leg in range(6):
        r0 = 3 * leg
        gap = np.sqrt(gaps[r0] ** 2 + gaps[r0 + 1] ** 2 + gaps[r0 + 2] ** 2)
        if gap != gap or gap > worst[leg]:  # (a NaN gap must stay visible)
            worst[leg] = gap
        if gap != gap or gap > largest:
            largest = gap
        for i in range(3):
            for j in range(3):
                block[i, j] = jac[r0 + i, leg_joints[r0 + j]]
            rhs[i, 0] = gaps[r0 + i]
            acc = 0.0
            for j in range(v.shape[0]):
                acc += jac[r0 + i, j] * v[j]
            rhs[i, 1] = acc
        finite = True
        for i in range(3):
            for j in range(3):
                finite = finite and np.isfinite(block[i, j])
            finite = finite and np.isfinite(rhs[i, 0]) and np.isfinite(rhs[i, 1])
        if not finite:
            for j in range(3):
                q_new[leg_joints[r0 + j]] = np.nan
                v_new[leg_joints[r0 + j]] = np.nan
            continue
        for i in range(3):
            gap_rhs[i] = rhs[i, 0]
            rate_rhs[i] = rhs[i, 1]
        dq, _ = solve_with_det(block, gap_rhs)
        dv, _ = solve_with_det(block, rate_rhs)
        for j in range(3):
            k = leg_joints[r0 + j]
            q_new[k] -= dq[j]
            v_new[k] -= dv[j]
    return q_new, v_new, largest


#: the kernels of the paper machine's loop (its plant and controllers announce them)
LOOP_KERNELS = (sliding_mode_torque, solve_with_det, ab2_update, project_closure)
