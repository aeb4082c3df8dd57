"""Several task frames (issue 20, point 4): a biped's two feet as one task, their coordinates
one after the other. References: each frame's placement from a Pinocchio Data of this test's
own, the task Jacobian against a central difference along a motion of the mechanism, and
inverse kinematics back to the motors that made the target."""

from __future__ import annotations

import json

import numpy as np
import pinocchio as pin
import pytest
from test_core_free_flyer import write_biped

from hexarot import core
from hexarot.control.mechanism import TaskSlidingMode
from hexarot.core.description import composite
from hexarot.errors import DescriptionError, InvalidInputError

FEET = [{"frame": "lever_end_l", "coordinates": "position"},
        {"frame": "lever_end_r", "coordinates": "position"}]


@pytest.fixture()
def biped(tmp_path):
    path = write_biped(tmp_path, root="fixed")
    side = json.loads(path.read_text())
    side["task"] = FEET
    path.write_text(json.dumps(side))
    return core.load_mechanism(path)


def test_the_task_is_both_feet_one_after_the_other(biped):
    task = biped.task
    assert [p.frame for p in task.singles] == ["lever_end_l", "lever_end_r"]
    assert task.names == ("lever_end_l.x", "lever_end_l.y", "lever_end_l.z",
                          "lever_end_r.x", "lever_end_r.y", "lever_end_r.z")
    assert core.description_to_dict(biped.description)["task"] == FEET
    q = biped.assemble(biped._motors_of(biped.q_reference) + [0.2, -0.1, 0.3, 0.1])
    data = biped.model.createData()
    pin.framesForwardKinematics(biped.model, data, q)
    expected = np.concatenate([data.oMf[biped.model.getFrameId(f["frame"])].translation
                               for f in FEET])
    np.testing.assert_allclose(biped.task_coordinates(q), expected, rtol=0, atol=1e-15)
    assert "lever_end_l" in biped.describe() and "lever_end_r" in repr(biped)


def test_the_task_jacobian_is_the_derivative_along_a_motion(biped):
    q = biped.assemble(biped._motors_of(biped.q_reference) + [0.2, -0.1, 0.3, 0.1])
    v = biped.velocity_from_motors(q, [0.7, -0.3, 0.5, 0.2])
    h = 1e-6
    fd = (biped.task_coordinates(pin.integrate(biped.model, q, h * v))
          - biped.task_coordinates(pin.integrate(biped.model, q, -h * v))) / (2 * h)
    # central difference: O(h^2 |x'''|) ~ 1e-12, round-off eps |x| / h ~ 1e-10
    np.testing.assert_allclose(biped.task_jacobian(q) @ v, fd, rtol=0, atol=1e-8)


def test_inverse_kinematics_of_both_feet(biped):
    motors = biped._motors_of(biped.q_reference) + [0.15, -0.2, -0.1, 0.25]
    x = biped.task_coordinates(biped.assemble(motors))
    np.testing.assert_allclose(biped.inverse_kinematics(x), motors, rtol=0, atol=1e-9)


def test_what_takes_one_task_frame_says_so(biped):
    with pytest.raises(InvalidInputError, match=r"takes one task frame.*lever_end_l, "
                                                r"lever_end_r"):
        TaskSlidingMode(biped)
    from hexarot.core.fast import ConstrainedDynamics

    q = biped.q_reference
    with pytest.raises(InvalidInputError, match=r"task_affine .* takes one task frame"):
        ConstrainedDynamics(biped).task_affine(q, np.zeros(biped.model.nv))
    with pytest.raises(DescriptionError, match=r"names frames \['a'\] twice"):
        composite([core.Task("a"), core.Task("a")])
