"""The 6-UPS generator's closed-form kinematics against Pinocchio on its own URDF."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from _mech import generated, rank

from hexarot.errors import InvalidInputError, UnreachablePoseError
from hexarot.mechanisms import ups6

#: Closure residual bound after the closed-form IK: float64 round-off (2.2e-16) through ~20
#: operations on lengths <= 4 m is ~2e-14 m; the leg angles come from atan2/asin of
#: components of a unit vector far from +-1 (|u2| < 30 deg here), so no amplification.
#: Measured worst over the draws: ~3e-15 m. Bound 1e-12 m: margin > 300.
CLOSE_TOL = 1e-12


@pytest.fixture(scope="module")
def mach(tmp_path_factory):
    return generated(tmp_path_factory, "ups6")[1]


def random_poses(rng, n=20):
    """Poses around home, kept where every leg is inside its stroke (~78 % of draws)."""
    out = []
    while len(out) < n:
        pose = ups6.home_pose() + rng.uniform([-0.5, -0.5, -0.4, -0.25, -0.25, -0.25],
                                              [0.5, 0.5, 0.4, 0.25, 0.25, 0.25])
        try:
            ups6.leg_joint_angles(pose)
        except UnreachablePoseError:
            continue
        out.append(pose)
    return np.array(out)


def test_pose_chain_realises_rx_ry_rz(mach, rng):
    """The virtual chain's joint values are the task coordinates, R = Rx(theta) Ry(phi) Rz(psi)
    (built here from Pinocchio's own elementary rotations, not the generator's)."""
    m, d = mach.model, mach.data
    for pose in random_poses(rng, 5):
        q = mach.q(dict(zip(ups6.POSE_JOINTS, pose, strict=True)))
        pin.framesForwardKinematics(m, d, q)
        placement = d.oMf[mach.frame("platform")]
        expected = (pin.utils.rotate("x", pose[3]) @ pin.utils.rotate("y", pose[4])
                    @ pin.utils.rotate("z", pose[5]))
        # each entry: <= 2 products of 3 sines/cosines (<= 1), rounded in each factor, each
        # product and the sum: <= 13 u a side (u = eps / 2), 13 eps = 2.9e-15 between the two
        # orders; bound 1e-14 (3.5x)
        assert np.abs(placement.rotation - expected).max() < 1e-14
        assert np.abs(placement.translation - pose[:3]).max() == 0.0  # prismatic: exact sums


def test_leg_lengths_are_joint_centre_distances(mach, rng):
    """leg_lengths (vectorised) equals, pose by pose, the distance Pinocchio finds between each
    universal-joint centre and its platform ball frame with only the pose chain set."""
    m, d = mach.model, mach.data
    poses = random_poses(rng)
    lengths = ups6.leg_lengths(poses)
    assert lengths.shape == (len(poses), 6)
    for pose, row in zip(poses, lengths, strict=True):
        pin.framesForwardKinematics(m, d, mach.q(dict(zip(ups6.POSE_JOINTS, pose, strict=True))))
        for i in range(6):
            base = d.oMi[m.getJointId(f"leg{i + 1}_u1")].translation
            top = d.oMf[mach.frame(f"platform_ball{i + 1}")].translation
            # same float geometry, different operation order: ~1e-15 m; bound 1e-12 m
            assert abs(np.linalg.norm(top - base) - row[i]) < 1e-12


def test_closed_form_ik_round_trip_closes_every_loop(mach, rng):
    poses = random_poses(rng)
    worst = 0.0
    for pose in poses:
        q = mach.q(ups6.configuration(pose))
        worst = max(worst, mach.residuals(q).max())
        pin.framesForwardKinematics(mach.model, mach.data, q)
        # exact: prismatic joints along the axes with zero offsets only add exact zeros
        assert np.allclose(mach.data.oMf[mach.frame("platform")].translation, pose[:3],
                           atol=0, rtol=0)
    assert worst < CLOSE_TOL, worst
    # the actuator values are the IK leg lengths
    u1, u2, length = ups6.leg_joint_angles(poses)
    assert np.array_equal(length, ups6.leg_lengths(poses))  # one code path: exact
    assert np.abs(u2).max() < np.radians(60)  # far from the U frame's gimbal lock


def test_mobility_is_six_at_random_poses(mach, rng):
    for pose in random_poses(rng, 5):
        q = mach.q(ups6.configuration(pose))
        jac = mach.closure_jacobian(q)
        assert 24 - rank(jac) == 6
        assert rank(jac[:, mach.passive]) == 18  # actuators locked: rigid


def test_out_of_stroke_and_bad_shapes_are_typed_errors():
    with pytest.raises(UnreachablePoseError, match="leg") as info:
        ups6.leg_joint_angles(ups6.home_pose() + [0, 0, 1.0, 0, 0, 0])
    assert info.value.leg in range(1, 7) and info.value.excess > 0
    with pytest.raises(InvalidInputError, match="shape"):
        ups6.leg_lengths([0.0, 0.0, 2.0])
    with pytest.raises(InvalidInputError, match="non-finite"):
        ups6.leg_lengths([0.0, 0.0, np.nan, 0.0, 0.0, 0.0])
    with pytest.raises(InvalidInputError, match="one pose"):
        ups6.configuration(np.zeros((2, 6)))
    with pytest.raises(InvalidInputError, match="platform_radius"):
        ups6.Ups6Geometry(platform_radius=-1.0)
