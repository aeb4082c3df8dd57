"""Cost of hexarot's model evaluations beside a bare pinocchio.constraintDynamics call.

Run: python benchmarks/bench_dynamics.py  (prints microseconds per call, one core)

The first run on a machine also compiles hexarot's numba kernels (a few seconds, then
cached); a warm-up run below keeps that out of the timings.
"""

from __future__ import annotations

import time

import numpy as np
import pinocchio as pin

import hexarot
from hexarot.closed_loop import run_closed_loop
from hexarot.control import SlidingModeController
from hexarot.dynamics import ConstrainedSolver
from hexarot.simulation import Plant
from hexarot.trajectories import Circle


def per_call(fn, seconds: float = 1.0) -> float:
    """Median over 5 batches of the time per call, in microseconds."""
    n, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < 0.1:
        fn()
        n += 1
    batch = max(1, int(n * seconds / 0.5))
    out = []
    for _ in range(5):
        t0 = time.perf_counter()
        for _ in range(batch):
            fn()
        out.append((time.perf_counter() - t0) / batch)
    return 1e6 * float(np.median(out))


def _erd_model(suffix: str) -> pin.Model | None:
    """A robot of example-robot-data, by the end of its URDF path (None if not shipped)."""
    import importlib.metadata

    for f in importlib.metadata.distribution("example-robot-data").files or []:
        if str(f).endswith(suffix):
            return pin.buildModelFromUrdf(str(f.locate()))
    return None


def reference_rows(rng: np.random.Generator) -> list[tuple[str, float]]:
    """For scale: Pinocchio's ABA on standard robots of example-robot-data (trees, no loops)."""
    rows = []
    for name, suffix in (("UR5", "ur_description/urdf/ur5_robot.urdf"),
                         ("Solo-12", "solo_description/robots/solo12.urdf")):
        model = _erd_model(suffix)
        if model is None:
            continue
        data = model.createData()
        q = pin.randomConfiguration(model)
        v, tau = rng.normal(size=model.nv), rng.normal(size=model.nv)
        rows.append((f"reference: pinocchio.aba on {name} ({model.nv} dof, example-robot-data)",
                     per_call(lambda m=model, d=data, q=q, v=v, t=tau: pin.aba(m, d, q, v, t))))
    return rows


def main() -> None:
    robot = hexarot.load()
    run_closed_loop(robot, SlidingModeController(robot, Circle()), 0.05)  # compile the kernels
    pose = hexarot.NOMINAL_POSE + np.array([0.02, -0.01, 0.01, 0.05, 0.02, -0.03])
    rate = np.array([0.1, -0.05, 0.02, 0.2, -0.1, 0.1])
    q, qdot = robot.state(pose, rate)
    qp, vp = robot.to_pinocchio(q), robot.to_pinocchio(qdot)
    tau = np.ones(6)

    # the floor: a bare constraintDynamics call, written here without hexarot
    model, data = robot.model, robot.model.createData()
    cms = pin.StdVec_RigidConstraintModel()
    for c in robot.constraint_models:
        cms.append(c)
    cds = pin.StdVec_RigidConstraintData()
    for c in cms:
        cds.append(c.createData())
    pin.initConstraintDynamics(model, data, cms, cds)
    prox = pin.ProximalSettings(1e-12, 1e-12, 1)
    full_tau = np.zeros(model.nv)
    bare = per_call(lambda: pin.constraintDynamics(model, data, qp, vp, full_tau, cms, cds, prox))

    solver = ConstrainedSolver(robot.closed_loop)
    tsm = robot.dynamics.task_space
    rows = [
        ("bare pinocchio.constraintDynamics", bare),
        ("ConstrainedSolver.acceleration (constrained forward dynamics)",
         per_call(lambda: solver.acceleration(qp, vp, tau))),
        ("ConstrainedSolver.affine (a0 + G tau: what the controllers use)",
         per_call(lambda: solver.affine(qp, vp))),
        ("task-space model M_bar, h_bar, B_bar (numpy reduction, eq. 14)",
         per_call(lambda: tsm(q, qdot), 0.5)),
        ("robot.forward_dynamics(pose, rate, tau) (IK + reduction)",
         per_call(lambda: robot.forward_dynamics(pose, rate, tau), 0.5)),
    ]
    for integ in ("ab2", "heun", "rk4"):
        plant = Plant(robot, 1e-3, integ)
        plant.reset(pose, rate)

        hold = robot.inverse_dynamics(pose, np.zeros(6), np.zeros(6))
        count = [0]

        def step(plant=plant, count=count, hold=hold):
            # free-running steps (ab2 needs its history), restarted every 200 steps
            if count[0] % 200 == 0:
                plant.reset(pose, rate)
            count[0] += 1
            plant.step(hold)

        rows.append((f"simulator step, {integ}, 1 ms (incl. a reset per 200 steps)",
                     per_call(step)))
    rows += reference_rows(np.random.default_rng(0))
    print(f"{'what':66s} {'us/call':>9s} {'x bare':>7s}")
    for name, us in rows:
        print(f"{name:66s} {us:9.1f} {us / bare:7.2f}")

    print("\nclosed loop, SMC at 1 kHz on the circle study (4 s simulated; best and median of 5,"
          " since a shared VM's timings vary):")
    targets = {"ab2": 30.0, "rk4": 10.0}  # issue 4: the default integrator, and RK4
    for integ in ("ab2", "heun", "rk4"):
        walls = []
        for _ in range(5):
            ctrl = SlidingModeController(robot, Circle())
            t0 = time.perf_counter()
            res = run_closed_loop(robot, ctrl, 4.0, integrator=integ)
            walls.append(time.perf_counter() - t0)
        best, med = min(walls), float(np.median(walls))
        target = f"  (target {targets[integ]:.0f}x)" if integ in targets else ""
        default = " (default)" if integ == "ab2" else ""
        print(f"  {integ + default:15s}: best {res.t[-1] / best:5.1f}x real time "
              f"({1e6 * best / len(res.t):6.1f} us/step), median {res.t[-1] / med:5.1f}x "
              f"({res.status}){target}")
    t0 = time.perf_counter()
    for _ in range(4000):
        pin.constraintDynamics(model, data, qp, vp, full_tau, cms, cds, prox)
    wall = time.perf_counter() - t0
    print(f"  bare constraintDynamics loop, 4000 calls: {wall:.3f} s = "
          f"{4.0 / wall:.0f}x real time at one call per 1 ms step")

if __name__ == "__main__":
    main()
