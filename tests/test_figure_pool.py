"""The figures' worker processes (hexarot.figure_pool): the same files as drawn in the process,
drawn by the workers, and every figure still written when a worker dies.

The pool forks, which is safe only in a process with one thread; a pytest-xdist worker has
more (execnet's), so each check runs in a fresh single-threaded interpreter.
"""

from __future__ import annotations

import contextlib
import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

# (the condition figure_pool itself applies: the cores this process may run on)
pytestmark = pytest.mark.skipif(sys.platform != "linux" or len(os.sched_getaffinity(0)) < 2,
                                reason="the pool forks, on Linux with 2 cores or more only")

# a synthetic run of 2 s at 1 kHz with mm errors and a torque spike (no simulation needed)
_SCRIPT = textwrap.dedent("""
    import json, os, signal, sys, threading, time
    from pathlib import Path
    import numpy as np
    from hexarot.closed_loop import ClosedLoopResult
    from hexarot.figure_pool import FigurePool, figure_pool

    out = Path(sys.argv[1])
    t = np.arange(2001) * 1e-3
    rng = np.random.default_rng(7)
    z = np.zeros((len(t), 6))
    err = 1e-3 * np.sin(np.outer(t, np.arange(1, 7))) + 1e-5 * rng.standard_normal(z.shape)
    tau = 12 * np.sin(np.outer(t, np.ones(6)) + np.arange(6)) + 150 * np.exp(-t / 0.01)[:, None]
    result = ClosedLoopResult(t=t, pose=err, pose_rate=z, desired=z, desired_rate=z,
                              motor_angles=z, motor_rates=z, tau=tau,
                              closure_residual=np.full(len(t), np.nan), S=z, controller="smc",
                              rate=1000.0, dt=1e-3, integrator="ab2", platform_mass=6.0)
    report = {"parent": os.getpid()}
    pool = figure_pool()
    report["pool_made"] = pool is not None
    report["workers"] = pool.worker_pids()
    report["pooled"] = [str(p) for p in pool.save_scenario_figures(result, out / "pool", 1.0)]
    report["pooled_by"] = dict(pool.drawn_by)
    # a worker killed before the figures are asked for: its share is drawn here
    os.kill(report["workers"][0], signal.SIGKILL)
    report["after_kill"] = [str(p) for p in pool.save_scenario_figures(result, out / "kill",
                                                                       1.0)]
    report["after_kill_by"] = dict(pool.drawn_by)
    pool.close()
    import matplotlib
    matplotlib.use("Agg")
    from hexarot.plotting import save_scenario_figures
    report["local"] = [str(p) for p in save_scenario_figures(result, out / "local", 1.0)]
    # an error inside `with FigurePool()` (a second Ctrl-C): the workers are stopped
    try:
        with FigurePool(2) as doomed:
            doomed_pids = doomed.worker_pids()
            raise KeyboardInterrupt
    except KeyboardInterrupt:
        pass
    def running(pid):  # (gone, or a zombie not yet reaped, is not running)
        try:
            return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"
        except FileNotFoundError:
            return False
    deadline = time.monotonic() + 10  # (a hang guard: they go within milliseconds)
    while any(running(p) for p in doomed_pids) and time.monotonic() < deadline:
        time.sleep(0.02)
    report["doomed"] = doomed_pids
    report["doomed_left"] = [p for p in doomed_pids if running(p)]
    # allowed on one core only (taskset, a container's cpuset): no pool
    cores = os.sched_getaffinity(0)
    os.sched_setaffinity(0, {min(cores)})
    report["pool_on_one_core"] = figure_pool() is not None
    os.sched_setaffinity(0, cores)
    # a fork that fails (a process limit): no pool, no error
    fork = os.fork
    def no_fork():
        raise BlockingIOError(11, "Resource temporarily unavailable")
    os.fork = no_fork
    report["pool_without_fork"] = figure_pool() is not None
    os.fork = fork
    # with a second thread running, no pool (a fork would copy a half-held lock)
    th = threading.Thread(target=threading.Event().wait, args=(5,), daemon=True)
    th.start()
    report["pool_with_a_thread"] = figure_pool() is not None
    print(json.dumps(report))
""")


@pytest.fixture(scope="module")
def report(tmp_path_factory) -> dict:
    tmp = tmp_path_factory.mktemp("pool")
    script = tmp / "pool_check.py"
    script.write_text(_SCRIPT)
    env = dict(os.environ, XDG_CACHE_HOME=str(tmp / "cache"), MPLCONFIGDIR=str(tmp / "mpl"),
               PYTHONDONTWRITEBYTECODE="1")
    env.pop("MPLBACKEND", None)
    proc = subprocess.run([sys.executable, str(script), str(tmp)], capture_output=True,
                          text=True, env=env, cwd=tmp, timeout=240)
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout.strip().splitlines()[-1])


def _bytes(paths) -> dict[str, bytes]:
    return {Path(p).name: Path(p).read_bytes() for p in paths}


def test_the_workers_draw_the_same_files_as_the_process(report):
    assert report["pool_made"]
    pooled, local = _bytes(report["pooled"]), _bytes(report["local"])
    assert list(pooled) == list(local) == ["path.png", "position_errors.png",
                                           "orientation_errors.png", "torques.png"]
    for name, data in local.items():
        # the same bytes: one data set drawn by forks of one process (the same machine and
        # libraries), and Agg's PNGs carry no time stamp; a byte comparison is exact here, as
        # it would not be against a file drawn elsewhere
        assert len(data) > 10_000 and pooled[name] == data, name


def test_the_figures_are_drawn_by_the_workers_not_by_the_parent(report):
    """Each share (two figures) goes to the pool as one task, drawn by a worker, never by
    the parent. Which worker takes which share is the executor's: on a loaded machine one
    worker can take both before the other has started (seen on a clean-clone run while a
    second suite ran), so the split is not asserted, only that every share stays whole."""
    workers, by = set(report["workers"]), report["pooled_by"]
    assert len(workers) == 2 and report["parent"] not in workers
    assert set(by.values()) <= workers and len(by) == 4
    assert sorted(list(by.values()).count(w) for w in set(by.values())) in ([2, 2], [4])


def test_a_dead_workers_share_is_drawn_in_the_parent(report):
    by = report["after_kill_by"]
    assert _bytes(report["after_kill"]) == _bytes(report["local"])
    # the pool broke with the kill: every figure of this call fell back to the parent
    assert set(by.values()) == {report["parent"]}


def test_no_pool_with_a_second_thread_one_core_or_no_fork(report):
    assert report["pool_made"]
    assert not report["pool_with_a_thread"]
    assert not report["pool_on_one_core"]
    assert not report["pool_without_fork"]


def test_an_error_in_the_pools_block_stops_its_workers(report):
    assert len(report["doomed"]) == 2 and report["doomed_left"] == []


def _alive(pid: int) -> bool:
    """Running (a zombie, dead but not yet reaped by whoever adopted it, is not)."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except FileNotFoundError:
        return False
    return stat.rsplit(")", 1)[1].split()[0] != "Z"


def test_no_worker_outlives_a_killed_command(tmp_path):
    """SIGKILL to `hexarot simulate` mid-run (an OOM kill, a CI timeout): its figure workers
    die with it (they would otherwise wait forever on their task pipe, holding the
    command's stdout open)."""
    out = tmp_path / "run"
    env = dict(os.environ, XDG_CACHE_HOME=str(tmp_path / "cache"),
               MPLCONFIGDIR=str(tmp_path / "mpl"), PYTHONDONTWRITEBYTECODE="1")
    env.pop("NUMBA_CACHE_DIR", None)
    proc = subprocess.Popen([sys.executable, "-m", "hexarot", "simulate", "circle",
                             "--duration", "600", "--out", str(out)],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env,
                            cwd=tmp_path, start_new_session=True)
    try:
        deadline = time.monotonic() + 120
        children: list[int] = []
        while not (out / "state.parquet").exists() or len(children) < 2:
            assert proc.poll() is None and time.monotonic() < deadline, "the run did not start"
            time.sleep(0.05)
            children = [int(c) for c in Path(f"/proc/{proc.pid}/task/{proc.pid}/children")
                        .read_text().split()]
        assert all(_alive(c) for c in children)
        proc.kill()
        proc.wait(timeout=10)
        deadline = time.monotonic() + 5
        while any(_alive(c) for c in children) and time.monotonic() < deadline:
            time.sleep(0.05)
        assert not [c for c in children if _alive(c)], "workers outlived the command"
    finally:
        if proc.poll() is None:
            proc.kill()
        with contextlib.suppress(ProcessLookupError):
            os.killpg(proc.pid, signal.SIGKILL)
