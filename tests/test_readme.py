"""The README's Python examples run as written (in a fresh folder: what they write goes under
the test's tmp_path)."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
BLOCKS = re.findall(r"```python\n(.*?)```", (ROOT / "README.md").read_text(), re.S)


@pytest.mark.parametrize("index", range(len(BLOCKS)))
def test_readme_example_runs(index, monkeypatch, tmp_path):
    monkeypatch.chdir(tmp_path)
    exec(compile(BLOCKS[index], f"README.md python block {index}", "exec"), {})


def _quick_start_commands() -> list[str]:
    readme = (ROOT / "README.md").read_text()
    section = readme.split("## Quick start", 1)[1].split("\n## ", 1)[0]
    return [b.strip() for b in re.findall(r"```bash\n(.*?)```", section, re.S)]


def test_readme_quick_start_matches_ci():
    """.ci/run does what a new user does: the quick start's two commands, verbatim, in the
    order written, after making a fresh venv (the defect it guards: the first command's run
    once broke the second's editable install, and CI ran only the second)."""
    commands = _quick_start_commands()
    assert len(commands) == 2, f"the quick start should hold two commands, found {commands}"
    assert "pip install ." in commands[0] and "hexarot simulate" in commands[0]
    assert 'pip install -e ".[test]"' in commands[1] and "pytest" in commands[1]
    ci = (ROOT / ".ci" / "run").read_text().splitlines()
    assert any("-m venv" in line for line in ci), ".ci/run must start from a fresh venv"
    lines = [i for c in commands for i, line in enumerate(ci) if line.strip() == c]
    assert len(lines) == 2 and lines[0] < lines[1], (
        f"the README's commands must appear verbatim and in order in .ci/run: {commands}")
    venv_line = next(i for i, line in enumerate(ci) if "-m venv" in line)
    assert venv_line < lines[0], ".ci/run must make the venv before the first command"
