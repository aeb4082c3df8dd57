"""The generic simulator (hexarot.core.simulation) on five machines: energy conserved without
torque or friction, the power balance with torque and friction, the loops kept closed, the
paper machine's generic plant against hexarot's own Plant, and bad input.

Tolerances are measured floors times a stated margin; each floor is RK4's truncation error
(checked to fall ~16x when dt halves) or round-off of the energies' size."""

from __future__ import annotations

import numpy as np
import pytest
from _machines import hold_torque, load
from conftest import within

import hexarot
from hexarot.core.fast import ConstrainedDynamics
from hexarot.core.simulation import MechanismPlant, simulate_mechanism
from hexarot.errors import InvalidInputError, SimulationError
from hexarot.simulation import Plant

MACHINES = ("hexarot", "ups6", "delta", "fourbar", "floating_weld")

#: |E(t) - E(0)| (J) over 0.5 s at dt = 1 ms (rk4, no torque, no friction) from the reference
#: moving at start_rates, measured: RK4 truncation (14.2x smaller at dt/2 on the paper
#: machine, 13.6x on the four-bar, 16.7x on the floating weld: fourth order), round-off
#: (ups6: E ~ 3e4 J, 1e-11 relative) and, on the Delta, a fast mode only just resolved at
#: 1 ms (its rods spin about their own axes with inertia 3e-6 kg m^2; 440x smaller at dt/2,
#: 5e-4 of the kinetic energy at 1 ms). Margin 3x.
ENERGY_FLOOR = {"hexarot": 1.25e-2, "ups6": 2.5e-7, "delta": 5.9e-3, "fourbar": 2.0e-10,
                "floating_weld": 9.3e-9}
#: closure residual (inf-norm, m or rad) over the same runs, measured (the drift between
#: projections: RK4's ~1e-8 per step on the fast paper machine and Delta); margin 10x
RESIDUAL_FLOOR = {"hexarot": 2.1e-8, "ups6": 1.3e-12, "delta": 1.4e-8, "fourbar": 1.8e-12,
                  "floating_weld": 1.7e-11}


def start_rates(mech) -> np.ndarray:
    """Fixed motor rates (rad/s; m/s scaled down for the heavy prismatic 6-UPS)."""
    rates = 0.5 * np.sin(1.0 + np.arange(mech.n_actuators))
    return 0.2 * rates if mech.name == "ups6" else rates


@pytest.fixture(scope="module")
def machines(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("machines")
    return {name: load(name, tmp) for name in MACHINES}


def _passive_run(mech, dt=1e-3, duration=0.5):
    q0 = mech.q_reference
    return simulate_mechanism(mech, q0, mech.velocity_from_motors(q0, start_rates(mech)),
                              None, duration, dt)


@pytest.mark.parametrize("name", MACHINES)
def test_energy_is_conserved_and_loops_stay_closed_without_torque(machines, name):
    mech = machines[name]
    run = _passive_run(mech)
    assert run.ok and run.q.shape == (501, mech.model.nq)
    assert run.kinetic.max() > 0.1 * run.kinetic[0]  # it moved
    within(np.abs(run.energy - run.energy[0]).max(), 3 * ENERGY_FLOOR[name], f"energy {name}")
    within(run.closure_residual.max(), 10 * RESIDUAL_FLOOR[name], f"closure {name}")
    # rows named by joint: exact by construction (the same column of run.q)
    first = mech.q_names[mech.model.joints[1].idx_q]
    np.testing.assert_array_equal(run.joint(first), run.q[:, mech.q_names.index(first)])


def test_rk4_energy_error_is_fourth_order(machines):
    """Halving dt divides RK4's energy error by about 2^4 = 16 (measured 14.2 on the paper
    machine): the floor above is truncation, not a bug's constant offset. Accept 11-22."""
    mech = machines["hexarot"]
    errs = []
    for dt in (1e-3, 5e-4):
        run = _passive_run(mech, dt)
        errs.append(np.abs(run.energy - run.energy[0]).max())
    assert 11 < errs[0] / errs[1] < 22, errs


#: |E(t) - E(0) - W_motors(t) + D(t)| (J) over 0.3 s at dt = 1 ms, measured: 9.3e-9 (paper
#: machine, 16x smaller at dt/2: RK4), 1.6e-7 (ups6, round-off of its 3e4 J), 2.5e-13
#: (Delta). Margin 5x.
POWER_FLOOR = {"hexarot": 9.3e-9, "ups6": 1.7e-7, "delta": 2.6e-13}


@pytest.mark.parametrize("name", ["hexarot", "ups6", "delta"])
def test_power_balance_with_torque_and_damping(machines, name):
    """dE/dt = tau . motor rates - damping |v|^2. Under a held torque the motors' work over a
    step is exactly tau_k . (m_{k+1} - m_k); the friction's is integrated by the trapezoid
    rule with its end correction h^2/12 (f'(t_k+) - f'(t_k+1-)), f' = 2 b v . a (the
    accelerations at both ends under the step's torque): O(dt^4) despite the kinks of |v|^2
    at the samples, where the held torque jumps."""
    mech = machines[name]
    dt, hold = 1e-3, hold_torque(mech)
    # friction as strong as the lightest joint allows at this step (b dt / I_min = 0.1)
    b = 0.1 * np.diag(mech.mass_matrix(mech.q_reference)).min() / dt
    run = simulate_mechanism(
        mech, mech.q_reference, None,
        lambda t, q, v: hold * (1 + 0.2 * np.sin(7 * t + np.arange(mech.n_actuators))),
        0.3, dt, damping=b)
    act = [mech.model.joints[mech.model.getJointId(j)].idx_q for j in mech.actuated_joints]
    work = np.concatenate([[0.0], np.cumsum(np.sum(run.tau[:-1] * np.diff(run.q[:, act],
                                                                           axis=0), axis=1))])
    cd = ConstrainedDynamics(mech)
    diss = np.zeros(len(run.t))
    for k in range(len(run.t) - 1):
        q0, v0, q1, v1, tau = run.q[k], run.v[k], run.q[k + 1], run.v[k + 1], run.tau[k]
        d0 = 2 * b * v0 @ cd.acceleration(q0, v0, tau, -b * v0)
        d1 = 2 * b * v1 @ cd.acceleration(q1, v1, tau, -b * v1)
        diss[k + 1] = diss[k] + dt / 2 * b * (v0 @ v0 + v1 @ v1) + dt * dt / 12 * (d0 - d1)
    # the friction's work is 1000x what the balance resolves (a plant without it fails)
    assert diss[-1] > 1e3 * 5 * POWER_FLOOR[name]
    err = (run.energy - run.energy[0]) - (work - diss)
    within(np.abs(err).max(), 5 * POWER_FLOOR[name], f"power balance {name}")


#: largest |q_generic - q_hexarot| (rad, m) over 1 s of a motor-PD motion: measured 4.1e-12
#: (rk4) and 5.1e-8 (heun). Same Pinocchio model and dynamics; the two plants differ only in
#: how they project (hexarot: one Newton step on each leg's joints, pose held; generic:
#: damped Newton on the passive joints, motors held), so they agree to the drift they remove
#: (~1e-12 per step with RK4, ~1e-7 with Heun). Margin 10x.
PLANT_AGREEMENT = {"rk4": 4.2e-11, "heun": 5.2e-7}


@pytest.mark.parametrize("integrator", ["rk4", "heun"])
def test_generic_plant_matches_hexarots_own_plant(machines, robot, integrator):
    mech = machines["hexarot"]
    hold = hold_torque(mech)
    m_ref = mech.motor_positions(mech.q_reference)

    def law(t, motors, rates):  # a stiff motor PD plus a wobble: bounded, lively
        return hold + 200 * (m_ref - motors) - 20 * rates + 5 * np.sin(6 * t + np.arange(6))

    own = Plant(robot, 1e-3, integrator)
    own.reset(hexarot.NOMINAL_POSE, np.array([0.05, 0.05, -0.05, 0.2, 0.1, -0.1]))
    gen = MechanismPlant(mech, 1e-3, integrator)
    gen.reset(own.q.copy(), own.v.copy())
    worst = 0.0
    for k in range(1000):
        t = k * 1e-3
        own.step(law(t, own.motor_angles, own.motor_rates))
        gen.step(law(t, gen.motors, gen.motor_rates))
        worst = max(worst, float(np.abs(gen.q - own.q).max()))
    assert np.abs(own.q - mech.q_reference).max() > 0.01  # it moved
    within(worst, PLANT_AGREEMENT[integrator], f"generic vs hexarot plant {integrator}")


def test_ab2_and_heun_follow_rk4_on_a_driven_motion(machines):
    """The cheap integrators on the Delta under a held smooth torque, 0.3 s: their joint error
    against RK4 is their own truncation, measured 3.8e-8 (heun) and 9.6e-8 rad (ab2) on a
    0.13 rad motion. Deterministic runs, so a tight margin, 1.25x: ab2 without its
    extrapolation term dt^2 d / 6 in q (still second order) reaches 1.4e-7 and fails."""
    mech = machines["delta"]
    hold = hold_torque(mech)

    def law(t, q, v):
        return hold * (1 + 0.2 * np.sin(7 * t + np.arange(3)))

    ref = simulate_mechanism(mech, mech.q_reference, None, law, 0.3, 1e-3)
    for integrator in ("heun", "ab2"):
        run = simulate_mechanism(mech, mech.q_reference, None, law, 0.3, 1e-3,
                                 integrator=integrator)
        bound = {"heun": 1.25 * 3.8e-8, "ab2": 1.25 * 9.6e-8}[integrator]
        within(np.abs(run.q - ref.q).max(), bound, f"{integrator} vs rk4")


#: relative difference of ConstrainedDynamics.task_affine (G_x, x_ddot0) from the core's dense
#: task_space_dynamics (M_bar^-1 B_bar, -M_bar^-1 h_bar), worst over 100 states near each
#: reference (both numpy kernel sets). On the 6-RUS and the 6-UPS it is the proximal
#: regularisation, mu = 1e-12 times a constant of the machine: linear in mu from 1e-10 to
#: 1e-13 (G_x 3.9e-13 and 3.8e-11 at 1e-12; 10x that at 1e-11), round-off (~1e-14) below.
#: On the Delta it is 1.1e-9 and 2.6e-10, the same for any mu from 1e-10 to 1e-14: round-off
#: through its redundant closure rows (the parallelograms). Bounds: those times 10.
AFFINE_FLOOR = {"hexarot": {"G_x": 3.9e-13, "x_ddot0": 7.0e-14},
                "ups6": {"G_x": 3.8e-11, "x_ddot0": 2.0e-12},
                "delta": {"G_x": 1.1e-9, "x_ddot0": 2.6e-10}}


def test_the_affine_dynamics_is_the_cores_task_space_model(machines, rng):
    """G_x = M_bar^-1 B_bar and x_ddot0 = -M_bar^-1 h_bar against the core's dense
    task_space_dynamics, at random states near the references (AFFINE_FLOOR; x_ddot0
    relative to max(1, |x_ddot0|), ~10 here). x and x_dot: the same placement and velocity,
    read as Euler angles and J v by two routes: a few ulp of coordinates <= pi, and 24
    products of |J| <= 1 by |v| <= 1 (<= 5e-15); measured 0 and 1.7e-16, bound 1e-14."""
    for name in ("hexarot", "ups6", "delta"):
        mech = machines[name]
        cd = ConstrainedDynamics(mech)
        for _ in range(3):
            motors = mech.motor_positions(mech.q_reference)
            q = mech.assemble(motors + rng.uniform(-0.02, 0.02, motors.size))
            v = mech.velocity_from_motors(q, rng.uniform(-0.3, 0.3, motors.size))
            ts = mech.task_space_dynamics(q, v)
            x, xd, xdd0, gx = cd.task_affine(q, v)
            g_ref = np.linalg.solve(ts.M_bar, ts.B_bar)
            a_ref = -np.linalg.solve(ts.M_bar, ts.h_bar)
            floor = AFFINE_FLOOR[name]
            within(np.abs(gx - g_ref).max() / np.abs(g_ref).max(), 10 * floor["G_x"],
                   f"G_x {name}")
            within(np.abs(xdd0 - a_ref).max() / max(1.0, np.abs(a_ref).max()),
                   10 * floor["x_ddot0"], f"x_ddot0 {name}")
            within(np.abs(x - mech.task_coordinates(q)).max(), 1e-14, f"x {name}")
            within(np.abs(xd - mech.task_jacobian(q) @ v).max(), 1e-14, f"x_dot {name}")


def test_bad_input_and_a_broken_loop_are_typed_errors(machines):
    mech = machines["fourbar"]
    with pytest.raises(InvalidInputError, match="unknown integrator 'euler'"):
        MechanismPlant(mech, integrator="euler")
    with pytest.raises(InvalidInputError, match="dt must be"):
        MechanismPlant(mech, dt=0.0)
    plant = MechanismPlant(mech, integrator="ab2")
    with pytest.raises(InvalidInputError, match="ab2 integrator needs a held torque"):
        plant.step(lambda t, q, v: np.zeros(1))
    with pytest.raises(InvalidInputError, match="tau must have 1 entries"):
        plant.step(np.zeros(3))
    # no projection and a loose bound: the drift of a violent motion trips the check
    run = simulate_mechanism(mech, mech.q_reference, None, lambda t, q, v: np.array([50.0]),
                             0.5, 1e-2, integrator="heun", max_residual=1e-9,
                             project_every=5, raise_on_failure=False)
    assert not run.ok and run.cause == "closure" and run.failure_time is not None
    assert "loop closure coupler_rocker broke at t = " in run.status
    with pytest.raises(SimulationError, match="loop closure coupler_rocker broke"):
        simulate_mechanism(mech, mech.q_reference, None, lambda t, q, v: np.array([50.0]),
                           0.5, 1e-2, integrator="heun", max_residual=1e-9, project_every=5)
