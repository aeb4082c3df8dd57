"""Closed-form inverse kinematics of every leg, any layout (:func:`inverse_kinematics`,
:class:`Rus6IK`), and the first pose a leg cannot take (UnreachablePoseError)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ..errors import InvalidInputError, UnreachablePoseError
from ..geometry import euler_to_rotation

if TYPE_CHECKING:
    from .description import Rus6Description


@dataclass(frozen=True)
class Rus6IK:
    """Closed-form IK at ``N`` poses (arrays ``(N, 6)`` per leg unless noted).

    Attributes:
        angles: motor readings (rad), in ``[mid - pi, mid + pi)`` about the limits' middle.
            A leg out of reach gets the crank angle nearest to closing (the crank in the
            plane of the anchor), flagged by ``reach_ratio > 1``: never NaN.
        reach_ratio: ``|C| / sqrt(A^2 + B^2)`` of ``A cos phi + B sin phi = C``; > 1 out of
            reach, 1 at the leg's serial singularity (crank and rod aligned).
        headroom: ``min(angle - lo, hi - angle)`` (rad): < 0 beyond a motor limit.
        cone_angle: the rod's angle (rad) from its reference direction at the anchor,
            platform frame.
        anchors, crank_tips: ``(N, 6, 3)`` ball centres and crank tips, world (m).
        cone_limit: ``(6,)`` each leg's ball-cone half-angle (rad; inf where the file gives
            none).
    """

    angles: np.ndarray
    reach_ratio: np.ndarray
    headroom: np.ndarray
    cone_angle: np.ndarray
    anchors: np.ndarray
    crank_tips: np.ndarray
    cone_limit: np.ndarray

    @property
    def reachable(self) -> np.ndarray:
        """``(N,)`` every leg within reach (the rods' reach only: see :attr:`feasible`)."""
        return np.all(self.reach_ratio < 1.0, axis=1)

    def limit_tests(self) -> tuple[tuple[str, np.ndarray, np.ndarray], ...]:
        """The limits a leg can break, as ``(reason, broken (N, 6), excess (N, 6))``:
        "reach" (excess ``reach_ratio - 1``), "motor_limit" (``-headroom``, rad) and
        "ball_cone" (``cone_angle - cone_limit``, rad): every limit the file gives."""
        return (("reach", self.reach_ratio >= 1.0, self.reach_ratio - 1.0),
                ("motor_limit", self.headroom < 0.0, -self.headroom),
                ("ball_cone", self.cone_angle > self.cone_limit,
                 self.cone_angle - self.cone_limit))

    def leg_problems(self, singular_ratio: float = 1.0) -> np.ndarray:
        """``(N, 6)`` codes of what stops each leg (0: nothing): 1 rod reach
        (``reach_ratio >= 1``), 2 near its serial singularity (``reach_ratio >=
        singular_ratio``, if below 1), 3 beyond a motor limit, 4 past its ball cone; the
        first that applies, in that order."""
        (_, reach, _), (_, limit, _), (_, cone, _) = self.limit_tests()
        out = np.zeros(self.angles.shape, dtype=np.int8)
        for code, bad in ((4, cone), (3, limit), (2, self.reach_ratio >= singular_ratio),
                          (1, reach)):
            out[bad] = code
        return out

    @property
    def feasible(self) -> np.ndarray:
        """``(N,)`` every leg within reach, its motor limits and its ball cone: every limit
        the file gives."""
        return ~np.any(self.leg_problems(), axis=1)


def _poses(poses) -> np.ndarray:
    try:
        p = np.asarray(poses, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InvalidInputError(f"poses must be numbers, got {poses!r}") from exc
    if p.ndim == 1:
        p = p[None]
    if p.ndim != 2 or p.shape[1] != 6:
        raise InvalidInputError(f"a pose is [x y z theta phi psi] (6 values); got shape "
                                f"{np.shape(poses)}")
    if not np.all(np.isfinite(p)):
        raise InvalidInputError("poses contain non-finite values")
    return p


def _platform(desc: Rus6Description, poses: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Platform rotations (N, 3, 3) and origins (N, 3) of task poses: T_p = T_task O^-1."""
    rot = euler_to_rotation(poses[:, 3:])
    if desc.task_offset is None:
        return rot, poses[:, :3]
    o = desc.task_matrix
    rp = rot @ o[:3, :3].T
    return rp, poses[:, :3] - rp @ o[:3, 3]


def _solve(desc: Rus6Description, poses: np.ndarray):
    m = desc.motor_matrices  # (6, 4, 4)
    l = np.array(desc.crank_length)
    lp = np.array(desc.rod_length)
    rp, pp = _platform(desc, poses)
    anchors = pp[:, None, :] + np.einsum("nij,kj->nki", rp, desc.anchors)
    e = anchors - m[None, :, :3, 3]
    a_ = 2.0 * l * np.einsum("nki,ki->nk", e, m[:, :3, 0])
    b_ = 2.0 * l * np.einsum("nki,ki->nk", e, m[:, :3, 1])
    c_ = np.einsum("nki,nki->nk", e, e) + l**2 - lp**2
    rho = np.hypot(a_, b_)
    ratio = np.abs(c_) / np.maximum(rho, 1e-300)
    branch = np.array([leg.branch for leg in desc.legs], dtype=float)
    phi = np.arctan2(b_, a_) + branch * np.arccos(np.clip(c_ / np.maximum(rho, 1e-300), -1, 1))
    crank = (np.cos(phi)[..., None] * m[None, :, :3, 0]
             + np.sin(phi)[..., None] * m[None, :, :3, 1])
    tips = m[None, :, :3, 3] + l[None, :, None] * crank
    return phi, ratio, anchors, tips, rp


def inverse_kinematics(desc: Rus6Description, poses, check: bool = True) -> Rus6IK:
    """Closed-form IK of every leg at ``(N, 6)`` (or ``(6,)``) task poses.

    Per leg, with ``e`` the anchor minus the motor origin in the world, the crank's tip
    ``b + l (cos phi x + sin phi y)`` is at ``l'`` from the anchor iff
    ``A cos phi + B sin phi = C``, ``A = 2 l e.x``, ``B = 2 l e.y``,
    ``C = |e|^2 + l^2 - l'^2`` (x, y the motor frame's axes); ``phi = atan2(B, A) +
    branch acos(C / sqrt(A^2 + B^2))`` and the reading is ``phi - angle_offset``.

    ``check``: raise UnreachablePoseError (``.leg`` 1-6, ``.excess``, ``.reason`` one of
    "reach", "motor_limit", "ball_cone") at the first pose where a leg is out of reach,
    beyond its motor limits or past its ball-joint cone; else only report them.
    """
    poses = _poses(poses)
    phi, ratio, anchors, tips, rp = _solve(desc, poses)
    lims = np.array([leg.limits for leg in desc.legs])
    off = np.array([leg.angle_offset for leg in desc.legs])
    mid = lims.mean(axis=1)
    theta = (phi - off - mid + np.pi) % (2.0 * np.pi) - np.pi + mid
    headroom = np.minimum(theta - lims[:, 0], lims[:, 1] - theta)
    d = anchors - tips
    d_platform = np.einsum("nji,nkj->nki", rp, d)  # R^T d: in the platform frame
    ref = _reference_rod_directions(desc)
    cross = np.linalg.norm(np.cross(d_platform, ref[None]), axis=-1)
    cone = np.arctan2(cross, np.einsum("nki,ki->nk", d_platform, ref))
    cones = np.array([np.inf if leg.ball_cone is None else leg.ball_cone for leg in desc.legs])
    sol = Rus6IK(theta, ratio, headroom, cone, anchors, tips, cones)
    if check:
        _raise_first(desc, poses, sol)
    return sol


def _reference_rod_directions(desc: Rus6Description) -> np.ndarray:
    """(6, 3) unit rod directions (crank tip to anchor) at the reference pose, platform
    frame: the ball cones' axes."""
    ref = np.array(desc.reference_pose)[None]
    _, _, anchors, tips, rp = _solve(desc, ref)
    d = rp[0].T @ (anchors[0] - tips[0]).T
    return (d / np.linalg.norm(d, axis=0)).T


def _raise_first(desc: Rus6Description, poses: np.ndarray, sol: Rus6IK) -> None:
    bad = sol.leg_problems() > 0
    if not bad.any():
        return
    n, i = (int(k) for k in np.argwhere(bad)[0])
    pose = np.array2string(poses[n], precision=4)
    leg = desc.legs[i]
    if sol.reach_ratio[n, i] >= 1.0:
        r = float(sol.reach_ratio[n, i])
        reason, excess = "reach", r - 1.0
        msg = (f"pose {n} {pose} is out of reach of leg {i + 1}: reach ratio {r:.4f} >= 1 "
               f"({100 * excess:.2f} % beyond; crank and rod cannot span the distance)")
    elif sol.headroom[n, i] < 0.0:
        reason, excess = "motor_limit", float(-sol.headroom[n, i])
        msg = (f"pose {n} {pose} needs motor {i + 1} at {sol.angles[n, i]:.4f} rad, beyond "
               f"its limits {list(leg.limits)} by {excess:.4g} rad")
    else:
        reason, excess = "ball_cone", float(sol.cone_angle[n, i] - leg.ball_cone)
        msg = (f"pose {n} {pose} tilts leg {i + 1}'s rod {sol.cone_angle[n, i]:.4f} rad from "
               f"its reference direction at the ball joint, past its cone {leg.ball_cone:g} "
               "rad")
    raise UnreachablePoseError(msg, leg=i + 1, excess=excess, reason=reason)
