"""Closed-form IK of any 6-RUS leg layout: against the generic core's Newton IK, the
rod-length equation itself, the branch rule, and the typed errors naming leg and reason."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from _rus6 import BRANCHES, CHAIN_ROUNDOFF, IK_ROUNDOFF, asymmetric_description, random_poses
from conftest import within

from hexarot import rus6
from hexarot.errors import InvalidInputError, UnreachablePoseError

#: The core's IK stops at residual <= 1e-12 (m, rad); its motor error is that times the
#: inverse kinematic map's gain, bounded by the serial condition (~40 here) over the crank
#: length: <= 2e-10. The issue's 1e-9 keeps a margin of 5; measured <= 8e-12.
CORE_TOL = 1e-9
#: |anchor - tip| - l' from the closed form: the anchor (~15 operations), the tip from the
#: angle (IK_ROUNDOFF times the crank <= 0.2 m, and ~6 operations), the norm (~6): ~30
#: roundings of lengths <= 1 m, <~ 6.6e-15 if all add up. Measured <= 3.6e-16 over 20 seeds
#: x 3 layouts x 50 poses, both numpy kernel sets; 1e-14 (28x).
LENGTH_TOL = 1e-14

LAYOUTS = {"paper": rus6.paper_description, "asymmetric": asymmetric_description,
           "asymmetric_ss": lambda: asymmetric_description("spherical_spherical")}


@pytest.fixture(scope="module", params=sorted(LAYOUTS))
def layout(request):
    desc = LAYOUTS[request.param]()
    return desc, rus6.build(desc)


def test_equals_the_core_ik(layout, rng):
    desc, mech = layout
    poses = random_poses(rng, desc, 12, mech=mech)
    sol = rus6.inverse_kinematics(desc, poses)
    err = max(float(np.abs(mech.inverse_kinematics(p) - sol.angles[k]).max())
              for k, p in enumerate(poses))
    within(err, CORE_TOL, f"rus6 IK vs core IK ({desc.name}, {desc.rod_ends})")


def test_closes_the_rod_length_equation(layout, rng):
    desc, _ = layout
    poses = random_poses(rng, desc, 50)
    sol = rus6.inverse_kinematics(desc, poses)
    rods = np.linalg.norm(sol.anchors - sol.crank_tips, axis=-1)
    within(float(np.abs(rods - np.array(desc.rod_length)).max()), LENGTH_TOL, "rod lengths")
    cranks = np.linalg.norm(sol.crank_tips - desc.motor_matrices[:, :3, 3], axis=-1)
    within(float(np.abs(cranks - np.array(desc.crank_length)).max()), LENGTH_TOL, "cranks")
    # the crank turns in its motor's plane: normal to the motor frame's z
    tips = sol.crank_tips - desc.motor_matrices[:, :3, 3]
    within(float(np.abs(np.einsum("nki,ki->nk", tips, desc.motor_matrices[:, :3, 2])).max()),
           LENGTH_TOL, "crank in the motor plane")
    # and sits where the reading says: Rz(theta + offset) x in the motor frame
    phi = sol.angles + np.array([leg.angle_offset for leg in desc.legs])
    m = desc.motor_matrices
    expect = np.array(desc.crank_length)[:, None] * (
        np.cos(phi)[..., None] * m[:, :3, 0] + np.sin(phi)[..., None] * m[:, :3, 1])
    within(float(np.abs(expect - tips).max()), LENGTH_TOL, "crank from the reading")


def test_branch_is_the_documented_side(layout, rng):
    """branch = sign(z . (e x c)): the elbow's side of the plane through the motor axis and
    the anchor (the module docstring's rule)."""
    desc, _ = layout
    sol = rus6.inverse_kinematics(desc, random_poses(rng, desc, 30))
    m = desc.motor_matrices
    e = sol.anchors - m[:, :3, 3]
    c = sol.crank_tips - m[:, :3, 3]
    side = np.sign(np.einsum("ki,nki->nk", m[:, :3, 2], np.cross(e, c)))
    # signs (+-1), exact: away from a serial singularity (reach ratio < 0.9) z . (e x c) is a
    # finite fraction of |e| |c|, far from its round-off
    assert np.all(side == np.array([leg.branch for leg in desc.legs]))


def test_mixed_branches_are_distinct_assemblies():
    desc = asymmetric_description()
    assert sorted(set(BRANCHES)) == [-1, 1]
    flipped = dataclasses.replace(desc, legs=tuple(
        dataclasses.replace(leg, branch=-leg.branch, limits=(-math.pi, math.pi))
        for leg in desc.legs))
    a = rus6.inverse_kinematics(desc, desc.reference_pose, check=False)
    b = rus6.inverse_kinematics(flipped, desc.reference_pose, check=False)
    # the other branch is the crank mirrored about the plane through the axis and the anchor
    assert np.all(np.abs(a.crank_tips - b.crank_tips).max(axis=-1) > 0.05)
    # exact by construction: the reach ratio |C| / rho is computed before the branch (or the
    # limits) enter, from the same anchors
    np.testing.assert_array_equal(a.reach_ratio, b.reach_ratio)


def test_out_of_reach_names_the_leg():
    desc = rus6.paper_description()
    ref = np.array(desc.reference_pose)
    far = np.array([ref, ref + [0.0, 0.0, 0.5, 0, 0, 0]])  # half a metre up: beyond every leg
    with pytest.raises(UnreachablePoseError) as info:
        rus6.inverse_kinematics(desc, far)
    err = info.value
    assert (err.leg, err.reason) == (1, "reach") and "pose 1" in str(err)
    assert err.excess > 0
    # without check: reported, finite
    sol = rus6.inverse_kinematics(desc, far, check=False)
    assert sol.reachable.tolist() == [True, False]
    assert np.all(np.isfinite(sol.angles)) and np.all(sol.reach_ratio[1] > 1)
    assert math.isclose(err.excess, sol.reach_ratio[1, 0] - 1.0)


def test_motor_limit_names_the_leg_and_headroom_is_the_distance():
    desc = rus6.paper_description()
    legs = list(desc.legs)
    legs[3] = dataclasses.replace(legs[3], limits=(-0.05, 0.02))  # home reads 0: inside
    narrow = dataclasses.replace(desc, legs=tuple(legs))
    ref = np.array(desc.reference_pose)
    home = rus6.inverse_kinematics(narrow, ref)
    # the home reading is 0 to the closed form's round-off (IK_ROUNDOFF)
    within(abs(float(home.headroom[0, 3]) - 0.02), IK_ROUNDOFF, "headroom at home")
    for dz in (0.03, -0.03):  # up and down move motor 4 both ways
        pose = ref + [0.0, 0.0, dz, 0, 0, 0]
        sol = rus6.inverse_kinematics(narrow, pose, check=False)
        theta = sol.angles[0, 3]
        # the module's min(theta - lo, hi - theta): the same two roundings on values <= 0.1
        # rad (equal to the bit here; another order of them: <= 2 ulp(0.1) = 2.8e-17); 1e-15
        within(abs(float(sol.headroom[0, 3]) - min(theta + 0.05, 0.02 - theta)), 1e-15,
               "headroom")
        with pytest.raises(UnreachablePoseError) as info:
            rus6.inverse_kinematics(narrow, pose)
        assert (info.value.leg, info.value.reason) == (4, "motor_limit")
        assert "motor 4" in str(info.value) and "limits" in str(info.value)
        # exact by construction: the excess is the negated headroom of the same computation
        assert info.value.excess == -sol.headroom[0, 3]


def test_ball_cone_names_the_leg():
    desc = rus6.paper_description()
    legs = list(desc.legs)
    legs[5] = dataclasses.replace(legs[5], ball_cone=0.05)
    coned = dataclasses.replace(desc, legs=tuple(legs))
    ref = np.array(desc.reference_pose)
    # the cone's axis is the rod at the reference, computed the same way: the angle between
    # two directions equal but for round-off, atan2(|d x r|, d . r), is their relative
    # round-off, ~10 operations of 1 ulp (2.2e-15); measured 1.1e-16, bound 5e-15
    within(float(rus6.inverse_kinematics(coned, ref).cone_angle.max()), 5e-15,
           "cone angle 0 at the reference")
    pose = ref + [0.0, 0.0, 0.0, 0.0, 0.0, 0.3]  # a yaw swings every rod
    sol = rus6.inverse_kinematics(coned, pose, check=False)
    assert sol.cone_angle[0, 5] > 0.05 and sol.reachable[0]
    with pytest.raises(UnreachablePoseError) as info:
        rus6.inverse_kinematics(coned, pose)
    assert (info.value.leg, info.value.reason) == (6, "ball_cone")
    # the same pose without a cone on that leg passes
    rus6.inverse_kinematics(desc, pose)


def test_task_offset_moves_the_task_frame():
    """IK takes task poses: with task_offset O, the platform is at T_task O^-1 (checked
    through the core's task frame 'task' at the reference). The reference closes before any
    Newton step (test_reference_configuration_is_closed), so the task pose read there is
    the chain's round-off, CHAIN_ROUNDOFF (measured 1.4e-17: 1-2 ulp of each coordinate).
    An offset mistaken by 1e-13 m or rad fails."""
    desc = asymmetric_description()
    mech = rus6.build(desc)
    assert mech.task.frame == "task"
    within(float(np.abs(mech.task_coordinates(mech.q_reference)
                        - np.array(desc.reference_pose)).max()), CHAIN_ROUNDOFF,
           "task at reference")


@pytest.mark.parametrize("bad", [np.zeros(5), np.zeros((2, 7)), [np.nan] * 6, "pose"])
def test_bad_poses(bad):
    with pytest.raises(InvalidInputError):
        rus6.inverse_kinematics(rus6.paper_description(), bad)
