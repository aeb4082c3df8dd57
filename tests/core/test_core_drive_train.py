"""The drive train (issue 20, point 7, the core's part): armature, damping, joint springs and
gear ratios in forward and inverse dynamics, the plant and the energy.

References, independent of hexarot's dynamics code: the KKT system of the constrained
Lagrange equations assembled by hand in numpy from Pinocchio's CRBA and RNEA of the model
*without* the drive train (the armature added to the diagonal, the passive forces and the
gears written out here), and the energy balance of a simulated free motion (the energy lost
equals the integral of the damping's power)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from core_fourbar import DRIVE, GEAR, write

from hexarot import core
from hexarot.core.fast import ConstrainedDynamics
from hexarot.core.simulation import simulate_mechanism
from hexarot.errors import DescriptionError

#: a dense KKT solve in numpy against Pinocchio's proximal one at mu = 1e-12: measured
#: 3e-14 (relative to |a| ~ 10); bound 1e3 x eps x cond(KKT) ~ 1e-11
KKT_TOL = 1e-11


@pytest.fixture()
def pair(tmp_path):
    (tmp_path / "bare").mkdir()
    (tmp_path / "driven").mkdir()
    bare = core.load_mechanism(write(tmp_path / "bare"))
    driven = core.load_mechanism(write(tmp_path / "driven", joint_dynamics=DRIVE,
                                       gear={"crank_joint": GEAR}))
    return bare, driven


def _kkt(bare, q, v, tau_motor):
    """``a`` from [M + diag(arm), J^T; J, 0] [a; -lambda] = [S^T G tau + f_p - h; -Jdot v],
    on the model without the drive train."""
    model = bare.model
    data = model.createData()
    m = pin.crba(model, data, q)
    m = np.triu(m) + np.triu(m, 1).T
    h = pin.rnea(model, model.createData(), q, v, np.zeros(model.nv))
    arm, damp, stiff, ref = np.zeros(model.nv), np.zeros(model.nv), {}, {}
    for name, p in DRIVE.items():
        j = model.joints[model.getJointId(name)]
        arm[j.idx_v] = p.get("armature", 0.0)
        damp[j.idx_v] = p.get("damping", 0.0)
        if "stiffness" in p:
            stiff[j.idx_v], ref[j.idx_v] = p["stiffness"], (j.idx_q, p["springref"])
    f = -damp * v
    for iv, k in stiff.items():
        iq, r = ref[iv]
        f[iv] -= k * (q[iq] - r)
    g = np.zeros(model.nv)
    g[model.joints[model.getJointId("crank_joint")].idx_v] = GEAR * tau_motor[0]
    jac = bare.closure_jacobian(q)
    jdot_v = bare.closure_bias(q, v)
    nc = jac.shape[0]
    kkt = np.block([[m + np.diag(arm), jac.T], [jac, np.zeros((nc, nc))]])
    sol = np.linalg.lstsq(kkt, np.concatenate([g + f - h, -jdot_v]), rcond=1e-12)[0]
    return sol[:model.nv]


def test_forward_dynamics_is_the_hand_written_kkt(pair, rng):
    bare, driven = pair
    cd = ConstrainedDynamics(driven)
    for _ in range(5):
        q = driven.assemble([rng.uniform(-1.0, 1.5)])
        v = driven.velocity_from_motors(q, [rng.uniform(-3, 3)])
        tau = np.array([rng.uniform(-2, 2)])
        ref = _kkt(bare, q, v, tau)
        scale = max(1.0, float(np.abs(ref).max()))
        np.testing.assert_allclose(driven.forward_dynamics(q, v, tau), ref, rtol=0,
                                   atol=KKT_TOL * scale)
        np.testing.assert_allclose(cd.acceleration(q, v, tau), ref, rtol=0,
                                   atol=KKT_TOL * scale)
        a0, g = cd.affine(q, v)
        np.testing.assert_allclose(a0 + g @ tau, ref, rtol=0, atol=KKT_TOL * scale)
        # the drive train is really in it: without it the accelerations differ
        assert float(np.abs(bare.forward_dynamics(q, v, tau) - ref).max()) > 1e-3 * scale


def test_inverse_dynamics_inverts_it(pair):
    _, driven = pair
    q = driven.assemble([0.7])
    v = driven.velocity_from_motors(q, [1.3])
    tau = np.array([0.9])
    # the task acceleration a motor torque gives, back to that torque
    a = driven.forward_dynamics(q, v, tau)
    acc = driven.task_jacobian(q) @ a + driven.task_bias(q, v)
    res = driven.inverse_dynamics(q, v, acc)
    # (a dense least-squares solve of a well-conditioned 1-dof system: measured 4e-15)
    np.testing.assert_allclose(res.tau, tau, rtol=1e-10)


def test_the_energy_lost_is_the_dampings_work(pair):
    _, driven = pair
    q0 = driven.assemble([0.9])
    v0 = driven.velocity_from_motors(q0, [4.0])
    run = simulate_mechanism(driven, q0, v0, duration=1.0, dt=5e-4, integrator="rk4")
    assert run.ok
    damping = driven.drive.damping
    power = np.einsum("ij,j,ij->i", run.v, damping, run.v)  # v^T D v >= 0
    lost = np.concatenate([[0.0], np.cumsum(0.5 * (power[1:] + power[:-1]) * np.diff(run.t))])
    energy = run.kinetic + run.potential
    # trapezoid error ~ dt^2 / 12 |P''| T: measured 1e-7 J of 0.5 J dissipated; bound 1e-5
    assert float(lost[-1]) > 0.1
    np.testing.assert_allclose(energy - energy[0], -lost, rtol=0, atol=1e-5)


def test_the_description_round_trips_and_refuses_nonsense(pair, tmp_path):
    _, driven = pair
    d = core.description_to_dict(driven.description)
    assert d["gear"] == {"crank_joint": GEAR} and d["joint_dynamics"] == DRIVE
    crank = driven.model.joints[driven.model.getJointId("crank_joint")].idx_v
    assert driven.model.armature[crank] == 0.02 and driven.drive.gear.tolist() == [GEAR]
    bad = [({"joint_dynamics": {"crank_jiont": {"damping": 1.0}}},
            r"joint_dynamics names joint 'crank_jiont'.*did you mean \['crank_joint'"),
           ({"joint_dynamics": {"crank_joint": {"damping": -1.0}}}, r"\['damping'\] must be "),
           ({"joint_dynamics": {"crank_joint": {"friction": 1.0}}}, r"unknown fields "
                                                                    r"\['friction'\]"),
           ({"gear": {"rocker_joint": 2.0}}, r"\['rocker_joint'\] are not.*crank_joint"),
           ({"gear": {"crank_joint": 0.0}}, r"nonzero")]
    for k, (change, match) in enumerate(bad):
        (tmp_path / f"b{k}").mkdir()
        with pytest.raises(DescriptionError, match=match):
            core.load_mechanism(write(tmp_path / f"b{k}", **change))
