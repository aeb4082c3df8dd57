"""Closed-loop kinematics: closures, Jacobians, IK/FK, singularities (paper eqs. 1-7)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from conftest import random_pose
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import hexarot
from hexarot.geometry import (
    euler_rate_matrix,
    euler_to_rotation,
    platform_to_world,
    rotation_to_euler,
)

POSES = st.integers(min_value=0, max_value=2**32 - 1)
SETTINGS = settings(max_examples=25, deadline=None,
                    suppress_health_check=[HealthCheck.function_scoped_fixture])


def _pose(seed, robot, scale=1.0):
    return random_pose(np.random.default_rng(seed), robot, scale)


@SETTINGS
@given(seed=POSES)
def test_ik_closes_every_loop(robot, seed):
    q = robot.configuration(_pose(seed, robot))
    assert np.abs(robot.constraint_residual(q)).max() < 1e-12


@SETTINGS
@given(seed=POSES)
def test_ik_then_fk_returns_the_pose(robot, seed):
    pose = _pose(seed, robot)
    back = robot.forward_kinematics(robot.inverse_kinematics(pose))
    np.testing.assert_allclose(back, pose, atol=1e-10)


def test_fk_methods_agree(robot, rng):
    for _ in range(3):
        pose = random_pose(rng, robot)
        alpha = robot.inverse_kinematics(pose)
        newton = robot.forward_kinematics(alpha)
        integrated = robot.forward_kinematics(alpha, method="integrate")
        np.testing.assert_allclose(integrated, newton, atol=1e-8)
        np.testing.assert_allclose(newton, pose, atol=1e-10)


def test_euler_convention_round_trip(rng):
    angles = rng.uniform(-1.2, 1.2, size=(50, 3))
    np.testing.assert_allclose(rotation_to_euler(euler_to_rotation(angles)), angles, atol=1e-12)
    # omega = E(angles) @ angles_dot, against the finite difference of R
    a, ad, h = angles[0], rng.normal(size=3), 1e-6
    rdot = (euler_to_rotation(a + h * ad) - euler_to_rotation(a - h * ad)) / (2 * h)
    omega_hat = rdot @ euler_to_rotation(a).T
    omega = np.array([omega_hat[2, 1], omega_hat[0, 2], omega_hat[1, 0]])
    np.testing.assert_allclose(euler_rate_matrix(a) @ ad, omega, atol=1e-8)


def test_platform_frame_is_the_pose(robot, rng):
    pose = random_pose(rng, robot)
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, robot.to_pinocchio(robot.configuration(pose)))
    placement = data.oMf[robot.closed_loop.platform_frame]
    np.testing.assert_allclose(placement.translation, pose[:3], atol=1e-14)
    np.testing.assert_allclose(placement.rotation, euler_to_rotation(pose[3:]), atol=1e-14)
    np.testing.assert_allclose(placement.homogeneous, platform_to_world(pose), atol=1e-14)


def test_constraint_jacobian_matches_finite_differences(robot, rng):
    q = robot.configuration(random_pose(rng, robot))
    q = q + 0.01 * rng.normal(size=24)  # off the manifold too
    jac = robot.constraint_jacobian(q)
    h = 1e-7
    fd = np.column_stack([
        (robot.constraint_residual(q + h * e) - robot.constraint_residual(q - h * e)) / (2 * h)
        for e in np.eye(24)
    ])
    np.testing.assert_allclose(jac, fd, atol=1e-8)


def test_constraint_bias_matches_finite_differences(robot, rng):
    q = robot.configuration(random_pose(rng, robot))
    qdot = rng.normal(size=24)
    h = 1e-6
    fd = (robot.constraint_jacobian(q + h * qdot) - robot.constraint_jacobian(q - h * qdot)) @ qdot
    np.testing.assert_allclose(robot.constraint_bias(q, qdot), fd / (2 * h), atol=1e-7)


def test_pinocchio_constraint_jacobian_agrees(robot, rng):
    """Pinocchio's own closure Jacobian (rows in the leg-side joint frame) is R^T J."""
    q = robot.configuration(random_pose(rng, robot))
    model, data = robot.model, robot.model.createData()
    cms = list(robot.constraint_models)
    cds = [cm.createData() for cm in cms]
    qp = robot.to_pinocchio(q)
    pin.computeJointJacobians(model, data, qp)
    pin.framesForwardKinematics(model, data, qp)
    for cm, cd in zip(cms, cds, strict=True):
        cm.calc(model, data, cd)
    jpin = pin.getConstraintsJacobian(model, data, cms, cds)  # (18, 24), Pinocchio order
    ours = robot.constraint_jacobian(q)
    for i, cm in enumerate(cms):
        rot = (data.oMi[cm.joint1_id] * cm.joint1_placement).rotation
        rows = slice(3 * i, 3 * i + 3)
        np.testing.assert_allclose(rot @ jpin[rows][:, robot.closed_loop.paper_to_pin],
                                   ours[rows], atol=1e-12)


def test_dependent_rates_match_closed_form_ik(robot, rng):
    """Eq. (5) (Pinocchio Jacobians) against finite differences of the closed-form IK."""
    pose = random_pose(rng, robot)
    rate = np.r_[rng.normal(size=3) * 0.1, rng.normal(size=3) * 0.3]
    q = robot.configuration(pose)
    h = 1e-6
    fd = (robot.configuration(pose + h * rate) - robot.configuration(pose - h * rate)) / (2 * h)
    np.testing.assert_allclose(robot.dependent_rates(q, rate), fd[6:], atol=1e-7)


def test_dependent_accelerations_match_second_differences(robot, rng):
    """Eq. (6), J_dot q_dot included, against the IK along a quadratic pose path."""
    pose = random_pose(rng, robot)
    rate, acc = rng.normal(size=6) * 0.2, rng.normal(size=6)
    q = robot.configuration(pose)
    h = 1e-4

    def qd(t):
        return robot.configuration(pose + rate * t + 0.5 * acc * t * t)[6:]

    fd = (qd(h) - 2 * qd(0.0) + qd(-h)) / h**2
    np.testing.assert_allclose(robot.dependent_accelerations(q, rate, acc), fd, atol=2e-5)


def test_motor_jacobian_two_formulations_and_fd(robot, rng):
    pose = random_pose(rng, robot)
    jac = robot.motor_jacobian(pose)
    np.testing.assert_allclose(
        jac, robot.kinematics.motor_to_pose_jacobian_closed_form(pose), rtol=1e-9, atol=1e-9)
    # its inverse is d(alpha)/d(pose): finite differences of the IK
    h = 1e-6
    fd = np.column_stack([
        (robot.inverse_kinematics(pose + h * e) - robot.inverse_kinematics(pose - h * e)) / (2 * h)
        for e in np.eye(6)
    ])
    np.testing.assert_allclose(np.linalg.inv(jac), fd, atol=1e-6)


def test_configuration_map_round_trip(robot, rng):
    q = rng.normal(size=24)
    np.testing.assert_array_equal(robot.from_pinocchio(robot.to_pinocchio(q)), q)
    names = [robot.model.names[robot.model.joints[j].id] for j in range(1, robot.model.njoints)]
    qp = robot.to_pinocchio(np.arange(24.0))
    for jid in range(1, robot.model.njoints):
        name = robot.model.names[jid]
        k = qp[robot.model.idx_qs[jid]]
        expected = hexarot.Hexarot.coordinate_names[int(k)]
        # joint names and the paper's coordinate names agree on what each entry is
        tag = {"platform_x": "X", "platform_y": "Y", "platform_z": "Z",
               "platform_theta": "theta", "platform_phi": "phi", "platform_psi": "psi"}
        if name in tag:
            assert expected == tag[name]
        elif name.startswith("motor"):
            assert expected == "alpha" + name[-1]
        else:
            leg, kind = name[3], name.split("_")[1]
            assert expected == f"{kind}{leg}"
    assert len(names) == 24


# ---- errors ------------------------------------------------------------------------
def test_unreachable_pose_names_the_leg(robot):
    with pytest.raises(hexarot.UnreachablePoseError, match=r"leg \d .*beyond its limit") as exc:
        robot.inverse_kinematics([0.0, 0.0, 1.5, 0, 0, 0])
    assert 1 <= exc.value.leg <= 6 and exc.value.excess > 0


@pytest.mark.parametrize("bad", [[0, 0, np.nan, 0, 0, 0], [0, 0, 0.55], np.zeros((2, 7))])
def test_bad_pose_input_raises(robot, bad):
    with pytest.raises(hexarot.InvalidInputError):
        robot.inverse_kinematics(bad)


def test_bad_configuration_input_raises(robot):
    with pytest.raises(hexarot.InvalidInputError, match="24 entries"):
        robot.constraint_residual(np.zeros(23))
    with pytest.raises(hexarot.InvalidInputError, match="non-finite"):
        robot.constraint_jacobian(np.full(24, np.inf))


def test_fk_without_solution_raises_closure_error(robot):
    alpha = robot.inverse_kinematics(hexarot.NOMINAL_POSE)
    alpha[0] += 2.5  # one crank turned far: no assembly near the guess
    with pytest.raises(hexarot.ClosureError):
        robot.forward_kinematics(alpha)


def test_euler_singularity_is_refused(robot):
    pose = [0.0, 0.0, 0.55, 0.0, np.pi / 2, 0.0]
    with pytest.raises(hexarot.SingularConfigurationError, match="Euler"):
        robot.check_singularity(pose)
    with pytest.raises(hexarot.SingularConfigurationError, match="Euler"):
        robot.motor_jacobian(pose)
    with pytest.raises(hexarot.SingularConfigurationError, match="Euler"):
        robot.inverse_dynamics(pose, np.zeros(6), np.zeros(6))


def test_singularity_measures_respond(robot):
    rep = robot.singularity(hexarot.NOMINAL_POSE)
    assert np.all(rep.reach_ratio < 1) and np.isfinite(rep.condition) and rep.det_jx != 0
    # walking a leg towards its reach limit drives its reach ratio to 1 and then raises
    z = np.linspace(0.55, 1.2, 400)
    ratios = []
    for zi in z:
        try:
            ratios.append(robot.singularity([0, 0, zi, 0, 0, 0]).reach_ratio.max())
        except hexarot.UnreachablePoseError:
            break
    assert ratios[-1] > 0.99 and np.argmax(ratios) == len(ratios) - 1
    assert np.all(np.diff(ratios[-20:]) > 0)  # rising to the limit
