# ruff: noqa: B023  (the closures are called at once, inside their loop iteration)
"""Per 1 kHz closed-loop step on the generic path (hexarot.control.mechanism): the task-space
SMC on the machine's own model plus the generic plant, for the paper machine, the 6-UPS and
the Delta; and the paper's hand-tuned loop (hexarot.studies) for comparison. Prints figures,
asserts nothing. Run: python benchmarks/bench_mechanisms.py [--duration 1.0]"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

import hexarot
from hexarot.control.mechanism import TaskSlidingMode, TaskTrajectory
from hexarot.control.mechanism_loop import run_mechanism_loop
from hexarot.core.fast import ConstrainedDynamics
from hexarot.core.simulation import MechanismPlant
from hexarot.trajectories import Circle

REPO = Path(__file__).resolve().parents[1]
SIDECARS = {"hexarot": REPO / "robot_description" / "hexarot_mechanism.json",
            "ups6": REPO / "robot_description" / "ups6" / "ups6.json",
            "delta": REPO / "robot_description" / "delta" / "delta.json"}


def path(mech):
    if mech.name == "hexarot":
        c = Circle()
        return TaskTrajectory(lambda t: c(t), 6, vectorized=True)
    home = mech.task_coordinates(mech.q_reference)
    r = 0.1 if mech.name == "ups6" else 0.05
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
    args = ap.parse_args()
    dur = args.duration
    print(f"{'machine':<9} {'integrator':<5} {'us/step':>9} {'x real time':>11} "
          f"{'/ bare fd':>9}   parts (us): fd (one constraintDynamics), task_affine (SMC "
          "model), core task_space_dynamics")
    for name, side in SIDECARS.items():
        mech = hexarot.load_mechanism(side)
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


if __name__ == "__main__":
    main()
