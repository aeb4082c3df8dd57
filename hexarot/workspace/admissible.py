"""Admissibility of poses: the Jacobians, the conditioning, the machine's scale and the
constants of the workspace analysis (see :mod:`hexarot.workspace`)."""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from .. import rus6
from ..errors import InvalidInputError

AXES = ("x", "y", "z", "theta", "phi", "psi")
_UNITS = ("m", "m", "m", "rad", "rad", "rad")
#: why an axis stops, in the order a tie is reported
REASONS = ("reach", "motor_limit", "ball_cone", "singularity", "condition", "span")
#: a condition stop with a leg's reach ratio above 1 - SERIAL_BAND is that leg's serial
#: singularity (the condition number grows as 1 / sqrt(1 - ratio): 1e3 at ~1e-5 from 1)
SERIAL_BAND = 1e-3
#: angular rows of the Jacobian are scaled by this length (m) before the condition number
#: (the paper machine's; :func:`machine_scale` times it for another machine)
LENGTH_SCALE = 0.2
#: how the paper's studies are put on a machine (:func:`study_poses`)
STUDY_SCALINGS = ("scaled", "unscaled")
#: a volume's sampling error scale above this share of it is warned of (:func:`format_volume`)
VOLUME_WARNING = 0.2


def _leg_size(desc: rus6.Rus6Description) -> float:
    return float(np.mean(np.add(desc.crank_length, desc.rod_length)))


@functools.lru_cache(maxsize=1)
def _paper_size() -> float:
    return _leg_size(rus6.paper_description())


def machine_scale(desc: rus6.Rus6Description) -> float:
    """The machine's size against the paper's: mean ``crank + rod`` length over the paper
    machine's (0.31 + 0.53 m), both by the same expression, so exactly 1.0 on the paper's
    machine. Lengths that are the paper machine's absolute sizes (:data:`LENGTH_SCALE`, the
    studies' amplitudes, :class:`hexarot.rus6_design.FamilyLimits`' clearance) are multiplied
    by it: a machine geometrically similar to the paper's then gets the same reach ratios,
    condition numbers and verdicts."""
    return _leg_size(desc) / _paper_size()


# ---- Jacobians and admissibility -------------------------------------------------------------
def jacobians(desc: rus6.Rus6Description, poses, sol: rus6.Rus6IK | None = None
              ) -> tuple[np.ndarray, np.ndarray]:
    """``(J_x (N, 6, 6), J_q (N, 6))`` at task poses: ``J_x [v; omega] = diag(J_q) alpha_dot``
    (``v`` the task origin's velocity, ``omega`` world frame; module docstring)."""
    p = np.atleast_2d(np.asarray(poses, dtype=float))
    sol = rus6.inverse_kinematics(desc, p, check=False) if sol is None else sol
    m = desc.motor_matrices
    n = sol.anchors - sol.crank_tips
    r = sol.anchors - p[:, None, :3]
    jx = np.concatenate([n, np.cross(r, n)], axis=-1)
    jq = np.einsum("nki,nki->nk", n, np.cross(m[None, :, :3, 2], sol.crank_tips
                                              - m[None, :, :3, 3]))
    return jx, jq


def _condition(jx: np.ndarray, jq: np.ndarray, length_scale: float,
               threshold: float = np.inf) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(condition, det J_x, serial leg or -1) of J = J_x^-1 diag(J_q), angular rows scaled;
    the serial leg only where the condition reaches ``threshold`` (the SVD's vectors cost)."""
    det = np.linalg.det(jx)
    cond = np.full(det.shape, np.inf)
    leg = np.full(det.shape, -1)
    ok = np.flatnonzero(np.abs(det) > 1e-300)
    if ok.size:
        jac = np.linalg.solve(jx[ok], jq[ok][:, None, :] * np.eye(6)[None])
        jac[:, 3:] *= length_scale
        sv = np.linalg.svd(jac, compute_uv=False)
        c = sv[:, 0] / np.maximum(sv[:, -1], 1e-300)
        cond[ok] = np.where(np.isfinite(c), c, np.inf)
        high = np.flatnonzero(cond[ok] >= threshold)
        if high.size:
            # a serial singularity is one motor moving nothing: the weakest right singular
            # vector is (nearly) that motor alone
            v = np.abs(np.linalg.svd(jac[high])[2][:, -1, :])
            leg[ok[high]] = np.where(v.max(axis=1) > 0.9, v.argmax(axis=1), -1)
    return cond, det, leg


@dataclass(frozen=True)
class Admissibility:
    """Per pose ``(N,)`` unless noted: ``ok`` all tests pass; ``reach_ratio`` the worst leg's;
    ``condition`` (inf where J_x is singular, or not computed: NaN-free); ``det_jx``; and per
    leg ``(N, 6)`` booleans ``reach``, ``motor_limit``, ``ball_cone`` (True = violated),
    ``serial_leg`` the leg (0-5) a high condition number's weakest direction isolates, -1
    none; ``leg_reach`` ``(N, 6)`` every leg's reach ratio."""

    ok: np.ndarray
    reach_ratio: np.ndarray
    condition: np.ndarray
    det_jx: np.ndarray
    reach: np.ndarray
    motor_limit: np.ndarray
    ball_cone: np.ndarray
    serial_leg: np.ndarray
    leg_reach: np.ndarray


def _reference_det(desc: rus6.Rus6Description, length_scale: float) -> float:
    jx, jq = jacobians(desc, np.array(desc.reference_pose))
    return float(np.linalg.det(jx)[0])


def admissibility(desc: rus6.Rus6Description, poses, max_condition: float | None = 1e3,
                  length_scale: float = LENGTH_SCALE, chunk: int = 200_000) -> Admissibility:
    """Check every ``(N, 6)`` task pose (module docstring). ``max_condition`` None: skip the
    Jacobians (reach, limits and cones only; ~5x faster). Works in chunks of ``chunk``
    poses to bound memory."""
    poses = rus6._poses(poses)
    if max_condition is not None and not max_condition > 1.0:
        raise InvalidInputError(f"max_condition must be > 1, got {max_condition!r}")
    ref_sign = np.sign(_reference_det(desc, length_scale))
    parts = []
    for s in range(0, poses.shape[0], chunk):
        p = poses[s:s + chunk]
        sol = rus6.inverse_kinematics(desc, p, check=False)
        (_, reach, _), (_, lim, _), (_, cone, _) = sol.limit_tests()
        ok = ~(reach.any(axis=1) | lim.any(axis=1) | cone.any(axis=1))
        if max_condition is None:
            cond = np.full(p.shape[0], np.inf)
            det = np.full(p.shape[0], np.inf)
            leg = np.full(p.shape[0], -1)
        else:
            cond, det, leg = _condition(*jacobians(desc, p, sol), length_scale, max_condition)
            ok &= (cond < max_condition) & (np.sign(det) == ref_sign)
        parts.append((ok, sol.reach_ratio.max(axis=1), cond, det, reach, lim, cone, leg,
                      sol.reach_ratio))
    return Admissibility(*(np.concatenate(a) for a in zip(*parts, strict=True)))


