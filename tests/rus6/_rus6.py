"""Layouts for the rus6 tests: the paper's machine and a deliberately asymmetric one."""

from __future__ import annotations

import dataclasses

import numpy as np
from conftest import rus6_poses

from hexarot import rus6, rus6_examples

#: Round-off of a position or task pose read along the kinematic tree (and of a closure
#: residual, a difference of two such reads): ~30 operations (six placements composed, the
#: closed-form joint values, the Euler angles read back), each rounding by <= 1 ulp of
#: magnitudes <= 1 m (2.2e-16), ~6.6e-15 if every rounding adds up; 1e-14. Measured 3.3e-16
#: (closure residual at the reference), 1.4e-17 (the asymmetric task pose at the reference,
#: 1-2 ulp of each coordinate), both numpy kernel sets.
CHAIN_ROUNDOFF = 1e-14
#: Two evaluations of the closed-form IK angle (another basis, another array length):
#: ~30 operations each on magnitudes <= 1 (m, rad); C = |e|^2 + l^2 - l'^2 cancels, so its
#: rounding is ~3 eps relative to rho = 2 l |e|, and acos amplifies by 1 / sqrt(1 - ratio^2)
#: <= 2.3 at reach ratio < 0.9: a few 1e-15 per evaluation. Measured <= 8.9e-16 (the paper
#: machine against hexarot's closed form, 800 poses, both numpy kernel sets); 2e-14.
IK_ROUNDOFF = 2e-14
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
