"""check_state (and the dynamics that call it) refuse a velocity that leaves the closure
manifold and accept one on it, the closure rate judged by an independent reference: a
central difference of the closure residual along v, ``(r(q + h v) - r(q - h v)) / 2h``
(``+`` Pinocchio's integrate), the residual ``p_a - p_b`` of the sidecar's frames read from
a Pinocchio Data of this test's own.

Accuracy of the reference (h = 1e-5, links ~0.1-0.4 m, |v| ~ 1): truncation h^2 |r'''| / 6
~ 1e-11 m/s, round-off eps |p| / h ~ 1e-11 m/s, so ~1e-10 at most: four orders under the
manifold tolerance (1e-6 m/s), which is why the tests can sit at 0.5x and 2x of it."""

from __future__ import annotations

import core_fourbar as fourbar
import numpy as np
import pinocchio as pin
import pytest
from conftest import within

import hexarot
import hexarot.core as core

H = 1e-5
#: the reference's own error bound (see the module docstring: ~1e-10 derived; x10 margin)
FD_TOL = 1e-9


@pytest.fixture(scope="module", params=["fourbar", "rssr"])
def mech(request, tmp_path_factory):
    write = {"fourbar": fourbar.write, "rssr": fourbar.write_rssr}[request.param]
    return core.load_mechanism(write(tmp_path_factory.mktemp(request.param)))


def _residual(mech, q: np.ndarray) -> np.ndarray:
    """p_a - p_b (world) of every closure, from its frame names (all point_3d here)."""
    model = mech.model
    data = model.createData()
    pin.framesForwardKinematics(model, data, q)
    out = []
    for c in mech.description.closures:
        assert c.type == "point_3d"
        fa, fb = model.getFrameId(c.frame_a), model.getFrameId(c.frame_b)
        out.append(data.oMf[fa].translation - data.oMf[fb].translation)
    return np.concatenate(out)


def _rate(mech, q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """The closure residual's rate along v: a central difference on the configuration space."""
    model = mech.model
    return (_residual(mech, pin.integrate(model, q, H * v))
            - _residual(mech, pin.integrate(model, q, -H * v))) / (2 * H)


def _states(mech, rng, n: int = 3):
    for _ in range(n):
        motors = mech.motor_positions(mech.q_reference) + rng.uniform(-0.2, 0.2,
                                                                        mech.n_actuators)
        yield mech.assemble(motors)


def test_velocity_off_the_manifold_is_refused(mech, rng):
    tol = mech.manifold_tolerance
    nv = mech.model.nv
    task0 = np.zeros(mech.task.size)
    for q in _states(mech, rng):
        within(np.abs(_residual(mech, q)).max(), 1e-10, "assembled")  # assemble stops at 1e-12
        # the closure Jacobian by the reference, column by column; its null space is the
        # tangent space of the manifold (rank cut 1e-6 relative: the planar four-bar's
        # out-of-plane row is 0 exactly, the real rows O(0.1))
        jac = np.column_stack([_rate(mech, q, e) for e in np.eye(nv)])
        _, s, vt = np.linalg.svd(jac)
        null = vt[int(np.sum(s > 1e-6 * s[0])):]
        v = rng.normal(size=nv)
        v_on = null.T @ (null @ v)  # v projected on the manifold's tangent space
        off = v - v_on  # its normal part: a closure rate of its own
        within(np.abs(_rate(mech, q, v_on)).max(), FD_TOL, "projected v on the manifold")
        mech.check_state(q, v_on)  # accepted
        unit = off / np.abs(_rate(mech, q, off)).max()  # closure rate 1 (max norm)
        for k in (0.5, 2.0, 1e3):  # closure rate k x the tolerance, +- the reference's error
            v_k = v_on + k * tol * unit
            rate = np.abs(_rate(mech, q, v_k)).max()
            assert abs(rate - k * tol) < FD_TOL
            if k < 1:
                mech.check_state(q, v_k)
                continue
            with pytest.raises(hexarot.InvalidInputError, match="velocity residual"):
                mech.check_state(q, v_k)
            with pytest.raises(hexarot.InvalidInputError, match="off the closure manifold"):
                mech.inverse_dynamics(q, v_k, task0)
