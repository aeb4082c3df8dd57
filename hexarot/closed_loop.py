"""Closed-loop simulation: a controller (its own nominal model) driving a plant.

The controller is sampled at ``rate`` Hz with a zero-order hold (default 1 kHz), or
``rate=None`` for continuous control (evaluated at every integrator stage). The plant may
differ from the controller's model (e.g. a 60 kg platform under the 6 kg model). Optional
Gaussian sensor noise on the measured pose and rate, and an external wrench on the platform.

A run that leaves the workspace, breaks a loop, crosses a parallel singularity (the sign of
``det(M_bar^-1 B_bar)`` of the controller's model changes) or loses the sliding surface stops
with ``status`` naming the time and the cause; it does not raise unless asked to.
"""

from __future__ import annotations

import csv
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .control.base import KINEMATIC_FIELDS, Controller, Measurement
from .errors import HexarotError, InvalidInputError, SimulationError
from .simulation import Plant, _check_legs, reach_event

__all__ = ["ClosedLoopResult", "run_closed_loop", "POSE_NAMES"]

POSE_NAMES = ("X", "Y", "Z", "theta", "phi", "psi")


@dataclass
class ClosedLoopResult:
    """Time series of a closed-loop run (poses in the paper's order, SI units).

    ``error = pose - desired`` (eq. 15); ``S`` the sliding surface ``Lambda e + e_dot`` of the
    paper's gains (reported for every controller, so they can be compared).
    ``closure_residual`` is NaN between checks (each check holds the worst residual met
    since the previous one); ``saturated_steps`` counts the control samples (steps, under
    continuous control) whose torque hit the controller's limit, up to the end or the cut.
    """

    t: np.ndarray
    pose: np.ndarray
    pose_rate: np.ndarray
    desired: np.ndarray
    desired_rate: np.ndarray
    motor_angles: np.ndarray
    motor_rates: np.ndarray
    tau: np.ndarray
    closure_residual: np.ndarray
    S: np.ndarray
    controller: str
    rate: float | None
    dt: float
    integrator: str
    platform_mass: float
    status: str = "ok"
    cause: str | None = None
    failure_time: float | None = None
    saturated_steps: int = 0
    info: dict = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        return self.status == "ok"

    @property
    def error(self) -> np.ndarray:
        return self.pose - self.desired

    def write_csv(self, path: str | Path) -> Path:
        """``trajectory.csv``: t, pose, desired pose, errors, torques, motors, closure residual."""
        path = Path(path)
        header = (["t"] + list(POSE_NAMES) + [f"{n}_des" for n in POSE_NAMES]
                  + [f"e_{n}" for n in POSE_NAMES] + [f"tau{i}" for i in range(1, 7)]
                  + [f"alpha{i}" for i in range(1, 7)] + [f"S_{n}" for n in POSE_NAMES]
                  + ["closure_residual"])
        cols = np.column_stack([self.t, self.pose, self.desired, self.error, self.tau,
                                self.motor_angles, self.S, self.closure_residual])
        with path.open("w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(header)
            for row in cols:
                w.writerow([f"{x:.9g}" for x in row])
        return path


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
        self.sign = None
        self.entered = False

    def __call__(self, stop: int):
        """``(index, message, cause, time)`` of the first event in samples ``[start, stop]``
        (poses) and ``[start, stop)`` (controller samples), or None."""
        lo, self.start = self.start, stop
        found = []
        poses = self.pose[lo:stop + 1]
        bad = np.flatnonzero(~np.isfinite(poses).all(axis=1))
        if bad.size:
            j = lo + int(bad[0])
            found.append((j, f"simulation diverged (non-finite state) at t = {j * self.dt:.4f} s",
                          "divergence"))
            poses = poses[:bad[0]]
        if len(poses):
            hit = reach_event(self.geometry, poses, lo * self.dt, self.dt)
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
                                 f"{j * self.dt:.4f} s (det B_bar changed sign)", "singularity"))
        if self.phi is not None:
            smax = np.abs(self.s[lo:stop]).max(axis=1)  # NaN between control samples
            inside = np.flatnonzero(smax < self.phi)
            first_in = 0 if self.entered else (int(inside[0]) if inside.size else None)
            if first_in is not None:
                self.entered = True
                out = np.flatnonzero(smax[first_in:] > self.loss * self.phi)
                if out.size:
                    j = lo + first_in + int(out[0])
                    found.append((j, f"the sliding surface was lost at t = {j * self.dt:.4f} s "
                                     f"(|S| = {smax[j - lo]:.3g} > {self.loss:g} Phi after "
                                     "reaching the boundary layer)", "surface"))
        if not found:
            return None
        j, msg, cause = min(found)
        return j, msg, cause, j * self.dt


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
    traj = controller.trajectory
    d0, dv0, _ = traj(0.0)
    pose0 = d0 if pose0 is None else np.asarray(pose0, float)
    plant = Plant(plant_robot, dt, integrator)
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
    controller.reset()

    n = int(round(duration / dt))
    rec_q = np.full((n + 1, plant.model.nq), np.nan)
    rec_v = np.full((n + 1, plant.model.nv), np.nan)
    rec_tau = np.full((n + 1, 6), np.nan)
    # what the controller saw at each control sample (NaN between samples): det(M_bar^-1
    # B_bar) (or its sign) and S, scanned every check_every steps
    rec_det = np.full(n + 1, np.nan)
    rec_s = np.full((n + 1, 6), np.nan)
    # the desired motion at every step, in one vectorised call
    des, desr, des_acc = traj(np.arange(n + 1) * dt)
    res = np.full(n + 1, np.nan)
    tau = np.zeros(6)
    pose_sl = plant._pose_idx
    scan = _EventScan(plant_robot.geometry, rec_q[:, pose_sl], rec_det, rec_s, phi,
                      surface_loss, dt)

    desired_at = list(zip(des, desr, des_acc, strict=True))  # (tuples once, not per step)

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
    k = last_check = 0
    for k in range(n + 1):
        t = k * dt
        rec_q[k], rec_v[k] = plant.q, plant.v
        try:
            if k % check_every == 0 or k == n:
                # the controller's events since the last scan first: they happened earlier
                event = scan(k)
                if event is not None:
                    break
                res[k] = _check_legs(plant, reach=False).max()
                last_check = k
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
                tau = controller(measure(t, plant.q, plant.v, k, aff))
            if sample:
                seen = controller.last
                rec_det[k] = seen.get("det_G", np.nan)
                s_now = seen.get("S")
                if s_now is not None:
                    rec_s[k] = s_now
            rec_tau[k] = tau
            plant.step(law if rate is None else tau, aff)
        except HexarotError as exc:
            event = scan(k)  # an earlier event explains (and stops) the run first
            if event is None:
                if raise_on_failure:
                    raise
                if isinstance(exc, SimulationError):
                    event = (k, str(exc), exc.cause, exc.time)
                else:
                    event = (k, f"{exc} (at t = {t:.4f} s)", "model", t)
            break
    status, cause, failure, last = "ok", None, None, n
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
    # samples whose torque hit the limit, up to the end or the cut (the controller's own
    # counter also saw the steps past the cut)
    saturated = 0
    if controller.torque_limit is not None:
        applied = rec_tau[:last:steps_per_control]
        saturated = int(np.count_nonzero(np.abs(applied).max(axis=1)
                                         >= controller.torque_limit))
    sl = slice(0, last + 1)
    pose, prate = rec_q[sl, pose_sl], rec_v[sl, pose_sl]
    return ClosedLoopResult(
        t=np.arange(last + 1) * dt, pose=pose, pose_rate=prate, desired=des[sl],
        desired_rate=desr[sl], motor_angles=rec_q[sl, plant._act],
        motor_rates=rec_v[sl, plant._act], tau=rec_tau[sl], closure_residual=res[sl],
        # S with the paper's Lambda for every controller, so that runs can be compared
        S=gains_lam * (pose - des[sl]) + (prate - desr[sl]), controller=controller.name,
        rate=rate, dt=dt, integrator=integrator,
        platform_mass=plant_robot.geometry.platform_mass, status=status, cause=cause,
        failure_time=failure, saturated_steps=saturated,
    )
