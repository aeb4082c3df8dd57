"""A run of any mechanism writes the same files as a paper run (issue 18, point 5):
trajectory.csv and state.parquet streamed block by block, summary.json, by the same sink and
summary as the paper machine's; and the loop's blocks, interrupts and progress.

References are independent of the writer: the columns are read back with pyarrow and checked
against the run in memory, the task columns against the mechanism's own forward kinematics of
the recorded q, and the summary's metrics against numpy on the CSV's own columns."""

from __future__ import annotations

import json
import xml.etree.ElementTree as ET

import numpy as np
import pyarrow.parquet as pq
import pytest

import hexarot
from hexarot import rus6, rus6_examples
from hexarot.closed_loop import CSV_COLUMNS
from hexarot.control.mechanism import TaskSlidingMode, TaskTrajectory
from hexarot.control.mechanism_loop import run_mechanism_loop
from hexarot.core import Mechanism, load_mechanism, read_description
from hexarot.errors import InvalidInputError, OutputError
from hexarot.recording import RunFolder, read_csv_columns
from hexarot.run_data import INTERRUPTED, MemorySink, csv_column_names
from hexarot.run_summary import Study
from hexarot.studies import summarize

DURATION, TRANSIENT = 0.3, 0.1
#: a task coordinate from the recorded q by the mechanism's own FK: both are one FK of the
#: same q (the loop's and this test's), so they agree to a few ulps of 1 m (measured 0)
FK_AGREEMENT = 1e-14


def _machine(name):
    if name == "maker":
        return rus6.load(rus6_examples.example_path("maker")), 0.005
    return load_mechanism(hexarot.description_path() / "delta" / "delta.json"), 0.02


def _run(mech, radius, **kw):
    home = mech.task_coordinates(mech.q_reference)
    off = np.zeros(mech.task.size)
    off[0] = radius
    path = TaskTrajectory.circle(home - off, radius, np.pi)
    return run_mechanism_loop(mech, TaskSlidingMode(mech), DURATION, trajectory=path,
                              integrator="ab2", **kw)


@pytest.fixture(scope="module", params=["maker", "delta"])
def written(request, tmp_path_factory):
    mech, radius = _machine(request.param)
    out = tmp_path_factory.mktemp(request.param)
    folder = RunFolder(out, Study(request.param, DURATION, TRANSIENT))
    run = _run(mech, radius, sink=folder.sink, chunk_steps=64)  # (five blocks)
    summary = folder.finish(run)
    return mech, radius, out, run, summary


def test_trajectory_csv_holds_the_run_by_the_machines_names(written):
    mech, radius, out, run, _ = written
    assert run.ok, run.status
    names = csv_column_names(mech.task.names, mech.actuated_joints)
    cols = read_csv_columns(out / "trajectory.csv", names)
    memory = _run(mech, radius)  # the same run, kept in memory in one block
    # (shortest-repr text reads back to the same double; the two runs are the same
    # computation in this process)
    np.testing.assert_array_equal(cols["t"], memory.t)
    for i, n in enumerate(mech.task.names):
        np.testing.assert_array_equal(cols[n], memory.pose[:, i])
        np.testing.assert_array_equal(cols[f"{n}_des"], memory.desired[:, i])
        np.testing.assert_array_equal(cols[f"S_{n}"], memory.S[:, i])
    for k, m in enumerate(mech.actuated_joints):
        np.testing.assert_array_equal(cols[f"tau_{m}"], memory.tau[:, k])
        np.testing.assert_array_equal(cols[f"q_{m}"], memory.motors[:, k])
    assert len(cols["t"]) == int(round(DURATION * 1000)) + 1
    # the paper's own columns are the same rule on its names
    assert csv_column_names() == CSV_COLUMNS


def test_state_parquet_rows_are_states_of_the_machine(written):
    mech, _, out, run, _ = written
    table = pq.read_table(out / "state.parquet")
    q = np.column_stack([table[f"q_{n}"].to_numpy() for n in mech.q_names])
    v = np.column_stack([table[f"v_{n}"].to_numpy() for n in mech.v_names])
    assert table.num_rows == len(run.t) and pq.ParquetFile(out / "state.parquet") \
        .num_row_groups == 5
    for k in (0, 77, len(q) - 1):
        np.testing.assert_allclose(mech.task_coordinates(q[k]),
                                   [table[n][k].as_py() for n in mech.task.names],
                                   rtol=0, atol=FK_AGREEMENT)
        # the rate column is the task Jacobian times the recorded v
        rate = mech._task_jacobian(q[k]) @ v[k]
        np.testing.assert_allclose(rate, [table[f"d{n}"][k].as_py() for n in mech.task.names],
                                   rtol=0, atol=FK_AGREEMENT)
    # the motors' state columns are the motor columns of the CSV
    cols = read_csv_columns(out / "trajectory.csv",
                            [f"q_{m}" for m in mech.actuated_joints])
    for m in mech.actuated_joints:
        np.testing.assert_array_equal(table[f"q_{m}"].to_numpy(), cols[f"q_{m}"])


def test_summary_json_is_the_papers_summary_of_this_run(written):
    mech, _, out, run, summary = written
    assert json.loads((out / "summary.json").read_text()) == summary
    cols = read_csv_columns(out / "trajectory.csv", csv_column_names(mech.task.names,
                                                                     mech.actuated_joints))
    t = cols["t"]
    win = t >= TRANSIENT
    err = np.column_stack([cols[f"e_{n}"] for n in mech.task.names])[win]
    assert summary["max_error_per_coordinate"] == {
        n: float(np.abs(err[:, i]).max()) for i, n in enumerate(mech.task.names)}
    assert summary["max_position_error_m"] == float(np.abs(err[:, :3]).max())
    # summation order differs (five blocks here): a few ulps of the sum of n terms
    rms = np.sqrt(np.mean(np.sum(err[:, :3] ** 2, axis=1)))
    assert summary["rms_position_error_m"] == pytest.approx(rms, rel=1e-13)
    tau = np.column_stack([cols[f"tau_{m}"] for m in mech.actuated_joints])
    assert summary["peak_torque_Nm"] == list(np.nanmax(np.abs(tau), axis=0))
    assert summary["plant"] == summary["model"] == mech.name
    assert summary["platform_mass_kg"] is None
    # the masses the URDF lists, read with xml.etree
    urdf_mass = sum(float(m.get("value")) for m in ET.fromstring(mech.urdf).iter("mass"))
    assert summary["plant_mass_kg"] == summary["model_mass_kg"] == pytest.approx(urdf_mass,
                                                                                 rel=1e-12)
    assert summary["task_coordinates"] == list(mech.task.names)
    if mech.task.size == 3:  # a position task has no orientation to report
        assert summary["max_orientation_error_rad"] is None
        assert summary["rms_orientation_error_rad"] is None
    else:
        assert summary["max_orientation_error_rad"] == float(np.abs(err[:, 3:]).max())
    # the keys a paper run's summary has, plus the plant and its task's names
    paper = summarize(hexarot.run_scenario("circle", duration=1.1), "circle")  # (past 1 s)
    assert set(summary) == set(paper) | {"plant", "model", "plant_mass_kg", "model_mass_kg",
                                         "task_coordinates"}
    assert summary["completed"] is True and summary["scenario"] in ("maker", "delta")


def test_blocks_and_interrupts():
    mech, radius = _machine("delta")
    whole = _run(mech, radius)
    sink = MemorySink()
    blocks = _run(mech, radius, sink=sink, chunk_steps=37)
    assert [len(c) for c in sink.chunks] == [37] * 8 + [5]
    assert [c.start for c in sink.chunks] == [37 * i for i in range(9)]
    for name in ("t", "pose", "pose_rate", "desired", "tau", "motor_angles", "S",
                 "closure_residual"):
        np.testing.assert_array_equal(getattr(blocks, name), getattr(whole, name))
    # S is the law's own surface: Lambda e + e_dot with the controller's Lambda (10 1/s)
    np.testing.assert_allclose(whole.S, 10.0 * whole.error + (whole.pose_rate
                                                               - whole.desired_rate),
                               rtol=0, atol=1e-15)
    polls, seen = [], []

    def stop():
        polls.append(1)
        return len(polls) > 40

    cut = _run(mech, radius, stop=stop, progress=seen.append)
    assert cut.status == cut.cause == INTERRUPTED
    assert len(cut.t) == 41 and np.isnan(cut.tau[-1]).all()
    assert cut.failure_time == pytest.approx(0.040, abs=1e-15)
    np.testing.assert_array_equal(cut.pose, whole.pose[:41])
    np.testing.assert_array_equal(cut.tau[:-1], whole.tau[:40])
    assert seen == [0.0]  # (every 500 samples)


def test_the_folder_is_made_or_refused_before_the_run(tmp_path):
    out = tmp_path / "new" / "run"
    RunFolder(out, Study("s", 0.1))  # (created)
    assert out.is_dir()
    (tmp_path / "file").write_text("")
    with pytest.raises(OutputError, match="exists and is not a folder"):
        RunFolder(tmp_path / "file", Study("s", 0.1))


@pytest.mark.parametrize("kw, match", [
    ({"target": (0.0, 0.0, 1.0)}, "needs its start too"),
    ({"start": (0.0, 0.0), "target": (0.0, 0.0, 1.0)}, "start has 2 coordinates, target 3"),
    ({"transient": -1.0}, "transient >= 0"),
])
def test_a_study_that_makes_no_sense_is_refused(kw, match):
    with pytest.raises(InvalidInputError, match=match):
        Study("s", 1.0, **kw)


def test_a_target_of_the_wrong_size_is_refused_when_the_run_starts(tmp_path):
    mech, radius = _machine("delta")
    folder = RunFolder(tmp_path, Study("s", 0.1, start=(0.0,) * 6, target=(0.0,) * 6))
    with pytest.raises(InvalidInputError, match="target has 6 coordinates, the run's task 3"):
        _run(mech, radius, sink=folder.sink)


def test_a_plain_trajectory_is_evaluated_at_the_samples_run_only():
    mech, _ = _machine("delta")
    home = mech.task_coordinates(mech.q_reference)
    times = []

    def path(t):
        times.append(t)
        return home, np.zeros(3), np.zeros(3)

    polls = []
    run_mechanism_loop(mech, TaskSlidingMode(mech), 5.0, trajectory=TaskTrajectory(path, 3),
                       integrator="ab2", stop=lambda: polls.append(1) or len(polls) > 20)
    assert times == pytest.approx([k * 1e-3 for k in range(21)], abs=1e-15)


def test_an_unassembled_q0_and_another_machines_state_are_refused():
    mech, _ = _machine("delta")
    with pytest.raises(InvalidInputError, match=r"q0 does not close the loops of 'delta'"):
        run_mechanism_loop(mech, TaskSlidingMode(mech), 0.1, q0=np.zeros(mech.model.nq))
    # the same joints, every rod 1 mm longer: measure='state' would read a wrong state
    desc = read_description(hexarot.description_path() / "delta" / "delta.json")
    urdf = mech.urdf.replace('<origin xyz="0.0 0.0 -1.244" rpy="0.0 0.0 0.0" />',
                             '<origin xyz="0.0 0.0 -1.245" rpy="0.0 0.0 0.0" />')
    assert urdf != mech.urdf
    other = Mechanism(desc, urdf_xml=urdf)
    with pytest.raises(InvalidInputError, match=r"other kinematics than the plant.*"
                                                r"measure='motors'"):
        run_mechanism_loop(mech, TaskSlidingMode(other), 0.1)
    run = run_mechanism_loop(mech, TaskSlidingMode(other, measure="motors"), 0.02)
    assert run.ok


def test_the_residual_that_broke_the_loops_is_in_the_summary(tmp_path):
    mech, _ = _machine("maker")
    home = mech.task_coordinates(mech.q_reference)
    folder = RunFolder(tmp_path, Study("far", 1.0, 0.0))
    run = run_mechanism_loop(mech, TaskSlidingMode(mech), 1.0, integrator="ab2",
                             trajectory=TaskTrajectory.line(home, home + [0, 0, 0.1, 0, 0, 0],
                                                            0.1), sink=folder.sink)
    assert run.cause == "closure", run.status
    summary = folder.finish(run)
    # the run stops when a projection meets a residual above the plant's 1e-3 bound
    assert summary["max_closure_residual_m"] > 1e-3
