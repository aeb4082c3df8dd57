"""A sliding-mode law with an integral surface: no steady offset by design.

``sigma = e_dot + lam1 e + lam0 integral(e)`` (``e = x - r``, ``r`` the blended reference of
:mod:`hexarot.control.reference_blend`), and the commanded pose acceleration

``a_cmd = r_ddot - lam1 e_dot - lam0 e - K sat(sigma / Phi)``

solved on the *nominal* model as eq. (22) is. On the model itself ``sigma_dot = -K
sat(sigma / Phi)``; a constant mismatch ``d`` leaves ``sigma = Phi d / K`` inside the layer,
and a constant ``sigma`` forces ``e -> 0`` through the integral: the weight of a heavier
platform is carried by the integral instead of by a sag (the paper's surface has no integral,
hence its 33.5 mm at 60 kg).

Inside the boundary layer the law is a PID on the pose with ``Kd = lam1 + K/Phi``,
``Kp = lam0 + lam1 K/Phi``, ``Ki = lam0 K/Phi`` (:meth:`IntegralSlidingModeGains.
equivalent_pid`). With the surface a double pole at ``-omega`` (``lam1 = 2 omega``,
``lam0 = omega^2``) and a plant gain ``beta`` relative to the model's, the loop is stable while
``beta Kd Kp > Ki`` (Routh on ``s^3 + beta Kd s^2 + beta Kp s + beta Ki``).

Why an integral surface rather than an adaptive payload estimate: the integral needs no
parametrisation of the uncertainty (a centre-of-mass shift, link masses or friction are
rejected alike), only the bound on ``beta``; an adaptive law would need the regressor of the
closed chain and persistent excitation to identify the payload.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import InvalidInputError
from .reference_blend import BlendedTaskController
from .super_twisting import gain_value, per_coordinate

__all__ = ["IntegralSlidingModeGains", "IntegralSlidingModeController",
           "integral_sliding_mode_command"]


@dataclass(frozen=True)
class IntegralSlidingModeGains:
    """Surface double pole ``omega`` (1/s): ``lam1 = 2 omega``, ``lam0 = omega^2``; reaching
    gain ``k`` (m/s^2 or rad/s^2) and boundary layer ``phi`` (m/s or rad/s); ``blend`` (s).

    The defaults (``omega = 60``, ``K / Phi = 500``) are the measured compromise of the
    report: the 60 kg circle within 0.3 mm needs ``beta Ki`` large (the error to a disturbance
    ``d`` at frequency ``w`` is about ``d w / (beta Ki)``), and a one-sample measurement delay
    at 1 kHz bounds ``Kd`` (``omega = 40, K = 600``, ``Kd = 1280``, went unstable on the 6 kg
    plant with it; ``Kd = 620`` here). Only ``K / Phi`` enters the PID; ``K`` itself must
    exceed the largest mismatch in pose-acceleration units, or ``sigma`` leaves the layer and
    its integral winds up: ``K = 250`` (``Phi = 0.5``) lost the surface on a 48 kg platform
    with its centre of mass 2.2 cm off (holding it at the step target takes 240 rad/s^2 more
    in theta than the model's own holding command); ``K = 1000`` with ``Phi = 2`` keeps the
    same PID with 4x that margin."""

    omega: float = 60.0
    k: float | tuple[float, ...] = 1000.0
    phi: float | tuple[float, ...] = 2.0
    blend: float = 1.0

    def __post_init__(self):
        if not (math.isfinite(self.omega) and self.omega > 0):
            raise InvalidInputError(f"omega must be > 0, got {self.omega!r}")
        for name in ("k", "phi"):  # (a number, or one per task coordinate)
            per_coordinate(self, name)
        if not (math.isfinite(self.blend) and self.blend >= 0):
            raise InvalidInputError(f"blend must be >= 0 s, got {self.blend!r}")

    @property
    def lam1(self) -> float:
        return 2.0 * self.omega

    @property
    def lam0(self) -> float:
        return self.omega**2

    def equivalent_pid(self) -> tuple[float, float, float]:
        """``(Kp, Ki, Kd)`` inside the boundary layer (1/s^2, 1/s^3, 1/s)."""
        kappa = gain_value(self.k) / gain_value(self.phi)
        return (self.lam0 + self.lam1 * kappa, self.lam0 * kappa, self.lam1 + kappa)

    def stable_down_to(self) -> float:
        """The smallest plant-to-model gain ``beta`` the PID keeps stable (Routh)."""
        kp, ki, kd = self.equivalent_pid()
        return ki / (kd * kp)


def integral_sliding_mode_command(gains: IntegralSlidingModeGains, e: np.ndarray,
                                  e_dot: np.ndarray, r_ddot: np.ndarray, h: float,
                                  integral: np.ndarray
                                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """One sample of the law (module docstring): ``(a_cmd, sigma, integral)`` from the errors
    ``e``, ``e_dot`` against the reference, its acceleration ``r_ddot``, the period ``h`` (s)
    since the last sample (0 on the first) and ``integral(e)`` so far (returned updated).
    The one place the formula lives: the paper machine's controller and the generic core's
    (:class:`hexarot.control.mechanism.TaskIntegralSlidingMode`) both call it."""
    integral = integral + h * e  # (right rectangle: this sample's error is held over the
    # period that ends here)
    sigma = e_dot + gains.lam1 * e + gains.lam0 * integral
    sw = np.clip(sigma / gain_value(gains.phi), -1.0, 1.0)
    return (r_ddot - gains.lam1 * e_dot - gains.lam0 * e - gain_value(gains.k) * sw, sigma,
            integral)


class IntegralSlidingModeController(BlendedTaskController):
    """The integral-surface law of the module docstring on the controller's nominal model."""

    name = "ismc"
    gains_type = IntegralSlidingModeGains
    command = staticmethod(integral_sliding_mode_command)
