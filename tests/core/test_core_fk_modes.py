"""Mode-safe forward kinematics on any mechanism (hexarot.core.continuation): every shipped
machine reports its assembly mode; a guess (a configuration, task coordinates, a 4x4 matrix or
a pin.SE3) picks the mode; FK never lands silently in another mode than its guess's.

References independent of the continuation: the paper machine's closed-form IK and its own
det J_x (hexarot.leg_kinematics), and the four-bar's closed form (core_fourbar)."""

from __future__ import annotations

import core_fourbar
import numpy as np
import pinocchio as pin
import pytest
from conftest import within

import hexarot
from hexarot import rus6, rus6_examples
from hexarot.core import load_mechanism
from hexarot.errors import AssemblyModeError, ClosureError, InvalidInputError
from hexarot.leg_kinematics import platform_conditioning, solve_legs

#: FK(IK(x)) on the shipped machines: IK and FK each solve the closures to closure_tolerance
#: 1e-12 (m, rad), and the task error is that times the conditioning of the task-from-closure
#: map (parallel condition up to ~2e3 near the asymmetric example's reference): ~2e-9 at
#: worst. Measured over 20 poses each: 2.3e-11 (asymmetric), 1.7e-11 (maker), 5.1e-12
#: (paper), 1.0e-12 (delta), 7.1e-13 (ups6). Bound 1e-9: 40x the worst floor.
FK_TOL = 1e-9


def _machines(tmp_path_factory):
    d = tmp_path_factory.mktemp("fourbar")
    shipped = hexarot.description_path()
    return {
        "paper": hexarot.load().mechanism,
        "ups6": load_mechanism(shipped / "ups6" / "ups6.json"),
        "delta": load_mechanism(shipped / "delta" / "delta.json"),
        "maker": rus6.load(rus6_examples.example_path("maker")),
        "asymmetric": rus6.load(rus6_examples.example_path("asymmetric")),
        "fourbar": load_mechanism(core_fourbar.write(d)),
    }


@pytest.fixture(scope="module")
def machines(tmp_path_factory):
    return _machines(tmp_path_factory)


@pytest.mark.parametrize("name", ["paper", "ups6", "delta", "maker", "asymmetric", "fourbar"])
def test_every_shipped_machine_reports_its_mode(machines, name, rng):
    mech = machines[name]
    mode = mech.assembly_mode(mech.q_reference)
    assert mode in (-1, 1)
    res = mech.forward_kinematics_result(mech.motor_positions(mech.q_reference))
    assert res.mode == mode and res.mode_source in ("actuation", "passive")
    assert res.residual <= mech.closure_tolerance
    ref_motors = mech.motor_positions(mech.q_reference)
    for _ in range(5):
        if mech.task.size == mech.n_actuators:
            # FK(IK(x)) for task coordinates 2 mm / 0.02 rad around the reference's
            x = mech.task_coordinates(mech.q_reference)
            x = x + rng.uniform(-1, 1, x.size) * np.where(np.arange(x.size) < 3, 2e-3, 2e-2)
            motors = mech.inverse_kinematics(x)
        else:  # the four-bar: 0.05 rad of its crank
            motors, x = ref_motors + rng.uniform(-0.05, 0.05, mech.n_actuators), None
        res = mech.forward_kinematics_result(motors)
        assert res.mode == mode
        # the motors are set, not solved for: exact
        np.testing.assert_array_equal(mech.motor_positions(res.configuration), motors)
        within(float(np.abs(mech.closure_residual(res.configuration)).max()),
               mech.closure_tolerance, f"{name} closed")
        if x is not None:
            within(np.abs(res.task - x).max(), FK_TOL, f"{name} FK(IK)")


def test_fourbar_mode_is_its_closed_form_branch(machines):
    """The four-bar's two assemblies (core_fourbar.closed_form branch +1 / -1): FK from a
    guess on either branch stays on it along a crank sweep, and the modes differ."""
    fb = machines["fourbar"]
    modes = {}
    for branch in (1, -1):
        crank = 0.3
        coupler, rocker, _ = core_fourbar.closed_form(crank, branch)
        guess = fb.configuration({"crank_joint": crank, "coupler_joint": coupler,
                                  "rocker_joint": rocker})
        res = fb.forward_kinematics_result([crank], guess=guess)
        modes[branch] = res.mode
        for crank in (0.5, 0.8, 1.1):
            res = fb.forward_kinematics_result([crank], guess=res.configuration)
            assert res.mode == modes[branch]
            expect = core_fourbar.closed_form(crank, branch)
            got = [res.configuration[fb.model.joints[fb.model.getJointId(j)].idx_q]
                   for j in ("coupler_joint", "rocker_joint")]
            # the assembly is closed to 1e-12 on 0.1 m links: angles to ~1e-11; bound 1e-10
            err = np.angle(np.exp(1j * (np.array(got) - np.array(expect[:2]))))
            within(float(np.abs(err).max()), 1e-10, f"branch {branch} closed form")
    assert modes[1] == -modes[-1]


def _paper_poses(robot, rng, n, sign=None):
    """Reachable paper poses around home (J_x condition < 1e3, reach ratio < 0.99), of the
    given sign of det J_x (the paper machine's own closed form) when ``sign`` is given."""
    wide = np.array([0.3, 0.3, 0.3, 0.55, 0.55, 0.55])  # test_kinematics' WIDE box
    poses = hexarot.NOMINAL_POSE + rng.uniform(-wide, wide, (40000, 6))
    sol = solve_legs(robot.geometry, poses)
    poses = poses[sol.reachable]
    sol = solve_legs(robot.geometry, poses)
    cond, det = platform_conditioning(robot.geometry, poses, sol, 0.2)
    keep = (cond < 1e3) & (sol.reach_ratio.max(axis=1) < 0.99)
    if sign is not None:
        keep &= np.sign(det) == sign
    return poses[keep][:n], np.sign(det[keep][:n])


def test_generic_mode_is_the_paper_det_jx_sign(robot, rng):
    """On the paper machine the generic mode is sign(det J_x) of the closed form times one
    constant (the sign of det J_q, the same on every pose of the elbow branches): over poses
    of both modes, mode * sign(det J_x) takes one value."""
    mech = robot.mechanism
    poses, signs = _paper_poses(robot, rng, 400)
    both = np.concatenate([np.flatnonzero(signs > 0)[:8], np.flatnonzero(signs < 0)[:8]])
    assert len(both) == 16
    products = {int(mech.assembly_mode(robot.to_pinocchio(robot.configuration(poses[i]))))
                * int(signs[i]) for i in both}
    assert len(products) == 1


def test_the_guess_picks_the_mode_and_fk_never_switches_silently(robot, rng):
    """An other-mode pose's motors: with a guess near that pose (as task coordinates, 4x4,
    SE3 or configuration) FK returns it, in its mode; from the reference, never that pose:
    either its twin in the reference's mode (same motors, another pose) or AssemblyModeError.
    Both outcomes occur over the poses drawn."""
    mech = robot.mechanism
    ref_mode = mech.assembly_mode(mech.q_reference)
    poses, _ = _paper_poses(robot, rng, 60, sign=-robot.kinematics.nominal_mode)
    assert len(poses) >= 20
    twins = refusals = 0
    for pose in poses:
        q = robot.to_pinocchio(robot.configuration(pose))
        motors = mech.motor_positions(q)
        other = mech.assembly_mode(q)
        assert other == -ref_mode
        near = pose + 1e-4
        r = pin.SE3(hexarot.core.rotation_from_euler(near[3:]), near[:3])
        for guess in (near, r.homogeneous, r, q):
            res = mech.forward_kinematics_result(motors, guess=guess)
            assert res.mode == other
            within(np.abs(res.task - pose).max(), FK_TOL, "other-mode pose")
        try:
            res = mech.forward_kinematics_result(motors)
        except AssemblyModeError as exc:
            assert exc.expected == ref_mode and exc.found in (-ref_mode, None)
            refusals += 1
            continue
        except ClosureError:  # no assembly along the path at all
            continue
        assert res.mode == ref_mode
        assert np.abs(res.task - pose).max() > 1e-6
        twins += 1
        if twins >= 2 and refusals >= 1:
            break
    assert twins >= 1 and refusals >= 1, (twins, refusals)


def test_bad_guess_is_refused_by_name(machines):
    mech = machines["paper"]
    motors = mech.motor_positions(mech.q_reference)
    for guess in (np.zeros(5), np.eye(3), "home", {}):
        with pytest.raises(InvalidInputError, match="guess must be a configuration"):
            mech.forward_kinematics(motors, guess=guess)
    with pytest.raises(InvalidInputError, match="min_motor_step <= max_motor_step"):
        mech.forward_kinematics_result(motors, max_motor_step=0.1, min_motor_step=0.2)


def test_a_guess_at_a_parallel_singularity_names_no_mode(machines):
    """The 6-UPS's platform in the base plane is a parallel singularity (its legs all
    horizontal: the platform moves vertically with the legs locked). A guess there has no
    mode to keep: refused, not followed into whichever mode round-off picks (it gave the
    platform mirrored 2 m below the base before)."""
    mech = machines["ups6"]
    motors = mech.motor_positions(mech.q_reference)
    with pytest.raises(AssemblyModeError, match="at a parallel singularity"):
        mech.forward_kinematics_result(motors, guess=pin.SE3.Identity())


def test_the_mode_of_an_unassembled_configuration_is_refused(machines):
    mech = machines["delta"]
    with pytest.raises(ClosureError, match="does not close the loops"):
        mech.assembly_mode(pin.neutral(mech.model))
