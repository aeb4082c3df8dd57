"""The checks of a description's fields: numbers, arrays, rigid transforms, per-leg lengths
(DescriptionError naming the field; see :mod:`hexarot.rus6`)."""

from __future__ import annotations

import math

import numpy as np

from ..errors import DescriptionError

#: |R^T R - I| a motor pose or task offset may have (CAD exports round to ~1e-7); beyond
#: ROTATION_EXACT the rotation is replaced by the nearest one (SVD)
ROTATION_TOL, ROTATION_EXACT = 1e-6, 1e-12
#: the largest length (m) of a 6-RUS file that is not taken for millimetres
MAX_LENGTH = 20.0


def _number(v, what: str) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float, np.integer, np.floating)):
        raise DescriptionError(f"{what} must be a number, got {v!r}")
    if not math.isfinite(v):
        raise DescriptionError(f"{what} must be finite, got {v!r}")
    return float(v)


def _array(v, shape: tuple[int, ...], what: str) -> np.ndarray:
    try:
        a = np.asarray(v, dtype=float)
    except (TypeError, ValueError) as exc:
        raise DescriptionError(f"{what} must be numbers of shape {shape}, got {v!r}") from exc
    if a.shape != shape:
        raise DescriptionError(f"{what} must have shape {shape}, got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise DescriptionError(f"{what} has non-finite entries: {a.tolist()}")
    return a


def _rigid(v, what: str) -> np.ndarray:
    """A 4x4 rigid transform (rotation block orthonormal within ROTATION_TOL, det +1)."""
    t = _array(v, (4, 4), what)
    if np.abs(t[3] - [0.0, 0.0, 0.0, 1.0]).max() > 0.0:
        raise DescriptionError(f"{what}: the last row must be [0, 0, 0, 1], got {t[3].tolist()}")
    r = t[:3, :3]
    err = float(np.abs(r.T @ r - np.eye(3)).max())
    if err > ROTATION_TOL:
        raise DescriptionError(
            f"{what}: the rotation block is not orthonormal (|R^T R - I| = {err:.3g} > "
            f"{ROTATION_TOL:g}); its columns are the frame's x, y, z axes in the base frame")
    if np.linalg.det(r) < 0:
        raise DescriptionError(f"{what}: the rotation block is a reflection (det < 0); the "
                               "frame must be right-handed (z = x cross y)")
    if err > ROTATION_EXACT:
        u, _, vt = np.linalg.svd(r)
        t = t.copy()
        t[:3, :3] = u @ vt
    return t


def _tuple2(a: np.ndarray) -> tuple:
    return tuple(tuple(float(x) + 0.0 for x in row) for row in a)


def _per_leg(v, what: str) -> tuple[float, ...]:
    vals = [v] * 6 if np.ndim(v) == 0 else list(v)
    if len(vals) != 6:
        raise DescriptionError(f"{what} must be one value or six (one per leg), got {len(vals)}")
    out = []
    for i, x in enumerate(vals):
        x = _number(x, f"{what} (leg {i + 1})")
        if x <= 0.0:
            raise DescriptionError(f"{what} (leg {i + 1}) must be > 0 (m), got {x!r}")
        out.append(x)
    return tuple(out)
