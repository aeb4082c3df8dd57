"""The report's runs on the one engine (hexarot.paper_engine) against the paper's hand-tuned
loop (hexarot.studies.run_scenario): every number of each run's summary, the largest
relative difference per run, and where a status differs. Prints figures, asserts nothing.
Run: python benchmarks/bench_one_engine_report.py [--quick] [--jobs 2]"""

from __future__ import annotations

import argparse
import math
from concurrent.futures import ProcessPoolExecutor

import hexarot
from hexarot.control import SlidingModeGains
from hexarot.paper_engine import run_scenario_engine
from hexarot.report import ROBUSTNESS_MASSES, _planned_runs
from hexarot.studies import SCENARIOS, run_scenario, summarize


def _numbers(d, prefix=""):
    for k, v in d.items():
        if isinstance(v, dict):
            yield from _numbers(v, f"{prefix}{k}.")
        elif isinstance(v, list):
            for i, x in enumerate(v):
                if isinstance(x, (int, float)) and not isinstance(x, bool):
                    yield f"{prefix}{k}[{i}]", float(x)
        elif isinstance(v, (int, float)) and not isinstance(v, bool):
            yield f"{prefix}{k}", float(v)


def _one(run):
    model = hexarot.load()
    plant = model if run.platform_mass == 6.0 else hexarot.load(platform_mass=run.platform_mass)
    gains = SlidingModeGains(lam=run.lam, k=run.k, phi=run.phi, switching=run.switching)
    kw = dict(plant=plant, model=model, controller=run.controller, switching=run.switching,
              gains=gains, rate=run.rate, duration=run.duration, integrator=run.integrator,
              torque_limit=run.torque_limit, pose_noise=run.pose_noise,
              rate_noise=run.rate_noise, delay=run.delay)
    if not (run.pose_noise or run.rate_noise):
        kw.pop("pose_noise"), kw.pop("rate_noise")
    if not run.delay:
        kw.pop("delay")
    a = summarize(run_scenario(run.scenario, **kw), run.scenario)
    b = summarize(run_scenario_engine(run.scenario, **kw), run.scenario)
    na, nb = dict(_numbers(a)), dict(_numbers(b))
    worst, where = 0.0, ""
    for key in na:
        x, y = na[key], nb.get(key, math.nan)
        rel = abs(x - y) / max(abs(x), 1e-300) if x != y else 0.0
        if not rel <= worst:  # (NaN counts)
            worst, where = rel, key
    return run.key, worst, where, a["status"], b["status"], sorted(set(na) ^ set(nb))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="0.5 s runs")
    ap.add_argument("--jobs", type=int, default=2)
    args = ap.parse_args()

    def dur(name):
        return 0.5 if args.quick else SCENARIOS[name].duration

    _, runs = _planned_runs(ROBUSTNESS_MASSES, dur)
    with ProcessPoolExecutor(args.jobs) as pool:
        rows = list(pool.map(_one, runs))
    print(f"{'run':<62} {'worst rel. diff':>15}  at")
    for key, worst, where, sa, sb, extra in rows:
        flag = "" if sa == sb else f"   status: {sa!r} | {sb!r}"
        more = f"   keys only in one: {extra}" if extra else ""
        print(f"{key:<62} {worst:15.3g}  {where}{flag}{more}")
    within = sum(1 for r in rows if r[1] <= 1e-6 and r[3] == r[4])
    print(f"\n{within} of {len(rows)} runs within 1e-6 relative on every number, same status")


if __name__ == "__main__":
    main()
