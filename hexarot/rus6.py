"""Any rotary Stewart platform (6-RUS) described leg by leg: format ``hexarot-rus6/1``.

A family module above the generic core: a :class:`Rus6Description` (six :class:`Rus6Leg`)
gives a URDF tree cut at the platform's ball joints plus a ``hexarot-mechanism/2`` sidecar
(:func:`urdf_string`, :func:`sidecar_dict`), a :class:`~hexarot.core.Mechanism`
(:func:`build`, :func:`load`, :func:`from_legs`) and closed-form leg IK for any layout
(:func:`inverse_kinematics`). :func:`paper_description` is the paper's machine in this form.

The file (JSON, SI units, angles in rad)::

    {"format": "hexarot-rus6/1", "name": "paper",
     "crank_length": 0.31,                 # one value, or six (one per leg)
     "rod_length": 0.53,                   # one value, or six
     "rod_ends": "universal_spherical",    # or "spherical_spherical"
     "reference_pose": [0, 0, 0.55, 0, 0, 0],
     "task_offset": [[1,0,0,0], ...],      # optional 4x4: the task frame in the platform frame
     "crank": {"mass": 0.243, "com": [...], "inertia": [...]},   # optional, see below
     "rod": {...}, "platform": {...},
     "legs": [{"motor_pose": [[...4x4...]], "platform_anchor": [x, y, z], "branch": -1,
               "angle_offset": 0.1, "limits": [-3.14, 3.14], "ball_cone": 0.6}, ... six]}

Conventions:

* ``motor_pose``: the motor frame in the base (world) frame. The motor turns about its z
  axis; its reading ``theta`` puts the crank along ``Rz(theta + angle_offset) x`` (motor
  frame), i.e. at ``theta = -angle_offset`` the crank points along x; positive by the
  right-hand rule about z. ``limits = [lo, hi]`` bound ``theta``.
* ``platform_anchor``: the rod's ball-joint centre in the platform frame (m).
* ``branch``: with ``e`` the anchor minus the motor-frame origin and ``c`` the crank vector,
  ``branch = sign(z . (e x c))``: the crank tip (the elbow) lies on the side of the plane
  through the motor axis and the anchor towards ``z x e``; equivalently the crank is turned
  positively (about z) from the anchor's direction projected on the crank plane. It picks
  ``phi = atan2(B, A) + branch acos(C / sqrt(A^2 + B^2))`` of the rod-length equation.
* ``reference_pose``: ``[x y z theta phi psi]`` of the task frame (``R = Rx Ry Rz``) where
  the machine assembles; the solvers start there. ``task_offset`` defaults to the identity
  (the task frame is the platform frame); IK poses are task poses.
* ``ball_cone`` (optional, rad): the half-angle of the platform ball joint's cone, about the
  rod's direction at the reference pose (fixed in the platform frame).
* Bodies (``crank``, ``rod``, ``platform``): ``mass`` (kg), ``com`` (m) and ``inertia``
  (``[ixx iyy izz ixy ixz iyz]`` about the centre of mass, or three principal values, kg m^2)
  in the body's frame: the crank's has x along the crank and z the motor axis (origin on the
  axis); the rod's has z along the rod, from the crank tip (origin) to the anchor; the
  platform's is the platform frame. Omitted: Table I's masses (0.243, 0.383, 6 kg) and the
  current model's shapes: solid rods of radius 0.012 m centred on their length, a solid
  disc of radius 0.15 m, 0.02 m thick, centred on the platform frame. A body given with
  only ``mass`` keeps that shape.
* ``rod_ends``: ``universal_spherical`` (as the paper's machine: a universal joint at the
  crank tip, about the motor-axis direction then the crank's, the ball joint at the platform
  is the closure) or ``spherical_spherical`` (a ball joint at the crank tip written as three
  revolutes x-y-z, the last the rod's idle spin about its own axis).

The URDF tree: ``base``; the platform on a virtual chain ``platform_x, _y, _z`` (prismatic),
``platform_theta, _phi, _psi`` (revolute about x, y, z: ``R = Rx Ry Rz``) whose joint values
are the platform's pose; per leg ``motorN -> legN_crank -> ... -> legN_rod -> legN_ball``,
the ``point_3d`` closure ``ballN`` joining ``legN_ball`` to ``platform_ballN``. Crosses,
intermediate and virtual links are massless (MuJoCo's URDF extension floors them, as in
:mod:`hexarot.description`).
"""

from __future__ import annotations

import json
import math
import xml.etree.ElementTree as ET
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .errors import DescriptionError, InvalidInputError, OutputError, UnreachablePoseError
from .geometry import euler_to_rotation
from .mechanisms import _Urdf

__all__ = [
    "FORMAT",
    "ROD_ENDS",
    "POSE_JOINTS",
    "Rus6Body",
    "Rus6Leg",
    "Rus6Description",
    "Rus6IK",
    "description_from_dict",
    "description_to_dict",
    "read",
    "write",
    "build",
    "load",
    "from_legs",
    "urdf_string",
    "sidecar_dict",
    "reference_configuration",
    "write_description_files",
    "inverse_kinematics",
    "paper_description",
    "PAPER_NAME",
    "paper_path",
]

FORMAT = "hexarot-rus6/1"
ROD_ENDS = ("universal_spherical", "spherical_spherical")
POSE_JOINTS = ("platform_x", "platform_y", "platform_z", "platform_theta", "platform_phi",
               "platform_psi")
_KEYS = ("format", "name", "crank_length", "rod_length", "rod_ends", "reference_pose",
         "task_offset", "crank", "rod", "platform", "legs")
_LEG_KEYS = ("motor_pose", "platform_anchor", "branch", "angle_offset", "limits", "ball_cone")
_BODY_KEYS = ("mass", "com", "inertia")
#: the default shapes (the current model's): rods' radius, the platform disc
ROD_RADIUS = 0.012
DISC_RADIUS, DISC_THICKNESS = 0.15, 0.02
#: Table I masses, kg: crank (lower link), rod (upper link), platform
TABLE_I_MASS = {"crank": 0.243, "rod": 0.383, "platform": 6.0}
#: |R^T R - I| a motor pose or task offset may have (CAD exports round to ~1e-7); beyond
#: ROTATION_EXACT the rotation is replaced by the nearest one (SVD)
ROTATION_TOL, ROTATION_EXACT = 1e-6, 1e-12
#: written in the URDF as the paper's description does (peak needs 175 N m, 15.6 rad/s)
MOTOR_EFFORT, MOTOR_VELOCITY = 200.0, 20.0
_MUJOCO_COMPILER = {"inertiafromgeom": "false", "boundmass": "1e-09", "boundinertia": "1e-12"}
#: the paper's machine in this format: its place in robot_description/ (generated by
#: ``python -m hexarot.rus6``); :func:`paper_path` finds the shipped copy
PAPER_NAME = Path("rus6") / "paper.rus6.json"


# ---- checks ----------------------------------------------------------------------------------
def _number(v, what: str) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float, np.integer, np.floating)):
        raise DescriptionError(f"{what} must be a number, got {v!r}")
    if not math.isfinite(v):
        raise DescriptionError(f"{what} must be finite, got {v!r}")
    return float(v)


def _array(v, shape: tuple[int, ...], what: str) -> np.ndarray:
    try:
        a = np.asarray(v, dtype=float)
    except (TypeError, ValueError) as exc:
        raise DescriptionError(f"{what} must be numbers of shape {shape}, got {v!r}") from exc
    if a.shape != shape:
        raise DescriptionError(f"{what} must have shape {shape}, got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise DescriptionError(f"{what} has non-finite entries: {a.tolist()}")
    return a


def _rigid(v, what: str) -> np.ndarray:
    """A 4x4 rigid transform (rotation block orthonormal within ROTATION_TOL, det +1)."""
    t = _array(v, (4, 4), what)
    if np.abs(t[3] - [0.0, 0.0, 0.0, 1.0]).max() > 0.0:
        raise DescriptionError(f"{what}: the last row must be [0, 0, 0, 1], got {t[3].tolist()}")
    r = t[:3, :3]
    err = float(np.abs(r.T @ r - np.eye(3)).max())
    if err > ROTATION_TOL:
        raise DescriptionError(
            f"{what}: the rotation block is not orthonormal (|R^T R - I| = {err:.3g} > "
            f"{ROTATION_TOL:g}); its columns are the frame's x, y, z axes in the base frame")
    if np.linalg.det(r) < 0:
        raise DescriptionError(f"{what}: the rotation block is a reflection (det < 0); the "
                               "frame must be right-handed (z = x cross y)")
    if err > ROTATION_EXACT:
        u, _, vt = np.linalg.svd(r)
        t = t.copy()
        t[:3, :3] = u @ vt
    return t


def _tuple2(a: np.ndarray) -> tuple:
    return tuple(tuple(float(x) + 0.0 for x in row) for row in a)


def _per_leg(v, what: str) -> tuple[float, ...]:
    vals = [v] * 6 if np.ndim(v) == 0 else list(v)
    if len(vals) != 6:
        raise DescriptionError(f"{what} must be one value or six (one per leg), got {len(vals)}")
    out = []
    for i, x in enumerate(vals):
        x = _number(x, f"{what} (leg {i + 1})")
        if x <= 0.0:
            raise DescriptionError(f"{what} (leg {i + 1}) must be > 0 (m), got {x!r}")
        out.append(x)
    return tuple(out)


# ---- values ----------------------------------------------------------------------------------
@dataclass(frozen=True)
class Rus6Body:
    """Mass properties of a body (see the module docstring for its frame); ``com`` and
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
    """A 6-RUS machine, leg by leg (module docstring). Lengths are stored per leg."""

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
        if self.rod_ends not in ROD_ENDS:
            raise DescriptionError(f"rod_ends {self.rod_ends!r} is not known; valid values are "
                                   f"{list(ROD_ENDS)}")
        if not isinstance(self.name, str) or not self.name.replace("_", "").replace(
                "-", "").isalnum():
            raise DescriptionError(f"name must be letters, digits, '-' or '_' (it names the "
                                   f"files), got {self.name!r}")
        self._check_reference()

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


# ---- reading and writing ---------------------------------------------------------------------
def _body_from(d, kind: str, where: str) -> Rus6Body:
    if d is None:
        return Rus6Body(TABLE_I_MASS[kind])
    if not isinstance(d, Mapping):
        raise DescriptionError(f"{where}field {kind!r} must be an object {{mass, com, inertia}}")
    unknown = sorted(set(d) - set(_BODY_KEYS))
    if unknown:
        raise DescriptionError(f"{where}field {kind!r} has unknown keys {unknown}; valid keys "
                               f"are {list(_BODY_KEYS)}")
    try:
        return Rus6Body(d.get("mass", TABLE_I_MASS[kind]), d.get("com"), d.get("inertia"))
    except DescriptionError as exc:
        raise DescriptionError(f"{where}field {kind!r}: {exc}") from None


def _leg_from(d, i: int, where: str) -> Rus6Leg:
    if isinstance(d, Rus6Leg):
        return d
    tag = f"{where}leg {i + 1} (legs[{i}])"
    if not isinstance(d, Mapping):
        raise DescriptionError(f"{tag} must be an object with fields {list(_LEG_KEYS)}")
    unknown = sorted(set(d) - set(_LEG_KEYS))
    if unknown:
        raise DescriptionError(f"{tag} has unknown fields {unknown}; valid fields are "
                               f"{list(_LEG_KEYS)}")
    for key in ("motor_pose", "platform_anchor", "branch"):
        if key not in d:
            raise DescriptionError(f"{tag} lacks the field {key!r}")
    try:
        return Rus6Leg(d["motor_pose"], d["platform_anchor"], d["branch"],
                       d.get("angle_offset", 0.0), d.get("limits", (-math.pi, math.pi)),
                       d.get("ball_cone"))
    except DescriptionError as exc:
        raise DescriptionError(f"{tag} field {exc}") from None


def description_from_dict(d: Mapping, source: str = "") -> Rus6Description:
    """A description from a parsed ``hexarot-rus6/1`` object (DescriptionError naming the
    field, and the leg, of anything wrong)."""
    where = f"{source}: " if source else ""
    if not isinstance(d, Mapping):
        raise DescriptionError(f"{where}a {FORMAT} description is a JSON object")
    if d.get("format") != FORMAT:
        raise DescriptionError(f"{where}format is {d.get('format')!r}, expected {FORMAT!r}")
    unknown = sorted(set(d) - set(_KEYS))
    if unknown:
        raise DescriptionError(f"{where}unknown fields {unknown}; valid fields are {list(_KEYS)}")
    for key in ("crank_length", "rod_length", "reference_pose", "legs"):
        if key not in d:
            raise DescriptionError(f"{where}lacks the field {key!r}")
    legs = d["legs"]
    if not isinstance(legs, list) or len(legs) != 6:
        n = len(legs) if isinstance(legs, list) else type(legs).__name__
        raise DescriptionError(f"{where}legs: a 6-RUS has six legs, got {n}")
    built = tuple(_leg_from(leg, i, where) for i, leg in enumerate(legs))
    try:
        return Rus6Description(
            legs=built, crank_length=d["crank_length"], rod_length=d["rod_length"],
            reference_pose=d["reference_pose"],
            crank=_body_from(d.get("crank"), "crank", where),
            rod=_body_from(d.get("rod"), "rod", where),
            platform=_body_from(d.get("platform"), "platform", where),
            task_offset=d.get("task_offset"), rod_ends=d.get("rod_ends", ROD_ENDS[0]),
            name=d.get("name", "rus6"))
    except DescriptionError as exc:
        if where and str(exc).startswith(where):
            raise
        raise DescriptionError(f"{where}{exc}") from None


def _one_or_six(v: tuple[float, ...]):
    return v[0] if len(set(v)) == 1 else list(v)


def _body_dict(b: Rus6Body) -> dict:
    out: dict = {"mass": b.mass}
    if b.com is not None:
        out["com"] = list(b.com)
    if b.inertia is not None:
        out["inertia"] = list(b.inertia)
    return out


def description_to_dict(desc: Rus6Description) -> dict:
    out: dict = {"format": FORMAT, "name": desc.name,
                 "crank_length": _one_or_six(desc.crank_length),
                 "rod_length": _one_or_six(desc.rod_length), "rod_ends": desc.rod_ends,
                 "reference_pose": list(desc.reference_pose)}
    if desc.task_offset is not None:
        out["task_offset"] = [list(r) for r in desc.task_offset]
    for kind in ("crank", "rod", "platform"):
        out[kind] = _body_dict(getattr(desc, kind))
    legs = []
    for leg in desc.legs:
        e = {"motor_pose": [list(r) for r in leg.motor_pose],
             "platform_anchor": list(leg.platform_anchor), "branch": leg.branch,
             "angle_offset": leg.angle_offset, "limits": list(leg.limits)}
        if leg.ball_cone is not None:
            e["ball_cone"] = leg.ball_cone
        legs.append(e)
    out["legs"] = legs
    return out


def read(path: str | Path) -> Rus6Description:
    """Read a ``hexarot-rus6/1`` file."""
    path = Path(path)
    if not path.is_file():
        raise DescriptionError(f"no such file: {path}")
    try:
        d = json.loads(path.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise DescriptionError(f"{path} is not valid JSON: {exc}") from exc
    return description_from_dict(d, str(path))


def _json(obj, indent: str = "") -> str:
    """JSON with lists of numbers on one line (a 4x4 pose: one row per line)."""
    inner = indent + "  "
    if isinstance(obj, dict):
        items = [f"{inner}{json.dumps(k)}: {_json(v, inner)}" for k, v in obj.items()]
        return "{\n" + ",\n".join(items) + "\n" + indent + "}"
    if isinstance(obj, list) and not all(isinstance(x, (int, float)) for x in obj):
        return "[\n" + ",\n".join(inner + _json(x, inner) for x in obj) + "\n" + indent + "]"
    return json.dumps(obj)


def dumps(desc: Rus6Description) -> str:
    """The file's text (floats written exactly: json uses repr)."""
    return _json(description_to_dict(desc)) + "\n"


def write(desc: Rus6Description, path: str | Path) -> Path:
    path = Path(path)
    text = dumps(desc)  # built fully before the file is opened
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)
    return path


# ---- closed-form inverse kinematics -----------------------------------------------------------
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
    """

    angles: np.ndarray
    reach_ratio: np.ndarray
    headroom: np.ndarray
    cone_angle: np.ndarray
    anchors: np.ndarray
    crank_tips: np.ndarray

    @property
    def reachable(self) -> np.ndarray:
        """``(N,)`` every leg within reach."""
        return np.all(self.reach_ratio < 1.0, axis=1)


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
    sol = Rus6IK(theta, ratio, headroom, cone, anchors, tips)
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
    cones = np.array([np.inf if leg.ball_cone is None else leg.ball_cone for leg in desc.legs])
    bad = (sol.reach_ratio >= 1.0) | (sol.headroom < 0.0) | (sol.cone_angle > cones)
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


# ---- URDF and sidecar ---------------------------------------------------------------------


def _rpy(r: np.ndarray) -> np.ndarray:
    """URDF roll, pitch, yaw of a rotation, ``R = Rz(yaw) Ry(pitch) Rx(roll)``; at pitch
    +-90 deg (gimbal lock) roll is 0 and yaw takes the whole turn."""
    c = math.hypot(r[0, 0], r[1, 0])
    pitch = math.atan2(-r[2, 0], c)
    if c < 1e-9:
        return np.array([0.0, pitch, math.atan2(-r[0, 1], r[1, 1])])
    return np.array([math.atan2(r[2, 1], r[2, 2]), pitch, math.atan2(r[1, 0], r[0, 0])])


def _rz(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


class _Doc(_Urdf):
    """The machine generators' URDF writer with rus6's header: MuJoCo's compiler extension
    and the materials its links use."""

    def __init__(self, name: str):
        super().__init__(name, f"Generated by hexarot.rus6 from the {FORMAT} description "
                         f"{name!r}; do not edit by hand. Loop closures, motors and task: "
                         f"{name}_mechanism.json beside this file.")
        ET.SubElement(ET.SubElement(self.robot, "mujoco"), "compiler", **_MUJOCO_COMPILER)
        for mat, rgba in (("base_grey", (0.35, 0.37, 0.40, 1)),
                          ("crank_orange", (0.93, 0.47, 0.13, 1)),
                          ("rod_steel", (0.70, 0.72, 0.76, 1)),
                          ("joint_blue", (0.20, 0.40, 0.80, 1)),
                          ("platform_teal", (0.10, 0.55, 0.55, 1))):
            self.material(mat, rgba)


_HALF_PI = math.pi / 2


def urdf_string(desc: Rus6Description) -> str:
    """The URDF tree (deterministic: equal descriptions, equal text)."""
    u = _Doc(desc.name)
    m = desc.motor_matrices
    reach = float(np.max(np.linalg.norm(m[:, :2, 3], axis=1)))
    u.link("base", visuals=[((0, 0, float(m[:, 2, 3].min()) - 0.1), (0, 0, 0), "cylinder",
                             {"radius": reach + 0.1, "length": 0.02}, "base_grey")])
    kinds = ("prismatic",) * 3 + ("revolute",) * 3
    axes = ("1 0 0", "0 1 0", "0 0 1") * 2
    parent = "base"
    for k, name in enumerate(POSE_JOINTS):
        child = "platform" if k == 5 else f"{name}_link"
        if k < 5:
            u.link(child)
        else:
            mass, com, inertia = desc.body("platform")
            rmax = float(np.max(np.linalg.norm(desc.anchors[:, :2], axis=1)))
            u.link("platform", mass, com, inertia, [
                ((0, 0, 0), (0, 0, 0), "cylinder", {"radius": rmax + 0.025, "length": 0.015},
                 "platform_teal")])
        lim = (-5.0, 5.0) if k < 3 else (-math.pi, math.pi)
        u.joint(name, kinds[k], parent, child, axis=axes[k], limit=lim)
        parent = child
    if desc.task_offset is not None:
        t = desc.task_matrix
        u.link("task")
        u.joint("task_fixed", "fixed", "platform", "task", xyz=t[:3, 3], rpy=_rpy(t[:3, :3]))
    for i, leg in enumerate(desc.legs):
        n = i + 1
        u.link(f"platform_ball{n}")
        u.joint(f"platform_ball{n}_fixed", "fixed", "platform", f"platform_ball{n}",
                xyz=leg.platform_anchor)
    for i, leg in enumerate(desc.legs):
        n = i + 1
        l, lp = desc.crank_length[i], desc.rod_length[i]
        mm = leg.motor_matrix
        crank, rod = f"leg{n}_crank", f"leg{n}_rod"
        u.joint(f"motor{n}", "revolute", "base", crank, xyz=mm[:3, 3],
                rpy=_rpy(mm[:3, :3] @ _rz(leg.angle_offset)), axis="0 0 1",
                limit=(*leg.limits, MOTOR_EFFORT, MOTOR_VELOCITY))
        u.link(crank, *desc.body("crank", i), [
            ((l / 2, 0, 0), (0, _HALF_PI, 0), "cylinder",
             {"radius": ROD_RADIUS * 1.3, "length": l}, "crank_orange"),
            ((0, 0, 0), (0, 0, 0), "cylinder", {"radius": 0.035, "length": 0.07},
             "base_grey")])
        rod_visuals = [((0, 0, lp / 2), (0, 0, 0), "cylinder",
                        {"radius": ROD_RADIUS, "length": lp}, "rod_steel")]
        if desc.rod_ends == "universal_spherical":
            # about the motor-axis direction (fixed in the crank), then about the crank's
            # direction turned by it; at zero the rod is along the crank frame's y
            u.joint(f"leg{n}_u1", "revolute", crank, f"leg{n}_cross", xyz=(l, 0, 0),
                    axis="0 0 1", limit=(-math.pi, math.pi))
            u.link(f"leg{n}_cross", visuals=[((0, 0, 0), (0, 0, 0), "box",
                                              {"size": (0.03, 0.03, 0.03)}, "joint_blue")])
            u.joint(f"leg{n}_u2", "revolute", f"leg{n}_cross", rod, rpy=(-_HALF_PI, 0, 0),
                    axis="1 0 0", limit=(-_HALF_PI, _HALF_PI))
        else:
            # x-y-z revolutes, frame turned so z (the rod) is along the crank frame's y at
            # zero: singular only with the rod along the crank (the leg's reach limit)
            u.joint(f"leg{n}_sx", "revolute", crank, f"leg{n}_sx_link", xyz=(l, 0, 0),
                    rpy=(-_HALF_PI, 0, 0), axis="1 0 0", limit=(-math.pi, math.pi))
            u.link(f"leg{n}_sx_link")
            u.joint(f"leg{n}_sy", "revolute", f"leg{n}_sx_link", f"leg{n}_sy_link",
                    axis="0 1 0", limit=(-math.pi, math.pi))
            u.link(f"leg{n}_sy_link", visuals=[((0, 0, 0), (0, 0, 0), "sphere",
                                                {"radius": 0.02}, "joint_blue")])
            u.joint(f"leg{n}_sz", "revolute", f"leg{n}_sy_link", rod, axis="0 0 1",
                    limit=(-math.pi, math.pi))
        u.link(rod, *desc.body("rod", i), rod_visuals)
        u.joint(f"leg{n}_ball_fixed", "fixed", rod, f"leg{n}_ball", xyz=(0, 0, lp))
        u.link(f"leg{n}_ball", visuals=[((0, 0, 0), (0, 0, 0), "sphere", {"radius": 0.02},
                                         "joint_blue")])
    return u.string()


def reference_configuration(desc: Rus6Description) -> dict[str, float]:
    """Every joint at the reference pose (closed-form IK; rod spins 0)."""
    ref = np.array(desc.reference_pose)
    sol = inverse_kinematics(desc, ref, check=False)
    rp, pp = _platform(desc, ref[None])
    from .geometry import rotation_to_euler

    q = dict(zip(POSE_JOINTS, (float(v) for v in np.concatenate([pp[0], rotation_to_euler(
        rp[0])])), strict=True))
    m = desc.motor_matrices
    for i, leg in enumerate(desc.legs):
        n = i + 1
        theta = float(sol.angles[0, i])
        q[f"motor{n}"] = theta
        d = sol.anchors[0, i] - sol.crank_tips[0, i]
        # the rod's direction in the crank frame M Rz(offset + theta)
        dc = _rz(leg.angle_offset + theta).T @ m[i, :3, :3].T @ (d / np.linalg.norm(d))
        if desc.rod_ends == "universal_spherical":
            # Rz(u1) Rx(u2 - pi/2) e_z = (-sin u1 cos u2, cos u1 cos u2, sin u2)
            q[f"leg{n}_u1"] = math.atan2(-dc[0], dc[1])
            q[f"leg{n}_u2"] = math.asin(max(-1.0, min(1.0, dc[2])))
        else:
            # Rx(sx - pi/2) Ry(sy) e_z = (sin sy, cos sx cos sy, sin sx cos sy)
            q[f"leg{n}_sx"] = math.atan2(dc[2], dc[1])
            q[f"leg{n}_sy"] = math.asin(max(-1.0, min(1.0, dc[0])))
            q[f"leg{n}_sz"] = 0.0
    return {k: v + 0.0 for k, v in q.items()}


def sidecar_dict(desc: Rus6Description) -> dict:
    """The ``hexarot-mechanism/2`` sidecar (docs/mechanism-format.md) of the URDF."""
    return {
        "format": "hexarot-mechanism/2",
        "name": desc.name,
        "urdf": f"{desc.name}.urdf",
        "closures": [{"name": f"ball{n}", "type": "point_3d", "frame_a": f"leg{n}_ball",
                      "frame_b": f"platform_ball{n}"} for n in range(1, 7)],
        "actuated_joints": [f"motor{n}" for n in range(1, 7)],
        "task": {"frame": "platform" if desc.task_offset is None else "task",
                 "coordinates": "pose"},
        "reference_configuration": reference_configuration(desc),
    }


def write_description_files(desc: Rus6Description, out_dir: str | Path) -> tuple[Path, Path]:
    """Write ``NAME.urdf`` and its ``hexarot-mechanism/2`` sidecar ``NAME_mechanism.json``
    into ``out_dir`` (created); the hook of ``hexarot description --rus6 FILE --out DIR``.
    OutputError rather than overwrite a ``hexarot-rus6/1`` file of those names."""
    out = Path(out_dir)
    paths = (out / f"{desc.name}.urdf", out / f"{desc.name}_mechanism.json")
    for p in paths:
        try:
            clash = p.is_file() and json.loads(p.read_text()).get("format") == FORMAT
        except (OSError, UnicodeDecodeError, json.JSONDecodeError, AttributeError):
            clash = False
        if clash:
            raise OutputError(f"{p} is a {FORMAT} description: not overwriting it with the "
                              "generated files (choose another --out or name)")
    out.mkdir(parents=True, exist_ok=True)
    texts = (urdf_string(desc), json.dumps(sidecar_dict(desc), indent=2) + "\n")
    for p, t in zip(paths, texts, strict=True):
        p.write_text(t)
    return paths


# ---- mechanisms ----------------------------------------------------------------------------
def build(desc: Rus6Description, base_dir: str | Path = "."):
    """The generic core's :class:`~hexarot.core.Mechanism` of ``desc`` (URDF in memory;
    ``mechanism.rus6`` keeps the description)."""
    from .core import Mechanism
    from .core.description import description_from_dict as mechanism_from_dict

    side = sidecar_dict(desc)
    mech = Mechanism(mechanism_from_dict(side, base_dir, source=f"rus6 {desc.name!r}"),
                     urdf_xml=urdf_string(desc))
    mech.rus6 = desc
    return mech


def load(path: str | Path):
    """Read a ``hexarot-rus6/1`` file and build its mechanism."""
    return build(read(path), Path(path).resolve().parent)


def from_legs(legs: Sequence[Rus6Leg | Mapping], crank_length, rod_length, reference_pose,
              **fields):
    """Build the mechanism from legs (:class:`Rus6Leg` or dicts of the file's fields) and
    lengths; ``fields``: ``crank``, ``rod``, ``platform`` (:class:`Rus6Body`),
    ``task_offset``, ``rod_ends``, ``name``."""
    legs = list(legs)
    if len(legs) != 6:
        raise DescriptionError(f"legs: a 6-RUS has six legs, got {len(legs)}")
    built = tuple(_leg_from(leg, i, "") for i, leg in enumerate(legs))
    return build(Rus6Description(built, crank_length, rod_length, reference_pose, **fields))


# ---- the paper's machine ------------------------------------------------------------------
def paper_description(geometry=None) -> Rus6Description:
    """The paper's 6-RUS (``hexarot.Geometry``, default DEFAULT_GEOMETRY) in this format.

    Motor frame: z the motor axis, x the base point's outward horizontal direction made
    normal to the axis, y = z x x; ``angle_offset`` is the crank's angle about z at the home
    pose (NOMINAL_POSE), so that reading 0 is hexarot's alpha = 0. Every leg takes the
    geometry's elbow (hexarot's alpha = atan2(B, A) + elbow acos(.) is this module's branch
    rule in the same right-handed crank basis). Bodies: Table I masses with the model's
    shapes, written out."""
    from .geometry import DEFAULT_GEOMETRY, NOMINAL_POSE

    g = DEFAULT_GEOMETRY if geometry is None else geometry
    b, axes, zero = g.base_points, g.motor_axes, g.crank_zero
    legs = []
    for i in range(6):
        a = axes[i]
        r = np.array([b[i, 0], b[i, 1], 0.0])
        x = r - (r @ a) * a
        x /= np.linalg.norm(x)
        y = np.cross(a, x)
        t = np.eye(4)
        t[:3, :3] = np.column_stack([x, y, a])
        t[:3, 3] = b[i]
        legs.append(Rus6Leg(t, g.platform_points[i], g.elbow,
                            math.atan2(float(zero[i] @ y), float(zero[i] @ x))))

    def rod(mass, length, axial_first):
        it, it2, ax = g.rod_inertia(mass, length)
        com = (length / 2, 0.0, 0.0) if axial_first else (0.0, 0.0, length / 2)
        inertia = (ax, it, it2, 0.0, 0.0, 0.0) if axial_first else (it, it2, ax, 0.0, 0.0, 0.0)
        return Rus6Body(mass, com, inertia)

    ip = g.platform_inertia
    return Rus6Description(
        legs=tuple(legs), crank_length=g.lower_link_length, rod_length=g.upper_link_length,
        reference_pose=NOMINAL_POSE,
        crank=rod(g.lower_link_mass, g.lower_link_length, True),
        rod=rod(g.upper_link_mass, g.upper_link_length, False),
        platform=Rus6Body(g.platform_mass, g.platform_com,
                          (ip[0], ip[1], ip[2], 0.0, 0.0, 0.0)),
        name="paper")


def paper_path() -> Path:
    """The shipped ``paper.rus6.json``: inside an installed package
    (``hexarot/robot_description``) or a source checkout's top-level ``robot_description``."""
    here = Path(__file__).resolve().parent
    candidates = (here / "robot_description" / PAPER_NAME,
                  here.parent / "robot_description" / PAPER_NAME)
    for path in candidates:
        if path.is_file():
            return path
    raise DescriptionError(f"the shipped {PAPER_NAME} is in neither {candidates[0]} nor "
                           f"{candidates[1]}; write one with `python -m hexarot.rus6 FILE`")


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m hexarot.rus6 [FILE]``: (re)write the paper's description (default the
    committed robot_description/rus6/paper.rus6.json)."""
    import sys

    args = list(sys.argv[1:] if argv is None else argv)
    path = (Path(args[0]) if args else
            Path(__file__).resolve().parent.parent / "robot_description" / PAPER_NAME)
    print(f"wrote {write(paper_description(), path)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
