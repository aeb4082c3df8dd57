"""Any machine file hexarot reads, recognised by its content (issue 19's ``--machine FILE``).

* a JSON whose ``format`` is ``hexarot-rus6/1``: a rotary 6-RUS platform (:mod:`hexarot.rus6`);
* a JSON whose ``format`` is ``hexarot-mechanism/2`` or ``hexarot-closures/1``: a URDF plus
  its sidecar (:mod:`hexarot.core.description`);
* a YAML with Gepetto's ``closed_loop``: an Extended URDF (:mod:`hexarot.formats.extended_urdf`);
* an XML whose root is ``<mujoco>``: an MJCF with ``<connect>`` loops (:mod:`hexarot.formats.mjcf`);
* a folder holding exactly one sidecar.

The file's suffix is not trusted: the content decides, and a file that is none of these is
refused naming the four formats.
"""

from __future__ import annotations

import json
from pathlib import Path

from .core.description import FORMAT as MECHANISM_FORMAT
from .core.description import FORMATS as MECHANISM_FORMATS
from .errors import DescriptionError
from .rus6.file import FORMAT as RUS6_FORMAT

__all__ = ["MACHINE_FORMATS", "machine_format", "load_machine", "machine_size"]

#: what ``--machine`` reads, by the name :func:`machine_format` gives
MACHINE_FORMATS = {
    RUS6_FORMAT: "a rotary 6-RUS platform (hexarot.rus6)",
    MECHANISM_FORMAT: "a URDF plus its closure sidecar (also hexarot-closures/1)",
    "extended-urdf": "Gepetto's Extended URDF robot.yaml beside a URDF",
    "mjcf": "a MuJoCo MJCF with <connect> loop closures",
}


def machine_format(path: str | Path) -> str:
    """The format of ``path`` (a key of :data:`MACHINE_FORMATS`), read from its content."""
    path = Path(path)
    if path.is_dir():
        return MECHANISM_FORMAT
    if not path.is_file():
        raise DescriptionError(f"no such machine file: {path}")
    text = path.read_text(errors="replace")
    head = text[:4096].lstrip()
    if head.startswith("{"):
        try:
            fmt = json.loads(text).get("format")
        except (json.JSONDecodeError, AttributeError):
            fmt = None
        if fmt == RUS6_FORMAT:
            return fmt
        if fmt in MECHANISM_FORMATS:
            return MECHANISM_FORMAT
    elif head.startswith("<"):
        import xml.etree.ElementTree as ET

        try:
            if ET.parse(path).getroot().tag == "mujoco":
                return "mjcf"
        except ET.ParseError:
            pass
    elif "closed_loop" in head:
        return "extended-urdf"
    raise DescriptionError(
        f"{path} is not a machine file hexarot reads; the formats are: "
        + "; ".join(f"{k}: {v}" for k, v in MACHINE_FORMATS.items()))


def load_machine(path: str | Path, task_frame: str | None = None,
                 task_coordinates: str = "pose"):
    """The :class:`~hexarot.core.mechanism.Mechanism` of any machine file (see the module
    docstring); ``task_frame``/``task_coordinates`` for the formats that carry no task
    (Extended URDF; an MJCF without a ``hexarot_task`` text)."""
    fmt = machine_format(path)
    if fmt == RUS6_FORMAT:
        from . import rus6

        return rus6.load(path)
    if fmt == MECHANISM_FORMAT:
        from .core import load_mechanism

        return load_mechanism(path)
    from .core import Mechanism

    if fmt == "extended-urdf":
        from .formats import read_extended_urdf

        return Mechanism(read_extended_urdf(path, task_frame=task_frame,
                                            task_coordinates=task_coordinates))
    from .formats import read_mjcf

    task = None if task_frame is None else (task_frame, task_coordinates)
    return Mechanism(read_mjcf(path, task=task))


def machine_size(mech) -> float:
    """The machine's size (m): the diagonal of the box of every frame's origin at the
    reference configuration."""
    import numpy as np
    import pinocchio as pin

    data = mech.model.createData()
    pin.framesForwardKinematics(mech.model, data, mech.q_reference)
    points = np.array([m.translation for m in data.oMf])
    return float(np.linalg.norm(points.max(axis=0) - points.min(axis=0)))
