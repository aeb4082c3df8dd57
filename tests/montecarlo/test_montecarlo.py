"""Monte-Carlo robustness (hexarot.montecarlo, `hexarot montecarlo`) and the plant-only
uncertainty it draws (closed-loop delay and friction, platform CoM offset and inertia scale).

Runs are shortened (0.3 s of a circle whose error window starts at 0.1 s) so that the module
stays within tens of seconds on two cores.
"""

from __future__ import annotations

import functools
import json
import os
import re
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from _text_numbers import assert_same_text

import hexarot
from hexarot import montecarlo as mc
from hexarot.cli import main
from hexarot.closed_loop import MemorySink, run_closed_loop
from hexarot.description import urdf_string
from hexarot.errors import InvalidInputError
from hexarot.geometry import DEFAULT_GEOMETRY, Geometry
from hexarot.studies import SCENARIOS, TORQUE_LIMIT, Scenario, make_controller
from hexarot.trajectories import Circle

REPO = Path(__file__).resolve().parents[2]
SHORT = Scenario("circle", Circle(), 0.3, None, 0.1)


def _strip(rows):
    """The rows without the columns that depend on the machine (wall time, worker)."""
    return [{k: v for k, v in r.items() if k not in mc.WALL_COLUMNS} for r in rows]


def _reference(seed, runs):
    """The rows of runs ``runs`` of SHORT under ``seed``, run one by one in this process."""
    params = mc.draw(mc.UncertaintySet(), seed, max(runs) + 1)
    return {i: mc.run_case(SHORT, "smc", params[i], None, TORQUE_LIMIT) for i in runs}


def _instant(scenario, controller, params, duration, torque_limit, stop=None):
    """A case that simulates nothing: a completed row whose error is the run index in mm
    (run 2: interrupted), its torque limit noted in ``message``."""
    status = mc.INTERRUPTED if params.run == 2 else mc.COMPLETED
    row = mc._empty_row(params, status, None, f"torque_limit={torque_limit!r}")
    row["max_position_error_m"] = 1e-3 * (params.run + 1)
    return row


def _spy(controller):
    """Make ``controller`` record every torque it computes and every measurement's affine."""
    base = type(controller)

    class Spy(base):
        def __call__(self, m):
            tau = super().__call__(m)
            self.computed.append(np.array(tau, dtype=float))
            self.shared.append(m.affine is not None)
            return tau

    controller.__class__ = Spy
    controller.computed, controller.shared = [], []
    return controller


@pytest.fixture(scope="module")
def model():
    return hexarot.load()


# ---- the plant-only uncertainty --------------------------------------------------------
def test_defaults_leave_runs_and_files_bit_identical(model):
    # the new Geometry fields at their defaults are the design: the same object as
    # DEFAULT_GEOMETRY (so model_same still holds) and the same URDF text as the committed
    # file, numbers to another machine's round-off (tests/_text_numbers.py)
    g = Geometry(com_offset_x=0.0, com_offset_y=0.0, platform_inertia_scale=1.0)
    assert g == DEFAULT_GEOMETRY
    assert_same_text((REPO / "robot_description" / "hexarot.urdf").read_text(), urdf_string(g),
                     "hexarot.urdf")
    sc = SCENARIOS["circle"]
    runs = []
    for kw in ({}, {"delay": 0, "damping": 0.0}):
        ctrl = make_controller("smc", model, sc.trajectory)
        runs.append(run_closed_loop(model, ctrl, 0.1, pose0=sc.pose0, **kw))
    a, b = runs
    # exact: the defaults are these values, so both runs take one code path on the same inputs
    for name in ("pose", "pose_rate", "tau", "motor_angles", "S"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)


def test_delay_applies_each_torque_one_sample_later(model):
    sc = SCENARIOS["circle"]
    for delay in (0, 1, 2):
        ctrl = _spy(make_controller("smc", model, sc.trajectory))
        res = run_closed_loop(model, ctrl, 0.05, pose0=sc.pose0, delay=delay)
        computed = np.array(ctrl.computed)  # one per control sample = per step at 1 kHz
        applied = res.tau[:-1]  # (the last sample applies none)
        assert len(computed) == len(applied) == 50
        # exact: the torque applied at sample k is the one computed at k - delay; before the
        # first arrives, the first computed torque is held
        expect = computed[np.maximum(np.arange(50) - delay, 0)]
        np.testing.assert_array_equal(applied, expect)
        if delay:  # and not the undelayed one (the torque moves by far more than round-off)
            assert np.abs(applied[delay:] - computed[delay:]).max() > 1e-3


def test_delay_and_damping_are_refused_when_invalid(model):
    sc = SCENARIOS["circle"]
    ctrl = make_controller("smc", model, sc.trajectory)
    for kw in ({"delay": -1}, {"delay": 0.5}, {"delay": 1, "rate": None}, {"damping": -0.1},
               {"damping": float("nan")}):
        with pytest.raises(InvalidInputError):
            run_closed_loop(model, ctrl, 0.01, pose0=sc.pose0, **kw)


def test_damping_dissipates_what_the_power_balance_says(model):
    # E(T) - E(0) = motor work - d * int |v|^2 dt (every joint is damped). Under the ZOH the
    # work of a step is exactly tau_k . (alpha_{k+1} - alpha_k); the dissipation integral is
    # a trapezoid on the samples. Measured residual: 7e-5 J with d = 0 (the integrator's
    # energy error), 2.9e-3 J with d = 2 against a dissipation of 20.9 J (1.4e-4 of it):
    # bound 1e-3 of the dissipation (7x margin). Ignoring the friction would leave all of it.
    sc = SCENARIOS["circle"]
    d = 2.0
    ctrl = make_controller("smc", model, sc.trajectory)
    sink = MemorySink()
    res = run_closed_loop(model, ctrl, 0.3, pose0=sc.pose0, damping=d, sink=sink)
    v = np.concatenate([c.v for c in sink.chunks])
    energy = [sum(model.energy(p, r)) for p, r in ((res.pose[0], res.pose_rate[0]),
                                                    (res.pose[-1], res.pose_rate[-1]))]
    work = np.sum(np.einsum("ij,ij->i", res.tau[:-1], np.diff(res.motor_angles, axis=0)))
    p2 = np.einsum("ij,ij->i", v, v)
    dissipated = d * np.sum(0.5 * (p2[1:] + p2[:-1])) * res.dt
    assert dissipated > 1.0  # the test has something to see
    residual = energy[1] - energy[0] - work + dissipated
    assert abs(residual) < 1e-3 * dissipated


def test_perturbed_plant_has_its_payload_and_is_never_the_model(model):
    x, y, s = 0.013, -0.007, 1.25
    g = DEFAULT_GEOMETRY.replace(com_offset_x=x, com_offset_y=y, platform_inertia_scale=s)
    plant = hexarot.load(geometry=g)
    # gravity on the pose joints at the home pose (only the platform hangs on them): the
    # potential m g z_c with z_c = Z + (R p)_z; at zero angles d(R p)_z/dtheta = p_y and
    # d(R p)_z/dphi = -p_x, so the generalised gravity is m g [1, y, -x] on (Z, theta, phi)
    pm = plant.closed_loop.model
    q = plant.to_pinocchio(plant.configuration(hexarot.NOMINAL_POSE))
    grav = pin.computeGeneralizedGravity(pm, pm.createData(), q)
    idx = plant.closed_loop.paper_to_pin[[2, 3, 4]]
    mg = g.platform_mass * g.gravity
    np.testing.assert_allclose(grav[idx], mg * np.array([1.0, y, -x]), rtol=1e-12, atol=1e-12)
    # the inertia about the centre of mass: s times the disc's, the same product written with
    # repr and read back (measured: exact); 1e-14 leaves the parser a few u of re-expression
    jid = pm.getJointId("platform_psi")
    np.testing.assert_allclose(np.diag(pm.inertias[jid].inertia),
                               s * DEFAULT_GEOMETRY.platform_inertia, rtol=1e-14)
    # the closed loop hands the plant's affine model to the controller only when plant and
    # controller are the same model: each perturbation alone must stop the sharing
    sc = SCENARIOS["circle"]
    for changes in ({}, {"com_offset_x": x}, {"com_offset_y": y},
                    {"platform_inertia_scale": s}):
        p = model if not changes else hexarot.load(geometry=DEFAULT_GEOMETRY.replace(**changes))
        for damping in (0.0, 0.1):
            ctrl = _spy(make_controller("smc", model, sc.trajectory))
            run_closed_loop(p, ctrl, 0.01, pose0=sc.pose0, damping=damping)
            same = not changes and damping == 0.0
            assert ctrl.shared == [same] * 10, (changes, damping)


# ---- the draws ---------------------------------------------------------------------------
def test_draws_fill_their_ranges_with_the_stated_moments(rng):
    u = mc.UncertaintySet()
    n = 4000
    seed = int(rng.integers(2**31))
    rows = mc.draw(u, seed, n)
    g = DEFAULT_GEOMETRY
    lo_hi = {
        "platform_mass": u.platform_mass,
        "com_offset_x": (-u.com_offset, u.com_offset),
        "com_offset_y": (-u.com_offset, u.com_offset),
        "platform_inertia_scale": (1 - u.platform_inertia, 1 + u.platform_inertia),
        "lower_link_mass": (g.lower_link_mass * (1 - u.link_mass),
                            g.lower_link_mass * (1 + u.link_mass)),
        "upper_link_mass": (g.upper_link_mass * (1 - u.link_mass),
                            g.upper_link_mass * (1 + u.link_mass)),
        "lower_link_length": (g.lower_link_length - u.link_length,
                              g.lower_link_length + u.link_length),
        "upper_link_length": (g.upper_link_length - u.link_length,
                              g.upper_link_length + u.link_length),
        "damping": u.damping, "pose_noise": u.pose_noise, "rate_noise": u.rate_noise,
    }
    cols = {}
    for name, (lo, hi) in lo_hi.items():
        x = np.array([getattr(r, name) for r in rows])
        cols[name] = x
        assert lo <= x.min() and x.max() <= hi, name
        # uniform on [lo, hi]: mean (lo+hi)/2 with standard error w/sqrt(12 n); variance
        # w^2/12 with standard error w^2 sqrt((1/80 - 1/144)/n) (from the 4th central moment
        # w^4/80); 5 standard errors each (a false alarm ~6e-7 per check)
        w = hi - lo
        assert abs(x.mean() - (lo + hi) / 2) < 5 * w / np.sqrt(12 * n), name
        assert abs(x.var() - w**2 / 12) < 5 * w**2 * np.sqrt((1 / 80 - 1 / 144) / n), name
        # and it reaches both ends: P(no draw in the outer 1 %) = 0.99^n ~ 4e-18
        assert x.min() < lo + 0.01 * w and x.max() > hi - 0.01 * w, name
    delay = np.array([r.delay for r in rows])
    assert set(delay) == {0, 1}
    assert abs(delay.mean() - 0.5) < 5 * 0.5 / np.sqrt(n)  # Bernoulli(1/2)
    # independence: the sample correlation of independent pairs has standard error 1/sqrt(n)
    names = list(cols) + ["delay"]
    cols["delay"] = delay.astype(float)
    corr = np.corrcoef(np.array([cols[k] for k in names]))
    off = np.abs(corr[~np.eye(len(names), dtype=bool)])
    assert off.max() < 5 / np.sqrt(n)
    # lower and upper are drawn independently: not one shared offset
    assert not np.allclose(cols["lower_link_length"] - g.lower_link_length,
                           cols["upper_link_length"] - g.upper_link_length)


def test_a_draw_depends_only_on_seed_and_run_index(rng):
    u = mc.UncertaintySet()
    seed = int(rng.integers(2**31))
    whole = mc.draw(u, seed, 20)
    assert mc.draw(u, seed, 10, start=5) == whole[5:15]
    assert [p.run for p in whole] == list(range(20))
    assert mc.draw(u, seed + 1, 20) != whole
    assert len({p.noise_seed for p in whole}) == 20


@pytest.mark.parametrize("changes", [
    {"platform_mass": (60.0, 6.0)}, {"platform_mass": (0.0, 6.0)}, {"com_offset": -0.01},
    {"platform_inertia": 1.0}, {"link_mass": -0.2}, {"damping": (-1.0, 0.0)},
    {"pose_noise": (1e-5, 0.0)}, {"delay": (0, -1)}, {"delay": (0.0, 0.5)},
    {"link_length": float("inf")}, {"rate_noise": 3.0},
])
def test_bad_uncertainty_sets_are_refused(changes):
    with pytest.raises(InvalidInputError, match="UncertaintySet"):
        mc.UncertaintySet(**changes)


# ---- the sweep ---------------------------------------------------------------------------
def test_table_is_the_same_whatever_the_number_of_workers(tmp_path):
    one = mc.montecarlo(SHORT, 4, seed=11, jobs=1, out=tmp_path / "one")
    two = mc.montecarlo(SHORT, 4, seed=11, jobs=2, out=tmp_path / "two", figures=False)
    assert _strip(one.rows) == _strip(two.rows)
    assert [r["run"] for r in one.rows] == [0, 1, 2, 3]
    assert all(r["status"] != mc.NOT_RUN for r in one.rows)
    # the runs differ from each other (the draws reach the plant), and the files hold the table
    errs = [r["max_position_error_m"] for r in one.rows if r["status"] == mc.COMPLETED]
    assert len(errs) >= 2 and len(set(errs)) == len(errs)
    for name in ("runs.parquet", "runs.csv"):
        assert _strip(mc.read_table(tmp_path / "one" / name)) == _strip(one.rows), name
    for name in ("summary.json", "error_cdf.png", "failures.png"):
        assert (tmp_path / "one" / name).stat().st_size > 0


def test_summary_percentiles_and_failure_rates():
    # hand-made rows: 100 completed with errors 1..100 mm, 3 ended early (2 workspace,
    # 1 surface), 1 not run
    params = mc.draw(mc.UncertaintySet(), 0, 104)
    rows = []
    for i, p in enumerate(params):
        if i < 100:
            r = mc._empty_row(p, mc.COMPLETED, None, None)
            r["max_position_error_m"] = (i + 1) * 1e-3
        elif i < 103:
            r = mc._empty_row(p, mc.ENDED_EARLY, "workspace" if i < 102 else "surface", "x")
        else:
            r = mc._empty_row(p, mc.NOT_RUN, "interrupted", "x")
        rows.append(r)
    s = mc.summarize_rows(rows)
    m = s["metrics"]["max_position_error_m"]
    # linear interpolation on 1..100: the q-th percentile is 1 + 99 q / 100 (mm)
    for q in (50, 90, 99):
        assert m[f"p{q}"] == pytest.approx((1 + 99 * q / 100) * 1e-3, rel=1e-12)
    assert m["worst"] == 0.1 and m["worst_run"] == 99 and m["n"] == 100
    assert s["failure_rate"] == pytest.approx(3 / 103)
    assert s["failure_rate_by_cause"] == pytest.approx({"surface": 1 / 103,
                                                         "workspace": 2 / 103})
    assert s["not_run"] == [103]
    assert s["metrics_over"] == "the 100 completed runs"


def test_summary_keeps_the_interrupted_flag_beside_the_interrupted_runs(tmp_path):
    # run 2 ends interrupted and the stop is raised then: runs 3, 4 never run. The flag
    # (the sweep was stopped) and the list (which runs were cut) are two keys: before, the
    # list overwrote the flag
    seen = []

    def case(*args, stop=None):
        seen.append(_instant(*args, stop=stop))
        return seen[-1]

    def stop():
        return any(r["status"] == mc.INTERRUPTED for r in seen)

    res = mc.montecarlo(SHORT, 5, jobs=1, stop=stop, case=case, out=tmp_path / "o",
                        figures=False)
    on_disk = json.loads((tmp_path / "o" / "summary.json").read_text())
    for s in (res.summary, on_disk):
        assert s["interrupted"] is True
        assert s["interrupted_runs"] == [2] and s["not_run"] == [3, 4]
        assert s["counts"] == {mc.COMPLETED: 2, mc.ENDED_EARLY: 0, mc.INTERRUPTED: 1,
                               mc.NOT_RUN: 2}
        # the percentiles are over runs 0 and 1 (errors 1 and 2 mm) only, and say so
        m = s["metrics"]["max_position_error_m"]
        assert m["n"] == 2 and m["worst"] == 2e-3 and m["worst_run"] == 1
        assert s["metrics_over"] == "the 2 completed runs"
    res = mc.montecarlo(SHORT, 2, jobs=1, case=_instant)
    assert res.summary["interrupted"] is False and res.summary["interrupted_runs"] == []


def test_torque_limit_defaults_to_the_limit_the_claims_are_made_under():
    from hexarot.cli import build_parser, paper_torque_limit

    # the library: TORQUE_LIMIT reaches every run unless None (unlimited) is asked for
    for kw, limit in (({}, TORQUE_LIMIT), ({"torque_limit": None}, None),
                      ({"torque_limit": 150.0}, 150.0)):
        res = mc.montecarlo(SHORT, 2, jobs=1, case=_instant, **kw)
        assert [r["message"] for r in res.rows] == [f"torque_limit={limit!r}"] * 2
        assert res.summary["torque_limit_Nm"] == limit
    assert TORQUE_LIMIT == 200.0  # (sized for a 60 kg payload: studies.torque_sizing)
    # the command line: the same default, stated in --help, and a way to run unlimited
    p = build_parser()
    for argv, limit in (([], TORQUE_LIMIT), (["--no-torque-limit"], None),
                        (["--torque-limit", "150"], 150.0)):
        args = p.parse_args(["montecarlo", "step", "--runs", "1", *argv])
        assert paper_torque_limit(args) == limit, argv
    sub = next(a for a in p._subparsers._group_actions[0].choices.items()
               if a[0] == "montecarlo")[1]
    assert "default 200" in " ".join(sub.format_help().split())


def _flaky(marks: Path, scenario, controller, params, duration, torque_limit, stop=None):
    """run_case, but: the process running run 1 dies the first time (os._exit), the one
    running run 2 is killed every time (SIGKILL, as kill -9), run 3 raises a plain error.
    Each attempt at runs 1 and 2 leaves a line in marks/run<i>."""
    if params.run in (1, 2):
        with open(marks / f"run{params.run}", "a") as fh:
            fh.write("attempt\n")
        if params.run == 2:
            os.kill(os.getpid(), signal.SIGKILL)
        if len((marks / "run1").read_text().splitlines()) == 1:
            os._exit(1)
    if params.run == 3:
        raise RuntimeError("boom")
    return mc.run_case(scenario, controller, params, duration, torque_limit, stop=stop)


def test_a_local_worker_that_dies_loses_no_run_and_counts_none_twice(tmp_path):
    progress = []
    res = mc.montecarlo(SHORT, 5, seed=7, jobs=2, case=functools.partial(_flaky, tmp_path),
                        out=tmp_path / "o", figures=False,
                        progress=lambda *a: progress.append(a))
    rows = res.rows
    assert [r["run"] for r in rows] == [0, 1, 2, 3, 4]
    # the runs that a death cut short ran again, alone, to the same row as run here
    ref = _reference(7, (0, 1, 4))
    for i in (0, 1, 4):
        assert _strip([rows[i]]) == _strip([ref[i]]), i
    assert len((tmp_path / "run1").read_text().splitlines()) == 2  # died once, then ran
    # the run that kills its worker every time: tried LOCAL_ATTEMPTS times, then reported
    assert len((tmp_path / "run2").read_text().splitlines()) == mc.LOCAL_ATTEMPTS
    assert rows[2]["status"] == mc.NOT_RUN and rows[2]["cause"] == "worker died"
    assert f"{mc.LOCAL_ATTEMPTS} attempts" in rows[2]["message"]
    assert rows[2]["platform_mass"] is not None and rows[2]["max_position_error_m"] is None
    # a plain exception in a run: a row that ended early, cause "error", the sweep goes on
    assert rows[3]["status"] == mc.ENDED_EARLY and rows[3]["cause"] == mc.ERROR
    assert rows[3]["message"] == "RuntimeError: boom"
    # each run counted once, as it finished (run 0, 54 kg, loses the surface: ended early)
    early = 1 + sum(ref[i]["status"] == mc.ENDED_EARLY for i in ref)
    assert [a[0] for a in progress] == [1, 2, 3, 4, 5] and progress[-1] == (5, 5, early)
    assert res.summary["counts"] == {mc.COMPLETED: 4 - early, mc.ENDED_EARLY: early,
                                     mc.INTERRUPTED: 0, mc.NOT_RUN: 1}
    assert res.summary["failures_by_cause"][mc.ERROR] == 1
    assert _strip(mc.read_table(tmp_path / "o" / "runs.parquet")) == _strip(rows)


@pytest.mark.parametrize("low, high", [(0.1, 0.14), (0.1, 0.29), (0.1, 0.45), (0.03, 0.24),
                                       (0.02, 1.5), (1e-4, 3.0)])
def test_error_cdf_axes_label_at_least_two_ticks(low, high):
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    # completed runs whose errors (mm, mrad) spread from low to high: every x axis must
    # carry two labelled ticks in view whatever the spread (a log axis within one decade
    # showed a single "10^-1")
    params = mc.draw(mc.UncertaintySet(), 0, 20)
    rows = []
    for p, e in zip(params, np.geomspace(low, high, 20), strict=True):
        r = mc._empty_row(p, mc.COMPLETED, None, None)
        r["max_position_error_m"] = r["max_orientation_error_rad"] = 1e-3 * e
        rows.append(r)
    fig = mc._cdf_figure(rows, "t")
    FigureCanvasAgg(fig).draw()
    for ax in fig.axes:
        lo, hi = sorted(ax.get_xlim())
        shown = [t.get_text() for t, x in zip(ax.xaxis.get_majorticklabels(),
                                               ax.xaxis.get_majorticklocs(), strict=True)
                 if lo <= x <= hi and t.get_text()]
        assert len(shown) >= 2, (low, high, ax.get_xscale(), shown)


# ---- the command line --------------------------------------------------------------------
@pytest.mark.parametrize("argv, words", [
    (["--runs", "0"], ("--runs", "must be > 0")),
    (["--runs", "2", "--controller", "nope"], ("available are",)),
    (["--runs", "2", "--mass", "60", "6"], ("--mass", "negative range")),
    (["--runs", "2", "--mass", "0", "6"], ("--mass", "> 0 kg")),
    (["--runs", "2", "--com-offset", "-0.01"], ("--com-offset", "negative range")),
    (["--runs", "2", "--inertia", "1.5"], ("--inertia", "fraction < 1")),
    (["--runs", "2", "--damping", "-1", "0"], ("--damping", "negative range")),
    (["--runs", "2", "--delay", "1", "0"], ("--delay", "negative range")),
    (["--runs", "2", "--seed", "-3"], ("--seed",)),
    (["--runs", "2", "--torque-limit", "0"], ("--torque-limit", "must be > 0")),
    (["--runs", "2", "--torque-limit", "9", "--no-torque-limit"], ("not allowed with",)),
])
def test_cli_refuses_bad_input_with_exit_2(tmp_path, capsys, argv, words):
    try:
        code = main(["montecarlo", "circle", *argv, "--out", str(tmp_path / "o")])
    except SystemExit as exc:  # argparse's own refusals
        code = exc.code
    assert code == 2
    err = capsys.readouterr().err
    for w in words:  # the flag the user typed, not only the library's field name
        assert w in err, (w, err)
    assert "UncertaintySet" not in err
    if "nope" in argv:  # the valid names, read from studies.CONTROLLERS
        from hexarot.studies import CONTROLLERS

        assert all(repr(c) in err for c in CONTROLLERS)
    assert not (tmp_path / "o" / "runs.csv").exists()


def _serve(reply: bytes | None):
    """A TCP server on a free local port that is not a Dask scheduler: it accepts, then sends
    ``reply`` (None: stays silent). Returns (port, close)."""
    srv = socket.socket()
    srv.bind(("127.0.0.1", 0))
    srv.listen(8)
    conns = []

    def loop():
        while True:
            try:
                c, _ = srv.accept()
            except OSError:
                return
            conns.append(c)
            if reply is not None:
                c.sendall(reply)

    threading.Thread(target=loop, daemon=True).start()

    def close():
        srv.close()
        for c in conns:
            c.close()

    return srv.getsockname()[1], close


def _free_port() -> int:
    with socket.socket() as s:  # bound, never listening: connections are refused
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


#: the refusals themselves are immediate (malformed, refused, garbage) or DASK_TIMEOUT
#: (silent, set to 1 s below); before the fix they took 7-12 s more (the Client's retries,
#: then 10 s in its destructor) and a silent port hung for ever. What a cold interpreter
#: costs before the address is tried is measured on this machine, now (1.2-2.0 s seen with
#: both cores busy, more on a loaded one): a fixed figure failed a run on a busy machine.
STARTUP_MARGIN = 1.5


@pytest.fixture(scope="module")
def startup() -> float:
    """Seconds a cold interpreter takes to import what the command imports before it tries
    the address (hexarot's CLI, the Monte Carlo package, distributed)."""
    start = time.monotonic()
    subprocess.run([sys.executable, "-c", "import hexarot.cli, hexarot.montecarlo.dask, "
                    "distributed"], check=True, capture_output=True, timeout=120)
    return time.monotonic() - start


@pytest.mark.parametrize("kind", ["malformed", "refused", "garbage", "silent", "unchecked"])
def test_cli_bad_dask_address_is_refused_at_once_and_leaves_no_file(tmp_path, kind, startup):
    # "unchecked": the address check skipped, as if the scheduler went away between it and
    # the Client: the Client's own start fails and the half-built Client must not print from
    # its destructor ("Exception ignored in Client.__del__ ... TimeoutError", after waiting
    # 2 x DASK_TIMEOUT)
    close = None
    if kind in ("malformed", "unchecked"):
        address = "notanaddress"
    elif kind == "refused":
        address = f"tcp://127.0.0.1:{_free_port()}"
    else:  # a port that takes connections but is no scheduler
        port, close = _serve(b"\xff" * 64 if kind == "garbage" else None)
        address = f"tcp://127.0.0.1:{port}"
    out = tmp_path / "o"
    # the command line, with the handshake timeout cut to 1 s (the silent port waits it out;
    # both patched in hexarot.montecarlo.dask, the module that reads them)
    code = ("import sys; import hexarot.montecarlo.dask as mcd; mcd.DASK_TIMEOUT = 1.0; "
            + ("mcd._check_dask_address = lambda a: None; " if kind == "unchecked" else "")
            + "from hexarot.cli import main; sys.exit(main(sys.argv[1:]))")
    start = time.monotonic()
    try:
        proc = subprocess.run(
            [sys.executable, "-c", code, "montecarlo", "circle", "--runs", "2", "--dask",
             address, "--out", str(out)], capture_output=True, text=True, timeout=60)
    finally:
        if close is not None:
            close()
    took = time.monotonic() - start
    assert proc.returncode == 2, proc.stderr
    err = proc.stderr.strip().splitlines()
    # one line: the refusal, no traceback from a Client's destructor after it
    assert len(err) == 1, proc.stderr
    assert err[0].startswith("hexarot montecarlo: error: ") and address in err[0]
    words = {"malformed": "is not a Dask scheduler address",
             "refused": "cannot reach the Dask scheduler", "garbage": "handshake failed",
             "silent": "no Dask handshake within 1 s",
             "unchecked": "its Client did not start within 1 s"}[kind]
    assert words in err[0]
    assert not out.exists()  # refused before anything was made
    # (the import measured just now, with a margin for the load changing, then the refusal;
    # the 10 s of the old destructor wait stays far outside)
    assert took < STARTUP_MARGIN * startup + 1.0 + mc.DASK_CONNECT_TIMEOUT + 1.0, (took,
                                                                                 startup)


def test_dask_without_distributed_says_how_to_install_it(tmp_path, capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, "distributed", None)  # `import distributed` now fails
    out = tmp_path / "o"
    code = main(["montecarlo", "circle", "--runs", "2", "--dask", "tcp://127.0.0.1:8786",
                 "--out", str(out)])
    assert code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "pip install 'hexarot[dask]'" in err[0]
    assert not out.exists()


def test_cli_sigint_keeps_the_rows_done_and_exits_130(tmp_path):
    out = tmp_path / "mc"
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    proc = subprocess.Popen(
        [sys.executable, "-m", "hexarot", "montecarlo", "circle", "--runs", "40", "--jobs",
         "2", "--duration", "1.2", "--out", str(out), "--no-figures"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    csv = out / "runs.csv"
    deadline = time.monotonic() + 60
    # wait for two finished rows (header + 2 lines) streamed to disk
    while time.monotonic() < deadline and proc.poll() is None:
        if csv.is_file() and len(csv.read_text().splitlines()) >= 3:
            break
        time.sleep(0.1)
    assert proc.poll() is None, proc.communicate()
    streamed = len(csv.read_text().splitlines()) - 1
    proc.send_signal(signal.SIGINT)
    stdout, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 130, stderr
    rows = mc.read_table(out / "runs.parquet")
    assert [r["run"] for r in rows] == list(range(40))
    status = [r["status"] for r in rows]
    done = sum(s in (mc.COMPLETED, mc.ENDED_EARLY) for s in status)
    assert done >= streamed >= 2
    assert status.count(mc.NOT_RUN) >= 1  # the table says which runs never ran
    for r in rows:
        if r["status"] == mc.NOT_RUN:
            assert r["max_position_error_m"] is None and r["platform_mass"] is not None
    summary = json.loads((out / "summary.json").read_text())
    assert summary["interrupted"] is True and summary["not_run"]
    # the percentiles are over the completed runs, and say how many
    completed = status.count(mc.COMPLETED)
    assert summary["metrics_over"] == f"the {completed} completed runs"
    assert summary["metrics"]["max_position_error_m"]["n"] == completed
    assert re.search(rf"max_position_error_m over the {completed} completed runs: median ",
                     stdout), stdout


# ---- Dask ---------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def cluster():
    distributed = pytest.importorskip("distributed")
    import dask

    # no rescheduling by the scheduler after a worker dies (its default allows 3): the task
    # fails with KilledWorker at once, so the death test exercises hexarot's own resubmission
    with dask.config.set({"distributed.scheduler.allowed-failures": 0}), \
            distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                     dashboard_address=None) as c:
        yield c


def _dies_once(marker: Path, scenario, controller, params, duration, torque_limit, stop=None):
    """run_case, but the worker process running run 1 dies the first time; run 2 raises."""
    if params.run == 1 and not marker.exists():
        marker.touch()
        os._exit(1)
    if params.run == 2:
        raise RuntimeError("boom")
    return mc.run_case(scenario, controller, params, duration, torque_limit, stop=stop)


def test_dask_table_equals_the_local_one(cluster, tmp_path):
    local = mc.montecarlo(SHORT, 4, seed=5, jobs=1)
    on_dask = mc.montecarlo(SHORT, 4, seed=5, dask=cluster.scheduler_address,
                            out=tmp_path / "d", figures=False)
    assert _strip(on_dask.rows) == _strip(local.rows)
    assert len({r["worker"] for r in on_dask.rows}) == 2  # both workers took runs


def test_dask_worker_death_loses_no_run_and_counts_none_twice(cluster, tmp_path):
    import cloudpickle

    cloudpickle.register_pickle_by_value(sys.modules[__name__])  # workers cannot import it
    marker = tmp_path / "died"
    ref = _reference(6, (0, 1))
    on_dask = mc.montecarlo(SHORT, 3, seed=6, dask=cluster.scheduler_address,
                            case=functools.partial(_dies_once, marker))
    assert marker.exists()  # a worker did die
    assert _strip(on_dask.rows[:2]) == _strip([ref[0], ref[1]])
    # a plain exception is a row (cause "error"), not a lost worker nor a crash
    r = on_dask.rows[2]
    assert (r["status"], r["cause"], r["message"]) == (mc.ENDED_EARLY, mc.ERROR,
                                                       "RuntimeError: boom")
