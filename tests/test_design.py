"""The design study: the scoring functions and the default geometry's figures."""

from __future__ import annotations

from pathlib import Path

import coal
import numpy as np
import pytest

import hexarot
from hexarot.design import (
    DesignLimits,
    score_geometry,
    segment_distances,
    socket_axes,
    study_paths,
)
from hexarot.leg_kinematics import solve_legs


@pytest.fixture(scope="module")
def report():
    return score_geometry(hexarot.DEFAULT_GEOMETRY)


def test_studies_reachable_well_conditioned_and_without_singularity(report):
    lim = DesignLimits()
    for name in ("circle", "rotation", "step"):
        p = report[name]
        assert p.reachable, name
        assert p.max_reach_ratio < lim.max_reach_ratio, name
        assert p.max_condition < lim.max_condition, name
        assert p.det_sign_changes == 0, name


def test_step_keeps_its_margin_when_the_platform_sags(report):
    sagged = [p for p in report.paths if p.name.startswith("step (sag")]
    assert sagged and all(p.reachable and p.max_reach_ratio < 0.95 for p in sagged)


def test_links_do_not_collide_on_the_studies(report):
    for name in ("circle", "rotation", "step"):
        assert report[name].min_clearance > 2 * hexarot.DEFAULT_GEOMETRY.link_radius


def test_segment_distance_matches_coal_capsules(rng):
    """Closest distance of two segments = distance of two thin capsules + both radii."""
    radius = 1e-3
    for _ in range(50):
        p0, p1, q0, q1 = rng.normal(size=(4, 3))
        ours = segment_distances(p0, p1, q0, q1)

        def capsule(a, b):
            axis = b - a
            length = np.linalg.norm(axis)
            z = axis / length
            x = np.cross(z, [1.0, 0, 0] if abs(z[0]) < 0.9 else [0, 1.0, 0])
            x /= np.linalg.norm(x)
            rot = np.column_stack([x, np.cross(z, x), z])
            return coal.Capsule(radius, length), coal.Transform3s(rot, 0.5 * (a + b))

        g1, t1 = capsule(p0, p1)
        g2, t2 = capsule(q0, q1)
        res = coal.DistanceResult()
        coal.distance(g1, t1, g2, t2, coal.DistanceRequest(), res)
        if res.min_distance > 0:
            assert ours == pytest.approx(res.min_distance + 2 * radius, abs=1e-6)


def test_reach_ratio_is_one_at_the_reach_limit():
    g = hexarot.DEFAULT_GEOMETRY
    lo, hi = 0.55, 1.6
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if solve_legs(g, [0, 0, mid, 0, 0, 0]).reachable[0] else (lo, mid)
    assert solve_legs(g, [0, 0, lo, 0, 0, 0]).reach_ratio.max() == pytest.approx(1.0, abs=1e-9)


def test_a_path_through_a_parallel_singularity_is_flagged():
    """Rotating about Z far enough folds the legs through a parallel singularity."""
    g = hexarot.DEFAULT_GEOMETRY
    for amplitude in np.linspace(0.5, 3.0, 26):
        poses = np.zeros((801, 6))
        poses[:, 2] = 0.55
        poses[:, 5] = np.linspace(0, amplitude, 801)
        sol = solve_legs(g, poses)
        if not sol.reachable.all():
            break
        rep = score_geometry(g, {"twist": poses[sol.reachable]})
        if rep["twist"].det_sign_changes:
            assert rep["twist"].max_condition > 1e3
            return
    pytest.fail("no parallel singularity found in a pure twist about Z before losing reach")


def test_socket_axes_centre_the_ball_cone():
    """The mean-direction sockets need a smaller cone than sockets at the home direction."""
    from hexarot.design import _score_path

    g = hexarot.DEFAULT_GEOMETRY
    axes = socket_axes(g)
    np.testing.assert_allclose(np.linalg.norm(axes, axis=1), 1.0)
    allp = np.vstack(list(study_paths(121, sag=0).values()))
    centred = _score_path(g, "all", allp, DesignLimits(), axes).max_spherical_angle
    home = socket_axes(g, hexarot.NOMINAL_POSE[None])
    at_home = _score_path(g, "all", allp, DesignLimits(), home).max_spherical_angle
    assert centred < at_home


def test_design_doc_table_is_the_codes(report):
    doc = (Path(__file__).resolve().parent.parent / "docs" / "design.md").read_text()
    a = doc.index("<!-- design-table:start -->") + len("<!-- design-table:start -->")
    b = doc.index("<!-- design-table:end -->")
    assert doc[a:b].strip() == report.table(), "docs/design.md is stale: paste `hexarot design`"
