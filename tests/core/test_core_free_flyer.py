"""A free-flyer root (issue 20, point 5): ``"root": "free_flyer"`` in the sidecar puts
Pinocchio's JointModelFreeFlyer under the URDF's root link. A planar biped of our own (a
pelvis, two legs each with a hip motor and a knee driven through a parallelogram from a
second motor) thrown into the air: in free fall its centre of mass follows the ballistic
parabola, its angular momentum about the centre of mass and its energy are constant, and its
loops stay closed. These references hold whatever the internal motion: they are the
mechanics of a free body under gravity alone, not the code's own formulas."""

from __future__ import annotations

import json

import numpy as np
import pinocchio as pin
import pytest

from hexarot.core import description_to_dict, load_mechanism, read_description
from hexarot.core.simulation import simulate_mechanism
from hexarot.errors import DescriptionError

L, C = 0.40, 0.06  # thigh/shank and crank/lever lengths, m
#: the rod's joint is turned 0.3 rad off the parallelogram: the load closes it
ROD_OFFSET = 0.3


def _inertial(m, length, com="0 0 -0.2"):
    """A slender bar along z (axial inertia 1 % of the transverse: a valid inertia, which
    MuJoCo checks)."""
    i = m * length**2 / 12
    return (f'<inertial><origin xyz="{com}"/><mass value="{m}"/><inertia ixx="{i}" '
            f'iyy="{i}" izz="{0.01 * i}" ixy="0" ixz="0" iyz="0"/></inertial>')


def _joint(name, kind, parent, child, xyz="0 0 0", rpy="0 0 0"):
    axis = ('<axis xyz="0 1 0"/><limit lower="-10" upper="10" effort="50" velocity="10"/>'
            if kind == "revolute" else "")
    return (f'<joint name="{name}" type="{kind}"><origin xyz="{xyz}" rpy="{rpy}"/><parent '
            f'link="{parent}"/><child link="{child}"/>{axis}</joint>')


def write_biped(folder, root="free_flyer"):
    links = ['<link name="pelvis">' + _inertial(5.0, 0.3, "0 0 0.05") + "</link>"]
    joints = []
    for s, y in (("l", 0.12), ("r", -0.12)):
        links += [f'<link name="thigh_{s}">{_inertial(2.0, L)}</link>',
                  f'<link name="shank_{s}">{_inertial(1.5, L)}</link>',
                  f'<link name="crank_{s}">{_inertial(0.2, C, f"0 0 {-C / 2}")}</link>',
                  f'<link name="rod_{s}">{_inertial(0.3, L)}</link>',
                  f'<link name="rod_end_{s}"/>', f'<link name="lever_end_{s}"/>']
        joints += [
            _joint(f"hip_{s}", "revolute", "pelvis", f"thigh_{s}", f"0 {y} 0"),
            _joint(f"knee_{s}", "revolute", f"thigh_{s}", f"shank_{s}", f"0 0 {-L}"),
            _joint(f"knee_motor_{s}", "revolute", f"thigh_{s}", f"crank_{s}", "0 0.03 0",
                   f"0 {-np.pi / 2} 0"),
            _joint(f"rod_joint_{s}", "revolute", f"crank_{s}", f"rod_{s}", f"0 0 {-C}",
                   f"0 {np.pi / 2 + ROD_OFFSET} 0"),
            _joint(f"rod_end_fixed_{s}", "fixed", f"rod_{s}", f"rod_end_{s}", f"0 0 {-L}"),
            _joint(f"lever_end_fixed_{s}", "fixed", f"shank_{s}", f"lever_end_{s}",
                   f"{C} 0.03 0")]
    (folder / "biped.urdf").write_text('<?xml version="1.0"?><robot name="biped">'
                                       + "".join(links) + "".join(joints) + "</robot>")
    side = {"format": "hexarot-mechanism/2", "name": "biped", "urdf": "biped.urdf",
            "root": root,
            "closures": [{"name": f"knee_{s}", "type": "point_3d", "frame_a": f"rod_end_{s}",
                          "frame_b": f"lever_end_{s}"} for s in "lr"],
            "actuated_joints": ["hip_l", "knee_motor_l", "hip_r", "knee_motor_r"]}
    path = folder / "biped.json"
    path.write_text(json.dumps(side))
    return path


def test_the_root_is_a_free_flyer_and_round_trips(tmp_path):
    mech = load_mechanism(write_biped(tmp_path))
    assert mech.model.names[1] == "root_joint" and mech.model.nq == mech.model.nv + 1
    # 4 motors + the 6 dof of the free body
    assert mech.mobility == 10 and mech.task is None
    assert float(np.abs(mech.closure_residual(mech.q_reference)).max()) <= 1e-12
    assert description_to_dict(read_description(tmp_path / "biped.json"))["root"] == "free_flyer"
    fixed = load_mechanism(write_biped(tmp_path, root="fixed"))
    assert fixed.model.nv == 8 and "root" not in description_to_dict(fixed.description)
    with pytest.raises(DescriptionError, match=r"unknown root 'floating'.*\['fixed', "
                                               r"'free_flyer'\]"):
        load_mechanism(write_biped(tmp_path, root="floating"))


def test_a_thrown_biped_falls_as_a_free_body(tmp_path):
    mech = load_mechanism(write_biped(tmp_path))
    q0 = mech.q_reference
    v0 = mech.velocity_from_motors(q0, [1.0, -2.0, 0.5, 1.5])
    v0[:6] += [0.3, 0.1, 1.0, 0.5, -0.4, 0.2]  # a throw: the base's twist (body frame)
    run = simulate_mechanism(mech, q0, v0, duration=1.0, dt=1e-3, integrator="rk4")
    assert run.ok
    assert float(np.nanmax(run.closure_residual)) < 1e-9
    assert float(np.ptp(run.q[:, 7:], axis=0).max()) > 0.5  # (the legs did move, rad)
    data = mech.model.createData()
    com, vcom, hg = [], [], []
    for q, v in zip(run.q, run.v, strict=True):
        com.append(pin.centerOfMass(mech.model, data, q, v).copy())
        vcom.append(data.vcom[0].copy())
        pin.computeCentroidalMomentum(mech.model, data, q, v)
        hg.append(data.hg.angular.copy())
    com, hg, t, vcom0 = np.array(com), np.array(hg), run.t, vcom[0]
    ballistic = com[0] + np.outer(t, vcom0) + np.outer(0.5 * t**2, mech.model.gravity.linear)
    # rk4 at 1 ms on a 1 s throw: measured 1.5e-13 m, 1.4e-13 kg m^2/s, 2.8e-12 J; bounds
    # 100x (the projections onto the loops move q by at most their 1e-12 target)
    assert float(np.abs(com - ballistic).max()) < 1e-11
    assert float(np.abs(hg - hg[0]).max()) < 1e-11 * max(1.0, float(np.abs(hg[0]).max()))
    energy = run.kinetic + run.potential
    assert float(np.ptp(energy)) < 1e-9 * float(np.ptp(run.potential))
