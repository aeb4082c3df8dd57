"""Gains derived from a machine (issue 19, point 5; hexarot.control.gains): the paper's on
the paper's machine, Lambda from the rate, K scaled with the machine on positions, capped
where the motors cannot give it (checked against the torques the cap stands for, computed
here from the task-space model), Phi = K / 200."""

from __future__ import annotations

import numpy as np
import pytest

import hexarot
from hexarot import rus6, rus6_examples
from hexarot.control.gains import derive_gains
from hexarot.core.fast import ConstrainedDynamics
from hexarot.errors import InvalidInputError
from hexarot.study_scaling import machine_study_scale


def test_the_paper_machine_gets_the_papers_gains():
    mech = hexarot.load().mechanism
    g = derive_gains(mech, 1000.0, machine_study_scale(mech))
    np.testing.assert_array_equal(g.lam, [10.0] * 6)
    np.testing.assert_allclose(g.k, [100.0] * 6, rtol=1e-9, atol=0)  # (scale 1 to 1e-9)
    np.testing.assert_allclose(g.phi, [0.5] * 6, rtol=1e-9, atol=0)
    np.testing.assert_allclose(g.kp, [2000.0] * 6, rtol=1e-9)
    np.testing.assert_allclose(g.kd, [210.0] * 6, rtol=1e-9)
    assert g.capped == ()
    assert derive_gains(mech, 4000.0, 1.0).lam[0] == 40.0


def test_positions_scale_with_the_machine_and_angles_do_not():
    mech = rus6.load(rus6_examples.example_path("maker"))
    k = machine_study_scale(mech)
    g = derive_gains(mech, 1000.0, k)
    np.testing.assert_allclose(g.k, [100 * k] * 3 + [100.0] * 3, rtol=1e-15)
    np.testing.assert_allclose(g.k / g.phi, [200.0] * 6, rtol=1e-15)
    assert "x size 0.1607 on positions" in g.describe()


def test_k_is_capped_where_the_motors_cannot_give_it():
    mech = hexarot.load().mechanism
    dyn = ConstrainedDynamics(mech)
    rng = np.random.default_rng(3)
    qs = [mech.forward_kinematics(mech.motor_positions(mech.q_reference)
                                  + rng.uniform(-0.1, 0.1, 6), return_configuration=True)[1]
          for _ in range(4)]
    limit = np.full(6, 90.0)
    g = derive_gains(mech, 1000.0, 1.0, qs, limit)
    assert {n for n, _ in g.capped} == {"x", "y"}  # (the angles need far less torque)
    zero = np.zeros(mech.model.nv)
    worst = np.zeros(6)
    for q in qs:
        ginv = np.linalg.inv(dyn.task_affine(q, zero)[3])
        for i in range(6):  # the torques of accelerating coordinate i alone at K_i
            worst[i] = max(worst[i], float(np.abs(ginv[:, i] * g.k[i]).max()))
    capped = [mech.task.names.index(n) for n, _ in g.capped]
    free = [i for i in range(6) if i not in capped]
    np.testing.assert_allclose(worst[capped], 90.0, rtol=1e-12)  # at the limit, exactly
    assert np.all(worst[free] < 90.0) and np.all(g.k[free] == 100.0)
    assert all(before == 100.0 for _, before in g.capped)
    assert "capped where the motors cannot give it (x from 100, y from 100)" in g.describe()


def test_bad_arguments_are_refused():
    mech = hexarot.load().mechanism
    with pytest.raises(InvalidInputError, match="rate must be > 0 Hz"):
        derive_gains(mech, 0.0, 1.0)
    with pytest.raises(InvalidInputError, match="scale must be > 0"):
        derive_gains(mech, 1000.0, float("nan"))


@pytest.mark.parametrize("law", ["sta", "ismc"])
def test_the_robust_laws_scaled_gains_make_them_homogeneous_in_length(law, rng):
    """With the gains of a machine k times the paper's (every row a position row here: the
    Delta), errors, reference acceleration and integral k times as large give k times the
    command and the surface, the integral k times too (to round-off: 1e-13 relative, a few
    operations of eps each)."""
    from hexarot.control.gains import robust_gains
    from hexarot.control.integral_sliding_mode import (
        IntegralSlidingModeGains,
        integral_sliding_mode_command,
    )
    from hexarot.control.super_twisting import SuperTwistingGains, super_twisting_command

    delta = hexarot.load_mechanism(hexarot.description_path() / "delta" / "delta.json")
    k = 0.2
    scaled, _ = robust_gains(delta, law, 1000.0, k)
    paper = SuperTwistingGains() if law == "sta" else IntegralSlidingModeGains()
    command = super_twisting_command if law == "sta" else integral_sliding_mode_command
    for _ in range(20):
        e, ed, rdd, w = (rng.normal(0.0, s, 3) for s in (1e-3, 1e-2, 1.0, 0.1))
        a, s, w1 = command(paper, e, ed, rdd, 1e-3, w)
        ak, sk, wk = command(scaled, k * e, k * ed, k * rdd, 1e-3, k * w)
        for got, want in ((ak, a), (sk, s), (wk, w1)):
            np.testing.assert_allclose(got, k * want, rtol=1e-13, atol=1e-300)
    # the paper machine: the paper's gains, exactly
    mech = hexarot.load().mechanism
    g, _ = robust_gains(mech, law, 1000.0, 1.0)
    for name in ("c", "mu") if law == "sta" else ("k", "phi"):
        assert getattr(g, name) == (getattr(paper, name),) * 6
