"""The paper's 6-RUS loaded through the generic core (robot_description/hexarot_mechanism.json)
against hexarot's own machine-specific model: closed-form IK, Newton FK, constrained dynamics,
the task-space model of eq. (14) and the energy. Same URDF, same Pinocchio model: the two
differ by round-off and by where each solver stops."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from conftest import random_pose, within
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

import hexarot
import hexarot.core as core

REPO = Path(__file__).resolve().parents[2]
V2 = REPO / "robot_description" / "hexarot_mechanism.json"
V1 = REPO / "robot_description" / "hexarot_closures.json"
#: Both FKs solve the closures to ~1e-12 m and the pose error is that times the conditioning
#: of the pose-from-closure map (cond ~40 at the poses drawn): 4e-11; bound 1e-10.
FK_TOL = 1e-10


@pytest.fixture(scope="module")
def mech() -> core.Mechanism:
    return core.load_mechanism(V2)


def _q(robot, pose):
    return robot.to_pinocchio(robot.configuration(pose))


def test_the_generic_core_sees_six_degrees_of_freedom(mech, robot):
    assert (mech.model.nv, mech.n_closure_rows, mech.closure_rank) == (24, 18, 18)
    assert (mech.mobility, mech.idle_motions, mech.n_actuators) == (6, 0, 6)
    assert "mobility 6 = nv 24 - rank 18" in mech.describe()
    # the reference closes onto hexarot's nominal configuration. The sidecar's joint values
    # are rounded (closure residual 2e-10 m), and Newton's full step from there leaves a
    # quadratic remainder ~|r|^2 / (leg scale) ~ 1e-19 m: the assembly ends at round-off,
    # the closure's own (a few ulp of 0.6 m, ~3e-16 m) through the q-per-residual gain
    # (cond ~40): ~1e-14. Measured 6.7e-16 rad (both numpy kernel sets); bound 2e-14 (30x).
    # A Newton that stopped at its tolerance (1e-12) instead would be ~1e-11 off.
    within(np.abs(mech.q_reference - _q(robot, hexarot.NOMINAL_POSE)).max(), 2e-14, "ref")
    # the task frame read along the chain: ~30 operations on lengths <= 0.6 m (3e-15) plus
    # the joints' 6.7e-16 times lever arms <= 0.6 m; measured 5e-16; bound 1e-14 (20x)
    within(np.abs(mech.task_coordinates(mech.q_reference) - hexarot.NOMINAL_POSE).max(), 1e-14,
           "ref task")


def test_fk_and_ik_agree_with_hexarots_closed_form_and_newton(mech, robot, rng):
    for _ in range(5):
        pose = random_pose(rng, robot)
        motors = robot.inverse_kinematics(pose)  # closed form
        x, q = mech.forward_kinematics(motors, return_configuration=True)
        within(np.abs(x - pose).max(), FK_TOL, "core fk vs closed-form ik")
        within(np.abs(q - _q(robot, pose)).max(), FK_TOL, "core fk q vs closed form")
        within(np.abs(x - robot.forward_kinematics(motors)).max(), FK_TOL, "core vs newton fk")
        within(np.abs(mech.inverse_kinematics(pose) - motors).max(), FK_TOL, "core ik")


@settings(max_examples=25, deadline=None)
@given(arrays(np.float64, 6, elements=st.floats(-0.2, 0.2)))
def test_fk_ik_round_trip_near_the_reference(mech, offsets):
    """Motors within 0.2 rad of the reference: FK then IK returns them (cond <= ~60 in that
    box, closures to 1e-12: 6e-11; bound 1e-10)."""
    x, q = mech.forward_kinematics(offsets, return_configuration=True)
    assert np.abs(mech.closure_residual(q)).max() < 1e-12
    assert np.abs(mech.inverse_kinematics(x) - offsets).max() < 1e-10


def test_warm_started_assembly_tracks_a_motor_path(mech, robot):
    """assemble warm-started from the previous sample along a motor path, as a 1 kHz loop
    would: every sample closes onto the closed-form configuration (FK_TOL)."""
    q = mech.q_reference
    for t in np.linspace(0, 1, 50):
        pose = hexarot.NOMINAL_POSE + np.array([0.05, -0.03, 0.04, 0.1, -0.1, 0.15]) * t
        q = mech.assemble(robot.inverse_kinematics(pose), guess=q)
        within(np.abs(q - _q(robot, pose)).max(), FK_TOL, "warm assemble")


def _state(robot, rng):
    pose = random_pose(rng, robot)
    rate = rng.uniform(-0.3, 0.3, 6)
    q, qd = robot.state(pose, rate)
    return pose, rate, robot.to_pinocchio(q), robot.to_pinocchio(qd)


def test_forward_dynamics_equals_the_kkt_solution_and_hexarots_solver(mech, robot, rng):
    """Same model, same q. Against a dense KKT solve of M a + J^T lam = S^T tau - h,
    J a = -J_dot v (round-off on accelerations ~50 rad/s^2: measured <= 6.5e-13 over 20
    seeds x 3 states, both numpy kernel sets; bound 1e-11, 15x).

    hexarot's ConstrainedSolver runs ONE proximal iteration from lambda = 0: it solves
    (D + mu I) lam' = D lam with the Delassus matrix D = J M^-1 J^T, so it is the KKT solution
    plus the regularisation's first-order term mu M^-1 J^T D^-1 lam (the next, mu^2 |D^-1|^2
    |lam| ~ 1e-22, is below round-off). That term is 1e-10 to 2.3e-9 here (it grows with the
    closure forces and cond D, up to 40): a fixed bound on |a - a_hexarot| either fails on
    some seeds (1e-9 did on 2 of 20) or cannot see a 1e-10 error. Predicted, the difference
    is round-off: measured <= 4.9e-13 over 20 seeds x 3 states, both kernel sets; bound 1e-11
    (20x). Accelerations 1e-12 (relative) off, 2e-10 rad/s^2, fail; 1e-9 passed them."""
    mu = robot.solver.prox.mu
    for _ in range(3):
        _, _, q, v = _state(robot, rng)
        tau = rng.uniform(-20, 20, 6)
        a = mech.forward_dynamics(q, v, tau)
        jac, m = mech.closure_jacobian(q), mech.mass_matrix(q)
        kkt = np.block([[m, jac.T], [jac, np.zeros((18, 18))]])
        rhs = np.concatenate([mech.generalized_torque(tau) - mech.nonlinear_effects(q, v),
                              -mech.closure_bias(q, v)])
        sol = np.linalg.solve(kkt, rhs)
        a_kkt, lam = sol[:24], sol[24:]
        within(np.abs(a - a_kkt).max(), 1e-11, "core fd vs kkt")
        a_ref, _ = robot.constrained_forward_dynamics(robot.from_pinocchio(q),
                                                      robot.from_pinocchio(v), tau)
        minv_jt = np.linalg.solve(m, jac.T)
        proximal = mu * minv_jt @ np.linalg.solve(jac @ minv_jt, lam)
        within(np.abs(a + proximal - robot.to_pinocchio(a_ref)).max(), 1e-11,
               "core fd vs hexarot")


def test_task_space_dynamics_equals_eq_14(mech, robot, rng):
    """(M_bar, h_bar, B_bar) from the generic projection (pseudo-inverse of [J; J_task])
    against hexarot's T = [I; -J_d^-1 J_a], and the inverse dynamics: the same quantities
    by two routes, round-off apart. Measured 3e-14 (M_bar), 1.6e-13 (h_bar, ~60 N),
    1e-14 (B_bar), 8e-14 (tau, rho); bounds 1e-12 and 1e-11."""
    for _ in range(3):
        pose, rate, q, v = _state(robot, rng)
        tsd = mech.task_space_dynamics(q, v)
        m_bar, h_bar, b_bar = robot.task_space_dynamics(pose, rate)
        within(np.abs(tsd.M_bar - m_bar).max(), 1e-12, "M_bar")
        within(np.abs(tsd.h_bar - h_bar).max(), 1e-11, "h_bar")
        within(np.abs(tsd.B_bar - b_bar).max(), 1e-12, "B_bar")
        acc = rng.uniform(-1, 1, 6)
        res = mech.inverse_dynamics(q, v, acc)
        tau, forces = robot.inverse_dynamics(pose, rate, acc, return_forces=True)
        within(np.abs(res.tau - tau).max(), 1e-11, "core id tau")
        # the same convention: force on the leg (frame_a) side, world axes
        within(np.abs(res.closure_forces.reshape(6, 3) - forces).max(), 1e-11, "core id rho")


def test_energy_and_jacobians_equal_hexarots(mech, robot, rng):
    pose, rate, q, v = _state(robot, rng)
    kin, pot = mech.energy(q, v)
    ref_kin, ref_pot = robot.energy(pose, rate)
    assert abs(kin - ref_kin) < 1e-12 and abs(pot - ref_pot) < 1e-12  # the same calls
    # motor-to-pose rates: a least-squares solve against hexarot's block solves (measured
    # 4e-15; bound 1e-12)
    within(np.abs(mech.actuator_task_jacobian(q) - robot.motor_jacobian(pose)).max(), 1e-12,
           "actuator-task J")
    # hexarot's closure Jacobian (paper order, world axes, leg minus platform) is ours: the
    # same Pinocchio frame Jacobians (measured: equal to the bit); entries are unit vectors
    # and lever arms <= 1 m, so another order of the same few products moves them by ulps of
    # 1 (2.2e-16): atol 1e-14 = 45 ulp
    jac = robot.constraint_jacobian(robot.from_pinocchio(q))
    np.testing.assert_allclose(mech.closure_jacobian(q), robot.to_pinocchio(jac), atol=1e-14)


def test_the_v1_sidecar_reads_into_the_same_mechanism(mech):
    """hexarot-closures/1 (no reference): its reference is closed from all-zero joints,
    which lands on the same assembly; every other field maps across."""
    old = core.load_mechanism(V1)
    assert old.description.format == core.FORMAT_V1
    assert old.closure_names == mech.closure_names
    assert old.actuated_joints == mech.actuated_joints
    assert old.task == mech.task
    assert old.mobility == 6
    within(np.abs(old.q_reference - mech.q_reference).max(), 1e-10, "v1 reference")


def test_warm_assembly_on_a_1khz_path_needs_few_residual_evaluations(mech, monkeypatch):
    """The cost of a warm-started assemble is its residual evaluations (~10 us each; no
    factorisation while the cached step matrix is within warm_radius). Along a 1 kHz motor
    path (0.1 rad, 0.5 Hz excursions) the first-order prediction plus chord steps take 3.7
    evaluations per sample (measured; a prediction of the wrong sign exceeds the bound).
    Bound 4.2."""
    count = [0]
    residual = mech._closure_residual

    def counting(q):
        count[0] += 1
        return residual(q)

    monkeypatch.setattr(mech, "_closure_residual", counting)
    t = np.arange(500) * 1e-3
    path = 0.1 * np.sin(2 * np.pi * 0.5 * t[:, None] + np.arange(6)[None])
    q = mech.q_reference
    for motors in path:
        q = mech.assemble(motors, q)
    assert np.abs(residual(q)).max() < 1e-12
    assert count[0] / len(path) < 4.2, count[0] / len(path)
