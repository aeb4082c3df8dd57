"""The paper's studies on the one engine (hexarot.paper_engine, issue 18): the report's runs
that end early, each by another event, against the paper's hand-tuned loop: the same cause
at the same sample, every number of the summary within 1e-6 relative, but the closure
residual, a round-off quantity here (the two projections' arithmetic differ by ~1e-16 m a
step; measured ratio 1.08 at most over the report's runs), bounded absolutely.
``benchmarks/bench_one_engine_report.py`` runs them all."""

from __future__ import annotations

import math

import pytest

import hexarot
from hexarot.paper_engine import run_scenario_engine
from hexarot.studies import summarize

#: (study, law, plant kg, torque limit, duration s): the report's early endings
CASES = {
    "workspace (a leg at its reach)": ("step", "pd", 6.0, None, 0.7),
    "singularity (det B_bar's sign)": ("step", "smc", 60.0, 200.0, 0.5),
    "surface lost": ("circle", "smc", 60.0, None, 3.0),
    "completed": ("circle", "ctc", 6.0, None, 1.0),
}
#: closure residuals of these runs are 1e-16..1e-9 m: their difference is bounded by 1e-12 m
#: (the paper's projection leaves ~1e-16 m, a step's drift between projections ~1e-10 m on
#: these runs and its round-off far below 1e-12)
RESIDUAL_ATOL = 1e-12


def _numbers(d, prefix=""):
    for k, v in d.items():
        if isinstance(v, dict):
            yield from _numbers(v, f"{prefix}{k}.")
        elif isinstance(v, list):
            yield from ((f"{prefix}{k}[{i}]", float(x)) for i, x in enumerate(v)
                        if isinstance(x, (int, float)) and not isinstance(x, bool))
        elif isinstance(v, (int, float)) and not isinstance(v, bool):
            yield f"{prefix}{k}", float(v)


@pytest.mark.parametrize("case", sorted(CASES))
def test_the_reports_early_endings_on_the_one_engine(case):
    study, law, mass, limit, duration = CASES[case]
    plant = hexarot.load(platform_mass=mass) if mass != 6.0 else None
    kw = dict(plant=plant, controller=law, duration=duration, integrator="rk4",
              torque_limit=limit)
    paper, one = hexarot.run_scenario(study, **kw), run_scenario_engine(study, **kw)
    assert one.cause == paper.cause, (one.status, paper.status)
    assert (one.failure_time is None) == (paper.failure_time is None)
    if paper.failure_time is not None:
        assert abs(one.failure_time - paper.failure_time) < 1e-9  # (the same sample)
        assert len(one.t) == len(paper.t)
    a, b = dict(_numbers(summarize(paper, study))), dict(_numbers(summarize(one, study)))
    assert set(a) == set(b)
    for key, x in a.items():
        y = b[key]
        if key == "max_closure_residual_m":
            assert abs(x - y) <= RESIDUAL_ATOL, (key, x, y)
        elif key != "torque_saturated_steps":
            assert math.isclose(x, y, rel_tol=1e-6, abs_tol=1e-12), (key, x, y)
        else:
            assert x == y, (key, x, y)
    assert one.status == paper.status  # (the same words: the family's, the layer's)
