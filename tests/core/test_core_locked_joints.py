"""A locked joint welded at its value, not at zero: the four-bar of core_fourbar carrying on
its coupler an "antenna" whose joint (an unaligned axis, its origin rotated) is locked at
0.7 rad, with the antenna's centre of mass off the axis, a full inertia tensor and its tip
frame (the task) off the axis, so that every one of them moves with the locked value.

References: the tip's placement by hand (the closed-form four-bar, then joint origin *
R(axis, 0.7) * tip origin, rotations written here), and MuJoCo's and plain Pinocchio's mass
matrix and bias forces of an equivalent URDF whose antenna joint is a fixed joint with the
rotation folded into its origin (rpy from scipy)."""

from __future__ import annotations

import json

import core_fourbar as fourbar
import mujoco
import numpy as np
import pinocchio as pin
import pytest
from conftest import within
from scipy.spatial.transform import Rotation

import hexarot.core as core

LOCK = 0.7
AXIS = np.array([0.6, 0.0, 0.8])
JOINT_XYZ, JOINT_RPY = (0.1, 0.02, -0.03), (0.3, -0.2, 0.1)
TIP_XYZ, TIP_RPY = (0.05, 0.02, 0.03), (0.1, 0.2, -0.3)
CRANKS = (0.2, 0.5, 1.0)


def _xyz_rpy(xyz, rpy) -> str:
    return f'<origin xyz="{" ".join(map(str, xyz))}" rpy="{" ".join(map(str, rpy))}"/>'


def _urdf(antenna_joint: str) -> str:
    return f"""<?xml version="1.0"?>
<robot name="locked">
{fourbar.loop_xml(coupler_point=False)}
  <link name="antenna"><inertial><origin xyz="0.04 0.03 -0.02" rpy="0.2 -0.1 0.3"/>
    <mass value="0.6"/><inertia ixx="2e-3" iyy="3e-3" izz="4e-3" ixy="2e-4" ixz="-1e-4"
    iyz="3e-4"/></inertial></link>
  <link name="antenna_tip"/>
  {antenna_joint}
  <joint name="antenna_tip_fixed" type="fixed">{_xyz_rpy(TIP_XYZ, TIP_RPY)}
    <parent link="antenna"/><child link="antenna_tip"/>
  </joint>
</robot>
"""


# ---- rotations by hand ---------------------------------------------------------------------
def _rx(t):
    c, s = np.cos(t), np.sin(t)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def _ry(t):
    c, s = np.cos(t), np.sin(t)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def _rz(t):
    c, s = np.cos(t), np.sin(t)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def _rpy(r, p, y):
    """URDF's fixed-axis roll, pitch, yaw: Rz(y) Ry(p) Rx(r)."""
    return _rz(y) @ _ry(p) @ _rx(r)


def _about(axis, t):
    """Rodrigues: the rotation by t about the unit axis."""
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + np.sin(t) * k + (1 - np.cos(t)) * k @ k


def _hom(rot, xyz):
    out = np.eye(4)
    out[:3, :3], out[:3, 3] = rot, xyz
    return out


LOCKED_JOINT = (f'<joint name="antenna_joint" type="revolute">{_xyz_rpy(JOINT_XYZ, JOINT_RPY)}'
                f'<parent link="coupler"/><child link="antenna"/>'
                f'<axis xyz="{" ".join(map(str, AXIS))}"/>'
                '<limit lower="-10" upper="10" effort="10" velocity="10"/></joint>')
# the same body welded at LOCK: origin * R(axis, LOCK), its rpy (extrinsic x-y-z) from scipy
FOLDED_RPY = Rotation.from_matrix(_rpy(*JOINT_RPY) @ _about(AXIS, LOCK)).as_euler("xyz")
FIXED_JOINT = (f'<joint name="antenna_joint" type="fixed">{_xyz_rpy(JOINT_XYZ, FOLDED_RPY)}'
               '<parent link="coupler"/><child link="antenna"/></joint>')


@pytest.fixture(scope="module")
def machine(tmp_path_factory):
    d = tmp_path_factory.mktemp("locked")
    (d / "locked.urdf").write_text(_urdf(LOCKED_JOINT))
    (d / "welded.urdf").write_text(_urdf(FIXED_JOINT))
    cp, rk, _ = fourbar.closed_form(fourbar.REFERENCE_CRANK)
    side = {"format": "hexarot-mechanism/2", "name": "locked", "urdf": "locked.urdf",
            "closures": [{"name": "coupler_rocker", "type": "point_3d",
                          "frame_a": "coupler_end", "frame_b": "rocker_end"}],
            "actuated_joints": ["crank_joint"], "locked_joints": {"antenna_joint": LOCK},
            "task": {"frame": "antenna_tip", "coordinates": "pose"},
            "reference_configuration": {"crank_joint": fourbar.REFERENCE_CRANK,
                                        "coupler_joint": cp + 0.05, "rocker_joint": rk - 0.05}}
    (d / "locked.json").write_text(json.dumps(side))
    return core.load_mechanism(d / "locked.json"), d / "welded.urdf"


def test_the_folded_rotation_is_the_locked_one():
    """The equivalent file's origin is right (URDF's rpy convention, by hand): round-off of
    products of unit entries, measured 2.2e-16; bound 1e-14 (~50 eps)."""
    within(np.abs(_rpy(*FOLDED_RPY) - _rpy(*JOINT_RPY) @ _about(AXIS, LOCK)).max(), 1e-14,
           "folded rpy")


def test_tip_placement_against_a_hand_written_rotation(machine):
    """World placement of the tip: Ry(crank) A x, Ry(crank + coupler) for the coupler (the
    closed form), then the antenna joint's origin, R(axis, 0.7) and the tip's origin. The
    assembly is closed to 1e-12 on ~0.1 m links, the joint angles ~1e-11; bound 1e-10 (the
    four-bar tests' own)."""
    mech, _ = machine
    for crank in CRANKS:
        q = mech.assemble([crank])
        coupler, _, _ = fourbar.closed_form(crank)
        world_coupler = _hom(_ry(crank + coupler), _ry(crank) @ [fourbar.A, 0.0, 0.0])
        expected = (world_coupler @ _hom(_rpy(*JOINT_RPY), JOINT_XYZ)
                    @ _hom(_about(AXIS, LOCK), np.zeros(3)) @ _hom(_rpy(*TIP_RPY), TIP_XYZ))
        got = mech.task_placement(q).homogeneous
        within(np.abs(got - expected).max(), 1e-10, "locked tip placement")


def test_mass_matrix_and_bias_against_mujoco_and_pinocchio_on_the_welded_file(machine, rng):
    """MuJoCo (its URDF import fuses the welded antenna into the coupler) and plain
    Pinocchio on the welded file, at assembled states: M and the bias forces h(q, v)
    (gravity and Coriolis). Entries ~0.02 kg m^2 and ~5 N m; measured against MuJoCo
    3.1e-16 and 8.9e-16 (its URDF import diagonalises the full inertia and fuses bodies),
    against Pinocchio 2.8e-17 and 0; bounds 1e-14 kg m^2 and 1e-13 N m (the larger
    measured floor x 30 and x 100). Welding the antenna at 0 instead moves M by 6.7e-3."""
    mech, welded = machine
    mj = mujoco.MjModel.from_xml_path(str(welded))
    data = mujoco.MjData(mj)
    plain = pin.buildModelFromUrdf(str(welded))
    pdata = plain.createData()
    assert plain.nv == mj.nv == mech.model.nv == 3  # the antenna has no dof in any of them
    # entry k of hexarot's v is MuJoCo's dof dofs[k] and the plain model's joint v entry
    names = mech.v_names
    dofs = [int(mj.jnt_dofadr[mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_JOINT, n)])
            for n in names]
    iv = [plain.joints[plain.getJointId(n)].idx_v for n in names]
    for crank in CRANKS:
        q = mech.assemble([crank])
        v = mech.velocity_from_motors(q, [rng.uniform(-2.0, 2.0)])
        for n, k in zip(names, dofs, strict=True):
            data.qpos[mj.jnt_qposadr[mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_JOINT, n)]] = \
                q[mech.model.joints[mech.model.getJointId(n)].idx_q]
            data.qvel[k] = v[names.index(n)]
        mujoco.mj_forward(mj, data)
        m_mj = np.zeros((mj.nv, mj.nv))
        mujoco.mj_fullM(mj, data, m_mj)
        m = mech.mass_matrix(q)
        h = mech.nonlinear_effects(q, v)
        within(np.abs(m - m_mj[np.ix_(dofs, dofs)]).max(), 1e-14, "locked M vs MuJoCo")
        within(np.abs(h - data.qfrc_bias[dofs]).max(), 1e-13, "locked h vs MuJoCo")
        qp, vp = np.zeros(plain.nq), np.zeros(plain.nv)
        qp[iv], vp[iv] = q, v  # all one-dof joints: q and v entries coincide
        m_pin = pin.crba(plain, pdata, qp)
        m_pin = np.triu(m_pin) + np.triu(m_pin, 1).T
        within(np.abs(m - m_pin[np.ix_(iv, iv)]).max(), 1e-14, "locked M vs Pinocchio")
        within(np.abs(h - pin.nonLinearEffects(plain, pdata, qp, vp)[iv]).max(), 1e-13,
               "locked h vs Pinocchio")
