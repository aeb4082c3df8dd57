"""The MJCF writer's joint ranges and motor limits against the URDF they come from: the
welded chains of core_fourbar (hinges and slides, six motors, one of them a slide) with
limits and efforts made different for every joint, the MJCF compiled by MuJoCo, the URDF
read here with xml.etree.

Bounds: the writer prints numbers rounded to 15 decimals (error <= 5e-16) and MuJoCo parses
them to the nearest double (<= 1 ulp, 2.2e-16 for values under 2), so a value comes back
within 7.2e-16 of the URDF's; bound 1e-15."""

from __future__ import annotations

import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import mujoco
import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "core"))
import core_fourbar  # noqa: E402

from hexarot.core import load_mechanism  # noqa: E402
from hexarot.formats import mjcf_string  # noqa: E402

TOL = 1e-15


def _limited_weld() -> str:
    """WELD_URDF with joint k's limits [-0.4 - 0.11 k, 0.9 + 0.07 k] (rad or m) and effort
    2 + 0.5 k (N m or N): no two joints alike."""
    root = ET.fromstring(core_fourbar.WELD_URDF)
    for k, joint in enumerate(j for j in root.iter("joint") if j.find("limit") is not None):
        joint.find("limit").attrib.update(lower=repr(-0.4 - 0.11 * k), upper=repr(0.9 + 0.07 * k),
                                          effort=repr(2.0 + 0.5 * k))
    return ET.tostring(root, encoding="unicode")


@pytest.fixture(scope="module")
def weld(tmp_path_factory):
    d = tmp_path_factory.mktemp("limits")
    sidecar = core_fourbar.write_weld(d)
    (d / "weld.urdf").write_text(_limited_weld())
    mech = load_mechanism(sidecar)
    limits = {j.get("name"): (j.get("type"), float(j.find("limit").get("lower")),
                              float(j.find("limit").get("upper")),
                              float(j.find("limit").get("effort")))
              for j in ET.parse(d / "weld.urdf").getroot().iter("joint")
              if j.find("limit") is not None}
    return mech, limits


def _jid(m: mujoco.MjModel, name: str) -> int:
    i = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, name)
    assert i >= 0, name
    return i


def test_joint_ranges_are_the_urdf_limits_in_radians_and_metres(weld):
    mech, limits = weld
    m = mujoco.MjModel.from_xml_string(mjcf_string(mech))
    assert len(limits) == m.njnt == 12
    kinds = {"revolute": mujoco.mjtJoint.mjJNT_HINGE, "prismatic": mujoco.mjtJoint.mjJNT_SLIDE}
    assert {kind for kind, *_ in limits.values()} == set(kinds)  # both units are tried
    for name, (kind, lower, upper, _) in limits.items():
        j = _jid(m, name)
        assert m.jnt_type[j] == kinds[kind]
        np.testing.assert_allclose(m.jnt_range[j], [lower, upper], rtol=0, atol=TOL,
                                   err_msg=name)


def _torque_bounds(m: mujoco.MjModel) -> dict[str, float]:
    """The largest joint torque (force) each motor can give, by joint name: |ctrlrange| x
    gear, and forcerange where MuJoCo limits the force too."""
    out = {}
    for i in range(m.nu):
        assert m.actuator_trntype[i] == mujoco.mjtTrn.mjTRN_JOINT
        assert m.actuator_ctrllimited[i]
        lo, hi = m.actuator_ctrlrange[i]
        assert lo == -hi  # symmetric, as a URDF effort limit is
        gear = float(m.actuator_gear[i, 0])
        bound = hi * abs(gear)
        if m.actuator_forcelimited[i]:
            bound = min(bound, *np.abs(m.actuator_forcerange[i]))
        name = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_JOINT, int(m.actuator_trnid[i, 0]))
        out[name] = float(bound)
    return out


def test_motor_limits_are_the_urdf_efforts(weld):
    mech, limits = weld
    m = mujoco.MjModel.from_xml_string(mjcf_string(mech))
    bounds = _torque_bounds(m)
    assert list(bounds) == [f"a{k}_joint" for k in range(6)]  # the sidecar's motors, in order
    for name, bound in bounds.items():
        assert bound == pytest.approx(limits[name][3], abs=TOL), name
    # torque_limit replaces every effort
    m = mujoco.MjModel.from_xml_string(mjcf_string(mech, torque_limit=3.25))
    assert set(_torque_bounds(m).values()) == {3.25}
