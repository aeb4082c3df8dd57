"""Assembly from a start far from any assembly (issue 20, point 3).

The near-start solver (LM with residual damping, 50 iterations) gives up from starts radians
away; assembly then runs Levenberg-Marquardt with adaptive damping from the same start, and
loading a description without a reference configuration closes the loops with the motors free
when the motors at zero cannot close them. References: the closure of the result measured on a
fresh Pinocchio Data (not the solver's), the motors as asked, and a four-bar's closed-form
range of crank angles."""

from __future__ import annotations

import json

import numpy as np
import pinocchio as pin
import pytest

import hexarot
from hexarot import rus6, rus6_examples
from hexarot.core import Mechanism, load_mechanism
from hexarot.errors import ClosureError

#: the solvers' own target (Kinematics.closure_tolerance); a fresh Data gives the same
#: placements to round-off, well inside it
TOL = 1e-12


def _closure_on_fresh_data(mech, q) -> float:
    """Largest |p_a - p_b| (m) of the point closures (or log6 of the welds), on a new Data."""
    data = mech.model.createData()
    pin.framesForwardKinematics(mech.model, data, q)
    worst = 0.0
    for c in mech.description.closures:
        ma = data.oMf[mech.model.getFrameId(c.frame_a)]
        mb = data.oMf[mech.model.getFrameId(c.frame_b)]
        gap = (ma.translation - mb.translation if c.type == "point_3d"
               else pin.log6(mb.actInv(ma)).vector)
        worst = max(worst, float(np.abs(gap).max()))
    return worst


def _machines():
    return {"delta": load_mechanism(hexarot.description_path() / "delta" / "delta.json"),
            "maker": rus6.load(rus6_examples.example_path("maker")),
            "paper": load_mechanism(hexarot.description_path() / "hexarot_mechanism.json")}


@pytest.mark.parametrize("name", ["delta", "maker", "paper"])
def test_far_guesses_the_near_solver_gives_up_on_are_assembled(name):
    mech = _machines()[name]
    motors = mech._motors_of(mech.q_reference)
    rng = np.random.default_rng(20)  # (seeded: the same 12 starts every run)
    rescued = 0
    for _ in range(12):
        dq = np.zeros(mech.model.nv)
        dq[mech._passive_v] = rng.uniform(-2.5, 2.5, len(mech._passive_v))
        guess = pin.integrate(mech.model, mech.q_reference, dq)
        near_only = Mechanism.far_iterations
        try:
            mech.far_iterations = 0  # the near solver alone
            mech._assemble_cache = None
            try:
                mech.assemble(motors, guess)
                continue
            except ClosureError:
                pass
        finally:
            mech.far_iterations = near_only
        mech._assemble_cache = None
        q = mech.assemble(motors, guess)
        rescued += 1
        iterations, residual = mech.last_far_solve
        assert residual <= TOL and iterations <= 60, mech.last_far_solve
        assert _closure_on_fresh_data(mech, q) <= TOL
        np.testing.assert_array_equal(mech._motors_of(q), motors)
    # (the starts do reach the far solver: 3-11 of 20 such starts per machine, measured;
    # it then took 9-31 iterations, bound 60)
    assert rescued >= 1


def _unreachable_crank_fourbar(tmp_path, reference=None):
    """A four-bar whose crank cannot be at 0: crank a = 0.3, coupler b = 0.1, rocker c = 0.3,
    ground d = 0.3 (axes y, in the x-z plane). The crank tip is 0.6 sin(t / 2) from the rocker
    pivot, which must lie in [c - b, c + b] = [0.2, 0.4]: t in [2 asin(1/3), 2 asin(2/3)]."""
    def link(name, m, length):
        i = m * length**2 / 12
        return (f'<link name="{name}"><inertial><origin xyz="{length / 2} 0 0"/><mass '
                f'value="{m}"/><inertia ixx="1e-4" iyy="{i}" izz="{i}" ixy="0" ixz="0" '
                'iyz="0"/></inertial></link>')

    def joint(name, parent, child, xyz, kind="revolute"):
        limit = '<limit lower="-10" upper="10" effort="10" velocity="10"/>'
        return (f'<joint name="{name}" type="{kind}"><origin xyz="{xyz}"/><parent '
                f'link="{parent}"/><child link="{child}"/>'
                + ('<axis xyz="0 1 0"/>' + limit if kind == "revolute" else "") + "</joint>")

    urdf = ('<?xml version="1.0"?><robot name="far4bar"><link name="ground"/>'
            + link("crank", 0.5, 0.3) + link("coupler", 0.2, 0.1) + link("rocker", 0.5, 0.3)
            + '<link name="coupler_end"/><link name="rocker_end"/>'
            + joint("crank_joint", "ground", "crank", "0 0 0")
            + joint("coupler_joint", "crank", "coupler", "0.3 0 0")
            + joint("rocker_joint", "ground", "rocker", "0.3 0 0")
            + joint("coupler_end_fixed", "coupler", "coupler_end", "0.1 0 0", "fixed")
            + joint("rocker_end_fixed", "rocker", "rocker_end", "0.3 0 0", "fixed")
            + "</robot>")
    (tmp_path / "far4bar.urdf").write_text(urdf)
    side = {"format": "hexarot-mechanism/2", "name": "far4bar", "urdf": "far4bar.urdf",
            "closures": [{"name": "loop", "type": "point_3d", "frame_a": "coupler_end",
                          "frame_b": "rocker_end"}],
            "actuated_joints": ["crank_joint"],
            "task": {"frame": "coupler_end", "coordinates": "position"}}
    if reference is not None:
        side["reference_configuration"] = reference
    path = tmp_path / "far4bar.json"
    path.write_text(json.dumps(side))
    return path


def test_a_file_whose_motors_at_zero_cannot_close_loads_with_the_motors_free(tmp_path):
    mech = load_mechanism(_unreachable_crank_fourbar(tmp_path))
    q = mech.q_reference
    assert _closure_on_fresh_data(mech, q) <= TOL
    crank = float(mech._motors_of(q)[0])
    lo, hi = 2 * np.arcsin(1 / 3), 2 * np.arcsin(2 / 3)
    # inside the closed-form range, on either side (the linkage is symmetric about x)
    assert lo - 1e-9 <= abs(crank) <= hi + 1e-9, crank
    assert mech.mobility == 1


def test_a_reference_given_is_not_moved_silently(tmp_path):
    # the user's crank at 0 cannot close: an error naming the residual, not another crank
    path = _unreachable_crank_fourbar(tmp_path, reference={"crank_joint": 0.0})
    with pytest.raises(ClosureError, match="cannot be closed with the motors at") as err:
        load_mechanism(path)
    assert err.value.residual > 0.1  # the gap is at least c - b - 0 = 0.2 m, minus the fold
