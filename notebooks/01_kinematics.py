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
# # 1. Kinematics of the 6-RUS manipulator (paper §II–III.A, eqs. 1–7)
#
# A tutorial reading of Jafarinasab, Keshmiri, Azizan and Danesh, *Sliding Mode Control
# of a Novel 6-DOF Parallel Manipulator with Rotary Actuators* (2011), with `hexarot`.
# This notebook covers the mechanism (§II) and its kinematics (§III.A): the generalized
# coordinates (eq. 1), the closure equations and their Jacobian (eqs. 2–4), velocity and
# acceleration kinematics (eqs. 5–7), inverse and forward kinematics, singularities, the
# design study behind the default geometry and the workspace.
#
# Every number below is computed by the cells. The default geometry comes from a design
# study (`hexarot.design`) and may change; re-run the notebooks (`notebooks/README.md`)
# to refresh the outputs.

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
# ## 1.1 The mechanism (§II) and its geometry
#
# A fixed base and a moving platform are joined by six legs. Each leg is a **R**evolute
# motor joint on the base, a lower link (crank, length $l$), a **U**niversal joint, an
# upper link (length $l'$) and a **S**pherical joint on the platform: a 6-RUS chain. The
# paper gives the masses and lengths (Table I); everything else — joint radii and
# angles, motor-axis directions, the reference of $Z$, the Euler convention, inertias —
# it leaves open, so `hexarot` chooses them and states them in `hexarot.Geometry`:

# %%
import dataclasses

TABLE_I = ("platform_mass", "lower_link_mass", "upper_link_mass", "lower_link_length",
           "upper_link_length")
ANGLES = tuple(f.name for f in dataclasses.fields(geometry)
               if any(k in f.name for k in ("angle", "rotation", "yaw", "tilt")))


def unit(name):
    if name in ANGLES:
        return "deg"
    if name.endswith("mass"):
        return "kg"
    if name == "gravity":
        return "m/s²"
    return "" if name in ("elbow", "platform_inertia_scale") else "m"


rows = ["| field | value | unit | source |", "| --- | --- | --- | --- |"]
for f in dataclasses.fields(geometry):
    v = getattr(geometry, f.name)
    v = np.rad2deg(v) if f.name in ANGLES else v
    src = ("Table I" if f.name in TABLE_I else "constant" if f.name == "gravity"
           else "a plant's payload (uncertainty studies); the design's is the default"
           if f.name in ("com_offset_x", "com_offset_y", "platform_inertia_scale")
           else "hexarot's choice")
    rows.append(f"| `{f.name}` | {v:.4g} | {unit(f.name)} | {src} |")
display(Markdown("\n".join(rows)))

# %% [markdown]
# ### Conventions (`hexarot.geometry`)
#
# * **World frame**: $z$ up, gravity along $-z$, origin on the axis of symmetry. The six
#   motor axes pass through points at height `base_height` above the origin, and
#   **$Z$ is measured from the world origin** — `base_height` is the reference of $Z$
#   (0 would mean $Z$ counted from the motor-axis plane).
# * **Task coordinates**: $q_a = [X\ Y\ Z\ \theta\ \phi\ \psi]$ of the *platform frame*,
#   with orientation
#   $$R = R_x(\theta)\,R_y(\phi)\,R_z(\psi)$$
#   (intrinsic XYZ Cardan angles, singular only at $\phi = \pm\pi/2$).
# * **Joint depth**: the spherical-joint centres sit on a circle of radius
#   `platform_radius` in a plane `joint_depth` *below* the platform frame: the platform
#   frame is a tool point above the joint ring.
# * Legs come in three mirror-symmetric pairs at 0°, 120° and 240°.
#
# The module's own statement of its conventions (including where $\alpha_i = 0$ is and
# which way the motors turn) is printed below, and the cell after it checks them on the
# geometry's arrays.

# %%
doc = hexarot.geometry.__doc__ or ""
print(doc[max(doc.find("Conventions"), 0):].strip())

# %%
from hexarot.geometry import euler_to_rotation, rotation_to_euler

th, ph, ps = 0.3, -0.2, 0.5
rx = np.array([[1, 0, 0], [0, np.cos(th), -np.sin(th)], [0, np.sin(th), np.cos(th)]])
ry = np.array([[np.cos(ph), 0, np.sin(ph)], [0, 1, 0], [-np.sin(ph), 0, np.cos(ph)]])
rz = np.array([[np.cos(ps), -np.sin(ps), 0], [np.sin(ps), np.cos(ps), 0], [0, 0, 1]])
R = euler_to_rotation(np.array([th, ph, ps]))
print("R == Rx Ry Rz:", np.allclose(R, rx @ ry @ rz),
      "| angles back:", rotation_to_euler(R))
print("motor-axis points, height above the world origin (m):", geometry.base_points[:, 2])
print("spherical joints, z in the platform frame (m):       ",
      geometry.platform_points[:, 2])
print("motor axes (world):\n", geometry.motor_axes)
print("crank direction at alpha = 0 (world):\n", geometry.crank_zero)

# %% [markdown]
# ## 1.2 Generalized coordinates and closure (eqs. 1–4)
#
# The paper models the chain with 24 generalized coordinates, the platform pose, the six
# motor angles and the twelve universal-joint angles:
# $$\mathbf q = [X\ Y\ Z\ \theta\ \phi\ \psi,\ \alpha_1 \dots \alpha_6,\
#   \beta_1 \dots \beta_6,\ \gamma_1 \dots \gamma_6]^T \tag{1}$$
# Cutting every leg at its spherical joint leaves a tree (this is the Pinocchio model);
# the six cuts give 18 closure equations
# $$F_i(\mathbf q) = 0,\qquad i = 1,\dots,18, \tag{2}$$
# here the world-frame vector from the platform side to the leg side of each spherical
# joint. Differentiating,
# $$\mathbf J \dot{\mathbf q} = \mathbf 0,\qquad \mathbf J = \partial F/\partial
#   \mathbf q \in \mathbb R^{18\times 24}, \tag{3}$$
# and splitting $\mathbf q$ into independent $\mathbf q_a$ and dependent
# $\mathbf q_d$ coordinates,
# $$[\mathbf J_a\ \ \mathbf J_d]\begin{bmatrix}\dot{\mathbf q}_a\\ \dot{\mathbf q}_d
#   \end{bmatrix} = \mathbf 0. \tag{4}$$
#
# `robot.configuration(pose)` solves every leg in closed form, so the residual is at
# round-off; a perturbed $\mathbf q$ opens the loops. $\mathbf J$ is checked against
# central finite differences of $F$.

# %%
pose = np.array([0.05, -0.03, 0.60, 0.05, -0.04, 0.10])  # a pose near the nominal one
print("coordinates:", robot.coordinate_names)
q = robot.configuration(pose)
print("q =", q)
print(f"closure residual |F(q)|_inf = {np.abs(robot.constraint_residual(q)).max():.2e} m")
q_off = q.copy()
q_off[6] += 0.01  # turn motor 1 by 0.01 rad, nothing else
F_off = robot.constraint_residual(q_off).reshape(6, 3)
print("turning motor 1 alone opens loop 1 only; |F| per leg (m):",
      np.linalg.norm(F_off, axis=1))

J = robot.constraint_jacobian(q)
h = 1e-6
J_fd = np.column_stack([
    (robot.constraint_residual(q + h * e) - robot.constraint_residual(q - h * e)) / (2 * h)
    for e in np.eye(24)])
print("J:", J.shape, f"| max |J - J_fd| = {np.abs(J - J_fd).max():.2e}")

# %%
fig, ax = plt.subplots(figsize=(7, 4.2))
ax.spy(np.abs(J) > 1e-12, markersize=4)
for c in (5.5, 11.5, 17.5):
    ax.axvline(c, color="0.6", lw=0.8)
for r in np.arange(2.5, 17, 3):
    ax.axhline(r, color="0.9", lw=0.8)
ax.set_xticks([2.5, 8.5, 14.5, 20.5], ["pose", "alpha", "beta", "gamma"])
ax.set_yticks(np.arange(1, 18, 3), [f"leg {i}" for i in range(1, 7)])
ax.set_title("sparsity of the 18 x 24 constraint Jacobian J")
show(fig)

# %% [markdown]
# The pose columns ($\mathbf J_a$, 18×6) tie every leg to the platform; the joint
# columns ($\mathbf J_d$, 18×18) are block diagonal once reordered leg by leg: leg
# $i$'s closure involves only $\alpha_i, \beta_i, \gamma_i$. That is why
# $\mathbf J_d^{-1}$ in eqs. (5)–(6) costs six 3×3 solves, and why a singular block of
# $\mathbf J_d$ is a *leg* (serial) singularity.
#
# ## 1.3 Inverse and forward kinematics
#
# **Inverse kinematics** is closed form: leg $i$ closes when the crank tip
# $\mathbf c_i(\alpha_i)$ is at distance $l'$ from its spherical joint $\mathbf p_i$,
# i.e. $A_i\cos\alpha_i + B_i\sin\alpha_i = C_i$, solvable iff the *reach ratio*
# $|C_i|/\sqrt{A_i^2+B_i^2} \le 1$ (at 1 the leg is stretched or folded: a serial
# singularity).
#
# **Forward kinematics** has no closed form. `hexarot` offers Newton on the 18 closure
# equations with the motors held (`method="newton"`, the default), and the paper's own
# method (`method="integrate"`): integrate eq. (5) with the motors as the independent
# coordinates along a straight motor path from a known configuration. Motor angles are
# defined modulo $2\pi$ and the IK returns them in $(-\pi, \pi]$; the integration
# follows the straight path from the start, so the cell gives it the representative of
# each target angle nearest to the start configuration's.

# %%
from hexarot.leg_kinematics import solve_legs

sol = solve_legs(geometry, pose)
print("reach ratio per leg at the pose:", sol.reach_ratio[0])
t0 = time.perf_counter()
alpha = robot.inverse_kinematics(pose)
t_ik = time.perf_counter() - t0
print("IK: alpha =", alpha, f"({1e3 * t_ik:.2f} ms)")

t0 = time.perf_counter()
pose_newton = robot.forward_kinematics(alpha)
t_newton = time.perf_counter() - t0

alpha_start = robot.inverse_kinematics(hexarot.NOMINAL_POSE)
alpha_path = alpha_start + wrap(alpha - alpha_start)  # same motor angles, mod 2 pi
t0 = time.perf_counter()
pose_int = robot.forward_kinematics(alpha_path, method="integrate")
t_int = time.perf_counter() - t0
print(f"FK, Newton:            |pose error|_inf = {np.abs(pose_newton - pose).max():.2e}"
      f" ({1e3 * t_newton:.1f} ms)")
print(f"FK, integrating eq. 5: |pose error|_inf = {np.abs(pose_int - pose).max():.2e}"
      f" ({1e3 * t_int:.1f} ms)")

# %% [markdown]
# ## 1.4 Velocity and acceleration kinematics (eqs. 5–7)
#
# With the pose as the independent coordinates,
# $$\mathbf q_a = [X\ Y\ Z\ \theta\ \phi\ \psi]^T,\qquad
#   \mathbf q_d = [\alpha_1\dots\alpha_6\ \beta_1\dots\beta_6\
#   \gamma_1\dots\gamma_6]^T, \tag{7}$$
# eq. (4) gives the dependent rates and, differentiated once more, the dependent
# accelerations:
# $$\dot{\mathbf q}_d = -\mathbf J_d^{-1}\mathbf J_a\,\dot{\mathbf q}_a, \tag{5}$$
# $$\ddot{\mathbf q}_d = -\mathbf J_d^{-1}\left(\mathbf J_a\ddot{\mathbf q}_a +
#   \dot{\mathbf J}\dot{\mathbf q}\right). \tag{6}$$
# Both are checked against finite differences of the closed-form IK along the motion
# $\mathbf q_a(t) = \mathbf q_a + \dot{\mathbf q}_a t + \ddot{\mathbf q}_a t^2/2$.

# %%
rate = np.array([0.10, -0.05, 0.08, 0.20, -0.10, 0.30])
acc = np.array([0.50, 0.20, -0.30, -0.40, 0.60, 0.10])


def q_at(t):
    return robot.configuration(pose + rate * t + 0.5 * acc * t**2)


qd_dot = robot.dependent_rates(q, rate)
qd_ddot = robot.dependent_accelerations(q, rate, acc)
h = 1e-4
fd_rate = wrap(q_at(h)[6:] - q_at(-h)[6:]) / (2 * h)
fd_acc = (wrap(q_at(h)[6:] - q[6:]) - wrap(q[6:] - q_at(-h)[6:])) / h**2
print("eq. (5): q_dot_d  =", qd_dot)
print(f"         max |eq. 5 - finite difference| = {np.abs(qd_dot - fd_rate).max():.1e}")
print("eq. (6): q_ddot_d =", qd_ddot)
print(f"         max |eq. 6 - finite difference| = {np.abs(qd_ddot - fd_acc).max():.1e}")
qdot = np.concatenate([rate, qd_dot])
print(f"J q_dot = 0: |J q_dot|_inf = {np.abs(J @ qdot).max():.1e}")

# %% [markdown]
# ## 1.5 Motor-to-pose Jacobian and singularities
#
# Eliminating the passive joints maps motor rates to pose rates,
# $\dot{\mathbf q}_a = \mathbf J_m\dot{\boldsymbol\alpha}$ (`robot.motor_jacobian`).
# Leg by leg, differentiating $|\mathbf p_i - \mathbf c_i|^2 = l'^2$ gives
# $\mathbf J_x[\mathbf v;\boldsymbol\omega] = \mathbf J_q\dot{\boldsymbol\alpha}$ with
# $\mathbf J_q$ diagonal. Two kinds of singularity follow:
#
# * **serial** (a leg stretched or folded, $\mathbf J_q$ loses rank): reach ratio → 1;
# * **parallel** ($\det\mathbf J_x = 0$): the motors no longer hold the platform; the
#   sign of $\det\mathbf J_x$ flips across it, and the condition number of the motor
#   → twist map (angular rows scaled by a length) grows without bound.
#
# `robot.singularity(pose)` reports these measures. $\mathbf J_m$ from the Pinocchio
# closure is compared with the closed-form leg equations and with finite differences of
# the forward kinematics.

# %%
Jm = robot.motor_jacobian(pose)
Jm_cf = robot.kinematics.motor_to_pose_jacobian_closed_form(pose)
h = 1e-6
Jm_fd = np.column_stack([
    (robot.forward_kinematics(alpha + h * e, guess=pose)
     - robot.forward_kinematics(alpha - h * e, guess=pose)) / (2 * h) for e in np.eye(6)])
print("J_m =\n", Jm)
print(f"max |J_m - closed form| = {np.abs(Jm - Jm_cf).max():.1e}, "
      f"max |J_m - finite difference of FK| = {np.abs(Jm - Jm_fd).max():.1e}")
for name, p in (("nominal pose", hexarot.NOMINAL_POSE), ("the pose above", pose)):
    rep = robot.singularity(p)
    print(f"\n{name}: reach ratio per leg {rep.reach_ratio}")
    print(f"  cos(gamma) per leg {rep.universal_cos}")
    print(f"  condition number {rep.condition:.1f}, det J_x = {rep.det_jx:.3e}")

# %% [markdown]
# ## 1.6 The design study
#
# The paper's three studies (§V: the circle of Table II, the rotation of Table III and
# the robustness step) must all be reachable by one geometry, far from both kinds of
# singularity, within joint ranges and without links colliding. `hexarot.design`
# scores a geometry along each study's path (and along each path sagged in $Z$, as a
# heavy platform sags under the controller); the default geometry is the winner of a
# search over these scores. The table is computed for the current default:

# %%
from hexarot import design

report = design.score_geometry(hexarot.DEFAULT_GEOMETRY)
display(Markdown(report.table()))
limits = report.limits
print(f"limits: reach ratio <= {limits.max_reach_ratio}, condition <= "
      f"{limits.max_condition:g}, |gamma| <= {np.rad2deg(limits.max_universal_angle):g} "
      f"deg, ball cone <= {np.rad2deg(limits.max_spherical_angle):g} deg, clearance >= "
      f"{1e3 * limits.min_clearance:g} mm")
print("feasible:", report.feasible)
for v in report.violations:
    print("  -", v)

# %% [markdown]
# Along each study's path (sagging left out), the worst leg's reach ratio and the
# condition number, sample by sample (gaps: samples out of reach):

# %%
from hexarot.leg_kinematics import motor_jacobians, solve_legs


def measures(poses, length_scale=limits.length_scale):
    """Worst reach ratio and condition number of poses (NaN where unreachable)."""
    sol = solve_legs(geometry, poses)
    worst = sol.reach_ratio.max(axis=1)
    cond = np.full(len(poses), np.nan)
    ok = sol.reachable
    if ok.any():
        jx, jq = motor_jacobians(geometry, poses[ok])
        jac = np.linalg.pinv(jx) @ jq
        jac[:, 3:] *= length_scale
        sv = np.linalg.svd(jac, compute_uv=False)
        with np.errstate(divide="ignore"):
            cond[ok] = sv[:, 0] / sv[:, -1]
    return np.where(ok, worst, np.nan), cond, ok


paths = design.study_paths(sag=0)
fig, axes = plt.subplots(1, 2, figsize=(10, 3.2))
for name, poses in paths.items():
    worst, cond, ok = measures(poses)
    s = np.linspace(0, 1, len(poses))
    axes[0].plot(s, worst, label=f"{name} ({ok.mean():.0%} reachable)")
    axes[1].semilogy(s, cond, label=name)
axes[0].axhline(limits.max_reach_ratio, color="k", ls=":", lw=0.8, label="design limit")
axes[1].axhline(limits.max_condition, color="k", ls=":", lw=0.8)
axes[0].set_ylabel("worst reach ratio")
axes[1].set_ylabel("condition number")
for ax in axes:
    ax.set_xlabel("fraction of the path")
    ax.grid(alpha=0.3)
axes[0].legend(fontsize=8)
fig.tight_layout()
show(fig)

# %% [markdown]
# ## 1.7 The workspace
#
# Slices of the constant-orientation workspace ($\theta = \phi = \psi = 0$): a grid of
# poses checked leg by leg in closed form (`solve_legs(...).reachable`), coloured by the
# worst leg's reach ratio (top row) and by the condition number (bottom row);
# white is out of reach. Dark curves inside the reachable region of the bottom row
# are parallel singularities. The studies' positions are projected on each slice: the
# circle has zero orientation, so its poses belong to this workspace (black crosses
# mark any that are out of reach), although each X-Y slice meets it at one height only.
# The rotation (a single position) and the step turn the platform, so their positions
# are drawn for reference only — their reachability at their own orientations is in
# the design table above.

# %%
from matplotlib.colors import LogNorm

reach = geometry.lower_link_length + geometry.upper_link_length
n = 121
xs = np.linspace(-reach, reach, n)
zs = np.linspace(geometry.base_height - 0.2, geometry.base_height + geometry.joint_depth
                 + reach, n)
slices = [("X-Z at Y = 0", 0, 2, xs, zs, {1: 0.0})]
for z in (0.35, 0.55, 0.75):  # the circle's lowest, middle and highest Z
    slices.append((f"X-Y at Z = {z} m", 0, 1, xs, xs, {2: z}))

colors = {"circle": "tab:red", "rotation": "tab:cyan", "step": "tab:orange"}
circle_ok = solve_legs(geometry, paths["circle"]).reachable
print(f"circle: {circle_ok.mean():.0%} of its poses reachable")
fig, axes = plt.subplots(2, len(slices), figsize=(3.4 * len(slices), 7.2),
                         layout="constrained")
labels = "XYZ"
for col, (title, i, j, u, w, fixed) in zip(axes.T, slices, strict=True):
    U, W = np.meshgrid(u, w)
    grid = np.zeros((U.size, 6))
    grid[:, i], grid[:, j] = U.ravel(), W.ravel()
    for k, v in fixed.items():
        grid[:, k] = v
    worst, cond, ok = measures(grid)
    ext = (u[0], u[-1], w[0], w[-1])
    im0 = col[0].imshow(worst.reshape(U.shape), origin="lower", extent=ext,
                        vmin=0, vmax=1, cmap="viridis")
    im1 = col[1].imshow(cond.reshape(U.shape), origin="lower", extent=ext,
                        norm=LogNorm(vmin=10, vmax=1e4), cmap="magma_r")
    for ax in col:
        for name, style in (("circle", "-"), ("rotation", "o"), ("step", "-")):
            p = paths[name]
            ax.plot(p[:, i], p[:, j], style, color=colors[name], lw=1.4, ms=5, label=name)
        bad = paths["circle"][~circle_ok]
        ax.plot(bad[:, i], bad[:, j], "kx", ms=3, label="circle, out of reach")
        ax.set_xlabel(f"{labels[i]} (m)")
        ax.set_ylabel(f"{labels[j]} (m)")
        ax.set_title(title, fontsize=10)
fig.colorbar(im0, ax=axes[0], shrink=0.8, label="worst reach ratio")
fig.colorbar(im1, ax=axes[1], shrink=0.8, label="condition number")
axes[0, 0].legend(fontsize=7, loc="lower left")
show(fig)


# %% [markdown]
# ## 1.8 The robot in 3-D
#
# An interactive meshcat snapshot (drag to orbit, scroll to zoom) at the pose used
# above, with the platform frame drawn as a triad. It needs a browser with JavaScript:
# a code host that renders notebooks statically may show nothing here.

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
view(robot, pose)
