"""Closed-loop dynamics on any mechanism (a mixin of :class:`~hexarot.core.mechanism.Mechanism`).

The constrained Lagrange equations, Pinocchio's order:
``M(q) a + h(q, v) = S^T G tau + f_p(q, v) + J(q)^T lambda``, ``J a + J_dot v = 0``, with
``S`` selecting the actuated joints' velocity entries (motor order), ``G`` the gear ratios and
``f_p`` the passive joint forces (:mod:`hexarot.core.drive_train`; ``M`` includes the
armature), ``J`` and ``J_dot v`` the closure
Jacobian and bias of :mod:`hexarot.core.kinematics` and ``lambda`` the closure forces in the
residual's convention: for a point_3d closure, the force (N, world axes) applied to
frame_a's body at the point (frame_b's body receives ``-lambda``); for a frame_6d closure, at
an assembled configuration, the wrench (N, N m, frame_a's axes) applied to frame_a's body.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from ..errors import InvalidInputError, SingularConfigurationError

__all__ = ["Dynamics", "InverseDynamicsResult", "TaskSpaceDynamics"]


@dataclass(frozen=True)
class InverseDynamicsResult:
    """``tau`` (n_actuators, N m or N), ``closure_forces`` (n_closure_rows; see the module
    docstring), ``a`` (nv): the joint accelerations of the motion."""

    tau: np.ndarray
    closure_forces: np.ndarray
    a: np.ndarray


@dataclass(frozen=True)
class TaskSpaceDynamics:
    """``M_bar x_ddot + h_bar = B_bar tau`` in the task coordinates, with ``T`` (nv x n_task)
    and ``a0`` (nv): ``v = T x_dot`` and ``a = T x_ddot + a0`` on the closure manifold."""

    M_bar: np.ndarray
    h_bar: np.ndarray
    B_bar: np.ndarray
    T: np.ndarray
    a0: np.ndarray


class Dynamics:
    """Dynamics methods of :class:`~hexarot.core.mechanism.Mechanism` (a mixin)."""

    #: closure residual (m, rad) and velocity residual (m/s, rad/s) accepted as on the manifold
    manifold_tolerance: float = 1e-6

    def _init_dynamics(self) -> None:
        # forward dynamics keeps its own Data and constraint datas: Pinocchio's constrained
        # algorithms overwrite fields of the datas they are given (NOTES: Pinocchio traps)
        self._fd_data = self.model.createData()
        self._fd_cms = pin.StdVec_RigidConstraintModel()
        for cm in self.constraint_models:
            self._fd_cms.append(pin.RigidConstraintModel(
                cm.type, self.model, cm.joint1_id, cm.joint1_placement, cm.joint2_id,
                cm.joint2_placement, cm.reference_frame))
        self._fd_cds = pin.StdVec_RigidConstraintData()
        for cm in self._fd_cms:
            self._fd_cds.append(cm.createData())
        pin.initConstraintDynamics(self.model, self._fd_data, self._fd_cms, self._fd_cds)
        # the proximal iterations converge also on redundant closures (a planar loop closed
        # by a 3-D point): mu regularises the singular Delassus matrix, the iterations remove
        # its bias down to `accuracy`
        self._prox = pin.ProximalSettings(1e-12, 1e-10, 100)
        self._tau_full = np.zeros(self.model.nv)
        self._dyn_data = self.model.createData()

    def set_baumgarte(self, kp: float, kd: float) -> None:
        """Baumgarte gains of forward_dynamics' closures (default 0: exact acceleration)."""
        for cm in self._fd_cms:
            cm.setBaumgarteCorrectorParameters(pin.BaumgarteCorrectorParameters(kp, kd))

    def _tau(self, tau) -> np.ndarray:
        return self._vec(tau, self.n_actuators, "tau")

    def check_state(self, q, v) -> None:
        """Raise InvalidInputError if ``(q, v)`` is off the closure manifold."""
        q, v = self._q(q), self._v(v)
        res = float(np.max(np.abs(self._closure_residual(q)), initial=0.0))
        vel = float(np.max(np.abs(self._closure_jacobian(q) @ v), initial=0.0))
        if res > self.manifold_tolerance or vel > self.manifold_tolerance:
            raise InvalidInputError(
                f"state is off the closure manifold: closure residual {res:.3g}, velocity "
                f"residual {vel:.3g} (tolerance {self.manifold_tolerance:g}); build q with "
                "assemble() and v with velocity_from_motors() / velocity_from_task()")

    def generalized_torque(self, tau) -> np.ndarray:
        """``S^T diag(gear) tau`` (nv): the motor torques placed on their joints through
        their gears (:mod:`hexarot.core.drive_train`)."""
        full = np.zeros(self.model.nv)
        full[self._act_v] = self.drive.gear * self._tau(tau)
        return full

    def _actuation(self) -> np.ndarray:
        """``S^T diag(gear)`` (nv x n_actuators)."""
        return self._selection().T * self.drive.gear

    def forward_dynamics(self, q, v, tau) -> np.ndarray:
        """Joint accelerations ``a`` (nv) under motor torques ``tau`` with the loops held
        (``pinocchio.constraintDynamics``; Baumgarte gains from set_baumgarte)."""
        q, v, tau = self._q(q), self._v(v), self._tau(tau)
        full = self._tau_full
        full[self._act_v] = self.drive.gear * tau
        if self.drive.passive:
            full = full + self.drive.forces(q, v)
        a = pin.constraintDynamics(self.model, self._fd_data, q, v, full, self._fd_cms,
                                   self._fd_cds, self._prox)
        return a.copy()

    def mass_matrix(self, q) -> np.ndarray:
        q = self._q(q)
        m = pin.crba(self.model, self._dyn_data, q)
        return np.triu(m) + np.triu(m, 1).T

    def nonlinear_effects(self, q, v) -> np.ndarray:
        return pin.nonLinearEffects(self.model, self._dyn_data, self._q(q), self._v(v)).copy()

    def inverse_dynamics(self, q, v, task_acc, check: bool = True) -> InverseDynamicsResult:
        """Motor torques and closure forces that give the task coordinates the acceleration
        ``task_acc`` at the state ``(q, v)`` (on the closure manifold).

        Solves ``J a = -J_dot v``, ``J_task a = task_acc - J_task_dot v`` for ``a``
        (minimum norm), then ``S^T tau + J^T lambda = M a + h`` (minimum norm in
        ``(tau, lambda)`` when the actuation or the closures are redundant).
        """
        self.check_task("inverse_dynamics")
        q, v = self._q(q), self._v(v)
        if check:
            self.check_state(q, v)
        a = self.acceleration_from_task(q, v, task_acc)
        rhs = self.mass_matrix(q) @ a + self.nonlinear_effects(q, v) - self.drive.forces(q, v)
        lhs = np.hstack([self._actuation(), self._closure_jacobian(q).T])
        sol = np.linalg.lstsq(lhs, rhs, rcond=self.rank_rtol)[0]
        res = float(np.max(np.abs(lhs @ sol - rhs)))
        if res > 1e-8 * max(1.0, float(np.max(np.abs(rhs)))):
            raise SingularConfigurationError(
                f"inverse_dynamics: the motors and closures cannot produce this motion "
                f"(generalised-force residual {res:.3g}): the motors do not control the task "
                "here", measure=res)
        n = self.n_actuators
        return InverseDynamicsResult(sol[:n], sol[n:], a)

    def task_space_dynamics(self, q, v, check: bool = True) -> TaskSpaceDynamics:
        """``M_bar x_ddot + h_bar = B_bar tau`` in the task coordinates at ``(q, v)``.

        With ``A = [J; J_task]`` (which must determine v up to idle motions), ``T`` its
        minimum-norm inverse on the task rows and ``a0 = -A^+ [J_dot v; J_task_dot v]``:
        ``M_bar = T^T M T``, ``h_bar = T^T (h + M a0)``, ``B_bar = T^T S^T``. For "pose"
        the task rates are the Euler-angle rates of R = Rx Ry Rz.
        """
        self.check_task("task_space_dynamics")
        q, v = self._q(q), self._v(v)
        if check:
            self.check_state(q, v)
        nc, nt = self.n_closure_rows, self.task.size
        pin.computeJointJacobians(self.model, self.data, q)
        a_mat = np.vstack([self._closure_jacobian(q, True), self._task_jacobian(q, True)])
        pinv = np.linalg.pinv(a_mat, rcond=self.rank_rtol)
        check_res = a_mat @ pinv[:, nc:] - np.vstack([np.zeros((nc, nt)), np.eye(nt)])
        if float(np.max(np.abs(check_res))) > 1e-8:
            raise SingularConfigurationError(
                f"task_space_dynamics: the {nt} task coordinates are not independent on the "
                f"closure manifold (mobility {self.mobility}, idle motions {self.idle_motions})"
                "; the task has more coordinates than the mechanism has degrees of freedom, "
                "or the configuration is serial-singular", measure=float(np.max(check_res)))
        t = pinv[:, nc:]
        bias = np.concatenate([self.closure_bias(q, v), self.task_bias(q, v)])
        a0 = -pinv @ bias
        m = self.mass_matrix(q)
        h = self.nonlinear_effects(q, v) - self.drive.forces(q, v)
        m_bar = t.T @ m @ t
        return TaskSpaceDynamics(0.5 * (m_bar + m_bar.T), t.T @ (h + m @ a0),
                                 t.T @ self._actuation(), t, a0)

    def energy(self, q, v) -> tuple[float, float]:
        """``(kinetic, potential)`` (J); potential ``sum m g . c`` with Pinocchio's gravity,
        zero at the world origin, plus the joint springs' (kinetic: with the armature)."""
        q, v = self._q(q), self._v(v)
        kin = pin.computeKineticEnergy(self.model, self._dyn_data, q, v)
        pot = pin.computePotentialEnergy(self.model, self._dyn_data, q)
        return float(kin), float(pot) + self.drive.spring_energy(q)

