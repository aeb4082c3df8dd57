"""Scoring a layout on its paths: admissibility per leg, reach, headroom, conditioning, the
sign of det J_x, the joints' angles and the clearance (see :mod:`hexarot.rus6_design`)."""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping

import numpy as np

from .. import rus6, workspace
from ..design import DesignLimits, link_figures
from ..errors import InvalidInputError
from ..workspace.admissible import _condition, _reference_det
from .limits import FamilyLimits, _family_limits
from .paths import as_paths
from .report import LegFailure, Rus6DesignReport, Rus6PathScore


def _failures(sol: rus6.Rus6IK) -> tuple[LegFailure, ...]:
    tests = sol.limit_tests()
    out = []
    for i in range(6):
        for reason, bad, excess in tests:
            hit = np.flatnonzero(bad[:, i])
            if hit.size:
                out.append(LegFailure(i + 1, reason, int(hit.size), int(hit[0]),
                                      float(excess[hit, i].max())))
    return tuple(out)


def _score_path(desc: rus6.Rus6Description, name: str, poses: np.ndarray, lim: FamilyLimits,
                socket: np.ndarray, ref_sign: float) -> Rus6PathScore:
    sol = rus6.inverse_kinematics(desc, poses, check=False)
    ratio = sol.reach_ratio
    ok = np.all(ratio < 1.0, axis=1)
    use = ok if ok.any() else np.ones_like(ok)  # no leg reaches: the nearest configurations
    p, tips, anchors = poses[use], sol.crank_tips[use], sol.anchors[use]
    jx, jq = workspace.jacobians(desc, p, dataclasses.replace(
        sol, **{f: getattr(sol, f)[use] for f in ("angles", "reach_ratio", "headroom",
                                                  "cone_angle", "anchors", "crank_tips")}))
    cond, det, _ = _condition(jx, jq, lim.length_scale)
    if not ok.any():  # the nearest configurations are no assembly: no conditioning
        cond, det = np.full(cond.shape, np.inf), np.full(det.shape, ref_sign)
    sign = np.sign(det)
    m = desc.motor_matrices
    bases, axes = m[:, :3, 3], m[:, :3, 2]
    # the rod's direction against the crank basis: gamma out of the crank's plane of motion,
    # beta about the motor-axis direction (the universal joint's angles, hexarot.geometry)
    rod = (anchors - tips) / np.linalg.norm(anchors - tips, axis=-1, keepdims=True)
    crank = (tips - bases[None]) / np.array(desc.crank_length)[None, :, None]
    gamma = np.arcsin(np.clip(np.einsum("nki,ki->nk", rod, axes), -1.0, 1.0))
    beta = np.arctan2(-np.einsum("nki,nki->nk", rod, crank),
                      np.einsum("nki,nki->nk", rod, np.cross(axes[None], crank)))
    rot, _ = rus6._platform(desc, p)
    elbow, cone, clearance = link_figures(bases, tips, anchors, rot, socket,
                                          np.array(desc.rod_length))
    head = sol.headroom[use]
    fails = _failures(sol)
    return Rus6PathScore(
        name=name, samples=len(poses), reachable=not fails,
        max_reach_ratio=float(ratio.max()),
        max_reach_ratio_per_leg=tuple(float(x) for x in ratio.max(axis=0)),
        max_condition=float(cond.max()),
        det_sign_changes=int(np.count_nonzero(np.diff(sign))),
        max_universal_angle=float(np.abs(gamma).max()),
        min_elbow_angle=float(elbow.min()), max_elbow_angle=float(elbow.max()),
        max_spherical_angle=float(cone.max()), min_clearance=float(clearance.min()),
        alpha_range=(float(sol.angles[use].min()), float(sol.angles[use].max())),
        beta_range=(float(beta.min()), float(beta.max())),
        min_headroom=float(head.min()),
        min_headroom_per_leg=tuple(float(x) for x in head.min(axis=0)),
        gci=float(np.mean(1.0 / cond)),
        off_reference_mode=int(np.count_nonzero(sign != ref_sign)),
        universal=desc.rod_ends == "universal_spherical", failures=fails,
        inadmissible=int(np.count_nonzero(~sol.feasible)))


def _mean_rod_directions(desc: rus6.Rus6Description, paths: Mapping[str, np.ndarray]
                         ) -> np.ndarray:
    """``(6, 3)`` unit mean rod directions (crank tip to anchor), platform frame, over the
    samples of ``paths`` where every leg reaches (the reference's if none does): the socket
    axes that centre the cones (as :func:`hexarot.design.socket_axes`)."""
    poses = np.vstack(list(paths.values()))
    sol = rus6.inverse_kinematics(desc, poses, check=False)
    ok = np.all(sol.reach_ratio < 1.0, axis=1)
    if not ok.any():
        return rus6._reference_rod_directions(desc)
    rot, _ = rus6._platform(desc, poses[ok])
    rod = sol.anchors[ok] - sol.crank_tips[ok]
    rod /= np.linalg.norm(rod, axis=-1, keepdims=True)
    mean = np.einsum("nji,nkj->ki", rot, rod)
    return mean / np.linalg.norm(mean, axis=-1, keepdims=True)


def score_description(desc: rus6.Rus6Description, paths=None, limits: DesignLimits | None = None,
                      socket=None, duration: float = 4.0, samples: int = 801,
                      socket_paths=None) -> Rus6DesignReport:
    """Score ``desc`` on ``paths`` (:func:`as_paths`: poses or trajectories; default the
    paper's studies about its reference pose, scaled to it) against ``limits``
    (:class:`FamilyLimits`; default :meth:`FamilyLimits.for_description`, the paper's limits
    with the lengths scaled to the machine; a DesignLimits gets ``min_headroom`` 0).
    ``socket``: the ball sockets' axes, platform frame: "mean" (the default) the rods' mean
    directions over the paths, where a builder mounts a socket to
    centre its cone (:func:`hexarot.design.socket_axes` does so over the studies);
    "reference" their directions at the reference pose, the axis of the file's
    ``ball_cone`` (which always bounds the leg's admissibility); or ``(6, 3)`` axes.
    ``socket_paths``: the poses the mean is taken over (:func:`as_paths`; default the
    scored paths, or with no ``paths`` the studies at 121 samples without sag, as
    :func:`hexarot.design.socket_axes`, so that the paper's machine scores as there)."""
    if not isinstance(desc, rus6.Rus6Description):
        raise InvalidInputError(f"desc must be a Rus6Description, got {type(desc).__name__}")
    lim = _family_limits(limits, desc)
    named = as_paths(paths, duration, samples, desc)
    if socket is None or (isinstance(socket, str) and socket == "mean"):
        if socket_paths is None:  # the studies: over the poses design.socket_axes takes
            socket_paths = named if paths is not None else as_paths(None, samples=121,
                                                                    desc=desc, sag=0.0)
        socket = _mean_rod_directions(desc, as_paths(socket_paths, duration, samples))
    elif isinstance(socket, str) and socket == "reference":
        socket = rus6._reference_rod_directions(desc)
    elif isinstance(socket, str):
        raise InvalidInputError(f"socket {socket!r} is not known; valid values are 'mean', "
                                "'reference' or six axes, shape (6, 3)")
    socket = np.asarray(socket, dtype=float)
    if socket.shape != (6, 3) or not np.all(np.isfinite(socket)) or np.any(
            np.linalg.norm(socket, axis=1) == 0.0):
        raise InvalidInputError(f"socket must be six non-zero axes, shape (6, 3), got "
                                f"{np.shape(socket)}")
    socket = socket / np.linalg.norm(socket, axis=1, keepdims=True)
    ref_sign = float(np.sign(_reference_det(desc, lim.length_scale)))
    return Rus6DesignReport(desc, lim, tuple(
        _score_path(desc, name, poses, lim, socket, ref_sign) for name, poses in named.items()))

