"""Monte-Carlo throughput: runs per minute per core, speed-up from 1 to 2 workers, and the peak
memory of a worker against the number of runs it has done (flat: nothing accumulates).

    python benchmarks/bench_montecarlo.py [--scenario circle] [--runs 8] [--controller smc]

Each run is a whole study (the circle: 4 s at 1 kHz) on a freshly drawn plant. Prints figures
only. On a shared machine the speed-up is bounded by the cores other work leaves free: the
machine's load average is printed beside it.
"""

from __future__ import annotations

import argparse
import os
import resource
import time

from hexarot import montecarlo as mc


def _measured_case(scenario, controller, params, duration, torque_limit, stop=None) -> dict:
    row = mc.run_case(scenario, controller, params, duration, torque_limit, stop=stop)
    # the worker's peak resident set so far (Linux: kB), and who it is
    row["maxrss_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    row["pid"] = os.getpid()
    return row


def _sweep(scenario, controller, runs, jobs, seed):
    start = time.perf_counter()
    res = mc.montecarlo(scenario, runs, controller=controller, seed=seed, jobs=jobs,
                        case=_measured_case, figures=False)
    return time.perf_counter() - start, res.rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default="circle")
    ap.add_argument("--controller", default="smc")
    ap.add_argument("--runs", type=int, default=12, help="runs per sweep (default 12)")
    args = ap.parse_args()
    mc.run_case(args.scenario, args.controller, mc.draw(mc.UncertaintySet(), 0, 1)[0],
                duration=0.05)  # JIT and imports out of the timings

    print(f"{args.scenario} / {args.controller}, {args.runs} runs per sweep, load average "
          f"{os.getloadavg()[0]:.2f} on {os.cpu_count()} cores")
    # the same draws on 1 and on 2 workers (runs that end early are shorter: same mix)
    t1, rows1 = _sweep(args.scenario, args.controller, args.runs, 1, seed=1)
    ended = sum(r["status"] == mc.ENDED_EARLY for r in rows1)
    sim = sum(r["duration_s"] or 0.0 for r in rows1)
    print(f"  1 worker : {args.runs} runs ({ended} ended early, {sim:.1f} s simulated) in "
          f"{t1:.1f} s -> {60 * args.runs / t1:.1f} runs/min per core")
    t2, _ = _sweep(args.scenario, args.controller, args.runs, 2, seed=1)
    print(f"  2 workers: the same runs in {t2:.1f} s -> {60 * args.runs / t2:.1f} runs/min "
          f"({30 * args.runs / t2:.1f} per core), speed-up {t1 / t2:.2f}x (load average now "
          f"{os.getloadavg()[0]:.2f})")

    # memory per worker against the runs it has done: the peak RSS after its first run and
    # after its last, for a short and a 4x longer sweep
    for n in (args.runs, 4 * args.runs):
        _, rows = _sweep(args.scenario, args.controller, n, 2, seed=2)
        by_pid: dict[int, list[float]] = {}
        for r in sorted(rows, key=lambda r: r["run"]):
            by_pid.setdefault(r["pid"], []).append(r["maxrss_mb"])
        parts = [f"{len(v)} runs: {min(v):.0f} -> {max(v):.0f} MB" for v in by_pid.values()]
        print(f"  N = {n:3d}: peak RSS per worker (after first run -> after last): "
              + "; ".join(parts))


if __name__ == "__main__":
    main()
