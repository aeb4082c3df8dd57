"""MJCF export of any mechanism and read_mjcf, on four machines (paper 6-RUS, 6-UPS, Delta,
four-bar): the export starts assembled, has the mechanism's structure, its forward dynamics
is MuJoCo's rigid-closure solution, it steps from its default like Pinocchio, and read_mjcf
gives back the same mechanism.

Bounds, from measured floors (2026-12-16, pin 4.1, MuJoCo 4.1) x a stated margin:

* reset closure: the reference is assembled to Kinematics.closure_tolerance = 1e-12 and
  written with 15 decimals; measured 1.5e-13 (four-bar); bound 1e-12 (the assembly's own).
* forward dynamics vs MuJoCo's rigid solution (its M, bias, connect Jacobians; J_dot v by a
  central difference with h = 1e-6, whose round-off eps |J v| / h ~ 1e-10 is the floor):
  measured worst 2.4e-10 (|a| up to 420); bound 3e-9 (~10x).
* 0.2 s stepped from mj_resetData (MuJoCo RK4, 0.1 ms, soft connects) vs Pinocchio
  (forward_dynamics, RK4, 1 ms): task coordinates measured worst 2.1e-10 (the 6-RUS, which
  moves 0.4 rad), loop gap 4.5e-10; bounds 2e-9 and 5e-9 (~10x).
* read_mjcf round trip (the URDF written with 15 decimals): forward dynamics by joint name
  measured worst 2.6e-11; bound 3e-10 (~10x).
"""

from __future__ import annotations

import sys
from pathlib import Path

import mujoco
import numpy as np
import pinocchio as pin
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "core"))
import core_fourbar  # noqa: E402

import hexarot  # noqa: E402
from hexarot.core import Mechanism, load_mechanism  # noqa: E402
from hexarot.formats import (  # noqa: E402
    mjcf_string,
    mujoco_acceleration,
    mujoco_state,
    pinocchio_state,
    read_mjcf,
    write_mjcf,
)
from hexarot.formats.generated import generated_dir  # noqa: E402

RESET_TOL = 1e-12  # m
FD_TOL = 3e-9  # rad/s^2 or m/s^2
STEP_TASK_TOL = 2e-9
STEP_GAP_TOL = 5e-9  # m
ROUND_TRIP_FD_TOL = 3e-10
MACHINES = ["rus6", "ups6", "delta", "fourbar"]
ROOT = Path(hexarot.__file__).resolve().parents[1] / "robot_description"
EQ = mujoco.mjtConstraint.mjCNSTR_EQUALITY


@pytest.fixture(scope="module")
def mechs(tmp_path_factory) -> dict[str, Mechanism]:
    four = core_fourbar.write(tmp_path_factory.mktemp("fourbar"))
    paths = {"rus6": ROOT / "hexarot_mechanism.json", "ups6": ROOT / "ups6",
             "delta": ROOT / "delta", "fourbar": four}
    return {k: load_mechanism(p) for k, p in paths.items()}


@pytest.fixture(scope="module")
def models(mechs) -> dict[str, mujoco.MjModel]:
    return {k: mujoco.MjModel.from_xml_string(mjcf_string(m)) for k, m in mechs.items()}


def _gap(d: mujoco.MjData) -> float:
    return float(np.max(np.abs(d.efc_pos[d.efc_type == EQ])))


def _state(mech: Mechanism, rng) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    motors = mech.motor_positions(mech.q_reference) + 0.02 * rng.standard_normal(
        mech.n_actuators)
    q = mech.assemble(motors)
    v = mech.velocity_from_motors(q, 0.5 * rng.standard_normal(mech.n_actuators))
    effort = np.abs(mech.model.effortLimit[mech.actuated_v])
    tau = rng.standard_normal(mech.n_actuators) * np.maximum(1.0, 0.01 * effort)
    return q, v, tau


def _rigid_qacc(m: mujoco.MjModel, d: mujoco.MjData) -> np.ndarray:
    """MuJoCo's loops held rigidly: Gauss' principle on its own M, forces and connect
    Jacobian J, with J a = -J_dot v (J_dot v by a central difference along qvel)."""
    mujoco.mj_forward(m, d)
    mass = np.zeros((m.nv, m.nv))
    mujoco.mj_fullM(m, d, mass)
    force = d.qfrc_actuator + d.qfrc_passive - d.qfrc_bias
    jac = d.efc_J.reshape(d.nefc, m.nv)[d.efc_type == EQ].copy()
    h = 1e-6

    def jac_at(t: float) -> np.ndarray:
        e = mujoco.MjData(m)
        e.qpos[:] = d.qpos
        mujoco.mj_integratePos(m, e.qpos, d.qvel, t)
        mujoco.mj_forward(m, e)
        return e.efc_J.reshape(e.nefc, m.nv)[e.efc_type == EQ]

    bias = (jac_at(h) - jac_at(-h)) @ d.qvel / (2 * h)
    a_free = np.linalg.solve(mass, force)
    m_inv_jt = np.linalg.solve(mass, jac.T)
    lam = np.linalg.lstsq(jac @ m_inv_jt, -bias - jac @ a_free, rcond=1e-10)[0]
    return a_free + m_inv_jt @ lam


def _assert_resets_assembled(mech: Mechanism, m: mujoco.MjModel) -> mujoco.MjData:
    """mj_resetData closes the loops and puts every exported frame where Pinocchio does at
    the reference; the keyframe is qpos0. Returns the reset data."""
    d = mujoco.MjData(m)
    d.qpos[:] = np.nan  # mj_resetData must set every qpos
    mujoco.mj_resetData(m, d)
    mujoco.mj_forward(m, d)
    assert _gap(d) < RESET_TOL
    # exact: the keyframe is the same numbers (the same text) as the refs and placements
    np.testing.assert_array_equal(m.key("nominal").qpos, m.qpos0)
    # every exported frame sits where Pinocchio puts it at the reference: each body's pos and
    # quat are written with 15 decimals (<= 5e-16 per number, a rotation <= ~2e-15 rad), over
    # chains of <= 5 bodies with lever arms <= 3 m (the 6-UPS legs): <= 3.3e-14 m, plus both
    # forward kinematics' round-off (<= 5 x 10 eps x 3 m = 3.3e-14): ~7e-14; bound 1e-13
    # (measured 3.1e-15 m, 1.8e-15 on the rotations)
    data = mech.model.createData()
    pin.framesForwardKinematics(mech.model, data, mech.q_reference)
    fids = {f for pair in mech.closure_frame_ids for f in pair} | {mech.task_frame_id}
    for f in fids:
        frame = mech.model.frames[f]
        site = d.site(frame.name)
        np.testing.assert_allclose(site.xpos, data.oMf[f].translation, rtol=0, atol=1e-13)
        np.testing.assert_allclose(site.xmat.reshape(3, 3), data.oMf[f].rotation, rtol=0,
                                   atol=1e-13)
    return d


@pytest.mark.parametrize("name", MACHINES)
def test_reset_state_is_the_assembled_reference(mechs, models, name):
    mech, m = mechs[name], models[name]
    d = _assert_resets_assembled(mech, m)
    # the refs: 15 decimals (5e-16) read back (1/2 ulp of |q| <= 3.2: 2.2e-16), 7.2e-16
    # (measured 5e-16); bound 1e-14 (a joint read into another's place is off by > 1e-3)
    q, _ = pinocchio_state(mech, m, d.qpos)
    np.testing.assert_allclose(q, mech.q_reference, rtol=0, atol=1e-14)


@pytest.mark.parametrize("name", MACHINES)
def test_export_has_the_mechanism_structure(mechs, models, name):
    mech, m = mechs[name], models[name]
    model = mech.model
    assert (m.nq, m.nv, m.nu, m.neq) == (model.nq, model.nv, mech.n_actuators,
                                         len(mech.closure_names))
    assert [m.eq(i).name for i in range(m.neq)] == list(mech.closure_names)
    assert all(m.eq_type[i] == mujoco.mjtEq.mjEQ_CONNECT for i in range(m.neq))
    assert [m.joint(int(m.actuator_trnid[i, 0])).name for i in range(m.nu)] == list(
        mech.actuated_joints)
    # exact: gear 1 and the URDF's efforts and gravity are short decimals (200.0, 9.81),
    # which the 15-decimal writer gives back unchanged (round(x, 15) == x for them)
    np.testing.assert_array_equal(m.actuator_gear[:, 0], 1.0)
    effort = model.effortLimit[mech.actuated_v]
    np.testing.assert_array_equal(m.actuator_ctrlrange, np.c_[-effort, effort])
    assert m.body_mass.sum() == pytest.approx(pin.computeTotalMass(model), rel=1e-13)
    np.testing.assert_array_equal(m.opt.gravity, model.gravity.linear)


@pytest.mark.parametrize("name", MACHINES)
def test_forward_dynamics_is_mujocos_rigid_closure_solution(mechs, models, name, rng):
    mech, m = mechs[name], models[name]
    moved = 0.0
    for _ in range(3):
        q, v, tau = _state(mech, rng)
        ours = mujoco_acceleration(mech, m, q, v, mech.forward_dynamics(q, v, tau))
        d = mujoco.MjData(m)
        d.qpos[:], d.qvel[:] = mujoco_state(mech, m, q, v)
        d.ctrl[:] = tau  # actuators in motor order (test above)
        np.testing.assert_allclose(ours, _rigid_qacc(m, d), rtol=0, atol=FD_TOL)
        moved = max(moved, float(np.abs(ours).max()))
    assert moved > 1.0  # not a body at rest


@pytest.mark.parametrize("name", MACHINES)
def test_stepped_from_its_default_follows_pinocchio(mechs, models, name):
    """From mj_resetData under a constant torque (holding torque + 30% offsets): 0.2 s of
    MuJoCo against forward_dynamics + RK4; the loops stay closed."""
    mech, m = mechs[name], models[name]
    model, q = mech.model, mech.q_reference.copy()
    hold = mech.inverse_dynamics(q, np.zeros(model.nv), np.zeros(mech.task.size)).tau
    scale = np.maximum(np.abs(hold), 0.05 * np.abs(hold).max() + 0.05)
    tau = hold + 0.3 * scale * np.cos(np.arange(mech.n_actuators))
    d = mujoco.MjData(m)
    mujoco.mj_resetData(m, d)
    d.ctrl[:] = tau
    v, h = np.zeros(model.nv), 1e-3
    sub = int(round(h / m.opt.timestep))
    gap, worst, start = 0.0, 0.0, mech.task_coordinates(q)

    def f(q, v):
        return mech.forward_dynamics(q, v, tau)

    for _ in range(200):
        mujoco.mj_step(m, d, nstep=sub)
        gap = max(gap, _gap(d))
        a1 = f(q, v)
        v2 = v + 0.5 * h * a1
        a2 = f(pin.integrate(model, q, 0.5 * h * v), v2)
        v3 = v + 0.5 * h * a2
        a3 = f(pin.integrate(model, q, 0.5 * h * v2), v3)
        v4 = v + h * a3
        a4 = f(pin.integrate(model, q, h * v3), v4)
        q = pin.integrate(model, q, h / 6 * (v + 2 * v2 + 2 * v3 + v4))
        v = v + h / 6 * (a1 + 2 * a2 + 2 * a3 + a4)
        theirs = mech.task_coordinates(pinocchio_state(mech, m, d.qpos)[0])
        worst = max(worst, float(np.abs(theirs - mech.task_coordinates(q)).max()))
    assert d.warning[mujoco.mjtWarning.mjWARN_BADQACC].number == 0
    assert np.abs(mech.task_coordinates(q) - start).max() > 0.02  # it moved
    assert worst < STEP_TASK_TOL
    assert gap < STEP_GAP_TOL


def _by_name(src: Mechanism, dst: Mechanism, x: np.ndarray, kind: str) -> np.ndarray:
    """``x`` (q or v of ``src``, one-dof joints) reordered into ``dst``'s joint order."""
    out = np.zeros(dst.model.nq if kind == "q" else dst.model.nv)
    for name in src.joint_names:
        js, jd = (m.model.joints[m.model.getJointId(name)] for m in (src, dst))
        out[jd.idx_q if kind == "q" else jd.idx_v] = x[js.idx_q if kind == "q" else js.idx_v]
    return out


@pytest.mark.parametrize("name", MACHINES)
def test_read_mjcf_round_trip(mechs, name, tmp_path, rng):
    mech = mechs[name]
    path = write_mjcf(mech, tmp_path / f"{name}.xml")
    desc = read_mjcf(path)
    # the generated URDF goes to hexarot's cache, nothing beside the user's file
    assert desc.urdf_path.parent.parent == generated_dir()
    assert desc.urdf_path.name == f"{name}.mjcf.urdf"
    assert sorted(p.name for p in tmp_path.iterdir()) == [f"{name}.xml"]
    back = Mechanism(desc)
    assert desc.closures == mech.description.closures
    assert desc.actuated_joints == mech.actuated_joints
    assert desc.task == mech.task
    assert set(back.joint_names) == set(mech.joint_names)
    assert (back.mobility, back.idle_motions) == (mech.mobility, mech.idle_motions)
    np.testing.assert_allclose(_by_name(mech, back, mech.q_reference, "q"), back.q_reference,
                               rtol=0, atol=1e-12)
    q, v, tau = _state(mech, rng)
    q2, v2 = _by_name(mech, back, q, "q"), _by_name(mech, back, v, "v")
    # the placements went through 15 decimals twice (the MJCF, then its URDF): the same
    # ~7e-14 worst case as test_reset_state_is_the_assembled_reference (measured 1e-15)
    np.testing.assert_allclose(back.task_coordinates(q2), mech.task_coordinates(q), rtol=0,
                               atol=1e-13)
    a = _by_name(mech, back, mech.forward_dynamics(q, v, tau), "v")
    np.testing.assert_allclose(back.forward_dynamics(q2, v2, tau), a, rtol=0,
                               atol=ROUND_TRIP_FD_TOL)


# ---- a hand-written MJCF: the four-bar of tests/core, in degrees, at its assembly -----------
FOURBAR_MJCF = """<mujoco model="mj_fourbar">
  <compiler angle="degree"/>
  <worldbody>
    <body name="crank" euler="0 {crank} 0">
      <joint name="crank_joint" type="hinge" axis="0 1 0" ref="{crank}"/>
      <geom type="capsule" fromto="0 0 0 0.1 0 0" size="0.01" mass="0.5"/>
      <body name="coupler" pos="0.1 0 0" euler="0 {coupler} 0">
        <joint name="coupler_joint" type="hinge" axis="0 1 0" ref="{coupler}"/>
        <geom type="capsule" fromto="0 0 0 0.35 0 0" size="0.01" mass="1.2"/>
        <site name="coupler_tip" pos="0.35 0 0"/>
      </body>
    </body>
    <body name="rocker" pos="0.3 0 0" euler="0 {rocker} 0">
      {rocker_joint}
      <geom type="capsule" fromto="0 0 0 0.25 0 0" size="0.01" mass="0.8"/>
      <site name="rocker_tip" pos="0.25 0 0"/>
    </body>
  </worldbody>
  <equality>{equality}</equality>
  <actuator><motor joint="crank_joint" ctrlrange="-5 5"/></actuator>
</mujoco>
"""


def _mj_fourbar(tmp_path: Path, equality: str, rocker_type: str = "hinge") -> Path:
    """The four-bar with every body placed at the closed-form assembly and ``ref`` there
    (degrees: the reader must let MuJoCo convert), so qpos0 closes the loop."""
    crank = core_fourbar.REFERENCE_CRANK
    coupler, rocker, _ = core_fourbar.closed_form(crank)
    joint = (f'<joint name="rocker_joint" type="hinge" axis="0 1 0" ref="{np.degrees(rocker)}"/>'
             if rocker_type == "hinge" else '<joint name="rocker_joint" type="ball"/>')
    text = FOURBAR_MJCF.format(crank=np.degrees(crank), coupler=np.degrees(coupler),
                               rocker=np.degrees(rocker), equality=equality, rocker_joint=joint)
    path = tmp_path / "mj_fourbar.xml"
    path.write_text(text)
    return path


def _check_fourbar(mech: Mechanism) -> None:
    assert mech.mobility == 1
    for crank in (0.2, 0.5, 0.9):
        q = mech.assemble([crank], mech.q_reference)
        coupler, rocker, _ = core_fourbar.closed_form(crank)
        got = [q[mech.model.joints[mech.model.getJointId(n)].idx_q]
               for n in ("coupler_joint", "rocker_joint")]
        np.testing.assert_allclose(got, [coupler, rocker], rtol=0, atol=1e-10)


def test_read_mjcf_body_anchor_connect(tmp_path):
    """A connect by body1/body2/anchor: frames loop_a (anchor on body1) and loop_b (on body2,
    where the anchor is at qpos0); the four-bar's kinematics are the closed form."""
    path = _mj_fourbar(tmp_path, '<connect name="loop" body1="coupler" body2="rocker" '
                                 'anchor="0.35 0 0"/>')
    desc = read_mjcf(path, task=("rocker_tip", "position"))
    assert [(c.name, c.type, c.frame_a, c.frame_b) for c in desc.closures] == [
        ("loop", "point_3d", "loop_a", "loop_b")]
    assert desc.actuated_joints == ("crank_joint",)
    mech = Mechanism(desc)
    # the anchor on the rocker is its tip (0.25 from the pivot): the assembly at qpos0 says so
    data = mech.model.createData()
    pin.framesForwardKinematics(mech.model, data, mech.q_reference)
    np.testing.assert_allclose(data.oMf[mech.model.getFrameId("loop_b")].translation,
                               data.oMf[mech.model.getFrameId("rocker_tip")].translation,
                               rtol=0, atol=1e-12)
    _check_fourbar(mech)


def test_read_mjcf_site_connect_matches_the_closed_form(tmp_path):
    path = _mj_fourbar(tmp_path, '<connect name="loop" site1="coupler_tip" '
                                 'site2="rocker_tip"/>')
    desc = read_mjcf(path, task=("rocker_tip", "position"))
    assert desc.closures[0].frame_a == "coupler_tip"
    _check_fourbar(Mechanism(desc))


@pytest.mark.parametrize("element, kind", [
    ('<weld name="glue" body1="coupler" body2="rocker"/>', "weld"),
    ('<joint name="gear" joint1="crank_joint" joint2="rocker_joint"/>', "joint"),
])
def test_read_mjcf_refuses_other_equalities(tmp_path, element, kind):
    path = _mj_fourbar(tmp_path, element)
    name = element.split('"')[1]
    with pytest.raises(hexarot.DescriptionError, match=rf"<{kind}> '{name}'"):
        read_mjcf(path, task="rocker_tip")
    assert not (tmp_path / "mj_fourbar.mjcf.urdf").exists()  # nothing written


def test_read_mjcf_reads_no_task_as_none(tmp_path):
    # no task given or recorded: a mechanism without a task
    assert read_mjcf(_mj_fourbar(tmp_path, "")).task is None


def test_write_mjcf_bad_input(mechs, tmp_path):
    mech = mechs["fourbar"]
    for bad in ({"timestep": 0.0}, {"integrator": "Verlet"}, {"torque_limit": -1.0},
                {"min_mass": float("nan")}):
        with pytest.raises(hexarot.InvalidInputError):
            mjcf_string(mech, **bad)
    with pytest.raises(hexarot.InvalidInputError):
        mjcf_string(mech, q=np.zeros(2))
    m = mujoco.MjModel.from_xml_string(mjcf_string(mech, torque_limit=2.0))
    np.testing.assert_array_equal(m.actuator_ctrlrange, [[-2.0, 2.0]])


def test_massless_leaf_link_is_refused_by_name_or_given_min_mass(tmp_path):
    urdf = core_fourbar.URDF.replace(
        '<link name="antenna">' + core_fourbar._inertial(0.1, 0.05) + "</link>",
        '<link name="antenna"/>')
    (tmp_path / "fourbar.urdf").write_text(urdf)
    path = core_fourbar.write(tmp_path, locked_joints={})
    (tmp_path / "fourbar.urdf").write_text(urdf)
    mech = load_mechanism(path)
    with pytest.raises(hexarot.DescriptionError, match="antenna_joint"):
        mjcf_string(mech)
    m = mujoco.MjModel.from_xml_string(mjcf_string(mech, min_mass=1e-6))
    assert m.body("antenna").mass[0] == 1e-6


def test_free_joint_and_weld_export(tmp_path, rng):
    """The core's floating weld (a free-flyer body welded, frame_6d, to a six-joint chain):
    a freejoint and a <weld>; reset closed and forward dynamics MuJoCo's rigid solution
    (measured 6.4e-10 with |a| up to 60, within FD_TOL). Free-joint qvel/qacc are in world
    axes for the linear part: mujoco_state / mujoco_acceleration convert."""
    mech = load_mechanism(core_fourbar.write_floating_weld(tmp_path))
    m = mujoco.MjModel.from_xml_string(mjcf_string(mech))
    assert m.eq_type.tolist() == [mujoco.mjtEq.mjEQ_WELD]
    assert m.joint("body_free").type[0] == mujoco.mjtJoint.mjJNT_FREE
    d = mujoco.MjData(m)
    mujoco.mj_resetData(m, d)
    mujoco.mj_forward(m, d)
    assert _gap(d) < RESET_TOL
    for _ in range(3):
        q, v, tau = _state(mech, rng)
        assert np.abs(v[mech.model.idx_vs[mech.model.getJointId("body_free")]:][:3]).max() > 0.1
        ours = mujoco_acceleration(mech, m, q, v, mech.forward_dynamics(q, v, tau))
        d.qpos[:], d.qvel[:] = mujoco_state(mech, m, q, v)
        d.ctrl[:] = tau
        np.testing.assert_allclose(ours, _rigid_qacc(m, d), rtol=0, atol=FD_TOL)
        back = pinocchio_state(mech, m, d.qpos, d.qvel)
        # q is copied and reordered (measured: exact); v's free linear part is rotated to
        # world axes and back, R^T (R v): <= ~5 eps |v| with |v| <= 2.3, 2.6e-15 (measured
        # 4.4e-16); bound 1e-14
        np.testing.assert_allclose(back[0], q, rtol=0, atol=1e-15)
        np.testing.assert_allclose(back[1], v, rtol=0, atol=1e-14)


def test_read_mjcf_dynamics_are_mujocos_with_offset_joint_anchors(tmp_path, rng):
    """A hand-written MJCF whose rocker hinge sits off its body origin (joint pos) and whose
    masses come from geoms: the mechanism read_mjcf builds has MuJoCo's own rigid-closure
    dynamics (same floor and bound as the export)."""
    path = _mj_fourbar(tmp_path, '<connect name="loop" site1="coupler_tip" '
                                 'site2="rocker_tip"/>')
    path.write_text(path.read_text().replace('<joint name="rocker_joint" type="hinge"',
                                             '<joint name="rocker_joint" pos="0.03 0 0.02" '
                                             'type="hinge"'))
    mech = Mechanism(read_mjcf(path, task=("rocker_tip", "position")))
    m = mujoco.MjModel.from_xml_path(str(path))
    d = mujoco.MjData(m)
    for _ in range(3):
        q, v, tau = _state(mech, rng)
        d.qpos[:], d.qvel[:] = mujoco_state(mech, m, q, v)
        d.ctrl[:] = tau
        mujoco.mj_forward(m, d)
        assert _gap(d) < RESET_TOL  # the same loop: Pinocchio's assembly closes MuJoCo's
        np.testing.assert_allclose(mujoco_acceleration(mech, m, q, v,
                                                       mech.forward_dynamics(q, v, tau)),
                                   _rigid_qacc(m, d), rtol=0, atol=FD_TOL)


def test_joint_axes_off_the_frame_axes_are_exported(tmp_path):
    """A joint turning about -y (Pinocchio's RevoluteUnaligned; its axis is only reachable
    through extract()) keeps its axis in MuJoCo, and the export starts assembled."""
    sidecar = core_fourbar.write(tmp_path)
    urdf = sidecar.parent / load_mechanism(sidecar).description.urdf_path.name
    urdf.write_text(urdf.read_text().replace('<axis xyz="0 1 0"/>', '<axis xyz="0 -1 0"/>'))
    mech = load_mechanism(sidecar)
    shorts = {mech.model.joints[j].shortname() for j in range(1, mech.model.njoints)}
    assert "JointModelRevoluteUnaligned" in shorts
    model = mujoco.MjModel.from_xml_string(mjcf_string(mech))
    hinges = [i for i in range(model.njnt) if model.jnt_type[i] == mujoco.mjtJoint.mjJNT_HINGE]
    assert any(np.allclose(model.jnt_axis[i], [0, -1, 0]) for i in hinges)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    assert _gap(data) < RESET_TOL


def test_free_body_is_one_freejoint_for_the_pose_chain(mechs, rng):
    """free_body="platform" on the paper machine: one freejoint platform_free stands for the
    six massless pose joints. It resets closed with the platform where Pinocchio puts it
    (bounds of test_reset_state_is_the_assembled_reference), its qpos is the platform's world
    pose, its qvel (world linear velocity, body angular velocity) gives the platform
    Pinocchio's twist, and the forward dynamics mapped onto it (mujoco_acceleration) is
    MuJoCo's rigid closure solution within FD_TOL (measured 5.3e-10 over 20 states with |a| up
    to 95, the chain export 4.1e-10 on them). The twist is checked apart: MuJoCo's
    accelerations do not depend on a free joint's linear velocity (world axes)."""
    mech = mechs["rus6"]
    m = mujoco.MjModel.from_xml_string(mjcf_string(mech, free_body="platform"))
    assert m.njnt == mech.model.njoints - 1 - 6 + 1
    assert m.joint("platform_free").type[0] == mujoco.mjtJoint.mjJNT_FREE
    d = _assert_resets_assembled(mech, m)
    data = mech.model.createData()
    # the refs' bound of test_reset_state_is_the_assembled_reference (measured 4.4e-16)
    np.testing.assert_allclose(mujoco_state(mech, m, mech.q_reference)[0], m.qpos0, rtol=0,
                               atol=1e-14)
    for _ in range(3):
        q, v, tau = _state(mech, rng)
        ours = mujoco_acceleration(mech, m, q, v, mech.forward_dynamics(q, v, tau))
        d.qpos[:], d.qvel[:] = mujoco_state(mech, m, q, v)
        d.ctrl[:] = tau
        np.testing.assert_allclose(ours, _rigid_qacc(m, d), rtol=0, atol=FD_TOL)
        # the platform's twist (world axes): one rotation of a twist <= 1.3 m/s or rad/s; measured
        # 3.3e-16 over 20 states; bound 1e-14
        twist = np.zeros(6)  # d is forwarded by _rigid_qacc
        mujoco.mj_objectVelocity(m, d, mujoco.mjtObj.mjOBJ_SITE, m.site("platform").id, twist, 0)
        pin.forwardKinematics(mech.model, data, q, v)
        expected = pin.getFrameVelocity(mech.model, data, mech.task_frame_id,
                                        pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
        assert np.abs(expected.linear).max() > 0.01  # the platform moves
        np.testing.assert_allclose(twist, np.r_[expected.angular, expected.linear], rtol=0,
                                   atol=1e-14)
    with pytest.raises(hexarot.InvalidInputError, match="platform_free"):
        pinocchio_state(mech, m, d.qpos)
    with pytest.raises(hexarot.InvalidInputError, match="not a body under the world"):
        mjcf_string(mech, free_body="leg1_upper")
    with pytest.raises(hexarot.DescriptionError, match="not six one-dof joints"):
        mjcf_string(mech, free_body=m.body(int(m.jnt_bodyid[m.joint("motor1").id])).name)


def test_joint_limits_enforce_the_written_ranges(mechs):
    """The URDF's ranges are written either way; joint_limits=True makes MuJoCo enforce them."""
    mech = mechs["rus6"]
    free = mujoco.MjModel.from_xml_string(mjcf_string(mech))
    held = mujoco.MjModel.from_xml_string(mjcf_string(mech, joint_limits=True))
    assert not free.jnt_limited.any() and held.jnt_limited.all()
    np.testing.assert_array_equal(held.jnt_range, free.jnt_range)
    # the URDF's ranges written with 15 decimals (<= 5e-16) and read back (1/2 ulp of pi)
    for i in range(held.njnt):
        jid = mech.model.getJointId(held.joint(i).name)
        iq = mech.model.joints[jid].idx_q
        np.testing.assert_allclose(held.jnt_range[i], [mech.model.lowerPositionLimit[iq],
                                                       mech.model.upperPositionLimit[iq]],
                                   rtol=0, atol=1e-15)
