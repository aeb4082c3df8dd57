"""Constrained dynamics: eq. (8), its reduction (eqs. 10-14), Pinocchio's solver, the physics."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import random_pose, within

import hexarot
from hexarot.simulation import Plant, simulate

EPS = np.finfo(float).eps


def _state(robot, rng, rate_scale=0.3):
    pose = random_pose(rng, robot)
    rate = rng.normal(size=6) * rate_scale
    return pose, rate


def _richardson(f, h):
    """df/dt at 0 from central differences at h and h/2: O(h^4) truncation."""
    coarse = (f(h) - f(-h)) / (2 * h)
    fine = (f(h / 2) - f(-h / 2)) / h
    return (4 * fine - coarse) / 3


def test_mass_matrices_symmetric_positive_definite(robot, rng):
    for _ in range(5):
        pose, rate = _state(robot, rng)
        q, qdot = robot.state(pose, rate)
        fm = robot.full_model(q, qdot)
        # exactly symmetric (the binding mirrors CRBA's upper triangle): eigvalsh below reads
        # one triangle only, so an asymmetric M would pass it unseen
        np.testing.assert_array_equal(fm.M, fm.M.T)
        assert np.linalg.eigvalsh(fm.M).min() > 0
        # the library symmetrises T^T M T; the product before that must already be symmetric
        # to round-off: a 24-term sum in each product, bound 2 * 24 eps relative (measured
        # 5e-17). The values of M_bar are checked against an independent kinetic-energy sum
        # in test_energy.py.
        tsm = robot.dynamics.task_space(q, qdot)
        raw = tsm.T.T @ fm.M @ tsm.T
        scale = np.abs(raw).max()
        within(np.abs(raw - raw.T).max() / scale, 48 * EPS, "M_bar symmetry")
        within(np.abs(tsm.M_bar - raw).max() / scale, 48 * EPS, "M_bar = T^T M T")
        assert np.linalg.eigvalsh(tsm.M_bar).min() > 0


def test_reduced_model_agrees_with_pinocchio_constraint_dynamics(robot, rng):
    """Bounds relative to the largest entry; measured worst over 200 seeds x 10 states:
    reduction vs constraintDynamics 4.7e-12 (bound 3e-11), KKT 9e-15 (6e-14), multipliers vs
    Pinocchio's closure forces 3.5e-12 (3e-11)."""
    for _ in range(10):
        pose, rate = _state(robot, rng)
        tau = rng.normal(size=6) * 10
        acc = robot.forward_dynamics(pose, rate, tau)
        q, qdot = robot.state(pose, rate)
        qdd_pin, forces = robot.constrained_forward_dynamics(q, qdot, tau)
        scale = np.abs(acc).max()
        within(np.abs(qdd_pin[:6] - acc).max() / scale, 3e-11, "reduced vs constraintDynamics")
        # the multipliers of eq. (8) are the closure forces Pinocchio reports
        qdd_kkt, rho = robot.multipliers(q, qdot, tau)
        within(np.abs(qdd_kkt[:6] - acc).max() / scale, 6e-14, "reduced vs KKT")
        within(np.abs(rho.reshape(6, 3) - forces).max() / np.abs(forces).max(), 3e-11,
               "KKT multipliers vs Pinocchio forces")


def test_forward_then_inverse_dynamics_is_identity(robot, rng):
    """Two 6x6 solves and the block solves for rho: round-off only. Measured worst over 200
    seeds x 5 states: 1.1e-15 (torques), 2.3e-15 (forces), relative to the largest entry;
    bounds 1e-14 and 2e-14."""
    for _ in range(5):
        pose, rate = _state(robot, rng)
        tau = rng.normal(size=6) * 10
        acc = robot.forward_dynamics(pose, rate, tau)
        back, forces = robot.inverse_dynamics(pose, rate, acc, return_forces=True)
        within(np.abs(back - tau).max() / np.abs(tau).max(), 1e-14, "inverse(forward) torques")
        q, qdot = robot.state(pose, rate)
        _, rho = robot.multipliers(q, qdot, tau)
        within(np.abs(forces - rho.reshape(6, 3)).max() / np.abs(rho).max(), 2e-14,
               "inverse dynamics forces vs KKT")


def test_static_balance_is_virtual_work(robot, rng):
    """Holding torques equal the potential's gradient mapped through the kinematics:
    d(alpha)/d(pose)^T tau = dV/d(pose), both derivatives by Richardson differences of
    functions independent of the dynamics (the closed-form IK, Pinocchio's potential energy).
    Measured worst over 200 seeds 2.5e-12 relative to |dV/dx|; bound 3e-11."""
    pose = random_pose(rng, robot)
    tau = robot.inverse_dynamics(pose, np.zeros(6), np.zeros(6))
    h = 1e-4
    grad_v = np.array([_richardson(lambda t, e=e: robot.energy(pose + t * e, np.zeros(6))[1], h)
                       for e in np.eye(6)])
    dalpha = np.column_stack([_richardson(lambda t, e=e: robot.inverse_kinematics(pose + t * e),
                                          h) for e in np.eye(6)])
    within(np.abs(dalpha.T @ tau - grad_v).max() / np.abs(grad_v).max(), 3e-11,
           "static balance")


def test_power_balance(robot, rng):
    """d(kinetic + potential)/dt equals the motor power tau . alpha_dot. The energy is
    Pinocchio's (not the reduction's); its rate by Richardson differences along the pose path.
    Measured worst over 200 seeds 1.2e-10 relative to sum |tau_i alpha_dot_i|; bound 1e-9."""
    pose, rate = _state(robot, rng)
    tau = rng.normal(size=6) * 5
    acc = robot.forward_dynamics(pose, rate, tau)

    def energy_at(t):
        return sum(robot.energy(pose + rate * t + 0.5 * acc * t * t, rate + acc * t))

    de_dt = _richardson(energy_at, 1e-4)
    _, qdot = robot.state(pose, rate)
    power = tau @ qdot[6:12]
    within(abs(de_dt - power) / np.abs(tau * qdot[6:12]).sum(), 1e-9, "power balance")


def _energy(robot, plant):
    q, v = plant.configuration(), plant.velocity()
    return sum(robot.dynamics.energy(q, v))


def test_energy_conserved_without_gravity_rk4():
    """A slow free motion (rates ~0.2 rad/s, 1 ms steps): RK4's energy error per step
    ~ (dt / 5 s)^5 is far below round-off, so what is left is round-off: measured 9e-16
    relative over 500 steps; bound 3e-14 (random-walk round-off sqrt(500) eps = 5e-15, x6)."""
    robot = hexarot.load(geometry=hexarot.DEFAULT_GEOMETRY.replace(gravity=0.0))
    plant = Plant(robot, dt=1e-3, integrator="rk4")
    plant.reset(hexarot.NOMINAL_POSE, [0.05, -0.04, 0.03, 0.2, -0.1, 0.15])
    e0 = _energy(robot, plant)
    for _ in range(500):
        plant.step(np.zeros(6))
    within(abs(_energy(robot, plant) - e0) / e0, 3e-14, "free-motion energy")
    # the plant projects onto the closure every 20 steps: what is left is at most 20 steps of
    # drift, each ~1e-16 m of round-off on 0.5 m lengths (RK4's truncation on this slow motion
    # is far below), 2e-15 m; bound 1e-14 m, 5x that (measured 1.4e-16 m)
    within(plant.closure_residuals().max(), 1e-14, "free-motion closure")


def test_energy_conserved_in_a_short_fall_rk4(robot):
    """0.15 s passive fall: the energy error, relative to the kinetic energy gained (the
    potential's zero is arbitrary), measured 2.5e-10; bound 3e-9."""
    plant = Plant(robot, dt=1e-3, integrator="rk4")
    plant.reset(hexarot.NOMINAL_POSE)
    e0 = _energy(robot, plant)
    for _ in range(150):
        plant.step(np.zeros(6))
    assert plant.pose[2] < hexarot.NOMINAL_POSE[2] - 0.02  # it did fall (by 0.095 m)
    kinetic = robot.dynamics.energy(plant.configuration(), plant.velocity())[0]
    within(abs(_energy(robot, plant) - e0) / kinetic, 3e-9, "fall energy")


def test_simulated_work_equals_energy_change(robot, rng):
    """Under a torque held for the whole run the motor work is exactly tau . (alpha_end -
    alpha_start), so the energy gained must match it up to the integrator's own error (RK4,
    1 ms, 0.2 s): measured worst over 200 seeds 1.7e-10 J (work 0.004-2.8 J); bound 2e-9 J."""
    plant = Plant(robot, dt=1e-3, integrator="rk4")
    plant.reset(hexarot.NOMINAL_POSE)
    hold = robot.inverse_dynamics(hexarot.NOMINAL_POSE, np.zeros(6), np.zeros(6))
    tau = hold + rng.normal(size=6) * 0.5
    e0, alpha0 = _energy(robot, plant), plant.motor_angles
    for _ in range(200):
        plant.step(tau)
    work = tau @ (plant.motor_angles - alpha0)
    within(abs(_energy(robot, plant) - e0 - work), 2e-9, "work = energy change")


# Closure bounds: for ab2 and heun 1e-6 m is the documented claim (README: the projection
# policy, drift_bound 7e-7, keeps residuals below 1e-6 m; measured up to 8.7e-7 m on the step
# study with heun). RK4: measured 7e-12 m on the sine drive and at most 4.3e-10 m on the
# paper's studies (the step); bounds 1e-10 and 1e-9.
@pytest.mark.parametrize("integrator, bound", [("ab2", 1e-6), ("heun", 1e-6), ("rk4", 1e-10)])
def test_closure_stays_closed(robot, integrator, bound):
    hold = robot.inverse_dynamics(hexarot.NOMINAL_POSE, np.zeros(6), np.zeros(6))
    res = simulate(robot, hexarot.NOMINAL_POSE, lambda t, p: hold + np.sin(5 * t), 0.5,
                   pose_rate0=[0.05, 0, 0, 0, 0.2, 0], integrator=integrator, check_every=1)
    within(np.nanmax(res.closure_residual), bound, f"closure {integrator}")


@pytest.mark.parametrize("scenario", ["circle", "rotation", "step"])
@pytest.mark.parametrize("integrator, bound", [("ab2", 1e-6), ("heun", 1e-6), ("rk4", 1e-9)])
def test_closure_on_the_papers_studies(robot, scenario, integrator, bound):
    """The plant under the paper's controller, 1 ms steps, residual checked every step
    (before any projection)."""
    from hexarot.studies import run_scenario

    res = run_scenario(scenario, model=robot, integrator=integrator, check_every=1)
    assert res.ok, res.status
    within(np.nanmax(res.closure_residual), bound, f"closure {scenario} {integrator}")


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
    per step) gives RK4's error: measured difference 0.033 %; bound 0.3 %."""
    from hexarot.studies import run_scenario

    def err(integrator):
        res = run_scenario("rotation", model=robot, integrator=integrator, duration=1.0)
        return np.abs(res.error[res.t > 0.5, 3:]).max()

    within(abs(err("ab2") / err("rk4") - 1), 3e-3, "ab2 vs rk4 hold error")


def test_affine_model_includes_friction_and_the_external_wrench(robot, rng):
    plant = Plant(robot, damping=0.3)
    plant.external_wrench = lambda t: np.array([5.0, -3.0, 20.0, 0.4, -0.2, 0.1]) * (1 + t)
    pose, rate = _state(robot, rng)
    plant.reset(pose, rate, time=0.25)
    tau = rng.normal(size=6) * 5
    a0, g = plant.affine()
    acc = plant.acceleration(plant.q, plant.v, tau)
    # one factorisation, two back-solves: round-off (measured worst over 200 seeds 3.4e-15
    # relative; bound 2e-14)
    within(np.abs(a0 + g @ tau - acc).max() / np.abs(acc).max(), 2e-14, "affine vs direct")
    # and they matter: without them the accelerations differ (their size and sign are checked
    # in test_energy.py)
    bare = Plant(robot)
    bare.reset(pose, rate)
    assert np.abs(bare.acceleration(bare.q, bare.v, tau) - acc).max() > 1e-2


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
    # exact: one code path on the same state in one process; a kept history changes q by far
    # more than round-off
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
    np.testing.assert_array_equal(moved.v, fresh.v)  # exact, as above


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
