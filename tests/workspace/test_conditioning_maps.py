"""Conditioning maps and the parallel-singularity surface: the traced det J_x = 0 points are
singular (the Jacobian's null twist moves the platform with the motors locked, by
differences of the IK alone), path_conditioning locates a crossing where the map does and
its distance is first order, the paper's studies against the surface (and the closed-loop
60 kg step, which crosses it), and the CLI's new figures and keys."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from hexarot import rus6, workspace
from hexarot.geometry import euler_to_rotation, rotation_to_euler

L = workspace.LENGTH_SCALE
#: central-difference step (m) on the IK: truncation ~ eps^2 |alpha'''| ~ 1e-10 x O(10),
#: round-off ~ 1e-16 / eps = 1e-11 (rad per m)
EPS = 1e-5


@pytest.fixture(scope="module")
def low(paper):
    # the circle's lowest plane, z = 0.35 m: the surface cuts it in long curves (measured:
    # ~140 traced points on a 61 x 61 grid)
    return workspace.xy_conditioning_map(paper, 0.35, grid=(61, 61))


def turned(pose: np.ndarray, twist: np.ndarray, eps: float) -> np.ndarray:
    """The pose moved by ``eps`` along the twist ``[v; omega]`` (world frame, about the task
    origin), through rotation matrices (the module's Jacobians are not used)."""
    w = twist[3:] * eps
    k = np.array([[0, -w[2], w[1]], [w[2], 0, -w[0]], [-w[1], w[0], 0]])
    th = np.linalg.norm(w)
    rot = np.eye(3) + (np.sin(th) / th * k + (1 - np.cos(th)) / th**2 * k @ k if th else 0)
    return np.concatenate([pose[:3] + twist[:3] * eps,
                           rotation_to_euler(rot @ euler_to_rotation(pose[3:]))])


def motor_rate(desc, pose, twist) -> np.ndarray:
    """d alpha / d eps along a unit twist, central differences of the IK."""
    a = rus6.inverse_kinematics(desc, turned(pose, twist, EPS), check=False).angles[0]
    b = rus6.inverse_kinematics(desc, turned(pose, twist, -EPS), check=False).angles[0]
    return (a - b) / (2 * EPS)


def rod_lines(desc, poses) -> np.ndarray:
    """The six rod lines [n, r x n / L] from the IK's anchors and crank tips (the test's
    own construction of J_x), rows normalised."""
    sol = rus6.inverse_kinematics(desc, poses, check=False)
    n = sol.anchors - sol.crank_tips
    r = sol.anchors - poses[:, None, :3]
    j = np.concatenate([n, np.cross(r, n) / L], axis=-1)
    return j / np.linalg.norm(j, axis=-1, keepdims=True)


def det_jx(desc, pose) -> float:
    """det of the test's own rod lines [n, r x n] (not normalised): det J_x."""
    sol = rus6.inverse_kinematics(desc, pose, check=False)
    n = sol.anchors[0] - sol.crank_tips[0]
    return float(np.linalg.det(np.concatenate([n, np.cross(sol.anchors[0] - pose[:3], n)],
                                              axis=-1)))


def test_traced_points_are_parallel_singularities(paper, low, rng):
    assert low.singular.shape[0] > 50
    poses = low.poses(low.singular[:, 0], low.singular[:, 1])
    assert rus6.inverse_kinematics(paper, poses, check=False).reachable.all()
    # the points are bisected to 2^-45 of a 28 mm edge (1e-15 m): the smallest singular
    # value of the normalised rod lines is then at its round-off, ~10 eps (measured 1e-15);
    # 1e-12 leaves a margin of 1000, and a point one grid step off sits at ~1e-2
    sv = np.linalg.svd(rod_lines(paper, poses), compute_uv=False)
    assert (sv[:, -1] / sv[:, 0]).max() < 1e-12
    # det J_x changes sign across each point: 1e-7 m either way along s or t
    h = 1e-7
    for s, t in low.singular[rng.choice(low.singular.shape[0], 20, replace=False)]:
        flips = []
        for ds, dt in ((h, 0), (0, h)):
            jx = workspace.jacobians(paper, low.poses([s - ds, s + ds], [t - dt, t + dt]))[0]
            flips.append(np.sign(np.linalg.det(jx[0])) != np.sign(np.linalg.det(jx[1])))
        assert any(flips), (s, t)
    # the physical meaning: the null twist moves the platform with every motor still, to
    # first order -- by differences of the IK alone. Truncation and round-off of the
    # differences are ~1e-9 rad/m (EPS); bound 1e-7. A random twist turns the motors at
    # O(1) rad/m (measured >= 0.1): bound 1e-2
    for k in rng.choice(low.singular.shape[0], 10, replace=False):
        p = poses[k]
        j = workspace.jacobians(paper, p)[0][0]
        j[:, 3:] /= L
        null = np.linalg.svd(j)[2][-1]
        twist = np.concatenate([null[:3], null[3:] / L])
        twist /= np.linalg.norm(twist)
        assert np.abs(motor_rate(paper, p, twist)).max() < 1e-7
        other = rng.normal(size=6)
        assert np.abs(motor_rate(paper, p, other / np.linalg.norm(other))).max() > 1e-2


def test_path_crossing_and_distance(paper, low):
    # a short straight path through a traced point, along the grid direction across which
    # det J_x flips there: one crossing, at that point
    s, t = low.singular[0]
    p = low.poses([s], [t])[0]
    jx = workspace.jacobians(paper, low.poses([s - 1e-7, s + 1e-7], [t, t]))[0]
    e = np.eye(6)[0] if np.sign(np.linalg.det(jx[0])) != np.sign(np.linalg.det(jx[1])) \
        else np.eye(6)[1]
    off = np.linspace(-1e-4, 1e-4, 20)  # even count: no sample on the point itself
    pc = workspace.path_conditioning(paper, p + off[:, None] * e, off, "offset (m)")
    assert len(pc.crossings) == 1
    # both bisections bracket the same unique zero on the segment, to 2^-45 of their
    # intervals (<= 3e-17 m here and 1e-15 m on the map): they agree to round-off; 1e-12 m
    assert abs(pc.crossings[0].parameter) < 1e-12
    assert np.abs(np.array(pc.crossings[0].pose) - p).max() < 1e-12
    # the first-order distance |det| / |grad det| is at most the distance along any line
    # to the surface (here |offset|), up to second order: |offset| x curvature x |offset|
    # ~ 1e-4 / 1e-2 m = 1 %; and it is linear in the offset (a first-order estimate): the
    # ratio distance / |offset| is the same at 1e-5 m and 1e-4 m, to the same 1 %
    assert np.all(pc.distance <= 1.01 * np.abs(off))
    ratio = pc.distance / np.abs(off)
    assert ratio.min() > 0.01 and np.ptp(ratio) < 0.01 * ratio.max()
    assert np.isfinite(pc.condition).all()
    # the distance again, from the test's own J_x and gradient over unit twists (rotations
    # by Rodrigues, 1 m of metric = 1 / L rad): central differences with h = 1e-6 are good
    # to ~1e-10 relative; rtol 1e-6. Then stepping that distance along the gradient lands
    # on the surface to second order: |det| falls to ~d x curvature of its start (measured
    # 2e-4 at 0.1 mm, 2e-3 at 1 mm); bound 1e-2
    h = 1e-6
    basis = np.diag([1, 1, 1, 1 / L, 1 / L, 1 / L])
    for i in (0, 4, 15, 19):
        q = p + off[i] * e
        g = np.array([(det_jx(paper, turned(q, tw, h)) - det_jx(paper, turned(q, tw, -h)))
                      / (2 * h) for tw in basis])
        f = det_jx(paper, q)
        dist = abs(f) / np.linalg.norm(g)
        assert pc.distance[i] == pytest.approx(dist, rel=1e-6), i
        ghat = g / np.linalg.norm(g)
        land = turned(q, np.concatenate([ghat[:3], ghat[3:] / L]), -np.sign(f) * dist)
        assert abs(det_jx(paper, land)) < 1e-2 * abs(f), i
    d = pc.to_dict()
    assert d["crossings"][0]["index"] == 9 and d["closest_approach"]["index"] in (9, 10)


def test_paper_studies_against_the_singularity_surface(paper):
    studies = workspace.study_conditioning(paper)
    assert set(studies) == {"circle", "rotation", "step", "step (sag 35 mm)"}
    for name, pc in studies.items():
        # the straight-line studies stay in the reference assembly mode, in reach and
        # conditioned (as the design study found: condition <= ~19)
        assert pc.reachable.all() and not pc.crossings, name
        assert np.all(np.sign(pc.det_jx) == pc.reference_sign), name
        assert pc.condition.max() < 25 and pc.distance.min() > 0.01, name
    # the step and its sagged copy lie in the step plane's map, at t = 0 and -35 mm
    from hexarot.trajectories import STEP_START, STEP_TARGET

    m = workspace.path_plane_map(paper, STEP_START, STEP_TARGET, grid=(5, 5))
    from hexarot.design import study_paths

    paths = study_paths(11, 0.035)
    for name, z in (("step", 0.0), ("step (sag 35 mm)", -0.035)):
        s, t, off = m.project(paths[name])
        assert np.abs(off).max() < 1e-12 and np.abs(t - z).max() < 1e-12
        assert np.abs(s - np.linspace(0, 1, 11)).max() < 1e-12


def test_closed_loop_60kg_step_crosses_where_the_simulation_stops(paper):
    # two formulations of one event: the closed loop stops when det B_bar (Pinocchio's
    # task-space dynamics) changes sign; path_conditioning (closed-form J_x) must find
    # det J_x changing sign between the same two samples of the simulated path
    from hexarot.robot import load
    from hexarot.studies import run_scenario

    res = run_scenario("step", plant=load(platform_mass=60.0), duration=0.7)
    assert res.cause == "singularity" and res.failure_time is not None
    pc = workspace.path_conditioning(paper, res.pose, res.t, "time (s)")
    assert len(pc.crossings) == 1
    c = pc.crossings[0]
    assert res.t[c.index] < c.parameter <= res.failure_time <= res.t[c.index + 1] + 1e-12


def test_cli_writes_orientation_and_conditioning(tmp_path):
    assert workspace.cli_workspace(None, tmp_path, grid=21, n=8, map_grid=21) == 0
    summary = json.loads((tmp_path / "workspace.json").read_text())
    ow = summary["orientation_workspace"]
    assert len(ow["tilt"]) == 72 and ow["box"]["so3_fraction"] > 0
    assert len(summary["conditioning_maps"]) == 5
    assert set(summary["study_conditioning"]) == {"circle", "rotation", "step",
                                                  "step (sag 35 mm)"}
    for name in ("orientation_workspace.png", "conditioning_xy.png", "conditioning_paths.png",
                 "path_conditioning.png"):
        assert (tmp_path / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # strict JSON: no Infinity or NaN anywhere
    text = (tmp_path / "workspace.json").read_text()
    assert "Infinity" not in text and "NaN" not in text
    assert math.isfinite(ow["min_max_tilt"]["tilt"])
