"""Controllers on any mechanism (hexarot.control.mechanism) and the generic closed loop: the
paper's SMC tracking a path inside each machine's workspace, against hexarot's own closed
loop on the paper machine, under a heavier plant, computed torque against its exact error
dynamics, the "motors" measurement, the joint PD, and the stops."""

from __future__ import annotations

import numpy as np
import pytest
from _machines import heavier, load
from conftest import within

from hexarot.control.mechanism import (
    JointPD,
    TaskComputedTorque,
    TaskSlidingMode,
    TaskTrajectory,
)
from hexarot.control.mechanism_loop import run_mechanism_loop
from hexarot.errors import InvalidInputError
from hexarot.studies import run_scenario
from hexarot.trajectories import Circle

#: largest |task error| (m, rad) after t = 1 s (the start transient decays with the
#: boundary-layer PD's slow pole, -10 1/s: e^-10 by then), plant = model, 1 kHz ZOH, rk4;
#: measured per coordinate: paper machine on the paper's circle (Table II, 2 s) 6.4e-6 m and
#: 3.4e-5 rad; 6-UPS, a 0.1 m circle around home 1.0e-6 m and 2.0e-7 rad; Delta, a 5 cm
#: circle 5.9e-8 m. What is left is the zero-order hold's. Margin 2x.
SMC_FLOOR = {"hexarot": np.array([6.0e-6, 6.5e-6, 2.1e-6, 3.4e-5, 3.4e-5, 1.7e-5]),
             "ups6": np.array([9.4e-7, 1.0e-6, 4.1e-9, 2.1e-7, 8.8e-8, 1.9e-8]),
             "delta": np.array([2.7e-8, 6.0e-8, 6.1e-9])}


@pytest.fixture(scope="module")
def machines(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("machines")
    return {name: load(name, tmp) for name in ("hexarot", "ups6", "delta")}


def _path(mech):
    """The path of each machine and its duration: the paper's circle on the 6-RUS; a circle
    of 0.1 m (6-UPS, legs ~2 m) or 5 cm (Delta) in X-Y through the home position."""
    if mech.name == "hexarot":
        circle = Circle()
        return TaskTrajectory(lambda t: circle(t), 6), 2.0
    home = mech.task_coordinates(mech.q_reference)
    r = 0.1 if mech.name == "ups6" else 0.05
    off = np.zeros(mech.task.size)
    off[0] = r
    return TaskTrajectory.circle(home - off, r, np.pi), 1.5


def _start(mech, traj):
    return mech.inverse_kinematics(traj(0.0)[0], return_configuration=True)[1]


@pytest.mark.parametrize("name", ["hexarot", "ups6", "delta"])
def test_smc_tracks_a_path_inside_the_workspace(machines, name):
    mech = machines[name]
    traj, duration = _path(mech)
    run = run_mechanism_loop(mech, TaskSlidingMode(mech), duration, trajectory=traj,
                             q0=_start(mech, traj))
    assert run.ok, run.status
    assert np.ptp(run.task_desired[:, 0]) > 0.09  # (a real path: >= 9 cm in X)
    err = run.max_error(1.0)
    for k, label in enumerate(run.task_names):
        within(err[k], 2 * SMC_FLOOR[name][k], f"smc {name} {label}")
    assert np.nanmax(run.closure_residual) < 1e-10  # the plant's loops held


def test_the_generic_loop_is_hexarots_own_on_the_paper_machine(machines):
    """The paper's circle (2 s, SMC, rk4, 1 kHz) through the generic loop against
    hexarot.studies.run_scenario: same model, same law, same integrator; the two differ by
    their projections, measured 8.3e-12 (m, rad) worst over the run. Bound 1e-10."""
    mech = machines["hexarot"]
    traj, duration = _path(mech)
    own = run_scenario("circle", duration=duration, integrator="rk4")
    gen = run_mechanism_loop(mech, TaskSlidingMode(mech), duration, trajectory=traj,
                             q0=_start(mech, traj))
    assert own.ok and gen.ok and own.error.shape == gen.error.shape
    within(np.abs(own.error - gen.error).max(), 1e-10, "generic vs hexarot loop")


@pytest.mark.parametrize("name", ["hexarot", "delta"])
def test_smc_holds_a_heavier_plant_under_the_nominal_model(machines, name):
    """Platform twice as heavy as the controller's model. Inside the boundary layer the law
    is a PD with Kp = K Lambda / Phi = 2000 1/s^2; the unmodelled weight accelerates the
    platform by at most g (it is a fraction of the plant's weight), so the sag is below
    g / Kp = 4.9e-3 (m; the same bound in rad for the angles, whose mismatch is smaller).
    Measured: 3.7e-3 (paper machine, Z) and 1.5e-3 m (Delta, Z); 40x+ the nominal error, so
    the mismatch does show."""
    mech = machines[name]
    traj, duration = _path(mech)
    plant = heavier(name, 2.0)
    run = run_mechanism_loop(plant, TaskSlidingMode(mech), duration, trajectory=traj,
                             q0=_start(mech, traj))
    assert run.ok, run.status
    err = run.max_error(1.0)
    within(err.max(), 9.81 / 2000.0, f"heavier {name}")
    assert err.max() > 40 * SMC_FLOOR[name].max()


@pytest.mark.parametrize("name", ["ups6", "delta"])
def test_computed_torque_is_exact_with_the_plants_model(machines, name):
    """Plant = model: the task error obeys e'' + Kd e' + Kp e = 0 (Kp = 400, Kd = 40: a
    double pole at -20, e = e0 (1 + 20 t) exp(-20 t)) up to the zero-order hold, which acts as
    a delay of dt / 2: deviation <= dt / 2 max|e'| = dt / 2 * 7.36 e0/s (measured 0.9 of
    that at 1 kHz); margin 1.5x. It is first order in dt: 4x smaller at 4 kHz."""
    mech = machines[name]
    home = mech.task_coordinates(mech.q_reference)
    e0 = 2e-3
    q0 = mech.inverse_kinematics(home + e0, return_configuration=True)[1]
    devs = []
    for rate in (1000.0, 4000.0):
        run = run_mechanism_loop(mech, TaskComputedTorque(mech, kp=400.0, kd=40.0), 0.3,
                                 rate=rate, trajectory=TaskTrajectory.constant(home), q0=q0)
        exact = np.outer((1 + 20 * run.t) * np.exp(-20 * run.t), np.full(home.size, e0))
        devs.append(np.abs(run.error - exact).max())
        within(devs[-1], 1.5 * 0.5 / rate * 7.36 * e0, f"ctc {name} {rate:g} Hz")
    assert 3.5 < devs[0] / devs[1] < 4.5, devs


def test_measuring_only_the_motors_gives_the_same_run(machines):
    """measure="motors": the controller assembles its own configuration from the encoders;
    on the plant's own model it is the plant's configuration to the assembly tolerance
    (measured 4e-12 m over the Delta's path; bound 1e-10)."""
    mech = machines["delta"]
    traj, _ = _path(mech)
    q0 = _start(mech, traj)
    a = run_mechanism_loop(mech, TaskSlidingMode(mech), 0.5, trajectory=traj, q0=q0)
    b = run_mechanism_loop(mech, TaskSlidingMode(mech, measure="motors"), 0.5,
                           trajectory=traj, q0=q0)
    within(np.abs(a.task - b.task).max(), 1e-10, "motors vs state")


def test_joint_pd_reaches_a_target(machines):
    """Motor PD on the IK of a target 2 cm away, with gravity compensation at the reference:
    it gets there, to the error of that compensation away from the reference (measured
    2.4e-4 m after 0.5 s; bound 1e-3, a twentieth of the step)."""
    mech = machines["delta"]
    home = mech.task_coordinates(mech.q_reference)
    run = run_mechanism_loop(mech, JointPD(mech, gravity_compensation=True), 1.0,
                             trajectory=TaskTrajectory.constant(home + [0.02, -0.01, 0.01]))
    assert run.ok and np.abs(run.error[0]).max() == pytest.approx(0.02)
    within(run.max_error(0.5).max(), 1e-3, "pd")


def test_joint_pd_takes_either_gain_without_the_other(machines):
    """Given gains are per motor, the other keeps its default (the motor-space inertia
    matrix times 2000 or 210): at the reference moving at motor rates md, towards a target
    at rest 1 cm off, e = IK(target) - m and e_dot = -md, so tau = kp e - kd md (a given kp
    with the default kd once gave an (n, n) array). The controller's IK and this one start
    from different guesses, each solved to ~1e-10 rad against e ~ 1e-2 rad: 1e-8 relative
    (measured 6e-16); bound 1e-6 of the torque's size."""
    mech = machines["delta"]
    q = mech.q_reference
    md = np.array([0.3, -0.2, 0.1])
    v = mech.velocity_from_motors(q, md)
    target = mech.task_coordinates(q) + [0.01, 0.0, -0.005]
    e = mech.inverse_kinematics(target) - mech.motor_positions(q)
    default = JointPD(mech)
    for kp, kd in ((50.0, None), (None, [3.0, 4.0, 5.0]), ([50.0, 60.0, 70.0], 2.0)):
        pd = JointPD(mech, kp=kp, kd=kd)
        pd.attach(mech)
        tau = pd.torque(0.0, q, v, (target, np.zeros(3), np.zeros(3)))
        kp_m = default.kp if kp is None else np.diag(np.broadcast_to(kp, 3))
        kd_m = default.kd if kd is None else np.diag(np.broadcast_to(kd, 3))
        expect = kp_m @ e - kd_m @ md
        assert tau.shape == (3,), (kp, kd, tau.shape)
        within(np.abs(tau - expect).max(), 1e-6 * np.abs(expect).max(), f"pd {kp} {kd}")


def test_torque_limit_and_leaving_the_workspace(machines):
    mech = machines["delta"]
    home = mech.task_coordinates(mech.q_reference)
    # a target 3 m below: the arms stretch out, the loop stops with a cause, not a traceback
    run = run_mechanism_loop(mech, TaskSlidingMode(mech, torque_limit=50.0), 2.0,
                             trajectory=TaskTrajectory.line(home, home - [0, 0, 3.0], 0.5))
    assert not run.ok and run.cause in ("closure", "singularity", "workspace", "surface")
    assert run.failure_time is not None and run.saturated_steps > 0
    assert np.nanmax(np.abs(run.tau)) <= 50.0
    with pytest.raises(InvalidInputError, match="3 coordinates, the task 6"):
        run_mechanism_loop(machines["ups6"], TaskSlidingMode(machines["ups6"]), 0.1,
                           trajectory=TaskTrajectory.constant(home))
    with pytest.raises(InvalidInputError, match="motors"):
        run_mechanism_loop(mech, TaskSlidingMode(machines["ups6"]), 0.1)
    with pytest.raises(InvalidInputError, match="lam must be"):
        TaskSlidingMode(mech, lam=[1.0, 2.0])


@pytest.mark.parametrize("name", ["maker", "asymmetric"])
def test_the_default_joint_pd_holds_the_rus6_examples_still(name):
    """A new user's review: the default JointPD broke the loops within 0.26 s (maker) and
    0.003 s (asymmetric) holding still at 1 kHz: its per-motor gains, sized on the diagonal
    of the motor-space inertia, put kd dt / lambda_min at 2.1 and 500 (unstable above 2).
    With the inertia matrix as gain, the loop holds the reference (gravity compensated) to
    round-off over 0.5 s."""
    from hexarot import rus6, rus6_examples

    mech = rus6.load(rus6_examples.example_path(name))
    run = run_mechanism_loop(mech, JointPD(mech, gravity_compensation=True), 0.5,
                             integrator="ab2")
    assert run.ok, run.status
    # (measured 1.9e-15 and 2.1e-11 m / rad: the residual of the hold torques)
    assert float(np.abs(run.error).max()) < 1e-9
