"""The public API refuses bad input with a typed error, never an untyped crash or a NaN."""

from __future__ import annotations

import numpy as np
import pytest

import hexarot
from hexarot.control import MotorPDGains, SlidingModeController
from hexarot.geometry import Geometry
from hexarot.trajectories import Circle, Quintic

NAN6 = np.full(6, np.nan)
HOME = hexarot.NOMINAL_POSE


def _calls(robot):
    q, qdot = robot.state(HOME, np.zeros(6))
    ctrl = SlidingModeController(robot, Circle())
    return {
        "load platform_mass text": lambda: hexarot.load(platform_mass="six"),
        "load platform_mass negative": lambda: hexarot.load(platform_mass=-1.0),
        "load description and mass": lambda: hexarot.load(description="robot_description",
                                                          platform_mass=60.0),
        "geometry text": lambda: Geometry(base_radius="0.1"),
        "geometry negative gravity": lambda: Geometry(gravity=-9.81),
        "geometry elbow bool": lambda: Geometry(elbow=True),
        "quintic zero duration": lambda: Quintic(duration=0.0),
        "motor pd negative gains": lambda: MotorPDGains(kp=(-1.0,) * 6),
        "motor pd short gains": lambda: MotorPDGains(kp=(1.0,) * 3),
        "ik nan": lambda: robot.inverse_kinematics(NAN6),
        "fk short": lambda: robot.forward_kinematics(np.zeros(5)),
        "dependent rates short": lambda: robot.dependent_rates(q, np.zeros(5)),
        "dependent acc short rate": lambda: robot.dependent_accelerations(q, np.zeros(5),
                                                                          np.zeros(6)),
        "forward dynamics nan": lambda: robot.forward_dynamics(HOME, np.zeros(6), NAN6),
        "constrained fd short tau": lambda: robot.constrained_forward_dynamics(q, qdot,
                                                                               np.zeros(5)),
        "constrained fd nan tau": lambda: robot.constrained_forward_dynamics(q, qdot, NAN6),
        "inverse dynamics short": lambda: robot.inverse_dynamics(HOME, np.zeros(6), np.zeros(3)),
        "closed loop dt zero": lambda: hexarot.run_closed_loop(robot, ctrl, 0.1, dt=0.0),
        "closed loop check_every zero": lambda: hexarot.run_closed_loop(robot, ctrl, 0.1,
                                                                        check_every=0),
        "closed loop negative noise": lambda: hexarot.run_closed_loop(robot, ctrl, 0.1,
                                                                      pose_noise=-1.0),
        "scenario not a name": lambda: hexarot.run_scenario(123),
        "scenario unknown": lambda: hexarot.run_scenario("square"),
        "plant bad integrator": lambda: hexarot.Plant(robot, integrator="euler"),
        "simulate negative duration": lambda: hexarot.simulate(robot, HOME,
                                                               lambda t, p: np.zeros(6), -1.0),
    }


def pytest_generate_tests(metafunc):  # noqa: D103 - parametrise over the names above
    if "case" in metafunc.fixturenames:
        names = list(_calls(hexarot.load()).keys())
        metafunc.parametrize("case", names)


def test_bad_input_raises_a_typed_error(robot, case):
    with pytest.raises(hexarot.HexarotError):
        _calls(robot)[case]()


def test_a_nan_wrench_stops_the_run_as_a_divergence(robot):
    ctrl = SlidingModeController(robot, Circle())
    res = hexarot.run_closed_loop(robot, ctrl, 0.05, wrench=lambda t: NAN6)
    assert not res.ok and res.cause in ("divergence", "model")
    assert "singularity" not in res.status


def test_plant_refuses_a_nan_or_short_torque(robot):
    plant = hexarot.Plant(robot)
    plant.reset(HOME)
    for tau in (NAN6, np.zeros(5)):
        with pytest.raises(hexarot.InvalidInputError):
            plant.step(tau)
