"""Two rotary Stewart platforms defined only by data (``hexarot-rus6/1``), besides the paper's.

* :func:`maker_description` (``maker``): a symmetric hobby motion base, the Arduino rotary
  Stewart platform of lccasagrande/Automatic-StewartPlatform (MIT licence), file
  ``Libraries/StewartPlatform/Config.h`` and ``StewartPlatform.cpp`` at commit
  af142f8c1e9fe19d413b739bab8a9568337a24ab (its README credits the frame to Thomas Kent's
  design, github.com/ThomasKNR, and the mathematics to the Instructables "Stewart Platform"
  and "Arduino controlled Rotary Stewart Platform" articles). Its numbers, mm: servo arm
  (crank) 15, rod 120, base radius 67.5 (the servo shafts' anchor points), top radius 45.5,
  home height 115 (platform plane above the servo plane); angle between the two servo
  anchors of a pair 67 deg (pairs centred at 180, 60, -60 deg), between the two platform
  anchors of a pair 12 deg (pairs centred at 120, 0, 240 deg); servo arm directions in the
  base plane at alpha = 0, ``BETA_ANGLES`` = 90, -90, -30, 150, -150, 30 deg; the arm tip at
  ``L (cos a cos b, cos a sin b, sin a)`` (so each servo shaft is horizontal, normal to its
  arm); servo range +-80 deg (``SERVO_MIN/MAX``). Written here: the motor frame at the
  servo anchor, x the arm at alpha = 0, y the base's z (alpha > 0 lifts the arm), z = x X y;
  ``angle_offset`` 0 so the motor reading is the source's alpha; each leg's branch is the
  one whose reading at the home pose lies within +-80 deg (the source's bisection searches
  only there). The masses are NOT from the source (it gives none): assumed for SG90 micro
  servos, skewer rods and an acrylic top -- crank 4 g, rod 10 g (default solid-rod shape),
  platform 120 g as a disc of radius 50 mm, 3 mm thick.
* :func:`asymmetric_description` (``asymmetric``): the paper's layout deliberately made
  irregular -- each motor moved by 1.5-3.6 cm and turned by 2.5-5 deg, each anchor moved by
  up to 2 cm, legs 2 and 5 on the other branch, crank and rod lengths per leg, per-leg
  offsets, +-2 rad limits, and a task frame 5 cm above the platform turned 10 deg about x
  (the layout of the rus6 tests).

:func:`write_examples` writes both as ``rus6/<name>.rus6.json`` under a directory (the
committed copies in robot_description/ are its output); ``python -m hexarot.rus6_examples
[DIR]`` does it from the shell (default the checkout's robot_description).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from . import rus6

__all__ = ["MAKER", "EXAMPLE_NAMES", "maker_description", "asymmetric_description",
           "descriptions", "write_examples", "example_path"]

#: the maker design's numbers (SI, from Config.h; see the module docstring)
MAKER = {"crank": 0.015, "rod": 0.120, "base_radius": 0.0675, "top_radius": 0.0455,
         "height": 0.115, "base_pair_deg": 67.0, "top_pair_deg": 12.0,
         "beta_deg": (90.0, -90.0, -30.0, 150.0, -150.0, 30.0), "limit_deg": 80.0}
EXAMPLE_NAMES = ("maker", "asymmetric")


def maker_description() -> rus6.Rus6Description:
    """The symmetric hobby motion base (module docstring), home pose ``[0 0 0.115 0 0 0]``:
    :func:`hexarot.rus6.symmetric` of its numbers (servo arms "inward", the two of a pair
    pointing at each other, as the source's ``BETA_ANGLES``), the platform's inertia a disc
    of radius 50 mm."""
    m = MAKER
    return rus6.symmetric(m["base_radius"], m["top_radius"], m["crank"], m["rod"],
                          m["base_pair_deg"], m["top_pair_deg"], horn="inward",
                          limits_deg=m["limit_deg"], height=m["height"],
                          platform_disc_radius=0.05, name="maker")


def _rot(axis, angle: float) -> np.ndarray:
    """Rodrigues: rotation about ``axis`` by ``angle`` (rad)."""
    k = np.asarray(axis, float) / np.linalg.norm(axis)
    kx = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + math.sin(angle) * kx + (1 - math.cos(angle)) * kx @ kx


#: per leg: motor origin shift (m), motor frame turn (axis, deg), anchor shift (m), branch,
#: angle offset (rad; legs 2 and 5, on the other branch, read about -0.2 and -0.1 at the
#: reference), crank and rod lengths (m)
_SHIFTS = ((0.02, -0.01, 0.015), (-0.03, 0.02, 0.0), (0.01, 0.03, -0.02), (0.0, -0.025, 0.01),
           (0.025, 0.0, 0.03), (-0.015, -0.02, -0.01))
_TURNS = (((1, 0, 0), 3.0), ((0, 1, 0), -4.0), ((0, 0, 1), 5.0), ((1, 1, 0), 2.5),
          ((0, 1, 1), -3.5), ((1, 0, 1), 4.0))
_ANCHOR_SHIFTS = ((0.01, 0.0, -0.01), (0.0, -0.015, 0.0), (-0.01, 0.01, 0.005), (0.02, 0.0, 0.0),
                  (0.0, 0.01, -0.005), (-0.005, -0.01, 0.01))
_BRANCHES = (-1, 1, -1, -1, 1, -1)
_OFFSETS = (-0.75, -2.45, -0.15, 0.15, -2.55, 0.75)
_CRANKS = (0.31, 0.30, 0.32, 0.31, 0.29, 0.33)
_RODS = (0.53, 0.55, 0.52, 0.54, 0.53, 0.51)


def asymmetric_description(rod_ends: str = "universal_spherical") -> rus6.Rus6Description:
    """The deliberately asymmetric layout (module docstring); reference pose
    ``[0.01 -0.02 0.6 0.05 -0.03 0.1]``, Table I masses with the default shapes; ``rod_ends``
    as in :class:`hexarot.rus6.Rus6Description`."""
    paper = rus6.paper_description()
    legs = []
    for i, leg in enumerate(paper.legs):
        t = leg.motor_matrix
        t[:3, :3] = _rot(_TURNS[i][0], math.radians(_TURNS[i][1])) @ t[:3, :3]
        t[:3, 3] += _SHIFTS[i]
        legs.append(rus6.Rus6Leg(t, np.array(leg.platform_anchor) + _ANCHOR_SHIFTS[i],
                                 _BRANCHES[i], _OFFSETS[i], (-2.0, 2.0)))
    task = np.eye(4)
    task[:3, :3] = _rot((1, 0, 0), math.radians(10.0))
    task[:3, 3] = (0.0, 0.0, 0.05)
    return rus6.Rus6Description(tuple(legs), _CRANKS, _RODS, (0.01, -0.02, 0.6, 0.05, -0.03, 0.1),
                                task_offset=task, rod_ends=rod_ends, name="asymmetric")


def descriptions() -> dict[str, rus6.Rus6Description]:
    """The examples by name (:data:`EXAMPLE_NAMES`)."""
    return {"maker": maker_description(), "asymmetric": asymmetric_description()}


def write_examples(directory: str | Path) -> list[Path]:
    """Write ``<directory>/rus6/<name>.rus6.json`` for each example; the paths written."""
    out = Path(directory) / "rus6"
    return [rus6.write(d, out / f"{name}.rus6.json") for name, d in descriptions().items()]


def example_path(name: str) -> Path:
    """The shipped file of example ``name`` (beside the paper's, see
    :func:`hexarot.rus6.paper_path`)."""
    if name not in EXAMPLE_NAMES:
        raise rus6.DescriptionError(f"no example {name!r}; examples are {list(EXAMPLE_NAMES)}")
    return rus6.paper_path().parent / f"{name}.rus6.json"


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m hexarot.rus6_examples [DIR]`` (default the checkout's robot_description)."""
    import sys

    args = list(sys.argv[1:] if argv is None else argv)
    out = Path(args[0]) if args else Path(__file__).resolve().parent.parent / "robot_description"
    for p in write_examples(out):
        print(f"wrote {p}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
