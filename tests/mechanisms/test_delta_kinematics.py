"""The Delta generator's closed-form kinematics against Pinocchio on its own URDF."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from _mech import generated

from hexarot.errors import InvalidInputError, UnreachablePoseError
from hexarot.mechanisms import delta

G = delta.DEFAULT_GEOMETRY
#: Closure residual bound after the closed-form IK. The motor angle comes from acos, whose
#: error eps / sin(acos(x)) is amplified near the reach limit, but the closure residual is
#: the rod-length error |A(theta) - P| - l, whose derivative in theta is sqrt(E^2+F^2)
#: sin(acos(x)) / (2 l): the product stays ~eps * 2 L = 2.3e-16 m. With ~20 further
#: operations on lengths <= 1.5 m: ~1e-14 m. Measured worst: ~1e-15 m. Bound 1e-12 m.
CLOSE_TOL = 1e-12


@pytest.fixture(scope="module")
def mach(tmp_path_factory):
    return generated(tmp_path_factory, "delta")[1]


def random_positions(rng, n=20):
    """Platform positions in a box of the workspace (every draw is reachable, checked)."""
    p = rng.uniform([-0.4, -0.4, -1.5], [0.4, 0.4, -0.8], size=(n, 3))
    assert delta.reachable(p).all()
    return p


def test_closed_form_ik_round_trip_closes_every_loop(mach, rng):
    worst = 0.0
    for p in random_positions(rng):
        q = mach.q(delta.configuration(p))
        worst = max(worst, mach.residuals(q).max())
        pin.framesForwardKinematics(mach.model, mach.data, q)
        placement = mach.data.oMf[mach.frame("platform")]
        # exact by construction: the platform hangs from three prismatic joints along the world
        # axes with zero offsets, so its placement only adds exact zeros and multiplies by 1
        assert np.array_equal(placement.translation, p)
        assert np.array_equal(placement.rotation, np.eye(3))  # level by construction
    assert worst < CLOSE_TOL, worst


def test_rod_spins_are_idle(mach, rng):
    """Any spin of any rod about its own axis keeps every loop closed."""
    for p in random_positions(rng, 5):
        values = delta.configuration(p)
        for i in (1, 2, 3):
            for s in "ab":
                values[f"rod{i}{s}_z"] = rng.uniform(-np.pi, np.pi)
        # the spin rotates the rod about the line through the closure point: the residual is
        # unchanged to round-off (lever 1.244 m x eps): same bound as the IK round trip
        assert mach.residuals(mach.q(values)).max() < CLOSE_TOL


def test_motor_angles_put_each_elbow_at_rod_length(mach, rng):
    """Vectorised motor_angles: with only the motors and the platform position set (rods at
    0), Pinocchio's mid-elbow (between the two rod sockets) is at l from the mid platform
    point, outward of the motor axis (the branch chosen)."""
    m, d = mach.model, mach.data
    positions = random_positions(rng)
    theta = delta.motor_angles(positions)
    assert theta.shape == (len(positions), 3)
    for p, th in zip(positions, theta, strict=True):
        values = dict(zip(delta.POSITION_JOINTS, p, strict=True))
        values.update({f"motor{i + 1}": th[i] for i in range(3)})
        pin.framesForwardKinematics(m, d, mach.q(values))
        for i in (1, 2, 3):
            elbow = sum(d.oMi[m.getJointId(f"rod{i}{s}_x")].translation for s in "ab") / 2
            plat = sum(d.oMf[mach.frame(f"platform_{i}{s}")].translation for s in "ab") / 2
            assert abs(np.linalg.norm(elbow - plat) - G.rod_length) < CLOSE_TOL
            radial = np.hypot(elbow[0], elbow[1])
            assert radial > G.base_offset  # elbow outward
    assert np.abs(theta).max() < np.pi / 2  # inside the motor range of the URDF


def test_reference_is_the_cited_position():
    q = delta.sidecar_dict()["reference_configuration"]
    assert [q[j] for j in delta.POSITION_JOINTS] == delta.REFERENCE_POSITION.tolist()
    # symmetric reference: the three motors equal (15.23 deg for the cited dimensions)
    motors = [q[j] for j in delta.ACTUATED_JOINTS]
    # the legs differ only by their radial unit vectors (cos, sin of 0, 120, 240 deg: <= 1 ulp
    # each), i.e. by ~2-ulp relative perturbations of E, F, G; theta = atan2(F, E) - acos(G /
    # r) moves by <= 3 eps for those (measured over 2000 such perturbations at the
    # reference): ptp <= 6.7e-16; bound 2e-15 = 9 eps (measured: 0, the three are equal)
    assert np.ptp(motors) < 2e-15 and np.degrees(motors[0]) == pytest.approx(15.234, abs=1e-3)


def test_unreachable_and_bad_shapes_are_typed_errors():
    with pytest.raises(UnreachablePoseError, match="leg") as info:
        delta.motor_angles([[0.0, 0.0, -1.0], [0.0, 0.0, -3.0]])
    assert info.value.leg in (1, 2, 3) and info.value.excess > 0
    assert not delta.reachable([0.0, 0.0, -3.0])
    with pytest.raises(InvalidInputError, match="shape"):
        delta.motor_angles([0.0, -1.0])
    with pytest.raises(InvalidInputError, match="non-finite"):
        delta.motor_angles([0.0, np.inf, -1.0])
    with pytest.raises(InvalidInputError, match="one position"):
        delta.configuration(np.zeros((2, 3)))
