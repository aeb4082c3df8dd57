"""The robust laws on any mechanism (hexarot.control.mechanism.TaskSuperTwisting and
TaskIntegralSlidingMode): on data machines (the rus6 examples, the Delta's 3-D position task)
under a plant whose platform is 5x the model's, the paper law's boundary-layer sag is there
and of the predicted size, and the robust laws remove it (step) and track a small circle;
on the paper's machine written as rus6 the generic law gives the paper-machine controller's
torque at the same states."""

from __future__ import annotations

import dataclasses
import sys
from pathlib import Path

import numpy as np
import pytest
from conftest import within

import hexarot
from hexarot import rus6, rus6_examples
from hexarot.control import (
    IntegralSlidingModeController,
    IntegralSlidingModeGains,
    Measurement,
    SuperTwistingController,
)
from hexarot.control.mechanism import (
    TaskIntegralSlidingMode,
    TaskSlidingMode,
    TaskSuperTwisting,
    TaskTrajectory,
)
from hexarot.control.mechanism_loop import run_mechanism_loop
from hexarot.errors import InvalidInputError
from hexarot.trajectories import Circle

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "core_sim"))
from _machines import heavier as heavier_sidecar  # noqa: E402

#: plant platform mass (and inertia) over the model's: "several times heavier"
FACTOR = 5.0
DURATION = 2.0
#: errors are taken after this (s): the blend (1 s) is over and the transients have decayed
AFTER = 1.5
LAWS = {"sta": TaskSuperTwisting, "ismc": TaskIntegralSlidingMode}
#: the robust law's largest error after AFTER over the paper law's (per group: position,
#: orientation). Step: a law that integrates leaves no steady offset, only the tail of its
#: transient, which is still decaying (20-100x smaller by t = 1.8 s on every machine, down
#: to 4e-17 m: round-off is below it), so the ratio is set by the law's poles, not by the
#: machine's floating point. Measured per law, machine and group (identical under both numpy
#: kernel sets); bounds 10x (STEP_MARGIN): the super-twisting law's 2e-8 to 4e-7, the integral
#: law's 3e-13 to 3e-9 (on the maker 3.8e-15 m against a 1.1e-2 m sag). A law without its
#: integral would leave a sag of the order of the paper law's (sta with k2 = 0 is a P law on
#: S, its offset d / (Lambda k1 mu) ~ 0.4x the paper law's); an integral law tracking a
#: target 1e-10 (relative) off leaves that offset and fails on the maker and the Delta (1e-9
#: on the asymmetric), a super-twisting law from 3e-8 (the former bound, 1e-5 of the sag,
#: passed both).
STEP_RATIO = {("sta", "asymmetric"): {"position": 6.4e-8, "orientation": 1.6e-7},
              ("sta", "maker"): {"position": 1.9e-8, "orientation": 4.0e-7},
              ("sta", "delta"): {"position": 1.3e-7},
              ("ismc", "asymmetric"): {"position": 6.3e-10, "orientation": 3.4e-9},
              ("ismc", "maker"): {"position": 3.3e-13, "orientation": 7.1e-13},
              ("ismc", "delta"): {"position": 9.7e-13}}
STEP_MARGIN = 10.0
#: Circle: what is left is the zero-order hold's and the blend's, measured <= 2.4e-3 (ismc,
#: asymmetric, orientation); bound 1e-2 (4x).
CIRCLE_RATIO = 1e-2


def _heavier(desc: rus6.Rus6Description, factor: float) -> rus6.Rus6Description:
    """``desc`` with its platform ``factor`` times heavier: mass and inertia scaled, centre of
    mass kept (same kinematics: the plant's joint state is the model's)."""
    m, com, inertia = desc.body("platform")
    return dataclasses.replace(desc, platform=rus6.Rus6Body(m * factor, tuple(com),
                                                             tuple(inertia * factor)),
                               name=desc.name + "_heavy")


def _paths(desc: rus6.Rus6Description) -> dict[str, TaskTrajectory]:
    """A step from the reference to an offset pose and a circle through the reference, both
    scaled to the machine (crank + rod: 0.84 m on the asymmetric, 0.135 m on the maker)."""
    home = np.array(desc.reference_pose)
    scale = float(np.mean(desc.crank_length) + np.mean(desc.rod_length))
    step = home + np.array([0.05, -0.03, 0.04, 0.05, -0.04, 0.03]) * np.r_[[scale] * 3, [1] * 3]
    r = 0.05 * scale
    return {"step": TaskTrajectory.constant(step),
            "circle": TaskTrajectory.circle(home - [r, 0, 0, 0, 0, 0], r, np.pi)}


class _Machines:
    """Model, heavier plant and paths per machine; runs computed once and shared."""

    def __init__(self):
        self.data: dict[str, tuple] = {}
        self.runs: dict[tuple[str, str, str], object] = {}

    def machine(self, name: str):
        if name not in self.data:
            if name == "delta":
                model = hexarot.load_mechanism(Path(__file__).resolve().parents[2] /
                                               "robot_description" / "delta" / "delta.json")
                plant = heavier_sidecar("delta", FACTOR)
                home = model.task_coordinates(model.q_reference)
                paths = {"step": TaskTrajectory.constant(home + [0.03, -0.02, 0.02])}
                self.data[name] = (None, model, plant, paths)
            else:
                desc = rus6.read(rus6_examples.example_path(name))
                self.data[name] = (desc, rus6.build(desc), rus6.build(_heavier(desc, FACTOR)),
                                   _paths(desc))
        return self.data[name]

    def run(self, name: str, path: str, law: str):
        key = (name, path, law)
        if key not in self.runs:
            _, model, plant, paths = self.machine(name)
            traj = paths[path]
            q0 = (model.q_reference if path == "step" else
                  model.inverse_kinematics(traj(0.0)[0], return_configuration=True)[1])
            ctrl = TaskSlidingMode(model) if law == "smc" else LAWS[law](model)
            self.runs[key] = run_mechanism_loop(plant, ctrl, DURATION, trajectory=traj, q0=q0,
                                                integrator="rk4")
        return self.runs[key]


@pytest.fixture(scope="module")
def machines() -> _Machines:
    return _Machines()


def _groups(err: np.ndarray) -> list[tuple[str, np.ndarray]]:
    return [("position", err[:3])] + ([("orientation", err[3:])] if err.size == 6 else [])


def test_paper_law_sags_by_its_boundary_layer_pd(machines):
    """Inside the layer the paper law is ``a_cmd = -Kp e`` (Kp = K Lambda / Phi = 2000 1/s^2),
    so at rest on the heavier plant ``G_n tau = -Kp e - a0_n`` with ``tau`` the plant's holding
    torque and ``a0_n = -G_n tau_hold,model``: ``e = G_n (tau_hold,model - tau_hold,plant) /
    Kp``, here evaluated at the target (first order in e). The second-order term is
    ~|e| / (the machine's scale) ~ 12 mm / 0.84 m, times the nonlinearity of G and the holding
    torques; measured 3.6 % of the largest coordinate. Bound 10 %."""
    desc, model, plant, paths = machines.machine("asymmetric")
    run = machines.run("asymmetric", "step", "smc")
    assert run.ok, run.status
    assert np.abs(run.task_rate[-1]).max() < 1e-6  # at rest (measured 1.6e-10)
    target = paths["step"](0.0)[0]
    q = model.inverse_kinematics(target, return_configuration=True)[1]
    zero_v, zero_a = np.zeros(model.model.nv), np.zeros(model.task.size)
    hold_model = model.inverse_dynamics(q, zero_v, zero_a).tau
    hold_plant = plant.inverse_dynamics(q, zero_v, zero_a).tau
    smc = TaskSlidingMode(model)
    g = smc.dynamics.task_affine(q, zero_v)[3]
    predicted = g @ (hold_model - hold_plant) / smc.equivalent_pd()[0]
    assert np.abs(predicted[:3]).max() > 0.01  # (a sag of centimetres: a real mismatch)
    within(float(np.abs(run.error[-1] - predicted).max()), 0.1 * np.abs(predicted).max(),
           "smc sag vs the boundary-layer PD")


@pytest.mark.parametrize("law", sorted(LAWS))
@pytest.mark.parametrize("name,path", [("asymmetric", "step"), ("asymmetric", "circle"),
                                       ("maker", "step"), ("maker", "circle"),
                                       ("delta", "step")])
def test_robust_law_removes_what_the_paper_law_leaves(machines, name, path, law):
    smc, robust = machines.run(name, path, "smc"), machines.run(name, path, law)
    assert smc.ok and robust.ok, (smc.status, robust.status)
    e_smc, e_rob = smc.max_error(AFTER), robust.max_error(AFTER)
    for (group, a), (_, b) in zip(_groups(e_smc), _groups(e_rob), strict=True):
        ratio = (STEP_MARGIN * STEP_RATIO[law, name][group] if path == "step" else
                 CIRCLE_RATIO)
        within(float(b.max()), ratio * float(a.max()), f"{law} {name} {path} {group}")
    assert np.nanmax(robust.closure_residual) < 1e-10  # the plant's loops held


def _states(mech, traj, rng, n: int = 60):
    """``n`` samples at 1 kHz near ``traj``: an error decaying from a few mm / mrad, plus
    noise (0.1 mm, 1e-2 per s), as closed configurations of ``mech`` (its IK)."""
    q = mech.q_reference
    e0 = np.array([3e-3, -2e-3, 4e-3, 5e-3, -4e-3, 3e-3])
    for k in range(n):
        t = k * 1e-3
        desired = traj(t)
        pose = desired[0] + e0 * np.exp(-5.0 * t) + rng.normal(0.0, 1e-4, 6)
        rate = desired[1] + rng.normal(0.0, 1e-2, 6)
        q = mech.inverse_kinematics(pose, q, return_configuration=True)[1]
        yield t, desired, q, mech.velocity_from_task(q, rate)


def _inf(a: np.ndarray) -> float:
    return float(np.abs(a).sum(axis=-1).max()) if a.ndim == 2 else float(np.abs(a).max())


@pytest.mark.parametrize("pair", [(SuperTwistingController, TaskSuperTwisting),
                                  (IntegralSlidingModeController, TaskIntegralSlidingMode)],
                         ids=["sta", "ismc"])
def test_generic_law_is_the_paper_machines_torque(robot, pair, rng):
    """Two formulations of the paper's machine: hexarot.load() (closed-form IK, its own
    constrained solver) and rus6.paper_description() built in the generic core. Fed the same
    sequence of states (the paper controller the generic model's pose and rate), both laws see
    the same errors and reference, so their commands agree to the bit and the torques differ
    only by the two models' ``(a0, G)``: to first order ``|d tau| <= ||G^-1|| (|d a0| + ||d G||
    |tau|)``, plus the solve's round-off ``cond(G) eps |tau|``. Bound twice that per sample
    (measured <= 0.046 of it; |d tau| <= 2.2e-10 N m at |tau| ~ 3e3 N m)."""
    paper_cls, generic_cls = pair
    mech = rus6.build(rus6.paper_description())
    circle = Circle()
    paper, generic = paper_cls(robot, circle), generic_cls(mech)
    worst = 0.0
    for t, desired, q, v in _states(mech, circle, rng):
        x, xd, a0_g, g_g = generic.dynamics.task_affine(q, v)
        tau_g = generic(t, q, v, desired)
        m = Measurement(t, x, xd, desired=desired)
        tau_p = paper(m)
        a0_p, g_p = paper.task_space_affine(m)
        # the models agree, so the bound cannot be inflated: both are proximal solves at mu =
        # 1e-12 on two parametrisations, apart by the regularisation's first-order term
        # (test_mechanism_simulation's AFFINE_FLOOR, 3.9e-13 on this machine); measured
        # <= 3.3e-13 relative over 100 states (both numpy kernel sets); 5e-12 (15x)
        assert _inf(a0_g - a0_p) <= 5e-12 * _inf(a0_p) and _inf(g_g - g_p) <= 5e-12 * _inf(g_p)
        bound = (_inf(np.linalg.inv(g_g)) * (_inf(a0_g - a0_p) + _inf(g_g - g_p) * _inf(tau_g))
                 + np.linalg.cond(g_g, np.inf) * np.finfo(float).eps * _inf(tau_g))
        within(_inf(tau_g - tau_p), 2.0 * bound, f"{generic.name} generic vs paper torque")
        worst = max(worst, _inf(tau_g))
    assert worst > 100.0  # (torques of the laws at work, not a machine at rest)


def test_attach_restarts_the_law(machines):
    """A second run with the same controller object is the first again: attach restarts the
    blend at the new first sample and zeroes the integral. Bit-identical runs, exact by
    construction: the same deterministic operations on the same inputs in one process (a
    state left over from the first run would differ from its start)."""
    _, model, plant, paths = machines.machine("maker")
    for cls in LAWS.values():
        ctrl = cls(model)
        a, b = (run_mechanism_loop(plant, ctrl, 0.2, trajectory=paths["step"]) for _ in range(2))
        np.testing.assert_array_equal(a.tau, b.tau)


def test_gains_of_the_other_law_are_refused(machines):
    _, model, _, _ = machines.machine("maker")
    with pytest.raises(InvalidInputError, match="TaskSuperTwisting takes SuperTwistingGains"):
        TaskSuperTwisting(model, IntegralSlidingModeGains())
