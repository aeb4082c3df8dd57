"""Geometry of the 6-RUS manipulator: Table I of the paper plus every design value it omits.

Conventions (the paper gives none of these; hexarot chooses them and states them here):

* **World frame** ``world``: z up, gravity along -z, origin on the vertical axis of symmetry,
  ``base_height`` below the plane of the six motor-axis points. **Z is measured from the world
  origin**, so ``base_height`` is the reference of Z (0: Z from the motor-axis plane).
* **Task coordinates** ``pose = [X, Y, Z, theta, phi, psi]`` (m, rad) of the *platform frame*
  (the task point). The orientation is ``platform_to_world = Rx(theta) @ Ry(phi) @ Rz(psi)``
  (XYZ Cardan angles, intrinsic), singular only at ``phi = +-pi/2``.
* The six spherical-joint centres sit on a circle of radius ``platform_radius`` in a plane
  ``joint_depth`` below the platform frame (0 in the default design: the joints lie in the
  task point's plane, and ``base_height`` supplies the offset NOTES.md asks for).
* Legs come in three mirror-symmetric pairs centred at 0, 120 and 240 degrees. Leg ``2p`` is
  the ``-`` side of pair ``p`` and leg ``2p + 1`` the ``+`` side. All per-leg arrays are
  ordered leg 0..5.
* Motor ``i`` turns about ``motor_axes[i]`` through ``base_points[i]``; ``alpha = 0`` is the
  home pose :data:`NOMINAL_POSE` (the crank then points along ``crank_zero[i]``), and positive
  alpha turns the crank up from its horizontal outward direction.
* The universal joint at the crank tip turns first about the motor-axis direction
  (``beta``, fixed in the lower link) then about the crank's direction turned by beta
  (``gamma``, perpendicular to the motor axis); at
  ``beta = gamma = 0`` the upper link is perpendicular to the crank, in the plane normal to the
  motor axis.

Mass properties (shapes assumed): links are solid rods of radius ``link_radius``; the platform
is a solid disc (radius ``platform_disc_radius``, thickness ``platform_disc_thickness``) whose
centre of mass sits ``com_height`` above the task point along the platform z axis. A different
platform mass scales the disc's inertia with it (same shape, denser). For a plant that differs
from the design (an off-centre payload, a Monte-Carlo draw) the centre of mass may also be
moved sideways (``com_offset_x``, ``com_offset_y``, platform axes; the disc drawn where it was)
and the disc's inertia about its centre of mass scaled by ``platform_inertia_scale``; the
defaults (0, 0, 1) are the design and leave every generated file unchanged.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from .errors import InvalidInputError

__all__ = [
    "Geometry",
    "DEFAULT_GEOMETRY",
    "NOMINAL_POSE",
    "euler_to_rotation",
    "platform_to_world",
    "rotation_to_euler",
    "euler_rate_matrix",
]

#: The paper's initial pose of the robustness study, used as the nominal (home) pose.
NOMINAL_POSE = np.array([0.0, 0.0, 0.55, 0.0, 0.0, 0.0])


def read_only(a) -> np.ndarray:
    """A float copy of ``a`` that cannot be written (the array fields of frozen results)."""
    a = np.array(a, dtype=float)
    a.setflags(write=False)
    return a


def _rx(a: np.ndarray) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    o, z = np.ones_like(a), np.zeros_like(a)
    return np.stack([o, z, z, z, c, -s, z, s, c], axis=-1).reshape(*np.shape(a), 3, 3)


def _ry(a: np.ndarray) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    o, z = np.ones_like(a), np.zeros_like(a)
    return np.stack([c, z, s, z, o, z, -s, z, c], axis=-1).reshape(*np.shape(a), 3, 3)


def _rz(a: np.ndarray) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    o, z = np.ones_like(a), np.zeros_like(a)
    return np.stack([c, -s, z, s, c, z, z, z, o], axis=-1).reshape(*np.shape(a), 3, 3)


def euler_to_rotation(angles: np.ndarray) -> np.ndarray:
    """``platform_to_world`` rotation(s) ``Rx(theta) Ry(phi) Rz(psi)`` from ``(..., 3)`` angles."""
    a = np.asarray(angles, dtype=float)
    return _rx(a[..., 0]) @ _ry(a[..., 1]) @ _rz(a[..., 2])


def rotation_to_euler(rotation: np.ndarray) -> np.ndarray:
    """Inverse of :func:`euler_to_rotation` on the branch ``|phi| < pi/2``."""
    r = np.asarray(rotation, dtype=float)
    theta = np.arctan2(-r[..., 1, 2], r[..., 2, 2])
    phi = np.arcsin(np.clip(r[..., 0, 2], -1.0, 1.0))
    psi = np.arctan2(-r[..., 0, 1], r[..., 0, 0])
    return np.stack([theta, phi, psi], axis=-1)


def platform_to_world(pose: np.ndarray) -> np.ndarray:
    """4x4 homogeneous transform from the platform frame to the world frame of a pose."""
    p = np.asarray(pose, dtype=float)
    if p.shape != (6,) or not np.all(np.isfinite(p)):
        raise InvalidInputError(f"a pose is 6 finite values [X Y Z theta phi psi], got {pose!r}")
    out = np.eye(4)
    out[:3, :3] = euler_to_rotation(p[3:])
    out[:3, 3] = p[:3]
    return out


def euler_rate_matrix(angles: np.ndarray) -> np.ndarray:
    """``E`` with ``omega_world = E @ [theta_dot, phi_dot, psi_dot]`` (world-frame angular
    velocity)."""
    a = np.asarray(angles, dtype=float)
    th, ph = a[..., 0], a[..., 1]
    rx = _rx(th)
    rxy = rx @ _ry(ph)
    ex = np.broadcast_to(np.array([1.0, 0.0, 0.0]), (*th.shape, 3))
    ey = rx[..., :, 1]
    ez = rxy[..., :, 2]
    return np.stack([ex, ey, ez], axis=-1)


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


@dataclass(frozen=True)
class Geometry:
    """All geometric and mass parameters of the manipulator (SI units, angles in rad).

    The first five fields are Table I of the paper; the rest are hexarot's design values
    (see ``docs/design.md`` for how the defaults were chosen).
    """

    platform_mass: float = 6.0  # Mp, kg
    lower_link_mass: float = 0.243  # m, kg
    upper_link_mass: float = 0.383  # m', kg
    lower_link_length: float = 0.31  # l, m
    upper_link_length: float = 0.53  # l', m

    base_radius: float = 0.1566  # m, motor-axis points from the vertical axis
    base_half_angle: float = float(np.deg2rad(8.73))  # rad, half-angle of a motor pair
    platform_radius: float = 0.1605  # m, spherical-joint circle radius
    platform_half_angle: float = float(np.deg2rad(8.41))  # rad, of a platform joint pair
    platform_rotation: float = float(np.deg2rad(-11.38))  # rad, all platform joints
    motor_yaw: float = float(np.deg2rad(57.09))  # rad, axis turned in the horizontal
    motor_tilt: float = float(np.deg2rad(0.41))  # rad, axis raised from the horizontal
    joint_depth: float = 0.0  # m, spherical-joint plane below the platform frame
    base_height: float = 0.20  # m, motor-axis plane above the world origin (the reference of Z)
    elbow: int = -1  # assembly branch of the closed-form IK, +1 or -1

    com_height: float = 0.0  # m, platform centre of mass above the task point
    link_radius: float = 0.012  # m, rods' radius (inertia, visuals, clearance)
    platform_disc_radius: float = 0.15  # m
    platform_disc_thickness: float = 0.02  # m
    gravity: float = 9.81  # m/s^2
    com_offset_x: float = 0.0  # m, platform centre of mass off the z axis (platform frame)
    com_offset_y: float = 0.0  # m
    platform_inertia_scale: float = 1.0  # factor on the disc's inertia about its CoM

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            if f.name == "elbow":
                if isinstance(v, bool) or v not in (1, -1):
                    raise InvalidInputError(f"elbow must be the integer +1 or -1, got {v!r}")
                continue
            if isinstance(v, bool) or not isinstance(v, (int, float, np.floating, np.integer)):
                raise InvalidInputError(f"Geometry.{f.name} must be a number, got {v!r}")
            if not np.isfinite(v):
                raise InvalidInputError(f"Geometry.{f.name} must be finite, got {v!r}")
        if self.gravity < 0:
            raise InvalidInputError(f"Geometry.gravity is a magnitude (m/s^2, along -z), got "
                                    f"{self.gravity!r}")
        positive = (
            "platform_mass",
            "lower_link_mass",
            "upper_link_mass",
            "lower_link_length",
            "upper_link_length",
            "base_radius",
            "platform_radius",
            "link_radius",
            "platform_disc_radius",
            "platform_disc_thickness",
            "platform_inertia_scale",
        )
        for name in positive:
            if getattr(self, name) <= 0.0:
                raise InvalidInputError(f"Geometry.{name} must be > 0, got {getattr(self, name)}")

    def replace(self, **changes: float) -> Geometry:
        """A copy with some fields changed (e.g. ``platform_mass=60.0``)."""
        return dataclasses.replace(self, **changes)

    # ---- per-leg layout, world frame (motors) and platform frame (spherical joints) ----
    # cached: the dataclass is frozen, and the arrays are returned read-only
    @cached_property
    def _layout(self) -> tuple[np.ndarray, ...]:
        """Base points, motor axes, crank zero and crank-lift directions, each ``(6, 3)``."""
        d = self.base_half_angle
        r = np.array([np.cos(d), np.sin(d), 0.0])
        t = np.array([-np.sin(d), np.cos(d), 0.0])
        z = np.array([0.0, 0.0, 1.0])
        ct = np.cos(self.motor_tilt)
        axis = ct * (np.cos(self.motor_yaw) * -t + np.sin(self.motor_yaw) * r)
        axis = _unit(axis + np.sin(self.motor_tilt) * z)
        u = _unit(r - (r @ axis) * axis)
        w = np.cross(axis, u)
        b = self.base_radius * r + self.base_height * z
        mirror = np.diag([1.0, -1.0, 1.0])  # through the pair's centre line
        # the '-' leg is the mirror image; its axis flips so that +alpha still lifts the crank
        minus = (mirror @ b, -(mirror @ axis), mirror @ u, mirror @ w)
        plus = (b, axis, u, w)
        out = [np.zeros((6, 3)) for _ in range(4)]
        for p in range(3):
            rot = _rz(np.array(2.0 * np.pi * p / 3.0))
            for k, side in enumerate((minus, plus)):
                for j in range(4):
                    out[j][2 * p + k] = rot @ side[j]
        # measure alpha from the home pose: turn the crank's zero to its direction there
        home = self._home_alpha(*out)
        if home is not None:
            bb, aa, uu, ww = out
            c, s = np.cos(home)[:, None], np.sin(home)[:, None]
            out[2] = c * uu + s * ww
            out[3] = np.cross(aa, out[2])
        for a in out:
            a.setflags(write=False)
        return tuple(out)

    def _pair_layout(self) -> tuple[np.ndarray, ...]:
        """Base points, motor axes, crank zero and crank-lift directions, each ``(6, 3)``."""
        return self._layout

    def _home_alpha(self, b, axis, u, w) -> np.ndarray | None:
        """Closed-form motor angles of :data:`NOMINAL_POSE` in the raw crank basis (None if
        the home pose is out of reach); see :mod:`hexarot.leg_kinematics` for the equation."""
        l, lp = self.lower_link_length, self.upper_link_length
        joints = NOMINAL_POSE[:3] + self.platform_points @ euler_to_rotation(NOMINAL_POSE[3:]).T
        e = joints - b
        a_, b_ = 2 * l * np.sum(e * u, axis=1), 2 * l * np.sum(e * w, axis=1)
        c_ = np.sum(e * e, axis=1) + l**2 - lp**2
        rho = np.hypot(a_, b_)
        if np.any(np.abs(c_) >= rho):
            return None
        return np.arctan2(b_, a_) + self.elbow * np.arccos(c_ / rho)

    @property
    def base_points(self) -> np.ndarray:
        """``(6, 3)`` motor-axis points in the world frame, m."""
        return self._pair_layout()[0]

    @property
    def motor_axes(self) -> np.ndarray:
        """``(6, 3)`` unit motor axes in the world frame."""
        return self._pair_layout()[1]

    @property
    def crank_zero(self) -> np.ndarray:
        """``(6, 3)`` unit crank directions at ``alpha = 0`` (world)."""
        return self._pair_layout()[2]

    @property
    def crank_lift(self) -> np.ndarray:
        """``(6, 3)`` ``motor_axes x crank_zero``: crank direction at ``alpha = pi/2``."""
        return self._pair_layout()[3]

    @cached_property
    def platform_points(self) -> np.ndarray:
        """``(6, 3)`` spherical-joint centres in the platform frame, m."""
        pts = np.zeros((6, 3))
        for p in range(3):
            for k, s in enumerate((-1.0, 1.0)):
                ang = 2.0 * np.pi * p / 3.0 + s * self.platform_half_angle + self.platform_rotation
                pts[2 * p + k] = [
                    self.platform_radius * np.cos(ang),
                    self.platform_radius * np.sin(ang),
                    -self.joint_depth,
                ]
        pts.setflags(write=False)
        return pts

    # ---- mass properties -------------------------------------------------------------
    def rod_inertia(self, mass: float, length: float) -> np.ndarray:
        """Principal inertia (kg m^2) of a solid rod along its local axis, about its centre:
        ``[transverse, transverse, axial]``."""
        r = self.link_radius
        it = mass * (3.0 * r**2 + length**2) / 12.0
        return np.array([it, it, 0.5 * mass * r**2])

    @property
    def platform_inertia(self) -> np.ndarray:
        """Principal inertia (kg m^2) of the platform disc about its centre of mass (platform
        axes), times ``platform_inertia_scale`` (1: exact, so the design's values are those of
        the disc)."""
        m, r, h = self.platform_mass, self.platform_disc_radius, self.platform_disc_thickness
        it = m * (3.0 * r**2 + h**2) / 12.0
        return self.platform_inertia_scale * np.array([it, it, 0.5 * m * r**2])

    @property
    def platform_com(self) -> tuple[float, float, float]:
        """The platform's centre of mass in the platform frame, m."""
        return (self.com_offset_x, self.com_offset_y, self.com_height)


#: The default geometry. Its values come from :mod:`hexarot.design` (see ``docs/design.md``).
DEFAULT_GEOMETRY = Geometry()
