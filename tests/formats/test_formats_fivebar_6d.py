"""A planar five-bar closed by a redundant 6-D weld (issue 20's done-when: "a five-bar with
redundant 6-D closures", as Gepetto's 5bar_linkage_iso6d): of the weld's six rows three are
dependent in the plane (the out-of-plane translation and rotations hold by themselves).

It loads from its own files without a reference (assembled from neutral), reports its
mobility (the two motors) and closure rank (3 of 6), and its forward dynamics equal MuJoCo's
rigid-closure solution on its exported MJCF (a <weld>), whose Gauss-principle solve takes the
redundant rows by least squares (test_formats_mjcf's _rigid_qacc)."""

from __future__ import annotations

import json

import mujoco
import numpy as np
import pytest
from test_formats_mjcf import FD_TOL, _rigid_qacc

from hexarot.core import load_mechanism
from hexarot.formats import mjcf_string, mujoco_state


def _inertial(m, length):
    """A slender bar along x (its axial inertia 1e-5 x the transverse one: valid, A + B >=
    C, for MuJoCo too)."""
    i = m * length**2 / 12
    return (f'<inertial><origin xyz="{length / 2} 0 0"/><mass value="{m}"/><inertia '
            f'ixx="{1e-5 * i}" iyy="{i}" izz="{i}" ixy="0" ixz="0" iyz="0"/></inertial>')


def _rev(name, parent, child, xyz="0 0 0", pitch=0.0):
    return (f'<joint name="{name}" type="revolute"><origin xyz="{xyz}" rpy="0 {pitch} 0"/>'
            f'<parent link="{parent}"/><child link="{child}"/><axis xyz="0 1 0"/>'
            '<limit lower="-10" upper="10" effort="20" velocity="10"/></joint>')


@pytest.fixture(scope="module")
def fivebar(tmp_path_factory):
    folder = tmp_path_factory.mktemp("fivebar")
    links = ['<link name="ground"/>', '<link name="dist_b_end"/>'] + [
        f'<link name="{n}">{_inertial(m, le)}</link>'
        for n, m, le in (("prox_a", 0.3, 0.2), ("dist_a", 0.3, 0.3), ("prox_b", 0.3, 0.2),
                         ("dist_b", 0.3, 0.3), ("tip", 0.05, 0.02))]
    # (the joint origins turned so that neutral is near, not at, an assembly)
    joints = [_rev("motor_a", "ground", "prox_a", "-0.1 0 0", -1.9),
              _rev("elbow_a", "prox_a", "dist_a", "0.2 0 0", 1.3),
              _rev("tip_joint", "dist_a", "tip", "0.3 0 0"),
              _rev("motor_b", "ground", "prox_b", "0.1 0 0", -1.2),
              _rev("elbow_b", "prox_b", "dist_b", "0.2 0 0", -1.3),
              '<joint name="dist_b_end_fixed" type="fixed"><origin xyz="0.3 0 0"/><parent '
              'link="dist_b"/><child link="dist_b_end"/></joint>']
    (folder / "fivebar.urdf").write_text('<?xml version="1.0"?><robot name="fivebar">'
                                         + "".join(links) + "".join(joints) + "</robot>")
    (folder / "fivebar.json").write_text(json.dumps({
        "format": "hexarot-mechanism/2", "name": "fivebar", "urdf": "fivebar.urdf",
        "closures": [{"name": "tip_weld", "type": "frame_6d", "frame_a": "tip",
                      "frame_b": "dist_b_end"}],
        "actuated_joints": ["motor_a", "motor_b"],
        "task": {"frame": "tip", "coordinates": "position"}}))
    return load_mechanism(folder / "fivebar.json")


def test_it_loads_from_neutral_with_its_redundancy_named(fivebar):
    assert fivebar.n_closure_rows == 6 and fivebar.closure_rank == 3
    assert fivebar.mobility == 2 and fivebar.idle_motions == 0
    assert float(np.abs(fivebar.closure_residual(fivebar.q_reference)).max()) <= 1e-10


def test_forward_dynamics_is_mujocos_with_the_weld(fivebar, rng):
    m = mujoco.MjModel.from_xml_string(mjcf_string(fivebar))
    d = mujoco.MjData(m)
    for _ in range(4):
        q = fivebar.assemble(fivebar._motors_of(fivebar.q_reference) + rng.uniform(-.2, .2, 2))
        v = fivebar.velocity_from_motors(q, rng.uniform(-2, 2, 2))
        tau = rng.uniform(-1, 1, 2)
        d.qpos[:], d.qvel[:] = mujoco_state(fivebar, m, q, v)
        d.ctrl[:] = tau
        ours = mujoco_state(fivebar, m, q, fivebar.forward_dynamics(q, v, tau))[1]
        np.testing.assert_allclose(ours, _rigid_qacc(m, d), rtol=0, atol=FD_TOL)
