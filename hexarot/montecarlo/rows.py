"""A run's row of the table: its columns, its status and cause, the metrics taken from a
run's summary, and the rows of a run that did not run or raised (see :mod:`hexarot.montecarlo`)."""

from __future__ import annotations

import math

import numpy as np

from ..closed_loop import POSE_NAMES
from .sampling import PARAM_COLUMNS, RunParams

#: ``status`` of a run: ran its duration / stopped by an event / stopped from outside / never ran
COMPLETED, ENDED_EARLY, INTERRUPTED, NOT_RUN = "completed", "ended early", "interrupted", "not run"
#: ``cause`` of a run whose case raised an exception other than a HexarotError
ERROR = "error"


#: the summary metrics of a row (from :func:`hexarot.studies.summarize`; per-motor lists are
#: reduced to their largest entry, norms of the final error split into position/orientation)
METRIC_COLUMNS = (
    "duration_s",
    "max_position_error_m",
    "max_orientation_error_rad",
    "rms_position_error_m",
    "rms_orientation_error_rad",
    "final_position_error_m",
    "final_orientation_error_rad",
    *(f"max_error_{n}" for n in POSE_NAMES),
    *(f"final_error_{n}" for n in POSE_NAMES),
    "overshoot_max",
    "at_rest",
    "settling_time_s",
    "peak_torque_Nm",
    "rms_torque_Nm",
    "chattering_Nm_per_s",
    "max_closure_residual_m",
    "torque_saturated_steps",
)
STATE_COLUMNS = ("status", "cause", "failure_time_s", "message")
#: columns that depend on the machine, not on the draw
WALL_COLUMNS = ("wall_time_s", "worker")
COLUMNS = PARAM_COLUMNS + STATE_COLUMNS + METRIC_COLUMNS + WALL_COLUMNS
_INT = {"run", "noise_seed", "delay", "torque_saturated_steps"}
_STR = {"status", "cause", "message", "worker"}
_BOOL = {"at_rest"}
#: the metrics given percentiles and worst case in summary.json (larger is worse)
SUMMARY_METRICS = (
    "max_position_error_m", "max_orientation_error_rad", "rms_position_error_m",
    "rms_orientation_error_rad", "final_position_error_m", "final_orientation_error_rad",
    "overshoot_max", "settling_time_s", "peak_torque_Nm", "chattering_Nm_per_s",
    "max_closure_residual_m",
)


def _finite(x):
    """A float, or None for a missing or non-finite value (no NaN in the table)."""
    if x is None:
        return None
    x = float(x)
    return x if math.isfinite(x) else None


def _metrics(summary: dict) -> dict:
    s = summary
    out = {k: _finite(s.get(k)) for k in (
        "duration_s", "max_position_error_m", "max_orientation_error_rad",
        "rms_position_error_m", "rms_orientation_error_rad", "settling_time_s",
        "max_closure_residual_m")}
    # (per coordinate in the task's order: a machine's task names them its own way, x y z,
    # and a position task has no angles)
    per = list((s.get("max_error_per_coordinate") or {}).values())
    fin = list((s.get("final_error") or {}).values())
    for i, n in enumerate(POSE_NAMES):
        out[f"max_error_{n}"] = _finite(per[i]) if i < len(per) else None
        out[f"final_error_{n}"] = _finite(fin[i]) if i < len(fin) else None
    out["final_position_error_m"] = (_finite(np.linalg.norm(np.array(fin[:3], float)))
                                     if fin else None)
    out["final_orientation_error_rad"] = (_finite(np.linalg.norm(np.array(fin[3:6], float)))
                                          if len(fin) >= 6 else None)
    over = s.get("overshoot")
    out["overshoot_max"] = _finite(max(over.values())) if over else None
    out["at_rest"] = None if s.get("at_rest") is None else bool(s["at_rest"])
    for key, col in (("peak_torque_Nm", "peak_torque_Nm"), ("rms_torque_Nm", "rms_torque_Nm"),
                     ("chattering_Nm_per_s", "chattering_Nm_per_s")):
        out[col] = _finite(max(s[key])) if s.get(key) else None
    out["torque_saturated_steps"] = int(s.get("torque_saturated_steps") or 0)
    return out


def _empty_row(params: RunParams, status: str, cause: str | None, message: str | None) -> dict:
    row = dict.fromkeys(COLUMNS)
    row.update(params.as_dict())
    row.update(status=status, cause=cause, message=message)
    return row



def _error_row(params: RunParams, exc: BaseException) -> dict:
    """The row of a run whose case raised ``exc`` (not a HexarotError, which stops the sweep):
    ended early with cause ``error`` and the exception as its message; the sweep goes on."""
    return _empty_row(params, ENDED_EARLY, ERROR, f"{type(exc).__name__}: {exc}"[:500])



def failed_row(params: RunParams, exc, wall_time: float, worker: str) -> dict:
    """The row of a run whose model or start the draw made impossible (a HexarotError before
    or instead of the run): ended early, cause the error's (else ``model``), at t = 0."""
    row = _empty_row(params, ENDED_EARLY, getattr(exc, "cause", None) or "model",
                     f"{type(exc).__name__}: {exc}")
    row.update(failure_time_s=0.0, wall_time_s=wall_time, worker=worker)
    return row


def run_row(params: RunParams, res, summary: dict, wall_time: float, worker: str) -> dict:
    """The row of a run that ran: its status (completed, interrupted, ended early), cause,
    message and the summary's metrics."""
    status = (COMPLETED if res.status == "ok" else
              INTERRUPTED if res.cause == "interrupted" else ENDED_EARLY)
    row = _empty_row(params, status, res.cause, None if res.ok else res.status)
    row.update(_metrics(summary))
    row.update(failure_time_s=_finite(res.failure_time), wall_time_s=wall_time, worker=worker)
    return row
