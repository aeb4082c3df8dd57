"""The usual rotary Stewart platform from a few numbers (:func:`symmetric`): three pairs of
servos on a base circle, three pairs of ball joints on a platform circle.

Layout (base frame: z up, the platform's reference pose ``[0 0 height 0 0 0]``): servo pair
``p`` is centred at polar angle ``base_centres[p]`` (default 180, 60, -60 deg), its two servo
shafts at ``centre +- base_pair_deg / 2`` on a circle of ``base_radius``; platform pair ``p``
at ``platform_centres[p]`` (default 240, 120, 0 deg) ``-+ platform_pair_deg / 2`` on
``platform_radius``, each platform pair spanning two servo pairs (leg 2p+1 to platform pair
p, leg 2p+2 to pair p+1), as hobby builds do. Each servo shaft is horizontal, normal to its
arm; the arm (the crank, ``crank_length``) lies in the base plane at a reading of 0, normal
to its pair's centre radius: ``horn="inward"`` towards its pair's centre (the two horns of a
pair point at each other: the common hobby build, and the shipped maker's), ``"outward"``
away from it. A reading lifts the arm (the motor frame: x the arm at 0, y up, z = x X y;
``angle_offset`` 0). ``limits_deg`` the servo range about level. Each leg takes the assembly
branch whose reading at the reference pose is within the range, the nearer to level if both
are; ``height`` defaults to the one where every arm is level there: ``sqrt(rod^2 - d^2)``
with ``d`` the horizontal distance from an arm's tip to its anchor.

Lengths in metres: a machine whose numbers look like millimetres (a crank of 25, a radius of
55) is refused saying so.
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import DescriptionError
from .checks import MAX_LENGTH
from .description import Rus6Body, Rus6Description, Rus6Leg
from .ik import inverse_kinematics

__all__ = ["symmetric", "HORNS", "MAX_LENGTH"]

HORNS = ("inward", "outward")


def _unit(deg: float) -> np.ndarray:
    a = math.radians(deg)
    return np.array([math.cos(a), math.sin(a), 0.0])


#: the longest length (m) of a usual layout (rus6 new): above it a number is taken for cm
MAX_SYMMETRIC_LENGTH = 5.0


def _check_lengths(**lengths) -> None:
    for name, value in lengths.items():
        if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
            raise DescriptionError(f"{name} must be a positive length in metres, got {value!r}")
        if value > MAX_LENGTH:
            raise DescriptionError(f"{name} = {value:g} looks like mm: write metres "
                                   f"({value / 1000:g} m?)")
        if value > MAX_SYMMETRIC_LENGTH:
            raise DescriptionError(
                f"{name} = {value:g} m looks like cm: write metres ({value / 100:g} m?); the "
                f"usual layouts of rus6 new are taken to {MAX_SYMMETRIC_LENGTH:g} m (the "
                "largest rotary platforms, flight simulators, have cranks of about 1 m; write "
                "a larger machine leg by leg, docs/rus6-format.md)")


def _points(base_radius, platform_radius, base_pair_deg, platform_pair_deg, base_centres,
            platform_centres):
    """Servo shafts and platform anchors (m), leg by leg: leg 2p+1 at ``centre + half``,
    leg 2p+2 at ``centre - half``; the platform anchors paired with their servos as in the
    hobby build (each platform pair spans two servo pairs)."""
    half_b, half_p = base_pair_deg / 2, platform_pair_deg / 2
    base_deg = [c + s * half_b for c in base_centres for s in (1, -1)]
    top_deg = []
    for p in range(3):  # leg 2p+1 to the platform pair before, leg 2p+2 after
        before, after = platform_centres[p], platform_centres[(p + 1) % 3]
        top_deg += [before - half_p, after + half_p]
    base = np.array([base_radius * _unit(a) for a in base_deg])
    top = np.array([platform_radius * _unit(a) for a in top_deg])
    return base, top


def symmetric(base_radius: float, platform_radius: float, crank_length: float,
              rod_length: float, base_pair_deg: float, platform_pair_deg: float,
              horn: str = "inward", limits_deg: float = 80.0, height: float | None = None,
              base_centres=(180.0, 60.0, -60.0), platform_centres=(240.0, 120.0, 0.0),
              crank_mass: float = 0.004, rod_mass: float = 0.010,
              platform_mass: float = 0.12, platform_disc_radius: float | None = None,
              name: str = "rus6", servo_torque: float = 1.0,
              servo_speed: float = 6.0) -> Rus6Description:
    """The symmetric rotary platform of the module docstring (lengths m, angles deg, masses
    kg; the platform's inertia a disc of ``platform_disc_radius``, default 1.1
    ``platform_radius``, 3 mm thick). ``servo_torque`` (N m) and ``servo_speed`` (rad/s):
    every servo's limits, default a standard hobby servo's (about 10 kg cm stall, 0.17 s per
    60 deg)."""
    _check_lengths(base_radius=base_radius, platform_radius=platform_radius,
                   crank_length=crank_length, rod_length=rod_length,
                   **({} if height is None else {"height": height}))
    if horn not in HORNS:
        raise DescriptionError(f"horn {horn!r}: valid are {list(HORNS)}")
    for key, value in (("base_pair_deg (--base-pair-deg)", base_pair_deg),
                       ("platform_pair_deg (--platform-pair-deg)", platform_pair_deg)):
        # (the three pairs' centres are 120 deg apart: a wider pair reaches into the next)
        if not 0 < value < 120:
            raise DescriptionError(
                f"{key} is the angle between the two joints of a pair, in (0, 120) deg (the "
                f"pairs are 120 deg apart: at {value:g} deg a leg would sit in or beyond the "
                "next pair), got " + repr(value))
    if not 0 < limits_deg <= 180:
        raise DescriptionError(f"limits_deg is the servo's half range in (0, 180] deg, got "
                               f"{limits_deg!r}")
    base, top = _points(base_radius, platform_radius, base_pair_deg,
                                  platform_pair_deg, base_centres, platform_centres)
    sign = -1.0 if horn == "inward" else 1.0  # the '+' leg's arm: centre -+ 90 deg
    centres = [c for c in base_centres for _ in (0, 1)]
    beta = [(c + (sign if k % 2 == 0 else -sign) * 90.0 + 180.0) % 360.0 - 180.0
            for k, c in enumerate(centres)]
    frames = []
    for k in range(6):
        x, y = _unit(beta[k]), np.array([0.0, 0.0, 1.0])
        t = np.eye(4)
        t[:3, :3] = np.column_stack([x, y, np.cross(x, y)])
        t[:3, 3] = base[k]
        frames.append(t)
    if height is None:
        tip = base[0] + crank_length * _unit(beta[0])
        d = float(np.linalg.norm((top[0] - tip)[:2]))
        if d >= rod_length:
            raise DescriptionError(
                f"the rod ({rod_length:g} m) is shorter than the horizontal distance from "
                f"an arm's tip to its anchor ({d:.4g} m): no level height; give height "
                f"(--height)")
        height = math.sqrt(rod_length**2 - d**2)
    ref = (0.0, 0.0, float(height), 0.0, 0.0, 0.0)
    lim = math.radians(limits_deg)
    branches = _branches(frames, top, crank_length, rod_length, ref, lim, limits_deg, name)
    r = 1.1 * platform_radius if platform_disc_radius is None else platform_disc_radius
    h = 0.003
    ip = platform_mass * (3 * r**2 + h**2) / 12
    return Rus6Description(
        tuple(Rus6Leg(t, a, b, 0.0, (-lim, lim))
              for t, a, b in zip(frames, top, branches, strict=True)),
        crank_length, rod_length, ref, crank=Rus6Body(crank_mass), rod=Rus6Body(rod_mass),
        platform=Rus6Body(platform_mass, (0.0, 0.0, 0.0), (ip, ip, 0.5 * platform_mass * r**2)),
        name=name, motor_torque=servo_torque, motor_speed=servo_speed)


def _branches(frames, top, crank, rod, ref, lim, limits_deg, name) -> list[int]:
    """Per leg, the branch whose reading at ``ref`` is within the range, the nearer to level
    if both are."""
    home = {}
    for branch in (1, -1):
        trial = tuple(Rus6Leg(t, a, branch) for t, a in zip(frames, top, strict=True))
        # (a height the rods cannot reach is refused here, by the description's own check)
        probe = Rus6Description(trial, crank, rod, ref, name=name)
        home[branch] = np.abs(inverse_kinematics(probe, np.array(ref), check=False).angles[0])
    out = []
    for k in range(6):
        fits = [b for b in (1, -1) if home[b][k] < lim]
        if not fits:
            raise DescriptionError(f"leg {k + 1}: neither branch reads within +-"
                                   f"{limits_deg:g} deg at the reference pose")
        out.append(min(fits, key=lambda b, k=k: home[b][k]))
    return out
