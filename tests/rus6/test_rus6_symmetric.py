"""A platform of one's own from a few numbers (issue 19, points 3 and 4): rus6.symmetric and
``hexarot rus6 new``; lengths that look like millimetres refused; describe and export read a
rus6 file directly.

References: the shipped maker file (built by the same rule from the source's numbers, compared
number by number), the closed form at the reference (the horns level: readings 0), the
layout's geometry written out here (the horns' directions against their pair's centre), and
MuJoCo loading the export."""

from __future__ import annotations

import json

import mujoco
import numpy as np
import pytest
from _text_numbers import assert_same_text

from hexarot import rus6, rus6_examples
from hexarot.cli import main
from hexarot.errors import DescriptionError

HOBBY = dict(base_radius=0.08, platform_radius=0.055, crank_length=0.025, rod_length=0.15,
             base_pair_deg=40.0, platform_pair_deg=20.0)
#: readings at the level height: the closed form's round-off (rus6 tests' IK_ROUNDOFF)
LEVEL_TOL = 2e-14


def test_the_maker_file_is_this_rule_of_its_numbers():
    m = rus6_examples.MAKER
    desc = rus6.symmetric(m["base_radius"], m["top_radius"], m["crank"], m["rod"],
                          m["base_pair_deg"], m["top_pair_deg"], horn="inward",
                          limits_deg=m["limit_deg"], height=m["height"],
                          platform_disc_radius=0.05, name="maker")
    assert_same_text(rus6_examples.example_path("maker").read_text(), rus6.dumps(desc),
                     "maker.rus6.json against rus6.symmetric")


@pytest.mark.parametrize("horn", ["outward", "inward"])
def test_the_default_height_levels_the_horns_and_the_horns_point_as_asked(horn):
    desc = rus6.symmetric(**HOBBY, horn=horn, name="hobby")
    sol = rus6.inverse_kinematics(desc, np.array(desc.reference_pose))
    np.testing.assert_allclose(sol.angles[0], 0.0, rtol=0, atol=LEVEL_TOL)
    # each horn (the motor frame's x at reading 0) normal to its pair's centre radius
    # (polar angles 180, 60, -60 deg), towards or away from the pair's centre
    for k, leg in enumerate(desc.legs):
        c = np.radians((180.0, 60.0, -60.0)[k // 2])
        centre = HOBBY["base_radius"] * np.array([np.cos(c), np.sin(c), 0.0])
        shaft, horn_dir = leg.motor_matrix[:3, 3], leg.motor_matrix[:3, 0]
        towards = float(horn_dir @ (centre - shaft))
        assert (towards > 0) == (horn == "inward"), k
        assert abs(float(horn_dir @ centre)) < 1e-16  # (cos 90 deg: 6e-17 x 0.08 m)
    assert desc.legs[0].limits == pytest.approx((-np.radians(80), np.radians(80)))


def test_a_height_the_rods_cannot_reach_is_refused_naming_the_leg():
    # 0.3 m: twice the rod's 0.15 m, out of reach of every leg
    with pytest.raises(DescriptionError, match=r"leg 1 .*cannot assemble at the reference "
                                               r"pose .*reach ratio"):
        rus6.symmetric(**HOBBY, height=0.3)


def test_millimetres_are_refused(tmp_path):
    with pytest.raises(DescriptionError, match=r"base_radius = 80 looks like mm: write metres"):
        rus6.symmetric(80, 55, 25, 150, 40, 20)
    d = json.loads(rus6.dumps(rus6.symmetric(**HOBBY)))
    d["rod_length"] = 150.0
    with pytest.raises(DescriptionError, match=r"rod_length is 150: looks like mm"):
        rus6.description_from_dict(d)
    assert main(["rus6", "new", str(tmp_path / "mm.rus6.json"), "--base-radius", "80",
                 "--platform-radius", "55", "--crank", "25", "--rod", "150",
                 "--base-pair-deg", "40", "--platform-pair-deg", "20"]) == 2


def test_rus6_new_then_describe_and_export(tmp_path, capsys):
    path = tmp_path / "hobby.rus6.json"
    assert main(["rus6", "new", str(path), "--base-radius", "0.08", "--platform-radius",
                 "0.055", "--crank", "0.025", "--rod", "0.15", "--base-pair-deg", "40",
                 "--platform-pair-deg", "20", "--horn", "outward"]) == 0
    desc = rus6.read(path)
    assert desc.name == "hobby" and desc == rus6.symmetric(**HOBBY, horn="outward",
                                                           name="hobby")
    assert main(["describe", str(path)]) == 0
    assert "mechanism hobby" in capsys.readouterr().out
    assert main(["export", "mjcf", str(tmp_path / "hobby.xml"), "--machine", str(path)]) == 0
    m = mujoco.MjModel.from_xml_path(str(tmp_path / "hobby.xml"))
    assert m.nu == 6 and m.neq == 6


def test_the_visuals_are_drawn_at_the_machines_scale():
    """The horns of a 25 mm-horn build are not hidden by visuals sized for the paper's 0.31 m
    cranks: every visual of a leg is smaller than its crank (the motor drum's radius 0.035 m
    on the paper's machine, 0.035 x (0.175 / 0.84) = 7.3 mm here), read from the URDF."""
    import xml.etree.ElementTree as ET

    for desc, crank in ((rus6.symmetric(**HOBBY), HOBBY["crank_length"]),
                        (rus6.paper_description(), None)):
        root = ET.fromstring(rus6.urdf_string(desc))
        crank = crank or desc.crank_length[0]
        link = next(el for el in root.iter("link") if el.get("name") == "leg1_crank")
        radii = [float(g.get("radius")) for g in link.iter("cylinder")]
        assert max(radii) < crank and radii[0] < 0.2 * crank  # (the bar: 3.25 mm here)
        ball = next(el for el in root.iter("link") if el.get("name") == "leg1_ball")
        assert float(next(ball.iter("sphere")).get("radius")) < 0.2 * crank
    paper = ET.fromstring(rus6.urdf_string(rus6.paper_description()))
    drum = [el for el in paper.iter("link") if el.get("name") == "leg1_crank"][0]
    assert [float(c.get("radius")) for c in drum.iter("cylinder")][1] == pytest.approx(0.035)


def _held(path, seconds=1.0):
    """How far MuJoCo's platform moves (m) from its keyframe in ``seconds``, each servo (if
    any) commanded to its keyframe angle, the torque motors at 0."""
    m = mujoco.MjModel.from_xml_path(str(path))
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, 0)
    mujoco.mj_forward(m, d)
    start = d.body("platform").xpos.copy()
    for k in range(1, 7):
        i = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, f"motor{k}_servo")
        if i >= 0:
            d.ctrl[i] = d.qpos[m.joint(f"motor{k}").qposadr[0]]
    for _ in range(int(seconds / m.opt.timestep)):
        mujoco.mj_step(m, d)
    return float(np.linalg.norm(d.body("platform").xpos - start))


def test_the_export_with_servo_actuators_holds_a_pose(tmp_path):
    """Position (servo) actuators beside the torque motors hold the platform where it was
    put: the sag of kp = 2 N m/rad under the 0.12 kg platform's weight, ~ m g l / (6 kp)
    over the crank, measured 0.1 mm (bound 0.5 mm); without them it falls (10 mm in 1 s)."""
    path = tmp_path / "hobby.rus6.json"
    rus6.write(rus6.symmetric(**HOBBY, name="hobby"), path)
    assert main(["export", "mjcf", str(tmp_path / "servo.xml"), "--machine", str(path),
                 "--servo-kp", "2", "--servo-kv", "0.05", "--joint-limits"]) == 0
    assert main(["export", "mjcf", str(tmp_path / "plain.xml"), "--machine", str(path)]) == 0
    m = mujoco.MjModel.from_xml_path(str(tmp_path / "servo.xml"))
    assert m.nu == 12 and m.actuator("motor1_servo").gainprm[0] == 2.0
    assert bool(m.jnt_limited[m.joint("motor1").id])  # --joint-limits
    np.testing.assert_allclose(m.actuator("motor1_servo").ctrlrange, np.radians([-80, 80]))
    assert _held(tmp_path / "servo.xml") < 5e-4
    assert _held(tmp_path / "plain.xml") > 5e-3


def test_the_servo_limits_reach_the_urdf_the_mjcf_and_the_file(tmp_path):
    """motor_torque / motor_speed: written only when not the paper's, read back, the URDF's
    effort and velocity, the MJCF torque motors' ctrlrange (what a simulator clips to)."""
    import json

    import mujoco

    from hexarot.formats import write_mjcf

    desc = rus6.symmetric(0.07, 0.05, 0.025, 0.15, 60.0, 20.0, servo_torque=1.2,
                          servo_speed=5.5, name="hobby")
    path = rus6.write(desc, tmp_path / "hobby.rus6.json")
    d = json.loads(path.read_text())
    assert (d["motor_torque"], d["motor_speed"]) == (1.2, 5.5)
    assert rus6.read(path) == desc
    mech = rus6.load(path)
    act = list(mech.actuated_v)
    np.testing.assert_array_equal(mech.model.effortLimit[act], [1.2] * 6)
    np.testing.assert_array_equal(mech.model.velocityLimit[act], [5.5] * 6)
    m = mujoco.MjModel.from_xml_path(str(write_mjcf(mech, tmp_path / "hobby.xml")))
    np.testing.assert_array_equal(m.actuator_ctrlrange, [[-1.2, 1.2]] * 6)
    paper = json.loads(rus6.dumps(rus6.paper_description()))
    assert "motor_torque" not in paper and "motor_speed" not in paper
    with pytest.raises(rus6.DescriptionError, match="motor_torque must be a positive number "
                       "of N m, got -1"):
        rus6.description_from_dict({**d, "motor_torque": -1})


def test_a_pair_wider_than_the_pairs_spacing_is_refused(tmp_path, capsys):
    """The three pairs' centres are 120 deg apart: a pair of 120 deg or more puts a leg on or
    past the next pair's."""
    for base, top in ((120.0, 20.0), (130.0, 20.0), (60.0, 121.0)):
        with pytest.raises(rus6.DescriptionError, match=r"in \(0, 120\) deg"):
            rus6.symmetric(0.07, 0.05, 0.025, 0.15, base, top)
    assert main(["rus6", "new", str(tmp_path / "p.rus6.json"), "--base-radius", "0.07",
                 "--platform-radius", "0.05", "--crank", "0.025", "--rod", "0.15",
                 "--base-pair-deg", "130", "--platform-pair-deg", "20"]) == 2
    assert "base_pair_deg (--base-pair-deg) is the angle between" in capsys.readouterr().err
    assert not (tmp_path / "p.rus6.json").exists()


def test_workspace_on_another_machine_file_names_its_format(tmp_path, capsys):
    import hexarot

    xml = hexarot.description_path() / "delta" / "delta.xml"
    assert main(["workspace", str(xml), "--out", str(tmp_path / "w")]) == 2
    assert "is a MuJoCo MJCF with <connect> loop closures (mjcf), not a hexarot-rus6/1 " \
           "file" in capsys.readouterr().err
