"""The generated layouts: the symmetric family of nine parameters (fitted to a description
or built from them) and the per-leg offsets of the asymmetric one (see
:mod:`hexarot.rus6_design`)."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping

import numpy as np

from .. import rus6
from ..errors import DescriptionError, InvalidInputError

#: the symmetric layout's parameters (m, rad). Pair p's centre is at polar angle
#: ``pair_angle + 120 p turn`` deg (both fitted, not searched; ``turn`` +-1 the numbering's
#: sense); its "+" leg (2p + 1) has its motor origin at polar angle ``centre +
#: base_half_angle``, radius ``base_radius``, height ``base_z``, the motor axis
#: ``cos(tilt) (-cos(yaw) t + sin(yaw) r) + sin(tilt) k`` (r radial, t tangential, k up; as
#: hexarot.Geometry); the "-" leg is its mirror image through the pair's centre plane;
#: anchors at polar angles ``centre + platform_rotation -+ platform_half_angle``, radius
#: ``platform_radius``, height ``anchor_z`` (platform frame).
SYMMETRIC_PARAMETERS = ("base_radius", "base_half_angle", "base_z", "motor_yaw", "motor_tilt",
                        "platform_radius", "platform_half_angle", "platform_rotation",
                        "anchor_z")


def _frame(x: np.ndarray, z: np.ndarray, origin: np.ndarray) -> np.ndarray:
    t = np.eye(4)
    t[:3, :3] = np.column_stack([x, np.cross(z, x), z])
    t[:3, 3] = origin
    return t


def _polar(angle: float) -> tuple[np.ndarray, np.ndarray]:
    """Radial and tangential unit vectors at a polar angle."""
    c, s = math.cos(angle), math.sin(angle)
    return np.array([c, s, 0.0]), np.array([-s, c, 0.0])


def _with_offsets(desc0: rus6.Rus6Description, frames, anchors, branches, readings, limits,
                  cones, name: str) -> rus6.Rus6Description:
    """A description with ``desc0``'s other fields whose legs read ``readings`` at the
    reference pose (the offsets from one provisional IK there). DescriptionError if a leg
    cannot assemble there."""
    legs = [rus6.Rus6Leg(f, a, b) for f, a, b in zip(frames, anchors, branches, strict=True)]
    trial = dataclasses.replace(desc0, legs=tuple(legs), name=name)
    phi = rus6.inverse_kinematics(trial, np.array(desc0.reference_pose), check=False).angles[0]
    legs = [rus6.Rus6Leg(f, a, b, float(ph - r), tuple(lim), c) for f, a, b, ph, r, lim, c
            in zip(frames, anchors, branches, phi, readings, limits, cones, strict=True)]
    return dataclasses.replace(desc0, legs=tuple(legs), name=name)


def _reference_readings(desc: rus6.Rus6Description) -> np.ndarray:
    return rus6.inverse_kinematics(desc, np.array(desc.reference_pose), check=False).angles[0]


def _wrap(a):
    return (np.asarray(a) + np.pi) % (2.0 * np.pi) - np.pi


def fit_symmetric(desc: rus6.Rus6Description) -> dict:
    """The symmetric layout nearest ``desc`` (legs taken in pairs 1-2, 3-4, 5-6), as the
    parameters of :func:`symmetric_description`: :data:`SYMMETRIC_PARAMETERS` (pair means)
    plus ``pair_angle``, ``turn`` (+1: pairs numbered counter-clockwise seen from above, -1
    clockwise), ``branch`` and ``limits`` (readings relative to the reference, the
    range every leg allows), and the lengths' means. Exact for a layout of the family, e.g.
    ``rus6.paper_description()``. A motor whose axis points against the family's convention
    (the "+" leg's axis along ``-t`` at zero yaw) counts with its axis, reading and branch
    reversed."""
    m = desc.motor_matrices
    b, z = m[:, :3, 3], m[:, :3, 2]
    pol = np.arctan2(b[:, 1], b[:, 0])
    ref = _reference_readings(desc)
    centres, halves, yaws, tilts, flips = [], [], [], [], []
    for i in range(6):
        r, t = _polar(pol[i])
        # the '-' leg's axis is the mirror of the '+' leg's, reversed: along -t too, its
        # yaw and tilt of the other sign
        sign = 1.0 if i % 2 == 1 else -1.0
        flip = float(z[i] @ -t) < 0.0
        zi = -z[i] if flip else z[i]
        flips.append(flip)
        tilts.append(sign * math.asin(max(-1.0, min(1.0, float(zi[2])))))
        yaws.append(sign * math.atan2(float(zi @ r), float(zi @ -t)))
    raw = []
    for p in range(3):
        d = float(_wrap(pol[2 * p + 1] - pol[2 * p]))
        raw.append(pol[2 * p] + d / 2.0)
        halves.append(d / 2.0)
    # pairs numbered counter-clockwise (turn +1) or clockwise (-1) seen from above
    turn = 1 if float(_wrap(raw[1] - raw[0])) > 0.0 else -1
    centres = [c - turn * 2.0 * math.pi * p / 3.0 for p, c in enumerate(raw)]
    pair_angle = float(math.atan2(np.mean(np.sin(centres)), np.mean(np.cos(centres))))
    a = desc.anchors
    apol = np.arctan2(a[:, 1], a[:, 0])
    ahalf = [float(_wrap(apol[2 * p + 1] - apol[2 * p])) / 2.0 for p in range(3)]
    arot = [float(_wrap(apol[2 * p] + ahalf[p] - pair_angle - turn * 2.0 * math.pi * p / 3.0))
            for p in range(3)]
    branches = [(-leg.branch if f else leg.branch) for leg, f in zip(desc.legs, flips,
                                                                       strict=True)]
    lo, hi = -math.inf, math.inf
    for leg, f, th in zip(desc.legs, flips, ref, strict=True):
        rel = (leg.limits[0] - th, leg.limits[1] - th)
        rel = (-rel[1], -rel[0]) if f else rel
        lo, hi = max(lo, rel[0]), min(hi, rel[1])
    return {
        "base_radius": float(np.mean(np.hypot(b[:, 0], b[:, 1]))),
        "base_half_angle": float(np.mean(halves)), "base_z": float(np.mean(b[:, 2])),
        "motor_yaw": float(np.mean(yaws)), "motor_tilt": float(np.mean(tilts)),
        "platform_radius": float(np.mean(np.hypot(a[:, 0], a[:, 1]))),
        "platform_half_angle": float(np.mean(ahalf)), "platform_rotation": float(np.mean(arot)),
        "anchor_z": float(np.mean(a[:, 2])), "pair_angle": pair_angle, "turn": turn,
        "branch": int(np.sign(sum(branches))) or branches[1],  # the majority; a tie: leg 2's
        "limits": (lo, hi), "crank_length": float(np.mean(desc.crank_length)),
        "rod_length": float(np.mean(desc.rod_length))}


def symmetric_description(desc0: rus6.Rus6Description, params: Mapping | None = None,
                          name: str | None = None) -> rus6.Rus6Description:
    """The symmetric layout of ``params`` (:data:`SYMMETRIC_PARAMETERS`, and optionally
    ``pair_angle``, ``turn``, ``branch``, ``limits``, ``crank_length``, ``rod_length``;
    missing ones from :func:`fit_symmetric` of ``desc0``), with ``desc0``'s bodies, rod
    ends, reference pose and task offset. One branch and range for all legs; legs 1 and 2
    read 0 at the reference pose, the other odd legs take leg 1's offset, the even legs leg
    2's. DescriptionError if a leg cannot assemble at the reference pose."""
    par = fit_symmetric(desc0)
    unknown = sorted(set(params or {}) - set(par))
    if unknown:
        raise InvalidInputError(f"unknown symmetric layout parameters {unknown}; valid names "
                                f"are {sorted(par)}")
    par.update(params or {})
    frames, anchors = [], []
    for p in range(3):
        c = par["pair_angle"] + par["turn"] * 2.0 * math.pi * p / 3.0
        r, t = _polar(c + par["base_half_angle"])
        ct = math.cos(par["motor_tilt"])
        z = ct * (-math.cos(par["motor_yaw"]) * t + math.sin(par["motor_yaw"]) * r)
        z = z + math.sin(par["motor_tilt"]) * np.array([0.0, 0.0, 1.0])
        z /= np.linalg.norm(z)
        x = r - (r @ z) * z
        norm = float(np.linalg.norm(x))
        if norm < 1e-9:
            raise DescriptionError(f"motor_yaw {par['motor_yaw']!r} rad turns the motor axis "
                                   "radial: the crank's zero (outward) is undefined")
        x /= norm
        origin = par["base_radius"] * r + np.array([0.0, 0.0, par["base_z"]])
        n = np.array([-math.sin(c), math.cos(c), 0.0])  # normal of the pair's centre plane
        mirror = np.eye(3) - 2.0 * np.outer(n, n)
        # the '-' leg: the mirror image, axis reversed to keep the frame right-handed
        frames += [_frame(mirror @ x, -(mirror @ z), mirror @ origin), _frame(x, z, origin)]
        for s in (-1.0, 1.0):
            ra, _ = _polar(c + par["platform_rotation"] + s * par["platform_half_angle"])
            anchors.append(par["platform_radius"] * ra + np.array([0.0, 0.0, par["anchor_z"]]))
    cones = [leg.ball_cone for leg in desc0.legs if leg.ball_cone is not None]
    cone = min(cones) if cones else None
    desc0 = dataclasses.replace(desc0, crank_length=par["crank_length"],
                                rod_length=par["rod_length"])
    trial = _with_offsets(desc0, frames, anchors, [par["branch"]] * 6, [0.0] * 6,
                          [(-math.pi, math.pi)] * 6, [None] * 6, "trial")
    # one offset per orbit of the 3-fold turn (legs 1 3 5, legs 2 4 6): legs 1 and 2 read 0
    # at the reference (all do when it is on the axis; the two offsets are equal when the
    # layout is also mirror-symmetric, platform_rotation 0)
    off = [trial.legs[k % 2].angle_offset for k in range(6)]
    legs = tuple(rus6.Rus6Leg(f, a, par["branch"], o, tuple(par["limits"]), cone)
                 for f, a, o in zip(frames, anchors, off, strict=True))
    return dataclasses.replace(desc0, legs=legs,
                               name=name or f"{desc0.name}_symmetric")


#: per-leg variables of the asymmetric layout, in order: motor origin dx dy dz (m), its yaw
#: about the base's vertical (rad), anchor dx dy dz (m)
ASYMMETRIC_VARIABLES = ("motor_dx", "motor_dy", "motor_dz", "motor_yaw", "anchor_dx",
                        "anchor_dy", "anchor_dz")


def asymmetric_description(desc0: rus6.Rus6Description, offsets, name: str | None = None
                           ) -> rus6.Rus6Description:
    """``desc0`` with each leg moved by ``offsets`` ``(6, 7)`` (:data:`ASYMMETRIC_VARIABLES`:
    the motor frame shifted and turned about the vertical through its origin, the anchor
    shifted); each leg keeps its branch, limits, cone and its reading at the reference pose.
    DescriptionError if a leg cannot assemble at the reference pose."""
    off = np.asarray(offsets, dtype=float)
    if off.shape != (6, len(ASYMMETRIC_VARIABLES)) or not np.all(np.isfinite(off)):
        raise InvalidInputError(f"offsets must be finite, shape (6, {len(ASYMMETRIC_VARIABLES)}) "
                                f"({', '.join(ASYMMETRIC_VARIABLES)} per leg), got "
                                f"{np.shape(offsets)}")
    frames, anchors = [], []
    for leg, d in zip(desc0.legs, off, strict=True):
        t = leg.motor_matrix.copy()
        c, s = math.cos(d[3]), math.sin(d[3])
        t[:3, :3] = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]) @ t[:3, :3]
        t[:3, 3] += d[:3]
        frames.append(t)
        anchors.append(np.array(leg.platform_anchor) + d[4:])
    return _with_offsets(desc0, frames, anchors, [leg.branch for leg in desc0.legs],
                         _reference_readings(desc0), [leg.limits for leg in desc0.legs],
                         [leg.ball_cone for leg in desc0.legs],
                         name or f"{desc0.name}_asymmetric")
