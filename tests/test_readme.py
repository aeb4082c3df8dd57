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


def test_the_five_commands_of_your_own_platform_run(tmp_path, monkeypatch):
    """The README's tutorial, as written, in a fresh folder (with a motion file of the
    columns it shows): each command exits 0 and leaves its files."""
    import shlex

    import numpy as np

    from hexarot.cli import main

    readme = (ROOT / "README.md").read_text()
    section = readme.split("### Your own platform in six commands", 1)[1].split("\n### ")[0]
    script = re.findall(r"```bash\n(.*?)```", section, re.S)[0].replace("\\\n", " ")
    commands = [shlex.split(line) for line in script.splitlines() if line.strip()]
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("MPLBACKEND", "Agg")
    t = np.linspace(0, 4, 81)
    (tmp_path / "sway.csv").write_text("t,x,y,z,roll,pitch,yaw\n" + "\n".join(
        f"{v:.2f},{10 * np.sin(np.pi * v / 2):.3f},0,139,0,{5 * np.sin(np.pi * v):.3f},"
        f"{8 * np.sin(np.pi * v / 2):.3f}" for v in t) + "\n")
    assert [c[:2] for c in commands] == [["hexarot", "rus6"], ["hexarot", "describe"],
                                         ["hexarot", "workspace"], ["hexarot", "ik"],
                                         ["hexarot", "simulate"], ["hexarot", "animate"]]
    for command in commands:
        assert main(command[1:]) == 0, command
    for produced in ("hobby.rus6.json", "angles.csv", "run/summary.json", "run/path.png",
                     "hobby.html", "ws/workspace.json"):
        assert (tmp_path / produced).is_file(), produced
