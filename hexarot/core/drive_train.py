"""A mechanism's drive train: rotor inertia, viscous damping, joint springs and gear ratios.

What real robot files carry beside the rigid bodies (MJCF's ``armature``, ``damping``,
``stiffness``/``springref`` and ``gear``; URDF's ``<dynamics damping=...>``), from the
description's ``joint_dynamics`` and ``gear`` (:mod:`hexarot.core.description`):

* ``armature`` (kg m^2 or kg, per joint velocity entry): the rotor inertia reflected on the
  joint, added to the diagonal of the mass matrix (Pinocchio's ``model.armature``, which its
  CRBA and constrained dynamics include);
* passive joint forces ``-damping * v - stiffness * (q - springref)`` (springs on one-dof
  joints; damping on every velocity entry), in every forward and inverse dynamics call;
  springs store ``1/2 stiffness (q - springref)^2`` of potential energy;
* ``gear`` (per motor): a motor torque ``tau`` puts ``gear * tau`` on its joint; controllers
  command motor torques, so the actuation matrix is ``S^T diag(gear)``.

A URDF's ``<dynamics damping>`` (Pinocchio's ``model.damping``) is the default damping, which
``joint_dynamics`` overrides; its ``friction`` (Coulomb) is not modelled.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from ..errors import DescriptionError
from .names import joint_id

__all__ = ["DriveTrain"]


@dataclass(frozen=True)
class DriveTrain:
    """The drive train of one Pinocchio model (arrays read-only).

    Attributes:
        armature, damping: (nv,) per velocity entry.
        spring_v, spring_q: velocity and configuration indices of the sprung one-dof joints;
        stiffness, springref: (n_springs,) their stiffness and rest position.
        gear: (n_actuators,) motor-to-joint ratios.
    """

    armature: np.ndarray
    damping: np.ndarray
    spring_v: np.ndarray
    spring_q: np.ndarray
    stiffness: np.ndarray
    springref: np.ndarray
    gear: np.ndarray
    #: whether there are passive joint forces (damping or springs): a flag, read every step
    passive: bool = False

    @classmethod
    def build(cls, model: pin.Model, desc, actuated_joints) -> DriveTrain:
        """From the description's ``joint_dynamics`` and ``gear`` on ``model`` (whose
        ``armature`` it sets); a joint it does not have, or a spring on a joint that is not
        one-dof, is a DescriptionError naming it."""
        nv = model.nv
        armature = np.array(model.armature, dtype=float).reshape(nv)
        damping = np.array(model.damping, dtype=float).reshape(nv)
        spring_v, spring_q, stiffness, springref = [], [], [], []
        for name, params in desc.joint_dynamics.items():
            j = model.joints[joint_id(model, name, "joint_dynamics", "model")]
            sl = slice(j.idx_v, j.idx_v + j.nv)
            if "armature" in params:
                armature[sl] = params["armature"]
            if "damping" in params:
                damping[sl] = params["damping"]
            if params.get("stiffness", 0.0):
                if j.nq != 1 or j.nv != 1:
                    raise DescriptionError(
                        f"joint_dynamics[{name!r}]: a spring needs a one-dof joint (revolute "
                        f"or prismatic); {name!r} has nq = {j.nq}, nv = {j.nv}")
                spring_v.append(j.idx_v)
                spring_q.append(j.idx_q)
                stiffness.append(params["stiffness"])
                springref.append(params.get("springref", 0.0))
        gear = np.array([desc.gear.get(m, 1.0) for m in actuated_joints], dtype=float)
        model.armature = armature
        arrays = (armature, damping, np.array(spring_v, dtype=int),
                  np.array(spring_q, dtype=int), np.array(stiffness, dtype=float),
                  np.array(springref, dtype=float), gear)
        for a in arrays:
            a.setflags(write=False)
        return cls(*arrays, passive=bool(np.any(damping) or len(stiffness)))

    def forces(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """``-damping v - stiffness (q - springref)`` (nv): the passive joint forces."""
        f = -self.damping * v
        if self.stiffness.size:
            f[self.spring_v] -= self.stiffness * (q[self.spring_q] - self.springref)
        return f

    def spring_energy(self, q: np.ndarray) -> float:
        """``sum 1/2 stiffness (q - springref)^2`` (J)."""
        if not self.stiffness.size:
            return 0.0
        d = q[self.spring_q] - self.springref
        return float(0.5 * np.sum(self.stiffness * d * d))
