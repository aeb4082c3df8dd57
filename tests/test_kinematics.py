"""Closed-loop kinematics: closures, Jacobians, IK/FK, singularities (paper eqs. 1-7)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from conftest import random_pose
from hypothesis import assume, given, settings
from hypothesis import strategies as st

import hexarot
from hexarot.errors import AssemblyModeError
from hexarot.geometry import (
    euler_rate_matrix,
    euler_to_rotation,
    platform_to_world,
    rotation_to_euler,
)
from hexarot.kinematics import _FK_UNKNOWNS
from hexarot.leg_kinematics import platform_conditioning, reach_ratios, solve_legs

EPS = np.finfo(float).eps
#: the Newton FK's stopping tolerance on the closure residual (m), its default
FK_TOL = 1e-12
#: half-widths of the issue's box around the nominal pose: +-0.3 m, +-0.55 rad; about 76 % of
#: it is reachable and 3 % of that is in the other assembly mode (det J_x < 0)
WIDE = np.array([0.3, 0.3, 0.3, 0.55, 0.55, 0.55])
#: the box of conftest.random_pose (well inside the workspace)
NEAR_LO = np.array([-0.15, -0.15, -0.1, -0.3, -0.3, -0.3])
NEAR_HI = np.array([0.15, 0.15, 0.15, 0.3, 0.3, 0.3])
SETTINGS = settings(max_examples=25, deadline=None)


def _box(lo, hi):
    """Poses NOMINAL_POSE + offset, the offset drawn coordinate by coordinate (shrinks to
    the nominal pose)."""
    return st.tuples(*(st.floats(float(a), float(b)) for a, b in zip(lo, hi, strict=True))).map(
        lambda t: hexarot.NOMINAL_POSE + np.array(t))


WIDE_POSES = _box(-WIDE, WIDE)
NEAR_POSES = _box(NEAR_LO, NEAR_HI)
#: a small perturbation of a pose: 1 mm, 2 mrad
NUDGES = st.tuples(*([st.floats(-1e-3, 1e-3)] * 3 + [st.floats(-2e-3, 2e-3)] * 3)).map(np.array)


def _configuration_or_none(robot, pose):
    try:
        return robot.configuration(pose)
    except hexarot.UnreachablePoseError:
        return None


def _mode(robot, pose) -> int:
    return int(np.sign(robot.singularity(pose).det_jx))


def _jx_condition(robot, q) -> float:
    return robot.kinematics._jx_condition(q)


def _fk_error_bound(robot, q) -> float:
    """Newton stops once |F|_inf < FK_TOL; to first order the unknowns are then off by
    J_y^-1 F, so the pose error is at most ||J_y^-1||_inf FK_TOL (measured: <= 0.11 of it
    over 30 poses); x 2 for the second-order term and the round-off of F (~1e-16 m)."""
    jy = robot.constraint_jacobian(q)[:, _FK_UNKNOWNS]
    return 2.0 * np.linalg.norm(np.linalg.inv(jy), np.inf) * FK_TOL


def _motor_error(robot, res, alpha) -> float:
    """How far the closed-form IK of an FK result is from the motor angles FK was given."""
    return np.abs(np.angle(np.exp(1j * (robot.inverse_kinematics(res.pose) - alpha)))).max()


def _motor_bound(robot, res) -> float:
    """A pose error dx moves the IK's motors by J_m^-1 dx: the FK bound through J_m^-1."""
    jm_inv = np.linalg.inv(robot.motor_jacobian(res.pose))
    return np.linalg.norm(jm_inv, np.inf) * _fk_error_bound(robot, res.configuration)


@SETTINGS
@given(pose=WIDE_POSES)
def test_ik_closes_every_loop(robot, pose):
    q = _configuration_or_none(robot, pose)
    assume(q is not None)
    # the residual is a difference of positions of <= 1 m computed in a few dozen flops:
    # 45 ulps of 1 m (measured 3.3e-16 over 30 poses, i.e. 1.5 ulp)
    assert np.abs(robot.constraint_residual(q)).max() < 45 * EPS


@SETTINGS
@given(pose=NEAR_POSES)
def test_ik_then_fk_returns_the_pose(robot, pose):
    """Well inside the workspace, FK without a guess inverts the IK in the nominal mode."""
    q = _configuration_or_none(robot, pose)
    assume(q is not None and robot.singularity(pose).condition < 500)
    res = robot.forward_kinematics_result(q[6:12])
    assert res.assembly_mode == robot.kinematics.nominal_mode == _mode(robot, pose)
    assert res.residual < FK_TOL
    np.testing.assert_allclose(res.pose, pose, rtol=0, atol=_fk_error_bound(robot, q))
    # the same solve of the same motors in one process: exact
    np.testing.assert_array_equal(robot.forward_kinematics(q[6:12]), res.pose)


@SETTINGS
@given(pose=WIDE_POSES)
def test_fk_without_guess_solves_the_motors_in_the_nominal_mode(robot, pose):
    """Over the whole box, FK without a guess either returns a pose of the nominal mode that
    the motors reach (not necessarily ``pose``: 3 % of the box is the other mode, whose
    motor angles also have a nominal-mode assembly) or refuses with AssemblyModeError."""
    q = _configuration_or_none(robot, pose)
    assume(q is not None)
    alpha = q[6:12]
    nominal = robot.kinematics.nominal_mode
    try:
        res = robot.forward_kinematics_result(alpha)
    except AssemblyModeError as exc:
        assert exc.expected == nominal and exc.found in (-nominal, None)
        return
    assert res.assembly_mode == nominal == _mode(robot, res.pose)  # reported = closed form
    assert res.residual < FK_TOL
    assert _motor_error(robot, res, alpha) < _motor_bound(robot, res)


@SETTINGS
@given(pose=WIDE_POSES, nudge=NUDGES)
def test_fk_follows_the_guess_into_its_mode(robot, pose, nudge):
    """A guess 1 mm / 2 mrad from a pose (either mode, away from the singularities: J_x
    condition < 1e3, reach ratio < 0.99) leads FK back to that pose, in its mode."""
    q = _configuration_or_none(robot, pose)
    assume(q is not None and _configuration_or_none(robot, pose + nudge) is not None)
    assume(_jx_condition(robot, q) < 1e3 and robot.singularity(pose).reach_ratio.max() < 0.99)
    res = robot.forward_kinematics_result(q[6:12], guess=pose + nudge)
    assert res.assembly_mode == _mode(robot, pose)
    np.testing.assert_allclose(res.pose, pose, rtol=0, atol=_fk_error_bound(robot, q))


def _other_mode_poses(robot, rng, n=20000):
    """Reachable poses of the wide box in the mode opposite to the nominal one, J_x
    condition < 1e3 and reach ratio < 0.99 (about 2.5 % of the box's draws)."""
    poses = hexarot.NOMINAL_POSE + rng.uniform(-WIDE, WIDE, (n, 6))
    poses = poses[solve_legs(robot.geometry, poses).reachable]
    _, det = platform_conditioning(robot.geometry, poses, solve_legs(robot.geometry, poses), 0.2)
    poses = poses[np.sign(det) == -robot.kinematics.nominal_mode]
    return [p for p in poses if _jx_condition(robot, robot.configuration(p)) < 1e3
            and robot.singularity(p).reach_ratio.max() < 0.99]


def test_same_motors_two_modes_fk_returns_the_one_asked_for(robot, rng):
    """The motor angles of an other-mode pose: with a guess near it, FK returns it, in its
    mode; without a guess, never that pose silently: either its nominal-mode twin (same
    motors, another pose) or a typed refusal (AssemblyModeError, or ClosureError when the
    end is on another elbow branch). Twins and AssemblyModeErrors both occur (about 5 : 1
    over the box)."""
    nominal = robot.kinematics.nominal_mode
    twins = refusals = 0
    for pose in _other_mode_poses(robot, rng)[:60]:
        q = robot.configuration(pose)
        alpha = q[6:12]
        near = robot.forward_kinematics_result(alpha, guess=pose + 1e-4)
        assert near.assembly_mode == -nominal
        np.testing.assert_allclose(near.pose, pose, rtol=0, atol=_fk_error_bound(robot, q))
        try:
            res = robot.forward_kinematics_result(alpha)
        except AssemblyModeError as exc:
            assert (exc.expected, exc.found) in ((nominal, -nominal), (nominal, None))
            assert "+1 (det J_x > 0)" in str(exc) and "-1 (det J_x < 0)" in str(exc)
            with pytest.raises(AssemblyModeError):
                robot.forward_kinematics(alpha)  # the pose-only call refuses as well
            refusals += 1
            continue
        except hexarot.ClosureError as exc:
            assert "working mode" in str(exc)
            continue
        assert res.assembly_mode == nominal
        # a different pose (the opposite sign of det J_x says so; near the fold twins can
        # be mm apart, far above the FK bound) with the same motor angles
        assert np.abs(res.pose - pose).max() > max(1e-6, 1e3 * _fk_error_bound(robot, q))
        assert _motor_error(robot, res, alpha) < _motor_bound(robot, res)
        twins += 1
        if twins >= 2 and refusals >= 1:
            break
    assert twins >= 1 and refusals >= 1, (twins, refusals)


def test_a_guess_just_out_of_reach_is_only_a_starting_point(robot, rng):
    """On a ray from the nominal pose: the pose where the worst leg's reach ratio is 0.95
    (well inside), the guess where it is 1.001 (0.1 % out of reach). FK starts from a
    reachable point near the guess and finds the pose."""
    nominal = hexarot.NOMINAL_POSE
    tried = 0
    while tried < 3:
        ray = nominal + np.linspace(0.0, 6.0, 12001)[:, None] * (random_pose(rng, robot)
                                                                  - nominal)
        ratio = reach_ratios(robot.geometry, ray).max(axis=1)
        if not (ratio > 1.001).any():
            continue
        pose, guess = ray[np.argmax(ratio > 0.95)], ray[np.argmax(ratio > 1.001)]
        inside = ray[: np.argmax(ratio > 0.99)]
        cond, _ = platform_conditioning(robot.geometry, inside,
                                        solve_legs(robot.geometry, inside), 0.2)
        if cond.max() > 200:
            continue  # a ray that passes near a singularity before the pose

        tried += 1
        assert 1.001 < reach_ratios(robot.geometry, guess).max() < 1.005
        start = robot.kinematics.start_configuration(guess)
        assert reach_ratios(robot.geometry, start[:6]).max() <= robot.kinematics.guess_reach_ratio
        q = robot.configuration(pose)
        res = robot.forward_kinematics_result(q[6:12], guess=guess)
        assert res.assembly_mode == robot.kinematics.nominal_mode
        np.testing.assert_allclose(res.pose, pose, rtol=0, atol=_fk_error_bound(robot, q))


def test_fk_methods_agree(robot, rng):
    for _ in range(3):
        pose = random_pose(rng, robot)
        q = robot.configuration(pose)
        alpha = q[6:12]
        newton = robot.forward_kinematics(alpha)
        integrated = robot.forward_kinematics(alpha, method="integrate")
        # DOP853 at rtol 1e-10 on unknowns of order 1: a global error of ~1e-10 (measured
        # 6.3e-12 over 6 poses; no Newton polish on the integrated one)
        np.testing.assert_allclose(integrated, newton, atol=1e-10)
        np.testing.assert_allclose(newton, pose, atol=_fk_error_bound(robot, q))


def test_euler_convention_round_trip(rng):
    angles = rng.uniform(-1.2, 1.2, size=(50, 3))
    # atan2/asin of entries of R: ulps, amplified by 1/cos(phi) <= 1/cos(1.2) = 2.8 near the
    # edge of the draw: 45 ulps (measured 1 ulp over 30 x 50 draws)
    np.testing.assert_allclose(rotation_to_euler(euler_to_rotation(angles)), angles,
                               atol=45 * EPS)
    # omega = E(angles) @ angles_dot, against the finite difference of R
    a, ad, h = angles[0], rng.normal(size=3), 1e-6
    rdot = (euler_to_rotation(a + h * ad) - euler_to_rotation(a - h * ad)) / (2 * h)
    omega_hat = rdot @ euler_to_rotation(a).T
    omega = np.array([omega_hat[2, 1], omega_hat[0, 2], omega_hat[1, 0]])
    # central difference: round-off eps |R| / h = 2.2e-10 per unit rate (|ad| ~ 2), the
    # h^2 truncation 1e-12: 2e-9 (measured 1.4e-10 over 30 draws)
    np.testing.assert_allclose(euler_rate_matrix(a) @ ad, omega, atol=2e-9)


def test_platform_frame_is_the_pose(robot, rng):
    pose = random_pose(rng, robot)
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, robot.to_pinocchio(robot.configuration(pose)))
    placement = data.oMf[robot.closed_loop.platform_frame]
    # the same products of rotations in another order: a few ulps of 1 (measured <= 1 ulp
    # over 30 poses): 10 ulps
    np.testing.assert_allclose(placement.translation, pose[:3], atol=10 * EPS)
    np.testing.assert_allclose(placement.rotation, euler_to_rotation(pose[3:]), atol=10 * EPS)
    np.testing.assert_allclose(placement.homogeneous, platform_to_world(pose), atol=10 * EPS)


def test_constraint_jacobian_matches_finite_differences(robot, rng):
    q = robot.configuration(random_pose(rng, robot))
    q = q + 0.01 * rng.normal(size=24)  # off the manifold too
    jac = robot.constraint_jacobian(q)
    h = 1e-7
    fd = np.column_stack([
        (robot.constraint_residual(q + h * e) - robot.constraint_residual(q - h * e)) / (2 * h)
        for e in np.eye(24)
    ])
    # central difference of positions <= 1 m: round-off eps * 1 m / h = 2.2e-9 per ulp of
    # F, truncation h^2 |F^(3)| / 6 ~ 1e-14: 1e-8 (measured 1.25e-9 over 30 poses)
    np.testing.assert_allclose(jac, fd, atol=1e-8)


def test_constraint_bias_matches_finite_differences(robot, rng):
    q = robot.configuration(random_pose(rng, robot))
    qdot = rng.normal(size=24)
    h = 1e-6
    fd = (robot.constraint_jacobian(q + h * qdot) - robot.constraint_jacobian(q - h * qdot)) @ qdot
    # round-off eps |J| |qdot|_1 / (2h), |J| <= 1 m, |qdot|_1 ~ 20: 2e-9; truncation
    # h^2 |qdot|^3 ~ 1e-10: 5e-9 (measured 3.1e-10 over 30 draws)
    np.testing.assert_allclose(robot.constraint_bias(q, qdot), fd / (2 * h), atol=5e-9)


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
    # central difference of angles <= pi: round-off pi eps / h = 7e-10, truncation ~1e-12:
    # 5e-9 (measured 6.4e-10 over 30 draws)
    np.testing.assert_allclose(robot.dependent_rates(q, rate), fd[6:], atol=5e-9)


def test_dependent_accelerations_match_second_differences(robot, rng):
    """Eq. (6), J_dot q_dot included, against the IK along a quadratic pose path."""
    pose = random_pose(rng, robot)
    rate, acc = rng.normal(size=6) * 0.2, rng.normal(size=6)
    q = robot.configuration(pose)
    h = 1e-3  # Richardson: O(h^4) truncation; round-off ~4 eps |q| / h^2 ~ 1e-8

    def qd(t):
        return robot.configuration(pose + rate * t + 0.5 * acc * t * t)[6:]

    def second_difference(h):
        return (qd(h) - 2 * qd(0.0) + qd(-h)) / h**2

    fd = (4 * second_difference(h / 2) - second_difference(h)) / 3
    ref = robot.dependent_accelerations(q, rate, acc)
    # measured worst over 2000 seeds 2.4e-8 x max|ref| (relative: legs near their reach
    # limit have large higher derivatives); bound 2e-7 (x8). Without J_dot q_dot: >= 1.8e4 x
    np.testing.assert_allclose(ref, fd, rtol=0, atol=2e-7 * np.abs(ref).max())


def test_motor_jacobian_two_formulations_and_fd(robot, rng):
    pose = random_pose(rng, robot)
    jac = robot.motor_jacobian(pose)
    # two exact formulations of one 6x6 solve with entries of order 1, condition < 500:
    # 500 eps = 1.1e-13 (measured 1.2e-15 over 30 poses)
    np.testing.assert_allclose(
        jac, robot.kinematics.motor_to_pose_jacobian_closed_form(pose), rtol=0,
        atol=500 * EPS)
    # its inverse is d(alpha)/d(pose): finite differences of the IK
    h = 1e-6
    fd = np.column_stack([
        (robot.inverse_kinematics(pose + h * e) - robot.inverse_kinematics(pose - h * e)) / (2 * h)
        for e in np.eye(6)
    ])
    # central difference of angles: pi eps / h = 7e-10 round-off (measured 2.2e-9 over 30
    # poses); x 10
    np.testing.assert_allclose(np.linalg.inv(jac), fd, atol=2e-8)


def test_configuration_map_round_trip(robot, rng):
    q = rng.normal(size=24)
    # a permutation and its inverse: exact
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


def test_check_singularity_raises_at_a_bisected_parallel_singularity(robot, rng):
    """Along the straight pose segment from the nominal pose to an other-mode pose, det J_x
    changes sign; bisected to adjacent doubles, the pose there is refused as a parallel
    singularity, and on the way to it check_singularity first warns."""
    nominal = hexarot.NOMINAL_POSE
    t = np.linspace(0.0, 1.0, 201)
    for target in _other_mode_poses(robot, rng, 4000):
        reps = []
        for ti in t:
            try:
                reps.append(robot.singularity(nominal + ti * (target - nominal)))
            except hexarot.UnreachablePoseError:
                break
        # keep segments that stay reachable and clear of the legs' singularities, so the
        # parallel one is what check_singularity meets
        if len(reps) == len(t) and all(r.reach_ratio.max() < 0.99
                                       and np.abs(r.universal_cos).min() > 0.1 for r in reps):
            break
    else:
        pytest.fail("no clean segment to an other-mode pose")
    sign = np.sign([r.det_jx for r in reps])
    k = int(np.argmax(sign != sign[0]))
    assert k > 0
    lo, hi = t[k - 1], t[k]

    def pose_at(s):
        return nominal + s * (target - nominal)

    def det(s):
        return robot.singularity(pose_at(s)).det_jx

    while np.nextafter(lo, hi) < hi:  # bisect down to adjacent doubles
        mid = 0.5 * (lo + hi)
        if mid in (lo, hi):
            break
        lo, hi = (mid, hi) if np.sign(det(mid)) == sign[0] else (lo, mid)
    assert np.sign(det(lo)) == -np.sign(det(hi))
    for s in (lo, hi):  # on both sides of det J_x = 0
        with pytest.raises(hexarot.SingularConfigurationError, match="parallel singularity"):
            robot.check_singularity(pose_at(s))
    # the condition number grows like 1 / distance: somewhere between 1e-2 and 1e-8 of the
    # segment before it, it lies between the warning (1e3) and the error (1e6) levels
    kin = robot.kinematics
    warned = 0
    for d in np.logspace(-2, -8, 25):
        cond = robot.singularity(pose_at(lo - d)).condition
        if kin.warn_condition < cond < kin.max_condition:
            with pytest.warns(hexarot.NearSingularityWarning, match="parallel singularity"):
                robot.check_singularity(pose_at(lo - d))
            warned += 1
    assert warned > 0
