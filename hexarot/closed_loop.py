"""Closed-loop simulation: a controller (its own nominal model) driving a plant.

The controller is sampled at ``rate`` Hz with a zero-order hold (default 1 kHz), or
``rate=None`` for continuous control (evaluated at every integrator stage). The plant may
differ from the controller's model (e.g. a 60 kg platform under the 6 kg model). Optional
Gaussian sensor noise on the measured pose and rate, and an external wrench on the platform.

A run that leaves the workspace, breaks a loop, crosses a parallel singularity (the sign of
``det(M_bar^-1 B_bar)`` of the controller's model changes) or loses the sliding surface stops
with ``status`` naming the time and the cause; it does not raise unless asked to. A run can
also be stopped from outside (``stop()``, e.g. on SIGINT): it ends at the next sample with
``status == "interrupted"``.

Memory does not grow with the duration: the loop fills fixed-size blocks of samples
(:class:`Chunk`, ``chunk_steps`` steps each) and hands each full block to a *sink*. The
default sink keeps every block and returns the whole series (:class:`ClosedLoopResult`);
:mod:`hexarot.recording` streams them to disk and keeps only a decimated copy.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable

import numpy as np

from .control.base import KINEMATIC_FIELDS, Controller, Measurement
from .errors import HexarotError, InvalidInputError, OutputError, SimulationError
from .run_data import (
    CHUNK_STEPS,
    CSV_COLUMNS,
    INTERRUPTED,
    POSE_NAMES,
    Chunk,
    ClosedLoopResult,
    MemorySink,
    RunInfo,
    Sink,
)
from .simulation import Plant, _check_legs, reach_event

# (the records are hexarot.run_data's, the same for every machine; named here too)
__all__ = ["ClosedLoopResult", "run_closed_loop", "POSE_NAMES", "Chunk", "Sink", "MemorySink",
           "INTERRUPTED", "CSV_COLUMNS", "CHUNK_STEPS", "RunInfo"]


def _same(a, b, fields) -> bool:
    return all(getattr(a, f) == getattr(b, f) for f in fields)


class _EventScan:
    """Finds the first event in the samples recorded since the last scan: a non-finite state,
    a leg at its reach limit (the platform left the workspace), ``det G`` of the controller's
    model changing sign (a parallel singularity) or ``|S|`` leaving ``surface_loss * Phi``
    after having been inside ``Phi`` (the sliding surface lost). Scanning a block every few
    steps, vectorised, instead of every step keeps the loop lean; a run is cut at the first
    such sample, so the result is the same as stopping there."""

    def __init__(self, geometry, pose, det, s, phi, surface_loss, dt):
        self.geometry, self.pose, self.det, self.s = geometry, pose, det, s
        self.phi, self.loss, self.dt = phi, surface_loss, dt
        self.start = 0
        self.base = 0  # global index of local row 0 (the block's first sample)
        self.sign = None
        self.entered = False

    def rebase(self, rows: int) -> None:
        """The block moved on by ``rows`` samples (its last row became row 0)."""
        self.base += rows
        self.start -= rows

    def __call__(self, stop: int):
        """``(index, message, cause, time)`` of the first event in local samples
        ``[start, stop]`` (poses) and ``[start, stop)`` (controller samples), or None; the
        index is local, the time global."""
        lo, self.start = self.start, stop
        found = []
        poses = self.pose[lo:stop + 1]
        bad = np.flatnonzero(~np.isfinite(poses).all(axis=1))
        if bad.size:
            j = lo + int(bad[0])
            tj = (self.base + j) * self.dt
            found.append((j, f"simulation diverged (non-finite state) at t = {tj:.4f} s",
                          "divergence"))
            poses = poses[:bad[0]]
        if len(poses):
            hit = reach_event(self.geometry, poses, (self.base + lo) * self.dt, self.dt)
            if hit is not None:
                found.append((lo + hit[0], hit[1], "workspace"))
        det = self.det[lo:stop]
        sample = np.flatnonzero(np.isfinite(det))
        if sample.size:
            signs = np.sign(det[sample])
            if self.sign is None:
                self.sign = signs[0]
            flip = np.flatnonzero(signs != self.sign)
            if flip.size:
                j = lo + int(sample[flip[0]])
                found.append((j, f"the platform crossed a parallel singularity at t = "
                                 f"{(self.base + j) * self.dt:.4f} s (det B_bar changed sign)",
                              "singularity"))
        if self.phi is not None:
            smax = np.abs(self.s[lo:stop]).max(axis=1)  # NaN between control samples
            inside = np.flatnonzero(smax < self.phi)
            first_in = 0 if self.entered else (int(inside[0]) if inside.size else None)
            if first_in is not None:
                self.entered = True
                out = np.flatnonzero(smax[first_in:] > self.loss * self.phi)
                if out.size:
                    j = lo + first_in + int(out[0])
                    found.append((j, f"the sliding surface was lost at t = "
                                     f"{(self.base + j) * self.dt:.4f} s "
                                     f"(|S| = {smax[j - lo]:.3g} > {self.loss:g} Phi after "
                                     "reaching the boundary layer)", "surface"))
        if not found:
            return None
        j, msg, cause = min(found)
        return j, msg, cause, (self.base + j) * self.dt


def run_closed_loop(
    plant_robot,
    controller: Controller,
    duration: float,
    pose0: np.ndarray | None = None,
    pose_rate0: np.ndarray | None = None,
    rate: float | None = 1000.0,
    dt: float | None = None,
    integrator: str = "ab2",
    pose_noise: float = 0.0,
    rate_noise: float = 0.0,
    wrench: Callable[[float], np.ndarray] | None = None,
    seed: int = 0,
    check_every: int = 200,
    surface_loss: float = 4.0,
    raise_on_failure: bool = False,
    progress: Callable[[float], None] | None = None,
    sink: Sink | None = None,
    stop: Callable[[], bool] | None = None,
    chunk_steps: int = CHUNK_STEPS,
    delay: int = 0,
    damping: float = 0.0,
) -> ClosedLoopResult:
    """Simulate ``controller`` on ``plant_robot`` for ``duration`` s.

    Args:
        pose0, pose_rate0: initial state (default: the desired pose at t = 0, at rest).
        rate: control rate, Hz (ZOH); ``None`` for continuous control.
        dt: plant step, s (default: the largest step of at most 1 ms that divides the
            control period); the control period must be a whole number of steps.
        pose_noise, rate_noise: standard deviations of the sensor noise (m or rad, per s).
        wrench: ``wrench(t) -> [fx fy fz mx my mz]`` on the platform frame origin, world axes.
        integrator: the plant's (``"ab2"``, ``"heun"``, ``"rk4"``: :mod:`hexarot.simulation`).
        check_every: steps between checks. Each check scans every sample since the last one
            (vectorised) for the first non-finite state, leg at its reach limit, sign change
            of ``det G`` or loss of the sliding surface, and cuts the run there, so the
            events' times are exact whatever the interval; it also checks the closure
            residual (the worst met before each projection since the last check).
        surface_loss: once ``|S| < Phi`` has been reached, leaving to ``surface_loss * Phi``
            counts as losing the sliding surface (SMC only).
        progress: called with the simulated time every 500 steps.
        sink: receives the run block by block (default :class:`MemorySink`: the whole
            series in memory); the result is what its ``finish`` returns.
        stop: polled once per step; when it returns True the run ends at that sample with
            ``status == cause == "interrupted"`` and ``failure_time`` the time reached.
        chunk_steps: samples per block (rounded up to a multiple of ``check_every``).
        delay: control samples between computing a torque and applying it (a transport
            delay, sampled control only): the torque computed at sample ``k`` drives the
            plant from sample ``k + delay`` on; before that the first computed torque is
            held (as if the controller had been running at the start state), not zero,
            so that a run from rest does not begin with a free fall. ``tau`` records the
            torque *applied*.
        damping: viscous friction of the plant, N m s/rad on every joint (the plant's
            virtual pose joints too: N s/m on X, Y, Z), unknown to the controller.

    When the plant and the controller are the same model (same design values and URDF), with
    no noise, wrench or friction, the affine dynamics ``(a0, G)`` at the plant's state are
    computed once per sample and handed to both (:attr:`Measurement.affine`).
    """
    if not (np.isfinite(duration) and duration > 0):
        raise InvalidInputError(f"duration must be > 0 s, got {duration!r}")
    if dt is not None and not (np.isfinite(dt) and dt > 0):
        raise InvalidInputError(f"dt must be a positive number of seconds, got {dt!r}")
    if int(check_every) < 1:
        raise InvalidInputError(f"check_every must be >= 1 step, got {check_every!r}")
    if int(chunk_steps) < 1:
        raise InvalidInputError(f"chunk_steps must be >= 1 step, got {chunk_steps!r}")
    if isinstance(delay, bool) or not isinstance(delay, (int, np.integer)) or delay < 0:
        raise InvalidInputError(f"delay must be a whole number of control samples >= 0, got "
                                f"{delay!r}")
    delay = int(delay)
    if delay and rate is None:
        raise InvalidInputError("delay counts control samples: it needs a control rate, not "
                                "continuous control (rate=None)")
    if (isinstance(damping, bool) or not isinstance(damping, (int, float, np.number))
            or not (np.isfinite(damping) and damping >= 0)):
        raise InvalidInputError(f"damping must be >= 0 N m s/rad, got {damping!r}")
    for name, sd in (("pose_noise", pose_noise), ("rate_noise", rate_noise)):
        if not (np.isfinite(sd) and sd >= 0):
            raise InvalidInputError(f"{name} must be a standard deviation >= 0, got {sd!r}")
    if rate is not None:
        if not (np.isfinite(rate) and rate > 0):
            raise InvalidInputError(f"rate must be > 0 Hz or None, got {rate!r}")
        if dt is None:  # the largest step <= 1 ms that divides the control period
            period = 1.0 / rate
            dt = period / max(1, int(np.ceil(period / 1e-3 - 1e-9)))
        per = 1.0 / (rate * dt)
        if abs(per - round(per)) > 1e-9 or round(per) < 1:
            raise InvalidInputError(f"the control period 1/{rate:g} Hz must be a whole number "
                                    f"of plant steps dt = {dt:g} s")
        steps_per_control = int(round(per))
    else:
        steps_per_control = 1
    dt = 1e-3 if dt is None else dt
    check_every = int(check_every)
    traj = controller.trajectory
    d0, dv0, _ = traj(0.0)
    pose0 = d0 if pose0 is None else np.asarray(pose0, float)
    plant = Plant(plant_robot, dt, integrator, damping=float(damping))
    if wrench is not None:
        plant.external_wrench = wrench
    plant.reset(pose0, pose_rate0)
    rng = np.random.default_rng(seed)
    noisy = pose_noise > 0 or rate_noise > 0
    kin_same = _same(plant_robot.geometry, controller.robot.geometry, KINEMATIC_FIELDS)
    # the same dynamics: equal design values *and* the same URDF (a description loaded from
    # files may carry masses the sidecar's geometry does not); then the plant's affine model
    # (a0, G) at the true state *is* the controller's, computed once for both
    model_same = (plant_robot.geometry == controller.robot.geometry and plant.damping == 0
                  and plant_robot.closed_loop.urdf == controller.robot.closed_loop.urdf)
    share = model_same and not noisy and wrench is None and rate is not None
    gains_lam = getattr(getattr(controller, "gains", None), "lam_vec", np.full(6, 10.0))
    phi = getattr(getattr(controller, "gains", None), "phi", None)
    limit = controller.torque_limit
    controller.reset()
    # the torques computed but not yet applied (delay > 0), oldest first
    in_flight: deque[np.ndarray] = deque()

    n = int(round(duration / dt))
    # one block of samples: rows 0..size; its last row is the next block's first (a check
    # there scans it), so a block is handed on after the check at its last row
    size = min(n, check_every * -(-int(chunk_steps) // check_every))
    nq, nv = plant.model.nq, plant.model.nv
    rec_q = np.full((size + 1, nq), np.nan)
    rec_v = np.full((size + 1, nv), np.nan)
    rec_tau = np.full((size + 1, 6), np.nan)
    # what the controller saw at each control sample (NaN between samples): det(M_bar^-1
    # B_bar) (or its sign) and S, scanned every check_every steps
    rec_det = np.full(size + 1, np.nan)
    rec_s = np.full((size + 1, 6), np.nan)
    res = np.full(size + 1, np.nan)
    tau = np.zeros(6)
    pose_sl, act_sl = plant._pose_idx, plant._act
    scan = _EventScan(plant_robot.geometry, rec_q[:, pose_sl], rec_det, rec_s, phi,
                      surface_loss, dt)
    mech = plant_robot.mechanism  # (the generic model that built the plant's tree)
    q_names, v_names = mech.q_names, mech.v_names
    info = RunInfo(dt=dt, steps=n, rate=rate, controller=controller.name,
                   integrator=integrator, platform_mass=plant_robot.geometry.platform_mass,
                   q_names=q_names, v_names=v_names)
    sink = MemorySink() if sink is None else sink
    sink.start(info)
    saturated = 0
    base = 0  # global index of row 0

    def tabulate(first: int):
        # the desired motion of the block's samples, in one vectorised call
        idx = np.arange(first, min(first + size, n) + 1)
        d, dr, da = traj(idx * dt)
        return d, dr, da, list(zip(d, dr, da, strict=True))  # (tuples once, not per step)

    des, desr, des_acc, desired_at = tabulate(0)

    def hand_on(rows: int) -> None:
        """Give rows [0, rows) to the sink as a block."""
        nonlocal saturated
        sl = slice(0, rows)
        q, v = rec_q[sl].copy(), rec_v[sl].copy()
        tau_b = rec_tau[sl].copy()
        pose, prate = q[:, pose_sl], v[:, pose_sl]
        if limit is not None:  # control samples whose torque hit the limit (NaN: none applied)
            first = (-base) % steps_per_control
            applied = tau_b[first::steps_per_control]
            saturated += int(np.count_nonzero(np.abs(applied).max(axis=1) >= limit))
        sink.write(Chunk(
            start=base, t=np.arange(base, base + rows) * dt, q=q, v=v, tau=tau_b,
            desired=des[sl], desired_rate=desr[sl], pose=pose, pose_rate=prate,
            motor_angles=q[:, act_sl], motor_rates=v[:, act_sl],
            # S with the paper's Lambda for every controller, so that runs can be compared
            S=gains_lam * (pose - des[sl]) + (prate - desr[sl]),
            closure_residual=res[sl].copy()))

    def measure(t, q, v, k=None, affine=None) -> Measurement:
        pose, prate = q[pose_sl], v[pose_sl]
        desired = None if k is None else desired_at[k]
        if noisy:
            pose = pose + rng.normal(0.0, pose_noise, 6)
            prate = prate + rng.normal(0.0, rate_noise, 6)
            return Measurement(t, pose, prate, desired=desired)
        if kin_same:
            return Measurement(t, pose, prate, q, v, desired, affine)
        return Measurement(t, pose, prate, desired=desired)

    def continuous_law(t, q, v):
        return controller(measure(t, q, v))

    event = None
    interrupted = False
    r = last_check = 0
    for k in range(n + 1):
        t = k * dt
        r = k - base
        rec_q[r], rec_v[r] = plant.q, plant.v
        try:
            halt = stop is not None and stop()
            if k % check_every == 0 or k == n or halt:
                # the controller's events since the last scan first: they happened earlier
                event = scan(r)
                if event is not None:
                    break
                res[r] = _check_legs(plant, reach=False).max()
                last_check = r
                if halt:
                    interrupted = True
                    break
                if r == size and k < n:
                    # the block is full: hand it on; its last row starts the next one
                    hand_on(size)
                    for buf in (rec_q, rec_v, rec_tau, rec_det, rec_s, res):
                        buf[0] = buf[size]
                        buf[1:] = np.nan
                    base += size
                    scan.rebase(size)
                    last_check = r = 0
                    des, desr, des_acc, desired_at = tabulate(base)
            if k == n:
                break
            if progress is not None and k % 500 == 0:
                progress(t)
            aff = law = None
            sample = rate is None or k % steps_per_control == 0
            if rate is None:
                tau = continuous_law(t, plant.q, plant.v)
                q_step = plant.q

                def law(tt, qq, vv, tau0=tau, q0=q_step):  # the first stage is this state
                    return tau0 if qq is q0 else continuous_law(tt, qq, vv)
            elif sample:
                if share:
                    aff = plant.affine()
                tau = controller(measure(t, plant.q, plant.v, r, aff))
                if delay:
                    command = np.array(tau, dtype=float)  # (a copy: the law may reuse it)
                    if not in_flight:  # the first sample: held for the first `delay` ones
                        in_flight.extend([command] * delay)
                    in_flight.append(command)
                    tau = in_flight.popleft()
            if sample:
                seen = controller.last
                rec_det[r] = seen.get("det_G", np.nan)
                s_now = seen.get("S")
                if s_now is not None:
                    rec_s[r] = s_now
            rec_tau[r] = tau
            plant.step(law if rate is None else tau, aff)
        except OutputError:
            raise  # the results cannot be kept: not an event of the simulated machine
        except HexarotError as exc:
            event = scan(r)  # an earlier event explains (and stops) the run first
            if event is None:
                if raise_on_failure:
                    raise
                if isinstance(exc, SimulationError):
                    event = (r, str(exc), exc.cause, exc.time)
                else:
                    event = (r, f"{exc} (at t = {t:.4f} s)", "model", t)
            break
    status, cause, failure, last = "ok", None, None, r
    if event is not None:
        last, status, cause, failure = event
        if raise_on_failure:
            raise SimulationError(status, failure, cause)
        rec_tau[last] = np.nan  # the torque of the failing sample was never applied
        # the run went on up to the check that found the event: the closure residual of the
        # kept part, from the last check on, is measured again on the recorded states
        for j in [*range(last_check + 10, last, 10), last]:
            plant.q = rec_q[j]
            res[j] = plant.closure_residuals().max()
    elif interrupted:
        status = cause = INTERRUPTED
        failure = (base + last) * dt
        rec_tau[last] = np.nan  # stopped before applying this sample's torque
    hand_on(last + 1)
    return sink.finish(info, status, cause, failure, saturated)
