"""The ``hexarot-mechanism/2`` sidecar of the URDF (:func:`sidecar_dict`), its reference
configuration, and the two files written side by side (:func:`write_description_files`)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from ..errors import OutputError
from .description import Rus6Description
from .file import FORMAT
from .ik import _platform, inverse_kinematics
from .urdf import POSE_JOINTS, _rz, urdf_string


def reference_configuration(desc: Rus6Description) -> dict[str, float]:
    """Every joint at the reference pose (closed-form IK; rod spins 0)."""
    ref = np.array(desc.reference_pose)
    sol = inverse_kinematics(desc, ref, check=False)
    rp, pp = _platform(desc, ref[None])
    from ..geometry import rotation_to_euler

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
        # (the platform rides on the virtual chain POSE_JOINTS; an offset task frame does not)
        "task": ({"frame": "platform", "coordinates": "pose", "joints": list(POSE_JOINTS)}
                 if desc.task_offset is None else {"frame": "task", "coordinates": "pose"}),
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
