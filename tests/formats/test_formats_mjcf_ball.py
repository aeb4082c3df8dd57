"""MJCF ball joints (issue 20, point 6): read as Pinocchio's JointModelSpherical (one unit
quaternion) and checked against MuJoCo on the same file: the four-bar with a ball at the
rocker (the rocker then also turns out of the plane and spins: mobility 2, one of them the
rocker's spin about its own axis, held by nothing but inertia).

Reference: MuJoCo's rigid-closure solution on the original MJCF (test_formats_mjcf's
_rigid_qacc on its own M, forces and connect Jacobian), states mapped by joint name (MuJoCo's
ball qpos is w x y z, Pinocchio's x y z w; both velocities are the body-frame angular
velocity)."""

from __future__ import annotations

import mujoco
import numpy as np
from test_formats_mjcf import FD_TOL, _mj_fourbar, _rigid_qacc

from hexarot.core import Mechanism
from hexarot.formats import read_mjcf

CONNECT = '<connect site1="coupler_tip" site2="rocker_tip"/>'


def _to_mujoco(mech, m, q, v):
    qpos, qvel = np.zeros(m.nq), np.zeros(m.nv)
    for name in mech.joint_names:
        j, mj = mech.model.joints[mech.model.getJointId(name)], m.joint(name)
        qa, va = int(mj.qposadr[0]), int(mj.dofadr[0])
        if j.nq == 4:
            x, y, z, w = q[j.idx_q:j.idx_q + 4]
            qpos[qa:qa + 4] = [w, x, y, z]
        else:
            qpos[qa] = q[j.idx_q]
        qvel[va:va + j.nv] = v[j.idx_v:j.idx_v + j.nv]
    return qpos, qvel


def _from_mujoco(mech, m, a):
    out = np.zeros(mech.model.nv)
    for name in mech.joint_names:
        j, mj = mech.model.joints[mech.model.getJointId(name)], m.joint(name)
        out[j.idx_v:j.idx_v + j.nv] = a[int(mj.dofadr[0]):int(mj.dofadr[0]) + j.nv]
    return out


def test_a_ball_joint_is_one_quaternion_joint_and_moves_as_mujocos(tmp_path, rng):
    path = _mj_fourbar(tmp_path, CONNECT, rocker_type="ball")
    desc = read_mjcf(path, task=("rocker_tip", "position"))
    assert desc.spherical_joints == ("rocker_joint",)
    mech = Mechanism(desc)
    j = mech.model.joints[mech.model.getJointId("rocker_joint")]
    assert (j.nq, j.nv) == (4, 3) and mech.mobility == 2
    m = mujoco.MjModel.from_xml_path(str(path))
    d = mujoco.MjData(m)
    for crank in (0.3, 0.5, 0.8):
        q = mech.assemble([crank])
        v = mech.velocity_from_motors(q, [rng.uniform(-2, 2)])
        tau = np.array([rng.uniform(-3, 3)])
        d.qpos[:], d.qvel[:] = _to_mujoco(mech, m, q, v)
        d.ctrl[:] = tau
        mujoco.mj_forward(m, d)
        # the mapped state closes MuJoCo's loop too (the same kinematics)
        assert float(np.abs(d.efc_pos[d.efc_type == mujoco.mjtConstraint.mjCNSTR_EQUALITY])
                     .max()) < 1e-10
        np.testing.assert_allclose(mech.forward_dynamics(q, v, tau),
                                   _from_mujoco(mech, m, _rigid_qacc(m, d)), rtol=0,
                                   atol=FD_TOL)
