"""One run: a controller on the nominal model drives one drawn plant (see
:mod:`hexarot.montecarlo`)."""

from __future__ import annotations

import os
import socket
import time
from collections.abc import Callable

from ..errors import HexarotError, InvalidInputError, OutputError
from .rows import failed_row, run_row
from .sampling import RunParams


def _check_controller(controller: str) -> str:
    from .. import studies  # read at call time: the robust laws are added to it

    names = tuple(studies.CONTROLLERS)
    if controller not in names:
        raise InvalidInputError(f"unknown controller {controller!r}; available are "
                                f"{list(names)}")
    return controller


def run_case(scenario, controller: str, params: RunParams, duration: float | None = None,
             torque_limit: float | None = None, stop: Callable[[], bool] | None = None) -> dict:
    """One run: ``controller`` (a name of :data:`hexarot.studies.CONTROLLERS`) on the
    nominal 6 kg model drives the plant of ``params`` through ``scenario`` (a name or a
    :class:`~hexarot.studies.Scenario`; ``duration`` s, default the scenario's) at 1 kHz
    (ZOH, ``ab2``), with the drawn noise, friction and delay; ``torque_limit`` (N m) is the
    controller's. Returns the row: the draw, ``status`` (completed, ended early,
    interrupted), ``cause``, ``failure_time_s``, ``message``, the summary metrics
    (:data:`METRIC_COLUMNS`) and the wall time. A plant the draw makes impossible (the start
    pose out of its reach) is a row that ended early with cause ``model``, not an error."""
    from ..closed_loop import run_closed_loop
    from ..robot import load
    from ..studies import _scenario, make_controller, summarize

    sc = _scenario(scenario)
    _check_controller(controller)
    if not isinstance(params, RunParams):
        raise InvalidInputError(f"params must be a RunParams (from draw), got {params!r}")
    start = time.perf_counter()
    model = load()  # built afresh per run: nothing carries over from an earlier run
    try:
        plant = load(geometry=params.geometry(model.geometry))
        ctrl = make_controller(controller, model, sc.trajectory, torque_limit=torque_limit)
        res = run_closed_loop(
            plant, ctrl, sc.duration if duration is None else duration, pose0=sc.pose0,
            rate=1000.0, integrator="ab2", pose_noise=params.pose_noise,
            rate_noise=params.rate_noise, seed=params.noise_seed, delay=params.delay,
            damping=params.damping, stop=stop)
    except OutputError:
        raise
    except HexarotError as exc:
        return failed_row(params, exc, time.perf_counter() - start, _worker_name())
    res.info.update(scenario=sc.name, model_platform_mass=model.geometry.platform_mass)
    return run_row(params, res, summarize(res, sc), time.perf_counter() - start,
                   _worker_name())


def _worker_name() -> str:
    return f"{socket.gethostname()}:{os.getpid()}"

