"""The table on disk: ``runs.csv`` and ``runs.parquet``, streamed as the runs finish,
rewritten whole, and read back (see :mod:`hexarot.montecarlo`)."""

from __future__ import annotations

import csv
import os
import time
from collections.abc import Sequence
from pathlib import Path

from ..errors import InvalidInputError
from .rows import _BOOL, _INT, _STR, COLUMNS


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

