"""A smooth start for a tracking law: the desired motion joined to the measured initial state.

A study starts at rest while its desired motion does not (the circle moves at t = 0; the step
asks for a 0.3 m jump at once), so a law that tracks the desired motion as given begins with a
large error: a reaching phase whose torque peak, and the integrator wind-up of a law with
integral action, are what overshoot and saturate. The robust laws track instead

``r(t) = x_des(t) + delta(t)``, ``delta`` a quintic in ``s = (t - t0) / T`` with
``delta(t0) = x(t0) - x_des(t0)``, ``delta_dot(t0) = x_dot(t0) - x_dot_des(t0)``,
``delta_ddot(t0) = -x_ddot_des(t0)`` (the platform starts from rest: zero acceleration) and
``delta = delta_dot = delta_ddot = 0`` from ``t0 + T`` on,

so the tracking error starts at zero, and from ``t0 + T`` the reference *is* the desired
motion. ``x(t0)`` is the first measurement (noise included). This is the classical
two-degree-of-freedom structure (a reference shaped before the feedback); metrics are still
taken against the desired motion itself.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from ..errors import InvalidInputError
from .base import Controller, Measurement, solve_with_det_sign

__all__ = ["ReferenceBlend", "BlendedTaskLaw", "BlendedTaskController"]


class ReferenceBlend:
    """``delta(t)`` of the module docstring, started by :meth:`start` at the first
    measurement; ``duration`` T (s), 0 for none (then ``r = x_des``)."""

    def __init__(self, duration: float):
        if not (np.isfinite(duration) and duration >= 0):
            raise InvalidInputError(f"blend duration must be >= 0 s, got {duration!r}")
        self.duration = float(duration)
        self.t0: float | None = None
        self._c: np.ndarray | None = None  # (6, 6): quintic coefficients per coordinate

    def reset(self) -> None:
        self.t0, self._c = None, None

    def start(self, t0: float, pose, pose_rate, desired) -> None:
        """Join the measured state ``(pose, pose_rate)`` at ``t0`` to ``desired = (x_des,
        x_dot_des, x_ddot_des)`` at ``t0``."""
        self.t0 = float(t0)
        if self.duration == 0:
            return
        d, dr, da = desired
        big_t = self.duration
        c0 = np.asarray(pose, float) - d
        c1 = (np.asarray(pose_rate, float) - dr) * big_t
        c2 = -np.asarray(da, float) * big_t**2 / 2
        # delta(1) = delta'(1) = delta''(1) = 0 on s in [0, 1]
        c3 = -10 * c0 - 6 * c1 - 3 * c2
        c4 = 15 * c0 + 8 * c1 + 3 * c2
        c5 = -6 * c0 - 3 * c1 - c2
        self._c = np.stack([c0, c1, c2, c3, c4, c5])

    def __call__(self, t: float, desired) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The reference ``(r, r_dot, r_ddot)`` at ``t`` (s) from the desired ``(x_des,
        x_dot_des, x_ddot_des)`` there."""
        d, dr, da = desired
        if self._c is None or self.t0 is None:
            return d, dr, da
        big_t = self.duration
        s = (t - self.t0) / big_t
        if s >= 1.0:
            return d, dr, da
        s = max(s, 0.0)
        c = self._c
        p = c[0] + s * (c[1] + s * (c[2] + s * (c[3] + s * (c[4] + s * c[5]))))
        dp = (c[1] + s * (2 * c[2] + s * (3 * c[3] + s * (4 * c[4] + s * 5 * c[5])))) / big_t
        ddp = (2 * c[2] + s * (6 * c[3] + s * (12 * c[4] + s * 20 * c[5]))) / big_t**2
        return d + p, dr + dp, da + ddp



class BlendedTaskLaw:
    """Mixin for a task-space law on the blended reference, whatever model it acts on.

    Subclasses name the law's gains dataclass (``gains_type``, with a ``blend`` field) and its
    one-sample function (``command``: ``(gains, e, e_dot, r_ddot, h, state) -> (a_cmd,
    surface, state)``); ``state`` (the law's integral, one per task coordinate) starts at
    zero. :meth:`start_law` sets them up, :meth:`law_step` takes one sample, starting the
    blend at the first measurement, and :meth:`reset_tracking` starts over."""

    gains_type: type
    command: Callable
    blend: ReferenceBlend
    _t_prev: float | None
    _state: np.ndarray

    def start_law(self, gains, n: int) -> None:
        """The law's gains (default ``gains_type()``) for ``n`` task coordinates."""
        gains = self.gains_type() if gains is None else gains
        if not isinstance(gains, self.gains_type):
            raise InvalidInputError(f"{type(self).__name__} takes {self.gains_type.__name__}, "
                                    f"got {type(gains).__name__}")
        self.gains = gains
        self.blend = ReferenceBlend(gains.blend)
        self._t_prev = None
        self._state = np.zeros(n)

    def tracking(self, m) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
        """The errors ``(e, e_dot)`` against ``r``, ``r_ddot``, and the sample period since the
        last call (0 on the first)."""
        desired = self.desired(m)
        if self.blend.t0 is None:
            self.blend.start(m.t, m.pose, m.pose_rate, desired)
        r, rd, rdd = self.blend(m.t, desired)
        h = 0.0 if self._t_prev is None else max(0.0, m.t - self._t_prev)
        self._t_prev = m.t
        return m.pose - r, m.pose_rate - rd, rdd, h

    def law_step(self, m) -> tuple[np.ndarray, np.ndarray]:
        """``(a_cmd, surface)`` of the law at measurement ``m`` (its state advanced)."""
        e, e_dot, r_ddot, h = self.tracking(m)
        a_cmd, surface, self._state = self.command(self.gains, e, e_dot, r_ddot, h,
                                                   self._state)
        return a_cmd, surface

    def reset_tracking(self) -> None:
        self.blend.reset()
        self._t_prev = None
        self._state = np.zeros_like(self._state)


class BlendedTaskController(BlendedTaskLaw, Controller):
    """A :class:`BlendedTaskLaw` on the paper machine's controller interface: the torque
    solves the nominal model's ``a0 + G tau = a_cmd``, as eq. (22) does.

    Args:
        robot: the controller's nominal :class:`~hexarot.robot.Hexarot`.
        trajectory: the desired motion.
        gains: a ``gains_type`` (default: its defaults).
        torque_limit: optional motor limit, N m.
    """

    def __init__(self, robot, trajectory, gains=None, torque_limit: float | None = None):
        super().__init__(robot, trajectory, torque_limit)
        self.start_law(gains, 6)

    def reset(self) -> None:
        super().reset()
        self.reset_tracking()

    def torque(self, m: Measurement) -> np.ndarray:
        a_cmd, surface = self.law_step(m)
        a0, gm = self.task_space_affine(m)
        tau, det_sign = solve_with_det_sign(gm, a_cmd - a0, m.t)
        self.last = {"S": surface, "det_G": det_sign}
        return tau
