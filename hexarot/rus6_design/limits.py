"""The limits a layout is judged against: :class:`FamilyLimits`, scaled to a machine (see
:mod:`hexarot.rus6_design`)."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

from .. import rus6, workspace
from ..design import DesignLimits
from ..errors import InvalidInputError

#: the limits that are lengths: the paper machine's absolute sizes, scaled with a machine
#: by :meth:`FamilyLimits.for_description`
SCALED_LIMITS = ("min_clearance", "length_scale")


@dataclass(frozen=True)
class FamilyLimits(DesignLimits):
    """:class:`~hexarot.design.DesignLimits` plus the motor headroom (rad) a layout must keep
    from its limits on every pose (0: only inside them). The class defaults are the paper
    machine's; :meth:`for_description` scales the lengths among them to a machine."""

    min_headroom: float = 0.0

    @classmethod
    def for_description(cls, desc: rus6.Rus6Description, **changes) -> FamilyLimits:
        """The defaults for ``desc``: :data:`SCALED_LIMITS` (clearance 30 mm, length scale
        0.2 m on the paper's machine) times :func:`hexarot.workspace.machine_scale` (mean
        crank + rod length over the paper's: 1.0 exactly there, so its limits are the
        paper's), the angles, reach ratio and condition as they are; then ``changes``
        (field names of this class) replace any of them."""
        bad = sorted(set(changes) - {f.name for f in dataclasses.fields(cls)})
        if bad:
            raise InvalidInputError(f"unknown limits {bad}; valid names are "
                                    f"{[f.name for f in dataclasses.fields(cls)]}")
        k = workspace.machine_scale(desc)
        base = cls()
        scaled = {name: getattr(base, name) * k for name in SCALED_LIMITS}
        for name, value in changes.items():
            if value is None:
                continue
            if not (isinstance(value, (int, float)) and not isinstance(value, bool)
                    and math.isfinite(value) and value >= 0):
                raise InvalidInputError(f"limit {name} must be a finite number >= 0, got "
                                        f"{value!r}")
            scaled[name] = float(value)
        if not scaled["length_scale"] > 0:
            raise InvalidInputError(f"limit length_scale must be > 0 (m), got "
                                    f"{scaled['length_scale']!r}")
        return dataclasses.replace(base, **scaled)


def _family_limits(limits: DesignLimits | None,
                   desc: rus6.Rus6Description | None = None) -> FamilyLimits:
    if limits is None:
        return FamilyLimits() if desc is None else FamilyLimits.for_description(desc)
    if isinstance(limits, FamilyLimits):
        return limits
    if not isinstance(limits, DesignLimits):
        raise InvalidInputError(f"limits must be a DesignLimits or FamilyLimits, got "
                                f"{type(limits).__name__}")
    return FamilyLimits(**dataclasses.asdict(limits))
