#!/usr/bin/env python
"""Write the three tutorial notebooks of hexarot and execute them in place.

The cells live here as Python strings so that a change to a notebook is a readable diff of
this file; the ``.ipynb`` files are generated from it and committed *with their outputs*, so
a code host shows the figures without running anything.

    python notebooks/build_notebooks.py               # write and execute all three
    python notebooks/build_notebooks.py --no-execute  # only write them (no outputs)
    python notebooks/build_notebooks.py 03_sliding_mode  # one of them

Each notebook runs in a fresh ``python3`` kernel with ``notebooks/`` as its working directory
(600 s per cell at most). No number that depends on the geometry is written into the Markdown:
the default geometry comes from a design study and may change, so every figure and value is
computed by the cells, and the text refers to what they print.
"""

from __future__ import annotations

import argparse
import sys
import textwrap
import time
from pathlib import Path

import nbformat
from nbformat.v4 import new_code_cell, new_markdown_cell, new_notebook

HERE = Path(__file__).resolve().parent
KERNEL = "python3"
CELL_TIMEOUT = 600  # s


def md(text: str):
    return new_markdown_cell(textwrap.dedent(text).strip("\n"))


def code(text: str):
    return new_code_cell(textwrap.dedent(text).strip("\n"))


# ---- shared cells ------------------------------------------------------------------------

SETUP = code(
    """
    import time

    import matplotlib.pyplot as plt
    import numpy as np
    from IPython.display import Markdown, display

    import hexarot
    import hexarot.plotting  # selects the Agg backend; the magic below restores inline figures

    %matplotlib inline
    np.set_printoptions(precision=4, suppress=True, linewidth=110)


    def show(fig):
        \"\"\"Display a figure once and release it.\"\"\"
        display(fig)
        plt.close(fig)


    def wrap(angle):
        \"\"\"Angles (rad) brought into (-pi, pi].\"\"\"
        return np.angle(np.exp(1j * np.asarray(angle)))


    robot = hexarot.load()
    geometry = robot.geometry
    print(robot)
    """
)

VIEWER_HELPER = code(
    """
    def view(robot, pose=None):
        \"\"\"The robot in an interactive meshcat snapshot, if hexarot.visualization is there.\"\"\"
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
    """
)


# ---- 01: kinematics ----------------------------------------------------------------------

KINEMATICS = [
    md(
        r"""
        # 1. Kinematics of the 6-RUS manipulator (paper §II–III.A, eqs. 1–7)

        A tutorial reading of Jafarinasab, Keshmiri, Azizan and Danesh, *Sliding Mode Control
        of a Novel 6-DOF Parallel Manipulator with Rotary Actuators* (2011), with `hexarot`.
        This notebook covers the mechanism (§II) and its kinematics (§III.A): the generalized
        coordinates (eq. 1), the closure equations and their Jacobian (eqs. 2–4), velocity and
        acceleration kinematics (eqs. 5–7), inverse and forward kinematics, singularities, the
        design study behind the default geometry and the workspace.

        Every number below is computed by the cells. The default geometry comes from a design
        study (`hexarot.design`) and may change; rerun `python notebooks/build_notebooks.py`
        to refresh the outputs.
        """
    ),
    SETUP,
    md(
        r"""
        ## 1.1 The mechanism (§II) and its geometry

        A fixed base and a moving platform are joined by six legs. Each leg is a **R**evolute
        motor joint on the base, a lower link (crank, length $l$), a **U**niversal joint, an
        upper link (length $l'$) and a **S**pherical joint on the platform: a 6-RUS chain. The
        paper gives the masses and lengths (Table I); everything else — joint radii and
        angles, motor-axis directions, the reference of $Z$, the Euler convention, inertias —
        it leaves open, so `hexarot` chooses them and states them in `hexarot.Geometry`:
        """
    ),
    code(
        """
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
            return "" if name == "elbow" else "m"


        rows = ["| field | value | unit | source |", "| --- | --- | --- | --- |"]
        for f in dataclasses.fields(geometry):
            v = getattr(geometry, f.name)
            v = np.rad2deg(v) if f.name in ANGLES else v
            src = ("Table I" if f.name in TABLE_I else "constant" if f.name == "gravity"
                   else "hexarot's choice")
            rows.append(f"| `{f.name}` | {v:.4g} | {unit(f.name)} | {src} |")
        display(Markdown("\\n".join(rows)))
        """
    ),
    md(
        r"""
        ### Conventions (`hexarot.geometry`)

        * **World frame**: $z$ up, gravity along $-z$, origin on the axis of symmetry. The six
          motor axes pass through points at height `base_height` above the origin, and
          **$Z$ is measured from the world origin** — `base_height` is the reference of $Z$
          (0 would mean $Z$ counted from the motor-axis plane).
        * **Task coordinates**: $q_a = [X\ Y\ Z\ \theta\ \phi\ \psi]$ of the *platform frame*,
          with orientation
          $$R = R_x(\theta)\,R_y(\phi)\,R_z(\psi)$$
          (intrinsic XYZ Cardan angles, singular only at $\phi = \pm\pi/2$).
        * **Joint depth**: the spherical-joint centres sit on a circle of radius
          `platform_radius` in a plane `joint_depth` *below* the platform frame: the platform
          frame is a tool point above the joint ring.
        * Legs come in three mirror-symmetric pairs at 0°, 120° and 240°.

        The module's own statement of its conventions (including where $\alpha_i = 0$ is and
        which way the motors turn) is printed below, and the cell after it checks them on the
        geometry's arrays.
        """
    ),
    code(
        """
        doc = hexarot.geometry.__doc__ or ""
        print(doc[max(doc.find("Conventions"), 0):].strip())
        """
    ),
    code(
        """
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
        print("motor axes (world):\\n", geometry.motor_axes)
        print("crank direction at alpha = 0 (world):\\n", geometry.crank_zero)
        """
    ),
    md(
        r"""
        ## 1.2 Generalized coordinates and closure (eqs. 1–4)

        The paper models the chain with 24 generalized coordinates, the platform pose, the six
        motor angles and the twelve universal-joint angles:
        $$\mathbf q = [X\ Y\ Z\ \theta\ \phi\ \psi,\ \alpha_1 \dots \alpha_6,\
          \beta_1 \dots \beta_6,\ \gamma_1 \dots \gamma_6]^T \tag{1}$$
        Cutting every leg at its spherical joint leaves a tree (this is the Pinocchio model);
        the six cuts give 18 closure equations
        $$F_i(\mathbf q) = 0,\qquad i = 1,\dots,18, \tag{2}$$
        here the world-frame vector from the platform side to the leg side of each spherical
        joint. Differentiating,
        $$\mathbf J \dot{\mathbf q} = \mathbf 0,\qquad \mathbf J = \partial F/\partial
          \mathbf q \in \mathbb R^{18\times 24}, \tag{3}$$
        and splitting $\mathbf q$ into independent $\mathbf q_a$ and dependent
        $\mathbf q_d$ coordinates,
        $$[\mathbf J_a\ \ \mathbf J_d]\begin{bmatrix}\dot{\mathbf q}_a\\ \dot{\mathbf q}_d
          \end{bmatrix} = \mathbf 0. \tag{4}$$

        `robot.configuration(pose)` solves every leg in closed form, so the residual is at
        round-off; a perturbed $\mathbf q$ opens the loops. $\mathbf J$ is checked against
        central finite differences of $F$.
        """
    ),
    code(
        """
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
        """
    ),
    code(
        """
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
        """
    ),
    md(
        r"""
        The pose columns ($\mathbf J_a$, 18×6) tie every leg to the platform; the joint
        columns ($\mathbf J_d$, 18×18) are block diagonal once reordered leg by leg: leg
        $i$'s closure involves only $\alpha_i, \beta_i, \gamma_i$. That is why
        $\mathbf J_d^{-1}$ in eqs. (5)–(6) costs six 3×3 solves, and why a singular block of
        $\mathbf J_d$ is a *leg* (serial) singularity.

        ## 1.3 Inverse and forward kinematics

        **Inverse kinematics** is closed form: leg $i$ closes when the crank tip
        $\mathbf c_i(\alpha_i)$ is at distance $l'$ from its spherical joint $\mathbf p_i$,
        i.e. $A_i\cos\alpha_i + B_i\sin\alpha_i = C_i$, solvable iff the *reach ratio*
        $|C_i|/\sqrt{A_i^2+B_i^2} \le 1$ (at 1 the leg is stretched or folded: a serial
        singularity).

        **Forward kinematics** has no closed form. `hexarot` offers Newton on the 18 closure
        equations with the motors held (`method="newton"`, the default), and the paper's own
        method (`method="integrate"`): integrate eq. (5) with the motors as the independent
        coordinates along a straight motor path from a known configuration. Motor angles are
        defined modulo $2\pi$ and the IK returns them in $(-\pi, \pi]$; the integration
        follows the straight path from the start, so the cell gives it the representative of
        each target angle nearest to the start configuration's.
        """
    ),
    code(
        """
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
        """
    ),
    md(
        r"""
        ## 1.4 Velocity and acceleration kinematics (eqs. 5–7)

        With the pose as the independent coordinates,
        $$\mathbf q_a = [X\ Y\ Z\ \theta\ \phi\ \psi]^T,\qquad
          \mathbf q_d = [\alpha_1\dots\alpha_6\ \beta_1\dots\beta_6\
          \gamma_1\dots\gamma_6]^T, \tag{7}$$
        eq. (4) gives the dependent rates and, differentiated once more, the dependent
        accelerations:
        $$\dot{\mathbf q}_d = -\mathbf J_d^{-1}\mathbf J_a\,\dot{\mathbf q}_a, \tag{5}$$
        $$\ddot{\mathbf q}_d = -\mathbf J_d^{-1}\left(\mathbf J_a\ddot{\mathbf q}_a +
          \dot{\mathbf J}\dot{\mathbf q}\right). \tag{6}$$
        Both are checked against finite differences of the closed-form IK along the motion
        $\mathbf q_a(t) = \mathbf q_a + \dot{\mathbf q}_a t + \ddot{\mathbf q}_a t^2/2$.
        """
    ),
    code(
        """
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
        """
    ),
    md(
        r"""
        ## 1.5 Motor-to-pose Jacobian and singularities

        Eliminating the passive joints maps motor rates to pose rates,
        $\dot{\mathbf q}_a = \mathbf J_m\dot{\boldsymbol\alpha}$ (`robot.motor_jacobian`).
        Leg by leg, differentiating $|\mathbf p_i - \mathbf c_i|^2 = l'^2$ gives
        $\mathbf J_x[\mathbf v;\boldsymbol\omega] = \mathbf J_q\dot{\boldsymbol\alpha}$ with
        $\mathbf J_q$ diagonal. Two kinds of singularity follow:

        * **serial** (a leg stretched or folded, $\mathbf J_q$ loses rank): reach ratio → 1;
        * **parallel** ($\det\mathbf J_x = 0$): the motors no longer hold the platform; the
          sign of $\det\mathbf J_x$ flips across it, and the condition number of the motor
          → twist map (angular rows scaled by a length) grows without bound.

        `robot.singularity(pose)` reports these measures. $\mathbf J_m$ from the Pinocchio
        closure is compared with the closed-form leg equations and with finite differences of
        the forward kinematics.
        """
    ),
    code(
        """
        Jm = robot.motor_jacobian(pose)
        Jm_cf = robot.kinematics.motor_to_pose_jacobian_closed_form(pose)
        h = 1e-6
        Jm_fd = np.column_stack([
            (robot.forward_kinematics(alpha + h * e, guess=pose)
             - robot.forward_kinematics(alpha - h * e, guess=pose)) / (2 * h) for e in np.eye(6)])
        print("J_m =\\n", Jm)
        print(f"max |J_m - closed form| = {np.abs(Jm - Jm_cf).max():.1e}, "
              f"max |J_m - finite difference of FK| = {np.abs(Jm - Jm_fd).max():.1e}")
        for name, p in (("nominal pose", hexarot.NOMINAL_POSE), ("the pose above", pose)):
            rep = robot.singularity(p)
            print(f"\\n{name}: reach ratio per leg {rep.reach_ratio}")
            print(f"  cos(gamma) per leg {rep.universal_cos}")
            print(f"  condition number {rep.condition:.1f}, det J_x = {rep.det_jx:.3e}")
        """
    ),
    md(
        r"""
        ## 1.6 The design study

        The paper's three studies (§V: the circle of Table II, the rotation of Table III and
        the robustness step) must all be reachable by one geometry, far from both kinds of
        singularity, within joint ranges and without links colliding. `hexarot.design`
        scores a geometry along each study's path (and along each path sagged in $Z$, as a
        heavy platform sags under the controller); the default geometry is the winner of a
        search over these scores. The table is computed for the current default:
        """
    ),
    code(
        """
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
        """
    ),
    md(
        r"""
        Along each study's path (sagging left out), the worst leg's reach ratio and the
        condition number, sample by sample (gaps: samples out of reach):
        """
    ),
    code(
        """
        from hexarot.leg_kinematics import motor_jacobians, solve_legs


        def measures(poses, length_scale=limits.length_scale):
            \"\"\"Worst reach ratio and condition number of poses (NaN where unreachable).\"\"\"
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
        """
    ),
    md(
        r"""
        ## 1.7 The workspace

        Slices of the constant-orientation workspace ($\theta = \phi = \psi = 0$): a grid of
        poses checked leg by leg in closed form (`solve_legs(...).reachable`), coloured by the
        worst leg's reach ratio (top row) and by the condition number (bottom row);
        white is out of reach. Dark curves inside the reachable region of the bottom row
        are parallel singularities. The studies' positions are projected on each slice: the
        circle has zero orientation, so its poses belong to this workspace (black crosses
        mark any that are out of reach), although each X-Y slice meets it at one height only.
        The rotation (a single position) and the step turn the platform, so their positions
        are drawn for reference only — their reachability at their own orientations is in
        the design table above.
        """
    ),
    code(
        """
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
        """
    ),
    md(
        r"""
        ## 1.8 The robot in 3-D

        An interactive meshcat snapshot (drag to orbit, scroll to zoom) at the pose used
        above, with the platform frame drawn as a triad. It needs a browser with JavaScript:
        a code host that renders notebooks statically may show nothing here.
        """
    ),
    VIEWER_HELPER,
    code("view(robot, pose)"),
]


# ---- 02: dynamics ------------------------------------------------------------------------

DYNAMICS = [
    md(
        r"""
        # 2. Dynamics of the closed chain (paper §III.B, eqs. 8–14)

        The second part of the tutorial reading of Jafarinasab et al. (2011): the full
        constrained model in 24 coordinates with its Lagrange multipliers (eq. 8), its
        reduction to the six task-space coordinates with the orthogonal complement of the
        constraint Jacobian (eqs. 9–14), a check against Pinocchio's own constrained dynamics,
        energy conservation of the simulated plant, the spherical-joint forces and the motor
        torques the paper's studies need.

        Every number below is computed by the cells (regenerate with
        `python notebooks/build_notebooks.py`).
        """
    ),
    SETUP,
    md(
        r"""
        ## 2.1 The full model (eq. 8)

        Lagrange's equations for the constrained system, in the 24 coordinates of eq. (1):
        $$\mathbf M(\mathbf q)\ddot{\mathbf q} + \mathbf h(\mathbf q, \dot{\mathbf q}) =
          \mathbf J^T(\mathbf q)\boldsymbol\rho + \mathbf B\boldsymbol\tau \tag{8}$$
        with $\mathbf M$ (24×24) the inertia of the cut tree (Pinocchio's CRBA), $\mathbf h$
        (24) Coriolis, centrifugal and gravity terms (RNEA), $\mathbf J$ (18×24) the
        constraint Jacobian of eq. (3), $\boldsymbol\rho$ (18) the Lagrange multipliers — the
        closure forces — and $\mathbf B$ (24×6) selecting the motor coordinates.
        `robot.state(pose, rate)` builds a state on the constraint manifold (closed-form IK
        and eq. 5).
        """
    ),
    code(
        """
        pose = np.array([0.05, -0.03, 0.60, 0.05, -0.04, 0.10])
        rate = np.array([0.10, -0.05, 0.08, 0.20, -0.10, 0.30])
        q, qdot = robot.state(pose, rate)
        fm = robot.full_model(q, qdot)
        print("M", fm.M.shape, "h", fm.h.shape, "B", fm.B.shape, "J", fm.J.shape)
        eig = np.linalg.eigvalsh(fm.M)
        print(f"M symmetric: {np.allclose(fm.M, fm.M.T)}, eigenvalues in [{eig[0]:.3g}, "
              f"{eig[-1]:.3g}]")
        print("B selects the motors: rows", np.flatnonzero(fm.B.any(axis=1)),
              "->", [robot.coordinate_names[i] for i in np.flatnonzero(fm.B.any(axis=1))])
        print(f"on the manifold: |F(q)| = {np.abs(robot.constraint_residual(q)).max():.1e} m, "
              f"|J q_dot| = {np.abs(fm.J @ qdot).max():.1e} m/s")
        q0, qdot0 = robot.state(pose, np.zeros(6))
        print("h at rest (gravity only), pose rows:", robot.full_model(q0, qdot0).h[:6])
        """
    ),
    md(
        r"""
        ## 2.2 Lagrange multipliers

        With the closure holding at the acceleration level,
        $\mathbf J\ddot{\mathbf q} + \dot{\mathbf J}\dot{\mathbf q} = \mathbf 0$, eq. (8)
        becomes one linear (KKT) system for the accelerations and the multipliers:
        $$\begin{bmatrix}\mathbf M & -\mathbf J^T\\ \mathbf J & \mathbf 0\end{bmatrix}
          \begin{bmatrix}\ddot{\mathbf q}\\ \boldsymbol\rho\end{bmatrix} =
          \begin{bmatrix}\mathbf B\boldsymbol\tau - \mathbf h\\
          -\dot{\mathbf J}\dot{\mathbf q}\end{bmatrix}.$$
        $\boldsymbol\rho_i$ (3 values per leg) is the force, in world axes, that the platform
        applies to leg $i$ at its spherical joint. With the torques that hold the platform
        still at the nominal pose, the accelerations vanish and the platform's balance says
        that the six forces add up to its weight:
        $\sum_i \boldsymbol\rho_i = -M_p g\,\mathbf e_z$.
        """
    ),
    code(
        """
        zero = np.zeros(6)
        tau_hold = robot.inverse_dynamics(hexarot.NOMINAL_POSE, zero, zero)
        print("holding torques at the nominal pose (N m):", tau_hold)
        qn, qdotn = robot.state(hexarot.NOMINAL_POSE, zero)
        qddot, rho = robot.multipliers(qn, qdotn, tau_hold)
        rho = rho.reshape(6, 3)
        print(f"|q_ddot|_inf = {np.abs(qddot).max():.1e}")
        print("rho per leg (N, world):\\n", rho)
        print("sum of rho:", rho.sum(axis=0), "| -Mp g =",
              -geometry.platform_mass * geometry.gravity)
        """
    ),
    md(
        r"""
        ## 2.3 The task-space model (eqs. 9–14)

        The orthogonal complement $\mathbf J^c$ of $\mathbf J$,
        $$\mathbf J\mathbf J^c = \mathbf 0 \quad\text{or}\quad (\mathbf J^c)^T\mathbf J^T =
          \mathbf 0, \tag{9}$$
        removes the multipliers when eq. (8) is multiplied by $(\mathbf J^c)^T$:
        $$\hat{\mathbf M}(\mathbf q)\ddot{\mathbf q} + \hat{\mathbf h}(\mathbf q,
          \dot{\mathbf q}) = \hat{\mathbf B}\boldsymbol\tau, \tag{10}$$
        $$\hat{\mathbf M} = (\mathbf J^c)^T\mathbf M,\quad \hat{\mathbf h} =
          (\mathbf J^c)^T\mathbf h,\quad \hat{\mathbf B} = (\mathbf J^c)^T\mathbf B
          \tag{11}$$
        (6×24, 6, 6×6). Splitting $\hat{\mathbf M}$ into the columns of $\mathbf q_a$ and
        $\mathbf q_d$,
        $$\hat{\mathbf M}_a\ddot{\mathbf q}_a + \hat{\mathbf M}_d\ddot{\mathbf q}_d +
          \hat{\mathbf h} = \hat{\mathbf B}\boldsymbol\tau, \tag{12}$$
        and substituting eq. (6) gives six independent equations in the pose alone:
        $$\bar{\mathbf M}(\mathbf q)\ddot{\mathbf q}_a + \bar{\mathbf h}(\mathbf q,
          \dot{\mathbf q}) = \bar{\mathbf B}(\mathbf q)\boldsymbol\tau, \tag{13}$$
        $$\bar{\mathbf M} = \hat{\mathbf M}_a - \hat{\mathbf M}_d\mathbf J_d^{-1}\mathbf J_a,
          \quad \bar{\mathbf h} = \hat{\mathbf h} - \hat{\mathbf M}_d\mathbf J_d^{-1}
          \dot{\mathbf J}\dot{\mathbf q},\quad \bar{\mathbf B} = \hat{\mathbf B}. \tag{14}$$

        `hexarot` takes $\mathbf J^c = \mathbf T = [\mathbf I;\ -\mathbf J_d^{-1}\mathbf J_a]$
        (24×6), so that $\dot{\mathbf q} = \mathbf T\dot{\mathbf q}_a$ (eq. 5). The cell
        evaluates eqs. (11)–(14) literally from the full model and compares them with
        `robot.task_space_dynamics`.
        """
    ),
    code(
        """
        M_bar, h_bar, B_bar = robot.task_space_dynamics(pose, rate)
        Ja, Jd = fm.J[:, :6], fm.J[:, 6:]
        T = np.vstack([np.eye(6), -np.linalg.solve(Jd, Ja)])
        print(f"eq. (9): |J T| = {np.abs(fm.J @ T).max():.1e}")
        M_hat, h_hat, B_hat = T.T @ fm.M, T.T @ fm.h, T.T @ fm.B  # eq. (11)
        M_bar_14 = M_hat[:, :6] - M_hat[:, 6:] @ np.linalg.solve(Jd, Ja)  # eq. (14)
        h_bar_14 = h_hat - M_hat[:, 6:] @ np.linalg.solve(Jd, fm.Jdot_qdot)
        for name, a, b in (("M_bar", M_bar, M_bar_14), ("h_bar", h_bar, h_bar_14),
                           ("B_bar", B_bar, B_hat)):
            print(f"{name}: shape {a.shape}, max |hexarot - eq. (14) by hand| = "
                  f"{np.abs(a - b).max():.1e}")
        eig = np.linalg.eigvalsh(M_bar)
        print(f"M_bar eigenvalues: {eig}")
        print(f"condition number of B_bar: {np.linalg.cond(B_bar):.3g}")
        print("M_bar =\\n", M_bar)
        """
    ),
    md(
        r"""
        ## 2.4 Two formulations agree

        `hexarot` keeps a second, independent route to the same motion: Pinocchio's
        `constraintDynamics` with six 3-D loop closures on the full tree
        (`robot.constrained_forward_dynamics`). At random states and torques, the pose
        accelerations of eq. (13) and the Pinocchio ones, and the multipliers of the KKT
        system and Pinocchio's contact forces, are compared:
        """
    ),
    code(
        """
        from hexarot.leg_kinematics import solve_legs

        rng = np.random.default_rng(8)
        rows = ["| state | max pose-acceleration difference | max force difference (N) |",
                "| --- | --- | --- |"]
        k = 0
        while k < 5:
            p = hexarot.NOMINAL_POSE + rng.uniform(-1, 1, 6) * [0.1, 0.1, 0.08, 0.2, 0.2, 0.2]
            if not solve_legs(geometry, p).reachable[0]:
                continue
            v = rng.uniform(-0.3, 0.3, 6)
            tau = rng.uniform(-20, 20, 6)
            qs, qdots = robot.state(p, v)
            acc_13 = robot.forward_dynamics(p, v, tau)
            acc_pin, forces_pin = robot.constrained_forward_dynamics(qs, qdots, tau)
            _, rho_kkt = robot.multipliers(qs, qdots, tau)
            rows.append(f"| {k + 1} | {np.abs(acc_13 - acc_pin[:6]).max():.1e} | "
                        f"{np.abs(rho_kkt.reshape(6, 3) - forces_pin).max():.1e} |")
            k += 1
        display(Markdown("\\n".join(rows)))
        """
    ),
    md(
        r"""
        ## 2.5 Energy of a passive motion

        Without torques or friction, the mechanism's energy (kinetic plus potential,
        `robot.energy`) is constant. The plant of `hexarot.simulation.Plant` integrates the
        full tree with the loops closed by `constraintDynamics`; with the `"rk4"` integrator
        its energy error should fall roughly as $\Delta t^4$. A short passive motion from the
        nominal pose with an initial rate, at two step sizes, and the default `"ab2"`
        integrator (second order, one dynamics call per step, with closure projection; the
        default of the closed-loop studies) and `"heun"` for comparison; each run stops
        early if the platform nears the edge of the workspace.

        On such a free, fast motion the multistep `ab2` has the largest error of the three:
        its extrapolation has a larger error constant than Heun's. It is the default because
        on the *controlled* studies under a 1 kHz hold it reproduces RK4's tracking errors to
        0.03 % (Heun: 7 % low) for one dynamics call per step (README, "Simulation and
        integrators"); for free or violent motions use `"rk4"`.
        """
    ),
    code(
        """
        from hexarot.simulation import Plant

        duration = 0.3
        rate0 = np.array([0.05, -0.05, 0.3, 0.2, -0.2, 0.3])


        def passive(integrator, dt):
            plant = Plant(robot, dt=dt, integrator=integrator)
            plant.reset(hexarot.NOMINAL_POSE, rate0)
            t, e, res = [], [], []
            for k in range(int(round(duration / dt)) + 1):
                kin, pot = robot.dynamics.energy(plant.configuration(), plant.velocity())
                t.append(k * dt)
                e.append(kin + pot)
                res.append(plant.closure_residuals().max())
                if solve_legs(geometry, plant.pose).reach_ratio.max() > 0.999:
                    print(f"{integrator} dt={dt}: stopped at t = {k * dt:.3f} s (edge of reach)")
                    break
                plant.step(np.zeros(6))
            return np.array(t), np.array(e), np.array(res)


        runs = {}
        for integrator, dt in (("rk4", 1e-3), ("rk4", 5e-4), ("ab2", 1e-3), ("heun", 1e-3)):
            t0 = time.perf_counter()
            runs[(integrator, dt)] = passive(integrator, dt)
            t, e, res = runs[(integrator, dt)]
            print(f"{integrator:5s} dt = {1e3 * dt:.1f} ms: E(0) = {e[0]:.4f} J, "
                  f"max |E - E(0)| = {np.abs(e - e[0]).max():.2e} J, max closure residual "
                  f"{res.max():.1e} m ({time.perf_counter() - t0:.2f} s wall)")
        d1 = np.abs(runs[("rk4", 1e-3)][1] - runs[("rk4", 1e-3)][1][0]).max()
        d2 = np.abs(runs[("rk4", 5e-4)][1] - runs[("rk4", 5e-4)][1][0]).max()
        print(f"rk4: halving dt divides the largest energy error by {d1 / d2:.1f} "
              "(16 for 4th order)")
        worst = {k[0]: np.abs(r[1] - r[1][0]).max() for k, r in runs.items() if k[1] == 1e-3}
        print(f"at 1 ms, ab2's largest energy error is {worst['ab2'] / worst['heun']:.0f}x "
              f"heun's and {worst['ab2'] / worst['rk4']:.0f}x rk4's on this free motion")

        fig, ax = plt.subplots(figsize=(6.5, 3.2))
        for (integrator, dt), (t, e, _) in runs.items():
            ax.semilogy(t[1:], np.abs(e[1:] - e[0]) + 1e-16,
                        label=f"{integrator}, dt = {1e3 * dt:g} ms")
        ax.set_xlabel("t (s)")
        ax.set_ylabel("|E(t) - E(0)| (J)")
        ax.set_title("energy drift of a passive motion")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
        fig.tight_layout()
        show(fig)
        """
    ),
    md(
        r"""
        ## 2.6 Spherical-joint forces

        `robot.inverse_dynamics(pose, rate, acc, return_forces=True)` returns the motor
        torques of eq. (13) and the force at each spherical joint — eq. (8)'s joint rows,
        $\mathbf J_d^T\boldsymbol\rho = (\mathbf M\ddot{\mathbf q} + \mathbf h -
        \mathbf B\boldsymbol\tau)_d$, leg by leg — which sizes the ball joints. Along the
        desired circle of Table II (if this geometry reaches it):
        """
    ),
    code(
        """
        from hexarot.studies import SCENARIOS

        circle = SCENARIOS["circle"].trajectory
        ts = np.linspace(0.0, SCENARIOS["circle"].duration, 201)
        P, V, A = circle(ts)
        try:
            forces = np.array([robot.inverse_dynamics(p, v, a, return_forces=True)[1]
                               for p, v, a in zip(P, V, A, strict=True)])
        except hexarot.HexarotError as exc:
            forces = None
            print(f"the circle is not feasible for this geometry: {exc}")
        if forces is not None:
            # the same forces from the multipliers of eq. (8) at one sample
            k = 50
            tau_k, f_k = robot.inverse_dynamics(P[k], V[k], A[k], return_forces=True)
            _, rho_k = robot.multipliers(*robot.state(P[k], V[k]), tau_k)
            print(f"t = {ts[k]:.2f} s: max |forces - multipliers| = "
                  f"{np.abs(f_k - rho_k.reshape(6, 3)).max():.1e} N")
            mag = np.linalg.norm(forces, axis=2)
            print("peak force per spherical joint (N):", mag.max(axis=0))
            fig, ax = plt.subplots(figsize=(6.5, 3.2))
            for i in range(6):
                ax.plot(ts, mag[:, i], lw=1, label=f"joint {i + 1}")
            ax.set_xlabel("t (s)")
            ax.set_ylabel("|force| (N)")
            ax.set_title("spherical-joint forces along the circle (inverse dynamics)")
            ax.grid(alpha=0.3)
            ax.legend(ncol=3, fontsize=7)
            fig.tight_layout()
            show(fig)
        """
    ),
    md(
        r"""
        ## 2.7 Motor torques of the three studies (motor sizing)

        Inverse dynamics along each study's desired motion, without a controller
        (`hexarot.studies.torque_profile`): the circle (Table II) and the rotation (Table III)
        as given, and for the step — a constant target, which has no motion of its own — a
        rest-to-rest quintic transfer from the start to the target. A controller's reaching
        phase needs more than this; the closed-loop runs of notebook 3 report it.
        """
    ),
    code(
        """
        from hexarot.plotting import plot_torque_profile
        from hexarot.studies import torque_profile

        profiles = {}
        for name in ("circle", "rotation", "step"):
            try:
                profiles[name] = torque_profile(robot, name)
            except hexarot.HexarotError as exc:
                print(f"{name}: no torque profile, the motion is not feasible here ({exc})")
                continue
            show(plot_torque_profile(profiles[name], f"inverse-dynamics torques, {name}"))
        """
    ),
    code(
        """
        rows = ["| study | peak per motor (N m) | RMS per motor (N m) | worst peak | worst RMS |",
                "| --- | --- | --- | --- | --- |"]
        for name, prof in profiles.items():
            rows.append(f"| {name} | {', '.join(f'{x:.1f}' for x in prof['peak_Nm'])} | "
                        f"{', '.join(f'{x:.1f}' for x in prof['rms_Nm'])} | "
                        f"{prof['peak_Nm'].max():.1f} | {prof['rms_Nm'].max():.1f} |")
        display(Markdown("\\n".join(rows)))
        """
    ),
    md(
        r"""
        ## 2.8 The robot in 3-D

        The robot at the pose of the largest spherical-joint force on the circle (the nominal
        pose if the circle is not feasible); an interactive meshcat snapshot, which needs a
        browser with JavaScript.
        """
    ),
    VIEWER_HELPER,
    code(
        """
        worst_pose = (None if forces is None
                      else P[np.linalg.norm(forces, axis=2).max(axis=1).argmax()])
        view(robot, worst_pose)
        """
    ),
]


# ---- 03: sliding mode --------------------------------------------------------------------

SLIDING_MODE = [
    md(
        r"""
        # 3. Sliding-mode control (paper §IV–V, eqs. 15–24)

        The last part of the tutorial reading of Jafarinasab et al. (2011): the task-space
        sliding-mode law, then the paper's simulation studies — the circle (Table II, Figs.
        2–3), the rotation (Table III, Fig. 4) and the robustness study with platform masses
        from 6 to 60 kg (Figs. 5–10) — with the boundary-layer sag predicted in closed form
        and a computed-torque baseline.

        The controller always uses the nominal 6 kg model; the plant is simulated by
        `hexarot` with the loops kept closed; the controller is sampled at 1 kHz with a
        zero-order hold unless stated. Runs that stop (the platform leaves the workspace,
        crosses a singularity or loses the sliding surface) are results too: their `status`
        says why. Everything is computed by the cells; the text refers to their output.
        """
    ),
    SETUP,
    md(
        r"""
        ## 3.1 The law (eqs. 15–24)

        With the tracking error and the sliding surface
        $$\tilde{\mathbf q} = \mathbf q_a - \mathbf q_{des}, \tag{15}$$
        $$\mathbf S = \boldsymbol\Lambda\tilde{\mathbf q} + \dot{\tilde{\mathbf q}}
          \tag{16}$$
        ($\boldsymbol\Lambda$ diagonal positive definite), the Lyapunov function
        $$V = \tfrac12\mathbf S^T\mathbf S \tag{17}$$
        has $\dot V = \mathbf S^T\dot{\mathbf S}$ (18), where, with eq. (13),
        $$\dot{\mathbf S} = \boldsymbol\Lambda\dot{\tilde{\mathbf q}} + \ddot{\mathbf q}_a -
          \ddot{\mathbf q}_{des} \tag{19}$$
        $$\phantom{\dot{\mathbf S}} = \boldsymbol\Lambda\dot{\tilde{\mathbf q}} -
          \ddot{\mathbf q}_{des} + \bar{\mathbf M}^{-1}(\bar{\mathbf B}\boldsymbol\tau -
          \bar{\mathbf h}). \tag{20}$$
        The control
        $$\boldsymbol\tau = \hat{\boldsymbol\tau} - \bar{\mathbf B}^{-1}\bar{\mathbf M}
          \mathbf K\,\mathrm{sgn}(\mathbf S), \tag{21}$$
        $$\hat{\boldsymbol\tau} = \bar{\mathbf B}^{-1}\left[\bar{\mathbf M}(\ddot{\mathbf q}_{des}
          - \boldsymbol\Lambda\dot{\tilde{\mathbf q}}) + \bar{\mathbf h}\right] \tag{22}$$
        gives, on a model equal to the plant,
        $$\dot{\mathbf S} = -\mathbf K\,\mathrm{sgn}(\mathbf S), \tag{23}$$
        $$\dot V = -\mathbf S^T\mathbf K\,\mathrm{sgn}(\mathbf S) \le 0. \tag{24}$$

        The paper replaces $\mathrm{sgn}$ by a continuous approximation against chattering;
        `hexarot` uses the saturation $\mathrm{sat}(\mathbf S/\Phi)$ with the paper's gains
        $\boldsymbol\Lambda = 10\mathbf I$, $\mathbf K = 100\mathbf I$, $\Phi = 0.5$.
        Inside the boundary layer ($|S_i| < \Phi$) the law is therefore a computed-torque PD:
        $$\ddot{\tilde{\mathbf q}} = -\left(\boldsymbol\Lambda + \tfrac{\mathbf K}{\Phi}\right)
          \dot{\tilde{\mathbf q}} - \tfrac{\mathbf K\boldsymbol\Lambda}{\Phi}\tilde{\mathbf q},
          \qquad K_p = \frac{K\Lambda}{\Phi},\quad K_d = \Lambda + \frac{K}{\Phi}.$$
        A plant heavier than the model is then held by a proportional error: the *sag*
        $\Phi\,\bar{\mathbf M}_n^{-1}(\bar{\mathbf h}_n - \bar{\mathbf h}_p)/(K\Lambda)$ at rest
        (model $n$, plant $p$), which section 3.5 compares with the simulations.
        """
    ),
    code(
        """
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
            \"\"\"Run a study on the 6 kg model, time it, return (result, summary).\"\"\"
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
            \"\"\"The steady-state figures of a summary (after the transient window).\"\"\"
            print(f"  completed: {s['completed']}; after t = {s['transient_window_s'][1]} s: "
                  f"max position error {fmt(s['max_position_error_m'], 1e3, ' mm')}, "
                  f"max orientation error {fmt(s['max_orientation_error_rad'], 1, ' rad')}")
            if s["peak_torque_Nm"]:
                print(f"  peak torque {max(s['peak_torque_Nm']):.1f} N m, max closure residual "
                      f"{s['max_closure_residual_m']:.1e} m")
        """
    ),
    md(
        r"""
        ## 3.2 Circular motion (Table II, Figs. 2–3)

        $X = 0.3\cos\pi t$, $Y = 0.3\sin\pi t$, $Z = 0.55 + 0.2\sin(\pi t/2)$ (m), angles 0,
        for 4 s, starting at rest at the desired start (so the first second is the reaching
        phase, shaded in the error plots and left out of the steady-state figures). The paper
        reports steady-state position errors below 0.3 mm and orientation errors "almost
        zero"; the printed summary gives this run's.
        """
    ),
    code(
        """
        circle, s_circle = run("circle")
        report(s_circle)
        print("  max error per coordinate:", {k: f"{v:.2e}" for k, v in
                                            (s_circle["max_error_per_coordinate"] or {}).items()})
        """
    ),
    code(
        """
        show(plot_path(circle))  # Fig. 2
        transient = studies.SCENARIOS["circle"].transient
        show(plot_errors(circle, (0, 1, 2), transient))  # Fig. 3
        show(plot_errors(circle, (3, 4, 5), transient))
        """
    ),
    md(
        r"""
        ## 3.3 Rotational motion (Table III, Fig. 4)

        $X = Y = 0$, $Z = 0.55$ m, $\theta = \phi = \psi = (\pi/6)\sin(\pi t/2)$ rad for 4 s.
        The paper reports steady-state orientation errors below $2\times10^{-5}$ rad.
        """
    ),
    code(
        """
        rotation, s_rotation = run("rotation")
        report(s_rotation)
        show(plot_errors(rotation, (3, 4, 5), studies.SCENARIOS["rotation"].transient))  # Fig. 4
        """
    ),
    md(
        r"""
        **What the $2\times10^{-5}$ rad claim needs.** With the plant equal to the model, the
        law of eqs. (21)–(22) makes the error dynamics exactly linear and stable in continuous
        time, so any steady error left comes from the implementation: the torque held over
        one control period while the state moves on, and the plant's integrator. The same
        study at higher control rates (plant step = control period) and with the controller
        evaluated continuously (at every stage of an RK4 plant) shows how the steady error
        depends on the rate; the table marks which runs meet the paper's figure.
        """
    ),
    code(
        """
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
        display(Markdown("\\n".join(rows)))
        e1, e4 = rate_runs[1000.0]["max_orientation_error_rad"], rate_runs[4000.0][
            "max_orientation_error_rad"]
        if e1 and e4:
            print(f"error ratio 1 kHz / 4 kHz: {e1 / e4:.2f} (4 would mean error proportional to "
                  "the control period)")
        """
    ),
    md(
        r"""
        ## 3.4 Robustness to the platform mass (Figs. 5–10)

        The plant's platform mass goes from the nominal 6 kg up to 60 kg (its inertia scales
        with it) while the controller keeps the 6 kg model. Each plant starts at rest at
        $[0\ 0\ 0.55\ 0\ 0\ 0]$ and is sent to the constant target
        $[0.3\ 0.3\ 0.8\ \pi/6\ \pi/6\ \pi/6]$. The paper claims a fast transient, no
        overshoot on the constant target at every mass and errors below 0.3 mm and
        $2\times10^{-5}$ rad. The table lists what each run did; the six figures are the
        paper's Figs. 5–10 (error of each coordinate for each mass; a run that stopped ends
        where it stopped).
        """
    ),
    code(
        """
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
        display(Markdown("\\n".join(rows)))
        """
    ),
    code(
        """
        for i in range(6):  # Figs. 5-10: X, Y, Z, theta, phi, psi
            show(plot_mass_sweep(sweep, i))
        """
    ),
    md(
        r"""
        ## 3.5 The sag inside the boundary layer

        At rest at the target, inside the boundary layer, the law is the PD of §3.1 on the
        model's dynamics, so a plant that needs other holding torques settles at the offset
        $$\tilde{\mathbf q}_\infty = \frac{\Phi}{K\Lambda}\,\bar{\mathbf M}_n^{-1}
          \left(\bar{\mathbf h}_n - \bar{\mathbf B}_n\bar{\mathbf B}_p^{-1}\bar{\mathbf h}_p
          \right)$$
        (`hexarot.studies.sag_estimate`). Beside it, the simulated final error (the mean over
        the last 0.5 s of each step run that completed):
        """
    ),
    code(
        """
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
        display(Markdown("\\n".join(rows)))
        """
    ),
    md(
        r"""
        ## 3.6 Sliding mode against computed torque at 60 kg

        Computed torque with the SMC's boundary-layer gains ($K_p = K\Lambda/\Phi$,
        $K_d = \Lambda + K/\Phi$: the same bandwidth), on the same 6 kg model, against the
        60 kg plant. Where the SMC stays inside its boundary layer the two laws coincide, so
        any difference comes from the reaching phase, where the SMC saturates.
        """
    ),
    code(
        """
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
        display(Markdown("\\n".join(rows)))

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
        """
    ),
    md(
        r"""
        ## 3.7 The robot in 3-D

        The 6 kg robot at the last simulated pose of the 6 kg step run (an interactive meshcat
        snapshot, which needs a browser with JavaScript).
        """
    ),
    VIEWER_HELPER,
    code("view(robot, sweep[masses[0]].pose[-1])"),
]


NOTEBOOKS = {
    "01_kinematics": KINEMATICS,
    "02_dynamics": DYNAMICS,
    "03_sliding_mode": SLIDING_MODE,
}


def build(name: str):
    """The notebook ``name`` (unexecuted), fresh cell objects each call."""
    nb = new_notebook(cells=[nbformat.from_dict(c) for c in NOTEBOOKS[name]])
    nb.metadata["kernelspec"] = {"name": KERNEL, "display_name": "Python 3",
                                 "language": "python"}
    nb.metadata["language_info"] = {"name": "python"}
    # stable ids keep the diffs of re-built notebooks small
    for i, cell in enumerate(nb.cells):
        cell["id"] = f"{name[:2]}-{i:02d}"
    return nb


def execute(nb, cwd: Path = HERE, timeout: int = CELL_TIMEOUT):
    """Execute ``nb`` in place (fresh kernel, working directory ``cwd``); returns it."""
    from nbclient import NotebookClient

    client = NotebookClient(nb, timeout=timeout, kernel_name=KERNEL, record_timing=False,
                            resources={"metadata": {"path": str(cwd)}})
    client.execute()
    return nb


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("names", nargs="*", metavar="NAME",
                        help=f"notebooks to build (default all): {', '.join(NOTEBOOKS)}")
    parser.add_argument("--no-execute", action="store_true", help="only write the notebooks")
    args = parser.parse_args(argv)
    unknown = [n for n in args.names if n not in NOTEBOOKS]
    if unknown:
        parser.error(f"unknown notebook(s) {unknown}; available are {list(NOTEBOOKS)}")
    for name in args.names or list(NOTEBOOKS):
        path = HERE / f"{name}.ipynb"
        nb = build(name)
        nbformat.validate(nb)
        if not args.no_execute:
            t0 = time.perf_counter()
            execute(nb)
            print(f"{path.name}: executed in {time.perf_counter() - t0:.1f} s")
        nbformat.write(nb, path)
        print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
