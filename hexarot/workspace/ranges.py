"""Per-axis ranges of motion from a pose, with what stops each (see :mod:`hexarot.workspace`)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .. import rus6
from ..errors import InvalidInputError
from .admissible import (
    AXES,
    LENGTH_SCALE,
    SERIAL_BAND,
    Admissibility,
    _reference_det,
    admissibility,
)


# ---- per-axis ranges --------------------------------------------------------------------------
@dataclass(frozen=True)
class AxisLimit:
    """How far one axis goes in one direction: ``value`` the limit coordinate (m or rad,
    absolute), ``travel`` = ``value - start`` (signed), ``reason`` one of :data:`REASONS`
    ("span": nothing stopped it within the search span), ``leg`` 1-6 or None."""

    axis: str
    direction: int
    value: float
    travel: float
    reason: str
    leg: int | None


@dataclass(frozen=True)
class AxisRanges:
    """Per-axis ranges from ``pose``: ``limits`` 12 :class:`AxisLimit` (axis order
    :data:`AXES`, negative direction first)."""

    pose: tuple[float, ...]
    max_condition: float
    tolerance: float
    limits: tuple[AxisLimit, ...]

    def limit(self, axis: str, direction: int) -> AxisLimit:
        for lim in self.limits:
            if lim.axis == axis and lim.direction == direction:
                return lim
        raise InvalidInputError(f"no limit for axis {axis!r} direction {direction!r}; axes "
                                f"are {list(AXES)}, directions -1 and +1")

    def describe(self) -> str:
        """A text table: per axis, the travel each way (mm or deg) and what stops it."""
        rows = [f"axis ranges from {np.round(self.pose, 6).tolist()} (condition < "
                f"{self.max_condition:g})",
                f"{'axis':<6} {'minus':>12} {'stopped by':<20} {'plus':>12} {'stopped by':<20}"]
        for k, axis in enumerate(AXES):
            cells = []
            for d in (-1, 1):
                lim = self.limit(axis, d)
                scale, unit = (1e3, "mm") if k < 3 else (180.0 / math.pi, "deg")
                why = lim.reason + ("" if lim.leg is None else f" leg {lim.leg}")
                cells.append(f"{lim.travel * scale:>8.2f} {unit:<3} {why:<20}")
            rows.append(f"{axis:<6} " + " ".join(cells))
        return "\n".join(rows)

    def to_dict(self) -> dict:
        return {"pose": list(self.pose), "max_condition": self.max_condition,
                "tolerance": self.tolerance,
                "limits": [{"axis": a.axis, "direction": a.direction, "value": a.value,
                            "travel": a.travel, "reason": a.reason, "leg": a.leg}
                           for a in self.limits]}


def _reason(desc, adm: Admissibility, i: int, ref_sign: float, max_condition: float | None
            ) -> tuple[str, int | None]:
    for name, arr in (("reach", adm.reach), ("motor_limit", adm.motor_limit),
                      ("ball_cone", adm.ball_cone)):
        if arr[i].any():
            return name, int(np.argmax(arr[i])) + 1
    if max_condition is not None and np.sign(adm.det_jx[i]) != ref_sign:
        return "singularity", None
    # a serial singularity: the legs near full reach (several at once on a symmetric
    # machine's axis) -- the nearest is named; else the motor the weakest direction isolates
    if adm.leg_reach[i].max() > 1.0 - SERIAL_BAND:
        return "condition", int(np.argmax(adm.leg_reach[i])) + 1
    leg = int(adm.serial_leg[i])
    return "condition", (leg + 1 if leg >= 0 else None)


def axis_ranges(desc: rus6.Rus6Description, pose=None, max_condition: float | None = 1e3,
                step: tuple[float, float] = (2e-3, 2e-3), span: tuple[float, float] | None = None,
                tolerance: float = 1e-6, length_scale: float = LENGTH_SCALE) -> AxisRanges:
    """How far each of x, y, z, theta, phi, psi goes alone, both ways, from ``pose`` (default
    the reference pose) before the pose stops being admissible (module docstring).

    Coarse samples every ``step`` (m, rad) up to ``span`` (m, rad; default: translation
    ``2 max(l + l')`` -- beyond it no leg reaches --, rotation pi), then bisection of the
    first failing interval to ``tolerance`` (m or rad). The limit's ``value`` is the last
    admissible coordinate found: admissible at ``value``, not at ``value +- tolerance``.
    Raises InvalidInputError if ``pose`` itself is not admissible."""
    p0 = np.array(desc.reference_pose if pose is None else pose, dtype=float)
    p0 = rus6._poses(p0)[0]
    if span is None:
        span = (2.0 * max(a + b for a, b in zip(desc.crank_length, desc.rod_length,
                                               strict=True)), math.pi)
    if not (step[0] > 0 and step[1] > 0 and tolerance > 0 and span[0] > 0 and span[1] > 0):
        raise InvalidInputError(f"step {step}, span {span} and tolerance {tolerance} must be > 0")
    adm0 = admissibility(desc, p0, max_condition, length_scale)
    if not adm0.ok[0]:
        why, leg = _reason(desc, adm0, 0, np.sign(_reference_det(desc, length_scale)),
                           max_condition)
        raise InvalidInputError(f"the start pose {p0.tolist()} is not admissible: {why}"
                                + ("" if leg is None else f" (leg {leg})"))
    ref_sign = np.sign(_reference_det(desc, length_scale))
    limits = []
    for k, axis in enumerate(AXES):
        st, sp = (step[0], span[0]) if k < 3 else (step[1], span[1])
        t = np.arange(1, int(math.ceil(sp / st)) + 1) * st
        t = np.minimum(t, sp)
        for d in (-1, 1):
            poses = np.repeat(p0[None], t.size, axis=0)
            poses[:, k] += d * t
            adm = admissibility(desc, poses, max_condition, length_scale)
            bad = np.flatnonzero(~adm.ok)
            if bad.size == 0:
                limits.append(AxisLimit(axis, d, float(p0[k] + d * sp), float(d * sp), "span",
                                        None))
                continue
            j = int(bad[0])
            lo, hi = (0.0 if j == 0 else float(t[j - 1])), float(t[j])
            while hi - lo > tolerance:  # lo admissible, hi not
                mid = 0.5 * (lo + hi)
                q = p0.copy()
                q[k] += d * mid
                if admissibility(desc, q, max_condition, length_scale).ok[0]:
                    lo = mid
                else:
                    hi = mid
            q = p0.copy()
            q[k] += d * hi
            why, leg = _reason(desc, admissibility(desc, q, max_condition, length_scale), 0,
                               ref_sign, max_condition)
            limits.append(AxisLimit(axis, d, float(p0[k] + d * lo), float(d * lo), why, leg))
    return AxisRanges(tuple(float(x) for x in p0),
                      float("inf") if max_condition is None else float(max_condition),
                      float(tolerance), tuple(limits))


