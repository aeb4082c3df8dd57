"""Controllers and the closed loop on any :class:`~hexarot.core.mechanism.Mechanism` with a
task (6-D pose or 3-D position) and as many motors as task coordinates.

Every controller acts on ITS OWN model (a Mechanism: it may differ from the plant's, e.g. a
nominal model controlling a heavier plant) and reads only the plant's measured joint state.
How it gets its configuration (``measure``):

* ``"state"`` (default): the plant's ``(q, v)`` taken as they are, the full tree state a
  simulation knows. Valid only when the controller's model has the plant's kinematics (same
  joints in the same order); checked when the loop starts.
* ``"motors"``: only the motor positions and rates (the encoders); the controller closes its
  own model's loops around them (``assemble`` warm-started from its previous configuration,
  ``velocity_from_motors``). Costs an assembly per sample; works with any plant whose motors
  match.
* ``"task"``: only the task coordinates and their rates (a tracker on the platform, as the
  paper's controllers read the pose), possibly noisy (the loop's ``pose_noise``); the
  controller solves its own model's inverse kinematics for them (warm-started) and
  ``velocity_from_task``. Works with any plant whose task matches.

Controllers (``controller(t, q, v, desired) -> tau``, ``desired = (x, x_dot, x_ddot)`` of the
task):

* :class:`TaskSlidingMode`: the paper's law, eqs. (15)-(22), with the model's task-space
  dynamics ``M_bar x_ddot + h_bar = B_bar tau``:
  ``e = x - x_des``, ``S = Lambda e + e_dot``,
  ``tau = B_bar^-1 [M_bar (x_ddot_des - Lambda e_dot) + h_bar] - B_bar^-1 M_bar K sat(S/Phi)``,
  evaluated as ``tau = G^-1 (a_cmd - x_ddot0)`` with ``G = M_bar^-1 B_bar`` and
  ``x_ddot0 = -M_bar^-1 h_bar`` from one constrained-dynamics call
  (:class:`~hexarot.core.fast.ConstrainedDynamics`): the same torque.
* :class:`TaskComputedTorque`: ``tau = B_bar^-1 [M_bar (x_ddot_des - Kd e_dot - Kp e) + h_bar]``.
* :class:`TaskSuperTwisting` and :class:`TaskIntegralSlidingMode`: the paper machine's robust
  laws (:mod:`hexarot.control.super_twisting`, :mod:`hexarot.control.integral_sliding_mode`)
  on any mechanism, with the same gains dataclasses and the same blended reference
  (:mod:`hexarot.control.reference_blend`): each tracks ``r = x_des + delta`` joined to the
  first measurement, and its command ``a_cmd`` comes from the same function as the paper
  machine's (one formula, two callers). Unlike :class:`TaskSlidingMode`, whose boundary layer
  is a PD that balances a heavier plant's weight by a sag, both integrate: the super-twisting
  integral ``w`` or the integral surface carries a constant mismatch, so the steady offset
  goes to zero. The default gains are the paper machine's (sized there for a platform 10x
  the model's); on another machine they are a starting point, not a sizing.
* :class:`JointPD`: a PD per motor on the inverse kinematics of the desired task (motor
  positions and rates of the model's IK, warm-started), optional static gravity compensation.

:func:`hexarot.control.mechanism_loop.run_mechanism_loop` closes the loop on a
:class:`~hexarot.core.simulation.MechanismPlant` with a zero-order hold at ``rate`` Hz, torque
limits, and a status when the mechanism leaves its workspace (assembly fails, a loop breaks,
B_bar singular or crossed between samples).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..compiled import (
    SWITCH_MODES,
    announce_compilation,
    sliding_mode_torque,
    solve_with_det,
)
from ..core.fast import ConstrainedDynamics
from ..errors import (
    InvalidInputError,
    SimulationError,
    SingularConfigurationError,
)
from .base import Measurement
from .integral_sliding_mode import IntegralSlidingModeGains, integral_sliding_mode_command
from .reference_blend import BlendedTaskLaw
from .super_twisting import SuperTwistingGains, super_twisting_command

__all__ = [
    "TaskTrajectory",
    "MechanismController",
    "TaskSlidingMode",
    "TaskComputedTorque",
    "TaskSuperTwisting",
    "TaskIntegralSlidingMode",
    "JointPD",
]

MEASURES = ("state", "motors", "task")


def _gain(x, n: int, name: str, per: str = "task coordinate") -> np.ndarray:
    a = np.asarray(x, dtype=float)
    a = np.full(n, float(a)) if a.ndim == 0 else a
    if a.shape != (n,) or not np.all(np.isfinite(a)) or np.any(a <= 0):
        raise InvalidInputError(f"{name} must be a positive scalar or {n} positive values (one "
                                f"per {per}), got {x!r}")
    return a


#: how far (m, rad) the controller model's closures and task may be from the plant's at the
#: plant's reference for measure="state" (two descriptions of one machine agree to round-off)
SAME_KINEMATICS = 1e-9


def _check_same_kinematics(plant_mech, model) -> None:
    """measure="state" reads the plant's q as the model's: the joints must be the same, and
    at the plant's reference the model's loops must close and its task coincide."""
    if plant_mech.q_names != model.q_names:
        raise InvalidInputError(
            "measure='state' takes the plant's joint state as the controller's, but the "
            "two models have different joints; use measure='motors'")
    q = plant_mech.q_reference
    gap = float(np.abs(model.closure_residual(q)).max())
    task = float(np.abs(model.task_coordinates(q) - plant_mech.task_coordinates(q)).max())
    if not max(gap, task) <= SAME_KINEMATICS:
        raise InvalidInputError(
            f"measure='state' takes the plant's joint state as the controller's, but the "
            f"controller's model {model.name!r} has other kinematics than the plant "
            f"{plant_mech.name!r} (at the plant's reference its loops are {gap:.3g} open and "
            f"its task {task:.3g} away); use measure='motors'")


# ---- trajectories --------------------------------------------------------------------------
@dataclass(frozen=True)
class TaskTrajectory:
    """A desired task path: ``function(t) -> (x, x_dot, x_ddot)``, each ``(size,)``, in the
    task coordinates of the mechanism (``[x y z]`` or ``[x y z theta phi psi]``).

    ``vectorized``: ``function`` also takes an array of times ``(n,)`` and returns ``(n,
    size)`` arrays (or ``(size,)`` ones, constant in time); the closed loop then tabulates a
    block of samples in one call (:meth:`table`) instead of one call per sample. The
    builders below are vectorized.
    """

    function: Callable[[float], tuple]
    size: int
    vectorized: bool = False

    def __call__(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        x, xd, xdd = (np.asarray(a, dtype=float).reshape(self.size) for a in self.function(t))
        return x, xd, xdd

    def table(self, t) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(x, x_dot, x_ddot)`` at the times ``t`` (n,), each ``(n, size)``."""
        t = np.asarray(t, dtype=float).reshape(-1)
        if self.vectorized:
            shape = (t.size, self.size)
            return tuple(np.array(np.broadcast_to(np.asarray(a, dtype=float), shape))
                         for a in self.function(t))
        rows = [self(tk) for tk in t]
        return tuple(np.array([r[i] for r in rows]).reshape(t.size, self.size)
                     for i in range(3))

    @classmethod
    def constant(cls, x) -> TaskTrajectory:
        x = np.asarray(x, dtype=float).copy()
        z = np.zeros_like(x)
        return cls(lambda t: (x, z, z), x.size, vectorized=True)

    @classmethod
    def circle(cls, center, radius: float, omega: float, axes: tuple[int, int] = (0, 1),
               phase: float = 0.0) -> TaskTrajectory:
        """``x = center + radius (cos(w t + phase) e_i + sin(w t + phase) e_j)`` over the
        task coordinates ``axes = (i, j)`` (any two: a circle in X-Y, or a cone of
        orientations over two angles)."""
        c = np.asarray(center, dtype=float).copy()
        i, j = axes
        if not (0 <= i < c.size and 0 <= j < c.size and i != j):
            raise InvalidInputError(f"axes must be two different task indices below {c.size}, "
                                    f"got {axes!r}")
        r, w = float(radius), float(omega)

        def f(t):
            ph = w * np.asarray(t, dtype=float) + phase
            cs, sn = np.cos(ph), np.sin(ph)
            shape = ph.shape + (c.size,)
            x, xd, xdd = np.broadcast_to(c, shape).copy(), np.zeros(shape), np.zeros(shape)
            x[..., i] += r * cs
            x[..., j] += r * sn
            xd[..., i], xd[..., j] = -r * w * sn, r * w * cs
            xdd[..., i], xdd[..., j] = -r * w * w * cs, -r * w * w * sn
            return x, xd, xdd

        return cls(f, c.size, vectorized=True)

    @classmethod
    def line(cls, start, end, duration: float) -> TaskTrajectory:
        """From ``start`` to ``end`` along a quintic in time (rest to rest over
        ``duration``), then held."""
        a, b = np.asarray(start, dtype=float).copy(), np.asarray(end, dtype=float).copy()
        if a.shape != b.shape:
            raise InvalidInputError(f"start and end differ in size: {a.shape} vs {b.shape}")
        if not duration > 0:
            raise InvalidInputError(f"duration must be > 0 s, got {duration!r}")
        T, d = float(duration), b - a

        def f(t):
            t = np.asarray(t, dtype=float)
            s = np.clip(t / T, 0.0, 1.0)
            moving = (t > 0) & (t < T)
            p = 10 * s**3 - 15 * s**4 + 6 * s**5
            dp = np.where(moving, (30 * s**2 - 60 * s**3 + 30 * s**4) / T, 0.0)
            ddp = np.where(moving, (60 * s - 180 * s**2 + 120 * s**3) / T**2, 0.0)
            return a + p[..., None] * d, dp[..., None] * d, ddp[..., None] * d

        return cls(f, a.size, vectorized=True)


# ---- controllers ---------------------------------------------------------------------------
class MechanismController:
    """Base class: the controller's model, its measurement mode and its torque limit.

    Subclasses implement :meth:`torque` ``(t, q, v, desired) -> tau`` on the controller's
    configuration ``(q, v)`` (already in its own model). ``last`` holds per-sample extras
    (the sliding surface, det G).
    """

    name = "controller"

    def __init__(self, model, measure: str = "state", torque_limit=None):
        if measure not in MEASURES:
            raise InvalidInputError(f"unknown measure {measure!r}; valid are {list(MEASURES)}")
        model.check_task(f"the {type(self).__name__} law", single_frame=True)
        if model.n_actuators != model.task.size:
            raise InvalidInputError(
                f"{type(self).__name__} needs as many motors as task coordinates; "
                f"{model.name!r} has {model.n_actuators} motors and a {model.task.size}-"
                f"coordinate {model.task.coordinates} task")
        self.model = model
        self.measure = measure
        self.n = model.task.size
        self.torque_limit = (None if torque_limit is None
                             else _gain(torque_limit, model.n_actuators, "torque_limit",
                                        "motor"))
        announce_compilation(kernels=(sliding_mode_torque, solve_with_det))
        self.dynamics = ConstrainedDynamics(model)
        self.last: dict = {}
        self._q_guess: np.ndarray | None = None
        self._plant = None

    def attach(self, plant_mech) -> None:
        """Check the controller can read ``plant_mech``'s measurements (see the module
        docstring); called by :func:`run_mechanism_loop` before it starts."""
        if plant_mech.actuated_joints != self.model.actuated_joints:
            raise InvalidInputError(
                f"the plant's motors {list(plant_mech.actuated_joints)} differ from the "
                f"controller model's {list(self.model.actuated_joints)}")
        if self.measure == "state":
            _check_same_kinematics(plant_mech, self.model)
        if self.measure == "task" and (plant_mech.task is None
                                       or plant_mech.task.names != self.model.task.names):
            raise InvalidInputError(
                f"measure='task' reads the plant's task as the controller's; the plant's is "
                f"{None if plant_mech.task is None else list(plant_mech.task.names)}, the "
                f"model's {list(self.model.task.names)}")
        self._plant = plant_mech
        self._q_guess = None
        self.last = {}

    def configuration(self, q: np.ndarray, v: np.ndarray, measured=None
                      ) -> tuple[np.ndarray, np.ndarray]:
        """The measured state in the controller's model (module docstring); ``measured``:
        the task coordinates and rates measured (measure="task"; default the plant's own)."""
        if self.measure == "state":
            return q, v
        model, plant = self.model, self._plant if self._plant is not None else self.model
        guess = self._q_guess if self._q_guess is not None else model.q_reference
        if self.measure == "task":
            x, xd = measured if measured is not None else (
                plant.task_coordinates(q), plant._task_jacobian(q) @ v)
            qc = model.inverse_kinematics(x, guess, return_configuration=True)[1]
            self._q_guess = qc
            return qc, model.velocity_from_task(qc, xd)
        qc = model.assemble(plant._motors_of(q), guess)
        self._q_guess = qc
        return qc, model.velocity_from_motors(qc, v[plant.actuated_v])

    def torque(self, t, q, v, desired) -> np.ndarray:
        raise NotImplementedError

    def __call__(self, t: float, q: np.ndarray, v: np.ndarray, desired,
                 measured=None) -> np.ndarray:
        qc, vc = self.configuration(q, v, measured)
        tau = self.torque(t, qc, vc, desired)
        if not math.isfinite(float(tau @ tau)):
            raise SimulationError(f"{self.name}: non-finite torque at t = {t:.4f} s", t,
                                  "divergence")
        return tau

    def _solve(self, g: np.ndarray, rhs: np.ndarray, t: float) -> np.ndarray:
        """``G tau = rhs``; a singular (or sign-flipped: a singularity crossed between
        samples) ``G = M_bar^-1 B_bar`` raises SingularConfigurationError."""
        try:
            tau, det = solve_with_det(g, rhs)
        except np.linalg.LinAlgError:
            raise self._singular(t) from None
        self._check_sign(det, t)
        return tau

    def _singular(self, t: float) -> SingularConfigurationError:
        return SingularConfigurationError(
            f"{self.name}: B_bar is singular at t = {t:.4f} s (parallel singularity)", 0.0)

    def _check_sign(self, det: float, t: float) -> None:
        last = self.last
        sign = math.copysign(1.0, det)
        prev = last.get("det_sign", sign)
        last["det_sign"] = sign
        if sign != prev:
            raise SingularConfigurationError(
                f"{self.name}: det B_bar changed sign before t = {t:.4f} s: the mechanism "
                "crossed a parallel singularity between samples", float(det))


class _TaskSpace(MechanismController):
    def _affine(self, q, v):
        return self.dynamics.task_affine(q, v)


class TaskSlidingMode(_TaskSpace):
    """The paper's sliding-mode law (eqs. 15-22) on the model's task-space dynamics.

    Args:
        model: the controller's Mechanism.
        lam, k: ``Lambda`` (1/s) and ``K`` (task units/s^2), scalars or one per coordinate.
        phi: boundary layer (a scalar or one per coordinate), ``switching``: "sat" (default),
            "sign" or "tanh".
    Defaults are the paper's: Lambda = 10, K = 100, Phi = 0.5.
    """

    name = "smc"
    SWITCHING = ("sat", "sign", "tanh")

    def __init__(self, model, lam=10.0, k=100.0, phi=0.5, switching: str = "sat",
                 measure: str = "state", torque_limit=None):
        super().__init__(model, measure, torque_limit)
        if switching not in self.SWITCHING:
            raise InvalidInputError(f"unknown switching {switching!r}; valid are "
                                    f"{list(self.SWITCHING)}")
        self.lam = _gain(lam, self.n, "lam")
        self.k = _gain(k, self.n, "k")
        self.phi = _gain(phi, self.n, "phi")
        self.switching = switching

    def equivalent_pd(self) -> tuple[np.ndarray, np.ndarray]:
        """``(Kp, Kd) = (K Lambda / Phi, Lambda + K / Phi)``: the law inside the layer."""
        return self.k * self.lam / self.phi, self.lam + self.k / self.phi

    def torque(self, t, q, v, desired):
        x_des, xd_des, xdd_des = desired
        x, xd, xdd0, g = self._affine(q, v)
        s = np.empty(self.n)
        try:  # eqs. (15)-(22): the paper machine's compiled kernel, on this model's task
            tau, det = sliding_mode_torque(x, xd, x_des, xd_des, xdd_des, xdd0, g, self.lam,
                                           self.k, self.phi, SWITCH_MODES[self.switching], s)
        except np.linalg.LinAlgError:
            raise self._singular(t) from None
        self.last["S"] = s
        self._check_sign(det, t)
        return tau


class TaskComputedTorque(_TaskSpace):
    """Task-space computed torque: ``tau = B_bar^-1 [M_bar (x_ddot_des - Kd e_dot - Kp e)
    + h_bar]``; defaults matched to the SMC's boundary-layer PD (Kp = 2000, Kd = 210)."""

    name = "ctc"

    def __init__(self, model, kp=2000.0, kd=210.0, measure: str = "state", torque_limit=None):
        super().__init__(model, measure, torque_limit)
        self.kp = _gain(kp, self.n, "kp")
        self.kd = _gain(kd, self.n, "kd")

    def torque(self, t, q, v, desired):
        x_des, xd_des, xdd_des = desired
        x, xd, xdd0, g = self._affine(q, v)
        a_cmd = xdd_des - self.kd * (xd - xd_des) - self.kp * (x - x_des)
        return self._solve(g, a_cmd - xdd0, t)


class _BlendedTaskSpace(BlendedTaskLaw, _TaskSpace):
    """A task-space law on the blended reference (:class:`~hexarot.control.reference_blend.
    BlendedTaskLaw`: subclasses name ``gains_type`` and ``command``, the paper machine's own),
    restarted at the first sample after :meth:`attach`."""

    def __init__(self, model, gains=None, measure: str = "state", torque_limit=None):
        super().__init__(model, measure, torque_limit)
        self.start_law(gains, self.n)

    def attach(self, plant_mech) -> None:
        super().attach(plant_mech)
        self.reset_tracking()

    def desired(self, m: Measurement):
        return m.desired

    def torque(self, t, q, v, desired):
        x, xd, xdd0, g = self._affine(q, v)
        a_cmd, surface = self.law_step(Measurement(t, x, xd, desired=desired))
        self.last["S"] = surface
        return self._solve(g, a_cmd - xdd0, t)


class TaskSuperTwisting(_BlendedTaskSpace):
    """The generalised super-twisting law (:mod:`hexarot.control.super_twisting`) on the
    model's task-space dynamics, tracking the blended reference.

    Args:
        model: the controller's Mechanism.
        gains: :class:`~hexarot.control.SuperTwistingGains` (default: the paper machine's).
        measure, torque_limit: as for every controller here.
    """

    name = "sta"
    gains_type = SuperTwistingGains
    command = staticmethod(super_twisting_command)


class TaskIntegralSlidingMode(_BlendedTaskSpace):
    """The integral-surface sliding-mode law (:mod:`hexarot.control.integral_sliding_mode`)
    on the model's task-space dynamics, tracking the blended reference.

    Args:
        model: the controller's Mechanism.
        gains: :class:`~hexarot.control.IntegralSlidingModeGains` (default: the paper
            machine's).
        measure, torque_limit: as for every controller here.
    """

    name = "ismc"
    gains_type = IntegralSlidingModeGains
    command = staticmethod(integral_sliding_mode_command)


class JointPD(MechanismController):
    """``tau = kp (m_des - m) + kd (m_dot_des - m_dot) (+ hold)`` per motor, ``m_des`` from
    the model's inverse kinematics of the desired task (warm-started from the previous
    sample), ``m_dot_des`` from ``velocity_from_task`` there.

    Default gains: ``kp = 2000 M_m``, ``kd = 210 M_m`` with ``M_m = J_m^T M_bar J_m`` the
    model's motor-space inertia at the reference (a matrix), so that near the reference every
    motor error follows ``e_ddot + 210 e_dot + 2000 e = 0``, the SMC's boundary-layer PD,
    whatever the coupling between motors (gains on the diagonal of ``M_m`` alone are unstable
    where it is far from diagonal: 10x and 2400x between its largest diagonal entry and its
    smallest eigenvalue on the maker and asymmetric 6-RUS). Given ``kp``/``kd`` are one per
    motor (or a scalar). ``gravity_compensation``: add the motor torques that hold the
    reference configuration at rest.
    """

    name = "pd"

    def __init__(self, model, kp=None, kd=None, gravity_compensation: bool = False,
                 measure: str = "state", torque_limit=None):
        super().__init__(model, measure, torque_limit)
        na = model.n_actuators
        if kp is None or kd is None:
            q0 = model.q_reference
            ts = model.task_space_dynamics(q0, np.zeros(model.model.nv))
            jm = model.actuator_task_jacobian(q0)
            inertia = jm.T @ ts.M_bar @ jm
            inertia = 0.5 * (inertia + inertia.T)
        #: (n, n): given per-motor gains on the diagonal, or the default, the motor-space
        #: inertia times a gain (either may be given without the other)
        self.kp = 2000.0 * inertia if kp is None else np.diag(_gain(kp, na, "kp", "motor"))
        self.kd = 210.0 * inertia if kd is None else np.diag(_gain(kd, na, "kd", "motor"))
        self.hold = (model.inverse_dynamics(model.q_reference, np.zeros(model.model.nv),
                                            np.zeros(model.task.size)).tau
                     if gravity_compensation else np.zeros(na))
        self._ik_guess: np.ndarray | None = None

    def attach(self, plant_mech) -> None:
        super().attach(plant_mech)
        self._ik_guess = None

    def torque(self, t, q, v, desired):
        model = self.model
        x_des, xd_des, _ = desired
        guess = self._ik_guess if self._ik_guess is not None else q
        m_des, q_des = model.inverse_kinematics(x_des, guess, return_configuration=True)
        self._ik_guess = q_des
        md_des = model.velocity_from_task(q_des, xd_des)[model.actuated_v]
        act = model.actuated_v
        e, ed = m_des - model._motors_of(q), md_des - v[act]
        return self.kp @ e + self.kd @ ed + self.hold
