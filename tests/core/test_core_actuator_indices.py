"""A motor after a joint whose q and v have different sizes: the four-bar of core_fourbar
driven by its rocker, its crank a ``continuous`` joint (Pinocchio's unbounded revolute:
nq = 2, (cos, sin), nv = 1), so the rocker's entry in q is not its entry in v.

References: the rocker's idx_v read from a plain Pinocchio model of the same file, the
four-bar's closed form (core_fourbar.closed_form) and, for the dynamics, Pinocchio's own
crba / nonLinearEffects on that model with the power balance
``v . (M a + h) = tau * rocker rate`` (the closure forces do no work: J v = 0)."""

from __future__ import annotations

import json

import core_fourbar as fourbar
import numpy as np
import pinocchio as pin
import pytest
from conftest import within

import hexarot.core as core

# the four-bar of core_fourbar, its crank a continuous joint (no antenna)
URDF = f"""<?xml version="1.0"?>
<robot name="rocker_driven">{fourbar.loop_xml("continuous")}
</robot>
"""

CRANKS = (0.3, 0.8, 1.5)


@pytest.fixture(scope="module")
def machine(tmp_path_factory):
    d = tmp_path_factory.mktemp("rocker_driven")
    (d / "rocker_driven.urdf").write_text(URDF)
    cp, rk, _ = fourbar.closed_form(fourbar.REFERENCE_CRANK)
    side = {"format": "hexarot-mechanism/2", "name": "rocker driven", "urdf": "rocker_driven.urdf",
            "closures": [{"name": "coupler_rocker", "type": "point_3d",
                          "frame_a": "coupler_end", "frame_b": "rocker_end"}],
            "actuated_joints": ["rocker_joint"],
            "task": {"frame": "coupler_point", "coordinates": "position"},
            "reference_configuration": {"crank_joint": fourbar.REFERENCE_CRANK + 0.05,
                                        "coupler_joint": cp - 0.05, "rocker_joint": rk}}
    (d / "rocker_driven.json").write_text(json.dumps(side))
    mech = core.load_mechanism(d / "rocker_driven.json")
    plain = pin.buildModelFromUrdf(str(d / "rocker_driven.urdf"))
    return mech, plain


def _index(model: pin.Model, name: str) -> tuple[int, int]:
    j = model.joints[model.getJointId(name)]
    return j.idx_q, j.idx_v


def _state(mech, crank: float):
    """q at a crank angle (the rocker from the closed form, the mode near the closed form's)."""
    coupler, rocker, _ = fourbar.closed_form(crank)
    guess = mech.configuration({"crank_joint": crank, "coupler_joint": coupler + 0.02,
                                "rocker_joint": rocker})
    return mech.assemble([rocker], guess)


def test_the_machine_has_nq_not_nv_before_its_motor(machine):
    mech, plain = machine
    assert (plain.nq, plain.nv) == (4, 3)
    iq, iv = _index(plain, "rocker_joint")
    assert iq != iv  # what this machine is for
    assert (mech.model.nq, mech.model.nv) == (plain.nq, plain.nv)
    # S^T tau puts the motor torque on the rocker's velocity entry, as Pinocchio numbers it
    np.testing.assert_array_equal(mech.generalized_torque([2.5]),
                                  2.5 * np.eye(plain.nv)[iv])


def test_velocity_from_the_rocker_rate_against_the_closed_form(machine):
    """Closed-form rates by a central difference of core_fourbar.closed_form (h = 1e-5:
    truncation h^2 |f'''| / 6 ~ 2e-11, round-off ~10 eps / h ~ 1e-10 through its square
    roots and arctangents); measured 1.2e-10; bound 1e-9 (the derivation x 10). The crank
    angle: assemble stops at a closure residual of 1e-12 on ~0.1 m links, ~1e-11 rad
    (measured 1.6e-11); bound 1e-10 (as the other four-bar tests)."""
    mech, plain = machine
    _, iv_rocker = _index(plain, "rocker_joint")
    iq_crank, iv_crank = _index(plain, "crank_joint")
    _, iv_coupler = _index(plain, "coupler_joint")
    h = 1e-5
    for crank in CRANKS:
        q = _state(mech, crank)
        # the crank's (cos, sin) as Pinocchio stores it
        within(abs(np.arctan2(q[iq_crank + 1], q[iq_crank]) - crank), 1e-10, "crank angle")
        cp_p, rk_p, _ = fourbar.closed_form(crank + h)
        cp_m, rk_m, _ = fourbar.closed_form(crank - h)
        d_rocker, d_coupler = (rk_p - rk_m) / (2 * h), (cp_p - cp_m) / (2 * h)
        rate = 0.7
        v = mech.velocity_from_motors(q, [rate])
        assert v[iv_rocker] == pytest.approx(rate, abs=1e-12)  # the motor's own rate (round-off)
        within(abs(v[iv_crank] - rate / d_rocker), 1e-9, "crank rate")
        within(abs(v[iv_coupler] - d_coupler * rate / d_rocker), 1e-9, "coupler rate")


def test_motor_power_balance_and_inverse_of_forward_dynamics(machine, rng):
    """Forward dynamics under a rocker torque: the power balance v . (M a + h) = tau w with
    M, h from the plain model and w the rocker's v entry; then inverse dynamics of that
    motion gives tau back. Bounds 1e-12 (W, N m): the proximal solver's accuracy setting
    (1e-12), which bounds the closure's error and so the closure forces' work; measured
    2.6e-15 and 2.2e-14 (round-off of ~10 N m terms)."""
    mech, plain = machine
    data = plain.createData()
    _, iv = _index(plain, "rocker_joint")
    for crank in CRANKS:
        q = _state(mech, crank)
        v = mech.velocity_from_motors(q, [rng.uniform(-1.0, 1.0)])
        tau = rng.uniform(-2.0, 2.0)
        a = mech.forward_dynamics(q, v, [tau])
        m = pin.crba(plain, data, q)
        m = np.triu(m) + np.triu(m, 1).T
        nle = pin.nonLinearEffects(plain, data, q, v)
        within(abs(v @ (m @ a + nle) - tau * v[iv]), 1e-12, "motor power")
        # the task's acceleration of that motion (J_task a + J_task_dot v), and back
        task_acc = mech.task_jacobian(q) @ a + mech.task_bias(q, v)
        back = mech.inverse_dynamics(q, v, task_acc)
        within(abs(back.tau[0] - tau), 1e-12, "inverse of forward")
