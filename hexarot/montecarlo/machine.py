"""The Monte-Carlo on a machine of one's own (``hexarot montecarlo STUDY --machine FILE``): the
paper's study scaled to the machine (:mod:`hexarot.study_scaling`), the controller on the
machine's nominal model with its derived gains (:mod:`hexarot.machine_control`), each plant
drawn about the machine's own values on the one engine.

The draws are :func:`hexarot.montecarlo.draw`'s (the same generator per run), read on the
machine:

* ``platform_mass`` (kg): the task frame's body's mass (its inertia about its centre of mass
  scaled with it and by ``platform_inertia_scale``), ``com_offset_x``/``_y`` (m) its centre of
  mass moved along the task frame's x and y;
* ``lower_link_mass``/``upper_link_mass``: the paper's draws give each link type a factor;
  every body carried by a motor (a crank, an arm, a piston) takes the lower factor, every
  other body but the platform the upper one; the table records the machine's masses (leg 1's
  motor-side and other body);
* ``lower_link_length``/``upper_link_length``: a rotary 6-RUS file's crank and rod lengths
  plus the drawn offsets (the plant rebuilt from its description); on any other machine the
  set's ``link_length`` must be 0 (the kinematics of a URDF are not scaled here);
* ``damping`` (N m s/rad or N s/m): viscous friction on the motors' joints (the paper's
  machine has it on every joint; a light passive joint under the same friction is a stiff
  mode, 1e-5 s on the Delta's rod spins, that an explicit 1 ms step cannot integrate);
* ``pose_noise``, ``rate_noise``, ``delay``: as on the paper's machine.

:func:`machine_uncertainty` gives the set scaled to the machine: masses from the machine's
platform to 10x it, the centre-of-mass offset and length offsets times the machine's size, the
friction times its motors' torque over the paper's 200 N m.
"""

from __future__ import annotations

import dataclasses
import time

import numpy as np
import pinocchio as pin

from ..errors import HexarotError, InvalidInputError, OutputError
from ..geometry import DEFAULT_GEOMETRY
from .case import _worker_name
from .rows import failed_row, run_row
from .sampling import RunParams, UncertaintySet

__all__ = ["machine_uncertainty", "machine_params", "machine_plant", "run_machine_case"]

#: the paper machine's motors (N m), against which a machine's friction is scaled
PAPER_MOTOR_TORQUE = 200.0


def _platform_joint(mech) -> int:
    return mech.model.frames[mech.task_frame_id].parentJoint


def _motor_side(mech) -> set[int]:
    """The joints whose bodies a motor carries (the actuated joints)."""
    return {mech.model.getJointId(n) for n in mech.actuated_joints}


def _nominal_masses(mech) -> tuple[float, float, float]:
    """(platform, leg 1's motor-side body, the first other body) masses, kg."""
    model, plat, motor = mech.model, _platform_joint(mech), _motor_side(mech)
    lower = model.inertias[min(motor)].mass
    others = [j for j in range(1, model.njoints) if j != plat and j not in motor
              and model.inertias[j].mass > 1e-5]
    upper = model.inertias[others[0]].mass if others else 0.0
    return model.inertias[plat].mass, float(lower), float(upper)


def machine_uncertainty(mech, **given) -> UncertaintySet:
    """The uncertainty set scaled to ``mech`` (module docstring); ``given`` fields (and
    ``labels``) as :class:`UncertaintySet` takes them override."""
    from ..machine_control import motor_torque_limit
    from ..study_scaling import machine_study_scale

    k = machine_study_scale(mech)
    m0 = _nominal_masses(mech)[0]
    limit = motor_torque_limit(mech)
    torque = PAPER_MOTOR_TORQUE if limit is None else float(np.max(limit))
    paper = UncertaintySet()
    defaults = {
        "platform_mass": (m0, 10.0 * m0),
        "com_offset": paper.com_offset * k,
        "link_length": paper.link_length * k if getattr(mech, "rus6", None) is not None
        else 0.0,
        "damping": tuple(d * torque / PAPER_MOTOR_TORQUE for d in paper.damping),
    }
    labels = given.pop("labels", None)
    return UncertaintySet(**(defaults | given), labels=labels)


def machine_params(mech, p: RunParams) -> RunParams:
    """The draw ``p`` (:func:`hexarot.montecarlo.draw`) read on ``mech``: link masses and
    lengths as the machine's (module docstring)."""
    g = DEFAULT_GEOMETRY
    _, lower, upper = _nominal_masses(mech)
    desc = getattr(mech, "rus6", None)
    dl = (p.lower_link_length - g.lower_link_length, p.upper_link_length - g.upper_link_length)
    if desc is None:
        if max(abs(dl[0]), abs(dl[1])) > 1e-15:
            raise InvalidInputError(
                f"link length offsets are drawn for {mech.name!r}, which is not a rotary "
                "6-RUS file: its URDF's lengths are not rescaled here; give --link-length 0")
        lengths = (0.0, 0.0)
    else:
        lengths = (desc.crank_length[0] + dl[0], desc.rod_length[0] + dl[1])
    return dataclasses.replace(
        p, lower_link_mass=lower * p.lower_link_mass / g.lower_link_mass,
        upper_link_mass=upper * p.upper_link_mass / g.upper_link_mass,
        lower_link_length=lengths[0], upper_link_length=lengths[1])


def machine_plant(mech, p: RunParams, load):
    """The plant of the draw ``p`` (read on the machine by :func:`machine_params`): a fresh
    Mechanism from ``load()`` (a rotary 6-RUS rebuilt with the drawn lengths), its bodies'
    inertias set to the draw."""
    desc = getattr(mech, "rus6", None)
    if desc is not None and (p.lower_link_length, p.upper_link_length) != (
            desc.crank_length[0], desc.rod_length[0]):
        from .. import rus6

        dc = p.lower_link_length - desc.crank_length[0]
        dr = p.upper_link_length - desc.rod_length[0]
        plant = rus6.build(dataclasses.replace(
            desc, crank_length=tuple(c + dc for c in desc.crank_length),
            rod_length=tuple(r + dr for r in desc.rod_length)))
    else:
        plant = load()
    model = plant.model
    plat, motor = _platform_joint(plant), _motor_side(plant)
    _, lower0, upper0 = _nominal_masses(plant)
    f_lower = p.lower_link_mass / lower0 if lower0 else 1.0
    f_upper = p.upper_link_mass / upper0 if upper0 else 1.0
    frame = model.frames[plant.task_frame_id].placement  # (the task frame in its body)
    for j in range(1, model.njoints):
        body = model.inertias[j]
        if j == plat:
            f = p.platform_mass / body.mass
            com = body.lever + frame.rotation @ np.array([p.com_offset_x, p.com_offset_y, 0.0])
            model.inertias[j] = pin.Inertia(p.platform_mass, com,
                                            body.inertia * f * p.platform_inertia_scale)
        else:
            f = f_lower if j in motor else f_upper
            model.inertias[j] = pin.Inertia(body.mass * f, body.lever, body.inertia * f)
    return plant


def _motor_damping(mech, p: RunParams) -> np.ndarray:
    """The draw's friction on the motors' velocity entries, none elsewhere."""
    d = np.zeros(mech.model.nv)
    d[np.asarray(mech.actuated_v)] = p.damping
    return d


def run_machine_case(machine: str, scenario, controller: str, params: RunParams,
                     duration: float | None = None, torque_limit: float | None = None,
                     stop=None, study_scale: float | None = None) -> dict:
    """One run of the machine Monte-Carlo (the signature of :func:`hexarot.montecarlo.
    run_case` after ``machine``, a file hexarot reads; picklable through
    ``functools.partial``): the study ``scenario`` scaled to the machine, ``controller`` on
    its nominal model measuring the (noisy) task, driving the drawn plant at 1 kHz (ab2);
    ``torque_limit`` N m (None: the file's motors'); ``study_scale`` the study's positions'
    factor (None: the machine's size against the paper's). Returns the row."""
    from ..control.mechanism_loop import run_mechanism_loop
    from ..machine_control import machine_controller
    from ..machine_files import load_machine
    from ..run_summary import summarize
    from ..study_scaling import scaled_study

    start = time.perf_counter()
    name = getattr(scenario, "name", scenario)
    try:
        model = load_machine(machine)
        motion = scaled_study(model, name, study_scale)
        d = motion.duration if duration is None else float(duration)
        plant = machine_plant(model, params, lambda: load_machine(machine))
        ctrl, _ = machine_controller(model, controller, 1000.0, motion, d, torque_limit,
                                     measure="task")
        q0 = plant.inverse_kinematics(motion.start, return_configuration=True)[1]
        res = run_mechanism_loop(plant, ctrl, d, trajectory=motion.trajectory, q0=q0,
                                 integrator="ab2", damping=_motor_damping(plant, params),
                                 pose_noise=params.pose_noise, rate_noise=params.rate_noise,
                                 seed=params.noise_seed, delay=params.delay, stop=stop)
    except OutputError:
        raise
    except HexarotError as exc:
        return failed_row(params, exc, time.perf_counter() - start, _worker_name())
    return run_row(params, res, summarize(res, motion.study(d)), time.perf_counter() - start,
                   _worker_name())
