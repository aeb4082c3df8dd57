"""The plant: the closed chain integrated in time, with the loops kept closed.

The state is the full tree state ``(q, v)`` in Pinocchio's order; accelerations come from
Pinocchio's ``constraintDynamics`` with the six 3-D closures (:class:`ConstrainedSolver`).
Two fixed-step integrators:

* ``"heun"`` (default): Heun's second-order Runge-Kutta, two dynamics calls per step (the
  first is shared with a controller on the same model); the state is projected back onto the
  closure (one Newton step on the leg joints, then the velocity onto ``J v = 0``) every
  ``project_every`` steps (default 10), or earlier when Heun's own error estimate
  ``dt^2 |a1 - a| / 6`` has added up to ``drift_bound``. Its errors under a 1 kHz
  zero-order hold are within ~10 % of RK4's.
* ``"rk4"``: classical Runge-Kutta, projected every 10 steps. The reference for accuracy
  claims.

A one-call scheme (semi-implicit Euler) was tried and dropped: with the torque held over the
step it reproduces exactly the acceleration the controller asked for, so it cannot show the
zero-order-hold error, its own first-order error is 20x larger at 1 ms, and its closure drifts
by up to 3e-5 m per step on the step study.

The plant can be any :class:`~hexarot.robot.Hexarot`, e.g. ``hexarot.load(platform_mass=60)``
under a controller built on the nominal 6 kg model.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from .dynamics import ConstrainedSolver
from .errors import InvalidInputError, SimulationError
from .model import _check_vector, as_slice

__all__ = ["Plant", "SimulationResult", "simulate", "INTEGRATORS"]

INTEGRATORS = ("heun", "rk4")
_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


class Plant:
    """A simulated manipulator. ``step(tau)`` advances it by ``dt`` under a held torque.

    Args:
        robot: the :class:`~hexarot.robot.Hexarot` to simulate (its own masses and lengths).
        dt: step, s.
        integrator: ``"heun"`` (default) or ``"rk4"`` (see the module docstring).
        project_every: steps between projections onto the closure (0: never; default 10).
        damping: viscous friction on every joint, N m s/rad (0 = none).
        max_residual: closure residual (m) beyond which the run is declared diverged.
    """

    def __init__(self, robot, dt: float = 1e-3, integrator: str = "heun", damping: float = 0.0,
                 max_residual: float = 1e-3, project_every: int | None = None):
        if integrator not in INTEGRATORS:
            raise InvalidInputError(f"unknown integrator {integrator!r}; available are "
                                    f"{list(INTEGRATORS)}")
        if not (np.isfinite(dt) and dt > 0):
            raise InvalidInputError(f"dt must be a positive number of seconds, got {dt!r}")
        self.robot = robot
        self.dt = float(dt)
        self.integrator = integrator
        self.damping = float(damping)
        self.max_residual = float(max_residual)
        # every integrator projects onto the closure instead of Baumgarte stabilisation (which
        # with RK4 made the closure worse, not better, on the violent step)
        self.solver = ConstrainedSolver(robot.closed_loop)
        #: largest closure residual (m) met just before a projection since the last read
        self._unprojected_residual = 0.0
        default_every = 10
        self.project_every = default_every if project_every is None else int(project_every)
        #: estimated joint drift (rad or m) that triggers an early projection (heun)
        self.drift_bound = 5e-7
        self._drift = 0.0
        self._steps = 0
        self.model, self.data = self.solver.model, self.solver.data
        self.actuated = robot.closed_loop.actuated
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
        # leg i's joints (motor, beta, gamma) in Pinocchio's v, and J_d's 3x3 block per leg
        self._leg_idx = np.concatenate([p2p[[6 + i, 12 + i, 18 + i]] for i in range(6)])
        self._block_rows = np.repeat(np.arange(18), 3)
        self._block_cols = np.concatenate([np.tile(self._leg_idx[3 * i: 3 * i + 3], 3)
                                           for i in range(6)])

    # ---- state -----------------------------------------------------------------------
    def reset(self, pose: np.ndarray, pose_rate: np.ndarray | None = None, time: float = 0.0):
        """Start at ``pose`` (IK) moving at ``pose_rate`` (eq. 5), exactly closed."""
        pose_rate = np.zeros(6) if pose_rate is None else pose_rate
        q = self.robot.configuration(pose)
        qdot = self.robot.kinematics.full_rate(q, _check_vector(pose_rate, 6, "pose_rate"))
        self.q = self.robot.to_pinocchio(q)
        self.v = self.robot.to_pinocchio(qdot)
        self.time = float(time)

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
        return self._residuals_from_data()

    def worst_residual(self, current: np.ndarray | None = None) -> float:
        """Largest closure residual (m): now (``current`` if the caller has it), or just
        before any projection since the last call (so projections cannot hide the drift they
        remove)."""
        now = self.closure_residuals() if current is None else current
        worst = max(float(now.max()), self._unprojected_residual)
        self._unprojected_residual = 0.0
        return worst

    def _residuals_from_data(self) -> np.ndarray:
        out = np.empty(6)
        for i, cm in enumerate(self.solver.cms):
            p1 = self.data.oMi[cm.joint1_id].act(cm.joint1_placement.translation)
            p2 = self.data.oMi[cm.joint2_id].act(cm.joint2_placement.translation)
            out[i] = np.linalg.norm(p1 - p2)
        return out

    # ---- dynamics ----------------------------------------------------------------------
    def acceleration(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray,
                     t: float | None = None) -> np.ndarray:
        """Joint accelerations (Pinocchio order) at ``(q, v)`` under motor torques ``tau``."""
        if not self.damping and self.external_wrench is None:
            return self.solver.acceleration(q, v, tau)
        full = -self.damping * v
        full[self.actuated] += tau
        if self.external_wrench is not None:
            w = _check_vector(self.external_wrench(self.time if t is None else t), 6, "wrench")
            jac = pin.computeFrameJacobian(self.model, self.data, q, self._platform_frame, _LWA)
            full += jac.T @ w
        return pin.constraintDynamics(self.model, self.data, q, v, full, self.solver.cms,
                                      self.solver.cds, self.solver.prox)

    def step(self, tau, acceleration: np.ndarray | None = None) -> None:
        """Advance by ``dt``.

        ``tau`` is either the six motor torques (N m), held over the step, or a callable
        ``tau(t, q, v)`` evaluated at every integrator stage (continuous control).
        ``acceleration`` may pass the accelerations at the current state if the caller has
        them already (a controller using the same model), saving one dynamics call.
        """
        dt, q, v, t = self.dt, self.q, self.v, self.time
        if not callable(tau):
            tau = _check_vector(tau, 6, "tau")
        if callable(tau):
            def f(tt, qq, vv):
                return self.acceleration(qq, vv, tau(tt, qq, vv), tt)
        else:
            def f(tt, qq, vv):
                return self.acceleration(qq, vv, tau, tt)

        if self.integrator == "heun":
            a = f(t, q, v) if acceleration is None else acceleration
            q1, v1 = q + dt * v, v + dt * a
            a1 = f(t + dt, q1, v1)
            q = q + (0.5 * dt) * (v + v1)
            v = v + (0.5 * dt) * (a + a1)
            # Heun's local position error is dt^3 a_dot / 6 ~ dt^2 |a1 - a| / 6 per joint:
            # project early when it has added up to the drift bound (violent motions)
            self._drift += dt * dt / 6.0 * float(np.abs(a1 - a).max())
        else:
            k1v = f(t, q, v) if acceleration is None else acceleration
            k1q = v
            k2q = v + 0.5 * dt * k1v
            k2v = f(t + 0.5 * dt, q + 0.5 * dt * k1q, k2q)
            k3q = v + 0.5 * dt * k2v
            k3v = f(t + 0.5 * dt, q + 0.5 * dt * k2q, k3q)
            k4q = v + dt * k3v
            k4v = f(t + dt, q + dt * k3q, k4q)
            q = q + dt / 6.0 * (k1q + 2 * k2q + 2 * k3q + k4q)
            v = v + dt / 6.0 * (k1v + 2 * k2v + 2 * k3v + k4v)
        self._steps += 1
        if self.project_every and (self._steps % self.project_every == 0
                                   or self._drift > self.drift_bound):
            q, v = self._project(q, v)
            self._drift = 0.0
        self.q, self.v = q, v
        self.time = t + dt

    def _project(self, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """One Newton step onto F(q) = 0 moving only the leg joints, then v onto J v = 0.

        Uses Pinocchio's constraint Jacobian (rows in each closure's leg-side frame) and the
        matching residual ``-c1Mc2.translation``; ``J_d`` is block diagonal (3x3 per leg), so
        both corrections are one batched solve each.
        """
        m, d, cms, cds = self.model, self.data, self.solver.cms, self.solver.cds
        pin.computeJointJacobians(m, d, q)
        for cm, cd in zip(cms, cds, strict=True):
            cm.calc(m, d, cd)
        jac = pin.getConstraintsJacobian(m, d, cms, cds)
        res = np.concatenate([-cd.c1Mc2.translation for cd in cds]).reshape(6, 3, 1)
        self._unprojected_residual = max(self._unprojected_residual,
                                         float(np.sqrt((res**2).sum(axis=1)).max()))
        blocks = jac[self._block_rows, self._block_cols].reshape(6, 3, 3)
        # both corrections in one batched solve (J at the unprojected q serves the velocity
        # too: the difference is second order and the next projection removes it)
        both = np.linalg.solve(blocks, np.concatenate([res, (jac @ v).reshape(6, 3, 1)], axis=2))
        q = q.copy()
        q[self._leg_idx] -= both[:, :, 0].ravel()
        v = v.copy()
        v[self._leg_idx] -= both[:, :, 1].ravel()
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


def _check_legs(plant: Plant) -> np.ndarray:
    """Raise SimulationError if a leg is out of reach or the state is not finite; return the
    closure residual per leg (m)."""
    if not (np.all(np.isfinite(plant.q)) and np.all(np.isfinite(plant.v))):
        raise SimulationError(f"simulation diverged (non-finite state) at t = {plant.time:.4f} s",
                              plant.time, "divergence")
    res = plant.closure_residuals()
    worst = int(np.argmax(res))
    if res[worst] > plant.max_residual:
        raise SimulationError(
            f"loop closure of leg {worst + 1} broke at t = {plant.time:.4f} s (residual "
            f"{res[worst]:.3g} m > {plant.max_residual:g} m): the platform has left the "
            "workspace or crossed a singularity", plant.time, "closure")
    from .leg_kinematics import solve_legs  # reach ratio from the pose

    ratio = solve_legs(plant.robot.geometry, plant.pose).reach_ratio[0]
    leg = int(np.argmax(ratio))
    if ratio[leg] > 1.0 - 1e-4:
        raise SimulationError(
            f"leg {leg + 1} reached its reach limit at t = {plant.time:.4f} s (reach ratio "
            f"{ratio[leg]:.5f}): the platform left the workspace", plant.time, "workspace")
    return res


def simulate(
    robot,
    pose0: np.ndarray,
    torque_law: TorqueLaw,
    duration: float,
    pose_rate0: np.ndarray | None = None,
    dt: float = 1e-3,
    integrator: str = "heun",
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
                res[k] = plant.worst_residual(_check_legs(plant))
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

