"""Sliding-mode control (eqs. 15-22), the baselines, and the closed loop."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import random_pose

import hexarot
from hexarot.closed_loop import run_closed_loop
from hexarot.control import (
    ComputedTorqueController,
    Measurement,
    MotorPDController,
    SlidingModeController,
    SlidingModeGains,
)
from hexarot.studies import run_scenario, sag_estimate, summarize
from hexarot.trajectories import Circle, Constant, Rotation


def test_gains_default_to_the_paper_and_validate():
    g = SlidingModeGains()
    # exact by construction: the defaults are the decimal constants themselves, broadcast
    np.testing.assert_array_equal(g.lam_vec, 10.0)
    np.testing.assert_array_equal(g.k_vec, 100.0)
    assert g.phi == 0.5 and g.switching == "sat"
    kp, kd = g.equivalent_pd()
    np.testing.assert_allclose(kp, 2000.0)
    np.testing.assert_allclose(kd, 210.0)
    with pytest.raises(hexarot.InvalidInputError, match="available are"):
        SlidingModeGains(switching="bang")
    with pytest.raises(hexarot.InvalidInputError):
        SlidingModeGains(k=-1.0)


@pytest.mark.parametrize("switching", ["sign", "sat", "tanh"])
def test_smc_torque_is_the_papers_formula(robot, rng, switching):
    """Eqs. (21)-(22) written out with M_bar, h_bar, B_bar of the numpy reduction."""
    pose, rate = random_pose(rng, robot), rng.normal(size=6) * 0.2
    traj = Circle()
    g = SlidingModeGains(switching=switching)
    ctrl = SlidingModeController(robot, traj, g)
    t = 0.37
    tau = ctrl(Measurement(t, pose, rate))
    q_des, v_des, a_des = traj(t)
    m_bar, h_bar, b_bar = robot.task_space_dynamics(pose, rate)
    e, de = pose - q_des, rate - v_des
    s = 10.0 * e + de
    sw = {"sign": np.sign(s), "sat": np.clip(s / 0.5, -1, 1), "tanh": np.tanh(s / 0.5)}[switching]
    tau_hat = np.linalg.solve(b_bar, m_bar @ (a_des - 10.0 * de) + h_bar)
    expected = tau_hat - np.linalg.solve(b_bar, m_bar @ (100.0 * sw))
    # the same formula through another path (compiled law vs numpy solves): round-off,
    # measured <= 8e-13 of max|tau| over 5 poses x 3 laws; x 12
    np.testing.assert_allclose(tau, expected, rtol=0, atol=1e-11 * np.abs(expected).max())


def test_smc_gives_the_reaching_law(robot, rng):
    """With plant = model, S_dot = -K sw(S) (eq. 23): the Lyapunov derivative is negative."""
    pose, rate = random_pose(rng, robot), rng.normal(size=6) * 0.3
    traj = Rotation()
    ctrl = SlidingModeController(robot, traj, SlidingModeGains(switching="sign"))
    t = 0.8
    tau = ctrl(Measurement(t, pose, rate))
    acc = robot.forward_dynamics(pose, rate, tau)
    q_des, v_des, a_des = traj(t)
    s = 10.0 * (pose - q_des) + (rate - v_des)
    s_dot = 10.0 * (rate - v_des) + (acc - a_des)
    # round-off of forward dynamics against the law's terms of size K = 100: measured
    # <= 2.1e-10 over 5 draws; x 10
    np.testing.assert_allclose(s_dot, -100.0 * np.sign(s), atol=2e-9)
    assert s @ s_dot < 0


def test_computed_torque_holds_a_pose_exactly(robot):
    """Plant = model at rest on target: the model-based law cancels gravity exactly."""
    target = Constant(tuple(hexarot.NOMINAL_POSE))
    res = run_closed_loop(robot, ComputedTorqueController(robot, target), 0.5)
    assert res.ok, res.status
    # only round-off drives it off: at most an ulp of the 0.55 m pose per step over 500
    # steps, 500 * eps * 0.55 m = 6e-14 (measured 5e-19)
    assert np.abs(res.error).max() < 500 * np.finfo(float).eps * 0.55


def test_motor_pd_sags_by_its_static_deflection(robot):
    """Without gravity compensation a motor PD settles where kp (alpha_0 - alpha) equals
    the holding torque there: the pose p = FK(alpha_0 - tau_hold(p) / kp), a fixed point
    (a contraction by ~2 % per pass: 10 passes reach round-off). To first order the offset is
    J_m kp^-1 tau_hold."""
    nominal, zero = hexarot.NOMINAL_POSE, np.zeros(6)
    target = Constant(tuple(nominal))
    ctrl = MotorPDController(robot, target)
    res = run_closed_loop(robot, ctrl, 2.0)
    assert res.ok, res.status
    alpha0, settled = robot.inverse_kinematics(nominal), nominal.copy()
    for _ in range(10):
        settled = robot.forward_kinematics(
            alpha0 - robot.inverse_dynamics(settled, zero, zero) / ctrl.kp, guess=settled)
    exact = settled - nominal
    assert exact[2] < -1e-3  # it sags, by millimetres
    # the simulation's last sample: the transient's remainder at 2 s, measured 1.25e-11 m;
    # x 16
    np.testing.assert_allclose(res.error[-1], exact, rtol=0, atol=2e-10)
    # the first-order estimate misses by the second-order term: measured 1.2 % of the
    # offset; x 2
    hold = robot.inverse_dynamics(nominal, zero, zero)
    first = robot.motor_jacobian(nominal) @ (-hold / ctrl.kp)
    np.testing.assert_allclose(first, exact, rtol=0, atol=0.025 * np.abs(exact).max())


def test_torque_limit_saturates_and_is_reported(robot):
    ctrl = SlidingModeController(robot, Circle(), torque_limit=1.0)
    res = run_closed_loop(robot, ctrl, 0.05)
    assert res.saturated_steps > 0
    assert np.nanmax(np.abs(res.tau)) <= 1.0 + 1e-12


def test_control_rate_must_divide_the_step(robot):
    with pytest.raises(hexarot.InvalidInputError, match="whole number"):
        run_closed_loop(robot, SlidingModeController(robot, Circle()), 0.1, rate=300.0,
                        dt=1e-3)
    res = run_closed_loop(robot, SlidingModeController(robot, Circle()), 0.1, rate=300.0)
    assert res.ok and res.dt == pytest.approx(1.0 / 1200.0)


def test_circle_error_below_paper_bound(robot):
    """Table II, plant = model, 1 kHz ZOH: steady-state position error below 0.3 mm."""
    res = run_scenario("circle", model=robot, duration=1.6)
    s = summarize(res, "circle")
    assert res.ok, res.status
    assert s["max_position_error_m"] < 0.3e-3  # the paper's bound
    # regression fence on hexarot's own figure: measured 5.98e-6 m; x 2
    assert s["max_position_error_m"] < 1.2e-5
    # the projection keeps the loops closed: measured 6.0e-7 m; x 1.7
    assert s["max_closure_residual_m"] < 1e-6


def test_sag_estimate_matches_simulation(robot):
    """Inside the boundary layer a heavier plant settles with the analytic offset."""
    plant = hexarot.load(platform_mass=15.0)
    target = Constant(tuple(hexarot.NOMINAL_POSE))
    res = run_closed_loop(plant, SlidingModeController(robot, target), 2.5)
    assert res.ok, res.status
    est = sag_estimate(robot, plant, hexarot.NOMINAL_POSE)
    assert est[2] < -1e-3  # it sags, by millimetres
    # three passes of the fixed point leave a third-order error: measured 1.5e-8 m (5.5e-6
    # of the offset); x 10
    np.testing.assert_allclose(res.error[-1], est, rtol=0, atol=1.5e-7)


def test_rotation_error_is_set_by_the_sampling(robot):
    """Table III, plant = model: the orientation error scales with the control period; the
    paper's 2e-5 rad holds at 4 kHz (at 1 kHz hexarot measures ~2.0e-5 rad, on the bound)."""
    errs = {}
    for rate in (1000.0, 4000.0):
        res = run_scenario("rotation", model=robot, rate=rate, integrator="rk4")
        assert res.ok, res.status
        errs[rate] = summarize(res, "rotation")["max_orientation_error_rad"]
    assert errs[4000.0] < 2e-5
    # first order in the period: ratio 4; measured 3.89 (the O(T^2) remainder); x 2 margin
    # on that 2.7 % deviation
    assert errs[1000.0] / errs[4000.0] == pytest.approx(4.0, rel=0.06)


# "No overshoot" (the paper): up to 30 kg what hexarot measures is round-off of the settled
# pose (<= 4.3e-12 of the step); at 45 kg a real 9.8e-7 rad excursion of phi (a coordinate
# with no step, so absolute); at 60 kg with K = 150, 2.1e-8. Bounds: 10 x measured.
@pytest.mark.parametrize(("mass", "bound"), [(6.0, 5e-11), (15.0, 5e-11), (30.0, 5e-11),
                                             (45.0, 1e-5)])
def test_step_without_overshoot_with_the_papers_gains(robot, mass, bound):
    plant = robot if mass == 6.0 else hexarot.load(platform_mass=mass)
    res = run_scenario("step", plant=plant, model=robot)
    s = summarize(res, "step")
    assert s["completed"] and s["at_rest"], s["status"]
    assert max(s["overshoot"].values()) < bound


def test_step_at_60kg_with_the_papers_gains_is_a_result_not_a_crash(robot):
    """On hexarot's geometry the paper's K = 100 lets the 60 kg platform reach a parallel
    singularity during the transient: reported with its time, not raised."""
    res = run_scenario("step", plant=hexarot.load(platform_mass=60.0), model=robot)
    assert not res.ok and res.cause == "singularity" and 0 < res.failure_time < 3.0


@pytest.mark.parametrize(("mass", "bound"), [(6.0, 5e-11), (60.0, 2e-7)])
def test_step_holds_every_mass_with_k_150(robot, mass, bound):
    """The smallest change found by `hexarot reproduce`: K = 150 (Lambda, Phi kept)."""
    plant = robot if mass == 6.0 else hexarot.load(platform_mass=mass)
    res = run_scenario("step", plant=plant, model=robot, gains=SlidingModeGains(k=150.0))
    s = summarize(res, "step")
    assert s["completed"] and s["at_rest"], s["status"]
    assert max(s["overshoot"].values()) < bound  # (see the bounds above)


def test_external_wrench_sags_by_the_boundary_layer_offset(robot):
    """A constant downward force F on the platform, inside the layer: the offset e solves
    e = Phi M_bar(target + e)^-1 F / (K Lambda), as for a heavier platform (a contraction:
    8 passes reach round-off)."""
    target = Constant(tuple(hexarot.NOMINAL_POSE))
    push = np.array([0.0, 0.0, -50.0, 0.0, 0.0, 0.0])
    res = run_closed_loop(robot, SlidingModeController(robot, target), 2.5,
                          wrench=lambda t: push)
    assert res.ok, res.status
    predicted = np.zeros(6)
    for _ in range(8):
        m_bar, _, _ = robot.task_space_dynamics(hexarot.NOMINAL_POSE + predicted, np.zeros(6))
        predicted = 0.5 * np.linalg.solve(m_bar, push) / (100.0 * 10.0)
    assert predicted[2] < -1e-3
    # the transient's remainder at 2.5 s: measured 3.5e-14 m; x 11 (the one-pass estimate
    # at the target misses by 2 % of the offset)
    np.testing.assert_allclose(res.error[-1], predicted, rtol=0, atol=4e-13)


def test_sensor_noise_reaches_the_pose_filtered(robot):
    """0.1 mm of pose noise and 1 mm/s of rate noise: the platform stays within a few noise
    standard deviations of the target (the loop low-passes the noise)."""
    target = Constant(tuple(hexarot.NOMINAL_POSE))
    noisy = run_closed_loop(robot, SlidingModeController(robot, target), 0.5,
                            pose_noise=1e-4, rate_noise=1e-3)
    assert noisy.ok, noisy.status
    err = noisy.error[noisy.t > 0.1, :3]
    # measured 2.5e-5 m (a quarter of the 1e-4 m noise sigma: the loop filters it): between
    # a tenth and 4 x that
    assert 2.5e-6 < np.abs(err).max() < 1e-4


def test_fast_solve_reports_the_determinants_sign(rng):
    from hexarot.control.base import solve_with_det_sign

    for _ in range(50):
        g, b = rng.normal(size=(6, 6)), rng.normal(size=6)
        x, sign = solve_with_det_sign(g, b, 0.0)
        np.testing.assert_allclose(g @ x, b, atol=1e-10)
        assert sign == np.sign(np.linalg.det(g))
    with pytest.raises(hexarot.SingularConfigurationError, match="t = 1.5"):
        solve_with_det_sign(np.zeros((6, 6)), b, 1.5)


def test_shared_model_loop_equals_separate_model_calls(robot):
    """When plant and controller are the same model, run_closed_loop computes their affine
    dynamics once per step for both; a hand-written loop where each makes its own call, with
    its own solver, must give the same run to round-off."""
    from hexarot.simulation import Plant

    traj = Circle()
    res = run_closed_loop(robot, SlidingModeController(robot, traj), 0.3)
    ctrl = SlidingModeController(robot, traj)
    plant = Plant(robot, integrator="ab2")  # (run_closed_loop's default)
    plant.reset(traj(0.0)[0])
    for k in range(len(res.t) - 1):
        np.testing.assert_allclose(plant.pose, res.pose[k], rtol=0, atol=1e-11)
        tau = ctrl(Measurement(k * 1e-3, plant.pose, plant.pose_rate, plant.q, plant.v))
        np.testing.assert_allclose(tau, res.tau[k], rtol=1e-12, atol=1e-10)
        plant.step(tau)


def test_event_scan_cuts_at_the_first_event(robot):
    """The block scan finds, among what the controller saw, the earliest event, whichever
    kind it is and however late the scan runs."""
    from hexarot.closed_loop import _EventScan

    n, dt, phi = 400, 1e-3, 0.5
    pose = np.tile(hexarot.NOMINAL_POSE, (n + 1, 1))
    det, s = np.full(n + 1, 1.0), np.full((n + 1, 6), 0.1)
    s[:50] = 3.0  # reaching phase: outside the layer, no loss yet
    det[300:] = -1.0  # singularity at 300
    s[250:, 2] = 2.5  # surface lost at 250 (> 4 Phi = 2 after having entered)
    scan = _EventScan(robot.geometry, pose, det, s, phi, 4.0, dt)
    assert scan(200) is None
    j, msg, cause, t = scan(n)
    assert (j, cause) == (250, "surface") and t == pytest.approx(0.25) and "0.2500" in msg
    pose[120, 2] = 2.0  # far out of reach at 120, and not finite at 180
    pose[180] = np.nan
    j, msg, cause, _ = _EventScan(robot.geometry, pose, det, s, phi, 4.0, dt)(n)
    assert (j, cause) == (120, "workspace") and "leg" in msg
    pose[100] = np.nan
    assert _EventScan(robot.geometry, pose, det, s, phi, 4.0, dt)(n)[:3:2] == (100, "divergence")
    pose[:] = hexarot.NOMINAL_POSE
    j, _, cause, _ = _EventScan(robot.geometry, pose, det, s, None, 4.0, dt)(n)  # no Phi: no S
    assert (j, cause) == (300, "singularity")


def test_check_interval_does_not_change_a_failing_run(robot):
    """A run cut by an event is the same whether it is checked every step or every 200: the
    scan finds the first event in the samples recorded since the last check."""
    heavy = hexarot.load(platform_mass=60.0)
    runs = [run_scenario("step", plant=heavy, model=robot, torque_limit=100.0, check_every=ce)
            for ce in (1, 200)]
    every, sparse = runs
    assert every.cause == sparse.cause == "singularity"
    # exact by construction: check_every only sets when the scan looks at what was recorded,
    # never the arithmetic of a step, so the kept samples are the same operations
    assert (every.status, every.failure_time) == (sparse.status, sparse.failure_time)
    np.testing.assert_array_equal(every.pose, sparse.pose)
    np.testing.assert_array_equal(every.tau, sparse.tau)
    assert every.saturated_steps == sparse.saturated_steps > 0
    # the residual of the kept part is measured again after the cut, not left at t = 0's
    worst = np.nanmax(every.closure_residual)
    assert worst > 1e-9 and np.nanmax(sparse.closure_residual) == pytest.approx(worst, rel=0.5)


def test_a_nan_measurement_is_a_divergence_not_a_torque(robot):
    """sat(S / Phi) of a NaN surface stays NaN in the compiled law, so the controller refuses
    it instead of returning a saturated, finite torque."""
    from hexarot.simulation import Plant

    plant = Plant(robot)
    plant.reset(hexarot.NOMINAL_POSE)
    ctrl = SlidingModeController(robot, Circle())
    pose = plant.pose
    pose[2] = np.nan  # (a measured pose alone would be refused by the IK first)
    with pytest.raises(hexarot.SimulationError, match="non-finite torque"):
        ctrl(Measurement(0.1, pose, plant.pose_rate, plant.q, plant.v, affine=plant.affine()))
