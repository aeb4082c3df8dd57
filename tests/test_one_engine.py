"""The paper's studies on the one engine (issue 18): the generic closed loop
(:func:`hexarot.control.mechanism_loop.run_mechanism_loop`, the core's plant and laws) on the
paper machine as data (``hexarot.load().mechanism``) against the paper's hand-tuned loop
(:func:`hexarot.run_scenario`), law by law, on the 6 kg plant and the 60 kg one under the 6 kg
model. Two implementations that share only Pinocchio and the compiled kernels: the task read
off the pose joints against the paper's 24 coordinates, the core's projection (holding the
platform, as the paper's plant does under ab2) against the paper's per-leg solve.

And the paper's studies scaled to another machine (:mod:`hexarot.study_scaling`): the
paper's own on its machine, positions scaled and angles kept elsewhere, rates the
derivatives of the positions."""

from __future__ import annotations

import numpy as np
import pytest

import hexarot
from hexarot import rus6, rus6_examples
from hexarot.control import mechanism as cm
from hexarot.control.mechanism_loop import run_mechanism_loop
from hexarot.studies import SCENARIOS
from hexarot.study_scaling import machine_study_scale, scaled_study
from hexarot.workspace import machine_scale

#: largest pose difference (m, rad) between the two loops over 1 s at 1 kHz, ab2. The two
#: follow the same arithmetic in another order: round-off (~1e-16 relative) that the stable
#: closed loop does not grow. Measured: 1.5e-13 (smc, ctc, ismc, pd; 1.1e-11 on the violent
#: step's PD run up to its failure), 6.8e-9 on the circle under the super-twisting law, whose
#: sign(S) switches where S crosses 0 (a round-off apart there moves one switching time by a
#: sample). Bounds: 1e-9 (x90 the worst smooth law), 1e-6 for the super-twisting law (x150).
POSE_TOL = {"smc": 1e-9, "ctc": 1e-9, "pd": 1e-9, "ismc": 1e-9, "sta": 1e-6}


@pytest.fixture(scope="module")
def paper():
    return hexarot.load().mechanism


def _law(name, mech):
    if name == "pd":  # the paper's motor PD: gains on the motor-space inertia's diagonal
        q0 = mech.q_reference
        ts = mech.task_space_dynamics(q0, np.zeros(mech.model.nv))
        jm = mech.actuator_task_jacobian(q0)
        inertia = np.diag(jm.T @ ts.M_bar @ jm)
        return cm.JointPD(mech, kp=2000.0 * inertia, kd=210.0 * inertia)
    return {"smc": cm.TaskSlidingMode, "ctc": cm.TaskComputedTorque,
            "sta": cm.TaskSuperTwisting, "ismc": cm.TaskIntegralSlidingMode}[name](mech)


CASES = [(law, study, 6.0) for law in POSE_TOL for study in ("circle", "step")] + [
    ("smc", "circle", 60.0), ("sta", "step", 60.0), ("ismc", "circle", 60.0)]


@pytest.mark.parametrize(("law", "study", "mass"), CASES)
def test_the_one_engine_runs_the_papers_studies_as_the_papers_loop(paper, law, study, mass):
    motion = scaled_study(paper, study)
    plant = paper if mass == 6.0 else hexarot.load(platform_mass=mass).mechanism
    limit = None if mass == 6.0 else 200.0
    controller = _law(law, paper)
    if limit is not None:
        controller.torque_limit = np.full(6, limit)
    q0 = paper.inverse_kinematics(motion.start, return_configuration=True)[1]
    one = run_mechanism_loop(plant, controller, 1.0, trajectory=motion.trajectory, q0=q0,
                             integrator="ab2")
    ref = hexarot.run_scenario(study, duration=1.0, controller=law, torque_limit=limit,
                               plant=None if mass == 6.0 else hexarot.load(platform_mass=mass))
    n = min(len(one.pose), len(ref.pose))
    if ref.ok:  # (the PD's violent step ends on the paper's reach event: compared up to it)
        assert one.ok and n == 1001
    else:
        assert n > 500
    err = float(np.abs(one.pose[:n] - ref.pose[:n]).max())
    assert err <= POSE_TOL[law], f"{law} {study} {mass} kg: {err:.3g} > {POSE_TOL[law]:g}"
    # the run moved (a comparison of two resting loops would prove nothing)
    assert np.abs(ref.pose[:n] - ref.pose[0]).max() > 0.01


def test_the_papers_studies_on_its_own_machine_are_the_papers(paper):
    desc_mech = rus6.load(hexarot.description_path() / "rus6" / "paper.rus6.json")
    t = np.linspace(0.0, 4.0, 401)
    for mech in (paper, desc_mech):
        assert machine_study_scale(mech) == pytest.approx(1.0, abs=1e-9)
        for name, sc in SCENARIOS.items():
            motion = scaled_study(mech, name)
            # (the reference pose of the paper's files: [0 0 0.55 0 0 0] rounded to 1e-9)
            np.testing.assert_allclose(motion.trajectory.table(t)[0], sc.trajectory(t)[0],
                                       rtol=0, atol=1e-9)
            np.testing.assert_allclose(motion.start, sc.pose0, rtol=0, atol=1e-9)
            assert (motion.duration, motion.transient) == (sc.duration, sc.transient)


def test_a_scaled_study_scales_positions_and_keeps_angles():
    mech = rus6.load(rus6_examples.example_path("maker"))
    k = machine_study_scale(mech)
    assert k == machine_scale(mech.rus6) and 0.1 < k < 0.3
    ref = mech.task_coordinates(mech.q_reference)
    home = np.array([0.0, 0.0, 0.55, 0.0, 0.0, 0.0])
    t = np.linspace(0.0, 4.0, 81)
    for name, sc in SCENARIOS.items():
        motion = scaled_study(mech, name)
        p = sc.trajectory(t)[0]
        x, xd, xdd = motion.trajectory.table(t)
        np.testing.assert_allclose(x[:, :3] - ref[:3], k * (p[:, :3] - home[:3]), rtol=0,
                                   atol=1e-15)
        np.testing.assert_allclose(x[:, 3:], p[:, 3:], rtol=0, atol=0)
        # rates and accelerations: central differences of the scaled path, step h = 1e-5 s:
        # truncation h^2/6 |x'''| <= 2e-10 (|x'''| <= 0.3 m pi^3 / s^3 scaled), round-off
        # eps |x| / h ~ 1e-11; bound 1e-8 (and 1e-3 for the second difference: eps / h^2)
        h = 1e-5
        tm = t[1:-1]
        xp, xm = motion.trajectory.table(tm + h)[0], motion.trajectory.table(tm - h)[0]
        np.testing.assert_allclose(xd[1:-1], (xp - xm) / (2 * h), rtol=0, atol=1e-8)
        np.testing.assert_allclose(xdd[1:-1], (xp - 2 * x[1:-1] + xm) / h**2, rtol=0,
                                   atol=1e-3)


def test_a_position_task_takes_the_position_rows():
    delta = hexarot.load_mechanism(hexarot.description_path() / "delta" / "delta.json")
    motion = scaled_study(delta, "circle")
    ref = delta.task_coordinates(delta.q_reference)
    k = machine_study_scale(delta)
    t = np.linspace(0.0, 4.0, 41)
    x = motion.trajectory.table(t)[0]
    p = SCENARIOS["circle"].trajectory(t)[0]
    assert x.shape == (41, 3)
    np.testing.assert_allclose(x - ref, k * (p[:, :3] - [0.0, 0.0, 0.55]), rtol=0, atol=1e-15)


#: the loop's sensor noise (drawn in the paper loop's order: coordinates, then rates, per
#: sample, from default_rng(seed)), delay and friction; the controller reads the noisy pose
#: through its own IK (measure="task": the core's Newton IK against the paper's closed form,
#: both to ~1e-12). Measured 4e-13 at most; bound 1e-9 as above.
OPTIONS = [{"pose_noise": 1e-5, "rate_noise": 1e-3, "seed": 7}, {"delay": 1},
           {"delay": 2, "pose_noise": 1e-5, "seed": 3}, {"damping": 0.3}]


@pytest.mark.parametrize("options", OPTIONS, ids=["noise", "delay", "delay+noise", "friction"])
@pytest.mark.parametrize("study", ["circle", "step"])
def test_noise_delay_and_friction_are_the_papers_loops(paper, study, options):
    motion = scaled_study(paper, study)
    q0 = paper.inverse_kinematics(motion.start, return_configuration=True)[1]
    measure = "task" if "pose_noise" in options else "state"
    one = run_mechanism_loop(paper, cm.TaskSlidingMode(paper, measure=measure), 1.0,
                             trajectory=motion.trajectory, q0=q0, integrator="ab2", **options)
    ref = hexarot.run_scenario(study, duration=1.0, **options)
    assert one.ok and ref.ok
    err = float(np.abs(one.pose - ref.pose).max())
    assert err <= 1e-9, f"{study} {options}: {err:.3g}"
    np.testing.assert_allclose(one.tau[:-1], ref.tau[:-1], rtol=0,
                               atol=1e-7 * np.abs(ref.tau[:-1]).max())


def test_noise_needs_a_controller_that_measures_the_task(paper):
    from hexarot.errors import InvalidInputError

    with pytest.raises(InvalidInputError, match="must measure it \\(measure='task'\\), not "
                       "'state'"):
        run_mechanism_loop(paper, cm.TaskSlidingMode(paper), 0.01, pose_noise=1e-5)
    with pytest.raises(InvalidInputError, match="delay must be a whole number"):
        run_mechanism_loop(paper, cm.TaskSlidingMode(paper), 0.01, delay=1.5)
    with pytest.raises(InvalidInputError, match="rate_noise must be a standard deviation"):
        run_mechanism_loop(paper, cm.TaskSlidingMode(paper, measure="task"), 0.01,
                           rate_noise=-1.0)


@pytest.mark.parametrize(("integrator", "rate"), [("rk4", 1000.0), ("heun", 1000.0),
                                                  ("rk4", 4000.0), ("rk4", None)],
                         ids=["rk4", "heun", "rk4-4kHz", "continuous"])
@pytest.mark.parametrize("study", ["circle", "rotation"])
def test_every_integrator_and_continuous_control_are_the_papers(paper, study, integrator,
                                                               rate):
    """The plant's projection='task' (the paper plant's scheme under every integrator: the
    task held, the first stage at the state before the projection) and continuous control
    (the law at every stage, rate=None) against the paper loop: the report's runs. Measured
    1.0e-13 m; bound 1e-9 as above."""
    motion = scaled_study(paper, study)
    q0 = paper.inverse_kinematics(motion.start, return_configuration=True)[1]
    one = run_mechanism_loop(paper, cm.TaskSlidingMode(paper), 1.0, rate=rate,
                             trajectory=motion.trajectory, q0=q0, integrator=integrator,
                             projection="task")
    ref = hexarot.run_scenario(study, duration=1.0, rate=rate, integrator=integrator)
    assert one.ok and ref.ok and len(one.pose) == len(ref.pose)
    err = float(np.abs(one.pose - ref.pose).max())
    assert err <= 1e-9, f"{study} {integrator} {rate}: {err:.3g}"


def test_the_projection_option_is_checked(paper):
    from hexarot.core.simulation import MechanismPlant
    from hexarot.errors import InvalidInputError

    delta = hexarot.load_mechanism(hexarot.description_path() / "delta" / "delta.json")
    assert MechanismPlant(paper, integrator="ab2").projection == "task"
    assert MechanismPlant(paper, integrator="rk4").projection == "motors"
    with pytest.raises(InvalidInputError, match="unknown projection 'legs'"):
        MechanismPlant(paper, projection="legs")
    assert MechanismPlant(delta, projection="task").holds_task
    from hexarot.machine_files import load_machine

    offset = load_machine(hexarot.description_path() / "rus6" / "asymmetric.rus6.json")
    with pytest.raises(InvalidInputError, match="projection='task' holds the task's joints"):
        MechanismPlant(offset, projection="task")  # (its task frame is offset: no joints)
    with pytest.raises(InvalidInputError, match="continuous control \\(rate=None\\) takes no "
                       "delay"):
        run_mechanism_loop(paper, cm.TaskSlidingMode(paper), 0.01, rate=None, delay=1)
