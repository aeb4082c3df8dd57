"""A super-twisting (second-order sliding-mode) law in task space.

On the surface of the paper, ``S = Lambda e + e_dot`` (``e = x - r``, ``r`` the blended
reference of :mod:`hexarot.control.reference_blend`), the commanded pose acceleration is

``a_cmd = r_ddot - Lambda e_dot + u``,  ``u = -k1 |S|^(1/2) sign(S) + w``,
``w_dot = -k2 sign(S)``

and the torque solves the *nominal* model's ``a0 + G tau = a_cmd`` (as eq. 22 does). The
control is continuous (the discontinuity is integrated), and the integral ``w`` converges to
minus the perturbation, so a constant offset (a heavier platform's weight) is removed instead
of being balanced by a sag.

With the law applied to the nominal model, the plant sees ``S_dot = beta u + phi``: ``beta``
(the plant's control gain relative to the model's, between ``beta_min`` and 1 for a heavier
platform) and ``phi`` (the rest of the mismatch, ``|phi_dot| <= C``). The gains follow
Levant's rule ``k1 = 1.5 C'^(1/2)``, ``k2 = 1.1 C'`` (A. Levant, "Robust exact differentiation
via sliding mode technique", Automatica 34(3), 1998; the same rule for the controller in
"Higher-order sliding modes, differentiation and output-feedback control", Int. J. Control
76(9-10), 2003), with ``C' = C / beta_min``: the perturbation's rate bound referred to the
weakest control gain. This is a rule of thumb for the multiplicative case, not a proof; the
tests and the report measure what it gives.

The form is Moreno's generalised super-twisting (J. A. Moreno, "A linear framework for the
robust stability analysis of a generalized super-twisting algorithm", CCE 2009):
``phi1 = |S|^(1/2) sign(S) + mu S``, ``u = -k1 phi1 + w``,
``w_dot = -k2 (sign(S)/2 + 1.5 mu |S|^(1/2) sign(S) + mu^2 S)``; ``mu = 0`` is the classical
law. The linear terms act far from the surface, where the heavy plant's reaching needs them.

The defaults are a measured compromise, not a proof (the report gives the figures). The 60 kg
plant's perturbation on the step, ``d = G_n (tau_plant - tau_model)`` by inverse dynamics along
the blended reference, changes at up to 83-289 (m or rad)/s^3 per coordinate, so the rule
would want ``C`` ~ 300. Already with ``C = 20`` and ``mu = 0`` the law chatters at 9-14x the
paper's sat law at 6 kg (469 and 734 N m/s on the step and the circle) and the 60 kg plant
still crosses a parallel singularity. ``C = 1`` with ``mu = 120`` holds every mass, at 0.8x
(step) and 1.5x (circle) the paper law's chattering at 6 kg.
``C = 1`` is then not a bound of the perturbation's rate: the linear terms carry the
rejection. They outweigh the square-root and sign terms for ``|S| > 1/mu^2 = 7e-5`` m/s, so
far from the surface the law is a PI on ``S`` (gains ``k1 mu = 531`` 1/s, ``k2 mu^2 =
1.4e5`` 1/s^2) and only near it, where it settles, a super-twisting one.

Sampled at ``h`` (1 ms), ``w`` is integrated by explicit Euler once per control sample; the
accuracy of a sampled super-twisting law is ``|S| = O(h^2)`` (Levant 1993).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import InvalidInputError
from .reference_blend import BlendedTaskController

__all__ = ["SuperTwistingGains", "SuperTwistingController", "super_twisting_command"]


def _positive(name: str, v: float, allow_zero: bool = False) -> None:
    ok = math.isfinite(v) and (v >= 0 if allow_zero else v > 0)
    if not ok:
        raise InvalidInputError(f"{name} must be {'>= 0' if allow_zero else '> 0'}, got {v!r}")


def per_coordinate(obj, name: str, allow_zero: bool = False) -> None:
    """Check the gain ``name`` of the frozen dataclass ``obj``: a number, or one per task
    coordinate (stored as a tuple; a machine's derived gains scale the position rows,
    :mod:`hexarot.control.gains`)."""
    v = getattr(obj, name)
    if isinstance(v, (tuple, list, np.ndarray)):
        values = tuple(float(x) for x in v)
        for x in values:
            _positive(name, x, allow_zero)
        object.__setattr__(obj, name, values)
    else:
        _positive(name, v, allow_zero)


def gain_value(v):
    """A gain as the formulas take it: the number itself, or the array of its values."""
    return np.asarray(v, dtype=float) if isinstance(v, tuple) else v


@dataclass(frozen=True)
class SuperTwistingGains:
    """Surface slope ``lam`` (1/s); perturbation-rate bound ``c`` (m/s^3 or rad/s^3, per
    coordinate of S_dot); ``beta_min``, the smallest plant-to-model control gain in the
    uncertainty set (0.115: the smallest eigenvalue of the 60 kg plant's task-space inertia
    inverse times the 6 kg model's, at the nominal pose); ``blend`` (s), the reference blend; ``mu``
    (1/(m/s)^(1/2)), the linear terms of the generalised form.
    """

    lam: float = 10.0
    c: float | tuple[float, ...] = 1.0
    beta_min: float = 0.115
    blend: float = 1.0
    mu: float | tuple[float, ...] = 120.0

    def __post_init__(self):
        _positive("lam", self.lam)
        per_coordinate(self, "c")
        _positive("beta_min", self.beta_min)
        if self.beta_min > 1:
            raise InvalidInputError(f"beta_min is a ratio in (0, 1], got {self.beta_min!r}")
        _positive("blend", self.blend, allow_zero=True)
        per_coordinate(self, "mu", allow_zero=True)

    @property
    def k1(self):
        """``1.5 sqrt(C / beta_min)`` (one per coordinate where ``c`` is)."""
        c = gain_value(self.c)
        return 1.5 * (np.sqrt(c / self.beta_min) if isinstance(c, np.ndarray)
                      else math.sqrt(c / self.beta_min))

    @property
    def k2(self):
        """``1.1 C / beta_min``."""
        return 1.1 * gain_value(self.c) / self.beta_min


def super_twisting_command(gains: SuperTwistingGains, e: np.ndarray, e_dot: np.ndarray,
                           r_ddot: np.ndarray, h: float, w: np.ndarray
                           ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """One sample of the law (module docstring): ``(a_cmd, S, w)`` from the errors ``e``,
    ``e_dot`` against the reference, its acceleration ``r_ddot``, the period ``h`` (s) since
    the last sample (0 on the first) and the integral ``w`` held so far (returned updated).
    The one place the formula lives: the paper machine's controller and the generic core's
    (:class:`hexarot.control.mechanism.TaskSuperTwisting`) both call it."""
    s = gains.lam * e + e_dot
    sgn = np.sign(s)
    root = np.sqrt(np.abs(s)) * sgn
    mu = gain_value(gains.mu)
    # Moreno's generalised super-twisting: phi1 = |S|^1/2 sgn S + mu S, phi2 = phi1 phi1'
    phi2 = 0.5 * sgn + 1.5 * mu * root + mu * mu * s
    w = w - gains.k2 * h * phi2  # w over the last period (explicit Euler)
    u = -gains.k1 * (root + mu * s) + w
    return r_ddot - gains.lam * e_dot + u, s, w


class SuperTwistingController(BlendedTaskController):
    """The super-twisting law of the module docstring on the controller's nominal model."""

    name = "sta"
    gains_type = SuperTwistingGains
    command = staticmethod(super_twisting_command)
