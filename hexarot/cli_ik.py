"""``hexarot ik --machine FILE POSES.csv --out ANGLES.csv``: servo angles for a motion file
(issue 19, point 2).

One output row per pose: ``t`` (when the file has it), every motor's angle (``<motor>``, rad,
or degrees with ``--degrees``), ``reachable`` (1 when the pose is within every limit the
machine file gives: every rod's reach, every motor's limits, every ball's cone, and no leg
within ``SINGULAR_RATIO`` of its serial singularity) and ``reason`` (empty, or each failing
leg and why: ``leg 3 motor_limit 0.12 rad``). Every row is computed: a bad row never stops
the others. With ``--servo-pulse CENTRE_US US_PER_RAD`` the hobby servo boards' pulse widths
``pulse_<motor>`` (µs) = centre + us_per_rad x angle.

A rotary 6-RUS file (``hexarot-rus6/1``) is solved in closed form, vectorised over the rows;
any other machine by the core's inverse kinematics row by row, warm-started, whose failures
are given as ``no assembly`` with the residual reached.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np

from .cli_run import EXIT_ENDED_EARLY, EXIT_OK, EXIT_USAGE
from .errors import HexarotError

__all__ = ["servo_angles", "SINGULAR_RATIO"]

#: a leg whose reach ratio (|C| / sqrt(A^2 + B^2) of its closed form) is at or above this is
#: called near its serial singularity (crank and rod within ~2.6 deg of aligned), where a
#: servo cannot hold the platform: reported unreachable
SINGULAR_RATIO = 0.999
_REASONS = {1: "reach", 2: "near_singularity", 3: "motor_limit", 4: "ball_cone"}


def _rus6_rows(desc, x, degrees: bool = False):
    """``(angles (N, 6), ok (N,), reasons [str])`` by the closed form; angle excesses in
    the reasons in degrees with ``degrees``."""
    from .rus6 import inverse_kinematics

    sol = inverse_kinematics(desc, x, check=False)
    codes = sol.leg_problems(SINGULAR_RATIO)
    k = 180.0 / math.pi if degrees else 1.0
    unit = " deg beyond" if degrees else " rad beyond"
    (_, _, reach), (_, _, limit), (_, _, cone) = sol.limit_tests()
    excess = {1: 100.0 * reach, 2: sol.reach_ratio, 3: k * limit, 4: k * cone}
    units = {1: " % beyond", 2: "", 3: unit, 4: unit}
    text = [""] * len(x)
    for n in np.flatnonzero(codes.any(axis=1)):
        parts = []
        for leg in np.flatnonzero(codes[n]):
            c = int(codes[n, leg])
            label = "reach ratio " if c == 2 else ""
            parts.append(f"leg {leg + 1} {_REASONS[c]} {label}{excess[c][n, leg]:.3g}"
                         f"{units[c]}")
        text[n] = "; ".join(parts)
    return sol.angles, ~codes.any(axis=1), text


def _generic_rows(mech, x):
    """``(angles, ok, reasons)`` by the core's inverse kinematics, row by row."""
    angles = np.full((len(x), mech.n_actuators), np.nan)
    ok = np.zeros(len(x), dtype=bool)
    text = [""] * len(x)
    guess = None
    for n, pose in enumerate(x):
        try:
            m, q = mech.inverse_kinematics(pose, guess, return_configuration=True)
        except HexarotError as exc:
            # (the solver's advice to try another guess is for a program, not a motion file)
            why = str(exc).replace("; try another guess", "")
            text[n] = f"no assembly: out of reach, or too far from the previous pose ({why})"
            continue
        guess, angles[n] = q, m
        excess = mech.motor_limit_excess(m)
        beyond = np.flatnonzero(excess > 0)
        ok[n] = not beyond.size
        text[n] = "; ".join(f"{mech.actuated_joints[k]} motor_limit {excess[k]:.3g} "
                            f"{mech.motor_units[k]}" for k in beyond)
    return angles, ok, text


def solve_rows(mech, x, degrees: bool = False):
    """``(angles, ok, reasons)`` of the poses ``x`` (N, n_task): by the closed form for a
    rotary 6-RUS (a mechanism :func:`hexarot.rus6.build` made keeps its description as
    ``mech.rus6``), else by the core's IK row by row."""
    desc = getattr(mech, "rus6", None)
    if desc is not None:
        return _rus6_rows(desc, x, degrees)
    return _generic_rows(mech, x)


def servo_angles(args) -> int:
    """The ``hexarot ik`` command (see the module docstring)."""
    from .cli_machine import load_task_machine, motion_units, refuse_other_units
    from .motion_files import read_task_rows

    mech = load_task_machine(args, "ik")
    if mech is None:
        return EXIT_USAGE
    t, x = read_task_rows(args.poses, mech.task.names, motion_units(args))
    refuse_other_units(args.poses, mech, x, consecutive=False)
    angles, ok, reasons = solve_rows(mech, x, args.degrees)
    _write(args, mech, t, angles, ok, reasons)
    bad = int(np.count_nonzero(~ok))
    print(f"{len(ok)} poses, {len(ok) - bad} reachable, {bad} not; wrote {args.out}")
    if bad:
        first = int(np.flatnonzero(~ok)[0])
        print(f"hexarot ik: {bad} of {len(ok)} poses are not reachable (first: row {first + 1}"
              f", {reasons[first]}); see the reason column", file=sys.stderr)
        return EXIT_ENDED_EARLY
    return EXIT_OK


def _write(args, mech, t, angles, ok, reasons) -> None:
    from .recording import check_output_dir

    out = Path(args.out)
    check_output_dir(out.parent)  # (a bare file name's parent is '.')
    names = list(mech.actuated_joints)
    # (every angle the closed form gives, reachable or not: the reason column says by how
    # much a pose is out; the pulse widths, what a servo board is sent, only where it is in)
    shown = np.degrees(angles) if args.degrees else angles
    header = (["t"] if t is not None else []) + names + ["reachable", "reason"]
    columns = [shown[:, k] for k in range(len(names))]
    if args.servo_pulse is not None:
        centre, per_rad = args.servo_pulse
        header[len(header) - 2:len(header) - 2] = [f"pulse_{n}" for n in names]
        # (none for a pose that is not reachable: a servo board must not be sent one)
        pulses = np.where(ok[:, None], centre + per_rad * angles, np.nan)
        columns += [pulses[:, k] for k in range(len(names))]
    with out.open("w", encoding="utf-8") as fh:
        fh.write(",".join(header) + "\n")
        for n in range(len(ok)):
            values = ([repr(float(t[n]))] if t is not None else []) + [
                "" if math.isnan(c[n]) else repr(float(c[n])) for c in columns]
            reason = reasons[n].replace('"', "'")
            fh.write(",".join(values) + f",{int(ok[n])},\"{reason}\"\n")
