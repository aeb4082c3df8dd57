"""The ``hexarot-rus6/1`` file: reading it (DescriptionError naming the field, and the leg,
of anything wrong) and writing it (floats exactly, a pose's rows one a line)."""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from pathlib import Path

from ..errors import DescriptionError
from .description import ROD_ENDS, TABLE_I_MASS, Rus6Body, Rus6Description, Rus6Leg

FORMAT = "hexarot-rus6/1"
_KEYS = ("format", "name", "crank_length", "rod_length", "rod_ends", "reference_pose",
         "task_offset", "motor_torque", "motor_speed", "crank", "rod", "platform", "legs")
_LEG_KEYS = ("motor_pose", "platform_anchor", "branch", "angle_offset", "limits", "ball_cone")
_BODY_KEYS = ("mass", "com", "inertia")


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
            name=d.get("name", "rus6"),
            **{k: d[k] for k in ("motor_torque", "motor_speed") if k in d})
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
    defaults = Rus6Description.__dataclass_fields__
    for key in ("motor_torque", "motor_speed"):  # (written when not the paper's)
        if getattr(desc, key) != defaults[key].default:
            out[key] = getattr(desc, key)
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
        from ..machine_files import MACHINE_FORMATS, machine_format

        try:  # (another machine file: say which, rather than that it is no JSON)
            fmt = machine_format(path)
        except DescriptionError:
            raise DescriptionError(f"{path} is not valid JSON: {exc}") from exc
        raise DescriptionError(f"{path} is {MACHINE_FORMATS[fmt]} ({fmt}), not a {FORMAT} "
                               "file (a rotary 6-RUS platform: docs/rus6-format.md)") from exc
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
