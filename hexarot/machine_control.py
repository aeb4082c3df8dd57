"""The controller of a run on a machine of one's own (``simulate --machine``, the machine
Monte-Carlo): the law by name, its gains derived from the machine where none are given
(:mod:`hexarot.control.gains`), its motors limited to the file's torques unless told
otherwise, and the lines that say so at the start of the run."""

from __future__ import annotations

import numpy as np

__all__ = ["LAWS", "motor_torque_limit", "machine_controller", "path_configurations"]

#: the laws a machine's run takes by name
LAWS = ("smc", "ctc", "pd", "sta", "ismc")


def motor_torque_limit(mech):
    """The motors' torque limits the machine's file gives (its URDF's ``effort``, N m), or
    None when it gives none for some motor."""
    effort = np.asarray(mech.model.effortLimit)[np.asarray(mech.actuated_v)]
    return effort if np.all(np.isfinite(effort) & (effort > 0)) else None


def path_configurations(mech, trajectory, duration: float, every: float = 0.1) -> list:
    """Assembled configurations along ``trajectory`` every ``every`` s (warm-started IK)."""
    out, guess = [], None
    for t in np.arange(0.0, duration + 1e-9, every):
        guess = mech.inverse_kinematics(trajectory(t)[0], guess, return_configuration=True)[1]
        out.append(guess)
    return out


def machine_controller(mech, law: str, rate: float, motion, duration: float,
                       torque_limit=None, lam=None, k=None, phi=None, switching: str = "sat",
                       measure: str = "state"):
    """``(controller, lines)``: the law ``law`` ("smc", "ctc", "pd", "sta", "ismc") on
    ``mech`` for the run of ``motion`` (a :class:`~hexarot.study_scaling.StudyMotion`) over
    ``duration`` s at ``rate`` Hz; ``torque_limit`` N m (None: the file's motors'); the
    sliding-mode gains ``lam``, ``k``, ``phi`` where given, else derived; ``measure`` as for
    every controller (:mod:`hexarot.control.mechanism`)."""
    from .control.gains import derive_gains, robust_gains
    from .control.mechanism import (
        JointPD,
        TaskComputedTorque,
        TaskIntegralSlidingMode,
        TaskSlidingMode,
        TaskSuperTwisting,
    )
    from .errors import InvalidInputError
    from .study_scaling import machine_study_scale

    if law not in LAWS:
        raise InvalidInputError(f"unknown controller {law!r}; available are {list(LAWS)}")
    lines = []
    if torque_limit is None:
        limit = motor_torque_limit(mech)
        lines.append("motors unlimited (the file gives no torque limits)" if limit is None
                     else "motors limited to the file's " + " ".join(
                         f"{v:g}" for v in np.unique(limit)) + " N m")
    else:
        limit = torque_limit
        lines.append(f"motors limited to {np.max(limit):g} N m (given)")
    if law in ("smc", "ctc"):
        gains = derive_gains(mech, rate, machine_study_scale(mech),
                             path_configurations(mech, motion.trajectory, duration), limit)
        lines.append(gains.describe())
        given = {name: value for name, value in (("lam", lam), ("k", k), ("phi", phi))
                 if value is not None}
        lam_, k_, phi_ = (np.broadcast_to(np.asarray(given.get(n, getattr(gains, n)), float),
                                          gains.k.shape) for n in ("lam", "k", "phi"))
        if given:
            lines.append("given " + " ".join(f"--{n} {v:g}" for n, v in given.items())
                         + ", used: " + _gains_text(mech, lam_, k_, phi_))
        if law == "smc":
            return TaskSlidingMode(mech, lam=lam_, k=k_, phi=phi_, switching=switching,
                                   measure=measure, torque_limit=limit), lines
        kp, kd = k_ * lam_ / phi_, lam_ + k_ / phi_
        lines.append("ctc: the computed torque with the sliding law's layer PD: kp = K Lambda "
                     f"/ Phi = {_values(kp)} 1/s^2, kd = Lambda + K / Phi = {_values(kd)} 1/s")
        return TaskComputedTorque(mech, kp=kp, kd=kd, measure=measure,
                                  torque_limit=limit), lines
    if law == "pd":
        lines.append("gains from the machine: kp = 2000 M_m, kd = 210 M_m, M_m the "
                     "motor-space inertia at the reference; gravity compensated")
        return JointPD(mech, gravity_compensation=True, measure=measure,
                       torque_limit=limit), lines
    gains, text = robust_gains(mech, law, rate, machine_study_scale(mech))
    lines.append(text)
    cls = TaskSuperTwisting if law == "sta" else TaskIntegralSlidingMode
    return cls(mech, gains, measure=measure, torque_limit=limit), lines


def _values(a) -> str:
    """One number if all are equal, else the list (a gain per task coordinate)."""
    a = np.asarray(a, float)
    return f"{a[0]:.4g}" if np.all(a == a[0]) else "[" + " ".join(f"{x:.4g}" for x in a) + "]"


def _gains_text(mech, lam, k, phi) -> str:
    return f"Lambda {_values(lam)} 1/s, K {_values(k)}, Phi {_values(phi)}"
