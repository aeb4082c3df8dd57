"""A run's figures drawn in worker processes, which start while the run is simulated.

Importing matplotlib (~0.3 s) and drawing the four figures of a run (~0.7 s, text layout and
PNG encoding more than the curves) cost as much as a quarter of the 40 s circle's simulation
when done one after the other in the simulating process. A :class:`FigurePool` forks its
workers *before* the run: each imports matplotlib on the idle core while the loop runs, and
the figures are split between them once the result is there, so only the longest share of
the drawing is left after the loop.

The pool is made only where forking is safe and pays: Linux, two cores or more that this
process may run on, and no Python thread but the main one at the time of the fork (a fork
copies no other thread, and a lock one of them held would stay held in the child; numpy's
BLAS threads, native, have their own fork handlers), and only if the fork succeeds.
Elsewhere :func:`figure_pool` returns ``None`` and the figures are drawn in the process, as
:func:`hexarot.plotting.save_scenario_figures` does.

Signals: SIGINT and SIGTERM are blocked across the fork, so one arriving meanwhile reaches
the parent alone; the workers ignore SIGINT (a Ctrl-C in a terminal reaches every process
of the group; the parent stops the run and still wants its figures) and die of SIGTERM.
Each worker asks the kernel for SIGKILL when its parent dies (``PR_SET_PDEATHSIG``): a
parent killed outright leaves no worker behind. Figures not drawn when a worker dies (a
dead worker breaks the whole pool) are drawn in the parent. The files are byte for byte
those drawn in the process.
"""

from __future__ import annotations

import os
import signal
import sys
import threading
from collections.abc import Sequence
from pathlib import Path

__all__ = ["FigurePool", "figure_pool"]

#: the figures from the costliest to draw (measured: 0.23, 0.19, 0.12 and 0.18 s), dealt to
#: the workers in turn; with two, each gets ~0.35 s
_DEALING_ORDER = ("torques.png", "position_errors.png", "path.png", "orientation_errors.png")
#: the signals blocked across the fork (a worker sets its own handlers before taking them)
_HELD = {signal.SIGINT, signal.SIGTERM}


def _init_worker(parent: int) -> None:
    import ctypes
    import io

    # not the parent's handlers (the command's stop-the-run flag): SIGINT ignored, SIGTERM
    # ends a worker (FigurePool.terminate sends it); both were blocked across the fork
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    signal.pthread_sigmask(signal.SIG_UNBLOCK, _HELD)
    # killed with the parent, even by SIGKILL: a worker holds the write end of its own task
    # pipe (inherited at the fork), so it would never read an end of file and would wait on
    _PR_SET_PDEATHSIG = 1
    ctypes.CDLL(None, use_errno=True).prctl(_PR_SET_PDEATHSIG, int(signal.SIGKILL), 0, 0, 0)
    if os.getppid() != parent:  # the parent died before the request was made
        os._exit(1)
    # below the simulating process: it keeps its core while a worker starts up (and stays
    # there: once the run is over nothing competes with the drawing)
    os.nice(10)
    import matplotlib

    matplotlib.use("Agg")  # files, no window (as the command line chooses in its own process)
    import matplotlib.pyplot as plt

    import hexarot.plotting  # noqa: F401  (imported now, while the parent simulates)

    # a process's first figure costs ~0.3 s more (fonts found and parsed, the 3-D toolkit
    # imported, the layout engine set up): paid here too, not after the run
    fig = plt.figure(layout="constrained")
    fig.add_subplot(2, 1, 1, projection="3d").set_title("warm-up")
    fig.add_subplot(2, 1, 2).plot([0.0, 1.0])
    fig.savefig(io.BytesIO(), format="png")
    plt.close(fig)


def _ready() -> None:
    """A task that returns once a worker is up (its initializer has run)."""


def _save(result, out: str, transient: float | None, names: Sequence[str]
          ) -> tuple[int, tuple[str, ...], list[str]]:
    """In a worker: draw ``names``; returns the worker's pid, the figures' order (the parent
    does not import the plotting module, that is, matplotlib) and the paths."""
    from .plotting import SCENARIO_FIGURES, save_scenario_figures

    paths = save_scenario_figures(result, out, transient, names)
    return os.getpid(), SCENARIO_FIGURES, [str(p) for p in paths]


class FigurePool:
    """Worker processes that draw the figures of a run (see the module docstring).

    Args:
        workers: processes, forked at once (default 2: the figures split in two ~equal
            halves; more than 4 gain nothing, there are 4 figures).
    """

    def __init__(self, workers: int = 2):
        import multiprocessing
        from concurrent.futures import ProcessPoolExecutor

        from .errors import InvalidInputError

        if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
            raise InvalidInputError(f"workers must be a whole number >= 1, got {workers!r}")
        self.workers = min(workers, len(_DEALING_ORDER))
        self.drawn_by: dict[str, int] = {}  # figure name -> pid of the process that drew it
        self._pool = ProcessPoolExecutor(self.workers,
                                         mp_context=multiprocessing.get_context("fork"),
                                         initializer=_init_worker, initargs=(os.getpid(),))
        # the first submission forks every worker now (a fork pool starts them all at once),
        # SIGINT and SIGTERM held back meanwhile: delivered to this process once it is done
        held = signal.pthread_sigmask(signal.SIG_BLOCK, _HELD)
        try:
            self._started = [self._pool.submit(_ready) for _ in range(self.workers)]
        except BaseException:
            self.terminate()
            raise
        finally:
            signal.pthread_sigmask(signal.SIG_SETMASK, held)

    def save_scenario_figures(self, result, out: str | Path, transient: float | None = None
                              ) -> list[Path]:
        """What :func:`hexarot.plotting.save_scenario_figures` writes, drawn by the workers;
        what they had not drawn when one died is drawn here (then matplotlib is imported in
        this process: choose its backend first if it matters). Returns the paths in its
        order."""
        from concurrent.futures.process import BrokenProcessPool

        out = Path(out)
        shares = [_DEALING_ORDER[i::self.workers] for i in range(self.workers)]
        paths: dict[str, Path] = {}
        order: Sequence[str] = ()
        left: list[str] = []
        try:
            futures = [(share, self._pool.submit(_save, result, str(out), transient, share))
                       for share in shares]
        except BrokenProcessPool:  # (a worker died before the run ended)
            futures, left = [], list(_DEALING_ORDER)
        for share, future in futures:
            try:
                pid, order, drawn = future.result()
            except BrokenProcessPool:
                left += share
                continue
            paths.update((n, Path(p)) for n, p in zip(share, drawn, strict=True))
            self.drawn_by.update(dict.fromkeys(share, pid))
        if left:
            from .plotting import SCENARIO_FIGURES, save_scenario_figures

            order = SCENARIO_FIGURES
            paths.update(zip(left, save_scenario_figures(result, out, transient, left),
                             strict=True))
            self.drawn_by.update(dict.fromkeys(left, os.getpid()))
        return [paths[n] for n in order]

    def worker_pids(self) -> list[int]:
        """The workers' process ids (waits for them to have started)."""
        for f in self._started:
            f.result()
        # (a fork pool starts every worker at the first submission; which worker ran which
        # start-up task is not fixed, so the ids come from the executor's process table)
        return sorted(self._pool._processes)

    def close(self) -> None:
        """Stop the workers once they are idle (nothing queued is drawn)."""
        self._pool.shutdown(wait=True, cancel_futures=True)

    def terminate(self) -> None:
        """Stop the workers now, drawing or not (an aborted run)."""
        for process in list((self._pool._processes or {}).values()):
            process.terminate()
        self._pool.shutdown(wait=False, cancel_futures=True)

    def __enter__(self) -> FigurePool:
        return self

    def __exit__(self, kind, value, traceback) -> None:
        if kind is None:
            self.close()
        else:
            self.terminate()


def figure_pool(workers: int = 2) -> FigurePool | None:
    """A :class:`FigurePool`, or ``None`` where one would not be safe or pay (see the module
    docstring): then draw the figures in the process."""
    if (sys.platform != "linux" or len(os.sched_getaffinity(0)) < 2
            or threading.active_count() != 1):
        return None
    try:
        return FigurePool(workers)
    except OSError:  # no fork (process limit, memory): drawn in the process instead
        return None
