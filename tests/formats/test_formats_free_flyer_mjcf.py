"""The planar biped of our own with a free-flyer root (tests/core/test_core_free_flyer.py),
exported to MJCF (its root a freejoint) and checked against MuJoCo's rigid-closure solution
on that file (issue 20's done-when: each kind of file against MuJoCo to 1e-8 relative)."""

from __future__ import annotations

import sys
from pathlib import Path

import mujoco
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "core"))
from test_core_free_flyer import write_biped  # noqa: E402
from test_formats_mjcf import _rigid_qacc  # noqa: E402

from hexarot.core import load_mechanism  # noqa: E402
from hexarot.formats import mjcf_string, mujoco_acceleration, mujoco_state  # noqa: E402


def test_the_free_flying_biped_moves_as_mujocos(tmp_path, rng):
    mech = load_mechanism(write_biped(tmp_path))
    m = mujoco.MjModel.from_xml_string(mjcf_string(mech))
    assert m.jnt_type[0] == mujoco.mjtJoint.mjJNT_FREE
    d = mujoco.MjData(m)
    for _ in range(3):
        q = mech.assemble(mech._motors_of(mech.q_reference) + rng.uniform(-0.3, 0.3, 4))
        v = mech.velocity_from_motors(q, rng.uniform(-2, 2, 4))
        v[:6] += rng.uniform(-1, 1, 6)
        tau = rng.uniform(-5, 5, 4)
        d.qpos[:], d.qvel[:] = mujoco_state(mech, m, q, v)
        d.ctrl[:] = tau
        ref = _rigid_qacc(m, d)
        ours = mujoco_acceleration(mech, m, q, v, mech.forward_dynamics(q, v, tau))
        # the bound, relative to the largest acceleration
        np.testing.assert_allclose(ours, ref, rtol=0, atol=1e-8 * float(np.abs(ref).max()))
