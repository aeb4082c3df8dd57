"""The comparator of generated files with their committed copies (tests/_text_numbers.py): it
passes what another machine's floating point may change, and nothing else."""

from __future__ import annotations

import json
import math
import re
from pathlib import Path

import numpy as np
import pytest
from _text_numbers import ATOL, NUMBER, RTOL, assert_same_text, text_differences

DESCRIPTION = Path(__file__).resolve().parents[1] / "robot_description"
FILES = ("hexarot.urdf", "hexarot.xml", "rus6/paper.rus6.json", "delta/delta.json",
         "ups6/ups6.urdf")


def _map_floats(text: str, f) -> str:
    """``text`` with every float token x replaced by repr(f(x, k)) (k: its index)."""
    floats = iter(range(10**9))

    def sub(m):
        tok = m.group()
        if not any(c in tok for c in ".eE"):
            return tok  # an integer
        return repr(float(f(float(tok), next(floats))))

    return NUMBER.sub(sub, text)


@pytest.mark.parametrize("name", FILES)
def test_one_ulp_of_every_number_of_a_committed_file_passes(name):
    text = (DESCRIPTION / name).read_text()
    # up or down by one ulp, alternately (0 becomes +-5e-324: the absolute floor's case)
    ulp = _map_floats(text, lambda x, k: np.nextafter(x, np.inf if k % 2 else -np.inf))
    assert ulp != text
    assert_same_text(text, ulp, name)
    # and by 4 ulp (numpy's SVML kernels), a sign-flipped zero and its round-off (1e-17 vs
    # -3e-18)
    four = _map_floats(text, lambda x, k: x * (1 + 4 * np.finfo(float).eps))
    assert_same_text(text, four, name)
    assert not text_differences("xyz=\"1e-17 0.0\"", "xyz=\"-3e-18 -0.0\"")


@pytest.mark.parametrize("name", FILES)
def test_a_number_changed_beyond_the_tolerance_fails(name):
    text = (DESCRIPTION / name).read_text()
    floats = [m for m in NUMBER.finditer(text) if any(c in m.group() for c in ".eE")]
    big = next(m for m in floats if abs(float(m.group())) > 0.1)
    for changed in (float(big.group()) * (1 + 10 * RTOL), float(big.group()) + 1e-6):
        bad = text[:big.start()] + repr(changed) + text[big.end():]
        (diff,) = text_differences(text, bad)
        assert big.group() in diff and "tolerance" in diff
    zero = next(m for m in floats if float(m.group()) == 0.0)
    bad = text[:zero.start()] + repr(10 * ATOL) + text[zero.end():]
    assert len(text_differences(text, bad)) == 1


def test_changed_words_missing_and_extra_numbers_and_integers_fail():
    text = (DESCRIPTION / "rus6" / "paper.rus6.json").read_text()
    assert not text_differences(text, text)
    for bad, why in [
        (text.replace('"mass"', '"masss"', 1), "text differs"),
        (text.replace('"angle_offset"', '"angle_offsets"', 1), "text differs"),
        (text.replace("universal_spherical", "spherical_universal"), "text differs"),
        (text.replace('"name": "paper"', '"name": "paper2"'), "text differs"),
        (text.replace("0.55, 0.0, 0.0, 0.0]", "0.55, 0.0, 0.0]", 1), "text differs"),
        (text.replace("0.55, 0.0, 0.0, 0.0]", "0.55, 0.0, 0.0, 0.0, 0.0]", 1), "text differs"),
        (text.replace('"branch": -1', '"branch": 1', 1), "integers are exact"),
        (text.replace('"mass": 6.0', '"mass": 6', 1), "integers are exact"),
        (text + "\n", "text differs"),
        (text + "1.0", "missing or extra"),
        (text[:-2], "text differs"),
    ]:
        diffs = text_differences(text, bad)
        assert len(diffs) == 1 and why in diffs[0], (why, diffs)
    # the message says where
    (diff,) = text_differences(text, text.replace('"branch": -1', '"branch": 1', 1))
    assert "line 32" in diff and '"branch": -1' in diff


def test_a_number_inside_a_name_is_text():
    assert text_differences('<link name="leg1_ball"/>', '<link name="leg2_ball"/>')
    assert [m.group() for m in NUMBER.finditer('rus6 leg1_ball x86_64 v1.2 "1e-05" -0.5,2')] == [
        "1e-05", "-0.5", "2"]


def test_rpy_angles_are_compared_modulo_two_pi_and_nothing_else_is():
    """scipy's Euler angles of a yaw of pi: +pi or -pi by the sign of round-off (a 1-ulp change
    of hexarot.urdf's socket axes flips it); the same rotation. A joint limit is no angle."""
    from scipy.spatial.transform import Rotation

    from hexarot.description import socket_axes
    from hexarot.geometry import DEFAULT_GEOMETRY

    def rpy(z):
        x = np.cross([0.0, 1.0, 0.0], z)
        x /= np.linalg.norm(x)
        return Rotation.from_matrix(np.column_stack([x, np.cross(z, x), z])).as_euler("xyz")

    z = -socket_axes(DEFAULT_GEOMETRY)[0]
    yaws = {math.copysign(1.0, rpy(z * (1 + k * np.finfo(float).eps))[2]) for k in range(-3, 4)}
    assert yaws == {-1.0, 1.0}  # the reason for the modulo
    pi, turned = repr(math.pi), repr(-math.pi)
    assert not text_differences(f'<origin rpy="-2.4 0.0 {pi}"/>', f'<origin rpy="-2.4 0.0 '
                                f'{turned}"/>')
    assert not text_differences(f'rpy="{pi} 0.1 0.2"', 'rpy="-3.1415926535897927 0.1 0.2"')
    assert text_differences('rpy="0.1 0.0 0.2"', 'rpy="0.1 0.0 0.2000001"')
    assert text_differences(f'<limit lower="-{pi}" upper="{pi}"/>',
                            f'<limit lower="{pi}" upper="{pi}"/>')
    assert text_differences(f'rpy="0 0 {pi}"', f'rpy="0 0 {turned}"', periodic=None)


def test_printed_numbers_allow_one_unit_of_their_last_digit():
    assert not text_differences("| 0.0753 mm |", "| 0.0754 mm |", rtol=0.0, atol=0.0,
                                printed=True)
    assert text_differences("| 0.0753 mm |", "| 0.0755 mm |", rtol=0.0, atol=0.0, printed=True)
    assert not text_differences("84.02 N m/s", "84 N m/s", rtol=1e-3, atol=0.0, printed=True)
    assert text_differences("84.3 N m/s", "83 N m/s", rtol=1e-3, atol=0.0, printed=True)
    assert text_differences("| holds |", "| **does not hold** |", printed=True)


def test_json_of_the_committed_files_still_parses_to_what_the_comparator_saw():
    # the numbers the comparator finds in a JSON file are its numbers, in order
    text = (DESCRIPTION / "delta" / "delta.json").read_text()
    values: list[float] = []

    def walk(x):
        if isinstance(x, dict):
            for v in x.values():
                walk(v)
        elif isinstance(x, list):
            for v in x:
                walk(v)
        elif isinstance(x, int | float) and not isinstance(x, bool):
            values.append(float(x))

    walk(json.loads(text))
    found = [float(m.group()) for m in NUMBER.finditer(text)]
    # the sidecar's format name "hexarot-mechanism/2" holds one number more, first
    assert re.search(r'"hexarot-mechanism/2"', text) and found[1:] == values
