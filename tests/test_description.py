"""The URDF + closure sidecar: generated, committed, loadable by other tools."""

from __future__ import annotations

import importlib.metadata
import json
import shutil
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
import yourdfpy

import hexarot
from hexarot.description import (
    DESCRIPTION_DIR,
    SIDECAR_NAME,
    URDF_NAME,
    sidecar_string,
    urdf_string,
)
from hexarot.model import load_description


def test_committed_description_equals_a_fresh_generation():
    assert (DESCRIPTION_DIR / URDF_NAME).read_text() == urdf_string(), (
        "robot_description/ is stale: run `hexarot description`")
    assert (DESCRIPTION_DIR / SIDECAR_NAME).read_text() == sidecar_string()


def test_committed_files_load_in_pinocchio_with_closures(robot):
    other = hexarot.load(description=DESCRIPTION_DIR)
    assert other.model.nq == 24 and len(other.constraint_models) == 6
    q = robot.configuration(hexarot.NOMINAL_POSE)
    assert np.abs(other.constraint_residual(q)).max() < 1e-12


def test_yourdfpy_and_pinocchio_agree_on_every_link(robot, rng):
    urdf = yourdfpy.URDF.load(str(DESCRIPTION_DIR / URDF_NAME), build_scene_graph=True,
                              load_meshes=False)
    model, data = robot.model, robot.model.createData()
    names = [j for j in urdf.actuated_joint_names]
    assert len(names) == 24
    for _ in range(5):
        values = rng.uniform(-0.8, 0.8, size=24)
        cfg = dict(zip(names, values, strict=True))
        urdf.update_cfg(cfg)
        qp = np.zeros(model.nq)
        for name, val in cfg.items():
            qp[model.idx_qs[model.getJointId(name)]] = val
        pin.framesForwardKinematics(model, data, qp)
        for link in urdf.link_map:
            fid = model.getFrameId(link, pin.FrameType.BODY)
            assert fid < len(model.frames), link
            np.testing.assert_allclose(urdf.get_transform(link, "base"),
                                       data.oMf[fid].homogeneous, atol=1e-12, err_msg=link)


def test_urdf_has_masses_limits_and_visuals():
    urdf = yourdfpy.URDF.load(str(DESCRIPTION_DIR / URDF_NAME), load_meshes=False)
    g = hexarot.DEFAULT_GEOMETRY
    for i in range(1, 7):
        assert urdf.link_map[f"leg{i}_lower"].inertial.mass == pytest.approx(0.243)
        assert urdf.link_map[f"leg{i}_upper"].inertial.mass == pytest.approx(0.383)
        motor = urdf.joint_map[f"motor{i}"]
        assert motor.limit.effort > 0 and motor.limit.velocity > 0
        assert urdf.link_map[f"leg{i}_upper"].visuals
    assert urdf.link_map["platform"].inertial.mass == pytest.approx(g.platform_mass)
    total = sum(link.inertial.mass for link in urdf.link_map.values() if link.inertial)
    assert total == pytest.approx(6.0 + 6 * (0.243 + 0.383))


def test_platform_mass_scales_inertia():
    heavy = hexarot.load(platform_mass=60.0)
    light = hexarot.load()
    jid = heavy.model.getJointId("platform_psi")
    np.testing.assert_allclose(heavy.model.inertias[jid].inertia,
                               10.0 * light.model.inertias[jid].inertia, rtol=1e-12)
    assert heavy.model.inertias[jid].mass == pytest.approx(60.0)


def _copy_description(tmp_path: Path) -> Path:
    for name in (URDF_NAME, SIDECAR_NAME):
        shutil.copy(DESCRIPTION_DIR / name, tmp_path / name)
    return tmp_path


def test_unknown_frame_in_sidecar_is_a_clear_error(tmp_path):
    d = _copy_description(tmp_path)
    side = json.loads((d / SIDECAR_NAME).read_text())
    side["closures"][2]["platform_frame"] = "platform_ball_nine"
    (d / SIDECAR_NAME).write_text(json.dumps(side))
    with pytest.raises(hexarot.DescriptionError, match="platform_ball_nine.*available frames"):
        load_description(d)


def test_unknown_joint_and_bad_json_are_clear_errors(tmp_path):
    d = _copy_description(tmp_path)
    side = json.loads((d / SIDECAR_NAME).read_text())
    side["actuated_joints"][0] = "motor_seven"
    (d / SIDECAR_NAME).write_text(json.dumps(side))
    with pytest.raises(hexarot.DescriptionError, match="motor_seven.*available joints"):
        load_description(d)
    (d / SIDECAR_NAME).write_text("{not json")
    with pytest.raises(hexarot.DescriptionError, match="not valid JSON"):
        load_description(d)
    with pytest.raises(hexarot.DescriptionError, match="no such file"):
        load_description(tmp_path / "missing.urdf")


def _erd_urdf(name: str) -> Path:
    dist = importlib.metadata.distribution("example-robot-data")
    for f in dist.files or []:
        if str(f).endswith(name):
            return Path(dist.locate_file(f))
    raise FileNotFoundError(name)


def test_a_foreign_urdf_is_refused_with_the_reason(tmp_path):
    """A URDF hexarot did not write (example-robot-data's double pendulum) with our sidecar."""
    urdf = _erd_urdf("double_pendulum_description/urdf/double_pendulum.urdf")
    shutil.copy(urdf, tmp_path / "pendulum.urdf")
    shutil.copy(DESCRIPTION_DIR / SIDECAR_NAME, tmp_path / SIDECAR_NAME)
    with pytest.raises(hexarot.DescriptionError, match="24 one-dof joints.*available joints"):
        load_description(tmp_path / "pendulum.urdf")


def test_broken_urdf_is_a_description_error(tmp_path):
    d = _copy_description(tmp_path)
    (d / URDF_NAME).write_text("<robot name='x'><link name='a'/><joint name='j' type='revolute'>"
                               "</robot>")
    with pytest.raises(hexarot.DescriptionError):
        load_description(d)
