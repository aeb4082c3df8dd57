"""The search for a better layout: differential evolution or Nelder-Mead over a generated
family, from a start description (see :mod:`hexarot.rus6_design`)."""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from .. import rus6
from ..design import DesignLimits
from ..errors import DescriptionError, InvalidInputError
from .layouts import (
    ASYMMETRIC_VARIABLES,
    SYMMETRIC_PARAMETERS,
    asymmetric_description,
    fit_symmetric,
    symmetric_description,
)
from .limits import _family_limits
from .paths import as_paths
from .report import Rus6DesignReport, objective
from .scoring import score_description

#: the search's modes (``none``: score only, the CLI's default)
MODES = ("symmetric", "asymmetric")
#: cost of a candidate layout that cannot even assemble at the reference pose
_UNBUILDABLE = 1e7


@dataclass(frozen=True)
class SearchResult:
    """The best layout found (``description``, savable by :func:`hexarot.rus6.write`) and
    its ``report`` on the full paths; ``start`` the start layout's report on them;
    ``parameters`` the winner's variables (symmetric: by name; asymmetric: per leg, by
    :data:`ASYMMETRIC_VARIABLES`); ``evaluations`` of the objective during the search."""

    mode: str
    method: str
    description: rus6.Rus6Description
    report: Rus6DesignReport
    start: Rus6DesignReport
    parameters: Mapping
    evaluations: int

    @property
    def objective(self) -> float:
        return self.report.objective

    @property
    def start_objective(self) -> float:
        return self.start.objective


def _subsample(paths: Mapping[str, np.ndarray], n: int | None) -> dict[str, np.ndarray]:
    if n is None:
        return dict(paths)
    return {k: v[np.unique(np.linspace(0, len(v) - 1, min(n, len(v))).round().astype(int))]
            for k, v in paths.items()}


def _symmetric_bounds(fit: Mapping, scale: float, fixed: Mapping) -> dict:
    deg = math.radians
    box = {"base_radius": (0.05 * scale, 0.5 * scale), "base_half_angle": (deg(-57), deg(57)),
           "base_z": (fit["base_z"] - 0.5 * scale, fit["base_z"] + 0.5 * scale),
           "motor_yaw": (deg(-75), deg(75)), "motor_tilt": (deg(-45), deg(45)),
           "platform_radius": (0.05 * scale, 0.5 * scale),
           "platform_half_angle": (deg(-57), deg(57)),
           "platform_rotation": (deg(-60), deg(60)),
           "anchor_z": (fit["anchor_z"] - 0.3 * scale, fit["anchor_z"] + 0.3 * scale)}
    # widened to hold the start
    return {k: (min(lo, fit[k]), max(hi, fit[k])) for k, (lo, hi) in box.items()
            if k not in fixed}


def search_description(desc0: rus6.Rus6Description, paths=None, mode: str = "symmetric",
                       limits: DesignLimits | None = None, method: str | None = None,
                       seed: int = 0, maxiter: int = 30, popsize: int = 10,
                       samples: int | None = 61, fixed: Mapping | None = None,
                       bounds: Mapping | None = None, span: float = 0.1,
                       yaw_span: float = math.radians(15.0), init: str = "around",
                       workers: int = 1, name: str | None = None,
                       socket_paths=None) -> SearchResult:
    """Optimise the layout of ``desc0`` for :func:`objective` on ``paths`` (module docstring).

    ``mode`` "symmetric" (variables :data:`SYMMETRIC_PARAMETERS` less ``fixed``, a mapping
    of name to value; ``bounds`` a mapping of name to (lo, hi) replacing the defaults:
    radii 0.05-0.5 s with s the mean crank + rod length, heights +-0.5 s (base) and +-0.3 s
    (anchors) about the start, half-angles +-57 deg, yaw +-75 deg, tilt +-45 deg, rotation
    +-60 deg) or "asymmetric" (per leg offsets within +-``span`` s and +-``yaw_span`` rad).
    ``method`` "differential_evolution" (default for symmetric; seeded by ``seed``,
    ``maxiter`` generations of ``popsize`` x variables; ``init`` "around": the first
    population is the start and uniform draws within a quarter of each range about it,
    "latinhypercube": the whole box, with the start)
    or "nelder-mead" (default for asymmetric; ``maxiter`` x 20 evaluations at most, from the
    start, initial steps a tenth of each range). Scores on ``samples`` poses per path
    during the search (None: all); the result's reports use all. Ball sockets: the rods'
    mean directions over ``socket_paths`` (as :func:`score_description`)."""
    if mode not in MODES:
        raise InvalidInputError(f"mode {mode!r} is not known; valid modes are {list(MODES)}")
    method = method or ("differential_evolution" if mode == "symmetric" else "nelder-mead")
    if method not in ("differential_evolution", "nelder-mead"):
        raise InvalidInputError(f"method {method!r} is not known; valid methods are "
                                "['differential_evolution', 'nelder-mead']")
    lim = _family_limits(limits, desc0)
    full = as_paths(paths, desc=desc0)
    coarse = _subsample(full, samples)
    if socket_paths is None:
        socket_paths = full if paths is not None else as_paths(None, samples=121, desc=desc0,
                                                               sag=0.0)
    socket_paths = as_paths(socket_paths)
    socket_coarse = _subsample(socket_paths, samples)
    scale = float(np.mean(np.add(desc0.crank_length, desc0.rod_length)))
    name = name or f"{desc0.name}_{mode}"
    if mode == "symmetric":
        space = _symmetric_space(desc0, scale, fixed, bounds, name)
    else:
        space = _asymmetric_space(desc0, scale, span, yaw_span, name)
    lo, hi = np.array([space.box[k] for k in space.names]).T
    if not np.all(hi > lo):
        raise InvalidInputError(f"every search range needs lo < hi, got {space.box}")
    count = [0]

    def cost(x) -> float:
        count[0] += 1
        try:
            return objective(score_description(space.make(x), coarse, lim,
                                               socket_paths=socket_coarse))
        except DescriptionError:  # cannot assemble at the reference pose
            return _UNBUILDABLE
    x0 = space.x0
    if method == "differential_evolution":
        res = _differential_evolution(cost, x0, lo, hi, seed, maxiter, popsize, init, workers)
    else:
        res = _nelder_mead(cost, x0, lo, hi, maxiter, scale)
    x = res.x if cost(res.x) <= cost(x0) else x0  # never worse than the start
    best = space.make(x)
    return SearchResult(mode, method, best,
                        score_description(best, full, lim, socket_paths=socket_paths),
                        score_description(desc0, full, lim, socket_paths=socket_paths),
                        space.params(x), count[0])


class _Space(NamedTuple):
    """A layout family to search: the variables' ranges ``box`` (by name, in the order of
    ``names``), the start ``x0``, ``make(x)`` the description at ``x`` and ``params(x)`` the
    variables as the result reports them."""

    box: dict
    names: list
    x0: np.ndarray
    make: Callable
    params: Callable


def _symmetric_space(desc0: rus6.Rus6Description, scale: float, fixed: Mapping | None,
                     bounds: Mapping | None, name: str) -> _Space:
    """The symmetric layouts about ``desc0`` (:func:`search_description`'s ``fixed`` and
    ``bounds``)."""
    fit = fit_symmetric(desc0)
    fixed = dict(fixed or {})
    bad = sorted(set(fixed) - set(SYMMETRIC_PARAMETERS))
    if bad:
        raise InvalidInputError(f"fixed names {bad} are not symmetric layout parameters; "
                                f"valid names are {list(SYMMETRIC_PARAMETERS)}")
    box = _symmetric_bounds(fit, scale, fixed)
    for k, v in (bounds or {}).items():
        if k not in box:
            raise InvalidInputError(f"bounds name {k!r} is not a searched parameter; "
                                    f"searched are {list(box)}")
        box[k] = (float(v[0]), float(v[1]))
    names = list(box)
    x0 = np.array([min(max(fit[k], box[k][0]), box[k][1]) for k in names])
    x0 = np.array([fixed.get(k, v) for k, v in zip(names, x0, strict=True)])

    def make(x):
        return symmetric_description(desc0, {**fixed, **dict(zip(names, map(float, x),
                                                                strict=True))}, name)

    def params(x):
        return {**{k: fit[k] for k in SYMMETRIC_PARAMETERS}, **fixed,
                **dict(zip(names, map(float, x), strict=True))}
    return _Space(box, names, x0, make, params)


def _asymmetric_space(desc0: rus6.Rus6Description, scale: float, span: float,
                      yaw_span: float, name: str) -> _Space:
    """Per-leg offsets of ``desc0`` (:data:`ASYMMETRIC_VARIABLES`), from zero."""
    nv = len(ASYMMETRIC_VARIABLES)
    per = [(-span * scale, span * scale)] * 3 + [(-yaw_span, yaw_span)] + \
          [(-span * scale, span * scale)] * 3
    box = {f"leg{i + 1}_{v}": per[j] for i in range(6) for j, v in
           enumerate(ASYMMETRIC_VARIABLES)}
    names = list(box)
    x0 = np.zeros(len(names))

    def make(x):
        return asymmetric_description(desc0, np.reshape(x, (6, nv)), name)

    def params(x):
        return {f"leg{i + 1}": dict(zip(ASYMMETRIC_VARIABLES, map(float, row), strict=True))
                for i, row in enumerate(np.reshape(x, (6, nv)))}
    return _Space(box, names, x0, make, params)


def _differential_evolution(cost, x0, lo, hi, seed, maxiter, popsize, init, workers):
    """scipy's differential evolution of ``cost`` in the box ``[lo, hi]`` from ``x0``
    (:func:`search_description`'s ``init``)."""
    from scipy.optimize import differential_evolution

    if init == "around":  # the start and its neighbourhood: a small budget refines it
        rng = np.random.default_rng(seed)
        pop = x0 + rng.uniform(-0.25, 0.25, (max(5, popsize * len(x0)), len(x0))) * (
            hi - lo)
        pop[0] = x0
        start = np.clip(pop, lo, hi)
    elif init == "latinhypercube":
        start = "latinhypercube"
    else:
        raise InvalidInputError(f"init {init!r} is not known; valid values are "
                                "['around', 'latinhypercube']")
    return differential_evolution(cost, list(zip(lo, hi, strict=True)), x0=x0, seed=seed,
                                  maxiter=maxiter, popsize=popsize, tol=1e-8, polish=False,
                                  init=start, workers=workers,
                                  updating="deferred" if workers != 1 else "immediate")


def _nelder_mead(cost, x0, lo, hi, maxiter, scale):
    """scipy's Nelder-Mead on ``cost`` from ``x0`` within ``[lo, hi]``: initial steps a tenth
    of each range, at most ``maxiter`` x 20 evaluations."""
    from scipy.optimize import minimize

    step = 0.1 * (hi - lo)
    simplex = np.vstack([x0, x0 + np.diag(step)])
    return minimize(cost, x0, method="Nelder-Mead", bounds=list(zip(lo, hi, strict=True)),
                    options={"initial_simplex": simplex, "maxfev": 20 * maxiter,
                             "xatol": 1e-6 * scale, "fatol": 1e-9})


def summary(result: SearchResult) -> str:
    """Text of a search: the objective before and after, and the best layout's table."""
    return (f"{result.mode} search ({result.method}, {result.evaluations} evaluations): "
            f"objective {result.start_objective:.6g} -> {result.objective:.6g} "
            f"(GCI {result.start.gci:.3f} -> {result.report.gci:.3f})\n{result.report.table()}")

