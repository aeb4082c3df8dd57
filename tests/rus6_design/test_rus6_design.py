"""The design study of any rotary Stewart platform (hexarot.rus6_design): scores checked
against independent formulations, the searches, symmetry of the symmetric layouts, and
paths out of reach named by leg and reason."""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest

import hexarot
from hexarot import design, rus6, rus6_design, rus6_examples
from hexarot.cli import main
from hexarot.errors import InvalidInputError
from hexarot.geometry import euler_to_rotation, rotation_to_euler
from hexarot.leg_kinematics import twist_to_pose_rate
from hexarot.trajectories import Circle, Rotation

#: The paper's machine through both formulations: the same closed forms evaluated in other
#: bases (rus6's motor frames, design's crank basis), so they differ by round-off: a few ulp
#: (1e-16 relative) on quantities of order 1, amplified by at most acos' 1/sin at the angles
#: the studies reach (elbows 41-156 deg, cones 60-75 deg: 1/sin <= 2.5) and, for the
#: condition number, by the condition itself (<= 600 on the twist path) -- relative 1e-13 at
#: most. Measured <= 3.8e-14 (relative, on the condition) and <= 9e-16 (absolute, elsewhere).
#: 1e-12 leaves a factor >= 10 above the derived bound.
FORMULATION_TOL = 1e-12
#: Readings of legs a 3-fold turn or a mirror maps onto each other: the same closed form in
#: turned frames, so equal to round-off (1e-16) times acos' 1/sqrt(1 - ratio^2) <= 2.3 at
#: reach ratio < 0.9 (the poses drawn); the offsets of the two leg orbits agree to round-off.
#: The issue's IK figure, 1e-12 rad, bounds it with margin.
SYMMETRY_TOL = 1e-12
#: Central differences of the closed-form IK with step h = 1e-6: truncation h^2 x the third
#: derivative ~ 1e-12, round-off an ulp of a reading (<= pi: 4.4e-16) / h = 4.4e-10 on
#: entries of order 1 (rad/m, rad/rad); the condition number's relative change is at most
#: 2 x condition (< 100: the poses kept) x that: 9e-8. Measured <= 1.9e-8 over 92 seeds.
FD_TOL = 1e-7
#: The core's Newton stops at a closure residual of 1e-12 m; joint angles then carry that
#: over the ~0.3 m links amplified by the parallel condition (<= 100 at these poses): 3e-10;
#: FK poses likewise (hexarot's rus6 tests: FK_TOL 2e-9). Measured <= 1.9e-13.
CORE_TOL = 2e-9


@pytest.fixture(scope="module")
def asym():
    return rus6_examples.asymmetric_description()


def _near_reference(rng, desc, n, span=(0.05, 0.05, 0.05, 0.2, 0.2, 0.2), ratio=0.9):
    """``n`` poses about the reference with every leg's reach ratio below ``ratio``."""
    out = []
    while len(out) < n:
        p = np.array(desc.reference_pose) + rng.uniform(-1, 1, 6) * np.array(span)
        sol = rus6.inverse_kinematics(desc, p, check=False)
        if sol.reach_ratio.max() < ratio and sol.headroom.min() > 0.0:
            out.append(p)
    return np.array(out)


# ---- two formulations: the paper's machine via rus6 and via hexarot.design --------------------
def test_paper_via_rus6_matches_the_design_study(paper):
    """Same paths, same socket axes: every criterion both modules have agrees to round-off,
    including a path through a parallel singularity (a pure twist about Z, 2.2 rad, the
    first amplitude of hexarot.design's test that crosses one)."""
    g = hexarot.DEFAULT_GEOMETRY
    twist = np.zeros((201, 6))
    twist[:, 2], twist[:, 5] = 0.55, np.linspace(0.0, 2.2, 201)
    paths = {**design.study_paths(201), "twist": twist}
    ours = rus6_design.score_description(paper, paths, socket=design.socket_axes(g))
    theirs = design.score_geometry(g, paths)
    assert theirs["twist"].det_sign_changes == 1  # the comparison below is not of zeros only
    for a, b in zip(ours.paths, theirs.paths, strict=True):
        assert a.name == b.name and a.reachable and b.reachable
        assert a.det_sign_changes == b.det_sign_changes, a.name
        assert a.max_condition == pytest.approx(b.max_condition, rel=FORMULATION_TOL)
        for f in ("max_reach_ratio", "max_universal_angle", "min_elbow_angle",
                  "max_elbow_angle", "max_spherical_angle", "min_clearance"):
            assert getattr(a, f) == pytest.approx(getattr(b, f), abs=FORMULATION_TOL), (a.name, f)
        for f in ("max_reach_ratio_per_leg", "alpha_range", "beta_range"):
            np.testing.assert_allclose(getattr(a, f), getattr(b, f), rtol=0,
                                       atol=FORMULATION_TOL, err_msg=f"{a.name} {f}")
    # crossing the singularity leaves the reference's assembly mode: both kinds of flag
    assert ours["twist"].off_reference_mode > 0
    assert any("other sign than at the reference" in v for v in ours.violations)


def test_paper_file_on_the_studies_prints_the_design_table(paper):
    """By default both take the sockets over the same poses: the shared columns of the
    tables are the same text (so `hexarot design robot_description/rus6/paper.rus6.json`
    reproduces `hexarot design`)."""
    ours = rus6_design.score_description(paper).table().splitlines()
    theirs = design.score_geometry(hexarot.DEFAULT_GEOMETRY).table().splitlines()
    for a, b in zip(ours, theirs, strict=True):
        cells = a.strip("|").split("|")
        assert "|".join([cells[0], *cells[2:-2]]).strip() == b.strip("|").strip()


# ---- the scores against independent mathematics ------------------------------------------------
def _fd_condition(desc, pose, length_scale, h=1e-6):
    """Condition number of motor rates -> task twist from central differences of the
    closed-form IK: d(theta)/d(pose) T^-1 with T the twist -> pose-rate map, inverted."""
    d = np.zeros((6, 6))
    for k in range(6):
        e = np.zeros(6)
        e[k] = h
        hi = rus6.inverse_kinematics(desc, pose + e, check=False).angles[0]
        lo = rus6.inverse_kinematics(desc, pose - e, check=False).angles[0]
        d[:, k] = (hi - lo) / (2 * h)
    motor_from_twist = d @ twist_to_pose_rate(pose)[0]
    jac = np.linalg.inv(motor_from_twist)
    jac[3:] *= length_scale
    sv = np.linalg.svd(jac, compute_uv=False)
    return sv[0] / sv[-1]


def test_conditioning_and_gci_match_finite_differences_of_the_ik(asym, rng):
    """The asymmetric example (task frame offset and turned): the condition number and the
    GCI (mean of 1 / condition) of a path equal those of the IK's finite-difference
    Jacobian."""
    lim = rus6_design.FamilyLimits()
    poses = _near_reference(rng, asym, 16)
    fd = np.array([_fd_condition(asym, p, lim.length_scale) for p in poses])
    keep = fd < 100.0  # FD_TOL's premise
    assert keep.sum() >= 4
    poses, fd = poses[keep][:4], fd[keep][:4]
    rep = rus6_design.score_description(asym, {"p": poses}, lim)
    assert rep["p"].max_condition == pytest.approx(fd.max(), rel=FD_TOL)
    assert rep["p"].gci == pytest.approx(np.mean(1.0 / fd), rel=FD_TOL)


def test_elbow_and_universal_angles_match_the_core_and_the_law_of_cosines(asym, rng):
    """At one pose: the elbow angle from the law of cosines (motor origin, anchor, link
    lengths only), the universal joint's angles from the core's Newton IK of the built
    mechanism (joints legN_u1, legN_u2)."""
    mech = rus6.build(asym)
    p = _near_reference(rng, asym, 1)[0]
    rep = rus6_design.score_description(asym, {"p": p[None]})["p"]
    m = asym.motor_matrices
    rp = euler_to_rotation(p[3:]) @ asym.task_matrix[:3, :3].T
    origin = p[:3] - rp @ asym.task_matrix[:3, 3]
    anchors = origin + asym.anchors @ rp.T
    d2 = np.sum((anchors - m[:, :3, 3]) ** 2, axis=1)
    l, lp = np.array(asym.crank_length), np.array(asym.rod_length)
    elbow = np.arccos((d2 - l**2 - lp**2) / (2 * l * lp))
    # round-off 1e-16 on cosines, through acos' 1/sin (elbows 40-160 deg: <= 3): 1e-15;
    # 1e-12 is FORMULATION_TOL's margin
    assert rep.min_elbow_angle == pytest.approx(elbow.min(), abs=FORMULATION_TOL)
    assert rep.max_elbow_angle == pytest.approx(elbow.max(), abs=FORMULATION_TOL)
    _, q = mech.inverse_kinematics(p, return_configuration=True)
    named = mech.named(q, "q")
    u1 = np.array([named[f"leg{n}_u1"] for n in range(1, 7)])
    u2 = np.array([named[f"leg{n}_u2"] for n in range(1, 7)])
    assert rep.max_universal_angle == pytest.approx(np.abs(u2).max(), abs=CORE_TOL)
    np.testing.assert_allclose(rep.beta_range, (u1.min(), u1.max()), atol=CORE_TOL, rtol=0)


# ---- a user's path out of reach, beyond a limit or a cone ---------------------------------------
def _circle_reachable(desc, poses):
    """(N, 6) per leg: the anchor's distance to the crank-tip circle spans the rod length
    (sqrt((rho -+ l)^2 + h^2) for rho the anchor's distance from the motor axis, h along
    it): an independent form of reach."""
    m = desc.motor_matrices
    t = desc.task_matrix
    out = np.zeros((len(poses), 6), dtype=bool)
    for n, p in enumerate(poses):
        rp = euler_to_rotation(p[3:]) @ t[:3, :3].T
        anchors = p[:3] - rp @ t[:3, 3] + desc.anchors @ rp.T
        e = anchors - m[:, :3, 3]
        h = np.einsum("ki,ki->k", e, m[:, :3, 2])
        rho = np.linalg.norm(e - h[:, None] * m[:, :3, 2], axis=1)
        lo = np.hypot(rho - np.array(desc.crank_length), h)
        hi = np.hypot(rho + np.array(desc.crank_length), h)
        out[n] = (lo <= np.array(desc.rod_length)) & (np.array(desc.rod_length) <= hi)
    return out


def test_a_path_out_of_reach_names_the_legs_and_samples(asym, tmp_path, capsys):
    """A rise of 0.6 m from the reference takes legs out of reach: the failures name exactly
    the legs, and count exactly the samples, that the circle-distance test finds; the CLI
    prints them from a path file."""
    poses = np.repeat(np.array(asym.reference_pose)[None], 61, axis=0)
    poses[:, 2] += np.linspace(0.0, 0.6, 61)
    rep = rus6_design.score_description(asym, {"rise": poses})
    score = rep["rise"]
    expected = ~_circle_reachable(asym, poses)
    assert expected.any() and not expected.all()  # some legs, some samples
    reach = {f.leg: f for f in score.failures if f.reason == "reach"}
    assert sorted(reach) == [i + 1 for i in range(6) if expected[:, i].any()]
    for leg, f in reach.items():
        assert f.samples == int(expected[:, leg - 1].sum())
        assert f.first == int(np.argmax(expected[:, leg - 1]))
    assert not score.reachable and not rep.feasible
    assert all(f"leg {leg} out of reach" in " ".join(rep.violations) for leg in reach)
    json.dumps(rep.to_dict(), allow_nan=False)  # JSON-ready, no NaN or inf
    csv = tmp_path / "rise.csv"
    csv.write_text("t,x,Y,z,THETA,phi,psi\n" + "\n".join(
        ",".join(repr(float(v)) for v in (k, *p)) for k, p in enumerate(poses)) + "\n")
    path = rus6.write(asym, tmp_path / "asym.rus6.json")
    # the path leaves the workspace: exit 3, naming it and its samples (issue 19, point 4)
    assert main(["design", str(path), "--paths", str(csv)]) == 3
    captured = capsys.readouterr()
    out = captured.out
    assert f"paths leave the workspace: rise ({score.inadmissible} of 61 samples)" in \
        captured.err
    legs = " ".join(str(leg) for leg in sorted(reach))
    assert f"| no: reach legs {legs}" in out
    assert f"rise: not admissible: leg {min(reach)} out of reach" in out


def test_motor_limit_and_ball_cone_are_named(paper):
    """Leg 3's range narrowed to +-0.05 rad about its home reading and a 0.02 rad ball cone
    on leg 5: a rise of 0.1 m turns every motor by up to 0.37 rad (the core's IK readings
    say at which samples beyond 0.05) and tilts legs 1, 3, 5's rods by 0.044 rad; only
    those two legs are flagged, for those reasons."""
    mech = rus6.build(paper)
    poses = np.repeat(np.array(paper.reference_pose)[None], 11, axis=0)
    poses[:, 2] += np.linspace(0.0, 0.1, 11)
    motors = np.array([mech.inverse_kinematics(p) for p in poses])
    home = motors[0, 2]
    legs = list(paper.legs)
    legs[2] = dataclasses.replace(legs[2], limits=(home - 0.05, home + 0.05))
    legs[4] = dataclasses.replace(legs[4], ball_cone=0.02)
    desc = dataclasses.replace(paper, legs=tuple(legs))
    score = rus6_design.score_description(desc, {"rise": poses})["rise"]
    got = {(f.leg, f.reason): f for f in score.failures}
    assert set(got) == {(3, "motor_limit"), (5, "ball_cone")}
    outside = np.abs(motors[:, 2] - home) > 0.05
    assert got[(3, "motor_limit")].samples == int(outside.sum())
    assert got[(3, "motor_limit")].excess == pytest.approx(
        np.abs(motors[:, 2] - home).max() - 0.05, abs=CORE_TOL)


# ---- searches ---------------------------------------------------------------------------------
def _paths():
    return {"circle": Circle(radius=0.1, z_amplitude=0.05), "rotation": Rotation(amplitude=0.2)}


@pytest.fixture(scope="module")
def poor(paper):
    """The paper's layout with the motors turned near tangent (yaw 0.1 rad instead of 1.0):
    the small circle crosses a parallel singularity (det J_x changes sign twice)."""
    return rus6_design.symmetric_description(paper, {"motor_yaw": 0.1}, name="poor")


@pytest.fixture(scope="module")
def symmetric(poor):
    return rus6_design.search_description(poor, _paths(), "symmetric", maxiter=5, popsize=5,
                                          samples=21, seed=3, fixed={"platform_rotation": 0.0})


def test_the_poor_start_is_poor(poor):
    rep = rus6_design.score_description(poor, _paths())
    assert not rep.feasible and rep["circle"].det_sign_changes > 0


@pytest.mark.parametrize("mode", ["symmetric", "asymmetric"])
def test_search_improves_and_the_result_loads_and_assembles(mode, poor, symmetric, tmp_path):
    res = symmetric if mode == "symmetric" else rus6_design.search_description(
        poor, _paths(), "asymmetric", maxiter=10, samples=21)
    # from infeasible (1000 per unit of violation) to feasible on the full paths
    assert res.start_objective > 1000.0 > res.objective
    assert res.report.feasible, res.report.violations
    mech = rus6.load(rus6.write(res.description, tmp_path / "best.rus6.json"))
    assert np.abs(mech.closure_residual(mech.q_reference)).max() < 1e-12
    # closed-form IK -> the core's FK from the reference assembly returns the pose
    for p in rus6_design.as_paths(_paths(), samples=5)["circle"]:
        motors = rus6.inverse_kinematics(res.description, p).angles[0]
        x = mech.forward_kinematics(motors, mech.q_reference)
        np.testing.assert_allclose(x, p, atol=CORE_TOL, rtol=0)


def _turned(poses, q):
    r = euler_to_rotation(poses[:, 3:])
    return np.column_stack([poses[:, :3] @ q.T, rotation_to_euler(q @ r @ q.T)])


def _wrapped(a):
    return np.abs((a + np.pi) % (2 * np.pi) - np.pi)


def test_symmetric_search_keeps_the_symmetry(symmetric, rng):
    """The winner's IK commutes with the symmetries: a pose turned by 120 deg about the
    vertical reads, on leg k + 2, what the pose read on leg k; a pose mirrored through
    pair 1's centre plane (platform_rotation held at 0) reads on the mirror leg."""
    desc = symmetric.description
    par = rus6_design.fit_symmetric(desc)
    assert abs(par["platform_rotation"]) < 1e-12
    poses = _near_reference(rng, desc, 20)
    theta = rus6.inverse_kinematics(desc, poses).angles
    a = par["turn"] * 2 * math.pi / 3
    q = np.array([[math.cos(a), -math.sin(a), 0], [math.sin(a), math.cos(a), 0], [0, 0, 1]])
    turned = rus6.inverse_kinematics(desc, _turned(poses, q)).angles
    assert _wrapped(turned[:, [2, 3, 4, 5, 0, 1]] - theta).max() < SYMMETRY_TOL
    c = par["pair_angle"]
    n = np.array([-math.sin(c), math.cos(c), 0.0])
    mirror = np.eye(3) - 2 * np.outer(n, n)
    r = euler_to_rotation(poses[:, 3:])
    mirrored = np.column_stack([poses[:, :3] @ mirror, rotation_to_euler(mirror @ r @ mirror)])
    back = rus6.inverse_kinematics(desc, mirrored).angles
    # leg 2p <-> leg 2((-p) mod 3) + 1
    assert _wrapped(back[:, [1, 0, 5, 4, 3, 2]] - theta).max() < SYMMETRY_TOL


def test_symmetric_layout_with_a_platform_turn_is_threefold(paper, rng):
    """The paper's own layout (platform_rotation -11.4 deg: no mirror symmetry) regenerated
    from its fit: the same IK as the paper's file, and 3-fold symmetric."""
    desc = rus6_design.symmetric_description(paper)
    poses = _near_reference(rng, paper, 20)
    np.testing.assert_allclose(rus6.inverse_kinematics(desc, poses).angles,
                               rus6.inverse_kinematics(paper, poses).angles,
                               atol=SYMMETRY_TOL, rtol=0)
    a = 2 * math.pi / 3
    q = np.array([[math.cos(a), -math.sin(a), 0], [math.sin(a), math.cos(a), 0], [0, 0, 1]])
    theta = rus6.inverse_kinematics(desc, poses).angles
    turned = rus6.inverse_kinematics(desc, _turned(poses, q)).angles
    assert _wrapped(turned[:, [2, 3, 4, 5, 0, 1]] - theta).max() < SYMMETRY_TOL


# ---- inputs ---------------------------------------------------------------------------------
def test_path_files_and_bad_inputs(tmp_path, paper):
    bad = tmp_path / "bad.csv"
    bad.write_text("X,Y,Z,theta,phi\n0,0,0.55,0,0\n")
    with pytest.raises(InvalidInputError, match=r"lacks the column\(s\) \['psi'\]"):
        rus6_design.read_path_csv(bad)
    bad.write_text("X,Y,Z,theta,phi,psi\n0,0,0.55,0,0,zero\n")
    with pytest.raises(InvalidInputError, match="line 2"):
        rus6_design.read_path_csv(bad)
    with pytest.raises(InvalidInputError, match="path 'p'"):
        rus6_design.score_description(paper, {"p": np.zeros((3, 5))})
    with pytest.raises(InvalidInputError, match="valid modes"):
        rus6_design.search_description(paper, {"p": np.zeros((1, 6))}, "spiral")
    good = tmp_path / "good.csv"
    good.write_text("X,Y,Z,theta,phi,psi\n0,0,0.55,0,0,0\n")
    assert rus6_design.read_path_csv(good)[0] == "good"
    with pytest.raises(InvalidInputError, match="--out names"):
        rus6_design.cli_design(None, [good], out=tmp_path / "x.json")
    assert main(["design", "--paths", str(good), "--out", str(tmp_path / "x.json")]) == 2
