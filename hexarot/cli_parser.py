"""The ``hexarot`` command line's parser, :func:`build_parser`: one function a subcommand
adds its arguments. The commands themselves are in :mod:`hexarot.cli`, which re-exports
:func:`build_parser` and :data:`CONTROLLER_NAMES`."""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from .simulation import INTEGRATORS

#: hexarot.studies.CONTROLLERS, written out so that parsing the command line imports no
#: dynamics (a test keeps the two equal)
CONTROLLER_NAMES = ("smc", "ctc", "pd", "sta", "ismc")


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
        "Closed-loop mechanisms on Pinocchio. The paper's studies (simulate SCENARIO, reproduce, "
        "view, animate SCENARIO, montecarlo) run the 6-RUS rotary Stewart platform of "
        "Jafarinasab et al. (2011); simulate, view, animate, ik, describe and export take "
        "--machine FILE, any file hexarot reads (hexarot-rus6/1, hexarot-mechanism/2, "
        "Gepetto's robot.yaml, MJCF), with a study scaled to the machine or a motion file; "
        "rus6 new writes one; workspace and design take a hexarot-rus6/1 file."))
    sub = p.add_subparsers(dest="command", required=True)
    scenarios = sorted(SCENARIOS)
    _add_simulate_parser(sub, scenarios)
    _add_reproduce_parser(sub)
    _add_view_parser(sub, scenarios)
    _add_animate_parser(sub, scenarios)
    _add_export_parser(sub)
    _add_describe_parser(sub)
    _add_description_parser(sub)
    _add_workspace_parser(sub)
    _add_montecarlo_parser(sub, scenarios)
    _add_design_parser(sub)
    _add_ik_parser(sub)
    _add_rus6_parser(sub)
    return p


def _add_rus6_parser(sub) -> None:
    r = sub.add_parser("rus6", help="write a rotary 6-RUS platform of one's own")
    rs = r.add_subparsers(dest="rus6_command", required=True)
    n = rs.add_parser("new", help="the usual symmetric layout from a few numbers, as an "
                      "editable hexarot-rus6/1 file (fields: docs/rus6-format.md)")
    n.add_argument("file", type=Path, help="the file to write (e.g. my.rus6.json)")
    n.add_argument("--base-radius", type=_positive(), required=True, help="servo shafts, m")
    n.add_argument("--platform-radius", type=_positive(), required=True,
                   help="ball joints on the platform, m")
    n.add_argument("--crank", type=_positive(), required=True, help="servo horn length, m")
    n.add_argument("--rod", type=_positive(), required=True, help="rod length, m")
    n.add_argument("--base-pair-deg", type=_positive(), required=True,
                   help="angle between the two servos of a pair, deg")
    n.add_argument("--platform-pair-deg", type=_positive(), required=True,
                   help="angle between the two ball joints of a platform pair, deg")
    n.add_argument("--horn", choices=("inward", "outward"), default="inward",
                   help="the two horns of a pair point at each other (default, the usual "
                   "hobby build) or away from each other")
    n.add_argument("--limits-deg", type=_positive(), default=80.0,
                   help="servo half range about level, deg (default 80)")
    n.add_argument("--height", type=_positive(), default=None,
                   help="reference height of the platform, m (default: horns level)")
    n.add_argument("--servo-torque", type=_positive(), default=1.0,
                   help="every servo's torque limit, N m (default 1: a standard hobby servo)")
    n.add_argument("--servo-speed", type=_positive(), default=6.0,
                   help="every servo's speed limit, rad/s (default 6)")
    n.add_argument("--name", default=None, help="default: the file's stem")


def _add_ik_parser(sub) -> None:
    k = sub.add_parser("ik", help="servo angles for a motion file, one row per pose, with "
                       "whether each pose is reachable and why not")
    k.add_argument("poses", type=Path,
                   help="CSV of task poses: the task coordinates by name (x y z theta phi psi, "
                   "m and rad; roll pitch yaw welcome), optional t")
    _add_machine_options(k, required=True, path=False)
    k.add_argument("--out", type=Path, default=Path("angles.csv"),
                   help="the angles CSV (default angles.csv)")
    k.add_argument("--degrees", action="store_true", help="write the angles in degrees")
    k.add_argument("--servo-pulse", type=float, nargs=2, default=None,
                   metavar=("CENTRE_US", "US_PER_RAD"),
                   help="also write pulse_<motor> = CENTRE_US + US_PER_RAD x angle in rad "
                   "(us; per radian even with --degrees: a servo of 10 us/deg is 573 us/rad); "
                   "empty for a pose that is not reachable")


def _add_study_scale(p) -> None:
    p.add_argument("--study-scale", type=_positive(), default=None, metavar="S",
                   help="with a study and --machine: the study's positions times S about the "
                   "reference pose (default: the machine's size against the paper's)")


def _add_machine_alias(p) -> None:
    """``--machine FILE``: the same as the command's FILE argument (every command that takes a
    machine takes it this way too)."""
    p.add_argument("--machine", type=Path, default=None, dest="machine_file", metavar="FILE",
                   help="the same as the FILE argument")


def _add_machine_options(p, required: bool = False, path: bool = True) -> None:
    """The options of a command that runs a machine of one's own (simulate, view, animate,
    ik)."""
    p.add_argument("--machine", type=Path, required=required, default=None,
                   help="a machine of one's own: any file hexarot reads (hexarot-rus6/1, "
                   "hexarot-mechanism/2, Gepetto's robot.yaml, MJCF with connect), by content")
    if path:
        p.add_argument("--path", type=Path, default=None,
                       help="with --machine: a CSV of task poses over time (column t in s, the "
                       "task coordinates by name, x y z theta phi psi in m and rad; roll pitch "
                       "yaw welcome); default: hold the reference pose")
    p.add_argument("--units", default=None,
                   help="the motion file's length and angle units, e.g. mm,deg (default m,rad)")
    if path:
        _add_study_scale(p)
    p.add_argument("--task-frame", default=None,
                   help="with --machine: the task frame, for files that name none")
    p.add_argument("--task-coordinates", choices=("pose", "position"), default="pose")


def _add_simulate_parser(sub, scenarios: list[str]) -> None:
    s = sub.add_parser("simulate", help="run one study and write its trajectory, summary, figures")
    s.add_argument("scenario", choices=scenarios + ["robustness"], nargs="?", default=None,
                   help="the paper machine's study (robustness: step and circle with plant "
                   "masses 6-60 kg, 6 kg model); with --machine, the study about the "
                   "machine's reference pose, scaled to its size")
    _add_machine_options(s)
    s.add_argument("--platform-mass", type=_positive(), default=None,
                   help="plant platform mass, kg (the controller keeps the 6 kg model)")
    s.add_argument("--controller", choices=CONTROLLER_NAMES, default="smc",
                   help="smc: the paper's law; ctc, pd: baselines; sta (super-twisting), ismc "
                   "(integral sliding surface): the robust laws")
    s.add_argument("--switching", choices=("sign", "sat", "tanh"), default="sat")
    s.add_argument("--k", type=_positive(), default=None,
                   help="SMC gain K (default 100; with --machine derived from the machine, "
                   "hexarot.control.gains)")
    s.add_argument("--lam", type=_positive(), default=None,
                   help="SMC Lambda, 1/s (default 10; with --machine rate/100)")
    s.add_argument("--phi", type=_positive(), default=None,
                   help="boundary layer (default 0.5; with --machine K/200)")
    s.add_argument("--duration", type=_positive(), default=None, help="s (default: the study's)")
    s.add_argument("--rate", type=_rate, default=1000.0,
                   help="control rate in Hz, or 'continuous' (default 1000)")
    s.add_argument("--integrator", choices=INTEGRATORS, default="ab2",
                   help="plant integrator (default ab2: one dynamics call per step; rk4 is "
                        "the reference; continuous control always uses rk4)")
    s.add_argument("--torque-limit", type=_positive(), default=None,
                   help="motor limit, N m (default: none for smc, ctc, pd; 200 N m, "
                   "hexarot.studies.TORQUE_LIMIT, for the robust laws sta and ismc)")
    s.add_argument("--offset", type=float, nargs=6, default=None,
                   metavar=("DX", "DY", "DZ", "DTHETA", "DPHI", "DPSI"),
                   help="move the whole study by a constant pose offset (m, rad)")
    s.add_argument("--out", type=Path, default=None, help="output folder (default results/NAME)")
    s.add_argument("--no-figures", action="store_true")
    s.add_argument("--masses", type=_positive(), nargs="+", default=None,
                   help="robustness: plant platform masses, kg (default 6 15 30 45 60)")
    s.add_argument("--jobs", type=_positive(int), default=None,
                   help="robustness: processes (default: all cores)")


def _add_reproduce_parser(sub) -> None:
    r = sub.add_parser("reproduce", help="run all of section V and write a Markdown report")
    r.add_argument("--out", type=Path, default=Path("results/reproduce"))
    r.add_argument("--jobs", type=_positive(int), default=None, help="processes (default: all)")
    r.add_argument("--quick", action="store_true", help="short runs (checks the pipeline)")
    r.add_argument("--readme", type=Path, default=None,
                   help="also replace the results table between the markers in this file")


def _add_view_parser(sub, scenarios: list[str]) -> None:
    v = sub.add_parser("view", help="watch a study (or one pose) in the browser with meshcat")
    v.add_argument("scenario", nargs="?", choices=scenarios,
                   help="the paper machine's study (its run); with --machine, the study "
                   "scaled to the machine (its desired motion)")
    _add_machine_options(v)
    v.add_argument("--result", type=Path, default=None,
                   help="a folder written by simulate (with --machine: by simulate --machine)")
    v.add_argument("--pose", type=float, nargs="+", metavar="X",
                   help="one pose: X Y Z THETA PHI PSI (m, rad); with --machine the task's "
                   "coordinates")
    v.add_argument("--speed", type=_positive(), default=1.0)
    v.add_argument("--zmq-url", default=None, help="connect to a running meshcat server")
    v.add_argument("--hold", action=argparse.BooleanOptionalAction, default=None,
                   help="keep the viewer open until Ctrl-C (default: when run from a terminal)")


def _add_animate_parser(sub, scenarios: list[str]) -> None:
    a = sub.add_parser("animate", help="write a self-contained HTML animation of a study")
    a.add_argument("scenario", choices=scenarios, nargs="?", default=None,
                   help="the paper machine's study (its run); with --machine, the study "
                   "scaled to the machine (its desired motion)")
    _add_machine_options(a)
    a.add_argument("--html", type=Path, required=True)
    a.add_argument("--fps", type=_positive(int), default=30)
    a.add_argument("--duration", type=_positive(), default=None)


def _add_export_parser(sub) -> None:
    e = sub.add_parser("export", help="export the model to another format")
    e.add_argument("format", choices=("mjcf",))
    e.add_argument("file", type=Path)
    e.add_argument("--torque-limit", type=_positive(), default=None,
                   help="motor ctrlrange, N m (default: the URDF's motor effort limit)")
    e.add_argument("--mechanism", "--machine", type=Path, default=None, metavar="FILE",
                   help="export this machine (any file hexarot reads, by content: a "
                        "hexarot-mechanism/2 sidecar or its folder, a hexarot-rus6/1 file, "
                        "Gepetto's robot.yaml, an MJCF) instead of the paper's machine")
    e.add_argument("--joint-limits", action="store_true",
                   help="enforce the file's joint ranges in MuJoCo (written either way)")
    e.add_argument("--servo-kp", type=_positive(), default=None,
                   help="also a position (servo) actuator per motor, this stiffness, N m/rad "
                   "(ctrl = the angle), beside the torque motors")
    e.add_argument("--servo-kv", type=_positive(), default=None,
                   help="the servo actuators' damping, N m s/rad")


def _add_describe_parser(sub) -> None:
    m = sub.add_parser("describe", help="load any mechanism (URDF + sidecar) and print its "
                       "joints, closures, motors, mobility and task")
    m.add_argument("sidecar", type=Path, nargs="?", default=None,
                   help="any machine file hexarot reads (a "
                   "hexarot-mechanism/2 sidecar or a folder holding one, a hexarot-rus6/1 file, "
                   "Gepetto's robot.yaml, an MJCF), by content")
    _add_machine_alias(m)


def _add_description_parser(sub) -> None:
    d = sub.add_parser("description", help="regenerate robot_description/ (every shipped "
                       "machine, and their MJCF exports)")
    d.add_argument("--out", type=Path, default=None,
                   help="folder (default ./robot_description; with --rus6, FILE's folder)")
    d.add_argument("--rus6", type=Path, default=None, metavar="FILE",
                   help="instead, write the URDF and hexarot-mechanism/2 sidecar of a "
                   "hexarot-rus6/1 description (any rotary Stewart platform, leg by leg)")


def _add_workspace_parser(sub) -> None:
    w = sub.add_parser("workspace", help="per-axis ranges, a constant-orientation slice and the "
                       "volume of a rotary Stewart platform (default the paper's); JSON + figures")
    w.add_argument("file", type=Path, nargs="?", default=None,
                   help="a hexarot-rus6/1 description (default robot_description/rus6/"
                   "paper.rus6.json)")
    _add_machine_alias(w)
    w.add_argument("--out", type=Path, default=Path("results/workspace"))
    w.add_argument("--max-condition", type=_positive(), default=1e3)
    w.add_argument("--grid", type=_positive(int), default=201, help="slice grid points per side")
    w.add_argument("--n", type=_positive(int), default=40, help="volume grid cells per side")
    w.add_argument("--studies", choices=("scaled", "unscaled", "none"), default="scaled",
                   help="the paper's studies about the reference pose: scaled to the machine "
                   "(position offsets x mean crank + rod over the paper's 0.84 m; 1 on the "
                   "paper's machine), unscaled, or skipped")
    w.add_argument("--length-scale", type=_positive(), default=None, metavar="M",
                   help="m, weights the angular rows of the condition number (default 0.2 m "
                   "x the same machine scale)")


def _add_montecarlo_parser(sub, scenarios: list[str]) -> None:
    from .studies import TORQUE_LIMIT

    mc = sub.add_parser("montecarlo", help="Monte-Carlo robustness of a controller over an "
                        "uncertainty set (local cores or a Dask cluster); table, summary, figures")
    mc.add_argument("scenario", choices=scenarios,
                    help="the paper machine's study; with --machine, scaled to the machine")
    mc.add_argument("--machine", type=Path, default=None,
                    help="a machine of one's own (any file hexarot reads): the study scaled "
                    "to it, the draws about its own values (hexarot.montecarlo.machine)")
    _add_study_scale(mc)
    mc.add_argument("--runs", type=_positive(int), required=True, help="number of draws")
    mc.add_argument("--controller", default="smc",
                    help="a controller name of hexarot.studies.CONTROLLERS (default smc)")
    mc.add_argument("--seed", type=int, default=0, help="draws depend only on (seed, run)")
    mc.add_argument("--out", type=Path, default=None,
                    help="folder (default results/montecarlo/SCENARIO_CONTROLLER)")
    mc.add_argument("--dask", default=None, metavar="ADDRESS",
                    help="submit the runs to this Dask scheduler (e.g. tcp://host:8786)")
    mc.add_argument("--jobs", type=_positive(int), default=None,
                    help="local processes (default: all cores)")
    mc.add_argument("--duration", type=_positive(), default=None, help="s (default: the study's)")
    lim = mc.add_mutually_exclusive_group()
    lim.add_argument("--torque-limit", type=_positive(), default=None, metavar="N_M",
                     help=f"motor torque limit, N m (default {TORQUE_LIMIT:g}: "
                     "hexarot.studies.TORQUE_LIMIT, sized for a 60 kg payload; with --machine "
                     "the file's motor torques)")
    lim.add_argument("--no-torque-limit", action="store_true",
                     help="run the motors unlimited (the paper's machine)")
    mc.add_argument("--no-figures", action="store_true")
    _add_uncertainty_arguments(mc)


def _add_uncertainty_arguments(mc) -> None:
    """``montecarlo``'s flags of the uncertainty set, one a field of
    :class:`hexarot.montecarlo.UncertaintySet` (:func:`hexarot.cli.cmd_montecarlo` maps them)."""
    unc = mc.add_argument_group("uncertainty set (defaults: hexarot.montecarlo.UncertaintySet)")
    unc.add_argument("--mass", type=float, nargs=2, metavar=("LO", "HI"),
                     help="plant platform mass range, kg (6 60)")
    unc.add_argument("--com-offset", type=float, help="CoM offset half-width per axis, m (0.02)")
    unc.add_argument("--inertia", type=float, help="platform inertia half-width, fraction (0.3)")
    unc.add_argument("--link-mass", type=float, help="link mass half-width, fraction (0.2)")
    unc.add_argument("--link-length", type=float, help="link length half-width, m (0.001)")
    unc.add_argument("--damping", type=float, nargs=2, metavar=("LO", "HI"),
                     help="viscous joint friction range, N m s/rad (0 0.5)")
    unc.add_argument("--pose-noise", type=float, nargs=2, metavar=("LO", "HI"),
                     help="pose noise standard deviation range, m and rad (0 1e-5)")
    unc.add_argument("--rate-noise", type=float, nargs=2, metavar=("LO", "HI"),
                     help="rate noise standard deviation range, m/s and rad/s (0 1e-3)")
    unc.add_argument("--delay", type=int, nargs=2, metavar=("LO", "HI"),
                     help="control delay range, samples (0 1)")


def _add_design_parser(sub) -> None:
    g = sub.add_parser("design", help="score the default geometry on the three studies, or a "
                       "rotary Stewart platform (hexarot-rus6/1) on your paths; search a layout")
    g.add_argument("file", type=Path, nargs="?", default=None,
                   help="a hexarot-rus6/1 description (default: the paper's geometry; with "
                   "--paths or --search, the paper's machine in that format)")
    _add_machine_alias(g)
    g.add_argument("--samples", type=_positive(int), default=801,
                   help="poses per study when no --paths are given")
    g.add_argument("--paths", type=Path, nargs="+", default=None, metavar="FILE.csv",
                   help="path files, one path each: CSV with columns X,Y,Z,theta,phi,psi "
                   "(m, rad; header required, other columns ignored)")
    g.add_argument("--search", choices=("none", "symmetric", "asymmetric"), default="none",
                   help="optimise the layout (hexarot.rus6_design.search_description)")
    g.add_argument("--out", type=Path, default=None,
                   help="the best description found (default results/design/NAME.rus6.json)")
    g.add_argument("--seed", type=int, default=0, help="seed of the search")
    g.add_argument("--maxiter", type=_positive(int), default=30,
                   help="search generations (differential evolution) or x20 evaluations "
                   "(Nelder-Mead)")
    g.add_argument("--min-clearance", type=_positive(), default=None, metavar="M",
                   help="m between link axes (default 0.03 m on the paper's machine, scaled "
                   "with the machine's mean crank + rod length for a FILE)")
    g.add_argument("--length-scale", type=_positive(), default=None, metavar="M",
                   help="m, weights the angular rows of the condition number (default 0.2 m, "
                   "scaled likewise)")
