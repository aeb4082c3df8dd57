"""The figures of one run for any mechanism (issue 18, point 5): a closed-loop run of the
maker 6-RUS (pose task) and of the Delta (position task) through hexarot.plotting. The drawn
data are checked against the run's own arrays (errors in mm, torques in N m), the labels name
the task coordinates and motors of the machine, and a position task has no orientation
figure."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

import numpy as np  # noqa: E402
import pytest  # noqa: E402

import hexarot  # noqa: E402
from hexarot import plotting, rus6, rus6_examples  # noqa: E402
from hexarot.control.mechanism import (  # noqa: E402
    TaskSlidingMode,
    TaskTrajectory,
)
from hexarot.control.mechanism_loop import run_mechanism_loop  # noqa: E402
from hexarot.core import load_mechanism  # noqa: E402
from hexarot.errors import InvalidInputError  # noqa: E402


def _run(mech, radius):
    home = mech.task_coordinates(mech.q_reference)
    off = np.zeros(mech.task.size)
    off[0] = radius
    path = TaskTrajectory.circle(home - off, radius, np.pi)
    return run_mechanism_loop(mech, TaskSlidingMode(mech), 0.3, trajectory=path,
                              integrator="ab2")


@pytest.fixture(scope="module")
def runs():
    maker = rus6.load(rus6_examples.example_path("maker"))
    delta = load_mechanism(hexarot.description_path() / "delta" / "delta.json")
    return {"maker": (maker, _run(maker, 0.005)), "delta": (delta, _run(delta, 0.02))}


@pytest.mark.parametrize("name", ["maker", "delta"])
def test_figures_of_any_run_show_its_own_data_and_names(runs, name):
    mech, run = runs[name]
    assert run.ok, run.status
    fig = plotting.plot_errors(run, (0, 1, 2), transient=0.1)
    for i, ax in enumerate(fig.axes[:3]):
        assert ax.get_ylabel() == f"e_{mech.task.names[i]} (mm)"
        # the same doubles scaled by 1e3: one rounding
        np.testing.assert_allclose(ax.lines[0].get_ydata(), 1e3 * run.error[:, i],
                                   rtol=4.5e-16, atol=0)
    assert f"plant {mech.name}" in fig.axes[0].get_title()
    assert "smc, 1000 Hz" in fig.axes[0].get_title()
    plotting.close_all()
    fig = plotting.plot_torques(run, transient=0.1)
    lines = fig.axes[0].lines
    assert [ln.get_label() for ln in lines] == list(mech.actuated_joints)
    for k, ln in enumerate(lines):
        np.testing.assert_array_equal(ln.get_ydata(), run.tau[:, k])  # the run's own array
    plotting.close_all()


def test_save_scenario_figures_for_any_run(runs, tmp_path):
    _, maker = runs["maker"]
    written = plotting.save_scenario_figures(maker, tmp_path / "maker", transient=0.1)
    assert [p.name for p in written] == list(plotting.SCENARIO_FIGURES)
    _, delta = runs["delta"]
    written = plotting.save_scenario_figures(delta, tmp_path / "delta", transient=0.1)
    assert [p.name for p in written] == ["path.png", "position_errors.png", "torques.png"]
    assert all(p.stat().st_size > 10_000 for p in written)
    with pytest.raises(InvalidInputError, match="orientation_errors.png"):
        plotting.save_scenario_figures(delta, tmp_path / "x", names=["orientation_errors.png"])
    with pytest.raises(InvalidInputError, match=r"0-2 \(x, y, z\)"):
        plotting.plot_errors(delta, (3,))
