"""The description's values: :class:`Rus6Body`, :class:`Rus6Leg` and
:class:`Rus6Description` (frozen, checked when made; see :mod:`hexarot.rus6` for the fields'
frames and conventions), with the default bodies' shapes and masses."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..errors import DescriptionError
from .checks import MAX_LENGTH, _array, _number, _per_leg, _rigid, _tuple2
from .ik import inverse_kinematics

ROD_ENDS = ("universal_spherical", "spherical_spherical")
#: the default shapes (the current model's): rods' radius, the platform disc
ROD_RADIUS = 0.012
DISC_RADIUS, DISC_THICKNESS = 0.15, 0.02
#: Table I masses, kg: crank (lower link), rod (upper link), platform
TABLE_I_MASS = {"crank": 0.243, "rod": 0.383, "platform": 6.0}


@dataclass(frozen=True)
class Rus6Body:
    """Mass properties of a body (see :mod:`hexarot.rus6` for its frame); ``com`` and
    ``inertia`` None: the default shape's, with this mass."""

    mass: float
    com: tuple[float, float, float] | None = None
    inertia: tuple[float, ...] | None = None  # ixx iyy izz ixy ixz iyz about the com

    def __post_init__(self):
        m = _number(self.mass, "mass")
        if m <= 0.0:
            raise DescriptionError(f"mass must be > 0 (kg), got {m!r}")
        object.__setattr__(self, "mass", m)
        if self.com is not None:
            object.__setattr__(self, "com", tuple(float(x) for x in _array(self.com, (3,),
                                                                             "com")))
        if self.inertia is not None:
            a = np.asarray(self.inertia, dtype=float).ravel()
            if a.size == 3:
                a = np.concatenate([a, np.zeros(3)])
            a = _array(a, (6,), "inertia ([ixx iyy izz ixy ixz iyz] or 3 principal values)")
            ev = np.linalg.eigvalsh(_inertia_matrix(a))
            tol = 1e-12 * max(1.0, float(np.abs(ev).max()))
            if ev.min() < -tol or ev[2] > ev[0] + ev[1] + tol:
                raise DescriptionError(
                    f"inertia {a.tolist()} is not a rigid body's: principal values "
                    f"{ev.tolist()} must be >= 0 and each at most the sum of the others")
            object.__setattr__(self, "inertia", tuple(float(x) + 0.0 for x in a))


def _inertia_matrix(a) -> np.ndarray:
    ixx, iyy, izz, ixy, ixz, iyz = a
    return np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])


@dataclass(frozen=True)
class Rus6Leg:
    """One leg: the motor frame (4x4 in the base frame), the anchor (platform frame, m), the
    assembly branch (+1/-1), the angle offset (rad), the motor's limits [lo, hi] (rad) and
    optionally the ball joint's cone half-angle (rad). Fields that are not valid raise
    DescriptionError naming the field (:func:`description_from_dict` adds the leg)."""

    motor_pose: tuple
    platform_anchor: tuple
    branch: int
    angle_offset: float = 0.0
    limits: tuple[float, float] = (-math.pi, math.pi)
    ball_cone: float | None = None

    def __post_init__(self):
        object.__setattr__(self, "motor_pose", _tuple2(_rigid(self.motor_pose, "motor_pose")))
        object.__setattr__(self, "platform_anchor", tuple(
            float(x) + 0.0 for x in _array(self.platform_anchor, (3,), "platform_anchor")))
        b = self.branch
        if isinstance(b, bool) or not isinstance(b, (int, np.integer, float)) or b not in (1, -1):
            raise DescriptionError(f"branch must be +1 or -1, got {b!r}")
        object.__setattr__(self, "branch", int(b))
        object.__setattr__(self, "angle_offset", _number(self.angle_offset, "angle_offset"))
        lim = _array(self.limits, (2,), "limits")
        if not lim[0] < lim[1] or lim[1] - lim[0] > 2.0 * math.pi:
            raise DescriptionError(
                f"limits must be [lo, hi] with lo < hi and hi - lo <= 2 pi (rad), got "
                f"{lim.tolist()}")
        object.__setattr__(self, "limits", (float(lim[0]), float(lim[1])))
        if self.ball_cone is not None:
            c = _number(self.ball_cone, "ball_cone")
            if not 0.0 < c <= math.pi:
                raise DescriptionError(f"ball_cone is a half-angle in (0, pi] rad, got {c!r}")
            object.__setattr__(self, "ball_cone", c)

    @property
    def motor_matrix(self) -> np.ndarray:
        return np.array(self.motor_pose)


def _default_body(kind: str, length: float, mass: float) -> tuple[np.ndarray, np.ndarray]:
    """(com, inertia 6) of the default shapes: rods of radius ROD_RADIUS, the disc."""
    if kind == "platform":
        r, h = DISC_RADIUS, DISC_THICKNESS
        it = mass * (3.0 * r**2 + h**2) / 12.0
        return np.zeros(3), np.array([it, it, 0.5 * mass * r**2, 0.0, 0.0, 0.0])
    it = mass * (3.0 * ROD_RADIUS**2 + length**2) / 12.0
    ax = 0.5 * mass * ROD_RADIUS**2
    if kind == "crank":  # along x
        return np.array([length / 2, 0.0, 0.0]), np.array([ax, it, it, 0.0, 0.0, 0.0])
    return np.array([0.0, 0.0, length / 2]), np.array([it, it, ax, 0.0, 0.0, 0.0])


@dataclass(frozen=True)
class Rus6Description:
    """A 6-RUS machine, leg by leg (:mod:`hexarot.rus6`). Lengths are stored per leg."""

    legs: tuple[Rus6Leg, ...]
    crank_length: tuple[float, ...]
    rod_length: tuple[float, ...]
    reference_pose: tuple[float, ...]
    crank: Rus6Body = field(default_factory=lambda: Rus6Body(TABLE_I_MASS["crank"]))
    rod: Rus6Body = field(default_factory=lambda: Rus6Body(TABLE_I_MASS["rod"]))
    platform: Rus6Body = field(default_factory=lambda: Rus6Body(TABLE_I_MASS["platform"]))
    task_offset: tuple | None = None
    rod_ends: str = "universal_spherical"
    name: str = "rus6"
    #: every motor's torque limit (N m) and speed limit (rad/s): the URDF's effort and
    #: velocity (default the paper machine's motors)
    motor_torque: float = 200.0
    motor_speed: float = 20.0

    def __post_init__(self):
        legs = tuple(self.legs)
        if len(legs) != 6:
            raise DescriptionError(f"legs: a 6-RUS has six legs, got {len(legs)}")
        for i, leg in enumerate(legs):
            if not isinstance(leg, Rus6Leg):
                raise DescriptionError(f"leg {i + 1} (legs[{i}]) must be a Rus6Leg, got "
                                       f"{type(leg).__name__}")
        object.__setattr__(self, "legs", legs)
        object.__setattr__(self, "crank_length", _per_leg(self.crank_length, "crank_length"))
        object.__setattr__(self, "rod_length", _per_leg(self.rod_length, "rod_length"))
        object.__setattr__(self, "reference_pose", tuple(
            float(x) for x in _array(self.reference_pose, (6,), "reference_pose")))
        for kind in ("crank", "rod", "platform"):
            if not isinstance(getattr(self, kind), Rus6Body):
                raise DescriptionError(f"{kind} must be a Rus6Body, got {getattr(self, kind)!r}")
        if self.task_offset is not None:
            t = _rigid(self.task_offset, "task_offset")
            object.__setattr__(self, "task_offset",
                               None if np.array_equal(t, np.eye(4)) else _tuple2(t))
        for key in ("motor_torque", "motor_speed"):
            value = getattr(self, key)
            if (isinstance(value, bool) or not isinstance(value, (int, float))
                    or not (math.isfinite(value) and value > 0)):
                unit = "N m" if key == "motor_torque" else "rad/s"
                raise DescriptionError(f"{key} must be a positive number of {unit}, got "
                                       f"{value!r}")
            object.__setattr__(self, key, float(value))
        if self.rod_ends not in ROD_ENDS:
            raise DescriptionError(f"rod_ends {self.rod_ends!r} is not known; valid values are "
                                   f"{list(ROD_ENDS)}")
        if not isinstance(self.name, str) or not self.name.replace("_", "").replace(
                "-", "").isalnum():
            raise DescriptionError(f"name must be letters, digits, '-' or '_' (it names the "
                                   f"files), got {self.name!r}")
        self._check_units()
        self._check_reference()

    def _check_units(self) -> None:
        """Lengths in metres: a machine larger than MAX_LENGTH (20 m) is a file written in
        millimetres (a crank of 25, a platform radius of 55), refused saying so."""
        lengths = {"crank_length": max(self.crank_length), "rod_length": max(self.rod_length),
                   "a motor position": max(float(np.abs(leg.motor_matrix[:3, 3]).max())
                                           for leg in self.legs),
                   "a platform anchor": max(float(np.abs(leg.platform_anchor).max())
                                            for leg in self.legs),
                   "the reference height": abs(self.reference_pose[2])}
        for what, value in lengths.items():
            if value > MAX_LENGTH:
                raise DescriptionError(
                    f"{what} is {value:g}: looks like mm: write metres ({value / 1000:g} m?); "
                    f"hexarot-rus6/1 lengths are in m")

    def _check_reference(self) -> None:
        """Every leg closes at the reference pose, within its motor limits."""
        sol = inverse_kinematics(self, np.array(self.reference_pose), check=False)
        for i in range(6):
            r = float(sol.reach_ratio[0, i])
            if not r < 1.0:
                d = float(np.linalg.norm(sol.anchors[0, i] - self.legs[i].motor_matrix[:3, 3]))
                raise DescriptionError(
                    f"leg {i + 1} (legs[{i}]): platform_anchor {list(self.legs[i].platform_anchor)}"
                    f" cannot assemble at the reference pose {list(self.reference_pose)}: reach "
                    f"ratio {r:.4g} >= 1 (anchor {d:.4g} m from the motor origin; crank "
                    f"{self.crank_length[i]:g} m, rod {self.rod_length[i]:g} m)")
            h = float(sol.headroom[0, i])
            if h < 0.0:
                raise DescriptionError(
                    f"leg {i + 1} (legs[{i}]): the reference pose needs motor angle "
                    f"{sol.angles[0, i]:.4g} rad, outside its limits {list(self.legs[i].limits)}")

    # arrays, (6, ...) per leg
    @property
    def motor_matrices(self) -> np.ndarray:
        return np.array([leg.motor_pose for leg in self.legs])

    @property
    def anchors(self) -> np.ndarray:
        return np.array([leg.platform_anchor for leg in self.legs])

    @property
    def task_matrix(self) -> np.ndarray:
        return np.eye(4) if self.task_offset is None else np.array(self.task_offset)

    def body(self, kind: str, leg: int = 0) -> tuple[float, np.ndarray, np.ndarray]:
        """(mass, com, inertia 6) of ``kind`` ("crank", "rod", "platform") of leg ``leg``
        (0-5), defaults filled in."""
        b = getattr(self, kind)
        length = {"crank": self.crank_length, "rod": self.rod_length}.get(kind, (0.0,) * 6)[leg]
        com, inertia = _default_body(kind, length, b.mass)
        return (b.mass, com if b.com is None else np.array(b.com),
                inertia if b.inertia is None else np.array(b.inertia))
