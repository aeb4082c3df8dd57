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
# # 4. Any closed-loop mechanism: the generic layer
#
# Notebooks 1–3 follow the paper's 6-RUS. Underneath, `hexarot.core` knows nothing about
# that machine: a mechanism is a **URDF tree** (the loops cut open) plus a **JSON sidecar**
# that names what URDF cannot say — which frames the cuts join (the closures), which joints
# are driven, which are locked, and which frame is the task (format `hexarot-mechanism/2`,
# `docs/mechanism-format.md`). From these, `hexarot.load_mechanism` builds the Pinocchio
# model and its constraint models and checks, at load, that the reference closes, that the
# mechanism can move and that the motors determine the task.
#
# This notebook runs the generic layer on the three machines shipped in
# `robot_description/` — the paper's 6-RUS, a 6-UPS Stewart–Gough platform with prismatic
# actuators and a 3-DOF translational Delta — and ends with a four-bar written inline,
# the "bring your own URDF" case: kinematics, singularities, task-space dynamics,
# simulation, the paper's sliding-mode law on any machine, and export to MuJoCo.
#
# Every number below is computed by the cells; re-run the notebooks
# (`notebooks/README.md`) to refresh the outputs.

# %%
# %matplotlib inline
import tempfile
import time
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
from IPython.display import display

import hexarot

np.set_printoptions(precision=4, suppress=True, linewidth=110)


def show(fig):
    """Display a figure once and release it."""
    display(fig)
    plt.close(fig)


# the shipped sidecars, found from the package (the notebook may run from any directory)
DESCRIPTIONS = Path(hexarot.__file__).resolve().parents[1] / "robot_description"
SIDECARS = {
    "6-RUS": DESCRIPTIONS / "hexarot_mechanism.json",
    "6-UPS": DESCRIPTIONS / "ups6" / "ups6.json",
    "Delta": DESCRIPTIONS / "delta" / "delta.json",
}
# a scratch directory for the four-bar's files and the MuJoCo exports (removed at the end)
scratch = tempfile.TemporaryDirectory(prefix="hexarot_04_")
SCRATCH = Path(scratch.name)
T_START = time.perf_counter()

# %% [markdown]
# ## 4.1 Loading and describing
#
# `load_mechanism(path)` reads a sidecar (or a directory holding one). `mech.describe()`
# lists the joints and their roles, the closures, and the **mobility**: the number of
# joint velocities minus the rank of the closure Jacobian at the reference. Part of the
# mobility may be **idle motions**, which move neither a motor nor the task — a rod with a
# ball joint at each end spins freely about its own axis, as the Delta's rods do. They do
# not matter to the task, and every solver below handles them (minimum-norm steps).

# %%
mechs = {}
for label, path in SIDECARS.items():
    t0 = time.perf_counter()
    mechs[label] = hexarot.load_mechanism(path)
    print(f"{label}: {mechs[label]!r}  (loaded and checked in "
          f"{1e3 * (time.perf_counter() - t0):.1f} ms)")

# %% [markdown]
# The full report of each machine (the 6-RUS cut at its six spherical joints, the 6-UPS at
# its six spherical joints, the Delta at the lower ends of its twelve rods):

# %%
for label, mech in mechs.items():
    print(f"==== {label} " + "=" * 70)
    print(mech.describe())
    print()

# %% [markdown]
# ## 4.2 Forward and inverse kinematics
#
# Both are damped Newton (Levenberg–Marquardt) solves on the closure equations with
# minimum-norm steps: **forward kinematics** holds the motors and moves the other joints
# until every loop closes, then reads the task frame; **inverse kinematics** moves every
# joint until the loops close *and* the task frame is at the target. Neither uses anything
# specific to a machine. The cell moves each machine's task a little away from its
# reference, solves the IK, and feeds the motors back to the FK; then it compares the
# generic IK with each machine's own closed form: the paper machine's leg-by-leg solution
# (`hexarot.load()`), the 6-UPS leg lengths `hexarot.mechanisms.ups6.leg_lengths` (the
# distance between a leg's two joints *is* its actuator's value), and the Delta's motor
# angles `hexarot.mechanisms.delta.motor_angles`.

# %%
from hexarot.mechanisms import delta, ups6

OFFSETS = {  # task offsets from each reference: m, and rad for the angles
    "6-RUS": np.array([0.05, -0.03, 0.05, 0.05, -0.04, 0.10]),
    "6-UPS": np.array([0.10, -0.05, 0.10, 0.05, -0.03, 0.08]),
    "Delta": np.array([0.05, -0.03, 0.10]),
}
targets, solved = {}, {}
for label, mech in mechs.items():
    x_ref = mech.task_coordinates(mech.q_reference)
    target = x_ref + OFFSETS[label]
    t0 = time.perf_counter()
    motors, q = mech.inverse_kinematics(target, return_configuration=True)
    t_ik = time.perf_counter() - t0
    t0 = time.perf_counter()
    x_fk = mech.forward_kinematics(motors, guess=mech.q_reference)
    t_fk = time.perf_counter() - t0
    targets[label], solved[label] = target, q
    print(f"{label}: task {mech.task.names}")
    print(f"  reference {x_ref}\n  target    {target}")
    print(f"  IK motors {motors} ({1e3 * t_ik:.1f} ms)")
    print(f"  |FK(IK(x)) - x|_inf = {np.abs(x_fk - target).max():.1e} ({1e3 * t_fk:.1f} ms), "
          f"closure residual {np.abs(mech.closure_residual(q)).max():.1e}")

closed_forms = {
    "6-RUS": ("hexarot.load().inverse_kinematics", hexarot.load().inverse_kinematics),
    "6-UPS": ("ups6.leg_lengths", ups6.leg_lengths),
    "Delta": ("delta.motor_angles", delta.motor_angles),
}
print()
for label, (name, closed_form) in closed_forms.items():
    mech = mechs[label]
    generic = mech.motor_positions(solved[label])
    own = closed_form(targets[label])
    print(f"{label}: {name:<34} {own}\n       {'generic IK':<34} {generic}"
          f"\n       max difference {np.abs(generic - own).max():.1e} "
          f"({'m' if label == '6-UPS' else 'rad'})")

# %% [markdown]
# ## 4.3 Singularity measures
#
# `mech.singularity(q)` stacks the closure Jacobian $\mathbf J$ with the task Jacobian
# $\mathbf J_x$ or with the motor selection $\mathbf S$, removes the idle motions, and
# reports the smallest singular value and the condition number of each stack:
#
# * **serial** ($[\mathbf J;\ \mathbf J_x]$): it loses rank when the motors can move
#   while the task is held — a leg stretched out or folded, an inverse-kinematic
#   singularity;
# * **parallel** ($[\mathbf J;\ \mathbf S]$): it loses rank when the task can move with
#   the motors locked — the motors no longer hold the platform, a direct-kinematic
#   singularity.
#
# The values mix metres and radians, so they compare configurations of one machine rather
# than machines. At each reference and at the targets of §4.2:

# %%
print(f"{'machine':<8} {'where':<10} {'serial sigma':>12} {'cond':>8} {'parallel sigma':>15} "
      f"{'cond':>8} {'idle':>5}")
for label, mech in mechs.items():
    for where, q in (("reference", mech.q_reference), ("target", solved[label])):
        s = mech.singularity(q)
        print(f"{label:<8} {where:<10} {s.serial_sigma:12.4g} {s.serial_condition:8.3g} "
              f"{s.parallel_sigma:15.4g} {s.parallel_condition:8.3g} {s.idle:5d}")

# %% [markdown]
# Two sweeps toward a singularity, each IK warm-started from the previous configuration:
# the 6-UPS platform turned about its vertical axis ($\psi$) at its home position — the
# classic torsional singularity of a Gough–Stewart platform, where the legs' lines can no
# longer resist a torque about the vertical axis — and the Delta's platform moved out
# along $x$ until an arm and its rods stretch into line (a serial singularity). The 6-UPS
# sweep ignores the actuators' stroke; the cell marks where a leg leaves it.

# %%
def sweep(mech, offsets):
    """Serial and parallel sigma_min along reference + offsets (NaN past a failed IK)."""
    x_ref = mech.task_coordinates(mech.q_reference)
    q, out = mech.q_reference, np.full((len(offsets), 2), np.nan)
    for k, dx in enumerate(offsets):
        try:
            _, q = mech.inverse_kinematics(x_ref + dx, q, return_configuration=True)
        except hexarot.HexarotError as exc:
            print(f"{mech.name}: IK stops at offset {dx}: {type(exc).__name__}")
            break
        s = mech.singularity(q)
        out[k] = s.serial_sigma, s.parallel_sigma
    return out


psi = np.linspace(0.0, 1.75, 71)
ups_sweep = sweep(mechs["6-UPS"], [np.r_[0, 0, 0, 0, 0, a] for a in psi])
home = ups6.home_pose()
lengths = ups6.leg_lengths(home + np.outer(psi, [0, 0, 0, 0, 0, 1]))
l0, stroke = ups6.leg_lengths(home)[0], ups6.DEFAULT_GEOMETRY.stroke
out_of_stroke = np.any(np.abs(lengths - l0) > stroke, axis=1)
k_sing = int(np.nanargmin(ups_sweep[:, 1]))
print(f"6-UPS: smallest parallel sigma {ups_sweep[k_sing, 1]:.3g} at psi = {psi[k_sing]:.3f} rad "
      f"({np.degrees(psi[k_sing]):.1f} deg); a leg leaves its stroke [{l0 - stroke:.3f}, "
      f"{l0 + stroke:.3f}] m from psi = "
      + (f"{psi[np.argmax(out_of_stroke)]:.3f} rad" if out_of_stroke.any() else "(never)"))

reach = np.linspace(0.0, 1.2, 61)
delta_sweep = sweep(mechs["Delta"], [np.r_[r, 0, 0] for r in reach])
delta_ref = mechs["Delta"].task_coordinates(mechs["Delta"].q_reference)
in_reach = delta.reachable(delta_ref + np.outer(reach, [1, 0, 0]))
print(f"Delta: the closed form reaches {in_reach.sum()} of the {len(reach)} offsets (up to "
      f"{reach[in_reach].max():.3f} m); the generic IK solved "
      f"{np.isfinite(delta_sweep[:, 0]).sum()}; smallest serial sigma "
      f"{np.nanmin(delta_sweep[:, 0]):.3g}")

fig, axes = plt.subplots(1, 2, figsize=(10, 3.4))
axes[0].plot(np.degrees(psi), ups_sweep[:, 0], label="serial")
axes[0].plot(np.degrees(psi), ups_sweep[:, 1], label="parallel")
if out_of_stroke.any():
    axes[0].axvspan(np.degrees(psi[np.argmax(out_of_stroke)]), np.degrees(psi[-1]),
                    color="0.9", label="a leg out of its stroke")
axes[0].set_xlabel("psi (deg)")
axes[0].set_title("6-UPS, platform turned about z at home", fontsize=10)
axes[1].plot(reach, delta_sweep[:, 0], label="serial")
axes[1].plot(reach, delta_sweep[:, 1], label="parallel")
axes[1].set_xlabel("x offset from the reference (m)")
axes[1].set_title("Delta, platform moved along x", fontsize=10)
for ax in axes:
    ax.set_ylabel("smallest singular value")
    ax.set_ylim(bottom=0)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
fig.tight_layout()
show(fig)

# %% [markdown]
# ## 4.4 Task-space dynamics
#
# With $\mathbf T$ mapping task rates to joint velocities on the closure manifold
# ($\mathbf v = \mathbf T\dot{\mathbf x}$, idle motions removed by the minimum-norm
# inverse), the joint-space dynamics reduce to the task space as the paper's eq. (13),
# $$\bar{\mathbf M}\ddot{\mathbf x} + \bar{\mathbf h} = \bar{\mathbf B}\boldsymbol\tau,
#   \qquad \bar{\mathbf M} = \mathbf T^T\mathbf M\mathbf T,\quad
#   \bar{\mathbf h} = \mathbf T^T(\mathbf h + \mathbf M\mathbf a_0),\quad
#   \bar{\mathbf B} = \mathbf T^T\mathbf S^T,$$
# `mech.task_space_dynamics(q, v)`. At rest, $\bar{\mathbf h}$ is the weight seen in the
# task coordinates and $\bar{\mathbf B}^{-1}\bar{\mathbf h}$ the motor torques (forces,
# for the 6-UPS) that hold the machine still; they are compared with
# `mech.inverse_dynamics(q, v, 0)`, which solves for torques and closure forces together.
# With the platform moving, $\bar{\mathbf h}$ gains the velocity terms.

# %%
for label, mech in mechs.items():
    q, v0 = mech.q_reference, np.zeros(mech.model.nv)
    ts = mech.task_space_dynamics(q, v0)
    hold = np.linalg.solve(ts.B_bar, ts.h_bar)
    inv = mech.inverse_dynamics(q, v0, np.zeros(mech.task.size))
    unit = "N" if label == "6-UPS" else "N m"
    print(f"{label}: eigenvalues of M_bar {np.linalg.eigvalsh(ts.M_bar)}")
    print(f"  h_bar at rest (the weight in task coordinates) {ts.h_bar}")
    print(f"  holding {unit}: B_bar^-1 h_bar {hold}")
    print(f"  max |B_bar^-1 h_bar - inverse_dynamics tau| = {np.abs(hold - inv.tau).max():.1e}")
    v = mech.velocity_from_task(q, np.r_[0.2, -0.1, 0.1, np.zeros(mech.task.size - 3)])
    moving = mech.task_space_dynamics(q, v)
    print(f"  moving at x_dot = {np.r_[0.2, -0.1, 0.1]} m/s: h_bar - h_bar(rest) = "
          f"{moving.h_bar - ts.h_bar}")

# %% [markdown]
# ## 4.5 Simulation
#
# `hexarot.core.simulation.simulate_mechanism(mech, q0, v0, torque_law, duration, dt)`
# integrates the constrained dynamics (RK4 by default) with the loops projected closed
# every `project_every` steps. Without torque or friction the mechanical energy must be
# conserved: the drift left is the integrator's. Each machine starts at its reference with
# its motors moving (`velocity_from_motors` gives the full joint velocity on the closure
# manifold) and falls freely for half a second, at 1 kHz and at 2 kHz.

# %%
from hexarot.core.simulation import simulate_mechanism

RATES = {"6-RUS": 0.5, "6-UPS": 0.1, "Delta": 0.5}  # rad/s, m/s for the heavy 6-UPS
STEPS = (1e-3, 5e-4)  # s
runs = {}
for label, mech in mechs.items():
    q0 = mech.q_reference
    v0 = mech.velocity_from_motors(q0, RATES[label] * np.sin(1.0 + np.arange(mech.n_actuators)))
    drifts = []
    for dt in STEPS:
        t0 = time.perf_counter()
        runs[label, dt] = run = simulate_mechanism(mech, q0, v0, None, duration=0.5, dt=dt)
        drifts.append(np.abs(run.energy - run.energy[0]).max())
        print(f"{label}, dt = {1e3 * dt:g} ms: {run.status}, {len(run.t) - 1} steps in "
              f"{time.perf_counter() - t0:.2f} s; kinetic energy up to {run.kinetic.max():.4g} "
              f"J, |E(t) - E(0)| <= {drifts[-1]:.2e} J, closure residual <= "
              f"{run.closure_residual.max():.1e}")
    print(f"  halving the step divides the energy error by {drifts[0] / drifts[1]:.3g}; "
          f"relative to the peak kinetic energy, {drifts[0] / run.kinetic.max():.1e}")

fig, axes = plt.subplots(2, 3, figsize=(12, 5.2), sharex=True)
for col, label in zip(axes.T, mechs, strict=True):
    run = runs[label, STEPS[0]]
    col[0].plot(run.t, run.kinetic - run.kinetic[0], label="kinetic")
    col[0].plot(run.t, run.potential - run.potential[0], label="potential")
    col[0].set_title(label)
    for dt in STEPS:
        run = runs[label, dt]
        col[1].semilogy(run.t, np.abs(run.energy - run.energy[0]) + 1e-16,
                        label=f"dt = {1e3 * dt:g} ms")
    col[0].set_ylabel("change since t = 0 (J)")
    col[1].set_ylabel("|E(t) - E(0)| (J)")
    col[1].set_xlabel("t (s)")
    for ax in col:
        ax.grid(alpha=0.3)
axes[0, 0].legend(fontsize=8)
axes[1, 0].legend(fontsize=8)
fig.suptitle("free fall from the reference: energy traded, total conserved", fontsize=11)
fig.tight_layout()
show(fig)

# %% [markdown]
# The error is RK4's truncation, concentrated where the motion is fastest (on the Delta,
# its light rods spinning about their own axes), and falls at least as fast as
# RK4's order, $2^4$, when the step is halved — except on the 6-UPS, whose energies are
# so large that it is at round-off already.

# %% [markdown]
# A `torque_law(t, q, v) -> tau` closes the loop on the simulator. The simplest is a
# constant torque: the holding torque of §4.4 keeps the machine at rest at its reference,
# and the same torque with a small offset on the first motor sets it drifting (a held
# torque is no controller). On the Delta, for one second:

# %%
mech = mechs["Delta"]
q_ref, v_rest = mech.q_reference, np.zeros(mech.model.nv)
hold = mech.inverse_dynamics(q_ref, v_rest, np.zeros(3)).tau
x_ref = mech.task_coordinates(q_ref)
fig, ax = plt.subplots(figsize=(6.5, 3.2))
for name, tau in (("holding torque", hold), ("holding torque + 1 N m on motor 1",
                                              hold + np.r_[1.0, 0.0, 0.0])):
    run = simulate_mechanism(mech, q_ref, None, lambda t, q, v, tau=tau: tau, duration=1.0)
    drift = np.array([mech.task_coordinates(q) for q in run.q]) - x_ref
    print(f"{name}: tau = {tau} N m, platform displacement after 1 s "
          f"{drift[-1]} m (|.|_inf <= {np.abs(drift).max():.1e})")
    ax.semilogy(run.t, np.linalg.norm(drift, axis=1) + 1e-18, label=name)
ax.set_xlabel("t (s)")
ax.set_ylabel("|x(t) - x_ref| (m)")
ax.set_title("Delta under constant motor torques", fontsize=10)
ax.grid(alpha=0.3)
ax.legend(fontsize=8)
show(fig)

# %% [markdown]
# ## 4.6 The paper's sliding-mode law on any machine
#
# `hexarot.control.mechanism.TaskSlidingMode` is the law of notebook 3 (eqs. 15–22)
# written on a mechanism's task-space dynamics of §4.4: with $\mathbf e = \mathbf x -
# \mathbf x_{des}$ and $\mathbf S = \boldsymbol\Lambda\mathbf e + \dot{\mathbf e}$,
# $$\boldsymbol\tau = \bar{\mathbf B}^{-1}\left[\bar{\mathbf M}(\ddot{\mathbf x}_{des} -
#   \boldsymbol\Lambda\dot{\mathbf e} - \mathbf K\,\mathrm{sat}(\mathbf S/\Phi)) +
#   \bar{\mathbf h}\right],$$
# the paper's gains by default. It needs as many motors as task coordinates: six for the
# 6-UPS (a pose), three for the Delta (a position). `run_mechanism_loop` samples it at
# 1 kHz with a zero-order hold on a simulated plant — here the same model — and stops with
# a `status` if the mechanism leaves its workspace. Each machine tracks a small horizontal
# circle through its reference, `TaskTrajectory.circle`, starting on the circle at rest
# (its configuration from the IK), so the start transient is the circle's initial speed.

# %%
from hexarot.control.mechanism import TaskSlidingMode, TaskTrajectory
from hexarot.control.mechanism_loop import run_mechanism_loop

CIRCLE_RADIUS = {"6-UPS": 0.10, "Delta": 0.05}  # m
OMEGA, DURATION = np.pi, 2.0  # rad/s (one turn in 2 s), s
loops = {}
for label, radius in CIRCLE_RADIUS.items():
    mech = mechs[label]
    x_ref = mech.task_coordinates(mech.q_reference)
    centre = x_ref - radius * np.eye(mech.task.size)[0]  # the circle passes through x_ref
    circle = TaskTrajectory.circle(centre, radius, OMEGA)
    q0 = mech.inverse_kinematics(circle(0.0)[0], return_configuration=True)[1]
    smc = TaskSlidingMode(mech)
    t0 = time.perf_counter()
    loops[label] = run = run_mechanism_loop(mech, smc, DURATION, trajectory=circle, q0=q0)
    print(f"{label}: Lambda = {smc.lam[0]:g}, K = {smc.k[0]:g}, Phi = {smc.phi[0]:g}; circle "
          f"radius {radius} m about {centre}; {run.status} ({time.perf_counter() - t0:.2f} s)")
    err = np.array2string(run.max_error(1.0), formatter={"float_kind": "{:.1e}".format})
    print(f"  max |error| after 1 s, {' '.join(run.task_names)}: {err}")
    print(f"  peak |tau| {np.nanmax(np.abs(run.tau), axis=0)} "
          f"({'N' if label == '6-UPS' else 'N m'}), plant closure residual <= "
          f"{np.nanmax(run.closure_residual):.1e}")

fig, axes = plt.subplots(1, 3, figsize=(13, 3.6))
for ax, (label, run) in zip(axes[:2], loops.items(), strict=True):
    for k, name in enumerate(run.task_names):
        ax.semilogy(run.t, np.abs(run.error[:, k]) + 1e-16, lw=0.9, label=name)
    ax.set_title(f"{label}: |task error| (m, rad)", fontsize=10)
    ax.set_xlabel("t (s)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, ncol=2)
for label, run in loops.items():
    axes[2].plot(run.task_desired[:, 0] - run.task_desired[0, 0], run.task_desired[:, 1],
                 "k:", lw=1)
    axes[2].plot(run.task[:, 0] - run.task_desired[0, 0], run.task[:, 1], lw=1.2, label=label)
axes[2].set_aspect("equal")
axes[2].set_xlabel("x - x_ref (m)")
axes[2].set_ylabel("y (m)")
axes[2].set_title("the circles (dotted: desired)", fontsize=10)
axes[2].legend(fontsize=8)
axes[2].grid(alpha=0.3)
fig.tight_layout()
show(fig)

# %% [markdown]
# ## 4.7 Export to MuJoCo
#
# `hexarot.formats.write_mjcf(mech, path)` writes the mechanism as MJCF: the tree as nested
# bodies placed at the assembled reference (so `qpos0` closes every loop), each closure as
# a `connect` (a `weld` for `frame_6d`) between two sites, each motor as an actuator. MuJoCo
# closes loops *softly* (a constraint with a short time constant), so the check here is
# that, started from `mj_resetData` and stepped for 0.2 s under the holding torque plus
# offsets, the loops stay closed — the distance between each closure's two sites, and
# MuJoCo's own equality-constraint violations `efc_pos` — and that the motion is the one
# `simulate_mechanism` computes under the same torque.

# %%
import mujoco

from hexarot.formats import pinocchio_state, write_mjcf

EQUALITY = mujoco.mjtConstraint.mjCNSTR_EQUALITY


def mujoco_check(mech, duration=0.2, h=1e-3):
    """Step the MJCF export from mj_resetData under a constant torque; per 1 ms sample the
    largest site distance and efc_pos, and the task against simulate_mechanism's."""
    path = write_mjcf(mech, SCRATCH / f"{mech.name}.xml")
    m = mujoco.MjModel.from_xml_path(str(path))
    d = mujoco.MjData(m)
    mujoco.mj_resetData(m, d)
    q_ref, v_rest = mech.q_reference, np.zeros(mech.model.nv)
    hold = mech.inverse_dynamics(q_ref, v_rest, np.zeros(mech.task.size)).tau
    scale = np.maximum(np.abs(hold), 0.05 * np.abs(hold).max() + 0.05)
    tau = hold + 0.3 * scale * np.cos(np.arange(mech.n_actuators))
    d.ctrl[:] = tau  # the actuators are in motor order
    ours = simulate_mechanism(mech, q_ref, None, lambda t, q, v: tau, duration=duration, dt=h)
    sites = [(mech.model.frames[a].name, mech.model.frames[b].name)
             for a, b in mech.closure_frame_ids]
    n, sub = len(ours.t) - 1, int(round(h / m.opt.timestep))
    gap, efc, task_diff = np.zeros(n + 1), np.zeros(n + 1), np.zeros(n + 1)
    for k in range(n + 1):
        if k:
            mujoco.mj_step(m, d, nstep=sub)
        mujoco.mj_forward(m, d)
        gap[k] = max(np.linalg.norm(d.site(a).xpos - d.site(b).xpos) for a, b in sites)
        efc[k] = np.abs(d.efc_pos[d.efc_type == EQUALITY]).max()
        theirs = mech.task_coordinates(pinocchio_state(mech, m, d.qpos)[0])
        task_diff[k] = np.abs(theirs - mech.task_coordinates(ours.q[k])).max()
    moved = np.abs(mech.task_coordinates(ours.q[-1]) - mech.task_coordinates(q_ref)).max()
    return m, ours.t, gap, efc, task_diff, moved


mj_results = {}
for label, mech in mechs.items():
    t0 = time.perf_counter()
    m, t, gap, efc, task_diff, moved = mj_results[label] = mujoco_check(mech)
    print(f"{label}: MJCF with {m.nbody - 1} bodies, {m.njnt} joints, {m.neq} connects, "
          f"{m.nu} motors, timestep {m.opt.timestep:g} s ({time.perf_counter() - t0:.2f} s)")
    print(f"  task moved {moved:.3g} in 0.2 s; loop gap <= {gap.max():.1e} m, "
          f"|efc_pos| <= {efc.max():.1e}; MuJoCo vs simulate_mechanism: task within "
          f"{task_diff.max():.1e}")

# %%
fig, axes = plt.subplots(1, 2, figsize=(10, 3.4))
for label, (_, t, gap, efc, task_diff, _) in mj_results.items():
    line, = axes[0].semilogy(t, gap + 1e-18, label=f"{label}, site distance")
    axes[0].semilogy(t, efc + 1e-18, ":", color=line.get_color(), label=f"{label}, |efc_pos|")
    axes[1].semilogy(t, task_diff + 1e-18, label=label)
axes[0].set_title("MuJoCo: the loops' largest opening", fontsize=10)
axes[0].set_ylabel("m")
axes[1].set_title("MuJoCo vs simulate_mechanism: task coordinates", fontsize=10)
axes[1].set_ylabel("max |difference| (m, rad)")
for ax in axes:
    ax.set_xlabel("t (s)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
fig.tight_layout()
show(fig)

# %% [markdown]
# ## 4.8 Bring your own URDF: a four-bar
#
# Any loop that can be cut into a tree is written the same way. A planar four-bar: a
# crank (actuated) turning about the origin, a coupler, and a rocker pivoting on the
# ground a distance $d$ away; the loop is cut where the coupler meets the rocker, and the
# task is a point on the coupler (a "position" task: the coupler curve). Every joint turns
# about $y$, so the linkage moves in the vertical $x$–$z$ plane; a positive angle turns $x$
# toward $-z$, so in the plane $(x, w)$ with $w = -z$ the usual counter-clockwise formulas
# hold, and the linkage hangs below its pivots under gravity. The lengths make it a Grashof
# crank-rocker (shortest + longest ≤ the other two, the shortest link the crank): the crank
# can turn all the way round. The URDF is a string; the sidecar a dict.

# %%
import json

A, B, C, D = 0.08, 0.30, 0.22, 0.28  # crank, coupler, rocker, ground (m)
POINT = (0.15, 0.10)  # the coupler point in the coupler's frame (along it, across it), m


def link(name, mass, length):
    """A slender bar along its own x: mass and inertia about its centre."""
    i = mass * length**2 / 12
    return (f'<link name="{name}"><inertial><origin xyz="{length / 2} 0 0"/>'
            f'<mass value="{mass}"/><inertia ixx="1e-5" iyy="{i}" izz="{i}" ixy="0" ixz="0" '
            f'iyz="0"/></inertial></link>')


def joint(name, parent, child, x=0.0, z=0.0, kind="revolute"):
    axis = '<axis xyz="0 1 0"/><limit lower="-100" upper="100" effort="5" velocity="20"/>'
    return (f'<joint name="{name}" type="{kind}"><origin xyz="{x} 0 {z}"/>'
            f'<parent link="{parent}"/><child link="{child}"/>'
            f'{axis if kind == "revolute" else ""}</joint>')


FOURBAR_URDF = "\n".join([
    '<?xml version="1.0"?>', '<robot name="fourbar">', '<link name="ground"/>',
    link("crank", 0.3, A), link("coupler", 0.8, B), link("rocker", 0.6, C),
    '<link name="coupler_end"/>', '<link name="rocker_end"/>', '<link name="coupler_point"/>',
    joint("crank_joint", "ground", "crank"),
    joint("coupler_joint", "crank", "coupler", x=A),
    joint("rocker_joint", "ground", "rocker", x=D),
    joint("coupler_end_fixed", "coupler", "coupler_end", x=B, kind="fixed"),
    joint("rocker_end_fixed", "rocker", "rocker_end", x=C, kind="fixed"),
    joint("coupler_point_fixed", "coupler", "coupler_point", x=POINT[0], z=-POINT[1],
          kind="fixed"),
    "</robot>"])


def fourbar_closed_form(crank):
    """(coupler joint, rocker joint, coupler point [x, w]) in closed form, in the (x, w = -z)
    plane: the coupler end is where the circles about the crank tip (radius B) and the
    rocker pivot (radius C) meet, the intersection on the +w side of the line between them
    (the open branch, hanging below the pivots)."""
    tip = A * np.array([np.cos(crank), np.sin(crank)])
    e = np.array([D, 0.0]) - tip
    dist = np.linalg.norm(e)
    along = (B**2 - C**2 + dist**2) / (2 * dist)
    u = e / dist
    end = tip + along * u + np.sqrt(B**2 - along**2) * np.array([-u[1], u[0]])
    coupler = np.arctan2(*(end - tip)[::-1])  # the coupler's absolute angle
    rocker = np.arctan2(*(end - [D, 0.0])[::-1])
    c, s = np.cos(coupler), np.sin(coupler)
    point = tip + np.array([c * POINT[0] - s * POINT[1], s * POINT[0] + c * POINT[1]])
    return np.angle(np.exp(1j * (coupler - crank))), rocker, point


crank0 = 0.6
coupler0, rocker0, _ = fourbar_closed_form(crank0)
FOURBAR_SIDECAR = {
    "format": "hexarot-mechanism/2",
    "name": "fourbar",
    "urdf": "fourbar.urdf",
    "closures": [{"name": "coupler_rocker", "type": "point_3d", "frame_a": "coupler_end",
                  "frame_b": "rocker_end"}],
    "actuated_joints": ["crank_joint"],
    "task": {"frame": "coupler_point", "coordinates": "position"},
    # rounded, so not quite closed: the load assembles it
    "reference_configuration": {"crank_joint": crank0, "coupler_joint": round(coupler0, 1),
                                "rocker_joint": round(rocker0, 1)},
}
(SCRATCH / "fourbar.urdf").write_text(FOURBAR_URDF)
(SCRATCH / "fourbar.json").write_text(json.dumps(FOURBAR_SIDECAR, indent=2))
fourbar = hexarot.load_mechanism(SCRATCH / "fourbar.json")
print(fourbar.describe())

# %% [markdown]
# The mobility is one, yet the task has three coordinates: a point on the coupler can only
# follow its curve. The forward kinematics over a full turn of the crank draws the coupler
# curve, warm-started from one crank angle to the next, and is checked against the closed
# form; the singularity measures along the turn show no singularity (a crank-rocker has
# none while the crank turns), and a free swing under gravity conserves energy. An
# out-of-plane component would show a mistake in the URDF: $y$ must stay 0.

# %%
cranks = crank0 + np.linspace(0.0, 2 * np.pi, 145)
q, curve, worst, sigmas = fourbar.q_reference, [], 0.0, []
for crank in cranks:
    x, q = fourbar.forward_kinematics([crank], guess=q, return_configuration=True)
    coupler, rocker, point = fourbar_closed_form(crank)
    joints = [q[fourbar.model.joints[fourbar.model.getJointId(n)].idx_q]
              for n in ("coupler_joint", "rocker_joint")]
    worst = max(worst, np.abs(x - [point[0], 0.0, -point[1]]).max(),
                np.abs(np.angle(np.exp(1j * (np.array(joints) - [coupler, rocker])))).max())
    curve.append(x)
    s = fourbar.singularity(q)
    sigmas.append((s.serial_sigma, s.parallel_sigma))
curve, sigmas = np.array(curve), np.array(sigmas)
print(f"coupler curve: {len(cranks)} crank angles, max |generic - closed form| = {worst:.1e} "
      f"(m, rad), |y| <= {np.abs(curve[:, 1]).max():.1e} m")
print(f"smallest serial sigma {sigmas[:, 0].min():.3g}, parallel sigma "
      f"{sigmas[:, 1].min():.3g} over the turn")

swing = simulate_mechanism(fourbar, fourbar.q_reference, None, None, duration=2.0, dt=1e-3)
crank_path = swing.joint("crank_joint")
print(f"free swing from rest, 2 s: {swing.status}; crank between {crank_path.min():.3f} and "
      f"{crank_path.max():.3f} rad; |E(t) - E(0)| <= "
      f"{np.abs(swing.energy - swing.energy[0]).max():.1e} J of "
      f"{swing.kinetic.max():.3g} J kinetic")

_, t_mj, gap_mj, efc_mj, diff_mj, _ = mujoco_check(fourbar)
print(f"MuJoCo export: loop gap <= {gap_mj.max():.1e} m over 0.2 s, task within "
      f"{diff_mj.max():.1e} m of simulate_mechanism")

# %%
fig, axes = plt.subplots(1, 2, figsize=(11, 4))
ax = axes[0]
ax.plot(curve[:, 0], curve[:, 2], color="tab:red", lw=2, label="coupler curve")
for crank, color in ((crank0, "tab:blue"), (crank0 + 2.5, "tab:green")):  # two positions
    coupler, rocker, point = fourbar_closed_form(crank)
    tip = A * np.array([np.cos(crank), np.sin(crank)])
    end = np.array([D, 0.0]) + C * np.array([np.cos(rocker), np.sin(rocker)])
    bars = np.array([[0.0, 0.0], tip, end, [D, 0.0]]) * [1, -1]  # (x, w) -> (x, z)
    ax.plot(*bars.T, "o-", color=color, lw=1.5, ms=3, label=f"crank at {crank:.2f} rad")
    ax.fill(*(np.array([tip, end, point]) * [1, -1]).T, color=color, alpha=0.15)
    ax.plot(point[0], -point[1], "*", color=color, ms=10)
ax.plot([0, D], [0, 0], "k^", ms=8, label="ground pivots")
ax.set_aspect("equal")
ax.set_xlabel("x (m)")
ax.set_ylabel("z (m)")
ax.set_title("four-bar: the linkage and the coupler point's curve", fontsize=10)
ax.legend(fontsize=8, loc="lower left")
ax.grid(alpha=0.3)
axes[1].plot(swing.t, swing.kinetic - swing.kinetic[0], label="kinetic")
axes[1].plot(swing.t, swing.potential - swing.potential[0], label="potential")
axes[1].plot(swing.t, swing.energy - swing.energy[0], "k", label="total")
axes[1].set_xlabel("t (s)")
axes[1].set_ylabel("change since t = 0 (J)")
axes[1].set_title("free swing under gravity", fontsize=10)
axes[1].legend(fontsize=8)
axes[1].grid(alpha=0.3)
fig.tight_layout()
show(fig)

# %%
scratch.cleanup()
print(f"notebook computed in {time.perf_counter() - T_START:.1f} s")
