"""Gepetto's robot.yaml conventions as its loader reads them (example-parallel-robots,
loader_tools.completeRobotLoader: a CONTACT_6D constraint for every pair whose type is not
3D, and generateYAML writes '6d' for every pair). hexarot reads a missing ``type`` as 6-D for
every pair and a
name_mot entry as a joint's exact name (Gepetto's current loader), several joints only by an
explicit shell-style pattern. References: the number of rows a
6-D closure has (6 per pair) and the frames' relative rotation after assembly (a 6-D closure
holds it), from a Pinocchio Data of this test's own; the motor sets written out by hand."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from conftest import within

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "core"))
import core_fourbar  # noqa: E402

import hexarot  # noqa: E402
from hexarot.core import Mechanism  # noqa: E402
from hexarot.formats import read_extended_urdf  # noqa: E402

DELTA = Path(hexarot.__file__).resolve().parents[1] / "robot_description" / "delta"
WELD_MOTORS = [f"a{k}_joint" for k in range(6)]


def _weld_yaml(tmp_path: Path) -> tuple[Path, dict]:
    """The welded chains as robot.urdf + robot.yaml, the pair given without a type."""
    side = json.loads(core_fourbar.write_weld(tmp_path).read_text())
    (tmp_path / "robot.urdf").write_text(core_fourbar.WELD_URDF)
    (tmp_path / "robot.yaml").write_text(
        "closed_loop: [['aend', 'pend']]\nname_mot: " + json.dumps(WELD_MOTORS) + "\n")
    return tmp_path / "robot.yaml", side["reference_configuration"]


def test_a_pair_without_type_is_a_6d_closure(tmp_path, rng):
    """Six rows per pair, rank 6 (mobility nv - 6), and after assembly the two frames
    coincide in orientation too: assemble closes to 1e-12 on ~0.5 m chains, so the relative
    rotation is within ~1e-11 of the identity; bound 1e-10."""
    path, ref = _weld_yaml(tmp_path)
    desc = read_extended_urdf(path, task_frame="p5", reference_configuration=ref)
    assert [(c.frame_a, c.frame_b, c.type) for c in desc.closures] == [
        ("aend", "pend", "frame_6d")]
    mech = Mechanism(desc)
    assert mech.n_closure_rows == 6 == mech.closure_residual(mech.q_reference).size
    assert mech.mobility == mech.model.nv - 6 == 6
    data = mech.model.createData()
    fa, fb = mech.model.getFrameId("aend"), mech.model.getFrameId("pend")
    for _ in range(3):
        motors = mech.motor_positions(mech.q_reference) + rng.uniform(-0.1, 0.1, 6)
        q = mech.assemble(motors)
        pin.framesForwardKinematics(mech.model, data, q)
        rel = data.oMf[fb].rotation.T @ data.oMf[fa].rotation
        within(np.abs(rel - np.eye(3)).max(), 1e-10, "6-D closure orientation")
        within(np.abs(data.oMf[fa].translation - data.oMf[fb].translation).max(), 1e-10,
               "6-D closure position")


def test_every_pair_without_type_gets_six_rows(tmp_path):
    side = json.loads((DELTA / "delta.json").read_text())
    pairs = [[c["frame_a"], c["frame_b"]] for c in side["closures"]]
    (tmp_path / "robot.urdf").write_text((DELTA / "delta.urdf").read_text())
    (tmp_path / "robot.yaml").write_text(
        f"closed_loop: {json.dumps(pairs)}\nname_mot: ['motor1', 'motor2', 'motor3']\n")
    desc = read_extended_urdf(tmp_path / "robot.yaml", task_frame="platform")
    assert [c.size for c in desc.closures] == [6] * 6
    assert [[c.frame_a, c.frame_b] for c in desc.closures] == pairs


def _delta_yaml(tmp_path: Path, name_mot: list[str]) -> tuple[Path, dict]:
    side = json.loads((DELTA / "delta.json").read_text())
    pairs = [[c["frame_a"], c["frame_b"]] for c in side["closures"]]
    (tmp_path / "robot.urdf").write_text((DELTA / "delta.urdf").read_text())
    (tmp_path / "robot.yaml").write_text(
        f"closed_loop: {json.dumps(pairs)}\ntype: {json.dumps(['3D'] * 6)}\n"
        f"name_mot: {json.dumps(name_mot)}\n")
    return tmp_path / "robot.yaml", side["reference_configuration"]


def test_a_name_mot_pattern_selects_every_joint_it_matches(tmp_path):
    path, ref = _delta_yaml(tmp_path, ["motor*"])
    desc = read_extended_urdf(path, task_frame="platform", task_coordinates="position",
                              reference_configuration=ref)
    assert desc.actuated_joints == ("motor1", "motor2", "motor3")
    mech = Mechanism(desc)  # three motors drive the delta's three translations
    assert mech.n_actuators == 3 and mech.mobility - mech.idle_motions == 3  # (+ rod spins)


@pytest.mark.parametrize("name_mot, expected", [
    # movable joints only: rod1a_end_fixed and rod1b_end_fixed match 'rod1*' but are fixed
    (["rod1*"], {"rod1a_x", "rod1a_y", "rod1a_z", "rod1b_x", "rod1b_y", "rod1b_z"}),
    (["*_z", "motor2"], {"platform_z", "rod1a_z", "rod1b_z", "rod2a_z", "rod2b_z", "rod3a_z",
                         "rod3b_z", "motor2"}),
    (["motor3", "motor?"], {"motor1", "motor2", "motor3"}),  # an exact name, then a pattern
])
def test_name_mot_patterns_select_the_set_written_by_hand(tmp_path, name_mot, expected):
    path, _ = _delta_yaml(tmp_path, name_mot)
    desc = read_extended_urdf(path, task_frame="platform")
    assert len(desc.actuated_joints) == len(set(desc.actuated_joints))  # each joint once
    assert set(desc.actuated_joints) == expected


def test_a_bare_substring_is_not_a_pattern(tmp_path):
    """'motor' names no joint: refused, not silently every joint containing it (the trap of
    substring matching: 'motor' would also actuate a 'motor_mount_fixed' or 'rotor')."""
    path, _ = _delta_yaml(tmp_path, ["motor"])
    with pytest.raises(hexarot.DescriptionError,
                       match=r"name_mot entry 'motor' is no joint.*'motor_\*'.*motor1"):
        read_extended_urdf(path, task_frame="platform")
    path, _ = _delta_yaml(tmp_path, ["elbow*"])
    with pytest.raises(hexarot.DescriptionError, match=r"'elbow\*' is a pattern that matches "
                                                       r"no joint"):
        read_extended_urdf(path, task_frame="platform")


def test_joint_name_entries_that_are_not_joints_are_skipped_with_a_warning(tmp_path):
    path, ref = _delta_yaml(tmp_path, ["motor1", "motor2", "motor3"])
    path.write_text(path.read_text() + "joint_name: ['knee_spring', 'rod1a_x']\n"
                    "joint_type: ['SPHERICAL', 'FIXED']\n")
    with pytest.warns(UserWarning, match=r"\['knee_spring'\] are not movable joints.*"
                                         r"skipped"):
        desc = read_extended_urdf(path, task_frame="platform")
    assert desc.locked_joints == {"rod1a_x": 0.0}  # the other entry still applies
