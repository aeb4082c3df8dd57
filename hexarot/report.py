"""``hexarot reproduce``: all of section V, in parallel, into a Markdown report with figures.

Every figure and number in the report comes from the runs it makes; the paper's claims stand
beside them as hypotheses, each marked as holding or not. The runs and the figures are made
here; the report's text, from the runs' summaries, by :mod:`hexarot.report_text`.
"""

from __future__ import annotations

import dataclasses
import json
import os
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from .closed_loop import POSE_NAMES
from .control import SlidingModeGains
from .studies import (
    ROBUST_CONTROLLERS,
    ROBUSTNESS_MASSES,
    SCENARIOS,
    TORQUE_LIMIT,
    run_scenario,
    sag_estimate,
    summarize,
    torque_profile,
)

__all__ = ["Run", "reproduce", "robustness_sweep", "run_many", "RESULTS_TABLE_START",
           "RESULTS_TABLE_END"]

RESULTS_TABLE_START = "<!-- results-table:start -->"
RESULTS_TABLE_END = "<!-- results-table:end -->"
#: K values tried, smallest first, when the paper's gains cannot hold the heavy plants
K_LADDER = (100.0, 150.0, 200.0, 300.0, 400.0, 600.0, 800.0, 1200.0)


@dataclasses.dataclass(frozen=True)
class Run:
    """One closed-loop run to make (picklable: runs go to worker processes)."""

    scenario: str
    controller: str = "smc"
    platform_mass: float = 6.0
    rate: float | None = 1000.0
    k: float = 100.0
    phi: float = 0.5
    duration: float | None = None
    integrator: str = "rk4"
    switching: str = "sat"
    lam: float = 10.0
    #: motor torque limit, N m (None: unlimited)
    torque_limit: float | None = None
    #: sensor noise standard deviations (m or rad; m/s or rad/s) and the measurement delay
    #: (control samples)
    pose_noise: float = 0.0
    rate_noise: float = 0.0
    delay: int = 0

    @property
    def key(self) -> str:
        rate = "cont" if self.rate is None else f"{self.rate:g}Hz"
        if self.controller in ROBUST_CONTROLLERS:  # (the paper law's gains do not apply)
            sw = ""
            head = f"{self.scenario}-{self.controller}-{self.platform_mass:g}kg-{rate}"
        else:
            sw = "" if self.switching == "sat" else f"-{self.switching}"
            sw += "" if self.lam == 10.0 else f"-lam{self.lam:g}"
            head = (f"{self.scenario}-{self.controller}-{self.platform_mass:g}kg-{rate}"
                    f"-K{self.k:g}-phi{self.phi:g}")
        if self.torque_limit is not None:
            sw += f"-lim{self.torque_limit:g}"
        if self.pose_noise or self.rate_noise:
            sw += f"-noise{self.pose_noise:g},{self.rate_noise:g}"
        if self.delay:
            sw += f"-delay{self.delay:d}"
        return head + sw


#: set in each worker process by :func:`_init_worker`: a flag shared with the parent, raised
#: when the sweep is interrupted
_WORKER_STOP = None


def _init_worker(flag) -> None:
    """Worker start-up: runs poll the shared ``flag``; a signal to the worker raises it too
    (Ctrl-C in a terminal reaches every process of the group), so no worker dies mid-run."""
    import signal

    global _WORKER_STOP
    _WORKER_STOP = flag

    def raise_flag(signum, frame):
        flag.value = 1

    signal.signal(signal.SIGINT, raise_flag)
    signal.signal(signal.SIGTERM, raise_flag)


def _worker_stop() -> bool:
    return _WORKER_STOP is not None and bool(_WORKER_STOP.value)


def _execute(run: Run, stop=None):
    from .robot import load

    model = load()
    plant = model if run.platform_mass == model.geometry.platform_mass else load(
        platform_mass=run.platform_mass)
    gains = SlidingModeGains(lam=run.lam, k=run.k, phi=run.phi, switching=run.switching)
    extra = {}
    if run.pose_noise or run.rate_noise:
        extra.update(pose_noise=run.pose_noise, rate_noise=run.rate_noise)
    if run.delay:
        extra["delay"] = run.delay
    res = run_scenario(run.scenario, plant=plant, model=model, controller=run.controller,
                       switching=run.switching, gains=gains, rate=run.rate,
                       duration=run.duration, integrator=run.integrator,
                       torque_limit=run.torque_limit, stop=stop or _worker_stop, **extra)
    return run, res, summarize(res, run.scenario)


def run_many(runs, jobs: int | None = None, stop=None, on_result=None):
    """Run ``runs`` on ``jobs`` processes (default: every core); returns ``{key: (run, result,
    summary)}`` in the order given.

    ``stop()`` (polled) interrupts the sweep: runs under way end at their next sample with
    status ``interrupted``, runs not started are left out of the result. ``on_result(run,
    result, summary)`` is called as each run finishes (e.g. to save it at once).
    """
    import concurrent.futures as cf
    import multiprocessing

    runs = list(runs)
    jobs = jobs or os.cpu_count() or 1
    done: dict = {}

    def keep(item):
        done[item[0].key] = item
        if on_result is not None:
            on_result(*item)

    if jobs == 1:
        for r in runs:
            if stop is not None and stop():
                break
            keep(_execute(r, stop))
    else:
        flag = multiprocessing.RawValue("b", 0)
        with ProcessPoolExecutor(max_workers=jobs, initializer=_init_worker,
                                 initargs=(flag,)) as pool:
            pending = {pool.submit(_execute, r) for r in runs}
            while pending:
                finished, pending = cf.wait(pending, timeout=0.2,
                                            return_when=cf.FIRST_COMPLETED)
                for f in finished:
                    if not f.cancelled():
                        keep(f.result())
                if stop is not None and stop() and not flag.value:
                    flag.value = 1  # runs under way stop at their next sample
                    for f in pending:
                        f.cancel()
    return {r.key: done[r.key] for r in runs if r.key in done}


NOT_RUN = "not run (the sweep was interrupted)"


def run_state(summary: dict) -> tuple[str, str]:
    """How a run ended, as ``(kind, phrase)``: kind is "completed" (ran its duration,
    shortened ones too), "ended early", "interrupted" or "not run"."""
    if summary["status"] == NOT_RUN:
        return "not run", NOT_RUN
    if summary["cause"] == "interrupted":
        return "interrupted", f"interrupted at t = {summary['duration_s']:g} s"
    if summary["status"] == "ok":
        return "completed", "completed"
    return "ended early", f"ended early: {summary['status']}"


def robustness_sweep(out: str | Path, scenarios=("step", "circle"), masses=ROBUSTNESS_MASSES,
                     controller: str = "smc", k: float = 100.0, phi: float = 0.5,
                     lam: float = 10.0, switching: str = "sat",
                     rate: float | None = 1000.0, duration: float | None = None,
                     integrator: str = "ab2", jobs: int | None = None,
                     stop=None, torque_limit: float | None = None) -> list[dict]:
    """The robustness study: each scenario with every plant mass under the 6 kg model, on
    every core. Writes ``out/SCENARIO_MASSkg/{trajectory.csv, summary.json}`` as each run
    finishes, and the error figures per coordinate (Figs. 5-10); returns the summaries in
    the order scenario, mass; ``torque_limit`` (N m) limits the motors. After ``stop()``
    (see :func:`run_many`) the runs under way are kept as ``interrupted`` and those not
    started get ``status`` :data:`NOT_RUN`."""
    from .plotting import plot_mass_sweep, save_figure

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    runs = [Run(s, controller=controller, platform_mass=float(m), rate=rate, k=k, phi=phi,
                duration=duration, integrator=integrator, lam=lam, switching=switching,
                torque_limit=torque_limit)
            for s in scenarios for m in masses]

    def save(run, res, summary):
        folder = out / f"{run.scenario}_{run.platform_mass:g}kg"
        folder.mkdir(exist_ok=True)
        res.write_csv(folder / "trajectory.csv")
        (folder / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")

    results = run_many(runs, jobs, stop=stop, on_result=save)
    summaries = []
    for run in runs:
        if run.key in results:
            summaries.append(results[run.key][2])
        else:
            summaries.append({"scenario": run.scenario, "platform_mass_kg": run.platform_mass,
                              "status": NOT_RUN, "cause": "interrupted", "completed": False})
    for scen in scenarios:
        by_mass = {r.platform_mass: results[r.key][1] for r in runs
                   if r.scenario == scen and r.key in results}
        if not by_mass:
            continue
        for i, name in enumerate(POSE_NAMES):
            save_figure(plot_mass_sweep(by_mass, i, SCENARIOS[scen].transient),
                        out / f"{scen}_{name}.png")
    return summaries


def _step_ok(summary: dict) -> bool:
    """A step run 'holds' the paper's claim when it completes, comes to rest and shows no
    overshoot (< 1 % of the step beyond its final value, in every coordinate)."""
    if not summary["completed"] or summary["overshoot"] is None:
        return False
    return all(v < 0.01 for v in summary["overshoot"].values()) and bool(summary["at_rest"])


#: sensor noise of the robust studies' noisy runs: pose (m, rad) and rate (m/s, rad/s)
#: standard deviations, and the measurement delay (control samples)
NOISE = (1e-5, 1e-3, 1)
#: the Monte-Carlo certificates the report quotes, written by ``hexarot montecarlo SCENARIO
#: --runs 1000 --controller C --out OUT/montecarlo_SCENARIO_C`` (too long for ``reproduce``)
MONTECARLO = tuple((s, c) for s in ("step",) for c in ("smc", *ROBUST_CONTROLLERS))


def robust_run(scenario: str, controller: str, platform_mass: float, dur,
               noisy: bool = False) -> Run:
    """One run of the robust studies: motors limited to :data:`TORQUE_LIMIT`, and with
    ``noisy`` the sensor noise and delay of :data:`NOISE`."""
    pn, rn, delay = NOISE if noisy else (0.0, 0.0, 0)
    return Run(scenario, controller=controller, platform_mass=platform_mass,
               torque_limit=TORQUE_LIMIT, duration=dur(scenario), pose_noise=pn,
               rate_noise=rn, delay=delay)


def robust_runs(masses, dur) -> list[Run]:
    """The robust studies: the paper's law and each robust law on the step and the circle at
    every mass under the 6 kg model, motors limited to :data:`TORQUE_LIMIT`; and at 6 and 60 kg
    with sensor noise and a one-sample delay (:data:`NOISE`)."""
    laws = ("smc", *ROBUST_CONTROLLERS)
    runs = [robust_run(s, c, m, dur) for c in laws for s in ("step", "circle") for m in masses]
    runs += [robust_run(s, c, m, dur, noisy=True) for c in laws for s in ("step", "circle")
             for m in (6.0, 60.0)]
    return runs


def _montecarlo_summaries(out: Path) -> dict:
    """``{(scenario, controller): summary}`` of the Monte-Carlo runs found under ``out``."""
    found = {}
    for scen, c in MONTECARLO:
        path = out / f"montecarlo_{scen}_{c}" / "summary.json"
        if path.is_file():
            found[(scen, c)] = json.loads(path.read_text())
    return found


def _interrupted(runs, results) -> bool:
    return any(r.key not in results or results[r.key][2]["cause"] == "interrupted"
               for r in runs)


def reproduce(out: str | Path = "results/reproduce", jobs: int | None = None,
              quick: bool = False, log=print, stop=None) -> Path:
    """Run section V and write ``out/report.md`` with its figures; returns the report path.

    ``quick`` shortens every run (for tests of the pipeline; its figures are not the paper's).
    Each run's summary is added to ``out/summaries.json`` as it finishes. After ``stop()``
    (polled; see :func:`run_many`) the runs under way end as ``interrupted``, the others are
    not started, and ``report.md`` lists every run with its status instead (no figures).
    """
    from .report_text import _report_text, _write_interrupted_report
    from .robot import load

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    dur = (lambda name: 0.3) if quick else (lambda name: None)
    masses = (6.0, 60.0) if quick else ROBUSTNESS_MASSES
    base, planned = _planned_runs(masses, dur)
    log(f"running {len(planned)} closed-loop simulations on "
        f"{jobs or os.cpu_count()} processes ...")
    finished: dict[str, dict] = {}

    def save(run, _res, summary):  # every finished run is on disk at once
        finished[run.key] = summary
        (out / "summaries.json").write_text(json.dumps(finished, indent=2))

    results = run_many(planned, jobs, stop=stop, on_result=save)
    if _interrupted(planned, results):
        return _write_interrupted_report(out, planned, results, log)
    chosen_k, ladder_rows, stopped = _k_ladder(results, masses, dur, quick, jobs, stop, save,
                                               log)
    if stopped is not None:
        return _write_interrupted_report(out, planned + stopped, results, log)
    _run_figures(out, results, base, masses, dur)
    model = load()
    profiles = _torque_profiles(out, model, quick)
    sag_rows = _sag_rows(model, results, masses, dur)
    _robust_figures(out, results, dur)
    summaries = {k: v[2] for k, v in results.items()}
    (out / "summaries.json").write_text(json.dumps(summaries, indent=2))
    text = _report_text(results, masses, dur, chosen_k, ladder_rows, sag_rows, profiles, quick,
                        _montecarlo_summaries(out))
    path = out / "report.md"
    path.write_text(text)
    log(f"wrote {path}")
    return path


def _planned_runs(masses, dur) -> tuple[list[Run], list[Run]]:
    """The runs of section V: ``(base, planned)``, ``base`` the paper's circle and rotation
    studies (plant = model) and ``planned`` them, the robustness study at every mass and the
    comparisons (baselines, switching functions, the robust laws)."""
    base = [
        Run("circle", duration=dur("circle")),
        Run("rotation", duration=dur("rotation")),
        Run("rotation", rate=4000.0, duration=dur("rotation")),
        Run("rotation", rate=None, duration=dur("rotation"), integrator="rk4"),
        Run("circle", rate=None, duration=dur("circle"), integrator="rk4"),
    ]
    robust = [Run(s, platform_mass=m, duration=dur(s)) for s in ("step", "circle") for m in masses]
    compare = [Run("step", controller=c, platform_mass=m, duration=dur("step"))
               for c in ("ctc", "pd") for m in (6.0, 60.0)]
    compare += [Run("circle", switching=sw, duration=dur("circle")) for sw in ("sign", "tanh")]
    compare += robust_runs(masses, dur)
    return base, base + robust + compare


def _k_ladder(results, masses, dur, quick, jobs, stop, save, log):
    """The smallest K (paper's Lambda and Phi) that holds every mass on the step, if the
    paper's gains do not: ``(chosen_k, ladder_rows, stopped)``, ``chosen_k`` None when no K of
    :data:`K_LADDER` does, ``ladder_rows`` ``(k, [holds at each mass])`` per K tried. The
    ladder's runs are added to ``results``; ``stopped``: the runs of the K under way when the
    sweep was interrupted (else None)."""
    step_ok = {m: _step_ok(results[Run("step", platform_mass=m, duration=dur("step")).key][2])
               for m in masses}
    chosen_k, ladder_rows = 100.0, []
    if not all(step_ok.values()) and not quick:  # (shortened runs cannot settle)
        for k in K_LADDER[1:]:
            runs = [Run("step", platform_mass=m, k=k, duration=dur("step")) for m in masses]
            rk = run_many(runs, jobs, stop=stop, on_result=save)
            results.update(rk)
            if _interrupted(runs, rk):
                return chosen_k, ladder_rows, runs
            oks = [_step_ok(rk[r.key][2]) for r in runs]
            ladder_rows.append((k, oks))
            log(f"  K = {k:g}: step holds at {sum(oks)}/{len(oks)} masses")
            if all(oks):
                chosen_k = k
                break
        else:
            chosen_k = None
    return chosen_k, ladder_rows, None


def _run_figures(out: Path, results, base, masses, dur) -> None:
    """The figures of the runs: the circle's and the rotation's (plant = model), the
    robustness study's per coordinate, sliding mode against computed torque, and the
    switching functions' torques."""
    from .plotting import (
        plot_compare,
        plot_mass_sweep,
        plot_switching,
        save_figure,
        save_scenario_figures,
    )

    for r in base[:2]:
        res = results[r.key][1]
        save_scenario_figures(res, out / r.scenario, SCENARIOS[r.scenario].transient)
    for scen in ("step", "circle"):
        by_mass = {m: results[Run(scen, platform_mass=m, duration=dur(scen)).key][1]
                   for m in masses}
        for i, name in enumerate(POSE_NAMES):
            save_figure(plot_mass_sweep(by_mass, i, SCENARIOS[scen].transient),
                        out / f"robustness_{scen}_{name}.png")
    labelled = {f"{c} (plant {m:g} kg)": results[Run("step", controller=c, platform_mass=m,
                                                      duration=dur("step")).key][1]
                for c in ("smc", "ctc") for m in (6.0, 60.0)}
    for i, name in ((2, "Z"), (3, "theta")):
        save_figure(plot_compare(labelled, i, "step: sliding mode against computed torque",
                                 transient=SCENARIOS["step"].transient),
                    out / f"smc_vs_ctc_{name}.png")
    sw_runs = {sw: results[Run("circle", switching=sw, duration=dur("circle")).key][1]
               for sw in ("sat", "sign", "tanh")}
    save_figure(plot_switching(sw_runs, 0, SCENARIOS["circle"].transient,
                               "circle: motor 1 torque by switching function"),
                out / "switching_torque.png")


def _torque_profiles(out: Path, model, quick: bool) -> dict:
    """The inverse-dynamics torques along each study (``{study: profile}``), and their
    figures."""
    from .plotting import plot_torque_profile, save_figure

    profiles = {}
    for scen in ("circle", "rotation", "step"):
        prof = torque_profile(model, scen, samples=201 if quick else 801)
        profiles[scen] = prof
        save_figure(plot_torque_profile(prof, f"inverse-dynamics torques, {scen}"),
                    out / f"torques_{scen}.png")
    return profiles


def _sag_rows(model, results, masses, dur) -> list[tuple]:
    """The sag: analytic against simulated, per mass (constant-target runs at the step
    target): ``(mass, estimate, simulated Z offset or None, summary)``."""
    from .robot import load

    sag_rows = []
    target = SCENARIOS["step"].target
    for m in masses:
        s = results[Run("step", platform_mass=m, duration=dur("step")).key][2]
        est = sag_estimate(model, load(platform_mass=m), target)
        sim = s["final_error"]["Z"] if s["completed"] and s["final_error"] else None
        sag_rows.append((m, est, sim, s))
    return sag_rows


def _robust_figures(out: Path, results, dur) -> None:
    """The error figures of the paper's law and the robust laws at 6 and 60 kg, motors
    limited."""
    from .plotting import plot_error_magnitude, save_figure

    for scen, i, name in (("step", 2, "Z"), ("circle", 0, "X")):
        labelled = {f"{c} (plant {m:g} kg)": results[robust_run(scen, c, m, dur).key][1]
                    for c in ("smc", *ROBUST_CONTROLLERS) for m in (6.0, 60.0)}
        save_figure(plot_error_magnitude(
            labelled, i, f"{scen}: the paper's law and the robust laws, {TORQUE_LIMIT:g} N m "
            "limit", transient=SCENARIOS[scen].transient), out / f"robust_{scen}_{name}.png")
