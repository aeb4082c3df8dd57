"""The ``hexarot design`` command (see :mod:`hexarot.rus6_design`)."""

from __future__ import annotations

import sys
from collections.abc import Sequence
from pathlib import Path

from .. import rus6, workspace
from ..errors import InvalidInputError, OutputError
from .limits import FamilyLimits
from .paths import as_paths, read_path_csv
from .scoring import score_description
from .search import MODES, search_description, summary


def _limits_line(desc: rus6.Rus6Description, lim: FamilyLimits, clearance, length_scale
                 ) -> str:
    k = workspace.machine_scale(desc)
    how = ("the paper machine's" if k == 1.0 else
           f"the paper machine's 30 mm and 0.2 m scaled by {k:.4g}, this machine's mean "
           "crank + rod over the paper's")
    given = [n for n, v in (("clearance", clearance), ("length scale", length_scale))
             if v is not None]
    return (f"limits: clearance >= {lim.min_clearance * 1e3:.3g} mm, length scale "
            f"{lim.length_scale:.4g} m ({how}" + (f"; {' and '.join(given)} given" if given
                                                 else "") + ")")


def cli_design(path: str | Path | None, path_files: Sequence[str | Path] | None = None,
               search: str = "none", out: str | Path | None = None, samples: int = 801,
               seed: int = 0, maxiter: int = 30, min_clearance: float | None = None,
               length_scale: float | None = None) -> int:
    """``hexarot design [FILE] [--paths CSV...] [--search MODE] [--out FILE]
    [--min-clearance M] [--length-scale M]``: score FILE (a hexarot-rus6/1 description;
    None: the paper's machine) on the path files (default the paper's studies about its
    reference pose, scaled to it, ``samples`` poses each), print the limits, the table and
    the violations; with a search, print the start's and the best layout's and write the
    best to ``out`` (default ``results/design/NAME.rus6.json``). ``min_clearance`` and
    ``length_scale`` (m) replace :meth:`FamilyLimits.for_description`'s. Returns 0, or 3
    when a path leaves the (final) layout's workspace (a sample where a leg cannot reach,
    exceeds a motor limit or a ball cone), naming the paths on stderr."""
    desc = rus6.paper_description() if path is None else rus6.read(path)
    lim = FamilyLimits.for_description(desc, min_clearance=min_clearance,
                                       length_scale=length_scale)
    paths = None
    if path_files:
        paths = {}
        for f in path_files:
            name, poses = read_path_csv(f)
            if name in paths:
                raise InvalidInputError(f"two path files are named {name!r} (the path's name "
                                        "is the file's stem); rename one")
            paths[name] = poses
    if search == "none":
        if out is not None:
            raise InvalidInputError("--out names the description a --search writes; give "
                                    f"--search {' or '.join(MODES)}")
        rep = score_description(desc, paths, lim, samples=samples)
        print(_limits_line(desc, lim, min_clearance, length_scale))
        print(f"{desc.name}: objective {rep.objective:.6g}, GCI {rep.gci:.3f}")
        print(rep.table())
        print("violations: " + ("none" if rep.feasible else "; ".join(rep.violations)))
        return _left_workspace(rep)
    socket_paths = None
    if paths is None:  # the studies, sockets as hexarot.design's
        paths = as_paths(None, samples=samples, desc=desc)
        socket_paths = as_paths(None, samples=121, desc=desc, sag=0.0)
    res = search_description(desc, paths, search, lim, seed=seed, maxiter=maxiter,
                             socket_paths=socket_paths)
    print(_limits_line(desc, lim, min_clearance, length_scale))
    print(f"start {desc.name}:")
    print(res.start.table())
    print(summary(res))
    print("violations: " + ("none" if res.report.feasible else
                            "; ".join(res.report.violations)))
    target = Path(out) if out is not None else (Path("results") / "design" /
                                                f"{res.description.name}.rus6.json")
    try:
        rus6.write(res.description, target)
    except OSError as exc:
        raise OutputError(f"cannot write {target}: {exc}") from None
    print(f"wrote {target}")
    return _left_workspace(res.report)


def _left_workspace(report) -> int:
    """3 (and the paths on stderr) when a path has samples outside the workspace, else 0."""
    out = [f"{p.name} ({p.inadmissible} of {p.samples} samples)" for p in report.paths
           if not p.reachable]
    if out:
        print("hexarot design: paths leave the workspace: " + ", ".join(out), file=sys.stderr)
        return 3
    return 0
