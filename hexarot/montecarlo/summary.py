"""The summary of a sweep's rows: counts, failure rates, percentiles and worst cases (see
:mod:`hexarot.montecarlo`)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from .rows import COMPLETED, ENDED_EARLY, INTERRUPTED, NOT_RUN, SUMMARY_METRICS


def summarize_rows(rows: Sequence[dict]) -> dict:
    """Counts by status, the failure rate (ended early over the runs that ran to an end) by
    cause, the runs not run and interrupted (``not_run``, ``interrupted_runs``), and for each
    metric of :data:`SUMMARY_METRICS` over the completed runs only (``metrics_over`` says how
    many; a run that ended early has no error after the transient to rank): the 50th/90th/99th
    percentiles (numpy's linear interpolation between order statistics), the worst (largest)
    value and the run it came from."""
    counts = {k: 0 for k in (COMPLETED, ENDED_EARLY, INTERRUPTED, NOT_RUN)}
    for r in rows:
        counts[r["status"]] += 1
    ended = counts[COMPLETED] + counts[ENDED_EARLY]
    causes: dict[str, int] = {}
    for r in rows:
        if r["status"] == ENDED_EARLY:
            causes[r["cause"] or "unknown"] = causes.get(r["cause"] or "unknown", 0) + 1
    done = [r for r in rows if r["status"] == COMPLETED]
    metrics = {}
    for m in SUMMARY_METRICS:
        vals = [(r[m], r["run"]) for r in done if r[m] is not None]
        if not vals:
            metrics[m] = None
            continue
        x = np.array([v for v, _ in vals])
        worst = int(np.argmax(x))
        metrics[m] = {"n": len(x), "p50": float(np.percentile(x, 50)),
                      "p90": float(np.percentile(x, 90)), "p99": float(np.percentile(x, 99)),
                      "worst": float(x[worst]), "worst_run": int(vals[worst][1])}
    return {
        "counts": counts,
        "runs_ran_to_an_end": ended,
        "failure_rate": (counts[ENDED_EARLY] / ended) if ended else None,
        "failure_rate_by_cause": {c: n / ended for c, n in sorted(causes.items())},
        "failures_by_cause": dict(sorted(causes.items())),
        "not_run": [r["run"] for r in rows if r["status"] == NOT_RUN],
        "interrupted_runs": [r["run"] for r in rows if r["status"] == INTERRUPTED],
        "metrics_over": f"the {len(done)} completed runs",
        "metrics": metrics,
    }
