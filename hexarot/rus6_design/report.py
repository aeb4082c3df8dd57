"""What a score holds: a leg's failure, a path's score, the report of a layout on its paths
and the objective (see :mod:`hexarot.rus6_design`)."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from .. import rus6
from ..design import TABLE_COLUMNS, DesignLimits, PathScore, ScoreSet, path_penalty, score_table
from .limits import FamilyLimits

_REASON_TEXT = {"reach": "out of reach", "motor_limit": "beyond its motor limits",
                "ball_cone": "past its ball-joint cone"}


@dataclass(frozen=True)
class LegFailure:
    """A leg that breaks admissibility on a path: ``leg`` 1-6, ``reason`` one of "reach",
    "motor_limit", "ball_cone", at ``samples`` samples (the first ``first``), by up to
    ``excess`` (reach ratio - 1, or rad)."""

    leg: int
    reason: str
    samples: int
    first: int
    excess: float

    def describe(self) -> str:
        unit = "of reach ratio" if self.reason == "reach" else "rad"
        return (f"leg {self.leg} {_REASON_TEXT[self.reason]} at {self.samples} sample(s) "
                f"(first sample {self.first}, by up to {self.excess:.4g} {unit})")


@dataclass(frozen=True)
class Rus6PathScore(PathScore):
    """:class:`~hexarot.design.PathScore` of a rus6 layout on one path, plus: ``reachable``
    means admissible (no :class:`LegFailure`); the motor headroom (rad, worst and per leg),
    the path's global conditioning index ``gci`` (mean of 1 / condition), the samples whose
    det J_x sign differs from the reference pose's, whether the universal-joint angle is a
    joint's (``rod_ends`` universal_spherical), the failures and the number of samples with
    one (``inadmissible``). ``alpha_range`` is the
    motor readings' range, ``beta_range`` the rod's turn about the motor-axis direction (the
    universal joint's first angle). Figures other than reach ratio and failures are taken
    over the samples where every leg reaches (if none does: the nearest configurations,
    with the condition infinite, GCI 0 and no sign changes)."""

    min_headroom: float
    min_headroom_per_leg: tuple[float, ...]
    gci: float
    off_reference_mode: int
    universal: bool
    failures: tuple[LegFailure, ...]
    inadmissible: int

    def _limits(self, limits: DesignLimits) -> DesignLimits:
        # a ball joint at the crank tip has no cross angle to bound
        return limits if self.universal else dataclasses.replace(limits,
                                                                 max_universal_angle=math.inf)

    def violations(self, limits: DesignLimits) -> list[str]:
        """The limits this path breaks: a maximum exceeded reads "beyond limit", a minimum
        not met "below minimum"."""
        if self.failures:
            return [f"{self.name}: not admissible: {f.describe()}" for f in self.failures]
        lim = self._limits(limits)
        deg = np.rad2deg
        # (broken, what, value, bound, the bound is a minimum)
        checks = (
            (self.max_reach_ratio > lim.max_reach_ratio, "reach ratio", self.max_reach_ratio,
             lim.max_reach_ratio, False),
            (self.max_condition > lim.max_condition, "condition number", self.max_condition,
             lim.max_condition, False),
            (self.det_sign_changes > 0, "det(J_x) sign changes", self.det_sign_changes, 0,
             False),
            (self.max_universal_angle > lim.max_universal_angle, "universal angle (deg)",
             deg(self.max_universal_angle), deg(lim.max_universal_angle), False),
            (self.min_elbow_angle < lim.min_elbow_angle, "min elbow angle (deg)",
             deg(self.min_elbow_angle), deg(lim.min_elbow_angle), True),
            (self.max_elbow_angle > np.pi - lim.min_elbow_angle, "max elbow angle (deg)",
             deg(self.max_elbow_angle), 180 - deg(lim.min_elbow_angle), False),
            (self.max_spherical_angle > lim.max_spherical_angle, "spherical angle (deg)",
             deg(self.max_spherical_angle), deg(lim.max_spherical_angle), False),
            (self.min_clearance < lim.min_clearance, "clearance (m)", self.min_clearance,
             lim.min_clearance, True))
        out = [f"{self.name}: {what} {value:.4g} "
               f"{'below minimum' if minimum else 'beyond limit'} {bound:.4g}"
               for bad, what, value, bound, minimum in checks if bad]
        if self.off_reference_mode:
            out.append(f"{self.name}: {self.off_reference_mode} sample(s) with det(J_x) of the "
                       "other sign than at the reference pose (another assembly mode)")
        need = getattr(limits, "min_headroom", 0.0)
        if self.min_headroom < need:
            out.append(f"{self.name}: motor headroom {self.min_headroom:.4g} rad below minimum "
                       f"{need:.4g} (leg {int(np.argmin(self.min_headroom_per_leg)) + 1})")
        return out

    def penalty(self, limits: FamilyLimits) -> float:
        """This path's term of ``P`` in :func:`objective`."""
        if self.failures:
            return 100.0 + 10.0 * (max(f.excess for f in self.failures)
                                   + self.inadmissible / self.samples)
        pen = path_penalty(self, self._limits(limits))
        pen += max(0.0, limits.min_headroom - self.min_headroom) / 0.1
        return pen + (1.0 if self.off_reference_mode else 0.0)


def _cells(p: Rus6PathScore) -> str:
    if not p.failures:
        return "yes"
    legs = {r: " ".join(str(f.leg) for f in p.failures if f.reason == r) for r in _REASON_TEXT}
    return "no: " + "; ".join(f"{r} legs {v}" for r, v in legs.items() if v)


#: the columns of :meth:`Rus6DesignReport.table`
FAMILY_COLUMNS = (TABLE_COLUMNS[0], ("admissible", _cells), *TABLE_COLUMNS[1:],
                  ("headroom (deg)", lambda p: f"{np.rad2deg(p.min_headroom):.1f}"),
                  ("GCI", lambda p: f"{p.gci:.3f}"))


def _finite(v):
    """JSON-safe: non-finite floats as None, tuples as lists."""
    if isinstance(v, float):
        return v if math.isfinite(v) else None
    if isinstance(v, (tuple, list)):
        return [_finite(x) for x in v]
    if isinstance(v, dict):
        return {k: _finite(x) for k, x in v.items()}
    return v


@dataclass(frozen=True)
class Rus6DesignReport(ScoreSet):
    """Scores of one description on a set of paths (``report[name]`` is a path's)."""

    description: rus6.Rus6Description
    limits: FamilyLimits
    paths: tuple[Rus6PathScore, ...]

    @property
    def objective(self) -> float:
        return objective(self)

    @property
    def gci(self) -> float:
        """Sample-weighted mean of the paths' GCI."""
        n = np.array([p.samples for p in self.paths], dtype=float)
        return float(np.dot(n, [p.gci for p in self.paths]) / n.sum())

    def table(self) -> str:
        """Markdown table of the figures, one row per path."""
        return score_table(self.paths, FAMILY_COLUMNS)

    def to_dict(self) -> dict:
        """JSON-ready summary (non-finite numbers as null)."""
        return _finite({
            "description": self.description.name, "rod_ends": self.description.rod_ends,
            "limits": dataclasses.asdict(self.limits), "objective": self.objective,
            "gci": self.gci, "feasible": self.feasible, "violations": self.violations,
            "paths": [dataclasses.asdict(p) for p in self.paths]})



def objective(report: Rus6DesignReport) -> float:
    """``1000 P + worst reach ratio + (1 - GCI)`` (module docstring)."""
    pen = sum(p.penalty(report.limits) for p in report.paths)
    reach = max(p.max_reach_ratio for p in report.paths)
    return float(1000.0 * pen + reach + (1.0 - report.gci))
