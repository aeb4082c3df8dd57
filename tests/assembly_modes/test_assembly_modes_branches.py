"""AssemblyModes.on_branches against each leg's elbow side computed here: with the motor
frame's origin o and axes x, y, z, the crank c = l (cos a x + sin a y) (a = reading +
angle_offset), the anchor's offset e = R p + t - o, a leg's side is sign(z . (e x c))
(hexarot.rus6's definition of ``branch``), and a mode is on the description's branches
when every leg's side is its ``branch``. The geometry is read from the description's data
(motor frames, lengths, anchors, offsets); rotations, IK and sides are written here.

Two machines' states: the paper machine at its home motors (modes on and off the branches),
and a planted state whose leg 1 is on the other elbow by only 1e-4 rad (the two elbows of a
leg near full reach are 2 acos(C / sqrt(A^2 + B^2)) apart, here set to 1e-4): off its branch,
though within any tolerance of 1e-4 rad or wider."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import within

from hexarot import rus6
from hexarot.assembly_modes import forward_kinematics_all

#: the planted leg's two elbows are this far apart (rad): 100x the module's 1e-6 tolerance;
#: an FK pose error of ~1e-13 m moves it by ~1e-13 / (0.3 m x 5e-5) ~ 1e-8 rad at most
GAP = 1e-4
#: the search: rounds of 500 starts, stop after 2 without a new mode (all 4 modes of the
#: planted state and 8 of the home state found with seeds 0-4; ~0.6 s a call)
SEARCH = {"batch": 500, "patience": 2}
#: the direction of the planted pose from home, in which leg 1 reaches full stretch first
#: (the other legs' reach ratios <= 0.78 there)
DIRECTION = np.array([-0.121, -0.113, -0.141, 0.084, 0.218, -0.008])


def _rotation(theta, phi, psi):
    """R = Rx Ry Rz (the task's Euler convention)."""
    def rx(t):
        return np.array([[1, 0, 0], [0, np.cos(t), -np.sin(t)], [0, np.sin(t), np.cos(t)]])

    def ry(t):
        return np.array([[np.cos(t), 0, np.sin(t)], [0, 1, 0], [-np.sin(t), 0, np.cos(t)]])

    def rz(t):
        return np.array([[np.cos(t), -np.sin(t), 0], [np.sin(t), np.cos(t), 0], [0, 0, 1]])

    return rx(theta) @ ry(phi) @ rz(psi)


@pytest.fixture(scope="module")
def paper():
    desc = rus6.paper_description()
    assert desc.task_offset is None  # the task pose is the platform's
    return desc


def _geometry(desc):
    m = np.array(desc.motor_matrices)
    return (m[:, :3, 3], m[:, :3, 0], m[:, :3, 1], m[:, :3, 2],
            np.array(desc.crank_length) * np.ones(6), np.array(desc.rod_length) * np.ones(6),
            np.array([leg.angle_offset for leg in desc.legs]),
            np.array([leg.branch for leg in desc.legs]))


def _offsets(desc, pose) -> np.ndarray:
    """(6, 3) e = anchor - motor origin (world) at a task pose."""
    o = _geometry(desc)[0]
    return pose[:3] + np.asarray(desc.anchors) @ _rotation(*pose[3:]).T - o


def _sides(desc, pose, motors):
    """(6,) each leg's elbow side sign(z . (e x c)) and |sin| of the angle between the crank
    and e's projection on the crank plane (how far the side is from undecided)."""
    o, x, y, z, length, _, off, _ = _geometry(desc)
    e = _offsets(desc, pose)
    a = np.asarray(motors) + off
    c = length[:, None] * (np.cos(a)[:, None] * x + np.sin(a)[:, None] * y)
    s = np.einsum("ki,ki->k", z, np.cross(e, c))
    e_plane = e - np.einsum("ki,ki->k", e, z)[:, None] * z
    return np.sign(s), np.abs(s) / (length * np.linalg.norm(e_plane, axis=1))


def _elbows(desc, pose):
    """(6, 2) both crank angles phi (before angle_offset) that put the crank tip at rod
    length from the anchor: A cos phi + B sin phi = C, phi = atan2(B, A) +- acos(C / rho)."""
    _, x, y, _, length, rod, _, _ = _geometry(desc)
    e = _offsets(desc, pose)
    a = 2 * length * np.einsum("ki,ki->k", e, x)
    b = 2 * length * np.einsum("ki,ki->k", e, y)
    c = np.einsum("ki,ki->k", e, e) + length**2 - rod**2
    half = np.arccos(np.clip(c / np.hypot(a, b), -1.0, 1.0))
    return np.stack([np.arctan2(b, a) + half, np.arctan2(b, a) - half], axis=1)


def _check_every_mode(desc, motors, modes):
    """on_branches of every mode found equals the sides computed here; returns them."""
    branch = _geometry(desc)[-1]
    expected = []
    for pose in modes.poses:
        sides, margin = _sides(desc, pose, motors)
        assert margin.min() > 1e-7, "a leg at its serial singularity: the side is undecided"
        expected.append(bool(np.all(sides == branch)))
    np.testing.assert_array_equal(modes.on_branches, expected)
    return np.array(expected)


def test_on_branches_is_every_legs_elbow_side_at_home(paper, rng):
    home = np.array(paper.reference_pose)
    motors = rus6.inverse_kinematics(paper, home).angles[0]
    modes = forward_kinematics_all(paper, motors, seed=int(rng.integers(2**31)), **SEARCH)
    expected = _check_every_mode(paper, motors, modes)
    assert expected.any() and not expected.all()  # modes on and off the branches
    k = int(np.argmin(np.abs(modes.poses - home).max(axis=1)))
    # Newton-polished poses: measured 2.5e-16 (the module's own test: 1e-12)
    within(np.abs(modes.poses[k] - home).max(), 1e-12, "home among the modes")
    assert expected[k]


def _planted(desc):
    """A pose on DIRECTION where leg 1's two elbows are GAP apart (bisection), and the
    motors with legs 2-6 on their branches and leg 1 on the other elbow."""
    home = np.array(desc.reference_pose)
    branch, off = _geometry(desc)[-1], _geometry(desc)[-2]

    def separation(s):  # of leg 1's two elbows, modulo 2 pi
        d = np.diff(_elbows(desc, home + s * DIRECTION)[0])[0] % (2 * np.pi)
        return min(d, 2 * np.pi - d)

    lo, hi = 0.9, 1.0  # separation(0.9) ~ 0.72 rad, 0 at full stretch just before s = 1
    assert separation(lo) > GAP > separation(hi)
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if separation(mid) > GAP else (lo, mid)
    pose = home + lo * DIRECTION
    phi = _elbows(desc, pose)
    pick = np.where(branch > 0, 0, 1)  # the branch's elbow: +acos for +1
    pick[0] = 1 - pick[0]  # leg 1 on the other one
    return pose, phi[np.arange(6), pick] - off, separation(lo)


def test_a_leg_slightly_off_its_branch_is_off(paper, rng):
    pose, motors, sep = _planted(paper)
    # the bisection ends at s's last bit (1.1e-16) times d sep / ds ~ 2.6e4 (sep^2 is linear
    # in s near full stretch, 0.72^2 at 0.1 from it): ~3e-12, plus acos's round-off near 1,
    # eps / 5e-5 ~ 2e-12; bound 1e-10 (x 20)
    within(abs(sep - GAP), 1e-10, "planted separation")
    sides, _ = _sides(paper, pose, motors)
    branch = _geometry(paper)[-1]
    np.testing.assert_array_equal(sides == branch, [False, True, True, True, True, True])
    modes = forward_kinematics_all(paper, motors, seed=int(rng.integers(2**31)), **SEARCH)
    expected = _check_every_mode(paper, motors, modes)
    k = int(np.argmin(np.abs(modes.poses - pose).max(axis=1)))
    # the FK solve is well conditioned here (the leg's serial singularity is not the 6-SS
    # platform's): Newton-polished, measured 6e-16; bound 1e-12 (as at home)
    within(np.abs(modes.poses[k] - pose).max(), 1e-12, "planted pose found")
    assert not expected[k] and not modes.on_branches[k]
