"""`hexarot reproduce`: the pipeline, and the README's results table kept from drifting."""

from __future__ import annotations

import re
import shutil
from pathlib import Path

import pytest

from hexarot.report import MONTECARLO, RESULTS_TABLE_END, RESULTS_TABLE_START, reproduce

README = Path(__file__).resolve().parent.parent / "README.md"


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
    assert _table(README.read_text()) == fresh, f"README.md's results table is stale: {hint}"
    committed = README.parent / "docs" / "report" / "report.md"
    assert _table(committed.read_text()) == fresh, f"docs/report is stale: {hint}"
