"""The ``hexarot`` command: simulate, reproduce, view, animate, export, description, design."""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

from .errors import HexarotError
from .simulation import INTEGRATORS

__all__ = ["main", "build_parser"]

EXIT_USAGE = 2


def _positive(kind=float):
    def parse(text: str):
        try:
            value = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
        if not (np.isfinite(value) and value > 0):
            raise argparse.ArgumentTypeError(f"{text!r} must be > 0")
        return value
    return parse


def _rate(text: str):
    if text.lower() in ("continuous", "cont", "inf"):
        return None
    return _positive()(text)


def build_parser() -> argparse.ArgumentParser:
    from .studies import SCENARIOS

    p = argparse.ArgumentParser(prog="hexarot", description=(
        "Model, simulate and control the 6-RUS rotary Stewart platform of Jafarinasab et al. "
        "(2011)."))
    sub = p.add_subparsers(dest="command", required=True)

    s = sub.add_parser("simulate", help="run one study and write its trajectory, summary, figures")
    s.add_argument("scenario", choices=sorted(SCENARIOS) + ["robustness"],
                   help="robustness: step and circle with plant masses 6-60 kg, 6 kg model")
    s.add_argument("--platform-mass", type=_positive(), default=None,
                   help="plant platform mass, kg (the controller keeps the 6 kg model)")
    s.add_argument("--controller", choices=("smc", "ctc", "pd"), default="smc")
    s.add_argument("--switching", choices=("sign", "sat", "tanh"), default="sat")
    s.add_argument("--k", type=_positive(), default=100.0, help="SMC gain K (default 100)")
    s.add_argument("--lam", type=_positive(), default=10.0, help="SMC Lambda (default 10)")
    s.add_argument("--phi", type=_positive(), default=0.5, help="boundary layer (default 0.5)")
    s.add_argument("--duration", type=_positive(), default=None, help="s (default: the study's)")
    s.add_argument("--rate", type=_rate, default=1000.0,
                   help="control rate in Hz, or 'continuous' (default 1000)")
    s.add_argument("--integrator", choices=INTEGRATORS, default="ab2",
                   help="plant integrator (default ab2: one dynamics call per step; rk4 is "
                        "the reference; continuous control always uses rk4)")
    s.add_argument("--torque-limit", type=_positive(), default=None, help="N m")
    s.add_argument("--offset", type=float, nargs=6, default=None,
                   metavar=("DX", "DY", "DZ", "DTHETA", "DPHI", "DPSI"),
                   help="move the whole study by a constant pose offset (m, rad)")
    s.add_argument("--out", type=Path, default=None, help="output folder (default results/NAME)")
    s.add_argument("--no-figures", action="store_true")
    s.add_argument("--masses", type=_positive(), nargs="+", default=None,
                   help="robustness: plant platform masses, kg (default 6 15 30 45 60)")
    s.add_argument("--jobs", type=_positive(int), default=None,
                   help="robustness: processes (default: all cores)")

    r = sub.add_parser("reproduce", help="run all of section V and write a Markdown report")
    r.add_argument("--out", type=Path, default=Path("results/reproduce"))
    r.add_argument("--jobs", type=_positive(int), default=None, help="processes (default: all)")
    r.add_argument("--quick", action="store_true", help="short runs (checks the pipeline)")
    r.add_argument("--readme", type=Path, default=None,
                   help="also replace the results table between the markers in this file")

    v = sub.add_parser("view", help="watch a study (or one pose) in the browser with meshcat")
    v.add_argument("scenario", nargs="?", choices=sorted(SCENARIOS))
    v.add_argument("--result", type=Path, default=None, help="a folder written by simulate")
    v.add_argument("--pose", type=float, nargs=6, metavar=("X", "Y", "Z", "THETA", "PHI", "PSI"))
    v.add_argument("--speed", type=_positive(), default=1.0)
    v.add_argument("--zmq-url", default=None, help="connect to a running meshcat server")
    v.add_argument("--hold", action=argparse.BooleanOptionalAction, default=None,
                   help="keep the viewer open until Ctrl-C (default: when run from a terminal)")

    a = sub.add_parser("animate", help="write a self-contained HTML animation of a study")
    a.add_argument("scenario", choices=sorted(SCENARIOS))
    a.add_argument("--html", type=Path, required=True)
    a.add_argument("--fps", type=_positive(int), default=30)
    a.add_argument("--duration", type=_positive(), default=None)

    e = sub.add_parser("export", help="export the model to another format")
    e.add_argument("format", choices=("mjcf",))
    e.add_argument("file", type=Path)

    d = sub.add_parser("description", help="regenerate robot_description/ from the geometry")
    d.add_argument("--out", type=Path, default=Path("robot_description"),
                   help="folder (default ./robot_description)")

    g = sub.add_parser("design", help="score the default geometry on the three studies")
    g.add_argument("--samples", type=_positive(int), default=801)
    return p


def _progress(duration: float):
    start = time.perf_counter()

    def report(t: float) -> None:
        if t > 0:
            wall = time.perf_counter() - start
            print(f"\r  t = {t:5.2f} / {duration:.2f} s simulated ({wall:5.1f} s wall)", end="",
                  file=sys.stderr, flush=True)
    return report


def _table(summary: dict) -> str:
    def f(x, scale=1.0, unit=""):
        return "n/a" if x is None else f"{scale * x:.4g}{unit}"

    rows = [
        ("status", summary["status"]),
        ("max position error (after transient)", f(summary["max_position_error_m"], 1e3, " mm")),
        ("max orientation error", f(summary["max_orientation_error_rad"], 1.0, " rad")),
        ("settling time", f(summary["settling_time_s"], 1.0, " s")),
        ("peak torque", "n/a" if summary["peak_torque_Nm"] is None
         else f"{max(summary['peak_torque_Nm']):.3g} N m"),
        ("max closure residual", f(summary["max_closure_residual_m"], 1.0, " m")),
    ]
    if summary.get("overshoot"):
        rows.append(("worst overshoot", f(max(summary["overshoot"].values()), 100, " %")))
    width = max(len(k) for k, _ in rows)
    return "\n".join(f"  {k:<{width}}  {v}" for k, v in rows)


def cmd_simulate(args) -> int:
    from .control import SlidingModeGains
    from .robot import load
    from .studies import SCENARIOS, check_trajectory, run_scenario, summarize

    if args.scenario == "robustness":
        return _simulate_robustness(args)
    model = load()
    plant = model if args.platform_mass is None else load(platform_mass=args.platform_mass)
    sc = SCENARIOS[args.scenario]
    if args.offset is not None:
        sc = sc.shifted(args.offset)
    check_trajectory(model, sc)
    gains = SlidingModeGains(lam=args.lam, k=args.k, phi=args.phi, switching=args.switching)
    duration = args.duration or sc.duration
    integrator = args.integrator if args.rate is not None else "rk4"
    rate = ("continuous (controller at every RK4 stage)" if args.rate is None
            else f"{args.rate:g} Hz")
    print(f"simulating '{sc.name}' ({sc.description}) for {duration:g} s: controller "
          f"{args.controller}, plant {plant.geometry.platform_mass:g} kg, model 6 kg, rate "
          f"{rate}, {integrator}")
    res = run_scenario(sc, plant=plant, model=model, controller=args.controller,
                       switching=args.switching, gains=gains, duration=duration, rate=args.rate,
                       integrator=integrator,
                       torque_limit=args.torque_limit, progress=_progress(duration))
    print(file=sys.stderr)
    summary = summarize(res, sc)
    out = args.out or Path("results") / sc.name
    out.mkdir(parents=True, exist_ok=True)
    res.write_csv(out / "trajectory.csv")
    (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    written = [out / "trajectory.csv", out / "summary.json"]
    if not args.no_figures:
        from .plotting import save_scenario_figures

        written += save_scenario_figures(res, out, sc.transient)
    print(_table(summary))
    print("wrote " + ", ".join(str(p) for p in written))
    return 0


def _simulate_robustness(args) -> int:
    from .report import robustness_sweep

    unsupported = [flag for flag, value in (("--platform-mass", args.platform_mass),
                                            ("--torque-limit", args.torque_limit),
                                            ("--offset", args.offset)) if value is not None]
    if unsupported:
        print(f"hexarot simulate robustness: error: {', '.join(unsupported)} not supported for "
              "the sweep (it sets the plant masses itself; use --masses)", file=sys.stderr)
        return EXIT_USAGE
    from .robot import load
    from .studies import ROBUSTNESS_MASSES, SCENARIOS, check_trajectory

    model = load()
    for name in ("step", "circle"):
        check_trajectory(model, SCENARIOS[name])
    masses = tuple(args.masses) if args.masses else ROBUSTNESS_MASSES
    out = args.out or Path("results") / "robustness"
    print(f"robustness: step and circle, plant masses {', '.join(f'{m:g}' for m in masses)} "
          f"kg under the 6 kg model, controller {args.controller} (K = {args.k:g}, Lambda = "
          f"{args.lam:g}, Phi = {args.phi:g}) ...")
    summaries = robustness_sweep(out, masses=masses, controller=args.controller, k=args.k,
                                 phi=args.phi, lam=args.lam, switching=args.switching,
                                 rate=args.rate, duration=args.duration,
                                 integrator=args.integrator, jobs=args.jobs)
    for s in summaries:
        over = max(s["overshoot"].values()) if s["overshoot"] else None
        state = "completed" if s["completed"] else f"stopped: {s['status']}"
        extra = f", worst overshoot {100 * over:.3g} %" if over is not None and s["completed"] \
            else ""
        fz = s["final_error"]["Z"] if s["final_error"] else None
        sag = f", final Z error {1e3 * fz:.3g} mm" if fz is not None and s["completed"] else ""
        print(f"  {s['scenario']:6s} {s['platform_mass_kg']:5g} kg: {state}{extra}{sag}")
    print(f"wrote {out}/")
    return 0


def _replace_table(readme: Path, table_text: str) -> None:
    from .report import RESULTS_TABLE_END, RESULTS_TABLE_START

    text = readme.read_text()
    a, b = text.index(RESULTS_TABLE_START), text.index(RESULTS_TABLE_END)
    readme.write_text(text[: a + len(RESULTS_TABLE_START)] + "\n" + table_text + "\n" + text[b:])


def cmd_reproduce(args) -> int:
    from .report import RESULTS_TABLE_END, RESULTS_TABLE_START, reproduce

    path = reproduce(args.out, args.jobs, args.quick)
    if args.readme:
        text = path.read_text()
        a = text.index(RESULTS_TABLE_START) + len(RESULTS_TABLE_START)
        _replace_table(args.readme, text[a: text.index(RESULTS_TABLE_END)].strip())
        print(f"updated the results table in {args.readme}")
    return 0


def _load_result(folder: Path):
    import csv

    path = folder / "trajectory.csv"
    if not path.is_file():
        raise HexarotError(f"{path} does not exist: run `hexarot simulate ... --out {folder}`")
    with path.open() as fh:
        rows = list(csv.reader(fh))
    head, data = rows[0], np.array(rows[1:], dtype=float)
    col = {n: i for i, n in enumerate(head)}
    names = ("X", "Y", "Z", "theta", "phi", "psi")
    return (data[:, col["t"]], data[:, [col[n] for n in names]],
            data[:, [col[f"{n}_des"] for n in names]])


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

    robot = load()
    viewer = Viewer(robot, zmq_url=args.zmq_url)
    print(f"meshcat is at {viewer.url}")
    if args.pose is not None:
        viewer.display_pose(np.array(args.pose))
    else:
        if args.result is not None:
            t, pose, desired = _load_result(args.result)
        elif args.scenario is not None:
            t, pose, desired = _scenario_motion(args.scenario)
        else:
            viewer.display_pose(robot.nominal_pose)
            t = None
        if t is not None:
            viewer.play(t, pose, desired, speed=args.speed)
    hold = sys.stdin.isatty() if args.hold is None else args.hold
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

    t, pose, desired = _scenario_motion(args.scenario, args.duration)
    path = write_animation_html(load(), t, pose, args.html, desired=desired, fps=args.fps)
    print(f"wrote {path}")
    return 0


def cmd_export(args) -> int:
    from .export import write_mjcf
    from .robot import load

    path = write_mjcf(load(), args.file)
    print(f"wrote {path}")
    return 0


def cmd_description(args) -> int:
    from .description import write_description

    paths = write_description(args.out)
    print("wrote " + ", ".join(str(p) for p in paths))
    return 0


def cmd_design(args) -> int:
    from .design import score_geometry, study_paths
    from .geometry import DEFAULT_GEOMETRY

    rep = score_geometry(DEFAULT_GEOMETRY, study_paths(args.samples))
    print(rep.table())
    print("violations: " + ("none" if rep.feasible else "; ".join(rep.violations)))
    return 0


COMMANDS = {
    "simulate": cmd_simulate,
    "reproduce": cmd_reproduce,
    "view": cmd_view,
    "animate": cmd_animate,
    "export": cmd_export,
    "description": cmd_description,
    "design": cmd_design,
}


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return COMMANDS[args.command](args)
    except HexarotError as exc:
        print(f"hexarot {args.command}: error: {exc}", file=sys.stderr)
        return EXIT_USAGE


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
