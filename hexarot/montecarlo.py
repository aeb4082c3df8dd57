"""Monte-Carlo robustness: one scenario and controller over a documented uncertainty set.

Each run draws a plant (platform mass, centre-of-mass offset, inertia, link masses and
lengths, viscous friction), a sensor-noise level and a control delay (:class:`UncertaintySet`,
:func:`draw`); the controller always keeps the nominal 6 kg model (``hexarot.load()``) and
sees only measurements. :func:`run_case` runs one draw and gives one table row;
:func:`montecarlo` runs them all on every local core (default) or on an existing Dask
distributed cluster (``dask=ADDRESS``), streams the rows to ``runs.csv`` / ``runs.parquet`` as
they finish, then writes the table sorted by run, ``summary.json`` (percentiles 50/90/99 and
worst of each metric over the completed runs, the failure rate by cause) and the figures
(error CDFs, failures against each drawn parameter).

Reproducibility: the draw of run ``i`` depends only on ``(seed, i)`` (its own
``numpy.random.default_rng([seed, i])``), the noise of the run on a seed drawn there, and a
run builds its models afresh, so the table is the same whatever the number of workers or the
order they finish in (the wall-time columns :data:`WALL_COLUMNS` aside).
"""

from __future__ import annotations

import csv
import dataclasses
import json
import math
import os
import socket
import time
from collections.abc import Callable, Sequence
from dataclasses import InitVar, dataclass
from pathlib import Path

import numpy as np

from .closed_loop import POSE_NAMES
from .errors import HexarotError, InvalidInputError, OutputError
from .geometry import DEFAULT_GEOMETRY, Geometry
from .studies import TORQUE_LIMIT

__all__ = [
    "UncertaintySet",
    "RunParams",
    "MonteCarloResult",
    "draw",
    "run_case",
    "montecarlo",
    "summarize_rows",
    "PARAM_COLUMNS",
    "METRIC_COLUMNS",
    "WALL_COLUMNS",
    "COLUMNS",
    "NOT_RUN",
]

#: ``status`` of a run: ran its duration / stopped by an event / stopped from outside / never ran
COMPLETED, ENDED_EARLY, INTERRUPTED, NOT_RUN = "completed", "ended early", "interrupted", "not run"
#: how often a run lost with its worker (a Dask worker, or a local process that died) is
#: submitted again before it is reported lost
DASK_ATTEMPTS = LOCAL_ATTEMPTS = 3
#: seconds to wait for a Dask scheduler's handshake before refusing the address
DASK_TIMEOUT = 5.0
#: seconds to wait for a TCP connection to the scheduler's port (checked before the Client)
DASK_CONNECT_TIMEOUT = 2.5
#: ``cause`` of a run whose case raised an exception other than a HexarotError
ERROR = "error"


def _pair(name: str, value, low: float = 0.0, integer: bool = False) -> tuple:
    """``value`` as a checked range (low, high); ``name`` is how messages call it."""
    try:
        lo, hi = value
    except (TypeError, ValueError):
        raise InvalidInputError(f"{name} is a range (low, high), got {value!r}") from None
    for v in (lo, hi):
        if isinstance(v, bool) or not isinstance(v, (int, float, np.integer, np.floating)) \
                or not math.isfinite(v):
            raise InvalidInputError(f"{name} must be two finite numbers, got {value!r}")
        if integer and int(v) != v:
            raise InvalidInputError(f"{name} counts samples: whole numbers, got {value!r}")
    if lo < low:
        raise InvalidInputError(f"{name} = {value!r}: its low end must be >= {low:g} (a "
                                "negative range)")
    if hi < lo:
        raise InvalidInputError(f"{name} = {value!r}: high < low (a negative range)")
    return (int(lo), int(hi)) if integer else (float(lo), float(hi))


@dataclass(frozen=True)
class UncertaintySet:
    """What differs between the plant and the controller's model, and how it is drawn.

    Every quantity is drawn independently of the others, uniformly (continuous uniform on
    the stated interval; the delay: discrete uniform over the whole numbers of its range):

    * ``platform_mass`` (kg): the plant's platform mass on ``[low, high]`` (default 6-60 kg,
      the paper's range); the disc's inertia scales with it as in :class:`Geometry`.
    * ``com_offset`` (m): the centre of mass moved sideways by ``x`` and ``y`` (platform
      axes), each on ``[-a, a]`` (default +-2 cm): a square, not a disc.
    * ``platform_inertia`` (fraction): the disc's inertia about its centre of mass times
      ``s`` on ``[1 - a, 1 + a]`` (default +-30 %), the three principal moments together.
    * ``link_mass`` (fraction): each link type's mass times its own factor on
      ``[1 - a, 1 + a]`` (default +-20 %); :class:`Geometry` has one mass per link *type*,
      so the six cranks share one draw and the six rods another.
    * ``link_length`` (m): each link type's length plus its own offset on ``[-a, a]``
      (default +-1 mm), lower (crank) and upper (rod) drawn independently, shared by the six
      legs of the type (Geometry has one length per type). Plant only: the controller's
      kinematics stay nominal.
    * ``damping`` (N m s/rad): viscous friction on every joint of the plant on
      ``[low, high]`` (default 0-0.5; 0.5 N m s/rad costs ~4 N m at the circle's 8 rad/s
      peak motor rate, against the 165 N m it needs).
    * ``pose_noise`` (m and rad) and ``rate_noise`` (m/s and rad/s): the standard deviations
      of the white Gaussian sensor noise on the measured pose and rate, on ``[low, high]``
      (defaults 0-1e-5 and 0-1e-3: ~ an encoder's resolution through the kinematics, and a
      filtered rate).
    * ``delay`` (control samples): the torque computed at one sample applied ``d`` samples
      later, ``d`` uniform over ``{low, ..., high}`` (default 0 or 1).

    A range with ``high < low``, a negative low end or a fraction >= 1 is refused
    (:class:`~hexarot.errors.InvalidInputError`). ``labels`` (not a field) maps field names
    to what the messages call them (the command line passes its flags, e.g. ``--mass``);
    by default ``UncertaintySet.<field>``.
    """

    platform_mass: tuple[float, float] = (6.0, 60.0)
    com_offset: float = 0.02
    platform_inertia: float = 0.30
    link_mass: float = 0.20
    link_length: float = 1e-3
    damping: tuple[float, float] = (0.0, 0.5)
    pose_noise: tuple[float, float] = (0.0, 1e-5)
    rate_noise: tuple[float, float] = (0.0, 1e-3)
    delay: tuple[int, int] = (0, 1)
    labels: InitVar[dict[str, str] | None] = None

    def __post_init__(self, labels: dict[str, str] | None) -> None:
        put = object.__setattr__

        def label(name: str) -> str:
            return (labels or {}).get(name, f"UncertaintySet.{name}")

        lo, hi = _pair(label("platform_mass"), self.platform_mass)
        if lo <= 0:
            raise InvalidInputError(f"{label('platform_mass')} = {self.platform_mass!r}: "
                                    "masses must be > 0 kg")
        put(self, "platform_mass", (lo, hi))
        for name, limit in (("com_offset", None), ("platform_inertia", 1.0),
                            ("link_mass", 1.0), ("link_length", None)):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float, np.integer, np.floating)) \
                    or not math.isfinite(v) or v < 0:
                raise InvalidInputError(f"{label(name)} is a half-width >= 0, got {v!r} (a "
                                        "negative range)")
            if limit is not None and v >= limit:
                raise InvalidInputError(f"{label(name)} is a fraction < 1 (the factor 1 +- "
                                        f"{name.replace('_', ' ')} must stay > 0), got {v!r}")
            put(self, name, float(v))
        if self.link_length >= min(DEFAULT_GEOMETRY.lower_link_length,
                                   DEFAULT_GEOMETRY.upper_link_length):
            raise InvalidInputError(f"{label('link_length')} = {self.link_length!r} m is as "
                                    "long as a link")
        for name in ("damping", "pose_noise", "rate_noise"):
            put(self, name, _pair(label(name), getattr(self, name)))
        put(self, "delay", _pair(label("delay"), self.delay, integer=True))

    def as_dict(self) -> dict:
        return {f.name: (list(v) if isinstance(v := getattr(self, f.name), tuple) else v)
                for f in dataclasses.fields(self)}


@dataclass(frozen=True)
class RunParams:
    """One run's draw: the plant's values (absolute, SI), the sensor noise, the delay and the
    seed of the run's noise."""

    run: int
    noise_seed: int
    platform_mass: float
    com_offset_x: float
    com_offset_y: float
    platform_inertia_scale: float
    lower_link_mass: float
    upper_link_mass: float
    lower_link_length: float
    upper_link_length: float
    damping: float
    pose_noise: float
    rate_noise: float
    delay: int

    def geometry(self, nominal: Geometry = DEFAULT_GEOMETRY) -> Geometry:
        """The plant's geometry: ``nominal`` with the drawn values."""
        return nominal.replace(
            platform_mass=self.platform_mass, com_offset_x=self.com_offset_x,
            com_offset_y=self.com_offset_y, platform_inertia_scale=self.platform_inertia_scale,
            lower_link_mass=self.lower_link_mass, upper_link_mass=self.upper_link_mass,
            lower_link_length=self.lower_link_length, upper_link_length=self.upper_link_length)

    def as_dict(self) -> dict:
        return dataclasses.asdict(self)


#: the drawn columns of the table, in order (``run`` first)
PARAM_COLUMNS = tuple(f.name for f in dataclasses.fields(RunParams))
#: the parameters the figures plot failures against (everything drawn but the noise seed)
DRAWN = tuple(c for c in PARAM_COLUMNS if c not in ("run", "noise_seed"))


def _seed(seed) -> int:
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise InvalidInputError(f"seed must be a whole number >= 0, got {seed!r}")
    return int(seed)


def draw(uncertainty: UncertaintySet, seed: int, n: int, start: int = 0) -> list[RunParams]:
    """The draws of runs ``start .. start + n - 1``. Run ``i``'s values come from its own
    generator ``default_rng([seed, i])``, in a fixed order, so they do not depend on ``n``,
    on the other runs or on who runs them."""
    u = uncertainty
    if not isinstance(u, UncertaintySet):
        raise InvalidInputError(f"uncertainty must be an UncertaintySet, got {u!r}")
    seed = _seed(seed)
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
        raise InvalidInputError(f"the number of runs must be a whole number >= 1, got {n!r}")
    if isinstance(start, bool) or not isinstance(start, (int, np.integer)) or start < 0:
        raise InvalidInputError(f"start must be a run index >= 0, got {start!r}")
    g = DEFAULT_GEOMETRY
    out = []
    for i in range(int(start), int(start) + int(n)):
        rng = np.random.default_rng([seed, i])
        uni = rng.uniform
        out.append(RunParams(
            run=i,
            noise_seed=int(rng.integers(0, 2**63 - 1)),
            platform_mass=float(uni(*u.platform_mass)),
            com_offset_x=float(uni(-u.com_offset, u.com_offset)),
            com_offset_y=float(uni(-u.com_offset, u.com_offset)),
            platform_inertia_scale=float(uni(1 - u.platform_inertia, 1 + u.platform_inertia)),
            lower_link_mass=float(g.lower_link_mass * uni(1 - u.link_mass, 1 + u.link_mass)),
            upper_link_mass=float(g.upper_link_mass * uni(1 - u.link_mass, 1 + u.link_mass)),
            lower_link_length=float(g.lower_link_length + uni(-u.link_length, u.link_length)),
            upper_link_length=float(g.upper_link_length + uni(-u.link_length, u.link_length)),
            damping=float(uni(*u.damping)),
            pose_noise=float(uni(*u.pose_noise)),
            rate_noise=float(uni(*u.rate_noise)),
            delay=int(rng.integers(u.delay[0], u.delay[1] + 1)),
        ))
    return out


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
    per = s.get("max_error_per_coordinate") or {}
    fin = s.get("final_error") or {}
    for n in POSE_NAMES:
        out[f"max_error_{n}"] = _finite(per.get(n))
        out[f"final_error_{n}"] = _finite(fin.get(n))
    if fin:
        e = np.array([fin[n] for n in POSE_NAMES])
        out["final_position_error_m"] = _finite(np.linalg.norm(e[:3]))
        out["final_orientation_error_rad"] = _finite(np.linalg.norm(e[3:]))
    else:
        out["final_position_error_m"] = out["final_orientation_error_rad"] = None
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


def _check_controller(controller: str) -> str:
    from . import studies  # read at call time: the robust laws are added to it

    names = tuple(studies.CONTROLLERS)
    if controller not in names:
        raise InvalidInputError(f"unknown controller {controller!r}; available are "
                                f"{list(names)}")
    return controller


def run_case(scenario, controller: str, params: RunParams, duration: float | None = None,
             torque_limit: float | None = None, stop: Callable[[], bool] | None = None) -> dict:
    """One run: ``controller`` (a name of :data:`hexarot.studies.CONTROLLERS`) on the
    nominal 6 kg model drives the plant of ``params`` through ``scenario`` (a name or a
    :class:`~hexarot.studies.Scenario`; ``duration`` s, default the scenario's) at 1 kHz
    (ZOH, ``ab2``), with the drawn noise, friction and delay; ``torque_limit`` (N m) is the
    controller's. Returns the row: the draw, ``status`` (completed, ended early,
    interrupted), ``cause``, ``failure_time_s``, ``message``, the summary metrics
    (:data:`METRIC_COLUMNS`) and the wall time. A plant the draw makes impossible (the start
    pose out of its reach) is a row that ended early with cause ``model``, not an error."""
    from .closed_loop import run_closed_loop
    from .robot import load
    from .studies import _scenario, make_controller, summarize

    sc = _scenario(scenario)
    _check_controller(controller)
    if not isinstance(params, RunParams):
        raise InvalidInputError(f"params must be a RunParams (from draw), got {params!r}")
    start = time.perf_counter()
    model = load()  # built afresh per run: nothing carries over from an earlier run
    try:
        plant = load(geometry=params.geometry(model.geometry))
        ctrl = make_controller(controller, model, sc.trajectory, torque_limit=torque_limit)
        res = run_closed_loop(
            plant, ctrl, sc.duration if duration is None else duration, pose0=sc.pose0,
            rate=1000.0, integrator="ab2", pose_noise=params.pose_noise,
            rate_noise=params.rate_noise, seed=params.noise_seed, delay=params.delay,
            damping=params.damping, stop=stop)
    except OutputError:
        raise
    except HexarotError as exc:
        row = _empty_row(params, ENDED_EARLY, getattr(exc, "cause", None) or "model",
                         f"{type(exc).__name__}: {exc}")
        row.update(failure_time_s=0.0, wall_time_s=time.perf_counter() - start,
                   worker=_worker_name())
        return row
    res.info.update(scenario=sc.name, model_platform_mass=model.geometry.platform_mass)
    summary = summarize(res, sc)
    if res.status == "ok":
        status = COMPLETED
    elif res.cause == "interrupted":
        status = INTERRUPTED
    else:
        status = ENDED_EARLY
    row = _empty_row(params, status, res.cause, None if res.ok else res.status)
    row.update(_metrics(summary))
    row.update(failure_time_s=_finite(res.failure_time), wall_time_s=time.perf_counter() - start,
               worker=_worker_name())
    return row


def _worker_name() -> str:
    return f"{socket.gethostname()}:{os.getpid()}"


# ---- the table on disk --------------------------------------------------------------------
def _schema():
    import pyarrow as pa

    def kind(c):
        if c in _INT:
            return pa.int64()
        if c in _STR:
            return pa.string()
        if c in _BOOL:
            return pa.bool_()
        return pa.float64()

    return pa.schema([(c, kind(c)) for c in COLUMNS])


def _csv_cell(v) -> str:
    if v is None:
        return ""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return repr(v)  # shortest repr: reads back to the same float
    return str(v)


def _write_table(rows: Sequence[dict], csv_path: Path, parquet_path: Path) -> None:
    """Both files at once, each written beside and moved into place (never half a table)."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    for path in (csv_path, parquet_path):
        tmp = path.with_name(path.name + ".tmp")
        if path.suffix == ".csv":
            with open(tmp, "w", newline="") as fh:
                w = csv.writer(fh)
                w.writerow(COLUMNS)
                for r in rows:
                    w.writerow([_csv_cell(r[c]) for c in COLUMNS])
        else:
            table = pa.Table.from_pylist([{c: r[c] for c in COLUMNS} for r in rows],
                                         schema=_schema())
            pq.write_table(table, tmp)
        os.replace(tmp, path)


class _StreamingTable:
    """Rows appended to ``runs.csv`` (flushed each row: a crash keeps every finished run) and
    to ``runs.parquet`` (a row group every ``batch`` rows or ``every`` s; readable once closed)
    in the order they finish."""

    def __init__(self, out: Path, batch: int = 64, every: float = 10.0):
        import pyarrow.parquet as pq

        self.csv_path, self.parquet_path = out / "runs.csv", out / "runs.parquet"
        self._fh = open(self.csv_path, "w", newline="")
        self._csv = csv.writer(self._fh)
        self._csv.writerow(COLUMNS)
        self._fh.flush()
        self._pq = pq.ParquetWriter(self.parquet_path, _schema())
        self._buf: list[dict] = []
        self.batch, self.every, self._last = batch, every, time.monotonic()

    def add(self, row: dict) -> None:
        self._csv.writerow([_csv_cell(row[c]) for c in COLUMNS])
        self._fh.flush()
        self._buf.append(row)
        if len(self._buf) >= self.batch or time.monotonic() - self._last > self.every:
            self._flush()

    def _flush(self) -> None:
        import pyarrow as pa

        if self._buf:
            self._pq.write_table(pa.Table.from_pylist(
                [{c: r[c] for c in COLUMNS} for r in self._buf], schema=_schema()))
            self._buf = []
        self._last = time.monotonic()

    def close(self) -> None:
        try:
            self._flush()
        finally:
            self._pq.close()
            self._fh.close()


def read_table(path: str | Path) -> list[dict]:
    """The rows of a ``runs.parquet`` (or ``runs.csv``) written by :func:`montecarlo`."""
    path = Path(path)
    if not path.is_file():
        raise InvalidInputError(f"no such table: {path}")
    if path.suffix == ".parquet":
        import pyarrow.parquet as pq

        return pq.read_table(path).to_pylist()
    rows = []
    with open(path, newline="") as fh:
        for rec in csv.DictReader(fh):
            row = {}
            for c in COLUMNS:
                v = rec.get(c, "")
                if v == "":
                    row[c] = None
                elif c in _INT:
                    row[c] = int(v)
                elif c in _STR:
                    row[c] = v
                elif c in _BOOL:
                    row[c] = v == "true"
                else:
                    row[c] = float(v)
            rows.append(row)
    return rows


# ---- the summary and the figures ----------------------------------------------------------
def summarize_rows(rows: Sequence[dict]) -> dict:
    """Counts by status, the failure rate (ended early over the runs that ran to an end) by
    cause, the runs not run and interrupted (``not_run``, ``interrupted_runs``), and for each
    metric of :data:`SUMMARY_METRICS` over the completed runs only (``metrics_over`` says how
    many; a run that ended early has no error after the transient to rank): the 50th/90th/99th
    percentiles (numpy's linear interpolation between order statistics), the worst (largest)
    value and the run it came from."""
    counts = {k: 0 for k in (COMPLETED, ENDED_EARLY, INTERRUPTED, NOT_RUN)}
    for r in rows:
        counts[r["status"]] += 1
    ended = counts[COMPLETED] + counts[ENDED_EARLY]
    causes: dict[str, int] = {}
    for r in rows:
        if r["status"] == ENDED_EARLY:
            causes[r["cause"] or "unknown"] = causes.get(r["cause"] or "unknown", 0) + 1
    done = [r for r in rows if r["status"] == COMPLETED]
    metrics = {}
    for m in SUMMARY_METRICS:
        vals = [(r[m], r["run"]) for r in done if r[m] is not None]
        if not vals:
            metrics[m] = None
            continue
        x = np.array([v for v, _ in vals])
        worst = int(np.argmax(x))
        metrics[m] = {"n": len(x), "p50": float(np.percentile(x, 50)),
                      "p90": float(np.percentile(x, 90)), "p99": float(np.percentile(x, 99)),
                      "worst": float(x[worst]), "worst_run": int(vals[worst][1])}
    return {
        "counts": counts,
        "runs_ran_to_an_end": ended,
        "failure_rate": (counts[ENDED_EARLY] / ended) if ended else None,
        "failure_rate_by_cause": {c: n / ended for c, n in sorted(causes.items())},
        "failures_by_cause": dict(sorted(causes.items())),
        "not_run": [r["run"] for r in rows if r["status"] == NOT_RUN],
        "interrupted_runs": [r["run"] for r in rows if r["status"] == INTERRUPTED],
        "metrics_over": f"the {len(done)} completed runs",
        "metrics": metrics,
    }


_UNITS = {"platform_mass": "kg", "com_offset_x": "m", "com_offset_y": "m",
          "platform_inertia_scale": "x nominal", "lower_link_mass": "kg",
          "upper_link_mass": "kg", "lower_link_length": "m", "upper_link_length": "m",
          "damping": "N m s/rad", "pose_noise": "m, rad", "rate_noise": "m/s, rad/s",
          "delay": "samples"}


def _log_scale(ax, which: str, lo: float, hi: float) -> None:
    """Put the ``which`` ("x" or "y") axis of values on ``[lo, hi]`` (``lo > 0``) on a log
    scale with at least two labelled ticks in view: any interval spanning a factor 100 holds
    two powers of ten, one of 5 two ticks of 1-2-5 (the widest pair of steps, 2 -> 5 -> 10,
    spans 5x), one of 3 two of 1..9 (1 -> 2 -> 3); a spread under 3x stays linear."""
    from matplotlib.ticker import FuncFormatter, LogLocator, NullFormatter

    ratio = hi / lo
    if ratio < 3:
        return
    getattr(ax, f"set_{which}scale")("log")
    axis = ax.xaxis if which == "x" else ax.yaxis
    if ratio < 100:
        axis.set_major_locator(LogLocator(base=10, subs=(1.0, 2.0, 5.0) if ratio >= 5
                                          else tuple(range(1, 10)), numticks=30))
        axis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
    axis.set_minor_formatter(NullFormatter())


def _cdf_figure(rows: Sequence[dict], title: str):
    """The error CDFs of :func:`write_figures` (a matplotlib Figure, not saved)."""
    from matplotlib.figure import Figure  # (no pyplot: no backend, no window)

    done = [r for r in rows if r["status"] == COMPLETED]
    fig = Figure(figsize=(9, 3.8), layout="constrained")
    for ax, (col, label, scale) in zip(fig.subplots(1, 2),
                                       (("max_position_error_m", "max position error [mm]", 1e3),
                                        ("max_orientation_error_rad",
                                         "max orientation error [mrad]", 1e3)),
                                       strict=True):
        x = np.sort([scale * r[col] for r in done if r[col] is not None])
        if x.size:
            ax.step(x, np.arange(1, x.size + 1) / x.size, where="post")
            if x[0] > 0:
                _log_scale(ax, "x", x[0], x[-1])
        ax.set_xlabel(label + " (after the transient)")
        ax.set_ylabel(f"fraction of the {len(done)} completed runs")
        ax.set_ylim(0, 1.02)
        ax.grid(True, alpha=0.3)
    fig.suptitle(title)
    return fig


def write_figures(rows: Sequence[dict], out: Path, scenario: str = "",
                  controller: str = "") -> list[Path]:
    """``error_cdf.png``: the empirical CDFs of the max position and orientation errors over
    the completed runs; ``failures.png``: the max position error of each run against each
    drawn parameter, the runs that ended early marked on a band above."""
    from matplotlib.figure import Figure  # (no pyplot: no backend, no window)
    from matplotlib.ticker import MaxNLocator

    done = [r for r in rows if r["status"] == COMPLETED]
    failed = [r for r in rows if r["status"] == ENDED_EARLY]
    title = f"{scenario} / {controller}: {len(done)} completed, {len(failed)} ended early"
    paths = [out / "error_cdf.png"]
    _cdf_figure(rows, title).savefig(paths[-1], dpi=110)

    ncol = 4
    nrow = -(-len(DRAWN) // ncol)
    fig = Figure(figsize=(3.2 * ncol, 2.6 * nrow), layout="constrained")
    axes = fig.subplots(nrow, ncol, squeeze=False).ravel()
    err = [1e3 * r["max_position_error_m"] for r in done if r["max_position_error_m"]]
    top = max(err) * 3 if err else 1.0
    for ax, col in zip(axes, DRAWN, strict=False):
        xs = [r[col] for r in done if r["max_position_error_m"]]
        ax.scatter(xs, err, s=6, alpha=0.6, label="completed")
        if failed:
            ax.scatter([r[col] for r in failed], [top] * len(failed), marker="x", color="red",
                       s=16, label="ended early")
        if err and min(err) > 0:
            _log_scale(ax, "y", min(err), top if failed else max(err))
        # (4 ticks: labels of 5 digits overlap at 6; the delay takes whole samples)
        ax.xaxis.set_major_locator(MaxNLocator(4, integer=col == "delay"))
        ax.set_xlabel(f"{col.replace('_', ' ')} [{_UNITS[col]}]")
        ax.set_ylabel("max pos. error [mm]")
        ax.grid(True, alpha=0.3)
    for ax in axes[len(DRAWN):]:
        ax.set_visible(False)
    if failed:
        axes[0].legend(fontsize=7)
    fig.suptitle(title + " (x: ended early)")
    paths.append(out / "failures.png")
    fig.savefig(paths[-1], dpi=110)
    return paths


# ---- running the runs ---------------------------------------------------------------------
@dataclass(frozen=True)
class MonteCarloResult:
    """The rows (sorted by run), the summary (as in ``summary.json``) and the files."""

    rows: tuple[dict, ...]
    summary: dict
    files: tuple[Path, ...]
    interrupted: bool

    @property
    def ended_early(self) -> bool:
        return any(r["status"] == ENDED_EARLY for r in self.rows)


def _pool_case(case, scenario, controller, params, duration, torque_limit) -> dict:
    from .report import _worker_stop

    return case(scenario, controller, params, duration, torque_limit, stop=_worker_stop)


def _dask_case(case, scenario, controller, params, duration, torque_limit) -> dict:
    return case(scenario, controller, params, duration, torque_limit)


def _error_row(params: RunParams, exc: BaseException) -> dict:
    """The row of a run whose case raised ``exc`` (not a HexarotError, which stops the sweep):
    ended early with cause ``error`` and the exception as its message; the sweep goes on."""
    return _empty_row(params, ENDED_EARLY, ERROR, f"{type(exc).__name__}: {exc}"[:500])


def _run_local(todo, submit_args, jobs, stop, keep, lost, case):
    """The runs on ``jobs`` local processes (in this one if 1). A process that dies (killed,
    out of memory, a crash in native code) breaks its pool and every run in flight there;
    those runs are charged one attempt each and run again one at a time, alone in a pool of
    one, so that a death there is charged to the run that caused it; after
    :data:`LOCAL_ATTEMPTS` deaths a run is reported lost (``lost(params, message)``). The
    others go on in a new pool. A row is kept once per run (``keep`` drops a second)."""
    import collections

    if jobs == 1:
        for p in todo:
            if stop is not None and stop():
                return
            try:
                row = case(*submit_args(p), stop=stop)
            except HexarotError:
                raise
            except Exception as exc:
                row = _error_row(p, exc)
            keep(row)
        return
    fresh = collections.deque(todo)
    suspects: collections.deque = collections.deque()  # in flight when a worker died
    deaths: dict[int, int] = {}
    while fresh or suspects:
        if stop is not None and stop():
            return
        if suspects:
            source, workers, window = collections.deque([suspects.popleft()]), 1, 1
        else:  # a window of runs queued at a time: the parent's memory does not grow with N
            source, workers, window = fresh, jobs, 4 * jobs
        for p in _pool_pass(source, workers, window, submit_args, stop, keep, case):
            deaths[p.run] = deaths.get(p.run, 0) + 1
            if deaths[p.run] < LOCAL_ATTEMPTS:
                suspects.append(p)
            else:
                lost(p, f"lost after {LOCAL_ATTEMPTS} attempts: the worker process running "
                        "it died each time (BrokenProcessPool)")


def _pool_pass(source, workers, window, submit_args, stop, keep, case) -> list:
    """Runs taken from the left of ``source`` (a deque) on a new pool of ``workers``
    processes, ``window`` submitted at a time, until ``source`` is empty, ``stop()`` or a
    worker dies. Returns the runs a dead worker's pool lost; those not started stay in
    ``source``."""
    import concurrent.futures as cf
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor
    from concurrent.futures.process import BrokenProcessPool

    from .report import _init_worker

    # the workers' stop flag, this pool's own: a broken pool SIGTERMs its workers, which
    # raises it (report._init_worker), and the next pool must start lowered
    flag = multiprocessing.RawValue("b", 0)
    lost: list[RunParams] = []
    cut: list[tuple[RunParams, dict]] = []  # rows that ended "interrupted"
    pending: dict = {}
    broken = False
    with ProcessPoolExecutor(max_workers=workers, initializer=_init_worker,
                             initargs=(flag,)) as pool:

        def fill() -> None:
            nonlocal broken
            while source and len(pending) < window and not broken:
                p = source.popleft()
                try:
                    pending[pool.submit(_pool_case, case, *submit_args(p))] = p
                except BrokenProcessPool:
                    source.appendleft(p)
                    broken = True

        fill()
        while pending:
            finished, _ = cf.wait(pending, timeout=0.2, return_when=cf.FIRST_COMPLETED)
            for f in finished:
                p = pending.pop(f)
                if f.cancelled():
                    continue
                exc = f.exception()
                if exc is None:
                    row = f.result()
                    if row["status"] == INTERRUPTED:
                        cut.append((p, row))  # (by the user's stop, or by a broken pool)
                    else:
                        keep(row)
                elif isinstance(exc, BrokenProcessPool):
                    lost.append(p)  # (every future of a broken pool ends so, soon)
                    broken = True
                elif isinstance(exc, HexarotError):
                    flag.value = 1  # the runs under way stop at their next sample
                    pool.shutdown(wait=False, cancel_futures=True)
                    raise exc
                else:
                    keep(_error_row(p, exc))
            if stop is not None and stop():
                if not flag.value:
                    flag.value = 1  # runs under way stop at their next sample
                    for f in pending:
                        f.cancel()
            elif not broken:
                fill()
    if broken and not (stop is not None and stop()):
        lost += [p for p, _ in cut]  # cut short by the pool's end, not by the user: run again
    else:
        for _, row in cut:
            keep(row)
    return lost


def _check_dask_address(address: str) -> None:
    """Refuse, before any Client is built, an address Dask cannot parse or whose host does
    not take a TCP connection within :data:`DASK_CONNECT_TIMEOUT` (a Client that fails to
    start may hang in its destructor and print from there)."""
    from distributed.comm import registry
    from distributed.comm.addressing import parse_address, parse_host_port

    try:
        scheme, loc = parse_address(address, strict=False)
        registry.get_backend(scheme)
        if scheme not in ("tcp", "tls", "ws", "wss"):
            return  # (inproc, ucx: no TCP port to try)
        host, port = parse_host_port(loc)
    except ValueError as exc:
        raise InvalidInputError(f"{address!r} is not a Dask scheduler address ({exc}); give "
                                "one such as tcp://HOST:8786") from None
    if not host or not 0 < int(port) < 65536:
        raise InvalidInputError(f"{address!r} is not a Dask scheduler address (host {host!r}, "
                                f"port {port}); give one such as tcp://HOST:8786")
    try:
        socket.create_connection((host, int(port)), timeout=DASK_CONNECT_TIMEOUT).close()
    except OSError as exc:
        why = "timed out" if isinstance(exc, TimeoutError) else (exc.strerror or str(exc)
                                                                 or type(exc).__name__)
        raise InvalidInputError(f"cannot reach the Dask scheduler at {address!r}: {why} (no "
                                f"TCP connection to {host}:{port} within "
                                f"{DASK_CONNECT_TIMEOUT:g} s)") from None
    _probe_handshake(address)


def _probe_handshake(address: str) -> None:
    """Refuse ``address`` unless a Dask handshake completes there within
    :data:`DASK_TIMEOUT` s. (distributed's Client bounds the TCP connect by its timeout but
    not the handshake read: a port that accepts and stays silent would hang it for ever.)
    Run in a thread of its own, so that a caller's running event loop (Jupyter) is no
    obstacle."""
    import asyncio
    from concurrent.futures import ThreadPoolExecutor

    from distributed.comm import connect

    async def probe() -> None:
        comm = await asyncio.wait_for(connect(address, timeout=DASK_TIMEOUT), DASK_TIMEOUT)
        await comm.close()

    with ThreadPoolExecutor(1) as ex:
        try:
            ex.submit(asyncio.run, probe()).result()
        except Exception as exc:
            if isinstance(exc, (TimeoutError, asyncio.TimeoutError)):
                what = f"no Dask handshake within {DASK_TIMEOUT:g} s"
            else:
                detail = str(exc).splitlines()[0][:160] if str(exc) else ""
                what = f"the Dask handshake failed ({type(exc).__name__}: {detail})"
            raise InvalidInputError(f"cannot reach the Dask scheduler at {address!r}: the "
                                    f"port takes connections but {what}") from None


def _dask_client(address):
    """``(client, own)``: a Client connected to ``address`` (an address, a Client or a cluster;
    ``own``: ours to close), or :class:`InvalidInputError` saying why not."""
    try:
        from distributed import Client
    except ImportError:
        raise InvalidInputError("--dask needs the optional dependency 'distributed' (pip "
                                "install 'hexarot[dask]')") from None
    if not isinstance(address, str):  # a Client (or a cluster) given by a library user
        if isinstance(address, Client):
            return address, False
        address = getattr(address, "scheduler_address", address)
        if not isinstance(address, str):
            raise InvalidInputError("dask must be a scheduler address, a distributed.Client "
                                    f"or a cluster, got {address!r}")
    _check_dask_address(address)
    try:
        return Client(address, timeout=DASK_TIMEOUT, set_as_default=False), True
    except Exception as exc:  # (e.g. garbage for a handshake: a MemoryError from numpy)
        _discard_client(exc, Client)
        detail = str(exc).splitlines()[0] if str(exc) else ""
        raise InvalidInputError(f"cannot reach the Dask scheduler at {address!r}: its "
                                f"Client did not start within {DASK_TIMEOUT:g} s "
                                f"({type(exc).__name__}: {detail[:160]})") from None


def _discard_client(exc: BaseException, client_type) -> None:
    """Mark closed the Client whose constructor raised ``exc`` (found in the traceback), and
    stop its IO loop. Its destructor would otherwise try to close it through the broken
    connection, wait 10 s and print a TimeoutError traceback ("Exception ignored in
    Client.__del__") after the refusal was reported."""
    import contextlib

    tb = exc.__traceback__
    while tb is not None:
        half = tb.tb_frame.f_locals.get("self")
        if isinstance(half, client_type):
            with contextlib.suppress(Exception):
                half.status = "closed"
                half._loop_runner.stop(timeout=1)
            return
        tb = tb.tb_next


def _run_dask(todo, submit_args, client, stop, keep, lost, case):
    """Runs as Dask tasks keyed by run index on ``client``. The scheduler already moves the
    tasks of a worker that died to another one (up to its ``allowed-failures``); a task lost
    anyway (``KilledWorker``) is submitted again, up to :data:`DASK_ATTEMPTS` times, then
    reported lost (``lost(params, message)``). A task that raised (after ``retries``) is a
    row with cause ``error`` (a HexarotError stops the sweep, as locally). A row is kept once
    per run index whatever arrives twice."""
    import uuid

    from distributed import KilledWorker, as_completed

    tag = uuid.uuid4().hex[:8]
    by_key: dict[str, tuple] = {}
    seen: set[int] = set()

    def submit(p, attempt):
        key = f"hexarot-mc-{tag}-{p.run}-{attempt}"
        fut = client.submit(_dask_case, case, *submit_args(p), key=key, retries=1, pure=False)
        by_key[fut.key] = (p, attempt)
        return fut

    queue = iter(todo)
    window = 8 * max(1, sum(client.nthreads().values()))
    ac = as_completed([], loop=client.loop, with_results=False)
    for p in queue:
        ac.add(submit(p, 0))
        if ac.count() >= window:
            break
    stopped = False
    while not ac.is_empty():
        batch = ac.next_batch(block=True) if not stop else _next_polling(ac, stop)
        for fut in batch or ():
            p, attempt = by_key.pop(fut.key)
            if fut.status == "finished":
                row = fut.result()
                if row["run"] not in seen:
                    seen.add(row["run"])
                    keep(row)
            elif fut.status == "cancelled":
                continue
            elif not isinstance(exc := fut.exception(), KilledWorker):
                if isinstance(exc, HexarotError):
                    raise exc
                if p.run not in seen:
                    seen.add(p.run)
                    keep(_error_row(p, exc))
            elif attempt + 1 < DASK_ATTEMPTS:
                ac.add(submit(p, attempt + 1))
            else:
                lost(p, f"lost after {DASK_ATTEMPTS} attempts: {type(exc).__name__}: {exc}")
                seen.add(p.run)
            if not stopped:
                for q in queue:
                    ac.add(submit(q, 0))
                    break
        if stop is not None and stop() and not stopped:
            stopped = True
            queue = iter(())
            futs = list(ac.futures)
            ac.clear()
            client.cancel(futs)


def _next_polling(ac, stop):
    """The next batch of finished futures, waking every 0.2 s to poll ``stop``."""
    while not ac.is_empty():
        if stop():
            return []
        batch = ac.next_batch(block=False)
        if batch:
            return batch
        time.sleep(0.2)
    return []


def montecarlo(
    scenario,
    runs: int,
    controller: str = "smc",
    seed: int = 0,
    out: str | Path | None = None,
    uncertainty: UncertaintySet | None = None,
    jobs: int | None = None,
    dask=None,
    duration: float | None = None,
    torque_limit: float | None = TORQUE_LIMIT,
    stop: Callable[[], bool] | None = None,
    progress: Callable[[int, int, int], None] | None = None,
    figures: bool = True,
    case: Callable[..., dict] = run_case,
) -> MonteCarloResult:
    """``runs`` draws of ``uncertainty`` (default :class:`UncertaintySet`) from ``seed``, each
    through :func:`run_case`, on ``jobs`` local processes (default every core) or on the Dask
    cluster at ``dask`` (an address such as ``"tcp://host:8786"``, or a ``Client``), with the
    motors limited to ``torque_limit`` N m (default :data:`hexarot.studies.TORQUE_LIMIT`, the
    limit sized for a 60 kg payload that every claim is made under; ``None``: unlimited).

    The Dask address is checked and connected to before any file is written: an address that
    is malformed or takes no connection within seconds is refused
    (:class:`~hexarot.errors.InvalidInputError`) with ``out`` left untouched. A run whose
    local worker process dies is run again (:data:`LOCAL_ATTEMPTS`, as on Dask) or reported
    ``not run`` with cause ``worker died``; a run whose case raises an exception other than
    a HexarotError is a row that ended early with cause ``error``.

    With ``out``, rows are streamed to ``out/runs.csv`` and ``out/runs.parquet`` as they
    finish; at the end both are rewritten sorted by run, with a row for every run (those
    never run: ``status`` ``not run``), and ``summary.json`` and the figures are written.
    ``stop()`` (polled) interrupts: local runs under way end at their next sample
    (``interrupted``), Dask runs under way are cancelled (``not run``), and everything done is
    kept. ``progress(done, total, ended_early)`` is called as each run finishes.
    ``case`` replaces :func:`run_case` (same signature; picklable), for tests.
    """
    from .studies import _scenario

    sc = _scenario(scenario)
    _check_controller(controller)
    uncertainty = UncertaintySet() if uncertainty is None else uncertainty
    if isinstance(runs, bool) or not isinstance(runs, (int, np.integer)) or runs < 1:
        raise InvalidInputError(f"runs must be a whole number >= 1, got {runs!r}")
    if jobs is not None and (isinstance(jobs, bool) or not isinstance(jobs, (int, np.integer))
                             or jobs < 1):
        raise InvalidInputError(f"jobs must be a whole number >= 1, got {jobs!r}")
    if duration is not None and not (math.isfinite(duration) and duration > 0):
        raise InvalidInputError(f"duration must be > 0 s, got {duration!r}")
    if torque_limit is not None and not (math.isfinite(torque_limit) and torque_limit > 0):
        raise InvalidInputError(f"torque_limit must be > 0 N m, got {torque_limit!r}")
    params = draw(uncertainty, seed, int(runs))
    jobs = int(jobs or os.cpu_count() or 1)
    out = None if out is None else Path(out)
    done: dict[int, dict] = {}
    ended = [0]

    def keep(row: dict) -> None:
        if row["run"] in done:  # (a run that arrived twice is kept once)
            return
        done[row["run"]] = row
        ended[0] += row["status"] == ENDED_EARLY
        if stream is not None:
            stream.add(row)
        if progress is not None:
            progress(len(done), len(params), ended[0])

    def lost(p: RunParams, message: str) -> None:
        keep(_empty_row(p, NOT_RUN, "worker died", message))

    def submit_args(p):
        return (sc, controller, p, duration, torque_limit)

    # connected (or refused) before any file is made: a refusal leaves ``out`` as it was
    client, own = _dask_client(dask) if dask is not None else (None, False)
    try:
        if out is not None:
            from .recording import check_output_dir

            check_output_dir(out)
        stream = _StreamingTable(out) if out is not None else None
        try:
            if client is not None:
                _run_dask(params, submit_args, client, stop, keep, lost, case)
            else:
                _run_local(params, submit_args, jobs, stop, keep, lost, case)
        finally:
            if stream is not None:
                stream.close()
    finally:
        if own:
            client.close()
    interrupted = bool(stop is not None and stop())
    rows = tuple(done.get(p.run) or _empty_row(p, NOT_RUN, "interrupted",
                                               "not run (the sweep was interrupted)")
                 for p in params)
    summary = {
        "scenario": sc.name,
        "controller": controller,
        "seed": int(seed),
        "runs": len(rows),
        "duration_s": sc.duration if duration is None else float(duration),
        "torque_limit_Nm": torque_limit,  # (null: unlimited)
        "control_rate_hz": 1000.0,
        "model_platform_mass_kg": DEFAULT_GEOMETRY.platform_mass,
        "uncertainty": uncertainty.as_dict(),
        "backend": "dask" if dask is not None else f"local ({jobs} processes)",
        "interrupted": interrupted,
        **summarize_rows(rows),
    }
    files: list[Path] = []
    if out is not None:
        _write_table(rows, out / "runs.csv", out / "runs.parquet")
        (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
        files = [out / "runs.parquet", out / "runs.csv", out / "summary.json"]
        if figures:
            files += write_figures(rows, out, sc.name, controller)
    return MonteCarloResult(rows=rows, summary=summary, files=tuple(files),
                            interrupted=interrupted)
