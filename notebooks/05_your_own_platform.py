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
# # 5. Your own platform: a rotary Stewart platform from its measurements
#
# The paper's machine is one 6-RUS among many: flight-simulator motion bases, camera
# positioners, desktop robot heads. They share the kinematic chain — a motor turns a crank,
# a rod with a joint at each end joins the crank's tip to the platform — and differ in
# numbers: where each motor sits and which way its shaft points, where each rod meets the
# platform, how long cranks and rods are. Real builds are seldom symmetric: a bracket is a
# few millimetres off, a servo sits on a spacer, one rod end was replaced by a longer one.
#
# `hexarot.rus6` takes exactly those numbers, **leg by leg**, and turns them into a
# mechanism of the generic layer of notebook 4 (a URDF tree plus a `hexarot-mechanism/2`
# sidecar): its kinematics, workspace, dynamics and control follow. This notebook is the
# path for a researcher with their own motion base:
#
# 1. describe the machine in code (`rus6.from_legs`), save it as a `hexarot-rus6/1` file
#    and load it back, and see what a wrong field does;
# 2. generate its URDF and sidecar and look at it in 3-D;
# 3. check the inverse and forward kinematics against each other, and map the workspace:
#    how far each axis goes and what stops it, a constant-orientation slice, the volume;
# 4. make it track a path of one's own — a figure-eight with tilt — under the paper's
#    sliding-mode law.
#
# Files go to a scratch directory inside the working directory, removed at the end. Every
# number below is computed by the cells; re-run the notebooks (`notebooks/README.md`) to
# refresh the outputs.

# %%
# %matplotlib inline
import json
import math
import tempfile
import time
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
from IPython.display import display

import hexarot
from hexarot import rus6
from hexarot.errors import DescriptionError

np.set_printoptions(precision=4, suppress=True, linewidth=110)


def show(fig):
    """Display a figure once and release it (pyplot figures are closed)."""
    display(fig)
    if plt.fignum_exists(getattr(fig, "number", -1)):
        plt.close(fig)


# the scratch directory: inside the working directory, removed by the last cell
scratch = tempfile.TemporaryDirectory(prefix="hexarot_05_", dir=Path.cwd())
SCRATCH = Path(scratch.name)
T_START = time.perf_counter()

# %% [markdown]
# ## 5.1 The machine, leg by leg
#
# The example is a small desktop build: six hobby servos in three pairs on a 110 mm
# radius, 35 mm servo horns as cranks, 150 mm rods with ball ends, a 75 mm radius top
# plate carrying a camera 40 mm above it. It is deliberately a little irregular, as a
# measured build is. Each leg is a dict of the file's fields (or a `rus6.Rus6Leg`):
#
# * **`motor_pose`** — the 4×4 pose of the *motor frame* in the base frame. The motor turns
#   about that frame's **z** axis (the shaft); at reading 0 (after `angle_offset`) the crank
#   points along its **x** axis; positive readings turn by the right-hand rule about z.
#   Here x is the horn's direction when the servo reads 0 (horizontal, tangential, the two
#   horns of a pair pointing away from each other) and y is up, so z = x × y is the shaft,
#   horizontal and radial, and a positive reading lifts the horn. The helper `motor_pose`
#   builds the matrix from the shaft's position, the horn's direction and a tilt of the
#   bracket.
# * **`platform_anchor`** — the centre of the rod's ball joint at the platform, in the
#   platform frame (m).
# * **`branch`** — +1 or −1: which of the leg's two closed-form solutions it assembles in.
#   With the rod's length fixed, the crank's tip lies on a circle (the crank's) *and* on a
#   sphere about the anchor: two points. With `e` the anchor minus the motor origin and `c`
#   the crank, `branch = sign(z · (e × c))`: the crank is turned positively about the shaft
#   from the anchor's direction (+1), or negatively (−1). For these servos −1 is the
#   horn near level at the reference; +1 would put it far round, beyond the servos' ±80°.
# * **`angle_offset`** — rad added to the reading: the crank is along
#   `Rz(reading + angle_offset) x`. A servo horn put on its spline one tooth off (25 teeth:
#   14.4°) is an offset; so is a servo whose zero is not where the frame's x points.
# * **`limits`** — the motor's range `[lo, hi]` of readings (rad).
# * optionally **`ball_cone`** — the half-angle (rad) a ball joint can tilt from its
#   direction at the reference pose.
#
# Beside the legs: `crank_length` and `rod_length` (one value, or six), the
# `reference_pose` `[x y z θ φ ψ]` of the task frame where the machine assembles (and
# where the solvers start; `R = Rx(θ) Ry(φ) Rz(ψ)`), the bodies' masses and inertias
# (`rus6.Rus6Body`: omitted, the paper's Table I), and the `task_offset`, the task frame in
# the platform frame (here the camera).

# %%
def motor_pose(origin, horn_deg, tilt_deg=0.0):
    """Motor frame: at ``origin`` (m, base frame), x the horn at reading 0 (horizontal, at
    ``horn_deg`` in the base plane), y up, z = x cross y the shaft; the bracket tilted by
    ``tilt_deg`` about x (the shaft pitched out of the horizontal)."""
    a, t = math.radians(horn_deg), math.radians(tilt_deg)
    x = np.array([math.cos(a), math.sin(a), 0.0])
    y0 = np.array([0.0, 0.0, 1.0])
    z0 = np.cross(x, y0)
    y, z = math.cos(t) * y0 + math.sin(t) * z0, math.cos(t) * z0 - math.sin(t) * y0
    pose = np.eye(4)
    pose[:3, :3] = np.column_stack([x, y, z])
    pose[:3, 3] = origin
    return pose


def polar(radius, deg, z=0.0):
    return [radius * math.cos(math.radians(deg)), radius * math.sin(math.radians(deg)), z]


SPLINE_TOOTH = 2 * math.pi / 25  # one tooth of a 25-tooth servo spline, rad
SERVO = math.radians(80.0)  # the servos' range, +-80 deg
# pairs centred at 0, 120, 240 deg; in a pair, the servos at -+15 deg, their horns pointing
# away from each other, the anchors at -+40 deg on the top plate. The irregularities:
# leg 2's bracket is tilted 5 deg, leg 3's servo sits on an 8 mm spacer and its horn is
# one spline tooth off, leg 4 is limited to +-60 deg (its cable), leg 5's servo is 3 mm
# further out and turned 4 deg, leg 6's anchor was drilled 2 mm off.
legs = [
    dict(motor_pose=motor_pose(polar(0.110, -15), -105), platform_anchor=polar(0.075, -40),
         branch=-1, limits=(-SERVO, SERVO)),
    dict(motor_pose=motor_pose(polar(0.110, 15), 105, tilt_deg=5.0),
         platform_anchor=polar(0.075, 40), branch=-1, limits=(-SERVO, SERVO)),
    dict(motor_pose=motor_pose(polar(0.110, 105, z=0.008), 15),
         platform_anchor=polar(0.075, 80), branch=-1, angle_offset=SPLINE_TOOTH,
         limits=(-SERVO, SERVO)),
    dict(motor_pose=motor_pose(polar(0.110, 135), 225), platform_anchor=polar(0.075, 160),
         branch=-1, limits=(math.radians(-60), math.radians(60))),
    dict(motor_pose=motor_pose(polar(0.113, 225), 139), platform_anchor=polar(0.075, 200),
         branch=-1, limits=(-SERVO, SERVO)),
    dict(motor_pose=motor_pose(polar(0.110, 255), 345),
         platform_anchor=np.add(polar(0.075, 280), [0.002, 0.0, 0.0]), branch=-1,
         limits=(-SERVO, SERVO)),
]
CAMERA = np.eye(4)
CAMERA[2, 3] = 0.040  # the task frame: the camera, 40 mm above the platform frame
# a 0.4 kg aluminium top plate (a disc of radius 90 mm, 5 mm thick) with a 0.1 kg camera
top_mass, r, h = 0.5, 0.09, 0.005
i_top = top_mass * (3 * r**2 + h**2) / 12
mech = rus6.from_legs(
    legs, crank_length=0.035, rod_length=[0.150, 0.150, 0.150, 0.150, 0.150, 0.153],
    reference_pose=[0.0, 0.0, 0.185, 0.0, 0.0, 0.0], task_offset=CAMERA,
    crank=rus6.Rus6Body(0.010), rod=rus6.Rus6Body(0.015),
    platform=rus6.Rus6Body(top_mass, (0.0, 0.0, 0.008), (i_top, i_top, top_mass * r**2 / 2)),
    name="desktop")
desc = mech.rus6  # the description the mechanism was built from
print(mech)
ref_ik = rus6.inverse_kinematics(desc, desc.reference_pose)
print(f"motor readings at the reference (deg): {np.degrees(ref_ik.angles[0])}")
print(f"reach ratio per leg (1 = crank and rod aligned): {ref_ik.reach_ratio[0]}")
print(f"headroom to the motor limits (deg): {np.degrees(ref_ik.headroom[0])}")
offsets = np.array([leg.angle_offset for leg in desc.legs])
print(f"crank angles, reading + angle_offset (deg): {np.degrees(ref_ik.angles[0] + offsets)}")

# %% [markdown]
# Leg 3 reads about −26° where the others read a few degrees: its horn sits one spline
# tooth up (the offset, +14.4°) and its shaft 8 mm higher, so its crank must point further
# down to reach its rod.
#
# The description is a frozen value; `rus6.write` saves it as JSON (floats written
# exactly) and `rus6.read` / `rus6.load` read it back — the same description, and a
# mechanism with the same reference configuration. The file's head: the machine-wide
# fields, then the first of the six legs (the 4×4 pose one row per line):

# %%
path = rus6.write(desc, SCRATCH / "desktop.rus6.json")
text = path.read_text()
print(f"{path.name}: {len(text)} characters; its fields: {list(json.loads(text))}")
lines = text.splitlines()
print("\n".join(lines[:lines.index("    },") + 1]) + "\n    ... five more legs")
again = rus6.read(path)
mech_again = rus6.load(path)
print(f"read back equal to the description: {again == desc}; reference configurations "
      f"differ by {np.abs(mech_again.q_reference - mech.q_reference).max():.1e}")

# %% [markdown]
# Bad input fails at once, with a typed error (`DescriptionError`, a `HexarotError`)
# naming the leg and the field: a field misspelt in the file, a branch other than ±1, a
# motor pose whose rotation is not orthonormal (a bracket angle typed in degrees as
# radians would do it), an anchor that cannot reach its crank at the reference pose, a
# reference pose that needs a reading beyond the motor's limits.

# %%
def expect_error(label, make):
    try:
        make()
    except DescriptionError as exc:
        print(f"{label}:\n    {type(exc).__name__}: {exc}")
    else:
        raise RuntimeError(f"{label}: no error")


data = json.loads(text)
data["legs"][1]["platfrom_anchor"] = data["legs"][1].pop("platform_anchor")
expect_error("a misspelt field in the file", lambda: rus6.description_from_dict(data, "file"))


def with_leg(k, **change):
    changed = [dict(leg) for leg in legs]
    changed[k].update(change)
    return lambda: rus6.from_legs(changed, 0.035, 0.150, desc.reference_pose,
                                  task_offset=CAMERA)


skewed = legs[4]["motor_pose"].copy()
skewed[:3, 0] *= 1.01
expect_error("branch 0", with_leg(0, branch=0))
expect_error("a stretched motor frame", with_leg(4, motor_pose=skewed))
expect_error("an anchor out of reach", with_leg(3, platform_anchor=polar(0.20, 160)))
expect_error("limits the reference violates", with_leg(5, limits=(0.2, 1.0)))

# %% [markdown]
# ## 5.2 Its URDF and sidecar, and a look at it
#
# `rus6.write_description_files(desc, folder)` writes `NAME.urdf` and
# `NAME_mechanism.json` (from the shell: `hexarot description --rus6 FILE --out DIR`). The
# URDF is the tree cut open at the six platform ball joints: the platform on a virtual
# six-joint chain (x, y, z, θ, φ, ψ), and per leg the motor, the crank, a universal joint
# at the crank's tip and the rod; the sidecar names the six closures (the rods' ends must
# meet the platform's ball centres), the motors and the task frame. These two files are
# all the generic layer needs: `hexarot.load_mechanism` builds the same machine from them,
# and any URDF tool can read the tree.

# %%
urdf_path, sidecar_path = rus6.write_description_files(desc, SCRATCH)
print(f"wrote {urdf_path.name} ({urdf_path.stat().st_size} bytes), {sidecar_path.name}")
sidecar = json.loads(sidecar_path.read_text())
print(f"closures {[c['name'] for c in sidecar['closures']]}, motors "
      f"{sidecar['actuated_joints']}, task {sidecar['task']}")
from_files = hexarot.load_mechanism(sidecar_path)
print(f"{from_files!r}: reference configuration equal to from_legs' within "
      f"{np.abs(from_files.q_reference - mech.q_reference).max():.1e}")

# %% [markdown]
# The machine at its reference pose in meshcat (drag to orbit, scroll to zoom). Pinocchio's
# `MeshcatVisualizer` draws the URDF's visual geometry; the scene is recorded in-process by
# `hexarot.visualization.OfflineWindow` — no meshcat server, no browser — and shown as a
# self-contained snapshot, which is how it runs when the notebook is executed headless. It
# needs a browser with JavaScript: a code host that renders notebooks statically may show
# nothing here. With a live server, `meshcat.Visualizer()` in place of the offline window
# gives a viewer that follows every `display(q)`. The URDF's visual shapes have the
# generator's fixed sizes (motor housings, joint balls, the base disc: sized for the
# paper's 0.31 m cranks), so this small machine looks stout; the positions and lengths are
# its own.

# %%
def meshcat_snapshot(mechanism, urdf_file, q, height=420):
    """An interactive meshcat snapshot of ``mechanism`` at configuration ``q``."""
    import meshcat
    import meshcat.geometry as mg
    import pinocchio as pin
    from pinocchio.visualize import MeshcatVisualizer

    from hexarot.visualization import OfflineWindow, set_camera

    visual = pin.buildGeomFromUrdf(mechanism.model, str(urdf_file), pin.GeometryType.VISUAL)
    vis = meshcat.Visualizer(window=OfflineWindow())
    viz = MeshcatVisualizer(mechanism.model, None, visual)
    viz.initViewer(viewer=vis)
    viz.loadViewerModel(rootNodeName=mechanism.name)
    viz.display(q)
    task = mechanism.task_placement(q).homogeneous
    vis["task_frame"].set_object(mg.triad(0.05))
    vis["task_frame"].set_transform(task)
    set_camera(vis, target=task[:3, 3] - [0, 0, 0.12], position=task[:3, 3] + [0.4, -0.4, 0.1])
    return vis.render_static(height=height)


try:
    display(meshcat_snapshot(from_files, urdf_path, from_files.q_reference))
except (ImportError, hexarot.HexarotError) as exc:
    print(f"3-D view skipped: {exc}")

# %% [markdown]
# ## 5.3 Inverse and forward kinematics
#
# Two independent routes. `rus6.inverse_kinematics(desc, poses)` is closed form for any
# layout, vectorised over poses: per leg, the crank's tip is at the rod's length from the
# anchor iff `A cos φ + B sin φ = C` in the leg's own motor frame, solved with the leg's
# branch; it also returns each leg's reach ratio, its headroom to the motor limits and the
# rods' cone angles. The generic mechanism's `forward_kinematics(motors)` knows none of
# that: it holds the motors and moves the other 18 joints (Newton on the closure
# equations) until the six loops close, then reads the task frame. Fed the closed-form
# readings of random poses, it must return those poses; and the generic
# `inverse_kinematics` must agree with the closed form. Each solve starts from the
# reference (so it stays in the reference's assembly mode).

# %%
rng = np.random.default_rng(5)
SPREAD = np.array([0.02, 0.02, 0.015, 0.12, 0.12, 0.2])  # m, rad: poses about the reference
poses = np.array(desc.reference_pose) + rng.uniform(-1, 1, (20, 6)) * SPREAD
t0 = time.perf_counter()
ik = rus6.inverse_kinematics(desc, poses, check=False)
t_closed = time.perf_counter() - t0
inside = ik.reachable & np.all(ik.headroom >= 0, axis=1)
print(f"closed-form IK of {len(poses)} poses in {1e3 * t_closed:.2f} ms; "
      f"{inside.sum()} reachable within the motor limits")
fk_err, ik_err, t_fk, t_ik = [], [], 0.0, 0.0
for pose, motors in zip(poses[inside], ik.angles[inside], strict=True):
    t0 = time.perf_counter()
    x = mech.forward_kinematics(motors, guess=mech.q_reference)
    t_fk += time.perf_counter() - t0
    t0 = time.perf_counter()
    generic = mech.inverse_kinematics(pose, guess=mech.q_reference)
    t_ik += time.perf_counter() - t0
    fk_err.append(np.abs(x - pose).max())
    ik_err.append(np.abs(generic - motors).max())
k = int(inside.sum())
print(f"|FK(closed-form IK(x)) - x|_inf <= {max(fk_err):.1e} (m, rad); "
      f"{1e3 * t_fk / k:.1f} ms per FK")
print(f"|generic IK - closed-form IK|_inf <= {max(ik_err):.1e} rad; "
      f"{1e3 * t_ik / k:.1f} ms per generic IK")

# %% [markdown]
# ## 5.4 The workspace
#
# `hexarot.workspace` calls a pose *admissible* when every leg is within reach, every motor
# within its limits, every rod inside its ball cone (when given), the motor-to-pose
# Jacobian's condition number below a threshold (1000 by default; angular rows scaled by
# 0.2 m), and `det J_x` has the sign it has at the reference (no parallel singularity
# crossed). It is all closed form and vectorised.
#
# **Per-axis ranges**, the table motion-simulator builders ask for: from the reference,
# how far each of x, y, z, θ, φ, ψ goes alone, each way, and what stops it (`reach`: a
# leg cannot reach, `motor_limit`, `ball_cone`, `condition` or `singularity`, with the
# leg). Found by stepping each axis and bisecting the first failure to 10⁻⁶.

# %%
from hexarot import workspace

t0 = time.perf_counter()
ranges = workspace.axis_ranges(desc)
print(f"({time.perf_counter() - t0:.2f} s)")
print(ranges.describe())
show(workspace.plot_axis_ranges(ranges))

# %% [markdown]
# The asymmetry shows: no axis goes as far one way as the other. What stops this machine
# is its servos' range and the conditioning, not the reach: a 35 mm horn on a 150 mm rod
# runs out of servo travel, or nears a singularity, before a rod is stretched out.
#
# **A constant-orientation slice**: every position on an x–y grid at the reference height
# and orientation, coloured by the worst leg's reach ratio and by the condition number;
# the white line is the admissible region's boundary. Then the **volume** of positions the
# camera reaches at fixed orientation, counted on a grid of cells in a box around the
# reference (the cells face-connected to the reference's), level and tilted by 10° about
# x. `error` is the library's scale of the sampling error (half the boundary cells): a
# bound, and a loose one here — refining the grid, or growing the box, moves the count by
# far less.

# %%
AROUND = ((-0.1, 0.1), (-0.1, 0.1))  # m: the x-y box about the reference, here
t0 = time.perf_counter()
sl = workspace.constant_orientation_slice(desc, grid=(161, 161), bounds=AROUND)
print(f"slice at z = {sl.z:.3f} m: {sl.ok.mean():.1%} of the {sl.ok.size} grid points "
      f"admissible ({time.perf_counter() - t0:.2f} s)")
show(workspace.plot_slice(sl))

z_ref = desc.reference_pose[2]
box = np.array([*AROUND, (z_ref - 0.06, z_ref + 0.06)])  # m, 120 mm tall
grown = box + 0.2 * (box - box.mean(axis=1, keepdims=True))  # 20 % larger each way
LEVEL, TILTED = (0.0, 0.0, 0.0), (math.radians(10), 0.0, 0.0)
for label, orientation, bounds, n in (("level", LEVEL, box, (40, 40, 24)),
                                      ("level", LEVEL, box, (60, 60, 36)),
                                      ("level", LEVEL, grown, (48, 48, 29)),
                                      ("tilted 10 deg about x", TILTED, box, (40, 40, 24)),
                                      ("tilted 10 deg about x", TILTED, box, (60, 60, 36))):
    t0 = time.perf_counter()
    vol = workspace.workspace_volume(desc, orientation=orientation, bounds=bounds, n=n)
    size = "x".join(f"{v:.0f}" for v in np.ptp(np.array(vol.bounds), axis=1) * 1e3)
    print(f"volume, {label:<21}: {vol.volume * 1e6:6.1f} cm^3 (error scale "
          f"{vol.error * 1e6:5.1f} cm^3) in a {size} mm box, {'x'.join(map(str, vol.n))} "
          f"cells ({time.perf_counter() - t0:.2f} s)")

# %% [markdown]
# ## 5.5 A path of one's own under the sliding-mode law
#
# A figure-eight (a 1:2 Lissajous curve) in x–y of the camera, ±25 mm by ±12 mm, once
# every 2 s, while the camera nods about x by ±4° and turns about z by ±6°. Any function
# of time returning the task's position, rate and acceleration is a
# `hexarot.control.mechanism.TaskTrajectory`. Before driving the machine, the closed-form
# admissibility check runs over the whole path: every sample must be inside the workspace
# of §5.4, and it reports the worst margins.

# %%
from hexarot.control.mechanism import TaskSlidingMode, TaskTrajectory
from hexarot.control.mechanism_loop import run_mechanism_loop

AMPLITUDE = np.array([0.025, 0.012, 0.0, math.radians(4), 0.0, math.radians(6)])
FREQUENCY = np.array([1.0, 2.0, 0.0, 1.0, 0.0, 2.0])  # multiples of OMEGA
OMEGA, DURATION = math.pi, 4.0  # rad/s (one figure-eight in 2 s), s
x_ref = np.array(desc.reference_pose)


def figure_eight(t):
    """Position, rate and acceleration of the path at ``t`` (s)."""
    w = FREQUENCY * OMEGA
    return (x_ref + AMPLITUDE * np.sin(w * t), AMPLITUDE * w * np.cos(w * t),
            -AMPLITUDE * w**2 * np.sin(w * t))


path = TaskTrajectory(figure_eight, 6)
samples = np.array([path(t)[0] for t in np.linspace(0.0, 2.0, 401)])
adm = workspace.admissibility(desc, samples)
along = rus6.inverse_kinematics(desc, samples, check=False)
print(f"path: {adm.ok.sum()} of {len(samples)} samples admissible; worst reach ratio "
      f"{adm.reach_ratio.max():.3f}, condition number <= {adm.condition.max():.1f}, "
      f"least motor headroom {np.degrees(along.headroom.min()):.1f} deg")

# %% [markdown]
# `TaskSlidingMode(mech)` is the paper's law (eqs. 15–22) on this machine's task-space
# dynamics, the paper's gains by default (Λ = 10, K = 100, Φ = 0.5);
# `run_mechanism_loop` samples it at 1 kHz with a zero-order hold on a simulated plant —
# here the same model. The machine starts on the path, moving with it: its configuration
# from the IK at t = 0 and its joint velocities from the path's rate
# (`velocity_from_task`), so no start transient hides the tracking.

# %%
x0, xd0, _ = path(0.0)
q0 = mech.inverse_kinematics(x0, return_configuration=True)[1]
v0 = mech.velocity_from_task(q0, xd0)
smc = TaskSlidingMode(mech)
t0 = time.perf_counter()
run = run_mechanism_loop(mech, smc, DURATION, trajectory=path, q0=q0, v0=v0)
print(f"{run.status}: {len(run.t) - 1} samples in {time.perf_counter() - t0:.2f} s; plant "
      f"closure residual <= {np.nanmax(run.closure_residual):.1e}")
err = run.max_error()
print("max |error|: " + ", ".join(
    f"{n} {e * 1e3:.4f} mm" if k < 3 else f"{n} {e:.2e} rad"
    for k, (n, e) in enumerate(zip(run.task_names, err, strict=True))))
print(f"peak |torque| per motor (N m): {np.nanmax(np.abs(run.tau), axis=0)}")

# %%
fig, axes = plt.subplots(1, 3, figsize=(14, 3.8))
for k, name in enumerate(run.task_names):
    scale, ax = (1e3, axes[0]) if k < 3 else (1.0, axes[1])
    ax.semilogy(run.t, np.abs(run.error[:, k]) * scale, lw=0.9, label=name)
axes[0].set_title("position error (mm)", fontsize=10)
axes[1].set_title("orientation error (rad)", fontsize=10)
for ax in axes[:2]:
    ax.set_ylim(bottom=1e-3 * ax.get_ylim()[1])  # the errors start at 0 on the path
    ax.set_xlabel("t (s)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
axes[2].plot(run.task_desired[:, 0] * 1e3, run.task_desired[:, 1] * 1e3, "k:", lw=2,
             label="desired")
axes[2].plot(run.task[:, 0] * 1e3, run.task[:, 1] * 1e3, lw=1, label="tracked")
axes[2].plot(x_ref[0] * 1e3, x_ref[1] * 1e3, "k+", ms=10, label="reference")
axes[2].contour(sl.x * 1e3, sl.y * 1e3, sl.ok.astype(float), levels=[0.5], colors="0.5")
axes[2].set_xlim(1e3 * sl.x[sl.ok.any(axis=0)][[0, -1]] + [-10, 10])
axes[2].set_ylim(1e3 * sl.y[sl.ok.any(axis=1)][[0, -1]] + [-10, 10])
axes[2].set_aspect("equal")
axes[2].set_xlabel("x (mm)")
axes[2].set_ylabel("y (mm)")
axes[2].set_title("the camera's path (grey: the level slice's boundary)", fontsize=10)
axes[2].legend(fontsize=8)
fig.tight_layout()
show(fig)

# %% [markdown]
# Plant and model are the same here, so the law would cancel the dynamics exactly in
# continuous time: the errors left are those of sampling at 1 kHz with the torque held
# between samples.
#
# For your own machine: replace the legs, lengths and bodies of §5.1 with your
# measurements (or write the JSON by hand and `rus6.load` it), and the path of §5.5 with
# yours. Three descriptions ship as files to start from, in `robot_description/rus6/`: the
# paper's machine (`rus6.paper_path()`), a symmetric hobby motion base from a published
# Arduino build and a deliberately asymmetric layout (`hexarot.rus6_examples.example_path`
# with `"maker"` or `"asymmetric"`; their sources are in that module's docstring). From
# the shell, `hexarot workspace FILE` writes the per-axis table, a slice and the volume of
# any of them.

# %%
scratch.cleanup()
print(f"notebook computed in {time.perf_counter() - T_START:.1f} s")
