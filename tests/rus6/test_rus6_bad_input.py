"""Bad hexarot-rus6/1 input: each a typed error naming the leg and the field."""

from __future__ import annotations

import copy
import json

import numpy as np
import pytest

from hexarot import rus6
from hexarot.errors import DescriptionError


@pytest.fixture(scope="module")
def good() -> dict:
    return rus6.description_to_dict(rus6.paper_description())


def _fails(d: dict, *words: str, tmp_path=None) -> str:
    """Reading ``d`` (from a dict, and from a file when tmp_path is given) raises
    DescriptionError whose message holds every word."""
    with pytest.raises(DescriptionError) as info:
        rus6.description_from_dict(d)
    msg = str(info.value)
    for w in words:
        assert w in msg, f"{w!r} not in {msg!r}"
    if tmp_path is not None:
        path = tmp_path / "bad.rus6.json"
        path.write_text(json.dumps(d))
        with pytest.raises(DescriptionError, match="bad.rus6.json"):
            rus6.load(path)
    return msg


def test_the_good_one_loads(good, tmp_path):
    path = tmp_path / "good.rus6.json"
    path.write_text(json.dumps(good))
    assert rus6.load(path).mobility == 6


@pytest.mark.parametrize("n", [0, 5, 7])
def test_six_legs_required(good, n, tmp_path):
    d = copy.deepcopy(good)
    d["legs"] = (d["legs"] * 2)[:n]
    _fails(d, "legs", "six legs", str(n), tmp_path=tmp_path)
    with pytest.raises(DescriptionError, match="six legs"):
        rus6.from_legs(d["legs"], 0.31, 0.53, good["reference_pose"])


def test_non_orthonormal_motor_pose(good, tmp_path):
    d = copy.deepcopy(good)
    d["legs"][2]["motor_pose"][0][0] *= 1.01
    _fails(d, "leg 3", "motor_pose", "orthonormal", tmp_path=tmp_path)


def test_reflected_motor_pose(good):
    d = copy.deepcopy(good)
    m = np.array(d["legs"][4]["motor_pose"])
    m[:3, 1] *= -1.0  # a left-handed frame: orthonormal, det -1
    d["legs"][4]["motor_pose"] = m.tolist()
    _fails(d, "leg 5", "motor_pose", "reflection")


def test_motor_pose_shape_and_last_row(good):
    d = copy.deepcopy(good)
    d["legs"][0]["motor_pose"] = d["legs"][0]["motor_pose"][:3]
    _fails(d, "leg 1", "motor_pose", "(4, 4)")
    d = copy.deepcopy(good)
    d["legs"][1]["motor_pose"][3] = [0.0, 0.0, 0.1, 1.0]
    _fails(d, "leg 2", "motor_pose", "last row")


#: |R^T R - I| of a rotation made exact, R = U V^T of LAPACK's SVD. At first order its entries
#: collect the factors' own orthogonality e_f = max(|U^T U - I|, |V V^T - I|), once from V and
#: up to 3 e_f from U (v_i^T E v_j <= |E|_2 <= 3 |E|_max), plus the rounding of the two 3x3
#: products, 3-term dot products of unit vectors: <= 3 u per entry of U V^T (u = eps / 2),
#: entering twice through R^T R with a norm factor 3 (9 eps), and 3 u of R^T R itself
#: (1.5 eps): 4 e_f + 10.5 eps. LAPACK's e_f is O(n u) with a small constant, measured <= 12 eps
#: (1e5 random rotations rounded to 7 decimals, numpy's AVX-512 and baseline kernels alike):
#: 58.5 eps, so 60 eps = 1.3e-14. Measured: 2 to 8 eps on the paper's six legs here, 5 eps
#: (1.11e-15, leg 1) on another machine, 13.5 eps at worst over the 1e5 rotations. The rounded
#: input's own 1e-7 is 7 orders above.
ORTHONORMAL_TOL = 60 * np.finfo(float).eps


def test_rounded_cad_rotation_is_accepted_and_made_exact(good):
    exact = rus6.description_from_dict(good)
    for leg in range(6):
        d = copy.deepcopy(good)
        rounded = np.round(np.array(d["legs"][leg]["motor_pose"]), 7)
        d["legs"][leg]["motor_pose"] = rounded.tolist()
        assert np.abs(rounded[:3, :3].T @ rounded[:3, :3] - np.eye(3)).max() > 1e-9
        r = rus6.description_from_dict(d).legs[leg].motor_matrix[:3, :3]
        assert np.abs(r.T @ r - np.eye(3)).max() <= ORTHONORMAL_TOL, leg
        # and it is the nearest rotation, hence near the unrounded one: rounding moved each
        # entry <= 5e-8 (Frobenius <= 1.5e-7); the projection moves the rounded matrix no
        # farther than that (the unrounded one is a rotation): <= 3e-7 from it
        assert np.abs(r - exact.legs[leg].motor_matrix[:3, :3]).max() <= 3e-7, leg


@pytest.mark.parametrize("key", ["crank_length", "rod_length"])
def test_negative_lengths(good, key, tmp_path):
    d = copy.deepcopy(good)
    d[key] = -0.3
    _fails(d, key, "> 0", "leg 1", tmp_path=tmp_path)
    d[key] = [0.3, 0.3, 0.3, 0.0, 0.3, 0.3]
    _fails(d, key, "leg 4", "> 0")
    d[key] = [0.3] * 5
    _fails(d, key, "six")


@pytest.mark.parametrize("branch", [0, 2, -2, True, "+1", 0.5])
def test_branch_must_be_plus_or_minus_one(good, branch, tmp_path):
    d = copy.deepcopy(good)
    d["legs"][3]["branch"] = branch
    _fails(d, "leg 4", "branch", "+1 or -1", tmp_path=tmp_path)


def test_anchor_that_cannot_assemble(good, tmp_path):
    d = copy.deepcopy(good)
    d["legs"][1]["platform_anchor"] = [0.9, 0.0, 0.0]  # 0.9 m out: beyond crank + rod
    msg = _fails(d, "leg 2", "platform_anchor", "cannot assemble", "reference",
                 tmp_path=tmp_path)
    assert "reach ratio" in msg


def test_reference_beyond_the_motor_limits(good):
    d = copy.deepcopy(good)
    d["legs"][5]["limits"] = [0.1, 0.5]  # the reference reads 0
    _fails(d, "leg 6", "limits")


def test_limits_and_cone_and_offset(good):
    d = copy.deepcopy(good)
    d["legs"][0]["limits"] = [1.0, -1.0]
    _fails(d, "leg 1", "limits", "lo < hi")
    d = copy.deepcopy(good)
    d["legs"][0]["ball_cone"] = -0.1
    _fails(d, "leg 1", "ball_cone")
    d = copy.deepcopy(good)
    d["legs"][2]["angle_offset"] = None
    _fails(d, "leg 3", "angle_offset")


def test_unknown_and_missing_fields(good):
    d = copy.deepcopy(good)
    d["legs"][2]["brnch"] = 1
    _fails(d, "leg 3", "unknown fields", "brnch", "branch")
    d = copy.deepcopy(good)
    del d["legs"][4]["platform_anchor"]
    _fails(d, "leg 5", "platform_anchor")
    d = copy.deepcopy(good)
    d["rodends"] = "x"
    _fails(d, "unknown fields", "rodends")
    d = copy.deepcopy(good)
    d["format"] = "hexarot-rus6/0"
    _fails(d, "format")
    d = copy.deepcopy(good)
    d["rod_ends"] = "ball_ball"
    _fails(d, "rod_ends", "spherical_spherical")


def test_bad_bodies(good):
    d = copy.deepcopy(good)
    d["platform"]["mass"] = 0.0
    _fails(d, "platform", "mass")
    d = copy.deepcopy(good)
    d["rod"]["inertia"] = [1.0, 1.0, 3.0]  # violates the triangle inequality
    _fails(d, "rod", "inertia")
    d = copy.deepcopy(good)
    d["task_offset"] = np.diag([1.0, 1.0, 2.0, 1.0]).tolist()
    _fails(d, "task_offset", "orthonormal")


def test_bad_files(tmp_path):
    with pytest.raises(DescriptionError, match="no such file"):
        rus6.read(tmp_path / "missing.json")
    bad = tmp_path / "bad.json"
    bad.write_text("{")
    with pytest.raises(DescriptionError, match="not valid JSON"):
        rus6.read(bad)
