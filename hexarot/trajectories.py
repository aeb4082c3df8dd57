"""Desired trajectories: Tables II and III of the paper, the step, and user paths.

A trajectory maps time (s) to the desired pose, pose rate and pose acceleration (each
``(N, 6)`` for ``N`` times). All are analytic so that ``q_ddot_des`` of eq. (22) is exact.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .errors import InvalidInputError
from .geometry import NOMINAL_POSE

__all__ = [
    "Trajectory",
    "Circle",
    "Rotation",
    "Constant",
    "Quintic",
    "Shifted",
    "STEP_START",
    "STEP_TARGET",
]

STEP_START = NOMINAL_POSE.copy()
STEP_TARGET = np.array([0.3, 0.3, 0.8, np.pi / 6, np.pi / 6, np.pi / 6])


class Trajectory:
    """Base class: override :meth:`evaluate`."""

    def evaluate(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        raise NotImplementedError

    def __call__(self, t):
        """``(pose, rate, acc)`` at time(s) ``t``; scalar ``t`` gives ``(6,)`` arrays."""
        ta = np.asarray(t, dtype=float)
        if not np.all(np.isfinite(ta)):
            raise InvalidInputError("trajectory time must be finite")
        p, v, a = self.evaluate(np.atleast_1d(ta))
        if ta.ndim == 0:
            return p[0], v[0], a[0]
        return p, v, a

    def sample(self, duration: float, samples: int = 801) -> tuple[np.ndarray, np.ndarray]:
        """``(t, pose)`` on ``samples`` evenly spaced times over ``[0, duration]``."""
        t = np.linspace(0.0, duration, samples)
        return t, self(t)[0]


@dataclass(frozen=True)
class Circle(Trajectory):
    """Table II: X = r cos(w t), Y = r sin(w t), Z = z0 + a sin(w t / 2), angles 0."""

    radius: float = 0.3  # m
    omega: float = np.pi  # rad/s
    z0: float = 0.55  # m
    z_amplitude: float = 0.2  # m

    def evaluate(self, t):
        w, r, a = self.omega, self.radius, self.z_amplitude
        n = t.size
        p, v, acc = np.zeros((n, 6)), np.zeros((n, 6)), np.zeros((n, 6))
        c, s = np.cos(w * t), np.sin(w * t)
        ch, sh = np.cos(w * t / 2), np.sin(w * t / 2)
        p[:, 0], v[:, 0], acc[:, 0] = r * c, -r * w * s, -r * w * w * c
        p[:, 1], v[:, 1], acc[:, 1] = r * s, r * w * c, -r * w * w * s
        p[:, 2] = self.z0 + a * sh
        v[:, 2] = a * w / 2 * ch
        acc[:, 2] = -a * (w / 2) ** 2 * sh
        return p, v, acc


@dataclass(frozen=True)
class Rotation(Trajectory):
    """Table III: X = Y = 0, Z = z0, theta = phi = psi = A sin(w t)."""

    amplitude: float = np.pi / 6  # rad
    omega: float = np.pi / 2  # rad/s
    z0: float = 0.55  # m

    def evaluate(self, t):
        n = t.size
        p, v, acc = np.zeros((n, 6)), np.zeros((n, 6)), np.zeros((n, 6))
        w, a = self.omega, self.amplitude
        p[:, 2] = self.z0
        p[:, 3:] = (a * np.sin(w * t))[:, None]
        v[:, 3:] = (a * w * np.cos(w * t))[:, None]
        acc[:, 3:] = (-a * w * w * np.sin(w * t))[:, None]
        return p, v, acc


@dataclass(frozen=True)
class Constant(Trajectory):
    """A constant target (the robustness study's step target by default)."""

    target: tuple[float, ...] = tuple(STEP_TARGET)

    def evaluate(self, t):
        n = t.size
        return np.tile(np.asarray(self.target, float), (n, 1)), np.zeros((n, 6)), np.zeros((n, 6))


@dataclass(frozen=True)
class Quintic(Trajectory):
    """Rest-to-rest minimum-jerk transfer from ``start`` to ``target`` in ``duration`` s."""

    start: tuple[float, ...] = tuple(STEP_START)
    target: tuple[float, ...] = tuple(STEP_TARGET)
    duration: float = 2.0

    def __post_init__(self):
        if not (np.isfinite(self.duration) and self.duration > 0):
            raise InvalidInputError(f"Quintic.duration must be > 0 s, got {self.duration!r}")
        for name in ("start", "target"):
            a = np.asarray(getattr(self, name), dtype=float)
            if a.shape != (6,) or not np.all(np.isfinite(a)):
                raise InvalidInputError(f"Quintic.{name} must be 6 finite values")

    def evaluate(self, t):
        s = np.clip(t / self.duration, 0.0, 1.0)
        inside = (t >= 0) & (t <= self.duration)
        d = np.asarray(self.target, float) - np.asarray(self.start, float)
        f = 10 * s**3 - 15 * s**4 + 6 * s**5
        df = (30 * s**2 - 60 * s**3 + 30 * s**4) / self.duration * inside
        ddf = (60 * s - 180 * s**2 + 120 * s**3) / self.duration**2 * inside
        p = np.asarray(self.start, float) + f[:, None] * d
        return p, df[:, None] * d, ddf[:, None] * d


@dataclass(frozen=True)
class Shifted(Trajectory):
    """Another trajectory offset by a constant pose (e.g. the circle raised by 0.1 m)."""

    base: Trajectory
    offset: tuple[float, ...] = (0.0,) * 6

    def evaluate(self, t):
        p, v, a = self.base.evaluate(t)
        return p + np.asarray(self.offset, float), v, a

    @property
    def target(self):
        """For constant bases: the shifted target."""
        return tuple(np.asarray(self.base.target, float) + np.asarray(self.offset, float))
