"""Results on disk as a run goes: ``trajectory.csv``, ``state.parquet`` and a decimated copy.

:class:`DiskSink` is a sink of :func:`hexarot.closed_loop.run_closed_loop`: each block of
samples is appended to

* ``trajectory.csv``: the columns of :func:`~hexarot.run_data.csv_column_names` for the
  run's task and motors (the paper machine's :data:`~hexarot.run_data.CSV_COLUMNS`; values in
  full precision, the shortest text that reads back to the same double; the closure residual
  is empty where it was not measured);
* ``state.parquet``: the full state, one row group per block: ``t``, the task coordinates,
  their rates, the desired ones and rates, the torques, the closure residual, and
  Pinocchio's ``q`` and ``v`` entry by entry (``q_<joint>``, ``v_<joint>``),

by a writer thread (pyarrow formats and compresses outside the GIL, on the other core),
while only a decimated copy (at most ``keep_points`` samples, every ``stride``-th) stays in
memory for the figures. Memory is bounded by a few blocks whatever the duration. What was
simulated up to an interruption or a failure is on disk when :meth:`DiskSink.finish`
returns.
"""

from __future__ import annotations

import math
import queue
import shutil
import threading
from collections.abc import Iterable, Iterator, Sequence
from pathlib import Path

import numpy as np

from .errors import OutputError
from .run_data import (
    Chunk,
    ClosedLoopResult,
    RunInfo,
    csv_column_names,
    csv_columns,
    result_from_chunks,
    state_column_names,
)

__all__ = ["DiskSink", "RunFolder", "write_csv_table", "read_csv_columns", "estimate_bytes",
           "check_output_dir",
           "CSV_BYTES_PER_ROW", "PARQUET_BYTES_PER_ROW"]

#: measured sizes per sample (1 kHz circle study, 40 s): trajectory.csv ~ 960 B (49 numbers
#: of up to 17 digits), state.parquet ~ 700 B (about 86 doubles, compressed); with margin
CSV_BYTES_PER_ROW = 1000
PARQUET_BYTES_PER_ROW = 800


def _csv_options():
    import pyarrow.csv as pacsv

    return pacsv.WriteOptions(include_header=True, quoting_style="none")


def _table(names: Sequence[str], columns: np.ndarray | Sequence[np.ndarray]):
    import pyarrow as pa

    cols = columns.T if isinstance(columns, np.ndarray) else columns
    # NaN becomes a null (an empty CSV field): "not measured", not a number
    return pa.table({n: pa.array(np.ascontiguousarray(c), from_pandas=True)
                     for n, c in zip(names, cols, strict=True)})


def write_csv_table(path: str | Path, names: Sequence[str], data: np.ndarray) -> Path:
    """Write ``data`` (N, len(names)) as a CSV file with a header (vectorised, pyarrow)."""
    import pyarrow.csv as pacsv

    path = Path(path)
    try:
        pacsv.write_csv(_table(names, data), str(path), write_options=_csv_options())
    except OSError as exc:
        raise OutputError(f"cannot write {path}: {exc}") from None
    return path


def read_csv_columns(path: str | Path, names: Sequence[str]) -> dict[str, np.ndarray]:
    """Columns of a ``trajectory.csv`` as float arrays (empty fields as NaN)."""
    import pyarrow as pa
    import pyarrow.csv as pacsv

    try:
        table = pacsv.read_csv(path, convert_options=pacsv.ConvertOptions(
            include_columns=list(names), column_types={n: pa.float64() for n in names}))
    except (OSError, pa.ArrowInvalid) as exc:
        raise OutputError(f"cannot read {path}: {exc}") from None
    return {n: table.column(n).to_numpy(zero_copy_only=False) for n in names}


def estimate_bytes(steps: int, parquet: bool = True) -> int:
    """Disk space a run of ``steps`` samples writes (trajectory.csv + state.parquet), bytes."""
    per = CSV_BYTES_PER_ROW + (PARQUET_BYTES_PER_ROW if parquet else 0)
    return int(steps + 1) * per


def _size(nbytes: float) -> str:
    for unit in ("B", "kB", "MB", "GB", "TB", "PB"):
        if nbytes < 1000 or unit == "PB":
            return f"{nbytes:.3g} {unit}"
        nbytes /= 1000
    return f"{nbytes:.3g} PB"  # pragma: no cover


def check_output_dir(out: str | Path, need_bytes: int | None = None) -> Path:
    """Make sure ``out`` is a folder hexarot can write (created if missing) with room for
    ``need_bytes``; raise :class:`OutputError` naming the path and the reason otherwise.
    Called before simulating, so that a long run is not lost to an unwritable folder."""
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise OutputError(f"--out {out} exists and is not a folder")
    if need_bytes is not None:  # before creating anything
        existing = out.absolute()
        while not existing.exists() and existing != existing.parent:
            existing = existing.parent
        try:
            usage = shutil.disk_usage(existing)
            # a pseudo file system (/proc, /sys) reports no size at all: the write test
            # below says what is wrong there
            free = usage.free if usage.total > 0 else None
        except OSError:
            free = None
        if free is not None and need_bytes > free:
            raise OutputError(
                f"the run would write about {_size(need_bytes)} to {out} and only "
                f"{_size(free)} is free there: shorten the run or choose another folder")
    try:
        out.mkdir(parents=True, exist_ok=True)
        probe = out / ".hexarot-write-test"
        probe.write_bytes(b"")
        probe.unlink()
    except OSError as exc:
        raise OutputError(f"--out {out} cannot be written: {exc.strerror or exc}") from None
    return out


class DiskSink:
    """Streams a closed-loop run to ``out`` (see the module docstring).

    Args:
        out: folder (must exist and be writable).
        keep_points: most samples kept in memory for the figures (decimated by a stride
            fixed from the run's length; the last sample is always kept).
        observers: objects with ``update(chunk)`` fed every block in order (and
            ``start(info)`` when the run starts, if they have it), e.g. a
            :class:`~hexarot.run_summary.RunSummary`.
        parquet: also write ``state.parquet``.
    """

    def __init__(self, out: str | Path, keep_points: int = 50_000,
                 observers: Iterable = (), parquet: bool = True):
        self.out = Path(out)
        self.csv_path = self.out / "trajectory.csv"
        self.parquet_path = self.out / "state.parquet" if parquet else None
        self.keep_points = int(keep_points)
        self.observers = list(observers)
        self.rows = 0
        self.stride = 1
        self._kept: list[Chunk] = []
        self._last: Chunk | None = None
        self._queue: queue.Queue = queue.Queue(maxsize=2)
        self._thread: threading.Thread | None = None
        self._error: BaseException | None = None
        self._state_names: tuple[str, ...] = ()
        self._csv_names: tuple[str, ...] = ()
        self._task_names: tuple[str, ...] = ()

    # ---- the sink protocol -----------------------------------------------------------
    def start(self, info: RunInfo) -> None:
        self.stride = max(1, math.ceil((info.steps + 1) / self.keep_points))
        self._state_names = state_column_names(info)
        self._csv_names = csv_column_names(info.task_names, info.motor_names)
        self._task_names = tuple(info.task_names)
        for obs in self.observers:
            if hasattr(obs, "start"):
                obs.start(info)
        self._thread = threading.Thread(target=self._writer, name="hexarot-writer",
                                        daemon=True)
        self._thread.start()

    def write(self, chunk: Chunk) -> None:
        self._raise_if_failed()
        for obs in self.observers:
            obs.update(chunk)
        self.rows += len(chunk)
        first = (-chunk.start) % self.stride
        if first < len(chunk):
            self._kept.append(_take(chunk, slice(first, None, self.stride)))
        self._last = chunk
        self._queue.put(chunk)

    def finish(self, info, status, cause, failure_time, saturated_steps) -> ClosedLoopResult:
        self._queue.put(None)
        if self._thread is not None:
            self._thread.join()
        self._raise_if_failed()
        kept = self._kept
        last = self._last
        if last is not None and (last.start + len(last) - 1) % self.stride:
            kept = [*kept, _take(last, slice(len(last) - 1, None))]  # always the end

        return result_from_chunks(kept, info, status, cause, failure_time, saturated_steps,
                                  {"decimation": self.stride, "samples": self.rows,
                                   "files": [str(p) for p in self.files]})

    # ---- reading back ----------------------------------------------------------------
    @property
    def files(self) -> list[Path]:
        return [self.csv_path] + ([self.parquet_path] if self.parquet_path else [])

    def poses(self, batch_rows: int = 65_536) -> Iterator[tuple[np.ndarray, np.ndarray]]:
        """``(t, pose)`` of every sample again, block by block, from the files written
        (``pose``: the task coordinates)."""
        names = ["t", *self._task_names]
        width = len(names)
        if self.parquet_path is not None:
            import pyarrow.parquet as pq

            pf = pq.ParquetFile(self.parquet_path)
            for b in pf.iter_batches(batch_size=batch_rows, columns=names):
                cols = [b.column(i).to_numpy(zero_copy_only=False) for i in range(width)]
                yield cols[0], np.column_stack(cols[1:])
            return
        import pyarrow.csv as pacsv

        reader = pacsv.open_csv(self.csv_path, read_options=pacsv.ReadOptions(
            block_size=1 << 22), convert_options=pacsv.ConvertOptions(
            include_columns=names))
        for b in reader:
            cols = [b.column(i).to_numpy(zero_copy_only=False) for i in range(width)]
            yield cols[0], np.column_stack(cols[1:])

    # ---- the writer thread -----------------------------------------------------------
    def _raise_if_failed(self) -> None:
        if self._error is not None:
            err, self._error = self._error, None
            raise OutputError(f"writing the results to {self.out} failed: {err}") from err

    def _writer(self) -> None:
        import pyarrow.csv as pacsv
        import pyarrow.parquet as pq

        csv_writer = parquet_writer = None
        try:
            while (chunk := self._queue.get()) is not None:
                table = _table(self._csv_names, csv_columns(chunk))
                if csv_writer is None:
                    csv_writer = pacsv.CSVWriter(str(self.csv_path), table.schema,
                                                 write_options=_csv_options())
                csv_writer.write_table(table)
                if self.parquet_path is not None:
                    state = _table(self._state_names, [
                        chunk.t, *chunk.pose.T, *chunk.pose_rate.T, *chunk.desired.T,
                        *chunk.desired_rate.T, *chunk.tau.T, chunk.closure_residual,
                        *chunk.q.T, *chunk.v.T])
                    if parquet_writer is None:
                        parquet_writer = pq.ParquetWriter(str(self.parquet_path),
                                                          state.schema)
                    parquet_writer.write_table(state)
        except BaseException as exc:  # reported to the main thread
            self._error = exc
            while self._queue.get() is not None:
                pass
        finally:
            for w in (csv_writer, parquet_writer):
                if w is not None:
                    try:
                        w.close()
                    except Exception as exc:  # noqa: BLE001 (a disk error on close)
                        self._error = self._error or exc


class RunFolder:
    """The files of one run of any machine in ``out``: ``trajectory.csv`` and
    ``state.parquet`` as it goes (:attr:`sink`, a :class:`DiskSink`), then ``summary.json``
    (:meth:`finish`, the :class:`~hexarot.run_summary.RunSummary` of the run against
    ``study``: one of the paper's scenarios or a :class:`~hexarot.run_summary.Study`).

    Give :attr:`sink` to the loop (``run_closed_loop(..., sink=folder.sink)`` or
    ``run_mechanism_loop(..., sink=folder.sink)``), then ``folder.finish(result)``. The
    folder is created if missing, and checked writable here, before anything runs
    (:func:`check_output_dir`; ``need_bytes``: the room the run needs, see
    :func:`estimate_bytes`).
    """

    def __init__(self, out: str | Path, study, keep_points: int = 50_000,
                 parquet: bool = True, need_bytes: int | None = None):
        from .run_summary import RunSummary

        self.out = check_output_dir(out, need_bytes)
        self.summary = RunSummary(study)
        self.sink = DiskSink(out, keep_points, observers=[self.summary], parquet=parquet)
        self.summary_path = self.out / "summary.json"

    def finish(self, result: ClosedLoopResult) -> dict:
        """Write ``summary.json`` for the finished run; returns the summary."""
        import json

        summary = self.summary.result(result, self.sink.poses)
        try:
            self.summary_path.write_text(json.dumps(summary, indent=2) + "\n")
        except OSError as exc:
            raise OutputError(f"writing {self.summary_path} failed: {exc}") from exc
        return summary

    @property
    def files(self) -> list[Path]:
        """The files written: trajectory.csv, state.parquet (if asked) and summary.json."""
        return [*self.sink.files, self.summary_path]


def _take(chunk: Chunk, sl: slice) -> Chunk:
    # copies: a strided view would keep the whole block alive (memory growing with duration)
    fields = {name: getattr(chunk, name)[sl].copy() for name in (
        "t", "q", "v", "tau", "desired", "desired_rate", "pose", "pose_rate", "motor_angles",
        "motor_rates", "S", "closure_residual")}
    start = chunk.start + (sl.start or 0)
    return Chunk(start=start, **fields)
