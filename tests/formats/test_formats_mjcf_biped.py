"""An MJCF biped of our own with what real robot files carry (issue 20, done-when): a
free-joint pelvis, two legs whose knees and ankles (a parallel ankle drive) are driven through
four-bars closed by <connect> with a ball joint at each rod's top, geared motors, armature,
damping and a knee spring.

It loads from its own file without a reference configuration or a task, assembles, reports
its mobility, and its forward dynamics equal MuJoCo's rigid-closure solution on the same file
(test_formats_mjcf's _rigid_qacc: MuJoCo's own M with armature, passive forces, actuator
gears and connect Jacobian); thrown into free fall for 1 s its loops stay closed and its
energy falls by exactly the damping's work."""

from __future__ import annotations

import mujoco
import numpy as np
import pinocchio as pin
import pytest
from test_formats_mjcf import _rigid_qacc

from hexarot.core import Mechanism
from hexarot.core.simulation import simulate_mechanism
from hexarot.formats import read_mjcf
from hexarot.formats.mjcf import mujoco_acceleration, mujoco_state

BIPED = """<mujoco model="mjbiped">
  <compiler angle="radian"/>
  <option gravity="0 0 -9.81"/>
  <default><geom type="capsule" size="0.02" contype="0" conaffinity="0"/></default>
  <worldbody>
    <body name="pelvis" pos="0 0 1.0">
      <freejoint name="pelvis_free"/>
      <geom type="box" size="0.1 0.15 0.05" mass="6"/>
      <body name="thigh_l" pos="0 0.1 0">
        <joint name="hip_l" type="hinge" axis="0 1 0" armature="0.05" damping="0.5"/>
        <geom fromto="0 0 0 0 0 -0.4" mass="2"/>
        <body name="shank_l" pos="0 0 -0.4">
          <joint name="knee_l" type="hinge" axis="0 1 0" stiffness="20" springref="0.3"
                 damping="0.2"/>
          <geom fromto="0 0 0 0 0 -0.4" mass="1.5"/>
          <site name="lever_l" pos="0.06 0 0"/>
          <body name="foot_l" pos="0 0 -0.4">
            <joint name="ankle_l" type="hinge" axis="0 1 0" damping="0.1"/>
            <geom fromto="-0.05 0 0 0.12 0 0" mass="0.5"/>
            <site name="heel_l" pos="-0.05 0 0"/>
          </body>
          <body name="ankle_crank_l" pos="0 -0.03 0">
            <joint name="ankle_motor_l" type="hinge" axis="0 1 0" armature="0.01"/>
            <geom fromto="0 0 0 -0.05 0 0" mass="0.1"/>
            <body name="ankle_rod_l" pos="-0.05 0 0">
              <joint name="ankle_ball_l" type="ball"/>
              <geom fromto="0 0 0 0 0 -0.4" mass="0.1"/>
              <site name="ankle_rod_tip_l" pos="0 0.03 -0.4"/>
            </body>
          </body>
        </body>
        <body name="crank_l" pos="0 0.03 0">
          <joint name="knee_motor_l" type="hinge" axis="0 1 0" armature="0.02"/>
          <geom fromto="0 0 0 0.06 0 0" mass="0.2"/>
          <body name="rod_l" pos="0.06 0 0">
            <joint name="rod_ball_l" type="ball"/>
            <geom fromto="0 0 0 0 0 -0.4" mass="0.3"/>
            <site name="rod_tip_l" pos="0 -0.03 -0.4"/>
          </body>
        </body>
      </body>
      <body name="thigh_r" pos="0 -0.1 0">
        <joint name="hip_r" type="hinge" axis="0 1 0" armature="0.05" damping="0.5"/>
        <geom fromto="0 0 0 0 0 -0.4" mass="2"/>
        <body name="shank_r" pos="0 0 -0.4">
          <joint name="knee_r" type="hinge" axis="0 1 0" stiffness="20" springref="0.3"
                 damping="0.2"/>
          <geom fromto="0 0 0 0 0 -0.4" mass="1.5"/>
          <site name="lever_r" pos="0.06 0 0"/>
          <body name="foot_r" pos="0 0 -0.4">
            <joint name="ankle_r" type="hinge" axis="0 1 0" damping="0.1"/>
            <geom fromto="-0.05 0 0 0.12 0 0" mass="0.5"/>
            <site name="heel_r" pos="-0.05 0 0"/>
          </body>
          <body name="ankle_crank_r" pos="0 -0.03 0">
            <joint name="ankle_motor_r" type="hinge" axis="0 1 0" armature="0.01"/>
            <geom fromto="0 0 0 -0.05 0 0" mass="0.1"/>
            <body name="ankle_rod_r" pos="-0.05 0 0">
              <joint name="ankle_ball_r" type="ball"/>
              <geom fromto="0 0 0 0 0 -0.4" mass="0.1"/>
              <site name="ankle_rod_tip_r" pos="0 0.03 -0.4"/>
            </body>
          </body>
        </body>
        <body name="crank_r" pos="0 0.03 0">
          <joint name="knee_motor_r" type="hinge" axis="0 1 0" armature="0.02"/>
          <geom fromto="0 0 0 0.06 0 0" mass="0.2"/>
          <body name="rod_r" pos="0.06 0 0">
            <joint name="rod_ball_r" type="ball"/>
            <geom fromto="0 0 0 0 0 -0.4" mass="0.3"/>
            <site name="rod_tip_r" pos="0 -0.03 -0.4"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
  <equality>
    <connect name="knee_loop_l" site1="rod_tip_l" site2="lever_l"/>
    <connect name="knee_loop_r" site1="rod_tip_r" site2="lever_r"/>
    <connect name="ankle_loop_l" site1="ankle_rod_tip_l" site2="heel_l"/>
    <connect name="ankle_loop_r" site1="ankle_rod_tip_r" site2="heel_r"/>
  </equality>
  <actuator>
    <motor name="hip_l" joint="hip_l" gear="20" ctrlrange="-5 5"/>
    <motor name="knee_motor_l" joint="knee_motor_l" gear="30" ctrlrange="-5 5"/>
    <motor name="hip_r" joint="hip_r" gear="20" ctrlrange="-5 5"/>
    <motor name="knee_motor_r" joint="knee_motor_r" gear="30" ctrlrange="-5 5"/>
    <motor name="ankle_motor_l" joint="ankle_motor_l" gear="10" ctrlrange="-5 5"/>
    <motor name="ankle_motor_r" joint="ankle_motor_r" gear="10" ctrlrange="-5 5"/>
  </actuator>
</mujoco>"""
#: MuJoCo against hexarot on accelerations up to ~6e3: measured 1.2e-12 relative;
#: bound 1e-8 relative, the issue's
FD_REL = 1e-8


@pytest.fixture(scope="module")
def biped(tmp_path_factory):
    path = tmp_path_factory.mktemp("mjbiped") / "biped.xml"
    path.write_text(BIPED)
    return path, Mechanism(read_mjcf(path))


def test_it_loads_as_written(biped):
    _, mech = biped
    desc = mech.description
    assert set(desc.spherical_joints) == {"rod_ball_l", "rod_ball_r", "ankle_ball_l",
                                          "ankle_ball_r"} and desc.task is None
    assert dict(desc.gear) == {"hip_l": 20.0, "knee_motor_l": 30.0, "hip_r": 20.0,
                               "knee_motor_r": 30.0, "ankle_motor_l": 10.0,
                               "ankle_motor_r": 10.0}
    assert dict(desc.joint_dynamics["knee_l"]) == {"damping": 0.2, "stiffness": 20.0,
                                                   "springref": 0.3}
    # 6 (pelvis) + per leg hip, knee, knee crank, ankle, ankle crank and two balls' 3 minus
    # the two loops' 3 each (two of the remaining five the rods' spins about themselves)
    assert mech.mobility == 16 and mech.model.nv == 28
    assert float(np.abs(mech.closure_residual(mech.q_reference)).max()) <= 1e-10


def test_forward_dynamics_is_mujocos_on_the_same_file(biped, rng):
    path, mech = biped
    m = mujoco.MjModel.from_xml_path(str(path))
    d = mujoco.MjData(m)
    neutral = pin.neutral(mech.model)  # (a read ball's MuJoCo qpos is its own rotation)
    for _ in range(3):
        q = mech.assemble(mech._motors_of(mech.q_reference) + rng.uniform(-0.3, 0.3, 6))
        v = mech.velocity_from_motors(q, rng.uniform(-2, 2, 6))
        v[:6] += rng.uniform(-1, 1, 6)  # the pelvis's own motion (no closure involves it)
        tau = rng.uniform(-4, 4, 6)  # (inside the motors' ctrlrange of 5)
        d.qpos[:], d.qvel[:] = mujoco_state(mech, m, q, v, q_export=neutral)
        d.ctrl[:] = tau
        ref = _rigid_qacc(m, d)
        ours = mujoco_acceleration(mech, m, q, v, mech.forward_dynamics(q, v, tau))
        np.testing.assert_allclose(ours, ref, rtol=0, atol=FD_REL * float(np.abs(ref).max()))


def test_free_fall_keeps_the_loops_and_loses_the_dampings_work(biped):
    _, mech = biped
    q0 = mech.q_reference
    v0 = mech.velocity_from_motors(q0, [1.0, -2.0, 0.5, 1.5, 1.0, -1.0])
    v0[:6] += [0.3, 0.1, 1.0, 0.5, -0.4, 0.2]
    run = simulate_mechanism(mech, q0, v0, duration=1.0, dt=1e-3, integrator="rk4")
    assert run.ok
    assert float(np.nanmax(run.closure_residual)) < 1e-9  # (measured 6.5e-11)
    assert float(np.ptp(run.q[:, 7:], axis=0).max()) > 1.0  # (the legs swung, rad)
    power = np.einsum("ij,j,ij->i", run.v, mech.drive.damping, run.v)
    lost = np.concatenate([[0.0], np.cumsum(0.5 * (power[1:] + power[:-1]) * np.diff(run.t))])
    energy = run.kinetic + run.potential
    # 2 J dissipated; the trapezoid rule's error on the work is measured 2.0e-5 J: bound 3e-4
    assert float(lost[-1]) > 1.0
    np.testing.assert_allclose(energy - energy[0], -lost, rtol=0, atol=3e-4)
