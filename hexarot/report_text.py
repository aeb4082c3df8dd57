"""The text of ``hexarot reproduce``'s report (``report.md``) from the runs' summaries: the
paper's claims beside hexarot's figures (:func:`results_table`, also kept in the README), the
sections of the report (:func:`_report_text`) and the report of an interrupted reproduction
(:func:`_write_interrupted_report`). The runs themselves are :mod:`hexarot.report`'s."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .closed_loop import POSE_NAMES
from .report import (
    NOISE,
    RESULTS_TABLE_END,
    RESULTS_TABLE_START,
    Run,
    _step_ok,
    robust_run,
    run_state,
)
from .studies import ROBUST_CONTROLLERS, SCENARIOS, TORQUE_LIMIT

#: printed values below this (in their printed unit) are round-off: shown as a bound, so that
#: the tables do not change with the last bits of the arithmetic
ROUND_OFF = 1e-8


def _fmt(x, unit="", scale=1.0, digits=4):
    if x is None:
        return "n/a"
    if abs(scale * x) < ROUND_OFF:
        return f"< {ROUND_OFF:g}{unit}"
    return f"{scale * x:.{digits}g}{unit}"


def _robust_ok(s: dict, scen: str) -> bool:
    """Issue 12's targets: step: completed, at rest, overshoot < 0.1 %, error after the
    transient < 0.3 mm and < 2e-5 rad; circle: completed, position error < 0.3 mm."""
    if not s["completed"] or s["max_position_error_m"] is None:
        return False
    if scen == "circle":
        return s["max_position_error_m"] < 3e-4
    over = _worst_overshoot(s)
    return (bool(s["at_rest"]) and over is not None and over < 1e-3
            and s["max_position_error_m"] < 3e-4 and s["max_orientation_error_rad"] < 2e-5)


def _worst_overshoot(s: dict) -> float | None:
    """The largest overshoot over the coordinates (fraction of the step), None if none."""
    return max(s["overshoot"].values()) if s["overshoot"] else None


def _peak_torque(s: dict) -> float | None:
    """The largest motor torque of the run (N m), None if none was applied."""
    return max(s["peak_torque_Nm"]) if s["peak_torque_Nm"] else None


def _chattering(s: dict) -> float | None:
    """Motor-mean total variation of the torque per second (N m/s)."""
    return float(np.mean(s["chattering_Nm_per_s"])) if s["chattering_Nm_per_s"] else None

def robust_rows(results, dur, masses, montecarlo=None) -> list[str]:
    """The results table's rows for the robust laws (issue 12's targets)."""
    def get(scen, c, m):
        return results[robust_run(scen, c, m, dur).key][2]

    rows = []
    paper6 = {scen: _chattering(results[Run(scen, duration=dur(scen)).key][2])
              for scen in ("step", "circle")}
    for c in ROBUST_CONTROLLERS:
        for scen, what in (("step", "no overshoot (< 0.1 %), at rest, error < 0.3 mm and "
                                    "< 2e-5 rad after 1.5 s"),
                           ("circle", "position error < 0.3 mm after 1 s")):
            runs = {m: get(scen, c, m) for m in masses}
            shortened = any(x["status"] == "ok" and not x["completed"] for x in runs.values())
            worst_p = max((x["max_position_error_m"] or np.inf) if x["completed"] else np.inf
                          for x in runs.values())
            worst_o = max((x["max_orientation_error_rad"] or np.inf) if x["completed"]
                          else np.inf for x in runs.values())
            extra = ""
            if scen == "step":
                overs = [o for x in runs.values() if (o := _worst_overshoot(x)) is not None]
                extra = f", overshoot <= {_fmt(max(overs) if overs else None, ' %', 100)}"
            ok = all(_robust_ok(x, scen) for x in runs.values())
            verdict = ("n/a (shortened run)" if shortened else
                       "holds" if ok else "**does not hold**")
            worst = ("a run ended early" if not np.isfinite(worst_p) else
                     f"worst {_fmt(worst_p, ' mm', 1e3)}, {_fmt(worst_o, ' rad')}{extra}")
            rows.append(f"| (robust) {c}, {scen} at every mass {masses[0]:g}-{masses[-1]:g} kg, "
                        f"{TORQUE_LIMIT:g} N m limit: {what} | {worst} | "
                        f"{verdict} |")
        chats = {scen: _chattering(get(scen, c, 6.0)) for scen in ("step", "circle")}
        short = not get("step", c, 6.0)["completed"]
        ok = all(chats[k] is not None and paper6[k] is not None and chats[k] <= 2 * paper6[k]
                 for k in chats)
        verdict = "n/a (shortened run)" if short else "holds" if ok else "**does not hold**"
        versus = ", ".join(f"{k}: {_fmt(chats[k], digits=3)} vs {_fmt(paper6[k], digits=3)} "
                           "N m/s" for k in chats)
        rows.append(f"| (robust) {c}: chattering of tau at 6 kg <= 2x the paper's sat law | "
                    f"{versus} | {verdict} |")
    for (scen, c), mc in (montecarlo or {}).items():
        p = mc["metrics"]["max_position_error_m"]
        o = mc["metrics"]["max_orientation_error_rad"]
        rows.append(f"| (Monte-Carlo) {c}, {scen}, {mc['runs']} runs over the uncertainty set, "
                    f"{mc['torque_limit_Nm']:g} N m limit: errors after the transient | "
                    f"median {_fmt(p['p50'], ' mm', 1e3, 3)}, 99 % "
                    f"{_fmt(p['p99'], ' mm', 1e3, 3)}, worst {_fmt(p['worst'], ' mm', 1e3, 3)} "
                    f"(orientation: median {_fmt(o['p50'], ' rad', digits=3)}, worst "
                    f"{_fmt(o['worst'], ' rad', digits=3)}); ended early "
                    f"{100 * mc['failure_rate']:.3g} %, errors over "
                    f"{mc['metrics']['max_position_error_m']['n']} completed | see the report |")
    return rows


def _write_interrupted_report(out: Path, runs, results, log) -> Path:
    """``report.md`` of an interrupted reproduction: every planned run and what became of it
    (the finished runs' summaries are in ``summaries.json``)."""
    lines = ["# hexarot: section V of Jafarinasab et al. (2011), reproduced", "",
             "> **interrupted**: the reproduction was stopped before every run had finished. "
             "The runs that finished are kept (`summaries.json`); the table says which were "
             "interrupted and which were not run. No figures or claims are drawn from a "
             "partial set.", "",
             "| run | status | simulated (s) | max position error | max orientation error |",
             "| --- | --- | --- | --- | --- |"]
    counts = {"completed": 0, "ended early": 0, "interrupted": 0, "not run": 0}
    for r in runs:
        if r.key not in results:
            counts["not run"] += 1
            lines.append(f"| {r.key} | not run | - | - | - |")
            continue
        s = results[r.key][2]
        kind, state = run_state(s)
        counts[kind] += 1
        lines.append(f"| {r.key} | {state} | {s['duration_s']:g} | "
                     f"{_fmt(s['max_position_error_m'], ' mm', 1e3)} | "
                     f"{_fmt(s['max_orientation_error_rad'], ' rad')} |")
    lines += ["", ", ".join(f"{v} {k}" for k, v in counts.items()) + "."]
    path = out / "report.md"
    path.write_text("\n".join(lines) + "\n")
    log(f"interrupted: wrote {path} ({', '.join(f'{v} {k}' for k, v in counts.items())})")


def results_table(results, dur, masses, chosen_k=100.0, ladder_rows=(), montecarlo=None) -> str:
    """The paper's claims beside hexarot's figures (also kept in the README)."""
    c = results[Run("circle", duration=dur("circle")).key][2]
    r1 = results[Run("rotation", duration=dur("rotation")).key][2]
    r4 = results[Run("rotation", rate=4000.0, duration=dur("rotation")).key][2]
    rc = results[Run("rotation", rate=None, duration=dur("rotation"), integrator="rk4").key][2]
    cc = results[Run("circle", rate=None, duration=dur("circle"), integrator="rk4").key][2]
    steps = {m: results[Run("step", platform_mass=m, duration=dur("step")).key][2]
             for m in masses}

    def holds(ok, *summaries):
        # a run shortened on purpose (--quick) ran fine but too briefly for any verdict
        if any(x["status"] == "ok" and not x["completed"] for x in summaries):
            return "n/a (shortened run)"
        return "holds" if ok else "**does not hold**"

    rows = [
        "| claim of the paper | hexarot (default geometry, paper's gains) | verdict |",
        "| --- | --- | --- |",
        f"| circle: steady-state position error < 0.3 mm | "
        f"{_fmt(c['max_position_error_m'], ' mm', 1e3)} at 1 kHz ZOH | "
        f"{holds(c['completed'] and c['max_position_error_m'] < 3e-4, c)} |",
        f"| circle: orientation errors 'almost zero', and < 2e-5 rad (conclusion) | "
        f"{_fmt(c['max_orientation_error_rad'], ' rad')} at 1 kHz, "
        f"{_fmt(cc['max_orientation_error_rad'], ' rad')} continuous | "
        f"1 kHz: {holds(c['completed'] and c['max_orientation_error_rad'] < 2e-5, c)}; "
        f"continuous: {holds(cc['completed'] and cc['max_orientation_error_rad'] < 2e-5, cc)} |",
        f"| rotation: steady-state orientation error < 2e-5 rad | "
        f"{_fmt(r1['max_orientation_error_rad'], ' rad')} at 1 kHz, "
        f"{_fmt(r4['max_orientation_error_rad'], ' rad')} at 4 kHz, "
        f"{_fmt(rc['max_orientation_error_rad'], ' rad')} continuous | "
        f"1 kHz: {holds(r1['completed'] and r1['max_orientation_error_rad'] < 2e-5, r1)}; "
        f"4 kHz: {holds(r4['completed'] and r4['max_orientation_error_rad'] < 2e-5, r4)} |",
    ]
    for m, s in steps.items():
        over = _worst_overshoot(s)
        fz = s["final_error"]["Z"] if s["final_error"] else None
        rows.append(
            f"| step at {m:g} kg: no overshoot, comes to rest | "
            + (f"overshoot {_fmt(over, ' %', 100)}, settles in "
               f"{_fmt(s['settling_time_s'], ' s')}, steady Z offset {_fmt(fz, ' mm', 1e3)}"
               if s["completed"] else f"stopped: {s['status']}" if s["status"] != "ok"
               else f"shortened to {s['duration_s']:g} s")
            + f" | {holds(_step_ok(s), s)} |")
    heavy = {m: s for m, s in steps.items() if m > 6.0}
    errs = ", ".join(f"{m:g} kg: " + (_fmt(s["max_position_error_m"], " mm", 1e3)
                                      if s["completed"] else "stopped"
                                      if s["status"] != "ok" else "shortened")
                     for m, s in heavy.items())
    ok = all(s["completed"] and s["max_position_error_m"] < 3e-4 for s in heavy.values())
    rows.append(f"| tracking error < 0.3 mm 'even in the case of parameter uncertainties' (step, "
                f"heavier plants, after {SCENARIOS['step'].transient:g} s) | {errs} | "
                f"{holds(ok, *heavy.values())} |")
    rows += robust_rows(results, dur, masses, montecarlo)
    if ladder_rows:
        rows.append(
            "| (hexarot) smallest change that holds the step at every mass | "
            + (f"K = {chosen_k:g} (Lambda = 10, Phi = 0.5 kept)" if chosen_k
               else "none on the K ladder") + " | see the report |")
    return "\n".join(rows)


def _report_text(results, masses, dur, chosen_k, ladder_rows, sag_rows, profiles, quick,
                 montecarlo=None) -> str:
    lines = _intro_lines(results, masses, dur, chosen_k, ladder_rows, quick, montecarlo)
    lines += _rotation_lines(results)
    lines += _robustness_lines(results, masses, dur)
    lines += _sag_lines(sag_rows)
    lines += _ladder_lines(masses, chosen_k, ladder_rows, quick)
    lines += _baseline_lines(results, dur)
    lines += _switching_lines(results, dur)
    lines += _robust_section(results, dur, masses, montecarlo)
    lines += _torque_lines(profiles)
    return "\n".join(lines) + "\n"


def _intro_lines(results, masses, dur, chosen_k, ladder_rows, quick, montecarlo) -> list[str]:
    """The title, the set-up, the results table and the circle's figures."""
    lines = ["# hexarot: section V of Jafarinasab et al. (2011), reproduced", ""]
    if quick:
        lines += ["> **quick run**: every simulation was shortened; not the paper's figures.", ""]
    lines += [
        "Plant = model unless stated; controller at 1 kHz with a zero-order hold (4 kHz runs: "
        "plant step 0.25 ms); plant integrated by RK4 at 1 ms (its errors agree with RK4 at "
        "0.25 ms to 3 digits; continuous-control runs evaluate the controller at every RK4 "
        "stage). Gains: Lambda = 10 I, K = 100 I, Phi = 0.5, saturation. Steady-state metrics "
        "exclude each study's transient window (circle, rotation: the first 1 s, which starts "
        "at rest; step: 1.5 s). Step overshoot is measured beyond the final value; the steady "
        "offset from the target is reported apart. On every figure the shaded band is that "
        "transient window.", "",
        "## The paper's claims beside hexarot's figures", "",
        RESULTS_TABLE_START, results_table(results, dur, masses, chosen_k, ladder_rows,
                                           montecarlo),
        RESULTS_TABLE_END, "",
        "## Circle (Table II, Figs. 2-3)", "",
        "![path](circle/path.png) ![errors](circle/position_errors.png)", "",
    ]
    return lines


def _rotation_lines(results) -> list[str]:
    """The rotation's section: the paper-gain runs of the circle and the rotation at 6 kg."""
    lines = [
        "## Rotation (Table III, Fig. 4)", "",
        "![errors](rotation/orientation_errors.png)", "",
        "| run | max position error | max orientation error | peak torque (N m) |",
        "| --- | --- | --- | --- |",
    ]
    for key, (run, _res, s) in results.items():
        if run.platform_mass == 6.0 and run.k == 100.0 and run.controller == "smc" and \
                run.scenario in ("circle", "rotation"):
            peak = _peak_torque(s)
            lines.append(f"| {key} ({run.integrator}) | "
                         f"{_fmt(s['max_position_error_m'], ' mm', 1e3)} | "
                         f"{_fmt(s['max_orientation_error_rad'], ' rad')} | {_fmt(peak)} |")
    return lines


def _robustness_lines(results, masses, dur) -> list[str]:
    """The robustness section (Figs. 5-10): the paper's law at every plant mass."""
    lines = ["", "## Robustness (Figs. 5-10): platform mass 6-60 kg, model 6 kg", ""]
    lines += ["| scenario | plant mass (kg) | status | max pos. error after transient | "
              "max orient. error | overshoot (worst coordinate) | settling (s) | peak torque "
              "(N m) |", "| --- | --- | --- | --- | --- | --- | --- | --- |"]
    for scen in ("step", "circle"):
        for m in masses:
            s = results[Run(scen, platform_mass=m, duration=dur(scen)).key][2]
            over = _worst_overshoot(s)
            peak = _peak_torque(s)
            status = "completed" if s["completed"] else s["status"]
            lines.append(f"| {scen} | {m:g} | {status} | "
                         f"{_fmt(s['max_position_error_m'], ' mm', 1e3)} | "
                         f"{_fmt(s['max_orientation_error_rad'], ' rad')} | "
                         f"{_fmt(over, ' %', 100)} | {_fmt(s['settling_time_s'])} | "
                         f"{_fmt(peak)} |")
    lines += [""]
    for scen in ("step", "circle"):
        lines += [" ".join(f"![{scen} {n}](robustness_{scen}_{n}.png)" for n in POSE_NAMES), ""]
    return lines


def _sag_lines(sag_rows) -> list[str]:
    """The steady offset inside the boundary layer: analytic against simulated, per mass."""
    lines = ["### Steady offset inside the boundary layer (step target, at rest)", "",
             "Inside the layer the law is a PD (Kp = K Lambda / Phi = 2000, Kd = Lambda + K / "
             "Phi = 210), so a heavier plant settles with the offset Phi M_bar_n^-1 (h_bar_n - "
             "h_bar_p) / (K Lambda).", "",
             "| plant mass (kg) | analytic Z offset (mm) | simulated Z offset (mm) |",
             "| --- | --- | --- |"]
    for m, est, sim, _s in sag_rows:
        lines.append(f"| {m:g} | {1e3 * est[2]:.2f} | "
                     f"{'n/a (run stopped)' if sim is None else f'{1e3 * sim:.2f}'} |")
    return lines


def _ladder_lines(masses, chosen_k, ladder_rows, quick) -> list[str]:
    """The smallest K that holds the heavy plants on the step, or why none was sought."""
    lines = ["", "### Smallest change that holds the heavy plants", ""]
    if quick:
        lines.append("Skipped in a quick run (shortened runs cannot settle).")
    elif not ladder_rows:
        lines.append("The paper's gains hold the step at every mass: no change needed.")
    else:
        lines += ["| K | step holds at masses |", "| --- | --- |"]
        for k, oks in ladder_rows:
            lines.append(f"| {k:g} | " + ", ".join(f"{m:g} kg: {'yes' if ok else 'no'}"
                                                  for m, ok in zip(masses, oks, strict=True))
                         + " |")
        lines.append("")
        lines.append(f"Smallest K (Lambda = 10, Phi = 0.5 kept) that holds every mass: "
                     f"**{chosen_k:g}**." if chosen_k else
                     "No K on the ladder holds every mass: the geometry or Phi must change.")
    return lines


def _baseline_lines(results, dur) -> list[str]:
    """Sliding mode against computed torque and motor PD on the step, at 6 and 60 kg."""
    lines = ["", "### Sliding mode against the baselines on the step", "",
             "Computed torque uses the SMC's boundary-layer gains (Kp = 2000, Kd = 210: matched "
             "bandwidth); motor PD gives each motor the same natural frequency and damping on "
             "the diagonal of the motor-space inertia at the nominal pose. Motor PD has no model "
             "of the closed chain: it drives each motor straight to the target's IK angle, and "
             "for a step this large the motor angles can pass through combinations for which "
             "the legs cannot close: the status column says where a run stopped.", "",
             "| controller | plant (kg) | status | final Z error (mm) | worst overshoot | "
             "peak torque (N m) |", "| --- | --- | --- | --- | --- | --- |"]
    for c in ("smc", "ctc", "pd"):
        for m in (6.0, 60.0):
            s = results[Run("step", controller=c, platform_mass=m, duration=dur("step")).key][2]
            over = _worst_overshoot(s)
            fz = s["final_error"]["Z"] if s["final_error"] else None
            peak = _peak_torque(s)
            lines.append(f"| {c} | {m:g} | {'completed' if s['completed'] else s['status']} | "
                         f"{_fmt(fz, ' mm', 1e3)} | {_fmt(over, ' %', 100)} | {_fmt(peak)} |")
    lines += ["", "![Z](smc_vs_ctc_Z.png) ![theta](smc_vs_ctc_theta.png)", ""]
    return lines


def _switching_lines(results, dur) -> list[str]:
    """The switching functions sat, sign and tanh on the circle (plant = model)."""
    lines = ["### Switching function (circle, plant = model)", "",
             "sign is eq. (21) as written (chattering on purpose); sat and tanh are the "
             "continuous approximations with Phi = 0.5.", "",
             "| switching | max position error | max orientation error | chattering, motor "
             "mean (N m/s) | peak torque (N m) |", "| --- | --- | --- | --- | --- |"]
    for sw in ("sat", "sign", "tanh"):
        s = results[Run("circle", switching=sw, duration=dur("circle")).key][2]
        chat = _chattering(s)
        peak = _peak_torque(s)
        lines.append(f"| {sw} | {_fmt(s['max_position_error_m'], ' mm', 1e3)} | "
                     f"{_fmt(s['max_orientation_error_rad'], ' rad')} | {_fmt(chat)} | "
                     f"{_fmt(peak)} |")
    lines += ["", "Top: sign against sat. Middle: sat (wide) and tanh (dashed) coincide after "
              "the reaching phase. Bottom: |tanh - sat| on a log scale.", "",
              "![switching](switching_torque.png)"]
    return lines


def _torque_lines(profiles) -> list[str]:
    """The motor torques for sizing: inverse dynamics along each study."""
    lines = ["", "## Motor torques for sizing (inverse dynamics along each study)", "",
             "| study | peak per motor (N m) | RMS per motor (N m) |", "| --- | --- | --- |"]
    for scen, prof in profiles.items():
        lines.append(f"| {scen} | {', '.join(f'{x:.1f}' for x in prof['peak_Nm'])} | "
                     f"{', '.join(f'{x:.1f}' for x in prof['rms_Nm'])} |")
    lines += ["", " ".join(f"![{s}](torques_{s}.png)" for s in profiles), ""]
    return lines


#: the columns of the robust laws' tables
_ROBUST_HEADER = [
    "| law | scenario | plant (kg) | status | max pos. error | max orient. error | "
    "worst overshoot | final error, worst (m or rad) | at rest | chattering (N m/s) | "
    "peak torque (N m) | saturated samples |",
    "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"]


def _robust_section(results, dur, masses, montecarlo) -> list[str]:
    """The report's section on the robust laws."""
    pn, rn, delay = NOISE
    lines = _robust_intro_lines()
    for c in ("smc", *ROBUST_CONTROLLERS):
        for scen in ("step", "circle"):
            for m in masses:
                lines.append(_robust_row(c, scen, m,
                                         results[robust_run(scen, c, m, dur).key][2]))
    lines += ["", f"With sensor noise (pose {pn:g} m or rad, rate {rn:g} m/s or rad/s, "
              f"Gaussian, every sample) and the torque applied {delay} control sample late:", "",
              *_ROBUST_HEADER]
    for c in ("smc", *ROBUST_CONTROLLERS):
        for scen in ("step", "circle"):
            for m in (6.0, 60.0):
                s = results[robust_run(scen, c, m, dur, noisy=True).key][2]
                lines.append(_robust_row(c, scen, m, s, " + noise, delay"))
    lines += ["", "![step Z](robust_step_Z.png) ![circle X](robust_circle_X.png)", ""]
    lines += _montecarlo_lines(montecarlo)
    return lines


def _robust_intro_lines() -> list[str]:
    """The robust laws' section up to its first table: the torque limit and the two laws with
    their gains."""
    from .control import IntegralSlidingModeGains, SuperTwistingGains
    from .studies import torque_requirement

    need = torque_requirement(samples=201)
    st, ism = SuperTwistingGains(), IntegralSlidingModeGains()
    kp, ki, kd = ism.equivalent_pid()
    return ["", "## Robust laws: platform mass 6-60 kg under the 6 kg model, motors limited", "",
            f"Motors limited to **{TORQUE_LIMIT:g} N m** (the URDF's rating): the 60 kg "
            f"platform needs {need['peak']:.0f} N m by inverse dynamics on the studies' "
            f"desired motions (circle {need['per_study']['circle']:.0f}, rotation "
            f"{need['per_study']['rotation']:.0f}, step as a 1 s quintic "
            f"{need['per_study']['step']:.0f}; holding the step target alone takes 155), a "
            f"margin of {need['margin']:.2f}. The paper's law runs beside the robust ones "
            "under the same limit. Both robust laws track the desired motion joined to the "
            "measured initial state by a 1 s quintic blend (hexarot.control.reference_blend), "
            "and use only the 6 kg model and the measurements.", "",
            f"* **sta**, super-twisting (Moreno's generalised form) on S = Lambda e + e_dot, "
            f"Lambda = {st.lam:g}: k1 = 1.5 sqrt(C/beta_min) = {st.k1:.3g}, k2 = 1.1 C/beta_min "
            f"= {st.k2:.3g} (Levant's rule, C = {st.c:g}, beta_min = {st.beta_min:g}), linear "
            f"terms mu = {st.mu:g}. C is tuned, not a bound of the perturbation's rate (up "
            "to 83-289 per coordinate on the 60 kg step): the linear terms carry the "
            f"rejection, and the law is a super-twisting one only within |S| < 1/mu^2 = "
            f"{1 / st.mu**2:.2g} m/s.",
            f"* **ismc**, integral sliding surface sigma = e_dot + 2 omega e + omega^2 int e, "
            f"omega = {ism.omega:g}, K = {ism.k:g}, Phi = {ism.phi:g}: a PID inside the layer "
            f"(Kp = {kp:.4g}, Ki = {ki:.4g}, Kd = {kd:.4g}), stable down to a plant gain "
            f"beta = {ism.stable_down_to():.3g} of the model's.", "",
            "The paper's law gets the raw step, as in the paper; the blend alone would not "
            "rescue it, since its sag is a steady state (the offset formula above), which no "
            "shaping of the reference changes.", "",
            *_ROBUST_HEADER]


def _robust_row(c, scen, m, s, label="") -> str:
    """A row of the robust laws' tables: law ``c`` (and ``label``) on ``scen`` at plant mass
    ``m``, from the run's summary ``s``."""
    over = _worst_overshoot(s)
    fin = max(abs(v) for v in s["final_error"].values()) if s["final_error"] else None
    peak = _peak_torque(s)
    status = "completed" if s["completed"] else s["status"]
    rest = "-" if s["at_rest"] is None else ("yes" if s["at_rest"] else "no")
    return (f"| {c}{label} | {scen} | {m:g} | {status} | "
            f"{_fmt(s['max_position_error_m'], ' mm', 1e3)} | "
            f"{_fmt(s['max_orientation_error_rad'], ' rad')} | {_fmt(over, ' %', 100)} | "
            f"{_fmt(fin, digits=3)} | {rest} | {_fmt(_chattering(s), digits=3)} | "
            f"{_fmt(peak, digits=3)} | {s['torque_saturated_steps']} |")


def _montecarlo_lines(montecarlo) -> list[str]:
    """The Monte-Carlo subsection: the uncertainty set and a row a certificate found, or how
    to make them."""
    lines = ["### Monte-Carlo over the uncertainty set", ""]
    if not montecarlo:
        lines.append("Not run here: `hexarot montecarlo step --runs 1000 --controller C --out "
                     "OUT/montecarlo_step_C` writes it, and the report quotes it when present.")
        return lines
    u = next(iter(montecarlo.values()))["uncertainty"]
    lines += ["Each run draws a plant from the uncertainty set (uniform, independent; "
              "hexarot.montecarlo.UncertaintySet): platform mass "
              f"{u['platform_mass'][0]:g}-{u['platform_mass'][1]:g} kg, centre of mass "
              f"+-{100 * u['com_offset']:g} cm in x and y, platform inertia "
              f"+-{100 * u['platform_inertia']:g} %, link masses +-{100 * u['link_mass']:g} %, "
              f"link lengths +-{1e3 * u['link_length']:g} mm (one draw per link type), "
              f"viscous joint friction {u['damping'][0]:g}-{u['damping'][1]:g} N m s/rad, "
              f"sensor noise up to {u['pose_noise'][1]:g} m or rad and "
              f"{u['rate_noise'][1]:g} m/s or rad/s, delay {u['delay'][0]}-{u['delay'][1]} "
              "control samples; the controller keeps the 6 kg model. The draws depend only on "
              "(seed, run): every law meets the same plants. Percentiles and worst values are "
              "over the runs that completed (a run that ended early has no error after the "
              "transient to rank); the failure rate is over all runs.", "",
              "| law | runs | ended early (by cause) | max pos. error: median / 99 % / worst"
              " | max orient. error: median / 99 % / worst | overshoot: 99 % / worst | "
              "final pos. error, worst |", "| --- | --- | --- | --- | --- | --- | --- |"]
    for (scen, c), mc in montecarlo.items():
        lines.append(_montecarlo_row(scen, c, mc))
    lines.append("")
    for (scen, c) in montecarlo:
        d = f"montecarlo_{scen}_{c}"
        lines += [f"{c}: [table]({d}/runs.csv), ![{c} CDF]({d}/error_cdf.png) "
                  f"![{c} failures]({d}/failures.png)", ""]
    return lines


def _montecarlo_row(scen, c, mc) -> str:
    """The row of law ``c``'s Monte-Carlo certificate on ``scen`` (its ``summary.json``)."""
    m = mc["metrics"]
    causes = ", ".join(f"{k} {v}" for k, v in mc["failures_by_cause"].items()) or "none"

    def trio(key, unit, scale=1.0):
        x = m[key]
        return " / ".join(_fmt(x[q], unit, scale, 3) for q in ("p50", "p99", "worst"))

    return (f"| {c} ({scen}) | {mc['runs']} | {100 * mc['failure_rate']:.3g} % "
            f"({causes}) | {trio('max_position_error_m', ' mm', 1e3)} | "
            f"{trio('max_orientation_error_rad', ' rad')} | "
            f"{_fmt(m['overshoot_max']['p99'], ' %', 100, 3)} / "
            f"{_fmt(m['overshoot_max']['worst'], ' %', 100, 3)} | "
            f"{_fmt(m['final_position_error_m']['worst'], ' mm', 1e3, 3)} |")
