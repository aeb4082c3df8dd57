"""Orientation workspace at a point: the tilt-and-torsion convention against its geometric
definition, the max tilt per azimuth against axis_ranges (two formulations of the same
limit), its boundary admissible just inside and not just outside, the paper machine's 3-fold
symmetry, and the orientation box's invariant measure on a region of known measure."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from hexarot import rus6, workspace
from hexarot.errors import InvalidInputError
from hexarot.geometry import euler_to_rotation

#: bisection tolerance (rad) of the tilt and torsion limits
TOL = 1e-6
#: round-off of a product of three 3x3 rotations and of atan2 / arccos on them: ~10 eps
#: per entry; 1e-12 is a margin of ~500
ROUND = 1e-12


@pytest.fixture(scope="module")
def paper_ow(paper):
    # 72 azimuths (5 deg): 120 deg is 24 of them; no box (tested on its own below)
    return workspace.orientation_workspace(paper, azimuths=72, tolerance=TOL, box={"n": 0})


def rodrigues(axis: np.ndarray, angle: float) -> np.ndarray:
    """The turn by ``angle`` about the unit ``axis``, from its definition."""
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + math.sin(angle) * k + (1 - math.cos(angle)) * k @ k


def tilted_pose(position, azimuth: float, tilt: float, torsion: float = 0.0) -> np.ndarray:
    """A pose tilted towards ``azimuth`` by ``tilt`` after a ``torsion`` about the normal,
    built from the geometric definition and turned into pose angles independently of the
    module (the test's own Rx Ry Rz extraction; |phi| < pi/2 holds for the poses used)."""
    r = rodrigues(np.array([-math.sin(azimuth), math.cos(azimuth), 0.0]), tilt) @ rodrigues(
        np.array([0.0, 0.0, 1.0]), torsion)
    ang = np.array([math.atan2(-r[1, 2], r[2, 2]), math.asin(r[0, 2]),
                    math.atan2(-r[0, 1], r[0, 0])])
    assert np.abs(euler_to_rotation(ang) - r).max() < ROUND  # the extraction is valid here
    return np.concatenate([position, ang])


def test_tilt_torsion_convention(rng):
    # Bonev's angles: the tilt is the normal's angle from the base z axis, towards the
    # azimuth; the torsion a turn about the normal before it; the inverse recovers them
    for _ in range(20):
        az, tilt, tor = rng.uniform(-math.pi, math.pi), rng.uniform(0.01, 3.1), rng.uniform(
            -math.pi, math.pi)
        r = workspace.tilt_torsion_to_rotation(az, tilt, tor)
        ref = rodrigues(np.array([-math.sin(az), math.cos(az), 0.0]), tilt) @ rodrigues(
            np.array([0.0, 0.0, 1.0]), tor)
        assert np.abs(r - ref).max() < ROUND
        normal = [math.cos(az) * math.sin(tilt), math.sin(az) * math.sin(tilt), math.cos(tilt)]
        assert np.abs(r[:, 2] - normal).max() < ROUND
        back = workspace.rotation_to_tilt_torsion(r)
        d = (back - [az, tilt, tor] + math.pi) % (2 * math.pi) - math.pi
        # near tilt pi the azimuth is ill-conditioned as eps / sin(tilt): 1e-9 covers
        # sin(tilt) >= 0.04 (tilt <= 3.1) with a margin of ~100
        assert np.abs(d).max() < 1e-9, (az, tilt, tor, back)
    # zero tilt: a pure torsion, azimuth reported as 0
    assert workspace.rotation_to_tilt_torsion(workspace.tilt_torsion_to_rotation(
        0.7, 0.0, 0.3)) == pytest.approx([0.0, 0.0, 0.3], abs=ROUND)


def test_pose_angles_round_trip_everywhere(rng):
    # random rotations (uniform quaternions), and exactly at gimbal lock phi = +-pi/2
    q = rng.normal(size=(200, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    w, x, y, z = q.T
    r = np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y),
                  2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x),
                  2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
                 axis=-1).reshape(-1, 3, 3)
    lock = euler_to_rotation(np.array([[0.4, math.pi / 2, -0.2], [-1.0, -math.pi / 2, 0.5]]))
    rr = np.concatenate([r, lock])
    assert np.abs(euler_to_rotation(workspace.rotation_to_pose_angles(rr)) - rr).max() < ROUND


def test_max_tilt_agrees_with_axis_ranges(paper, paper_ow):
    # at the reference orientation (zero angles) a tilt towards azimuth 0 / 90 / 180 / 270
    # deg is Ry(+t) / Rx(-t) / Ry(-t) / Rx(+t), i.e. phi+ / theta- / phi- / theta+, and a
    # torsion at zero tilt is psi: the march over tilt-and-torsion rays and axis_ranges
    # over pose angles bracket the same boundary, each to TOL below it: within TOL
    ranges = workspace.axis_ranges(paper, tolerance=TOL)
    for i, (axis, d) in zip((0, 18, 36, 54), (("phi", 1), ("theta", -1), ("phi", -1),
                                               ("theta", 1)), strict=True):
        lim = ranges.limit(axis, d)
        assert abs(paper_ow.max_tilt[i] - abs(lim.travel)) <= TOL, (axis, d)
        assert paper_ow.tilt_reason[i] == lim.reason
    for lim in paper_ow.torsion_limits:
        ref = ranges.limit("psi", lim.direction)
        assert abs(lim.travel - ref.travel) <= TOL and lim.reason == ref.reason


def test_tilt_boundary_admissible_inside_not_outside(paper, paper_ow):
    # bisection leaves hi - lo <= TOL with lo = max_tilt admissible: 2 TOL past it is past
    # hi, inadmissible -- checked on poses built from the geometric definition
    x = np.array(paper.reference_pose[:3])
    inside = np.array([tilted_pose(x, a, t) for a, t in zip(paper_ow.azimuth, paper_ow.max_tilt,
                                                            strict=True)])
    outside = np.array([tilted_pose(x, a, t + 2 * TOL)
                        for a, t in zip(paper_ow.azimuth, paper_ow.max_tilt, strict=True)])
    adm_in = workspace.admissibility(paper, inside, 1e3)
    adm_out = workspace.admissibility(paper, outside, 1e3)
    assert adm_in.ok.all() and not adm_out.ok.any()
    # every ray here is stopped by conditioning (the paper's motors turn freely): the
    # condition number crosses 1e3 between the two, or the assembly mode changes
    for i, why in enumerate(paper_ow.tilt_reason):
        assert why in ("condition", "singularity")
        if why == "condition":
            assert adm_in.condition[i] < 1e3 <= adm_out.condition[i]
        else:
            assert np.sign(adm_in.det_jx[i]) != np.sign(adm_out.det_jx[i])
    # and the tilt does not stop at the first sample: the rays were really marched
    assert paper_ow.max_tilt.min() > 0.5


def test_paper_tilt_limits_have_threefold_symmetry(paper_ow):
    # three pairs of legs 120 deg apart: a turn of the whole machine by 120 deg about z maps
    # a tilt towards azimuth a onto one towards a + 120 deg at the same torsion; both
    # limits are found to TOL below the same boundary value (up to round-off): within TOL
    t = paper_ow.max_tilt
    assert np.abs(t - np.roll(t, -24)).max() <= TOL
    assert np.abs(t - np.roll(t, -48)).max() <= TOL
    # not vacuous: the limit does vary with the azimuth (by more than 10 deg)
    assert t.max() - t.min() > math.radians(10)


def test_box_measure_of_a_tilt_cap(monkeypatch):
    # a predicate with a known invariant measure: tilt < 60 deg (any azimuth, any torsion)
    # is a cap of the normal's sphere times the torsion circle: (1 - cos 60 deg) / 2 = 1/4
    # of all orientations. The grid value must lie within its own error scale of it, and
    # the plain angle-box fraction (no cos(phi) weight) must not (it is 0.19 here)
    cap = math.radians(60)

    def fake(desc, poses, max_condition=None, length_scale=None):
        tilt = np.arccos(np.clip(euler_to_rotation(poses[:, 3:])[:, 2, 2], -1, 1))
        return SimpleNamespace(ok=tilt < cap)

    # (orientation_box reads admissibility from its own module of the package)
    monkeypatch.setattr(workspace.orientation, "admissibility", fake)
    d = rus6.paper_description()
    box = workspace.orientation_box(d, n=(40, 40, 4), connected=False)
    assert abs(box.so3_fraction - 0.25) <= box.so3_error
    assert box.so3_error < 0.05  # the error scale is not vacuous
    assert abs(box.fraction - 0.25) > box.so3_error
    # a box of every pose angle that admits everything is the whole of SO(3), exactly
    monkeypatch.setattr(workspace.orientation, "admissibility",
                        lambda desc, p, *a, **k: SimpleNamespace(ok=np.ones(len(p), bool)))
    whole = workspace.orientation_box(d, n=(3, 7, 3))
    # the error estimate sums over the boundary cells, of which there are none: exactly 0
    assert whole.so3_fraction == pytest.approx(1.0, abs=ROUND) and whole.so3_error == 0.0


def test_orientation_box_on_the_paper(paper):
    box = workspace.orientation_box(paper, n=11)
    # the reference orientation's cell is admissible (it is the connected region's seed)
    assert box.ok[5, 5, 5] and 0 < box.fraction < 1 and 0 < box.so3_fraction < 1
    assert box.volume == pytest.approx(box.fraction * box.box_volume, rel=ROUND)
    assert box.to_dict()["n"] == [11, 11, 11]


def test_bad_inputs(paper):
    with pytest.raises(InvalidInputError, match="not admissible"):
        workspace.orientation_workspace(paper, position=[0, 0, 2.0])
    with pytest.raises(InvalidInputError, match="half_width"):
        workspace.orientation_box(paper, half_width=(1.0, 2.0, 1.0))
    with pytest.raises(InvalidInputError, match="azimuths"):
        workspace.orientation_workspace(paper, azimuths=0)
