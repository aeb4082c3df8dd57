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

from .closed_loop import POSE_NAMES, ClosedLoopResult, run_closed_loop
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


class _BandEntry:
    """The first time after which every coordinate stays within its band (None if the last
    sample is outside), over consecutive blocks of samples."""

    def __init__(self, band: np.ndarray):
        self.band = band
        self.t0: float | None = None
        self.after_last_out: float | None = None  # time of the sample after the last outside
        self.pending = False  # the last outside sample ended a block
        self.inside_last = False

    def update(self, err: np.ndarray, t: np.ndarray) -> None:
        if not len(t):
            return
        if self.t0 is None:
            self.t0 = float(t[0])
        inside = np.all(np.abs(err) <= self.band, axis=1)
        if self.pending:
            self.after_last_out, self.pending = float(t[0]), False
        outside = np.flatnonzero(~inside)
        if outside.size:
            j = int(outside[-1])
            if j + 1 < len(t):
                self.after_last_out = float(t[j + 1])
            else:
                self.pending = True
        self.inside_last = bool(inside[-1])

    def result(self) -> float | None:
        if not self.inside_last:
            return None
        return self.t0 if self.after_last_out is None else self.after_last_out


class RunSummary:
    """The summary of a run (:func:`summarize`), accumulated block by block so that a run of
    any length is summarised in bounded memory.

    Feed it the run's consecutive samples with :meth:`update` (anything with ``t``,
    ``pose``, ``pose_rate``, ``error``, ``tau`` and ``closure_residual`` arrays: a
    :class:`~hexarot.closed_loop.Chunk` or a whole :class:`ClosedLoopResult`), then call
    :meth:`result`. Fed the whole run at once it gives the same floats as before blocks
    existed; fed in blocks, the same up to the summation order of the RMS values.
    """

    def __init__(self, scenario: str | Scenario):
        self.sc = _scenario(scenario)
        self.t_last: float | None = None
        self.err_max = np.zeros(6)
        self.window_rows = 0
        self.sum_pos = 0.0
        self.sum_ori = 0.0
        # the blocks that hold the last 0.5 s (final value, at rest)
        self._tail: list[tuple[np.ndarray, ...]] = []
        self.pose_max = np.full(6, -np.inf)
        self.pose_min = np.full(6, np.inf)
        self.tau_max = np.zeros(6)
        self.tau_sq = np.zeros(6)
        self.tau_rows = 0
        self.tau_var = np.zeros(6)
        self._tau_prev: np.ndarray | None = None
        self.residual_max = np.nan
        self._track = _BandEntry(np.array([1e-3] * 3 + [1e-3] * 3))

    def update(self, block) -> None:
        t, pose, err = block.t, block.pose, block.error
        if not len(t):
            return
        self.t_last = float(t[-1])
        win = t >= self.sc.transient
        if win.any():
            e = err[win]
            self.err_max = np.maximum(self.err_max, np.abs(e).max(axis=0))
            self.window_rows += len(e)
            self.sum_pos += np.sum(np.sum(e[:, :3] ** 2, axis=1))
            self.sum_ori += np.sum(np.sum(e[:, 3:] ** 2, axis=1))
        self._tail.append((t, pose, err, block.pose_rate))
        # the oldest block can go once the next one starts before the last 0.5 s (the end
        # only moves later)
        while len(self._tail) > 1 and self._tail[1][0][0] < self.t_last - 0.5:
            self._tail.pop(0)
        self.pose_max = np.maximum(self.pose_max, pose.max(axis=0))
        self.pose_min = np.minimum(self.pose_min, pose.min(axis=0))
        tau = block.tau[np.all(np.isfinite(block.tau), axis=1)]
        if tau.size:
            self.tau_max = np.maximum(self.tau_max, np.abs(tau).max(axis=0))
            self.tau_sq = self.tau_sq + np.sum(tau**2, axis=0)
            self.tau_rows += len(tau)
            seq = tau if self._tau_prev is None else np.vstack([self._tau_prev, tau])
            self.tau_var = self.tau_var + np.abs(np.diff(seq, axis=0)).sum(axis=0)
            self._tau_prev = tau[-1:]
        res = block.closure_residual
        if np.isfinite(res).any():
            self.residual_max = float(np.nanmax([self.residual_max, np.nanmax(res)]))
        self._track.update(err, t)

    def _tail_arrays(self):
        parts = list(zip(*self._tail, strict=True))
        return [p[0] if len(p) == 1 else np.concatenate(p) for p in parts]

    def result(self, run, poses=None) -> dict:
        """The summary dict (README's keys). ``run`` gives the run's attributes (``status``,
        ``cause``, ``failure_time``, ``controller``, ``rate``, ``integrator``, ``dt``,
        ``platform_mass``, ``info``, ``saturated_steps``: a :class:`ClosedLoopResult`);
        ``poses()`` iterates the run's ``(t, pose)`` again, block by block (needed for the
        settling time of a constant target, which is measured around the final value)."""
        sc = self.sc
        if self.t_last is None:
            raise InvalidInputError("a run summary needs at least one sample")
        ok = run.status == "ok"
        completed = ok and self.t_last >= sc.duration - 1e-9
        out: dict = {
            "scenario": sc.name,
            "controller": run.controller,
            "status": run.status,
            "cause": run.cause,
            "failure_time_s": run.failure_time,
            "completed": bool(completed),
            "platform_mass_kg": run.platform_mass,
            "model_platform_mass_kg": run.info.get("model_platform_mass"),
            "control_rate_hz": run.rate,
            "integrator": run.integrator,
            "dt_s": run.dt,
            "transient_window_s": [0.0, sc.transient],
            "duration_s": self.t_last,
        }
        t, pose, err, prate = self._tail_arrays()
        tail = t >= self.t_last - 0.5
        if self.window_rows:
            out["max_position_error_m"] = float(self.err_max[:3].max())
            out["max_orientation_error_rad"] = float(self.err_max[3:].max())
            out["rms_position_error_m"] = float(np.sqrt(self.sum_pos / self.window_rows))
            out["rms_orientation_error_rad"] = float(np.sqrt(self.sum_ori / self.window_rows))
            out["max_error_per_coordinate"] = {n: float(self.err_max[i])
                                               for i, n in enumerate(POSE_NAMES)}
            out["final_error"] = {n: float(np.mean(err[tail, i]))
                                  for i, n in enumerate(POSE_NAMES)}
        else:
            for k in ("max_position_error_m", "max_orientation_error_rad",
                      "rms_position_error_m", "rms_orientation_error_rad",
                      "max_error_per_coordinate", "final_error"):
                out[k] = None
            # why, for a reader of the summary (the CLI prints it beside "n/a")
            out["metrics_note"] = (f"the run ended at t = {self.t_last:g} s, within the "
                                   f"transient window [0, {sc.transient:g}] s excluded from "
                                   "the error metrics")
        if sc.is_constant and not ok:
            # a run that stopped has no final value: no overshoot or settling to speak of
            out["overshoot"], out["at_rest"], out["settling_time_s"] = None, False, None
        elif sc.is_constant:
            # overshoot and settling about the final (steady) value, as usual for a step; the
            # steady offset from the target is reported apart (final_error)
            start, target = sc.pose0, np.asarray(sc.trajectory.target, float)
            step = target - start
            # a run cut short of the study's duration is measured against the target instead
            final = pose[tail].mean(axis=0) if completed else target
            out["overshoot_reference"] = "final value" if completed else "target"
            over = {}
            for i, n in enumerate(POSE_NAMES):
                sgn = np.sign(step[i]) or 1.0
                # max((pose - final) sgn) from the running extremes (sgn = +-1: exact)
                beyond = (self.pose_max[i] - final[i]) if sgn > 0 else -(self.pose_min[i]
                                                                       - final[i])
                scale = abs(step[i]) if abs(step[i]) > 1e-12 else 1.0
                over[n] = float(max(0.0, beyond) / scale)
            out["overshoot"] = over
            out["at_rest"] = bool(np.abs(prate[t >= self.t_last - 0.2]).max() < 1e-3)
            band = np.where(np.abs(step) > 1e-12, 0.02 * np.abs(step), 1e-3)
            settle = _BandEntry(band)
            if poses is None:
                raise InvalidInputError("the settling time of a constant target needs the "
                                        "run's poses again (poses=...)")
            for tt, pp in poses():
                settle.update(pp - final, tt)
            out["settling_time_s"] = settle.result()
        else:
            out["overshoot"] = None
            out["at_rest"] = None
            out["settling_time_s"] = self._track.result() if completed else None
        if self.tau_rows:
            out["peak_torque_Nm"] = [float(x) for x in self.tau_max]
            out["rms_torque_Nm"] = [float(x) for x in np.sqrt(self.tau_sq / self.tau_rows)]
            dtau = self.tau_var / max(self.t_last, run.dt)
            out["chattering_Nm_per_s"] = [float(x) for x in dtau]
        else:
            out["peak_torque_Nm"] = out["rms_torque_Nm"] = out["chattering_Nm_per_s"] = None
        out["max_closure_residual_m"] = float(self.residual_max)
        out["torque_saturated_steps"] = int(run.saturated_steps)
        return out


def summarize(result: ClosedLoopResult, scenario: str | Scenario) -> dict:
    """The summary of a run (JSON-ready). Keys documented in the README.

    Errors are measured after ``transient`` s. For constant targets, overshoot is the largest
    excursion beyond the final (steady) value in the direction of travel, as a fraction of the
    step, and settling time the first time after which every coordinate stays within 2 % of its
    step around that final value; the steady offset from the target is ``final_error``. For
    tracking, settling time is when the error stays within 1 mm / 1 mrad. A run cut short
    (``status`` other than ``ok``, e.g. ``interrupted``) is summarised up to where it ended.
    """
    acc = RunSummary(scenario)
    acc.update(result)
    return acc.result(result, lambda: [(result.t, result.pose)])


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
        poses = sc.pose0 + s * (np.asarray(sc.trajectory.target, float) - sc.pose0)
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
