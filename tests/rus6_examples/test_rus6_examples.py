"""The two data-only rotary Stewart platforms of hexarot.rus6_examples and the paper's file:
each loads, its committed file is the generator's output, IK/FK round-trip, the per-axis
workspace is open both ways, and the task-space SMC tracks a small circle."""

from __future__ import annotations

import math

import numpy as np
import pytest
from _text_numbers import assert_same_text
from conftest import rus6_poses, within

from hexarot import rus6, rus6_examples, workspace
from hexarot.control.mechanism import TaskSlidingMode, TaskTrajectory
from hexarot.control.mechanism_loop import run_mechanism_loop
from hexarot.geometry import euler_to_rotation

NAMES = ("paper", "maker", "asymmetric")
#: half-width of the random pose box around the reference (m x3, rad x3): the maker's
#: travel is ~1/10 of the others' (x, y ~ +-37 mm, z -13/+16 mm, angles ~ +-18 deg)
SPAN = {"paper": (0.06, 0.06, 0.05, 0.12, 0.12, 0.12),
        "maker": (0.006, 0.006, 0.005, 0.06, 0.06, 0.06),
        "asymmetric": (0.06, 0.06, 0.05, 0.12, 0.12, 0.12)}
#: The core's FK/IK Newton stops at residual <= 1e-12 (m); the pose error is that times
#: the map's gain (parallel condition, < 1000 at these poses) over the leg scale (0.12 m
#: at the smallest): <= 1e-8. Measured <= 6.1e-11 (asymmetric; paper 4.7e-12,
#: maker 8.8e-12).
FK_TOL = 1e-8
#: closed form vs the core's Newton IK (motor angle): residual 1e-12 m times the serial
#: gain (< 100 here) over the crank (15 mm at the smallest): <= 7e-9; measured <= 2.3e-11
#: (maker; paper 2.9e-12, asymmetric 1.5e-12).
IK_TOL = 1e-8
#: largest |task error| after t = 1 s, plant = model, SMC defaults, 1 kHz ZOH, rk4, a
#: circle over 1.5 s (radius 5 mm on the maker, 2 cm on the others, pi rad/s in X-Y);
#: measured per coordinate (m x3, rad x3); what is left is the zero-order hold's. Margin 2x.
SMC_FLOOR = {"paper": (4.9e-7, 4.9e-7, 1.8e-8, 1.2e-6, 1.3e-6, 1.6e-7),
             "maker": (3.3e-7, 3.7e-7, 2.2e-8, 8.6e-7, 2.0e-6, 8.2e-8),
             "asymmetric": (4.5e-7, 2.4e-7, 1.2e-7, 6.3e-6, 1.7e-6, 6.1e-7)}
RADIUS = {"paper": 0.02, "maker": 0.005, "asymmetric": 0.02}


def _file(name):
    return rus6.paper_path() if name == "paper" else rus6_examples.example_path(name)


@pytest.fixture(scope="module")
def machines():
    return {name: (rus6.read(_file(name)), rus6.load(_file(name))) for name in NAMES}


@pytest.mark.parametrize("name", rus6_examples.EXAMPLE_NAMES)
def test_committed_files_are_the_generators_output(name, tmp_path):
    """The text exactly, the numbers to another machine's round-off (tests/_text_numbers.py:
    rtol 1e-12 + atol 1e-13, derived there), not the same bytes: between numpy's AVX-512 and
    baseline kernels (NPY_DISABLE_CPU_FEATURES="X86_V4 X86_V3 AVX512_ICL") 23 numbers of
    asymmetric.rus6.json differ, by <= 2.2e-16 (11 ulp of a small one), which failed the
    byte comparison; the maker's come out the same."""
    written = {p.name: p for p in rus6_examples.write_examples(tmp_path)}
    assert sorted(written) == sorted(f"{n}.rus6.json" for n in rus6_examples.EXAMPLE_NAMES)
    assert_same_text(_file(name).read_text(), written[f"{name}.rus6.json"].read_text(),
                     f"{name}.rus6.json")
    # the committed file reads as the generator's description: rus6.dumps writes floats by
    # repr, so the file read back and dumped is its own text to the bit
    assert_same_text(rus6.dumps(rus6.read(_file(name))),
                     rus6.dumps(rus6_examples.descriptions()[name]), f"{name} description")


def test_maker_is_the_cited_geometry():
    """Against the source's own model (StewartPlatform.cpp): the arm tip is
    ``B + L (cos a cos b, cos a sin b, sin a)`` and the servo angle a in [-80, 80] deg puts it
    at rod length from the platform anchor; solved here independently by bisection (as the
    source does, to 1e-13 rad instead of its 0.01 mm). Anchors on their radii, pairs 67 and
    12 deg apart, the home pose with every arm near horizontal (measured -1.50 deg)."""
    desc = rus6_examples.maker_description()
    m = rus6_examples.MAKER
    base = desc.motor_matrices[:, :3, 3]
    top = desc.anchors
    # r (cos b, sin b) and its norm: ~6 roundings of ~0.07 m (ulp 1.4e-17; measured 0);
    # 1e-15 = 70 ulp
    within(np.abs(np.linalg.norm(base, axis=1) - 0.0675).max(), 1e-15, "base radius")
    within(np.abs(np.linalg.norm(top, axis=1) - 0.0455).max(), 1e-15, "top radius")
    # pairs: servos of legs 1-2, 3-4, 5-6; platform anchors of legs 2-3, 4-5, 6-1
    for pts, sep, pairs in ((base, 67.0, ((0, 1), (2, 3), (4, 5))),
                            (top, 12.0, ((1, 2), (3, 4), (5, 0)))):
        ang = np.degrees(np.arctan2(pts[:, 1], pts[:, 0]))
        for i, j in pairs:
            d = (ang[i] - ang[j] + 180) % 360 - 180
            within(abs(abs(d) - sep), 1e-12, f"pair separation {sep}")
    rng = np.random.default_rng(11)
    poses = rus6_poses(rng, desc, 20, SPAN["maker"])
    poses = np.vstack([desc.reference_pose, poses])
    got = rus6.inverse_kinematics(desc, poses).angles
    beta = np.radians(m["beta_deg"])
    lim = math.radians(m["limit_deg"])
    for p, a_got in zip(poses, got, strict=True):
        anchors = p[:3] + top @ euler_to_rotation(p[3:]).T
        for k in range(6):
            def excess(a, k=k, anchors=anchors):
                tip = base[k] + m["crank"] * np.array([math.cos(a) * math.cos(beta[k]),
                                                       math.cos(a) * math.sin(beta[k]),
                                                       math.sin(a)])
                return np.linalg.norm(anchors[k] - tip) - m["rod"]
            lo, hi = -lim, lim  # the distance falls as the arm rises (source's bisection)
            assert excess(lo) > 0 > excess(hi)
            while hi - lo > 1e-13:
                mid = 0.5 * (lo + hi)
                lo, hi = (mid, hi) if excess(mid) > 0 else (lo, mid)
            within(abs(a_got[k] - 0.5 * (lo + hi)), 1e-12, "maker vs source model")
    home = got[0]
    within(np.ptp(home), 1e-12, "home angles equal (three-fold symmetry)")
    assert abs(home[0]) < math.radians(5.0)


@pytest.mark.parametrize("name", NAMES)
def test_ik_fk_round_trip(machines, name, rng):
    desc, mech = machines[name]
    poses = rus6_poses(rng, desc, 10, SPAN[name], mech=mech)
    closed = rus6.inverse_kinematics(desc, poses).angles
    for p, a in zip(poses, closed, strict=True):
        motors = mech.inverse_kinematics(p)
        within(np.abs(motors - a).max(), IK_TOL, f"{name} closed form vs core IK")
        within(np.abs(mech.forward_kinematics(motors) - p).max(), FK_TOL, f"{name} FK(IK)")


@pytest.mark.parametrize("name", NAMES)
def test_axis_ranges_are_open_both_ways(machines, name):
    desc, _ = machines[name]
    ranges = workspace.axis_ranges(desc)
    assert len(ranges.limits) == 12
    for lim in ranges.limits:
        assert lim.direction * lim.travel > 0, (name, lim)
    if name == "maker":
        # the layout is mirror-symmetric about the base's x-z plane (y -> -y, legs paired
        # 1-2, 3-6, 4-5): y, roll (about x) and yaw go equally far both ways, to twice the
        # bisection tolerance; measured 38.05 mm, 19.72 deg, 47.34 deg
        for axis in ("y", "theta", "psi"):
            minus, plus = ranges.limit(axis, -1), ranges.limit(axis, 1)
            within(abs(plus.travel + minus.travel), 2 * ranges.tolerance, f"maker {axis}")


@pytest.mark.parametrize("name", NAMES)
def test_smc_tracks_a_small_circle(machines, name):
    desc, mech = machines[name]
    home = np.array(desc.reference_pose)
    r = RADIUS[name]
    traj = TaskTrajectory.circle(home - [r, 0, 0, 0, 0, 0], r, np.pi)
    q0 = mech.inverse_kinematics(traj(0.0)[0], return_configuration=True)[1]
    run = run_mechanism_loop(mech, TaskSlidingMode(mech), 1.5, trajectory=traj, q0=q0,
                             integrator="rk4")
    assert run.ok, run.status
    assert np.ptp(run.task_desired[:, 0]) > 1.9 * r  # a real path: the circle's diameter
    err = run.max_error(1.0)
    for k, label in enumerate(run.task_names):
        within(err[k], 2 * SMC_FLOOR[name][k], f"smc {name} {label}")
    assert np.nanmax(run.closure_residual) < 1e-10  # the plant's loops held
