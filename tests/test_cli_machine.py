"""``hexarot simulate --machine FILE --path MOTION.csv`` (issue 19, point 1, first part): any
machine file by content, a motion file of one's own interpolated by a clamped cubic spline,
and the same files as a paper study.

References: the motion file's own samples (the spline passes through them and holds them
outside), the sine the samples were taken from (the spline's rate against its derivative, to
the interpolation error of a cubic: (h^4 / 384) max|f''''| for the value, O(h^3) for the
rate), and the files read back."""

from __future__ import annotations

import json

import numpy as np
import pytest

import hexarot
from hexarot import rus6_examples
from hexarot.cli import main
from hexarot.errors import DescriptionError, InvalidInputError
from hexarot.formats import write_extended_urdf, write_mjcf
from hexarot.machine_files import load_machine, machine_format
from hexarot.motion_files import read_task_path
from hexarot.recording import read_csv_columns

MAKER = rus6_examples.example_path("maker")
DELTA = hexarot.description_path() / "delta" / "delta.json"
W = np.pi  # rad/s, the sway's angular frequency


def _sway(path, x0, amp_mm=5.0, yaw_deg=3.0, samples=41, duration=2.0, mm=True):
    """A sway in x and yaw about ``x0`` (m, rad), written in mm and degrees (or m, rad)."""
    t = np.linspace(0.0, duration, samples)
    s = np.sin(W * t)
    k, a = (1e3, 180 / np.pi) if mm else (1.0, 1.0)
    rows = ["t,X,y,z,roll,pitch,yaw"]
    for tt, ss in zip(t, s, strict=True):
        x = x0 + np.array([amp_mm * 1e-3 * ss, 0, 0, 0, 0, np.radians(yaw_deg) * ss])
        rows.append(",".join(repr(float(v)) for v in (tt, *(x[:3] * k), *(x[3:] * a))))
    path.write_text("\n".join(rows) + "\n")
    return t


def test_the_motion_file_is_its_samples_and_a_smooth_path_through_them(tmp_path):
    mech = load_machine(MAKER)
    x0 = mech.task_coordinates(mech.q_reference)
    t = _sway(tmp_path / "sway.csv", x0)
    path = read_task_path(tmp_path / "sway.csv", mech.task.names, ("mm", "deg"))
    np.testing.assert_allclose(path.x[:, 0], x0[0] + 5e-3 * np.sin(W * t), rtol=0, atol=1e-15)
    np.testing.assert_allclose(path.x[:, 5], np.radians(3.0) * np.sin(W * t), rtol=0,
                               atol=1e-15)
    traj = path.trajectory()
    x, xd, _ = traj.table(t)
    np.testing.assert_allclose(x, path.x, rtol=0, atol=1e-15)  # through the samples
    # between them, the sine to a cubic's interpolation error: h = 0.05 s, amplitude 5 mm:
    # h^4/384 w^4 A = 1.6e-8 m; rate O(h^3 w^4 A) ~ 6e-6 m/s; away from the ends, where the
    # clamped condition (rest) differs from the sine's rate: a spline's end error decays by
    # 2 - sqrt(3) = 0.27 an interval, so 12 intervals in it is below 1e-10 of h |v|
    tm = np.linspace(0.6, 1.4, 33)
    xm, xdm, _ = traj.table(tm)
    np.testing.assert_allclose(xm[:, 0], x0[0] + 5e-3 * np.sin(W * tm), rtol=0, atol=5e-8)
    np.testing.assert_allclose(xdm[:, 0], 5e-3 * W * np.cos(W * tm), rtol=0, atol=2e-5)
    # clamped: at rest at both ends, and held outside
    assert np.abs(xd[[0, -1]]).max() < 1e-12
    xo, xdo, xddo = traj.table([-1.0, 5.0])
    np.testing.assert_allclose(xo, path.x[[0, -1]], rtol=0, atol=1e-15)
    assert not np.any(xdo) and not np.any(xddo)


def test_bad_motion_files_are_refused_by_name(tmp_path):
    names = ("x", "y", "z")
    cases = {"t,x,y\n0,0,0\n1,0,0\n": r"missing columns \['z'\]",
             "t,x,y,z\n0,0,0,0\n0,1,0,0\n": "t must increase strictly; line 3",
             "t,x,y,z\n0,0,0,0\n1,a,0,0\n": r"line 3, column 'x': 'a' is not a number",
             "t,x,y,z\n0,0,0,0\n1,,0,0\n": r"line 3, column 'x': '' is not a number",
             "t,x,y,z,yaw,psi\n0,0,0,0,0,0\n1,0,0,0,0,0\n": r"'yaw' and 'psi' both give "
                                                             r"'psi'",
             "t,x,y,z\n0,0,0,0\n": "at least 2 row"}
    for k, (text, match) in enumerate(cases.items()):
        (tmp_path / f"{k}.csv").write_text(text)
        with pytest.raises(InvalidInputError, match=match):
            read_task_path(tmp_path / f"{k}.csv", names)
    with pytest.raises(InvalidInputError, match="units"):
        read_task_path(tmp_path / "0.csv", names, ("inch", "rad"))
    (tmp_path / "extra.csv").write_text("t,x,y,z,yaww\n0,0,0,0,0\n1,0,0,0,0\n")
    with pytest.warns(UserWarning, match=r"columns \['yaww'\] .* ignored"):
        read_task_path(tmp_path / "extra.csv", names)


def test_machine_files_are_recognised_by_content(tmp_path):
    mech = load_machine(DELTA)
    write_mjcf(mech, tmp_path / "delta_model.txt")  # (the suffix is not trusted)
    write_extended_urdf(mech.description, tmp_path / "robot.yaml")
    (tmp_path / "notes.json").write_text(json.dumps({"format": "something-else"}))
    assert machine_format(MAKER) == "hexarot-rus6/1"
    assert machine_format(DELTA) == "hexarot-mechanism/2"
    assert machine_format(tmp_path / "delta_model.txt") == "mjcf"
    assert machine_format(tmp_path / "robot.yaml") == "extended-urdf"
    for other in (tmp_path / "delta_model.txt", tmp_path / "robot.yaml"):
        back = load_machine(other)
        assert back.joint_names == mech.joint_names and back.task == mech.task
    with pytest.raises(DescriptionError, match="not a machine file.*hexarot-rus6/1.*mjcf"):
        machine_format(tmp_path / "notes.json")


def test_simulate_a_machine_of_ones_own_on_a_motion_file(tmp_path):
    mech = load_machine(MAKER)
    x0 = mech.task_coordinates(mech.q_reference)
    _sway(tmp_path / "sway.csv", x0)
    out = tmp_path / "run"
    code = main(["simulate", "--machine", str(MAKER), "--path", str(tmp_path / "sway.csv"),
                 "--units", "mm,deg", "--duration", "1", "--out", str(out), "--no-figures"])
    assert code == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["plant"] == "maker" and summary["scenario"] == "sway"
    assert summary["status"] == "ok" and summary["completed"]
    cols = read_csv_columns(out / "trajectory.csv", ["t", "x_des", "psi_des", "x", "psi"])
    # the desired path is the motion file's sine (interpolated: the bound above)
    inner = (cols["t"] > 0.6) & (cols["t"] < 0.95)  # (the bound above; the run ends at 1 s)
    np.testing.assert_allclose(cols["x_des"][inner],
                               x0[0] + 5e-3 * np.sin(W * cols["t"][inner]), rtol=0, atol=5e-8)
    # and the platform followed it (the paper's SMC, 1 kHz: within its boundary layer)
    assert summary["max_position_error_m"] < 1e-4


def test_simulate_refuses_what_it_cannot_run(tmp_path, capsys):
    assert main(["simulate"]) == 2
    assert "give a study of the paper's machine" in capsys.readouterr().err
    assert main(["simulate", "robustness", "--machine", str(DELTA)]) == 2
    assert "the robustness study varies the paper machine's payload" in capsys.readouterr().err
    assert main(["simulate", "circle", "--machine", str(DELTA), "--path", "p.csv"]) == 2
    assert "a study (circle) or --path, not both" in capsys.readouterr().err
    assert main(["simulate", "circle", "--path", "p.csv"]) == 2
    # a path out of the Delta's reach (1 m down) is refused before it runs, naming the time
    x0 = load_machine(DELTA).task_coordinates(load_machine(DELTA).q_reference)
    (tmp_path / "far.csv").write_text("t,x,y,z\n" + "\n".join(
        f"{t},{x0[0]},{x0[1]},{x0[2] - 1.0 * t}" for t in (0.0, 0.5, 1.0)))
    capsys.readouterr()
    code = main(["simulate", "--machine", str(DELTA), "--path", str(tmp_path / "far.csv"),
                 "--out", str(tmp_path / "far"), "--no-figures"])
    assert code == 2 and "leaves the workspace of 'delta' at t =" in capsys.readouterr().err
    assert not (tmp_path / "far" / "trajectory.csv").exists()


def test_a_path_beyond_the_servo_limits_is_refused_naming_the_leg(tmp_path, capsys):
    """A yaw of 30 deg on a platform with +-25 deg servos (the rods reach it): simulate and
    animate refuse it before running, naming the leg and the time (they ran through it)."""
    from hexarot import rus6

    desc = rus6.symmetric(0.08, 0.055, 0.025, 0.15, 40, 20, limits_deg=25, name="tight")
    machine = rus6.write(desc, tmp_path / "tight.rus6.json")
    x0 = np.array(desc.reference_pose)
    sol = rus6.inverse_kinematics(desc, x0 + [0, 0, 0, 0, 0, np.radians(30.0)], check=False)
    assert sol.reachable[0] and (sol.headroom[0] < 0).any()  # (the limits, not the reach)
    _sway(tmp_path / "yaw.csv", x0, amp_mm=0.0, yaw_deg=30.0)
    for command in (["simulate", "--out", str(tmp_path / "s"), "--no-figures"],
                    ["animate", "--html", str(tmp_path / "a.html")]):
        code = main([command[0], "--machine", str(machine), "--path",
                     str(tmp_path / "yaw.csv"), "--units", "mm,deg", *command[1:]])
        err = capsys.readouterr().err
        assert code == 2 and "motor_limit" in err and "at t = " in err, (command, err)


def test_a_path_in_other_units_is_refused(tmp_path, capsys):
    mech = load_machine(MAKER)
    _sway(tmp_path / "mm.csv", mech.task_coordinates(mech.q_reference))  # (mm and degrees)
    code = main(["simulate", "--machine", str(MAKER), "--path", str(tmp_path / "mm.csv"),
                 "--out", str(tmp_path / "x"), "--no-figures"])
    assert code == 2
    err = capsys.readouterr().err
    assert "more than the machine's size" in err and "--units" in err


def test_forward_kinematics_refuses_motors_beyond_their_limits():
    mech = load_machine(MAKER)  # servos limited to +-80 deg
    motors = mech.motor_positions(mech.q_reference)
    motors[2] = 3.0
    with pytest.raises(InvalidInputError, match=r"motor3 = 3 rad outside \[-1.396, 1.396\]"):
        mech.forward_kinematics(motors)
    with pytest.warns(UserWarning, match="motors beyond their limits"):
        try:
            mech.forward_kinematics(motors, limits="warn")
        except hexarot.HexarotError:
            pass  # (3 rad may not assemble: the warning came first)
    with pytest.raises(InvalidInputError, match="limits must be"):
        mech.forward_kinematics(motors, limits="clip")


def test_animate_a_machine_of_ones_own(tmp_path, capsys):
    mech = load_machine(MAKER)
    _sway(tmp_path / "sway.csv", mech.task_coordinates(mech.q_reference), samples=11)
    html = tmp_path / "maker.html"
    assert main(["animate", "--machine", str(MAKER), "--path", str(tmp_path / "sway.csv"),
                 "--units", "mm,deg", "--html", str(html), "--fps", "10"]) == 0
    assert "21 frames over 2 s" in capsys.readouterr().out  # 0 to 2 s at 10 fps
    text = html.read_text()
    assert text.startswith("<!DOCTYPE html>") and "meshcat" in text and len(text) > 100_000
    assert main(["animate", "--html", str(html)]) == 2  # neither a study nor a machine
    # a motion file beside a study is refused, not ignored
    assert main(["animate", "circle", "--path", "p.csv", "--html", str(html)]) == 2
    assert "--path and --task-frame go with --machine" in capsys.readouterr().err


PAPER_RUS6 = hexarot.description_path() / "rus6" / "paper.rus6.json"


def test_a_paper_study_runs_scaled_on_a_machine(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["simulate", "circle", "--machine", str(PAPER_RUS6), "--duration", "0.3",
                 "--no-figures", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "the paper's circle study about the reference pose, positions scaled by 1 (the " \
           "machine's size against the paper's), on 'paper'" in text
    # the file's motors (200 N m) give K = 100 on the circle's first 0.3 s (on the whole
    # circle they cap it along y: hexarot.control.gains' tests)
    assert "motors limited to the file's 200 N m" in text
    assert "gains from the machine: Lambda = rate/100 = 10 1/s; K = 100 x size 1 on " \
           "positions, 100 on angles: K [x=100 y=100 z=100 theta=100 phi=100 psi=100]; " \
           "Phi = K/200" in text
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "ok"
    col = read_csv_columns(out / "trajectory.csv", ["t", "x", "x_des"])
    # the paper's circle: x_des = 0.3 cos(pi t) about the home, on its own machine
    np.testing.assert_allclose(col["x_des"], 0.3 * np.cos(np.pi * col["t"]), rtol=0,
                               atol=1e-9)
    # the maker cannot follow the paper's step scaled to it: refused before running
    assert main(["simulate", "step", "--machine", str(MAKER), "--out",
                 str(tmp_path / "no")]) == 2
    err = capsys.readouterr().err
    assert "the paper's step study about the reference pose, positions scaled by 0.1607 (the " \
           "machine's size against the paper's) leaves the workspace of 'maker'" in err
    assert "give --study-scale S to scale it otherwise" in err
    assert not (tmp_path / "no").exists()
    # scaled down to fit: the circle at 5 % of the paper's, 15 mm
    out = tmp_path / "small"
    assert main(["simulate", "circle", "--machine", str(MAKER), "--study-scale", "0.05",
                 "--duration", "0.3", "--no-figures", "--out", str(out)]) == 0
    col = read_csv_columns(out / "trajectory.csv", ["t", "x_des"])
    np.testing.assert_allclose(col["x_des"], 0.05 * 0.3 * np.cos(np.pi * col["t"]), rtol=0,
                               atol=1e-9)


def test_simulate_machine_refuses_the_paper_studys_own_options(capsys):
    for flags in (["--platform-mass", "1"], ["--offset", "0", "0", "0.01", "0", "0", "0"]):
        assert main(["simulate", "--machine", str(MAKER), *flags]) == 2
        assert "change the paper machine's study" in capsys.readouterr().err


def test_a_motion_faster_than_the_servos_is_refused(tmp_path, capsys):
    mech = load_machine(MAKER)
    x0 = mech.task_coordinates(mech.q_reference)
    t = np.linspace(0.0, 1.0, 1001)
    rows = ["t,x,y,z,theta,phi,psi"] + [",".join(repr(float(v)) for v in (
        tt, x0[0] + 0.01 * np.sin(2 * np.pi * 8 * tt), *x0[1:])) for tt in t]
    (tmp_path / "fast.csv").write_text("\n".join(rows) + "\n")
    assert main(["simulate", "--machine", str(MAKER), "--path", str(tmp_path / "fast.csv"),
                 "--out", str(tmp_path / "r")]) == 2
    assert "beyond its 6 rad/s speed limit (the file's motor_speed)" in capsys.readouterr().err


def test_an_output_that_is_a_folder_is_refused_cleanly(tmp_path, capsys):
    (tmp_path / "d").mkdir()
    assert main(["export", "mjcf", str(tmp_path / "d"), "--machine", str(MAKER)]) == 2
    assert "is a folder: give the name of the file to write" in capsys.readouterr().err
    assert main(["animate", "--machine", str(MAKER), "--html", str(tmp_path / "d")]) == 2
    assert "Is a directory" in capsys.readouterr().err


def test_view_shows_a_machine_at_rest_along_a_study_and_replaying_a_run(tmp_path, capsys):
    assert main(["view", "--machine", str(DELTA), "--no-hold"]) == 0
    assert "meshcat is at http://127.0.0.1" in capsys.readouterr().out
    assert main(["view", "circle", "--machine", str(DELTA), "--speed", "100",
                 "--no-hold"]) == 0
    out = tmp_path / "run"
    assert main(["simulate", "--machine", str(DELTA), "--duration", "0.2", "--no-figures",
                 "--out", str(out)]) == 0
    assert main(["view", "--machine", str(DELTA), "--result", str(out), "--speed", "50",
                 "--no-hold"]) == 0
    capsys.readouterr()
    assert main(["view", "--machine", str(DELTA), "--pose", "0", "0", "-1.2",
                 "--no-hold"]) == 0


def test_view_refuses_what_it_cannot_show(capsys):
    assert main(["view", "--machine", str(DELTA), "--pose", "0", "0", "-1", "0", "0", "0",
                 "--no-hold"]) == 2
    assert "--pose takes the 3 task coordinates of 'delta': x y z, got 6" in \
        capsys.readouterr().err
    assert main(["view", "circle", "--machine", str(DELTA), "--pose", "0", "0", "-1",
                 "--no-hold"]) == 2
    assert "give one of a study, --path, --result and --pose, not a study and --pose" in \
        capsys.readouterr().err
    assert main(["view", "--path", "p.csv", "--no-hold"]) == 2
    assert "--path and --task-frame go with --machine" in capsys.readouterr().err
    assert main(["view", "--pose", "0", "0", "0.6", "--no-hold"]) == 2
    assert "--pose takes the 6 pose coordinates" in capsys.readouterr().err
    assert main(["view", "step", "--machine", str(MAKER), "--no-hold"]) == 2
    assert "leaves the workspace of 'maker'" in capsys.readouterr().err


def test_every_command_that_takes_a_machine_takes_it_as_machine(tmp_path, capsys):
    assert main(["describe", "--machine", str(DELTA)]) == 0
    assert capsys.readouterr().out.startswith("mechanism delta")
    assert main(["describe"]) == 2
    assert "give a machine file (FILE or --machine FILE)" in capsys.readouterr().err
    assert main(["workspace", str(MAKER), "--machine", str(PAPER_RUS6), "--out",
                 str(tmp_path / "w")]) == 2
    assert "give the machine once" in capsys.readouterr().err
    assert main(["design", "--machine", str(DELTA), "--paths", "x.csv"]) == 2
    assert "format is 'hexarot-mechanism/2', expected 'hexarot-rus6/1'" in capsys.readouterr().err


def test_view_takes_a_pose_in_the_units_given_and_refuses_one_out_of_reach(capsys):
    mech = load_machine(MAKER)
    x0 = mech.task_coordinates(mech.q_reference)
    mm = [f"{1e3 * v:.6g}" for v in x0[:3]] + ["0", "0", "5"]
    assert main(["view", "--machine", str(MAKER), "--pose", *mm, "--units", "mm,deg",
                 "--no-hold"]) == 0
    capsys.readouterr()
    # the same numbers read as metres: 115 m up, refused by size before any viewer starts
    assert main(["view", "--machine", str(MAKER), "--pose", *mm, "--no-hold"]) == 2
    assert "are its units m and rad?" in capsys.readouterr().err
    assert main(["view", "--machine", str(MAKER), "--pose", "0", "0", "0.3", "0", "0", "0",
                 "--no-hold"]) == 2
    err = capsys.readouterr().err
    assert "--pose is not a pose of 'maker': leg 1 reach" in err and "meshcat" not in err
