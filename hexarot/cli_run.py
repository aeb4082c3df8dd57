"""A study run from the command line: its signals (:class:`Interrupts`), its progress on
stderr (:func:`run_progress`), its result printed (:func:`summary_table`) and its exit status
(:func:`exit_status`; the statuses are :mod:`hexarot.cli`'s). :func:`finish_run` ends a run of
any machine: its files, its figures, its table."""

from __future__ import annotations

import signal
import sys
import threading
import time

__all__ = ["EXIT_OK", "EXIT_USAGE", "EXIT_ENDED_EARLY", "EXIT_INTERRUPTED", "Interrupts",
           "progress_lines", "run_progress", "clock", "summary_table", "exit_status",
           "finish_run"]

EXIT_OK = 0
EXIT_USAGE = 2
EXIT_ENDED_EARLY = 3
EXIT_INTERRUPTED = 130


class Interrupts:
    """SIGINT and SIGTERM raise a flag instead of an exception while a study runs: the
    simulation loop polls it and stops at the next sample, and the results so far are written.
    A second signal aborts at once (the default behaviour)."""

    def __init__(self):
        self.event = threading.Event()
        self._previous: dict = {}

    def __call__(self) -> bool:
        return self.event.is_set()

    def _handle(self, signum, frame):
        if self.event.is_set():  # a second Ctrl-C: give up on writing
            self.restore()
            raise KeyboardInterrupt
        self.event.set()
        print(f"\n{signal.Signals(signum).name}: stopping at the next sample and writing "
              "what was simulated (again to abort)", file=sys.stderr, flush=True)

    def __enter__(self) -> Interrupts:
        if threading.current_thread() is threading.main_thread():
            for sig in (signal.SIGINT, signal.SIGTERM):
                self._previous[sig] = signal.signal(sig, self._handle)
        return self

    def restore(self) -> None:
        for sig, handler in self._previous.items():
            signal.signal(sig, handler)
        self._previous = {}

    def __exit__(self, *exc) -> None:
        self.restore()


def progress_lines(stream=None):
    """A progress printer on stderr: ``emit(line)`` prints on a terminal one line updated in
    place at most twice a second, otherwise a new line at most every 10 s of wall time
    (``force``: now). Returns ``(emit, wall)``, ``wall()`` the seconds since it was made."""
    stream = stream or sys.stderr
    tty = stream.isatty()
    start = time.perf_counter()
    every = 0.5 if tty else 10.0
    last = [start]

    def emit(make_line, force: bool = False) -> None:
        now = time.perf_counter()
        if not force and now - last[0] < every:
            return
        last[0] = now
        print(("\r" + make_line()) if tty else make_line(), end="" if tty else "\n",
              file=stream, flush=True)

    emit.tty = tty
    return emit, lambda: time.perf_counter() - start


def run_progress(duration: float, stream=None):
    """Progress of a run: simulated time, speed and the time left (:func:`progress_lines`)."""
    emit, wall = progress_lines(stream)

    def line(t: float) -> str:
        speed = t / wall()
        eta = (duration - t) / speed
        return (f"  t = {t:.2f} / {duration:g} s simulated ({100 * t / duration:4.1f} %), "
                f"{speed:.1f}x real time, {wall():.0f} s elapsed, ETA {clock(eta)}")

    def report(t: float) -> None:
        if t > 0:
            emit(lambda: line(t))

    report.tty = emit.tty
    return report


def clock(seconds: float) -> str:
    seconds = int(round(seconds))
    h, rem = divmod(seconds, 3600)
    m, sec = divmod(rem, 60)
    return f"{h}:{m:02d}:{sec:02d}" if h else f"{m}:{sec:02d}"


def summary_table(summary: dict) -> str:
    def f(x, scale=1.0, unit=""):
        return "n/a" if x is None else f"{scale * x:.4g}{unit}"

    from .report import run_state

    state = run_state(summary)[1]
    na = "n/a" if summary.get("metrics_note") is None else f"n/a ({summary['metrics_note']})"
    rows = [
        ("status", state),
        ("max position error (after transient)",
         na if summary["max_position_error_m"] is None
         else f(summary["max_position_error_m"], 1e3, " mm")),
        ("max orientation error", na if summary["max_orientation_error_rad"] is None
         else f(summary["max_orientation_error_rad"], 1.0, " rad")),
        ("settling time", f(summary["settling_time_s"], 1.0, " s")),
        ("peak torque", "n/a" if summary["peak_torque_Nm"] is None
         else f"{max(summary['peak_torque_Nm']):.3g} N m"),
        ("max closure residual", f(summary["max_closure_residual_m"], 1.0, " m")),
    ]
    if summary.get("overshoot"):
        rows.append(("worst overshoot", f(max(summary["overshoot"].values()), 100, " %")))
    width = max(len(k) for k, _ in rows)
    return "\n".join(f"  {k:<{width}}  {v}" for k, v in rows)


def exit_status(summaries, interrupted: bool) -> int:
    if interrupted or any(s.get("cause") == "interrupted" for s in summaries):
        return EXIT_INTERRUPTED
    # an event cut a run (a run shortened on purpose with --duration did not end early)
    if any(s["status"] != "ok" for s in summaries):
        return EXIT_ENDED_EARLY
    return EXIT_OK


def finish_run(folder, run, transient: float, stop, progress, figures: bool,
               pool=None) -> int:
    """The end of a run of any machine: ``folder`` (a :class:`hexarot.recording.RunFolder`)
    finished (summary.json), the figures drawn (by ``pool``'s workers if there is one, here if
    ``figures``), the summary table and the files written printed; the exit status."""
    if progress.tty:  # (the progress line was updated in place: end it)
        print(file=sys.stderr)
    summary = folder.finish(run)
    written = list(folder.files)
    if pool is not None:
        written += pool.save_scenario_figures(run, folder.out, transient)
    elif figures:
        from .plotting import save_scenario_figures

        written += save_scenario_figures(run, folder.out, transient)
    print(summary_table(summary))
    print("wrote " + ", ".join(str(p) for p in written))
    return exit_status([summary], stop())
