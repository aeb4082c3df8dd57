"""A 3-DOF translational Delta robot, as a URDF tree plus a ``hexarot-mechanism/2`` sidecar.

Geometry (cited): the ABB FlexPicker IRB 360 dimension set of R. L. Williams II, "The Delta
Parallel Robot: Kinematics Solutions", Internet publication, Ohio University, 2015/2016
(www.ohio.edu/people/williar4/html/pdf/DeltaKin.pdf, the revolute-input examples):

- base equilateral triangle side ``sB = 0.567 m``: the motor axes lie on its sides, at
  ``wB = sqrt(3)/6 sB = 0.16368 m`` from the centre;
- platform triangle side ``sP = 0.076 m``: the forearms' mid-lines meet the platform at
  ``wP = sqrt(3)/6 sP = 0.02194 m`` from its centre;
- upper arm ``L = 0.524 m``, parallelogram rods ``l = 1.244 m``, parallelogram width
  ``h = 0.131 m`` (the two rods' spacing, along the motor axis);
- legs at azimuths -90, 30, 150 deg (Williams' B1 = (0, -wB, 0)); base plane z = 0, z up,
  the platform below (z < 0).

Stated here (not from the source): the motor angle ``thetaI`` is 0 with the upper arm
horizontal and pointing outward, positive turning it down (about the tangent
``t = (-sin a, cos a, 0)`` of leg azimuth a); masses are assumed: upper arm 0.9 kg (a
cylinder of radius 0.02 m), each rod 0.12 kg (radius 0.007 m), platform 0.6 kg (a disc of
radius 0.08 m, 0.02 m thick); motor range [-pi/2, pi/2], 150 N m, 20 rad/s. Reference: the
platform at (0, 0, -1.2) m, motor angles 15.2 deg.

The tree: ``base`` carries the platform on a virtual 3-DOF prismatic chain ``platform_x, _y,
_z`` (a translational Delta keeps the platform level); each motor ``motorI`` (axis t) turns
``armI``; at the arm's end sit two elbows ``rodIa``/``rodIb`` at -+h/2 along t, and from each
a rod hangs on a spherical joint written as three revolutes ``rodIs_x -> rodIs_y -> rodIs_z``
(about the elbow's x = t, then y, then z; ``rodIs_lx`` and ``rodIs_ly`` are the tiny-mass
intermediate links, :data:`hexarot.mechanisms.TINY_MASS` / ``TINY_INERTIA``). The rod lies
along its frame's -z, so ``rodIs_z`` is its spin about its own axis: an idle freedom, as with
every spherical-spherical rod. Its lower end ``rodIs_end`` closes onto ``platform_Is`` (at
``wP u -+ h/2 t`` on the platform) with a ``point_3d`` closure. The x-y-z decomposition is
singular only with a rod along t (the parallelogram folded flat), outside the workspace.

Mobility: nv = 3 + 3 * (1 + 2 * 3) = 24 and 6 * 3 = 18 closure equations. The motion is
the platform's three translations plus the six idle rod spins: nv - rank = 9, so rank = 15
and three closure equations are redundant. They are redundant because the prismatic virtual
chain fixes the orientation by construction: with a 6-DOF virtual chain the same mechanism
has nv = 27, rank 18, and the three parallelograms are what keep it level. With the motors
locked the mobility is 6 (the spins) and the platform is immobile.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import InvalidInputError, UnreachablePoseError
from . import (
    POSE_JOINTS,
    _cylinder_inertia,
    _finite_array,
    _rpy,
    _Urdf,
    check_positive_fields,
    sidecar,
    write_pair,
)

__all__ = [
    "NAME",
    "DeltaGeometry",
    "DEFAULT_GEOMETRY",
    "POSITION_JOINTS",
    "ACTUATED_JOINTS",
    "REFERENCE_POSITION",
    "leg_azimuths",
    "motor_frames",
    "reachable",
    "motor_angles",
    "elbow_points",
    "rod_joint_angles",
    "configuration",
    "urdf_string",
    "sidecar_dict",
    "write",
]

NAME = "delta"
POSITION_JOINTS = POSE_JOINTS[:3]
ACTUATED_JOINTS = ("motor1", "motor2", "motor3")
SIDES = ("a", "b")
REFERENCE_POSITION = np.array([0.0, 0.0, -1.2])


@dataclass(frozen=True)
class DeltaGeometry:
    """Dimensions (m, kg); defaults: Williams II's ABB FlexPicker IRB 360 set, assumed masses."""

    base_side: float = 0.567
    platform_side: float = 0.076
    upper_arm: float = 0.524
    rod_length: float = 1.244
    rod_spacing: float = 0.131
    arm_mass: float = 0.9
    arm_radius: float = 0.02
    rod_mass: float = 0.12
    rod_radius: float = 0.007
    platform_mass: float = 0.6
    platform_radius: float = 0.08
    platform_thickness: float = 0.02
    motor_effort: float = 150.0
    motor_velocity: float = 20.0

    def __post_init__(self):
        check_positive_fields(self)

    @property
    def base_offset(self) -> float:
        """wB: centre of the base to each motor axis."""
        return math.sqrt(3.0) / 6.0 * self.base_side

    @property
    def platform_offset(self) -> float:
        """wP: centre of the platform to each forearm's mid-line."""
        return math.sqrt(3.0) / 6.0 * self.platform_side


DEFAULT_GEOMETRY = DeltaGeometry()


def leg_azimuths() -> np.ndarray:
    return np.radians([-90.0, 30.0, 150.0])


def _radial_tangent() -> tuple[np.ndarray, np.ndarray]:
    a = leg_azimuths()
    u = np.stack([np.cos(a), np.sin(a), np.zeros(3)], axis=1)
    t = np.stack([-np.sin(a), np.cos(a), np.zeros(3)], axis=1)
    return u, t


def motor_frames() -> np.ndarray:
    """(3, 3, 3) motor-frame rotations: columns x = t (the motor axis), y = u (the arm at
    theta = 0), z = -e_z; the arm lies along local y, so theta > 0 turns it down."""
    u, t = _radial_tangent()
    down = np.tile([0.0, 0.0, -1.0], (3, 1))
    return np.stack([t, u, down], axis=2)


def _closure_terms(position, g: DeltaGeometry):
    """E cos(theta) + F sin(theta) = G per leg: the mid-line elbow on the sphere of radius
    l about the platform point. Returns E, F, G of shape (..., 3)."""
    p = _finite_array(position, 3, "position")
    u, _ = _radial_tangent()
    d = p[..., None, :] + (g.platform_offset - g.base_offset) * u  # (..., 3 legs, 3)
    e = 2.0 * g.upper_arm * np.sum(d * u, axis=-1)
    f = -2.0 * g.upper_arm * d[..., 2]
    gg = g.upper_arm**2 + np.sum(d * d, axis=-1) - g.rod_length**2
    return e, f, gg


def reachable(position, g: DeltaGeometry = DEFAULT_GEOMETRY) -> np.ndarray:
    """Boolean (...,): every leg's closure circle meets the rod sphere (|G| < sqrt(E^2+F^2))."""
    e, f, gg = _closure_terms(position, g)
    return np.all(np.abs(gg) < np.hypot(e, f), axis=-1)


def motor_angles(position, g: DeltaGeometry = DEFAULT_GEOMETRY) -> np.ndarray:
    """Closed-form inverse kinematics: motor angles (..., 3) for platform positions (..., 3).

    Per leg, the mid-line elbow ``A = B + L (cos theta u - sin theta e_z)`` must lie at l
    from the platform point ``P = p + wP u``: ``E cos theta + F sin theta = G``, solved as
    ``theta = atan2(F, E) - acos(G / sqrt(E^2 + F^2))``, the branch with the elbow outward.
    Raises UnreachablePoseError naming the first leg that cannot reach."""
    e, f, gg = _closure_terms(position, g)
    r = np.hypot(e, f)
    ratio = gg / np.where(r > 0, r, 1.0)
    bad = ~(np.abs(ratio) < 1.0) | (r == 0)
    if np.any(bad):
        idx = np.argwhere(bad)[0]
        leg = int(idx[-1]) + 1
        raise UnreachablePoseError(
            f"delta: leg {leg} cannot reach position "
            f"{np.asarray(position, dtype=float)[tuple(idx[:-1])].tolist()}",
            leg=leg, excess=float(abs(ratio[tuple(idx)]) - 1.0),
        )
    return np.arctan2(f, e) - np.arccos(ratio)


def elbow_points(theta, g: DeltaGeometry = DEFAULT_GEOMETRY) -> np.ndarray:
    """(..., 3 legs, 3) mid-line elbow positions in the world for motor angles (..., 3)."""
    th = _finite_array(theta, 3, "theta")
    u, _ = _radial_tangent()
    arm = np.cos(th)[..., None] * u - np.sin(th)[..., None] * np.array([0.0, 0.0, 1.0])
    return g.base_offset * u + g.upper_arm * arm


def rod_joint_angles(position, g: DeltaGeometry = DEFAULT_GEOMETRY):
    """Motor and rod joints for platform positions (..., 3): ``(theta, rx, ry)`` with theta
    (..., 3) and rx, ry (..., 3 legs, 2 rods); the spins ``rodIs_z`` are free (0 here).

    The rod direction in its elbow frame is ``w = Rx(rx) Ry(ry) (-e_z) = (-sin ry,
    sin rx cos ry, -cos rx cos ry)``: ``ry = asin(-w_x)``, ``rx = atan2(w_y, -w_z)``. Both rods
    of a leg are parallel (both ends are offset by the same -+h/2 t), so rx, ry are the same
    for the two; they are returned per rod to keep the joint layout explicit."""
    p = _finite_array(position, 3, "position")
    theta = motor_angles(p, g)
    u, _ = _radial_tangent()
    rod = p[..., None, :] + g.platform_offset * u - elbow_points(theta, g)  # (..., 3, 3)
    w_world = rod / np.linalg.norm(rod, axis=-1, keepdims=True)
    # elbow frame = motor frame turned by theta about its x axis
    m = motor_frames()
    c, s = np.cos(theta), np.sin(theta)
    # components of w in the motor frame, then undo Rx(theta)
    wm = np.einsum("kji,...kj->...ki", m, w_world)
    wx = wm[..., 0]
    wy = c * wm[..., 1] + s * wm[..., 2]
    wz = -s * wm[..., 1] + c * wm[..., 2]
    ry = np.arcsin(np.clip(-wx, -1.0, 1.0))
    rx = np.arctan2(wy, -wz)
    return theta, np.repeat(rx[..., None], 2, axis=-1), np.repeat(ry[..., None], 2, axis=-1)


def configuration(position=None, g: DeltaGeometry = DEFAULT_GEOMETRY) -> dict[str, float]:
    """``{joint: value}`` of every joint for one platform position (default: the reference),
    loops closed, rod spins 0."""
    p = REFERENCE_POSITION if position is None else _finite_array(position, 3, "position")
    if p.shape != (3,):
        raise InvalidInputError(f"configuration takes one position of shape (3,), got {p.shape}")
    theta, rx, ry = rod_joint_angles(p, g)
    q = {name: float(v) for name, v in zip(POSITION_JOINTS, p, strict=True)}
    for i in range(3):
        q[f"motor{i + 1}"] = float(theta[i])
        for k, s in enumerate(SIDES):
            rod = f"rod{i + 1}{s}"
            q[f"{rod}_x"] = float(rx[i, k])
            q[f"{rod}_y"] = float(ry[i, k])
            q[f"{rod}_z"] = 0.0
    return q


def urdf_string(g: DeltaGeometry = DEFAULT_GEOMETRY) -> str:
    zero = (0.0, 0.0, 0.0)
    arm_t, arm_a = _cylinder_inertia(g.arm_mass, g.arm_radius, g.upper_arm)
    rod_t, rod_a = _cylinder_inertia(g.rod_mass, g.rod_radius, g.rod_length)
    top_t, top_a = _cylinder_inertia(g.platform_mass, g.platform_radius, g.platform_thickness)
    u = _Urdf(NAME, "Generated by hexarot.mechanisms.delta; do not edit by hand. Loop "
                    "closures, actuators and task: delta.json beside this file.")
    u.material("base_grey", (0.35, 0.37, 0.40, 1))
    u.material("arm_orange", (0.93, 0.47, 0.13, 1))
    u.material("rod_steel", (0.70, 0.72, 0.76, 1))
    u.material("platform_teal", (0.10, 0.55, 0.55, 1))
    u.link("base", visuals=[((0.0, 0.0, 0.02), zero, "cylinder",
                             {"radius": 2.0 * g.base_offset, "length": 0.04}, "base_grey")])
    # virtual prismatic chain: the task coordinates are its joint values
    limits = [(-1.0, 1.0), (-1.0, 1.0), (-2.5, 0.0)]
    u.virtual_chain(POSITION_JOINTS, [(*lim, 1e4, 100.0) for lim in limits], lambda: u.link(
        "platform", g.platform_mass, zero, (top_t, top_t, top_a),
        [(zero, zero, "cylinder", {"radius": g.platform_radius,
                                   "length": g.platform_thickness}, "platform_teal")]))
    radial, tangent = _radial_tangent()
    half = g.rod_spacing / 2.0
    for i in range(3):
        for s, sign in zip(SIDES, (-1.0, 1.0), strict=True):
            name = f"platform_{i + 1}{s}"
            u.link(name)
            u.joint(f"{name}_fixed", "fixed", "platform", name,
                    xyz=g.platform_offset * radial[i] + sign * half * tangent[i])
    frames = motor_frames()
    arm_visual_rpy = (-math.pi / 2, 0.0, 0.0)  # URDF cylinders lie along z; the arm along y
    for i in range(3):
        leg = i + 1
        u.link(f"arm{leg}", g.arm_mass, (0.0, g.upper_arm / 2, 0.0), (arm_t, arm_a, arm_t),
               [((0.0, g.upper_arm / 2, 0.0), arm_visual_rpy, "cylinder",
                 {"radius": g.arm_radius, "length": g.upper_arm}, "arm_orange")])
        u.joint(f"motor{leg}", "revolute", "base", f"arm{leg}",
                xyz=g.base_offset * radial[i], rpy=_rpy(frames[i]), axis=(1, 0, 0),
                limit=(-math.pi / 2, math.pi / 2, g.motor_effort, g.motor_velocity))
        for s, sign in zip(SIDES, (-1.0, 1.0), strict=True):
            rod = f"rod{leg}{s}"
            u.tiny_link(f"{rod}_lx")
            u.joint(f"{rod}_x", "revolute", f"arm{leg}", f"{rod}_lx",
                    xyz=(sign * half, g.upper_arm, 0.0), axis=(1, 0, 0),
                    limit=(-math.pi, math.pi, 1e3, 100.0))
            u.tiny_link(f"{rod}_ly")
            u.joint(f"{rod}_y", "revolute", f"{rod}_lx", f"{rod}_ly", axis=(0, 1, 0),
                    limit=(-math.pi, math.pi, 1e3, 100.0))
            u.link(rod, g.rod_mass, (0.0, 0.0, -g.rod_length / 2), (rod_t, rod_t, rod_a),
                   [((0.0, 0.0, -g.rod_length / 2), zero, "cylinder",
                     {"radius": g.rod_radius, "length": g.rod_length}, "rod_steel")])
            u.joint(f"{rod}_z", "revolute", f"{rod}_ly", rod, axis=(0, 0, 1),
                    limit=(-math.pi, math.pi, 1e3, 100.0))
            u.link(f"{rod}_end")
            u.joint(f"{rod}_end_fixed", "fixed", rod, f"{rod}_end",
                    xyz=(0.0, 0.0, -g.rod_length))
    return u.string()


def sidecar_dict(g: DeltaGeometry = DEFAULT_GEOMETRY) -> dict:
    closures = [
        {"name": f"rod{i}{s}", "type": "point_3d", "frame_a": f"rod{i}{s}_end",
         "frame_b": f"platform_{i}{s}"}
        for i in range(1, 4) for s in SIDES
    ]
    return sidecar(NAME, closures, ACTUATED_JOINTS, "position", configuration(None, g),
                   POSITION_JOINTS)


def write(directory, g: DeltaGeometry = DEFAULT_GEOMETRY) -> tuple[Path, Path]:
    """Write ``delta.urdf`` and ``delta.json`` into ``directory`` (created if missing)."""
    return write_pair(directory, NAME, urdf_string(g), sidecar_dict(g))

