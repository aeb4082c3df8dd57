"""Every real assembly mode: Dietmaier's 40-real-solution Stewart-Gough platform, planted
solutions of random platforms, and the 6-RUS (paper's machine, asymmetric layout)."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest
from conftest import within

from hexarot import leg_kinematics, rus6
from hexarot.assembly_modes import (
    MAX_SOLUTIONS,
    crank_tips,
    forward_kinematics_all,
    stewart_forward_all,
)
from hexarot.errors import InvalidInputError
from hexarot.geometry import DEFAULT_GEOMETRY, NOMINAL_POSE, euler_to_rotation

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "rus6"))
from _rus6 import asymmetric_description  # noqa: E402

# Dietmaier, "The Stewart-Gough platform of general geometry can have 40 real postures",
# Advances in Robot Kinematics: Analysis and Control (1998) 7-16: base points A_i, platform
# points B_i, leg lengths, as tabulated (6 decimals) in CuikSuite's example Dietmeier.world
# (www-iri.upc.es/people/porta/Soft/CuikSuite2-Doc) and in Drake's global inverse-kinematics
# test (the same digits). The paper reports 40 real postures; 40 is also the upper bound.
DIETMAIER_BASE = np.array([
    [0.0, 0.0, 0.0], [1.107915, 0.0, 0.0], [0.549094, 0.756063, 0.0],
    [0.735077, -0.223935, 0.525991], [0.514188, -0.526063, -0.368418],
    [0.590473, 0.094733, -0.205018]])
DIETMAIER_PLATFORM = np.array([
    [0.0, 0.0, 0.0], [0.542805, 0.0, 0.0], [0.956919, -0.528915, 0.0],
    [0.665885, -0.353482, 1.402538], [0.478359, 1.158742, 0.107672],
    [-0.137087, -0.235121, 0.353913]])
DIETMAIER_LENGTHS = np.array([1.0, 0.645275, 1.086284, 1.503439, 1.281933, 0.771071])

#: residual bound (length units): a solution is accepted at |f_i| = ||d_i|^2 - L_i^2| <
#: 1e-10 s^2 (s the machine's size, ~1.5 here, ~0.6 m for the paper's), i.e.
#: | |d_i| - L_i | < 1e-10 s^2 / (2 L_min) <~ 2e-10; measured after the Newton polish: 3e-16
#: (Dietmaier), 1e-16 m (paper). 1e-12 is the measured floor x 3000 and 200x below the
#: acceptance bound: it holds the final accuracy, whichever stage (LM or polish) reaches it.
RESIDUAL = 1e-12


def _lengths(rot, t, base, plat):
    """(K, 6) rod lengths of poses, computed here (not by the module)."""
    return np.linalg.norm(np.einsum("kij,nj->kni", rot, plat) + t[:, None] - base[None], axis=-1)


def _distinct(sol) -> float:
    """Smallest distance between two solutions (|dt| + |dR|_F), inf for fewer than two."""
    x = np.concatenate([sol.translations, sol.rotations.reshape(-1, 9)], axis=1)
    d = np.linalg.norm(x[:, None] - x[None], axis=-1) + np.diag(np.full(len(x), np.inf))
    return float(d.min()) if len(x) > 1 else np.inf


def test_dietmaier_has_40_real_postures(rng):
    # patience 16 rounds: the default 8 found 39 with 1 seed in 20 (benchmark); 16 found 40
    sol = stewart_forward_all(DIETMAIER_BASE, DIETMAIER_PLATFORM, DIETMAIER_LENGTHS,
                              seed=int(rng.integers(2**31)), patience=16)
    assert sol.count == 40 == MAX_SOLUTIONS
    r = sol.rotations
    # never re-orthonormalised: each of <= 154 accepted steps (150 LM, 4 Newton) multiplies
    # by a Rodrigues exp, adding <~ 5 eps of non-orthogonality: <= 1.7e-13 if all add up
    # (measured 3.1e-15, a random walk's sqrt(154) x 5 eps); bound 1e-12
    within(np.abs(np.swapaxes(r, 1, 2) @ r - np.eye(3)).max(), 1e-12, "orthonormal")
    within(np.abs(np.linalg.det(r) - 1.0).max(), 1e-12, "proper rotations")
    err = np.abs(_lengths(r, sol.translations, DIETMAIER_BASE, DIETMAIER_PLATFORM)
                 - DIETMAIER_LENGTHS).max()
    within(err, RESIDUAL, "Dietmaier residual")
    within(sol.residuals.max(), RESIDUAL, "reported residual")
    # 40 different postures: the closest two measured 0.34 apart (tolerance of sameness 1e-7)
    assert _distinct(sol) > 1e-3
    assert set(np.unique(sol.det_signs)) <= {-1.0, 1.0}
    assert sol.wall_time < 20.0


def _central_jacobian(f, x0, h: float = 1e-6) -> np.ndarray:
    """d f / d x at ``x0`` by central differences (truncation h^2 |f'''| / 6 ~ 1e-12
    relative: enough for a sign or a conditioning)."""
    return np.column_stack([(f(x0 + h * e) - f(x0 - h * e)) / (2 * h) for e in np.eye(6)])


def _numeric_jacobian(rot, t, base, plat) -> np.ndarray:
    """d|d_i| / d(t, w) by central differences, R -> exp([w]) R (the test's own Jacobian:
    same columns as J_x's twist, rows scaled by positive 1)."""
    from scipy.spatial.transform import Rotation

    def lengths(x):
        r = Rotation.from_rotvec(x[3:]).as_matrix() @ rot
        return _lengths(r[None], (t + x[:3])[None], base, plat)[0]

    return _central_jacobian(lengths, np.zeros(6))


def _numeric_det_sign(rot, t, base, plat) -> float:
    return float(np.sign(np.linalg.det(_numeric_jacobian(rot, t, base, plat))))


def _inverse_gain(j: np.ndarray) -> float:
    """||J^-1||_inf: the largest pose change per unit of rod-length error."""
    return float(np.abs(np.linalg.inv(j)).sum(axis=1).max())


#: A polished solution (four Newton steps from |f| < 1e-6: quadratic, so they end at
#: round-off) solves the rod lengths to a few ulp of the largest, <= 10 eps L_max; its pose
#: is that far through ||J^-1||_inf, times <= 4.2 for the gap's norm (|dt|_2 + |dR|_F <=
#: sqrt(3) |dt|_inf + sqrt(6) |w|_inf). The found pose's error is bounded by
#: POSE_ROUNDOFF eps L_max ||J^-1||_inf, 42 for the gap (measured <= 1.1 over 120 random
#: platforms, ||J^-1|| 6-2000, both numpy kernel sets) and 10 for a task pose's inf-norm
#: (measured <= 0.9 over 60 asymmetric 6-RUS poses, ||J^-1|| 90-5000). A fixed bound cannot
#: do: the error follows the conditioning, 6e-16 to 1.4e-13 here.
POSE_ROUNDOFF = {"gap": 42.0, "pose": 10.0}
EPS = float(np.finfo(float).eps)


def test_planted_pose_is_found(rng):
    # a random platform: 6 base points and anchors in a unit box, a random pose above it
    base = rng.uniform(-1.0, 1.0, (6, 3)) * [1.0, 1.0, 0.3]
    plat = rng.uniform(-0.6, 0.6, (6, 3)) * [1.0, 1.0, 0.3]
    from scipy.spatial.transform import Rotation

    rot = Rotation.from_rotvec(rng.uniform(-0.5, 0.5, 3)).as_matrix()
    t = np.array([0.0, 0.0, 1.0]) + rng.uniform(-0.2, 0.2, 3)
    lengths = _lengths(rot[None], t[None], base, plat)[0]
    sol = stewart_forward_all(base, plat, lengths, seed=int(rng.integers(2**31)),
                              starts=6000)
    assert 1 <= sol.count <= MAX_SOLUTIONS
    err = np.abs(_lengths(sol.rotations, sol.translations, base, plat) - lengths).max()
    within(err, RESIDUAL, "planted residual")
    gap = (np.linalg.norm(sol.translations - t, axis=1)
           + np.linalg.norm(sol.rotations - rot, axis=(1, 2)))
    k = int(np.argmin(gap))
    # round-off through the planted pose's conditioning (POSE_ROUNDOFF): 6e-16 to 1.4e-13 over
    # 120 platforms, where a fixed 1e-9 could not see a pose 1e-10 off
    j = _numeric_jacobian(rot, t, base, plat)
    within(gap[k], POSE_ROUNDOFF["gap"] * EPS * lengths.max() * _inverse_gain(j),
           "planted pose found")
    # signs (+-1), exact: det J_x is far from its round-off away from a singularity
    assert sol.det_signs[k] == np.sign(np.linalg.det(j))
    # every solution's sign agrees with the test's own Jacobian
    for n in range(sol.count):
        assert sol.det_signs[n] == _numeric_det_sign(sol.rotations[n], sol.translations[n],
                                                     base, plat)


def test_paper_home_pose_among_modes_with_nominal_sign():
    desc = rus6.paper_description()
    motors = rus6.inverse_kinematics(desc, desc.reference_pose).angles[0]
    # crank tips from the motors = the IK's (rus6's leg geometry): round-off of ~6 operations
    # on |tip| <= 0.6 m (ulp 1.1e-16; measured 1.1e-16); 1e-14 = 90 ulp
    ik_tips = rus6.inverse_kinematics(desc, desc.reference_pose).crank_tips[0]
    within(np.abs(crank_tips(desc, motors) - ik_tips).max(), 1e-14, "crank tips")
    modes = forward_kinematics_all(desc, motors, seed=3)
    gap = np.abs(modes.poses - NOMINAL_POSE).max(axis=1)
    k = int(np.argmin(gap))
    within(gap[k], 1e-12, "home among the modes")
    # the nominal mode by hexarot's own J_x (leg_kinematics, another code path)
    sol = leg_kinematics.solve_legs(DEFAULT_GEOMETRY, NOMINAL_POSE[None])
    nominal = np.sign(leg_kinematics.jx_determinant(DEFAULT_GEOMETRY, NOMINAL_POSE[None],
                                                    sol.alpha)[0])
    assert modes.det_signs[k] == nominal
    assert modes.on_branches[k]
    within(modes.closure.max(), RESIDUAL, "paper closure")
    within(modes.residuals.max(), RESIDUAL, "paper residual")
    # every mode is a different pose
    assert np.min(np.abs(modes.poses[:, None] - modes.poses[None]).max(-1)
                  + np.eye(modes.count)) > 1e-6


def test_asymmetric_layout_round_trip(rng):
    # task offset, per-leg lengths, mixed branches: FK-all of IK(pose) holds the pose
    desc = asymmetric_description()
    pose = np.array(desc.reference_pose) + rng.uniform(-1, 1, 6) * [0.03, 0.03, 0.03, 0.08,
                                                                   0.08, 0.08]
    motors = rus6.inverse_kinematics(desc, pose).angles[0]
    modes = forward_kinematics_all(desc, motors, seed=int(rng.integers(2**31)))
    k = int(np.argmin(np.abs(modes.poses - pose).max(axis=1)))
    # round-off through this pose's conditioning (POSE_ROUNDOFF; the motors' own round-off
    # moves the tips by ulps too): 8e-16 to 1.3e-13 over 60 poses, where a fixed 1e-10 could
    # not see a pose 1e-11 off
    rod = np.array(desc.rod_length)
    j = _central_jacobian(lambda x: _rods_of_task_pose(desc, motors, x), pose)
    within(np.abs(modes.poses[k] - pose).max(),
           POSE_ROUNDOFF["pose"] * EPS * rod.max() * _inverse_gain(j), "asym pose found")
    assert modes.on_branches[k]
    within(modes.closure.max(), RESIDUAL, "asym closure")
    # the closure check is independent of the solve: rebuild the anchors from the task pose
    for p, closure in zip(modes.poses, modes.closure, strict=True):
        err = np.abs(_rods_of_task_pose(desc, motors, p) - rod).max()
        within(err, RESIDUAL, "asym independent closure")
        # two round-offs of the same rod lengths (<= 1 m), each a few ulp: 1e-13 = 450 ulp
        assert abs(err - closure) < 1e-13


def _rods_of_task_pose(desc, motors, p) -> np.ndarray:
    """(6,) rod lengths |anchor - crank tip| with the task frame at pose ``p`` (the anchors
    rebuilt here from the task offset, not by the module)."""
    t = np.eye(4)
    t[:3, :3], t[:3, 3] = euler_to_rotation(p[3:]), p[:3]
    tp = t @ np.linalg.inv(desc.task_matrix)
    anchors = desc.anchors @ tp[:3, :3].T + tp[:3, 3]
    return np.linalg.norm(anchors - crank_tips(desc, motors), axis=1)


def test_results_are_sorted_and_frozen():
    desc = rus6.paper_description()
    motors = rus6.inverse_kinematics(desc, desc.reference_pose).angles[0]
    modes = forward_kinematics_all(desc, motors, starts=3000)
    keys = np.round(modes.poses, 9)
    assert all(tuple(a) <= tuple(b) for a, b in zip(keys[:-1], keys[1:], strict=True))
    with pytest.raises(ValueError):
        modes.poses[0, 0] = 1.0


@pytest.mark.parametrize("kwargs, word", [
    ({"base_points": np.zeros((5, 3))}, "base_points"),
    ({"platform_points": np.full((6, 3), np.nan)}, "platform_points"),
    ({"lengths": -np.ones(6)}, "lengths"),
    ({"starts": 0}, "starts"),
])
def test_bad_input(kwargs, word):
    args = {"base_points": DIETMAIER_BASE, "platform_points": DIETMAIER_PLATFORM,
            "lengths": DIETMAIER_LENGTHS} | kwargs
    with pytest.raises(InvalidInputError, match=word):
        stewart_forward_all(**args)


def test_bad_motors():
    with pytest.raises(InvalidInputError, match="motors"):
        forward_kinematics_all(rus6.paper_description(), [0.0] * 5)
