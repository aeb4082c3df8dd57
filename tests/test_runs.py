"""Long and interrupted runs: streamed results, bounded memory, signals, exit statuses, and a
package directory that nothing writes into."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pyarrow.csv as pacsv
import pyarrow.parquet as pq
import pytest

import hexarot
from hexarot.cli import EXIT_ENDED_EARLY, EXIT_INTERRUPTED, EXIT_USAGE, main
from hexarot.closed_loop import CSV_COLUMNS, INTERRUPTED, run_closed_loop
from hexarot.compiled import LOOP_KERNELS
from hexarot.control import SlidingModeController
from hexarot.recording import DiskSink
from hexarot.studies import SCENARIOS, RunSummary, run_scenario, summarize

PACKAGE = Path(hexarot.__file__).resolve().parent


def _read_csv(path: Path) -> dict[str, np.ndarray]:
    table = pacsv.read_csv(path)
    return {n: table.column(n).to_numpy(zero_copy_only=False) for n in table.column_names}


def _env(tmp_path: Path, **extra) -> dict:
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    env.update(XDG_CACHE_HOME=str(tmp_path / "cache"), PYTHONDONTWRITEBYTECODE="1",
               MPLBACKEND="Agg", **extra)
    return env


def _cli(*argv: str) -> list[str]:
    return [sys.executable, "-m", "hexarot", *argv]


# ---- streaming equals the in-memory run ----------------------------------------------------
@pytest.mark.parametrize("scenario, mass", [("circle", 6.0), ("step", 60.0)])
def test_streamed_run_equals_the_in_memory_run(tmp_path, robot, scenario, mass):
    """Blocks of 300 steps through the disk sink give, sample for sample, the series of one
    in-memory run (the same floats: blocks change where the loop stores rows, not what it
    computes), and the streamed summary equals summarize() of the whole run; the 60 kg step
    ends at its singularity inside a later block."""
    plant = robot if mass == 6.0 else hexarot.load(platform_mass=mass)
    sc = SCENARIOS[scenario]
    whole = run_scenario(sc, plant=plant, model=robot, duration=1.0 if mass == 6.0 else None)
    acc = RunSummary(sc)
    sink = DiskSink(tmp_path, keep_points=10**6, observers=[acc])
    streamed = run_scenario(sc, plant=plant, model=robot, duration=1.0 if mass == 6.0 else None,
                            sink=sink, chunk_steps=300)
    assert streamed.status == whole.status and streamed.failure_time == whole.failure_time
    assert streamed.info["samples"] == len(whole.t)
    for name in ("t", "pose", "pose_rate", "desired", "tau", "motor_angles", "S",
                 "closure_residual"):
        np.testing.assert_array_equal(getattr(streamed, name), getattr(whole, name), name)
    csv = _read_csv(tmp_path / "trajectory.csv")
    assert tuple(csv) == CSV_COLUMNS
    # full precision: the file reads back to the run's doubles (NaN residuals are empty)
    np.testing.assert_array_equal(np.column_stack([csv[n] for n in CSV_COLUMNS]),
                                  whole.csv_columns())
    state = pq.read_table(tmp_path / "state.parquet")
    assert state.num_rows == len(whole.t)
    np.testing.assert_array_equal(state.column("q_motor3").to_numpy(), whole.motor_angles[:, 2])
    _same_summary(acc.result(streamed, sink.poses), summarize(whole, sc))


#: summary values that are sums over samples of non-negative terms (squares, |differences|):
#: added block by block, they differ from one sum over the whole run by the summation order
#: only. numpy adds the rows of an axis-0 sum one after another, so each order is within
#: (n - 1) u relative of the exact sum (u = eps / 2; n <= 1201 rows in these runs: 1.3e-13),
#: and the two within 2.7e-13; rtol 1e-12 (3.7x)
SUMMED = ("rms_position_error_m", "rms_orientation_error_rad", "rms_torque_Nm",
          "chattering_Nm_per_s")


def _same_summary(a: dict, b: dict) -> None:
    assert a.keys() == b.keys()
    for key in a:
        if key in SUMMED and a[key] is not None:
            assert a[key] == pytest.approx(b[key], rel=1e-12, abs=0), key
        else:  # maxima, final values, times of the same floats (JSON keeps them): exact
            assert a[key] == b[key], key


def test_only_a_decimated_copy_stays_in_memory(tmp_path, robot):
    """The sink keeps every stride-th sample (and the last) whatever the duration: 1.5 s at
    1 kHz with keep_points=100 keeps every 16th of the 1501 samples (94) plus the end; the
    files keep all 1501."""
    ctrl = SlidingModeController(robot, SCENARIOS["circle"].trajectory)
    sink = DiskSink(tmp_path, keep_points=100)
    res = run_closed_loop(robot, ctrl, 1.5, sink=sink, chunk_steps=400)
    assert res.info["decimation"] == 16 and len(res.t) == 95
    # exact: the loop's times are the same products k * dt
    np.testing.assert_array_equal(res.t[:-1], np.arange(0, 1501, 16) * 1e-3)
    assert res.t[-1] == 1.5
    assert pq.read_table(tmp_path / "state.parquet").num_rows == 1501


def test_a_sink_that_cannot_write_raises_instead_of_ending_the_run(tmp_path, robot):
    """A disk error is not an event of the machine: it propagates as OutputError (it was once
    reported as a 'model' failure and the run silently stopped at the first block)."""
    ctrl = SlidingModeController(robot, SCENARIOS["circle"].trajectory)
    sink = DiskSink(tmp_path / "missing-folder")
    with pytest.raises(hexarot.OutputError, match="missing-folder"):
        run_closed_loop(robot, ctrl, 1.0, sink=sink, chunk_steps=200)


def test_stop_ends_the_run_at_that_sample(robot):
    ctrl = SlidingModeController(robot, SCENARIOS["circle"].trajectory)
    calls = []

    def stop():
        calls.append(1)
        return len(calls) > 250

    res = run_closed_loop(robot, ctrl, 2.0, stop=stop)
    assert res.status == res.cause == INTERRUPTED
    assert len(res.t) == 251 and res.failure_time == pytest.approx(0.25, abs=1e-12)
    assert np.isnan(res.tau[-1]).all() and np.isfinite(res.tau[:-1]).all()
    assert np.isfinite(res.closure_residual[-1])  # measured where it stopped
    s = summarize(res, "circle")
    assert s["status"] == "interrupted" and not s["completed"] and s["duration_s"] == 0.25
    assert s["max_position_error_m"] is None and "transient window" in s["metrics_note"]


# ---- the command line: exit statuses, refusals --------------------------------------------
@pytest.mark.parametrize("bad", ["file", "proc"])
def test_unwritable_out_is_refused_before_simulating(tmp_path, capsys, bad):
    target = tmp_path / "a_file"
    target.write_text("")
    out = str(target) if bad == "file" else "/proc/hexarot-cannot-be-here"
    assert main(["simulate", "circle", "--out", out]) == EXIT_USAGE
    cap = capsys.readouterr()
    assert "simulating" not in cap.out  # refused before the run, not after it
    assert len(cap.err.strip().splitlines()) == 1 and out in cap.err


def test_absurd_duration_is_refused_with_the_space_it_needs(tmp_path, capsys):
    out = tmp_path / "never"
    assert main(["simulate", "circle", "--duration", "1e9", "--out", str(out)]) == EXIT_USAGE
    err = capsys.readouterr().err
    assert "would write about 1.8 PB" in err and "free" in err
    assert not out.exists()  # nothing half written


def test_a_study_that_ends_early_exits_3(tmp_path, capsys):
    out = tmp_path / "s60"
    code = main(["simulate", "step", "--platform-mass", "60", "--no-figures", "--out", str(out)])
    assert code == EXIT_ENDED_EARLY
    summary = json.loads((out / "summary.json").read_text())
    assert summary["cause"] == "singularity" and not summary["completed"]
    assert "ended early" in capsys.readouterr().out
    rows = _read_csv(out / "trajectory.csv")["t"]
    assert rows[-1] == pytest.approx(summary["failure_time_s"], abs=1e-12)


def test_short_run_says_why_metrics_are_missing(tmp_path, capsys):
    assert main(["simulate", "circle", "--duration", "0.2", "--no-figures",
                 "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "completed" in out
    assert "n/a (the run ended at t = 0.2 s, within the transient window [0, 1] s" in out


def test_cli_files_hold_the_values_of_the_run(tmp_path, robot):
    """trajectory.csv and summary.json of `hexarot simulate` equal an in-memory run of the
    same study; the closure residual is measured every check_every = 200 rows (README)."""
    assert main(["simulate", "rotation", "--duration", "1.2", "--no-figures",
                 "--out", str(tmp_path)]) == 0
    run = run_scenario("rotation", model=robot, duration=1.2)
    csv = _read_csv(tmp_path / "trajectory.csv")
    np.testing.assert_array_equal(np.column_stack([csv[n] for n in CSV_COLUMNS]),
                                  run.csv_columns())
    measured = np.flatnonzero(np.isfinite(csv["closure_residual"]))
    np.testing.assert_array_equal(measured, np.arange(0, 1201, 200))
    summary = json.loads((tmp_path / "summary.json").read_text())
    _same_summary(summary, json.loads(json.dumps(summarize(run, "rotation"))))


def test_robustness_prints_completed_and_exits_3_when_a_case_ends_early(tmp_path, capsys):
    code = main(["simulate", "robustness", "--masses", "6", "60", "--duration", "0.7",
                 "--jobs", "1", "--no-figures", "--out", str(tmp_path)])
    out = capsys.readouterr().out
    assert "step       6 kg: completed" in out
    # 60 kg: the step crosses its singularity at 0.585 s; the circle still ran
    assert "step      60 kg: ended early" in out and "circle    60 kg: completed" in out
    assert code == EXIT_ENDED_EARLY
    assert (tmp_path / "circle_60kg" / "summary.json").is_file()


# ---- real signals to a real process -------------------------------------------------------
def _start(tmp_path, *argv, session: bool = False):
    """The command in a subprocess; ``session``: in a process group of its own (as a
    terminal runs it), so that a signal can go to the group."""
    proc = subprocess.Popen(_cli(*argv), stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, env=_env(tmp_path), cwd=tmp_path,
                            start_new_session=session)
    return proc


def _wait_for(proc, path: Path, timeout: float = 60.0) -> None:
    """Until ``path`` exists (the run is under way), or fail."""
    end = time.monotonic() + timeout
    while not path.exists():
        if proc.poll() is not None or time.monotonic() > end:
            proc.kill()
            pytest.fail(f"the run did not start: {proc.communicate()}")
        time.sleep(0.05)


@pytest.mark.parametrize("sig, group", [(signal.SIGINT, False), (signal.SIGTERM, False),
                                        (signal.SIGINT, True)])
def test_a_signal_stops_the_run_and_keeps_what_was_simulated(tmp_path, sig, group):
    """``group``: Ctrl-C in a terminal, SIGINT to every process of the group, the figures'
    workers (hexarot.figure_pool) included: they must live on to draw the figures."""
    out = tmp_path / "run"
    proc = _start(tmp_path, "simulate", "circle", "--duration", "600", "--out", str(out),
                  session=group)
    # the first block (10 s simulated) is on disk: the loop is well under way
    _wait_for(proc, out / "state.parquet", timeout=120)
    if group:
        os.killpg(proc.pid, sig)
    else:
        proc.send_signal(sig)
    stdout, stderr = proc.communicate(timeout=60)
    assert proc.returncode == EXIT_INTERRUPTED, (stdout, stderr)
    assert "Traceback" not in stderr and signal.Signals(sig).name in stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "interrupted" and 10.0 <= summary["duration_s"] < 600
    rows = _read_csv(out / "trajectory.csv")["t"]
    assert len(rows) == round(summary["duration_s"] * 1000) + 1
    assert pq.read_table(out / "state.parquet").num_rows == len(rows)
    for fig in ("path.png", "position_errors.png", "orientation_errors.png", "torques.png"):
        assert (out / fig).stat().st_size > 1000


def test_an_interrupted_sweep_keeps_its_finished_runs(tmp_path):
    """Two workers; SIGINT once the first runs are on disk: finished runs are kept as
    they were, the runs under way end as interrupted, the rest are listed as not run."""
    out = tmp_path / "rob"
    proc = _start(tmp_path, "simulate", "robustness", "--masses", "6", "15", "30", "45",
                  "--duration", "3", "--jobs", "2", "--no-figures", "--out", str(out))
    _wait_for(proc, out / "step_6kg" / "summary.json", timeout=180)
    proc.send_signal(signal.SIGINT)
    stdout, stderr = proc.communicate(timeout=120)
    assert proc.returncode == EXIT_INTERRUPTED, (stdout, stderr)
    assert "Traceback" not in stderr
    assert "step       6 kg: completed" in stdout
    assert "interrupted at t = " in stdout or "not run" in stdout
    kept = {p.parent.name: json.loads(p.read_text()) for p in out.glob("*/summary.json")}
    assert kept["step_6kg"]["status"] == "ok" and kept["step_6kg"]["duration_s"] == 3.0
    # runs already handed to a worker end at their next sample and are kept as interrupted;
    # the others are listed as not run
    stopped = [k for k, s in kept.items() if s["cause"] == "interrupted"]
    assert stopped or "not run" in stdout
    for k in stopped:
        assert kept[k]["duration_s"] < 3.0 and kept[k]["status"] == "interrupted"


# ---- nothing writes into the installed package --------------------------------------------
def _tree(root: Path) -> set[str]:
    return {str(p.relative_to(root)) for p in root.rglob("*")}


def test_running_writes_nothing_inside_the_package(tmp_path):
    """A first run with an empty cache compiles the kernels (and says so) into the user's
    cache directory; the package directory is left as it was (numba's default cache there
    once shadowed an editable reinstall). A second run loads the cache silently."""
    before = _tree(PACKAGE)
    for first in (True, False):
        done = subprocess.run(_cli("simulate", "step", "--duration", "0.05", "--no-figures",
                                   "--out", str(tmp_path / "out")), capture_output=True,
                              text=True, env=_env(tmp_path), cwd=tmp_path, timeout=300)
        assert done.returncode == 0, done.stderr
        assert ("compiling kernels, once" in done.stderr) is first, done.stderr
    assert _tree(PACKAGE) == before
    cached = {p.name.split("-")[0] for p in
              (tmp_path / "cache" / "hexarot" / "numba").rglob("*.nbi")}
    # the paper loop's four kernels, and the core's Euler-angle ones its mechanism calls
    loop = {f"{k.py_func.__module__.rsplit('.', 1)[-1]}.{k.__name__}" for k in LOOP_KERNELS}
    assert loop <= cached and all(
        n.split(".")[0] in ("compiled", "integrators", "kinematics", "fast") for n in cached
    ), cached


def test_an_interrupted_reproduction_says_which_runs_were_interrupted(tmp_path):
    out = tmp_path / "rep"
    proc = _start(tmp_path, "reproduce", "--quick", "--jobs", "2", "--out", str(out))
    _wait_for(proc, out / "summaries.json", timeout=180)  # the first run is kept
    proc.send_signal(signal.SIGINT)
    stdout, stderr = proc.communicate(timeout=120)
    assert proc.returncode == EXIT_INTERRUPTED, (stdout, stderr)
    assert "Traceback" not in stderr
    report = (out / "report.md").read_text()
    assert "**interrupted**" in report and "| completed |" in report
    assert "not run" in report or "interrupted at t = " in report
    kept = json.loads((out / "summaries.json").read_text())
    # the runs that finished before the signal are kept with their results
    assert any(s["status"] == "ok" and s["max_closure_residual_m"] > 0 for s in kept.values())
    listed = report.count("| interrupted at t = ") + report.count("| not run |")
    assert listed >= 1 and len(kept) < 15


class _Clock:
    def __init__(self):
        self.now = 0.0

    def __call__(self) -> float:
        return self.now


class _Stream:
    def __init__(self, tty: bool):
        self.text, self.tty = "", tty

    def isatty(self) -> bool:
        return self.tty

    def write(self, s: str) -> None:
        self.text += s

    def flush(self) -> None:
        pass


@pytest.mark.parametrize("tty", [True, False])
def test_progress_lines_give_speed_and_eta(monkeypatch, tty):
    from hexarot import cli_run

    clock = _Clock()
    monkeypatch.setattr(cli_run.time, "perf_counter", clock)
    stream = _Stream(tty)
    report = cli_run.run_progress(600.0, stream)
    clock.now = 20.0
    report(100.0)  # 100 s simulated in 20 s of wall time: 5x, 500 s left = 100 s of wall
    assert "t = 100.00 / 600 s simulated" in stream.text
    assert "5.0x real time" in stream.text and "ETA 1:40" in stream.text
    assert stream.text.startswith("\r") == tty and stream.text.endswith("\n") != tty
    before = stream.text
    clock.now = 20.1
    report(100.5)  # throttled: a terminal line twice a second, a log line every 10 s
    assert stream.text == before
