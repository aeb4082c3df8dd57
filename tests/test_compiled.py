"""The compiled kernels (hexarot.compiled) against independent statements of what they compute."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import random_pose, within
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

import hexarot
from hexarot.compiled import SWITCH_MODES, ab2_update, sliding_mode_torque, solve_with_det
from hexarot.control import SlidingModeGains
from hexarot.simulation import Plant

EPS = np.finfo(float).eps
_entries = st.floats(-10.0, 10.0, allow_nan=False, allow_infinity=False)
_matrices = arrays(float, (6, 6), elements=_entries)


@settings(max_examples=200, deadline=None)
@given(_matrices, _matrices, arrays(float, 6, elements=st.floats(0.1, 10.0)),
       arrays(float, 6, elements=_entries))
def test_solve_with_det_agrees_with_lapack(raw_u, raw_v, singular_values, b):
    """a = U diag(s) V^T with orthogonal U, V (QR of the draws) and s in [0.1, 10]: condition
    <= 100 by construction, so every example reaches the assertions, and det a = det U det V
    prod(s) is known without any elimination."""
    u, v = np.linalg.qr(raw_u)[0], np.linalg.qr(raw_v)[0]
    a = u @ np.diag(singular_values) @ v.T
    x, det = solve_with_det(a, b)
    # normwise backward error |a x - b| / (|a| |x| + |b|) (inf-norms) in units of eps:
    # measured worst 0.9 (these 200 examples), 2.0 (2000 random ones); bound 6 = n (Wilkinson's
    # n rho eps with the growth rho ~ 1 seen at this conditioning, not its 2^(n-1) worst case)
    scale = np.abs(a).sum(axis=1).max() * np.abs(x).max() + np.abs(b).max()
    within(np.abs(a @ x - b).max() / (EPS * max(scale, np.finfo(float).tiny)), 6.0,
           "solve_with_det residual")
    # det: that backward error may move det by up to n cond |da| / |a| ~ 6 * 100 * 6 eps =
    # 8e-13 relative, but far less is reached: measured worst 1.2e-14 over 2000 random
    # examples (against the exact value and against LAPACK); bound 1e-13 (x8)
    exact = np.linalg.det(u) * np.linalg.det(v) * np.prod(singular_values)
    within(abs(det / exact - 1), 1e-13, "solve_with_det det")
    within(abs(det / np.linalg.det(a) - 1), 1e-13, "solve_with_det det vs LAPACK")


def test_solve_with_det_on_permutations_and_singular_matrices():
    # exact by construction: partial pivoting on a permutation matrix has every pivot 1 and
    # every multiplier 0, so the elimination and the back-solve only copy numbers
    perm = np.eye(6)[[1, 0, 2, 3, 5, 4]]  # two swaps: det +1; one more: -1
    assert solve_with_det(perm, np.arange(6.0))[1] == 1.0
    assert solve_with_det(np.eye(6)[[1, 0, 2, 3, 4, 5]], np.arange(6.0))[1] == -1.0
    np.testing.assert_array_equal(solve_with_det(perm, np.arange(6.0))[0], perm.T @ np.arange(6.0))
    with pytest.raises(np.linalg.LinAlgError):
        solve_with_det(np.zeros((6, 6)), np.ones(6))
    rank5 = np.ones((6, 6))
    rank5[np.diag_indices(6)] = 2.0
    rank5[5] = rank5[4]
    try:
        _, det = solve_with_det(rank5, np.ones(6))
    except np.linalg.LinAlgError:
        det = 0.0
    assert abs(det) < 1e-12  # (round-off may leave a tiny pivot instead of an exact zero)


@pytest.mark.parametrize("switching", ["sign", "sat", "tanh"])
def test_sliding_mode_kernel_is_the_law_in_numpy(rng, switching):
    """S = Lambda e + e_dot and g tau = a_des - Lambda e_dot - K sw(S) - a0, with the gains'
    own numpy switching function."""
    gains = SlidingModeGains(lam=(8, 9, 10, 11, 12, 13), k=(50, 80, 100, 120, 150, 200),
                             phi=0.3, switching=switching)
    for _ in range(20):
        pose, rate, des, des_rate, des_acc, a0 = rng.normal(size=(6, 6))
        g = rng.normal(size=(6, 6)) + 3 * np.eye(6)
        s = np.empty(6)
        tau, det = sliding_mode_torque(pose, rate, des, des_rate, des_acc, a0, g, gains.lam_vec,
                                       gains.k_vec, np.full(6, gains.phi),
                                       SWITCH_MODES[switching], s)
        s_ref = gains.lam_vec * (pose - des) + (rate - des_rate)
        # the same three operations per entry: equal to the last bit but for contraction
        # (fma) in the compiled code; bound 2 eps relative to the terms (measured: exact)
        scale = np.abs(gains.lam_vec * (pose - des)) + np.abs(rate - des_rate)
        within(np.abs(s - s_ref).max() / (EPS * scale.max()), 2.0, "SMC surface")
        rhs = des_acc - gains.lam_vec * (rate - des_rate) - gains.k_vec * gains.switch(s_ref) - a0
        # normwise backward error of the solve, in eps (see test_solve_with_det_agrees_with_
        # lapack): bound 6 = n; measured worst 1.0 over 200 seeds x 20 draws
        norm = np.abs(g).sum(axis=1).max() * np.abs(tau).max() + np.abs(rhs).max()
        within(np.abs(g @ tau - rhs).max() / (EPS * norm), 6.0, "SMC torque")
        # det: relative error up to ~n^2 cond eps (these g: condition up to ~100); measured
        # worst 8.7e-14 over 200 seeds x 20 draws; bound 1e-12 (x11)
        within(abs(det / np.linalg.det(g) - 1), 1e-12, "SMC det")


def test_ab2_update_is_exact_for_an_acceleration_linear_in_time(rng):
    """Under a held torque the scheme extrapolates a(t) linearly from its values at the
    previous and the current state, so for a(t) = c + j t it must integrate exactly:
    v(h) = v + c h + j h^2 / 2, q(h) = q + v h + c h^2 / 2 + j h^3 / 6."""
    n, h = 24, 1e-3
    q, v, c, j = rng.normal(size=(4, n))
    g, g_prev = rng.normal(size=(2, n, 6))
    tau = rng.normal(size=6)
    # a0 + g tau = a(0) = c now; a0_prev + g_prev tau = a(-h) = c - j h at the previous state
    a0 = c - g @ tau
    a0_prev = c - j * h - g_prev @ tau
    q1, v1, d_max = ab2_update(q, v, a0, g, a0_prev, g_prev, tau, h)
    # round-off only: a0 + g tau is formed from terms of size |g||tau| ~ 10, so a carries
    # ~10 eps absolute; |v1|, |q1| ~ 1. Bounds 4 eps times the operands' size; measured
    # worst over 200 seeds: v1 0.5, q1 0 (exact), d_max 0.7 (a difference of two such
    # accelerations), the AB2 form 1.0
    size = np.abs(g).sum(axis=1).max() * np.abs(tau).max() + np.abs(c).max()
    within(np.abs(v1 - (v + c * h + j * h**2 / 2)).max() / (EPS * (np.abs(v).max() + h * size)),
           4.0, "ab2 v")
    within(np.abs(q1 - (q + v * h + c * h**2 / 2 + j * h**3 / 6)).max()
           / (EPS * (np.abs(q).max() + h * np.abs(v).max() + h * h * size)), 4.0, "ab2 q")
    within(abs(d_max - np.abs(j * h).max()) / (EPS * size), 4.0, "ab2 d_max")
    # and the velocity update is textbook Adams-Bashforth 2: v + h (3 a - a_prev) / 2
    within(np.abs(v1 - (v + h * (3 * c - (c - j * h)) / 2)).max()
           / (EPS * (np.abs(v).max() + h * size)), 4.0, "ab2 is AB2")


def test_projection_is_a_newton_step_on_the_leg_joints(robot, rng):
    """Perturbing the leg joints by eps leaves an O(eps^2) residual after one projection,
    moves nothing but the leg joints, and puts the velocity on J v = 0."""
    plant = Plant(robot)
    plant.max_residual = 1.0  # (a 1e-3 perturbation may open a loop by more than 1e-3 m)
    pose = random_pose(rng, robot)
    plant.reset(pose, rng.normal(size=6) * 0.2)
    q0, v0 = plant.q.copy(), plant.v.copy()
    legs = plant._leg_idx
    others = np.setdiff1d(np.arange(plant.model.nv), legs)
    after, off = [], []
    direction = rng.uniform(-1, 1, size=legs.size)  # the same perturbation, scaled by eps
    dv = 0.1 * rng.uniform(-1, 1, size=legs.size)
    for eps in (1e-3, 1e-4):
        q = q0.copy()
        q[legs] += eps * direction
        v = v0.copy()
        v[legs] += dv
        plant.q, plant.v = q, v
        before = plant.closure_residuals().max()
        qp, vp = plant._project(q, v)
        # the other joints are copied, not computed: exact
        np.testing.assert_array_equal(qp[others], q[others])
        np.testing.assert_array_equal(vp[others], v[others])
        plant.q = qp
        after.append(plant.closure_residuals().max())
        # quadratic convergence: after ~ before^2 / L with L ~ the link lengths (measured
        # 0.8-1.6 per m); a merely linear step would leave ~ before itself
        assert after[-1] < 5.0 * before**2
        # the velocity is projected with J at the unprojected q: exactly onto its null space,
        # and O(eps) off that of the projected q
        assert np.abs(_constraint_jacobian(plant, q) @ vp).max() < 1e-12
        off.append(np.abs(_constraint_jacobian(plant, qp) @ vp).max())
    assert after[1] < after[0] / 50  # residual ~ eps^2: 10x smaller eps, ~100x smaller
    assert off[1] < off[0] / 5  # ~ eps


def _constraint_jacobian(plant, q):
    import pinocchio as pin

    pin.computeJointJacobians(plant.model, plant.data, q)
    for cm, cd in plant._closures:
        cm.calc(plant.model, plant.data, cd)
    return pin.getConstraintsJacobian(plant.model, plant.data, plant.solver.cms, plant.solver.cds)


def test_projection_of_non_finite_data_gives_nan_not_an_exception():
    from hexarot.compiled import project_closure

    legs = np.arange(18)
    jac = np.eye(18, 24)
    gaps = np.zeros(18)
    gaps[4] = np.nan  # leg 2
    worst = np.zeros(6)
    q, v, largest = project_closure(np.zeros(24), np.zeros(24), jac, gaps, legs, worst)
    assert np.all(np.isnan(q[3:6])) and np.all(np.isfinite(np.delete(q, [3, 4, 5])))
    assert np.isnan(largest)


def test_sat_kernel_keeps_a_nan_surface_nan():
    s = np.empty(6)
    pose = np.zeros(6)
    pose[1] = np.nan
    tau, _ = sliding_mode_torque(pose, np.zeros(6), np.zeros(6), np.zeros(6), np.zeros(6),
                                 np.zeros(6), np.eye(6), np.full(6, 10.0), np.full(6, 100.0),
                                 np.full(6, 0.5), SWITCH_MODES["sat"], s)
    assert np.isnan(tau[1]) and np.isnan(s[1])


def test_kernels_compile_for_the_plant_and_the_controller_layouts(robot):
    """The arrays the simulator passes (views into pinocchio's results) are accepted as they
    are, and the law holds a pose at rest: zero pose acceleration."""
    plant = Plant(robot)
    plant.reset(hexarot.NOMINAL_POSE)
    a0, g = plant.affine()
    s = np.empty(6)
    tau, _ = sliding_mode_torque(plant.pose, plant.pose_rate, hexarot.NOMINAL_POSE, np.zeros(6),
                                 np.zeros(6), a0[plant._pose_idx], g[plant._pose_idx],
                                 np.full(6, 10.0), np.full(6, 100.0), np.full(6, 0.5), 1, s)
    np.testing.assert_allclose(a0[plant._pose_idx] + g[plant._pose_idx] @ tau, 0, atol=1e-9)
