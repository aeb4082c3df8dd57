"""A planar four-bar linkage written by hand (URDF + hexarot-mechanism/2 sidecar) and its
closed-form kinematics, for the generic core's tests.

All joints turn about y, so the linkage moves in the x-z plane. With w = -z, a rotation by
``t`` about y maps x to ``(cos t, sin t)`` in the (x, w) plane: the usual planar formulas.
Crank a (actuated) from the origin, coupler b, rocker c pivoting at (d, 0): a Grashof
crank-rocker (a + b = 0.45 <= c + d = 0.55). The coupler carries a fixed coupler point (the
task, "position") and an antenna joint, locked in the sidecar.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

A, B, C, D = 0.10, 0.35, 0.25, 0.30
COUPLER_POINT = (0.15, 0.08)  # (x, w) on the coupler, in its own frame
ANTENNA_LOCK = 0.3


def _inertial(mass: float, length: float) -> str:
    i = mass * length**2 / 12
    return (f'<inertial><origin xyz="{length / 2} 0 0"/><mass value="{mass}"/>'
            f'<inertia ixx="1e-4" iyy="{i}" izz="{i}" ixy="0" ixz="0" iyz="0"/></inertial>')


def loop_xml(crank_type: str = "revolute", coupler_point: bool = True) -> str:
    """The four-bar loop's links and joints, for a URDF of one's own: ground, crank (joint
    ``crank_type``: "revolute" with limits, or "continuous"), coupler and rocker with their
    inertias, the closure's end frames ``coupler_end`` and ``rocker_end`` and, with
    ``coupler_point``, the task frame ``coupler_point``."""
    crank_limit = ('<limit lower="-10" upper="10" effort="10" velocity="10"/>'
                   if crank_type == "revolute" else '<limit effort="10" velocity="10"/>')
    point = (f"""
  <link name="coupler_point"/>
  <joint name="coupler_point_fixed" type="fixed">
    <origin xyz="{COUPLER_POINT[0]} 0 {-COUPLER_POINT[1]}"/>
    <parent link="coupler"/><child link="coupler_point"/>
  </joint>""" if coupler_point else "")
    return f"""
  <link name="ground"/>
  <link name="crank">{_inertial(0.5, A)}</link>
  <link name="coupler">{_inertial(1.2, B)}</link>
  <link name="rocker">{_inertial(0.8, C)}</link>
  <link name="coupler_end"/>
  <link name="rocker_end"/>
  <joint name="crank_joint" type="{crank_type}">
    <parent link="ground"/><child link="crank"/><axis xyz="0 1 0"/>
    {crank_limit}
  </joint>
  <joint name="coupler_joint" type="revolute">
    <origin xyz="{A} 0 0"/><parent link="crank"/><child link="coupler"/><axis xyz="0 1 0"/>
    <limit lower="-10" upper="10" effort="10" velocity="10"/>
  </joint>
  <joint name="rocker_joint" type="revolute">
    <origin xyz="{D} 0 0"/><parent link="ground"/><child link="rocker"/><axis xyz="0 1 0"/>
    <limit lower="-10" upper="10" effort="10" velocity="10"/>
  </joint>
  <joint name="coupler_end_fixed" type="fixed">
    <origin xyz="{B} 0 0"/><parent link="coupler"/><child link="coupler_end"/>
  </joint>
  <joint name="rocker_end_fixed" type="fixed">
    <origin xyz="{C} 0 0"/><parent link="rocker"/><child link="rocker_end"/>
  </joint>{point}"""


URDF = f"""<?xml version="1.0"?>
<robot name="fourbar">{loop_xml()}
  <link name="antenna">{_inertial(0.1, 0.05)}</link>
  <link name="antenna_tip"/>
  <joint name="antenna_joint" type="revolute">
    <origin xyz="0.1 0 0"/><parent link="coupler"/><child link="antenna"/><axis xyz="1 0 0"/>
    <limit lower="-10" upper="10" effort="10" velocity="10"/>
  </joint>
  <joint name="antenna_tip_fixed" type="fixed">
    <origin xyz="0.05 0 0"/><parent link="antenna"/><child link="antenna_tip"/>
  </joint>
</robot>
"""


def closed_form(crank: float, branch: int = 1):
    """``(coupler_joint, rocker_joint, coupler_point_xyz)`` of the crank angle: the coupler
    end B is where the circles |B - A_tip| = b and |B - (d, 0)| = c meet (``branch`` +1: the
    intersection left of the line from the crank tip to the rocker pivot)."""
    tip = A * np.array([np.cos(crank), np.sin(crank)])
    piv = np.array([D, 0.0])
    e = piv - tip
    L = np.linalg.norm(e)
    along = (B**2 - C**2 + L**2) / (2 * L)
    h = np.sqrt(B**2 - along**2)
    u = e / L
    b_pt = tip + along * u + branch * h * np.array([-u[1], u[0]])
    phi3 = np.arctan2(*(b_pt - tip)[::-1])
    phi4 = np.arctan2(*(b_pt - piv)[::-1])
    c3, s3 = np.cos(phi3), np.sin(phi3)
    px, pw = COUPLER_POINT
    p = tip + np.array([c3 * px - s3 * pw, s3 * px + c3 * pw])
    wrap = lambda t: (t + np.pi) % (2 * np.pi) - np.pi  # noqa: E731
    return wrap(phi3 - crank), wrap(phi4), np.array([p[0], 0.0, -p[1]])


REFERENCE_CRANK = 0.5

#: a drive train for the four-bar (armature, damping, springs on two joints, a geared motor)
DRIVE = {"crank_joint": {"armature": 0.02, "damping": 0.3, "stiffness": 4.0,
                         "springref": 0.2},
         "rocker_joint": {"damping": 0.1, "stiffness": 2.5, "springref": -0.4},
         "coupler_joint": {"armature": 0.005}}
GEAR = 12.0


def sidecar(**changes) -> dict:
    cp, rk, _ = closed_form(REFERENCE_CRANK)
    d = {
        "format": "hexarot-mechanism/2",
        "name": "fourbar",
        "urdf": "fourbar.urdf",
        "closures": [{"name": "coupler_rocker", "type": "point_3d", "frame_a": "coupler_end",
                      "frame_b": "rocker_end"}],
        "actuated_joints": ["crank_joint"],
        "locked_joints": {"antenna_joint": ANTENNA_LOCK},
        "task": {"frame": "coupler_point", "coordinates": "position"},
        # 0.05 rad off the closed form: the load has to close it
        "reference_configuration": {"crank_joint": REFERENCE_CRANK,
                                    "coupler_joint": round(cp, 2) + 0.05,
                                    "rocker_joint": round(rk, 2) - 0.05},
    }
    d.update(changes)
    return d


def write(directory: Path, **changes) -> Path:
    (directory / "fourbar.urdf").write_text(URDF)
    path = directory / "fourbar.json"
    path.write_text(json.dumps(sidecar(**changes), indent=2))
    return path


# ---- a 6-D weld: two six-joint chains whose end frames are welded (frame_6d) ------------------
def _chain(prefix: str, parent: str, kinds, axes, origin: str, end_origin: str) -> str:
    out, prev = [], parent
    for k, (kind, axis) in enumerate(zip(kinds, axes, strict=True)):
        link = f"{prefix}{k}"
        mass = 0.3 + 0.1 * k
        out.append(f'<link name="{link}"><inertial><origin xyz="0.02 0.01 0.03"/>'
                   f'<mass value="{mass}"/><inertia ixx="0.01" iyy="0.02" izz="0.015" '
                   f'ixy="0.001" ixz="0" iyz="0.002"/></inertial></link>')
        xyz = origin if k == 0 else "0.05 0.02 0.1"
        out.append(f'<joint name="{link}_joint" type="{kind}"><origin xyz="{xyz}"/>'
                   f'<parent link="{prev}"/><child link="{link}"/><axis xyz="{axis}"/>'
                   '<limit lower="-10" upper="10" effort="10" velocity="10"/></joint>')
        prev = link
    out.append(f'<link name="{prefix}end"/><joint name="{prefix}end_fixed" type="fixed">'
               f'<origin xyz="{end_origin}" rpy="0.1 -0.2 0.3"/><parent link="{prev}"/>'
               f'<child link="{prefix}end"/></joint>')
    return "\n".join(out)


WELD_URDF = (
    '<?xml version="1.0"?>\n<robot name="weld"><link name="ground"/>'
    + _chain("p", "ground", ["prismatic"] * 3 + ["revolute"] * 3,
             ["1 0 0", "0 1 0", "0 0 1", "1 0 0", "0 1 0", "0 0 1"], "0 0 0.5", "0 0 0")
    + _chain("a", "ground", ["revolute", "revolute", "prismatic", "revolute", "revolute",
                             "revolute"],
             ["0 0 1", "0 1 0", "1 0 0", "1 0 0", "0 1 0", "1 0 0"], "0.6 0 0", "0.1 0 0")
    + "</robot>\n"
)


def write_weld(directory: Path) -> Path:
    (directory / "weld.urdf").write_text(WELD_URDF)
    d = {
        "format": "hexarot-mechanism/2",
        "name": "weld",
        "urdf": "weld.urdf",
        "closures": [{"name": "weld", "type": "frame_6d", "frame_a": "aend", "frame_b": "pend"}],
        "actuated_joints": [f"a{k}_joint" for k in range(6)],
        "task": {"frame": "p5", "coordinates": "pose"},
        "reference_configuration": {"a0_joint": 0.3, "a1_joint": -0.4, "a2_joint": 0.2,
                                    "a3_joint": 0.5, "a4_joint": 0.3, "a5_joint": -0.2},
    }
    path = directory / "weld.json"
    path.write_text(json.dumps(d, indent=2))
    return path


# ---- a spatial RSSR linkage: a rod with a ball at each end (an idle spin) ---------------------
RSSR_A, RSSR_C = 0.10, 0.20
RSSR_PIVOT = np.array([0.3, 0.0, 0.15])
RSSR_REF = (0.5, 0.3)  # crank, rocker at the reference


def rssr_points(crank: float, rocker: float):
    """Centres of the two balls: on the crank (about z at the origin) and on the rocker
    (about x at RSSR_PIVOT)."""
    a = RSSR_A * np.array([np.cos(crank), np.sin(crank), 0.0])
    b = RSSR_PIVOT + RSSR_C * np.array([0.0, np.cos(rocker), np.sin(rocker)])
    return a, b


RSSR_B = float(np.linalg.norm(np.subtract(*rssr_points(*RSSR_REF)[::-1])))


def _rod_inertial(mass, length):
    i = mass * length**2 / 12
    return (f'<inertial><origin xyz="0 0 {length / 2}"/><mass value="{mass}"/>'
            f'<inertia ixx="{i}" iyy="{i}" izz="1e-5" ixy="0" ixz="0" iyz="0"/></inertial>')


RSSR_URDF = f"""<?xml version="1.0"?>
<robot name="rssr">
  <link name="ground"/>
  <link name="crank">{_inertial(0.5, RSSR_A)}</link>
  <link name="ball_x"/><link name="ball_y"/>
  <link name="rod">{_rod_inertial(0.4, RSSR_B)}</link>
  <link name="rod_end"/>
  <link name="rocker"><inertial><origin xyz="0 {RSSR_C / 2} 0"/><mass value="0.6"/>
    <inertia ixx="0.002" iyy="1e-4" izz="0.002" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="rocker_end"/>
  <joint name="crank_joint" type="revolute"><parent link="ground"/><child link="crank"/>
    <axis xyz="0 0 1"/><limit lower="-10" upper="10" effort="1" velocity="1"/></joint>
  <joint name="ball_rx" type="revolute"><origin xyz="{RSSR_A} 0 0"/><parent link="crank"/>
    <child link="ball_x"/><axis xyz="1 0 0"/><limit lower="-10" upper="10" effort="1"
    velocity="1"/></joint>
  <joint name="ball_ry" type="revolute"><parent link="ball_x"/><child link="ball_y"/>
    <axis xyz="0 1 0"/><limit lower="-10" upper="10" effort="1" velocity="1"/></joint>
  <joint name="ball_rz" type="revolute"><parent link="ball_y"/><child link="rod"/>
    <axis xyz="0 0 1"/><limit lower="-10" upper="10" effort="1" velocity="1"/></joint>
  <joint name="rod_end_fixed" type="fixed"><origin xyz="0 0 {RSSR_B}"/><parent link="rod"/>
    <child link="rod_end"/></joint>
  <joint name="rocker_joint" type="revolute">
    <origin xyz="{RSSR_PIVOT[0]} {RSSR_PIVOT[1]} {RSSR_PIVOT[2]}"/><parent link="ground"/>
    <child link="rocker"/><axis xyz="1 0 0"/><limit lower="-10" upper="10" effort="1"
    velocity="1"/></joint>
  <joint name="rocker_end_fixed" type="fixed"><origin xyz="0 {RSSR_C} 0"/>
    <parent link="rocker"/><child link="rocker_end"/></joint>
</robot>
"""


def write_rssr(directory: Path) -> Path:
    (directory / "rssr.urdf").write_text(RSSR_URDF)
    a, b = rssr_points(*RSSR_REF)
    c, s = np.cos(RSSR_REF[0]), np.sin(RSSR_REF[0])
    d = np.array([[c, s, 0], [-s, c, 0], [0, 0, 1]]) @ (b - a) / RSSR_B  # in the crank frame
    side = {
        "format": "hexarot-mechanism/2",
        "name": "rssr",
        "urdf": "rssr.urdf",
        "closures": [{"name": "ball2", "type": "point_3d", "frame_a": "rod_end",
                      "frame_b": "rocker_end"}],
        "actuated_joints": ["crank_joint"],
        "task": {"frame": "rocker_end", "coordinates": "position"},
        # the rod's direction from Rx(ball_rx) Ry(ball_ry) z, rounded: the load closes it
        "reference_configuration": {"crank_joint": RSSR_REF[0], "rocker_joint": RSSR_REF[1],
                                    "ball_rx": round(float(np.arctan2(-d[1], d[2])), 2),
                                    "ball_ry": round(float(np.arcsin(d[0])), 2)},
    }
    path = directory / "rssr.json"
    path.write_text(json.dumps(side, indent=2))
    return path


def write_floating_weld(directory: Path) -> Path:
    """The weld with the 'p' chain replaced by one floating joint (a free-flyer: q has a
    quaternion, nq = nv + 1) carrying the welded body."""
    body = ('<link name="body"><inertial><origin xyz="0.02 0.01 0.03"/><mass value="1.2"/>'
            '<inertia ixx="0.01" iyy="0.02" izz="0.015" ixy="0.001" ixz="0" iyz="0.002"/>'
            '</inertial></link><joint name="body_free" type="floating"><parent link="ground"/>'
            '<child link="body"/></joint>')
    urdf = WELD_URDF.split("<link name=\"p0\">")[0] + body + "<link name=\"a0\">" + \
        WELD_URDF.split("<link name=\"a0\">")[1]
    (directory / "fweld.urdf").write_text(urdf)
    path = write_weld(directory)
    d = json.loads(path.read_text())
    d.update(urdf="fweld.urdf", name="floating weld", task={"frame": "body",
                                                            "coordinates": "pose"})
    d["closures"][0]["frame_b"] = "body"
    path.write_text(json.dumps(d, indent=2))
    return path
