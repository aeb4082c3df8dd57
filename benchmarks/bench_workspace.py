"""Poses per second of the vectorised workspace test (hexarot.workspace.admissibility) on the
paper's machine: reach, motor limits and cones only, and with the 6x6 conditioning and
det J_x; then an orientation box of ~n poses at the reference position (the whole of SO(3)
in pose angles), the orientation workspace (72 tilt rays, torsion), a conditioning map with
its det J_x = 0 trace, and the studies' path conditioning. Prints figures, asserts nothing.
Run: python benchmarks/bench_workspace.py [--n 1e6]"""

from __future__ import annotations

import argparse
import time

import numpy as np

from hexarot import rus6, workspace


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--n", type=float, default=1e6, help="poses (default 10^6)")
    n = int(ap.parse_args().n)
    desc = rus6.paper_description()
    rng = np.random.default_rng(0)
    poses = np.array(desc.reference_pose) + rng.uniform(-1, 1, (n, 6)) * [
        0.3, 0.3, 0.2, 0.5, 0.5, 0.5]
    for label, cond in (("reach / limits / cones", None), ("+ conditioning, det J_x", 1e3)):
        best, ok = np.inf, None
        for _ in range(2):
            t = time.perf_counter()
            ok = workspace.admissibility(desc, poses, max_condition=cond).ok
            best = min(best, time.perf_counter() - t)
        print(f"{label:<26} {n:.0e} poses in {best:6.2f} s: {n / best:10.3g} poses/s "
              f"({100 * ok.mean():.1f} % admissible)")
    side = max(2, round(n ** (1 / 3)))
    for label, cond in (("orientation box, reach", None), ("orientation box, + cond", 1e3)):
        t = time.perf_counter()
        box = workspace.orientation_box(desc, n=side, max_condition=cond)
        dt = time.perf_counter() - t
        print(f"{label:<26} {side}^3 = {side**3:.2e} poses in {dt:6.2f} s: "
              f"{side**3 / dt:10.3g} poses/s ({100 * box.so3_fraction:.1f} % of SO(3))")
    for label, fn in (
            ("orientation workspace", lambda: workspace.orientation_workspace(desc, box={"n": 0})),
            ("x-y map 201^2 + trace", lambda: workspace.xy_conditioning_map(desc, 0.35,
                                                                            grid=(201, 201))),
            ("studies' path cond.", lambda: workspace.study_conditioning(desc))):
        t = time.perf_counter()
        fn()
        print(f"{label:<26} {time.perf_counter() - t:6.2f} s")


if __name__ == "__main__":
    main()
