"""Constant-orientation slices and the workspace volume (see :mod:`hexarot.workspace`)."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from .. import rus6
from ..errors import InvalidInputError
from .admissible import LENGTH_SCALE, VOLUME_WARNING, admissibility


# ---- slices and volume ------------------------------------------------------------------------
@dataclass(frozen=True)
class Slice:
    """A constant-orientation slice at height ``z``: ``x`` (nx,), ``y`` (ny,) grid, and
    ``(ny, nx)`` arrays ``ok``, ``reach_ratio`` (worst leg), ``condition``."""

    z: float
    orientation: tuple[float, float, float]
    x: np.ndarray
    y: np.ndarray
    ok: np.ndarray
    reach_ratio: np.ndarray
    condition: np.ndarray


def _orientation(desc, orientation) -> np.ndarray:
    o = np.array(desc.reference_pose[3:] if orientation is None else orientation, dtype=float)
    if o.shape != (3,) or not np.all(np.isfinite(o)):
        raise InvalidInputError(f"orientation is [theta phi psi] (rad), got {orientation!r}")
    return o


def constant_orientation_slice(desc: rus6.Rus6Description, z: float | None = None,
                               orientation=None, grid=(101, 101),
                               bounds: tuple[tuple[float, float], tuple[float, float]] | None
                               = None, max_condition: float | None = 1e3,
                               length_scale: float = LENGTH_SCALE) -> Slice:
    """Admissible poses on an x-y grid at height ``z`` (default the reference's) and fixed
    ``orientation`` (default the reference's). ``grid`` ``(nx, ny)``; ``bounds`` ``((x0, x1),
    (y0, y1))`` m, default :func:`position_bounds`'s. One vectorised IK over the grid."""
    o = _orientation(desc, orientation)
    z = float(desc.reference_pose[2] if z is None else z)
    box = position_bounds(desc) if bounds is None else np.asarray(bounds, dtype=float)
    nx, ny = (int(g) for g in grid)
    if nx < 2 or ny < 2:
        raise InvalidInputError(f"grid needs >= 2 points per axis, got {grid!r}")
    x = np.linspace(box[0][0], box[0][1], nx)
    y = np.linspace(box[1][0], box[1][1], ny)
    gx, gy = np.meshgrid(x, y)
    poses = np.column_stack([gx.ravel(), gy.ravel(), np.full(gx.size, z),
                             np.broadcast_to(o, (gx.size, 3))])
    adm = admissibility(desc, poses, max_condition, length_scale)
    return Slice(z, tuple(float(v) for v in o), x, y, adm.ok.reshape(ny, nx),
                 adm.reach_ratio.reshape(ny, nx), adm.condition.reshape(ny, nx))


def position_bounds(desc: rus6.Rus6Description) -> np.ndarray:
    """``(3, 2)`` box holding every reachable task origin, at any orientation: the anchor is
    within ``l + l'`` of its motor origin and the task origin within ``|anchor - task|`` of
    it, so each leg confines the origin to a ball; the box is the intersection of theirs."""
    m = desc.motor_matrices
    off = desc.task_matrix[:3, 3]
    rad = (np.array(desc.crank_length) + np.array(desc.rod_length)
           + np.linalg.norm(desc.anchors - off, axis=1))
    lo = (m[:, :3, 3] - rad[:, None]).max(axis=0)
    hi = (m[:, :3, 3] + rad[:, None]).min(axis=0)
    return np.column_stack([lo, hi])


@dataclass(frozen=True)
class Volume:
    """Constant-orientation workspace volume by grid count: ``volume`` = admissible cell
    centres x cell volume (m^3); ``error`` the sampling error's scale: half the cells on
    the boundary (admissible with an inadmissible face neighbour, or the reverse: each
    crossing marks two) times the cell volume -- every cell the boundary cuts may be
    counted wholly in or out. It bounds the error when the grid resolves the boundary
    (no feature thinner than a cell); it shrinks as 1/n. ``fitted``: ``bounds`` is a box
    fitted to the region by a first pass (:func:`workspace_volume`'s ``fit``)."""

    volume: float
    error: float
    cells: int
    boundary_cells: int
    n: tuple[int, int, int]
    bounds: tuple[tuple[float, float], ...]
    orientation: tuple[float, float, float]
    fitted: bool = False

    @property
    def relative_error(self) -> float:
        """``error / volume`` (inf for an empty region)."""
        return self.error / self.volume if self.volume > 0 else math.inf


def workspace_volume(desc: rus6.Rus6Description, orientation=None, bounds=None, n=40,
                     max_condition: float | None = 1e3, length_scale: float = LENGTH_SCALE,
                     connected: bool = True, fit: bool = False) -> Volume:
    """Volume of the admissible task origins at fixed ``orientation`` (default the
    reference's) inside ``bounds`` (``(3, 2)`` m, default :func:`position_bounds`), on a grid
    of ``n`` (or ``(nx, ny, nz)``) cell centres. ``connected``: only the cells face-connected
    to the one holding the reference position (the region the machine can move through
    without leaving the workspace; collisions are not modelled, and e.g. the platform
    passing below its motors is a separate region); no cells if that is outside
    ``bounds``.

    ``fit``: when the counted region spans less than half of ``bounds`` along some axis (a
    small machine, or one its motor limits confine, in its reach box), count again with the
    same ``n`` in the region's bounding box grown by one cell each way (within ``bounds``):
    cells at least twice as fine along that axis, so at least half the error scale, for one
    more pass. Parts of the region thinner than a first-pass cell beyond that box are lost."""
    o = _orientation(desc, orientation)
    box = position_bounds(desc) if bounds is None else np.asarray(bounds, dtype=float)
    if box.shape != (3, 2) or not np.all(box[:, 1] > box[:, 0]):
        raise InvalidInputError(f"bounds must be [[x0, x1], [y0, y1], [z0, z1]] with x0 < x1..."
                                f", got {np.asarray(bounds).tolist()}")
    ns = (int(n),) * 3 if np.ndim(n) == 0 else tuple(int(v) for v in n)
    if len(ns) != 3 or min(ns) < 2:
        raise InvalidInputError(f"n must be >= 2 (or three such), got {n!r}")
    vol = _count_volume(desc, o, box, ns, max_condition, length_scale, connected)
    if not (fit and vol[0].any()):
        return vol[1]
    ok, h = vol[0], (box[:, 1] - box[:, 0]) / np.array(ns)
    idx = np.argwhere(ok)
    lo, hi = idx.min(axis=0), idx.max(axis=0) + 1
    if not np.any(hi - lo < 0.5 * np.array(ns)):
        return vol[1]
    lo, hi = np.maximum(lo - 1, 0), np.minimum(hi + 1, ns)
    fitted = np.column_stack([np.where(lo == 0, box[:, 0], box[:, 0] + lo * h),
                              np.where(hi == np.array(ns), box[:, 1], box[:, 0] + hi * h)])
    return dataclasses.replace(_count_volume(desc, o, fitted, ns, max_condition,
                                             length_scale, connected)[1], fitted=True)


def _count_volume(desc, o, box, ns, max_condition, length_scale, connected
                  ) -> tuple[np.ndarray, Volume]:
    """``(ok cells, Volume)`` of one grid count (:func:`workspace_volume`)."""
    h = (box[:, 1] - box[:, 0]) / np.array(ns)
    axes = [box[i, 0] + (np.arange(ns[i]) + 0.5) * h[i] for i in range(3)]
    g = np.meshgrid(*axes, indexing="ij")
    poses = np.column_stack([g[0].ravel(), g[1].ravel(), g[2].ravel(),
                             np.broadcast_to(o, (g[0].size, 3))])
    ok = admissibility(desc, poses, max_condition, length_scale).ok.reshape(ns)
    if connected:
        from scipy.ndimage import label

        home = np.floor((np.array(desc.reference_pose[:3]) - box[:, 0]) / h).astype(int)
        labels, _ = label(ok)
        inside = np.all((home >= 0) & (home < np.array(ns)))
        ok = (labels == labels[tuple(home)]) & ok if inside else np.zeros(ns, dtype=bool)
    edge = np.zeros(ns, dtype=bool)
    for ax in range(3):
        diff = np.diff(ok, axis=ax)
        sl_a = [slice(None)] * 3
        sl_b = [slice(None)] * 3
        sl_a[ax] = slice(None, -1)
        sl_b[ax] = slice(1, None)
        edge[tuple(sl_a)] |= diff
        edge[tuple(sl_b)] |= diff
    dv = float(np.prod(h))
    cells, nb = int(ok.sum()), int(edge.sum())
    return ok, Volume(cells * dv, 0.5 * nb * dv, cells, nb, ns,
                      tuple(map(tuple, box.tolist())), tuple(float(v) for v in o))


def format_volume(vol: Volume, what: str = "volume") -> str:
    """``what: V unit (sampling error scale E, n^3 grid[, in a box fitted to the region])``,
    in litres from 1 litre, else cm^3 (mm^3 below 1 cm^3); a second line warns when the
    error scale exceeds :data:`VOLUME_WARNING` of the volume."""
    v, e = vol.volume, vol.error
    grid = f"{vol.n[0]}^3" if len(set(vol.n)) == 1 else "x".join(map(str, vol.n))
    if v >= 1e-3:
        text = f"{what}: {v * 1e3:.1f} litres (sampling error scale {e * 1e3:.1f}, {grid} grid"
    else:
        f, unit = (1e6, "cm^3") if v >= 1e-6 else (1e9, "mm^3")
        text = (f"{what}: {v * f:.1f} {unit} (sampling error scale {e * f:.1f} {unit}, {grid} "
                "grid")
    if vol.fitted:
        size = "x".join(f"{d:.0f}" for d in np.ptp(np.array(vol.bounds), axis=1) * 1e3)
        text += f", in a {size} mm box fitted to the region"
    text += ")"
    if vol.relative_error > VOLUME_WARNING:
        rel = ("no admissible cell" if vol.volume == 0 else
               f"the sampling error scale is {100 * vol.relative_error:.0f} % of the volume")
        text += (f"\nwarning: {rel} (over {100 * VOLUME_WARNING:.0f} %): the grid resolves "
                 "this region coarsely; more cells per side (--n) shrink the scale as 1/n")
    return text


