"""Workspace of a rotary Stewart platform: per-axis range endpoints against the closed-form
IK (admissible just inside, not just outside, for the reason reported), the closed-form
Jacobian against finite differences of the IK, slices against pointwise IK, volume
convergence, and the CLI hook's files."""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest

from hexarot import rus6, workspace
from hexarot.errors import InvalidInputError, UnreachablePoseError
from hexarot.geometry import euler_rate_matrix

#: bisection tolerance (m, rad) the ranges are found to
TOL = 1e-6
#: central-difference step on the IK (m, rad): truncation ~ h^2 |alpha'''| ~ 1e-12 x O(10),
#: round-off ~ 1e-16 / h = 1e-10; the Jacobian entries are O(1-10)
FD_STEP = 1e-6
#: the condition number is checked at range ends, some ~1e-5 from a serial singularity where
#: alpha ~ sqrt(distance): truncation ~ (h / distance)^2 needs h << 1e-5. At 1e-9 round-off
#: is ~1e-16 / 1e-9 = 1e-7 relative; measured agreement with the closed form 1e-7 (1e-6 step:
#: 5 % off on theta-, 1e-8: 5e-6)
FD_STEP_COND = 1e-9


@pytest.fixture(scope="module")
def paper_ranges(paper):
    return workspace.axis_ranges(paper)


@pytest.fixture(scope="module")
def limited():
    """The paper's layout with motor limits +-0.25 rad about each reference reading and
    0.35 rad ball cones: both kinds of limit must be reachable stops."""
    d = rus6.paper_description()
    ref = rus6.inverse_kinematics(d, np.array(d.reference_pose)).angles[0]
    legs = tuple(dataclasses.replace(leg, limits=(a - 0.25, a + 0.25), ball_cone=0.35)
                 for leg, a in zip(d.legs, ref, strict=True))
    return dataclasses.replace(d, legs=legs)


def fd_condition(desc, pose, length_scale=workspace.LENGTH_SCALE) -> float:
    """Condition number of motor rates -> [v; omega] (angular rows scaled) from central
    differences of the IK alone: dalpha/dpose, times the Euler-rate map's inverse, inverted."""
    a = np.zeros((6, 6))
    for k in range(6):
        dp = np.zeros(6)
        dp[k] = FD_STEP_COND
        a[:, k] = (rus6.inverse_kinematics(desc, pose + dp, check=False).angles[0]
                   - rus6.inverse_kinematics(desc, pose - dp, check=False).angles[0]
                   ) / (2 * FD_STEP_COND)
    dalpha_dtwist = a @ np.linalg.inv(np.block([[np.eye(3), np.zeros((3, 3))],
                                                [np.zeros((3, 3)), euler_rate_matrix(pose[3:])]]))
    jac = np.linalg.inv(dalpha_dtwist)
    jac[3:] *= length_scale
    return float(np.linalg.cond(jac))


def test_jacobian_matches_finite_differences(paper, rng):
    # d alpha / d pose = diag(J_q)^-1 J_x T(euler) from the closure; the FD error bound is
    # ~1e-9 on entries <= ~5 (FD_STEP comment); measured 3e-10, bound 1e-7 (margin 300)
    for _ in range(5):
        p = np.array(paper.reference_pose) + rng.uniform(-1, 1, 6) * [0.1, 0.1, 0.1, 0.2, 0.2, 0.2]
        jx, jq = workspace.jacobians(paper, p)
        t = np.eye(6)
        t[3:, 3:] = euler_rate_matrix(p[3:])
        model = (jx[0] / jq[0][:, None]) @ t
        fd = np.zeros((6, 6))
        for k in range(6):
            dp = np.zeros(6)
            dp[k] = FD_STEP
            fd[:, k] = (rus6.inverse_kinematics(paper, p + dp, check=False).angles[0]
                        - rus6.inverse_kinematics(paper, p - dp, check=False).angles[0]) / (
                2 * FD_STEP)
        assert np.abs(model - fd).max() < 1e-7


def _check_endpoint(desc, ranges, lim, max_condition):
    k = workspace.AXES.index(lim.axis)
    p0 = np.array(ranges.pose)
    inside, outside = p0.copy(), p0.copy()
    inside[k] = lim.value
    # bisection leaves hi - lo <= TOL: 2 TOL past the value is past hi
    outside[k] = lim.value + lim.direction * 2 * TOL
    ok = workspace.admissibility(desc, np.stack([inside, outside]), max_condition).ok
    assert ok[0] and not ok[1], lim
    sol = rus6.inverse_kinematics(desc, np.stack([inside, outside]), check=False)
    if lim.reason in ("reach", "motor_limit", "ball_cone"):
        rus6.inverse_kinematics(desc, inside)  # raises if any leg fails
        with pytest.raises(UnreachablePoseError) as info:
            rus6.inverse_kinematics(desc, outside)
        assert info.value.reason == lim.reason and info.value.leg == lim.leg, lim
    elif lim.reason == "condition":
        assert sol.reachable[0]
        if not sol.reachable[1]:
            # a serial singularity: the condition number blows up as a leg nears full reach,
            # so both cross within the 2 TOL step; the leg reported must be the one that
            # then leaves reach (the nearest to it, when several go at once)
            assert lim.leg is not None and sol.reach_ratio[1, lim.leg - 1] >= 1.0, lim
            assert lim.leg - 1 == np.argmax(sol.reach_ratio[1]), lim
            return
        ci, co = fd_condition(desc, inside), fd_condition(desc, outside)
        # the FD condition number is good to ~1e-7 relative (FD_STEP_COND); 1e-3 leaves a
        # margin of 1e4 yet fails if the module's Jacobian or scaling were off by 0.1 %
        assert ci < max_condition * (1 + 1e-3) and co > max_condition * (1 - 1e-3), (lim, ci, co)
        # and the module's own condition numbers there agree with the FD ones (same margin);
        # the value itself may sit well below max_condition: near a parallel singularity
        # the condition number grows ~1e3 per micrometre (measured on x-)
        cm = workspace.admissibility(desc, np.stack([inside, outside]), max_condition).condition
        assert np.allclose(cm, [ci, co], rtol=1e-3), (lim, cm, ci, co)
    else:
        assert lim.reason == "singularity", lim
        det = np.linalg.det(workspace.jacobians(desc, np.stack([inside, outside]))[0])
        assert np.sign(det[0]) != np.sign(det[1])


def test_paper_axis_ranges_endpoints(paper, paper_ranges):
    assert len(paper_ranges.limits) == 12
    for lim in paper_ranges.limits:
        assert lim.reason != "span" and lim.travel * lim.direction > 0, lim
        _check_endpoint(paper, paper_ranges, lim, 1e3)
    # the home pose is not at the centre of the workspace in z: going down 0.13 m a leg runs
    # out of reach (the crank and rod fold), as the table reads
    down = paper_ranges.limit("z", -1)
    assert down.reason == "reach" and 0.05 < -down.travel < 0.3
    text = paper_ranges.describe()
    assert all(a in text for a in workspace.AXES) and "reach leg" in text


def test_limits_and_cones_stop_axes(limited):
    ranges = workspace.axis_ranges(limited)
    reasons = {lim.reason for lim in ranges.limits}
    assert {"motor_limit", "ball_cone"} <= reasons, ranges.describe()
    for lim in ranges.limits:
        _check_endpoint(limited, ranges, lim, 1e3)


def test_slice_agrees_with_pointwise_ik(paper, rng):
    # reach / limits / cones only: exactly rus6.inverse_kinematics(check=True)'s verdict
    sl = workspace.constant_orientation_slice(paper, orientation=(0.05, -0.1, 0.2),
                                              grid=(41, 31), max_condition=None)
    assert sl.ok.shape == (31, 41) and 0.1 < sl.ok.mean() < 0.9
    for flat in rng.choice(sl.ok.size, 150, replace=False):
        iy, ix = np.unravel_index(flat, sl.ok.shape)
        pose = np.array([sl.x[ix], sl.y[iy], sl.z, 0.05, -0.1, 0.2])
        try:
            rus6.inverse_kinematics(paper, pose)
            ok = True
        except UnreachablePoseError:
            ok = False
        assert ok == sl.ok[iy, ix], pose
    # with conditioning: each admissible point's condition is below the threshold by FD too
    slc = workspace.constant_orientation_slice(paper, grid=(21, 21))
    for iy, ix in zip(*np.nonzero(slc.ok), strict=True):
        pose = np.array([slc.x[ix], slc.y[iy], slc.z, 0.0, 0.0, 0.0])
        assert abs(fd_condition(paper, pose) - slc.condition[iy, ix]) < 1e-3 * slc.condition[
            iy, ix]


def test_paper_slice_has_threefold_symmetry(paper):
    # the paper's legs come in three pairs 120 deg apart: the home-orientation slice is
    # invariant under a 120 deg turn about z (up to the grid: compare points, not cells)
    sl = workspace.constant_orientation_slice(paper, grid=(61, 61), max_condition=None)
    gx, gy = np.meshgrid(sl.x, sl.y)
    c, s = math.cos(2 * math.pi / 3), math.sin(2 * math.pi / 3)
    rot = np.column_stack([c * gx.ravel() - s * gy.ravel(), s * gx.ravel() + c * gy.ravel(),
                           np.full(gx.size, sl.z), np.zeros((gx.size, 3))])
    ok_rot = workspace.admissibility(paper, rot, None).ok.reshape(sl.ok.shape)
    inside_box = (np.abs(rot[:, 0]) <= sl.x[-1]) & (np.abs(rot[:, 1]) <= sl.y[-1])
    # a point and its image differ by the turn's round-off (~1e-16 m), which moves a reach
    # ratio, headroom or cone angle by ~1e-15: a point whose margin to a limit is below 1e-9
    # (6 orders above) may flip on another machine and is left out (measured: none of the
    # 3721; at most 1 % may be)
    on_grid = np.column_stack([gx.ravel(), gy.ravel(), np.full(gx.size, sl.z),
                               np.zeros((gx.size, 3))])
    cones = np.array([np.inf if leg.ball_cone is None else leg.ball_cone for leg in paper.legs])
    near = np.zeros(gx.size, bool)
    for poses in (on_grid, rot):
        sol = rus6.inverse_kinematics(paper, poses, check=False)
        near |= (np.abs(sol.reach_ratio - 1.0) < 1e-9).any(axis=1)
        near |= (np.abs(sol.headroom) < 1e-9).any(axis=1)
        near |= (np.abs(sol.cone_angle - cones) < 1e-9).any(axis=1)
    assert near.sum() <= 0.01 * gx.size
    keep = inside_box & ~near
    assert np.array_equal(ok_rot.ravel()[keep], sl.ok.ravel()[keep])


def test_volume_converges_within_its_error(paper):
    b = workspace.position_bounds(paper)
    b[2] = [0.3, 1.0]  # above the base: one body of poses
    coarse = workspace.workspace_volume(paper, bounds=b, n=16)
    fine = workspace.workspace_volume(paper, bounds=b, n=32)
    assert fine.error < coarse.error
    assert abs(coarse.volume - fine.volume) <= coarse.error + fine.error
    # the error scale is not vacuous: well below the volume at the finer grid
    assert fine.error < 0.3 * fine.volume
    # a box wholly inside the workspace counts whole, with no boundary
    home = np.array(paper.reference_pose[:3])
    inner = np.column_stack([home - 0.02, home + 0.02])
    v = workspace.workspace_volume(paper, bounds=inner, n=5)
    assert v.boundary_cells == 0 and v.volume == pytest.approx(0.04**3, rel=1e-12)


def test_volume_counts_cells_across_a_known_boundary(paper, paper_ranges):
    # a thin box straddling the z- range end at x = y = 0: over +-0.1 mm in x, y the
    # boundary z(x, y) moves by ~curvature x 1e-8 m, far inside a 1 mm cell, so exactly the
    # lower half of the 20 cells is out (below the end) and the upper half in
    zl = paper_ranges.limit("z", -1).value
    box = [[-1e-4, 1e-4], [-1e-4, 1e-4], [zl - 0.01, zl + 0.01]]
    v = workspace.workspace_volume(paper, bounds=box, n=(2, 2, 20), connected=False)
    assert v.cells == 2 * 2 * 10
    assert v.volume == pytest.approx(2e-4 * 2e-4 * 0.01, rel=1e-12)
    assert v.boundary_cells == 2 * 2 * 2


def test_bad_inputs(paper):
    with pytest.raises(InvalidInputError, match="not admissible"):
        workspace.axis_ranges(paper, pose=[0, 0, 2.0, 0, 0, 0])
    with pytest.raises(InvalidInputError, match="max_condition"):
        workspace.admissibility(paper, np.array(paper.reference_pose), max_condition=0.5)
    with pytest.raises(InvalidInputError, match="bounds"):
        workspace.workspace_volume(paper, bounds=[[0, 1], [0, 1]])
    with pytest.raises(InvalidInputError, match="axis"):
        workspace.axis_ranges(paper, step=(0.05, 0.05)).limit("w", 1)


def test_cli_writes_summary_and_figures(tmp_path, capsys):
    assert workspace.cli_workspace(None, tmp_path / "out", grid=41, n=12) == 0
    out = tmp_path / "out"
    summary = json.loads((out / "workspace.json").read_text())
    assert len(summary["axis_ranges"]["limits"]) == 12
    assert summary["volume"]["m3"] > 0 and summary["volume"]["error_m3"] > 0
    for name in ("axis_ranges.png", "slice.png"):
        assert (out / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "stopped by" in capsys.readouterr().out
