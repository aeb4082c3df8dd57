"""The orientation workspace at a point, in tilt-and-torsion angles (see
:mod:`hexarot.workspace`)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .. import rus6
from ..errors import InvalidInputError
from ..geometry import euler_to_rotation
from .admissible import LENGTH_SCALE, _reference_det, admissibility
from .ranges import AxisLimit, _reason
from .volume import _orientation


# ---- orientation workspace at a point ---------------------------------------------------------
def tilt_torsion_to_rotation(azimuth, tilt, torsion) -> np.ndarray:
    """Rotation(s) ``(..., 3, 3)`` of tilt-and-torsion angles (rad; Bonev & Ryu, "A new approach
    to orientation workspace analysis of 6-DOF parallel manipulators", Mech. Mach. Theory 36
    (2001) 15-28; Bonev, Zlatanov & Gosselin, "Advantages of the modified Euler angles in the
    design and control of PKMs", PKM 2002): ``R = Rz(azimuth) Ry(tilt) Rz(torsion - azimuth)``.

    ``R = T Rz(torsion)`` with ``T`` the turn by ``tilt`` about the horizontal axis
    ``(-sin azimuth, cos azimuth, 0)``: the platform turns by ``torsion`` about its own normal,
    then its normal tilts by ``tilt`` towards ``(cos azimuth, sin azimuth, 0)``."""
    a, t, s = np.broadcast_arrays(*(np.asarray(v, dtype=float) for v in (azimuth, tilt, torsion)))
    z = np.zeros_like(a)
    rz = euler_to_rotation(np.stack([z, z, a], axis=-1))
    ry = euler_to_rotation(np.stack([z, t, z], axis=-1))
    rs = euler_to_rotation(np.stack([z, z, s - a], axis=-1))
    return rz @ ry @ rs


def rotation_to_tilt_torsion(rotation) -> np.ndarray:
    """``(..., 3)`` ``[azimuth, tilt, torsion]`` of rotation(s): tilt in ``[0, pi]``, azimuth
    and torsion in ``(-pi, pi]``; at zero tilt the azimuth is 0 (it is undefined)."""
    r = np.asarray(rotation, dtype=float)
    tilt = np.arccos(np.clip(r[..., 2, 2], -1.0, 1.0))
    flat = np.hypot(r[..., 0, 2], r[..., 1, 2]) < 1e-12
    az = np.where(flat, 0.0, np.arctan2(r[..., 1, 2], r[..., 0, 2]))
    tor = np.where(flat, np.arctan2(r[..., 1, 0], r[..., 0, 0]),
                   az + np.arctan2(r[..., 2, 1], -r[..., 2, 0]))
    tor = np.pi - (np.pi - tor) % (2.0 * np.pi)
    return np.stack([az, tilt, tor], axis=-1)


def rotation_to_pose_angles(rotation) -> np.ndarray:
    """``(..., 3)`` pose angles ``[theta phi psi]`` (``R = Rx Ry Rz``) of rotation(s), ``|phi| <=
    pi/2``; at ``phi = +-pi/2`` (gimbal lock: only ``theta +- psi`` is defined) ``theta = 0``.
    ``euler_to_rotation`` of the result gives the rotation back to round-off everywhere."""
    r = np.asarray(rotation, dtype=float)
    phi = np.arcsin(np.clip(r[..., 0, 2], -1.0, 1.0))
    lock = np.hypot(r[..., 1, 2], r[..., 2, 2]) < 1e-9
    theta = np.where(lock, 0.0, np.arctan2(-r[..., 1, 2], r[..., 2, 2]))
    psi = np.where(lock, np.arctan2(r[..., 1, 0], r[..., 1, 1]),
                   np.arctan2(-r[..., 0, 1], r[..., 0, 0]))
    return np.stack([theta, phi, psi], axis=-1)


def _march(desc, pose_of, n_rays: int, span: float, step: float, tolerance: float,
           max_condition, length_scale: float, block: int = 128):
    """First inadmissible parameter along ``n_rays`` rays ``pose_of(ray (k,), t (k,)) -> (k, 6)``
    that start admissible at ``t = 0``: samples every ``step`` up to ``span`` (blocks of
    ``block`` samples, rays dropped once they fail), then bisection of every first failing
    interval at once to ``tolerance`` -- the same samples and bisection as
    :func:`axis_ranges`. Returns ``(lo (n,), reasons, legs)``: ``lo`` the last admissible
    parameter found (``span`` and reason "span" where nothing failed)."""
    t = np.minimum(np.arange(1, int(math.ceil(span / step)) + 1) * step, span)
    first = np.full(n_rays, -1)
    alive = np.arange(n_rays)
    for b0 in range(0, t.size, block):
        tb = t[b0:b0 + block]
        ok = admissibility(desc, pose_of(np.repeat(alive, tb.size), np.tile(tb, alive.size)),
                           max_condition, length_scale).ok.reshape(alive.size, tb.size)
        hit = ~ok.all(axis=1)
        first[alive[hit]] = b0 + np.argmin(ok[hit], axis=1)
        alive = alive[~hit]
        if alive.size == 0:
            break
    act = np.flatnonzero(first >= 0)
    lo = np.full(n_rays, float(span))
    hi = np.full(n_rays, float(span))
    lo[act] = np.where(first[act] > 0, t[np.maximum(first[act] - 1, 0)], 0.0)
    hi[act] = t[first[act]]
    while True:  # lo admissible, hi not
        w = act[hi[act] - lo[act] > tolerance]
        if w.size == 0:
            break
        mid = 0.5 * (lo[w] + hi[w])
        ok = admissibility(desc, pose_of(w, mid), max_condition, length_scale).ok
        lo[w[ok]] = mid[ok]
        hi[w[~ok]] = mid[~ok]
    reasons: list[str] = ["span"] * n_rays
    legs: list[int | None] = [None] * n_rays
    if act.size:
        adm = admissibility(desc, pose_of(act, hi[act]), max_condition, length_scale)
        ref_sign = np.sign(_reference_det(desc, length_scale))
        for j, ray in enumerate(act):
            reasons[ray], legs[ray] = _reason(desc, adm, j, ref_sign, max_condition)
    return lo, tuple(reasons), tuple(legs)


@dataclass(frozen=True)
class OrientationBox:
    """Admissible orientations at a fixed position in a box of pose angles ``[theta phi psi]``
    (``R = Rx Ry Rz``) about ``center``, ``n`` cell centres per axis.

    ``fraction`` is the admissible share of the cells; ``volume`` that share of
    ``box_volume`` (rad^3, in these angles), ``error`` half the boundary cells' volume (as
    :class:`Volume`). ``so3_fraction``: the admissible orientations' share of all rotations
    under the invariant (Haar) measure, ``cos(phi) dtheta dphi dpsi`` for these angles over
    ``8 pi^2`` -- independent of the angle convention, unlike ``volume`` --, ``so3_error``
    its sampling error scale (half the boundary cells' measure). ``connected``: only the
    cells joined to the centre's were counted. ``ok`` ``n``-shaped,
    indexed ``[theta, phi, psi]``; ``axes`` the three cell-centre arrays."""

    position: tuple[float, float, float]
    center: tuple[float, float, float]
    half_width: tuple[float, float, float]
    n: tuple[int, int, int]
    connected: bool
    fraction: float
    box_volume: float
    volume: float
    error: float
    boundary_cells: int
    so3_fraction: float
    so3_error: float
    ok: np.ndarray
    axes: tuple[np.ndarray, np.ndarray, np.ndarray]

    def to_dict(self) -> dict:
        return {"position": list(self.position), "center": list(self.center),
                "half_width": list(self.half_width), "n": list(self.n),
                "connected": self.connected,
                "fraction": self.fraction, "box_volume_rad3": self.box_volume,
                "volume_rad3": self.volume, "error_rad3": self.error,
                "boundary_cells": self.boundary_cells, "so3_fraction": self.so3_fraction,
                "so3_error": self.so3_error}


def _position(desc, position) -> np.ndarray:
    x = np.array(desc.reference_pose[:3] if position is None else position, dtype=float)
    if x.shape != (3,) or not np.all(np.isfinite(x)):
        raise InvalidInputError(f"position is [x y z] (m), got {position!r}")
    return x


def orientation_box(desc: rus6.Rus6Description, position=None, center=None,
                    half_width=None, n=21, max_condition: float | None = 1e3,
                    length_scale: float = LENGTH_SCALE, connected: bool = True
                    ) -> OrientationBox:
    """Admissible orientations at ``position`` (default the reference's) on an ``n`` (or
    ``(n_theta, n_phi, n_psi)``) cell-centred grid of pose angles ``center +- half_width``
    (``half_width`` default ``(pi, pi/2 - |phi_c|, pi)`` about the reference orientation:
    every orientation once when its phi is 0, so ``so3_fraction`` is the share of all
    orientations the machine takes there). The phi range must stay within +-pi/2 and
    theta's and psi's within +-pi of the centre, so that no orientation is counted twice.
    ``connected``: only the cells face-connected to the one holding ``center`` (the
    orientations reachable by turning without leaving the workspace; the box's faces at
    +-pi are not joined, and collisions are not modelled)."""
    x = _position(desc, position)
    c = _orientation(desc, center)
    if half_width is None:
        half_width = (math.pi, max(math.pi / 2 - abs(float(c[1])), 1e-9), math.pi)
    hw = np.broadcast_to(np.asarray(half_width, dtype=float), (3,)).copy()
    ns = (int(n),) * 3 if np.ndim(n) == 0 else tuple(int(v) for v in n)
    if not (np.all(np.isfinite(hw)) and np.all(hw > 0) and hw[0] <= math.pi
            and hw[2] <= math.pi and abs(c[1]) + hw[1] <= math.pi / 2 + 1e-12):
        raise InvalidInputError(
            f"half_width {hw.tolist()} about {c.tolist()}: each > 0, theta and psi <= pi, and "
            "|phi centre| + phi half-width <= pi/2 (beyond, the angles cover orientations twice)")
    if len(ns) != 3 or min(ns) < 1:
        raise InvalidInputError(f"n must be >= 1 (or three such), got {n!r}")
    h = 2.0 * hw / np.array(ns)
    axes = tuple(c[i] - hw[i] + (np.arange(ns[i]) + 0.5) * h[i] for i in range(3))
    g = np.meshgrid(*axes, indexing="ij")
    poses = np.column_stack([np.broadcast_to(x, (g[0].size, 3)), g[0].ravel(), g[1].ravel(),
                             g[2].ravel()])
    ok = admissibility(desc, poses, max_condition, length_scale).ok.reshape(ns)
    if connected:
        from scipy.ndimage import label

        home = tuple(min(int((c[i] - axes[i][0]) / h[i] + 0.5), ns[i] - 1) for i in range(3))
        labels, _ = label(ok)
        ok = (labels == labels[home]) & ok
    edge = np.zeros(ns, dtype=bool)
    for ax in range(3):
        if ns[ax] < 2:
            continue
        diff = np.diff(ok, axis=ax)
        a = [slice(None)] * 3
        b = [slice(None)] * 3
        a[ax], b[ax] = slice(None, -1), slice(1, None)
        edge[tuple(a)] |= diff
        edge[tuple(b)] |= diff
    cell = float(np.prod(h))
    # the invariant measure of a cell, exactly: h_theta h_psi (sin phi_hi - sin phi_lo)
    w_phi = np.sin(axes[1] + h[1] / 2) - np.sin(axes[1] - h[1] / 2)
    so3 = 8.0 * math.pi**2
    haar = float((ok.sum(axis=(0, 2)) * w_phi).sum() * h[0] * h[2]) / so3
    haar_err = 0.5 * float((edge.sum(axis=(0, 2)) * w_phi).sum() * h[0] * h[2]) / so3
    box = float(np.prod(2.0 * hw))
    frac = float(ok.mean())
    return OrientationBox(tuple(float(v) for v in x), tuple(float(v) for v in c),
                          tuple(float(v) for v in hw), ns, bool(connected), frac, box,
                          frac * box, 0.5 * int(edge.sum()) * cell, int(edge.sum()), haar,
                          haar_err, ok, axes)


@dataclass(frozen=True)
class OrientationWorkspace:
    """Orientations admissible at a fixed ``position``, in tilt-and-torsion angles
    (:func:`tilt_torsion_to_rotation`) about the orientation ``R0`` (pose angles
    ``orientation``): ``R = R0 Rz(az) Ry(tilt) Rz(torsion - az)``.

    ``max_tilt[i]`` (rad) is how far the platform tilts towards ``azimuth[i]`` at torsion
    ``torsion`` before the pose stops being admissible, stopped by ``tilt_reason[i]`` (one of
    :data:`REASONS`) at leg ``tilt_leg[i]`` (1-6 or None); ``torsion_limits`` the two
    :class:`AxisLimit` (axis "torsion", ``travel`` signed, ``value`` absolute pose angle psi)
    of torsion alone at zero tilt; ``box`` an :class:`OrientationBox` (or None)."""

    position: tuple[float, float, float]
    orientation: tuple[float, float, float]
    torsion: float
    max_condition: float
    tolerance: float
    azimuth: np.ndarray
    max_tilt: np.ndarray
    tilt_reason: tuple[str, ...]
    tilt_leg: tuple[int | None, ...]
    torsion_limits: tuple[AxisLimit, AxisLimit]
    box: OrientationBox | None

    @property
    def min_tilt(self) -> tuple[float, float]:
        """``(tilt, azimuth)``: the tilt reachable towards every sampled azimuth, and where
        it is least."""
        i = int(np.argmin(self.max_tilt))
        return float(self.max_tilt[i]), float(self.azimuth[i])

    def describe(self) -> str:
        deg = 180.0 / math.pi
        t, a = self.min_tilt
        i = int(np.argmax(self.max_tilt))
        lo, hi = self.torsion_limits
        why = {r: self.tilt_reason.count(r) for r in dict.fromkeys(self.tilt_reason)}
        rows = [f"orientation workspace at {np.round(self.position, 6).tolist()} m "
                f"(condition < {self.max_condition:g}), tilt-and-torsion angles:",
                f"  max tilt at torsion {self.torsion * deg:.1f} deg: {t * deg:.2f} deg in every "
                f"direction (least towards azimuth {a * deg:.0f} deg), up to "
                f"{self.max_tilt[i] * deg:.2f} deg towards {self.azimuth[i] * deg:.0f} deg; "
                f"stopped by {', '.join(f'{k} x{v}' for k, v in why.items())}",
                f"  torsion at zero tilt: {lo.travel * deg:.2f} deg ({lo.reason}"
                + ("" if lo.leg is None else f" leg {lo.leg}") + f") to +{hi.travel * deg:.2f} "
                f"deg ({hi.reason}" + ("" if hi.leg is None else f" leg {hi.leg}") + ")"]
        if self.box is not None:
            b = self.box
            hw = np.round(np.array(b.half_width) * deg, 1).tolist()
            rows.append(f"  box of pose angles +-{hw} deg: {100 * b.fraction:.1f} % admissible "
                        f"({b.volume:.4f} rad^3 of "
                        f"{b.box_volume:.4f}), {100 * b.so3_fraction:.2f} % of all orientations")
        return "\n".join(rows)

    def to_dict(self) -> dict:
        t, a = self.min_tilt
        return {"position": list(self.position), "orientation": list(self.orientation),
                "convention": "tilt-and-torsion, R = R0 Rz(azimuth) Ry(tilt) Rz(torsion - "
                              "azimuth) (Bonev & Ryu 2001)",
                "torsion": self.torsion, "max_condition": _finite(self.max_condition),
                "tolerance": self.tolerance,
                "min_max_tilt": {"tilt": t, "azimuth": a},
                "tilt": [{"azimuth": float(az), "max_tilt": float(mt), "reason": r, "leg": g}
                         for az, mt, r, g in zip(self.azimuth, self.max_tilt, self.tilt_reason,
                                                 self.tilt_leg, strict=True)],
                "torsion_limits": [{"direction": lim.direction, "value": lim.value,
                                    "travel": lim.travel, "reason": lim.reason, "leg": lim.leg}
                                   for lim in self.torsion_limits],
                "box": None if self.box is None else self.box.to_dict()}


def _finite(v: float) -> float | None:
    """JSON has no infinity: None stands for it."""
    return float(v) if math.isfinite(v) else None


def orientation_workspace(desc: rus6.Rus6Description, position=None, orientation=None,
                          azimuths: int = 72, torsion: float = 0.0,
                          max_condition: float | None = 1e3, step: float = 2e-3,
                          tolerance: float = 1e-6, box: dict | None = None,
                          length_scale: float = LENGTH_SCALE) -> OrientationWorkspace:
    """Which orientations are admissible at ``position`` (default the reference's), about
    ``orientation`` (pose angles, default the reference's): the max tilt towards each of
    ``azimuths`` evenly spaced directions at ``torsion`` (rad), the torsion range at zero
    tilt, and an :func:`orientation_box` (``box``: its keyword arguments; default its
    defaults about ``orientation``; ``{"n": 0}``: none). Rays are sampled every ``step`` rad
    and bisected to ``tolerance`` rad as in :func:`axis_ranges` (at the reference
    orientation of the paper's machine, tilting towards azimuth 0 / 90 / 180 / 270 deg is
    phi+ / theta- / phi- / theta+ and torsion is psi, so the two agree). Raises
    InvalidInputError if the start orientation (zero tilt, ``torsion``) is not admissible."""
    x = _position(desc, position)
    o = _orientation(desc, orientation)
    if not (int(azimuths) >= 1 and step > 0 and tolerance > 0 and math.isfinite(torsion)):
        raise InvalidInputError(f"azimuths {azimuths!r} must be >= 1, step {step!r} and "
                                f"tolerance {tolerance!r} > 0, torsion {torsion!r} finite")
    r0 = euler_to_rotation(o)
    for tor in (torsion, 0.0):
        start = np.concatenate([x, rotation_to_pose_angles(r0 @ tilt_torsion_to_rotation(
            0.0, 0.0, tor))])
        adm = admissibility(desc, start, max_condition, length_scale)
        if not adm.ok[0]:
            why, leg = _reason(desc, adm, 0, np.sign(_reference_det(desc, length_scale)),
                               max_condition)
            raise InvalidInputError(f"the start pose {start.tolist()} (zero tilt, torsion "
                                    f"{tor:g} rad) is not admissible: {why}"
                                    + ("" if leg is None else f" (leg {leg})"))
    az = np.arange(int(azimuths)) * (2.0 * math.pi / int(azimuths))

    def tilted(k, t):
        rot = r0 @ tilt_torsion_to_rotation(az[k], t, torsion)
        return np.column_stack([np.broadcast_to(x, (k.size, 3)), rotation_to_pose_angles(rot)])

    tilt, reasons, legs = _march(desc, tilted, az.size, math.pi, step, tolerance,
                                 max_condition, length_scale)
    # torsion at zero tilt is R0 Rz(s) = Rx(theta0) Ry(phi0) Rz(psi0 + s): psi alone
    sgn = np.array([-1.0, 1.0])

    def twisted(k, t):
        p = np.repeat(np.concatenate([x, o])[None], k.size, axis=0)
        p[:, 5] += sgn[k] * t
        return p

    tor, tr, tl = _march(desc, twisted, 2, math.pi, step, tolerance, max_condition,
                         length_scale)
    tlim = tuple(AxisLimit("torsion", int(d), float(o[2] + d * v), float(d * v), r, g)
                 for d, v, r, g in zip(sgn, tor, tr, tl, strict=True))
    kw = {} if box is None else dict(box)
    ob = (None if kw.get("n", 1) == 0 else
          orientation_box(desc, x, kw.pop("center", o), max_condition=max_condition,
                          length_scale=length_scale, **kw))
    return OrientationWorkspace(tuple(float(v) for v in x), tuple(float(v) for v in o),
                                float(torsion),
                                float("inf") if max_condition is None else float(max_condition),
                                float(tolerance), az, tilt, reasons, legs, tlim, ob)


