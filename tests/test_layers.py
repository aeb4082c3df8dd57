"""Imports go one way (issue 18, point 6): the generic core knows no machine family, no study
and no tool above it. Read from the source's import statements (ast), so that a lazy import
inside a function counts as much as one at the top."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "hexarot"
#: what hexarot.core may import from hexarot itself
CORE_MAY_IMPORT = ("hexarot.core", "hexarot.errors")


def _hexarot_imports(path: Path) -> list[tuple[int, str]]:
    """(line, absolute module) of every import of a hexarot module in ``path``."""
    module = ".".join(path.relative_to(PACKAGE.parent).with_suffix("").parts)
    # the package relative imports start from (an __init__ is its own package)
    package = module.rsplit(".", 1)[0]
    out = []
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            out += [(node.lineno, a.name) for a in node.names if a.name.startswith("hexarot")]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[: len(base) - node.level + 1]
                name = ".".join(base + ([node.module] if node.module else []))
            else:
                name = node.module or ""
            if name.startswith("hexarot"):
                # `from . import x` names a module x of the package
                out += ([(node.lineno, f"{name}.{a.name}") for a in node.names]
                        if node.module is None else [(node.lineno, name)])
    return out


def _allowed(name: str) -> bool:
    return any(name == a or name.startswith(a + ".") for a in CORE_MAY_IMPORT)


@pytest.mark.parametrize("path", sorted((PACKAGE / "core").glob("*.py")),
                         ids=lambda p: p.name)
def test_the_core_imports_nothing_above_it(path):
    bad = [(line, name) for line, name in _hexarot_imports(path) if not _allowed(name)]
    assert not bad, f"hexarot/core/{path.name} imports {bad}; the core may import only " \
                    f"{CORE_MAY_IMPORT}"


def test_the_import_reader_sees_relative_and_lazy_imports(tmp_path):
    """The reader resolves ``..``, ``from . import`` and imports inside functions (a test of
    the test: a layering break it did not see would pass silently)."""
    pkg = tmp_path / "hexarot" / "core"
    pkg.mkdir(parents=True)
    src = pkg / "probe.py"
    src.write_text("from ..rus6 import x\nfrom . import kinematics\n"
                   "def f():\n    from hexarot.studies import y\n    import hexarot.viz\n")
    global PACKAGE
    saved, PACKAGE = PACKAGE, tmp_path / "hexarot"
    try:
        names = {name for _, name in _hexarot_imports(src)}
    finally:
        PACKAGE = saved
    assert names == {"hexarot.rus6", "hexarot.core.kinematics", "hexarot.studies",
                     "hexarot.viz"}
    assert [n for n in sorted(names) if not _allowed(n)] == [
        "hexarot.rus6", "hexarot.studies", "hexarot.viz"]
