"""The closed loop on any :class:`~hexarot.core.mechanism.Mechanism`: a controller (its own
model) drives a :class:`~hexarot.core.simulation.MechanismPlant` with a zero-order hold.

The run is recorded the same way as the paper machine's (:mod:`hexarot.run_data`): blocks of
samples (:class:`~hexarot.run_data.Chunk`, one row per control sample) handed to a sink, so
that :class:`~hexarot.recording.DiskSink` streams any machine's run to ``trajectory.csv`` and
``state.parquet`` and :class:`~hexarot.run_summary.RunSummary` summarises it block by block;
the default sink returns the whole :class:`~hexarot.run_data.ClosedLoopResult`. A run that
leaves its workspace stops with ``status`` and ``cause`` set (or raises, with
``raise_on_failure``); ``stop()`` ends it from outside at the next sample (``status ==
"interrupted"``).
"""

from __future__ import annotations

import dataclasses
import math
from collections import deque
from collections.abc import Callable

import numpy as np
import pinocchio as pin

from ..compiled import announce_compilation, clip_torque
from ..core.simulation import MechanismPlant
from ..errors import (
    ClosureError,
    InvalidInputError,
    OutputError,
    SimulationError,
    SingularConfigurationError,
)
from ..run_data import (
    CHUNK_STEPS,
    INTERRUPTED,
    Chunk,
    ClosedLoopResult,
    MemorySink,
    RunInfo,
    Sink,
)
from .mechanism import MechanismController, TaskTrajectory

__all__ = ["run_mechanism_loop"]

#: the sliding surface ``S = Lambda e + e_dot`` recorded for a law without its own Lambda
#: (the paper's Lambda, 1/s), so that runs of different laws can be compared
DEFAULT_LAMBDA = 10.0


class _Blocks:
    """Fixed-size buffers of samples, handed to the sink as a :class:`Chunk` when full."""

    def __init__(self, plant_mech, sink: Sink, size: int, period: float, lam: np.ndarray,
                 trajectory: TaskTrajectory, steps: int):
        nq, nv = plant_mech.model.nq, plant_mech.model.nv
        nt, na = plant_mech.task.size, plant_mech.n_actuators
        self.sink, self.size, self.period, self.lam = sink, size, period, lam
        self.act = np.asarray(plant_mech.actuated_v, dtype=int)
        #: the task and the motors are columns of q and v (a task read off its joints, no
        #: continuous motor): taken from the block at once instead of sample by sample
        self.columns = (plant_mech._task_q is not None and not plant_mech._has_continuous)
        self._task_q, self._task_v = plant_mech._task_q, plant_mech._task_v
        self._act_q = np.asarray(plant_mech._act_q, dtype=int)
        self.q, self.v = np.full((size, nq), np.nan), np.full((size, nv), np.nan)
        self.tau = np.full((size, na), np.nan)
        self.x, self.xd = np.full((size, nt), np.nan), np.full((size, nt), np.nan)
        self.xs, self.xds = np.full((size, nt), np.nan), np.full((size, nt), np.nan)
        self.motors = np.full((size, na), np.nan)
        self.res = np.full(size, np.nan)
        self.trajectory, self.steps = trajectory, steps
        self.base = 0  # global sample of row 0
        self.rows = 0
        self.scanned = 0  # rows the events have seen
        self.events: tuple = ()
        self.limit = None  # (the torque limit, per motor, whose hits are counted)
        self.saturated = 0
        self._tabulate()

    def _tabulate(self) -> None:
        """The desired motion of the block's samples, in one call where the trajectory is
        vectorized (else :meth:`desired` evaluates it sample by sample, as the run goes)."""
        if not self.trajectory.vectorized:
            return
        k = np.arange(self.base, min(self.base + self.size, self.steps + 1))
        x, xd, self.xdds = self.trajectory.table(k * self.period)
        self.xs[:len(k)], self.xds[:len(k)] = x, xd

    def desired(self, r: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        if not self.trajectory.vectorized:
            x, xd, xdd = self.trajectory((self.base + r) * self.period)
            self.xs[r], self.xds[r] = x, xd
            return x, xd, xdd
        return self.xs[r], self.xds[r], self.xdds[r]

    def row(self) -> int:
        """The next free row (the block is handed on first if it is full, after the events'
        scan of its rows: :class:`_Event` if one happened there)."""
        if self.rows == self.size:
            self.scan()
            self.hand_on()
        self.rows += 1
        return self.rows - 1

    def task_rows(self, lo: int, hi: int) -> np.ndarray:
        """The task coordinates of rows ``lo .. hi - 1`` (from q where they are its columns)."""
        if self.columns:
            return self.q[lo:hi][:, self._task_q]
        return self.x[lo:hi]

    def scan(self, upto: int | None = None) -> None:
        """The block-scan events (``events`` of :func:`run_mechanism_loop`) over the rows
        recorded since the last scan, up to ``upto`` (default every row): raises
        :class:`_Event` at the first one found."""
        hi = self.rows if upto is None else upto
        lo, self.scanned = self.scanned, hi
        if not self.events or hi <= lo:
            return
        t = np.arange(self.base + lo, self.base + hi) * self.period
        x = self.task_rows(lo, hi)
        found = [e for e in (f(t, x) for f in self.events) if e is not None]
        if found:
            j, message, cause = min(found, key=lambda e: e[0])
            raise _Event(lo + j, message, cause)

    def hand_on(self) -> None:
        n = self.rows
        if not n:
            return
        sl = slice(0, n)
        if self.limit is not None:  # (samples whose applied torque is at the limit)
            self.saturated += int(np.count_nonzero(
                (np.abs(self.tau[sl]) >= self.limit).any(axis=1)))
        if self.columns:  # (rows whose q was recorded: the others stay NaN)
            self.x[sl] = self.q[sl][:, self._task_q]
            self.xd[sl] = self.v[sl][:, self._task_v]
            self.motors[sl] = self.q[sl][:, self._act_q]
        x, xd, xs, xds = (a[sl].copy() for a in (self.x, self.xd, self.xs, self.xds))
        v = self.v[sl].copy()
        self.sink.write(Chunk(
            start=self.base, t=np.arange(self.base, self.base + n) * self.period,
            q=self.q[sl].copy(), v=v, tau=self.tau[sl].copy(), desired=xs, desired_rate=xds,
            pose=x, pose_rate=xd, motor_angles=self.motors[sl].copy(),
            motor_rates=v[:, self.act], S=self.lam * (x - xs) + (xd - xds),
            closure_residual=self.res[sl].copy()))
        for buf in (self.q, self.v, self.tau, self.x, self.xd, self.xs, self.xds,
                    self.motors, self.res):
            buf.fill(np.nan)
        self.base += n
        self.rows = self.scanned = 0
        if self.base <= self.steps:
            self._tabulate()


class _Event(Exception):
    """A block-scan event at row ``row`` of the current block (internal to the loop)."""

    def __init__(self, row: int, message: str, cause: str):
        super().__init__(message)
        self.row, self.message, self.cause = row, message, cause


def _surface_bound(controller):
    """The boundary layer ``Phi`` (per coordinate) of a sliding law, or None."""
    phi = getattr(controller, "phi", None)
    if phi is None:
        phi = getattr(getattr(controller, "gains", None), "phi", None)
    return None if phi is None else np.asarray(phi, dtype=float)


def _cut(blocks, mech, j: int) -> None:
    """End the record at row ``j``: its torque never applied (NaN), its task recorded, the
    closure residual measured again on the recorded states from the last check on (every 10
    rows, and at ``j``)."""
    blocks.rows = j + 1
    blocks.tau[j] = np.nan
    if not blocks.columns and np.isnan(blocks.x[j, 0]):
        blocks.x[j], blocks.xd[j] = _task_state(mech, blocks.q[j], blocks.v[j])
    checked = np.flatnonzero(~np.isnan(blocks.res[:j]))
    start = int(checked[-1]) if checked.size else 0
    for i in [*range(start + 10, j, 10), j]:
        blocks.res[i] = mech._largest_gap(blocks.q[i])


def _check_arguments(duration, rate, substeps, check_every, chunk_steps) -> None:
    if not (math.isfinite(duration) and duration > 0):
        raise InvalidInputError(f"duration must be > 0 s, got {duration!r}")
    if rate is not None and not (math.isfinite(rate) and rate > 0):
        raise InvalidInputError(f"rate must be > 0 Hz or None (continuous), got {rate!r}")
    for name, value in (("substeps", substeps), ("check_every", check_every),
                        ("chunk_steps", chunk_steps)):
        if int(value) < 1:
            raise InvalidInputError(f"{name} must be >= 1, got {value!r}")


def _check_noise(controller, pose_noise, rate_noise, delay) -> bool:
    """Whether the measurement is noisy (InvalidInputError for bad values, or noise on a
    controller that does not measure the task)."""
    for name, sd in (("pose_noise", pose_noise), ("rate_noise", rate_noise)):
        if not (math.isfinite(sd) and sd >= 0):
            raise InvalidInputError(f"{name} must be a standard deviation >= 0, got {sd!r}")
    if isinstance(delay, bool) or not isinstance(delay, (int, np.integer)) or delay < 0:
        raise InvalidInputError(f"delay must be a whole number of control samples >= 0, got "
                                f"{delay!r}")
    noisy = pose_noise > 0 or rate_noise > 0
    if noisy and controller.measure != "task":
        raise InvalidInputError(
            f"sensor noise is on the measured task: the controller must measure it "
            f"(measure='task'), not {controller.measure!r}")
    return noisy


def _event(exc: Exception, t: float) -> tuple[str, str, float]:
    """``(status, cause, failure time)`` of an exception that ends a run at ``t``."""
    if isinstance(exc, SimulationError):
        return str(exc), exc.cause or "divergence", exc.time if exc.time is not None else t
    if isinstance(exc, SingularConfigurationError):
        return str(exc), "singularity", t  # (the same word as the paper loop's summaries)
    return str(exc), "workspace", t


def _task_state(mech, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The task coordinates and their rates at ``(q, v)``, by ``mech``'s kinematics."""
    return mech.task_coordinates(q), mech._task_jacobian(q) @ v


def _clip(tau: np.ndarray, lim: np.ndarray | None) -> np.ndarray:
    return tau if lim is None else clip_torque(tau, lim)


def _continuous_law(controller, trajectory, lim, tau0, q0):
    """The torque law of continuous control: the sample's own torque ``tau0`` at its state
    ``q0`` (the step's first stage), the controller's at every other stage."""

    def law(tt, qq, vv):
        if qq is q0:
            return tau0
        return _clip(controller(tt, qq, vv, trajectory(tt)), lim)
    return law


def run_mechanism_loop(plant_mech, controller: MechanismController, duration: float,
                       rate: float | None = 1000.0, trajectory: TaskTrajectory | None = None,
                       q0=None, v0=None, integrator: str = "rk4", substeps: int = 1,
                       damping=0.0, check_every: int = 10,
                       raise_on_failure: bool = False,
                       progress: Callable[[float], None] | None = None,
                       sink: Sink | None = None, stop: Callable[[], bool] | None = None,
                       chunk_steps: int = CHUNK_STEPS, pose_noise: float = 0.0,
                       rate_noise: float = 0.0, seed: int = 0, delay: int = 0,
                       dt: float | None = None, events=(), surface_loss: float | None = 4.0,
                       info: dict | None = None, **plant_options) -> ClosedLoopResult:
    """Close the loop: ``controller`` (its own model) drives a plant on ``plant_mech``.

    Every ``1 / rate`` s the controller reads the plant's ``(q, v)`` and the desired task
    ``trajectory(t)`` (default: hold the plant's initial task) and returns motor torques,
    clipped to ``controller.torque_limit`` and held (zero-order hold) over ``substeps``
    plant steps. The plant starts at ``(q0, v0)`` (default: its reference configuration at
    rest). A run that leaves the workspace stops with ``status``/``cause`` set (or raises,
    with ``raise_on_failure``): the controller's assembly or IK fails (ClosureError:
    "workspace"), a loop of the plant breaks ("closure"), B_bar is singular or changed sign
    ("singularity"), the state diverges ("divergence").

    Args:
        integrator: the plant's ("rk4", the default and reference; "ab2", one dynamics call
            a step and the fastest; "heun"): :mod:`hexarot.core.simulation`.
        substeps: plant steps per control sample (the record keeps one row per sample).
        check_every: control samples between checks of the plant's closure residual (the
            worst met before each projection since the previous check; NaN between).
        progress: called with the simulated time (s) every 500 samples.
        sink: receives the run block by block (:mod:`hexarot.run_data`; default: the whole
            series in memory); the result is what its ``finish`` returns.
        stop: polled once per sample; when it returns True the run ends at that sample with
            ``status == cause == "interrupted"``.
        chunk_steps: samples per block.
        pose_noise, rate_noise: standard deviations of Gaussian noise on the measured task
            coordinates and rates (m or rad, per s), drawn per sample from
            ``default_rng(seed)`` (coordinates, then rates); the controller must measure the
            task (``measure="task"``).
        delay: control samples between computing a torque and applying it: the torque of
            sample ``k`` drives the plant from sample ``k + delay`` on, the first one held
            before that (a run from rest does not start with a free fall); ``tau`` records
            the torque applied.
        rate=None: continuous control: the controller is evaluated at every stage of the
            plant's integrator (rk4 or heun), steps of ``dt`` s (default 1 ms), one row per
            step (``tau``: the torque at the step's start).
        events: callables ``event(t (m,), x (m, n_task)) -> (row, message, cause) | None``
            scanned over the recorded samples block by block (a family's workspace limit,
            e.g. a 6-RUS leg's reach); the run is cut at the first one found.
        surface_loss: for a sliding law (a ``phi``): once every ``|S|`` has been inside
            ``Phi``, an ``|S|`` beyond ``surface_loss * Phi`` ends the run (cause "surface");
            None: never.
        info: :class:`~hexarot.run_data.RunInfo` fields to set (a naming layer: the paper's
            coordinate and motor names, its platform mass).

    Whatever ends a run early, the closure residual of its last samples is measured again on
    their recorded states (every 10 from the last check, and at the last), and the torque of
    its last sample is NaN (never applied).

    Returns the :class:`~hexarot.run_data.ClosedLoopResult`, one row per control sample
    (``dt = 1 / rate``), the task coordinates as ``pose`` (also ``task``), named by the
    plant's task.
    """
    _check_arguments(duration, rate, substeps, check_every, chunk_steps)
    noisy = _check_noise(controller, pose_noise, rate_noise, delay)
    if controller.torque_limit is not None:
        announce_compilation(kernels=(clip_torque,))
    continuous = rate is None
    if continuous and (delay or noisy or int(substeps) != 1):
        raise InvalidInputError("continuous control (rate=None) takes no delay, sensor noise "
                                "or substeps: they count control samples")
    if dt is not None and not (continuous and math.isfinite(dt) and dt > 0):
        raise InvalidInputError(f"dt is the step of continuous control (rate=None), > 0 s; "
                                f"got {dt!r} with rate {rate!r}")
    period = (1e-3 if dt is None else float(dt)) if continuous else 1.0 / rate
    plant = MechanismPlant(plant_mech, period / int(substeps), integrator, damping,
                           **plant_options)
    plant.reset(plant_mech.q_reference if q0 is None else q0, v0)
    controller.attach(plant_mech)
    if trajectory is None:
        trajectory = TaskTrajectory.constant(plant.task())
    if trajectory.size != plant_mech.task.size:
        raise InvalidInputError(f"the trajectory has {trajectory.size} coordinates, the task "
                                f"{plant_mech.task.size}")
    n = int(round(duration / period))
    lam = np.broadcast_to(np.asarray(getattr(controller, "lam", DEFAULT_LAMBDA), float),
                          (plant_mech.task.size,))
    run_info = RunInfo(dt=period, steps=n, rate=None if continuous else float(rate),
                   controller=controller.name,
                   integrator=integrator, platform_mass=None,
                   q_names=tuple(plant_mech.q_names), v_names=tuple(plant_mech.v_names),
                   task_names=tuple(plant_mech.task.names),
                   motor_names=tuple(plant_mech.actuated_joints), plant=plant_mech.name,
                   model=controller.model.name,
                   plant_mass=float(pin.computeTotalMass(plant_mech.model)),
                   model_mass=float(pin.computeTotalMass(controller.model.model)))
    if info:
        run_info = dataclasses.replace(run_info, **info)
    sink = MemorySink() if sink is None else sink
    sink.start(run_info)
    blocks = _Blocks(plant_mech, sink, min(n + 1, int(chunk_steps)), period, lam, trajectory,
                     n)
    blocks.events = tuple(events)
    phi = None if surface_loss is None else _surface_bound(controller)
    inside = False  # (the sliding surface reached: |S| < Phi once)
    status, cause, failure = "ok", None, None
    blocks.limit = controller.torque_limit
    # the controller's model is the plant's: its (a0, G) at the plant's state is the plant's
    # own (same Mechanism, same arrays, no friction), handed to the ab2 step, and its task
    # coordinates and rates are recorded instead of being computed again
    dyn = getattr(controller, "dynamics", None)
    share = (dyn is not None and controller.model is plant_mech and not plant._damped
             and controller.measure == "state")
    check_every, substeps = int(check_every), int(substeps)
    rng = np.random.default_rng(seed) if noisy else None
    n_task = plant_mech.task.size
    in_flight: deque[np.ndarray] = deque()  # torques computed, not yet applied (delay)
    cut = None  # (the row, message and cause of what ended the run early)
    for k in range(n + 1):
        t = k * period
        try:
            r = blocks.row()
        except _Event as ev:  # (in the block just recorded: the run is cut there)
            cut = ev
            break
        q, v = plant.q, plant.v
        blocks.q[r], blocks.v[r] = q, v
        try:
            if not blocks.columns:
                blocks.motors[r] = plant_mech._motors_of(q)
            if k % check_every == 0 or k == n:
                blocks.res[r] = plant.closure_check()
            desired = blocks.desired(r)
            if k == n or (stop is not None and stop()):
                if k < n:
                    status = cause = INTERRUPTED
                    failure = t
                blocks.x[r], blocks.xd[r] = _task_state(plant_mech, q, v)
                break
            if progress is not None and k % 500 == 0:
                progress(t)
            measured = None
            if noisy:
                x, xd = _task_state(plant_mech, q, v)
                measured = (x + rng.normal(0.0, pose_noise, n_task),
                            xd + rng.normal(0.0, rate_noise, n_task))
            tau = _clip(controller(t, q, v, desired, measured), controller.torque_limit)
            if phi is not None and "S" in controller.last:
                size = np.abs(controller.last["S"])
                if not inside:
                    inside = bool(np.all(size < phi))
                elif np.any(size > surface_loss * phi):
                    cut = _Event(r, f"the sliding surface was lost at t = {t:.4f} s (|S| = "
                                    f"{float(size.max()):.3g} > {surface_loss:g} Phi after "
                                    "reaching the boundary layer)", "surface")
                    break
            if delay:
                tau = np.array(tau, dtype=float)  # (a copy: a law may reuse its array)
                if not in_flight:  # the first sample: held for the first `delay` ones
                    in_flight.extend([tau] * int(delay))
                in_flight.append(tau)
                tau = in_flight.popleft()
            blocks.tau[r] = tau
            last = dyn.last if share else None
            here = last is not None and last[0] is q and last[1] is v
            # (the controller's model is the plant's: its (a0, G) at this state)
            affine = last[3] if here and last[2] is None else None
            if not blocks.columns:
                blocks.x[r], blocks.xd[r] = (last[4][:2] if here and last[4] is not None
                                             else _task_state(plant_mech, q, v))
            if continuous:
                plant.step(_continuous_law(controller, trajectory, controller.torque_limit,
                                           tau, q))
                continue
            for _ in range(substeps):
                plant.step(tau, affine)
                affine = None
        except OutputError:
            raise  # the results cannot be kept: not an event of the simulated machine
        except (SimulationError, SingularConfigurationError, ClosureError) as exc:
            if raise_on_failure:
                raise
            message, why, _ = _event(exc, t)
            cut = _Event(r, message, why)
            break
    if status != INTERRUPTED:
        try:  # (the samples not yet scanned: an event among them came first)
            blocks.scan(None if cut is None else cut.row + 1)
        except _Event as ev:
            cut = ev
    if cut is not None:
        if raise_on_failure:
            raise SimulationError(cut.message, cut.row * period, cut.cause)
        status, cause = cut.message, cut.cause
        failure = (blocks.base + cut.row) * period
        _cut(blocks, plant_mech, cut.row)
    blocks.hand_on()
    saturated = blocks.saturated
    if saturated and cause not in (None, INTERRUPTED):
        # (a failure that followed saturated motors: say so beside its own cause)
        status = (f"{status} (the motors were at their torque limit on {saturated} of the "
                  f"{k} samples before)")
    return sink.finish(run_info, status, cause, failure, saturated)
