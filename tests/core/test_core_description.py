"""The hexarot-mechanism/2 sidecar: reading, writing, the v1 reader, and every load check
as a typed error naming the culprit."""

from __future__ import annotations

import json
from pathlib import Path

import core_fourbar as fourbar
import numpy as np
import pinocchio as pin
import pytest
from _text_numbers import assert_same_text

import hexarot
import hexarot.core as core
from hexarot.description import mechanism_sidecar_string

REPO = Path(__file__).resolve().parents[2]


def _load(tmp_path, urdf: str | None = None, **changes):
    path = fourbar.write(tmp_path, **changes)
    if urdf is not None:
        (tmp_path / "fourbar.urdf").write_text(urdf)
    return core.load_mechanism(path)


def test_write_then_read_is_the_identity(tmp_path):
    desc = core.read_description(fourbar.write(tmp_path))
    out = tmp_path / "sub" / "copy.json"
    out.parent.mkdir()
    core.write_description(desc, out)
    text = json.loads(out.read_text())
    assert text["urdf"] == "../fourbar.urdf" and text["format"] == core.FORMAT
    again = core.read_description(out)
    assert again == desc  # exact: the floats are written with repr and read back
    # the dict form is the sidecar (defaults of optional fields dropped)
    assert core.description_to_dict(desc, tmp_path) == fourbar.sidecar()


def test_a_directory_with_one_sidecar_loads_and_with_several_is_refused(tmp_path):
    fourbar.write(tmp_path)
    (tmp_path / "notes.json").write_text('{"not": "a sidecar"}')
    assert core.load_mechanism(tmp_path).mobility == 1
    with pytest.raises(hexarot.DescriptionError, match=r"several sidecars.*hexarot_closures"):
        core.read_description(REPO / "robot_description")
    with pytest.raises(hexarot.DescriptionError, match="holds no mechanism sidecar"):
        core.read_description(tmp_path / "..")


def test_the_committed_v2_sidecar_is_the_generator():
    # the same text, numbers to another machine's round-off (tests/_text_numbers.py)
    committed = (REPO / "robot_description" / "hexarot_mechanism.json").read_text()
    assert_same_text(committed, mechanism_sidecar_string(), "run `hexarot description`")
    desc = core.read_description(REPO / "robot_description" / "hexarot_mechanism.json")
    assert [c.frame_a for c in desc.closures] == [f"leg{i}_ball" for i in range(1, 7)]
    assert desc.task == core.Task("platform", "pose", joints=(
        "platform_x", "platform_y", "platform_z", "platform_theta", "platform_phi",
        "platform_psi"))


def test_the_v1_sidecar_maps_onto_the_v2_fields():
    desc = core.read_description(REPO / "robot_description" / "hexarot_closures.json")
    assert desc.format == core.FORMAT_V1
    assert desc.closures[0] == core.Closure("ball1", "point_3d", "leg1_ball", "platform_ball1")
    assert desc.actuated_joints == tuple(f"motor{i}" for i in range(1, 7))
    assert not desc.locked_joints and not desc.reference_configuration


@pytest.mark.parametrize(("changes", "match"), [
    ({"format": "hexarot-mechanism/9"}, r"format 'hexarot-mechanism/9'.*valid formats"),
    ({"task": {"frame": "coupler_point", "coordinates": "euler"}},
     r"unknown coordinates 'euler'.*\['pose', 'position'\]"),
    ({"closures": [{"name": "c", "type": "ball", "frame_a": "a", "frame_b": "b"}]},
     r"closure #0 \('c'\).*unknown type 'ball'.*\['frame_6d', 'point_3d'\]"),
    ({"closures": [{"name": "c", "type": "point_3d", "frame_a": "coupler_end"}]},
     r"closure #0 \('c'\).*lacks the field 'frame_b'"),
    ({"actuated_joints": "crank_joint"}, r"'actuated_joints' must be a list"),
    ({"locked_joints": {"antenna_joint": "up"}}, r"locked_joints\['antenna_joint'\].*finite"),
    ({"actuated_joints": ["crank_joint", "antenna_joint"]}, r"\['antenna_joint'\].*both"),
    ({"motors": ["crank_joint"]}, r"unknown fields \['motors'\].*valid fields"),
])
def test_malformed_sidecars_name_the_field(tmp_path, changes, match):
    with pytest.raises(hexarot.DescriptionError, match=match):
        _load(tmp_path, **changes)


def test_missing_names_are_named_with_close_matches(tmp_path):
    bad = [{"name": "c", "type": "point_3d", "frame_a": "coupler_edn", "frame_b": "rocker_end"}]
    with pytest.raises(hexarot.DescriptionError,
                       match=r"closure 'c' names frame 'coupler_edn'.*did you mean \['coupler_end"):
        _load(tmp_path, closures=bad)
    with pytest.raises(hexarot.DescriptionError,
                       match=r"actuated_joints names joint 'crank'.*did you mean \['crank_joint"):
        _load(tmp_path, actuated_joints=["crank"])
    with pytest.raises(hexarot.DescriptionError, match=r"locked_joints names joint 'antena'"):
        _load(tmp_path, locked_joints={"antena": 0.0})
    with pytest.raises(hexarot.DescriptionError, match=r"the task names frame 'tip'"):
        _load(tmp_path, task={"frame": "tip", "coordinates": "position"})
    with pytest.raises(hexarot.DescriptionError, match="no such file"):
        core.load_mechanism(tmp_path / "nothing.json")


def test_a_closure_on_one_rigid_body_is_refused(tmp_path):
    one = [{"name": "c", "type": "point_3d", "frame_a": "coupler_end",
            "frame_b": "coupler_point"}]
    with pytest.raises(hexarot.DescriptionError, match=r"closure 'c'.*same rigid body.*"
                       r"coupler_joint"):
        _load(tmp_path, closures=one)
    # the antenna is welded to the coupler by locking its joint
    welded = [{"name": "w", "type": "point_3d", "frame_a": "antenna_tip",
               "frame_b": "coupler_end"}]
    with pytest.raises(hexarot.DescriptionError, match=r"closure 'w'.*same rigid body.*locked"):
        _load(tmp_path, closures=welded)


def test_an_actuator_must_be_a_one_dof_joint(tmp_path):
    urdf = fourbar.URDF.replace('name="antenna_joint" type="revolute"',
                                'name="antenna_joint" type="floating"')
    with pytest.raises(hexarot.DescriptionError, match=r"actuated joint 'antenna_joint' is "
                       r"free \(6 dof\).*revolute or prismatic"):
        _load(tmp_path, urdf=urdf, locked_joints={}, actuated_joints=["antenna_joint"])


def test_motors_that_leave_the_task_free_are_named(tmp_path):
    """Driving the antenna (unlocked) leaves the linkage free: the task can move with the
    motors locked, in the plane of the linkage (x and z). Such a mechanism loads (a leg's
    passive chains do too); a task-space computation on it is refused, naming why."""
    mech = _load(tmp_path, locked_joints={}, actuated_joints=["antenna_joint"])
    why = r"\['antenna_joint'\] locked.*'coupler_point' can still move along [^;]*[xz]"
    for call in (lambda: mech.check_task(),
                 lambda: mech.inverse_kinematics(mech.task_coordinates(mech.q_reference)),
                 lambda: mech.task_space_dynamics(mech.q_reference, np.zeros(mech.model.nv))):
        with pytest.raises(hexarot.DescriptionError, match=why):
            call()
    assert "not a task the motors control" in mech.describe()
    # what needs no task still works: the loops close at other motor values
    q = mech.assemble(mech._motors_of(mech.q_reference) + 0.1)
    assert float(np.abs(mech.closure_residual(q)).max()) <= 1e-12


def test_a_task_the_motors_cannot_hold_still_is_named(tmp_path):
    """The crank driving a task frame on the ground: with the task held (it cannot move
    anyway) the crank still turns, so the motor does not control the task."""
    mech = _load(tmp_path, task={"frame": "ground", "coordinates": "position"})
    with pytest.raises(hexarot.DescriptionError,
                       match=r"'ground' held, the actuated joints can still move along "
                             r"\+1 crank_joint"):
        mech.check_task("the test")


def test_an_over_constrained_mechanism_is_refused(tmp_path):
    """A second closure pinning the crank tip to the ground where the reference puts it:
    the reference closes, but nothing can move (rank 3 = nv)."""
    tip = fourbar.A * np.array([np.cos(fourbar.REFERENCE_CRANK), 0,
                                -np.sin(fourbar.REFERENCE_CRANK)])
    urdf = fourbar.URDF.replace(
        "</robot>", f'<link name="pin"/><joint name="pin_fixed" type="fixed"><origin '
        f'xyz="{float(tip[0])!r} 0 {float(tip[2])!r}"/><parent link="ground"/>'
        '<child link="pin"/></joint></robot>')
    closures = fourbar.sidecar()["closures"] + [
        {"name": "pin", "type": "point_3d", "frame_a": "coupler", "frame_b": "pin"}]
    with pytest.raises(hexarot.DescriptionError, match=r"over-constrained.*rank 3"):
        _load(tmp_path, urdf=urdf, closures=closures)


def test_a_reference_that_cannot_close_reports_the_residual(tmp_path):
    """A rocker of 1 m cannot meet a 0.35 m coupler whose crank tip stays within 0.4 m of its
    pivot: no assembly exists; the load says so with the residual reached (>= 0.25 m)."""
    urdf = fourbar.URDF.replace(f'<origin xyz="{fourbar.C} 0 0"/><parent link="rocker"/>',
                                '<origin xyz="1.0 0 0"/><parent link="rocker"/>')
    assert urdf != fourbar.URDF
    with pytest.raises(hexarot.ClosureError, match="reference configuration.*residual "
                       "reached") as info:
        _load(tmp_path, urdf=urdf)
    assert info.value.residual > 0.2


def test_bad_vectors_and_guesses_are_typed_errors(tmp_path):
    mech = _load(tmp_path)
    with pytest.raises(hexarot.InvalidInputError, match="motors must have 1 entries"):
        mech.assemble([0.1, 0.2])
    with pytest.raises(hexarot.InvalidInputError, match="guess must have 3 entries"):
        mech.assemble([0.1], guess=np.zeros(4))
    with pytest.raises(hexarot.InvalidInputError, match="non-finite"):
        mech.forward_kinematics([np.inf])
    with pytest.raises(hexarot.InvalidInputError, match=r"task \(position coordinates\)"):
        mech.inverse_kinematics([0.1, 0.2])
    # a coupler point 1 m away is out of reach: IK says so, with the residual
    with pytest.raises(hexarot.ClosureError, match="inverse_kinematics.*residual reached"):
        mech.inverse_kinematics([1.0, 0.0, 0.0])


def test_a_link_named_like_its_joint_is_found_as_the_body(tmp_path):
    """URDF joint 'coupler_point' with child link 'coupler_point': Pinocchio has two frames of
    that name (FIXED_JOINT and BODY, the same placement here), and getFrameId without a type
    raises 'Several frames match'; the task frame is the body's."""
    urdf = fourbar.URDF.replace('joint name="coupler_point_fixed"', 'joint name="coupler_point"')
    mech = _load(tmp_path, urdf=urdf)
    frames = [f for f in mech.model.frames if f.name == "coupler_point"]
    assert len(frames) == 2
    assert mech.model.frames[mech.task_frame_id].type == pin.FrameType.BODY
    _, _, point = fourbar.closed_form(fourbar.REFERENCE_CRANK)
    np.testing.assert_allclose(mech.task_coordinates(mech.q_reference), point, atol=1e-12)
