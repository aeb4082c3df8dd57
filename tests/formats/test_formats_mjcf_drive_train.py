"""The drive train in MJCF (issue 20, point 7): armature, damping, joint springs and gear
ratios written on export, read back, and checked against MuJoCo as a second engine.

Reference: MuJoCo's rigid-closure solution on the exported file (Gauss' principle on its own
mass matrix, passive and actuator forces and connect Jacobian: test_formats_mjcf's
_rigid_qacc), which includes the armature in M, damping and springs in qfrc_passive and the
gear in qfrc_actuator by MuJoCo's own code."""

from __future__ import annotations

import sys
from pathlib import Path

import mujoco
import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "core"))
from core_fourbar import DRIVE, GEAR, write  # noqa: E402
from test_formats_mjcf import FD_TOL, _rigid_qacc  # noqa: E402

from hexarot import core  # noqa: E402
from hexarot.formats import mjcf_string, read_mjcf  # noqa: E402
from hexarot.formats.mjcf import mujoco_state  # noqa: E402


@pytest.fixture()
def driven(tmp_path):
    return core.load_mechanism(write(tmp_path, joint_dynamics=DRIVE,
                                     gear={"crank_joint": GEAR}))


def _states(mech, rng, n=5):
    for _ in range(n):
        q = mech.assemble([rng.uniform(-1.0, 1.5)])
        v = mech.velocity_from_motors(q, [rng.uniform(-3, 3)])
        # (within the motor's ctrlrange, the URDF's 10 N m joint effort over the gear, which
        # MuJoCo clamps to)
        yield q, v, np.array([rng.uniform(-0.8, 0.8)])


def test_forward_dynamics_is_mujocos_with_the_drive_train(driven, rng):
    text = mjcf_string(driven)
    m = mujoco.MjModel.from_xml_string(text)
    crank = m.joint("crank_joint")
    assert m.dof_armature[crank.dofadr[0]] == DRIVE["crank_joint"]["armature"]
    assert m.actuator_gear[0, 0] == GEAR
    np.testing.assert_allclose(m.actuator_ctrlrange[0], [-10.0 / GEAR, 10.0 / GEAR], rtol=1e-14)
    d = mujoco.MjData(m)
    for q, v, tau in _states(driven, rng):
        d.qpos[:], d.qvel[:] = mujoco_state(driven, m, q, v)
        d.ctrl[:] = tau
        ours = mujoco_state(driven, m, q, driven.forward_dynamics(q, v, tau))[1]
        # (the bound of the rigid four-bar's cross-check, FD_TOL)
        np.testing.assert_allclose(ours, _rigid_qacc(m, d), rtol=0, atol=FD_TOL)


@pytest.mark.parametrize("left_out", ["armature", "damping", "stiffness", "gear"])
def test_each_part_of_the_drive_train_matters(driven, rng, left_out):
    """MuJoCo's accelerations without one part differ from ours with it by far more than the
    cross-check's bound: the test above cannot pass by leaving a part out."""
    m = mujoco.MjModel.from_xml_string(mjcf_string(driven))
    {"armature": m.dof_armature, "damping": m.dof_damping, "stiffness": m.jnt_stiffness,
     "gear": m.actuator_gear[:, :1]}[left_out][:] = 1.0 if left_out == "gear" else 0.0
    d = mujoco.MjData(m)
    q, v, tau = next(_states(driven, rng, 1))
    d.qpos[:], d.qvel[:] = mujoco_state(driven, m, q, v)
    d.ctrl[:] = tau
    ours = mujoco_state(driven, m, q, driven.forward_dynamics(q, v, tau))[1]
    assert float(np.abs(ours - _rigid_qacc(m, d)).max()) > 1e3 * FD_TOL


def test_the_drive_train_reads_back_from_the_mjcf(driven, tmp_path, rng):
    path = tmp_path / "driven.xml"
    path.write_text(mjcf_string(driven))
    desc = read_mjcf(path, task=("coupler_point", "position"))
    assert dict(desc.gear) == {"crank_joint": GEAR}
    assert {k: dict(v) for k, v in desc.joint_dynamics.items()} == DRIVE
    back = core.Mechanism(desc)
    for q, v, tau in _states(driven, rng, 3):
        qb = back.assemble(driven._motors_of(q), q)
        vb = back.velocity_from_motors(qb, v[driven.actuated_v])
        # the same model through the MJCF's 15-decimal numbers (ROUND_TRIP_FD_TOL's order)
        np.testing.assert_allclose(back.forward_dynamics(qb, vb, tau),
                                   driven.forward_dynamics(q, v, tau), rtol=0, atol=1e-9)
