"""The Monte-Carlo on a machine of one's own (issue 19, point 1; hexarot.montecarlo.machine):
the uncertainty set scaled to the machine, each draw read on its own bodies (the plant's
masses, total and centre of mass against the draw), the friction on the motors, the runs the
same whatever the number of workers, and the command line."""

from __future__ import annotations

import json

import numpy as np
import pinocchio as pin
import pytest

import hexarot
from hexarot import montecarlo as mc
from hexarot import rus6_examples
from hexarot.cli import main
from hexarot.errors import InvalidInputError
from hexarot.machine_files import load_machine
from hexarot.montecarlo.machine import (
    machine_params,
    machine_plant,
    machine_uncertainty,
    run_machine_case,
)
from hexarot.study_scaling import machine_study_scale

DELTA = hexarot.description_path() / "delta" / "delta.json"
PAPER = hexarot.description_path() / "rus6" / "paper.rus6.json"
MAKER = rus6_examples.example_path("maker")
#: a set with nothing drawn but what a test asks for
STILL = dict(com_offset=0.0, platform_inertia=0.0, link_mass=0.0, link_length=0.0,
             damping=(0.0, 0.0), pose_noise=(0.0, 0.0), rate_noise=(0.0, 0.0), delay=(0, 0))


def test_the_set_is_scaled_to_the_machine():
    mech = load_machine(MAKER)
    k = machine_study_scale(mech)
    u = machine_uncertainty(mech)
    assert u.platform_mass == (0.12, pytest.approx(1.2))  # the maker's platform, to 10x
    assert u.com_offset == pytest.approx(0.02 * k) and u.link_length == pytest.approx(1e-3 * k)
    assert u.damping == (0.0, pytest.approx(0.5 * 1.0 / 200.0))  # its 1 N m servos
    assert machine_uncertainty(mech, com_offset=0.0).com_offset == 0.0
    assert machine_uncertainty(load_machine(DELTA)).link_length == 0.0


def test_a_draw_is_read_on_the_machines_own_bodies():
    mech = load_machine(PAPER)
    u = machine_uncertainty(mech)
    p = machine_params(mech, mc.draw(u, 5, 1)[0])
    assert (p.lower_link_length, p.upper_link_length) != (0.31, 0.53)  # lengths drawn
    plant = machine_plant(mech, p, lambda: load_machine(PAPER))
    assert plant.rus6.crank_length[0] == pytest.approx(p.lower_link_length, abs=1e-15)
    assert plant.rus6.rod_length[0] == pytest.approx(p.upper_link_length, abs=1e-15)
    # masses: the platform's drawn, the cranks and the rods at theirs (the total from
    # Pinocchio against the sum of the draws)
    m = plant.model
    plat = m.frames[plant.task_frame_id].parentJoint
    assert m.inertias[plat].mass == pytest.approx(p.platform_mass, rel=1e-15)
    motors = {m.getJointId(n) for n in plant.actuated_joints}
    cranks = [m.inertias[j].mass for j in motors]
    np.testing.assert_allclose(cranks, p.lower_link_mass, rtol=1e-14)
    nominal = load_machine(PAPER)
    total = p.platform_mass + 6 * p.lower_link_mass + 6 * p.upper_link_mass
    assert pin.computeTotalMass(m) == pytest.approx(total, rel=1e-12)
    # the centre of mass moved along the task frame's x and y
    lever = m.inertias[plat].lever - nominal.model.inertias[plat].lever
    rot = m.frames[plant.task_frame_id].placement.rotation
    np.testing.assert_allclose(rot.T @ lever, [p.com_offset_x, p.com_offset_y, 0.0],
                               rtol=0, atol=1e-15)


def test_lengths_are_refused_on_a_machine_that_is_no_rotary_6rus():
    mech = load_machine(DELTA)
    u = mc.UncertaintySet(platform_mass=(0.6, 6.0), link_length=1e-3)
    with pytest.raises(InvalidInputError, match="not a rotary 6-RUS file.*--link-length 0"):
        machine_params(mech, mc.draw(u, 0, 1)[0])


def test_friction_on_the_motors_only_keeps_a_light_passive_joint_integrable():
    """The Delta's rods spin about themselves with 3e-6 kg m^2: 0.3 N m s/rad there is a
    1e-5 s mode that a 1 ms explicit step cannot follow (it breaks the loops at once, seen
    with friction on every joint); on the motors the run completes."""
    mech = load_machine(DELTA)
    u = machine_uncertainty(mech, platform_mass=(0.6, 0.6), damping=(0.3, 0.3),
                            **{k: v for k, v in STILL.items() if k != "damping"})
    p = machine_params(mech, mc.draw(u, 0, 1)[0])
    row = run_machine_case(str(DELTA), "circle", "smc", p, duration=0.3)
    assert row["status"] == mc.COMPLETED, row["message"]
    assert row["max_error_X"] is not None and row["max_error_theta"] is None  # (position task)


def test_the_machine_sweep_is_the_same_on_one_or_two_workers(tmp_path):
    a = mc.montecarlo("circle", 3, seed=4, machine=DELTA, duration=0.3, jobs=1,
                      figures=False)
    b = mc.montecarlo("circle", 3, seed=4, machine=DELTA, duration=0.3, jobs=2,
                      out=tmp_path / "b", figures=False)
    strip = [{k: v for k, v in r.items() if k not in mc.WALL_COLUMNS} for r in a.rows]
    assert strip == [{k: v for k, v in r.items() if k not in mc.WALL_COLUMNS} for r in b.rows]
    summary = json.loads((tmp_path / "b" / "summary.json").read_text())
    assert summary["machine"] == "delta" and summary["model_platform_mass_kg"] == 0.6
    assert summary["uncertainty"]["platform_mass"] == [0.6, 6.0]


def test_montecarlo_machine_on_the_command_line(tmp_path, capsys):
    out = tmp_path / "mc"
    code = main(["montecarlo", "circle", "--machine", str(DELTA), "--runs", "2", "--duration",
                 "0.3", "--jobs", "1", "--no-figures", "--out", str(out)])
    assert code in (0, 3)
    text = capsys.readouterr().out
    assert "('delta' model" in text and "motors limited to the file's torques" in text
    assert (out / "runs.csv").is_file()
    assert main(["montecarlo", "circle", "--machine", str(DELTA), "--runs", "1",
                 "--no-torque-limit", "--out", str(tmp_path / "x")]) == 2
    assert "--no-torque-limit is for the paper's machine" in capsys.readouterr().err
    assert main(["montecarlo", "step", "--machine", str(MAKER), "--runs", "1", "--out",
                 str(tmp_path / "y")]) == 2
    assert "leaves the workspace of 'maker'" in capsys.readouterr().err
    assert not (tmp_path / "y").exists()
