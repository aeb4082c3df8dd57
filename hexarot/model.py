"""The closed-loop model: Pinocchio tree + six 3-D loop closures, and the coordinate maps.

The paper's 24 generalized coordinates (eq. 1) are ``[X Y Z theta phi psi, alpha1..6,
beta1..6, gamma1..6]``; Pinocchio orders its joints depth-first through the URDF tree. Every
map between the two goes through joint *names* and ``model.idx_qs`` (never positions).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from .core.names import as_slice as as_slice
from .description import SIDECAR_NAME, URDF_NAME, sidecar_dict, urdf_string
from .errors import DescriptionError, InvalidInputError
from .geometry import DEFAULT_GEOMETRY, NOMINAL_POSE, Geometry

__all__ = ["ClosedLoopModel", "build_model", "load_description", "PAPER_COORDINATES"]

#: Names of the 24 generalized coordinates of eq. (1), in the paper's order.
PAPER_COORDINATES = (
    ("X", "Y", "Z", "theta", "phi", "psi")
    + tuple(f"alpha{i}" for i in range(1, 7))
    + tuple(f"beta{i}" for i in range(1, 7))
    + tuple(f"gamma{i}" for i in range(1, 7))
)


@dataclass(frozen=True)
class ClosedLoopModel:
    """A Pinocchio model of the cut tree plus the closure description.

    Attributes:
        model: the Pinocchio model of the tree (24 one-dof joints).
        geometry: the design values (from the sidecar or the generator).
        paper_to_pin: ``(24,)`` index: ``q_pin[paper_to_pin] = q_paper``.
        leg_frames, platform_frames: Pinocchio frame ids of the six closures' two sides.
        constraint_models: six ``RigidConstraintModel`` (CONTACT_3D, LOCAL), leg side first.
        actuated: ``(6,)`` indices of the motors in Pinocchio's velocity vector.
        urdf: the URDF text the model was built from.
        mechanism: the generic :class:`hexarot.core.Mechanism` that built ``model`` and the
            constraint models (the paper's order and design values are added here).
    """

    model: pin.Model
    geometry: Geometry
    paper_to_pin: np.ndarray
    leg_frames: tuple[int, ...]
    platform_frames: tuple[int, ...]
    platform_frame: int
    constraint_models: tuple
    actuated: np.ndarray
    urdf: str
    closure_names: tuple[str, ...]
    #: the same machine as a generic :class:`hexarot.core.Mechanism` (the model it built)
    mechanism: object = None

    @property
    def pin_to_paper(self) -> np.ndarray:
        """``(24,)`` index: ``q_paper[pin_to_paper] = q_pin``."""
        inv = np.empty_like(self.paper_to_pin)
        inv[self.paper_to_pin] = np.arange(self.paper_to_pin.size)
        return inv

    def to_pinocchio(self, q: np.ndarray) -> np.ndarray:
        """Paper-order vector(s) ``(..., 24)`` to Pinocchio's order (works for q, v and a)."""
        q = _check_vector(q, 24, "q")
        out = np.empty_like(q)
        out[..., self.paper_to_pin] = q
        return out

    def from_pinocchio(self, q_pin: np.ndarray) -> np.ndarray:
        """Pinocchio-order vector(s) ``(..., 24)`` to the paper's order."""
        q_pin = _check_vector(q_pin, 24, "q_pin")
        return q_pin[..., self.paper_to_pin]


def _check_vector(x, n: int, name: str) -> np.ndarray:
    a = x if type(x) is np.ndarray and x.dtype == np.float64 else np.asarray(x, dtype=float)
    if a.shape[-1:] != (n,):
        raise InvalidInputError(f"{name} must have {n} entries (last axis), got shape {a.shape}")
    # (on a hot path: for a vector, one product shows a NaN or inf anywhere, or overflows
    # beyond 1e154, and only then is every entry checked)
    if not (a.ndim == 1 and math.isfinite(a @ a)) and not np.all(np.isfinite(a)):
        raise InvalidInputError(f"{name} contains non-finite values")
    return a


def _frame_id(model: pin.Model, name: str, what: str) -> int:
    if not model.existFrame(name):
        names = sorted({f.name for f in model.frames})
        raise DescriptionError(
            f"{what} names frame {name!r}, which the URDF does not have; available frames "
            f"are {names}"
        )
    return model.getFrameId(name)


def _joint_id(model: pin.Model, name: str, what: str) -> int:
    if not model.existJointName(name):
        raise DescriptionError(
            f"{what} names joint {name!r}, which the URDF does not have; available joints are "
            f"{list(model.names)[1:]}"
        )
    jid = model.getJointId(name)
    if model.joints[jid].nq != 1 or model.joints[jid].nv != 1:
        raise DescriptionError(f"{what}: joint {name!r} must have one degree of freedom")
    return jid


def _from_description(urdf: str, sidecar: dict) -> ClosedLoopModel:
    """The paper machine's model through the generic core: the tree, the closures and the
    actuators come from :class:`hexarot.core.Mechanism` (its load-time checks included); this
    layer adds the paper's coordinate order and its design values."""
    from .core import Mechanism
    from .core.description import description_from_dict

    required = ("closures", "actuated_joints", "pose_joints", "passive_joints", "geometry")
    missing = [k for k in required if k not in sidecar]
    if missing:
        raise DescriptionError(f"the closure sidecar lacks the keys {missing}")
    try:
        geometry = Geometry(**sidecar["geometry"])
    except TypeError as exc:
        raise DescriptionError(f"the sidecar's geometry is invalid: {exc}") from exc
    if len(sidecar["closures"]) != 6 or len(sidecar["actuated_joints"]) != 6:
        raise DescriptionError("the sidecar must name six closures and six actuated joints")
    for c in sidecar["closures"]:
        if c.get("type", "point_3d") != "point_3d":
            raise DescriptionError(f"closure {c.get('name')!r}: only point_3d closures exist")
    mechanism = Mechanism(description_from_dict(sidecar, ".", source="the closure sidecar"),
                          urdf_xml=urdf)
    model = mechanism.model
    model.gravity.linear = np.array([0.0, 0.0, -geometry.gravity])
    names = (
        list(sidecar["pose_joints"])
        + list(sidecar["actuated_joints"])
        + list(sidecar["passive_joints"]["beta"])
        + list(sidecar["passive_joints"]["gamma"])
    )
    if len(names) != 24 or model.nq != 24 or model.nv != 24:
        raise DescriptionError(
            f"expected 24 one-dof joints (model has nq={model.nq}) and 24 named coordinates "
            f"(sidecar names {len(names)}); available joints in the URDF are "
            f"{list(model.names)[1:]}"
        )
    paper_to_pin = np.array(
        [model.idx_qs[_joint_id(model, n, "the sidecar")] for n in names], dtype=int
    )
    leg_frames = [fa for fa, _ in mechanism.closure_frame_ids]
    plat_frames = [fb for _, fb in mechanism.closure_frame_ids]
    cms, cnames = list(mechanism.constraint_models), list(mechanism.closure_names)
    actuated = paper_to_pin[6:12].copy()  # q and v indices coincide: all joints are 1-dof
    platform = _frame_id(model, sidecar.get("platform_frame", "platform"), "the sidecar")
    return ClosedLoopModel(
        model=model,
        geometry=geometry,
        paper_to_pin=paper_to_pin,
        leg_frames=tuple(leg_frames),
        platform_frames=tuple(plat_frames),
        platform_frame=platform,
        constraint_models=tuple(cms),
        actuated=actuated,
        urdf=urdf,
        closure_names=tuple(cnames),
        mechanism=mechanism,
    )


def build_model(geometry: Geometry = DEFAULT_GEOMETRY) -> ClosedLoopModel:
    """Generate the URDF and sidecar of ``geometry`` in memory and build the model (for the
    default design, read the shipped files instead: the same text).

    Raises UnreachablePoseError if the home pose (NOMINAL_POSE) is out of reach: the motor
    angles are measured from it.
    """
    from .leg_kinematics import raise_if_unreachable, solve_legs

    home = NOMINAL_POSE[None]
    raise_if_unreachable(solve_legs(geometry, home), home)
    if geometry == DEFAULT_GEOMETRY:
        # the shipped files, read instead of generated (the generator's text byte for byte:
        # the tests hold them equal); generating imports scipy's rotations, ~0.2 s of every
        # command's start-up
        from .description import description_path

        try:
            folder = description_path()
        except DescriptionError:  # (not shipped: a broken install) generated below
            folder = None
        if folder is not None:
            return load_description(folder)
    return _from_description(urdf_string(geometry), sidecar_dict(geometry))


def load_description(directory_or_urdf: str | Path, sidecar: str | Path | None = None):
    """Build the model from files: a URDF and its closure sidecar (default names beside it)."""
    path = Path(directory_or_urdf)
    urdf_path = path / URDF_NAME if path.is_dir() else path
    side_path = Path(sidecar) if sidecar is not None else urdf_path.parent / SIDECAR_NAME
    for p in (urdf_path, side_path):
        if not p.is_file():
            raise DescriptionError(f"no such file: {p}")
    from .core.description import read_json

    return _from_description(urdf_path.read_text(), read_json(side_path))
