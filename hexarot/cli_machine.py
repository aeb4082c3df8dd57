"""``hexarot simulate --machine FILE [--path MOTION.csv]``: a run of one's own machine on the
one engine, with the same files, summary and figures as a paper study.

The machine is any file :mod:`hexarot.machine_files` reads (by content); the motion a CSV of
task poses over time (:mod:`hexarot.motion_files`: interpolated by a clamped cubic spline),
or, without one, holding the machine's reference pose. The plant starts at rest at the path's
first pose (inverse kinematics from the reference configuration).
"""

from __future__ import annotations

import contextlib
import sys
from pathlib import Path

import numpy as np

from .cli_run import EXIT_USAGE, Interrupts, finish_run, run_progress
from .errors import HexarotError

__all__ = ["simulate_machine", "animate_machine", "view_machine", "load_task_machine"]

def load_task_machine(args, command: str):
    """The machine of ``--machine`` (with ``--task-frame``/``--task-coordinates`` for files
    that name no task), or None after saying on stderr that it has no task."""
    from .machine_files import load_machine

    mech = load_machine(args.machine, args.task_frame, args.task_coordinates)
    if mech.task is None:
        print(f"hexarot {command}: error: {args.machine} names no task frame: give "
              "--task-frame FRAME (and --task-coordinates pose or position)", file=sys.stderr)
    return mech if mech.task is not None else None


def _controller(args, mech, motion, duration):
    """The run's controller and the lines that say how it was made
    (:func:`hexarot.machine_control.machine_controller`)."""
    from .machine_control import machine_controller

    return machine_controller(mech, args.controller, args.rate, motion, duration,
                              args.torque_limit, lam=args.lam, k=args.k, phi=args.phi,
                              switching=args.switching)


def _motion(args, mech):
    """The run's :class:`~hexarot.study_scaling.StudyMotion`: the paper's study scaled to the
    machine, the motion file, or (neither) holding the reference pose."""
    from .control.mechanism import TaskTrajectory
    from .motion_files import read_task_path
    from .study_scaling import StudyMotion, scaled_study

    if args.scenario is not None:
        return scaled_study(mech, args.scenario, getattr(args, "study_scale", None))
    if args.path is None:
        x0 = mech.task_coordinates(mech.q_reference)
        duration = getattr(args, "duration", None) or 2.0
        return StudyMotion("hold", TaskTrajectory.constant(x0), duration,
                           min(1.0, 0.25 * duration), x0, 1.0)
    path = read_task_path(args.path, mech.task.names, motion_units(args))
    refuse_other_units(args.path, mech, path.x, consecutive=True)
    duration = getattr(args, "duration", None) or path.duration
    return StudyMotion(Path(args.path).stem, path.trajectory(), duration,
                       min(1.0, 0.25 * duration), path.x[0], 1.0)


#: samples per second at which a motion is checked against the machine before it runs
CHECK_RATE = 200.0


def check_motion(mech, motion, duration) -> None:
    """:func:`check_path` of a run's motion, the refusal saying what the motion is and, for a
    scaled study, how to make it fit."""
    if not motion.paper_study:
        check_path(mech, motion.trajectory, duration)
        return
    check_path(mech, motion.trajectory, duration, what=motion.describe(),
               hint="give --study-scale S to scale it otherwise, or --path with a motion of "
                    "your own; `hexarot workspace FILE` shows the machine's reach")


def check_path(mech, trajectory, duration, what: str = "the motion",
               hint: str = "hexarot ik lists every pose") -> None:
    """Refuse (HexarotError: exit 2) a motion that leaves the machine's workspace, naming the
    first time, the leg and why, as ``hexarot ik`` would: a rotary 6-RUS by its closed form
    every 1 / CHECK_RATE s (rod reach, motor limits, ball cones, near a serial singularity),
    any other machine by its IK every 0.05 s (no assembly, motor limits); or that drives a
    motor faster than the file's speed limit (the URDF's velocity; rates by differences of
    those angles)."""
    from .cli_ik import solve_rows

    closed_form = getattr(mech, "rus6", None) is not None  # (see solve_rows)
    t = np.arange(0.0, duration + 1e-12, 1.0 / (CHECK_RATE if closed_form else 20.0))
    angles, ok, reasons = solve_rows(mech, trajectory.table(t)[0])
    if not ok.all():
        k = int(np.flatnonzero(~ok)[0])
        raise HexarotError(
            f"{what} leaves the workspace of {mech.name!r} at t = {t[k]:.3f} s: "
            f"{reasons[k]}; {hint}; nothing was run")
    speed = np.asarray(mech.model.velocityLimit)[np.asarray(mech.actuated_v)]
    if len(t) < 2:
        return
    rates = np.abs(np.gradient(angles, t, axis=0))
    over = (rates > speed * (1 + 1e-9)) & np.isfinite(speed) & (speed > 0)
    if over.any():
        k, j = (int(i) for i in np.argwhere(over)[0])
        unit = mech.motor_units[j]
        raise HexarotError(
            f"{what} drives {mech.actuated_joints[j]} at {rates[k, j]:.3g} {unit}/s at t = "
            f"{t[k]:.3f} s, beyond its {speed[j]:g} {unit}/s speed limit (the file's "
            f"motor_speed); slow the motion down; nothing was run")


def motion_units(args) -> tuple[str, str]:
    """``--units`` as (length, angle); default (m, rad)."""
    units = tuple(args.units.split(",")) if args.units else ("m", "rad")
    if len(units) != 2:
        raise HexarotError(f"--units {args.units!r}: give a length and an angle unit, e.g. "
                           "mm,deg")
    return units


def refuse_other_units(file, mech, x, consecutive: bool) -> None:
    """Poses in other units than m and rad, refused (HexarotError: exit 2) saying so: a pose
    farther from the reference than the machine's size, the first only and then consecutive
    rows farther apart than that for a path (``consecutive``), every pose for a set of
    poses."""
    from .machine_files import machine_size

    size = machine_size(mech)
    ref = mech.task_coordinates(mech.q_reference)[:3]
    if consecutive:
        gaps = np.linalg.norm(np.diff(np.vstack([ref, x[:, :3]]), axis=0), axis=1)
    else:
        gaps = np.linalg.norm(x[:, :3] - ref, axis=1)
    k = int(np.argmax(gaps))
    if gaps[k] > size:
        where = (f"rows {k} and {k + 1} are" if consecutive and k else
                 f"{'its first pose' if consecutive else f'row {k + 1}'} is")
        apart = " apart" if consecutive and k else " from the reference"
        raise HexarotError(
            f"{file}: {where} {gaps[k]:.4g} m{apart}, more than the machine's size "
            f"({size:.3g} m): are its units m and rad? (give --units, e.g. mm,deg)")


def simulate_machine(args) -> int:
    """The ``--machine`` branch of ``hexarot simulate``."""
    from .control.mechanism_loop import run_mechanism_loop
    from .recording import RunFolder, estimate_bytes

    if args.rate is None:
        print("hexarot simulate: error: --rate continuous is for the paper's machine; a "
              "machine of one's own runs at a sampled rate (Hz)", file=sys.stderr)
        return EXIT_USAGE
    paper_only = [flag for flag, value in (("--platform-mass", args.platform_mass),
                                           ("--offset", args.offset),
                                           ("--masses", args.masses)) if value is not None]
    if paper_only:
        print(f"hexarot simulate: error: {', '.join(paper_only)} change the paper machine's "
              "study; with --machine edit the machine's file (its platform mass) or the "
              "motion (--path)", file=sys.stderr)
        return EXIT_USAGE
    mech = load_task_machine(args, "simulate")
    if mech is None:
        return EXIT_USAGE
    motion = _motion(args, mech)
    name, trajectory = motion.name, motion.trajectory
    duration = args.duration or motion.duration
    check_motion(mech, motion, duration)
    q0 = mech.inverse_kinematics(motion.start, return_configuration=True)[1]
    controller, lines = _controller(args, mech, motion, duration)
    out = args.out or Path("results") / f"{mech.name}_{name}"
    study = motion.study(duration)
    if args.scenario is not None:
        print(f"{motion.describe()}, on {mech.name!r}")
    folder = RunFolder(out, study, need_bytes=estimate_bytes(int(round(duration * args.rate))))
    print(f"simulating {mech.name!r} ({args.machine}) on '{name}' for {duration:g} s: "
          f"controller {controller.name}, rate {args.rate:g} Hz, {args.integrator}")
    for line in lines:
        print(f"  {line}")
    sys.stdout.flush()
    from .cli import _use_agg
    from .figure_pool import figure_pool

    if not args.no_figures:
        _use_agg()  # (for figures drawn here, if the workers cannot draw them)
    with Interrupts() as stop:
        # as the paper's studies: the figures' workers fork before the run and import
        # matplotlib while it goes (hexarot.figure_pool)
        pool = None if args.no_figures else figure_pool()
        with contextlib.nullcontext() if pool is None else pool:
            progress = run_progress(duration)
            run = run_mechanism_loop(mech, controller, duration, rate=args.rate,
                                     trajectory=trajectory, q0=q0,
                                     integrator=args.integrator, sink=folder.sink, stop=stop,
                                     progress=progress)
            return finish_run(folder, run, study.transient, stop, progress,
                              not args.no_figures, pool)


def animate_machine(args) -> int:
    """``hexarot animate --machine FILE [--path CSV] --html OUT``: the machine moving along
    the motion file's poses (sampled at ``--fps`` from the spline; each solved by the
    machine's IK, warm-started), or at rest at its reference, in a self-contained page."""
    from .visualization import write_animation_html

    mech = load_task_machine(args, "animate")
    if mech is None:
        return EXIT_USAGE
    motion = _motion(args, mech)
    trajectory, duration = motion.trajectory, args.duration or motion.duration
    check_motion(mech, motion, duration)
    t = np.arange(0.0, duration + 1e-9, 1.0 / args.fps)
    poses = trajectory.table(t)[0]
    path = write_animation_html(mech, t, poses, args.html, fps=args.fps)
    print(f"wrote {path}: {mech.name!r}, {len(t)} frames over {duration:g} s")
    return 0


def view_machine(args) -> int:
    """``hexarot view --machine FILE [STUDY | --path CSV | --result DIR | --pose ...]``: the
    machine in meshcat at rest at its reference, at one pose, along a study scaled to it or a
    motion file (each pose by its IK), or replaying a ``simulate --machine`` run."""
    from .cli import hold_viewer, load_result
    from .visualization import Viewer

    mech = load_task_machine(args, "view")
    if mech is None:
        return EXIT_USAGE
    given = [name for name, on in (("a study", args.scenario is not None),
                                   ("--path", args.path is not None),
                                   ("--result", args.result is not None),
                                   ("--pose", args.pose is not None)) if on]
    if len(given) > 1:
        print(f"hexarot view: error: give one of a study, --path, --result and --pose, not "
              f"{' and '.join(given)}", file=sys.stderr)
        return EXIT_USAGE
    if args.pose is not None and len(args.pose) != mech.task.size:
        print(f"hexarot view: error: --pose takes the {mech.task.size} task coordinates of "
              f"{mech.name!r}: {' '.join(mech.task.names)}, got {len(args.pose)}",
              file=sys.stderr)
        return EXIT_USAGE
    pose = None
    if args.pose is not None:  # (in --units, checked before any viewer starts)
        from .cli_ik import solve_rows
        from .motion_files import unit_scale

        pose = np.array(args.pose, dtype=float) * unit_scale(motion_units(args), len(args.pose))
        refuse_other_units("--pose", mech, pose[None], consecutive=False)
        _, ok, reasons = solve_rows(mech, pose[None])
        if not ok[0]:
            raise HexarotError(f"--pose is not a pose of {mech.name!r}: {reasons[0]}")
    t = desired = None
    if args.result is not None:
        t, poses, desired = load_result(args.result, mech.task.names)
    elif args.scenario is not None or args.path is not None:
        motion = _motion(args, mech)
        check_motion(mech, motion, motion.duration)
        t = np.arange(0.0, motion.duration + 1e-9, 1.0 / 30.0)
        poses = desired = motion.trajectory.table(t)[0]
    viewer = Viewer(mech, zmq_url=args.zmq_url)
    print(f"meshcat is at {viewer.url}: {mech.name!r} ({args.machine})")
    if pose is not None:
        viewer.display_pose(pose)
    elif t is not None:
        viewer.play(t, poses, desired, speed=args.speed)
    return hold_viewer(viewer, args.hold)
