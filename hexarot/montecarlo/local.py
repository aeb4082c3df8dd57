"""The runs on local processes: a pool of workers, a run whose worker dies run again
alone (see :mod:`hexarot.montecarlo`)."""

from __future__ import annotations

from ..errors import HexarotError
from .rows import INTERRUPTED, _error_row
from .sampling import RunParams

#: how often a run lost with its local worker (a process that died) is submitted again
#: before it is reported lost (as :data:`~hexarot.montecarlo.dask.DASK_ATTEMPTS` on Dask)
LOCAL_ATTEMPTS = 3


def _pool_case(case, scenario, controller, params, duration, torque_limit) -> dict:
    from ..report import _worker_stop

    return case(scenario, controller, params, duration, torque_limit, stop=_worker_stop)



def _run_local(todo, submit_args, jobs, stop, keep, lost, case):
    """The runs on ``jobs`` local processes (in this one if 1). A process that dies (killed,
    out of memory, a crash in native code) breaks its pool and every run in flight there;
    those runs are charged one attempt each and run again one at a time, alone in a pool of
    one, so that a death there is charged to the run that caused it; after
    :data:`LOCAL_ATTEMPTS` deaths a run is reported lost (``lost(params, message)``). The
    others go on in a new pool. A row is kept once per run (``keep`` drops a second)."""
    import collections

    if jobs == 1:
        for p in todo:
            if stop is not None and stop():
                return
            try:
                row = case(*submit_args(p), stop=stop)
            except HexarotError:
                raise
            except Exception as exc:
                row = _error_row(p, exc)
            keep(row)
        return
    fresh = collections.deque(todo)
    suspects: collections.deque = collections.deque()  # in flight when a worker died
    deaths: dict[int, int] = {}
    while fresh or suspects:
        if stop is not None and stop():
            return
        if suspects:
            source, workers, window = collections.deque([suspects.popleft()]), 1, 1
        else:  # a window of runs queued at a time: the parent's memory does not grow with N
            source, workers, window = fresh, jobs, 4 * jobs
        for p in _pool_pass(source, workers, window, submit_args, stop, keep, case):
            deaths[p.run] = deaths.get(p.run, 0) + 1
            if deaths[p.run] < LOCAL_ATTEMPTS:
                suspects.append(p)
            else:
                lost(p, f"lost after {LOCAL_ATTEMPTS} attempts: the worker process running "
                        "it died each time (BrokenProcessPool)")


def _pool_pass(source, workers, window, submit_args, stop, keep, case) -> list:
    """Runs taken from the left of ``source`` (a deque) on a new pool of ``workers``
    processes, ``window`` submitted at a time, until ``source`` is empty, ``stop()`` or a
    worker dies. Returns the runs a dead worker's pool lost; those not started stay in
    ``source``."""
    import concurrent.futures as cf
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor
    from concurrent.futures.process import BrokenProcessPool

    from ..report import _init_worker

    # the workers' stop flag, this pool's own: a broken pool SIGTERMs its workers, which
    # raises it (report._init_worker), and the next pool must start lowered
    flag = multiprocessing.RawValue("b", 0)
    lost: list[RunParams] = []
    cut: list[tuple[RunParams, dict]] = []  # rows that ended "interrupted"
    pending: dict = {}
    broken = False
    with ProcessPoolExecutor(max_workers=workers, initializer=_init_worker,
                             initargs=(flag,)) as pool:

        def fill() -> None:
            nonlocal broken
            while source and len(pending) < window and not broken:
                p = source.popleft()
                try:
                    pending[pool.submit(_pool_case, case, *submit_args(p))] = p
                except BrokenProcessPool:
                    source.appendleft(p)
                    broken = True

        fill()
        while pending:
            finished, _ = cf.wait(pending, timeout=0.2, return_when=cf.FIRST_COMPLETED)
            for f in finished:
                p = pending.pop(f)
                if f.cancelled():
                    continue
                exc = f.exception()
                if exc is None:
                    row = f.result()
                    if row["status"] == INTERRUPTED:
                        cut.append((p, row))  # (by the user's stop, or by a broken pool)
                    else:
                        keep(row)
                elif isinstance(exc, BrokenProcessPool):
                    lost.append(p)  # (every future of a broken pool ends so, soon)
                    broken = True
                elif isinstance(exc, HexarotError):
                    flag.value = 1  # the runs under way stop at their next sample
                    pool.shutdown(wait=False, cancel_futures=True)
                    raise exc
                else:
                    keep(_error_row(p, exc))
            if stop is not None and stop():
                if not flag.value:
                    flag.value = 1  # runs under way stop at their next sample
                    for f in pending:
                        f.cancel()
            elif not broken:
                fill()
    if broken and not (stop is not None and stop()):
        lost += [p for p, _ in cut]  # cut short by the pool's end, not by the user: run again
    else:
        for _, row in cut:
            keep(row)
    return lost
