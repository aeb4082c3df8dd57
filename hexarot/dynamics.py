"""Constrained dynamics (paper section III.B, eqs. 8-14) on the Pinocchio tree.

Eq. (8), paper order: ``M(q) q_ddot + h(q, q_dot) = J(q)^T rho + B tau`` with ``M`` and ``h``
from Pinocchio (CRBA, RNEA) on the cut tree, ``J`` the closure Jacobian of
:mod:`hexarot.kinematics`, ``B`` (24 x 6) selecting the motor coordinates, ``rho`` (18) the
closure forces: ``rho[3i:3i+3]`` is the force (N, world frame) that the platform applies to
leg ``i + 1``'s upper link at the spherical joint (the leg applies ``-rho_i`` to the platform).

Eqs. (10)-(14): the orthogonal complement of ``J`` is taken as ``T = [I; -J_d^-1 J_a]``
(24 x 6, ``J T = 0``), so that ``q_dot = T q_dot_a`` and

``M_bar = T^T M T``, ``h_bar = T^T (h + M [0; -J_d^-1 J_dot q_dot])``, ``B_bar = T^T B``.

Two independent formulations are kept: this reduction, and Pinocchio's constrained forward
dynamics (``constraintDynamics`` with six 3-D closures) on the full tree
(:class:`ConstrainedSolver`); the tests hold them to agree.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from .errors import InvalidInputError, SingularConfigurationError
from .kinematics import Kinematics
from .model import ClosedLoopModel, _check_vector, as_slice

__all__ = ["Dynamics", "FullModel", "TaskSpaceModel", "ConstrainedSolver"]


@dataclass(frozen=True)
class FullModel:
    """Eq. (8) at one state, paper order: ``M`` 24x24, ``h`` 24, ``B`` 24x6, ``J`` 18x24,
    ``Jdot_qdot`` 18 (``J_dot @ q_dot``)."""

    M: np.ndarray
    h: np.ndarray
    B: np.ndarray
    J: np.ndarray
    Jdot_qdot: np.ndarray


@dataclass(frozen=True)
class TaskSpaceModel:
    """Eq. (14): ``M_bar @ pose_acc + h_bar = B_bar @ tau`` (6x6, 6, 6x6), with ``T``
    (24x6) mapping pose rates to all 24 rates and the state it was built at."""

    M_bar: np.ndarray
    h_bar: np.ndarray
    B_bar: np.ndarray
    T: np.ndarray
    q: np.ndarray
    qdot: np.ndarray


#: B of eq. (8): the motors are coordinates 6..11 of the paper's q.
B_MATRIX = np.zeros((24, 6))
B_MATRIX[6:12] = np.eye(6)


class Dynamics:
    """Eqs. (8)-(14) of one closed-loop model. Holds its own Pinocchio data."""

    #: largest closure residual (m) and velocity residual (m/s) accepted as "on the manifold"
    manifold_tolerance: float = 1e-6
    #: condition number of B_bar above which torques are refused (parallel singularity)
    max_condition: float = 1e8

    def __init__(self, clm: ClosedLoopModel, kinematics: Kinematics | None = None):
        self.clm = clm
        self.model = clm.model
        self.data = clm.model.createData()
        self.kin = Kinematics(clm) if kinematics is None else kinematics

    # ---- state handling ------------------------------------------------------------
    def state(self, pose: np.ndarray, pose_rate: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The 24 coordinates and rates (paper order) of a pose and pose rate, exactly closed."""
        q = self.kin.configuration(pose)
        pose_rate = _check_vector(pose_rate, 6, "pose_rate")
        return q, self.kin.full_rate(q, pose_rate)

    def check_state(self, q: np.ndarray, qdot: np.ndarray) -> None:
        """Raise InvalidInputError if ``(q, qdot)`` is off the constraint manifold."""
        q = _check_vector(q, 24, "q")
        qdot = _check_vector(qdot, 24, "qdot")
        res = np.abs(self.kin.constraint_residual(q)).max()
        vel = np.abs(self.kin.constraint_jacobian(q) @ qdot).max()
        if res > self.manifold_tolerance or vel > self.manifold_tolerance:
            raise InvalidInputError(
                f"state is off the constraint manifold: closure residual {res:.3g} m, velocity "
                f"residual {vel:.3g} m/s (tolerance {self.manifold_tolerance:g}); build states "
                "with Hexarot.state(pose, pose_rate)"
            )

    # ---- eq. (8) -------------------------------------------------------------------
    def full_model(self, q: np.ndarray, qdot: np.ndarray) -> FullModel:
        """M, h, B, J and J_dot q_dot of eq. (8) at ``(q, qdot)`` (paper order)."""
        q = _check_vector(q, 24, "q")
        qdot = _check_vector(qdot, 24, "qdot")
        p = self.clm.paper_to_pin
        qp, vp = self.clm.to_pinocchio(q), self.clm.to_pinocchio(qdot)
        m = pin.crba(self.model, self.data, qp)[np.ix_(p, p)]
        h = pin.nonLinearEffects(self.model, self.data, qp, vp)[p]
        jac = self.kin.constraint_jacobian(q)
        return FullModel(m, h, B_MATRIX, jac, self.kin.constraint_bias(q, qdot))

    def multipliers(self, q: np.ndarray, qdot: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """``(q_ddot, rho)``: eq. (8) with ``J q_ddot + J_dot q_dot = 0``, solved as one KKT system.

        Returns the 24 accelerations and the 18 multipliers (N, world frame, per leg).
        """
        tau = _check_vector(tau, 6, "tau")
        fm = self.full_model(q, qdot)
        kkt = np.block([[fm.M, -fm.J.T], [fm.J, np.zeros((18, 18))]])
        rhs = np.concatenate([fm.B @ tau - fm.h, -fm.Jdot_qdot])
        sol = np.linalg.solve(kkt, rhs)
        return sol[:24], sol[24:]

    # ---- eqs. (10)-(14) -------------------------------------------------------------
    def task_space(self, q: np.ndarray, qdot: np.ndarray) -> TaskSpaceModel:
        """M_bar, h_bar, B_bar of eq. (14) at a state on the manifold."""
        fm = self.full_model(q, qdot)
        ja, jd = self.kin.split(fm.J)
        t = np.vstack([np.eye(6), self.kin._jd_solve(jd, -ja, q)])
        corr = self.kin._jd_solve(jd, -fm.Jdot_qdot, q)  # q_ddot_d at zero pose acceleration
        m_bar = t.T @ fm.M @ t
        h_bar = t.T @ (fm.h + fm.M[:, 6:] @ corr)
        b_bar = t.T @ fm.B
        return TaskSpaceModel(0.5 * (m_bar + m_bar.T), h_bar, b_bar, t, q, qdot)

    def _check_bbar(self, tsm: TaskSpaceModel) -> None:
        cond = np.linalg.cond(tsm.B_bar)
        if not cond < self.max_condition:
            raise SingularConfigurationError(
                f"B_bar is singular (condition number {cond:.3g}) at pose "
                f"{np.array2string(tsm.q[:6], precision=4)}: the motors cannot control the "
                "platform there (parallel singularity)", float(cond))

    def forward_dynamics(self, tsm: TaskSpaceModel, tau: np.ndarray) -> np.ndarray:
        """Pose acceleration ``M_bar^-1 (B_bar tau - h_bar)``."""
        tau = _check_vector(tau, 6, "tau")
        return np.linalg.solve(tsm.M_bar, tsm.B_bar @ tau - tsm.h_bar)

    def inverse_dynamics(self, tsm: TaskSpaceModel, pose_acc: np.ndarray) -> np.ndarray:
        """Motor torques ``B_bar^-1 (M_bar pose_acc + h_bar)`` (N m)."""
        pose_acc = _check_vector(pose_acc, 6, "pose_acc")
        self._check_bbar(tsm)
        return np.linalg.solve(tsm.B_bar, tsm.M_bar @ pose_acc + tsm.h_bar)

    def joint_forces(self, q, qdot, pose_acc, tau) -> np.ndarray:
        """``rho`` (6, 3): spherical-joint forces (N, world) for a motion and its torques.

        From eq. (8)'s joint rows, ``J_d^T rho = (M q_ddot + h - B tau)_d`` (block diagonal).
        """
        fm = self.full_model(q, qdot)
        ja, jd = self.kin.split(fm.J)
        qdd_d = self.kin._jd_solve(jd, -(ja @ pose_acc + fm.Jdot_qdot), q)
        qdd = np.concatenate([pose_acc, qdd_d])
        gen = fm.M @ qdd + fm.h - fm.B @ tau
        rho = np.empty(18)
        for i in range(6):
            rows = slice(3 * i, 3 * i + 3)
            cols = [6 + i, 12 + i, 18 + i]
            rho[rows] = np.linalg.solve(fm.J[rows][:, cols].T, gen[cols])
        return rho.reshape(6, 3)

    # ---- energy --------------------------------------------------------------------
    def energy(self, q: np.ndarray, qdot: np.ndarray) -> tuple[float, float]:
        """(kinetic, potential) energy of the whole mechanism (J); potential is ``m g z``
        summed over bodies, zero at the world origin's height."""
        q = _check_vector(q, 24, "q")
        qdot = _check_vector(qdot, 24, "qdot")
        qp, vp = self.clm.to_pinocchio(q), self.clm.to_pinocchio(qdot)
        kin = pin.computeKineticEnergy(self.model, self.data, qp, vp)
        pot = pin.computePotentialEnergy(self.model, self.data, qp)
        return float(kin), float(pot)


class ConstrainedSolver:
    """Pinocchio's constrained forward dynamics on the full tree (pinocchio order).

    One ``constraintDynamics`` call gives the accelerations for a torque; because they are
    affine in the torque, a back-solve of the same factorisation with the six motor columns
    gives ``d(q_ddot)/d(tau)``: :meth:`affine` returns both, which is all a model-based
    controller needs (``M_bar^-1 B_bar`` and ``-M_bar^-1 h_bar`` in the pose rows).
    """

    def __init__(self, clm: ClosedLoopModel, baumgarte: tuple[float, float] = (0.0, 0.0)):
        self.clm = clm
        self.model = clm.model
        self.data = clm.model.createData()
        self.cms = pin.StdVec_RigidConstraintModel()
        for c in clm.constraint_models:
            # own copies: the Baumgarte gains and the datas must not leak between solvers
            self.cms.append(pin.RigidConstraintModel(
                c.type, self.model, c.joint1_id, c.joint1_placement, c.joint2_id,
                c.joint2_placement, c.reference_frame))
        self.set_baumgarte(*baumgarte)
        self.cds = pin.StdVec_RigidConstraintData()
        for cm in self.cms:
            self.cds.append(cm.createData())
        pin.initConstraintDynamics(self.model, self.data, self.cms, self.cds)
        self.prox = pin.ProximalSettings(1e-12, 1e-12, 1)
        self._tau = np.zeros(self.model.nv)
        self._motor_rhs = None
        self._nc = 0
        self._zero6 = np.zeros(6)
        self._zero_nv = np.zeros(self.model.nv)
        self.actuated = clm.actuated
        self._act = as_slice(self.actuated)

    def set_baumgarte(self, kp: float, kd: float) -> None:
        for cm in self.cms:
            cm.setBaumgarteCorrectorParameters(pin.BaumgarteCorrectorParameters(kp, kd))

    def acceleration(self, q_pin: np.ndarray, v_pin: np.ndarray, tau_motors: np.ndarray,
                     joint_forces: np.ndarray | None = None):
        """Joint accelerations (pinocchio order) under the six motor torques, plus
        ``joint_forces`` (nv, pinocchio order) if given (see :meth:`affine`)."""
        if joint_forces is None:
            full = self._tau
            full[self._act] = tau_motors  # the other entries stay zero
        else:
            full = joint_forces.copy()
            full[self._act] += tau_motors
        return pin.constraintDynamics(self.model, self.data, q_pin, v_pin, full, self.cms,
                                      self.cds, self.prox)

    def forces(self) -> np.ndarray:
        """(6, 3) closure forces of the last call, world frame, N, on the leg side."""
        out = np.empty((6, 3))
        lam = self.data.lambda_c
        for i, cm in enumerate(self.cms):
            rot = (self.data.oMi[cm.joint1_id] * cm.joint1_placement).rotation
            out[i] = rot @ lam[3 * i: 3 * i + 3]
        return out

    def affine(self, q_pin: np.ndarray, v_pin: np.ndarray,
               joint_forces: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """``(a0, G)`` with ``q_ddot = a0 + G @ tau`` (pinocchio order; G is nv x 6).

        ``joint_forces`` (nv, pinocchio order) are generalised forces other than the motor
        torques (friction, an external wrench mapped by ``J^T``); they go into ``a0``.
        """
        forces = self._zero_nv if joint_forces is None else joint_forces
        a0 = pin.constraintDynamics(self.model, self.data, q_pin, v_pin, forces, self.cms,
                                    self.cds, self.prox).copy()
        if self._motor_rhs is None:
            self._chol = self.data.constraint_chol  # a view that follows every call
            nc = self._chol.constraintDim()
            rhs = np.zeros((nc + self.model.nv, 6))
            rhs[nc + self.actuated, np.arange(6)] = 1.0
            self._motor_rhs, self._nc = rhs, nc
        return a0, self._chol.solve(self._motor_rhs)[self._nc:]  # (solve returns a new array)
