"""Spherical joints as one quaternion joint (issue 20, point 6): a one-dof placeholder joint
of the URDF listed in ``spherical_joints`` is built as Pinocchio's JointModelSpherical.

Reference: the same RSSR linkage written with its ball as three revolutes through massless
links (core_fourbar.RSSR_URDF, an independent parameterisation of the same mechanics): the
rocker's angle at each crank angle, and the crank's and rocker's accelerations from rest under
a motor torque, must be the same."""

from __future__ import annotations

import json

import numpy as np
import pytest
from core_fourbar import RSSR_A, RSSR_URDF, write_rssr

from hexarot import core
from hexarot.errors import DescriptionError

#: both assemblies close to 1e-12 on a 0.1-0.3 m linkage: the rocker's angle agrees to the
#: residual over the lever (~1e-11); bound 1e-9
KIN_TOL = 1e-9
#: two dense constrained solves of the same mechanics at mu = 1e-10 (forward_dynamics'
#: proximal setting): measured 1e-12 relative; bound 1e-8
FD_TOL = 1e-8


def _one_joint_ball() -> str:
    start = RSSR_URDF.index('<joint name="ball_rx"')
    end = RSSR_URDF.index('<joint name="rod_end_fixed"')
    ball = (f'<joint name="ball" type="revolute"><origin xyz="{RSSR_A} 0 0"/>'
            '<parent link="crank"/><child link="rod"/><axis xyz="1 0 0"/>'
            '<limit lower="-10" upper="10" effort="1" velocity="1"/></joint>\n  ')
    return RSSR_URDF[:start].replace('<link name="ball_x"/><link name="ball_y"/>', "") + \
        ball + RSSR_URDF[end:]


@pytest.fixture()
def pair(tmp_path):
    (tmp_path / "rev").mkdir()
    (tmp_path / "sph").mkdir()
    three = core.load_mechanism(write_rssr(tmp_path / "rev"))
    side = json.loads((tmp_path / "rev" / "rssr.json").read_text())
    (tmp_path / "sph" / "rssr.urdf").write_text(_one_joint_ball())
    side["spherical_joints"] = ["ball"]
    side["reference_configuration"] = {k: v for k, v in side["reference_configuration"].items()
                                       if not k.startswith("ball")}
    (tmp_path / "sph" / "rssr.json").write_text(json.dumps(side))
    return three, core.load_mechanism(tmp_path / "sph" / "rssr.json")


def _joint(mech, q, name):
    return float(q[mech.model.joints[mech.model.getJointId(name)].idx_q])


def test_the_ball_is_one_quaternion_joint(pair):
    three, sph = pair
    j = sph.model.joints[sph.model.getJointId("ball")]
    assert (j.nq, j.nv) == (4, 3) and "ball_rx" not in sph.joint_names
    assert sph.model.nv == three.model.nv and sph.model.nq == three.model.nq + 1
    assert sph.mobility == three.mobility == 2  # the crank and the rod's idle spin
    assert core.description_to_dict(sph.description)["spherical_joints"] == ["ball"]


def test_same_kinematics_and_dynamics_as_three_revolutes(pair, rng):
    three, sph = pair
    for crank in (0.2, 0.5, 0.8):
        q3, qs = three.assemble([crank]), sph.assemble([crank])
        assert _joint(three, q3, "rocker_joint") == pytest.approx(
            _joint(sph, qs, "rocker_joint"), abs=KIN_TOL)
        tau = [rng.uniform(-1, 1)]
        a3 = three.forward_dynamics(q3, np.zeros(three.model.nv), tau)
        a_s = sph.forward_dynamics(qs, np.zeros(sph.model.nv), tau)
        for name in ("crank_joint", "rocker_joint"):
            i3 = three.model.joints[three.model.getJointId(name)].idx_v
            i_s = sph.model.joints[sph.model.getJointId(name)].idx_v
            assert a3[i3] == pytest.approx(a_s[i_s], rel=FD_TOL, abs=FD_TOL)


def test_refusals(tmp_path):
    side = json.loads(write_rssr(tmp_path).read_text())
    (tmp_path / "rssr.urdf").write_text(_one_joint_ball())
    side["reference_configuration"] = {"crank_joint": 0.5, "rocker_joint": 0.3}
    for bad, match in ((["bal"], r"spherical_joints names joint 'bal'.*'ball'"),
                       (["crank_joint"], r"cannot be actuated or locked")):
        side["spherical_joints"] = bad
        (tmp_path / "bad.json").write_text(json.dumps(side))
        with pytest.raises(DescriptionError, match=match):
            core.load_mechanism(tmp_path / "bad.json")
