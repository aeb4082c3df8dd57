"""Controllers on one interface: ``controller(measurement) -> tau`` (N m, six motors)."""

from .base import Controller, Measurement
from .computed_torque import ComputedTorqueController, ComputedTorqueGains
from .integral_sliding_mode import IntegralSlidingModeController, IntegralSlidingModeGains
from .motor_pd import MotorPDController, MotorPDGains
from .reference_blend import ReferenceBlend
from .sliding_mode import SlidingModeController, SlidingModeGains
from .super_twisting import SuperTwistingController, SuperTwistingGains

__all__ = [
    "Controller",
    "Measurement",
    "SlidingModeController",
    "SlidingModeGains",
    "ComputedTorqueController",
    "ComputedTorqueGains",
    "MotorPDController",
    "MotorPDGains",
    "SuperTwistingController",
    "SuperTwistingGains",
    "IntegralSlidingModeController",
    "IntegralSlidingModeGains",
    "ReferenceBlend",
]
