# ruff: noqa: B023  (the closures are called at once, inside their loop iteration)
"""Per 1 kHz closed-loop step on the one engine (hexarot.control.mechanism): the task-space
SMC on the machine's own model plus the generic plant, for every shipped machine (the paper
machine as data, the 6-UPS, the Delta, the rus6 examples), against one bare
``pinocchio.constraintDynamics`` call on the same model; the paper's hand-tuned loop
(hexarot.studies) on the same circle for comparison; and the whole command's steady
throughput (the extra wall time of a 40 s run over a 4 s one, files and figures included,
fresh processes). Prints figures, asserts nothing.
Run: python benchmarks/bench_mechanisms.py [--duration 1.0] [--no-commands]"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from hexarot.control.mechanism import TaskSlidingMode, TaskTrajectory
from hexarot.control.mechanism_loop import run_mechanism_loop
from hexarot.core.fast import ConstrainedDynamics
from hexarot.core.simulation import MechanismPlant
from hexarot.machine_files import load_machine
from hexarot.trajectories import Circle

REPO = Path(__file__).resolve().parents[1]
SIDECARS = {"hexarot": REPO / "robot_description" / "hexarot_mechanism.json",
            "ups6": REPO / "robot_description" / "ups6" / "ups6.json",
            "delta": REPO / "robot_description" / "delta" / "delta.json",
            "maker": REPO / "robot_description" / "rus6" / "maker.rus6.json",
            "asymmetric": REPO / "robot_description" / "rus6" / "asymmetric.rus6.json"}


def path(mech):
    if mech.name == "hexarot":
        c = Circle()
        return TaskTrajectory(lambda t: c(t), 6, vectorized=True)
    home = mech.task_coordinates(mech.q_reference)
    r = {"ups6": 0.1, "delta": 0.05}.get(mech.name, 0.005)  # (the rus6 examples: 5 mm)
    off = np.zeros(mech.task.size)
    off[0] = r
    return TaskTrajectory.circle(home - off, r, np.pi)


def best_of(f, repeats=3):
    out = []
    for _ in range(repeats):
        t = time.perf_counter()
        n = f()
        out.append((time.perf_counter() - t) / n)
    return min(out)


def per_call(f, n=300):
    f()
    return best_of(lambda: ([f() for _ in range(n)], n)[1])


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--duration", type=float, default=1.0)
    ap.add_argument("--no-commands", action="store_true",
                    help="skip the whole-command throughput (fresh processes, ~1 min)")
    args = ap.parse_args()
    dur = args.duration
    print(f"{'machine':<9} {'integrator':<5} {'us/step':>9} {'x real time':>11} "
          f"{'/ bare fd':>9}   parts (us): fd (one constraintDynamics), task_affine (SMC "
          "model), core task_space_dynamics")
    for name, side in SIDECARS.items():
        mech = load_machine(side)
        traj = path(mech)
        q0 = mech.inverse_kinematics(traj(0.0)[0], return_configuration=True)[1]
        cd = ConstrainedDynamics(mech)
        v0 = np.zeros(mech.model.nv)
        tau = np.zeros(mech.n_actuators)
        fd = per_call(lambda: cd.acceleration(q0, v0, tau)) * 1e6
        ta = per_call(lambda: cd.task_affine(q0, v0)) * 1e6
        tsd = per_call(lambda: mech.task_space_dynamics(q0, v0), 30) * 1e6
        for integ in ("ab2", "rk4"):
            n = int(round(dur * 1000))

            def run():
                r = run_mechanism_loop(mech, TaskSlidingMode(mech), dur, trajectory=traj,
                                       q0=q0, integrator=integ)
                if not r.ok:
                    raise RuntimeError(r.status)
                return n

            us = best_of(run, 2) * 1e6
            print(f"{name:<9} {integ:<5} {us:9.1f} {1e6 / 1e3 / us:11.2f} {us / fd:9.1f}   "
                  f"{fd:.1f}, {ta:.1f}, {tsd:.0f}")
        hold = mech.inverse_dynamics(q0, v0, np.zeros(mech.task.size)).tau
        for integ in ("ab2", "rk4"):
            plant = MechanismPlant(mech, 1e-3, integ)

            def bare():
                plant.reset(q0)
                for _ in range(100):
                    plant.step(hold)
                return 100

            print(f"{'':<9} {integ:<5} bare plant step (held torque) "
                  f"{best_of(bare) * 1e6:.1f} us")
    # the paper's hand-tuned loop, same path and duration
    from hexarot.studies import run_scenario
    for integ in ("ab2", "rk4"):
        us = best_of(lambda: (run_scenario("circle", duration=dur, integrator=integ),
                              int(round(dur * 1000)))[1], 2) * 1e6
        print(f"{'paper':<9} {integ:<5} {us:9.1f} {1e3 / us:11.2f}   (hexarot.studies, "
              "hand-tuned)")
    if not args.no_commands:
        commands()


def _wall(argv) -> float:
    env = dict(os.environ, MPLBACKEND="Agg")
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-m", "hexarot", *argv], check=True, env=env,
                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return time.perf_counter() - t0


def commands() -> None:
    """The extra wall time of a 40 s run over a 4 s one, whole command (fresh processes,
    files and figures included): the steady throughput, in times real time."""
    maker = SIDECARS["maker"]
    with tempfile.TemporaryDirectory() as tmp:
        sway = Path(tmp) / "sway.csv"
        ref = load_machine(maker).task_coordinates(load_machine(maker).q_reference)
        t = np.linspace(0.0, 40.0, 801)
        rows = ["t,x,y,z,theta,phi,psi"] + [
            ",".join(repr(float(v)) for v in (tt, ref[0] + 0.005 * np.sin(np.pi * tt),
                                               *ref[1:5], ref[5] + 0.05 * np.sin(np.pi * tt)))
            for tt in t]
        sway.write_text("\n".join(rows) + "\n")
        cases = {
            "paper circle (hand-tuned loop)": ["simulate", "circle"],
            "paper circle (one engine, paper.rus6.json)": [
                "simulate", "circle", "--machine", str(SIDECARS["maker"].parent /
                                                       "paper.rus6.json")],
            "maker sway (one engine)": ["simulate", "--machine", str(maker), "--path",
                                        str(sway)],
        }
        print("\nwhole command, extra time of a 40 s run over a 4 s one (files and figures):")
        for label, argv in cases.items():
            walls = {}
            for d in (4.0, 40.0):
                walls[d] = min(_wall([*argv, "--duration", f"{d:g}", "--out",
                                      str(Path(tmp) / f"{d:g}")]) for _ in range(2))
            extra = walls[40.0] - walls[4.0]
            print(f"  {label:<44} 4 s: {walls[4.0]:.2f} s, 40 s: {walls[40.0]:.2f} s -> "
                  f"{36.0 / extra:.0f}x real time")


if __name__ == "__main__":
    main()
