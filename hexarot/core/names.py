"""The joints and frames a description names, looked up in a Pinocchio model: a name the
model does not have is a DescriptionError naming the field that gave it, the close names
(difflib) and every valid one; and the indices they give, as slices where they can be."""

from __future__ import annotations

import difflib

import numpy as np
import pinocchio as pin

from ..errors import DescriptionError

__all__ = ["close_names", "joint_id", "as_slice"]


def close_names(name: str, names) -> str:
    """`` (did you mean [...]?)`` with up to three names of ``names`` close to ``name``, or
    ``""``."""
    near = difflib.get_close_matches(name, list(names), n=3, cutoff=0.6)
    return f" (did you mean {near}?)" if near else ""


def joint_id(model: pin.Model, name: str, field: str, owner: str = "URDF") -> int:
    """The id of the joint ``name`` of ``model``; a DescriptionError (``field`` names a
    joint the ``owner`` does not have, the close names, every joint) if it has none."""
    if not model.existJointName(name):
        joints = list(model.names)[1:]
        raise DescriptionError(
            f"{field} names joint {name!r}, which the {owner} does not have"
            f"{close_names(name, joints)}; available joints are {joints}")
    return model.getJointId(name)


def as_slice(index: np.ndarray) -> slice | np.ndarray:
    """``index`` as an equivalent slice when it is an increasing arithmetic progression
    (indexing by a slice is several times cheaper on the simulation's hot path)."""
    index = np.asarray(index, dtype=int)
    if index.size == 0:
        return index
    steps = np.diff(index)
    if index.size == 1 or (np.all(steps == steps[0]) and steps[0] > 0):
        step = int(steps[0]) if index.size > 1 else 1
        return slice(int(index[0]), int(index[-1]) + 1, step)
    return index
