"""The paper's machine written as hexarot-rus6/1: the committed file is the generator's
output, and its closed-form IK, mechanism, FK and task-space dynamics are today's."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest
from _rus6 import CHAIN_ROUNDOFF, IK_ROUNDOFF, asymmetric_description, random_poses
from _text_numbers import assert_same_text
from conftest import random_pose, within

import hexarot
from hexarot import rus6
from hexarot.description import MECHANISM_SIDECAR_NAME, description_path
from hexarot.errors import OutputError

#: Both IKs evaluate the same closed form, hexarot's in the crank basis turned by the home
#: angle, this one in the motor frame with angle_offset added back: two round-offs of the
#: closed form (IK_ROUNDOFF, tests/rus6/_rus6.py); measured <= 8.9e-16 over 20 seeds x 40
#: poses, both numpy kernel sets.
IK_TOL = IK_ROUNDOFF
#: The core's FK stops at a closure residual of 1e-12 m; the pose error is that times the
#: FK map's gain (the parallel condition, < 500 for random_pose) / the ~0.3 m leg scale:
#: <= 2e-9; measured <= 8e-12.
FK_TOL = 2e-9


@pytest.fixture(scope="module")
def mech(paper):
    return rus6.build(paper)


@pytest.fixture(scope="module")
def paper_mech():
    return hexarot.load_mechanism(description_path() / MECHANISM_SIDECAR_NAME)


def test_committed_file_is_the_generators_output(paper, tmp_path):
    """The text exactly, the numbers to another machine's round-off (tests/_text_numbers.py:
    rtol 1e-12 + atol 1e-13, derived there). Measured between numpy's AVX-512 and baseline
    kernels (NPY_DISABLE_CPU_FEATURES="X86_V4 X86_V3 AVX512_ICL"): 24 numbers differ, by
    <= 1.7e-16 (12 ulp of a small one)."""
    committed = rus6.paper_path()
    fresh = rus6.write(paper, tmp_path / "paper.rus6.json")
    assert_same_text(committed.read_text(), fresh.read_text(), "paper.rus6.json")
    assert rus6.load(committed).mobility == 6


def test_file_round_trip_is_exact(paper, tmp_path):
    for desc in (paper, asymmetric_description("spherical_spherical")):
        path = rus6.write(desc, tmp_path / f"{desc.name}.rus6.json")
        # exact by construction: json writes floats by repr, which reads back to the bit
        assert rus6.read(path) == desc


def test_ik_equals_todays_closed_form(paper, robot, rng):
    poses = np.array([random_pose(rng, robot) for _ in range(40)])
    ours = rus6.inverse_kinematics(paper, poses)
    err = max(float(np.abs(ours.angles[k] - robot.inverse_kinematics(p)).max())
              for k, p in enumerate(poses))
    within(err, IK_TOL, "rus6 paper IK vs hexarot closed form")
    # the vectorised call equals the per-pose one: the same formulas, but numpy may take
    # another inner loop for another array length (SIMD body or tail, a BLAS kernel for
    # einsum's shape), each an ulp or so per operation: IK_ROUNDOFF (measured: to the bit)
    one = np.array([rus6.inverse_kinematics(paper, p).angles[0] for p in poses[:5]])
    within(float(np.abs(one - ours.angles[:5]).max()), IK_ROUNDOFF, "vectorised rus6 IK")
    # the home pose reads 0 on every motor (angle_offset is the home crank angle)
    within(float(np.abs(rus6.inverse_kinematics(paper, hexarot.NOMINAL_POSE).angles).max()),
           IK_TOL, "rus6 paper home angles")


def test_same_mobility_as_todays_mechanism(paper, mech, paper_mech):
    assert (mech.mobility, mech.idle_motions) == (paper_mech.mobility, paper_mech.idle_motions)
    assert mech.mobility == 6 and mech.n_actuators == 6
    ss = rus6.build(rus6.Rus6Description(paper.legs, paper.crank_length, paper.rod_length,
                                         paper.reference_pose, rod_ends="spherical_spherical"))
    # a spherical joint at each rod end adds a dof per leg: the rod's idle spin
    assert (ss.model.nv, ss.mobility, ss.idle_motions) == (30, 12, 6)


def test_generic_fk_matches(paper, mech, robot, rng):
    for _ in range(10):
        pose = random_pose(rng, robot)
        motors = robot.inverse_kinematics(pose)
        x = mech.forward_kinematics(motors)
        within(float(np.abs(x - pose).max()), FK_TOL, "rus6 paper generic FK")
        within(float(np.abs(x - robot.forward_kinematics(motors)).max()), FK_TOL,
               "rus6 paper FK vs hexarot FK")


def test_same_task_space_dynamics(mech, paper_mech, robot, rng):
    """Same mass distribution: the task-space model (independent of how the passive joints
    are parametrised) equals today's. The two IKs are the same Newton iteration on two
    parametrisations of one model: they stop at the same residual (checked: their task
    errors agree to 3e-17 although each is up to 4e-13), so the two models are compared at
    one pose, and what is left is the round-off of two sums of the same bodies: measured
    <= 1.2e-14 relative over 1000 poses, both numpy kernel sets. Bound 1e-13 (8x), plus
    the two poses' difference times the three matrices' relative rate of change with the
    pose (measured <= 12 per m or rad over 20 poses; 30), should one IK ever take a step
    the other does not."""
    for _ in range(3):
        pose = random_pose(rng, robot)
        qa = mech.inverse_kinematics(pose, return_configuration=True)[1]
        qb = paper_mech.inverse_kinematics(pose, return_configuration=True)[1]
        apart = float(np.abs(mech.task_coordinates(qa) - paper_mech.task_coordinates(qb)).max())
        rate = rng.normal(size=6) * [0.1, 0.1, 0.1, 0.5, 0.5, 0.5]
        da = mech.task_space_dynamics(qa, mech.velocity_from_task(qa, rate))
        db = paper_mech.task_space_dynamics(qb, paper_mech.velocity_from_task(qb, rate))
        for name in ("M_bar", "h_bar", "B_bar"):
            a, b = getattr(da, name), getattr(db, name)
            within(float(np.abs(a - b).max() / np.abs(b).max()), 1e-13 + 30.0 * apart,
                   f"rus6 dynamics {name}")


def test_description_files_load_in_the_core(paper, mech, tmp_path):
    urdf, side = rus6.write_description_files(paper, tmp_path / "out")
    assert (urdf.name, side.name) == ("paper.urdf", "paper_mechanism.json")
    loaded = hexarot.load_mechanism(side)
    assert loaded.mobility == mech.mobility
    np.testing.assert_allclose(loaded.q_reference, mech.q_reference, rtol=0, atol=1e-12)
    assert json.loads(side.read_text())["format"] == "hexarot-mechanism/2"
    # a description named like the sidecar is not overwritten
    clash = rus6.write(paper, tmp_path / "clash" / "paper_mechanism.json")
    with pytest.raises(OutputError, match="not overwriting"):
        rus6.write_description_files(paper, clash.parent)
    assert rus6.read(clash) == paper and not (clash.parent / "paper.urdf").exists()


@pytest.mark.parametrize("ends", rus6.ROD_ENDS)
def test_reference_configuration_is_closed(ends):
    """The sidecar's reference (closed-form joint values) closes every loop before any
    Newton step: its residual and its task pose are round-off of the chains
    (CHAIN_ROUNDOFF, tests/rus6/_rus6.py; measured 3.3e-16 and 1.4e-17)."""
    for desc in (rus6.paper_description(), asymmetric_description(ends)):
        desc = dataclasses.replace(desc, rod_ends=ends)
        mech = rus6.build(desc)
        q = mech.configuration(rus6.reference_configuration(desc))
        within(float(np.abs(mech.closure_residual(q)).max()), CHAIN_ROUNDOFF,
               f"reference {ends}")
        within(float(np.abs(mech.task_coordinates(q) - desc.reference_pose).max()),
               CHAIN_ROUNDOFF, f"reference task {ends}")


def test_asymmetric_fk_round_trip(rng):
    """FK from the core IK's configuration returns the pose. Both Newton solves stop at a
    residual <= 1e-12 (typically 1e-13), and the pose error is what is left of it through
    the closure-to-pose map; the worst case, the tolerance times that map's gain (< 800 at
    these poses), is 1e-9, but the residual left is not along the worst direction: measured
    <= 5.6e-13 over 2000 poses (p99.9 5.1e-13, p99 1.8e-13; both numpy kernel sets), <=
    1.3e-13 over the test's own 8 poses x 20 seeds. Bound 5e-12 (9x the worst of 2000): an
    FK 1e-10 (relative) off fails."""
    desc = asymmetric_description()
    mech = rus6.build(desc)
    for p in random_poses(rng, desc, 8, mech=mech):
        _, q = mech.inverse_kinematics(p, return_configuration=True)
        x = mech.forward_kinematics(rus6.inverse_kinematics(desc, p).angles[0], guess=q)
        within(float(np.abs(x - p).max()), 5e-12, "rus6 asymmetric FK")


def _urdf_rotation(rpy) -> np.ndarray:
    """URDF's R = Rz(yaw) Ry(pitch) Rx(roll), written independently of the module."""
    (cr, sr), (cp, sp), (cy, sy) = ((np.cos(a), np.sin(a)) for a in rpy)
    rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    return rz @ ry @ rx


def test_urdf_rpy_of_any_rotation_including_gimbal_lock(rng):
    """Motor frames from CAD may have x vertical (pitch +-90 deg); rpy must still give the
    rotation to round-off: about 20 operations (the angles by atan2 of products of unit
    entries, the matrix back from their sines and cosines, 1 ulp each across libms) on
    entries <= 1, so <~ 20 x 2.2e-16 = 4.4e-15; measured 1e-15 (4.5 ulp), bound 1e-14."""
    from scipy.spatial.transform import Rotation

    mats = list(Rotation.random(50, random_state=rng.integers(2**31)).as_matrix())
    for yaw in rng.uniform(-np.pi, np.pi, 5):
        for s in (1.0, -1.0):
            mats.append(_urdf_rotation((0.0, s * np.pi / 2, yaw)))
            mats.append(_urdf_rotation((yaw, s * np.pi / 2, 0.3)))
    for r in mats:
        within(float(np.abs(_urdf_rotation(rus6._rpy(r)) - r).max()), 1e-14, "rpy")


def test_motor_joints_sit_at_the_motor_poses():
    """In the built model, motor N's joint frame is motor_pose Rz(angle_offset). Rotation:
    products of unit entries, 3 terms each, and the URDF's rpy (see the test above):
    measured 5e-16, bound 1e-14. Origin: the URDF carries it by repr, read back to the bit
    (measured 0); 1e-15 (18 ulp of the 0.3 m origins) allows a parser that rounds."""
    desc = asymmetric_description()
    mech = rus6.build(desc)
    for i, leg in enumerate(desc.legs):
        placement = mech.model.jointPlacements[mech.model.getJointId(f"motor{i + 1}")]
        c, s = np.cos(leg.angle_offset), np.sin(leg.angle_offset)
        expect = leg.motor_matrix[:3, :3] @ np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
        within(float(np.abs(placement.rotation - expect).max()), 1e-14, "motor rotation")
        within(float(np.abs(placement.translation - leg.motor_matrix[:3, 3]).max()), 1e-15,
               "motor origin")
