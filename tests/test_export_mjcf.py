"""The MJCF export: it compiles, closes the loops at hexarot's IK, has Pinocchio's masses, and
falls under gravity like hexarot's own (Pinocchio) simulation.

Tolerance of the passive-motion comparison, from the physics rather than from the outcome:

* MuJoCo's ``connect`` is soft. With impedance ``d = 0.9999`` and time constant
  ``tau = 2 dt = 2e-4 s`` the closure settles at a violation ``r ~ (1 - d) a0 tau^2``, where
  ``a0`` is the relative acceleration the two ball points would have if free (order g, at most
  ~10 g here): ``r <~ 1e-4 * 100 * 4e-8 = 4e-10 m``. The platform pose follows that closure
  error through the closed-chain kinematics, amplified by at most the conditioning of the
  motor-to-pose map (hexarot warns above 1e3): ``<~ 4e-7 m``.
* Both sides integrate with RK4 (Pinocchio at 1 ms, MuJoCo at 0.1 ms); with a motion time
  scale of ~0.1 s the global error is ``~(h / T)^4 ~ 1e-8`` of the ~5 cm drop, ``~5e-10 m``.
* Pinocchio's Baumgarte terms vanish on an exactly closed start.

Hence positions must agree within 1e-6 m and angles within 1e-6 m / 0.2 m (the joint-ring
depth, the platform's lever arm) = 5e-6 rad, after 0.1 s in which the platform falls by
several centimetres. (Measured: ~1e-11 m.)
"""

from __future__ import annotations

import mujoco
import numpy as np
import pinocchio as pin
import pytest

import hexarot
from hexarot.description import POSE_JOINTS
from hexarot.export import PLATFORM_FREE_JOINT, mjcf_string, mujoco_qpos, write_mjcf
from hexarot.geometry import rotation_to_euler

POSITION_TOL = 1e-6  # m, see the module docstring
ANGLE_TOL = 5e-6  # rad
DURATION, H_PIN, DT_MJ = 0.1, 1e-3, 1e-4
POSES = [
    hexarot.NOMINAL_POSE,
    hexarot.NOMINAL_POSE + np.array([0.03, -0.02, 0.02, 0.05, -0.04, 0.1]),
]


@pytest.fixture(scope="module")
def mj_model(robot) -> mujoco.MjModel:
    return mujoco.MjModel.from_xml_string(mjcf_string(robot, timestep=DT_MJ))


@pytest.fixture(scope="module")
def mj_free(robot) -> mujoco.MjModel:
    return mujoco.MjModel.from_xml_string(mjcf_string(robot, platform_joint="free"))


def _platform_pose(m: mujoco.MjModel, d: mujoco.MjData) -> np.ndarray:
    site = d.site("platform")
    return np.concatenate([site.xpos, rotation_to_euler(site.xmat.reshape(3, 3))])


def _ball_gaps(d: mujoco.MjData) -> np.ndarray:
    return np.array(
        [
            np.linalg.norm(d.site(f"leg{i}_ball").xpos - d.site(f"platform_ball{i}").xpos)
            for i in range(1, 7)
        ]
    )


def test_compiles_with_the_mechanism_structure(robot, mj_model):
    m = mj_model
    assert (m.nq, m.nv, m.nu, m.neq) == (24, 24, 6, 6)
    assert all(m.eq_type[i] == mujoco.mjtEq.mjEQ_CONNECT for i in range(m.neq))
    assert {m.joint(i).name for i in range(m.njnt)} == set(robot.model.names[1:])
    motors = {m.joint(int(m.actuator_trnid[i, 0])).name for i in range(m.nu)}
    assert motors == {f"motor{i}" for i in range(1, 7)}
    assert m.actuator_gear[:, 0].tolist() == [1.0] * 6
    np.testing.assert_allclose(m.opt.gravity, [0.0, 0.0, -9.81])
    assert m.opt.timestep == DT_MJ and m.opt.integrator == mujoco.mjtIntegrator.mjINT_RK4


def test_write_mjcf_round_trips(robot, tmp_path):
    path = write_mjcf(robot, tmp_path / "out" / "hexarot.xml")
    m = mujoco.MjModel.from_xml_path(str(path))
    assert m.nq == 24 and m.neq == 6


def test_bad_arguments(robot):
    with pytest.raises(hexarot.InvalidInputError):
        mjcf_string(robot, platform_joint="floating")
    with pytest.raises(hexarot.InvalidInputError):
        mjcf_string(robot, timestep=0.0)
    with pytest.raises(hexarot.InvalidInputError):
        mujoco_qpos(robot, mujoco.MjModel.from_xml_string(mjcf_string(robot)), np.zeros(23))


@pytest.mark.parametrize("pose", POSES)
@pytest.mark.parametrize("variant", ["chain", "free"])
def test_loops_closed_at_hexarot_ik(robot, mj_model, mj_free, pose, variant):
    m = mj_model if variant == "chain" else mj_free
    d = mujoco.MjData(m)
    d.qpos[:] = mujoco_qpos(robot, m, robot.configuration(pose))
    mujoco.mj_forward(m, d)
    eq_rows = d.efc_type == mujoco.mjtConstraint.mjCNSTR_EQUALITY
    assert eq_rows.sum() == 18
    assert np.abs(d.efc_pos[eq_rows]).max() < 1e-9
    assert _ball_gaps(d).max() < 1e-9
    np.testing.assert_allclose(_platform_pose(m, d), pose, atol=1e-12)


def test_follows_geometry_changes(robot):
    other = robot.with_geometry(platform_mass=12.0, upper_link_length=0.55, base_radius=0.07)
    m = mujoco.MjModel.from_xml_string(mjcf_string(other))
    assert m.body_mass.sum() == pytest.approx(pin.computeTotalMass(other.model), rel=1e-14)
    d = mujoco.MjData(m)
    d.qpos[:] = mujoco_qpos(other, m, other.configuration(POSES[0]))
    mujoco.mj_forward(m, d)
    assert _ball_gaps(d).max() < 1e-9


def test_chain_qpos_are_the_paper_coordinates(robot, mj_model):
    q = robot.configuration(POSES[1])
    qpos = mujoco_qpos(robot, mj_model, q)
    np.testing.assert_array_equal([qpos[mj_model.joint(n).qposadr[0]] for n in POSE_JOINTS], q[:6])
    key = mj_model.key("nominal")
    np.testing.assert_allclose(
        key.qpos, mujoco_qpos(robot, mj_model, robot.configuration(POSES[0]))
    )
    free = mujoco.MjModel.from_xml_string(mjcf_string(robot, platform_joint="free"))
    assert free.joint(PLATFORM_FREE_JOINT).type[0] == mujoco.mjtJoint.mjJNT_FREE


def test_masses_and_inertias_equal_pinocchio(robot, mj_model):
    model = robot.model
    m = mj_model
    np.testing.assert_allclose(m.body_mass.sum(), pin.computeTotalMass(model), rtol=1e-14)
    checked = 0
    for j in range(1, model.njoints):
        inertia = model.inertias[j]
        if inertia.mass == 0.0:
            continue  # merged into its child body (massless links: pose chain, crosses)
        body = m.body(int(m.jnt_bodyid[m.joint(model.names[j]).id]))
        assert body.mass[0] == pytest.approx(inertia.mass, rel=1e-14)
        # centre of mass: MuJoCo's body frame is the Pinocchio joint frame
        np.testing.assert_allclose(body.ipos, inertia.lever, atol=1e-14)
        np.testing.assert_allclose(
            np.sort(body.inertia), np.linalg.eigvalsh(inertia.inertia), rtol=1e-10, atol=1e-15
        )
        checked += 1
    assert checked == 13  # 6 cranks, 6 upper links, the platform
    assert np.all(m.geom_contype == 0) and np.all(m.geom_conaffinity == 0)


def test_motor_torque_enters_the_motor_joint(robot, mj_model):
    d = mujoco.MjData(mj_model)
    d.qpos[:] = mujoco_qpos(robot, mj_model, robot.configuration(POSES[0]))
    d.ctrl[:] = np.arange(1.0, 7.0)
    mujoco.mj_forward(mj_model, d)
    for i in range(6):
        dof = mj_model.joint(f"motor{i + 1}").dofadr[0]
        assert d.qfrc_actuator[dof] == pytest.approx(i + 1.0)


# ---- passive motion under gravity --------------------------------------------------------
def _pinocchio_reference(robot, pose: np.ndarray) -> np.ndarray:
    """Platform poses every 1 ms over 0.1 s: constraintDynamics (six 3-D loops) + RK4."""
    model = robot.model
    cms = []
    for c in robot.constraint_models:  # own copies: the session robot's models stay untouched
        cm = pin.RigidConstraintModel(
            c.type,
            model,
            c.joint1_id,
            c.joint1_placement,
            c.joint2_id,
            c.joint2_placement,
            c.reference_frame,
        )
        cm.setBaumgarteCorrectorParameters(pin.BaumgarteCorrectorParameters(2500.0, 100.0))
        cms.append(cm)
    data = model.createData()
    cds = [cm.createData() for cm in cms]
    pin.initConstraintDynamics(model, data, cms, cds)
    prox = pin.ProximalSettings(1e-12, 1e-10, 10)
    tau = np.zeros(model.nv)

    def f(x: np.ndarray) -> np.ndarray:
        a = pin.constraintDynamics(model, data, x[:24], x[24:], tau, cms, cds, prox)
        return np.concatenate([x[24:], a])

    x = np.concatenate([robot.to_pinocchio(robot.configuration(pose)), np.zeros(24)])
    out = [robot.from_pinocchio(x[:24])[:6]]
    h = H_PIN
    for _ in range(int(round(DURATION / h))):
        k1 = f(x)
        k2 = f(x + 0.5 * h * k1)
        k3 = f(x + 0.5 * h * k2)
        k4 = f(x + h * k3)
        x = x + h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        out.append(robot.from_pinocchio(x[:24])[:6])
    return np.array(out)


def _mujoco_passive(robot, m: mujoco.MjModel, pose: np.ndarray) -> tuple[np.ndarray, float]:
    """Platform poses every 1 ms over 0.1 s from rest, zero motor torque; worst ball gap."""
    d = mujoco.MjData(m)
    d.qpos[:] = mujoco_qpos(robot, m, robot.configuration(pose))
    d.ctrl[:] = 0.0
    mujoco.mj_forward(m, d)
    substeps = int(round(H_PIN / m.opt.timestep))
    out, gap = [_platform_pose(m, d)], 0.0
    for _ in range(int(round(DURATION / H_PIN))):
        mujoco.mj_step(m, d, nstep=substeps)
        out.append(_platform_pose(m, d))
        gap = max(gap, _ball_gaps(d).max())
    return np.array(out), gap


def _assert_agree(a: np.ndarray, b: np.ndarray) -> None:
    np.testing.assert_allclose(a[:, :3], b[:, :3], rtol=0, atol=POSITION_TOL)
    np.testing.assert_allclose(a[:, 3:], b[:, 3:], rtol=0, atol=ANGLE_TOL)


@pytest.mark.parametrize("pose", POSES, ids=["nominal", "offset"])
def test_passive_fall_matches_pinocchio_constraint_dynamics(robot, mj_model, pose):
    reference = _pinocchio_reference(robot, pose)
    ours, gap = _mujoco_passive(robot, mj_model, pose)
    drop = reference[0, 2] - reference[-1, 2]
    assert drop > 0.01  # the mechanism really moves: a meaningful comparison
    _assert_agree(ours, reference)
    assert gap < 1e-7  # the soft loops stay closed (estimate above: ~4e-10 m)


def test_passive_fall_matches_hexarot_simulation(robot, mj_model):
    """Against hexarot's own simulator (RK4, 1 ms), if it offers passive simulation."""
    simulation = pytest.importorskip("hexarot.simulation")
    if not hasattr(simulation, "simulate"):
        pytest.skip("hexarot.simulation has no simulate()")
    res = simulation.simulate(
        robot, POSES[0], lambda t, plant: np.zeros(6), DURATION, dt=H_PIN, integrator="rk4"
    )
    ours, _ = _mujoco_passive(robot, mj_model, POSES[0])
    _assert_agree(ours, res.pose)
