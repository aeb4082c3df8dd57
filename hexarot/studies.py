"""The paper's studies (section V) as named scenarios, their summary metrics and sweeps.

* ``circle``: Table II over 4 s (two turns, one Z period), from rest at the desired start.
* ``rotation``: Table III over 4 s, from rest at the desired start.
* ``step``: from ``[0 0 0.55 0 0 0]`` at rest to the constant ``[0.3 0.3 0.8 pi/6 pi/6 pi/6]``.
* ``robustness``: ``step`` and ``circle`` with plant platform masses 6-60 kg under the 6 kg
  model.

Metrics are taken after a transient window (``Scenario.transient``, s): the tracking studies
start at rest while the desired motion does not, so their first second is the reaching phase.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from .closed_loop import ClosedLoopResult, run_closed_loop
from .control import (
    ComputedTorqueController,
    ComputedTorqueGains,
    IntegralSlidingModeController,
    MotorPDController,
    SlidingModeController,
    SlidingModeGains,
    SuperTwistingController,
)
from .errors import InvalidInputError
from .run_summary import RunSummary
from .run_summary import summarize as _summarize
from .trajectories import STEP_START, STEP_TARGET, Circle, Constant, Rotation, Trajectory

__all__ = [
    "Scenario",
    "SCENARIOS",
    "CONTROLLERS",
    "ROBUST_CONTROLLERS",
    "DESIGN_PAYLOAD",
    "TORQUE_LIMIT",
    "torque_requirement",
    "ROBUSTNESS_MASSES",
    "get_scenario",
    "make_controller",
    "run_scenario",
    "summarize",
    "RunSummary",
    "sag_estimate",
    "torque_profile",
]

ROBUSTNESS_MASSES = (6.0, 15.0, 30.0, 45.0, 60.0)
#: every controller by name: the paper's law, the two baselines and the two robust laws
CONTROLLERS = ("smc", "ctc", "pd", "sta", "ismc")
#: the robust laws (:mod:`hexarot.control.super_twisting`,
#: :mod:`hexarot.control.integral_sliding_mode`)
ROBUST_CONTROLLERS = ("sta", "ismc")
#: the heaviest platform the robust laws and the motors are sized for, kg
DESIGN_PAYLOAD = 60.0
#: the motors' torque limit (N m) enforced in the robust studies: the URDF's motor rating,
#: which :func:`torque_requirement` checks against the 60 kg plant's needs
TORQUE_LIMIT = 200.0


@dataclass(frozen=True)
class Scenario:
    """A named study: desired motion, duration (s), start pose (None: desired at t = 0, at
    rest) and the transient window (s) excluded from the steady-state metrics."""

    name: str
    trajectory: Trajectory
    duration: float
    start: tuple[float, ...] | None = None
    transient: float = 1.0
    description: str = ""

    @property
    def pose0(self) -> np.ndarray:
        if self.start is None:
            return self.trajectory(0.0)[0]
        return np.asarray(self.start, dtype=float)

    @property
    def is_constant(self) -> bool:
        traj = self.trajectory
        return isinstance(getattr(traj, "base", traj), Constant)

    @property
    def target(self) -> np.ndarray | None:
        """The constant target pose, or None for a tracking study."""
        return np.asarray(self.trajectory.target, float) if self.is_constant else None

    def shifted(self, offset) -> Scenario:
        """The same study moved by a constant pose offset (start pose too)."""
        from .trajectories import Shifted

        off = np.asarray(offset, dtype=float)
        if off.shape != (6,) or not np.all(np.isfinite(off)):
            raise InvalidInputError(f"offset must be 6 finite values, got {offset!r}")
        start = None if self.start is None else tuple(np.asarray(self.start) + off)
        return dataclasses.replace(self, trajectory=Shifted(self.trajectory, tuple(off)),
                                   start=start, name=self.name)


SCENARIOS: dict[str, Scenario] = {
    "circle": Scenario("circle", Circle(), 4.0, None, 1.0,
                       "Table II: circle of 0.3 m in X-Y, Z = 0.55 + 0.2 sin(pi t / 2)"),
    "rotation": Scenario("rotation", Rotation(), 4.0, None, 1.0,
                         "Table III: theta = phi = psi = (pi/6) sin(pi t / 2) at Z = 0.55"),
    "step": Scenario("step", Constant(tuple(STEP_TARGET)), 3.0, tuple(STEP_START), 1.5,
                     "robustness step from [0 0 0.55 0 0 0] to [0.3 0.3 0.8 pi/6 pi/6 pi/6]"),
}


def _scenario(scenario) -> Scenario:
    if isinstance(scenario, Scenario):
        return scenario
    if isinstance(scenario, str):
        return get_scenario(scenario)
    raise InvalidInputError(f"a scenario is a name or a Scenario, got {scenario!r}; available "
                            f"names are {sorted(SCENARIOS)}")


def get_scenario(name: str) -> Scenario:
    try:
        return SCENARIOS[name]
    except KeyError:
        raise InvalidInputError(
            f"unknown scenario {name!r}; available are {sorted(SCENARIOS)} (and 'robustness' "
            "in `hexarot reproduce`)") from None


def make_controller(kind: str, model, trajectory, switching: str = "sat",
                    gains: SlidingModeGains | None = None, torque_limit: float | None = None):
    """A controller by name (:data:`CONTROLLERS`) on the nominal ``model``. ``gains`` and
    ``switching`` are the paper law's (``ctc`` takes its boundary-layer PD); the robust laws
    (``sta``, ``ismc``) use their own default gains."""
    if kind == "sta":
        return SuperTwistingController(model, trajectory, torque_limit=torque_limit)
    if kind == "ismc":
        return IntegralSlidingModeController(model, trajectory, torque_limit=torque_limit)
    if kind == "smc":
        g = gains or SlidingModeGains()
        g = dataclasses.replace(g, switching=switching)
        return SlidingModeController(model, trajectory, g, torque_limit)
    if kind == "ctc":
        if gains is not None:
            kp, kd = gains.equivalent_pd()
            return ComputedTorqueController(model, trajectory,
                                            ComputedTorqueGains(float(kp[0]), float(kd[0])),
                                            torque_limit)
        return ComputedTorqueController(model, trajectory, torque_limit=torque_limit)
    if kind == "pd":
        return MotorPDController(model, trajectory, torque_limit=torque_limit)
    raise InvalidInputError(f"unknown controller {kind!r}; available are {list(CONTROLLERS)}")


def run_scenario(
    scenario: str | Scenario,
    plant=None,
    model=None,
    controller: str = "smc",
    switching: str = "sat",
    gains: SlidingModeGains | None = None,
    duration: float | None = None,
    rate: float | None = 1000.0,
    integrator: str = "ab2",
    torque_limit: float | None = None,
    progress=None,
    **kwargs,
) -> ClosedLoopResult:
    """Run one scenario. ``model`` is the controller's robot (default the 6 kg design),
    ``plant`` the simulated one (default: the model itself)."""
    from .robot import load

    sc = _scenario(scenario)
    model = load() if model is None else model
    plant = model if plant is None else plant
    ctrl = make_controller(controller, model, sc.trajectory, switching, gains, torque_limit)
    res = run_closed_loop(plant, ctrl, sc.duration if duration is None else duration,
                          pose0=sc.pose0, rate=rate, integrator=integrator,
                          progress=progress, **kwargs)
    res.info.update(scenario=sc.name, model_platform_mass=model.geometry.platform_mass)
    return res


def summarize(result: ClosedLoopResult, scenario: str | Scenario) -> dict:
    """The summary of a run of one of the paper's studies (a :class:`Scenario` or its name):
    :func:`hexarot.run_summary.summarize`, whose docstring gives the metrics."""
    return _summarize(result, _scenario(scenario))


def sag_estimate(model, plant, pose, gains: SlidingModeGains | None = None,
                 iterations: int = 3) -> np.ndarray:
    """Steady offset (6,) of the SMC inside its boundary layer at rest near the target
    ``pose`` when the plant differs from the model:
    ``Phi M_bar_n^-1 (h_bar_n - h_bar_p) / (K Lambda)``.

    The first iteration evaluates the formula at the target (NOTES.md's estimate); further
    iterations evaluate it at the offset pose it predicts (the settled pose), which removes
    the second-order error of the first.
    """
    g = SlidingModeGains() if gains is None else gains
    zero, target = np.zeros(6), np.asarray(pose, dtype=float)
    offset = np.zeros(6)
    for _ in range(max(1, iterations)):
        at = target + offset
        m_n, h_n, b_n = model.task_space_dynamics(at, zero)
        _, h_p, b_p = plant.task_space_dynamics(at, zero)
        # the plant's holding torque seen through the model's B_bar (equal kinematics)
        offset = g.phi * np.linalg.solve(m_n, h_n - b_n @ np.linalg.solve(b_p, h_p)) / (
            g.k_vec * g.lam_vec)
    return offset


def torque_profile(robot, scenario: str | Scenario, samples: int = 801,
                   step_time: float = 1.5) -> dict:
    """Inverse-dynamics motor torques along a study's desired motion (no controller).

    For ``step`` the constant target has no motion: the profile follows a rest-to-rest
    quintic transfer from the start to the target in ``step_time`` s (a controller's reaching
    phase is reported by the closed-loop runs instead).
    """
    from .trajectories import Quintic

    sc = _scenario(scenario)
    traj = (Quintic(tuple(sc.pose0), tuple(sc.trajectory.target), step_time)
            if sc.is_constant else sc.trajectory)
    t = np.linspace(0.0, sc.duration, samples)
    pose, rate, acc = traj(t)
    tau = np.array([robot.inverse_dynamics(p, v, a) for p, v, a in zip(pose, rate, acc,
                                                                          strict=True)])
    return {
        "t": t,
        "tau": tau,
        "peak_Nm": np.abs(tau).max(axis=0),
        "rms_Nm": np.sqrt(np.mean(tau**2, axis=0)),
        "trajectory": traj,
    }


def torque_requirement(robot=None, platform_mass: float = DESIGN_PAYLOAD,
                       step_time: float = 1.0, samples: int = 401) -> dict:
    """The motor torque (N m) a platform of ``platform_mass`` kg needs on the studies' desired
    motions by inverse dynamics (:func:`torque_profile`), the step as the rest-to-rest quintic
    of ``step_time`` s that the robust laws' reference blend makes of it. Returns
    ``{"per_study": {name: peak}, "peak": worst, "limit": TORQUE_LIMIT, "margin": limit /
    peak}``; the enforced :data:`TORQUE_LIMIT` is sized by it (margin > 1)."""
    from .robot import load

    robot = load(platform_mass=platform_mass) if robot is None else robot
    peaks = {name: float(torque_profile(robot, name, samples, step_time)["peak_Nm"].max())
             for name in ("circle", "rotation", "step")}
    peak = max(peaks.values())
    return {"per_study": peaks, "peak": peak, "limit": TORQUE_LIMIT, "margin": TORQUE_LIMIT / peak}


def check_trajectory(robot, scenario: str | Scenario, step: float = 0.005) -> None:
    """Refuse a study before simulating it: every desired pose (every ``step`` s; for a
    constant target, the straight path from the start) must be reachable, and ``det J_x``
    must keep its sign. Raises UnreachablePoseError / SingularConfigurationError naming the
    time and the leg."""
    from .errors import SingularConfigurationError
    from .leg_kinematics import platform_conditioning, raise_if_unreachable, solve_legs

    sc = _scenario(scenario)
    t = np.arange(0.0, sc.duration + 1e-12, step)
    if sc.is_constant:
        s = np.linspace(0.0, 1.0, t.size)[:, None]
        poses = sc.pose0 + s * (sc.target - sc.pose0)
    else:
        poses = sc.trajectory(t)[0]
    sol = solve_legs(robot.geometry, poses)
    raise_if_unreachable(sol, poses, t)
    cond, det = platform_conditioning(robot.geometry, poses, sol,
                                      robot.kinematics.length_scale)
    worst = int(np.argmax(cond))
    if not cond[worst] < robot.kinematics.max_condition:
        raise SingularConfigurationError(
            f"the desired motion of '{sc.name}' is at a singularity at t = {t[worst]:.3f} s "
            f"(condition number {cond[worst]:.3g} of the motor-to-platform map)",
            float(cond[worst]))
    sign = np.sign(det)
    flips = np.flatnonzero(np.diff(sign))
    if flips.size:
        k = flips[0] + 1
        raise SingularConfigurationError(
            f"the desired motion of '{sc.name}' crosses a parallel singularity at t = "
            f"{t[k]:.3f} s (pose {np.array2string(poses[k], precision=3)}: det J_x changes sign)")
