"""Computed-torque control in task space: inverse dynamics of the nominal model plus a PD.

``tau = B_bar^-1 [M_bar (q_ddot_des - Kd q_tilde_dot - Kp q_tilde) + h_bar]``. With
``Kp = K Lambda / Phi`` and ``Kd = Lambda + K / Phi`` (the defaults, from the paper's sliding
mode gains) it is the sliding-mode law inside its boundary layer: matched bandwidth.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InvalidInputError
from .base import Controller, Measurement, solve_with_det_sign
from .sliding_mode import SlidingModeGains

__all__ = ["ComputedTorqueGains", "ComputedTorqueController"]

_KP, _KD = SlidingModeGains().equivalent_pd()


@dataclass(frozen=True)
class ComputedTorqueGains:
    """Task-space PD gains (1/s^2, 1/s); default matched to the paper's SMC (2000, 210)."""

    kp: float = float(_KP[0])
    kd: float = float(_KD[0])

    def __post_init__(self):
        if not (self.kp > 0 and self.kd > 0):
            raise InvalidInputError(f"kp and kd must be > 0, got {self.kp!r}, {self.kd!r}")


class ComputedTorqueController(Controller):
    name = "ctc"

    def __init__(self, robot, trajectory, gains: ComputedTorqueGains | None = None,
                 torque_limit: float | None = None):
        super().__init__(robot, trajectory, torque_limit)
        self.gains = ComputedTorqueGains() if gains is None else gains

    def torque(self, m: Measurement) -> np.ndarray:
        q_des, v_des, a_des = self.desired(m)
        err, derr = m.pose - q_des, m.pose_rate - v_des
        a_cmd = a_des - self.gains.kd * derr - self.gains.kp * err
        a0, g = self.task_space_affine(m)
        tau, det_sign = solve_with_det_sign(g, a_cmd - a0, m.t)
        self.last = {"det_G": det_sign}
        return tau
