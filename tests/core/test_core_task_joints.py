"""A task read off its joints (``task.joints``: the frame rides on a virtual chain) against
the same task read off the frame's placement, on every shipped machine: two formulations of
the task coordinates, their Jacobian, their bias and the affine task dynamics
``(x, x_dot, x_ddot0, G_x)`` of :class:`ConstrainedDynamics`, at assembled configurations
drawn per test; and the load-time check that refuses joints that are not the frame's."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

import hexarot
from hexarot import rus6, rus6_examples
from hexarot.core import Mechanism, Task, load_mechanism, read_description
from hexarot.core.fast import ConstrainedDynamics
from hexarot.errors import DescriptionError

ROOT = hexarot.description_path()
SIDECARS = {"paper": ROOT / "hexarot_mechanism.json", "ups6": ROOT / "ups6" / "ups6.json",
            "delta": ROOT / "delta" / "delta.json"}
#: the two formulations compute the same numbers along different roundings (the frame's
#: placement through the virtual joints and, for a pose, the Euler-rate terms through E^-1,
#: condition ~1 at these tilts): errors of a few eps relative to each array's largest entry
#: (or to 1 below it). Measured worst 3.8e-16 over 20 states per machine (the paper's
#: x_ddot0); bound 1e-13 (x250).
REL = 1e-13


def _close(a, b) -> None:
    np.testing.assert_allclose(a, b, rtol=0, atol=REL * max(1.0, float(np.abs(b).max())))


def _machines():
    out = {k: load_mechanism(v) for k, v in SIDECARS.items()}
    out["maker"] = rus6.load(rus6_examples.example_path("maker"))
    return out


@pytest.fixture(scope="module", params=["paper", "ups6", "delta", "maker"])
def pair(request):
    """A machine whose task names its joints, and the same machine without them."""
    mech = _machines()[request.param]
    desc = mech.description
    plain = Mechanism(dataclasses.replace(desc, task=Task(desc.task.frame,
                                                          desc.task.coordinates)),
                      urdf_xml=mech.urdf)
    return mech, plain


def _states(mech, rng, n=4):
    for _ in range(n):
        motors = mech.motor_positions(mech.q_reference) + rng.uniform(-0.05, 0.05,
                                                                      mech.n_actuators)
        q = mech.forward_kinematics(motors, return_configuration=True)[1]
        v = mech.velocity_from_motors(q, rng.uniform(-1.0, 1.0, mech.n_actuators))
        yield q, v


def test_every_shipped_machine_reads_its_task_off_its_joints(pair):
    mech, plain = pair
    assert mech.task.joints and mech._task_q is not None
    assert not plain.task.joints and plain._task_q is None


def test_coordinates_jacobian_and_bias_are_the_frames(pair, rng):
    mech, plain = pair
    for q, v in _states(mech, rng):
        _close(mech.task_coordinates(q), plain.task_coordinates(q))
        _close(mech.task_jacobian(q), plain.task_jacobian(q))
        _close(mech.task_bias(q, v), plain.task_bias(q, v))


def test_affine_task_dynamics_are_the_frames(pair, rng):
    mech, plain = pair
    fast, slow = ConstrainedDynamics(mech), ConstrainedDynamics(plain)
    for q, v in _states(mech, rng):
        for a, b in zip(fast.task_affine(q, v), slow.task_affine(q, v), strict=True):
            _close(a, b)


def _sidecar(tmp_path, joints):
    d = json.loads(SIDECARS["paper"].read_text())
    d["task"]["joints"] = joints
    d["urdf"] = str(ROOT / d["urdf"])
    path = tmp_path / "m.json"
    path.write_text(json.dumps(d))
    return path


POSE = ["platform_x", "platform_y", "platform_z", "platform_theta", "platform_phi",
        "platform_psi"]


def test_joints_that_are_not_the_frames_are_refused(tmp_path):
    swapped = POSE[:3] + [POSE[4], POSE[3], POSE[5]]
    with pytest.raises(DescriptionError, match=r"'joints' are not its frame's coordinates: "
                       r"joint 'platform_phi'.*theta"):
        load_mechanism(_sidecar(tmp_path, swapped))
    motor = POSE[:5] + ["motor1"]
    with pytest.raises(DescriptionError, match="joint 'motor1'.*psi"):
        load_mechanism(_sidecar(tmp_path, motor))


def test_bad_joint_lists_are_refused(tmp_path):
    with pytest.raises(DescriptionError, match=r"names 5 joints, one per coordinate"):
        read_description(_sidecar(tmp_path, POSE[:5]))
    with pytest.raises(DescriptionError, match=r"names joint 'platform_zz'.*did you mean "
                       r".*platform_z"):
        load_mechanism(_sidecar(tmp_path, POSE[:2] + ["platform_zz"] + POSE[3:]))
    with pytest.raises(DescriptionError, match=r"repeats \['platform_x'\]"):
        read_description(_sidecar(tmp_path, POSE[:5] + ["platform_x"]))
    d = json.loads(SIDECARS["paper"].read_text())
    d["task"]["join"] = POSE
    d["urdf"] = str(ROOT / d["urdf"])
    (tmp_path / "n.json").write_text(json.dumps(d))
    with pytest.raises(DescriptionError, match=r"unknown fields \['join'\]"):
        read_description(tmp_path / "n.json")


def test_the_paper_facades_mechanism_reads_its_pose_joints():
    mech = hexarot.load().mechanism
    assert mech.task.joints == tuple(POSE)
    q = mech.q_reference
    np.testing.assert_array_equal(mech.task_coordinates(q), q[mech._task_q])
