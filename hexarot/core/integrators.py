"""Compiled integration steps shared by every plant (the paper machine's and any
mechanism's): each formula once, as a :func:`~hexarot.core.jit.kernel`."""

from __future__ import annotations

import numpy as np

from .jit import kernel

__all__ = ["ab2_update"]


@kernel
def ab2_update(q, v, a0, g, a0_prev, g_prev, tau, dt):
    """One step of the affine Adams-Bashforth scheme (see :mod:`hexarot.core.simulation`).

    ``a = a0 + g tau`` at the current state, ``a_prev = a0_prev + g_prev tau`` (the same held
    torque at the previous state), ``d = a - a_prev``; then
    ``q += dt v + dt^2 a / 2 + dt^2 d / 6`` and ``v += dt a + dt d / 2`` (the acceleration
    extrapolated linearly over the step). Returns ``(q, v, max |d|)``, ``max |d|`` NaN when
    the new state is not finite (one test for the caller instead of a scan of q and v).
    """
    n = q.shape[0]
    q_new = np.empty(n)
    v_new = np.empty(n)
    c0, c1, c2 = 0.5 * dt * dt, dt * dt / 6.0, 0.5 * dt
    d_max = 0.0
    check = 0.0  # (0 * x is NaN for a NaN or an infinite x)
    for i in range(n):
        a = a0[i]
        a_prev = a0_prev[i]
        for j in range(tau.shape[0]):
            a += g[i, j] * tau[j]
            a_prev += g_prev[i, j] * tau[j]
        d = a - a_prev
        q_new[i] = q[i] + dt * v[i] + c0 * a + c1 * d
        v_new[i] = v[i] + dt * a + c2 * d
        d_max = max(d_max, abs(d))
        check += 0.0 * q_new[i] + 0.0 * v_new[i]
    if check != 0.0:
        d_max = np.nan
    return q_new, v_new, d_max
