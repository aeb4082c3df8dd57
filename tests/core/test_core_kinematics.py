"""Generic kinematics of hexarot.core on two hand-written mechanisms: a planar four-bar
(point_3d closure, redundant rows, a locked joint) and two six-joint chains welded by a
frame_6d closure. Closed forms where they exist, finite differences for every derivative."""

from __future__ import annotations

import core_fourbar as fourbar
import numpy as np
import pinocchio as pin
import pytest
from conftest import within
from hypothesis import given
from hypothesis import strategies as st

import hexarot.core as core

EPS = np.finfo(float).eps
#: central differences with step H: truncation H^2/6 |r'''| (|r'''| <= ~10 for links under
#: 1 m and rates under 1 rad/s: 2e-11) plus round-off eps |r| / H (~1e-16 / 1e-6 = 1e-10).
#: Measured worst 5.5e-10 (the weld's bias); bound 2e-9.
H = 1e-6
FD_TOL = 2e-9


@pytest.fixture(scope="module")
def fb(tmp_path_factory):
    return core.load_mechanism(fourbar.write(tmp_path_factory.mktemp("fourbar")))


@pytest.fixture(scope="module")
def weld(tmp_path_factory):
    return core.load_mechanism(fourbar.write_weld(tmp_path_factory.mktemp("weld")))


@pytest.fixture(scope="module")
def fweld(tmp_path_factory):
    """The weld on a floating joint: a quaternion in q (nq = nv + 1)."""
    return core.load_mechanism(fourbar.write_floating_weld(tmp_path_factory.mktemp("fweld")))


def _fd(f, mech, q, v):
    """d/dt f(integrate(q, t v)) at t = 0, central."""
    return (f(pin.integrate(mech.model, q, H * v)) - f(pin.integrate(mech.model, q, -H * v))) / (
        2 * H)


def _random_state(mech, rng, closed: bool):
    if closed:
        q = mech.assemble(mech.motor_positions(mech.q_reference) + rng.uniform(-0.3, 0.3,
                                                                             mech.n_actuators))
        v = mech.velocity_from_motors(q, rng.uniform(-1, 1, mech.n_actuators))
    else:
        q = pin.integrate(mech.model, mech.q_reference, rng.uniform(-0.3, 0.3, mech.model.nv))
        v = rng.uniform(-1, 1, mech.model.nv)
    return q, v


# ---- the four-bar -----------------------------------------------------------------------------
def test_fourbar_mobility_is_one_with_a_redundant_row(fb):
    # 3 joints (the antenna is locked away), a 3-row point closure of rank 2 (the linkage is
    # planar: the y row vanishes): mobility 1
    assert fb.joint_names == ("crank_joint", "coupler_joint", "rocker_joint")
    assert (fb.n_closure_rows, fb.closure_rank, fb.mobility, fb.idle_motions) == (3, 2, 1, 0)
    text = fb.describe()
    assert "mobility 1 = nv 3 - rank 2" in text
    assert "antenna_joint" in text and "locked" in text


def test_fourbar_forward_kinematics_is_the_closed_form(fb):
    """A sweep of the crank over a full turn, each FK warm-started from the previous one:
    joints and coupler point equal the circle-intersection solution. Tolerance: the closure
    is solved to 1e-12 m; the joint error is at most that over the smallest singular value
    of the passive columns (0.03 m over the sweep): 3e-11; bound 1e-10."""
    q = fb.q_reference
    for crank in np.linspace(0.5, 0.5 + 2 * np.pi, 73):
        x, q = fb.forward_kinematics([crank], guess=q, return_configuration=True)
        coupler, rocker, point = fourbar.closed_form(crank)
        wrap = (q[1:] - [coupler, rocker] + np.pi) % (2 * np.pi) - np.pi
        within(np.abs(wrap).max(), 1e-10, "fourbar fk joints")
        within(np.abs(x - point).max(), 1e-10, "fourbar fk point")


@given(st.floats(-np.pi, np.pi))
def test_fourbar_inverse_kinematics_round_trip(fb, crank):
    """IK of the coupler point that FK gives (from the reference, which is on the same
    assembly branch) returns the crank angle: the same bound as FK (1e-10)."""
    x, q = fb.forward_kinematics([crank], guess=fb.configuration({"crank_joint": crank}),
                                 return_configuration=True)
    motors = fb.inverse_kinematics(x, guess=q + 0.02)
    assert abs((motors[0] - crank + np.pi) % (2 * np.pi) - np.pi) < 1e-10
    # a 4x4 and a pin.SE3 give the same (a position task reads the translation only)
    m = pin.SE3(np.eye(3), x)
    assert abs(fb.inverse_kinematics(m.homogeneous, guess=q)[0] - motors[0]) < 1e-10
    assert abs(fb.inverse_kinematics(m, guess=q)[0] - motors[0]) < 1e-10


@pytest.mark.parametrize("closed", [False, True])
@pytest.mark.parametrize("which", ["fb", "weld", "fweld"])
def test_closure_jacobian_and_bias_by_finite_differences(which, closed, request, rng):
    mech = request.getfixturevalue(which)
    for _ in range(5):
        q, v = _random_state(mech, rng, closed)
        jac = mech.closure_jacobian(q)
        within(np.abs(jac @ v - _fd(mech.closure_residual, mech, q, v)).max(), FD_TOL,
               f"{which} closure J")
        # J_dot v = d/dt [J(q(t)) v] along q(t) = integrate(q, t v) (a = 0)
        fd = _fd(lambda qq, v=v: mech.closure_jacobian(qq) @ v, mech, q, v)
        within(np.abs(mech.closure_bias(q, v) - fd).max(), FD_TOL, f"{which} closure bias")
        jt = mech.task_jacobian(q)
        within(np.abs(jt @ v - _fd(mech.task_coordinates, mech, q, v)).max(), FD_TOL,
               f"{which} task J")
        fd = _fd(lambda qq, v=v: mech.task_jacobian(qq) @ v, mech, q, v)
        within(np.abs(mech.task_bias(q, v) - fd).max(), FD_TOL, f"{which} task bias")


def _solve_scale(a, x, b) -> float:
    """eps (|a|_inf |x|_inf + |b|_inf): the unit of a solve's normwise backward error."""
    return EPS * (np.abs(a).sum(axis=1).max() * np.abs(x).max() + np.abs(b).max())


@pytest.mark.parametrize("which", ["fb", "weld", "fweld"])
def test_projections_and_actuator_task_jacobian(which, request, rng):
    """On the manifold: projected velocities and accelerations satisfy the closure at first
    and second order (round-off: 1e-12), and the actuator-to-task Jacobian is a central
    difference of FK over the motors. FK is solved to 1e-12, so its difference uses step
    1e-4: round-off 1e-12 / 1e-4 = 1e-8, truncation 1e-8 |x'''| ~ 1e-8; bound 1e-7
    (measured 3e-9)."""
    mech = request.getfixturevalue(which)
    q, _ = _random_state(mech, rng, True)
    rates = rng.uniform(-1, 1, mech.n_actuators)
    v = mech.velocity_from_motors(q, rates)
    assert np.abs(mech.closure_jacobian(q) @ v).max() < 1e-12
    # the motor rows of the minimum-norm solve [J; S] x = [c; motors] (LAPACK's SVD lstsq,
    # backward stable): |x[motors] - motors| <= n eps (|A| |x| + |b|) (inf-norms, n = nv
    # unknowns); measured <= 1.5 eps (|A| |x| + |b|) (nv = 3 to 12), up to 1e-14 absolute
    a_full = np.vstack([mech.closure_jacobian(q), np.eye(mech.model.nv)[mech.actuated_v]])
    within(np.abs(v[mech.actuated_v] - rates).max() / _solve_scale(a_full, v, rates),
           mech.model.nv, f"{which} motor rates")
    acc = rng.uniform(-1, 1, mech.n_actuators)
    a = mech.acceleration_from_motors(q, v, acc)
    assert np.abs(mech.closure_jacobian(q) @ a + mech.closure_bias(q, v)).max() < 1e-12
    b = np.concatenate([mech.closure_bias(q, v), acc])
    within(np.abs(a[mech.actuated_v] - acc).max() / _solve_scale(a_full, a, b), mech.model.nv,
           f"{which} motor accelerations")
    jx = mech.actuator_task_jacobian(q)
    np.testing.assert_allclose(jx @ rates, mech.task_jacobian(q) @ v, atol=1e-12)
    motors = mech.motor_positions(q)
    h = 1e-4
    fd = np.column_stack([
        (mech.forward_kinematics(motors + h * e, guess=q)
         - mech.forward_kinematics(motors - h * e, guess=q)) / (2 * h)
        for e in np.eye(mech.n_actuators)])
    within(np.abs(jx - fd).max(), 1e-7, f"{which} actuator-task J")
    # task rates back to the same velocity (the weld has as many task coordinates as dof)
    if which != "fb":
        v2 = mech.velocity_from_task(q, mech.task_jacobian(q) @ v)
        np.testing.assert_allclose(v2, v, atol=1e-11)


def test_weld_fk_ik_round_trip(weld, rng):
    """IK of the pose FK gives (coordinates, 4x4, SE3) returns the motors: the welded chains
    are solved to 1e-12; the motors within cond (15) x that: bound 1e-10."""
    for _ in range(5):
        motors = weld.motor_positions(weld.q_reference) + rng.uniform(-0.2, 0.2, 6)
        x, q = weld.forward_kinematics(motors, return_configuration=True)
        for target in (x, weld.task_placement(q), weld.task_placement(q).homogeneous):
            within(np.abs(weld.inverse_kinematics(target) - motors).max(), 1e-10, "weld ik")
        # the task's pose coordinates of the 'p' chain are its joint values (the chain's
        # prismatic x y z then revolute x y z realise [x y z] and Rx Ry Rz)
        np.testing.assert_allclose(x[3:], q[[9, 10, 11]], atol=1e-12)


def test_euler_convention_round_trip(rng):
    for _ in range(20):
        ang = rng.uniform([-3, -1.5, -3], [3, 1.5, 3])
        r = core.rotation_from_euler(ang)
        np.testing.assert_allclose(core.euler_from_rotation(r), ang, atol=1e-12)
        t, p, s = ang
        expect = (pin.utils.rotate("x", t) @ pin.utils.rotate("y", p)
                  @ pin.utils.rotate("z", s))
        # each entry: <= 2 products of 3 sines/cosines (<= 1 in size), each factor rounded
        # (u = eps / 2), each product twice, the sum once: <= 13 u per side, 13 eps between
        # the two (measured 1 eps over 2e4 draws); 16 eps = 3.6e-15
        np.testing.assert_allclose(r, expect, rtol=0, atol=16 * EPS)


def test_euler_rate_matrix_and_its_closed_form_inverse(rng):
    """E maps the angles' rates to the world angular velocity: against a central difference
    of rotation_from_euler (log3 of R(a + h ad) R(a - h ad)^T over 2h, h = 1e-6: round-off
    ~eps / h = 2e-10, measured 3.9e-10 over 2000 draws; truncation h^2 ~ 1e-12): bound 1e-8.
    The compiled E^-1 (the task Jacobian's and the task-space terms') is its inverse: each
    entry of E^-1 E a sum of three products of entries <= 1 / cos(phi) <= 2.8 (|phi| <= 1.2),
    each entry of E^-1 rounded <= 3 times: <= ~25 u = 13 eps (measured 1.2 eps): 16 eps."""
    from hexarot.core.kinematics import euler_rate_inverse, euler_rate_matrix

    h = 1e-6
    for _ in range(50):
        a = rng.uniform([-3, -1.2, -3], [3, 1.2, 3])
        ad = rng.uniform(-1, 1, 3)
        omega = pin.log3(core.rotation_from_euler(a + h * ad)
                         @ core.rotation_from_euler(a - h * ad).T) / (2 * h)
        e = euler_rate_matrix(a[0], a[1])
        within(np.abs(omega - e @ ad).max(), 1e-8, "E against finite differences")
        within(np.abs(euler_rate_inverse(a[0], a[1]) @ e - np.eye(3)).max(), 16 * EPS,
               "E^-1 E - I")


def test_serial_measure_vanishes_where_the_driving_chain_is_singular(weld):
    """The weld's 'a' chain (the motors) has a singular 6x6 Jacobian where the determinant
    of the closure Jacobian's motor columns changes sign (found by bisection over a4 in
    [-1, -0.5]; a scan shows one root there). With the task held the motors can move there:
    the serial measure drops to round-off (bound 1e-8, against 0.13 at the reference),
    while the parallel measure stays O(0.1)."""
    from scipy.optimize import brentq

    q0 = weld.q_reference
    base = weld.motor_positions(q0)

    def det(a4):
        motors = base.copy()
        motors[4] = a4
        q = weld.assemble(motors, q0)
        return np.linalg.det(weld.closure_jacobian(q)[:, weld.actuated_v]), q

    a4 = brentq(lambda x: det(x)[0], -1.0, -0.5, xtol=1e-14)
    sm = weld.singularity(det(a4)[1])
    assert sm.serial_sigma < 1e-8 and sm.parallel_sigma > 0.05
    assert weld.singularity(q0).serial_sigma > 0.1


def test_fourbar_parallel_measure_follows_the_transmission_angle(fb):
    """With the crank locked the coupler-rocker dyad can move (to first order) exactly when
    coupler and rocker are aligned (transmission angle 0 or pi), so the parallel measure
    is least where |sin(transmission angle)| is least over a turn; this crank-rocker never
    reaches it (the measure stays positive). No idle motion exists."""
    assert fb.singularity(fb.q_reference).idle == 0
    q = fb.q_reference
    sig, trans = [], []
    for crank in np.linspace(0, 2 * np.pi, 37)[:-1]:
        q = fb.assemble([crank], q)
        sig.append(fb.singularity(q).parallel_sigma)
        trans.append(abs(np.sin(q[2] - (crank + q[1]))))  # rocker minus coupler angle
    sig, trans = np.array(sig), np.array(trans)
    assert sig.min() > 0
    assert np.argmin(sig) == np.argmin(trans)


def test_a_tilted_fourbar_with_dependent_rows_closes(tmp_path):
    """The same linkage under a fixed tilt of its ground: no closure row is zero any more,
    but the three rows still have rank 2 (J J^T is singular). The minimum-norm damped steps
    still close it, onto the tilted closed form (the 1e-10 bound of the untilted sweep)."""
    rot = pin.rpy.rpyToMatrix(0.3, 0.2, 0.1)
    urdf = fourbar.URDF.replace(
        '<link name="ground"/>',
        '<link name="world"/><link name="ground"/><joint name="tilt" type="fixed">'
        '<origin rpy="0.3 0.2 0.1"/><parent link="world"/><child link="ground"/></joint>')
    path = fourbar.write(tmp_path)
    (tmp_path / "fourbar.urdf").write_text(urdf)
    mech = core.load_mechanism(path)
    assert (mech.closure_rank, mech.mobility) == (2, 1)
    jac = mech.closure_jacobian(mech.q_reference)
    assert np.abs(jac).max(axis=1).min() > 0.01  # no zero row
    q = mech.q_reference
    for crank in np.linspace(-np.pi, np.pi, 13):
        x, q = mech.forward_kinematics([crank], guess=q, return_configuration=True)
        within(np.abs(x - rot @ fourbar.closed_form(crank)[2]).max(), 1e-10, "tilted fk")


def test_a_rod_with_a_ball_at_each_end_spins_idly_and_that_just_works(tmp_path):
    """RSSR: crank, a rod with a ball (three revolutes) at the crank and a point closure at
    the rocker. The rod's spin about its own axis moves neither the motor nor the task:
    mobility 2 = 1 dof + 1 idle motion. Assembly (minimum-norm steps) tracks the crank over
    the range where the loop closes (|crank| < 1.8); the ball centres stay one rod length
    apart (analytic geometry from the joint values, independent of Pinocchio: 1e-12 m
    solve, bound 1e-11); projections and the actuator-task Jacobian work on the
    rank-deficient system and leave the idle spin at rest."""
    mech = core.load_mechanism(fourbar.write_rssr(tmp_path))
    assert (mech.mobility, mech.idle_motions) == (2, 1)
    assert "mobility 2 = nv 5 - rank 3 (1 + 1 idle motions" in mech.describe()
    q = mech.q_reference
    for crank in np.concatenate([np.linspace(0.5, 1.6, 12), np.linspace(0.5, -1.6, 22)]):
        q = mech.assemble([crank], q if abs(crank - 0.5) > 1e-9 else mech.q_reference)
        a, b = fourbar.rssr_points(crank, q[4])
        within(abs(np.linalg.norm(b - a) - fourbar.RSSR_B), 1e-11, "rssr rod length")
        sm = mech.singularity(q)
        assert sm.idle == 1
        v = mech.velocity_from_motors(q, [1.0])
        idle = np.linalg.svd(np.vstack([mech.closure_jacobian(q), [[1, 0, 0, 0, 0]],
                                        mech.task_jacobian(q)]))[2][-1]
        assert abs(idle @ v) < 1e-12  # minimum norm: no spin
        assert abs(mech.task_jacobian(q) @ v - mech.actuator_task_jacobian(q)[:, 0]).max() < 1e-12
    x, q = mech.forward_kinematics([0.9], guess=q, return_configuration=True)
    assert abs(mech.inverse_kinematics(x, guess=q)[0] - 0.9) < 1e-10


def test_a_continuous_crank_is_an_angle(tmp_path):
    """A URDF 'continuous' joint is (cos, sin) in Pinocchio's q: the motors are still
    angles in and out, and FK is the closed form (the 1e-10 bound of the revolute sweep)."""
    urdf = fourbar.URDF.replace('name="crank_joint" type="revolute"',
                                'name="crank_joint" type="continuous"')
    path = fourbar.write(tmp_path)
    (tmp_path / "fourbar.urdf").write_text(urdf)
    mech = core.load_mechanism(path)
    assert (mech.model.nq, mech.model.nv, mech.mobility) == (4, 3, 1)
    q = mech.q_reference
    # atan2 of the rounded (cos, sin) of 0.5 rad: <= 1 ulp of atan2 (1.1e-16) plus the two
    # roundings (|dc| + |ds| <= 1.7e-16): 2.8e-16; bound 1e-15 (x3.5)
    assert abs(mech.motor_positions(q)[0] - fourbar.REFERENCE_CRANK) < 1e-15
    for crank in np.linspace(-3, 3, 7):
        x, q = mech.forward_kinematics([crank], guess=q, return_configuration=True)
        assert abs(mech.motor_positions(q)[0] - crank) < 1e-12
        within(np.abs(x - fourbar.closed_form(crank)[2]).max(), 1e-10, "continuous fk")
