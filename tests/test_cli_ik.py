"""``hexarot ik --machine FILE POSES.csv`` (issue 19, point 2): one row per pose with every
motor's angle, whether the pose is within every limit of the file and why not, never stopping
at a bad row; exit 3 with a count when any row is not reachable.

References: the limits read from the machine file with json (not hexarot's description
classes), each leg's closed-form solution recomputed one pose at a time, and the degrees and
pulse widths from the radians by hand."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest

import hexarot
from hexarot import rus6, rus6_examples
from hexarot.cli import main
from hexarot.cli_ik import SINGULAR_RATIO

MAKER = rus6_examples.example_path("maker")
DELTA = hexarot.description_path() / "delta" / "delta.json"


def _rows(path):
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


def _poses(tmp_path, x, header="x,y,z,roll,pitch,yaw"):
    path = tmp_path / "poses.csv"
    np.savetxt(path, x, delimiter=",", header=header, comments="")
    return path


def test_every_row_is_solved_and_judged_against_the_files_limits(tmp_path, capsys):
    desc = rus6.read(MAKER)
    mech = rus6.build(desc)
    x0 = mech.task_coordinates(mech.q_reference)
    rng = np.random.default_rng(3)
    x = x0 + rng.uniform(-1, 1, (400, 6)) * [0.012, 0.012, 0.012, 0.15, 0.15, 0.15]
    code = main(["ik", str(_poses(tmp_path, x)), "--machine", str(MAKER), "--degrees",
                 "--servo-pulse", "1500", "600", "--out", str(tmp_path / "angles.csv")])
    rows = _rows(tmp_path / "angles.csv")
    assert len(rows) == 400  # every row, bad ones too
    legs = json.loads(MAKER.read_text())["legs"]
    limits = np.array([leg.get("limits", [-np.pi, np.pi]) for leg in legs], float)
    names = list(mech.actuated_joints)
    kinds = set()
    for n, row in enumerate(rows):
        sol = rus6.inverse_kinematics(desc, x[n], check=False)  # one pose on its own
        rad = sol.angles[0]
        beyond = (rad < limits[:, 0]) | (rad > limits[:, 1])
        out_of_reach = sol.reach_ratio[0] >= SINGULAR_RATIO
        expected = not (beyond.any() or out_of_reach.any())
        got = [float(row[m]) if row[m] else np.nan for m in names]  # (NaN: no angle there)
        np.testing.assert_allclose(got, np.degrees(rad), rtol=1e-13, atol=1e-12)
        pulses = [row[f"pulse_{m}"] for m in names]
        if expected:
            np.testing.assert_allclose([float(p) for p in pulses], 1500 + 600 * rad,
                                       rtol=1e-13)
        else:  # (never a pulse a servo board would take for a pose it cannot reach)
            assert pulses == [""] * 6
        assert row["reachable"] == str(int(expected)), (n, row["reason"])
        assert (row["reason"] == "") == expected
        for leg in np.flatnonzero(beyond & ~out_of_reach):
            assert f"leg {leg + 1} motor_limit" in row["reason"]
            assert "deg beyond" in row["reason"]  # (--degrees: the excess in degrees too)
            kinds.add("motor_limit")
        for leg in np.flatnonzero(sol.reach_ratio[0] >= 1.0):
            assert f"leg {leg + 1} reach" in row["reason"]
            kinds.add("reach")
    assert kinds == {"motor_limit", "reach"}  # (both kinds occur among these poses)
    bad = sum(r["reachable"] == "0" for r in rows)
    assert code == 3 and f"{bad} of 400 poses are not reachable" in capsys.readouterr().err


def test_all_reachable_exits_0_and_keeps_t(tmp_path):
    mech = rus6.load(MAKER)
    x0 = mech.task_coordinates(mech.q_reference)
    t = np.linspace(0, 1, 5)
    x = np.column_stack([t, np.tile(x0, (5, 1))])
    path = _poses(tmp_path, x, "t,x,y,z,theta,phi,psi")
    assert main(["ik", str(path), "--machine", str(MAKER), "--out",
                 str(tmp_path / "a.csv")]) == 0
    rows = _rows(tmp_path / "a.csv")
    assert [float(r["t"]) for r in rows] == pytest.approx(t.tolist(), abs=0)
    ref = mech.motor_positions(mech.q_reference)
    np.testing.assert_allclose([float(rows[0][m]) for m in mech.actuated_joints], ref,
                               atol=1e-9)


def test_any_machine_by_the_cores_ik(tmp_path):
    mech = hexarot.load_mechanism(DELTA)
    x0 = mech.task_coordinates(mech.q_reference)
    x = np.array([x0, x0 + [0.02, 0, 0], x0 - [0, 0, 1.0]])  # (1 m below: out of reach)
    code = main(["ik", str(_poses(tmp_path, x, "x,y,z")), "--machine", str(DELTA),
                 "--out", str(tmp_path / "d.csv")])
    rows = _rows(tmp_path / "d.csv")
    assert code == 3 and [r["reachable"] for r in rows] == ["1", "1", "0"]
    assert rows[2]["reason"].startswith("no assembly")
    np.testing.assert_allclose([float(rows[1][m]) for m in mech.actuated_joints],
                               mech.inverse_kinematics(x[1]), atol=1e-9)


def test_poses_in_other_units_are_refused(tmp_path, capsys):
    mech = rus6.load(MAKER)
    x0 = mech.task_coordinates(mech.q_reference)
    path = _poses(tmp_path, (x0 * [1e3, 1e3, 1e3, 1, 1, 1])[None])  # (mm, not m)
    assert main(["ik", str(path), "--machine", str(MAKER)]) == 2
    assert "give --units" in capsys.readouterr().err
