"""Monte-Carlo robustness: one scenario and controller over a documented uncertainty set.

Each run draws a plant (platform mass, centre-of-mass offset, inertia, link masses and
lengths, viscous friction), a sensor-noise level and a control delay (:class:`UncertaintySet`,
:func:`draw`); the controller always keeps the nominal 6 kg model (``hexarot.load()``) and
sees only measurements. :func:`run_case` runs one draw and gives one table row;
:func:`montecarlo` runs them all on every local core (default) or on an existing Dask
distributed cluster (``dask=ADDRESS``), streams the rows to ``runs.csv`` / ``runs.parquet`` as
they finish, then writes the table sorted by run, ``summary.json`` (percentiles 50/90/99 and
worst of each metric over the completed runs, the failure rate by cause) and the figures
(error CDFs, failures against each drawn parameter).

Reproducibility: the draw of run ``i`` depends only on ``(seed, i)`` (its own
``numpy.random.default_rng([seed, i])``), the noise of the run on a seed drawn there, and a
run builds its models afresh, so the table is the same whatever the number of workers or the
order they finish in (the wall-time columns :data:`WALL_COLUMNS` aside).

The sweep is a package, one concept a module: :mod:`.sampling` (the uncertainty set and the
draws), :mod:`.rows` (a run's row: columns, status, metrics), :mod:`.case` (one run),
:mod:`.table` (``runs.csv`` / ``runs.parquet``), :mod:`.summary` (``summary.json``'s
statistics), :mod:`.figures`, :mod:`.local` and :mod:`.dask` (the runs on local processes or
on a Dask cluster) and :mod:`.sweep` (:func:`montecarlo`); everything public is re-exported
here, and the private helpers :mod:`hexarot.cli` and the tests use.
"""

from __future__ import annotations

from .case import _check_controller as _check_controller
from .case import run_case
from .dask import (
    DASK_ATTEMPTS,
    DASK_CONNECT_TIMEOUT,
    DASK_TIMEOUT,
)
from .dask import _check_dask_address as _check_dask_address
from .figures import _cdf_figure as _cdf_figure
from .figures import write_figures
from .local import LOCAL_ATTEMPTS
from .rows import (
    COLUMNS,
    COMPLETED,
    ENDED_EARLY,
    ERROR,
    INTERRUPTED,
    METRIC_COLUMNS,
    NOT_RUN,
    STATE_COLUMNS,
    SUMMARY_METRICS,
    WALL_COLUMNS,
)
from .rows import _empty_row as _empty_row
from .sampling import (
    DRAWN,
    PARAM_COLUMNS,
    RunParams,
    UncertaintySet,
    draw,
)
from .summary import summarize_rows
from .sweep import (
    MonteCarloResult,
    montecarlo,
)
from .table import read_table

__all__ = [
    "UncertaintySet",
    "RunParams",
    "MonteCarloResult",
    "draw",
    "run_case",
    "montecarlo",
    "summarize_rows",
    "PARAM_COLUMNS",
    "METRIC_COLUMNS",
    "WALL_COLUMNS",
    "COLUMNS",
    "NOT_RUN",
    "COMPLETED",
    "ENDED_EARLY",
    "INTERRUPTED",
    "ERROR",
    "STATE_COLUMNS",
    "SUMMARY_METRICS",
    "DRAWN",
    "LOCAL_ATTEMPTS",
    "DASK_ATTEMPTS",
    "DASK_TIMEOUT",
    "DASK_CONNECT_TIMEOUT",
    "read_table",
    "write_figures",
]
