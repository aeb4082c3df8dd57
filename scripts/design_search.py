"""Re-run the design study that chose hexarot's default geometry (docs/design.md).

    python scripts/design_search.py [--maxiter 120] [--seed 4]

Differential evolution over hexarot.design.SEARCH_BOUNDS for both elbow branches, scored on
the three studies (and each sagged 40 mm) by hexarot.design.score_geometry; prints the best
geometry of each branch with its figures. Takes about 5-10 minutes per branch on one core.
"""

from __future__ import annotations

import argparse
import time
from concurrent.futures import ProcessPoolExecutor

from hexarot.design import search_geometry


def _one(args):
    elbow, maxiter, seed = args
    t0 = time.perf_counter()
    geometry, report = search_geometry(elbow=elbow, samples=121, maxiter=maxiter, seed=seed)
    return elbow, time.perf_counter() - t0, geometry, report


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--maxiter", type=int, default=120)
    p.add_argument("--seed", type=int, default=4)
    a = p.parse_args()
    with ProcessPoolExecutor(2) as pool:
        jobs = [(1, a.maxiter, a.seed), (-1, a.maxiter, a.seed)]
        for elbow, secs, g, rep in pool.map(_one, jobs):
            print(f"\n## elbow {elbow:+d} ({secs:.0f} s)\n\n{g!r}\n\n{rep.table()}")
            print("violations:", "none" if rep.feasible else "; ".join(rep.violations))


if __name__ == "__main__":
    main()
