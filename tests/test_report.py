"""`hexarot reproduce`: the pipeline, and the README's results table kept from drifting."""

from __future__ import annotations

import re
import shutil
from pathlib import Path

import pytest
from _text_numbers import assert_same_text

from hexarot.report import MONTECARLO, RESULTS_TABLE_END, RESULTS_TABLE_START, reproduce

README = Path(__file__).resolve().parent.parent / "README.md"
#: The table's numbers are closed-loop simulation results, printed to 3-4 digits: each row's
#: text is compared exactly, its numbers to one unit of their last printed digit (a difference
#: far below it can move a value across a rounding boundary) plus TABLE_RTOL. Between numpy's
#: AVX-512 and baseline kernels (NPY_DISABLE_CPU_FEATURES="X86_V4 X86_V3 AVX512_ICL", a stand-in
#: for another machine), every summary value of every run the table quotes agreed to 1.7e-7
#: relative (the 60 kg ismc step's orientation error), but one: TABLE_RTOL = 1e-5 is 60x that,
#: and below what 4 printed digits show.
TABLE_RTOL = 1e-5
#: The exception: the super-twisting law's torque chattering on the 6 kg circle is chaotic (its
#: switching amplifies round-off): per motor it differs by up to 10 % between the two kernel
#: sets, and the motor mean the table prints spans 82.6-85.0 N m/s (2.9 %) over 17 runs started
#: 1e-15 m to 1.6e-14 m apart (84.3 here, 84.5 with the baseline kernels). Its row gets twice
#: that span; its verdict (<= 2x the paper law's 52.5) is text, compared exactly.
CHATTERING_ROW, CHATTERING_RTOL = "| (robust) sta: chattering", 0.06


def _table(text: str) -> str:
    a = text.index(RESULTS_TABLE_START) + len(RESULTS_TABLE_START)
    return text[a: text.index(RESULTS_TABLE_END)].strip()


@pytest.fixture(scope="module")
def full_report(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("reproduce")
    # the Monte-Carlo certificates are committed artefacts (1000 runs each: too long to make
    # here); reproduce quotes whichever it finds in its folder, as it does in docs/report
    for scen, c in MONTECARLO:
        src = README.parent / "docs" / "report" / f"montecarlo_{scen}_{c}"
        if src.is_dir():
            shutil.copytree(src, out / src.name)
    return reproduce(out, jobs=2, log=lambda *_: None)


def test_report_has_every_section_and_figure(full_report):
    text = full_report.read_text()
    for heading in ("claims beside", "Circle", "Rotation", "Robustness", "Steady offset",
                    "baselines", "Robust laws", "Monte-Carlo", "Motor torques"):
        assert heading in text
    for img in re.findall(r"!\[[^\]]*\]\(([^)]+)\)", text):
        assert (full_report.parent / img).is_file(), img


def test_readme_results_table_is_what_reproduce_prints(full_report):
    fresh = _table(full_report.read_text())
    hint = "run `hexarot reproduce --out docs/report --readme README.md`"
    committed = README.parent / "docs" / "report" / "report.md"
    for path, what in ((README, "README.md's results table"), (committed, "docs/report")):
        _same_table(_table(path.read_text()), fresh, f"{what} is stale: {hint}")


def _same_table(expected: str, actual: str, what: str) -> None:
    """The same rows, each to its tolerance (TABLE_RTOL, CHATTERING_RTOL)."""
    rows, fresh = expected.splitlines(), actual.splitlines()
    labels = [r.split(" | ")[0] for r in rows], [r.split(" | ")[0] for r in fresh]
    assert labels[0] == labels[1], f"{what}: other rows"
    for row, new in zip(rows, fresh, strict=True):
        rtol = CHATTERING_RTOL if row.startswith(CHATTERING_ROW) else TABLE_RTOL
        assert_same_text(row, new, what, rtol=rtol, atol=0.0, printed=True, periodic=None)
