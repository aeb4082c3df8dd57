"""The paper's studies and length scale on a machine of another size, paths that leave the
workspace (named by sample, leg and reason; never "no sign change" unless every sample was
evaluated), and the volume of a small machine (a box fitted to it, cm^3, the error warned of)."""

from __future__ import annotations

import json

import numpy as np
import pytest
from conftest import similar

from hexarot import rus6, rus6_examples, workspace

MAKER = rus6_examples.example_path("maker")
#: A machine similar to the paper's (every length x K) has IK coefficients A, B, C times K^2
#: (reach ratios unchanged) and, with the angular rows weighted by 0.2 K m, a motor-to-twist
#: map times K (condition numbers unchanged). The two differ by round-off only: a few ulp of
#: the lengths, amplified by at most the condition (< 25 on the studies, 1/sqrt(1 - ratio^2)
#: < 3 in the reach ratio): < 1e-13 relative. Measured <= 6e-15 (K = 0.16, 0.3, 3; a power
#: of two, e.g. 0.25, scales exactly).
SIMILAR_TOL = 1e-12
K = 0.3


#: machine_scale(similar(paper, K)) / K - 1: the leg sizes K c + K r (3 rounding errors of at
#: most u = eps / 2), the two means of six (<= 4 u each: the first sum x + x is exact), the
#: ratio (u), and the reference K (0.3 itself) exact: <= 12 u = 1.3e-15 (measured <= 2 eps =
#: 4.4e-16 over 2e4 values of K). The maker's length scale 0.2 x scale against 0.2 x 0.135 /
#: 0.84 adds the sum 0.015 + 0.12, the product by 0.2 and the reference's two operations:
#: <= 16 u = 1.8e-15 (measured: equal).
SCALE_RTOL, MAKER_SCALE_RTOL = 1.3e-15, 1.8e-15


def test_scale_is_exactly_one_on_the_paper_and_k_on_a_similar_machine(paper):
    # exact: the same expression on the same doubles (the crank and rod lengths are the
    # decimal constants 0.31 and 0.53, in the generator and in the committed file alike)
    assert workspace.machine_scale(paper) == 1.0
    assert workspace.machine_scale(rus6.read(rus6.paper_path())) == 1.0
    assert workspace.machine_scale(similar(paper, K)) == pytest.approx(K, rel=SCALE_RTOL, abs=0)
    # on the paper's machine the scaled studies are the paper's, bit for bit (x 1.0)
    a = workspace.study_poses(paper, 51, scaling="scaled")
    b = workspace.study_poses(paper, 51, scaling="unscaled")
    assert list(a) == list(b) and all(np.array_equal(a[k], b[k]) for k in a)


def test_scaled_studies_on_a_similar_machine_match_the_papers(paper):
    small = similar(paper, K)
    ref = workspace.study_conditioning(paper, samples=101)
    got = workspace.study_conditioning(small, samples=101)
    # the sag is a length too: 35 mm x K
    assert list(got) == ["circle", "rotation", "step", "step (sag 10.5 mm)"]
    for (name, r), g in zip(ref.items(), got.values(), strict=True):
        assert g.fully_evaluated and g.exit is None and not g.crossings, name
        np.testing.assert_allclose(g.reach_ratio, r.reach_ratio, rtol=SIMILAR_TOL, atol=0)
        np.testing.assert_allclose(g.condition, r.condition, rtol=SIMILAR_TOL, atol=0)
        assert np.array_equal(np.sign(g.det_jx) * g.reference_sign,
                              np.sign(r.det_jx) * r.reference_sign), name
        assert g.describe().startswith("no sign change of det J_x"), name
    # unscaled, the paper's 0.3 m circle is beyond a quarter-size machine
    raw = workspace.study_conditioning(small, samples=101, scaling="unscaled")
    assert raw["circle"].exit is not None and raw["circle"].exit.reason == "reach"


def _first_failure(desc, poses):
    """Independent of workspace: the first sample where a leg is out of reach or past its
    motor limits, that reason and the leg furthest past it."""
    sol = rus6.inverse_kinematics(desc, poses, check=False)
    reach, lim = sol.reach_ratio >= 1.0, sol.headroom < 0.0
    bad = reach.any(axis=1) | lim.any(axis=1)
    i = int(np.flatnonzero(bad)[0])
    if reach[i].any():
        return i, "reach", int(np.argmax(sol.reach_ratio[i])) + 1, int(bad.sum())
    return i, "motor_limit", int(np.argmin(sol.headroom[i])) + 1, int(bad.sum())


def test_paths_out_of_the_maker_workspace_are_named_and_not_called_free(maker):
    # the defect's case: the paper's studies unscaled on a 15 mm-crank machine
    studies = workspace.study_conditioning(maker, samples=101, scaling="unscaled")
    poses = workspace.study_poses(maker, 101, scaling="unscaled")
    for name, pc in studies.items():
        i, reason, leg, outside = _first_failure(maker, poses[name])
        e = pc.exit
        assert (e.index, e.reason, e.leg, e.samples) == (i, reason, leg, outside), name
        assert e.parameter == pc.parameter[i]
        text = pc.describe()
        assert text.startswith(f"out of the workspace from {pc.parameter_name}"), text
        assert not pc.fully_evaluated and "no sign change" not in text, text
        d = pc.to_dict()
        assert d["first_outside"]["index"] == i and d["samples_outside"] == outside
        assert d["fully_evaluated"] is False
    assert studies["circle"].exit.index == 0 and studies["circle"].exit.reason == "reach"


def test_a_path_past_a_motor_limit_but_in_reach_stops_where_the_axis_range_does(maker):
    # along +x the maker stops at a motor limit (axis_ranges: its own bisection), 0.4 mm
    # before leg 1 leaves reach; a path sampled every 0.1 mm to 0.3 mm past it leaves at
    # the first sample past that coordinate, same leg, and is in reach everywhere, so its
    # det J_x verdict covers the whole path
    stop = workspace.axis_ranges(maker).limit("x", 1)
    assert stop.reason == "motor_limit"
    x = np.arange(0.0, stop.value + 3e-4, 1e-4)
    poses = np.tile(np.array(maker.reference_pose), (x.size, 1))
    poses[:, 0] = x
    pc = workspace.path_conditioning(maker, poses, x, "x (m)")
    assert pc.fully_evaluated and pc.exit.reason == "motor_limit" and pc.exit.leg == stop.leg
    # the limit lies between the last sample inside and the first outside (1e-6 m: the
    # bisection's tolerance)
    assert x[pc.exit.index - 1] <= stop.value + 1e-6 and x[pc.exit.index] > stop.value - 1e-6
    assert pc.describe().startswith("out of the workspace from x (m)")
    assert "no sign change of det J_x" in pc.describe()


def test_the_volume_box_fits_a_small_machine_and_keeps_the_papers(paper, maker):
    box = workspace.position_bounds(maker)
    box[2, 0] = max(box[2, 0], float(maker.motor_matrices[:, 2, 3].max()))
    reach = workspace.workspace_volume(maker, bounds=box, n=24)
    fit = workspace.workspace_volume(maker, bounds=box, n=24, fit=True)
    fine = workspace.workspace_volume(maker, bounds=box, n=48)
    assert fit.fitted and not reach.fitted
    fb, rb = np.array(fit.bounds), np.array(reach.bounds)
    assert np.all(fb[:, 0] >= rb[:, 0]) and np.all(fb[:, 1] <= rb[:, 1])
    # the maker's motor limits confine it to ~4 cm of z in an 18 cm reach box
    assert np.ptp(fb[2]) < 0.5 * np.ptp(rb[2])
    # the fitted count is the region's (within both error scales, bounds when the grid
    # resolves the boundary) and finer: a smaller error scale at the same cost
    assert abs(fit.volume - fine.volume) <= fit.error + fine.error
    assert fit.error < 0.5 * reach.error
    # the paper's region fills more than half its box along every axis: the same count
    pbox = workspace.position_bounds(paper)
    pbox[2, 0] = max(pbox[2, 0], float(paper.motor_matrices[:, 2, 3].max()))
    a = workspace.workspace_volume(paper, bounds=pbox, n=12, fit=True)
    assert a == workspace.workspace_volume(paper, bounds=pbox, n=12) and not a.fitted


def test_volume_text_units_and_warning():
    def vol(v, e):
        return workspace.Volume(v, e, 1, 1, (40, 40, 40), ((0, 1),) * 3, (0.0, 0.0, 0.0))

    big = workspace.format_volume(vol(0.4581, 0.0501), "volume")
    assert big == "volume: 458.1 litres (sampling error scale 50.1, 40^3 grid)"
    small = workspace.format_volume(vol(1.17e-4, 2.8e-5), "volume").splitlines()
    assert small[0] == "volume: 117.0 cm^3 (sampling error scale 28.0 cm^3, 40^3 grid)"
    assert small[1].startswith("warning: the sampling error scale is 24 % of the volume")
    # the threshold, either side of 20 %
    assert "warning" not in workspace.format_volume(vol(1e-4, 0.199e-4))
    assert "warning" in workspace.format_volume(vol(1e-4, 0.201e-4))


def test_cli_on_the_maker_states_the_scaling_and_where_paths_leave(tmp_path, capsys):
    assert workspace.cli_workspace(MAKER, tmp_path, grid=11, n=12, map_grid=11,
                                   studies="unscaled") == 0
    out = capsys.readouterr().out
    summary = json.loads((tmp_path / "workspace.json").read_text())
    assert summary["studies"]["scaling"] == "unscaled" and summary["studies"]["factor"] == 1.0
    assert summary["length_scale_m"] == pytest.approx(0.2 * 0.135 / 0.84, rel=MAKER_SCALE_RTOL,
                                                      abs=0)
    lines = [s for s in out.splitlines() if s.startswith("study ")]
    assert len(lines) == 4
    for line, (name, d) in zip(lines, summary["study_conditioning"].items(), strict=True):
        assert line.startswith(f"study {name}: out of the workspace from")
        assert d["first_outside"] is not None and "no sign change" not in line
    assert " cm^3 " in out and "litres" not in out
    assert summary["volume"]["box"] == "fitted to the region"
    # skipped studies: said so, no study figures
    assert workspace.cli_workspace(MAKER, tmp_path / "none", grid=11, n=8, map_grid=11,
                                   studies="none") == 0
    assert "the paper's studies (none): skipped" in capsys.readouterr().out
    assert not (tmp_path / "none" / "path_conditioning.png").exists()
