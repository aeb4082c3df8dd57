"""The paths a layout is scored on: poses, trajectories or the paper's studies, and path
files (see :mod:`hexarot.rus6_design`)."""

from __future__ import annotations

import csv
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from .. import rus6, workspace
from ..design import study_paths
from ..errors import InvalidInputError
from ..trajectories import Trajectory

#: columns of a path file (``--paths``), any order, any case; others (e.g. ``t``) ignored
PATH_COLUMNS = ("X", "Y", "Z", "theta", "phi", "psi")


def as_paths(paths, duration: float = 4.0, samples: int = 801,
             desc: rus6.Rus6Description | None = None, sag: float = 0.04
             ) -> dict[str, np.ndarray]:
    """``{name: (N, 6) poses}`` from a mapping of names to ``(N, 6)`` poses, to
    :class:`~hexarot.trajectories.Trajectory` objects (sampled at ``samples`` times over
    ``duration`` s) or to ``(trajectory, duration)`` pairs; None: the paper's studies
    (:func:`hexarot.design.study_paths`, the step also sagged by ``sag`` m), with ``desc``
    about its reference pose and scaled to it (:func:`hexarot.workspace.study_poses`: the
    paper's studies themselves on the paper's machine)."""
    if paths is None:
        if desc is None:
            return study_paths(samples, sag)
        return workspace.study_poses(desc, samples, sag, "scaled")
    if not isinstance(paths, Mapping) or not paths:
        raise InvalidInputError("paths must be a non-empty mapping of names to (N, 6) poses or "
                                f"Trajectory objects, got {type(paths).__name__}")
    out = {}
    for name, value in paths.items():
        if not isinstance(name, str):
            raise InvalidInputError(f"path names must be strings, got {name!r}")
        if isinstance(value, tuple) and len(value) == 2 and isinstance(value[0], Trajectory):
            value = value[0].sample(float(value[1]), samples)[1]
        elif isinstance(value, Trajectory):
            value = value.sample(duration, samples)[1]
        try:
            out[name] = rus6._poses(value)
        except InvalidInputError as exc:
            raise InvalidInputError(f"path {name!r}: {exc}") from None
    return out


def read_path_csv(path: str | Path) -> tuple[str, np.ndarray]:
    """``(name, (N, 6) poses)`` of a path file: a CSV with a header naming the columns
    :data:`PATH_COLUMNS` (m, rad; any order and case, other columns ignored); the name is the
    file's stem. InvalidInputError names the file, and the row or column at fault."""
    path = Path(path)
    try:
        with path.open(newline="") as f:
            rows = list(csv.reader(f))
    except (OSError, UnicodeDecodeError) as exc:
        raise InvalidInputError(f"cannot read the path file {path}: {exc}") from None
    if not rows:
        raise InvalidInputError(f"{path} is empty; a path file has a header "
                                f"{','.join(PATH_COLUMNS)} and one pose per row")
    header = [h.strip().lower() for h in rows[0]]
    missing = [c for c in PATH_COLUMNS if c.lower() not in header]
    if missing:
        raise InvalidInputError(f"{path}: the header lacks the column(s) {missing}; a path file "
                                f"has the columns {list(PATH_COLUMNS)} (found {rows[0]})")
    cols = [header.index(c.lower()) for c in PATH_COLUMNS]
    poses = []
    for k, row in enumerate(rows[1:], start=2):
        if not any(cell.strip() for cell in row):
            continue
        try:
            poses.append([float(row[c]) for c in cols])
        except (IndexError, ValueError):
            raise InvalidInputError(f"{path}, line {k}: expected numbers in the columns "
                                    f"{list(PATH_COLUMNS)}, got {row}") from None
    if not poses:
        raise InvalidInputError(f"{path} has a header but no poses")
    try:
        return path.stem, rus6._poses(poses)
    except InvalidInputError as exc:
        raise InvalidInputError(f"{path}: {exc}") from None

