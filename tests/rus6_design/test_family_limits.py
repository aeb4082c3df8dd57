"""Design limits on a machine of another size: the paper machine's lengths (clearance, the
length scale of the condition number) scale with the machine, the CLI sets them, and a
minimum not met reads "below minimum", a maximum exceeded "beyond limit"."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from conftest import similar

from hexarot import rus6_design, rus6_examples, workspace
from hexarot.cli import main
from hexarot.errors import InvalidInputError

MAKER = rus6_examples.example_path("maker")
#: A machine similar to the paper's (every length x K) scores the same: reach ratios,
#: condition numbers (angular rows weighted by 0.2 K m), angles, the GCI; clearances x K.
#: The closed forms differ by round-off: a few ulp amplified by at most the condition
#: (< 25 on the studies) or acos' 1/sin (< 2.5 at the studies' angles): < 1e-13 relative.
#: Measured <= 2e-15 (relative) at K = 0.3.
SIMILAR_TOL = 1e-12
K = 0.3


def _circle(desc, n=101, radius=0.015):
    t = np.linspace(0.0, 2.0, n)
    p = np.tile(np.array(desc.reference_pose), (n, 1))
    p[:, 0] += radius * np.cos(np.pi * t)
    p[:, 1] += radius * np.sin(np.pi * t)
    return {"my": p}


def test_the_paper_keeps_its_limits_and_a_similar_machine_gets_them_scaled(paper, maker):
    assert rus6_design.FamilyLimits.for_description(paper) == rus6_design.FamilyLimits()
    small = rus6_design.FamilyLimits.for_description(similar(paper, K))
    # the paper's 0.03 m and 0.2 m times machine_scale (<= 12 u from K, u = eps / 2: see
    # tests/workspace/test_machine_scale.py), the product and the reference's product: <= 14 u
    # = 1.6e-15 (measured <= 2 eps = 4.4e-16 over 3000 values of K)
    assert small.min_clearance == pytest.approx(0.03 * K, rel=1.6e-15, abs=0)
    assert small.length_scale == pytest.approx(0.2 * K, rel=1.6e-15, abs=0)
    assert dataclasses.replace(small, min_clearance=0.03, length_scale=0.2) == \
        rus6_design.FamilyLimits()
    got = rus6_design.FamilyLimits.for_description(maker, min_clearance=0.02)  # kept: exact
    assert got.min_clearance == 0.02 and got.length_scale == pytest.approx(0.2 * 0.135 / 0.84)
    with pytest.raises(InvalidInputError, match="min_clearence.*valid names"):
        rus6_design.FamilyLimits.for_description(maker, min_clearence=0.02)
    with pytest.raises(InvalidInputError, match="length_scale"):
        rus6_design.FamilyLimits.for_description(maker, length_scale=0.0)


def test_a_similar_machine_scores_as_the_paper(paper):
    # the default paths (the studies, scaled) and limits (scaled): same figures, same verdict
    ref = rus6_design.score_description(paper, samples=101)
    got = rus6_design.score_description(similar(paper, K), samples=101)
    assert ref.feasible and got.feasible, got.violations
    assert got.gci == pytest.approx(ref.gci, rel=SIMILAR_TOL)
    for r, g in zip(ref.paths, got.paths, strict=True):
        assert g.max_reach_ratio == pytest.approx(r.max_reach_ratio, rel=SIMILAR_TOL)
        assert g.max_condition == pytest.approx(r.max_condition, rel=SIMILAR_TOL)
        assert g.min_clearance == pytest.approx(K * r.min_clearance, rel=SIMILAR_TOL)
        assert g.min_elbow_angle == pytest.approx(r.min_elbow_angle, rel=SIMILAR_TOL)


def test_violations_say_below_minimum_or_beyond_limit(maker):
    paths = _circle(maker)
    base = rus6_design.score_description(maker, paths).paths[0]
    assert base.reachable
    lim = rus6_design.FamilyLimits.for_description(
        maker, min_clearance=2 * base.min_clearance, max_condition=base.max_condition / 2,
        min_headroom=2 * base.min_headroom, min_elbow_angle=base.min_elbow_angle + 0.1)
    text = rus6_design.score_description(maker, paths, lim).violations
    by = {v.split(": ", 1)[1].split(" ")[0]: v for v in text}
    # the elbow's minimum also moves its maximum, 180 deg - minimum
    assert set(by) == {"clearance", "condition", "motor", "min", "max"}, text
    for key in ("clearance", "motor", "min"):  # minima
        assert " below minimum " in by[key] and "beyond" not in by[key], by[key]
    for key in ("condition", "max"):  # maxima
        assert " beyond limit " in by[key] and "below" not in by[key], by[key]


def test_cli_scales_the_makers_limits_and_takes_flags(maker, tmp_path, capsys):
    f = tmp_path / "my.csv"
    p = _circle(maker)["my"]
    f.write_text("t,X,Y,Z,theta,phi,psi\n" + "".join(
        f"{i},{','.join(repr(float(v)) for v in row)}\n" for i, row in enumerate(p)))
    clearance = rus6_design.score_description(maker, {"my": p}).paths[0].min_clearance
    # the maker's clearance (~9.5 mm, 4 mm rods) is above its scaled minimum, 30 mm x 0.161
    assert 0.03 * workspace.machine_scale(maker) < clearance < 0.03
    assert main(["design", str(MAKER), "--paths", str(f)]) == 0
    out = capsys.readouterr().out
    assert "violations: none" in out and "clearance >= 4.82 mm" in out
    assert main(["design", str(MAKER), "--paths", str(f), "--min-clearance",
                 f"{2 * clearance}"]) == 0
    out = capsys.readouterr().out
    assert f"clearance (m) {clearance:.4g} below minimum {2 * clearance:.4g}" in out
    assert "clearance given" in out
    # a length scale 1/10 as large changes the condition number the GCI averages
    assert main(["design", str(MAKER), "--paths", str(f), "--length-scale", "0.0032"]) == 0
    gci = float(capsys.readouterr().out.split("GCI ")[1].split()[0])
    assert not math.isclose(gci, rus6_design.score_description(maker, {"my": p}).gci,
                            rel_tol=1e-2)
