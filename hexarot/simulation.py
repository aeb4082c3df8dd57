"""The plant: the closed chain integrated in time, with the loops kept closed.

The state is the full tree state ``(q, v)`` in Pinocchio's order; accelerations come from
Pinocchio's ``constraintDynamics`` with the six 3-D closures (:class:`ConstrainedSolver`).
Three fixed-step integrators, each projecting the state back onto the closure (one Newton
step on the leg joints, then the velocity onto ``J v = 0``, from the Jacobian the step's first
dynamics call left in Pinocchio's data) at the start of every ``project_every``-th step
(default 20):

* ``"ab2"`` (the default of the closed loop, :func:`hexarot.closed_loop.run_closed_loop`):
  a second-order Adams-Bashforth scheme that uses the affine structure of
  the constrained dynamics, ``a = a0(q, v) + G(q) tau``. One dynamics call per step (shared
  with a controller on the same model): the acceleration over the step is extrapolated
  linearly from the one at the current state and the one the *same held torque* gives at the
  previous state (``a0_prev + G_prev tau``), so it resolves what a zero-order hold does
  between samples, as a two-stage Runge-Kutta does. It also projects early when its own
  estimate of the jerk term ``dt^2 |a - a_prev| / 6`` has added up to ``drift_bound``. The
  first step after :meth:`Plant.reset` is a Heun step. Under continuous control (a torque
  law evaluated per step) it is the textbook AB2.
* ``"heun"``: Heun's second-order Runge-Kutta, two dynamics calls per step (the first shared),
  with the same early projection.
* ``"rk4"`` (the default of :class:`Plant` and of the open-loop :func:`simulate`):
  classical Runge-Kutta, four calls. The reference for accuracy claims.

On the paper's studies under a 1 kHz hold, ``ab2`` gives the errors of ``rk4`` to 0.03 %
(``heun``: 7 % low on the circle's orientation), with closure residuals below 1e-6 m (README,
"Simulation and integrators"). Without control it is the least accurate (its error constant
is larger: ~16x Heun's energy error on a fast passive motion); use ``rk4`` there.

A one-call scheme without the affine history (semi-implicit Euler) was tried and dropped: with
the torque held over the step it reproduces exactly the acceleration the controller asked
for, so it cannot show the zero-order-hold error, its own first-order error is 20x larger at
1 ms, and its closure drifts by up to 3e-5 m per step on the step study.

The plant can be any :class:`~hexarot.robot.Hexarot`, e.g. ``hexarot.load(platform_mass=60)``
under a controller built on the nominal 6 kg model.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from functools import partial

import numpy as np
import pinocchio as pin

from .compiled import LOOP_KERNELS, ab2_update, announce_compilation, project_closure
from .dynamics import ConstrainedSolver
from .errors import InvalidInputError, SimulationError
from .leg_kinematics import reach_ratios
from .model import _check_vector, as_slice

__all__ = ["Plant", "SimulationResult", "simulate", "INTEGRATORS"]

INTEGRATORS = ("ab2", "heun", "rk4")
_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


class Plant:
    """A simulated manipulator. ``step(tau)`` advances it by ``dt`` under a held torque.

    Args:
        robot: the :class:`~hexarot.robot.Hexarot` to simulate (its own masses and lengths).
        dt: step, s.
        integrator: ``"rk4"`` (default), ``"ab2"`` or ``"heun"`` (see the module docstring).
        project_every: steps between projections onto the closure (0: never; default 20).
        damping: viscous friction on every joint, N m s/rad (0 = none).
        max_residual: closure residual (m) beyond which the run is declared diverged.

    Set the state with :meth:`reset`, or by assigning new ``q`` / ``v`` arrays (then ``ab2``
    restarts from that state); editing them in place is not supported.
    """

    def __init__(self, robot, dt: float = 1e-3, integrator: str = "rk4", damping: float = 0.0,
                 max_residual: float = 1e-3, project_every: int | None = None):
        announce_compilation(kernels=LOOP_KERNELS)
        if integrator not in INTEGRATORS:
            raise InvalidInputError(f"unknown integrator {integrator!r}; available are "
                                    f"{list(INTEGRATORS)}")
        if not (np.isfinite(dt) and dt > 0):
            raise InvalidInputError(f"dt must be a positive number of seconds, got {dt!r}")
        self.robot = robot
        self.dt = float(dt)
        self.integrator = integrator
        self._ab2 = integrator == "ab2"
        self.damping = float(damping)
        self.max_residual = float(max_residual)
        # every integrator projects onto the closure instead of Baumgarte stabilisation (which
        # with RK4 made the closure worse, not better, on the violent step)
        self.solver = ConstrainedSolver(robot.closed_loop)
        #: (6,) largest closure residual per leg (m) met just before a projection since the
        #: last :meth:`closure_check`, None if there was no projection since
        self._unprojected: np.ndarray | None = None
        default_every = 20
        self.project_every = default_every if project_every is None else int(project_every)
        #: estimated joint drift (rad or m) that triggers an early projection (ab2, heun)
        self.drift_bound = 7e-7
        self._drift = 0.0
        self._steps = 0
        #: ab2's history: ``(a0, G)`` at the previous state (held torque) or the previous
        #: acceleration (torque law); None right after a reset
        self._history: tuple | np.ndarray | None = None
        self._history_q: np.ndarray | None = None
        self._history_v: np.ndarray | None = None
        #: the q of the last dynamics call (its Jacobian and closure data are in self.data)
        self._data_q: np.ndarray | None = None
        self.model, self.data = self.solver.model, self.solver.data
        # Python lists of the closures: indexing pinocchio's StdVec costs ~1 us per element
        self._closures = list(zip(self.solver.cms, self.solver.cds, strict=True))
        self.actuated = robot.closed_loop.actuated
        self._no_columns = np.zeros((self.model.nv, 0))  # ab2 under a torque law: no G
        self.q = np.zeros(self.model.nq)
        self.v = np.zeros(self.model.nv)
        self.time = 0.0
        #: optional ``wrench(t) -> (6,)`` force (N) and moment (N m) on the platform frame
        #: origin, world axes
        self.external_wrench: Callable[[float], np.ndarray] | None = None
        self._platform_frame = robot.closed_loop.platform_frame
        self._pose_idx = as_slice(robot.closed_loop.paper_to_pin[:6])
        self._act = as_slice(self.actuated)
        p2p = robot.closed_loop.paper_to_pin
        # leg i's joints (motor, beta, gamma) in Pinocchio's v (= q: all joints are 1-dof)
        self._leg_idx = np.concatenate([p2p[[6 + i, 12 + i, 18 + i]] for i in range(6)])

    # ---- state -----------------------------------------------------------------------
    def reset(self, pose: np.ndarray, pose_rate: np.ndarray | None = None, time: float = 0.0):
        """Start at ``pose`` (IK) moving at ``pose_rate`` (eq. 5), exactly closed."""
        pose_rate = np.zeros(6) if pose_rate is None else pose_rate
        q = self.robot.configuration(pose)
        qdot = self.robot.kinematics.full_rate(q, _check_vector(pose_rate, 6, "pose_rate"))
        self.q = self.robot.to_pinocchio(q)
        self.v = self.robot.to_pinocchio(qdot)
        self.time = float(time)
        self._history = None
        self._drift = 0.0
        self._steps = 0
        self._unprojected = None
        self._data_q = None

    @property
    def pose(self) -> np.ndarray:
        """Platform pose [X Y Z theta phi psi] (m, rad)."""
        return self.q[self._pose_idx].copy()

    @property
    def pose_rate(self) -> np.ndarray:
        return self.v[self._pose_idx].copy()

    @property
    def motor_angles(self) -> np.ndarray:
        return self.q[self._act].copy()

    @property
    def motor_rates(self) -> np.ndarray:
        return self.v[self._act].copy()

    def configuration(self) -> np.ndarray:
        """The 24 coordinates in the paper's order."""
        return self.robot.from_pinocchio(self.q)

    def velocity(self) -> np.ndarray:
        return self.robot.from_pinocchio(self.v)

    def closure_residuals(self) -> np.ndarray:
        """(6,) closure residual per leg (m) at the current state."""
        pin.forwardKinematics(self.model, self.data, self.q)
        for cm, cd in self._closures:
            cm.calc(self.model, self.data, cd)
        self._data_q = None  # (the data no longer holds a dynamics call's Jacobian)
        gaps = self._residual_vectors().reshape(6, 3)
        return np.sqrt((gaps * gaps).sum(axis=1))

    def closure_check(self) -> np.ndarray:
        """(6,) largest closure residual per leg (m) since the last call: measured just before
        each projection made since (projections cannot hide the drift they remove), or now if
        there was none."""
        if self._unprojected is None:
            return self.closure_residuals()
        out, self._unprojected = self._unprojected, None
        return out

    def _residual_vectors(self) -> np.ndarray:
        """(18,) closure gaps ``-c1Mc2.translation`` of the last ``calc``, leg-side frames, m."""
        return np.concatenate([-cd.c1Mc2.translation for _, cd in self._closures])

    # ---- dynamics ----------------------------------------------------------------------
    def _joint_forces(self, q: np.ndarray, v: np.ndarray, t: float | None) -> np.ndarray | None:
        """Generalised forces other than the motors' (friction, the external wrench), or None."""
        if not self.damping and self.external_wrench is None:
            return None
        full = -self.damping * v
        if self.external_wrench is not None:
            w = _check_vector(self.external_wrench(self.time if t is None else t), 6, "wrench")
            jac = pin.computeFrameJacobian(self.model, self.data, q, self._platform_frame, _LWA)
            full += jac.T @ w
        return full

    def acceleration(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray,
                     t: float | None = None) -> np.ndarray:
        """Joint accelerations (Pinocchio order) at ``(q, v)`` under motor torques ``tau``."""
        self._data_q = None
        a = self.solver.acceleration(q, v, tau, self._joint_forces(q, v, t))
        self._data_q = q  # (the data now hold this call's Jacobian and closure gaps)
        return a

    def affine(self, q: np.ndarray | None = None, v: np.ndarray | None = None,
               t: float | None = None) -> tuple[np.ndarray, np.ndarray]:
        """``(a0, G)``: the accelerations are ``a0 + G @ tau`` at ``(q, v)`` (default: the
        current state), friction and external wrench included in ``a0``. One dynamics call
        and a back-solve of its factorisation."""
        q = self.q if q is None else q
        v = self.v if v is None else v
        self._data_q = None
        out = self.solver.affine(q, v, self._joint_forces(q, v, t))
        self._data_q = q  # (the data now hold this call's Jacobian and closure gaps)
        return out

    def step(self, tau, affine: tuple[np.ndarray, np.ndarray] | None = None) -> None:
        """Advance by ``dt``.

        ``tau`` is either the six motor torques (N m), held over the step, or a callable
        ``tau(t, q, v)`` evaluated at every integrator stage (continuous control).
        ``affine`` may pass the result of this plant's own :meth:`affine` at the current
        state, if the caller has it already (to share it with a controller on the same
        model), saving the step's first dynamics call; ``(a0, G)`` from any other model
        (without this plant's friction or wrench) would be integrated as it is.
        """
        if callable(tau):
            law = tau

            def f(tt, qq, vv):
                return self.acceleration(qq, vv, law(tt, qq, vv), tt)

            self._advance(f, None, None)
            return
        tau = _check_vector(tau, 6, "tau")
        if tau.shape != (6,):
            raise InvalidInputError(f"tau must be 6 motor torques, got shape {tau.shape}")
        if affine is None and self.integrator == "ab2":
            affine = self.affine(self.q, self.v, self.time)
        self._advance(None, affine, tau)

    def _advance(self, f, ag, tau) -> None:
        """One step from the current state. ``f(t, q, v)`` gives accelerations (None: those
        of the held torque ``tau``); for a held torque, ``ag`` may give ``(a0, G)`` at the
        current state (then the first acceleration is ``a0 + G tau``); ``tau`` is None under
        a torque law."""
        dt, q, v, t = self.dt, self.q, self.v, self.time
        held = tau is not None
        if ag is not None:
            a = None  # a0 + G tau, formed only where needed
        else:
            f = f or partial(self._held_acceleration, tau)
            a = f(t, q, v)
        # ab2's history belongs to the state this plant last stepped to: a state assigned
        # from outside (new arrays; editing them in place is not supported) starts afresh
        hist = self._history if (q is self._history_q and v is self._history_v) else None
        self._steps += 1
        if self.project_every and (self._steps % self.project_every == 0
                                   or self._drift > self.drift_bound):
            # project the current state, from the Jacobian of the dynamics call just made at
            # it (the accelerations there are off by the projection, ~1e-7 relative)
            q, v = self._project(q, v, fresh=self._data_q is q)
            self._drift = 0.0
        if self._ab2 and hist is not None and isinstance(hist, tuple) == held:
            # the acceleration at the previous state under this step's held torque (or the
            # previous one, under a torque law), extrapolated linearly over the step
            if held:
                q, v, d_max = ab2_update(q, v, ag[0], ag[1], hist[0], hist[1], tau, dt)
            else:
                none = self._no_columns
                q, v, d_max = ab2_update(q, v, a, none, hist, none, none[0], dt)
            self._drift += dt * dt / 6.0 * d_max
        else:
            if a is None:
                a = ag[0] + ag[1] @ tau
            f = f or partial(self._held_acceleration, tau)
            if self.integrator in ("ab2", "heun"):  # (ab2 starts with a Heun step)
                q1, v1 = q + dt * v, v + dt * a
                a1 = f(t + dt, q1, v1)
                q = q + (0.5 * dt) * (v + v1)
                v = v + (0.5 * dt) * (a + a1)
                # Heun's local position error is dt^3 a_dot / 6 ~ dt^2 |a1 - a| / 6 per
                # joint: project early when it has added up to the drift bound
                self._drift += dt * dt / 6.0 * float(np.abs(a1 - a).max())
            else:
                k2q = v + 0.5 * dt * a
                k2v = f(t + 0.5 * dt, q + 0.5 * dt * v, k2q)
                k3q = v + 0.5 * dt * k2v
                k3v = f(t + 0.5 * dt, q + 0.5 * dt * k2q, k3q)
                k4q = v + dt * k3v
                k4v = f(t + dt, q + dt * k3q, k4q)
                q = q + dt / 6.0 * (v + 2 * k2q + 2 * k3q + k4q)
                v = v + dt / 6.0 * (a + 2 * k2v + 2 * k3v + k4v)
        if self._ab2:
            self._history, self._history_q, self._history_v = (ag if held else a), q, v
        self.q, self.v = q, v
        self.time = t + dt

    def _held_acceleration(self, tau, t, q, v):
        return self.acceleration(q, v, tau, t)

    def _project(self, q: np.ndarray, v: np.ndarray, fresh: bool = False
                 ) -> tuple[np.ndarray, np.ndarray]:
        """One Newton step onto F(q) = 0 moving only the leg joints, then v onto J v = 0.

        Uses Pinocchio's constraint Jacobian (rows in each closure's leg-side frame) and the
        matching residual ``-c1Mc2.translation``, both left by the dynamics call at ``q`` when
        ``fresh``; ``J_d`` is block diagonal (3x3 per leg), so both corrections are six 3x3
        solves (:func:`hexarot.compiled.project_closure`).
        """
        m, d = self.model, self.data
        if not fresh:
            pin.computeJointJacobians(m, d, q)
            for cm, cd in self._closures:
                cm.calc(m, d, cd)
        jac = pin.getConstraintsJacobian(m, d, self.solver.cms, self.solver.cds)
        if self._unprojected is None:
            self._unprojected = np.zeros(6)
        # (J at the unprojected q serves the velocity too: the difference is second order
        # and the next projection removes it)
        try:
            q, v, largest = project_closure(q, v, jac, self._residual_vectors(), self._leg_idx,
                                            self._unprojected)
        except np.linalg.LinAlgError:
            raise SimulationError(
                f"a leg's closure Jacobian is singular at t = {self.time:.4f} s (a leg at its "
                "serial singularity: the platform left the workspace)", self.time,
                "workspace") from None
        if not largest <= self.max_residual:  # measured here: report it now
            if largest != largest:
                raise SimulationError(f"simulation diverged (non-finite state) at t = "
                                      f"{self.time:.4f} s", self.time, "divergence")
            worst = int(np.argmax(self._unprojected))
            raise SimulationError(
                f"loop closure of leg {worst + 1} broke at t = {self.time:.4f} s (residual "
                f"{self._unprojected[worst]:.3g} m > {self.max_residual:g} m): the platform "
                "has left the workspace or crossed a singularity", self.time, "closure")
        return q, v


@dataclass
class SimulationResult:
    """Time series of one run (paper order for poses).

    Attributes:
        t: (N,) s. pose, pose_rate: (N, 6). motor_angles, motor_rates, tau: (N, 6).
        closure_residual: (N,) largest closure residual over the legs, m.
        status: "ok" or the reason the run stopped; failure_time in s (None if ok).
        extra: controller-specific series (e.g. desired pose, sliding surface).
    """

    t: np.ndarray
    pose: np.ndarray
    pose_rate: np.ndarray
    motor_angles: np.ndarray
    motor_rates: np.ndarray
    tau: np.ndarray
    closure_residual: np.ndarray
    status: str = "ok"
    failure_time: float | None = None
    extra: dict = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        return self.status == "ok"


TorqueLaw = Callable[[float, Plant], np.ndarray]


#: reach ratio from which a leg counts as at its limit (the platform left the workspace)
REACH_LIMIT = 1.0 - 1e-4


def _check_legs(plant: Plant, reach: bool = True) -> np.ndarray:
    """Raise SimulationError if the state is not finite, a loop broke or (``reach``) a leg is
    at its reach limit; return the closure residual per leg (m) (:meth:`Plant.closure_check`)."""
    if not (np.all(np.isfinite(plant.q)) and np.all(np.isfinite(plant.v))):
        raise SimulationError(f"simulation diverged (non-finite state) at t = {plant.time:.4f} s",
                              plant.time, "divergence")
    res = plant.closure_check()
    worst = int(np.argmax(res))
    if res[worst] > plant.max_residual:
        raise SimulationError(
            f"loop closure of leg {worst + 1} broke at t = {plant.time:.4f} s (residual "
            f"{res[worst]:.3g} m > {plant.max_residual:g} m): the platform has left the "
            "workspace or crossed a singularity", plant.time, "closure")
    if reach:
        event = reach_event(plant.robot.geometry, plant.pose[None], plant.time, 0.0)
        if event is not None:
            raise SimulationError(event[1], plant.time, "workspace")
    return res


def reach_event(geometry, poses: np.ndarray, t0: float, dt: float):
    """``(index, message)`` of the first of the ``(N, 6)`` poses (at ``t0 + index dt``) where a
    leg is at its reach limit, or None."""
    ratio = reach_ratios(geometry, poses)
    hit = np.argwhere(ratio > REACH_LIMIT)
    if hit.size == 0:
        return None
    n, leg = (int(x) for x in hit[0])
    return n, (f"leg {leg + 1} reached its reach limit at t = {t0 + n * dt:.4f} s (reach "
               f"ratio {ratio[n, leg]:.5f}): the platform left the workspace")


def simulate(
    robot,
    pose0: np.ndarray,
    torque_law: TorqueLaw,
    duration: float,
    pose_rate0: np.ndarray | None = None,
    dt: float = 1e-3,
    integrator: str = "rk4",
    damping: float = 0.0,
    check_every: int = 10,
    raise_on_failure: bool = True,
) -> SimulationResult:
    """Integrate the plant ``robot`` from ``pose0`` under ``torque_law(t, plant) -> tau``.

    The torque is held over each step (``dt``). Every ``check_every`` steps the legs are
    checked; a run that diverges, breaks a loop or leaves the workspace raises
    :class:`SimulationError` naming the time and the leg, or (``raise_on_failure=False``)
    returns the series up to there with ``status`` set to the reason.
    """
    if not (np.isfinite(duration) and duration > 0):
        raise InvalidInputError(f"duration must be > 0 s, got {duration!r}")
    if int(check_every) < 1:
        raise InvalidInputError(f"check_every must be >= 1 step, got {check_every!r}")
    plant = Plant(robot, dt, integrator, damping)
    plant.reset(pose0, pose_rate0)
    n = int(round(duration / dt))
    rec = {k: np.full((n + 1, 6), np.nan) for k in ("pose", "rate", "alpha", "alphad", "tau")}
    res = np.full(n + 1, np.nan)
    t = np.arange(n + 1) * dt
    status, failure = "ok", None
    last = n
    for k in range(n + 1):
        rec["pose"][k], rec["rate"][k] = plant.pose, plant.pose_rate
        rec["alpha"][k], rec["alphad"][k] = plant.motor_angles, plant.motor_rates
        try:
            if k % check_every == 0:
                res[k] = _check_legs(plant).max()
            if k == n:
                break
            tau = np.asarray(torque_law(plant.time, plant), dtype=float)
            rec["tau"][k] = tau
            plant.step(tau)
        except SimulationError as exc:
            if raise_on_failure:
                raise
            status, failure, last = str(exc), exc.time, k
            break
    sl = slice(0, last + 1)
    return SimulationResult(t[sl], rec["pose"][sl], rec["rate"][sl], rec["alpha"][sl],
                            rec["alphad"][sl], rec["tau"][sl], res[sl], status, failure)

