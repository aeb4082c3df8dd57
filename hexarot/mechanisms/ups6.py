"""A 6-UPS Stewart-Gough platform with prismatic actuators, as a URDF tree plus a sidecar.

Geometry (cited): the Stewart platform of the MathWorks SimMechanics case study, J. Smith and
J. Wendlandt, "Creating a Stewart Platform Model Using SimMechanics", MATLAB Digest, 2002
(its set-up script ``stewart_platform``/``mech_stewart_pid``, "Copyright 2002-2003 The
MathWorks"). Taken from it, in its own frame (world at the centre of the base plate, z up):

- base joints on a circle of radius 3.0 m at azimuths ``120 k -+ 2.5 deg`` (k = 0, 1, 2);
- platform joints on a circle of radius 1.0 m at azimuths ``120 k -+ 10 deg + 60 deg``;
- home: platform frame 2.0 m above the base, level;
- pairing: leg i joins base point i to platform point i - 1 (platform point 6 to leg 1);
- legs: a steel tube (outer radius 0.05 m, inner 0.03 m) and a solid steel piston (radius
  0.03 m), each 0.75 of the home leg length long, density 76e3 / 9.81 kg/m^3; the tube's
  centre of mass 3/8 of the home length from the base joint, the piston's 3/8 from the top;
- platform: a steel disc of radius 1.0 m and thickness 0.05 m (1216.9 kg); base: 3.0 m, 0.05 m.
With these the home leg length is L0 = 3.15380 m, the tube 92.1 kg and the piston 51.8 kg.

Changed or added here (stated, not from the source): the source's legs are U-C-U (universal,
cylindrical, universal); here they are U-P-S, as the issue asks: a universal joint at the base
(two revolutes), a prismatic actuator, a spherical joint at the platform. The stroke, not
given by the source, is L0 -+ 0.6 m (the tube and piston then overlap and stay above the
base joint: 0.75 L0 < L0 - 0.6 and L0 + 0.6 < 1.5 L0). Actuator effort 1e5 N, 1 m/s.

The tree: ``base`` carries the platform on a virtual 6-DOF chain ``platform_x, _y, _z``
(prismatic along world x, y, z) then ``platform_theta, _phi, _psi`` (revolute about the
current x, y, z axes, so the platform's rotation is ``Rx(theta) Ry(phi) Rz(psi)``, the task
convention), and six leg chains ``legI_u1`` (about the U frame's x) -> ``legI_u2`` (about y)
-> ``legI_actuator`` (prismatic along z). Each leg's U frame sits at its base joint with z
along the home leg direction and x = (leg x world z) / |...| horizontal, so every joint is 0
at home; the actuator's value *is* the leg length (its origin is the universal-joint centre).
The spherical joint is the cut: a fixed frame ``legI_ball`` at the piston tip and
``platform_ballI`` on the platform, a ``point_3d`` closure.

Mobility: nv = 6 + 6 * 3 = 24, 18 closure equations, rank 18 away from singularities, so
nv - rank = 6, the platform's six freedoms. No idle leg spin: the universal joint at the
base blocks the leg's rotation about its own axis, and the spherical joint is the closure,
not a chain of coordinates (an S-P-S leg would have one). With the six actuators locked the
mobility is 0.

The cross of each universal joint and the virtual chain's five intermediate links carry
:data:`hexarot.mechanisms.TINY_MASS` / ``TINY_INERTIA`` (MuJoCo refuses massless moving bodies).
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
    _rot_xyz_batch,
    _rpy,
    _Urdf,
    check_positive_fields,
    sidecar,
    write_pair,
)

__all__ = [
    "NAME",
    "Ups6Geometry",
    "DEFAULT_GEOMETRY",
    "POSE_JOINTS",
    "ACTUATED_JOINTS",
    "base_points",
    "platform_points",
    "leg_frames",
    "home_pose",
    "leg_lengths",
    "leg_joint_angles",
    "configuration",
    "urdf_string",
    "sidecar_dict",
    "write",
]

NAME = "ups6"
ACTUATED_JOINTS = tuple(f"leg{i}_actuator" for i in range(1, 7))


@dataclass(frozen=True)
class Ups6Geometry:
    """Dimensions (m, rad, kg/m^3); defaults: the MathWorks SimMechanics Stewart platform."""

    base_radius: float = 3.0
    platform_radius: float = 1.0
    base_half_angle: float = math.radians(2.5)
    platform_half_angle: float = math.radians(10.0)
    home_height: float = 2.0
    #: half the actuator stroke about the home leg length (not from the source)
    stroke: float = 0.6
    density: float = 76e3 / 9.81
    tube_outer_radius: float = 0.05
    tube_inner_radius: float = 0.03
    piston_radius: float = 0.03
    platform_thickness: float = 0.05
    base_thickness: float = 0.05
    actuator_effort: float = 1e5
    actuator_velocity: float = 1.0

    def __post_init__(self):
        check_positive_fields(self)
        if self.tube_inner_radius >= self.tube_outer_radius:
            raise InvalidInputError("Ups6Geometry.tube_inner_radius must be < tube_outer_radius")


DEFAULT_GEOMETRY = Ups6Geometry()


def base_points(g: Ups6Geometry = DEFAULT_GEOMETRY) -> np.ndarray:
    """(6, 3) base joint centres in the world, leg order."""
    k = np.repeat(np.arange(3), 2)
    a = 2 * np.pi / 3 * k + np.tile([-g.base_half_angle, g.base_half_angle], 3)
    return g.base_radius * np.stack([np.cos(a), np.sin(a), np.zeros(6)], axis=1)


def platform_points(g: Ups6Geometry = DEFAULT_GEOMETRY) -> np.ndarray:
    """(6, 3) platform joint centres in the platform frame, leg order (the source's
    permutation: leg 1 takes platform point 6, leg i point i - 1)."""
    k = np.repeat(np.arange(3), 2)
    a = 2 * np.pi / 3 * k + np.tile([-g.platform_half_angle, g.platform_half_angle], 3) + np.pi / 3
    pts = g.platform_radius * np.stack([np.cos(a), np.sin(a), np.zeros(6)], axis=1)
    return np.roll(pts, 1, axis=0)


def home_pose(g: Ups6Geometry = DEFAULT_GEOMETRY) -> np.ndarray:
    return np.array([0.0, 0.0, g.home_height, 0.0, 0.0, 0.0])


def leg_frames(g: Ups6Geometry = DEFAULT_GEOMETRY) -> np.ndarray:
    """(6, 3, 3) rotations of the legs' universal-joint frames in the world: columns x (first
    U axis, horizontal), y (second U axis), z (the home leg direction)."""
    legs = platform_points(g) + [0.0, 0.0, g.home_height] - base_points(g)
    z = legs / np.linalg.norm(legs, axis=1, keepdims=True)
    x = np.cross(z, [0.0, 0.0, 1.0])
    x /= np.linalg.norm(x, axis=1, keepdims=True)
    y = np.cross(z, x)
    return np.stack([x, y, z], axis=2)


def _home_length(g: Ups6Geometry) -> float:
    return float(leg_lengths(home_pose(g), g)[0])


def _leg_vectors(pose, g: Ups6Geometry) -> np.ndarray:
    """(..., 6, 3) vectors from each base joint to its platform joint, in the world."""
    p = _finite_array(pose, 6, "pose")
    rot = _rot_xyz_batch(p[..., 3], p[..., 4], p[..., 5])
    tops = np.einsum("...ij,kj->...ki", rot, platform_points(g)) + p[..., None, :3]
    return tops - base_points(g)


def leg_lengths(pose, g: Ups6Geometry = DEFAULT_GEOMETRY) -> np.ndarray:
    """Closed-form inverse kinematics: the six leg lengths (= actuator values, m) for task
    poses ``[x y z theta phi psi]`` of shape (..., 6); returns (..., 6). No stroke check."""
    return np.linalg.norm(_leg_vectors(pose, g), axis=-1)


def leg_joint_angles(pose, g: Ups6Geometry = DEFAULT_GEOMETRY, check_stroke: bool = True):
    """Every leg joint for poses (..., 6): ``(u1, u2, length)``, each (..., 6).

    The leg direction in its U frame is ``w = Rx(u1) Ry(u2) e_z = (sin u2, -sin u1 cos u2,
    cos u1 cos u2)``, so ``u2 = asin(w_x)``, ``u1 = atan2(-w_y, w_z)`` (unique with
    |u2| < 90 deg, which holds while a leg stays within 90 deg of its home direction).
    Raises UnreachablePoseError (leg named) outside the stroke when ``check_stroke``."""
    vec = _leg_vectors(pose, g)
    length = np.linalg.norm(vec, axis=-1)
    if check_stroke:
        lo, hi = _stroke(g)
        bad = (length < lo) | (length > hi)
        if np.any(bad):
            idx = np.argwhere(bad)[0]
            leg = int(idx[-1]) + 1
            value = float(length[tuple(idx)])
            raise UnreachablePoseError(
                f"ups6: leg {leg} would need length {value:.6g} m, outside its stroke "
                f"[{lo:.6g}, {hi:.6g}] m",
                leg=leg, excess=float(max(lo - value, value - hi) / (hi - lo)),
            )
    w = np.einsum("kji,...kj->...ki", leg_frames(g), vec) / length[..., None]
    u2 = np.arcsin(np.clip(w[..., 0], -1.0, 1.0))
    u1 = np.arctan2(-w[..., 1], w[..., 2])
    return u1, u2, length


def _stroke(g: Ups6Geometry) -> tuple[float, float]:
    l0 = _home_length(g)
    return l0 - g.stroke, l0 + g.stroke


def configuration(pose=None, g: Ups6Geometry = DEFAULT_GEOMETRY) -> dict[str, float]:
    """``{joint: value}`` of every joint for one pose (default: home), loops closed."""
    pose = home_pose(g) if pose is None else _finite_array(pose, 6, "pose")
    if pose.shape != (6,):
        raise InvalidInputError(f"configuration takes one pose of shape (6,), got {pose.shape}")
    u1, u2, length = leg_joint_angles(pose, g)
    q = {name: float(v) for name, v in zip(POSE_JOINTS, pose, strict=True)}
    for i in range(6):
        q[f"leg{i + 1}_u1"] = float(u1[i])
        q[f"leg{i + 1}_u2"] = float(u2[i])
        q[f"leg{i + 1}_actuator"] = float(length[i])
    return q


def urdf_string(g: Ups6Geometry = DEFAULT_GEOMETRY) -> str:
    l0 = _home_length(g)
    lo, hi = _stroke(g)
    part = 0.75 * l0  # tube and piston length (source)
    rho = g.density
    tube_mass = rho * math.pi * (g.tube_outer_radius**2 - g.tube_inner_radius**2) * part
    tube_t, tube_a = _cylinder_inertia(tube_mass, g.tube_outer_radius, part, g.tube_inner_radius)
    piston_mass = rho * math.pi * g.piston_radius**2 * part
    piston_t, piston_a = _cylinder_inertia(piston_mass, g.piston_radius, part)
    top_mass = rho * math.pi * g.platform_radius**2 * g.platform_thickness
    top_t, top_a = _cylinder_inertia(top_mass, g.platform_radius, g.platform_thickness)
    base_mass = rho * math.pi * g.base_radius**2 * g.base_thickness
    base_t, base_a = _cylinder_inertia(base_mass, g.base_radius, g.base_thickness)

    u = _Urdf(NAME, "Generated by hexarot.mechanisms.ups6; do not edit by hand. Loop closures, "
                    "actuators and task: ups6.json beside this file.")
    u.material("base_grey", (0.35, 0.37, 0.40, 1))
    u.material("tube_black", (0.12, 0.12, 0.14, 1))
    u.material("piston_steel", (0.70, 0.72, 0.76, 1))
    u.material("platform_teal", (0.10, 0.55, 0.55, 1))
    zero = (0.0, 0.0, 0.0)
    half_t = g.base_thickness / 2
    u.link("base", base_mass, (0.0, 0.0, -half_t), (base_t, base_t, base_a),
           [((0.0, 0.0, -half_t), zero, "cylinder",
             {"radius": g.base_radius, "length": g.base_thickness}, "base_grey")])
    big = 10.0 * g.base_radius
    limits = [(-big, big), (-big, big), (-big, big)] + [(-math.pi / 2, math.pi / 2)] * 3
    u.virtual_chain(POSE_JOINTS, [(lo, hi, 1e6, 100.0) for lo, hi in limits], lambda: u.link(
        "platform", top_mass, zero, (top_t, top_t, top_a),
        [(zero, zero, "cylinder", {"radius": g.platform_radius,
                                   "length": g.platform_thickness}, "platform_teal")]))
    for i, p in enumerate(platform_points(g), start=1):
        u.link(f"platform_ball{i}")
        u.joint(f"platform_ball{i}_fixed", "fixed", "platform", f"platform_ball{i}", xyz=p)
    frames = leg_frames(g)
    for i, (b, rot) in enumerate(zip(base_points(g), frames, strict=True), start=1):
        leg = f"leg{i}"
        u.tiny_link(f"{leg}_cross")
        u.joint(f"{leg}_u1", "revolute", "base", f"{leg}_cross", xyz=b, rpy=_rpy(rot),
                axis=(1, 0, 0), limit=(-math.pi / 2, math.pi / 2, 1e6, 100.0))
        u.link(f"{leg}_cylinder", tube_mass, (0.0, 0.0, part / 2), (tube_t, tube_t, tube_a),
               [((0.0, 0.0, part / 2), zero, "cylinder",
                 {"radius": g.tube_outer_radius, "length": part}, "tube_black")])
        u.joint(f"{leg}_u2", "revolute", f"{leg}_cross", f"{leg}_cylinder", axis=(0, 1, 0),
                limit=(-math.pi / 2, math.pi / 2, 1e6, 100.0))
        u.link(f"{leg}_piston", piston_mass, (0.0, 0.0, -part / 2),
               (piston_t, piston_t, piston_a),
               [((0.0, 0.0, -part / 2), zero, "cylinder",
                 {"radius": g.piston_radius, "length": part}, "piston_steel")])
        u.joint(f"{leg}_actuator", "prismatic", f"{leg}_cylinder", f"{leg}_piston",
                axis=(0, 0, 1), limit=(lo, hi, g.actuator_effort, g.actuator_velocity))
        u.link(f"{leg}_ball")
        u.joint(f"{leg}_ball_fixed", "fixed", f"{leg}_piston", f"{leg}_ball")
    return u.string()


def sidecar_dict(g: Ups6Geometry = DEFAULT_GEOMETRY) -> dict:
    closures = [
        {"name": f"ball{i}", "type": "point_3d", "frame_a": f"leg{i}_ball",
         "frame_b": f"platform_ball{i}"}
        for i in range(1, 7)
    ]
    return sidecar(NAME, closures, ACTUATED_JOINTS, "pose", configuration(None, g), POSE_JOINTS)


def write(directory, g: Ups6Geometry = DEFAULT_GEOMETRY) -> tuple[Path, Path]:
    """Write ``ups6.urdf`` and ``ups6.json`` into ``directory`` (created if missing)."""
    return write_pair(directory, NAME, urdf_string(g), sidecar_dict(g))
