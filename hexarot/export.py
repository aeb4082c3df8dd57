"""MJCF export of the paper machine: :mod:`hexarot.formats.mjcf`, the one MJCF writer, on the
robot's :class:`~hexarot.core.Mechanism` (``robot.mechanism``: its Pinocchio model, URDF and
closures), with the paper's choices given as that writer's arguments:

* **Compile configuration.** ``q`` = hexarot's closed-form IK of :data:`hexarot.NOMINAL_POSE`,
  so ``qpos0`` and the keyframe ``nominal`` close the six loops to the IK's round-off and a
  joint's qpos is hexarot's coordinate. If the nominal pose is out of reach (a foreign
  geometry) the writer's default, the mechanism's assembled reference, is used.
* **Platform joint.** ``platform_joint="chain"`` (default) keeps the URDF's pose chain
  (slides x, y, z then hinges x, y, z, merged into the platform body): the platform's qpos
  are the paper's ``[X Y Z theta phi psi]``. ``"free"`` is the writer's ``free_body`` on the
  platform: one freejoint :data:`PLATFORM_FREE_JOINT` (qpos = position + quaternion).
* **Actuators, limits, closures** are the writer's: ``<motor>`` gear 1 with ctrlrange the
  URDF's motor effort (:data:`hexarot.description.MOTOR_EFFORT`) or ``torque_limit``; the
  joint ranges written, enforced only with ``joint_limits``; ``<connect>`` closures with
  ``solref = (2 timestep, 1)`` and ``solimp`` 0.9999.

``robot_description/hexarot.xml`` is the same writer on ``hexarot_mechanism.json`` at that
sidecar's assembled reference (Newton's, <= 7e-16 from the IK): the same text, numbers to the
round-off. ``mujoco`` is an optional dependency: the XML is built without importing it.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .errors import InvalidInputError, UnreachablePoseError
from .formats import mjcf
from .geometry import NOMINAL_POSE

__all__ = ["mjcf_string", "write_mjcf", "mujoco_qpos", "PLATFORM_FREE_JOINT"]

#: the platform's MJCF body, the writer's ``free_body`` for ``platform_joint="free"``
PLATFORM_BODY = "platform"
PLATFORM_FREE_JOINT = f"{PLATFORM_BODY}_free"


def _arguments(robot, platform_joint: str, **options) -> dict:
    """:func:`hexarot.formats.mjcf.mjcf_string`'s arguments for the paper's export."""
    if platform_joint not in ("chain", "free"):
        raise InvalidInputError(f"platform_joint must be 'chain' or 'free', got {platform_joint!r}")
    try:
        q = robot.to_pinocchio(robot.configuration(NOMINAL_POSE))
    except UnreachablePoseError:
        q = None
    free_body = PLATFORM_BODY if platform_joint == "free" else None
    return dict(q=q, free_body=free_body, **options)


def mjcf_string(
    robot,
    platform_joint: str = "chain",
    timestep: float = 1.0e-4,
    integrator: str = "RK4",
    joint_limits: bool = False,
    torque_limit: float | None = None,
) -> str:
    """The MJCF model of ``robot`` as a string (see the module docstring for the choices).

    Args:
        robot: a :class:`hexarot.Hexarot`.
        platform_joint: ``"chain"`` (six joints whose qpos are the pose, default) or
            ``"free"`` (a freejoint).
        timestep: s; the closures' time constant is twice this (MuJoCo's stiffest safe one).
        integrator: MuJoCo integrator (``RK4``, ``implicit``, ``implicitfast``, ``Euler``).
        joint_limits: enforce the URDF joint ranges in MuJoCo (written either way). Off by
            default, like Pinocchio's dynamics: the URDF's ranges are placeholders (motors
            +-pi) and a limit constraint would make the two simulators differ.
        torque_limit: N m, the motors' ctrlrange ``[-limit, limit]``; default the URDF's motor
            effort limit. Give a controller's ``torque_limit`` to clamp as it does.
    """
    return mjcf.mjcf_string(robot.mechanism, **_arguments(
        robot, platform_joint, timestep=timestep, integrator=integrator,
        joint_limits=joint_limits, torque_limit=torque_limit))


def mujoco_qpos(robot, mj_model, q_paper) -> np.ndarray:
    """MuJoCo ``qpos`` of a model from :func:`mjcf_string` for hexarot's configuration
    (:func:`hexarot.formats.mjcf.mujoco_state`: joints matched by name, a free platform joint
    gets the platform body's world pose)."""
    q = np.asarray(q_paper, dtype=float)
    if q.shape != (24,) or not np.all(np.isfinite(q)):
        raise InvalidInputError(f"q_paper must be 24 finite numbers, got shape {q.shape}")
    return mjcf.mujoco_state(robot.mechanism, mj_model, robot.to_pinocchio(q))[0]


def write_mjcf(robot, path, platform_joint: str = "chain", timestep: float = 1.0e-4,
               torque_limit: float | None = None) -> Path:
    """Write :func:`mjcf_string` to ``path`` (``.xml``); returns the path."""
    return mjcf.write_mjcf(robot.mechanism, path, **_arguments(
        robot, platform_joint, timestep=timestep, torque_limit=torque_limit))
