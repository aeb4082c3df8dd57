"""Constrained dynamics: eq. (8), its reduction (eqs. 10-14), Pinocchio's solver, the physics."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import random_pose

import hexarot
from hexarot.simulation import Plant, simulate


def _state(robot, rng, rate_scale=0.3):
    pose = random_pose(rng, robot)
    rate = rng.normal(size=6) * rate_scale
    return pose, rate


def test_mass_matrices_symmetric_positive_definite(robot, rng):
    for _ in range(5):
        pose, rate = _state(robot, rng)
        q, qdot = robot.state(pose, rate)
        fm = robot.full_model(q, qdot)
        np.testing.assert_allclose(fm.M, fm.M.T, atol=1e-14)
        assert np.linalg.eigvalsh(fm.M).min() > 0
        m_bar, _, _ = robot.task_space_dynamics(pose, rate)
        np.testing.assert_allclose(m_bar, m_bar.T, rtol=1e-12, atol=1e-12)
        assert np.linalg.eigvalsh(m_bar).min() > 0


def test_reduced_model_agrees_with_pinocchio_constraint_dynamics(robot, rng):
    for _ in range(10):
        pose, rate = _state(robot, rng)
        tau = rng.normal(size=6) * 10
        acc = robot.forward_dynamics(pose, rate, tau)
        q, qdot = robot.state(pose, rate)
        qdd_pin, forces = robot.constrained_forward_dynamics(q, qdot, tau)
        np.testing.assert_allclose(qdd_pin[:6], acc, rtol=1e-9, atol=1e-9 * np.abs(acc).max())
        # the multipliers of eq. (8) are the closure forces Pinocchio reports
        qdd_kkt, rho = robot.multipliers(q, qdot, tau)
        np.testing.assert_allclose(qdd_kkt[:6], acc, rtol=1e-9, atol=1e-9 * np.abs(acc).max())
        np.testing.assert_allclose(rho.reshape(6, 3), forces, rtol=1e-8,
                                   atol=1e-8 * np.abs(forces).max())


def test_forward_then_inverse_dynamics_is_identity(robot, rng):
    for _ in range(5):
        pose, rate = _state(robot, rng)
        tau = rng.normal(size=6) * 10
        acc = robot.forward_dynamics(pose, rate, tau)
        back, forces = robot.inverse_dynamics(pose, rate, acc, return_forces=True)
        np.testing.assert_allclose(back, tau, rtol=1e-9, atol=1e-9)
        q, qdot = robot.state(pose, rate)
        _, rho = robot.multipliers(q, qdot, tau)
        np.testing.assert_allclose(forces, rho.reshape(6, 3), rtol=1e-8, atol=1e-7)


def test_static_balance_is_virtual_work(robot, rng):
    """Holding torques equal the potential's gradient mapped through the kinematics."""
    pose = random_pose(rng, robot)
    tau = robot.inverse_dynamics(pose, np.zeros(6), np.zeros(6))
    h = 1e-6
    grad_v = np.array([
        (robot.energy(pose + h * e, np.zeros(6))[1] - robot.energy(pose - h * e, np.zeros(6))[1])
        / (2 * h) for e in np.eye(6)
    ])
    dalpha = np.column_stack([
        (robot.inverse_kinematics(pose + h * e) - robot.inverse_kinematics(pose - h * e)) / (2 * h)
        for e in np.eye(6)
    ])
    np.testing.assert_allclose(dalpha.T @ tau, grad_v, rtol=1e-6, atol=1e-5)


def test_power_balance(robot, rng):
    """d(kinetic + potential)/dt equals the motor power tau . alpha_dot."""
    pose, rate = _state(robot, rng)
    tau = rng.normal(size=6) * 5
    acc = robot.forward_dynamics(pose, rate, tau)
    h = 1e-5

    def energy_at(t):
        e = robot.energy(pose + rate * t + 0.5 * acc * t * t, rate + acc * t)
        return e[0] + e[1]

    de_dt = (energy_at(h) - energy_at(-h)) / (2 * h)
    q, qdot = robot.state(pose, rate)
    power = tau @ qdot[6:12]
    assert de_dt == pytest.approx(power, rel=1e-5, abs=1e-6)


def _energy(robot, plant):
    q, v = plant.configuration(), plant.velocity()
    return sum(robot.dynamics.energy(q, v))


def test_energy_conserved_without_gravity_rk4():
    robot = hexarot.load(geometry=hexarot.DEFAULT_GEOMETRY.replace(gravity=0.0))
    plant = Plant(robot, dt=1e-3, integrator="rk4")
    plant.reset(hexarot.NOMINAL_POSE, [0.05, -0.04, 0.03, 0.2, -0.1, 0.15])
    e0 = _energy(robot, plant)
    for _ in range(500):
        plant.step(np.zeros(6))
    assert abs(_energy(robot, plant) - e0) / e0 < 1e-6
    assert plant.closure_residuals().max() < 1e-9


def test_energy_conserved_in_a_short_fall_rk4(robot):
    plant = Plant(robot, dt=1e-3, integrator="rk4")
    plant.reset(hexarot.NOMINAL_POSE)
    e0 = _energy(robot, plant)
    for _ in range(150):
        plant.step(np.zeros(6))
    assert plant.pose[2] < hexarot.NOMINAL_POSE[2] - 0.02  # it did fall
    assert abs(_energy(robot, plant) - e0) / abs(e0) < 1e-6


def test_simulated_work_equals_energy_change(robot, rng):
    """Over a driven run, the integral of tau . alpha_dot equals the energy gained."""
    plant = Plant(robot, dt=1e-3, integrator="rk4")
    plant.reset(hexarot.NOMINAL_POSE)
    hold = robot.inverse_dynamics(hexarot.NOMINAL_POSE, np.zeros(6), np.zeros(6))
    tau = hold + rng.normal(size=6) * 0.5
    e0, work = _energy(robot, plant), 0.0
    for _ in range(200):
        w0 = tau @ plant.motor_rates
        plant.step(tau)
        work += 0.5 * plant.dt * (w0 + tau @ plant.motor_rates)
    assert _energy(robot, plant) - e0 == pytest.approx(work, rel=1e-4, abs=1e-6)


@pytest.mark.parametrize("integrator, bound", [("heun", 1e-6), ("rk4", 1e-9)])
def test_closure_stays_closed(robot, integrator, bound):
    hold = robot.inverse_dynamics(hexarot.NOMINAL_POSE, np.zeros(6), np.zeros(6))
    res = simulate(robot, hexarot.NOMINAL_POSE, lambda t, p: hold + np.sin(5 * t), 0.5,
                   pose_rate0=[0.05, 0, 0, 0, 0.2, 0], integrator=integrator, check_every=1)
    assert np.nanmax(res.closure_residual) < bound


@pytest.mark.parametrize("scenario", ["circle", "rotation", "step"])
@pytest.mark.parametrize("integrator, bound", [("heun", 1e-6), ("rk4", 1e-9)])
def test_closure_on_the_papers_studies(robot, scenario, integrator, bound):
    """The plant under the paper's controller, 1 ms steps, residual checked every step
    (before any projection)."""
    from hexarot.studies import run_scenario

    res = run_scenario(scenario, model=robot, integrator=integrator, check_every=1)
    assert res.ok, res.status
    assert np.nanmax(res.closure_residual) < bound


# ---- errors -------------------------------------------------------------------------
def test_off_manifold_state_is_refused(robot):
    q, qdot = robot.state(hexarot.NOMINAL_POSE, np.zeros(6))
    q[7] += 1e-3
    with pytest.raises(hexarot.InvalidInputError, match="off the constraint manifold"):
        robot.multipliers(q, qdot, np.zeros(6))
    q, qdot = robot.state(hexarot.NOMINAL_POSE, np.zeros(6))
    qdot[6] += 1e-2
    with pytest.raises(hexarot.InvalidInputError, match="off the constraint manifold"):
        robot.constrained_forward_dynamics(q, qdot, np.zeros(6))


@pytest.mark.parametrize("tau", [np.zeros(5), np.full(6, np.nan)])
def test_bad_torque_is_refused(robot, tau):
    with pytest.raises(hexarot.InvalidInputError):
        robot.forward_dynamics(hexarot.NOMINAL_POSE, np.zeros(6), tau)


def test_singular_leg_is_refused(robot):
    """At a leg's reach limit the motors lose control of the platform: a typed error."""
    lo, hi = 0.55, 1.5
    for _ in range(200):  # bisection on Z up to the reach limit
        mid = 0.5 * (lo + hi)
        try:
            robot.inverse_kinematics([0, 0, mid, 0, 0, 0])
            lo = mid
        except hexarot.UnreachablePoseError:
            hi = mid
    with pytest.raises(hexarot.SingularConfigurationError, match="leg"):
        robot.inverse_dynamics([0, 0, lo, 0, 0, 0], np.zeros(6), np.zeros(6))


def test_diverging_simulation_names_time_and_leg(robot):
    with pytest.raises(hexarot.SimulationError, match=r"leg \d.*t = \d") as exc:
        simulate(robot, hexarot.NOMINAL_POSE, lambda t, p: np.zeros(6), 5.0)
    assert exc.value.time is not None and 0 < exc.value.time < 5.0
    res = simulate(robot, hexarot.NOMINAL_POSE, lambda t, p: np.zeros(6), 5.0,
                   raise_on_failure=False)
    assert not res.ok and res.failure_time == exc.value.time
