"""Layouts for the rus6 tests: the paper's machine and a deliberately asymmetric one."""

from __future__ import annotations

import dataclasses

import numpy as np
from conftest import rus6_poses

from hexarot import rus6, rus6_examples

#: half-widths of the pose draws at scale 1, m and rad
_SPAN = (0.06, 0.06, 0.05, 0.12, 0.12, 0.12)
#: the asymmetric example's per-leg branches (hexarot.rus6_examples)
BRANCHES = rus6_examples._BRANCHES


def asymmetric_description(rod_ends: str = "universal_spherical") -> rus6.Rus6Description:
    """The shipped asymmetric example (each motor moved by 1.5-3.6 cm and turned by 2.5-5
    deg, each anchor moved by up to 2 cm, two legs on the other branch, lengths per leg, a
    task frame 5 cm above the platform turned 10 deg about x), named "asym" here."""
    return dataclasses.replace(rus6_examples.asymmetric_description(rod_ends), name="asym")


def random_poses(rng, desc, n: int, scale: float = 1.0, ratio_max: float = 0.9, mech=None,
                 cond_max: float = 1000.0):
    """``n`` task poses around the reference, every leg's reach ratio below ``ratio_max``
    and, with ``mech``, the parallel condition number (core measure) below ``cond_max``."""
    return rus6_poses(rng, desc, n, scale * np.array(_SPAN), ratio_max, mech, cond_max)
