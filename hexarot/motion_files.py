"""A motion file: a CSV of task poses over time, read into a desired task path.

Columns: ``t`` (s, strictly increasing) and the task coordinates by name, ``x y z theta phi
psi`` for a pose task (m and rad, ``R = Rx(theta) Ry(phi) Rz(psi)``, the rus6 format's
convention) or ``x y z`` for a position task. Names are case-insensitive; ``roll``, ``pitch``,
``yaw`` are aliases of ``theta``, ``phi``, ``psi``. Other units by ``units=("mm", "deg")``.

The samples are interpolated to any time by a clamped cubic spline
(``scipy.interpolate.CubicSpline``, ``bc_type="clamped"``: twice continuously differentiable,
zero rate at the first and last sample, so a path starts and ends at rest); its first and
second derivatives are the desired rates and accelerations. Times count from the first
sample; before it the path holds it, after the last sample it holds the last. Blank lines and
lines starting with ``#`` are skipped.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .errors import InvalidInputError

__all__ = ["ALIASES", "LENGTH_UNITS", "ANGLE_UNITS", "TaskPath", "read_task_path",
           "read_task_rows"]

ALIASES = {"roll": "theta", "pitch": "phi", "yaw": "psi"}
LENGTH_UNITS = {"m": 1.0, "mm": 1e-3, "cm": 1e-2}
ANGLE_UNITS = {"rad": 1.0, "deg": np.pi / 180.0}


@dataclass(frozen=True)
class TaskPath:
    """Samples of a task path: ``t`` (n,) s and ``x`` (n, n_task) in SI units, by ``names``."""

    t: np.ndarray
    x: np.ndarray
    names: tuple[str, ...]

    @property
    def duration(self) -> float:
        return float(self.t[-1])

    def trajectory(self):
        """The :class:`~hexarot.control.mechanism.TaskTrajectory` of the clamped spline."""
        from scipy.interpolate import CubicSpline

        from .control.mechanism import TaskTrajectory

        spline = CubicSpline(self.t, self.x, axis=0, bc_type="clamped")
        d1, d2 = spline.derivative(1), spline.derivative(2)
        t0, t1 = float(self.t[0]), float(self.t[-1])

        def f(t):
            t = np.asarray(t, dtype=float)
            inside = (t > t0) & (t < t1)
            tc = np.clip(t, t0, t1)
            mask = inside[..., None]
            return spline(tc), np.where(mask, d1(tc), 0.0), np.where(mask, d2(tc), 0.0)

        return TaskTrajectory(f, len(self.names), vectorized=True)


def _column_map(header: list[str], names: tuple[str, ...], path: Path,
                need_t: bool = True) -> dict[str, int]:
    cols: dict[str, int] = {}
    for i, h in enumerate(header):
        key = h.strip().lower()
        name = ALIASES.get(key, key)
        if name in cols:
            raise InvalidInputError(
                f"{path}: columns {header[cols[name]]!r} and {h!r} both give {name!r} "
                f"(aliases {ALIASES}); keep one")
        cols[name] = i
    unused = [header[i] for n, i in cols.items() if n not in ("t", *names)]
    if unused:
        import warnings

        warnings.warn(f"{path}: columns {unused} are not the task's coordinates {list(names)} "
                      "nor t: ignored", stacklevel=3)
    missing = [n for n in (("t",) if need_t else ()) + names if n not in cols]
    if missing:
        raise InvalidInputError(
            f"{path}: missing columns {missing}; a motion file has 't' (s) and the task's "
            f"coordinates {list(names)} (aliases {ALIASES}); its columns are {header}")
    return cols


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def unit_scale(units: tuple[str, str], n: int) -> np.ndarray:
    """The factors (n,) that take task coordinates in ``units`` (length, angle) to SI: the
    first three lengths, the rest angles (InvalidInputError for a unit not known)."""
    length, angle = units
    if length not in LENGTH_UNITS or angle not in ANGLE_UNITS:
        raise InvalidInputError(f"units {units!r}: lengths are {list(LENGTH_UNITS)}, angles "
                                f"{list(ANGLE_UNITS)}")
    return np.array([LENGTH_UNITS[length] if i < 3 else ANGLE_UNITS[angle]
                     for i in range(n)])


def read_task_rows(path: str | Path, names, units: tuple[str, str] = ("m", "rad"),
                   need_t: bool = False) -> tuple[np.ndarray | None, np.ndarray]:
    """``(t or None, x)``: the rows of a motion file as they are (SI units; ``t`` as written,
    None when the file has no ``t`` column and ``need_t`` is False), for a task of
    coordinates ``names`` (the first three lengths, the rest angles); ``units``: (length,
    angle) among :data:`LENGTH_UNITS` and :data:`ANGLE_UNITS`."""
    path = Path(path)
    names = tuple(names)
    scale = unit_scale(units, len(names))
    if not path.is_file():
        raise InvalidInputError(f"no such motion file: {path}")
    numbered = [(k + 1, ln) for k, ln in enumerate(path.read_text().splitlines())
                if ln.strip() and not ln.lstrip().startswith("#")]
    line_no = [k for k, _ in numbered]  # (the file's own line numbers, for messages)
    lines = [ln for _, ln in numbered]
    if len(lines) < (3 if need_t else 2):
        raise InvalidInputError(f"{path}: a motion file needs a header and at least "
                                f"{2 if need_t else 1} row(s)")
    header = [h.strip() for h in lines[0].split(",")]
    cols = _column_map(header, names, path, need_t)
    rows = []
    for k, ln in enumerate(lines[1:], start=1):
        cells = ln.split(",")
        try:
            rows.append([float(v) for v in cells])
        except ValueError:
            bad = next(j for j, v in enumerate(cells) if not _is_number(v))
            name = header[bad] if bad < len(header) else f"#{bad + 1}"
            raise InvalidInputError(f"{path}: line {line_no[k]}, column {name!r}: "
                                    f"{cells[bad]!r} is not a number") from None
    rows = np.array(rows)
    if rows.ndim != 2 or rows.shape[1] != len(header) or not np.all(np.isfinite(rows)):
        raise InvalidInputError(f"{path}: every row needs {len(header)} finite numbers")
    t = rows[:, cols["t"]] if "t" in cols else None
    if t is not None:
        bad = np.flatnonzero(np.diff(t) <= 0)
        if bad.size:
            raise InvalidInputError(f"{path}: t must increase strictly; line "
                                    f"{line_no[int(bad[0]) + 2]} (t = {t[bad[0] + 1]:g}) "
                                    "does not")
    return t, rows[:, [cols[n] for n in names]] * scale


def read_task_path(path: str | Path, names, units: tuple[str, str] = ("m", "rad")
                   ) -> TaskPath:
    """The samples of the motion file ``path`` (with its ``t`` column) for a task of
    coordinates ``names``: see :func:`read_task_rows`."""
    t, x = read_task_rows(path, names, units, need_t=True)
    return TaskPath(t - t[0], x, tuple(names))
