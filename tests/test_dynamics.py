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


@pytest.mark.parametrize("integrator, bound", [("ab2", 1e-6), ("heun", 1e-6), ("rk4", 1e-9)])
def test_closure_stays_closed(robot, integrator, bound):
    hold = robot.inverse_dynamics(hexarot.NOMINAL_POSE, np.zeros(6), np.zeros(6))
    res = simulate(robot, hexarot.NOMINAL_POSE, lambda t, p: hold + np.sin(5 * t), 0.5,
                   pose_rate0=[0.05, 0, 0, 0, 0.2, 0], integrator=integrator, check_every=1)
    assert np.nanmax(res.closure_residual) < bound


@pytest.mark.parametrize("scenario", ["circle", "rotation", "step"])
@pytest.mark.parametrize("integrator, bound", [("ab2", 1e-6), ("heun", 1e-6), ("rk4", 1e-9)])
def test_closure_on_the_papers_studies(robot, scenario, integrator, bound):
    """The plant under the paper's controller, 1 ms steps, residual checked every step
    (before any projection)."""
    from hexarot.studies import run_scenario

    res = run_scenario(scenario, model=robot, integrator=integrator, check_every=1)
    assert res.ok, res.status
    assert np.nanmax(res.closure_residual) < bound


@pytest.fixture(scope="module")
def staircase_runs(robot):
    """Final states of a driven 0.2 s motion (no projection) per integrator and step. The
    torque is a staircase on a 4 ms grid, so every step size sees the same held torques."""
    def run(integ, dt):
        plant = Plant(robot, dt=dt, integrator=integ, project_every=0)
        plant.reset(hexarot.NOMINAL_POSE, [0.05, -0.04, 0.03, 0.2, -0.1, 0.15])
        hold = robot.inverse_dynamics(hexarot.NOMINAL_POSE, np.zeros(6), np.zeros(6))
        per = int(round(4e-3 / dt))
        for k in range(int(round(0.2 / dt))):
            plant.step(hold + 3.0 * np.sin(20.0 * (k // per) * 4e-3 + np.arange(6)))
        return plant.q.copy()

    return run


@pytest.mark.parametrize("integrator, order", [("ab2", 2), ("heun", 2), ("rk4", 4)])
def test_integrators_converge_at_their_order(staircase_runs, integrator, order):
    """Halving the step divides the error by ~2^order (measured: ab2 4.3 and 4.1, heun 3.9
    and 4.0, rk4 15.6 and 16.8); the reference is RK4 at 0.5 ms."""
    ref = staircase_runs("rk4", 5e-4)
    errors = [np.abs(staircase_runs(integrator, dt) - ref).max() for dt in (4e-3, 2e-3, 1e-3)]
    ratios = np.array(errors[:-1]) / np.array(errors[1:])
    expected = 2.0**order
    assert np.all((ratios > 0.75 * expected) & (ratios < 1.35 * expected)), (errors, ratios)


def test_ab2_resolves_the_zero_order_hold_like_rk4(robot):
    """With plant = model the rotation study's error comes from the 1 kHz hold; a plant that
    does not resolve what happens between samples would not show it. ab2 (one dynamics call
    per step) gives RK4's error to within 1 %; the measured difference is 0.03 %."""
    from hexarot.studies import run_scenario

    def err(integrator):
        res = run_scenario("rotation", model=robot, integrator=integrator, duration=1.0)
        return np.abs(res.error[res.t > 0.5, 3:]).max()

    assert err("ab2") == pytest.approx(err("rk4"), rel=1e-2)


def test_affine_model_includes_friction_and_the_external_wrench(robot, rng):
    plant = Plant(robot, damping=0.3)
    plant.external_wrench = lambda t: np.array([5.0, -3.0, 20.0, 0.4, -0.2, 0.1]) * (1 + t)
    pose, rate = _state(robot, rng)
    plant.reset(pose, rate, time=0.25)
    tau = rng.normal(size=6) * 5
    a0, g = plant.affine()
    np.testing.assert_allclose(a0 + g @ tau, plant.acceleration(plant.q, plant.v, tau),
                               rtol=1e-10, atol=1e-10)
    # and they matter: without them the accelerations differ
    bare = Plant(robot)
    bare.reset(pose, rate)
    assert np.abs(bare.acceleration(bare.q, bare.v, tau) - (a0 + g @ tau)).max() > 1e-2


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


def test_ab2_forgets_its_history_when_the_state_is_set_by_hand(robot, rng):
    """ab2 extrapolates from the previous state; a state assigned from outside must not be
    stepped with the old one's history: it steps as right after a reset."""
    moved, fresh = Plant(robot, integrator="ab2"), Plant(robot, integrator="ab2")
    moved.reset(hexarot.NOMINAL_POSE, rng.normal(size=6) * 0.1)
    tau = robot.inverse_dynamics(hexarot.NOMINAL_POSE, np.zeros(6), np.zeros(6))
    for _ in range(5):
        moved.step(tau)
    pose = random_pose(rng, robot)
    fresh.reset(pose)
    moved.q, moved.v = fresh.q.copy(), fresh.v.copy()
    moved.step(tau)
    fresh.step(tau)
    np.testing.assert_array_equal(moved.q, fresh.q)


def test_ab2_history_follows_the_velocity_too(robot, rng):
    moved, fresh = Plant(robot, integrator="ab2"), Plant(robot, integrator="ab2")
    moved.reset(hexarot.NOMINAL_POSE)
    tau = robot.inverse_dynamics(hexarot.NOMINAL_POSE, np.zeros(6), np.zeros(6))
    for _ in range(5):
        moved.step(tau)
    fresh.reset(hexarot.NOMINAL_POSE, rng.normal(size=6) * 0.2)
    moved.v = fresh.v.copy()  # only the velocity is set by hand
    fresh.q = moved.q.copy()
    moved.step(tau)
    fresh.step(tau)
    np.testing.assert_array_equal(moved.v, fresh.v)


def test_reset_forgets_the_previous_run(robot):
    """A reused plant starts clean: no residual of the previous run's last projections."""
    plant = Plant(robot, integrator="ab2")
    plant.reset(hexarot.NOMINAL_POSE, [0.1, 0.0, 0.3, 0.3, -0.2, 0.3])
    for _ in range(60):
        plant.step(np.zeros(6))  # a fall: projections remove real drift
    assert plant._unprojected is not None and plant._unprojected.max() > 1e-9
    plant.reset(hexarot.NOMINAL_POSE)
    assert plant.closure_check().max() < 1e-12


@pytest.mark.parametrize("integrator", ["ab2", "heun", "rk4"])
def test_a_diverging_open_loop_run_is_a_result_not_a_crash(robot, integrator):
    """Torques far beyond the motors' make the loops come apart: reported with its time and
    cause (not a raw linear-algebra error from the projection), and no later when the legs
    are checked more often."""
    hold = robot.inverse_dynamics(hexarot.NOMINAL_POSE, np.zeros(6), np.zeros(6))
    times = []
    for check_every in (1, 25, 200):
        res = simulate(robot, hexarot.NOMINAL_POSE,
                       lambda t, p: hold + 1e4 * np.sin(t * np.arange(1, 7)), 0.5,
                       integrator=integrator, check_every=check_every, raise_on_failure=False)
        assert not res.ok and ("broke" in res.status or "diverged" in res.status), res.status
        times.append(res.failure_time)
    assert times[0] <= min(times[1:]) < 0.1
