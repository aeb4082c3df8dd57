"""Gepetto's "Extended URDF" (example-parallel-robots; Batto, de Matteis, Mansard 2025): a URDF
plus a ``robot.yaml`` naming its loop closures and motors, read into and written from a
:class:`~hexarot.core.description.MechanismDescription`.

The YAML keys, as Gepetto's loader reads them::

    closed_loop: [[frame_a, frame_b], ...]   # pairs of Pinocchio frames
    type: ['3D' | '6D', ...]                 # per pair; optional, 6D when absent (Gepetto)
    name_mot: [joint, ...]                   # the actuated joints
    joint_name: [joint, ...]                 # optional: joints swapped at load ...
    joint_type: ['SPHERICAL' | 'UJOINT_<A><B>' | 'FIXED', ...]   # ... to these types

Mapping and choices:

* pair ``i`` -> closure ``<frame_a>C<frame_b>`` (Gepetto's constraint name); ``3D`` ->
  point_3d, ``6D`` -> frame_6d (case-insensitive; any other type is refused);
* ``name_mot``: each entry is a joint's name, matched exactly (as Gepetto's current loader
  does), in YAML order; an entry holding ``*``, ``?`` or ``[`` is a shell-style pattern
  (``motor_*``: every movable joint it matches, in URDF order), the only way to name several
  joints at once; a name that is no joint, or a pattern that matches none, is refused naming
  the movable joints;
* ``joint_name`` entries that are not joints of the URDF are skipped with a warning naming
  them (Gepetto's loader skips them too);
* ``FIXED`` -> locked_joints at 0 (Gepetto locks at Pinocchio's neutral);
* ``UJOINT_<A><B>`` (Gepetto's universal joint: a revolute about axis ``A`` of the joint
  frame, then one about the new ``B``, each of X, Y, Z; ``CARDAN`` and ``UNIVERSAL`` are
  ``UJOINT_XY``) and ``SPHERICAL`` need another joint model than the URDF's one-dof joint:
  a UJOINT is written by rewriting the URDF (to ``swapped_urdf``, default
  ``<yaml stem>.swapped.urdf`` in hexarot's cache, :mod:`hexarot.formats.generated`: never
  beside the user's files) with the joint replaced by revolute joints
  ``<joint>_<A>``, ``<joint>_<B>`` (Gepetto's names) through a massless link
  ``<joint>_<A>_link``; a SPHERICAL joint stays in the URDF as the placeholder it is and is
  listed in the description's ``spherical_joints``: Pinocchio's JointModelSpherical (one unit
  quaternion, as Gepetto's loader builds it; no gimbal singularity); a swapped joint cannot
  be actuated;
* the task: Extended URDF has none; pass ``task_frame`` (and ``task_coordinates``), or it
  comes from the ``hexarot`` key below; without either the mechanism has no task (it loads,
  assembles and simulates; task-space laws and task IK ask for one);
* the root: ``root="free_flyer"`` (or ``hexarot.root``) for a floating base, as Gepetto's
  ``freeflyer=True``;
* a ``hexarot:`` mapping (ignored by Gepetto's loader) carries what Extended URDF cannot say,
  written by :func:`write_extended_urdf` so a description round-trips exactly: ``name``,
  ``urdf`` (relative to the YAML), ``root``, ``task`` {frame, coordinates}, ``closure_names``,
  ``locked_joints`` (values; Gepetto would lock them at 0) and ``reference_configuration``.

The URDF: ``urdf_path``, else ``hexarot.urdf``, else ``<yaml stem>.urdf``, else
``robot.urdf`` beside the YAML (Gepetto's convention). PyYAML reads the file.
"""

from __future__ import annotations

import fnmatch
import math
import os
import re
import warnings
import xml.etree.ElementTree as ET
from collections.abc import Mapping
from pathlib import Path

from ..core.description import MechanismDescription, _values, description_from_dict
from ..errors import DescriptionError
from .generated import _atomic_write, write_generated_urdf

__all__ = ["read_extended_urdf", "write_extended_urdf", "SWAP_TYPES"]

#: joint_type values understood (upper-cased): what each becomes (and UJOINT_<A><B>, A != B
#: among X, Y, Z: revolutes _<A>, _<B>)
SWAP_TYPES = {"FIXED": "locked at 0", "CARDAN": "revolute _X, _Y",
              "UNIVERSAL": "revolute _X, _Y", "SPHERICAL": "one quaternion joint",
              "UJOINT_<A><B>": "revolute _<A>, _<B>"}
_UJOINT = re.compile(r"UJOINT_([XYZ])([XYZ])")
_KEYS = ("closed_loop", "type", "name_mot", "joint_name", "joint_type", "hexarot")
_HEXAROT_KEYS = ("name", "urdf", "root", "task", "closure_names", "locked_joints",
                 "reference_configuration")


def _load_yaml(path: Path) -> Mapping:
    import yaml

    if not path.is_file():
        raise DescriptionError(f"no such Extended URDF YAML file: {path}")
    try:
        content = yaml.safe_load(path.read_text())
    except yaml.YAMLError as exc:
        raise DescriptionError(f"{path} is not valid YAML: {exc}") from exc
    if not isinstance(content, Mapping):
        raise DescriptionError(f"{path}: an Extended URDF YAML is a mapping with keys "
                               f"{list(_KEYS)}, got {type(content).__name__}")
    unknown = sorted(set(content) - set(_KEYS))
    if unknown:
        raise DescriptionError(f"{path} has unknown keys {unknown}; valid keys are "
                               f"{list(_KEYS)}")
    return content


def _list(content: Mapping, key: str, path: Path, required: bool = False) -> list:
    if key not in content or content[key] is None:
        if required:
            raise DescriptionError(f"{path} lacks the key {key!r}")
        return []
    value = content[key]
    if not isinstance(value, list):
        raise DescriptionError(f"{path}: {key!r} must be a list, got {value!r}")
    return value


def _urdf_joints(urdf: Path) -> tuple[ET.ElementTree, list[tuple[str, str]]]:
    try:
        tree = ET.parse(urdf)
    except (ET.ParseError, OSError) as exc:
        raise DescriptionError(f"cannot parse the URDF {urdf}: {exc}") from exc
    return tree, [(j.get("name", ""), j.get("type", "")) for j in tree.getroot().iter("joint")]


def _find_urdf(path: Path, urdf_path, hx: Mapping) -> Path:
    if urdf_path is not None:
        urdf = Path(urdf_path)
    elif "urdf" in hx:
        urdf = Path(os.path.normpath(path.parent / str(hx["urdf"])))
    else:
        tries = [path.parent / "hexarot.urdf", path.with_suffix(".urdf"),
                 path.parent / "robot.urdf"]
        urdf = next((p for p in tries if p.is_file()), tries[-1])
    if not urdf.is_file():
        raise DescriptionError(f"{path}: no URDF found (looked for {urdf}); pass urdf_path")
    return urdf.resolve()


def _swap_axes(kind: str) -> tuple[str, ...] | None:
    """The revolute axes a joint_type swaps a joint into, or None for an unknown type."""
    if kind in ("CARDAN", "UNIVERSAL"):
        return ("X", "Y")
    if kind == "SPHERICAL":
        return ("X", "Y", "Z")
    m = _UJOINT.fullmatch(kind)
    return (m.group(1), m.group(2)) if m and m.group(1) != m.group(2) else None


def _swap(tree: ET.ElementTree, joint: str, kind: str) -> list[str]:
    """Replace ``joint`` by revolutes about the axes of its frame that ``kind`` names (in
    that order, each about the frame the previous one turned); returns their names."""
    root = tree.getroot()
    el = next(j for j in root.iter("joint") if j.get("name") == joint)
    axes = _swap_axes(kind)
    parent, child = el.find("parent").get("link"), el.find("child").get("link")
    origin = el.find("origin")
    root.remove(el)
    names, prev = [], parent
    for k, axis in enumerate(axes):
        name = f"{joint}_{axis}"
        last = k == len(axes) - 1
        link = child if last else f"{name}_link"
        if not last:
            ET.SubElement(root, "link", name=link)
        new = ET.SubElement(root, "joint", name=name, type="revolute")
        if k == 0 and origin is not None:
            new.append(origin)
        ET.SubElement(new, "parent", link=prev)
        ET.SubElement(new, "child", link=link)
        ET.SubElement(new, "axis", xyz={"X": "1 0 0", "Y": "0 1 0", "Z": "0 0 1"}[axis])
        ET.SubElement(new, "limit", lower="-1e9", upper="1e9", effort="0", velocity="1e9")
        names.append(name)
        prev = link
    return names


def read_extended_urdf(yaml_path, urdf_path=None, task_frame: str | None = None,
                       task_coordinates: str = "pose", swapped_urdf=None,
                       name: str | None = None,
                       reference_configuration: Mapping[str, float] | None = None,
                       root: str | None = None) -> MechanismDescription:
    """The description of an Extended URDF (``robot.yaml`` + URDF); see the module docstring.

    ``reference_configuration`` ({joint: value}, overriding the file's ``hexarot`` one): a
    configuration near an assembly, which Extended URDF cannot give (without one the load
    closes the loops from Pinocchio's neutral configuration, the motors free if need be).
    ``task_frame`` (optional: no task without it or the file's ``hexarot.task``); ``root``:
    "fixed" (default, or the file's ``hexarot.root``) or "free_flyer".

    Load it with ``Mechanism(desc)``: the frame and joint names are checked there, each
    missing one a DescriptionError naming it.
    """
    path = Path(yaml_path)
    content = _load_yaml(path)
    hx = content.get("hexarot") or {}
    if not isinstance(hx, Mapping) or set(hx) - set(_HEXAROT_KEYS):
        raise DescriptionError(f"{path}: 'hexarot' must be a mapping with keys among "
                               f"{list(_HEXAROT_KEYS)}, got {hx!r}")
    urdf = _find_urdf(path, urdf_path, hx)
    closures = _closures(content, hx, path)
    tree, joints = _urdf_joints(urdf)
    joint_names = [n for n, _ in joints]
    movable = [n for n, t in joints if t != "fixed"]
    locked, swapped = _joint_swaps(content, path, tree, movable, urdf.name)
    actuated = _motors(content, path, swapped, joint_names, movable, urdf.name)
    locked.update(_values(hx.get("locked_joints"), "hexarot.locked_joints", str(path)))
    spherical = [j for j, new in swapped.items() if new == [j]]
    if len(spherical) < len(swapped):  # (some joints were rewritten in the tree)
        urdf = write_generated_urdf(tree.getroot(), path, ".swapped.urdf", swapped_urdf)
    task = hx.get("task")
    if task_frame is not None:
        task = {"frame": task_frame, "coordinates": task_coordinates}
    d = {"format": "hexarot-mechanism/2", "name": name or hx.get("name") or path.parent.name,
         "urdf": str(urdf), "root": root or hx.get("root") or "fixed", "closures": closures,
         "actuated_joints": actuated, "locked_joints": locked, "task": task,
         "spherical_joints": spherical,
         "reference_configuration": dict(reference_configuration if reference_configuration
                                         is not None else hx.get("reference_configuration")
                                         or {})}
    return description_from_dict(d, path.parent, source=str(path))


def _closures(content: Mapping, hx: Mapping, path: Path) -> list[dict]:
    """The closures of ``closed_loop`` and ``type`` (named by ``hexarot.closure_names`` if
    given), as the sidecar's entries."""
    pairs = _list(content, "closed_loop", path, required=True)
    types = _list(content, "type", path) or ["6D"] * len(pairs)
    if len(types) != len(pairs):
        raise DescriptionError(f"{path}: 'type' has {len(types)} entries for "
                               f"{len(pairs)} closed_loop pairs")
    names = hx.get("closure_names") or []
    if names and (not isinstance(names, list) or len(names) != len(pairs)):
        raise DescriptionError(f"{path}: hexarot.closure_names has {len(names)} entries for "
                               f"{len(pairs)} closed_loop pairs")
    closures = []
    for i, (pair, kind) in enumerate(zip(pairs, types, strict=True)):
        if (not isinstance(pair, list) or len(pair) != 2
                or not all(isinstance(f, str) and f for f in pair)):
            raise DescriptionError(f"{path}: closed_loop[{i}] must be a pair of frame names, "
                                   f"got {pair!r}")
        ctype = {"3D": "point_3d", "6D": "frame_6d"}.get(str(kind).upper())
        if ctype is None:
            raise DescriptionError(f"{path}: type[{i}] is {kind!r}; valid types are '3D' and "
                                   "'6D'")
        closures.append({"name": names[i] if names else f"{pair[0]}C{pair[1]}", "type": ctype,
                         "frame_a": pair[0], "frame_b": pair[1]})
    return closures


def _joint_swaps(content: Mapping, path: Path, tree: ET.ElementTree, movable: list[str],
                 urdf_name: str) -> tuple[dict[str, float], dict[str, list[str]]]:
    """``joint_name`` and ``joint_type``: ``(locked, swapped)``, the joints locked at 0
    (``FIXED``) and those swapped in ``tree`` (:func:`_swap`) with their new joints."""
    swap_names = _list(content, "joint_name", path)
    swap_types = _list(content, "joint_type", path)
    if len(swap_names) != len(swap_types):
        raise DescriptionError(f"{path}: joint_name has {len(swap_names)} entries, joint_type "
                               f"{len(swap_types)}")
    locked: dict[str, float] = {}
    swapped: dict[str, list[str]] = {}  # (SPHERICAL: the joint itself, a quaternion joint)
    skipped = []
    for joint, kind in zip(swap_names, swap_types, strict=True):
        kind = str(kind).upper()
        if kind != "FIXED" and _swap_axes(kind) is None:
            raise DescriptionError(f"{path}: joint_type {kind!r} of joint {joint!r}; valid types "
                                   f"are {sorted(SWAP_TYPES)}")
        if joint not in movable:
            skipped.append(joint)  # (Gepetto's loader skips them too)
            continue
        if kind == "FIXED":
            locked[joint] = 0.0
        elif kind == "SPHERICAL":
            swapped[joint] = [joint]
        else:
            swapped[joint] = _swap(tree, joint, kind)
    if skipped:
        warnings.warn(f"{path}: joint_name entries {skipped} are not movable joints of the "
                      f"URDF {urdf_name}: skipped, as Gepetto's loader does (its movable "
                      f"joints are {movable})", stacklevel=3)
    return locked, swapped


def _motors(content: Mapping, path: Path, swapped: Mapping, joint_names: list[str],
            movable: list[str], urdf_name: str) -> list[str]:
    """The actuated joints of ``name_mot``: each entry a joint's exact name, or a shell-style
    pattern of the movable joints' names (see the module docstring); none of them swapped."""
    actuated: list[str] = []
    for entry in _list(content, "name_mot", path, required=True):
        if not isinstance(entry, str) or not entry:
            raise DescriptionError(f"{path}: name_mot entries must be joint names, got "
                                   f"{entry!r}")
        if entry in swapped:
            raise DescriptionError(f"{path}: motor {entry!r} is swapped by joint_type to "
                                   f"{swapped[entry]}; an actuated joint must stay one "
                                   "revolute or prismatic joint")
        pattern = any(c in entry for c in "*?[")
        found = (fnmatch.filter(movable, entry) if pattern
                 else [entry] if entry in joint_names else [])
        if not found:
            what = "a pattern that matches no" if pattern else "no"
            raise DescriptionError(
                f"{path}: name_mot entry {entry!r} is {what} joint of {urdf_name} (names "
                "match exactly; write a pattern such as 'motor_*' for several); its movable "
                f"joints are {movable}")
        actuated += [n for n in found if n not in actuated]
    return actuated


def _flow(values) -> str:
    """A YAML flow list of strings in Gepetto's own style: ['a', 'b']."""
    return "[" + ", ".join(_quote(v) for v in values) + "]"


def _quote(v) -> str:
    if isinstance(v, list):
        return _flow(v)
    return "'" + str(v).replace("'", "''") + "'"


def write_extended_urdf(desc: MechanismDescription, yaml_path) -> Path:
    """Write ``desc`` as an Extended URDF YAML at ``yaml_path`` (the URDF stays where it is,
    named relative to the YAML under ``hexarot.urdf``). Gepetto's keys come first, in its
    own flow style; locked joints are ``FIXED`` swaps; the ``hexarot`` mapping holds the rest
    (see the module docstring). Written whole or not at all."""
    import yaml

    path = Path(yaml_path)
    try:
        rel = Path(os.path.relpath(desc.urdf_path.resolve(), path.parent.resolve())).as_posix()
    except ValueError:  # another drive
        rel = desc.urdf_path.resolve().as_posix()
    lines = [
        "closed_loop: " + _flow([[c.frame_a, c.frame_b] for c in desc.closures]),
        "type: " + _flow(["3D" if c.type == "point_3d" else "6D" for c in desc.closures]),
        "name_mot: " + _flow(desc.actuated_joints),
    ]
    swaps = [(j, "FIXED") for j in desc.locked_joints] + [
        (j, "SPHERICAL") for j in desc.spherical_joints]
    if swaps:
        lines += ["joint_name: " + _flow([j for j, _ in swaps]),
                  "joint_type: " + _flow([k for _, k in swaps])]
    hx = {"name": desc.name, "urdf": rel}
    if desc.root != "fixed":
        hx["root"] = desc.root
    if desc.task is not None:
        hx["task"] = desc.task.to_dict()
    hx["closure_names"] = [c.name for c in desc.closures]
    if desc.locked_joints:
        hx["locked_joints"] = {k: float(v) for k, v in desc.locked_joints.items()}
    if desc.reference_configuration:
        hx["reference_configuration"] = {k: float(v)
                                         for k, v in desc.reference_configuration.items()}
    for v in (*hx.get("locked_joints", {}).values(),
              *hx.get("reference_configuration", {}).values()):
        if not math.isfinite(v):
            raise DescriptionError(f"cannot write a non-finite joint value {v!r}")
    text = "\n".join(lines) + "\n" + yaml.safe_dump({"hexarot": hx}, sort_keys=False,
                                                    default_flow_style=False)
    return _atomic_write(path, text)
