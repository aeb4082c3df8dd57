"""What a closed-loop run records, the same way for every machine: blocks of samples, the
result, the sinks that receive them and the names of the columns of its files.

A run is handed on block by block (:class:`Chunk`) to a *sink*; :class:`MemorySink` keeps
every block and returns the whole series (:class:`ClosedLoopResult`), and
:class:`hexarot.recording.DiskSink` streams them to ``trajectory.csv`` and ``state.parquet``.
:class:`RunInfo` names what the blocks hold: the task coordinates (the paper's
``X Y Z theta phi psi`` or a mechanism's own task names), the motors and the plant's joints.
The paper's loop (:func:`hexarot.closed_loop.run_closed_loop`) and the loop of any mechanism
(:func:`hexarot.control.mechanism_loop.run_mechanism_loop`) both write these records.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Protocol

import numpy as np

from .errors import InvalidInputError

__all__ = ["POSE_NAMES", "PAPER_MOTORS", "INTERRUPTED", "CSV_COLUMNS", "CHUNK_STEPS",
           "ClosedLoopResult", "Chunk", "RunInfo", "Sink", "MemorySink", "csv_columns",
           "csv_column_names", "state_column_names", "result_from_chunks"]

#: the paper's task coordinates (eq. 1's order): m and rad, R = Rx(theta) Ry(phi) Rz(psi)
POSE_NAMES = ("X", "Y", "Z", "theta", "phi", "psi")
#: the paper machine's motors, by the numbers its files give them (tau1 ... alpha6)
PAPER_MOTORS = ("1", "2", "3", "4", "5", "6")
#: ``status`` and ``cause`` of a run stopped from outside (``stop()``: SIGINT, SIGTERM)
INTERRUPTED = "interrupted"
#: default block length, steps (10 s at 1 kHz: ~8 MB of buffers)
CHUNK_STEPS = 10_000


def _motor_columns(motor_names) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """The torque and position columns of each motor: the paper's ``tau1``/``alpha1`` for
    motors named by a number, ``tau_<joint>``/``q_<joint>`` for a joint's name (the same
    ``q_<joint>`` as the joint's column of ``state.parquet``)."""
    tau = tuple(f"tau{m}" if m.isdigit() else f"tau_{m}" for m in motor_names)
    pos = tuple(f"alpha{m}" if m.isdigit() else f"q_{m}" for m in motor_names)
    return tau, pos


def csv_column_names(task_names=POSE_NAMES, motor_names=PAPER_MOTORS) -> tuple[str, ...]:
    """The columns of ``trajectory.csv``: ``t``; the task coordinates, their desired values
    (``<name>_des``) and errors (``e_<name>``); the motor torques and positions
    (:func:`_motor_columns`); the sliding surface (``S_<name>``); ``closure_residual``."""
    tau, pos = _motor_columns(motor_names)
    return (("t",) + tuple(task_names) + tuple(f"{n}_des" for n in task_names)
            + tuple(f"e_{n}" for n in task_names) + tau + pos
            + tuple(f"S_{n}" for n in task_names) + ("closure_residual",))


def state_column_names(info: RunInfo) -> tuple[str, ...]:
    """The columns of ``state.parquet``: ``t``; the task coordinates and their rates
    (``d<name>``), desired (``<name>_des``, ``d<name>_des``); the torques; the closure
    residual; every entry of Pinocchio's ``q`` and ``v`` (``q_<joint>``, ``v_<joint>``)."""
    names = info.task_names
    tau, _ = _motor_columns(info.motor_names)
    return (("t",) + names + tuple(f"d{n}" for n in names) + tuple(f"{n}_des" for n in names)
            + tuple(f"d{n}_des" for n in names) + tau + ("closure_residual",)
            + tuple(f"q_{n}" for n in info.q_names) + tuple(f"v_{n}" for n in info.v_names))


#: the columns of the paper machine's ``trajectory.csv``, in order
CSV_COLUMNS = csv_column_names()


@dataclass
class ClosedLoopResult:
    """Time series of a closed-loop run of any machine (SI units), one row per sample.

    ``pose``, ``pose_rate``, ``desired``, ``desired_rate``: (N, n_task) the task coordinates
    (names ``task_names``: the paper's ``X..psi`` or a mechanism's task), measured on the
    plant and desired; ``error = pose - desired`` (eq. 15). ``motor_angles``,
    ``motor_rates``, ``tau``: (N, n_motors) (names ``motor_names``); ``tau`` is the torque
    applied from that sample on (NaN on the last row). ``S`` the sliding surface ``Lambda e +
    e_dot`` of the paper's gains (or of the run's sliding-mode law), reported for every
    controller so that runs can be compared. ``closure_residual`` is NaN between checks (each
    check holds the worst residual met since the previous one); ``saturated_steps`` counts
    the control samples (steps, under continuous control) whose torque hit the controller's
    limit, up to the end or the cut. ``platform_mass`` (kg) is the paper machine's platform,
    None for a mechanism; ``plant`` the plant's name.
    """

    t: np.ndarray
    pose: np.ndarray
    pose_rate: np.ndarray
    desired: np.ndarray
    desired_rate: np.ndarray
    motor_angles: np.ndarray
    motor_rates: np.ndarray
    tau: np.ndarray
    closure_residual: np.ndarray
    S: np.ndarray
    controller: str
    rate: float | None
    dt: float
    integrator: str
    platform_mass: float | None
    status: str = "ok"
    cause: str | None = None
    failure_time: float | None = None
    saturated_steps: int = 0
    info: dict = field(default_factory=dict)
    task_names: tuple[str, ...] = POSE_NAMES
    motor_names: tuple[str, ...] = PAPER_MOTORS
    plant: str = "hexarot"

    @property
    def ok(self) -> bool:
        return self.status == "ok"

    @property
    def error(self) -> np.ndarray:
        return self.pose - self.desired

    # a mechanism's words for the same series
    @property
    def task(self) -> np.ndarray:
        """The plant's task coordinates, (N, n_task) (= ``pose``)."""
        return self.pose

    @property
    def task_desired(self) -> np.ndarray:
        return self.desired

    @property
    def task_rate(self) -> np.ndarray:
        return self.pose_rate

    @property
    def task_rate_desired(self) -> np.ndarray:
        return self.desired_rate

    @property
    def motors(self) -> np.ndarray:
        """The plant's motor positions, (N, n_motors) (= ``motor_angles``)."""
        return self.motor_angles

    def max_error(self, after: float = 0.0) -> np.ndarray:
        """(n_task,) largest |error| per coordinate over t >= ``after`` (s)."""
        sel = self.t >= after - 1e-12
        if not sel.any():
            raise InvalidInputError(
                f"no sample at t >= {after:g} s: the run ended at t = {self.t[-1]:g} s "
                f"(status {self.status!r}); see .status and .cause")
        return np.abs(self.error[sel]).max(axis=0)

    @property
    def csv_names(self) -> tuple[str, ...]:
        """The columns of this run's ``trajectory.csv`` (:func:`csv_column_names`)."""
        return csv_column_names(self.task_names, self.motor_names)

    def csv_columns(self) -> np.ndarray:
        """The ``trajectory.csv`` columns (:attr:`csv_names`) as one array, a row a sample."""
        return csv_columns(self)

    def write_csv(self, path: str | Path) -> Path:
        """``trajectory.csv``: t, pose, desired pose, errors, torques, motors, S, closure
        residual (empty where not measured); values in full precision (shortest repr)."""
        from .recording import write_csv_table

        return write_csv_table(path, self.csv_names, self.csv_columns())


def csv_columns(series) -> np.ndarray:
    """The ``trajectory.csv`` columns of a run or a block of it (anything with ``t``,
    ``pose``, ``desired``, ``error``, ``tau``, ``motor_angles``, ``S``, ``closure_residual``)."""
    return np.column_stack([series.t, series.pose, series.desired, series.error, series.tau,
                            series.motor_angles, series.S, series.closure_residual])


@dataclass(frozen=True)
class Chunk:
    """A block of consecutive samples of a closed-loop run (global sample ``start``).

    Every array has one row per sample ``k`` at ``t = k dt``: the plant's full state ``q``,
    ``v`` (Pinocchio's order), the torque applied from that sample on (NaN where none was:
    the last sample), the desired task coordinates and rates, the measured ones (``pose``,
    ``pose_rate``), the motors, the sliding surface ``S`` and the closure residual (NaN
    between checks).
    """

    start: int
    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    tau: np.ndarray
    desired: np.ndarray
    desired_rate: np.ndarray
    pose: np.ndarray
    pose_rate: np.ndarray
    motor_angles: np.ndarray
    motor_rates: np.ndarray
    S: np.ndarray
    closure_residual: np.ndarray

    def __len__(self) -> int:
        return len(self.t)

    @property
    def error(self) -> np.ndarray:
        return self.pose - self.desired


@dataclass(frozen=True)
class RunInfo:
    """What a sink is told before the first block: the plant's names and the run's setup.
    ``platform_mass`` (kg) is the paper machine's, None for a mechanism."""

    dt: float
    steps: int
    rate: float | None
    controller: str
    integrator: str
    platform_mass: float | None
    q_names: tuple[str, ...]
    v_names: tuple[str, ...]
    task_names: tuple[str, ...] = POSE_NAMES
    motor_names: tuple[str, ...] = PAPER_MOTORS
    plant: str = "hexarot"
    #: the controller's model (a mechanism run: its name and both models' masses, kg)
    model: str | None = None
    plant_mass: float | None = None
    model_mass: float | None = None


class Sink(Protocol):
    """Receives a closed-loop run block by block (see :class:`Chunk`)."""

    def start(self, info: RunInfo) -> None: ...

    def write(self, chunk: Chunk) -> None: ...

    def finish(self, info: RunInfo, status: str, cause: str | None,
               failure_time: float | None, saturated_steps: int) -> ClosedLoopResult: ...


class MemorySink:
    """Keeps every block and returns the whole series (the default sink)."""

    def __init__(self):
        self.chunks: list[Chunk] = []

    def start(self, info: RunInfo) -> None:
        self.chunks = []

    def write(self, chunk: Chunk) -> None:
        self.chunks.append(chunk)

    def finish(self, info, status, cause, failure_time, saturated_steps) -> ClosedLoopResult:
        return result_from_chunks(self.chunks, info, status, cause, failure_time,
                                  saturated_steps)


def result_from_chunks(chunks, info: RunInfo, status: str, cause: str | None,
                       failure_time: float | None, saturated_steps: int,
                       extra: dict | None = None) -> ClosedLoopResult:
    """The :class:`ClosedLoopResult` of consecutive (or decimated) blocks."""

    def cat(name):
        parts = [getattr(c, name) for c in chunks]
        return parts[0] if len(parts) == 1 else np.concatenate(parts)

    return ClosedLoopResult(
        t=cat("t"), pose=cat("pose"), pose_rate=cat("pose_rate"), desired=cat("desired"),
        desired_rate=cat("desired_rate"), motor_angles=cat("motor_angles"),
        motor_rates=cat("motor_rates"), tau=cat("tau"),
        closure_residual=cat("closure_residual"), S=cat("S"), controller=info.controller,
        rate=info.rate, dt=info.dt, integrator=info.integrator,
        platform_mass=info.platform_mass, status=status, cause=cause,
        failure_time=failure_time, saturated_steps=saturated_steps,
        info={**({"model": info.model, "plant_mass": info.plant_mass,
                  "model_mass": info.model_mass} if info.model is not None else {}),
              **dict(extra or {})},
        task_names=tuple(info.task_names), motor_names=tuple(info.motor_names),
        plant=info.plant)
