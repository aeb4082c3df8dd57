"""Gepetto's Extended URDF (robot.yaml): round trips of the four machines' descriptions, a
hand-written robot.yaml for the four-bar and for a spatial RSSR whose ball is a swapped
joint, and bad input. Kinematic bounds: the closed forms are exact and assemble stops at a
closure residual of 1e-12 on ~0.1 m links, so joint angles agree to ~1e-11; 1e-10 is the
bound (the core's four-bar tests use the same)."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from conftest import within

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "core"))
import core_fourbar  # noqa: E402

import hexarot  # noqa: E402
from hexarot.core import Mechanism, read_description  # noqa: E402
from hexarot.formats import read_extended_urdf, write_extended_urdf  # noqa: E402
from hexarot.formats.generated import generated_dir  # noqa: E402

ROOT = Path(hexarot.__file__).resolve().parents[1] / "robot_description"
KIN_TOL = 1e-10

GEPETTO_FOURBAR = """closed_loop: [['coupler_end', 'rocker_end']]
type: ['3d']
name_mot: ['crank_joint']
joint_name: ['antenna_joint']
joint_type: ['FIXED']
"""


def _rx(t: float) -> np.ndarray:
    c, s = np.cos(t), np.sin(t)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def _ry(t: float) -> np.ndarray:
    c, s = np.cos(t), np.sin(t)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def _rz(t: float) -> np.ndarray:
    c, s = np.cos(t), np.sin(t)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _joint(mech: Mechanism, q: np.ndarray, name: str) -> float:
    return float(q[mech.model.joints[mech.model.getJointId(name)].idx_q])


@pytest.mark.parametrize("which", ["rus6", "ups6", "delta", "fourbar"])
def test_description_round_trips(which, tmp_path):
    src = {"rus6": ROOT / "hexarot_mechanism.json", "ups6": ROOT / "ups6",
           "delta": ROOT / "delta"}.get(which) or core_fourbar.write(tmp_path)
    desc = read_description(src)
    out = write_extended_urdf(desc, tmp_path / "yaml" / "robot.yaml")
    back = read_extended_urdf(out)
    assert back == desc
    # Gepetto's own keys carry the closures and motors
    text = out.read_text()
    assert text.startswith("closed_loop: [['")
    assert "name_mot: [" in text


def test_hand_written_gepetto_fourbar(tmp_path):
    """Gepetto's conventions: robot.urdf beside robot.yaml, '3d' in lower case, name_mot the
    motor's exact name, FIXED locks at 0."""
    (tmp_path / "robot.urdf").write_text(core_fourbar.URDF)
    (tmp_path / "robot.yaml").write_text(GEPETTO_FOURBAR)
    cp, rk, _ = core_fourbar.closed_form(core_fourbar.REFERENCE_CRANK)
    desc = read_extended_urdf(tmp_path / "robot.yaml", task_frame="coupler_point",
                              task_coordinates="position",
                              reference_configuration={"crank_joint": 0.5,
                                                       "coupler_joint": cp + 0.05,
                                                       "rocker_joint": rk - 0.05})
    assert desc.urdf_path == (tmp_path / "robot.urdf").resolve()
    assert desc.actuated_joints == ("crank_joint",)
    assert desc.locked_joints == {"antenna_joint": 0.0}
    assert [(c.name, c.type) for c in desc.closures] == [("coupler_endCrocker_end", "point_3d")]
    mech = Mechanism(desc)
    assert (mech.mobility, mech.model.nv) == (1, 3)
    for crank in (0.2, 0.5, 1.0):
        q = mech.assemble([crank])
        coupler, rocker, point = core_fourbar.closed_form(crank)
        np.testing.assert_allclose([_joint(mech, q, "coupler_joint"),
                                    _joint(mech, q, "rocker_joint")], [coupler, rocker],
                                   rtol=0, atol=KIN_TOL)
        np.testing.assert_allclose(mech.task_coordinates(q), point, rtol=0, atol=KIN_TOL)


def _rssr_one_joint_ball() -> str:
    """The core's RSSR with its crank-end ball written as ONE revolute joint 'ball' (as a
    tree-only URDF might), to be swapped to SPHERICAL by the YAML."""
    urdf = core_fourbar.RSSR_URDF
    start = urdf.index('<joint name="ball_rx"')
    end = urdf.index('<joint name="rod_end_fixed"')
    ball = (f'<joint name="ball" type="revolute"><origin xyz="{core_fourbar.RSSR_A} 0 0"/>'
            '<parent link="crank"/><child link="rod"/><axis xyz="1 0 0"/>'
            '<limit lower="-10" upper="10" effort="1" velocity="1"/></joint>\n  ')
    return urdf[:start].replace('<link name="ball_x"/><link name="ball_y"/>', "") + ball + \
        urdf[end:]


def test_a_spherical_swap_is_one_quaternion_joint(tmp_path):
    """Gepetto's SPHERICAL (a JointModelSpherical in its loader): the URDF's placeholder joint
    is listed in spherical_joints, the URDF is not rewritten, and the linkage moves as the
    three-revolute original (the core's RSSR) does."""
    (tmp_path / "robot.urdf").write_text(_rssr_one_joint_ball())
    (tmp_path / "robot.yaml").write_text(
        "closed_loop: [['rod_end', 'rocker_end']]\ntype: ['3D']\nname_mot: ['crank_joint']\n"
        "joint_name: ['ball']\njoint_type: ['SPHERICAL']\n")
    core = read_description(core_fourbar.write_rssr(tmp_path))  # the three-revolute original
    ref = dict(core.reference_configuration)
    ref = {"crank_joint": ref["crank_joint"], "rocker_joint": ref["rocker_joint"]}
    desc = read_extended_urdf(tmp_path / "robot.yaml", task_frame="rocker_end",
                              task_coordinates="position", reference_configuration=ref)
    assert desc.urdf_path == (tmp_path / "robot.urdf").resolve()
    assert desc.spherical_joints == ("ball",)
    assert not (tmp_path / "robot.swapped.urdf").exists()
    mech, orig = Mechanism(desc), Mechanism(core)
    ball = mech.model.joints[mech.model.getJointId("ball")]
    assert (ball.nq, ball.nv) == (4, 3)
    assert (mech.mobility, mech.idle_motions) == (2, 1)  # the rod's idle spin
    for crank in (0.3, 0.5, 0.7):
        q, q0 = mech.assemble([crank]), orig.assemble([crank])
        assert _joint(mech, q, "rocker_joint") == pytest.approx(
            _joint(orig, q0, "rocker_joint"), abs=KIN_TOL)
    # written back as Gepetto's SPHERICAL
    out = write_extended_urdf(desc, tmp_path / "back.yaml")
    assert read_extended_urdf(out).spherical_joints == ("ball",)


_ROT = {"X": lambda t: _rx(t), "Y": lambda t: _ry(t), "Z": lambda t: _rz(t)}


@pytest.mark.parametrize("kind, axes", [("CARDAN", "XY"), ("UJOINT_XY", "XY"),
                                        ("UJOINT_ZY", "ZY"), ("UJOINT_YZ", "YZ"),
                                        ("ujoint_xz", "XZ")])
def test_cardan_swap_kinematics_and_motor_refusal(tmp_path, rng, kind, axes):
    (tmp_path / "robot.urdf").write_text(_rssr_one_joint_ball())
    (tmp_path / "robot.yaml").write_text(
        "closed_loop: [['rod_end', 'rocker_end']]\ntype: ['3D']\nname_mot: ['ball']\n"
        f"joint_name: ['ball']\njoint_type: ['{kind}']\n")
    with pytest.raises(hexarot.DescriptionError, match="motor 'ball' is swapped"):
        read_extended_urdf(tmp_path / "robot.yaml", task_frame="rocker_end")
    (tmp_path / "robot.yaml").write_text(
        "closed_loop: [['rod_end', 'rocker_end']]\ntype: ['3D']\nname_mot: ['crank_joint']\n"
        f"joint_name: ['ball']\njoint_type: ['{kind}']\n")
    # the ball's origin turned (rpy) and off the x axis, so that where the swap puts it shows
    xyz, rpy = (core_fourbar.RSSR_A, 0.01, -0.02), (0.3, -0.2, 0.5)
    one = f'<origin xyz="{core_fourbar.RSSR_A} 0 0"/><parent link="crank"/><child link="rod"/>'
    urdf = _rssr_one_joint_ball()
    assert urdf.count(one) == 1
    (tmp_path / "robot.urdf").write_text(urdf.replace(one, (
        f'<origin xyz="{" ".join(map(str, xyz))}" rpy="{" ".join(map(str, rpy))}"/>'
        '<parent link="crank"/><child link="rod"/>')))
    desc = read_extended_urdf(tmp_path / "robot.yaml", task_frame="rocker_end",
                              swapped_urdf=tmp_path / "out" / "cardan.urdf")
    assert desc.urdf_path == (tmp_path / "out" / "cardan.urdf").resolve()
    # the swapped joint's kinematics (Gepetto's UJOINT_<A><B>, CARDAN = XY: a revolute about
    # A of the joint's frame, then one about the new B), against rotations written here: the
    # rod's frame in the crank's is T(origin) R_A(a) R_B(b), whatever the other joints are
    model = pin.buildModelFromUrdf(str(desc.urdf_path))
    data = model.createData()
    names = [model.names[j] for j in range(1, model.njoints)]
    first, second = f"ball_{axes[0]}", f"ball_{axes[1]}"
    assert sorted(names) == sorted([first, second, "crank_joint", "rocker_joint"])
    crank, rod = model.getFrameId("crank"), model.getFrameId("rod")
    origin = _rz(rpy[2]) @ _ry(rpy[1]) @ _rx(rpy[0])  # URDF's fixed-axis roll, pitch, yaw
    for a, b in [(0.4, 0.0), (0.0, -0.7), (0.9, 0.3), (-1.2, 1.1)]:
        q = rng.uniform(-1.0, 1.0, model.nq)
        q[model.joints[model.getJointId(first)].idx_q] = a
        q[model.joints[model.getJointId(second)].idx_q] = b
        pin.framesForwardKinematics(model, data, q)
        rel = data.oMf[crank].actInv(data.oMf[rod])
        # products of unit-norm rotations: round-off a few eps; bound 1e-14
        expected = origin @ _ROT[axes[0]](a) @ _ROT[axes[1]](b)
        within(np.abs(rel.rotation - expected).max(), 1e-14, "cardan rotation")
        within(np.abs(rel.translation - xyz).max(), 1e-14, "cardan origin")


@pytest.mark.parametrize("yaml_text, match", [
    ("closed_loop: [['coupler_end', 'rocker_end']]\ntype: ['2D']\nname_mot: ['crank_joint']\n",
     "type\\[0\\] is '2D'"),
    ("closed_loop: [['coupler_end', 'rocker_end']]\nname_mot: ['sprocket']\n",
     "name_mot entry 'sprocket'"),
    ("closed_loop: [['coupler_end']]\nname_mot: ['crank_joint']\n", "closed_loop\\[0\\]"),
    ("closed_loop: [['coupler_end', 'rocker_end']]\nname_mot: ['crank_joint']\nwheels: 2\n",
     "unknown keys \\['wheels'\\]"),
    ("closed_loop: [['coupler_end', 'rocker_end']]\nname_mot: ['crank_joint']\n"
     "joint_name: ['antenna_joint']\njoint_type: ['PLANAR']\n", "joint_type 'PLANAR'"),
    ("closed_loop: [['a', 'b']\n", "not valid YAML"),
])
def test_bad_yaml(tmp_path, yaml_text, match):
    (tmp_path / "robot.urdf").write_text(core_fourbar.URDF)
    (tmp_path / "robot.yaml").write_text(yaml_text)
    with pytest.raises(hexarot.DescriptionError, match=match):
        read_extended_urdf(tmp_path / "robot.yaml", task_frame="coupler_point")


def test_missing_frame_and_missing_task(tmp_path):
    (tmp_path / "robot.urdf").write_text(core_fourbar.URDF)
    (tmp_path / "robot.yaml").write_text(GEPETTO_FOURBAR.replace("rocker_end", "rocker_tip"))
    desc = read_extended_urdf(tmp_path / "robot.yaml", task_frame="coupler_point")
    with pytest.raises(hexarot.DescriptionError, match="frame 'rocker_tip'.*rocker_end"):
        Mechanism(desc)  # the core's check, naming the frame and suggesting the near one
    # no task frame: a mechanism without a task (it loads; task-space calls ask for one)
    (tmp_path / "robot.yaml").write_text(GEPETTO_FOURBAR)
    assert read_extended_urdf(tmp_path / "robot.yaml").task is None
    with pytest.raises(hexarot.DescriptionError, match="no URDF found"):
        (tmp_path / "robot.urdf").unlink()
        read_extended_urdf(tmp_path / "robot.yaml", task_frame="coupler_point")


def test_the_swapped_urdf_goes_to_the_cache_not_beside_the_users_files(tmp_path):
    (tmp_path / "robot.urdf").write_text(_rssr_one_joint_ball())
    (tmp_path / "robot.yaml").write_text(
        "closed_loop: [['rod_end', 'rocker_end']]\ntype: ['3D']\nname_mot: ['crank_joint']\n"
        "joint_name: ['ball']\njoint_type: ['UJOINT_ZY']\n")
    desc = read_extended_urdf(tmp_path / "robot.yaml", task_frame="rocker_end")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["robot.urdf", "robot.yaml"]
    assert desc.urdf_path.parent.parent == generated_dir()
    assert desc.urdf_path.name == "robot.swapped.urdf" and desc.urdf_path.is_file()
