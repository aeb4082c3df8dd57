"""The task-space model (eq. 14) against mechanics stated without it.

Nothing here uses CRBA, RNEA, the closure Jacobian or the complement T: the only model inputs
are the closed-form IK (pose -> 24 coordinates), Pinocchio's forward kinematics (placements),
the bodies' inertias and Pinocchio's potential energy. Derivatives are Richardson-extrapolated
central differences (O(h^4) truncation), so the bounds sit near round-off.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
from conftest import random_pose, within

import hexarot
from hexarot.simulation import Plant


def _richardson(f, h):
    """df/dt at 0 from central differences at h and h/2."""
    coarse = (f(h) - f(-h)) / (2 * h)
    fine = (f(h / 2) - f(-h / 2)) / h
    return (4 * fine - coarse) / 3


def _vee(w):
    return 0.5 * np.array([w[2, 1] - w[1, 2], w[0, 2] - w[2, 0], w[1, 0] - w[0, 1]])


class _Bodies:
    """Centres of mass and rotations of the massive bodies as functions of the pose."""

    def __init__(self, robot):
        self.robot, self.model = robot, robot.model
        self.data = robot.model.createData()
        self.ids = [j for j in range(1, self.model.njoints) if self.model.inertias[j].mass > 0]

    def placements(self, pose):
        """(centre of mass, rotation) per body, world frame."""
        q = self.robot.to_pinocchio(self.robot.configuration(pose))
        pin.forwardKinematics(self.model, self.data, q)
        out = []
        for j in self.ids:
            o = self.data.oMi[j]
            out.append((o.translation + o.rotation @ self.model.inertias[j].lever,
                        o.rotation.copy()))
        return out

    def flat(self, pose):
        return np.concatenate([np.r_[c, r.ravel()] for c, r in self.placements(pose)])

    def kinetic_energy_matrix(self, pose, h=3e-5):
        """M_bar from T = 1/2 sum (m |v_c|^2 + w^T I w): the body velocities are linear in the
        pose rate, v_c = Jv x_dot and w = Jw x_dot, so d^2 T / d x_dot^2 = sum m Jv^T Jv +
        Jw^T I_world Jw, with Jv, Jw differentiated from the placements."""
        cols = [_richardson(lambda t, e=e: self.flat(pose + t * e), h) for e in np.eye(6)]
        m_bar = np.zeros((6, 6))
        for k, (j, (_, rot)) in enumerate(zip(self.ids, self.placements(pose), strict=True)):
            inertia = self.model.inertias[j]
            jv = np.column_stack([c[12 * k: 12 * k + 3] for c in cols])
            jw = np.column_stack([_vee(c[12 * k + 3: 12 * k + 12].reshape(3, 3) @ rot.T)
                                  for c in cols])
            m_bar += inertia.mass * jv.T @ jv + jw.T @ (rot @ inertia.inertia @ rot.T) @ jw
        return m_bar


def test_mass_matrix_is_the_kinetic_energy_hessian(robot, rng):
    """M_bar = d^2 T / d x_dot^2 with T summed body by body. h = 3e-5: round-off ~eps / h
    ~1e-11 relative, and the truncation stays below it even at legs near their reach limit
    (where the IK's higher derivatives grow). Measured worst over 200 seeds x 3 poses: 5.7e-12
    of max |M_bar|; bound 3e-11 (x5; the floor of an earlier independent check was 5e-11)."""
    bodies = _Bodies(robot)
    # all of Table I's mass is in the sum: 6 kg platform, six 0.243 + 0.383 kg legs
    total = sum(robot.model.inertias[j].mass for j in bodies.ids)
    # 13 masses summed (12 roundings of partial sums < 16 kg, <= 8.9e-16 each) against 3
    # operations: <= 1.4e-14 if every rounding adds up (measured: equal); bound 2e-14
    assert abs(total - (6 + 6 * (0.243 + 0.383))) < 2e-14
    for _ in range(3):
        pose = random_pose(rng, robot)
        m_bar = robot.task_space_dynamics(pose, rng.normal(size=6))[0]
        ref = bodies.kinetic_energy_matrix(pose)
        within(np.abs(m_bar - ref).max() / np.abs(ref).max(), 3e-11, "M_bar vs kinetic energy")


def _euler_lagrange_h(robot, pose, rate, h=5e-5):
    """h_bar from L = 1/2 x_dot^T M_bar(x) x_dot - V(x): along x(t) = x + rate t (no
    acceleration), d/dt (dL/dx_dot) - dL/dx = M_bar_dot x_dot - dT/dx + dV/dx. The time step
    is h / |rate|, so the pose moves by h whatever the rate."""
    def m_bar(p):
        return robot.task_space_dynamics(p, np.zeros(6))[0]

    dt = h / max(np.linalg.norm(rate), 1.0)
    momentum_rate = _richardson(lambda t: m_bar(pose + t * rate) @ rate, dt)
    d_t = [_richardson(lambda t, e=e: 0.5 * rate @ m_bar(pose + t * e) @ rate, h)
           for e in np.eye(6)]
    d_v = [_richardson(lambda t, e=e: robot.energy(pose + t * e, np.zeros(6))[1], h)
           for e in np.eye(6)]
    return momentum_rate - np.array(d_t) + np.array(d_v)


def test_bias_is_the_euler_lagrange_equation_of_the_reduced_lagrangian(robot, rng):
    """h_bar (RNEA and J_dot q_dot through T) against the Euler-Lagrange equations of the
    reduced Lagrangian, whose M_bar test_mass_matrix_is_the_kinetic_energy_hessian checks.
    Split into gravity (x_dot = 0) and velocity terms, so the small Coriolis part (~0.2 N at
    1 m/s, 1 rad/s against ~90 N of gravity) is tested on its own. Round-off of the momentum
    differences grows as 1/h, their truncation as h^4 with the IK's derivatives near a leg's
    reach limit; h = 5e-5 balances the two. Measured worst over 200 seeds x 2 states: gravity
    6.8e-12 of its max, velocity terms 7.9e-10 of theirs; bounds 5e-11 and 5e-9 (x7, x6; the
    floor of an earlier independent check was 3e-9)."""
    for _ in range(2):
        pose = random_pose(rng, robot)
        rate = np.r_[rng.normal(size=3), 2 * rng.normal(size=3)]
        gravity = robot.task_space_dynamics(pose, np.zeros(6))[1]
        h_bar = robot.task_space_dynamics(pose, rate)[1]
        el_gravity = _euler_lagrange_h(robot, pose, np.zeros(6))
        el = _euler_lagrange_h(robot, pose, rate)
        within(np.abs(gravity - el_gravity).max() / np.abs(gravity).max(), 5e-11,
               "h_bar gravity vs Euler-Lagrange")
        assert np.abs(h_bar - gravity).max() > 1e-2  # there is a velocity term to test
        velocity = h_bar - gravity
        within(np.abs(velocity - (el - el_gravity)).max() / np.abs(velocity).max(), 5e-9,
               "h_bar velocity terms vs Euler-Lagrange")


def test_input_matrix_is_the_transposed_ik_jacobian(robot, rng):
    """Virtual work of the motors: B_bar = (d alpha / d x)^T, from the closed-form IK.
    Measured worst over 200 seeds 5.6e-12 of max |B_bar|; bound 3e-11 (x5; the floor of an
    earlier independent check was 8e-9)."""
    pose = random_pose(rng, robot)
    b_bar = robot.task_space_dynamics(pose, np.zeros(6))[2]
    dalpha = np.column_stack([_richardson(lambda t, e=e: robot.inverse_kinematics(pose + t * e),
                                          1e-4) for e in np.eye(6)])
    within(np.abs(b_bar - dalpha.T).max() / np.abs(b_bar).max(), 3e-11, "B_bar vs IK")


# ---- friction and the external wrench ---------------------------------------------------
DAMPING = 0.3  # N m s/rad (N s/m on the platform's prismatic coordinates)
WRENCH = np.array([5.0, -3.0, 20.0, 0.4, -0.2, 0.1])  # N and N m, world axes, platform origin


def _platform_rate_maps(robot, pose, h=1e-4):
    """(d p / d x, d theta / d x): 3x6 each, the platform frame's origin velocity and its
    angular velocity per unit pose rate, differentiated from Pinocchio's placements."""
    model, data, frame = robot.model, robot.model.createData(), robot.closed_loop.platform_frame

    def placement(p):
        pin.framesForwardKinematics(model, data, robot.to_pinocchio(robot.configuration(p)))
        return np.r_[data.oMf[frame].translation, data.oMf[frame].rotation.ravel()]

    rot = placement(pose)[3:].reshape(3, 3)
    cols = [_richardson(lambda t, e=e: placement(pose + t * e), h) for e in np.eye(6)]
    dp = np.column_stack([c[:3] for c in cols])
    dtheta = np.column_stack([_vee(c[3:].reshape(3, 3) @ rot.T) for c in cols])
    return dp, dtheta


def _plants(robot, pose, rate, damping, wrench):
    plant = Plant(robot, damping=damping)
    if wrench is not None:
        plant.external_wrench = lambda t: wrench
    plant.reset(pose, rate)
    return plant


def test_friction_and_wrench_power_balance(robot, rng):
    """dE/dt = tau . alpha_dot - D |q_dot|^2 + F . v_p + M . omega: the viscous friction
    dissipates (every joint, the platform's six coordinates included) and the wrench works on
    the platform's own motion. E is Pinocchio's energy along the plant's pose acceleration;
    v_p and omega from the platform placement. Measured worst over 200 seeds x 3 cases
    2.2e-10 relative to the sum of the terms' magnitudes; bound 2e-9 (x9)."""
    pose, rate = random_pose(rng, robot), rng.normal(size=6) * 0.5
    tau = rng.normal(size=6) * 5
    _, qdot = robot.state(pose, rate)
    dp, dtheta = _platform_rate_maps(robot, pose)
    bound = 2e-9
    for damping, wrench in ((DAMPING, None), (0.0, WRENCH), (DAMPING, WRENCH)):
        plant = _plants(robot, pose, rate, damping, wrench)
        acc = plant.acceleration(plant.q, plant.v, tau)[plant._pose_idx]
        de_dt = _richardson(
            lambda t, acc=acc: sum(robot.energy(pose + rate * t + 0.5 * acc * t * t,
                                                rate + acc * t)), 1e-4)
        w = np.zeros(6) if wrench is None else wrench
        terms = np.array([tau @ qdot[6:12], -damping * qdot @ qdot, w[:3] @ (dp @ rate),
                          w[3:] @ (dtheta @ rate)])
        within(abs(de_dt - terms.sum()) / np.abs(terms).sum(), bound,
               "power with friction and wrench")
        # the friction and moment terms (which a dropped damping or a flipped moment would
        # change) are far above what the bound resolves
        assert np.all(np.abs(terms[1:][[damping > 0, False, wrench is not None]])
                      > 100 * bound * np.abs(terms).sum())


def test_friction_and_wrench_enter_as_their_generalised_forces(robot, rng):
    """With the same state and torques, friction and wrench change the pose acceleration by
    M_bar^-1 Q: Q_wrench by virtual work, Q_i = F . dp/dx_i + M . dtheta/dx_i, and the friction
    Q = -D (dq/dx)^T q_dot, dq/dx from the closed-form IK; M_bar from the kinetic-energy sum.
    Measured worst over 200 seeds 2.3e-10 relative to max |M_bar^-1 Q|; bound 2e-9 (x9)."""
    pose, rate = random_pose(rng, robot), rng.normal(size=6) * 0.5
    tau = rng.normal(size=6) * 5
    _, qdot = robot.state(pose, rate)
    m_bar = _Bodies(robot).kinetic_energy_matrix(pose)
    dp, dtheta = _platform_rate_maps(robot, pose)
    dq_dx = np.column_stack([_richardson(lambda t, e=e: robot.configuration(pose + t * e), 1e-4)
                             for e in np.eye(6)])
    q_wrench = dp.T @ WRENCH[:3] + dtheta.T @ WRENCH[3:]
    q_friction = -DAMPING * dq_dx.T @ qdot
    bare = _plants(robot, pose, rate, 0.0, None)
    a_bare = bare.acceleration(bare.q, bare.v, tau)[bare._pose_idx]
    for damping, wrench, force in ((DAMPING, None, q_friction), (0.0, WRENCH, q_wrench),
                                   (DAMPING, WRENCH, q_friction + q_wrench)):
        plant = _plants(robot, pose, rate, damping, wrench)
        delta = plant.acceleration(plant.q, plant.v, tau)[plant._pose_idx] - a_bare
        expected = np.linalg.solve(m_bar, force)
        within(np.abs(delta - expected).max() / np.abs(expected).max(), 2e-9,
               "generalised forces of friction and wrench")


def test_a_wrench_is_held_by_the_torques_virtual_work_gives(robot, rng):
    """Static balance under a wrench: B_bar tau = dV/dx - Q_wrench (the robot holds the pose
    at rest). Solved for tau, applied in the plant with the wrench: zero acceleration. The
    residual acceleration measured worst over 200 seeds 4.2e-11 m/s^2 or rad/s^2; bound 5e-10
    (x12; a 1 N force alone accelerates the 6 kg platform by 0.17 m/s^2)."""
    pose = random_pose(rng, robot)
    m_bar, gravity, b_bar = robot.task_space_dynamics(pose, np.zeros(6))
    dp, dtheta = _platform_rate_maps(robot, pose)
    q_wrench = dp.T @ WRENCH[:3] + dtheta.T @ WRENCH[3:]
    tau = np.linalg.solve(b_bar, gravity - q_wrench)
    plant = _plants(robot, pose, np.zeros(6), 0.0, WRENCH)
    within(np.abs(plant.acceleration(plant.q, plant.v, tau)[plant._pose_idx]).max(), 5e-10,
           "wrench held at rest")


def test_platform_frame_mass_is_in_the_sum(robot):
    """The platform body is the last joint's and carries Table I's 6 kg."""
    frame = robot.model.frames[robot.closed_loop.platform_frame]
    assert robot.model.inertias[frame.parentJoint].mass == hexarot.DEFAULT_GEOMETRY.platform_mass
