"""Write the manipulator as a URDF tree plus a JSON sidecar naming its loop closures.

The URDF is a valid tree (any URDF tool loads it): the base link ``base``, a chain of three
prismatic and three revolute joints through massless links whose joint values are exactly the
paper's task coordinates ``[X, Y, Z, theta, phi, psi]`` (the revolute order x, y, z realises
``Rx(theta) Ry(phi) Rz(psi)``), and six leg chains ``motorI -> legI_beta -> legI_gamma`` cut
at the spherical joints. Each cut leaves a frame on the leg side (``legI_ball``) and one on the
platform side (``platform_ballI``); the sidecar pairs them as 3-D point closures and names the
six motors. A chain of joints rather than a floating joint keeps ``q == v`` (no quaternion) and
makes the Euler-rate map part of the model.

The pose chain's links and the universal joints' crosses are massless, as the paper's model
is; MuJoCo refuses massless moving bodies, so the URDF carries MuJoCo's own URDF extension
(``<mujoco><compiler .../></mujoco>``, see :data:`MUJOCO_COMPILER`) giving them a negligible
mass in MuJoCo only. Pinocchio, yourdfpy, urdf-parser-py and urchin ignore the element, so
their models are those of the plain URDF.

Installed copies of the committed files ship inside the package: :func:`description_path`.
"""

from __future__ import annotations

import dataclasses
import json
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from .design import socket_axes
from .errors import DescriptionError
from .geometry import DEFAULT_GEOMETRY, Geometry
from .mechanisms import POSE_JOINTS

__all__ = [
    "URDF_NAME",
    "SIDECAR_NAME",
    "MECHANISM_SIDECAR_NAME",
    "mechanism_sidecar_dict",
    "mechanism_sidecar_string",
    "POSE_JOINTS",
    "MUJOCO_COMPILER",
    "description_path",
    "urdf_string",
    "sidecar_dict",
    "write_description",
]

URDF_NAME = "hexarot.urdf"
SIDECAR_NAME = "hexarot_closures.json"
#: The package that carries the committed description in a wheel (pyproject maps the
#: repository's top-level robot_description/ onto it).
DESCRIPTION_PACKAGE = "hexarot.robot_description"
#: MuJoCo's URDF compiler settings (MuJoCo reads them from a ``<mujoco>`` child of ``<robot>``):
#: inertias only from ``<inertial>`` (else MuJoCo would give the massless links the mass of
#: their visual shapes at 1000 kg/m^3), and a floor on each body's mass and inertia, which
#: MuJoCo needs above mjMINVAL = 1e-15 on every moving body. The floors touch only the
#: massless links (11 moving ones, 12 ball frames MuJoCo fuses into their parents), 8 orders
#: below the lightest real link (0.243 kg) and 7 below the smallest real principal inertia
#: (1.7e-5 kg m^2): 2.3e-8 kg in all, against 9.756 kg. Other URDF tools ignore the element.
MUJOCO_COMPILER = {"inertiafromgeom": "false", "boundmass": "1e-09", "boundinertia": "1e-12"}
_POSE_TYPES = ("prismatic",) * 3 + ("revolute",) * 3
_AXES = ("1 0 0", "0 1 0", "0 0 1") * 2
_POSE_LIMITS = ((-0.6, 0.6), (-0.6, 0.6), (0.0, 1.2)) + ((-np.pi / 2, np.pi / 2),) * 3

#: Motor limits written in the URDF, sized from the studies at 6 kg under the paper's SMC at
#: 1 kHz: peak torque 175 N m and peak rate 15.6 rad/s (the step's reaching phase; the
#: circle needs 165 N m and 8.2 rad/s). Simulations do not enforce them (see
#: ``Controller(torque_limit=...)``).
MOTOR_EFFORT = 200.0  # N m
MOTOR_VELOCITY = 20.0  # rad/s

_COLORS = {
    "base_grey": "0.35 0.37 0.40 1",
    "motor_black": "0.12 0.12 0.14 1",
    "crank_orange": "0.93 0.47 0.13 1",
    "rod_steel": "0.70 0.72 0.76 1",
    "joint_blue": "0.20 0.40 0.80 1",
    "platform_teal": "0.10 0.55 0.55 1",
}


def _fmt(values) -> str:
    return " ".join(repr(float(v)) for v in np.ravel(values))


def _rpy(rotation: np.ndarray) -> np.ndarray:
    # URDF rpy is fixed-axis roll, pitch, yaw: R = Rz(y) Ry(p) Rx(r) == scipy's extrinsic "xyz"
    from scipy.spatial.transform import Rotation  # (0.2 s to import: only when writing)

    return Rotation.from_matrix(rotation).as_euler("xyz")


def _origin(parent: ET.Element, xyz=(0, 0, 0), rpy=(0, 0, 0)) -> None:
    ET.SubElement(parent, "origin", xyz=_fmt(xyz), rpy=_fmt(rpy))


def _shape(parent: ET.Element, kind: str, material: str | None, xyz, rpy, **dims) -> None:
    for tag in ("visual", "collision"):
        if tag == "collision" and kind == "sphere" and dims.get("radius", 1) < 0.015:
            continue
        el = ET.SubElement(parent, tag)
        _origin(el, xyz, rpy)
        geom = ET.SubElement(ET.SubElement(el, "geometry"), kind)
        for k, v in dims.items():
            geom.set(k, _fmt(v))
        if tag == "visual" and material:
            ET.SubElement(el, "material", name=material)


def _inertial(link: ET.Element, mass: float, com, principal, axes=(0, 1, 2)) -> None:
    el = ET.SubElement(link, "inertial")
    _origin(el, com)
    ET.SubElement(el, "mass", value=_fmt(mass))
    ixx, iyy, izz = (principal[i] for i in axes)
    ET.SubElement(el, "inertia", ixx=_fmt(ixx), iyy=_fmt(iyy), izz=_fmt(izz),
                  ixy="0", ixz="0", iyz="0")


def _joint(robot, name, kind, parent, child, xyz=(0, 0, 0), rpy=(0, 0, 0), axis=None,
           limit=None, effort=1000.0, velocity=100.0) -> None:
    j = ET.SubElement(robot, "joint", name=name, type=kind)
    _origin(j, xyz, rpy)
    ET.SubElement(j, "parent", link=parent)
    ET.SubElement(j, "child", link=child)
    if axis is not None:
        ET.SubElement(j, "axis", xyz=axis)
    if limit is not None:
        ET.SubElement(j, "limit", lower=_fmt(limit[0]), upper=_fmt(limit[1]),
                      effort=_fmt(effort), velocity=_fmt(velocity))


def urdf_string(geometry: Geometry = DEFAULT_GEOMETRY) -> str:
    """The URDF of ``geometry`` as a string (deterministic: equal geometries, equal text)."""
    g = geometry
    robot = ET.Element("robot", name="hexarot")
    robot.append(ET.Comment(
        " Generated by hexarot.description from hexarot.geometry.Geometry; do not edit by hand."
        " Loop closures and actuated joints: hexarot_closures.json beside this file. "))
    ET.SubElement(ET.SubElement(robot, "mujoco"), "compiler", **MUJOCO_COMPILER)
    for name, rgba in _COLORS.items():
        ET.SubElement(ET.SubElement(robot, "material", name=name), "color", rgba=rgba)
    layout = g._pair_layout()
    _base_link(robot, g, layout)
    _pose_chain(robot)
    _platform_links(robot, g)
    for i in range(6):
        _leg(robot, g, layout, i)
    ET.indent(robot, space="  ")
    return '<?xml version="1.0"?>\n' + ET.tostring(robot, encoding="unicode") + "\n"


def _base_link(robot: ET.Element, g: Geometry, layout) -> None:
    """The base: its plate, the pedestal down to the world origin and the six motor housings
    (``layout``: ``Geometry._pair_layout()``)."""
    base = ET.SubElement(robot, "link", name="base")
    rb = g.base_radius + 0.10
    plate = g.base_height - 0.085  # just under the motor housings
    _shape(base, "cylinder", "base_grey", (0, 0, plate), (0, 0, 0), radius=rb, length=0.02)
    if plate > 0.02:  # the pedestal down to the world origin (the reference of Z)
        _shape(base, "cylinder", "base_grey", (0, 0, plate / 2), (0, 0, 0), radius=0.05,
               length=plate)
        _shape(base, "cylinder", "base_grey", (0, 0, 0.005), (0, 0, 0), radius=rb, length=0.01)
    b, axes, u, w = layout
    for i in range(6):
        # motor housing: a cylinder along the motor axis (local z -> axis: columns u, w, a)
        rot = np.column_stack([u[i], w[i], axes[i]])
        _shape(base, "cylinder", "motor_black", b[i] - 0.035 * axes[i], _rpy(rot),
               radius=0.035, length=0.07)
        _shape(base, "box", "motor_black", b[i] - 0.035 * axes[i] - np.array([0, 0, 0.0375]),
               (0, 0, 0), size=(0.05, 0.05, 0.075))


def _pose_chain(robot: ET.Element) -> None:
    """The pose chain: massless links whose joint values are the task coordinates."""
    parent = "base"
    for k, name in enumerate(POSE_JOINTS):
        child = "platform" if k == 5 else f"{name}_link"
        if k < 5:
            ET.SubElement(robot, "link", name=child)
        _joint(robot, name, _POSE_TYPES[k], parent, child, axis=_AXES[k], limit=_POSE_LIMITS[k])
        parent = child


def _platform_links(robot: ET.Element, g: Geometry) -> None:
    """The platform, and its six ball frames ``platform_ballI`` (the platform side of each
    cut)."""
    platform = ET.SubElement(robot, "link", name="platform")
    ip = g.platform_inertia
    _inertial(platform, g.platform_mass, g.platform_com, ip)
    _shape(platform, "cylinder", "platform_teal", (0, 0, g.com_height), (0, 0, 0),
           radius=g.platform_disc_radius, length=g.platform_disc_thickness)
    if g.joint_depth > 0.0:
        _shape(platform, "cylinder", "platform_teal", (0, 0, -g.joint_depth / 2), (0, 0, 0),
               radius=0.025, length=g.joint_depth)
    _shape(platform, "cylinder", "platform_teal", (0, 0, -g.joint_depth), (0, 0, 0),
           radius=g.platform_radius + 0.025, length=0.015)
    sockets = socket_axes(g)
    for i, s in enumerate(g.platform_points):
        name = f"platform_ball{i + 1}"
        link = ET.SubElement(robot, "link", name=name)
        # socket frame: z along the upper link's mean direction over the studies (into the leg)
        z = -sockets[i]
        x = np.cross([0.0, 1.0, 0.0], z)
        x = x / np.linalg.norm(x) if np.linalg.norm(x) > 1e-9 else np.array([1.0, 0, 0])
        rot = np.column_stack([x, np.cross(z, x), z])
        _shape(link, "cylinder", "platform_teal", (0, 0, -0.02), (0, 0, 0),
               radius=0.022, length=0.03)
        _joint(robot, f"platform_ball{i + 1}_fixed", "fixed", "platform", name, xyz=s,
               rpy=_rpy(rot))


def _leg(robot: ET.Element, g: Geometry, layout, i: int) -> None:
    """Leg ``i + 1``: the joints ``motorI``, ``legI_beta`` and ``legI_gamma`` through the
    links ``legI_lower`` (the crank), ``legI_cross`` and ``legI_upper`` (the rod), ending in
    the ball frame ``legI_ball`` (the leg side of the cut)."""
    b, axes, u, w = layout
    lr = g.link_radius
    n = i + 1
    lower, cross, upper, ball = (f"leg{n}_lower", f"leg{n}_cross", f"leg{n}_upper",
                                 f"leg{n}_ball")
    frame = np.column_stack([axes[i], u[i], w[i]])  # x: motor axis, y: crank at alpha=0
    _joint(robot, f"motor{n}", "revolute", "base", lower, xyz=b[i], rpy=_rpy(frame),
           axis="1 0 0", limit=(-np.pi, np.pi), effort=MOTOR_EFFORT, velocity=MOTOR_VELOCITY)
    link = ET.SubElement(robot, "link", name=lower)
    _inertial(link, g.lower_link_mass, (0, g.lower_link_length / 2, 0),
              g.rod_inertia(g.lower_link_mass, g.lower_link_length), axes=(0, 2, 1))
    _shape(link, "cylinder", "crank_orange", (0, g.lower_link_length / 2, 0),
           (-np.pi / 2, 0, 0), radius=lr * 1.3, length=g.lower_link_length)
    _shape(link, "cylinder", "crank_orange", (0, 0, 0), (0, np.pi / 2, 0),
           radius=0.02, length=0.03)
    _joint(robot, f"leg{n}_beta", "revolute", lower, cross, xyz=(0, g.lower_link_length, 0),
           axis="1 0 0", limit=(-np.pi, np.pi))
    link = ET.SubElement(robot, "link", name=cross)
    _shape(link, "box", "joint_blue", (0, 0, 0), (0, 0, 0), size=(0.03, 0.03, 0.03))
    _joint(robot, f"leg{n}_gamma", "revolute", cross, upper, axis="0 1 0",
           limit=(-np.pi / 2, np.pi / 2))
    link = ET.SubElement(robot, "link", name=upper)
    _inertial(link, g.upper_link_mass, (0, 0, g.upper_link_length / 2),
              g.rod_inertia(g.upper_link_mass, g.upper_link_length))
    _shape(link, "cylinder", "rod_steel", (0, 0, g.upper_link_length / 2), (0, 0, 0),
           radius=lr, length=g.upper_link_length)
    _joint(robot, f"leg{n}_ball_fixed", "fixed", upper, ball,
           xyz=(0, 0, g.upper_link_length))
    link = ET.SubElement(robot, "link", name=ball)
    _shape(link, "sphere", "joint_blue", (0, 0, 0), (0, 0, 0), radius=0.02)


def sidecar_dict(geometry: Geometry = DEFAULT_GEOMETRY) -> dict:
    """The closure sidecar: loop closures, actuated joints, coordinate names, design values."""
    # the plant-only fields (Monte-Carlo payload offsets) are written only when set, so the
    # design's sidecar stays the committed one; Geometry(**...) gives the defaults back
    plant_only = {"com_offset_x": 0.0, "com_offset_y": 0.0, "platform_inertia_scale": 1.0}
    geom = {f.name: getattr(geometry, f.name) for f in dataclasses.fields(geometry)
            if plant_only.get(f.name) != getattr(geometry, f.name)}
    return {
        "format": "hexarot-closures/1",
        "urdf": URDF_NAME,
        "closures": [
            {
                "name": f"ball{i}",
                "type": "point_3d",
                "leg_frame": f"leg{i}_ball",
                "platform_frame": f"platform_ball{i}",
            }
            for i in range(1, 7)
        ],
        "actuated_joints": [f"motor{i}" for i in range(1, 7)],
        "pose_joints": list(POSE_JOINTS),
        "passive_joints": {
            "beta": [f"leg{i}_beta" for i in range(1, 7)],
            "gamma": [f"leg{i}_gamma" for i in range(1, 7)],
        },
        "platform_frame": "platform",
        "geometry": {k: (float(v) if k != "elbow" else int(v)) for k, v in geom.items()},
    }


def sidecar_string(geometry: Geometry = DEFAULT_GEOMETRY) -> str:
    return json.dumps(sidecar_dict(geometry), indent=2) + "\n"


def write_description(
    directory: str | Path, geometry: Geometry = DEFAULT_GEOMETRY
) -> tuple[Path, Path, Path]:
    """Write ``hexarot.urdf``, ``hexarot_closures.json`` and ``hexarot_mechanism.json`` into
    ``directory`` (no default: the shipped copy inside an installed package must not be
    written to)."""
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    urdf = directory / URDF_NAME
    side = directory / SIDECAR_NAME
    mech = directory / MECHANISM_SIDECAR_NAME
    texts = (urdf_string(geometry), sidecar_string(geometry), mechanism_sidecar_string(geometry))
    for path, text in zip((urdf, side, mech), texts, strict=True):
        path.write_text(text)
    return urdf, side, mech


def description_path() -> Path:
    """The folder holding the shipped ``hexarot.urdf`` and ``hexarot_closures.json``.

    In an installed wheel it is ``hexarot/robot_description`` inside the package (pyproject maps
    the repository's ``robot_description/`` onto :data:`DESCRIPTION_PACKAGE`); in an editable
    install or a source checkout, which copy nothing, it is the repository's top-level
    ``robot_description/`` beside the package folder. Use it as
    ``hexarot.load(description=hexarot.description_path())``, or hand
    ``description_path() / "hexarot.urdf"`` to any URDF tool.
    """
    here = Path(__file__).resolve().parent
    candidates = (here / "robot_description", here.parent / "robot_description")
    for folder in candidates:
        if (folder / URDF_NAME).is_file() and (folder / SIDECAR_NAME).is_file():
            return folder
    raise DescriptionError(
        f"the shipped description ({URDF_NAME}, {SIDECAR_NAME}) is in neither "
        f"{candidates[0]} nor {candidates[1]}; reinstall hexarot, or write one with "
        "`hexarot description --out DIR`"
    )


#: The same machine in the generic sidecar format ``hexarot-mechanism/2`` (hexarot.core).
MECHANISM_SIDECAR_NAME = "hexarot_mechanism.json"


def mechanism_sidecar_dict(geometry: Geometry = DEFAULT_GEOMETRY) -> dict:
    """The ``hexarot-mechanism/2`` sidecar of the URDF (docs/mechanism-format.md): the six
    ball closures, the six motors, the task = the platform frame's pose, and the reference =
    every joint at the nominal pose (closed-form IK, rounded to 1e-9: a starting point)."""
    from .geometry import NOMINAL_POSE
    from .leg_kinematics import solve_legs

    sol = solve_legs(geometry, NOMINAL_POSE[None])
    reference = dict(zip(POSE_JOINTS, (float(v) for v in NOMINAL_POSE), strict=True))
    for i in range(6):
        n = i + 1
        reference[f"motor{n}"] = float(sol.alpha[0, i])
        reference[f"leg{n}_beta"] = float(sol.beta[0, i])
        reference[f"leg{n}_gamma"] = float(sol.gamma[0, i])
    return {
        "format": "hexarot-mechanism/2",
        "name": "hexarot",
        "urdf": URDF_NAME,
        "closures": [
            {"name": f"ball{i}", "type": "point_3d", "frame_a": f"leg{i}_ball",
             "frame_b": f"platform_ball{i}"}
            for i in range(1, 7)
        ],
        "actuated_joints": [f"motor{i}" for i in range(1, 7)],
        "task": {"frame": "platform", "coordinates": "pose", "joints": list(POSE_JOINTS)},
        "reference_configuration": {k: round(v, 9) + 0.0 for k, v in reference.items()},
    }


def mechanism_sidecar_string(geometry: Geometry = DEFAULT_GEOMETRY) -> str:
    return json.dumps(mechanism_sidecar_dict(geometry), indent=2) + "\n"
