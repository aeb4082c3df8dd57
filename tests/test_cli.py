"""The command line: files written, exit codes, refusals."""

from __future__ import annotations

import csv
import json
import subprocess
import sys

import pytest
from _text_numbers import assert_same_text

from hexarot.cli import main

REQUIRED_SUMMARY = ("max_position_error_m", "max_orientation_error_rad", "overshoot",
                    "settling_time_s", "peak_torque_Nm", "max_closure_residual_m",
                    "transient_window_s")


def test_simulate_writes_csv_summary_and_figures(tmp_path, capsys):
    out = tmp_path / "circle"
    assert main(["simulate", "circle", "--duration", "0.3", "--out", str(out)]) == 0
    with (out / "trajectory.csv").open() as fh:
        rows = list(csv.reader(fh))
    head = rows[0]
    for col in ["t", "X", "psi", "X_des", "psi_des", "tau1", "tau6", "closure_residual"]:
        assert col in head
    assert len(rows) == 302  # header + 301 samples at 1 ms
    summary = json.loads((out / "summary.json").read_text())
    for key in REQUIRED_SUMMARY:
        assert key in summary
    for fig in ("path.png", "position_errors.png", "orientation_errors.png", "torques.png"):
        assert (out / fig).stat().st_size > 1000
    assert "max position error" in capsys.readouterr().out


def test_simulate_step_with_heavy_plant_reports_overshoot(tmp_path):
    out = tmp_path / "step"
    assert main(["simulate", "step", "--platform-mass", "30", "--duration", "0.2",
                 "--controller", "ctc", "--no-figures", "--out", str(out)]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["platform_mass_kg"] == 30.0 and summary["controller"] == "ctc"
    assert set(summary["overshoot"]) == {"X", "Y", "Z", "theta", "phi", "psi"}


@pytest.mark.parametrize("argv", [
    ["simulate", "square"],
    ["simulate", "circle", "--rate", "-5"],
    ["simulate", "circle", "--controller", "lqr"],
    ["simulate", "circle", "--platform-mass", "heavy"],
    ["frobnicate"],
])
def test_bad_arguments_exit_2(argv):
    with pytest.raises(SystemExit) as exc:
        main(argv)
    assert exc.value.code == 2


def test_unreachable_study_is_refused_before_simulating(tmp_path, capsys):
    code = main(["simulate", "circle", "--offset", "0", "0", "0.45", "0", "0", "0",
                 "--out", str(tmp_path / "x")])
    assert code == 2
    err = capsys.readouterr().err
    assert "out of reach of leg" in err and "t = " in err
    assert not (tmp_path / "x").exists()


def test_entry_point_runs():
    res = subprocess.run([sys.executable, "-m", "hexarot", "--help"], capture_output=True,
                         text=True, timeout=60)
    assert res.returncode == 0 and "simulate" in res.stdout and "reproduce" in res.stdout


def test_animate_writes_a_self_contained_page(tmp_path):
    page = tmp_path / "circle.html"
    assert main(["animate", "circle", "--duration", "0.2", "--fps", "10", "--html",
                 str(page)]) == 0
    text = page.read_text()
    assert len(text) > 100_000 and "<html" in text.lower()


def test_view_refuses_an_unreachable_pose(capsys):
    assert main(["view", "--pose", "0", "0", "1.6", "0", "0", "0", "--no-hold"]) == 2
    assert "out of reach of leg" in capsys.readouterr().err


def test_view_shows_a_pose_and_prints_the_url(capsys):
    assert main(["view", "--pose", "0", "0", "0.6", "0", "0", "0.1", "--no-hold"]) == 0
    assert "http://127.0.0.1" in capsys.readouterr().out


def test_export_mjcf_compiles_in_mujoco(tmp_path):
    import mujoco

    path = tmp_path / "hexarot.xml"
    assert main(["export", "mjcf", str(path)]) == 0
    model = mujoco.MjModel.from_xml_path(str(path))
    assert model.neq == 6 and model.nu == 6


def test_description_command_regenerates_the_committed_files(tmp_path):
    """`hexarot description` writes every file of robot_description/ (machines and MJCF
    exports) as committed: the committed files are what the code generates. The same text,
    numbers to the round-off another machine's floating point gives them (the tolerances and
    their derivation: tests/_text_numbers.py), not the same bytes."""
    import hexarot

    assert main(["description", "--out", str(tmp_path)]) == 0
    committed = hexarot.description_path()
    names = sorted(str(f.relative_to(committed)) for f in committed.rglob("*") if f.is_file())
    assert names == sorted(str(f.relative_to(tmp_path)) for f in tmp_path.rglob("*")
                           if f.is_file())
    for name in names:
        assert_same_text((committed / name).read_text(), (tmp_path / name).read_text(),
                         f"robot_description/{name} is stale: run `hexarot description`")


def test_view_plays_a_saved_result(tmp_path, capsys):
    out = tmp_path / "rot"
    assert main(["simulate", "rotation", "--duration", "0.2", "--no-figures", "--out",
                 str(out)]) == 0
    assert main(["view", "--result", str(out), "--speed", "20", "--no-hold"]) == 0
    assert "meshcat is at" in capsys.readouterr().out


def test_singular_desired_motion_is_refused(capsys):
    """A twist about Z far enough folds the legs through a parallel singularity."""
    from hexarot.errors import SingularConfigurationError, UnreachablePoseError
    from hexarot.robot import load
    from hexarot.studies import SCENARIOS, check_trajectory

    robot = load()
    refused = False
    for dpsi in (0.6, 0.9, 1.2, 1.5):
        try:
            check_trajectory(robot, SCENARIOS["rotation"].shifted([0, 0, 0, 0, 0, dpsi]))
        except SingularConfigurationError as exc:
            assert "t = " in str(exc)
            refused = True
            break
        except UnreachablePoseError:
            break
    assert refused


def test_simulate_robustness_sweeps_masses(tmp_path, capsys):
    out = tmp_path / "rob"
    assert main(["simulate", "robustness", "--masses", "6", "30", "--duration", "0.2",
                 "--jobs", "1", "--out", str(out)]) == 0
    for name in ("step_6kg", "step_30kg", "circle_6kg", "circle_30kg"):
        summary = json.loads((out / name / "summary.json").read_text())
        assert summary["platform_mass_kg"] == float(name.split("_")[1][:-2])
    assert (out / "step_Z.png").is_file() and (out / "circle_theta.png").is_file()
    assert "30 kg" in capsys.readouterr().out


def test_describe_and_export_any_mechanism(tmp_path, capsys):
    import mujoco

    import hexarot

    delta = hexarot.description_path() / "delta" / "delta.json"
    assert main(["describe", str(delta)]) == 0
    assert "mobility 9 = nv 24 - rank 15" in capsys.readouterr().out
    out = tmp_path / "delta.xml"
    assert main(["export", "mjcf", str(out), "--mechanism", str(delta)]) == 0
    model = mujoco.MjModel.from_xml_path(str(out))
    assert model.nu == 3 and model.neq == 6  # three motors, six rod-end connects
    missing = tmp_path / "nothing.json"
    assert main(["describe", str(missing)]) == 2
    assert "nothing.json" in capsys.readouterr().err


def test_workspace_command_writes_its_summary_and_figures(tmp_path, capsys):
    assert main(["workspace", "--out", str(tmp_path), "--grid", "21", "--n", "8"]) == 0
    summary = json.loads((tmp_path / "workspace.json").read_text())
    assert {"axis_ranges", "volume", "slice"} <= set(summary)
    assert (tmp_path / "axis_ranges.png").stat().st_size > 1000
    assert (tmp_path / "slice.png").stat().st_size > 1000
    assert "stopped by" in capsys.readouterr().out
