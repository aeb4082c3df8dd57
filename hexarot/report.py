"""``hexarot reproduce``: all of section V, in parallel, into a Markdown report with figures.

Every figure and number in the report comes from the runs it makes; the paper's claims stand
beside them as hypotheses, each marked as holding or not.
"""

from __future__ import annotations

import dataclasses
import json
import os
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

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


#: printed values below this (in their printed unit) are round-off: shown as a bound, so that
#: the tables do not change with the last bits of the arithmetic
ROUND_OFF = 1e-8


def _fmt(x, unit="", scale=1.0, digits=4):
    if x is None:
        return "n/a"
    if abs(scale * x) < ROUND_OFF:
        return f"< {ROUND_OFF:g}{unit}"
    return f"{scale * x:.{digits}g}{unit}"


def _step_ok(summary: dict) -> bool:
    """A step run 'holds' the paper's claim when it completes, comes to rest and shows no
    overshoot (< 1 % of the step beyond its final value, in every coordinate)."""
    if not summary["completed"] or summary["overshoot"] is None:
        return False
    return all(v < 0.01 for v in summary["overshoot"].values()) and bool(summary["at_rest"])


def reproduce(out: str | Path = "results/reproduce", jobs: int | None = None,
              quick: bool = False, log=print, stop=None) -> Path:
    """Run section V and write ``out/report.md`` with its figures; returns the report path.

    ``quick`` shortens every run (for tests of the pipeline; its figures are not the paper's).
    Each run's summary is added to ``out/summaries.json`` as it finishes. After ``stop()``
    (polled; see :func:`run_many`) the runs under way end as ``interrupted``, the others are
    not started, and ``report.md`` lists every run with its status instead (no figures).
    """
    from .plotting import (
        plot_compare,
        plot_error_magnitude,
        plot_mass_sweep,
        plot_switching,
        plot_torque_profile,
        save_figure,
        save_scenario_figures,
    )
    from .robot import load

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    dur = (lambda name: 0.3) if quick else (lambda name: None)
    masses = (6.0, 60.0) if quick else ROBUSTNESS_MASSES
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
    log(f"running {len(base) + len(robust) + len(compare)} closed-loop simulations on "
        f"{jobs or os.cpu_count()} processes ...")
    finished: dict[str, dict] = {}

    def save(run, _res, summary):  # every finished run is on disk at once
        finished[run.key] = summary
        (out / "summaries.json").write_text(json.dumps(finished, indent=2))

    planned = base + robust + compare
    results = run_many(planned, jobs, stop=stop, on_result=save)
    if _interrupted(planned, results):
        return _write_interrupted_report(out, planned, results, log)

    # the smallest K (paper's Lambda and Phi) that holds every mass on the step, if needed
    step_ok = {m: _step_ok(results[Run("step", platform_mass=m, duration=dur("step")).key][2])
               for m in masses}
    chosen_k, ladder_rows = 100.0, []
    if not all(step_ok.values()) and not quick:  # (shortened runs cannot settle)
        for k in K_LADDER[1:]:
            runs = [Run("step", platform_mass=m, k=k, duration=dur("step")) for m in masses]
            rk = run_many(runs, jobs, stop=stop, on_result=save)
            results.update(rk)
            if _interrupted(runs, rk):
                return _write_interrupted_report(out, planned + runs, results, log)
            oks = [_step_ok(rk[r.key][2]) for r in runs]
            ladder_rows.append((k, oks))
            log(f"  K = {k:g}: step holds at {sum(oks)}/{len(oks)} masses")
            if all(oks):
                chosen_k = k
                break
        else:
            chosen_k = None
    # figures
    figs: dict[str, list[Path]] = {}
    for r in base[:2]:
        res = results[r.key][1]
        figs[r.scenario] = save_scenario_figures(res, out / r.scenario,
                                                 SCENARIOS[r.scenario].transient)
    for scen in ("step", "circle"):
        by_mass = {m: results[Run(scen, platform_mass=m, duration=dur(scen)).key][1]
                   for m in masses}
        figs[f"robustness_{scen}"] = [
            save_figure(plot_mass_sweep(by_mass, i, SCENARIOS[scen].transient),
                        out / f"robustness_{scen}_{name}.png")
            for i, name in enumerate(POSE_NAMES)]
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
    model = load()
    profiles = {}
    for scen in ("circle", "rotation", "step"):
        prof = torque_profile(model, scen, samples=201 if quick else 801)
        profiles[scen] = prof
        save_figure(plot_torque_profile(prof, f"inverse-dynamics torques, {scen}"),
                    out / f"torques_{scen}.png")
    # sag: analytic against simulated, per mass (constant-target runs at the step target)
    sag_rows = []
    target = np.asarray(SCENARIOS["step"].trajectory.target)
    for m in masses:
        s = results[Run("step", platform_mass=m, duration=dur("step")).key][2]
        est = sag_estimate(model, load(platform_mass=m), target)
        sim = s["final_error"]["Z"] if s["completed"] and s["final_error"] else None
        sag_rows.append((m, est, sim, s))
    for scen, i, name in (("step", 2, "Z"), ("circle", 0, "X")):
        labelled = {f"{c} (plant {m:g} kg)": results[robust_run(scen, c, m, dur).key][1]
                    for c in ("smc", *ROBUST_CONTROLLERS) for m in (6.0, 60.0)}
        save_figure(plot_error_magnitude(
            labelled, i, f"{scen}: the paper's law and the robust laws, {TORQUE_LIMIT:g} N m "
            "limit", transient=SCENARIOS[scen].transient), out / f"robust_{scen}_{name}.png")
    summaries = {k: v[2] for k, v in results.items()}
    (out / "summaries.json").write_text(json.dumps(summaries, indent=2))
    text = _report_text(results, masses, dur, chosen_k, ladder_rows, sag_rows, profiles, quick,
                        _montecarlo_summaries(out))
    path = out / "report.md"
    path.write_text(text)
    log(f"wrote {path}")
    return path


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


def _robust_ok(s: dict, scen: str) -> bool:
    """Issue 12's targets: step: completed, at rest, overshoot < 0.1 %, error after the
    transient < 0.3 mm and < 2e-5 rad; circle: completed, position error < 0.3 mm."""
    if not s["completed"] or s["max_position_error_m"] is None:
        return False
    if scen == "circle":
        return s["max_position_error_m"] < 3e-4
    over = _worst_overshoot(s)
    return (bool(s["at_rest"]) and over is not None and over < 1e-3
            and s["max_position_error_m"] < 3e-4 and s["max_orientation_error_rad"] < 2e-5)


def _worst_overshoot(s: dict) -> float | None:
    """The largest overshoot over the coordinates (fraction of the step), None if none."""
    return max(s["overshoot"].values()) if s["overshoot"] else None


def _peak_torque(s: dict) -> float | None:
    """The largest motor torque of the run (N m), None if none was applied."""
    return max(s["peak_torque_Nm"]) if s["peak_torque_Nm"] else None


def _chattering(s: dict) -> float | None:
    """Motor-mean total variation of the torque per second (N m/s)."""
    return float(np.mean(s["chattering_Nm_per_s"])) if s["chattering_Nm_per_s"] else None


def robust_rows(results, dur, masses, montecarlo=None) -> list[str]:
    """The results table's rows for the robust laws (issue 12's targets)."""
    def get(scen, c, m):
        return results[robust_run(scen, c, m, dur).key][2]

    rows = []
    paper6 = {scen: _chattering(results[Run(scen, duration=dur(scen)).key][2])
              for scen in ("step", "circle")}
    for c in ROBUST_CONTROLLERS:
        for scen, what in (("step", "no overshoot (< 0.1 %), at rest, error < 0.3 mm and "
                                    "< 2e-5 rad after 1.5 s"),
                           ("circle", "position error < 0.3 mm after 1 s")):
            runs = {m: get(scen, c, m) for m in masses}
            shortened = any(x["status"] == "ok" and not x["completed"] for x in runs.values())
            worst_p = max((x["max_position_error_m"] or np.inf) if x["completed"] else np.inf
                          for x in runs.values())
            worst_o = max((x["max_orientation_error_rad"] or np.inf) if x["completed"]
                          else np.inf for x in runs.values())
            extra = ""
            if scen == "step":
                overs = [o for x in runs.values() if (o := _worst_overshoot(x)) is not None]
                extra = f", overshoot <= {_fmt(max(overs) if overs else None, ' %', 100)}"
            ok = all(_robust_ok(x, scen) for x in runs.values())
            verdict = ("n/a (shortened run)" if shortened else
                       "holds" if ok else "**does not hold**")
            worst = ("a run ended early" if not np.isfinite(worst_p) else
                     f"worst {_fmt(worst_p, ' mm', 1e3)}, {_fmt(worst_o, ' rad')}{extra}")
            rows.append(f"| (robust) {c}, {scen} at every mass {masses[0]:g}-{masses[-1]:g} kg, "
                        f"{TORQUE_LIMIT:g} N m limit: {what} | {worst} | "
                        f"{verdict} |")
        chats = {scen: _chattering(get(scen, c, 6.0)) for scen in ("step", "circle")}
        short = not get("step", c, 6.0)["completed"]
        ok = all(chats[k] is not None and paper6[k] is not None and chats[k] <= 2 * paper6[k]
                 for k in chats)
        verdict = "n/a (shortened run)" if short else "holds" if ok else "**does not hold**"
        versus = ", ".join(f"{k}: {_fmt(chats[k], digits=3)} vs {_fmt(paper6[k], digits=3)} "
                           "N m/s" for k in chats)
        rows.append(f"| (robust) {c}: chattering of tau at 6 kg <= 2x the paper's sat law | "
                    f"{versus} | {verdict} |")
    for (scen, c), mc in (montecarlo or {}).items():
        p = mc["metrics"]["max_position_error_m"]
        o = mc["metrics"]["max_orientation_error_rad"]
        rows.append(f"| (Monte-Carlo) {c}, {scen}, {mc['runs']} runs over the uncertainty set, "
                    f"{mc['torque_limit_Nm']:g} N m limit: errors after the transient | "
                    f"median {_fmt(p['p50'], ' mm', 1e3, 3)}, 99 % "
                    f"{_fmt(p['p99'], ' mm', 1e3, 3)}, worst {_fmt(p['worst'], ' mm', 1e3, 3)} "
                    f"(orientation: median {_fmt(o['p50'], ' rad', digits=3)}, worst "
                    f"{_fmt(o['worst'], ' rad', digits=3)}); ended early "
                    f"{100 * mc['failure_rate']:.3g} %, errors over "
                    f"{mc['metrics']['max_position_error_m']['n']} completed | see the report |")
    return rows


def _interrupted(runs, results) -> bool:
    return any(r.key not in results or results[r.key][2]["cause"] == "interrupted"
               for r in runs)


def _write_interrupted_report(out: Path, runs, results, log) -> Path:
    """``report.md`` of an interrupted reproduction: every planned run and what became of it
    (the finished runs' summaries are in ``summaries.json``)."""
    lines = ["# hexarot: section V of Jafarinasab et al. (2011), reproduced", "",
             "> **interrupted**: the reproduction was stopped before every run had finished. "
             "The runs that finished are kept (`summaries.json`); the table says which were "
             "interrupted and which were not run. No figures or claims are drawn from a "
             "partial set.", "",
             "| run | status | simulated (s) | max position error | max orientation error |",
             "| --- | --- | --- | --- | --- |"]
    counts = {"completed": 0, "ended early": 0, "interrupted": 0, "not run": 0}
    for r in runs:
        if r.key not in results:
            counts["not run"] += 1
            lines.append(f"| {r.key} | not run | - | - | - |")
            continue
        s = results[r.key][2]
        kind, state = run_state(s)
        counts[kind] += 1
        lines.append(f"| {r.key} | {state} | {s['duration_s']:g} | "
                     f"{_fmt(s['max_position_error_m'], ' mm', 1e3)} | "
                     f"{_fmt(s['max_orientation_error_rad'], ' rad')} |")
    lines += ["", ", ".join(f"{v} {k}" for k, v in counts.items()) + "."]
    path = out / "report.md"
    path.write_text("\n".join(lines) + "\n")
    log(f"interrupted: wrote {path} ({', '.join(f'{v} {k}' for k, v in counts.items())})")
    return path


def results_table(results, dur, masses, chosen_k=100.0, ladder_rows=(), montecarlo=None) -> str:
    """The paper's claims beside hexarot's figures (also kept in the README)."""
    c = results[Run("circle", duration=dur("circle")).key][2]
    r1 = results[Run("rotation", duration=dur("rotation")).key][2]
    r4 = results[Run("rotation", rate=4000.0, duration=dur("rotation")).key][2]
    rc = results[Run("rotation", rate=None, duration=dur("rotation"), integrator="rk4").key][2]
    cc = results[Run("circle", rate=None, duration=dur("circle"), integrator="rk4").key][2]
    steps = {m: results[Run("step", platform_mass=m, duration=dur("step")).key][2]
             for m in masses}

    def holds(ok, *summaries):
        # a run shortened on purpose (--quick) ran fine but too briefly for any verdict
        if any(x["status"] == "ok" and not x["completed"] for x in summaries):
            return "n/a (shortened run)"
        return "holds" if ok else "**does not hold**"

    rows = [
        "| claim of the paper | hexarot (default geometry, paper's gains) | verdict |",
        "| --- | --- | --- |",
        f"| circle: steady-state position error < 0.3 mm | "
        f"{_fmt(c['max_position_error_m'], ' mm', 1e3)} at 1 kHz ZOH | "
        f"{holds(c['completed'] and c['max_position_error_m'] < 3e-4, c)} |",
        f"| circle: orientation errors 'almost zero', and < 2e-5 rad (conclusion) | "
        f"{_fmt(c['max_orientation_error_rad'], ' rad')} at 1 kHz, "
        f"{_fmt(cc['max_orientation_error_rad'], ' rad')} continuous | "
        f"1 kHz: {holds(c['completed'] and c['max_orientation_error_rad'] < 2e-5, c)}; "
        f"continuous: {holds(cc['completed'] and cc['max_orientation_error_rad'] < 2e-5, cc)} |",
        f"| rotation: steady-state orientation error < 2e-5 rad | "
        f"{_fmt(r1['max_orientation_error_rad'], ' rad')} at 1 kHz, "
        f"{_fmt(r4['max_orientation_error_rad'], ' rad')} at 4 kHz, "
        f"{_fmt(rc['max_orientation_error_rad'], ' rad')} continuous | "
        f"1 kHz: {holds(r1['completed'] and r1['max_orientation_error_rad'] < 2e-5, r1)}; "
        f"4 kHz: {holds(r4['completed'] and r4['max_orientation_error_rad'] < 2e-5, r4)} |",
    ]
    for m, s in steps.items():
        over = _worst_overshoot(s)
        fz = s["final_error"]["Z"] if s["final_error"] else None
        rows.append(
            f"| step at {m:g} kg: no overshoot, comes to rest | "
            + (f"overshoot {_fmt(over, ' %', 100)}, settles in "
               f"{_fmt(s['settling_time_s'], ' s')}, steady Z offset {_fmt(fz, ' mm', 1e3)}"
               if s["completed"] else f"stopped: {s['status']}" if s["status"] != "ok"
               else f"shortened to {s['duration_s']:g} s")
            + f" | {holds(_step_ok(s), s)} |")
    heavy = {m: s for m, s in steps.items() if m > 6.0}
    errs = ", ".join(f"{m:g} kg: " + (_fmt(s["max_position_error_m"], " mm", 1e3)
                                      if s["completed"] else "stopped"
                                      if s["status"] != "ok" else "shortened")
                     for m, s in heavy.items())
    ok = all(s["completed"] and s["max_position_error_m"] < 3e-4 for s in heavy.values())
    rows.append(f"| tracking error < 0.3 mm 'even in the case of parameter uncertainties' (step, "
                f"heavier plants, after {SCENARIOS['step'].transient:g} s) | {errs} | "
                f"{holds(ok, *heavy.values())} |")
    rows += robust_rows(results, dur, masses, montecarlo)
    if ladder_rows:
        rows.append(
            "| (hexarot) smallest change that holds the step at every mass | "
            + (f"K = {chosen_k:g} (Lambda = 10, Phi = 0.5 kept)" if chosen_k
               else "none on the K ladder") + " | see the report |")
    return "\n".join(rows)


def _report_text(results, masses, dur, chosen_k, ladder_rows, sag_rows, profiles, quick,
                 montecarlo=None) -> str:
    lines = ["# hexarot: section V of Jafarinasab et al. (2011), reproduced", ""]
    if quick:
        lines += ["> **quick run**: every simulation was shortened; not the paper's figures.", ""]
    lines += [
        "Plant = model unless stated; controller at 1 kHz with a zero-order hold (4 kHz runs: "
        "plant step 0.25 ms); plant integrated by RK4 at 1 ms (its errors agree with RK4 at "
        "0.25 ms to 3 digits; continuous-control runs evaluate the controller at every RK4 "
        "stage). Gains: Lambda = 10 I, K = 100 I, Phi = 0.5, saturation. Steady-state metrics "
        "exclude each study's transient window (circle, rotation: the first 1 s, which starts "
        "at rest; step: 1.5 s). Step overshoot is measured beyond the final value; the steady "
        "offset from the target is reported apart. On every figure the shaded band is that "
        "transient window.", "",
        "## The paper's claims beside hexarot's figures", "",
        RESULTS_TABLE_START, results_table(results, dur, masses, chosen_k, ladder_rows,
                                           montecarlo),
        RESULTS_TABLE_END, "",
        "## Circle (Table II, Figs. 2-3)", "",
        "![path](circle/path.png) ![errors](circle/position_errors.png)", "",
        "## Rotation (Table III, Fig. 4)", "",
        "![errors](rotation/orientation_errors.png)", "",
        "| run | max position error | max orientation error | peak torque (N m) |",
        "| --- | --- | --- | --- |",
    ]
    for key, (run, _res, s) in results.items():
        if run.platform_mass == 6.0 and run.k == 100.0 and run.controller == "smc" and \
                run.scenario in ("circle", "rotation"):
            peak = _peak_torque(s)
            lines.append(f"| {key} ({run.integrator}) | "
                         f"{_fmt(s['max_position_error_m'], ' mm', 1e3)} | "
                         f"{_fmt(s['max_orientation_error_rad'], ' rad')} | {_fmt(peak)} |")
    lines += ["", "## Robustness (Figs. 5-10): platform mass 6-60 kg, model 6 kg", ""]
    lines += ["| scenario | plant mass (kg) | status | max pos. error after transient | "
              "max orient. error | overshoot (worst coordinate) | settling (s) | peak torque "
              "(N m) |", "| --- | --- | --- | --- | --- | --- | --- | --- |"]
    for scen in ("step", "circle"):
        for m in masses:
            s = results[Run(scen, platform_mass=m, duration=dur(scen)).key][2]
            over = _worst_overshoot(s)
            peak = _peak_torque(s)
            status = "completed" if s["completed"] else s["status"]
            lines.append(f"| {scen} | {m:g} | {status} | "
                         f"{_fmt(s['max_position_error_m'], ' mm', 1e3)} | "
                         f"{_fmt(s['max_orientation_error_rad'], ' rad')} | "
                         f"{_fmt(over, ' %', 100)} | {_fmt(s['settling_time_s'])} | "
                         f"{_fmt(peak)} |")
    lines += [""]
    for scen in ("step", "circle"):
        lines += [" ".join(f"![{scen} {n}](robustness_{scen}_{n}.png)" for n in POSE_NAMES), ""]
    lines += ["### Steady offset inside the boundary layer (step target, at rest)", "",
              "Inside the layer the law is a PD (Kp = K Lambda / Phi = 2000, Kd = Lambda + K / "
              "Phi = 210), so a heavier plant settles with the offset Phi M_bar_n^-1 (h_bar_n - "
              "h_bar_p) / (K Lambda).", "",
              "| plant mass (kg) | analytic Z offset (mm) | simulated Z offset (mm) |",
              "| --- | --- | --- |"]
    for m, est, sim, _s in sag_rows:
        lines.append(f"| {m:g} | {1e3 * est[2]:.2f} | "
                     f"{'n/a (run stopped)' if sim is None else f'{1e3 * sim:.2f}'} |")
    lines += ["", "### Smallest change that holds the heavy plants", ""]
    if quick:
        lines.append("Skipped in a quick run (shortened runs cannot settle).")
    elif not ladder_rows:
        lines.append("The paper's gains hold the step at every mass: no change needed.")
    else:
        lines += ["| K | step holds at masses |", "| --- | --- |"]
        for k, oks in ladder_rows:
            lines.append(f"| {k:g} | " + ", ".join(f"{m:g} kg: {'yes' if ok else 'no'}"
                                                  for m, ok in zip(masses, oks, strict=True))
                         + " |")
        lines.append("")
        lines.append(f"Smallest K (Lambda = 10, Phi = 0.5 kept) that holds every mass: "
                     f"**{chosen_k:g}**." if chosen_k else
                     "No K on the ladder holds every mass: the geometry or Phi must change.")
    lines += ["", "### Sliding mode against the baselines on the step", "",
              "Computed torque uses the SMC's boundary-layer gains (Kp = 2000, Kd = 210: matched "
              "bandwidth); motor PD gives each motor the same natural frequency and damping on "
              "the diagonal of the motor-space inertia at the nominal pose. Motor PD has no model "
              "of the closed chain: it drives each motor straight to the target's IK angle, and "
              "for a step this large the motor angles can pass through combinations for which "
              "the legs cannot close: the status column says where a run stopped.", "",
              "| controller | plant (kg) | status | final Z error (mm) | worst overshoot | "
              "peak torque (N m) |", "| --- | --- | --- | --- | --- | --- |"]
    for c in ("smc", "ctc", "pd"):
        for m in (6.0, 60.0):
            s = results[Run("step", controller=c, platform_mass=m, duration=dur("step")).key][2]
            over = _worst_overshoot(s)
            fz = s["final_error"]["Z"] if s["final_error"] else None
            peak = _peak_torque(s)
            lines.append(f"| {c} | {m:g} | {'completed' if s['completed'] else s['status']} | "
                         f"{_fmt(fz, ' mm', 1e3)} | {_fmt(over, ' %', 100)} | {_fmt(peak)} |")
    lines += ["", "![Z](smc_vs_ctc_Z.png) ![theta](smc_vs_ctc_theta.png)", "",
              "### Switching function (circle, plant = model)", "",
              "sign is eq. (21) as written (chattering on purpose); sat and tanh are the "
              "continuous approximations with Phi = 0.5.", "",
              "| switching | max position error | max orientation error | chattering, motor "
              "mean (N m/s) | peak torque (N m) |", "| --- | --- | --- | --- | --- |"]
    for sw in ("sat", "sign", "tanh"):
        s = results[Run("circle", switching=sw, duration=dur("circle")).key][2]
        chat = _chattering(s)
        peak = _peak_torque(s)
        lines.append(f"| {sw} | {_fmt(s['max_position_error_m'], ' mm', 1e3)} | "
                     f"{_fmt(s['max_orientation_error_rad'], ' rad')} | {_fmt(chat)} | "
                     f"{_fmt(peak)} |")
    lines += ["", "Top: sign against sat. Middle: sat (wide) and tanh (dashed) coincide after "
              "the reaching phase. Bottom: |tanh - sat| on a log scale.", "",
              "![switching](switching_torque.png)"]
    lines += _robust_section(results, dur, masses, montecarlo)
    lines += ["", "## Motor torques for sizing (inverse dynamics along each study)", "",
              "| study | peak per motor (N m) | RMS per motor (N m) |", "| --- | --- | --- |"]
    for scen, prof in profiles.items():
        lines.append(f"| {scen} | {', '.join(f'{x:.1f}' for x in prof['peak_Nm'])} | "
                     f"{', '.join(f'{x:.1f}' for x in prof['rms_Nm'])} |")
    lines += ["", " ".join(f"![{s}](torques_{s}.png)" for s in profiles), ""]
    return "\n".join(lines) + "\n"


def _robust_section(results, dur, masses, montecarlo) -> list[str]:
    """The report's section on the robust laws."""
    from .control import IntegralSlidingModeGains, SuperTwistingGains
    from .studies import torque_requirement

    need = torque_requirement(samples=201)
    st, ism = SuperTwistingGains(), IntegralSlidingModeGains()
    kp, ki, kd = ism.equivalent_pid()
    pn, rn, delay = NOISE
    header = ["| law | scenario | plant (kg) | status | max pos. error | max orient. error | "
              "worst overshoot | final error, worst (m or rad) | at rest | chattering (N m/s) | "
              "peak torque (N m) | saturated samples |",
              "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    lines = ["", "## Robust laws: platform mass 6-60 kg under the 6 kg model, motors limited", "",
             f"Motors limited to **{TORQUE_LIMIT:g} N m** (the URDF's rating): the 60 kg "
             f"platform needs {need['peak']:.0f} N m by inverse dynamics on the studies' "
             f"desired motions (circle {need['per_study']['circle']:.0f}, rotation "
             f"{need['per_study']['rotation']:.0f}, step as a 1 s quintic "
             f"{need['per_study']['step']:.0f}; holding the step target alone takes 155), a "
             f"margin of {need['margin']:.2f}. The paper's law runs beside the robust ones "
             "under the same limit. Both robust laws track the desired motion joined to the "
             "measured initial state by a 1 s quintic blend (hexarot.control.reference_blend), "
             "and use only the 6 kg model and the measurements.", "",
             f"* **sta**, super-twisting (Moreno's generalised form) on S = Lambda e + e_dot, "
             f"Lambda = {st.lam:g}: k1 = 1.5 sqrt(C/beta_min) = {st.k1:.3g}, k2 = 1.1 C/beta_min "
             f"= {st.k2:.3g} (Levant's rule, C = {st.c:g}, beta_min = {st.beta_min:g}), linear "
             f"terms mu = {st.mu:g}. C is tuned, not a bound of the perturbation's rate (up "
             "to 83-289 per coordinate on the 60 kg step): the linear terms carry the "
             f"rejection, and the law is a super-twisting one only within |S| < 1/mu^2 = "
             f"{1 / st.mu**2:.2g} m/s.",
             f"* **ismc**, integral sliding surface sigma = e_dot + 2 omega e + omega^2 int e, "
             f"omega = {ism.omega:g}, K = {ism.k:g}, Phi = {ism.phi:g}: a PID inside the layer "
             f"(Kp = {kp:.4g}, Ki = {ki:.4g}, Kd = {kd:.4g}), stable down to a plant gain "
             f"beta = {ism.stable_down_to():.3g} of the model's.", "",
             "The paper's law gets the raw step, as in the paper; the blend alone would not "
             "rescue it, since its sag is a steady state (the offset formula above), which no "
             "shaping of the reference changes.", "",
             *header]

    def row(c, scen, m, s, label=""):
        over = _worst_overshoot(s)
        fin = max(abs(v) for v in s["final_error"].values()) if s["final_error"] else None
        peak = _peak_torque(s)
        status = "completed" if s["completed"] else s["status"]
        rest = "-" if s["at_rest"] is None else ("yes" if s["at_rest"] else "no")
        return (f"| {c}{label} | {scen} | {m:g} | {status} | "
                f"{_fmt(s['max_position_error_m'], ' mm', 1e3)} | "
                f"{_fmt(s['max_orientation_error_rad'], ' rad')} | {_fmt(over, ' %', 100)} | "
                f"{_fmt(fin, digits=3)} | {rest} | {_fmt(_chattering(s), digits=3)} | "
                f"{_fmt(peak, digits=3)} | {s['torque_saturated_steps']} |")

    for c in ("smc", *ROBUST_CONTROLLERS):
        for scen in ("step", "circle"):
            for m in masses:
                lines.append(row(c, scen, m, results[robust_run(scen, c, m, dur).key][2]))
    lines += ["", f"With sensor noise (pose {pn:g} m or rad, rate {rn:g} m/s or rad/s, "
              f"Gaussian, every sample) and the torque applied {delay} control sample late:", "",
              *header]
    for c in ("smc", *ROBUST_CONTROLLERS):
        for scen in ("step", "circle"):
            for m in (6.0, 60.0):
                s = results[robust_run(scen, c, m, dur, noisy=True).key][2]
                lines.append(row(c, scen, m, s, " + noise, delay"))
    lines += ["", "![step Z](robust_step_Z.png) ![circle X](robust_circle_X.png)", ""]
    lines += ["### Monte-Carlo over the uncertainty set", ""]
    if not montecarlo:
        lines.append("Not run here: `hexarot montecarlo step --runs 1000 --controller C --out "
                     "OUT/montecarlo_step_C` writes it, and the report quotes it when present.")
    else:
        u = next(iter(montecarlo.values()))["uncertainty"]
        lines += ["Each run draws a plant from the uncertainty set (uniform, independent; "
                  "hexarot.montecarlo.UncertaintySet): platform mass "
                  f"{u['platform_mass'][0]:g}-{u['platform_mass'][1]:g} kg, centre of mass "
                  f"+-{100 * u['com_offset']:g} cm in x and y, platform inertia "
                  f"+-{100 * u['platform_inertia']:g} %, link masses +-{100 * u['link_mass']:g} %, "
                  f"link lengths +-{1e3 * u['link_length']:g} mm (one draw per link type), "
                  f"viscous joint friction {u['damping'][0]:g}-{u['damping'][1]:g} N m s/rad, "
                  f"sensor noise up to {u['pose_noise'][1]:g} m or rad and "
                  f"{u['rate_noise'][1]:g} m/s or rad/s, delay {u['delay'][0]}-{u['delay'][1]} "
                  "control samples; the controller keeps the 6 kg model. The draws depend only on "
                  "(seed, run): every law meets the same plants. Percentiles and worst values are "
                  "over the runs that completed (a run that ended early has no error after the "
                  "transient to rank); the failure rate is over all runs.", "",
                  "| law | runs | ended early (by cause) | max pos. error: median / 99 % / worst"
                  " | max orient. error: median / 99 % / worst | overshoot: 99 % / worst | "
                  "final pos. error, worst |", "| --- | --- | --- | --- | --- | --- | --- |"]
        for (scen, c), mc in montecarlo.items():
            m = mc["metrics"]
            causes = ", ".join(f"{k} {v}" for k, v in mc["failures_by_cause"].items()) or "none"

            def trio(key, unit, scale=1.0, m=m):
                x = m[key]
                return " / ".join(_fmt(x[q], unit, scale, 3) for q in ("p50", "p99", "worst"))

            lines.append(
                f"| {c} ({scen}) | {mc['runs']} | {100 * mc['failure_rate']:.3g} % "
                f"({causes}) | {trio('max_position_error_m', ' mm', 1e3)} | "
                f"{trio('max_orientation_error_rad', ' rad')} | "
                f"{_fmt(m['overshoot_max']['p99'], ' %', 100, 3)} / "
                f"{_fmt(m['overshoot_max']['worst'], ' %', 100, 3)} | "
                f"{_fmt(m['final_position_error_m']['worst'], ' mm', 1e3, 3)} |")
        lines.append("")
        for (scen, c) in montecarlo:
            d = f"montecarlo_{scen}_{c}"
            lines += [f"{c}: [table]({d}/runs.csv), ![{c} CDF]({d}/error_cdf.png) "
                      f"![{c} failures]({d}/failures.png)", ""]
    return lines
