"""The task-space sliding-mode controller of the paper, eqs. (15)-(22).

``q_tilde = q_a - q_des`` (15), ``S = Lambda q_tilde + q_tilde_dot`` (16) and

``tau = B_bar^-1 [M_bar (q_ddot_des - Lambda q_tilde_dot) + h_bar] - B_bar^-1 M_bar K sw(S)``

(21)-(22), all from the controller's *nominal* model. Since the model's pose acceleration is
affine in the torque, ``a = a0 + G tau`` with ``G = M_bar^-1 B_bar`` and
``a0 = -M_bar^-1 h_bar``, the law is evaluated as ``tau = G^-1 (a_cmd - a0)`` with
``a_cmd = q_ddot_des - Lambda q_tilde_dot - K sw(S)``: the same torque, from one
``constraintDynamics`` call and a back-solve of its factorisation.

Inside the boundary layer (``|S| < Phi``, saturation) the law is a PD on the pose with
``Kp = K Lambda / Phi`` and ``Kd = Lambda + K / Phi``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..compiled import SWITCH_MODES, sliding_mode_torque
from ..errors import InvalidInputError
from .base import Controller, Measurement, singular_model_error

__all__ = ["SlidingModeGains", "SlidingModeController", "SWITCHING"]

SWITCHING = ("sign", "sat", "tanh")


def _diag(x, name: str) -> np.ndarray:
    a = np.asarray(x, dtype=float)
    a = np.full(6, float(a)) if a.ndim == 0 else a
    if a.shape != (6,) or not np.all(np.isfinite(a)) or np.any(a <= 0):
        raise InvalidInputError(f"{name} must be a positive scalar or 6 positive values, got {x!r}")
    return a


@dataclass(frozen=True)
class SlidingModeGains:
    """Gains of eqs. (16) and (21): ``Lambda`` (1/s), ``K`` (1/s^2 in pose units per second),
    boundary layer ``Phi`` and the switching function (``"sign"``, ``"sat"``, ``"tanh"``).

    Defaults are the paper's: Lambda = 10 I, K = 100 I, Phi = 0.5, with saturation.
    """

    lam: float | tuple[float, ...] = 10.0
    k: float | tuple[float, ...] = 100.0
    phi: float = 0.5
    switching: str = "sat"

    def __post_init__(self):
        _diag(self.lam, "lam")
        _diag(self.k, "k")
        if not (np.isfinite(self.phi) and self.phi > 0):
            raise InvalidInputError(f"phi must be > 0, got {self.phi!r}")
        if self.switching not in SWITCHING:
            raise InvalidInputError(f"unknown switching {self.switching!r}; available are "
                                    f"{list(SWITCHING)}")

    @property
    def lam_vec(self) -> np.ndarray:
        return _diag(self.lam, "lam")

    @property
    def k_vec(self) -> np.ndarray:
        return _diag(self.k, "k")

    def switch(self, s: np.ndarray) -> np.ndarray:
        """``sw(S)``: ``sign(S)``, ``sat(S / Phi)`` or ``tanh(S / Phi)``."""
        if self.switching == "sign":
            return np.sign(s)
        if self.switching == "sat":
            return (s * (1.0 / self.phi)).clip(-1.0, 1.0)
        return np.tanh(s * (1.0 / self.phi))

    def equivalent_pd(self) -> tuple[np.ndarray, np.ndarray]:
        """``(Kp, Kd)`` of the law inside the boundary layer:
        ``K Lambda / Phi`` and ``Lambda + K / Phi``."""
        lam, k = self.lam_vec, self.k_vec
        return k * lam / self.phi, lam + k / self.phi


class SlidingModeController(Controller):
    """Eqs. (15)-(22) on the controller's nominal model."""

    name = "smc"

    def __init__(self, robot, trajectory, gains: SlidingModeGains | None = None,
                 torque_limit: float | None = None):
        super().__init__(robot, trajectory, torque_limit)
        self.gains = SlidingModeGains() if gains is None else gains
        self._lam, self._k = self.gains.lam_vec, self.gains.k_vec
        self._phi = np.full(6, float(self.gains.phi))
        self._mode = SWITCH_MODES[self.gains.switching]

    def torque(self, m: Measurement) -> np.ndarray:
        q_des, v_des, a_des = self.desired(m)
        a0, g = self.task_space_affine(m)
        s = np.empty(6)
        try:  # eqs. (15)-(22), compiled (hexarot.compiled): the per-step hot path
            tau, det = sliding_mode_torque(m.pose, m.pose_rate, q_des, v_des, a_des, a0, g,
                                           self._lam, self._k, self._phi, self._mode, s)
        except np.linalg.LinAlgError:
            raise singular_model_error(m.t) from None
        self.last = {"S": s, "det_G": det}
        return tau
