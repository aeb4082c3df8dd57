"""The sweep: every draw through its run, locally or on Dask, the rows streamed to disk, then
the table, ``summary.json`` and the figures (see :mod:`hexarot.montecarlo`)."""

from __future__ import annotations

import json
import math
import os
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import InvalidInputError
from ..geometry import DEFAULT_GEOMETRY
from ..studies import TORQUE_LIMIT
from .case import _check_controller, run_case
from .dask import _dask_client, _run_dask
from .figures import write_figures
from .local import _run_local
from .rows import ENDED_EARLY, NOT_RUN, _empty_row
from .sampling import RunParams, UncertaintySet, draw
from .summary import summarize_rows
from .table import _StreamingTable, _write_table


@dataclass(frozen=True)
class MonteCarloResult:
    """The rows (sorted by run), the summary (as in ``summary.json``) and the files."""

    rows: tuple[dict, ...]
    summary: dict
    files: tuple[Path, ...]
    interrupted: bool

    @property
    def ended_early(self) -> bool:
        return any(r["status"] == ENDED_EARLY for r in self.rows)



def montecarlo(
    scenario,
    runs: int,
    controller: str = "smc",
    seed: int = 0,
    out: str | Path | None = None,
    uncertainty: UncertaintySet | None = None,
    jobs: int | None = None,
    dask=None,
    duration: float | None = None,
    torque_limit: float | None = TORQUE_LIMIT,
    stop: Callable[[], bool] | None = None,
    progress: Callable[[int, int, int], None] | None = None,
    figures: bool = True,
    case: Callable[..., dict] | None = None,
    machine: str | Path | None = None,
    study_scale: float | None = None,
) -> MonteCarloResult:
    """``runs`` draws of ``uncertainty`` (default :class:`UncertaintySet`) from ``seed``, each
    through :func:`run_case`, on ``jobs`` local processes (default every core) or on the Dask
    cluster at ``dask`` (an address such as ``"tcp://host:8786"``, or a ``Client``), with the
    motors limited to ``torque_limit`` N m (default :data:`hexarot.studies.TORQUE_LIMIT`, the
    limit sized for a 60 kg payload that every claim is made under; ``None``: unlimited).

    The Dask address is checked and connected to before any file is written: an address that
    is malformed or takes no connection within seconds is refused
    (:class:`~hexarot.errors.InvalidInputError`) with ``out`` left untouched. A run whose
    local worker process dies is run again (:data:`LOCAL_ATTEMPTS`, as on Dask) or reported
    ``not run`` with cause ``worker died``; a run whose case raises an exception other than
    a HexarotError is a row that ended early with cause ``error``.

    With ``out``, rows are streamed to ``out/runs.csv`` and ``out/runs.parquet`` as they
    finish; at the end both are rewritten sorted by run, with a row for every run (those
    never run: ``status`` ``not run``), and ``summary.json`` and the figures are written.
    ``stop()`` (polled) interrupts: local runs under way end at their next sample
    (``interrupted``), Dask runs under way are cancelled (``not run``), and everything done is
    kept. ``progress(done, total, ended_early)`` is called as each run finishes.
    ``case`` replaces :func:`run_case` (same signature; picklable), for tests.

    ``machine``: instead of the paper's machine, any machine file hexarot reads
    (:mod:`hexarot.montecarlo.machine`): the study scaled to it, the draws about its own
    values (``uncertainty`` default :func:`~hexarot.montecarlo.machine.machine_uncertainty`),
    ``torque_limit`` None for its file's motor torques; ``study_scale`` the study's
    positions' factor instead of the machine's size against the paper's.
    """
    from ..studies import _scenario

    sc = _scenario(scenario)
    _check_controller(controller)
    _check_arguments(runs, jobs, duration, torque_limit)
    model_mass, name = DEFAULT_GEOMETRY.platform_mass, None
    if machine is not None:
        from functools import partial

        from ..machine_files import load_machine
        from .machine import _nominal_masses, machine_params, machine_uncertainty, run_machine_case

        mech = load_machine(machine)
        uncertainty = machine_uncertainty(mech) if uncertainty is None else uncertainty
        params = [machine_params(mech, p) for p in draw(uncertainty, seed, int(runs))]
        case = case or partial(run_machine_case, str(machine), study_scale=study_scale)
        model_mass, name = _nominal_masses(mech)[0], mech.name
        from ..machine_control import motor_torque_limit

        limits = motor_torque_limit(mech)
        file_limit = None if limits is None else [float(x) for x in limits]
    else:
        uncertainty = UncertaintySet() if uncertainty is None else uncertainty
        params = draw(uncertainty, seed, int(runs))
        case = case or run_case
    jobs = int(jobs or os.cpu_count() or 1)
    out = None if out is None else Path(out)
    done = _run_all(params, (sc, controller, duration, torque_limit), out, jobs, dask, stop,
                    progress, case)
    interrupted = bool(stop is not None and stop())
    rows = tuple(done.get(p.run) or _empty_row(p, NOT_RUN, "interrupted",
                                               "not run (the sweep was interrupted)")
                 for p in params)
    summary = {
        "scenario": sc.name,
        "controller": controller,
        "seed": int(seed),
        "runs": len(rows),
        "duration_s": sc.duration if duration is None else float(duration),
        "torque_limit_Nm": torque_limit if name is None or torque_limit is not None
        else file_limit,  # (null: unlimited; a machine's default: its file's motors')
        "control_rate_hz": 1000.0,
        "model_platform_mass_kg": model_mass,
        **({} if name is None else {"machine": name, "machine_file": str(machine)}),
        "uncertainty": uncertainty.as_dict(),
        "backend": "dask" if dask is not None else f"local ({jobs} processes)",
        "interrupted": interrupted,
        **summarize_rows(rows),
    }
    files: list[Path] = []
    if out is not None:
        _write_table(rows, out / "runs.csv", out / "runs.parquet")
        (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
        files = [out / "runs.parquet", out / "runs.csv", out / "summary.json"]
        if figures:
            files += write_figures(rows, out, sc.name, controller)
    return MonteCarloResult(rows=rows, summary=summary, files=tuple(files),
                            interrupted=interrupted)


def _check_arguments(runs, jobs, duration, torque_limit) -> None:
    """:func:`montecarlo`'s numbers: ``runs`` and ``jobs`` whole numbers >= 1 (``jobs`` None:
    every core), ``duration`` and ``torque_limit`` finite and > 0 (None: the study's, and
    unlimited)."""
    if isinstance(runs, bool) or not isinstance(runs, (int, np.integer)) or runs < 1:
        raise InvalidInputError(f"runs must be a whole number >= 1, got {runs!r}")
    if jobs is not None and (isinstance(jobs, bool) or not isinstance(jobs, (int, np.integer))
                             or jobs < 1):
        raise InvalidInputError(f"jobs must be a whole number >= 1, got {jobs!r}")
    if duration is not None and not (math.isfinite(duration) and duration > 0):
        raise InvalidInputError(f"duration must be > 0 s, got {duration!r}")
    if torque_limit is not None and not (math.isfinite(torque_limit) and torque_limit > 0):
        raise InvalidInputError(f"torque_limit must be > 0 N m, got {torque_limit!r}")


def _run_all(params, study, out: Path | None, jobs: int, dask, stop, progress,
             case) -> dict[int, dict]:
    """Every run of ``params`` through ``case`` on the local processes or the Dask cluster
    (``study``: the scenario, controller, duration and torque limit each run gets), its row
    streamed to ``out`` as it finishes; returns the rows by run (each once; a run never run
    is missing). See :func:`montecarlo`."""
    sc, controller, duration, torque_limit = study
    done: dict[int, dict] = {}
    ended = [0]

    def keep(row: dict) -> None:
        if row["run"] in done:  # (a run that arrived twice is kept once)
            return
        done[row["run"]] = row
        ended[0] += row["status"] == ENDED_EARLY
        if stream is not None:
            stream.add(row)
        if progress is not None:
            progress(len(done), len(params), ended[0])

    def lost(p: RunParams, message: str) -> None:
        keep(_empty_row(p, NOT_RUN, "worker died", message))

    def submit_args(p):
        return (sc, controller, p, duration, torque_limit)

    # connected (or refused) before any file is made: a refusal leaves ``out`` as it was
    client, own = _dask_client(dask) if dask is not None else (None, False)
    try:
        if out is not None:
            from ..recording import check_output_dir

            check_output_dir(out)
        stream = _StreamingTable(out) if out is not None else None
        try:
            if client is not None:
                _run_dask(params, submit_args, client, stop, keep, lost, case)
            else:
                _run_local(params, submit_args, jobs, stop, keep, lost, case)
        finally:
            if stream is not None:
                stream.close()
    finally:
        if own:
            client.close()
    return done
