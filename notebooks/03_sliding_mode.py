# ---
# jupyter:
#   jupytext:
#     formats: ipynb,py:percent
#     text_representation:
#       extension: .py
#       format_name: percent
#       format_version: '1.3'
#       jupytext_version: 1.19.8
#   kernelspec:
#     display_name: Python 3
#     language: python
#     name: python3
# ---

# %% [markdown]
# # 3. Sliding-mode control (paper §IV–V, eqs. 15–24)
#
# The last part of the tutorial reading of Jafarinasab et al. (2011): the task-space
# sliding-mode law, then the paper's simulation studies — the circle (Table II, Figs.
# 2–3), the rotation (Table III, Fig. 4) and the robustness study with platform masses
# from 6 to 60 kg (Figs. 5–10) — with the boundary-layer sag predicted in closed form
# and a computed-torque baseline.
#
# The controller always uses the nominal 6 kg model; the plant is simulated by
# `hexarot` with the loops kept closed; the controller is sampled at 1 kHz with a
# zero-order hold unless stated. Runs that stop (the platform leaves the workspace,
# crosses a singularity or loses the sliding surface) are results too: their `status`
# says why. Everything is computed by the cells; the text refers to their output.

# %%
# %matplotlib inline
import time

import matplotlib.pyplot as plt
import numpy as np
from IPython.display import Markdown, display

import hexarot

np.set_printoptions(precision=4, suppress=True, linewidth=110)


def show(fig):
    """Display a figure once and release it."""
    display(fig)
    plt.close(fig)


def wrap(angle):
    """Angles (rad) brought into (-pi, pi]."""
    return np.angle(np.exp(1j * np.asarray(angle)))


robot = hexarot.load()
geometry = robot.geometry
print(robot)

# %% [markdown]
# ## 3.1 The law (eqs. 15–24)
#
# With the tracking error and the sliding surface
# $$\tilde{\mathbf q} = \mathbf q_a - \mathbf q_{des}, \tag{15}$$
# $$\mathbf S = \boldsymbol\Lambda\tilde{\mathbf q} + \dot{\tilde{\mathbf q}}
#   \tag{16}$$
# ($\boldsymbol\Lambda$ diagonal positive definite), the Lyapunov function
# $$V = \tfrac12\mathbf S^T\mathbf S \tag{17}$$
# has $\dot V = \mathbf S^T\dot{\mathbf S}$ (18), where, with eq. (13),
# $$\dot{\mathbf S} = \boldsymbol\Lambda\dot{\tilde{\mathbf q}} + \ddot{\mathbf q}_a -
#   \ddot{\mathbf q}_{des} \tag{19}$$
# $$\phantom{\dot{\mathbf S}} = \boldsymbol\Lambda\dot{\tilde{\mathbf q}} -
#   \ddot{\mathbf q}_{des} + \bar{\mathbf M}^{-1}(\bar{\mathbf B}\boldsymbol\tau -
#   \bar{\mathbf h}). \tag{20}$$
# The control
# $$\boldsymbol\tau = \hat{\boldsymbol\tau} - \bar{\mathbf B}^{-1}\bar{\mathbf M}
#   \mathbf K\,\mathrm{sgn}(\mathbf S), \tag{21}$$
# $$\hat{\boldsymbol\tau} = \bar{\mathbf B}^{-1}\left[\bar{\mathbf M}(\ddot{\mathbf q}_{des}
#   - \boldsymbol\Lambda\dot{\tilde{\mathbf q}}) + \bar{\mathbf h}\right] \tag{22}$$
# gives, on a model equal to the plant,
# $$\dot{\mathbf S} = -\mathbf K\,\mathrm{sgn}(\mathbf S), \tag{23}$$
# $$\dot V = -\mathbf S^T\mathbf K\,\mathrm{sgn}(\mathbf S) \le 0. \tag{24}$$
#
# The paper replaces $\mathrm{sgn}$ by a continuous approximation against chattering;
# `hexarot` uses the saturation $\mathrm{sat}(\mathbf S/\Phi)$ with the paper's gains
# $\boldsymbol\Lambda = 10\mathbf I$, $\mathbf K = 100\mathbf I$, $\Phi = 0.5$.
# Inside the boundary layer ($|S_i| < \Phi$) the law is therefore a computed-torque PD:
# $$\ddot{\tilde{\mathbf q}} = -\left(\boldsymbol\Lambda + \tfrac{\mathbf K}{\Phi}\right)
#   \dot{\tilde{\mathbf q}} - \tfrac{\mathbf K\boldsymbol\Lambda}{\Phi}\tilde{\mathbf q},
#   \qquad K_p = \frac{K\Lambda}{\Phi},\quad K_d = \Lambda + \frac{K}{\Phi}.$$
# A plant heavier than the model is then held by a proportional error: the *sag*
# $\Phi\,\bar{\mathbf M}_n^{-1}(\bar{\mathbf h}_n - \bar{\mathbf h}_p)/(K\Lambda)$ at rest
# (model $n$, plant $p$), which section 3.5 compares with the simulations.

# %%
from hexarot import studies
from hexarot.control import SlidingModeGains
from hexarot.plotting import plot_errors, plot_mass_sweep, plot_path

gains = SlidingModeGains()
kp, kd = gains.equivalent_pd()
print(gains)
print("equivalent PD inside the boundary layer: Kp =", kp, " Kd =", kd)
print(f"natural frequency sqrt(Kp) = {np.sqrt(kp[0]):.1f} rad/s, damping ratio "
      f"Kd / (2 sqrt(Kp)) = {kd[0] / (2 * np.sqrt(kp[0])):.2f}")


def fmt(x, scale=1.0, unit="", digits=3):
    return "n/a" if x is None else f"{scale * x:.{digits}g}{unit}"


def run(name, **kwargs):
    """Run a study on the 6 kg model, time it, return (result, summary)."""
    t0 = time.perf_counter()
    res = studies.run_scenario(name, model=robot, **kwargs)
    summary = studies.summarize(res, name)
    wall = time.perf_counter() - t0
    print(f"{name} ({res.controller}, plant {res.platform_mass:g} kg, "
          f"{'continuous' if res.rate is None else f'{res.rate:g} Hz'}): "
          f"{summary['duration_s']:.3f} s simulated in {wall:.2f} s wall; status: "
          f"{res.status}")
    return res, summary


def report(s):
    """The steady-state figures of a summary (after the transient window)."""
    print(f"  completed: {s['completed']}; after t = {s['transient_window_s'][1]} s: "
          f"max position error {fmt(s['max_position_error_m'], 1e3, ' mm')}, "
          f"max orientation error {fmt(s['max_orientation_error_rad'], 1, ' rad')}")
    if s["peak_torque_Nm"]:
        print(f"  peak torque {max(s['peak_torque_Nm']):.1f} N m, max closure residual "
              f"{s['max_closure_residual_m']:.1e} m")


# %% [markdown]
# ## 3.2 Circular motion (Table II, Figs. 2–3)
#
# $X = 0.3\cos\pi t$, $Y = 0.3\sin\pi t$, $Z = 0.55 + 0.2\sin(\pi t/2)$ (m), angles 0,
# for 4 s, starting at rest at the desired start (so the first second is the reaching
# phase, shaded in the error plots and left out of the steady-state figures). The paper
# reports steady-state position errors below 0.3 mm and orientation errors "almost
# zero"; the printed summary gives this run's.

# %%
circle, s_circle = run("circle")
report(s_circle)
print("  max error per coordinate:", {k: f"{v:.2e}" for k, v in
                                    (s_circle["max_error_per_coordinate"] or {}).items()})

# %%
show(plot_path(circle))  # Fig. 2
transient = studies.SCENARIOS["circle"].transient
show(plot_errors(circle, (0, 1, 2), transient))  # Fig. 3
show(plot_errors(circle, (3, 4, 5), transient))

# %% [markdown]
# ## 3.3 Rotational motion (Table III, Fig. 4)
#
# $X = Y = 0$, $Z = 0.55$ m, $\theta = \phi = \psi = (\pi/6)\sin(\pi t/2)$ rad for 4 s.
# The paper reports steady-state orientation errors below $2\times10^{-5}$ rad.

# %%
rotation, s_rotation = run("rotation")
report(s_rotation)
show(plot_errors(rotation, (3, 4, 5), studies.SCENARIOS["rotation"].transient))  # Fig. 4

# %% [markdown]
# **What the $2\times10^{-5}$ rad claim needs.** With the plant equal to the model, the
# law of eqs. (21)–(22) makes the error dynamics exactly linear and stable in continuous
# time, so any steady error left comes from the implementation: the torque held over
# one control period while the state moves on, and the plant's integrator. The same
# study at higher control rates (plant step = control period) and with the controller
# evaluated continuously (at every stage of an RK4 plant) shows how the steady error
# depends on the rate; the table marks which runs meet the paper's figure.

# %%
claim = 2e-5
rate_runs = {1000.0: s_rotation}
for hz in (2000.0, 4000.0):
    rate_runs[hz] = run("rotation", rate=hz, dt=1.0 / hz)[1]
rate_runs[None] = run("rotation", rate=None, integrator="rk4")[1]

rows = ["| control | max orientation error after 1 s (rad) | max position error (mm) "
        "| below 2e-5 rad |", "| --- | --- | --- | --- |"]
for hz, s in rate_runs.items():
    e = s["max_orientation_error_rad"]
    meets = "n/a" if e is None or not s["completed"] else ("yes" if e < claim else "no")
    rows.append(f"| {'continuous (RK4 plant)' if hz is None else f'{hz:g} Hz ZOH'} | "
                f"{fmt(e)} | {fmt(s['max_position_error_m'], 1e3)} | {meets} |")
display(Markdown("\n".join(rows)))
e1, e4 = rate_runs[1000.0]["max_orientation_error_rad"], rate_runs[4000.0][
    "max_orientation_error_rad"]
if e1 and e4:
    print(f"error ratio 1 kHz / 4 kHz: {e1 / e4:.2f} (4 would mean error proportional to "
          "the control period)")

# %% [markdown]
# ## 3.4 Robustness to the platform mass (Figs. 5–10)
#
# The plant's platform mass goes from the nominal 6 kg up to 60 kg (its inertia scales
# with it) while the controller keeps the 6 kg model. Each plant starts at rest at
# $[0\ 0\ 0.55\ 0\ 0\ 0]$ and is sent to the constant target
# $[0.3\ 0.3\ 0.8\ \pi/6\ \pi/6\ \pi/6]$. The paper claims a fast transient, no
# overshoot on the constant target at every mass and errors below 0.3 mm and
# $2\times10^{-5}$ rad. The table lists what each run did; the six figures are the
# paper's Figs. 5–10 (error of each coordinate for each mass; a run that stopped ends
# where it stopped).

# %%
masses = studies.ROBUSTNESS_MASSES
plants = {m: hexarot.load(platform_mass=m) for m in masses}
sweep, sweep_summary = {}, {}
for m in masses:
    sweep[m], sweep_summary[m] = run("step", plant=plants[m])

rows = ["| plant mass (kg) | status | worst overshoot | settling time (s) | final Z error "
        "(mm) | final theta error (rad) | peak torque (N m) |",
        "| --- | --- | --- | --- | --- | --- | --- |"]
for m, s in sweep_summary.items():
    over = max(s["overshoot"].values()) if s["overshoot"] else None
    fe = s["final_error"] or {}
    peak = max(s["peak_torque_Nm"]) if s["peak_torque_Nm"] else None
    rows.append(f"| {m:g} | {'completed' if s['completed'] else s['status']} | "
                f"{fmt(over, 100, ' %')} | {fmt(s['settling_time_s'])} | "
                f"{fmt(fe.get('Z') if s['completed'] else None, 1e3)} | "
                f"{fmt(fe.get('theta') if s['completed'] else None)} | {fmt(peak)} |")
display(Markdown("\n".join(rows)))

# %%
for i in range(6):  # Figs. 5-10: X, Y, Z, theta, phi, psi
    show(plot_mass_sweep(sweep, i))

# %% [markdown]
# ## 3.5 The sag inside the boundary layer
#
# At rest at the target, inside the boundary layer, the law is the PD of §3.1 on the
# model's dynamics, so a plant that needs other holding torques settles at the offset
# $$\tilde{\mathbf q}_\infty = \frac{\Phi}{K\Lambda}\,\bar{\mathbf M}_n^{-1}
#   \left(\bar{\mathbf h}_n - \bar{\mathbf B}_n\bar{\mathbf B}_p^{-1}\bar{\mathbf h}_p
#   \right)$$
# (`hexarot.studies.sag_estimate`). Beside it, the simulated final error (the mean over
# the last 0.5 s of each step run that completed):

# %%
target = np.asarray(studies.SCENARIOS["step"].trajectory.target)
names = ("X", "Y", "Z", "theta", "phi", "psi")
rows = ["| plant mass (kg) | | " + " | ".join(names) + " |",
        "| --- | --- | " + " | ".join("---" for _ in names) + " |"]
for m in masses:
    try:
        est = studies.sag_estimate(robot, plants[m], target)
    except hexarot.HexarotError as exc:
        print(f"{m:g} kg: no estimate, the target is not feasible here ({exc})")
        continue
    s = sweep_summary[m]
    sim = [s["final_error"][n] for n in names] if s["completed"] else None
    rows.append(f"| {m:g} | analytic | " + " | ".join(f"{x:.3g}" for x in est) + " |")
    rows.append("| | simulated | " + (" | ".join(f"{x:.3g}" for x in sim) if sim else
                                       " | ".join("stopped" for _ in names)) + " |")
print("offsets in m (X, Y, Z) and rad (angles)")
display(Markdown("\n".join(rows)))

# %% [markdown]
# ## 3.6 Sliding mode against computed torque at 60 kg
#
# Computed torque with the SMC's boundary-layer gains ($K_p = K\Lambda/\Phi$,
# $K_d = \Lambda + K/\Phi$: the same bandwidth), on the same 6 kg model, against the
# 60 kg plant. Where the SMC stays inside its boundary layer the two laws coincide, so
# any difference comes from the reaching phase, where the SMC saturates.

# %%
heavy = max(masses)
ctc, s_ctc = run("step", plant=plants[heavy], controller="ctc")
rows = ["| controller | status | worst overshoot | settling time (s) | final Z error (mm) "
        "| peak torque (N m) |", "| --- | --- | --- | --- | --- | --- |"]
for label, s in (("sliding mode", sweep_summary[heavy]), ("computed torque", s_ctc)):
    over = max(s["overshoot"].values()) if s["overshoot"] else None
    fz = s["final_error"]["Z"] if s["completed"] and s["final_error"] else None
    peak = max(s["peak_torque_Nm"]) if s["peak_torque_Nm"] else None
    rows.append(f"| {label} | {'completed' if s['completed'] else s['status']} | "
                f"{fmt(over, 100, ' %')} | {fmt(s['settling_time_s'])} | "
                f"{fmt(fz, 1e3)} | {fmt(peak)} |")
display(Markdown("\n".join(rows)))

fig, axes = plt.subplots(2, 1, figsize=(6.5, 4.2), sharex=True)
for label, res in (("sliding mode", sweep[heavy]), ("computed torque", ctc)):
    axes[0].plot(res.t, 1e3 * res.error[:, 2], lw=1, label=label)
    axes[1].plot(res.t, res.error[:, 3], lw=1, label=label)
axes[0].set_ylabel("e_Z (mm)")
axes[1].set_ylabel("e_theta (rad)")
axes[1].set_xlabel("t (s)")
axes[0].set_title(f"step, plant {heavy:g} kg, model 6 kg")
for ax in axes:
    ax.grid(alpha=0.3)
axes[0].legend(fontsize=8)
fig.tight_layout()
show(fig)


# %% [markdown]
# ## 3.7 Robust laws side by side
#
# Inside its boundary layer the paper's law is a PD, so the heavy platform sags. hexarot adds
# two laws on the same interface, each using only the 6 kg model and the measurements:
# `sta`, a (generalised) super-twisting law whose integral term cancels the mismatch, and
# `ismc`, an integral sliding surface (a PID inside its layer). Both track the desired motion
# joined to the measured start by a 1 s quintic blend. All three run here with the motors
# limited to `studies.TORQUE_LIMIT` (200 N m, sized for 60 kg), on the 60 kg step and circle.

# %%
from hexarot.plotting import plot_error_magnitude

laws = ("smc", "sta", "ismc")
need = studies.torque_requirement(samples=101)
print(f"torque limit {studies.TORQUE_LIMIT:g} N m; the 60 kg platform needs "
      f"{need['peak']:.0f} N m on the studies' desired motions")
rows = ["| law | study | status | max position error after the transient | worst overshoot |"
        " chattering (N m/s) |", "| --- | --- | --- | --- | --- | --- |"]
robust_runs = {}
for scen in ("step", "circle"):
    for law in laws:
        res = studies.run_scenario(scen, plant=hexarot.load(platform_mass=60.0), model=robot,
                                   controller=law, torque_limit=studies.TORQUE_LIMIT)
        s = studies.summarize(res, scen)
        robust_runs[(scen, law)] = res
        over = max(s["overshoot"].values()) if s["overshoot"] else None
        err = s["max_position_error_m"]
        rows.append(f"| {law} | {scen} | {s['status'][:40]} | "
                    + (f"{1e3 * err:.3g} mm" if err is not None else "n/a")
                    + f" | {'n/a' if over is None else f'{100 * over:.3g} %'} | "
                    + f"{np.mean(s['chattering_Nm_per_s']):.0f} |")
display(Markdown("\n".join(rows)))
for scen, i in (("step", 2), ("circle", 0)):
    show(plot_error_magnitude({law: robust_runs[(scen, law)] for law in laws}, i,
                              f"{scen}, plant 60 kg, model 6 kg",
                              transient=studies.SCENARIOS[scen].transient))


# %% [markdown]
# ## 3.8 The robot in 3-D
#
# The 6 kg robot at the last simulated pose of the 6 kg step run (an interactive meshcat
# snapshot, which needs a browser with JavaScript).

# %%
def view(robot, pose=None):
    """The robot in an interactive meshcat snapshot, if hexarot.visualization is there."""
    try:
        from hexarot.visualization import inline_viewer
    except ImportError as exc:
        print(f"3-D view skipped: hexarot.visualization is not available ({exc})")
        return
    try:
        display(inline_viewer(robot, pose))
    except hexarot.HexarotError as exc:
        print(f"3-D view at {pose} failed ({exc}); showing the nominal pose instead")
        display(inline_viewer(robot))


# %%
view(robot, sweep[masses[0]].pose[-1])
