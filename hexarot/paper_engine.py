"""The paper's studies on the one engine: the paper machine as data (``hexarot.load()``'s
generic :class:`~hexarot.core.Mechanism`), its laws the core's with the paper's gains, its
names and its workspace event, run by :func:`hexarot.control.mechanism_loop.
run_mechanism_loop`. A layer that names and arranges: it computes nothing the core does.

* the laws (:func:`engine_controller`): the sliding-mode law with the paper's ``Lambda``,
  ``K``, ``Phi`` and switching; the computed torque with the boundary layer's PD; the motor
  PD with gains on the diagonal of the motor-space inertia at the nominal pose (the paper's
  :class:`~hexarot.control.MotorPDController`); the robust laws with their own gains; the
  controller measures the state, or the (noisy) pose through its own IK where the paper's
  measured the pose;
* the plant's projection holds the platform (``projection="task"``, the paper plant's
  scheme), closure checks every 200 steps, the run's names those of eq. (1);
* the workspace event (:func:`reach_scan`): a leg at its reach limit, the 6-RUS family's
  closed form.

:func:`run_scenario_engine` takes :func:`hexarot.studies.run_scenario`'s arguments and gives
its result; ``benchmarks/bench_one_engine_report.py`` compares the two on the report's runs.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from .errors import InvalidInputError

__all__ = ["engine_controller", "reach_scan", "run_scenario_engine"]


def reach_scan(geometry, period: float):
    """The workspace event of the block scans: the first sample whose pose puts a leg at
    its reach limit (:func:`hexarot.simulation.reach_event`)."""
    from .simulation import reach_event

    def scan(t, poses):
        hit = reach_event(geometry, poses, float(t[0]), period)
        return None if hit is None else (hit[0], hit[1], "workspace")
    return scan


def _motor_pd_gains(robot):
    """The paper's motor PD gains: the boundary layer's PD on the diagonal of the nominal
    model's motor-space inertia at the nominal pose."""
    from .control.computed_torque import ComputedTorqueGains
    from .control.motor_pd import motor_space_inertia

    ref, inertia = ComputedTorqueGains(), np.diag(motor_space_inertia(robot))
    return ref.kp * inertia, ref.kd * inertia


def engine_controller(kind: str, robot, switching: str = "sat", gains=None,
                      torque_limit: float | None = None, measure: str = "state"):
    """The core law ``kind`` (:data:`hexarot.studies.CONTROLLERS`) on ``robot.mechanism``
    with the paper's gains (module docstring)."""
    from .control import SlidingModeGains
    from .control import mechanism as cm

    mech = robot.mechanism
    limit = None if torque_limit is None else np.full(6, float(torque_limit))
    if kind == "smc":
        g = gains or SlidingModeGains()
        return cm.TaskSlidingMode(mech, lam=g.lam_vec, k=g.k_vec, phi=g.phi,
                                  switching=switching, measure=measure, torque_limit=limit)
    if kind == "ctc":
        kp, kd = (2000.0, 210.0) if gains is None else (
            float(x[0]) for x in gains.equivalent_pd())
        return cm.TaskComputedTorque(mech, kp=kp, kd=kd, measure=measure, torque_limit=limit)
    if kind == "pd":
        kp, kd = _motor_pd_gains(robot)
        return cm.JointPD(mech, kp=kp, kd=kd, measure=measure, torque_limit=limit)
    if kind == "sta":
        return cm.TaskSuperTwisting(mech, measure=measure, torque_limit=limit)
    if kind == "ismc":
        return cm.TaskIntegralSlidingMode(mech, measure=measure, torque_limit=limit)
    raise InvalidInputError(f"unknown controller {kind!r}; available are "
                            "['smc', 'ctc', 'pd', 'sta', 'ismc']")


def run_scenario_engine(scenario, plant=None, model=None, controller: str = "smc",
                        switching: str = "sat", gains=None, duration: float | None = None,
                        rate: float | None = 1000.0, integrator: str = "ab2",
                        torque_limit: float | None = None, progress=None, pose_noise=0.0,
                        rate_noise=0.0, seed: int = 0, delay: int = 0, damping=0.0,
                        stop=None, sink=None):
    """:func:`hexarot.studies.run_scenario` on the one engine (module docstring)."""
    from .control.mechanism import TaskTrajectory
    from .control.mechanism_loop import run_mechanism_loop
    from .robot import load
    from .run_data import PAPER_MOTORS, POSE_NAMES
    from .studies import _scenario

    sc = _scenario(scenario)
    model = load() if model is None else model
    plant = model if plant is None else plant
    noisy = pose_noise > 0 or rate_noise > 0
    same_kinematics = plant.geometry.lower_link_length == model.geometry.lower_link_length \
        and plant.geometry.upper_link_length == model.geometry.upper_link_length
    law = engine_controller(controller, model, switching, gains, torque_limit,
                            measure="task" if noisy or not same_kinematics else "state")
    traj = sc.trajectory
    trajectory = TaskTrajectory(lambda t: traj(t), 6, vectorized=True)
    mech = plant.mechanism
    q0 = plant.to_pinocchio(plant.configuration(sc.pose0))
    period = 1e-3 if rate is None else 1.0 / rate
    res = run_mechanism_loop(
        mech, law, sc.duration if duration is None else duration, rate=rate,
        trajectory=trajectory, q0=q0, integrator=integrator, damping=damping,
        check_every=200, progress=progress, sink=sink, stop=stop, pose_noise=pose_noise,
        rate_noise=rate_noise, seed=seed, delay=delay, projection="task",
        events=(reach_scan(plant.geometry, period),),
        info={"task_names": POSE_NAMES, "motor_names": PAPER_MOTORS, "plant": "hexarot",
              "platform_mass": plant.geometry.platform_mass, "model": None,
              "plant_mass": None, "model_mass": None})
    res.info.update(scenario=sc.name, model_platform_mass=model.geometry.platform_mass)
    if res.cause == "singularity":  # (the paper's words for the event)
        res = dataclasses.replace(res, status=(
            f"the platform crossed a parallel singularity at t = {res.failure_time:.4f} s "
            "(det B_bar changed sign)"))
    return res
