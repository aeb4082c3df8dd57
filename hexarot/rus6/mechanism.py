"""The generic core's :class:`~hexarot.core.Mechanism` of a description: :func:`build`,
:func:`load` (from a file) and :func:`from_legs`."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

from ..errors import DescriptionError
from .description import Rus6Description, Rus6Leg
from .file import _leg_from, read
from .sidecar import sidecar_dict
from .urdf import urdf_string


def build(desc: Rus6Description, base_dir: str | Path = "."):
    """The generic core's :class:`~hexarot.core.Mechanism` of ``desc`` (URDF in memory;
    ``mechanism.rus6`` keeps the description)."""
    from ..core import Mechanism
    from ..core.description import description_from_dict as mechanism_from_dict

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
