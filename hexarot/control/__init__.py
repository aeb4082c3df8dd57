"""Controllers on one interface: ``controller(measurement) -> tau`` (N m, six motors)."""

from .base import Controller, Measurement
from .computed_torque import ComputedTorqueController, ComputedTorqueGains
from .motor_pd import MotorPDController, MotorPDGains
from .sliding_mode import SlidingModeController, SlidingModeGains

__all__ = [
    "Controller",
    "Measurement",
    "SlidingModeController",
    "SlidingModeGains",
    "ComputedTorqueController",
    "ComputedTorqueGains",
    "MotorPDController",
    "MotorPDGains",
]
