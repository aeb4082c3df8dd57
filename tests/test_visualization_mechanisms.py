"""The viewer and the HTML animation on any mechanism (issue 18, point 5): the shipped 6-UPS,
Delta and maker 6-RUS, the paper's machine through the generic core, and a four-bar with no
visuals. The animation must put the task frame where the poses say (checked against the poses
themselves, not the viewer's own IK), and the default camera must frame the machine at its
own scale."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from test_visualization import _commands

import hexarot
from hexarot import rus6, rus6_examples
from hexarot.core import load_mechanism, rotation_from_euler
from hexarot.errors import InvalidInputError, UnreachablePoseError
from hexarot.visualization import Viewer, animation_html

sys.path.insert(0, str(Path(__file__).resolve().parent / "core"))
import core_fourbar  # noqa: E402

NAMES = ["maker", "ups6", "delta", "paper", "fourbar"]
#: the generic IK solves the closure and the task error together to closure_tolerance 1e-12
#: (m, rad); the triad is the task frame's placement at that solution: its position is the
#: pose's to ~1e-12; bound 1e-10 (100x). Quaternions: unit entries, the same 1e-12.
TASK_TOL = 1e-10


@pytest.fixture(scope="module")
def machines(tmp_path_factory):
    shipped = hexarot.description_path()
    return {
        "maker": rus6.load(rus6_examples.example_path("maker")),
        "ups6": load_mechanism(shipped / "ups6" / "ups6.json"),
        "delta": load_mechanism(shipped / "delta" / "delta.json"),
        "paper": hexarot.load().mechanism,
        "fourbar": load_mechanism(core_fourbar.write(tmp_path_factory.mktemp("fourbar"))),
    }


def _joint_box(mech):
    data = mech.model.createData()
    pin.forwardKinematics(mech.model, data, mech.q_reference)
    pts = np.array([m.translation for m in data.oMi[1:]])
    return pts.min(axis=0), pts.max(axis=0)


@pytest.mark.parametrize("name", NAMES)
def test_viewer_draws_any_mechanism_framed_at_its_scale(machines, name):
    mech = machines[name]
    v = Viewer(mech, offline=True)
    objects = {c["path"] for c in _commands(v.static_html()) if c["type"] == "set_object"}
    visuals = [p for p in objects if p.startswith("/meshcat/hexarot/visuals/")]
    assert len(visuals) == v.visual_model.ngeoms
    if name != "fourbar":  # (the four-bar's URDF has no visuals)
        assert v.visual_model.ngeoms >= 10
    # it starts at the reference, in Pinocchio's order
    np.testing.assert_array_equal(v.q, mech.q_reference)
    # the camera looks at the machine from a distance of the order of its size
    lo, hi = _joint_box(mech)
    target, eye = v.camera
    size = max(float(np.linalg.norm(hi - lo)), 1e-3)
    assert np.all(target >= lo - size) and np.all(target <= hi + size)
    assert 0.5 * size <= float(np.linalg.norm(eye - target)) <= 5.0 * size


@pytest.mark.parametrize("name", ["maker", "ups6", "delta", "paper"])
def test_animation_puts_the_task_frame_at_the_poses(machines, name):
    mech = machines[name]
    x0 = mech.task_coordinates(mech.q_reference)
    t = np.linspace(0.0, 1.0, 31)  # 30 fps: every sample is a frame
    step = np.zeros(x0.size)
    step[:3] = [0.004, -0.003, 0.002]
    if x0.size == 6:
        step[3:] = [0.02, -0.01, 0.03]
    poses = x0 + np.sin(np.pi * t)[:, None] * step
    html = animation_html(mech, t, poses, fps=30)
    clips = next(c for c in _commands(html) if c["type"] == "set_animation")["animations"]
    triad = next(c for c in clips if c["path"] == "/meshcat/hexarot/platform_frame")["clip"]
    tracks = {tr["name"]: tr["keys"] for tr in triad["tracks"]}
    assert len(tracks[".position"]) == t.size
    got = np.array([k["value"] for k in tracks[".position"]])
    np.testing.assert_allclose(got, poses[:, :3], rtol=0, atol=TASK_TOL)
    if x0.size == 6:
        for k, pose in zip(tracks[".quaternion"], poses, strict=True):
            want = pin.Quaternion(rotation_from_euler(pose[3:])).coeffs()  # x y z w
            q = np.array(k["value"])
            assert min(np.abs(q - want).max(), np.abs(q + want).max()) <= TASK_TOL


def test_display_pose_and_configuration_take_the_mechanisms_own_sizes(machines):
    mech = machines["delta"]  # a position task: three coordinates
    v = Viewer(mech, offline=True)
    x = mech.task_coordinates(mech.q_reference) + [0.01, 0.0, -0.01]
    q = v.display_pose(x)
    np.testing.assert_allclose(mech.task_coordinates(q), x, rtol=0, atol=TASK_TOL)
    with pytest.raises(InvalidInputError, match=r"pose must have shape \(3\)"):
        v.display_pose(np.zeros(6))
    with pytest.raises(InvalidInputError, match=rf"q must have shape \({mech.model.nq}\)"):
        v.display_configuration(np.zeros(24 if mech.model.nq != 24 else 25))
    with pytest.raises(UnreachablePoseError, match="cannot place the task"):
        v.display_pose(mech.task_coordinates(mech.q_reference) + [10.0, 0.0, 0.0])
    with pytest.raises(InvalidInputError, match="a viewer shows a hexarot.core.Mechanism"):
        Viewer("delta", offline=True)
