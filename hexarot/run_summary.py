"""The summary of a closed-loop run (``summary.json``), the same for every machine, taken
block by block so that a run of any length is summarised in bounded memory.

A run is summarised against its *study*: a name, a duration, the transient window excluded
from the steady-state metrics, and, for a constant target, the start and the target (the
paper's studies are :class:`hexarot.studies.Scenario`; any other run is a :class:`Study`).
The task coordinates are named by the run (``X..psi`` for the paper machine, a mechanism's
own); the first three are lengths (m), the rest angles (rad).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .errors import InvalidInputError
from .run_data import POSE_NAMES

__all__ = ["Study", "RunSummary", "summarize"]

#: the task coordinates that are lengths (m): the first three; the rest are angles (rad)
N_LINEAR = 3


@dataclass(frozen=True)
class Study:
    """What a run is summarised against (the paper's studies are
    :class:`hexarot.studies.Scenario`, which have the same attributes).

    Attributes:
        name: the study's name (``summary.json``'s ``scenario``).
        duration: s, the duration asked for (a run shorter than it did not complete).
        transient: s, the window ``[0, transient]`` excluded from the error metrics.
        start, target: for a constant target, the start and the target task coordinates
            (overshoot and settling are measured on the step between them); None for a
            tracking run.
    """

    name: str
    duration: float
    transient: float = 1.0
    start: tuple[float, ...] | None = None
    target: tuple[float, ...] | None = None

    def __post_init__(self):
        if self.target is not None and self.start is None:
            raise InvalidInputError(
                f"study {self.name!r}: a constant target needs its start too (overshoot and "
                "settling are measured on the step from start to target)")
        if self.start is not None and self.target is not None and (
                len(self.start) != len(self.target)):
            raise InvalidInputError(
                f"study {self.name!r}: start has {len(self.start)} coordinates, target "
                f"{len(self.target)}")
        if not (self.duration > 0 and self.transient >= 0):
            raise InvalidInputError(f"study {self.name!r}: duration must be > 0 s and "
                                    f"transient >= 0 s, got {self.duration!r}, "
                                    f"{self.transient!r}")

    @property
    def is_constant(self) -> bool:
        return self.target is not None

    @property
    def pose0(self) -> np.ndarray:
        return np.asarray(self.start, dtype=float)


class _BandEntry:
    """The first time after which every coordinate stays within its band (None if the last
    sample is outside), over consecutive blocks of samples."""

    def __init__(self, band: np.ndarray):
        self.band = band
        self.t0: float | None = None
        self.after_last_out: float | None = None  # time of the sample after the last outside
        self.pending = False  # the last outside sample ended a block
        self.inside_last = False

    def update(self, err: np.ndarray, t: np.ndarray) -> None:
        if not len(t):
            return
        if self.t0 is None:
            self.t0 = float(t[0])
        inside = np.all(np.abs(err) <= self.band, axis=1)
        if self.pending:
            self.after_last_out, self.pending = float(t[0]), False
        outside = np.flatnonzero(~inside)
        if outside.size:
            j = int(outside[-1])
            if j + 1 < len(t):
                self.after_last_out = float(t[j + 1])
            else:
                self.pending = True
        self.inside_last = bool(inside[-1])

    def result(self) -> float | None:
        if not self.inside_last:
            return None
        return self.t0 if self.after_last_out is None else self.after_last_out


class RunSummary:
    """The summary of a run (:func:`summarize`), accumulated block by block so that a run of
    any length is summarised in bounded memory. ``study``: a :class:`Study` or one of the
    paper's scenarios; ``task_names``: the run's task coordinates (default the paper's; an
    observer of a :class:`~hexarot.recording.DiskSink` takes them from the run's
    :class:`~hexarot.run_data.RunInfo` when it starts).

    Feed it the run's consecutive samples with :meth:`update` (anything with ``t``,
    ``pose``, ``pose_rate``, ``error``, ``tau`` and ``closure_residual`` arrays: a
    :class:`~hexarot.closed_loop.Chunk` or a whole :class:`ClosedLoopResult`), then call
    :meth:`result`. Fed the whole run at once it gives the same floats as before blocks
    existed; fed in blocks, the same up to the summation order of the RMS values.
    """

    def __init__(self, study, task_names=POSE_NAMES):
        self.sc = study
        self._reset(task_names)

    def start(self, info) -> None:
        """A run begins (:class:`~hexarot.run_data.RunInfo`): summarise its task."""
        target = self.sc.target
        if target is not None and len(target) != len(info.task_names):
            raise InvalidInputError(
                f"study {self.sc.name!r}: its target has {len(target)} coordinates, the "
                f"run's task {len(info.task_names)} ({' '.join(info.task_names)})")
        self._reset(info.task_names)

    def _reset(self, task_names) -> None:
        self.names = tuple(task_names)
        n = len(self.names)
        self.t_last: float | None = None
        self.err_max = np.zeros(n)
        self.window_rows = 0
        self.sum_pos = 0.0
        self.sum_ori = 0.0
        # the blocks that hold the last 0.5 s (final value, at rest)
        self._tail: list[tuple[np.ndarray, ...]] = []
        self.pose_max = np.full(n, -np.inf)
        self.pose_min = np.full(n, np.inf)
        self.tau_max: np.ndarray | float = 0.0  # (per motor from the first block)
        self.tau_sq: np.ndarray | float = 0.0
        self.tau_rows = 0
        self.tau_var: np.ndarray | float = 0.0
        self._tau_prev: np.ndarray | None = None
        self.residual_max = np.nan
        self._track = _BandEntry(np.full(n, 1e-3))  # 1 mm / 1 mrad

    def update(self, block) -> None:
        t, pose, err = block.t, block.pose, block.error
        if not len(t):
            return
        self.t_last = float(t[-1])
        win = t >= self.sc.transient
        if win.any():
            e = err[win]
            self.err_max = np.maximum(self.err_max, np.abs(e).max(axis=0))
            self.window_rows += len(e)
            self.sum_pos += np.sum(np.sum(e[:, :N_LINEAR] ** 2, axis=1))
            self.sum_ori += np.sum(np.sum(e[:, N_LINEAR:] ** 2, axis=1))
        self._tail.append((t, pose, err, block.pose_rate))
        # the oldest block can go once the next one starts before the last 0.5 s (the end
        # only moves later)
        while len(self._tail) > 1 and self._tail[1][0][0] < self.t_last - 0.5:
            self._tail.pop(0)
        self.pose_max = np.maximum(self.pose_max, pose.max(axis=0))
        self.pose_min = np.minimum(self.pose_min, pose.min(axis=0))
        tau = block.tau[np.all(np.isfinite(block.tau), axis=1)]
        if tau.size:
            self.tau_max = np.maximum(self.tau_max, np.abs(tau).max(axis=0))
            self.tau_sq = self.tau_sq + np.sum(tau**2, axis=0)
            self.tau_rows += len(tau)
            seq = tau if self._tau_prev is None else np.vstack([self._tau_prev, tau])
            self.tau_var = self.tau_var + np.abs(np.diff(seq, axis=0)).sum(axis=0)
            self._tau_prev = tau[-1:]
        res = block.closure_residual
        if np.isfinite(res).any():
            self.residual_max = float(np.nanmax([self.residual_max, np.nanmax(res)]))
        self._track.update(err, t)

    def _tail_arrays(self):
        parts = list(zip(*self._tail, strict=True))
        return [p[0] if len(p) == 1 else np.concatenate(p) for p in parts]

    def result(self, run, poses=None) -> dict:
        """The summary dict (README's keys). ``run`` gives the run's attributes (``status``,
        ``cause``, ``failure_time``, ``controller``, ``rate``, ``integrator``, ``dt``,
        ``platform_mass``, ``info``, ``saturated_steps``: a :class:`ClosedLoopResult`);
        ``poses()`` iterates the run's ``(t, pose)`` again, block by block (needed for the
        settling time of a constant target, which is measured around the final value)."""
        sc = self.sc
        if self.t_last is None:
            raise InvalidInputError("a run summary needs at least one sample")
        ok = run.status == "ok"
        completed = ok and self.t_last >= sc.duration - 1e-9
        out: dict = {
            "scenario": sc.name,
            "controller": run.controller,
            "status": run.status,
            "cause": run.cause,
            "failure_time_s": run.failure_time,
            "completed": bool(completed),
            "platform_mass_kg": run.platform_mass,
            "model_platform_mass_kg": run.info.get("model_platform_mass"),
            "control_rate_hz": run.rate,
            "integrator": run.integrator,
            "dt_s": run.dt,
            "transient_window_s": [0.0, sc.transient],
            "duration_s": self.t_last,
        }
        if run.platform_mass is None:  # a mechanism: plant and model by name and mass
            out["plant"] = getattr(run, "plant", None)
            out["model"] = run.info.get("model")
            out["plant_mass_kg"] = run.info.get("plant_mass")
            out["model_mass_kg"] = run.info.get("model_mass")
            out["task_coordinates"] = list(self.names)
        t, pose, err, prate = self._tail_arrays()
        tail = t >= self.t_last - 0.5
        out.update(self._error_metrics(err, tail))
        if sc.is_constant and not ok:
            # a run that stopped has no final value: no overshoot or settling to speak of
            out["overshoot"], out["at_rest"], out["settling_time_s"] = None, False, None
        elif sc.is_constant:
            out.update(self._step_metrics(pose[tail], prate[t >= self.t_last - 0.2],
                                          completed, poses))
        else:
            out["overshoot"] = None
            out["at_rest"] = None
            out["settling_time_s"] = self._track.result() if completed else None
        out.update(self._torque_metrics(run.dt))
        out["max_closure_residual_m"] = float(self.residual_max)
        out["torque_saturated_steps"] = int(run.saturated_steps)
        return out

    def _error_metrics(self, err: np.ndarray, tail: np.ndarray) -> dict:
        """The errors after the transient (maxima, RMS, per coordinate) and the final error,
        the mean of ``err`` over ``tail`` (the last 0.5 s); all None, with a note, for a run
        that ended within the transient."""
        if not self.window_rows:
            out = dict.fromkeys(("max_position_error_m", "max_orientation_error_rad",
                                 "rms_position_error_m", "rms_orientation_error_rad",
                                 "max_error_per_coordinate", "final_error"))
            # why, for a reader of the summary (the CLI prints it beside "n/a")
            out["metrics_note"] = (f"the run ended at t = {self.t_last:g} s, within the "
                                   f"transient window [0, {self.sc.transient:g}] s excluded "
                                   "from the error metrics")
            return out
        angular = len(self.names) > N_LINEAR
        return {
            "max_position_error_m": float(self.err_max[:N_LINEAR].max()),
            "max_orientation_error_rad": (float(self.err_max[N_LINEAR:].max())
                                          if angular else None),
            "rms_position_error_m": float(np.sqrt(self.sum_pos / self.window_rows)),
            "rms_orientation_error_rad": (float(np.sqrt(self.sum_ori / self.window_rows))
                                          if angular else None),
            "max_error_per_coordinate": {n: float(self.err_max[i])
                                         for i, n in enumerate(self.names)},
            "final_error": {n: float(np.mean(err[tail, i])) for i, n in enumerate(self.names)},
        }

    def _step_metrics(self, pose_tail: np.ndarray, rate_tail: np.ndarray, completed: bool,
                      poses) -> dict:
        """Overshoot, at rest and settling of a constant target that ran to the end of its
        run (``pose_tail``: the last 0.5 s of poses, ``rate_tail`` the last 0.2 s of rates)."""
        sc = self.sc
        # overshoot and settling about the final (steady) value, as usual for a step; the
        # steady offset from the target is reported apart (final_error)
        start, target = sc.pose0, np.asarray(sc.target, float)
        step = target - start
        # a run cut short of the study's duration is measured against the target instead
        final = pose_tail.mean(axis=0) if completed else target
        out: dict = {"overshoot_reference": "final value" if completed else "target"}
        over = {}
        for i, n in enumerate(self.names):
            sgn = np.sign(step[i]) or 1.0
            # max((pose - final) sgn) from the running extremes (sgn = +-1: exact)
            beyond = (self.pose_max[i] - final[i]) if sgn > 0 else -(self.pose_min[i]
                                                                   - final[i])
            scale = abs(step[i]) if abs(step[i]) > 1e-12 else 1.0
            over[n] = float(max(0.0, beyond) / scale)
        out["overshoot"] = over
        out["at_rest"] = bool(np.abs(rate_tail).max() < 1e-3)
        band = np.where(np.abs(step) > 1e-12, 0.02 * np.abs(step), 1e-3)
        settle = _BandEntry(band)
        if poses is None:
            raise InvalidInputError("the settling time of a constant target needs the "
                                    "run's poses again (poses=...)")
        for tt, pp in poses():
            settle.update(pp - final, tt)
        out["settling_time_s"] = settle.result()
        return out

    def _torque_metrics(self, dt: float) -> dict:
        """Peak, RMS and chattering (total variation per second) of each motor's torque, None
        if no torque was applied (``dt``: the run's step, the shortest duration divided by)."""
        if not self.tau_rows:
            return dict.fromkeys(("peak_torque_Nm", "rms_torque_Nm", "chattering_Nm_per_s"))
        dtau = self.tau_var / max(self.t_last, dt)
        return {"peak_torque_Nm": [float(x) for x in self.tau_max],
                "rms_torque_Nm": [float(x) for x in np.sqrt(self.tau_sq / self.tau_rows)],
                "chattering_Nm_per_s": [float(x) for x in dtau]}


def summarize(result, scenario) -> dict:
    """The summary of a run (JSON-ready). Keys documented in the README.

    Errors are measured after ``transient`` s. For constant targets, overshoot is the largest
    excursion beyond the final (steady) value in the direction of travel, as a fraction of the
    step, and settling time the first time after which every coordinate stays within 2 % of its
    step around that final value; the steady offset from the target is ``final_error``. For
    tracking, settling time is when the error stays within 1 mm / 1 mrad. A run cut short
    (``status`` other than ``ok``, e.g. ``interrupted``) is summarised up to where it ended.
    """
    acc = RunSummary(scenario, getattr(result, "task_names", POSE_NAMES))
    acc.update(result)
    return acc.result(result, lambda: [(result.t, result.pose)])
