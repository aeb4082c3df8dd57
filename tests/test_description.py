"""The URDF + closure sidecar: generated, committed, shipped in the wheel, loadable unchanged
by MuJoCo, Pinocchio, yourdfpy, urdf-parser-py and urchin."""

from __future__ import annotations

import importlib.metadata
import json
import re
import shutil
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
import yourdfpy
from _text_numbers import assert_same_text

import hexarot
import hexarot.description as description
from hexarot.description import (
    DESCRIPTION_PACKAGE,
    MECHANISM_SIDECAR_NAME,
    MUJOCO_COMPILER,
    SIDECAR_NAME,
    URDF_NAME,
    description_path,
    mechanism_sidecar_string,
    sidecar_string,
    urdf_string,
)
from hexarot.model import load_description

REPO = Path(__file__).resolve().parents[1]
#: The committed description (tests run from a checkout; the wheel's copy is the same files).
DESCRIPTION_DIR = REPO / "robot_description"
N_LINKS, N_JOINTS = 37, 36  # base, 5 pose links, platform, 6 x (ball frame + 4 leg links)
#: MuJoCo's bound on the massless links (MUJOCO_COMPILER) adds dm = 1e-9 kg to each of the 23
#: massless links, dI = 1e-12 kg m^2 to the 11 moving ones: 2.3e-8 kg, all at most L = 1.5 m
#: from any joint axis (the machine fits in a 1.5 m ball). Hence MuJoCo's mass matrix of the
#: URDF may differ from Pinocchio's by 23 dm L^2 + 11 dI = 5.2e-8 and its gravity torques by
#: 23 dm g L = 3.4e-7 N m (round-off, ~1e-15, is far below). Measured 1.1e-8 and 8.8e-8.
MUJOCO_MASS_MATRIX_TOL = 5.2e-8
MUJOCO_GRAVITY_TOL = 3.4e-7


def test_committed_description_equals_a_fresh_generation():
    """The same text, numbers to another machine's round-off (tests/_text_numbers.py)."""
    for name, fresh in ((URDF_NAME, urdf_string()), (SIDECAR_NAME, sidecar_string()),
                        (MECHANISM_SIDECAR_NAME, mechanism_sidecar_string())):
        assert_same_text((DESCRIPTION_DIR / name).read_text(), fresh,
                         f"robot_description/{name} is stale: run `hexarot description`")


def test_description_path_gives_the_shipped_files():
    """From a checkout or an editable install, description_path() is the repository's
    robot_description/ (a wheel has its copy inside the package; checked by building one)."""
    path = description_path()
    assert path == DESCRIPTION_DIR
    for name, fresh in ((URDF_NAME, urdf_string()), (SIDECAR_NAME, sidecar_string())):
        assert_same_text((path / name).read_text(), fresh, name)
    assert hexarot.load(description=path).model.nq == 24


def test_the_default_design_loads_from_the_shipped_files_and_any_other_is_generated(
        monkeypatch):
    """load() reads the shipped files for the default design (equal to the generator's text,
    above: the same model, without generating's scipy import); any other design is generated.
    With the generator broken, the default still loads and a 7 kg platform does not."""
    import hexarot.model as model_module

    def broken(*args, **kwargs):
        raise RuntimeError("the generator was called")

    # the shipped text is the generator's to another machine's round-off (_text_numbers.py);
    # with the generator broken, load() still gives the shipped file: a copy, so exactly
    assert_same_text(hexarot.load().closed_loop.urdf, urdf_string(), URDF_NAME)
    monkeypatch.setattr(model_module, "urdf_string", broken)
    assert hexarot.load().closed_loop.urdf == (DESCRIPTION_DIR / URDF_NAME).read_text()
    with pytest.raises(RuntimeError, match="generator was called"):
        hexarot.load(platform_mass=7.0)
    # without the shipped files (a broken install), the default design is generated
    monkeypatch.setattr(description, "__file__", "/nonexistent/hexarot/description.py")
    with pytest.raises(RuntimeError, match="generator was called"):
        hexarot.load()


def test_description_path_names_where_it_looked(tmp_path, monkeypatch):
    fake = tmp_path / "site-packages" / "hexarot" / "description.py"
    monkeypatch.setattr(description, "__file__", str(fake))
    with pytest.raises(hexarot.DescriptionError, match=r"hexarot\.urdf.*robot_description"):
        description_path()
    (fake.parent / "robot_description").mkdir(parents=True)
    for name in (URDF_NAME, SIDECAR_NAME):
        shutil.copy(DESCRIPTION_DIR / name, fake.parent / "robot_description" / name)
    assert description_path() == fake.parent / "robot_description"  # the wheel's layout


def test_pyproject_ships_the_description_and_every_package():
    """The wheel gets robot_description/ as package data of hexarot.robot_description, and the
    explicit package list (discovery cannot see the mapped folder) misses no package."""
    tomllib = pytest.importorskip("tomllib")
    cfg = tomllib.loads((REPO / "pyproject.toml").read_text())["tool"]["setuptools"]
    packages = set(cfg["packages"])
    on_disk = {".".join(p.parent.relative_to(REPO).parts)
               for p in (REPO / "hexarot").rglob("__init__.py")}
    assert on_disk <= packages, f"add {sorted(on_disk - packages)} to [tool.setuptools] packages"
    assert DESCRIPTION_PACKAGE in packages
    assert cfg["package-dir"][DESCRIPTION_PACKAGE] == "robot_description"
    root = REPO / "robot_description"
    # each folder of it is a listed (data-only) package: else setuptools warns at install
    folders = {".".join((DESCRIPTION_PACKAGE, *d.relative_to(root).parts))
               for d in root.rglob("*") if d.is_dir()}
    assert folders <= packages, f"add {sorted(folders - packages)} to [tool.setuptools] packages"
    # every committed description file is matched by a package-data pattern of its folder's
    # package (so it ships)
    missing = []
    for f in (f for f in root.rglob("*") if f.is_file()):
        package = ".".join((DESCRIPTION_PACKAGE, *f.parent.relative_to(root).parts))
        if not any(f.match(pat) for pat in cfg["package-data"].get(package, ())):
            missing.append(str(f.relative_to(root)))
    assert not missing, f"not shipped in the wheel (add to package-data): {missing}"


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
    """A URDF hexarot did not write (example-robot-data's double pendulum) with our sidecar:
    the generic core's load-time check names the first closure frame it lacks, and lists the
    frames it has."""
    urdf = _erd_urdf("double_pendulum_description/urdf/double_pendulum.urdf")
    shutil.copy(urdf, tmp_path / "pendulum.urdf")
    shutil.copy(DESCRIPTION_DIR / SIDECAR_NAME, tmp_path / SIDECAR_NAME)
    with pytest.raises(hexarot.DescriptionError, match="closure 'ball1' names frame 'leg1_ball'.*"
                       "available frames are .*'link1'"):
        load_description(tmp_path / "pendulum.urdf")


def test_broken_urdf_is_a_description_error(tmp_path):
    d = _copy_description(tmp_path)
    (d / URDF_NAME).write_text("<robot name='x'><link name='a'/><joint name='j' type='revolute'>"
                               "</robot>")
    with pytest.raises(hexarot.DescriptionError):
        load_description(d)


# ---- other tools load the URDF unchanged ---------------------------------------------------
def _without_mujoco_extension(text: str) -> str:
    out, n = re.subn(r"\s*<mujoco>.*?</mujoco>", "", text, flags=re.DOTALL)
    assert n == 1
    return out


def test_pinocchio_ignores_the_mujoco_extension():
    """The regression fence: Pinocchio's model of the URDF is, bit for bit, that of the URDF
    without MuJoCo's element (so no dynamics, and no paper figure, can move)."""
    text = urdf_string()
    a, b = pin.buildModelFromXML(text), pin.buildModelFromXML(_without_mujoco_extension(text))
    assert (a.nq, a.njoints, a.nframes) == (b.nq, b.njoints, b.nframes)
    assert list(a.names) == list(b.names)
    for j in range(a.njoints):
        assert a.inertias[j] == b.inertias[j], a.names[j]
        assert a.jointPlacements[j] == b.jointPlacements[j], a.names[j]
    for fa, fb in zip(a.frames, b.frames, strict=True):
        assert fa.name == fb.name and fa.placement == fb.placement
    for field in ("lowerPositionLimit", "upperPositionLimit", "effortLimit", "velocityLimit"):
        np.testing.assert_array_equal(getattr(a, field), getattr(b, field))


def test_mujoco_loads_the_urdf_unchanged_with_pinocchios_dynamics(rng):
    """MuJoCo's own URDF import of the committed file: it loads, and its mass matrix and gravity
    torques are Pinocchio's within the bound masses (MUJOCO_*_TOL above)."""
    mujoco = pytest.importorskip("mujoco")
    m = mujoco.MjModel.from_xml_path(str(DESCRIPTION_DIR / URDF_NAME))
    model = pin.buildModelFromUrdf(str(DESCRIPTION_DIR / URDF_NAME))
    data = model.createData()
    assert m.nq == m.nv == 24
    assert m.body_mass.sum() == pytest.approx(pin.computeTotalMass(model), abs=2.3e-8 + 1e-12)
    assert m.body_mass[1:].min() >= float(MUJOCO_COMPILER["boundmass"])
    dofs = [model.idx_vs[model.getJointId(m.joint(j).name)] for j in range(m.njnt)]
    d = mujoco.MjData(m)
    for _ in range(5):
        q = rng.uniform(-0.8, 0.8, size=24)
        d.qpos[:] = q
        d.qvel[:] = 0.0
        mujoco.mj_forward(m, d)
        q_pin = np.zeros(model.nq)
        q_pin[dofs] = q
        mass = np.zeros((24, 24))
        mujoco.mj_fullM(m, d, mass)
        ref = pin.crba(model, data, q_pin)
        ref = np.triu(ref) + np.triu(ref, 1).T
        np.testing.assert_allclose(mass, ref[np.ix_(dofs, dofs)], rtol=0,
                                   atol=MUJOCO_MASS_MATRIX_TOL)
        gravity = pin.computeGeneralizedGravity(model, data, q_pin)
        np.testing.assert_allclose(d.qfrc_bias, gravity[dofs], rtol=0, atol=MUJOCO_GRAVITY_TOL)


def test_yourdfpy_loads_the_shipped_urdf():
    urdf = yourdfpy.URDF.load(str(description_path() / URDF_NAME), load_meshes=False)
    assert urdf.validate()
    assert (len(urdf.link_map), len(urdf.joint_map)) == (N_LINKS, N_JOINTS)
    assert len(urdf.actuated_joint_names) == 24


def test_urdf_parser_py_loads_it_and_reports_only_the_extension(monkeypatch):
    """urdf-parser-py reads every link and joint; the MuJoCo element is its only complaint
    (it reports unknown tags through xml_reflection.core.on_error, to stderr by default)."""
    pytest.importorskip("urdf_parser_py")
    import urdf_parser_py.xml_reflection.core as xml_core
    from urdf_parser_py.urdf import URDF

    complaints: list[str] = []
    monkeypatch.setattr(xml_core, "on_error", complaints.append)
    robot = URDF.from_xml_string((DESCRIPTION_DIR / URDF_NAME).read_text())
    assert len(complaints) == 1 and 'Unknown tag "mujoco"' in complaints[0], complaints
    assert (len(robot.links), len(robot.joints)) == (N_LINKS, N_JOINTS)
    mass = sum(link.inertial.mass for link in robot.links if link.inertial is not None)
    # the same 13 positive masses (the same parsed doubles) summed in two orders: each sum is
    # within (13 - 1) u = 1.3e-15 relative of the exact one (u = eps / 2), so they agree to
    # 2.7e-15 (measured 3.6e-16); a wrong mass is off by > 1e-3
    assert mass == pytest.approx(pin.computeTotalMass(
        pin.buildModelFromUrdf(str(DESCRIPTION_DIR / URDF_NAME))), rel=2.7e-15, abs=0)
    motors = [j for j in robot.joints if j.name.startswith("motor")]
    assert [j.limit.effort for j in motors] == [description.MOTOR_EFFORT] * 6


def test_urchin_loads_it_with_pinocchios_kinematics(robot, rng):
    urchin = pytest.importorskip("urchin")
    urdf = urchin.URDF.load(str(DESCRIPTION_DIR / URDF_NAME), lazy_load_meshes=True)
    assert (len(urdf.links), len(urdf.joints)) == (N_LINKS, N_JOINTS)
    model, data = robot.model, robot.model.createData()
    q = rng.uniform(-0.8, 0.8, size=24)
    cfg = {model.names[j]: q[model.idx_qs[j]] for j in range(1, model.njoints)}
    fk = urdf.link_fk(cfg=cfg)
    pin.framesForwardKinematics(model, data, q)
    for link, pose in fk.items():
        fid = model.getFrameId(link.name, pin.FrameType.BODY)
        # both compose the same URDF transforms in double precision: round-off only
        np.testing.assert_allclose(pose, data.oMf[fid].homogeneous, atol=1e-12,
                                   err_msg=link.name)
