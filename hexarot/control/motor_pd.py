"""Independent motor-space PD on the inverse-kinematics angles of the desired pose.

``tau_i = kp_i (alpha_des_i - alpha_i) + kd_i (alpha_dot_des_i - alpha_dot_i)`` (+ optional
constant gravity compensation at the nominal pose). Default gains give each motor the
natural frequency and damping of the SMC's boundary-layer PD (``sqrt(2000)`` rad/s,
damping ratio ``210 / (2 sqrt(2000))``) on the diagonal of the nominal model's motor-space
inertia at the nominal pose.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InvalidInputError
from ..geometry import NOMINAL_POSE
from .base import Controller, Measurement
from .computed_torque import ComputedTorqueGains

__all__ = ["MotorPDGains", "MotorPDController"]


@dataclass(frozen=True)
class MotorPDGains:
    """Per-motor gains (N m/rad, N m s/rad); ``None`` derives them from the model."""

    kp: tuple[float, ...] | None = None
    kd: tuple[float, ...] | None = None
    gravity_compensation: bool = False

    def __post_init__(self):
        for name in ("kp", "kd"):
            value = getattr(self, name)
            if value is None:
                continue
            a = np.asarray(value, dtype=float)
            if a.shape != (6,) or not np.all(np.isfinite(a)) or np.any(a <= 0):
                raise InvalidInputError(f"MotorPDGains.{name} must be 6 positive values (one "
                                        f"per motor), got {value!r}")


def motor_space_inertia(robot, pose=NOMINAL_POSE) -> np.ndarray:
    """6x6 inertia seen by the motors: ``J_m^T M_bar J_m`` (pose rate = J_m alpha_dot)."""
    m_bar, _, _ = robot.task_space_dynamics(pose, np.zeros(6))
    jm = robot.motor_jacobian(pose)
    return jm.T @ m_bar @ jm


class MotorPDController(Controller):
    name = "pd"

    def __init__(self, robot, trajectory, gains: MotorPDGains | None = None,
                 torque_limit: float | None = None):
        super().__init__(robot, trajectory, torque_limit)
        self.gains = MotorPDGains() if gains is None else gains
        ref = ComputedTorqueGains()
        inertia = np.diag(motor_space_inertia(robot))
        g = self.gains
        self.kp = ref.kp * inertia if g.kp is None else np.asarray(g.kp, dtype=float)
        self.kd = ref.kd * inertia if g.kd is None else np.asarray(g.kd, dtype=float)
        self.hold = (robot.inverse_dynamics(NOMINAL_POSE, np.zeros(6), np.zeros(6))
                     if self.gains.gravity_compensation else np.zeros(6))
        self._idx = robot.closed_loop.actuated

    def torque(self, m: Measurement) -> np.ndarray:
        q_des, v_des, _ = self.desired(m)
        qd = self.robot.configuration(q_des)
        alpha_des = qd[6:12]
        alphadot_des = self.robot.kinematics.full_rate(qd, v_des)[6:12]
        q, v = self.full_state(m)
        alpha, alphadot = q[self._idx], v[self._idx]
        return self.kp * (alpha_des - alpha) + self.kd * (alphadot_des - alphadot) + self.hold
