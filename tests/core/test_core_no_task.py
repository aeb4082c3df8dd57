"""A mechanism without a task (issue 20, point 4): a leg's linkage or a biped need not have a
frame the motors control. It loads, assembles, gives forward kinematics with its assembly
mode, dynamics and a simulation; what needs a task says so by name.

References: the four-bar's closed form (core_fourbar), energy conservation of the free
motion, and the same file with a task for the dynamics."""

from __future__ import annotations

import numpy as np
import pytest
from core_fourbar import closed_form, write

from hexarot import core
from hexarot.control.mechanism import TaskSlidingMode
from hexarot.core.simulation import simulate_mechanism
from hexarot.errors import InvalidInputError

#: the solvers' closure target (Kinematics.closure_tolerance)
TOL = 1e-12


@pytest.fixture()
def pair(tmp_path):
    """The four-bar without a task, and the same with its coupler-point task."""
    (tmp_path / "bare").mkdir()
    (tmp_path / "tasked").mkdir()
    return (core.load_mechanism(write(tmp_path / "bare", task=None)),
            core.load_mechanism(write(tmp_path / "tasked")))


def test_loads_and_names_no_task(pair):
    bare, _ = pair
    assert bare.task is None and bare.mobility == 1
    assert "task: none" in bare.describe() and "task=none" in repr(bare)
    assert "task" not in core.description_to_dict(bare.description)


def test_kinematics_without_a_task(pair):
    bare, _ = pair
    for crank in (0.2, 0.9, 2.0):
        res = bare.forward_kinematics_result([crank])
        coupler, rocker, _ = closed_form(crank)
        q = res.configuration
        assert float(np.abs(bare.closure_residual(q)).max()) <= TOL
        # the passive joints of the closed form (same branch as the reference), to the
        # solver's closure tolerance amplified by the linkage's conditioning (measured 1e-14)
        np.testing.assert_allclose(
            [q[bare.model.joints[bare.model.getJointId(n)].idx_q]
             for n in ("coupler_joint", "rocker_joint")], [coupler, rocker], atol=1e-10)
        assert res.task.size == 0 and res.mode in (-1, 1)


def test_dynamics_and_simulation_without_a_task(pair):
    bare, tasked = pair
    q, v = bare.q_reference, np.zeros(bare.model.nv)
    # the same model: the task does not enter the forward dynamics
    np.testing.assert_array_equal(bare.forward_dynamics(q, v, [0.3]),
                                  tasked.forward_dynamics(q, v, [0.3]))
    run = simulate_mechanism(bare, q, duration=0.5, dt=1e-3)
    assert run.ok and float(np.nanmax(run.closure_residual)) < 1e-9
    energy = run.kinetic + run.potential
    # free motion under gravity, rk4 at 1 ms: energy drift measured 2e-9 J of a ~1 J swing
    assert float(np.ptp(energy)) < 1e-7 * max(1.0, float(np.ptp(run.potential)))
    assert float(np.ptp(run.potential)) > 1e-3  # (it did move)


def test_what_needs_a_task_says_so(pair):
    bare, _ = pair
    q = bare.q_reference
    for call in (lambda: bare.task_coordinates(q), lambda: bare.task_jacobian(q),
                 lambda: bare.inverse_kinematics([0.1, 0.0, 0.1]),
                 lambda: bare.task_space_dynamics(q, np.zeros(bare.model.nv)),
                 lambda: TaskSlidingMode(bare)):
        with pytest.raises(InvalidInputError, match=r"needs a task.*fourbar has none.*'task'"):
            call()
