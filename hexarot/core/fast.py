"""The constrained dynamics of a :class:`~hexarot.core.mechanism.Mechanism` in the affine form
a controller and an integrator need, from one ``constraintDynamics`` call (with the drive
train of :mod:`hexarot.core.drive_train`: armature, passive forces in ``a0``, gears in ``G``).

The accelerations are affine in the motor torques, ``a = a0(q, v) + G(q) tau``; a back-solve of
the KKT factorisation that the call leaves in the Data, with the motor columns of ``S^T`` as
right-hand sides, gives ``G`` (nv x n_actuators). The task coordinates' accelerations follow
as ``x_ddot = x_ddot0 + G_x tau`` with ``G_x = J_task G = M_bar^-1 B_bar`` and
``x_ddot0 = J_task a0 + J_task_dot v = -M_bar^-1 h_bar`` (the task-space model of
:meth:`Mechanism.task_space_dynamics`, without its dense pseudo-inverse: ~10x faster).

The last ``(q, v)`` it was evaluated at and what it computed there are kept
(:attr:`ConstrainedDynamics.last`): a closed loop whose controller has the plant's own model
hands the controller's ``(a0, G)`` to the plant's integrator instead of computing it twice.

Each :class:`ConstrainedDynamics` owns its Pinocchio Datas and constraint models (Pinocchio's
constrained algorithms overwrite the datas they are given), so a plant and a controller on the
same Mechanism do not disturb each other.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from .jit import announce_compilation, kernel
from .kinematics import (
    _euler_motion,
)
from .names import as_slice

__all__ = ["ConstrainedDynamics", "TaskAffine", "pose_task_terms"]

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


@kernel
def pose_task_terms(pos, rot, vel, omega, lin_acc, domega, jac_g):
    """``(x, x_dot, x_ddot0, G_x)`` of a "pose" task (Euler angles of R = Rx Ry Rz) from
    the frame's position and rotation, its linear and angular velocity, its classical linear
    acceleration and angular acceleration at zero torque (world axes) and ``jac_g`` (6 x
    n_act: the frame Jacobian times ``d a / d tau``). The angular rows are the angles, their
    rates ``E^-1 omega``, their acceleration at zero torque ``E^-1 (domega - E_dot rates)``
    and ``E^-1 jac_g[3:]``."""
    ang, ei, rates, acc = _euler_motion(rot, omega, domega)
    n = jac_g.shape[1]
    x, xd, xdd0, gx = np.empty(6), np.empty(6), np.empty(6), np.empty((6, n))
    x[:3], x[3:] = pos, ang
    xd[:3], xd[3:] = vel, rates
    xdd0[:3], xdd0[3:] = lin_acc, acc
    gx[:3] = jac_g[:3]
    gx[3:] = ei @ np.ascontiguousarray(jac_g[3:])
    return x, xd, xdd0, gx




class TaskAffine(tuple):
    """``(x, x_dot, x_ddot0, G_x)``: task coordinates, their rates, their acceleration at zero
    torque, and ``d x_ddot / d tau`` (n_task x n_actuators). A plain tuple (a hot path)."""

    __slots__ = ()


class ConstrainedDynamics:
    """Forward dynamics of ``mech`` with the loops held, in affine form.

    Args:
        mech: the Mechanism (its model, closures, motors and task).
        mu, iterations: Pinocchio's proximal settings. ``mu`` regularises the Delassus matrix,
            which is singular when closures are redundant (a Delta's parallelograms): one
            iteration at mu = 1e-12 gives the accelerations of the core's forward_dynamics
            to ~1e-13 on the three machines (the null-space part of the closure forces does
            not reach the accelerations).
    """

    def __init__(self, mech, mu: float = 1e-12, iterations: int = 1):
        self.mech = mech
        self.model = model = mech.model
        self.data = model.createData()
        self._kin = model.createData()  # task kinematics: kept apart from the KKT data
        self.cms = pin.StdVec_RigidConstraintModel()
        for cm in mech.constraint_models:
            self.cms.append(pin.RigidConstraintModel(
                cm.type, model, cm.joint1_id, cm.joint1_placement, cm.joint2_id,
                cm.joint2_placement, cm.reference_frame))
        self.cds = pin.StdVec_RigidConstraintData()
        for cm in self.cms:
            self.cds.append(cm.createData())
        pin.initConstraintDynamics(model, self.data, self.cms, self.cds)
        self.prox = pin.ProximalSettings(1e-12, float(mu), int(iterations))
        self.act = np.asarray(mech.actuated_v, dtype=int)
        self.n_act = len(self.act)
        self._zero = np.zeros(model.nv)
        self._full = np.zeros(model.nv)
        self._rhs: np.ndarray | None = None
        self._nc = 0
        # (None when every ratio is 1: the torques go on the joints as they are)
        self._gear = None if np.all(mech.drive.gear == 1.0) else mech.drive.gear
        self._task_frame = mech.task_frame_id
        self._pose = mech.task is not None and mech.task.coordinates == "pose"
        self._task_frames = 0 if mech.task is None else len(mech.task.singles)
        # (slices where the task's joints are consecutive: cheaper than fancy indexing)
        self._task_q = None if mech._task_q is None else as_slice(mech._task_q)
        self._task_v = None if mech._task_v is None else as_slice(mech._task_v)
        #: ``(q, v, joint_forces, (a0, G), task)`` of the last :meth:`affine` or
        #: :meth:`task_affine` call (``task``: its TaskAffine, or None), the arrays as given
        self.last: tuple | None = None

    def acceleration(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray,
                     joint_forces: np.ndarray | None = None) -> np.ndarray:
        """``a`` (nv) under the motor torques ``tau`` plus ``joint_forces`` (nv, optional)."""
        gear, drive = self._gear, self.mech.drive
        if joint_forces is None and not drive.passive:
            full = self._full
            full[self.act] = tau if gear is None else gear * tau  # (the rest stays zero)
        else:
            full = self._passive(q, v, joint_forces)
            full[self.act] += tau if gear is None else gear * tau
        return pin.constraintDynamics(self.model, self.data, q, v, full, self.cms, self.cds,
                                      self.prox).copy()

    def affine(self, q: np.ndarray, v: np.ndarray, joint_forces: np.ndarray | None = None
               ) -> tuple[np.ndarray, np.ndarray]:
        """``(a0, G)``: ``a = a0 + G tau``; ``joint_forces`` (friction, ...) go into a0."""
        forces = (self._zero if joint_forces is None and not self.mech.drive.passive
                  else self._passive(q, v, joint_forces))
        a0 = pin.constraintDynamics(self.model, self.data, q, v, forces, self.cms, self.cds,
                                    self.prox).copy()
        if self._rhs is None:
            nc = self.data.constraint_chol.constraintDim()
            rhs = np.zeros((nc + self.model.nv, self.n_act))
            rhs[nc + self.act, np.arange(self.n_act)] = self.mech.drive.gear
            self._rhs, self._nc = rhs, nc
        # (one column comes back as a vector)
        g = self.data.constraint_chol.solve(self._rhs).reshape(-1, self.n_act)[self._nc:]
        self.last = (q, v, joint_forces, (a0, g), None)
        return a0, g

    def _passive(self, q, v, joint_forces) -> np.ndarray:
        """The drive train's passive forces plus ``joint_forces`` (a new array)."""
        drive = self.mech.drive
        full = drive.forces(q, v) if drive.passive else np.zeros(self.model.nv)
        return full if joint_forces is None else full + joint_forces

    def _last_at(self, q: np.ndarray, v: np.ndarray) -> tuple | None:
        last = self.last
        return last if last is not None and last[0] is q and last[1] is v else None

    def affine_at(self, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
        """The ``(a0, G)`` last computed, if it was at these very arrays ``q`` and ``v``
        with no joint forces; else None."""
        last = self._last_at(q, v)
        return last[3] if last is not None and last[2] is None else None

    def task_at(self, q: np.ndarray, v: np.ndarray) -> TaskAffine | None:
        """The :class:`TaskAffine` last computed, if it was at these very arrays ``q`` and
        ``v`` (its ``x`` and ``x_dot`` do not depend on joint forces); else None."""
        last = self._last_at(q, v)
        return None if last is None else last[4]

    def task_affine(self, q: np.ndarray, v: np.ndarray,
                    joint_forces: np.ndarray | None = None) -> TaskAffine:
        """``(x, x_dot, x_ddot0, G_x)`` at ``(q, v)`` (see :class:`TaskAffine`); for a "pose"
        task the angular rows are the Euler-angle rates and accelerations of R = Rx Ry Rz."""
        if self._task_frames != 1:  # (no task, or several frames: check_task raises)
            self.mech.check_task("task_affine (the task-space laws)", single_frame=True)
        a0, g = self.affine(q, v, joint_forces)
        if self._task_q is not None:  # (the task's joints: read off the state)
            iv = self._task_v
            out = TaskAffine((q[self._task_q].copy(), v[iv].copy(), a0[iv], g[iv]))
            self.last = (q, v, joint_forces, (a0, g), out)
            return out
        announce_compilation(kernels=(pose_task_terms,))  # (before its first call only)
        model, d, f = self.model, self._kin, self._task_frame
        pin.forwardKinematics(model, d, q, v, a0)
        pin.computeJointJacobians(model, d)  # (at the placements just computed)
        m = pin.updateFramePlacement(model, d, f)
        jac = pin.getFrameJacobian(model, d, f, _LWA)
        vel = pin.getFrameVelocity(model, d, f, _LWA)
        lin_acc = pin.getFrameClassicalAcceleration(model, d, f, _LWA).linear
        if not self._pose:
            out = TaskAffine((m.translation.copy(), vel.linear.copy(), lin_acc.copy(),
                              jac[:3] @ g))
            self.last = (*self.last[:4], out)
            return out
        domega = pin.getFrameAcceleration(model, d, f, _LWA).angular
        x, xd, xdd0, gx = pose_task_terms(m.translation, m.rotation, vel.linear, vel.angular,
                                          lin_acc, domega, jac @ g)
        out = TaskAffine((x, xd, xdd0, gx))
        self.last = (*self.last[:4], out)
        return out
