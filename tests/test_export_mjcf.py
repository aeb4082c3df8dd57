"""The MJCF export of the paper machine: it is the one MJCF writer (hexarot.formats.mjcf) on
hexarot_mechanism.json, compiles, starts closed (qpos0 is the nominal assembly), closes the
loops at hexarot's IK, has Pinocchio's masses, clamps torque at the motor limit, and moves like
hexarot's own (Pinocchio) simulation, passively and under torque from a nonzero rate.

Tolerances of the motion comparisons (0.1 s, Pinocchio RK4 at 1 ms against MuJoCo RK4 at
0.1 ms with soft ``connect`` closures, impedance 0.9999, time constant 2e-4 s). The
differences are the soft closures' violation, ``~(1 - d) a0 tau^2 ~ 4e-10 m`` for relative
accelerations ``a0`` of order 10 g, carried into the pose, plus the two integrators'
``O(h^4)`` errors. Measured worst over the cases below (2026-12-16, pin 4.1, MuJoCo 4.1):

=================  ==========  ==========  ===========  ===========
case               position m  angle rad   rate m/s     rate rad/s
=================  ==========  ==========  ===========  ===========
passive (2 poses)  3.9e-10     5.1e-10     -            -
driven, rate0      6.6e-11     1.1e-9      5.7e-8       2.3e-6
=================  ==========  ==========  ===========  ===========

Each tolerance is that floor times a margin of 10 (room for other platforms' round-off,
which sits near 1e-15, and for solver-iteration changes, not for a modelling error): a
platform mass off by 1e-5 relative, or a torque by 1e-4, moves the poses by more (checked
by breaking the export on purpose). Over the same 0.1 s the platform falls ~4.6 cm
(passive) or turns by 0.27 rad (driven), so the comparisons are not of a body at rest.
"""

from __future__ import annotations

import mujoco
import numpy as np
import pinocchio as pin
import pytest
from _text_numbers import assert_same_text

import hexarot
from hexarot.description import MECHANISM_SIDECAR_NAME, MOTOR_EFFORT, POSE_JOINTS
from hexarot.export import PLATFORM_FREE_JOINT, mjcf_string, mujoco_qpos, write_mjcf
from hexarot.formats import mjcf
from hexarot.geometry import rotation_to_euler

POSITION_TOL = 4e-9  # m: measured floor 3.9e-10 x 10, see the module docstring
ANGLE_TOL = 1.1e-8  # rad: 1.1e-9 x 10
RATE_TOL = 6e-7  # m/s: 5.7e-8 x 10
ANGULAR_RATE_TOL = 2.3e-5  # rad/s: 2.3e-6 x 10
#: Closure residual of the reset state: the nominal configuration is hexarot's closed-form IK
#: (round-off ~10 eps on ~1 m coordinates, 2e-15 m) written with 15 decimals (5e-16 m per
#: number); measured 1.2e-15 m; 1e-14 m is ~8x that.
RESET_GAP_TOL = 1e-14  # m
#: Closure while MuJoCo holds the nominal pose from reset for 1 s (soft connect, estimate
#: ``(1 - d) g tau^2 = 4e-11 m``): measured 1.3e-10 m; 10x margin.
HOLD_GAP_TOL = 1.3e-9  # m
#: Closure over the 0.1 s passive fall and the driven run: measured 9.1e-10 m; ~10x margin.
MOTION_GAP_TOL = 1e-8  # m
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


def _closure_gap_at_reset(m: mujoco.MjModel) -> tuple[float, mujoco.MjData]:
    d = mujoco.MjData(m)
    d.qpos[:] = np.nan  # mj_resetData must set every qpos
    mujoco.mj_resetData(m, d)
    mujoco.mj_forward(m, d)
    return float(_ball_gaps(d).max()), d


@pytest.mark.parametrize("variant", ["chain", "free"])
def test_reset_state_is_the_closed_nominal_assembly(robot, mj_model, mj_free, variant):
    """qpos0 (mj_resetData, any viewer's start) is the assembled nominal pose; the keyframe
    ``nominal`` is the same state."""
    m = mj_model if variant == "chain" else mj_free
    gap, d = _closure_gap_at_reset(m)
    assert gap < RESET_GAP_TOL
    eq_rows = d.efc_type == mujoco.mjtConstraint.mjCNSTR_EQUALITY
    assert np.abs(d.efc_pos[eq_rows]).max() < RESET_GAP_TOL
    # the platform frame sits at the nominal pose (the same round-off as the gaps)
    np.testing.assert_allclose(_platform_pose(m, d), hexarot.NOMINAL_POSE, rtol=0,
                               atol=RESET_GAP_TOL)
    q_nominal = mujoco_qpos(robot, m, robot.configuration(hexarot.NOMINAL_POSE))
    # the refs (and the free joint's pos and quat) are the same numbers written with 15
    # decimals: <= 5e-16 off, plus <= 1/2 ulp of |q| <= pi (2.2e-16) when read back, 7.2e-16
    # (measured 4.4e-16); MuJoCo's normalisation of the free quaternion moves it <= 1 ulp of 1
    np.testing.assert_allclose(m.qpos0, q_nominal, rtol=0, atol=1e-15)
    # exact: the keyframe is written from the same numbers as the refs and the placement (the
    # same text), read and normalised by MuJoCo alike
    np.testing.assert_array_equal(m.key("nominal").qpos, m.qpos0)


def test_stepping_from_reset_holds_closed(robot, mj_model):
    """From mj_resetData, 1 s of MuJoCo under hexarot's holding torque: the loops stay closed,
    no instability warning, and the platform stays at the nominal pose (hexarot's gravity
    torque holds MuJoCo's model). Bound on the pose: measured drift 1.1e-7 (psi) in 1 s, 1e-5
    is ~100x that yet 4000x below the 4.6 cm a 0.1 s fall covers."""
    m = mj_model
    d = mujoco.MjData(m)
    mujoco.mj_resetData(m, d)
    d.ctrl[:] = robot.inverse_dynamics(hexarot.NOMINAL_POSE, np.zeros(6), np.zeros(6))
    gap = 0.0
    for _ in range(int(round(1.0 / H_PIN))):
        mujoco.mj_step(m, d, nstep=int(round(H_PIN / m.opt.timestep)))
        gap = max(gap, _ball_gaps(d).max())
    assert d.time == pytest.approx(1.0, abs=m.opt.timestep / 2)
    assert d.warning[mujoco.mjtWarning.mjWARN_BADQACC].number == 0
    assert gap < HOLD_GAP_TOL
    np.testing.assert_allclose(_platform_pose(m, d), hexarot.NOMINAL_POSE, rtol=0, atol=1e-5)


def test_geometry_change_still_resets_closed(robot):
    other = robot.with_geometry(platform_mass=12.0, upper_link_length=0.55, base_radius=0.07)
    gap, _ = _closure_gap_at_reset(mujoco.MjModel.from_xml_string(mjcf_string(other)))
    assert gap < RESET_GAP_TOL


def test_ctrlrange_is_the_motor_torque_limit(robot, mj_model):
    """ctrlrange is the URDF's motor effort limit (MOTOR_EFFORT, what Pinocchio reads), or a
    controller's ``torque_limit``; MuJoCo clamps ctrl to it as Controller does."""
    m = mj_model
    effort = robot.model.effortLimit[robot.closed_loop.actuated]
    # exact: a decimal constant written and read back (repr), and MuJoCo's clamp (gear 1)
    np.testing.assert_array_equal(effort, [MOTOR_EFFORT] * 6)
    np.testing.assert_array_equal(m.actuator_ctrlrange, [[-MOTOR_EFFORT, MOTOR_EFFORT]] * 6)
    assert m.actuator_ctrllimited.all()
    d = mujoco.MjData(m)
    mujoco.mj_resetData(m, d)
    d.ctrl[:] = [5 * MOTOR_EFFORT, -5 * MOTOR_EFFORT, 1.0, 2.0, 3.0, 4.0]
    mujoco.mj_forward(m, d)
    dofs = [m.joint(f"motor{i}").dofadr[0] for i in range(1, 7)]
    np.testing.assert_array_equal(d.qfrc_actuator[dofs],
                                  [MOTOR_EFFORT, -MOTOR_EFFORT, 1.0, 2.0, 3.0, 4.0])
    limited = mujoco.MjModel.from_xml_string(mjcf_string(robot, torque_limit=50.0))
    np.testing.assert_array_equal(limited.actuator_ctrlrange, [[-50.0, 50.0]] * 6)
    for bad in (0.0, -1.0, np.inf, np.nan, "strong"):
        with pytest.raises(hexarot.InvalidInputError, match="torque_limit"):
            mjcf_string(robot, torque_limit=bad)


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


@pytest.mark.parametrize("options", [
    {},
    {"platform_joint": "free"},
    {"joint_limits": True, "torque_limit": 50.0, "timestep": 2e-4, "integrator": "implicit"},
], ids=["default", "free", "options"])
def test_the_export_is_the_generic_writer_on_the_sidecar(robot, options):
    """One MJCF writer (issue 18): the paper's export is hexarot.formats.mjcf on
    hexarot_mechanism.json compiled at the nominal pose's IK, its options the writer's
    arguments (platform_joint="free" is free_body="platform"): the same text, to the byte."""
    mech = hexarot.load_mechanism(hexarot.description_path() / MECHANISM_SIDECAR_NAME)
    generic = dict(options)
    if generic.pop("platform_joint", "chain") == "free":
        generic["free_body"] = "platform"
    q = robot.to_pinocchio(robot.configuration(hexarot.NOMINAL_POSE))
    assert mjcf_string(robot, **options) == mjcf.mjcf_string(mech, q=q, **generic)


def test_written_export_is_the_committed_mjcf(robot, tmp_path):
    """`hexarot export mjcf` writes robot_description/hexarot.xml (the writer at the sidecar's
    assembled reference, which `hexarot description` commits): the same text, numbers to the
    round-off of tests/_text_numbers.py. The two compile configurations, closed-form IK and
    Newton's assembly, are measured <= 6.7e-16 rad apart, 150x below its absolute floor."""
    path = write_mjcf(robot, tmp_path / "hexarot.xml")
    assert_same_text((hexarot.description_path() / "hexarot.xml").read_text(),
                     path.read_text(), "hexarot export mjcf against robot_description/hexarot.xml")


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
    # 15-decimal masses summed in two orders (test_masses_and_inertias_equal_pinocchio)
    assert m.body_mass.sum() == pytest.approx(pin.computeTotalMass(other.model), rel=1e-14)
    d = mujoco.MjData(m)
    d.qpos[:] = mujoco_qpos(other, m, other.configuration(POSES[0]))
    mujoco.mj_forward(m, d)
    assert _ball_gaps(d).max() < 1e-9


def test_chain_qpos_are_the_paper_coordinates(robot, mj_model):
    q = robot.configuration(POSES[1])
    qpos = mujoco_qpos(robot, mj_model, q)
    # copied, not computed: exact
    np.testing.assert_array_equal([qpos[mj_model.joint(n).qposadr[0]] for n in POSE_JOINTS], q[:6])
    key = mj_model.key("nominal")
    np.testing.assert_allclose(
        key.qpos, mujoco_qpos(robot, mj_model, robot.configuration(POSES[0]))
    )
    free = mujoco.MjModel.from_xml_string(mjcf_string(robot, platform_joint="free"))
    assert free.joint(PLATFORM_FREE_JOINT).type[0] == mujoco.mjtJoint.mjJNT_FREE


def test_masses_and_inertias_equal_pinocchio(robot, mj_model):
    # masses (>= 0.243 kg) are written with 15 decimals: <= 5e-16 / 0.243 = 2.1e-15 relative
    # each; 13 of them summed in two orders: <= 2 x 12 u = 2.7e-15 (u = eps / 2); 4.8e-15 in
    # all, bound 1e-14 (measured: exact, they are decimal constants). Centres of mass: 15
    # decimals and the read-back, <= 5.3e-16 m; bound 1e-14 m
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
        np.testing.assert_allclose(body.ipos, inertia.lever, rtol=0, atol=1e-14)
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


def _assert_rates_agree(a: np.ndarray, b: np.ndarray) -> None:
    np.testing.assert_allclose(a[:, :3], b[:, :3], rtol=0, atol=RATE_TOL)
    np.testing.assert_allclose(a[:, 3:], b[:, 3:], rtol=0, atol=ANGULAR_RATE_TOL)


@pytest.mark.parametrize("pose", POSES, ids=["nominal", "offset"])
def test_passive_fall_matches_pinocchio_constraint_dynamics(robot, mj_model, pose):
    reference = _pinocchio_reference(robot, pose)
    ours, gap = _mujoco_passive(robot, mj_model, pose)
    drop = reference[0, 2] - reference[-1, 2]
    assert drop > 0.01  # the mechanism really moves: a meaningful comparison
    _assert_agree(ours, reference)
    assert gap < MOTION_GAP_TOL  # the soft loops stay closed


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


# ---- driven motion from a nonzero rate ----------------------------------------------------
DRIVEN_POSE = POSES[1]
#: initial pose rate (m/s, rad/s), every component nonzero; the 18 joint rates follow from
#: the closures (hexarot's ``state``), so the start is closed in position and velocity
DRIVEN_RATE = np.array([0.1, -0.05, 0.08, 0.3, -0.2, 0.4])
DRIVEN_SWING = 8.0  # N m, sine amplitude on top of the holding torque, a phase per motor


def _driven_law(robot):
    hold = robot.inverse_dynamics(DRIVEN_POSE, np.zeros(6), np.zeros(6))
    phase = np.arange(6.0)

    def law(t: float, plant=None) -> np.ndarray:
        return hold + DRIVEN_SWING * np.sin(2.0 * np.pi * t / DURATION + phase)

    return law


def _mujoco_driven(robot, m: mujoco.MjModel, law) -> tuple[np.ndarray, np.ndarray, float]:
    """Platform poses and pose rates every 1 ms over 0.1 s, the torque held over each 1 ms."""
    d = mujoco.MjData(m)
    q, qdot = robot.state(DRIVEN_POSE, DRIVEN_RATE)
    d.qpos[:] = mujoco_qpos(robot, m, q)
    qdot_pin = robot.to_pinocchio(qdot)
    for jid in range(m.njnt):  # chain variant: one dof per joint, matched by name
        d.qvel[m.jnt_dofadr[jid]] = qdot_pin[robot.model.idx_vs[robot.model.getJointId(
            m.joint(jid).name)]]
    mujoco.mj_forward(m, d)
    assert _ball_gaps(d).max() < RESET_GAP_TOL
    pose_dofs = [m.joint(n).dofadr[0] for n in POSE_JOINTS]
    order = [int(m.joint(f"motor{i}").id) for i in range(1, 7)]
    assert [int(m.actuator_trnid[i, 0]) for i in range(m.nu)] == order
    substeps = int(round(H_PIN / m.opt.timestep))
    poses, rates, gap = [_platform_pose(m, d)], [d.qvel[pose_dofs].copy()], 0.0
    for k in range(int(round(DURATION / H_PIN))):
        d.ctrl[:] = law(k * H_PIN)  # actuators in motor order (checked above)
        mujoco.mj_step(m, d, nstep=substeps)
        poses.append(_platform_pose(m, d))
        rates.append(d.qvel[pose_dofs].copy())
        gap = max(gap, _ball_gaps(d).max())
    return np.array(poses), np.array(rates), gap


def test_driven_motion_from_a_rate_matches_hexarot_simulation(robot, mj_model):
    """Torque (holding torque + an 8 N m sine per motor) from a closed nonzero-rate start:
    MuJoCo's poses and pose rates follow hexarot's simulation (Pinocchio, RK4, 1 ms)."""
    law = _driven_law(robot)
    res = hexarot.simulate(robot, DRIVEN_POSE, law, DURATION, pose_rate0=DRIVEN_RATE, dt=H_PIN,
                           integrator="rk4")
    poses, rates, gap = _mujoco_driven(robot, mj_model, law)
    # a meaningful comparison: the platform turns by tenths of a radian, faster than it started
    assert np.abs(res.pose[-1, 3:] - res.pose[0, 3:]).max() > 0.1
    assert np.abs(res.pose_rate[:, 3:]).max() > 5 * np.abs(DRIVEN_RATE[3:]).max()
    _assert_agree(poses, res.pose)
    _assert_rates_agree(rates, res.pose_rate)
    assert gap < MOTION_GAP_TOL
