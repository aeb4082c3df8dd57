"""The mechanism description: a URDF tree plus a JSON sidecar (``hexarot-mechanism/2``).

See ``docs/mechanism-format.md`` for the format. This module only reads, checks the shape of
and writes the sidecar; whether the names exist in the URDF is checked when the mechanism is
built (:mod:`hexarot.core.mechanism`). The older ``hexarot-closures/1`` sidecar (closures
named by ``leg_frame`` / ``platform_frame``, the task frame by ``platform_frame``) still reads.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType

from ..errors import DescriptionError

__all__ = [
    "FORMAT",
    "FORMAT_V1",
    "CLOSURE_TYPES",
    "TASK_COORDINATES",
    "Closure",
    "Task",
    "composite",
    "MechanismDescription",
    "description_from_dict",
    "description_to_dict",
    "read_description",
    "write_description",
    "find_sidecar",
]

FORMAT = "hexarot-mechanism/2"
FORMAT_V1 = "hexarot-closures/1"
FORMATS = (FORMAT, FORMAT_V1)
#: closure type -> number of scalar equations
CLOSURE_TYPES = {"point_3d": 3, "frame_6d": 6}
#: task coordinates -> their names
TASK_COORDINATES = {
    "pose": ("x", "y", "z", "theta", "phi", "psi"),
    "position": ("x", "y", "z"),
}
#: the tree's root: fixed to the world, or a free body (Pinocchio's JointModelFreeFlyer:
#: q holds x y z and a unit quaternion qx qy qz qw, v the twist in the body frame)
ROOTS = ("fixed", "free_flyer")
#: what a joint's drive train may say (``joint_dynamics``): rotor inertia reflected on the
#: joint (kg m^2 or kg), viscous damping (N m s/rad or N s/m), a spring's stiffness (N m/rad
#: or N/m) and its rest position (rad or m)
JOINT_DYNAMICS_KEYS = ("armature", "damping", "stiffness", "springref")
_V2_KEYS = ("format", "name", "urdf", "root", "spherical_joints", "closures",
            "actuated_joints", "gear", "joint_dynamics", "locked_joints", "task",
            "reference_configuration")
_CLOSURE_KEYS = ("name", "type", "frame_a", "frame_b")


@dataclass(frozen=True)
class Closure:
    """A loop closure: ``point_3d`` (the frames' origins coincide, 3 equations) or
    ``frame_6d`` (the frames coincide, 6 equations)."""

    name: str
    type: str
    frame_a: str
    frame_b: str

    @property
    def size(self) -> int:
        return CLOSURE_TYPES[self.type]


@dataclass(frozen=True)
class Task:
    """The task: the placement of ``frame`` in the world, as ``coordinates`` ("pose": x y z
    theta phi psi with R = Rx(theta) Ry(phi) Rz(psi); "position": x y z).

    Several task frames (a biped's two feet): ``parts``, each a single Task; the task's
    coordinates are theirs one after the other, named ``<frame>.<name>``; ``frame`` and
    ``coordinates`` are then the first part's frame and ``"composite"`` (:func:`composite`).

    ``joints`` (optional, one per coordinate): one-dof joints whose positions *are* the
    coordinates, as when the frame rides on a virtual chain (prismatic x, y, z, then
    revolutes about x, y', z''). The core then reads the task off ``q`` and ``v`` instead of
    the frame's placement (the same numbers, several Pinocchio calls fewer on a closed loop's
    every step); the Mechanism checks the claim against the frame at load."""

    frame: str
    coordinates: str = "pose"
    parts: tuple[Task, ...] = ()
    joints: tuple[str, ...] = ()

    @property
    def names(self) -> tuple[str, ...]:
        if self.parts:
            return tuple(f"{p.frame}.{n}" for p in self.parts for n in p.names)
        return TASK_COORDINATES[self.coordinates]

    @property
    def size(self) -> int:
        return len(self.names)

    @property
    def singles(self) -> tuple[Task, ...]:
        """The single-frame tasks it is made of (itself when it is one)."""
        return self.parts or (self,)

    def to_dict(self) -> dict | list[dict]:
        """The sidecar's ``task`` value: ``{frame, coordinates}``, a list of them for
        several frames."""
        parts = [{"frame": p.frame, "coordinates": p.coordinates}
                 | ({"joints": list(p.joints)} if p.joints else {}) for p in self.singles]
        return parts[0] if len(parts) == 1 else parts


def composite(parts) -> Task:
    """The task of several frames (see :class:`Task`); one part is that part."""
    parts = tuple(parts)
    if len(parts) == 1:
        return parts[0]
    frames = [p.frame for p in parts]
    dup = sorted({f for f in frames if frames.count(f) > 1})
    if dup:
        raise DescriptionError(f"the task names frames {dup} twice")
    return Task(parts[0].frame, "composite", parts)


def _frozen_map(d: Mapping[str, float] | None) -> Mapping[str, float]:
    return MappingProxyType(dict(d or {}))


@dataclass(frozen=True)
class MechanismDescription:
    """A closed-loop mechanism: the URDF it is built on and what URDF cannot say.

    ``urdf_path`` is absolute once read from a file (the sidecar stores it relative to
    itself); ``locked_joints`` and ``reference_configuration`` map joint names to values
    (rad or m).
    """

    urdf_path: Path
    closures: tuple[Closure, ...]
    actuated_joints: tuple[str, ...]
    task: Task | None
    locked_joints: Mapping[str, float] = field(default_factory=lambda: _frozen_map(None))
    reference_configuration: Mapping[str, float] = field(
        default_factory=lambda: _frozen_map(None))
    name: str = ""
    format: str = FORMAT
    root: str = "fixed"
    #: motor -> gear ratio (the joint sees ``gear * tau``; default 1)
    gear: Mapping[str, float] = field(default_factory=lambda: _frozen_map(None))
    #: joint -> {armature, damping, stiffness, springref} (see JOINT_DYNAMICS_KEYS)
    joint_dynamics: Mapping[str, Mapping[str, float]] = field(
        default_factory=lambda: _frozen_map(None))
    #: one-dof URDF joints (placeholders) built as spherical joints (Pinocchio's
    #: JointModelSpherical: a unit quaternion, no gimbal singularity) at their placement
    spherical_joints: tuple[str, ...] = ()

    def __post_init__(self):
        object.__setattr__(self, "urdf_path", Path(self.urdf_path))
        object.__setattr__(self, "closures", tuple(self.closures))
        object.__setattr__(self, "actuated_joints", tuple(self.actuated_joints))
        object.__setattr__(self, "locked_joints", _frozen_map(self.locked_joints))
        object.__setattr__(self, "reference_configuration",
                           _frozen_map(self.reference_configuration))
        object.__setattr__(self, "gear", _frozen_map(self.gear))
        object.__setattr__(self, "spherical_joints", tuple(self.spherical_joints))
        object.__setattr__(self, "joint_dynamics", MappingProxyType(
            {k: _frozen_map(v) for k, v in dict(self.joint_dynamics or {}).items()}))


# ---- reading ---------------------------------------------------------------------------------
def _where(source: str) -> str:
    return f" in {source}" if source else ""


def _need(d: Mapping, key: str, kind, source: str, what: str = "the sidecar"):
    if key not in d:
        raise DescriptionError(f"{what}{_where(source)} lacks the field {key!r}")
    value = d[key]
    if not isinstance(value, kind):
        names = kind.__name__ if isinstance(kind, type) else "/".join(k.__name__ for k in kind)
        raise DescriptionError(
            f"{what}{_where(source)}: field {key!r} must be a {names}, got {value!r}")
    return value


def _names(values, key: str, source: str) -> tuple[str, ...]:
    if not isinstance(values, list) or not all(isinstance(v, str) and v for v in values):
        raise DescriptionError(
            f"the sidecar{_where(source)}: {key!r} must be a list of joint names, got {values!r}")
    dup = sorted({v for v in values if values.count(v) > 1})
    if dup:
        raise DescriptionError(f"the sidecar{_where(source)}: {key!r} repeats {dup}")
    return tuple(values)


def _values(values, key: str, source: str) -> dict[str, float]:
    if values is None:
        return {}
    if not isinstance(values, Mapping):
        raise DescriptionError(
            f"the sidecar{_where(source)}: {key!r} must map joint names to numbers, got "
            f"{values!r}")
    out = {}
    for k, v in values.items():
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise DescriptionError(
                f"the sidecar{_where(source)}: {key}[{k!r}] must be a finite number, got {v!r}")
        out[str(k)] = float(v)
    return out


def _joint_dynamics(values, source: str) -> dict[str, dict[str, float]]:
    if values is None:
        return {}
    if not isinstance(values, Mapping):
        raise DescriptionError(
            f"the sidecar{_where(source)}: 'joint_dynamics' must map joint names to objects "
            f"of {list(JOINT_DYNAMICS_KEYS)}, got {values!r}")
    out = {}
    for joint, params in values.items():
        key = f"joint_dynamics[{joint!r}]"
        if not isinstance(params, Mapping):
            raise DescriptionError(f"the sidecar{_where(source)}: {key} must be an object of "
                                   f"{list(JOINT_DYNAMICS_KEYS)}, got {params!r}")
        unknown = sorted(set(params) - set(JOINT_DYNAMICS_KEYS))
        if unknown:
            raise DescriptionError(f"the sidecar{_where(source)}: {key} has unknown fields "
                                   f"{unknown}; valid fields are {list(JOINT_DYNAMICS_KEYS)}")
        vals = _values(params, key, source)
        negative = sorted(k for k, v in vals.items() if k != "springref" and v < 0)
        if negative:
            raise DescriptionError(f"the sidecar{_where(source)}: {key}: {negative} must be "
                                   ">= 0")
        out[str(joint)] = vals
    return out


def _closure(c, i: int, source: str, keys: tuple[str, str]) -> Closure:
    what = f"closure #{i}"
    if not isinstance(c, Mapping):
        raise DescriptionError(f"{what}{_where(source)} must be an object, got {c!r}")
    name = c.get("name", f"closure{i}")
    kind = c.get("type", "point_3d") if keys != ("frame_a", "frame_b") else _need(
        c, "type", str, source, f"{what} ({name!r})")
    if kind not in CLOSURE_TYPES:
        raise DescriptionError(
            f"{what} ({name!r}){_where(source)}: unknown type {kind!r}; valid types are "
            f"{sorted(CLOSURE_TYPES)}")
    a = _need(c, keys[0], str, source, f"{what} ({name!r})")
    b = _need(c, keys[1], str, source, f"{what} ({name!r})")
    return Closure(str(name), kind, a, b)


def _task(t, source: str) -> Task:
    if isinstance(t, list) and t:  # several task frames
        return composite(_task(part, source) for part in t)
    if not isinstance(t, Mapping):
        raise DescriptionError(
            f"the sidecar{_where(source)}: 'task' must be an object {{frame, coordinates}}, "
            f"got {t!r}")
    frame = _need(t, "frame", str, source, "the task")
    coords = t.get("coordinates", "pose")
    if coords not in TASK_COORDINATES:
        raise DescriptionError(
            f"the task{_where(source)}: unknown coordinates {coords!r}; valid values are "
            f"{sorted(TASK_COORDINATES)}")
    unknown = sorted(set(t) - {"frame", "coordinates", "joints"})
    if unknown:
        raise DescriptionError(f"the task{_where(source)} has unknown fields {unknown}; valid "
                               "fields are ['frame', 'coordinates', 'joints']")
    joints = _names(t["joints"], "task.joints", source) if t.get("joints") else ()
    names = TASK_COORDINATES[coords]
    if joints and len(joints) != len(names):
        raise DescriptionError(
            f"the task{_where(source)}: 'joints' names {len(joints)} joints, one per "
            f"coordinate {list(names)} is needed")
    return Task(frame, coords, joints=joints)


def description_from_dict(d: Mapping, base_dir: str | Path = ".",
                          source: str = "") -> MechanismDescription:
    """A description from a parsed sidecar; ``urdf`` is resolved against ``base_dir``."""
    if not isinstance(d, Mapping):
        raise DescriptionError(f"the sidecar{_where(source)} must be a JSON object")
    fmt = d.get("format")
    if fmt not in FORMATS:
        raise DescriptionError(
            f"the sidecar{_where(source)} has format {fmt!r}; valid formats are {list(FORMATS)}")
    urdf = Path(os.path.normpath(Path(base_dir) / _need(d, "urdf", str, source)))
    closures = _need(d, "closures", list, source)
    if fmt == FORMAT_V1:
        cls = tuple(_closure(c, i, source, ("leg_frame", "platform_frame"))
                    for i, c in enumerate(closures))
        task = Task(str(d.get("platform_frame", "platform")), "pose",
                    joints=_names(d["pose_joints"], "pose_joints", source)
                    if d.get("pose_joints") else ())
        locked, ref, name = {}, {}, str(d.get("name", urdf.stem))
    else:
        unknown = sorted(set(d) - set(_V2_KEYS))
        if unknown:
            raise DescriptionError(
                f"the sidecar{_where(source)} has unknown fields {unknown}; valid fields are "
                f"{list(_V2_KEYS)}")
        cls = tuple(_closure(c, i, source, ("frame_a", "frame_b"))
                    for i, c in enumerate(closures))
        # (optional: kinematics, dynamics and simulation need no task; task-space laws and
        # task IK ask for one)
        task = _task(d["task"], source) if d.get("task") is not None else None
        locked = _values(d.get("locked_joints"), "locked_joints", source)
        ref = _values(d.get("reference_configuration"), "reference_configuration", source)
        name = str(d.get("name", urdf.stem))
    root = d.get("root", "fixed") if fmt != FORMAT_V1 else "fixed"
    if root not in ROOTS:
        raise DescriptionError(f"the sidecar{_where(source)}: unknown root {root!r}; valid "
                               f"roots are {list(ROOTS)}")
    names = [c.name for c in cls]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise DescriptionError(f"the sidecar{_where(source)} repeats closure names {dup}")
    actuated = _names(_need(d, "actuated_joints", list, source), "actuated_joints", source)
    gear = _values(d.get("gear"), "gear", source)
    stray = sorted(set(gear) - set(actuated))
    if stray or any(g == 0 for g in gear.values()):
        raise DescriptionError(
            f"the sidecar{_where(source)}: 'gear' gives nonzero ratios of actuated joints; "
            f"{stray or [k for k, g in gear.items() if g == 0]} are not, the actuated joints "
            f"are {list(actuated)}")
    joint_dynamics = _joint_dynamics(d.get("joint_dynamics"), source)
    spherical = (_names(d["spherical_joints"], "spherical_joints", source)
                 if d.get("spherical_joints") else ())
    moving = sorted(set(spherical) & (set(actuated) | set(locked)))
    if moving:
        raise DescriptionError(f"the sidecar{_where(source)}: spherical joints {moving} cannot "
                               "be actuated or locked")
    both = sorted(set(actuated) & set(locked))
    if both:
        raise DescriptionError(
            f"the sidecar{_where(source)}: joints {both} are both actuated and locked")
    return MechanismDescription(urdf_path=urdf, closures=cls, actuated_joints=actuated,
                                task=task, locked_joints=locked, reference_configuration=ref,
                                name=name, format=fmt, root=root, gear=gear,
                                joint_dynamics=joint_dynamics, spherical_joints=spherical)


def _is_sidecar(path: Path) -> bool:
    try:
        d = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError):
        return False
    return isinstance(d, Mapping) and d.get("format") in FORMATS


def find_sidecar(directory: str | Path) -> Path:
    """The one sidecar (a JSON file of a known format) in ``directory``."""
    directory = Path(directory)
    found = sorted(p for p in directory.glob("*.json") if _is_sidecar(p))
    if len(found) == 1:
        return found[0]
    if not found:
        raise DescriptionError(
            f"{directory} holds no mechanism sidecar (a .json file with format "
            f"{' or '.join(repr(f) for f in FORMATS)})")
    raise DescriptionError(
        f"{directory} holds several sidecars {[p.name for p in found]}: name one of them")


def read_json(path: str | Path):
    """A sidecar's parsed JSON; DescriptionError naming the file when it is not valid JSON."""
    path = Path(path)
    try:
        return json.loads(path.read_text())
    except json.JSONDecodeError as exc:
        raise DescriptionError(f"{path} is not valid JSON: {exc}") from exc


def read_description(path: str | Path) -> MechanismDescription:
    """Read a sidecar file, or the one sidecar in a directory."""
    path = Path(path)
    if path.is_dir():
        path = find_sidecar(path)
    if not path.is_file():
        raise DescriptionError(f"no such file: {path}")
    desc = description_from_dict(read_json(path), path.parent.resolve(), source=str(path))
    if not desc.urdf_path.is_file():
        raise DescriptionError(f"{path}: field 'urdf' names {desc.urdf_path}, no such file")
    return desc


# ---- writing ---------------------------------------------------------------------------------
def description_to_dict(desc: MechanismDescription, base_dir: str | Path | None = None) -> dict:
    """The ``hexarot-mechanism/2`` sidecar of ``desc``; ``urdf`` relative to ``base_dir``."""
    urdf = desc.urdf_path
    if base_dir is not None:
        try:
            urdf = urdf.resolve().relative_to(Path(base_dir).resolve())
        except ValueError:
            urdf = Path(os.path.relpath(urdf.resolve(), Path(base_dir).resolve()))
    out = {"format": FORMAT}
    if desc.name:
        out["name"] = desc.name
    out["urdf"] = urdf.as_posix()
    if desc.root != "fixed":
        out["root"] = desc.root
    if desc.spherical_joints:
        out["spherical_joints"] = list(desc.spherical_joints)
    out["closures"] = [{"name": c.name, "type": c.type, "frame_a": c.frame_a,
                        "frame_b": c.frame_b} for c in desc.closures]
    out["actuated_joints"] = list(desc.actuated_joints)
    if desc.gear:
        out["gear"] = dict(desc.gear)
    if desc.joint_dynamics:
        out["joint_dynamics"] = {k: dict(v) for k, v in desc.joint_dynamics.items()}
    if desc.locked_joints:
        out["locked_joints"] = dict(desc.locked_joints)
    if desc.task is not None:
        out["task"] = desc.task.to_dict()
    if desc.reference_configuration:
        out["reference_configuration"] = dict(desc.reference_configuration)
    return out


def write_description(desc: MechanismDescription, path: str | Path) -> Path:
    """Write ``desc`` as a ``hexarot-mechanism/2`` sidecar at ``path`` (urdf relative to it).

    The text is built fully before the file is opened: nothing is half written.
    """
    path = Path(path)
    text = json.dumps(description_to_dict(desc, path.parent), indent=2) + "\n"
    path.write_text(text)
    return path
