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

The format is a package, one concept a module: :mod:`.checks` (the fields' checks),
:mod:`.description` (:class:`Rus6Body`, :class:`Rus6Leg`, :class:`Rus6Description`),
:mod:`.ik` (:func:`inverse_kinematics`, :class:`Rus6IK`), :mod:`.file` (reading and writing
the file), :mod:`.urdf` (:func:`urdf_string`), :mod:`.sidecar` (:func:`sidecar_dict`, the
reference configuration, :func:`write_description_files`), :mod:`.mechanism` (:func:`build`,
:func:`load`, :func:`from_legs`) and :mod:`.paper` (the paper's machine and ``python -m
hexarot.rus6``); everything public is re-exported here, and the private helpers
:mod:`hexarot.workspace`, :mod:`hexarot.rus6_design` and the tests use.
"""

from __future__ import annotations

# the errors the format raises, importable from here as before (hexarot.rus6_examples)
from ..errors import DescriptionError as DescriptionError
from ..errors import InvalidInputError as InvalidInputError
from ..errors import OutputError as OutputError
from ..errors import UnreachablePoseError as UnreachablePoseError
from .checks import ROTATION_EXACT, ROTATION_TOL
from .description import (
    DISC_RADIUS,
    DISC_THICKNESS,
    ROD_ENDS,
    ROD_RADIUS,
    TABLE_I_MASS,
    Rus6Body,
    Rus6Description,
    Rus6Leg,
)
from .file import FORMAT, description_from_dict, description_to_dict, dumps, read, write
from .ik import Rus6IK, inverse_kinematics
from .ik import _platform as _platform
from .ik import _poses as _poses
from .ik import _reference_rod_directions as _reference_rod_directions
from .mechanism import build, from_legs, load
from .paper import PAPER_NAME, paper_description, paper_path
from .paper import main as main
from .sidecar import reference_configuration, sidecar_dict, write_description_files
from .symmetric import symmetric
from .urdf import MOTOR_EFFORT, MOTOR_VELOCITY, POSE_JOINTS, urdf_string
from .urdf import _rpy as _rpy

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
    "symmetric",
    "paper_description",
    "PAPER_NAME",
    "paper_path",
    "dumps",
    "TABLE_I_MASS",
    "ROD_RADIUS",
    "DISC_RADIUS",
    "DISC_THICKNESS",
    "ROTATION_TOL",
    "ROTATION_EXACT",
    "MOTOR_EFFORT",
    "MOTOR_VELOCITY",
]
