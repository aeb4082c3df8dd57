"""The user's command as a whole: speed with files and figures, and memory on long runs.

Run: python benchmarks/bench_long_run.py [--long 600] [--repeat 3]

Prints, for `hexarot simulate circle` in a fresh process each time:

* the 40 s circle, CSV + Parquet + figures included: wall time and real-time factor of the
  whole process (start-up, imports, kernels from the cache, the run, the files, the figures),
  beside the closed loop alone in this process (the same run through the disk sink, without
  start-up or figures);
* the floor under the whole process: what no change to hexarot's own code can remove, that is
  a fresh interpreter importing hexarot (numpy, Pinocchio, numba, pyarrow), numba loading the
  kernels from its cache, and one of Pinocchio's constrained-dynamics calls per step (the
  affine dynamics both the plant and the controller need) over the 40 000 steps, beside the
  30x budget of 1.33 s;
* peak resident memory of the whole process against the simulated duration (4 s, 60 s and
  ``--long`` s, no figures): flat when the results stream to disk.

Timings on a shared 2-core VM vary by tens of percent between runs: best and median shown.
"""

from __future__ import annotations

import argparse
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np


def _child(argv: list[str]) -> tuple[float, float]:
    """(wall s, peak RSS MB) of one fresh `python -m hexarot ...` process."""
    env = dict(os.environ, MPLBACKEND="Agg")
    t0 = time.perf_counter()
    proc = subprocess.Popen([sys.executable, "-m", "hexarot", *argv], stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL, env=env)
    _, status, usage = os.wait4(proc.pid, 0)
    wall = time.perf_counter() - t0
    if os.waitstatus_to_exitcode(status) != 0:
        raise SystemExit(f"`hexarot {' '.join(argv)}` failed")
    return wall, usage.ru_maxrss / 1024  # ru_maxrss is in kB on Linux


def _loop_alone(duration: float, out: Path) -> float:
    """Real-time factor of the run itself through the disk sink (no start-up, no figures)."""
    from hexarot import load
    from hexarot.recording import DiskSink
    from hexarot.studies import RunSummary, run_scenario

    model = load()
    run_scenario("circle", model=model, duration=0.5)  # kernels loaded
    acc = RunSummary("circle")
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    sink = DiskSink(out, observers=[acc])
    res = run_scenario("circle", model=model, duration=duration, sink=sink)
    if res.status != "ok" or res.info["samples"] != round(duration * 1000) + 1:
        raise SystemExit(f"the timed run did not complete: {res.status}")
    acc.result(res, None)
    return duration / (time.perf_counter() - t0)


def _fresh(code: str) -> tuple[float, str]:
    """Wall time, s, and output of a fresh interpreter running ``code``."""
    t0 = time.perf_counter()
    out = subprocess.run([sys.executable, "-c", code], check=True, capture_output=True,
                         text=True).stdout
    return time.perf_counter() - t0, out


def _floor(steps: int, repeat: int) -> dict[str, float]:
    """The parts of the whole process that hexarot's code cannot remove (best of ``repeat``)."""
    from hexarot import NOMINAL_POSE, load
    from hexarot.dynamics import ConstrainedSolver

    start = min(_fresh("import hexarot")[0] for _ in range(repeat))
    # numba's first call of a cached kernel in a process: its registries set up, the code
    # deserialised (timed inside the process)
    kernels = min(float(_fresh("import time, numpy as np, hexarot.compiled as c\n"
                               "t = time.perf_counter()\n"
                               "c.solve_with_det(np.eye(6), np.ones(6))\n"
                               "print(time.perf_counter() - t)")[1]) for _ in range(repeat))
    robot = load()
    solver = ConstrainedSolver(robot.closed_loop)
    q, qdot = robot.state(NOMINAL_POSE, np.full(6, 0.05))
    q, v = robot.to_pinocchio(q), robot.to_pinocchio(qdot)
    best = np.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        for _ in range(steps):
            solver.affine(q, v)
        best = min(best, time.perf_counter() - t0)
    return {"start-up (fresh interpreter, import hexarot)": start,
            "numba's first cached kernel": kernels,
            f"Pinocchio's affine dynamics x {steps} steps": best}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--long", type=float, default=600.0, help="long run, simulated s")
    p.add_argument("--repeat", type=int, default=3)
    args = p.parse_args()
    resource.setrlimit(resource.RLIMIT_CORE, (0, 0))
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        _child(["simulate", "circle", "--duration", "0.1", "--no-figures", "--out",
                str(tmp / "warm")])  # compile or load the kernels once
        walls = [_child(["simulate", "circle", "--duration", "40", "--out", str(tmp / "c40")])[0]
                 for _ in range(args.repeat)]
        loops = [_loop_alone(40.0, tmp / "loop") for _ in range(args.repeat)]
        print("`hexarot simulate circle --duration 40` (CSV, Parquet and figures included):")
        print(f"  whole process: {min(walls):.2f} s best, {np.median(walls):.2f} s median = "
              f"{40 / min(walls):.1f}x real time best ({40 / np.median(walls):.1f}x median); "
              "target 30x")
        print(f"  closed loop alone, through the disk sink: {max(loops):.1f}x best, "
              f"{np.median(loops):.1f}x median")
        floor = _floor(40_000, args.repeat)
        print("  floor, what hexarot's code cannot remove (best of each; 30x allows 1.33 s):")
        for what, sec in floor.items():
            print(f"    {what:52s} {sec:5.2f} s")
        total = sum(floor.values())
        print(f"    {'sum':52s} {total:5.2f} s = {40 / total:.1f}x at most, before any file "
              "or figure")
        print("peak memory of the whole process (no figures), against the simulated duration:")
        for duration in (4.0, 60.0, args.long):
            wall, rss = _child(["simulate", "circle", "--duration", f"{duration:g}",
                                "--no-figures", "--out", str(tmp / f"m{duration:g}")])
            size = sum(f.stat().st_size for f in (tmp / f"m{duration:g}").iterdir()) / 1e6
            print(f"  {duration:6g} s simulated: {rss:6.0f} MB peak RSS, {wall:6.1f} s wall "
                  f"({duration / wall:.1f}x), {size:.0f} MB written; target < 500 MB at 600 s")


if __name__ == "__main__":
    main()
