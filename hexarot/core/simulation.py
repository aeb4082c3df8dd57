"""Time integration of any :class:`~hexarot.core.mechanism.Mechanism` with its loops kept closed.

The state is the tree state ``(q, v)`` in Pinocchio's order; accelerations come from
Pinocchio's ``constraintDynamics`` with the mechanism's closures and no Baumgarte terms
(:class:`~hexarot.core.fast.ConstrainedDynamics`), so ``J a + J_dot v = 0`` exactly and the
closure drifts only by the integration error. The drift is removed by projection (Baumgarte
with RK4 made the closure worse on the paper machine's violent step; NOTES): every
``project_every`` steps, and early when the integrator's own error estimate has added up to
``drift_bound``, ``q`` takes minimum-norm damped Newton steps onto ``residual(q) = 0`` over the
passive joints (the motors held; over all joints only if the passive ones cannot close the
loops there), then ``v`` is projected onto ``J v = 0`` the same way. Under ``"ab2"``, on a
mechanism whose task is read off its joints (``task.joints``), the projection holds the task
instead (the legs, motors included, close onto the platform where the step left it) and
projects ``v`` with the Jacobian of its first Newton step, and the step goes on with the
``(a0, G)`` of the state before the projection: the paper machine's plant, whose runs the
report gives, which this reproduces to ~1e-13 m on its studies (tests/test_one_engine.py).
The residual met before each projection is kept (:meth:`MechanismPlant.closure_check`):
projections cannot hide the drift they remove.

Integrators (fixed step, motor torques held over the step: a zero-order hold):

* ``"rk4"``: classical Runge-Kutta, four dynamics calls. The reference.
* ``"heun"``: second-order Runge-Kutta, two calls.
* ``"ab2"``: the affine Adams-Bashforth scheme of :mod:`hexarot.simulation`: one call and one
  back-solve per step; the acceleration over the step is extrapolated from the current one
  and the one the same held torque gives at the previous state (``a0_prev + G_prev tau``).
  The first step after a reset is a Heun step.

Joints whose configuration is not a vector (a floating joint's quaternion, a spherical joint,
a continuous joint's (cos, sin); ``nq != nv``) are integrated on their manifold: each stage is
``integrate(q0, xi)`` with ``xi`` in the tangent space at ``q0`` and
``xi_dot = dIntegrate_dv(q0, xi)^-1 v`` (Runge-Kutta-Munthe-Kaas), so RK4 stays fourth order.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from functools import partial

import numpy as np
import pinocchio as pin

from ..errors import InvalidInputError, SimulationError
from .fast import ConstrainedDynamics
from .integrators import ab2_update

__all__ = ["INTEGRATORS", "PROJECTIONS", "MechanismPlant", "MechanismSimulation",
           "simulate_mechanism"]

INTEGRATORS = ("rk4", "heun", "ab2")
#: what a projection holds (MechanismPlant's ``projection``)
PROJECTIONS = ("motors", "task")


class MechanismPlant:
    """A simulated mechanism; ``step(tau)`` advances it by ``dt`` under held motor torques.

    Args:
        mech: the Mechanism simulated (its own masses: it may differ from a controller's).
        dt: step, s.
        integrator: "rk4" (default), "heun" or "ab2" (module docstring).
        damping: viscous friction ``-damping * v`` (N m s/rad or N s/m): one value for every
            joint, or one per velocity entry (nv; e.g. on the motors only).
        project_every: steps between projections onto the closure (0: never).
        projection: what a projection holds (module docstring): "motors" (the passive joints
            close the loops) or "task" (the task's joints held, the legs and motors close onto
            them; the step's first stage taken at the state before the projection; rk4 then
            projects early on no drift estimate: the paper machine's plant). Default "task"
            under ab2 for a task read off its joints, else "motors".
        max_residual: closure residual (the largest gap of a closure, m) beyond which the
            loops count as broken (SimulationError, cause "closure").
        drift_bound: estimated joint drift (rad or m) that triggers an early projection
            (the estimate ``dt^2 |a_end - a_start| / 6`` per step; rk4 too, conservatively).

    Set the state with :meth:`reset`. Not thread-safe (it owns Pinocchio Datas).
    """

    #: closure residual (inf-norm) a projection aims at
    projection_tolerance: float = 1e-12

    def __init__(self, mech, dt: float = 1e-3, integrator: str = "rk4", damping: float = 0.0,
                 project_every: int = 20, max_residual: float = 1e-3,
                 drift_bound: float = 7e-7, projection: str | None = None):
        if integrator not in INTEGRATORS:
            raise InvalidInputError(f"unknown integrator {integrator!r}; available are "
                                    f"{list(INTEGRATORS)}")
        if not (math.isfinite(dt) and dt > 0):
            raise InvalidInputError(f"dt must be a positive number of seconds, got {dt!r}")
        d = np.asarray(damping, dtype=float)
        if d.shape not in ((), (mech.model.nv,)) or not np.all(np.isfinite(d) & (d >= 0)):
            raise InvalidInputError(f"damping must be >= 0, one value or one per velocity "
                                    f"entry ({mech.model.nv}), got {damping!r}")
        if int(project_every) < 0:
            raise InvalidInputError(f"project_every must be >= 0 steps, got {project_every!r}")
        self.mech = mech
        self.model = mech.model
        self.dt = float(dt)
        self.integrator = integrator
        self.damping = float(d) if d.ndim == 0 else d.copy()
        self._damped = bool(np.any(d))
        self.project_every = int(project_every)
        self.max_residual = float(max_residual)
        self.drift_bound = float(drift_bound)
        self.dynamics = ConstrainedDynamics(mech)
        self._act = np.asarray(mech.actuated_v, dtype=int)
        # what a projection holds: under ab2 with a task read off its joints, the task (the
        # legs, motors included, close onto the platform where the step left it, and v is
        # projected with the Jacobian of the first Newton step: the paper machine's plant,
        # whose numbers the report gives, reproduced to ~1e-13); else the motors (the
        # passive joints move, v with the Jacobian at the projected q: rk4's accuracy)
        if projection not in (None, *PROJECTIONS):
            raise InvalidInputError(f"unknown projection {projection!r}; valid are "
                                    f"{list(PROJECTIONS)}")
        if projection == "task" and mech._task_v is None:
            raise InvalidInputError(f"projection='task' holds the task's joints; the task of "
                                    f"{mech.name!r} names none (task.joints)")
        if projection is None:
            projection = "task" if integrator == "ab2" and mech._task_v is not None else "motors"
        self.projection = projection
        self.holds_task = projection == "task"
        held = mech._task_v if self.holds_task else self._act
        self._passive = np.setdiff1d(np.arange(self.model.nv), held)
        self._manifold = self.model.nq != self.model.nv
        self._zero_q = np.zeros(self.model.nv)  # (ab2's increment on a manifold: 0 + xi)
        self.n_actuators = mech.n_actuators
        self._tau_shape = (mech.n_actuators,)
        self.q = mech.q_reference.copy()
        self.v = np.zeros(self.model.nv)
        self.time = 0.0
        self.projections = 0
        self._reset_counters()

    def _reset_counters(self) -> None:
        self._steps = 0
        self._drift = 0.0
        self._unprojected: float | None = None
        self._history: tuple[np.ndarray, np.ndarray] | None = None
        self._history_state: tuple[np.ndarray, np.ndarray] | None = None

    # ---- state ----------------------------------------------------------------------------
    def reset(self, q, v=None, time: float = 0.0) -> None:
        """Start at ``(q, v)`` (v default zero), projected onto the closure manifold (an
        assembled q and a v from velocity_from_motors/velocity_from_task are kept as they
        are, to round-off). A q whose loops are open by more than ``max_residual`` is refused
        (InvalidInputError): assemble it first."""
        mech = self.mech
        q = mech._q(q).copy()
        v = np.zeros(self.model.nv) if v is None else mech._v(v).copy()
        if self._manifold:
            q = pin.normalize(self.model, q)
        gap = mech._largest_gap(q)
        if not gap <= self.max_residual:
            raise InvalidInputError(
                f"q0 does not close the loops of {mech.name!r} (residual {gap:.3g} > "
                f"{self.max_residual:g}): assemble it first (Mechanism.assemble or "
                "inverse_kinematics(..., return_configuration=True))")
        self.time = float(time)
        self.q, self.v = self._project(q, v)
        self.projections = 0
        self._reset_counters()

    @property
    def motors(self) -> np.ndarray:
        return self.mech._motors_of(self.q)

    @property
    def motor_rates(self) -> np.ndarray:
        return self.v[self._act].copy()

    def task(self) -> np.ndarray:
        """The task coordinates at the current state."""
        return self.mech.task_coordinates(self.q)

    def energy(self) -> tuple[float, float]:
        """``(kinetic, potential)`` (J) of the current state."""
        return self.mech.energy(self.q, self.v)

    def closure_residual(self) -> float:
        """Closure residual at the current state: the largest gap of a closure (m; see
        :meth:`Mechanism._closure_gaps`)."""
        return self.mech._largest_gap(self.q)

    def closure_check(self) -> float:
        """Largest closure residual since the last call: met just before each projection
        made since, or the current one if there was none."""
        out = self._unprojected
        self._unprojected = None
        return self.closure_residual() if out is None else out

    # ---- dynamics -------------------------------------------------------------------------
    def _forces(self, v: np.ndarray) -> np.ndarray | None:
        return -self.damping * v if self._damped else None

    def acceleration(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """Joint accelerations (nv) at ``(q, v)`` under motor torques ``tau``, friction
        included."""
        return self.dynamics.acceleration(q, v, tau, self._forces(v))

    def affine(self, q=None, v=None) -> tuple[np.ndarray, np.ndarray]:
        """``(a0, G)``: ``a = a0 + G tau`` at ``(q, v)`` (default the current state)."""
        q = self.q if q is None else q
        v = self.v if v is None else v
        return self.dynamics.affine(q, v, self._forces(v))

    def _tangent_rate(self, q0: np.ndarray, xi: np.ndarray, v: np.ndarray) -> np.ndarray:
        """``xi_dot`` with ``d/dt integrate(q0, xi) = v`` (the tangent chart at q0)."""
        if not self._manifold:
            return v
        jac = pin.dIntegrate(self.model, q0, xi, pin.ArgumentPosition.ARG1)
        return np.linalg.solve(jac, v)

    def _at(self, q0: np.ndarray, xi: np.ndarray) -> np.ndarray:
        return pin.integrate(self.model, q0, xi) if self._manifold else q0 + xi

    def step(self, tau, affine: tuple[np.ndarray, np.ndarray] | None = None) -> None:
        """Advance by ``dt`` under the motor torques ``tau`` (held), or a callable
        ``tau(t, q, v)`` evaluated at every stage (continuous control; not with "ab2").
        ``affine`` may pass this plant's own :meth:`affine` at the current state (ab2)."""
        dt, q, v, t = self.dt, self.q, self.v, self.time
        if callable(tau):
            if self.integrator == "ab2":
                raise InvalidInputError("the ab2 integrator needs a held torque, not a torque "
                                        "law; use rk4 or heun")
            law = tau

            def f(tt, qq, vv):
                return self.acceleration(qq, vv, self.mech._tau(law(tt, qq, vv)))
        else:
            # (a float array of the right size is taken as it is: a non-finite entry makes
            # the new state non-finite, which is refused below)
            if not (type(tau) is np.ndarray and tau.dtype == np.float64
                    and tau.shape == self._tau_shape):
                tau = self.mech._tau(tau)
            f = partial(self._held, tau)
        self._steps += 1
        # ab2's history belongs to the state this plant last stepped to (not one assigned)
        hs = self._history_state
        fresh = hs is not None and hs[0] is q and hs[1] is v
        if self.integrator == "ab2":  # (a0, G) at the state reached, before any projection
            ag = self.affine(q, v) if affine is None else affine
        elif self.holds_task:  # (the first stage at the state reached, as ab2's (a0, G))
            a_first = f(t, q, v)
        if self.project_every and (self._steps % self.project_every == 0
                                   or self._drift > self.drift_bound):
            # the step goes on from the projected state with the (a0, G) of the state before
            # it: the projection moves q by the drift (<~1e-7), the accelerations by as
            # little relative, and the next step's are exact again (one call saved)
            q, v = self._project(q, v)
            self._drift = 0.0
        if self.integrator == "ab2":
            hist = self._history if fresh else None
            if hist is not None:  # (the compiled step; on a manifold its increment xi)
                q_new, v_new, d_max = ab2_update(self._zero_q if self._manifold else q, v,
                                                 ag[0], ag[1], hist[0], hist[1], tau, dt)
                if d_max != d_max:  # (NaN: the new state is not finite)
                    self._diverged(t + dt)
                if self._manifold:
                    q_new = pin.integrate(self.model, q, q_new)
                self._drift += dt * dt / 6.0 * d_max
                self.q, self.v, self.time = q_new, v_new, t + dt
                self._history, self._history_state = ag, (q_new, v_new)
                return
            q_new, v_new = self._heun(f, t, q, v, ag[0] + ag[1] @ tau)  # (the first step)
            self._history = ag
        elif self.integrator == "heun":
            q_new, v_new = self._heun(f, t, q, v, a_first if self.holds_task else f(t, q, v))
        else:
            q_new, v_new = self._rk4(f, t, q, v, a_first if self.holds_task else None)
        if not (math.isfinite(float(q_new @ q_new)) and math.isfinite(float(v_new @ v_new))):
            self._diverged(t + dt)
        self.q, self.v, self.time = q_new, v_new, t + dt
        self._history_state = (q_new, v_new)

    def _held(self, tau, tt, qq, vv):
        return self.acceleration(qq, vv, tau)

    @staticmethod
    def _diverged(t: float):
        raise SimulationError(f"simulation diverged (non-finite state) at t = {t:.4f} s", t,
                              "divergence")

    def _heun(self, f, t, q, v, a):
        dt = self.dt
        xi1 = dt * v
        v1 = v + dt * a
        q1 = self._at(q, xi1)
        a1 = f(t + dt, q1, v1)
        xi = 0.5 * dt * (v + self._tangent_rate(q, xi1, v1))
        self._drift += dt * dt / 6.0 * float(np.abs(a1 - a).max())
        return self._at(q, xi), v + (0.5 * dt) * (a + a1)

    def _rk4(self, f, t, q, v, a=None):
        dt, h = self.dt, 0.5 * self.dt
        k1q, k1v = v, f(t, q, v) if a is None else a
        v2 = v + h * k1v
        xi2 = h * k1q
        k2q, k2v = self._tangent_rate(q, xi2, v2), f(t + h, self._at(q, xi2), v2)
        v3 = v + h * k2v
        xi3 = h * k2q
        k3q, k3v = self._tangent_rate(q, xi3, v3), f(t + h, self._at(q, xi3), v3)
        v4 = v + dt * k3v
        xi4 = dt * k3q
        k4q, k4v = self._tangent_rate(q, xi4, v4), f(t + dt, self._at(q, xi4), v4)
        if not self.holds_task:  # (the paper's plant projects rk4 on schedule only)
            self._drift += dt * dt / 6.0 * float(np.abs(k4v - k1v).max())
        xi = (dt / 6.0) * (k1q + 2.0 * k2q + 2.0 * k3q + k4q)
        return self._at(q, xi), v + (dt / 6.0) * (k1v + 2.0 * k2v + 2.0 * k3v + k4v)

    # ---- projection -----------------------------------------------------------------------
    def _newton(self, q: np.ndarray, cols: np.ndarray, r: np.ndarray
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
        """Damped Newton steps over ``cols`` from ``q`` (residual ``r``); returns the q
        reached, its residual and the closure Jacobian at the start (None if no step)."""
        mech, dv = self.mech, np.zeros(self.model.nv)
        first = None
        # (holding the task: a first step whatever the residual, as the paper's plant takes:
        # a residual below the tolerance is not left to add up over the steps between)
        for i in range(4):
            if (i or not self.holds_task) and float(np.abs(r).max()) <= \
                    self.projection_tolerance:
                break
            full = mech._closure_jacobian(q)
            first = full if first is None else first
            dv[cols] = -mech._lm_solve(full[:, cols], r, math.sqrt(float(r @ r)))
            q_try = pin.integrate(self.model, q, dv)
            r_try = mech._closure_residual(q_try)
            if not float(r_try @ r_try) < float(r @ r):
                break
            q, r = q_try, r_try
        return q, r, first

    def _project(self, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """q onto residual = 0 (passive joints; all joints if needed), v onto J v = 0."""
        mech = self.mech
        r = mech._closure_residual(q)
        gaps = mech._closure_gaps(r)
        before = float(gaps.max(initial=0.0))
        if not math.isfinite(before):
            raise SimulationError(f"simulation diverged (non-finite state) at t = "
                                  f"{self.time:.4f} s", self.time, "divergence")
        self._unprojected = before if self._unprojected is None else max(self._unprojected,
                                                                         before)
        if before > self.max_residual:
            worst = mech.closure_names[int(np.argmax(gaps))]
            raise SimulationError(
                f"loop closure {worst} broke at t = {self.time:.4f} s (residual {before:.3g} "
                f"> {self.max_residual:g}): the mechanism left its workspace or crossed a "
                "singularity", self.time, "closure")
        cols = self._passive
        q, r, jac = self._newton(q, cols, r)
        if float(np.abs(r).max()) > 1e3 * self.projection_tolerance:
            # the passive joints cannot close the loops here: let the motors move too
            cols = np.arange(self.model.nv)
            q, r, jac = self._newton(q, cols, r)
            if float(np.abs(r).max()) > 1e3 * self.projection_tolerance:
                raise SimulationError(
                    f"the loops cannot be closed at t = {self.time:.4f} s (residual "
                    f"{float(np.abs(r).max()):.3g} after projection): a singular closure "
                    "Jacobian, the mechanism left its workspace", self.time, "workspace")
        # (holds_task: v onto J v = 0 with the Jacobian of the first Newton step: q moved by
        # the drift, <~1e-7, so the rate it leaves is second order, removed by the next one)
        jac = mech._closure_jacobian(q) if (jac is None or not self.holds_task) else jac
        jv = jac @ v
        if jv.size:
            v = v.copy()
            v[cols] -= mech._lm_solve(jac[:, cols], jv, 0.0)
        self.projections += 1
        return q, v


@dataclass(frozen=True)
class MechanismSimulation:
    """Time series of one run of :func:`simulate_mechanism`.

    Attributes:
        t: (N,) s. q: (N, nq), v: (N, nv), columns named by ``q_names`` / ``v_names``.
        tau: (N, n_actuators), columns ``motor_names``; the torque held from t[k] to t[k+1]
            (the last row is NaN).
        closure_residual: (N,) closure residual (the largest gap of a closure, m) at each
            sample, before any projection there.
        kinetic, potential: (N,) J.
        status: "ok" or the reason the run stopped; failure_time (s) or None; cause: the
            SimulationError's cause ("divergence", "closure", "workspace") or None.
    """

    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    tau: np.ndarray
    closure_residual: np.ndarray
    kinetic: np.ndarray
    potential: np.ndarray
    q_names: tuple[str, ...]
    v_names: tuple[str, ...]
    motor_names: tuple[str, ...]
    status: str = "ok"
    failure_time: float | None = None
    cause: str | None = None

    @property
    def ok(self) -> bool:
        return self.status == "ok"

    @property
    def energy(self) -> np.ndarray:
        """(N,) total mechanical energy, J."""
        return self.kinetic + self.potential

    def _column(self, names, rows, name):
        if name not in names:
            raise InvalidInputError(f"no entry {name!r}; valid names are {list(names)}")
        return rows[:, names.index(name)]

    def joint(self, name: str) -> np.ndarray:
        """The (N,) series of q's entry ``name`` (a q_names entry)."""
        return self._column(self.q_names, self.q, name)

    def rate(self, name: str) -> np.ndarray:
        """The (N,) series of v's entry ``name`` (a v_names entry)."""
        return self._column(self.v_names, self.v, name)

    def torque(self, name: str) -> np.ndarray:
        return self._column(self.motor_names, self.tau, name)


TorqueLaw = Callable[[float, np.ndarray, np.ndarray], np.ndarray]


def simulate_mechanism(mech, q0, v0=None, torque_law: TorqueLaw | None = None,
                       duration: float = 1.0, dt: float = 1e-3, integrator: str = "rk4",
                       damping: float = 0.0, raise_on_failure: bool = True,
                       **plant_options) -> MechanismSimulation:
    """Integrate ``mech`` from ``(q0, v0)`` under ``torque_law(t, q, v) -> tau`` (motor
    torques, held over each step; None: no torque) for ``duration`` s.

    A run that diverges or breaks a loop raises :class:`SimulationError` naming the time, or
    (``raise_on_failure=False``) returns the series up to there with ``status`` set.
    ``plant_options`` go to :class:`MechanismPlant` (project_every, max_residual, ...).
    """
    if not (math.isfinite(duration) and duration > 0):
        raise InvalidInputError(f"duration must be > 0 s, got {duration!r}")
    plant = MechanismPlant(mech, dt, integrator, damping, **plant_options)
    plant.reset(q0, v0)
    n = int(round(duration / dt))
    nq, nv, na = mech.model.nq, mech.model.nv, mech.n_actuators
    qs, vs = np.full((n + 1, nq), np.nan), np.full((n + 1, nv), np.nan)
    taus = np.full((n + 1, na), np.nan)
    res, kin, pot = (np.full(n + 1, np.nan) for _ in range(3))
    zero = np.zeros(na)
    status, failure, cause, last = "ok", None, None, n
    for k in range(n + 1):
        qs[k], vs[k] = plant.q, plant.v
        kin[k], pot[k] = plant.energy()
        res[k] = plant.closure_residual()
        if k == n:
            break
        try:
            tau = zero if torque_law is None else mech._tau(torque_law(plant.time, plant.q,
                                                                        plant.v))
            taus[k] = tau
            plant.step(tau)
        except SimulationError as exc:
            if raise_on_failure:
                raise
            status, failure, cause, last = str(exc), exc.time, exc.cause, k
            break
    sl = slice(0, last + 1)
    t = np.arange(n + 1) * dt
    return MechanismSimulation(t[sl], qs[sl], vs[sl], taus[sl], res[sl], kin[sl], pot[sl],
                               tuple(mech.q_names), tuple(mech.v_names),
                               tuple(mech.actuated_joints), status, failure, cause)
