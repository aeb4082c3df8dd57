"""The ``hexarot`` command: simulate, reproduce, view, animate, export, description, design.

Exit statuses (the same for every command, so that scripts can rely on them):

* 0: done; every study completed.
* 2: refused before running: bad arguments or input, an unwritable ``--out``, a run that
  would not fit on the disk, a study whose desired motion leaves the workspace.
* 3: ran, but a study ended early (left the workspace, crossed a singularity, lost the
  sliding surface, diverged); its results up to there are written. ``reproduce`` and
  ``simulate robustness`` finish every other case first.
* 130: interrupted (SIGINT / Ctrl-C, or SIGTERM); everything simulated so far is written.
"""

from __future__ import annotations

import contextlib
import json
import os
import sys
import time
from pathlib import Path

import numpy as np

# the parser, one function a subcommand (CONTROLLER_NAMES re-exported: a test compares it)
from .cli_parser import CONTROLLER_NAMES as CONTROLLER_NAMES
from .cli_parser import build_parser
from .cli_run import (
    EXIT_ENDED_EARLY,
    EXIT_INTERRUPTED,
    EXIT_OK,
    EXIT_USAGE,
    Interrupts,
    clock,
    exit_status,
    finish_run,
    progress_lines,
    run_progress,
)
from .errors import HexarotError, InvalidInputError

__all__ = ["main", "build_parser"]


def _use_agg() -> None:
    """Figures from the command line are files: no window (chosen here, not by the library).
    Before matplotlib is imported, through the environment, which it reads when it is: a
    command whose figures are drawn by worker processes does not import it at all."""
    if "matplotlib" in sys.modules:
        sys.modules["matplotlib"].use("Agg")
    else:
        os.environ["MPLBACKEND"] = "Agg"


def _robust_law_options(args) -> str | None:
    """For a robust law (``sta``, ``ismc``): refuse the paper law's gain flags (the law has
    its own gains) and default the torque limit to the one the laws are sized for. Returns
    an error message, or None."""
    from .control import SlidingModeGains
    from .studies import ROBUST_CONTROLLERS, TORQUE_LIMIT

    if args.controller not in ROBUST_CONTROLLERS:
        return None
    paper = SlidingModeGains()
    given = [flag for flag, value, default in (("--k", args.k, None),
                                               ("--lam", args.lam, None),
                                               ("--phi", args.phi, None),
                                               ("--switching", args.switching, paper.switching))
             if value != default]
    if given:
        return (f"{', '.join(given)} set the paper law's gains (smc, ctc); controller "
                f"{args.controller} has its own (hexarot.control: SuperTwistingGains, "
                "IntegralSlidingModeGains)")
    if args.torque_limit is None:
        args.torque_limit = TORQUE_LIMIT
    return None


def _gains_phrase(args) -> str:
    if args.controller in ("smc", "ctc"):
        return f" (K = {args.k:g}, Lambda = {args.lam:g}, Phi = {args.phi:g})"
    return ""


def _limit_phrase(args) -> str:
    if args.torque_limit is None:
        return ", motors unlimited"
    return f", motors limited to {args.torque_limit:g} N m"


def _refuse_study_and_machine(args, command: str, studies: str = "") -> bool:
    """Say on stderr (and return True) unless a study of the paper's, ``--machine``, or both
    (the study scaled to the machine) is given, with the machine's options only beside
    ``--machine`` and a study or a ``--path``, not both."""
    if args.machine is None and args.scenario is None:
        print(f"hexarot {command}: error: give a study of the paper's machine{studies}, "
              "--machine FILE, or both (the study scaled to the machine)", file=sys.stderr)
        return True
    if args.machine is None and (getattr(args, "path", None) is not None
                                 or args.task_frame is not None):
        print(f"hexarot {command}: error: --path and --task-frame go with --machine",
              file=sys.stderr)
        return True
    if args.scenario is not None and getattr(args, "path", None) is not None:
        print(f"hexarot {command}: error: give a study ({args.scenario}) or --path, not both",
              file=sys.stderr)
        return True
    if args.machine is not None and args.scenario == "robustness":
        print(f"hexarot {command}: error: the robustness study varies the paper machine's "
              "payload; on a machine of one's own run circle, rotation or step", file=sys.stderr)
        return True
    return False


def cmd_simulate(args) -> int:
    from .control import SlidingModeGains
    from .figure_pool import figure_pool
    from .recording import RunFolder, estimate_bytes
    from .robot import load
    from .studies import SCENARIOS, check_trajectory

    if _refuse_study_and_machine(args, "simulate", " (circle, rotation, step, robustness)"):
        return EXIT_USAGE
    if args.machine is not None:
        from .cli_machine import simulate_machine

        return simulate_machine(args)
    refused = _robust_law_options(args)
    if refused:
        print(f"hexarot simulate: error: {refused}", file=sys.stderr)
        return EXIT_USAGE
    paper = SlidingModeGains()  # (the paper's gains where none are given)
    for key in ("k", "lam", "phi"):
        if getattr(args, key) is None:
            setattr(args, key, getattr(paper, key))
    if args.scenario == "robustness":
        return _simulate_robustness(args)
    sc = SCENARIOS[args.scenario]
    duration = args.duration or sc.duration
    steps = int(round(duration / 1e-3)) if args.rate is None else int(
        round(duration * max(args.rate, 1000.0)))
    out = args.out or Path("results") / sc.name
    model = load()
    plant = model if args.platform_mass is None else load(platform_mass=args.platform_mass)
    if args.offset is not None:
        sc = sc.shifted(args.offset)
    check_trajectory(model, sc)
    # refused before anything runs: an unwritable folder or a run that cannot fit on the disk
    folder = RunFolder(out, sc, need_bytes=estimate_bytes(steps))
    gains = SlidingModeGains(lam=args.lam, k=args.k, phi=args.phi, switching=args.switching)
    integrator = args.integrator if args.rate is not None else "rk4"
    rate = ("continuous (controller at every RK4 stage)" if args.rate is None
            else f"{args.rate:g} Hz")
    print(f"simulating '{sc.name}' ({sc.description}) for {duration:g} s: controller "
          f"{args.controller}{_gains_phrase(args)}, plant {plant.geometry.platform_mass:g} kg, "
          f"model 6 kg, rate {rate}, {integrator}{_limit_phrase(args)}", flush=True)
    if not args.no_figures:
        _use_agg()  # (for figures drawn here, if the workers cannot draw them)
    with Interrupts() as stop:
        # the figures' workers fork now, before the writer thread starts, and import
        # matplotlib while the run goes (hexarot.figure_pool); an error or a second Ctrl-C
        # stops them at once, drawing or not
        pool = None if args.no_figures else figure_pool()
        with contextlib.nullcontext() if pool is None else pool:
            return _simulate_scenario(args, sc, duration, folder, model, plant, gains,
                                      integrator, pool, stop)


def _simulate_scenario(args, sc, duration, folder, model, plant, gains, integrator, pool,
                       stop) -> int:
    """One study into ``folder`` (a RunFolder), its files and its figures (by ``pool``'s
    workers if there is one)."""
    from .studies import run_scenario

    progress = run_progress(duration)
    res = run_scenario(sc, plant=plant, model=model, controller=args.controller,
                       switching=args.switching, gains=gains, duration=duration,
                       rate=args.rate, integrator=integrator,
                       torque_limit=args.torque_limit, progress=progress, sink=folder.sink,
                       stop=stop)
    return finish_run(folder, res, sc.transient, stop, progress, not args.no_figures, pool)


def _simulate_robustness(args) -> int:
    from .recording import check_output_dir
    from .report import robustness_sweep, run_state

    unsupported = [flag for flag, value in (("--platform-mass", args.platform_mass),
                                            ("--offset", args.offset)) if value is not None]
    if unsupported:
        print(f"hexarot simulate robustness: error: {', '.join(unsupported)} not supported for "
              "the sweep (it sets the plant masses itself, use --masses; and runs the studies "
              "where they are)", file=sys.stderr)
        return EXIT_USAGE
    from .robot import load
    from .studies import ROBUSTNESS_MASSES, SCENARIOS, check_trajectory

    out = check_output_dir(args.out or Path("results") / "robustness")
    model = load()
    for name in ("step", "circle"):
        check_trajectory(model, SCENARIOS[name])
    masses = tuple(args.masses) if args.masses else ROBUSTNESS_MASSES
    print(f"robustness: step and circle, plant masses {', '.join(f'{m:g}' for m in masses)} "
          f"kg under the 6 kg model, controller {args.controller}{_gains_phrase(args)}"
          f"{_limit_phrase(args)} ...", flush=True)
    _use_agg()
    with Interrupts() as stop:
        summaries = robustness_sweep(out, masses=masses, controller=args.controller, k=args.k,
                                     phi=args.phi, lam=args.lam, switching=args.switching,
                                     rate=args.rate, duration=args.duration,
                                     integrator=args.integrator, jobs=args.jobs, stop=stop,
                                     torque_limit=args.torque_limit)
    for s in summaries:
        state = run_state(s)[1]
        ok = s["status"] == "ok"
        over = max(s["overshoot"].values()) if ok and s["overshoot"] else None
        extra = f", worst overshoot {100 * over:.3g} %" if over is not None else ""
        fz = s["final_error"]["Z"] if ok and s.get("final_error") else None
        sag = f", final Z error {1e3 * fz:.3g} mm" if fz is not None else ""
        print(f"  {s['scenario']:6s} {s['platform_mass_kg']:5g} kg: {state}{extra}{sag}")
    print(f"wrote {out}/")
    return exit_status(summaries, stop())


def _replace_table(readme: Path, table_text: str) -> None:
    from .report import RESULTS_TABLE_END, RESULTS_TABLE_START

    text = readme.read_text()
    a, b = text.index(RESULTS_TABLE_START), text.index(RESULTS_TABLE_END)
    readme.write_text(text[: a + len(RESULTS_TABLE_START)] + "\n" + table_text + "\n" + text[b:])


def cmd_reproduce(args) -> int:
    from .recording import check_output_dir
    from .report import RESULTS_TABLE_END, RESULTS_TABLE_START, reproduce

    check_output_dir(args.out)
    if args.readme is not None and not args.readme.is_file():
        raise InvalidInputError(f"--readme {args.readme} is not a file")
    _use_agg()
    with Interrupts() as stop:
        path = reproduce(args.out, args.jobs, args.quick, stop=stop)
    summaries = list(json.loads((args.out / "summaries.json").read_text()).values())
    status = exit_status(summaries, stop())
    if args.readme and status != EXIT_INTERRUPTED:
        text = path.read_text()
        a = text.index(RESULTS_TABLE_START) + len(RESULTS_TABLE_START)
        _replace_table(args.readme, text[a: text.index(RESULTS_TABLE_END)].strip())
        print(f"updated the results table in {args.readme}")
    return status


def load_result(folder: Path, names=("X", "Y", "Z", "theta", "phi", "psi")):
    """``(t, poses, desired)`` of a run folder's ``trajectory.csv``: the task columns
    ``names`` (default the paper machine's) and their ``<name>_des``."""
    from .recording import read_csv_columns

    path = folder / "trajectory.csv"
    if not path.is_file():
        raise HexarotError(f"{path} does not exist: run `hexarot simulate ... --out {folder}`")
    col = read_csv_columns(path, ["t", *names, *(f"{n}_des" for n in names)])
    return (col["t"], np.column_stack([col[n] for n in names]),
            np.column_stack([col[f"{n}_des"] for n in names]))


def _scenario_motion(name: str, duration: float | None = None):
    from .robot import load
    from .studies import SCENARIOS, run_scenario

    sc = SCENARIOS[name]
    res = run_scenario(sc, model=load(), duration=duration)
    if not res.ok:
        print(f"note: {res.status}", file=sys.stderr)
    return res.t, res.pose, res.desired


def cmd_view(args) -> int:
    from .robot import load
    from .visualization import Viewer

    if args.machine is not None:
        from .cli_machine import view_machine

        return view_machine(args)
    if args.path is not None or args.task_frame is not None:
        print("hexarot view: error: --path and --task-frame go with --machine", file=sys.stderr)
        return EXIT_USAGE
    if args.pose is not None and len(args.pose) != 6:
        print(f"hexarot view: error: --pose takes the 6 pose coordinates X Y Z THETA PHI PSI "
              f"(m, rad), got {len(args.pose)}", file=sys.stderr)
        return EXIT_USAGE
    robot = load()
    viewer = Viewer(robot, zmq_url=args.zmq_url)
    print(f"meshcat is at {viewer.url}")
    if args.pose is not None:
        viewer.display_pose(np.array(args.pose))
    else:
        if args.result is not None:
            t, pose, desired = load_result(args.result)
        elif args.scenario is not None:
            t, pose, desired = _scenario_motion(args.scenario)
        else:
            viewer.display_pose(robot.nominal_pose)
            t = None
        if t is not None:
            viewer.play(t, pose, desired, speed=args.speed)
    return hold_viewer(viewer, args.hold)


def hold_viewer(viewer, hold: bool | None) -> int:
    """Keep ``viewer`` open until Ctrl-C when ``hold`` (None: when run from a terminal),
    then close it; the command's exit status (0)."""
    hold = sys.stdin.isatty() if hold is None else hold
    if hold:
        print("holding the viewer open; Ctrl-C to stop")
        try:
            while True:
                time.sleep(1.0)
        except KeyboardInterrupt:
            pass
    viewer.close()
    return 0


def cmd_animate(args) -> int:
    from .robot import load
    from .visualization import write_animation_html

    if _refuse_study_and_machine(args, "animate"):
        return EXIT_USAGE
    if args.machine is not None:
        from .cli_machine import animate_machine

        return animate_machine(args)
    t, pose, desired = _scenario_motion(args.scenario, args.duration)
    path = write_animation_html(load(), t, pose, args.html, desired=desired, fps=args.fps)
    print(f"wrote {path}")
    return 0


def cmd_export(args) -> int:
    if args.mechanism is not None:
        from .formats import write_mjcf as write_any
        from .machine_files import load_machine

        path = write_any(load_machine(args.mechanism), args.file,
                         torque_limit=args.torque_limit, joint_limits=args.joint_limits,
                         position_kp=args.servo_kp, position_kv=args.servo_kv)
    else:
        from .export import write_mjcf
        from .robot import load

        path = write_mjcf(load(), args.file, torque_limit=args.torque_limit)
    print(f"wrote {path}")
    return 0


def _machine_file(args, positional: str, command: str, required: bool = False):
    """The machine file of ``FILE`` or ``--machine FILE`` (one of them), or False after
    saying on stderr why not."""
    given = getattr(args, positional)
    alias = args.machine_file
    if given is not None and alias is not None and Path(given) != Path(alias):
        print(f"hexarot {command}: error: give the machine once: {given} or --machine "
              f"{alias}", file=sys.stderr)
        return False
    out = given if given is not None else alias
    if out is None and required:
        print(f"hexarot {command}: error: give a machine file (FILE or --machine FILE)",
              file=sys.stderr)
        return False
    return out


def cmd_workspace(args) -> int:
    args.file = _machine_file(args, "file", "workspace")
    if args.file is False:
        return EXIT_USAGE
    _use_agg()
    from .workspace import cli_workspace

    return cli_workspace(args.file, args.out, max_condition=args.max_condition,
                         grid=args.grid, n=args.n, studies=args.studies,
                         length_scale=args.length_scale)


def cmd_describe(args) -> int:
    from .machine_files import load_machine

    args.sidecar = _machine_file(args, "sidecar", "describe", required=True)
    if args.sidecar is False:
        return EXIT_USAGE
    print(load_machine(args.sidecar).describe())
    return 0


def write_all_descriptions(out: Path) -> list[Path]:
    """Every shipped machine, generated by code: the paper's 6-RUS (URDF, v1 and v2 sidecars),
    the 6-UPS and the Delta (URDF + sidecar in their folders), and an MJCF export of each
    (assembled default state, loops as connect equalities)."""
    from .core import load_mechanism
    from .description import MECHANISM_SIDECAR_NAME, write_description
    from .formats import write_mjcf
    from .mechanisms import delta, ups6

    out = Path(out)
    paths = list(write_description(out))
    paths += [*ups6.write(out / "ups6"), *delta.write(out / "delta")]
    from . import rus6  # the paper's machine leg by leg (hexarot-rus6/1)

    paths.append(rus6.write(rus6.paper_description(), out / rus6.PAPER_NAME))
    # two more defined only by data: a maker design and an asymmetric layout
    from . import rus6_examples

    paths += rus6_examples.write_examples(out)
    for sidecar, xml in ((out / MECHANISM_SIDECAR_NAME, out / "hexarot.xml"),
                         (out / "ups6" / "ups6.json", out / "ups6" / "ups6.xml"),
                         (out / "delta" / "delta.json", out / "delta" / "delta.xml")):
        paths.append(write_mjcf(load_mechanism(sidecar), xml))
    return paths


def cmd_description(args) -> int:
    if args.rus6 is not None:
        from . import rus6

        out = args.rus6.parent if args.out is None else args.out
        paths = rus6.write_description_files(rus6.read(args.rus6), out)
    else:
        paths = write_all_descriptions(Path("robot_description") if args.out is None
                                       else args.out)
    print("wrote " + ", ".join(str(p) for p in paths))
    return 0


def cmd_design(args) -> int:
    args.file = _machine_file(args, "file", "design")
    if args.file is False:
        return EXIT_USAGE
    given = {k: v for k, v in (("min_clearance", args.min_clearance),
                               ("length_scale", args.length_scale)) if v is not None}
    if (args.file, args.paths, args.out, args.search) == (None, None, None, "none"):
        from .design import DesignLimits, score_geometry, study_paths
        from .geometry import DEFAULT_GEOMETRY

        rep = score_geometry(DEFAULT_GEOMETRY, study_paths(args.samples),
                             DesignLimits(**given) if given else None)
    else:
        from .rus6_design import cli_design

        return cli_design(args.file, args.paths, args.search, args.out, args.samples,
                          args.seed, args.maxiter, **given)
    print(rep.table())
    print("violations: " + ("none" if rep.feasible else "; ".join(rep.violations)))
    return 0


def _mc_progress(stream=None):
    """Progress of a Monte-Carlo sweep: runs done, rate and the time left
    (:func:`hexarot.cli_run.progress_lines`; the last run is always reported)."""
    emit, wall = progress_lines(stream)

    def line(done: int, total: int, ended: int) -> str:
        w = wall()
        per_min = 60.0 * done / w if w > 0 else 0.0
        eta = (total - done) * w / done if done else 0.0
        return (f"  {done} / {total} runs ({100 * done / total:4.1f} %), {ended} ended early, "
                f"{per_min:.1f} runs/min, {clock(w)} elapsed, ETA {clock(eta)}")

    def report(done: int, total: int, ended: int) -> None:
        emit(lambda: line(done, total, ended), force=done >= total)

    report.tty = emit.tty
    return report


def paper_torque_limit(args) -> float | None:
    """``montecarlo``'s torque limit on the paper's machine (N m; None: unlimited): given,
    or :data:`hexarot.studies.TORQUE_LIMIT`, or none with ``--no-torque-limit``."""
    from .studies import TORQUE_LIMIT

    return None if args.no_torque_limit else (args.torque_limit or TORQUE_LIMIT)


def _machine_montecarlo(args, changes: dict, flags: dict):
    """``(machine, uncertainty set, torque limit)`` of ``montecarlo --machine``, or ``(None,
    None, None)`` after saying on stderr why not: the machine's task, its scaled study within
    its workspace, the set scaled to it (hexarot.montecarlo.machine)."""
    from .cli_machine import check_motion, load_task_machine
    from .montecarlo.machine import machine_uncertainty
    from .study_scaling import scaled_study

    if args.no_torque_limit:
        print("hexarot montecarlo: error: a machine's motors are limited to its file's "
              "torques or --torque-limit; --no-torque-limit is for the paper's machine",
              file=sys.stderr)
        return None, None, None
    args.task_frame, args.task_coordinates = None, "pose"
    mech = load_task_machine(args, "montecarlo")
    if mech is None:
        return None, None, None
    motion = scaled_study(mech, args.scenario, args.study_scale)
    check_motion(mech, motion, args.duration or motion.duration)
    return mech, machine_uncertainty(mech, **changes, labels=flags), args.torque_limit


def cmd_montecarlo(args) -> int:
    from .montecarlo import COMPLETED, ENDED_EARLY, UncertaintySet, montecarlo
    from .robot import load
    from .studies import SCENARIOS, check_trajectory

    if args.seed < 0:
        raise InvalidInputError(f"--seed must be >= 0, got {args.seed}")
    flags = {"platform_mass": "--mass", "com_offset": "--com-offset",
             "platform_inertia": "--inertia", "link_mass": "--link-mass",
             "link_length": "--link-length", "damping": "--damping",
             "pose_noise": "--pose-noise", "rate_noise": "--rate-noise", "delay": "--delay"}
    changes = {k: (tuple(v) if isinstance(v, list) else v) for k, v in (
        (k, getattr(args, f[2:].replace("-", "_"))) for k, f in flags.items())
        if v is not None}
    from .montecarlo import _check_controller

    _check_controller(args.controller)
    sc = SCENARIOS[args.scenario]
    where = f"Dask at {args.dask}" if args.dask else f"{args.jobs or 'all'} local processes"
    if args.machine is not None:
        mech, uncertainty, limit = _machine_montecarlo(args, changes, flags)
        if mech is None:
            return EXIT_USAGE
        out = args.out or (Path("results") / "montecarlo"
                           / f"{mech.name}_{sc.name}_{args.controller}")
        model = f"{mech.name!r} model ({args.machine})"
    else:
        uncertainty = UncertaintySet(**changes, labels=flags)  # (messages name the flags)
        check_trajectory(load(), sc)
        out = args.out or Path("results") / "montecarlo" / f"{sc.name}_{args.controller}"
        limit = paper_torque_limit(args)
        model = "6 kg model"
    phrase = ("motors unlimited" if limit is None and args.machine is None else
              "motors limited to the file's torques" if limit is None else
              f"motors limited to {limit:g} N m")
    print(f"montecarlo '{sc.name}': {args.runs} runs of controller {args.controller} "
          f"({model}, {phrase}) over the uncertainty set, seed {args.seed}, on {where} ...",
          flush=True)
    progress = _mc_progress()
    if not args.no_figures:
        _use_agg()
    with Interrupts() as stop:
        res = montecarlo(sc, args.runs, controller=args.controller, seed=args.seed, out=out,
                         uncertainty=uncertainty, jobs=args.jobs, dask=args.dask,
                         duration=args.duration, torque_limit=limit, stop=stop,
                         progress=progress, figures=not args.no_figures,
                         machine=args.machine, study_scale=args.study_scale)
    if progress.tty:
        print(file=sys.stderr)
    s = res.summary
    counts = ", ".join(f"{n} {k}" for k, n in s["counts"].items() if n)
    print(f"  runs: {counts}")
    if s["failures_by_cause"]:
        print("  ended early by cause: " + ", ".join(
            f"{c} {n} ({100 * s['failure_rate_by_cause'][c]:.3g} %)"
            for c, n in s["failures_by_cause"].items()))
    for key, unit, scale in (("max_position_error_m", "mm", 1e3),
                             ("max_orientation_error_rad", "mrad", 1e3),
                             ("final_position_error_m", "mm", 1e3)):
        m = s["metrics"].get(key)
        if m:
            print(f"  {key} over the {m['n']} completed runs: median {scale * m['p50']:.4g} "
                  f"{unit}, p99 {scale * m['p99']:.4g} {unit}, worst {scale * m['worst']:.4g} "
                  f"{unit} (run {m['worst_run']})")
    print("wrote " + ", ".join(str(p) for p in res.files))
    if res.interrupted or any(r["status"] == "interrupted" for r in res.rows):
        return EXIT_INTERRUPTED
    if any(r["status"] == ENDED_EARLY for r in res.rows) or not all(
            r["status"] == COMPLETED for r in res.rows):
        return EXIT_ENDED_EARLY
    return EXIT_OK


def cmd_rus6(args) -> int:
    from . import rus6

    if not args.file.parent.is_dir():  # (a mistyped folder is not created)
        print(f"hexarot rus6: error: {args.file.parent} is not a folder: make it first, or "
              "give a file in an existing one", file=sys.stderr)
        return EXIT_USAGE
    name = args.name or args.file.name.split(".")[0]
    desc = rus6.symmetric(args.base_radius, args.platform_radius, args.crank, args.rod,
                          args.base_pair_deg, args.platform_pair_deg, horn=args.horn,
                          limits_deg=args.limits_deg, height=args.height, name=name,
                          servo_torque=args.servo_torque, servo_speed=args.servo_speed)
    path = rus6.write(desc, args.file)
    branches = " ".join(f"{leg.branch:+d}" for leg in desc.legs)
    print(f"wrote {path}: {name}, reference height {desc.reference_pose[2]:.4g} m, branches "
          f"{branches}, servo limits +-{args.limits_deg:g} deg, {args.servo_torque:g} N m, "
          f"{args.servo_speed:g} rad/s; every field is described in docs/rus6-format.md")
    return EXIT_OK


def cmd_ik(args) -> int:
    from .cli_ik import servo_angles

    return servo_angles(args)


COMMANDS = {
    "simulate": cmd_simulate,
    "ik": cmd_ik,
    "rus6": cmd_rus6,
    "reproduce": cmd_reproduce,
    "view": cmd_view,
    "animate": cmd_animate,
    "export": cmd_export,
    "describe": cmd_describe,
    "workspace": cmd_workspace,
    "description": cmd_description,
    "design": cmd_design,
    "montecarlo": cmd_montecarlo,
}


def main(argv: list[str] | None = None) -> int:
    import warnings

    parser = build_parser()
    args = parser.parse_args(argv)

    def say(message, category, filename, lineno, file=None, line=None):
        # (a user's warning, said as the command's, not as a Python source line)
        print(f"hexarot {args.command}: warning: {message}", file=sys.stderr)

    try:
        with warnings.catch_warnings():
            warnings.showwarning = say
            return COMMANDS[args.command](args)
    except HexarotError as exc:
        print(f"hexarot {args.command}: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except (IsADirectoryError, NotADirectoryError, PermissionError, FileNotFoundError) as exc:
        # (an output given as a folder, or in a folder that does not exist or is not ours)
        where = f": {exc.filename}" if exc.filename else ""
        print(f"hexarot {args.command}: error: cannot write or read{where}: {exc.strerror}",
              file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:  # a second Ctrl-C, or one outside a study
        print(f"hexarot {args.command}: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED


def console_main() -> int:
    """The ``hexarot`` command (``python -m hexarot``): :func:`main`, then the process ends.

    Before it does, every object is moved out of the garbage collector's generations
    (``gc.freeze``): the interpreter's exit would otherwise traverse them all once more, 0.1-0.2
    s after a run, to free memory the exit frees anyway. Not in :func:`main`, which a program
    may call and go on."""
    import gc

    status = main()
    gc.freeze()
    return status


if __name__ == "__main__":  # pragma: no cover
    sys.exit(console_main())
