"""The robust laws (super-twisting, integral sliding surface) and their reference blend.

The closed-loop checks run shortened studies (2 s step, 2 s circle) at the ends of the
uncertainty set, 6 and 60 kg under the 6 kg model, with the 200 N m limit; the full-length
runs at every mass are in the report.
"""

from __future__ import annotations

import numpy as np
import pytest

import hexarot
from hexarot.closed_loop import run_closed_loop
from hexarot.control import (
    IntegralSlidingModeController,
    IntegralSlidingModeGains,
    Measurement,
    ReferenceBlend,
    SuperTwistingGains,
)
from hexarot.geometry import NOMINAL_POSE
from hexarot.studies import (
    CONTROLLERS,
    SCENARIOS,
    TORQUE_LIMIT,
    make_controller,
    summarize,
    torque_requirement,
)
from hexarot.trajectories import Circle


@pytest.fixture(scope="module")
def heavy() -> hexarot.Hexarot:
    return hexarot.load(platform_mass=60.0)


def _run(plant, model, kind, scenario, duration, **kw):
    sc = SCENARIOS[scenario]
    ctrl = make_controller(kind, model, sc.trajectory, torque_limit=TORQUE_LIMIT)
    res = run_closed_loop(plant, ctrl, duration, pose0=sc.pose0, **kw)
    return res, summarize(res, sc)


# ---- the blend ----

def test_blend_joins_the_measured_state_to_the_desired_motion(rng):
    traj = Circle()
    x0 = traj(0.0)[0] + rng.uniform(-0.05, 0.05, 6)
    v0 = rng.uniform(-0.2, 0.2, 6)
    blend = ReferenceBlend(0.8)
    blend.start(0.1, x0, v0, traj(0.1))
    r, rd, rdd = blend(0.1, traj(0.1))
    # at t0: the measured state, at rest in acceleration (exact algebra: round-off only).
    # s = 0 leaves r = x_des + (x0 - x_des): two roundings, <= ulp(0.6) = 1.1e-16 at poses
    # <= 0.6; r_dot = dr + (v0 - dr) T / T: four, <= 2.2e-16 at rates <= 0.5; r_ddot = da
    # - da T^2 / 2 * 2 / T^2: a few ulp of |da| <~ 1. Bounds 1e-15, 1e-14, 1e-12.
    np.testing.assert_allclose(r, x0, atol=1e-15)
    np.testing.assert_allclose(rd, v0, atol=1e-14)
    np.testing.assert_allclose(rdd, 0.0, atol=1e-12)
    # from t0 + T on the reference is the desired motion itself, and joins it C2: just
    # before t0 + T the offsets are O(dt^3), O(dt^2), O(dt) of the quintic's end
    for t in (0.9 + 1e-9, 1.3):
        for a, b in zip(blend(t, traj(t)), traj(t), strict=True):
            np.testing.assert_allclose(a, b, atol=1e-6)
    # the rate and acceleration are the derivatives of the reference: central differences,
    # error h^2/6 |r'''| ~ 1e-10 * (|delta| / T^3 ~ 1e2) = 1e-8, against round-off 1e-16 / h
    h = 1e-5
    for t in rng.uniform(0.15, 0.85, 5):
        rp, rm = blend(t + h, traj(t + h)), blend(t - h, traj(t - h))
        r, rd, rdd = blend(t, traj(t))
        np.testing.assert_allclose((rp[0] - rm[0]) / (2 * h), rd, atol=1e-7)
        np.testing.assert_allclose((rp[1] - rm[1]) / (2 * h), rdd, atol=1e-5)


def test_zero_blend_is_the_desired_motion():
    traj = Circle()
    blend = ReferenceBlend(0.0)
    blend.start(0.0, NOMINAL_POSE, np.ones(6), traj(0.0))
    # exact by construction: with T = 0 the blend returns the desired arrays themselves
    for a, b in zip(blend(0.3, traj(0.3)), traj(0.3), strict=True):
        np.testing.assert_array_equal(a, b)


# ---- the laws' algebra ----

def test_integral_law_is_the_stated_pid_inside_the_layer(robot, rng):
    """Two formulations: the surface law against the PID the docstring derives from it."""
    g = IntegralSlidingModeGains()
    traj = SCENARIOS["circle"].trajectory
    ctrl = IntegralSlidingModeController(robot, traj, g)
    kp, ki, kd = g.equivalent_pid()
    ctrl.reset()
    d0 = traj(0.0)
    ctrl(Measurement(0.0, d0[0].copy(), d0[1].copy()))  # starts the blend at the desired
    integral, t_prev = np.zeros(6), 0.0
    for t in (0.001, 0.002, 0.003):
        r, rd, rdd = ctrl.blend(t, traj(t))
        e = rng.uniform(-1, 1, 6) * 1e-5  # small: inside the layer, |sigma| < Phi
        ed = rng.uniform(-1, 1, 6) * 1e-5
        integral = integral + (t - t_prev) * e
        t_prev = t
        m = Measurement(t, r + e, rd + ed)
        tau = ctrl(m)
        sigma = ctrl.last["S"]
        assert np.all(np.abs(sigma) < g.phi)
        a0, gm = ctrl.task_space_affine(m)
        tau_pid = np.linalg.solve(gm, rdd - kd * ed - kp * e - ki * integral - a0)
        # the same arithmetic in another order: round-off of |tau| ~ 20 N m
        np.testing.assert_allclose(tau, tau_pid, rtol=0, atol=1e-9)


def test_integral_law_stability_bound_is_routh(robot):
    """Below ``stable_down_to`` the PID's cubic has a root in the right half plane, above it
    none (the Routh condition beta Kd Kp > Ki)."""
    g = IntegralSlidingModeGains()
    kp, ki, kd = g.equivalent_pid()
    b0 = g.stable_down_to()
    for beta, stable in ((0.9 * b0, False), (1.1 * b0, True), (1.0, True)):
        roots = np.roots([1.0, beta * kd, beta * kp, beta * ki])
        assert (roots.real.max() < 0) == stable, (beta, roots)


def test_super_twisting_gains_follow_levants_rule_on_the_measured_bound(robot, heavy):
    """k1 = 1.5 sqrt(C / beta_min), k2 = 1.1 C / beta_min, with beta_min the smallest
    plant-to-model gain at the nominal pose for the 60 kg bound (M_p^-1 M_n: the same B)."""
    g = SuperTwistingGains()
    z = np.zeros(6)
    m_n = robot.task_space_dynamics(NOMINAL_POSE, z)[0]
    m_p = heavy.task_space_dynamics(NOMINAL_POSE, z)[0]
    beta = np.linalg.eigvals(np.linalg.solve(m_p, m_n)).real.min()
    assert g.beta_min == pytest.approx(beta, abs=5e-4)  # (the default is rounded to 3 digits)
    assert g.k1 == pytest.approx(1.5 * np.sqrt(g.c / g.beta_min))
    assert g.k2 == pytest.approx(1.1 * g.c / g.beta_min)


def test_every_controller_name_builds_and_the_cli_offers_them(robot):
    from hexarot.cli import CONTROLLER_NAMES

    assert CONTROLLER_NAMES == CONTROLLERS
    for kind in CONTROLLERS:
        assert make_controller(kind, robot, Circle()).name == kind


def test_the_torque_limit_covers_the_heaviest_payload(heavy):
    need = torque_requirement(heavy, samples=101)
    # the 60 kg platform's inverse-dynamics need (174 N m on the 1 s step) under the limit
    assert need["peak"] < TORQUE_LIMIT
    assert need["per_study"]["step"] == need["peak"]


# ---- the closed loop at the ends of the uncertainty set ----

@pytest.mark.parametrize("kind", ["sta", "ismc"])
def test_step_at_60_kg_holds_issue_12s_targets(robot, heavy, kind):
    res, s = _run(heavy, robot, kind, "step", 2.0)
    assert s["status"] == "ok"
    assert max(s["overshoot"].values()) < 1e-3  # < 0.1 % of the step
    assert s["at_rest"]
    # after 1.5 s: < 0.3 mm and < 2e-5 rad (the issue's targets); the motors never exceed
    # the limit (the clip) and here never reach it either
    assert s["max_position_error_m"] < 3e-4
    assert s["max_orientation_error_rad"] < 2e-5
    assert max(s["peak_torque_Nm"]) <= TORQUE_LIMIT


@pytest.mark.parametrize("kind", ["sta", "ismc"])
def test_circle_at_60_kg_within_0_3_mm(robot, heavy, kind):
    _, s = _run(heavy, robot, kind, "circle", 2.0)
    assert s["status"] == "ok"
    assert s["max_position_error_m"] < 3e-4


def test_paper_law_sags_where_the_integral_does_not(robot):
    """The same 30 kg step: the paper's surface settles 14.6 mm low (its PD balances the
    extra weight with an offset), the integral surface at the target (a constant ``sigma``
    forces ``e -> 0``): the offset the integral removes is the one the sag formula predicts."""
    plant = hexarot.load(platform_mass=30.0)
    _, paper = _run(plant, robot, "smc", "step", 2.0)
    _, integral = _run(plant, robot, "ismc", "step", 2.0)
    assert paper["final_error"]["Z"] < -10e-3
    assert abs(integral["final_error"]["Z"]) < 1e-6


@pytest.mark.parametrize("kind", ["sta", "ismc"])
def test_chattering_at_6_kg_at_most_twice_the_paper_law(robot, kind):
    """Issue 12: total variation of tau per second at 6 kg <= 2x the paper's sat law, per
    study (the same 2 s window for both)."""
    for scen in ("step", "circle"):
        _, paper = _run(robot, robot, "smc", scen, 2.0)
        _, law = _run(robot, robot, kind, scen, 2.0)
        assert np.mean(law["chattering_Nm_per_s"]) <= 2 * np.mean(paper["chattering_Nm_per_s"])


@pytest.mark.parametrize("kind", ["sta", "ismc"])
def test_robust_laws_stay_stable_with_noise_and_a_sample_of_delay(robot, kind):
    """On the plant = model (the largest control gain, where a delay bites first) with
    encoder-level noise and one sample of delay: the step still completes near the target."""
    _, s = _run(robot, robot, kind, "step", 2.0, pose_noise=1e-5, rate_noise=1e-3, delay=1,
                seed=3)
    assert s["status"] == "ok"
    # noise of 1e-5 in the measured pose drives the error to its level, not beyond 10x
    assert s["max_position_error_m"] < 1e-4


# ---- the command line ----

def test_cli_refuses_the_paper_gains_for_a_robust_law(tmp_path, capsys):
    from hexarot.cli import main

    assert main(["simulate", "step", "--controller", "ismc", "--k", "150", "--out",
                 str(tmp_path / "x")]) == 2
    err = capsys.readouterr().err
    assert "--k" in err and "ismc" in err
    assert not (tmp_path / "x").exists()


def test_cli_robust_law_runs_under_the_sized_limit_by_default(tmp_path, capsys):
    from hexarot.cli import main

    assert main(["simulate", "step", "--controller", "sta", "--duration", "0.05",
                 "--no-figures", "--out", str(tmp_path)]) == 0
    assert f"motors limited to {TORQUE_LIMIT:g} N m" in capsys.readouterr().out
    assert main(["simulate", "step", "--controller", "smc", "--duration", "0.05",
                 "--no-figures", "--out", str(tmp_path)]) == 0
    assert "motors unlimited" in capsys.readouterr().out  # (the paper's runs: no limit)
