"""Generic dynamics of hexarot.core on the four-bar and the welded chains: Pinocchio's
constrained forward dynamics, the inverse dynamics, the task-space model and the energy
balance, each against an independent relation."""

from __future__ import annotations

import core_fourbar as fourbar
import numpy as np
import pinocchio as pin
import pytest
from conftest import within

import hexarot
import hexarot.core as core


@pytest.fixture(scope="module")
def fb(tmp_path_factory):
    return core.load_mechanism(fourbar.write(tmp_path_factory.mktemp("fourbar")))


@pytest.fixture(scope="module")
def weld(tmp_path_factory):
    return core.load_mechanism(fourbar.write_weld(tmp_path_factory.mktemp("weld")))


@pytest.fixture(scope="module")
def fweld(tmp_path_factory):
    """The weld on a floating joint: a quaternion in q (nq = nv + 1)."""
    return core.load_mechanism(fourbar.write_floating_weld(tmp_path_factory.mktemp("fweld")))


def _state(mech, rng):
    motors = mech.motor_positions(mech.q_reference) + rng.uniform(-0.3, 0.3, mech.n_actuators)
    q = mech.assemble(motors)
    return q, mech.velocity_from_motors(q, rng.uniform(-1, 1, mech.n_actuators))


@pytest.mark.parametrize("which", ["fb", "weld", "fweld"])
def test_forward_dynamics_solves_the_constrained_lagrange_equations(which, request, rng):
    """a from constraintDynamics satisfies J a + J_dot v = 0 and M a + h - S^T tau lies in
    the range of J^T (its projection on the closure's null space vanishes). Round-off:
    forces ~10 N times eps, through the proximal solver (accuracy 1e-12); measured 2.5e-14
    and 8e-15; bound 1e-12."""
    mech = request.getfixturevalue(which)
    for _ in range(3):
        q, v = _state(mech, rng)
        tau = rng.uniform(-2, 2, mech.n_actuators)
        a = mech.forward_dynamics(q, v, tau)
        jac = mech.closure_jacobian(q)
        within(np.abs(jac @ a + mech.closure_bias(q, v)).max(), 1e-12, f"{which} fd closure")
        gen = mech.mass_matrix(q) @ a + mech.nonlinear_effects(q, v) - mech.generalized_torque(
            tau)
        _, s, vt = np.linalg.svd(jac)
        null = vt[int(np.sum(s > 1e-9 * s[0])):]
        within(np.abs(null @ gen).max(), 1e-12, f"{which} fd lagrange")


@pytest.mark.parametrize("which", ["fb", "weld", "fweld"])
def test_inverse_dynamics_inverts_forward_dynamics(which, request, rng):
    """Torques from inverse_dynamics for a task acceleration, fed to forward_dynamics, give
    that task acceleration back, and the closure forces balance: M a + h = S^T tau + J^T
    lambda. Round-off (measured 6e-15 and 2e-14; bound 1e-12), and for the round trip the
    proximal solver's accuracy 1e-12 on the constraint (measured 1.5e-13; bound 1e-11)."""
    mech = request.getfixturevalue(which)
    q, v = _state(mech, rng)
    # a reachable task acceleration: from motor accelerations (the four-bar's task has 3
    # coordinates for 1 dof, so not every 3-vector is one)
    a_ref = mech.acceleration_from_motors(q, v, rng.uniform(-1, 1, mech.n_actuators))
    task_acc = mech.task_jacobian(q) @ a_ref + mech.task_bias(q, v)
    res = mech.inverse_dynamics(q, v, task_acc)
    within(np.abs(res.a - a_ref).max(), 1e-12, f"{which} id a")
    a = mech.forward_dynamics(q, v, res.tau)
    within(np.abs(a - a_ref).max(), 1e-11, f"{which} id->fd")
    lhs = mech.mass_matrix(q) @ a_ref + mech.nonlinear_effects(q, v)
    rhs = mech.generalized_torque(res.tau) + mech.closure_jacobian(q).T @ res.closure_forces
    within(np.abs(lhs - rhs).max(), 1e-12, f"{which} id balance")


def test_task_space_dynamics_of_the_weld(weld, rng):
    """M_bar x_ddot + h_bar = B_bar tau: the task acceleration from forward dynamics (through
    the task Jacobian and bias) satisfies it for random torques; M_bar is symmetric
    positive definite (round-off through two solves: measured 7e-14; bound 1e-11)."""
    q, v = _state(weld, rng)
    tsd = weld.task_space_dynamics(q, v)
    assert np.all(np.linalg.eigvalsh(tsd.M_bar) > 0)
    for _ in range(3):
        tau = rng.uniform(-2, 2, 6)
        a = weld.forward_dynamics(q, v, tau)
        x_dd = weld.task_jacobian(q) @ a + weld.task_bias(q, v)
        within(np.abs(tsd.M_bar @ x_dd + tsd.h_bar - tsd.B_bar @ tau).max(), 1e-11,
               "weld task-space")


def test_task_space_dynamics_refuses_more_task_coordinates_than_dof(fb):
    q = fb.q_reference
    with pytest.raises(hexarot.SingularConfigurationError, match="3 task coordinates"):
        fb.task_space_dynamics(q, np.zeros(3))


@pytest.mark.parametrize("which", ["fb", "weld", "fweld"])
def test_power_balance(which, request, rng):
    """d(T + V)/dt = tau . motor rates (no friction; closure forces do no work as J v = 0).
    The energy along the second-order Taylor trajectory q(t) = integrate(q, t v + t^2/2 a),
    v + t a, differenced centrally over +-h: its error is O(h^2) (measured 200 h^2 W on the
    four-bar, from h = 1e-2 down to 1e-5), so h = 1e-5 leaves 2e-8 W; round-off
    1e-16 * 5 J / 1e-5 s = 5e-11 W; bound 1e-7 W."""
    mech = request.getfixturevalue(which)
    q, v = _state(mech, rng)
    tau = rng.uniform(-2, 2, mech.n_actuators)
    a = mech.forward_dynamics(q, v, tau)
    h = 1e-5

    def energy(t):
        qt = pin.integrate(mech.model, q, t * v + 0.5 * t * t * a)
        return sum(mech.energy(qt, v + t * a))

    power = (energy(h) - energy(-h)) / (2 * h)
    within(abs(power - tau @ v[mech.actuated_v]), 1e-7, f"{which} power")


def test_forward_dynamics_rejects_bad_torques(fb):
    q = fb.q_reference
    with pytest.raises(hexarot.InvalidInputError, match="tau must have 1 entries"):
        fb.forward_dynamics(q, np.zeros(3), [1.0, 2.0])
    with pytest.raises(hexarot.InvalidInputError, match="non-finite"):
        fb.forward_dynamics(q, np.zeros(3), [np.nan])
    with pytest.raises(hexarot.InvalidInputError, match="off the closure manifold"):
        fb.inverse_dynamics(q + 0.1, np.zeros(3), np.zeros(3))


def test_outputs_are_named_by_joint_and_closure_row(weld, rng):
    q, v = _state(weld, rng)
    res = weld.inverse_dynamics(q, v, np.zeros(6))
    forces = weld.named(res.closure_forces, "closure")
    assert list(forces) == ["weld.x", "weld.y", "weld.z", "weld.rx", "weld.ry", "weld.rz"]
    torques = weld.named(res.tau, "motors")
    assert list(torques) == [f"a{k}_joint" for k in range(6)]
    # exact by construction: named() copies the entry
    assert weld.named(q, "q")["p3_joint"] == q[weld.model.joints[
        weld.model.getJointId("p3_joint")].idx_q]
    with pytest.raises(hexarot.InvalidInputError, match=r"valid kinds.*'closure'"):
        weld.named(q, "joints")
