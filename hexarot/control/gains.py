"""Default gains of the task-space laws derived from a machine's own model, its motors and
the control rate (the paper's gains on the paper's machine).

The rule, for the sliding-mode law (eqs. 15-22) and the computed torque matched to it:

* ``Lambda = rate / 100`` (1/s): the surface's time constant spans 100 control samples, so
  the sampled law behaves as the continuous one (10 at the paper's 1 kHz);
* ``K`` (task units/s^2) = the paper's 100 times the machine's size against the paper's on
  the position coordinates (the studies are scaled the same way, :mod:`hexarot.study_scaling`),
  100 on the angles; then capped where the motors cannot give it: at every configuration
  given (the run's path), the switching action alone, accelerating coordinate ``i`` at
  ``K_i``, must need no motor beyond its limit, ``K_i |(G_x^-1)_ji| <= tau_max_j`` with
  ``G_x = M_bar^-1 B_bar`` (what the motors give beyond it the saturation would clip; gravity
  and the path's own acceleration are the model-based part's);
* ``Phi = K / 200`` (task units/s): the boundary layer keeps ``K / Phi = 200 1/s``, so the
  law inside it is the paper's PD ``Kp = 200 Lambda``, ``Kd = Lambda + 200`` (2000 and 210 at
  1 kHz) whatever K is, and the computed torque takes that PD.

The motor PD derives its gains from the motor-space inertia (:class:`JointPD`).

The robust laws (:func:`robust_gains`) keep the paper machine's gains in time (their rates
scaled with the control rate: the super-twisting ``Lambda = rate / 100``, the integral
surface's pole ``omega = 0.06 rate``, 60 1/s at 1 kHz) and scale their lengths with the
machine on the position rows: the super-twisting bound ``C`` (m/s^3) times ``k`` and ``mu``
(1/(m/s)^(1/2)) over ``sqrt(k)``; the integral surface's ``K`` (m/s^2) and ``Phi`` (m/s) both
times ``k`` (``K / Phi``, its PID, unchanged). Then each law is homogeneous in the length
scale: errors, reference accelerations and integral ``k`` times the paper's give ``k`` times
the paper's command (tested), the law of a machine ``k`` times the paper's on paths ``k`` times
the paper's. On the paper's machine they are the paper's (bit for bit).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InvalidInputError

__all__ = ["DerivedGains", "derive_gains", "robust_gains", "PAPER_RATE", "PAPER_K",
           "K_OVER_PHI"]

#: the paper's control rate (Hz), K (task units/s^2) and K / Phi (1/s)
PAPER_RATE, PAPER_K, K_OVER_PHI = 1000.0, 100.0, 200.0


@dataclass(frozen=True)
class DerivedGains:
    """The gains of :func:`derive_gains`, one per task coordinate, and how they came about:
    ``scale`` (the machine's size against the paper's), ``capped`` (the coordinates whose K
    the motors cap, with the cap's value before the cap was taken), ``rate`` (Hz)."""

    names: tuple[str, ...]
    lam: np.ndarray
    k: np.ndarray
    phi: np.ndarray
    scale: float
    rate: float
    capped: tuple[tuple[str, float], ...] = ()

    @property
    def kp(self) -> np.ndarray:
        """The computed torque's (and the layer's) ``K Lambda / Phi`` (1/s^2)."""
        return self.k * self.lam / self.phi

    @property
    def kd(self) -> np.ndarray:
        """``Lambda + K / Phi`` (1/s)."""
        return self.lam + self.k / self.phi

    def describe(self) -> str:
        """The rule and the values, for the start of a run."""
        k = " ".join(f"{n}={v:.4g}" for n, v in zip(self.names, self.k, strict=True))
        text = (f"gains from the machine: Lambda = rate/100 = {self.lam[0]:g} 1/s; K = "
                f"{PAPER_K:g} x size {self.scale:.4g} on positions, {PAPER_K:g} on angles")
        if self.capped:
            text += ", capped where the motors cannot give it (" + ", ".join(
                f"{n} from {v:.4g}" for n, v in self.capped) + ")"
        return text + f": K [{k}]; Phi = K/{K_OVER_PHI:g} (hexarot.control.gains)"


def _position_rows(mech) -> np.ndarray:
    """Which task coordinates are lengths: x y z of each frame."""
    rows = []
    for part in mech.task.singles:
        rows += [True] * 3 + [False] * (part.size - 3)
    return np.array(rows)


def derive_gains(mech, rate: float, scale: float, configurations=(),
                 torque_limit=None) -> DerivedGains:
    """The sliding-mode gains of ``mech`` (module docstring) at control ``rate`` (Hz) for a
    machine ``scale`` times the paper's size, K capped by ``torque_limit`` (N m per motor, or
    None: unlimited) at each of ``configurations`` (assembled q; the reference if none)."""
    if not (np.isfinite(rate) and rate > 0):
        raise InvalidInputError(f"rate must be > 0 Hz, got {rate!r}")
    if not (np.isfinite(scale) and scale > 0):
        raise InvalidInputError(f"scale must be > 0, got {scale!r}")
    mech.check_task("derived gains", single_frame=True)
    n = mech.task.size
    lam = np.full(n, rate / 100.0)
    k = np.where(_position_rows(mech), PAPER_K * scale, PAPER_K)
    capped = []
    if torque_limit is not None:
        from ..core.fast import ConstrainedDynamics

        limit = np.broadcast_to(np.asarray(torque_limit, dtype=float), (mech.n_actuators,))
        dyn = ConstrainedDynamics(mech)
        zero = np.zeros(mech.model.nv)
        configurations = list(configurations) or [mech.q_reference]
        reach = np.full(n, np.inf)  # the task acceleration the motors give, per coordinate
        for q in configurations:
            g = dyn.task_affine(q, zero)[3]
            need = np.abs(np.linalg.inv(g)) / limit[:, None]  # torque fraction per unit acc
            reach = np.minimum(reach, 1.0 / need.max(axis=0))
        for i in np.flatnonzero(k > reach):
            capped.append((mech.task.names[i], float(k[i])))
            k[i] = reach[i]
    return DerivedGains(tuple(mech.task.names), lam, k, k / K_OVER_PHI, float(scale),
                        float(rate), tuple(capped))


def robust_gains(mech, law: str, rate: float, scale: float):
    """``(gains, text)``: the super-twisting (``law`` "sta") or integral sliding-mode
    ("ismc") gains of ``mech`` (module docstring) and the line that says so."""
    from .integral_sliding_mode import IntegralSlidingModeGains
    from .super_twisting import SuperTwistingGains

    mech.check_task("derived gains", single_frame=True)
    if not (np.isfinite(rate) and rate > 0 and np.isfinite(scale) and scale > 0):
        raise InvalidInputError(f"rate and scale must be > 0, got {rate!r}, {scale!r}")
    s = np.where(_position_rows(mech), float(scale), 1.0)
    if law == "sta":
        p = SuperTwistingGains()
        gains = SuperTwistingGains(lam=rate / 100.0, c=tuple(p.c * s),
                                   mu=tuple(p.mu / np.sqrt(s)), beta_min=p.beta_min,
                                   blend=p.blend)
        text = (f"gains from the machine: the paper's super-twisting law, Lambda = rate/100 = "
                f"{gains.lam:g} 1/s, C x size {scale:.4g} and mu / sqrt(size) on positions")
    elif law == "ismc":
        p = IntegralSlidingModeGains()
        gains = IntegralSlidingModeGains(omega=p.omega * rate / PAPER_RATE, k=tuple(p.k * s),
                                         phi=tuple(p.phi * s), blend=p.blend)
        text = (f"gains from the machine: the paper's integral sliding-mode law, omega = "
                f"0.06 rate = {gains.omega:g} 1/s, K and Phi x size {scale:.4g} on positions")
    else:
        raise InvalidInputError(f"robust_gains takes 'sta' or 'ismc', got {law!r}")
    return gains, text + " (hexarot.control.gains)"
