"""Closed-loop kinematics on any mechanism: closure residual, Jacobian and bias, assembly,
forward and inverse kinematics, velocity and acceleration projections, singularity measures.

Conventions (q, v, a always in Pinocchio's order, ``nq`` and ``nv`` entries; joints with a
quaternion are handled through ``pin.integrate``):

* closure residual: ``point_3d`` gives 3 rows, ``p_a - p_b`` (origin of frame_a minus origin
  of frame_b) in **world axes**; ``frame_6d`` gives 6 rows, ``log6(oMb^-1 oMa)`` (linear then
  angular, in frame_a's axes).
* closure Jacobian ``J = d residual / dv`` (so ``residual(integrate(q, dv)) = r + J dv + O(dv^2)``),
  bias ``J_dot v`` = the residual's second time derivative along ``q(t)`` with ``a = 0``.
* task coordinates: "position" ``[x y z]`` of the task frame's origin in the world;
  "pose" ``[x y z theta phi psi]`` with ``R = Rx(theta) Ry(phi) Rz(psi)``; the task
  Jacobian maps v to the rates of these coordinates (Euler-angle rates for "pose").

This module is a mixin of :class:`hexarot.core.mechanism.Mechanism`; it uses the attributes
that class sets (``model``, ``data``, the closure and task frame ids, the actuated indices).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from ..errors import ClosureError, InvalidInputError, SingularConfigurationError
from .continuation import ForwardKinematics, follow_motor_path, mode_determinant, mode_source
from .jit import announce_compilation, kernel

__all__ = [
    "SingularityMeasures",
    "euler_from_rotation",
    "rotation_from_euler",
    "euler_rate_matrix",
    "euler_rate_inverse",
]

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
_LOCAL = pin.ReferenceFrame.LOCAL


# ---- the Euler convention R = Rx(theta) Ry(phi) Rz(psi) ---------------------------------------
def rotation_from_euler(angles) -> np.ndarray:
    t, p, s = (float(a) for a in angles)
    ct, st, cp, sp, cs, ss = np.cos(t), np.sin(t), np.cos(p), np.sin(p), np.cos(s), np.sin(s)
    rx = np.array([[1, 0, 0], [0, ct, -st], [0, st, ct]])
    ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    rz = np.array([[cs, -ss, 0], [ss, cs, 0], [0, 0, 1]])
    return rx @ ry @ rz


@kernel
def euler_from_rotation(r: np.ndarray) -> np.ndarray:
    """``[theta, phi, psi]`` of ``R = Rx(theta) Ry(phi) Rz(psi)``, phi in [-pi/2, pi/2]
    (compiled: a per-step formula)."""
    theta = np.arctan2(-r[1, 2], r[2, 2])
    phi = np.arctan2(r[0, 2], np.hypot(r[0, 0], r[0, 1]))
    psi = np.arctan2(-r[0, 1], r[0, 0])
    return np.array([theta, phi, psi])


@kernel
def euler_rate_matrix(theta: float, phi: float) -> np.ndarray:
    """``E`` with ``omega_world = E @ [theta_dot, phi_dot, psi_dot]`` (singular at cos phi = 0)."""
    ct, st, cp, sp = np.cos(theta), np.sin(theta), np.cos(phi), np.sin(phi)
    return np.array([[1.0, 0.0, sp], [0.0, ct, -st * cp], [0.0, st, ct * cp]])


@kernel
def euler_rate_inverse(theta: float, phi: float) -> np.ndarray:
    """``E^-1`` in closed form (``omega = E [theta_dot phi_dot psi_dot]``, det E = cos phi;
    numpy's 3x3 solve costs ~10 us of overhead, this compiled < 1 us)."""
    ct, st, cp, sp = np.cos(theta), np.sin(theta), np.cos(phi), np.sin(phi)
    return np.array([[1.0, sp * st / cp, -sp * ct / cp], [0.0, ct, st],
                     [0.0, -st / cp, ct / cp]])


@kernel
def _euler_rate_matrix_dot(theta, phi, dtheta, dphi) -> np.ndarray:
    """``dE/dt`` at the angles' rates ``dtheta``, ``dphi``."""
    ct, st, cp, sp = np.cos(theta), np.sin(theta), np.cos(phi), np.sin(phi)
    d_theta = np.array([[0.0, 0.0, 0.0], [0.0, -st, -ct * cp], [0.0, ct, -st * cp]])
    d_phi = np.array([[0.0, 0.0, cp], [0.0, 0.0, st * sp], [0.0, 0.0, -ct * sp]])
    return dtheta * d_theta + dphi * d_phi


@kernel
def _euler_motion(rot, omega, domega):
    """``(angles, E^-1, rates, acc0)`` of ``R = Rx Ry Rz`` moving at ``omega`` with angular
    acceleration ``domega`` (world axes): the angles, ``E^-1``, their rates ``E^-1 omega`` and
    their acceleration ``E^-1 (domega - E_dot rates)``."""
    ang = euler_from_rotation(rot)
    ei = euler_rate_inverse(ang[0], ang[1])
    rates = ei @ omega
    edot = _euler_rate_matrix_dot(ang[0], ang[1], rates[0], rates[1])
    return ang, ei, rates, ei @ (domega - edot @ rates)


@dataclass(frozen=True)
class SingularityMeasures:
    """Singularity measures at one configuration, idle motions (those moving neither a motor
    nor the task, e.g. the spin of a rod with spheres at both ends) quotiented out.

    ``serial_*``: of the closure + task equations with the motors free (they lose rank when
    the motors can move with the task held: a serial, inverse-kinematic singularity);
    ``parallel_*``: of the closure + motor equations (they lose rank when the task can move
    with the motors locked: a parallel, direct-kinematic singularity). ``*_sigma``: smallest
    singular value (0 at the singularity; mixed units m and rad); ``*_condition``: its ratio
    to the largest. ``idle``: the number of idle motions.
    """

    serial_sigma: float
    serial_condition: float
    parallel_sigma: float
    parallel_condition: float
    idle: int


@kernel
def damped_min_norm(jac, rhs, mu_residual, floor):
    """``J^T (J J^T + mu I)^-1 rhs`` with ``mu = mu_residual + floor * max diag(J J^T)``:
    the damped minimum-norm solve of every Newton step on the closures (see
    :meth:`Kinematics._lm_matrix`)."""
    jjt = jac @ jac.T
    scale = 0.0
    for i in range(jjt.shape[0]):
        scale = max(scale, jjt[i, i])
    mu = mu_residual + floor * max(scale, 1e-300)
    for i in range(jjt.shape[0]):
        jjt[i, i] += mu
    return jac.T @ np.linalg.solve(jjt, rhs)


def _null_space(a: np.ndarray, rtol: float) -> np.ndarray:
    """Orthonormal basis of the null space of ``a`` (singular values <= rtol * largest)."""
    _, s, vt = np.linalg.svd(a)
    smax = s[0] if s.size else 0.0
    rank = int(np.sum(s > rtol * max(smax, 1e-300)))
    return vt[rank:].T


def _min_norm_solve(a: np.ndarray, b: np.ndarray, rtol: float):
    """Minimum-norm least-squares solution of ``a x = b`` and the residual ``|a x - b|``."""
    x = np.linalg.lstsq(a, b, rcond=rtol)[0]
    return x, float(np.max(np.abs(a @ x - b))) if b.size else 0.0


class Kinematics:
    """Kinematics methods of :class:`~hexarot.core.mechanism.Mechanism` (a mixin)."""

    #: closure residual (inf-norm, m / rad) at which a configuration counts as assembled
    closure_tolerance: float = 1e-12
    #: Newton-LM iterations allowed before ClosureError
    max_iterations: int = 50
    #: relative singular-value threshold of the rank decisions (mobility, idle motions)
    rank_rtol: float = 1e-9
    #: LM damping floor, relative to the largest eigenvalue of J J^T: bounds the step's
    #: amplification of the residual's component along redundant rows (see _lm_matrix)
    damping_floor: float = 1e-10
    #: distance (inf-norm of the joint difference, rad or m) within which assemble reuses the
    #: step matrix of an earlier assembly (see assemble)
    warm_radius: float = 0.01
    #: iterations of the far-start solver (see _far_newton) before ClosureError
    far_iterations: int = 500
    #: restarts of the far-start solver from a local minimum (or a stationary start, such as
    #: a linkage stretched straight), from the start moved by a seeded random step of these
    #: sizes (rad or m, on each joint solved for)
    far_restarts: tuple[float, ...] = (0.05, 0.2, 0.5, 1.0)
    _assemble_cache: tuple | None = None
    #: ``(iterations, residual)`` of the last far-start solve (None if none was needed)
    last_far_solve: tuple[int, float] | None = None


    # ---- vectors --------------------------------------------------------------------------
    def _q(self, q, name: str = "q") -> np.ndarray:
        return self._vec(q, self.model.nq, name)

    def _v(self, v, name: str = "v") -> np.ndarray:
        return self._vec(v, self.model.nv, name)

    @staticmethod
    def _vec(x, n: int, name: str) -> np.ndarray:
        a = x if type(x) is np.ndarray and x.dtype == np.float64 else np.asarray(x, float)
        if a.shape != (n,):
            raise InvalidInputError(f"{name} must have {n} entries, got shape {a.shape}")
        # (a hot path: one dot product shows a NaN or inf, or an overflow, anywhere)
        if not math.isfinite(a @ a) and not np.isfinite(a).all():
            raise InvalidInputError(f"{name} contains non-finite values")
        return a

    def motor_positions(self, q) -> np.ndarray:
        """The actuated joints' values (rad or m) in ``q``, in motor order."""
        q = self._q(q)
        return self._motors_of(q)

    def _motors_of(self, q: np.ndarray) -> np.ndarray:
        out = q[self._act_q]
        if self._has_continuous:  # (cos, sin) joints: the angle
            c = self._act_continuous
            out[c] = np.arctan2(q[self._act_q[c] + 1], q[self._act_q[c]])
        return out

    def _set_motors(self, q: np.ndarray, motors: np.ndarray) -> None:
        if self._has_continuous:
            c = self._act_continuous
            q[self._act_q[~c]] = motors[~c]
            q[self._act_q[c]] = np.cos(motors[c])
            q[self._act_q[c] + 1] = np.sin(motors[c])
        else:
            q[self._act_q] = motors

    def _motors(self, motors) -> np.ndarray:
        return self._vec(motors, self.n_actuators, "motors")

    # ---- closures -------------------------------------------------------------------------
    def _closure_residual(self, q: np.ndarray) -> np.ndarray:
        model, data = self.model, self.data
        pin.forwardKinematics(model, data, q)
        if self._point_frames is not None:  # only point closures: one array of the origins
            ufp = pin.updateFramePlacement
            p = np.array([ufp(model, data, f).translation for f in self._point_frames])
            n = len(self._closure_specs)
            return (p[:n] - p[n:]).ravel()
        out = self._res_buf
        for kind, fa, fb, rows in self._closure_specs:
            ma = pin.updateFramePlacement(model, data, fa)
            mb = pin.updateFramePlacement(model, data, fb)
            if kind == 3:
                out[rows] = ma.translation - mb.translation
            else:
                out[rows] = pin.log6(mb.actInv(ma)).vector
        return out.copy()

    def _closure_gaps(self, r: np.ndarray) -> np.ndarray:
        """Per closure, the 2-norm of its rows of the residual ``r``: for a point closure the
        distance between its two points (m); for a frame_6d closure that of its log (m and
        rad together)."""
        if self._point_frames is not None:
            return np.sqrt((r.reshape(-1, 3) ** 2).sum(axis=1))
        return np.array([math.sqrt(float(r[rows] @ r[rows]))
                         for *_, rows in self._closure_specs])

    def _largest_gap(self, q: np.ndarray) -> float:
        """The largest gap of a closure at ``q`` (m; :meth:`_closure_gaps`), 0 without one."""
        return float(self._closure_gaps(self._closure_residual(q)).max(initial=0.0))

    def closure_residual(self, q) -> np.ndarray:
        """Stacked closure residual (``n_closure_rows``): 3 rows per point_3d (``p_a - p_b``,
        m, world axes), 6 per frame_6d (``log6(oMb^-1 oMa)``, m and rad, frame_a axes)."""
        return self._closure_residual(self._q(q))

    def _closure_jacobian(self, q: np.ndarray, computed: bool = False) -> np.ndarray:
        model, data = self.model, self.data
        if not computed:
            pin.computeJointJacobians(model, data, q)
        jac = np.empty((self.n_closure_rows, model.nv))
        for kind, fa, fb, rows in self._closure_specs:
            if kind == 3:
                ja = pin.getFrameJacobian(model, data, fa, _LWA)
                jb = pin.getFrameJacobian(model, data, fb, _LWA)
                jac[rows] = ja[:3] - jb[:3]
            else:
                ma = pin.updateFramePlacement(model, data, fa)
                mb = pin.updateFramePlacement(model, data, fb)
                bma = mb.actInv(ma)
                ja = pin.getFrameJacobian(model, data, fa, _LOCAL)
                jb = pin.getFrameJacobian(model, data, fb, _LOCAL)
                jac[rows] = pin.Jlog6(bma) @ (ja - bma.inverse().action @ jb)
        return jac

    def closure_jacobian(self, q) -> np.ndarray:
        """``d residual / dv`` (``n_closure_rows x nv``), consistent with closure_residual."""
        return self._closure_jacobian(self._q(q))

    def closure_bias(self, q, v) -> np.ndarray:
        """``J_dot v`` (``n_closure_rows``): the residual's acceleration at zero ``a``."""
        q, v = self._q(q), self._v(v)
        model, data = self.model, self.data
        pin.forwardKinematics(model, data, q, v, np.zeros(model.nv))
        out = np.empty(self.n_closure_rows)
        for kind, fa, fb, rows in self._closure_specs:
            if kind == 3:
                aa = pin.getFrameClassicalAcceleration(model, data, fa, _LWA).linear
                ab = pin.getFrameClassicalAcceleration(model, data, fb, _LWA).linear
                out[rows] = aa - ab
                continue
            ma = pin.updateFramePlacement(model, data, fa)
            mb = pin.updateFramePlacement(model, data, fb)
            bma = mb.actInv(ma)
            amb = bma.inverse()
            va = pin.getFrameVelocity(model, data, fa, _LOCAL)
            vb = pin.getFrameVelocity(model, data, fb, _LOCAL)
            acc_a = pin.getFrameAcceleration(model, data, fa, _LOCAL).vector
            acc_b = pin.getFrameAcceleration(model, data, fb, _LOCAL)
            delta = va.vector - amb.act(vb).vector
            xi = vb - bma.act(va)  # velocity of b relative to a, in b's axes
            ddelta = acc_a - amb.act(acc_b + xi.cross(vb)).vector
            # d/dt Jlog6(bMa(t)) along bMa(t) = bMa exp(t delta): central difference (its
            # term vanishes at closure, where ad(delta) delta = 0; elsewhere ~1e-10 accurate)
            h = 1e-6
            jp = pin.Jlog6(bma * pin.exp6(h * delta))
            jm = pin.Jlog6(bma * pin.exp6(-h * delta))
            out[rows] = pin.Jlog6(bma) @ ddelta + ((jp - jm) / (2 * h)) @ delta
        return out

    # ---- task ------------------------------------------------------------------------------
    def _need_task(self, what: str) -> None:
        if self.task_frame_id is None:
            self.check_task(what)  # (raises: there is no task)

    def _task_placement(self, q: np.ndarray) -> pin.SE3:
        self._need_task("the task coordinates")
        pin.forwardKinematics(self.model, self.data, q)
        return pin.updateFramePlacement(self.model, self.data, self.task_frame_id)

    def task_coordinates(self, q) -> np.ndarray:
        """The task coordinates (see the module docstring) at ``q``; several task frames'
        one after the other."""
        self._need_task("the task coordinates")
        q = self._q(q)
        if self._task_q is not None:
            return self._task_q_of(q)
        return self._frame_task_coordinates(q)

    def _task_q_of(self, q: np.ndarray) -> np.ndarray:
        """The task read off the task's ``joints`` (a new array)."""
        return q[self._task_q]

    def _frame_task_coordinates(self, q: np.ndarray) -> np.ndarray:
        """The task coordinates from the task frames' placements."""
        announce_compilation(kernels=(euler_from_rotation,))  # (the kernels called here)
        pin.forwardKinematics(self.model, self.data, q)
        out = []
        for f, coords in self._task_parts:
            m = pin.updateFramePlacement(self.model, self.data, f)
            out.append(m.translation.copy() if coords == "position" else
                       np.concatenate([m.translation, euler_from_rotation(m.rotation)]))
        return out[0] if len(out) == 1 else np.concatenate(out)

    def task_placement(self, q) -> pin.SE3:
        """The (first) task frame's placement in the world at ``q``."""
        return self._task_placement(self._q(q)).copy()

    def _task_jacobian(self, q: np.ndarray, computed: bool = False) -> np.ndarray:
        self._need_task("the task Jacobian")
        if self._task_rows is not None:
            return self._task_rows.copy()
        return self._frame_task_jacobian(q, computed)

    def _frame_task_jacobian(self, q: np.ndarray, computed: bool = False) -> np.ndarray:
        """The task Jacobian from the task frames' Jacobians."""
        announce_compilation(kernels=(euler_from_rotation, euler_rate_inverse))
        model, data = self.model, self.data
        if not computed:
            pin.computeJointJacobians(model, data, q)
        rows = []
        for f, coords in self._task_parts:
            j = pin.getFrameJacobian(model, data, f, _LWA)
            if coords == "position":
                rows.append(j[:3])
                continue
            m = pin.updateFramePlacement(model, data, f)
            ang = euler_from_rotation(m.rotation)
            ei = euler_rate_inverse(ang[0], ang[1])
            rows.append(np.vstack([j[:3], ei @ j[3:]]))
        return rows[0] if len(rows) == 1 else np.vstack(rows)

    def task_jacobian(self, q) -> np.ndarray:
        """``d task / dv`` (``n_task x nv``): task-coordinate rates from v."""
        return self._task_jacobian(self._q(q))

    def task_bias(self, q, v) -> np.ndarray:
        """``J_task_dot v``: the task coordinates' acceleration at zero ``a``."""
        self._need_task("the task bias")
        q, v = self._q(q), self._v(v)
        if self._task_rows is not None:  # (a selection of v: it has no bias)
            return np.zeros(len(self._task_v))
        announce_compilation(kernels=(_euler_motion,))
        model, data = self.model, self.data
        pin.forwardKinematics(model, data, q, v, np.zeros(model.nv))
        out = []
        for f, coords in self._task_parts:
            lin = pin.getFrameClassicalAcceleration(model, data, f, _LWA).linear
            if coords == "position":
                out.append(lin.copy())
                continue
            m = pin.updateFramePlacement(model, data, f)
            omega = pin.getFrameVelocity(model, data, f, _LWA).angular
            domega = pin.getFrameAcceleration(model, data, f, _LWA).angular
            out.append(np.concatenate([lin, _euler_motion(m.rotation, omega, domega)[3]]))
        return out[0] if len(out) == 1 else np.concatenate(out)

    # ---- assembly --------------------------------------------------------------------------
    def _lm_matrix(self, jac: np.ndarray, r_norm: float, boost: float = 1.0) -> np.ndarray:
        """``P = J^T (J J^T + mu I)^-1``: the damped minimum-norm step is ``-P r``.

        ``mu = boost |r|^2 + floor`` (Levenberg-Marquardt with residual damping: quadratic
        convergence, and no blow-up on redundant rows or at idle spins, whose columns the
        minimum-norm step leaves alone; ``boost`` grows when a step fails)."""
        return self._lm_solve(jac, np.eye(jac.shape[0]), r_norm, boost)

    def _lm_solve(self, jac: np.ndarray, rhs: np.ndarray, r_norm: float,
                  boost: float = 1.0) -> np.ndarray:
        """``P rhs`` with ``P`` of :meth:`_lm_matrix`, without forming ``P`` (compiled)."""
        if not jac.shape[0]:
            return np.zeros((jac.shape[1], *rhs.shape[1:]))
        announce_compilation(kernels=(damped_min_norm,))  # (before its first call only)
        return damped_min_norm(np.ascontiguousarray(jac), np.ascontiguousarray(rhs),
                               boost * r_norm * r_norm, self.damping_floor)

    def _newton(self, q: np.ndarray, residual, jacobian, cols, what: str, p0=None):
        """Damped Newton (LM) on ``residual(q) = 0`` over the velocity columns ``cols``.

        A step is accepted when it lowers the residual's 2-norm (the LM step is a descent
        direction of it); convergence is the inf-norm under ``closure_tolerance``. The step
        matrix P is reused while the residual contracts by 10x per step (chord steps; ``p0``,
        a P from a nearby configuration, starts that way). Returns ``(q, residual inf-norm,
        the last P computed or None)``."""
        dv = np.zeros(self.model.nv)
        r = residual(q)
        if not r.size:
            return q, 0.0, None
        norm, n2 = float(np.abs(r).max()), float(r @ r)
        p, fresh = p0, None
        last = np.inf
        best = norm
        for _ in range(self.max_iterations):
            if norm <= self.closure_tolerance:
                return q, norm, fresh
            if p is None or n2 > 0.01 * last:
                p = fresh = self._lm_matrix(jacobian(q)[:, cols], math.sqrt(n2))
            dv[cols] = -(p @ r)
            q_new = pin.integrate(self.model, q, dv)
            r_new = residual(q_new)
            m2 = float(r_new @ r_new)
            if not m2 < n2:  # (also NaN) no progress: a fresh P, then more damping
                jac = jacobian(q)[:, cols]
                for boost in (1.0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6):
                    if boost > 1.0 or p is not fresh:
                        p = self._lm_matrix(jac, math.sqrt(n2), boost)
                    dv[cols] = -(p @ r)
                    q_new = pin.integrate(self.model, q, dv)
                    r_new = residual(q_new)
                    m2 = float(r_new @ r_new)
                    if m2 < n2:
                        break
                fresh = p
                if not m2 < n2:
                    break
            last, n2, q, r = n2, m2, q_new, r_new
            norm = float(np.abs(r).max())
            best = min(best, norm)
        if norm <= self.closure_tolerance:
            return q, norm, fresh
        raise ClosureError(
            f"{what}: the loops could not be closed; residual reached {best:.3g} "
            f"(tolerance {self.closure_tolerance:g}); try another guess", residual=best)

    def _far_solve(self, q: np.ndarray, cols, what: str) -> np.ndarray:
        """:meth:`_far_newton` from ``q``, then from ``q`` moved by seeded random steps of
        the :attr:`far_restarts` sizes (the same steps every call: reproducible) while it
        stops at a local minimum; the lowest residual's ClosureError if none closes."""
        rng = np.random.default_rng(0)
        errors = []
        for size in (0.0, *self.far_restarts):
            start = q
            if size:
                dv = np.zeros(self.model.nv)
                dv[cols] = rng.uniform(-size, size, len(cols))
                start = pin.integrate(self.model, q, dv)
            try:
                return self._far_newton(start, cols, what)
            except ClosureError as exc:
                errors.append(exc)
        raise min(errors, key=lambda e: e.residual if e.residual is not None else math.inf)

    def _far_newton(self, q: np.ndarray, cols, what: str) -> np.ndarray:
        """Levenberg-Marquardt with adaptive damping (Nielsen's update, from the gain ratio
        of the actual to the predicted decrease of ``|r|^2 / 2``) on the closure residual
        over the velocity columns ``cols``: the solver for a start far from any assembly
        (closure frames up to radians apart), where the residual damping of :meth:`_newton`
        (``mu ~ |r|^2``) takes short steps for tens of iterations. Minimum-norm steps
        ``-J^T (J J^T + lam I)^-1 r``, so that redundant rows and idle motions stay harmless;
        ``lam`` starts at 1e-3 of the largest eigenvalue of ``J J^T`` and never falls below
        :attr:`damping_floor` of it. Records ``(iterations, residual)`` in
        :attr:`last_far_solve`; raises ClosureError naming the residual reached."""
        model, dv = self.model, np.zeros(self.model.nv)
        r = self._closure_residual(q)
        n2, lam, nu, best = float(r @ r), None, 2.0, float(np.abs(r).max())
        for it in range(1, self.far_iterations + 1):
            jac = self._closure_jacobian(q)[:, cols]
            jjt = jac @ jac.T
            scale = max(float(np.max(np.diag(jjt))), 1e-300)
            lam = 1e-3 * scale if lam is None else max(lam, self.damping_floor * scale)
            while True:
                y = np.linalg.solve(jjt + lam * np.eye(len(r)), r)
                dv[cols] = -(jac.T @ y)
                q_new = pin.integrate(model, q, dv)
                r_new = self._closure_residual(q_new)
                m2 = float(r_new @ r_new)
                lin = r + jac @ dv[cols]
                predicted = n2 - float(lin @ lin)
                rho = (n2 - m2) / predicted if predicted > 0 else -1.0
                if math.isfinite(m2) and rho > 0:  # accept, and trust the model more
                    lam *= max(1.0 / 3.0, 1.0 - (2.0 * rho - 1.0) ** 3)
                    nu = 2.0
                    break
                lam, nu = lam * nu, nu * 2.0
                if lam > 1e16 * scale:  # no descent left: a local minimum of |r|
                    self.last_far_solve = (it, best)
                    raise ClosureError(
                        f"{what}: the loops could not be closed from this start; residual "
                        f"reached {best:.3g} (a local minimum of the closure residual after "
                        f"{it} iterations); try another guess", residual=best)
            q, r, n2 = q_new, r_new, m2
            best = min(best, float(np.abs(r).max()))
            if best <= self.closure_tolerance:
                self.last_far_solve = (it, best)
                return q
        self.last_far_solve = (self.far_iterations, best)
        raise ClosureError(
            f"{what}: the loops could not be closed; residual reached {best:.3g} after "
            f"{self.far_iterations} iterations (tolerance {self.closure_tolerance:g}); try "
            "another guess", residual=best)

    def _guess(self, guess) -> np.ndarray:
        if guess is None:
            return self.q_reference.copy()
        q = self._q(guess, "guess").copy()
        # (unit quaternions, if the tree has any)
        return pin.normalize(self.model, q) if self.model.nq != self.model.nv else q

    def assemble(self, motors, guess=None) -> np.ndarray:
        """A configuration ``q`` closing every loop with the actuated joints at ``motors``.

        Damped Newton (Levenberg-Marquardt) over the other joints from ``guess`` (default:
        the assembled reference configuration), minimum-norm steps; from a start far from
        any assembly, where that gives up, Levenberg-Marquardt with adaptive damping from the
        same start (:meth:`_far_newton`: its iterations and residual in
        :attr:`last_far_solve`). Raises ClosureError with the residual reached when neither
        closes the loops.
        """
        motors = self._motors(motors)
        q = self._guess(guess)
        # warm start: the step matrix P and the motor columns J_m of the closure Jacobian of
        # an earlier assembly, if it was computed within warm_radius of the guess. The
        # passive joints are first moved by the first-order prediction -P J_m (change of the
        # motors), and a tracking loop then closes with residual evaluations only.
        cache = self._assemble_cache
        p0 = None
        if cache is not None and cache[0].shape == q.shape:
            if float(np.abs(pin.difference(self.model, cache[0], q)).max()) < self.warm_radius:
                p0 = cache[1]
                dm = motors - self._motors_of(q)
                self._set_motors(q, motors)
                dv = np.zeros(self.model.nv)
                dv[self._passive_v] = -(p0 @ (cache[2] @ dm))
                q = pin.integrate(self.model, q, dv)
        self._set_motors(q, motors)
        q_start = q.copy()
        last = []

        def jacobian(q):
            last.append(self._closure_jacobian(q))
            return last[-1]

        try:
            q, _, fresh = self._newton(q, self._closure_residual, jacobian, self._passive_v,
                                       "assemble", p0)
        except ClosureError as near:
            # a start far from any assembly: adaptive-damping LM from the same start
            try:
                return self._far_solve(q_start, self._passive_v, "assemble")
            except ClosureError as far:
                worse = (near.residual or math.inf) <= (far.residual or math.inf)
                raise (near if worse else far) from None
        if fresh is not None and last:
            self._assemble_cache = (q.copy(), fresh, last[-1][:, self._act_v])
        return q

    def forward_kinematics(self, motors, guess=None, return_configuration: bool = False,
                           limits: str = "raise"):
        """Task coordinates at ``motors`` (and, with ``return_configuration``, the assembled
        q) in the assembly mode of ``guess``: see :meth:`forward_kinematics_result`."""
        res = self.forward_kinematics_result(motors, guess, limits=limits)
        x, q = res.task.copy(), res.configuration.copy()
        return (x, q) if return_configuration else x

    def forward_kinematics_result(self, motors, guess=None, max_motor_step: float = 0.1,
                                  min_motor_step: float = 1e-6,
                                  limits: str = "raise") -> ForwardKinematics:
        """The assembly at ``motors`` reached from ``guess`` by continuation along the motor
        path, in ``guess``'s assembly mode (see :mod:`hexarot.core.continuation`).

        ``guess`` (default: the assembled reference) is a configuration (``nq`` entries),
        closed at its own motors first, or a task pose (coordinates, a 4x4 matrix or a
        ``pin.SE3``), solved by inverse kinematics from the reference. A configuration that
        does not close at its own motors is only a starting point: it is then assembled at
        ``motors`` directly (no path to follow; the mode is the one found).

        ``limits``: a motor outside its URDF limits (a servo reading of 3 rad on a +-80 deg
        servo) raises InvalidInputError naming it ("raise", the default), warns ("warn"), or
        is solved anyway ("ignore").

        Raises:
            AssemblyModeError: the path from the guess meets a parallel singularity: the
                motors have no assembly in the guess's mode along it.
            ClosureError: the loops do not close along the path.
        """
        motors = self._motors(motors)
        self._check_motor_limits(motors, limits)
        start, direct = self._fk_start(guess, motors)
        if direct:
            return follow_motor_path(self, start, self._motors_of(start), max_motor_step,
                                     min_motor_step)
        return follow_motor_path(self, start, motors.copy(), max_motor_step, min_motor_step)

    @property
    def motor_units(self) -> tuple[str, ...]:
        """Each motor's unit: "m" for a prismatic joint, else "rad"."""
        # (Pinocchio's prismatic joints: JointModelPX/PY/PZ, JointModelPrismaticUnaligned)
        kinds = (self.model.joints[self.model.getJointId(n)].shortname()
                 for n in self.actuated_joints)
        return tuple("m" if k.startswith("JointModelP") else "rad" for k in kinds)

    def motor_limit_excess(self, motors) -> np.ndarray:
        """How far (rad or m) each motor is beyond its URDF limits: 0 within them, and for a
        continuous or unbounded motor."""
        motors = self._motors(motors)
        lo = self.model.lowerPositionLimit[self._act_q]
        hi = self.model.upperPositionLimit[self._act_q]
        bounded = ~self._act_continuous & (lo < hi)
        return np.where(bounded, np.maximum(0.0, np.maximum(lo - motors, motors - hi)), 0.0)

    def _check_motor_limits(self, motors: np.ndarray, mode: str) -> None:
        if mode not in ("raise", "warn", "ignore"):
            raise InvalidInputError(f"limits must be 'raise', 'warn' or 'ignore', got {mode!r}")
        if mode == "ignore":
            return
        out = np.flatnonzero(self.motor_limit_excess(motors) > 0)
        if not out.size:
            return
        lo = self.model.lowerPositionLimit[self._act_q]
        hi = self.model.upperPositionLimit[self._act_q]
        units = self.motor_units
        msg = "; ".join(f"{self.actuated_joints[k]} = {motors[k]:.4g} {units[k]} outside "
                        f"[{lo[k]:.4g}, {hi[k]:.4g}]" for k in out)
        msg = (f"forward kinematics: motors beyond their limits: {msg} (limits='warn' or "
               "'ignore' to solve anyway)")
        if mode == "raise":
            raise InvalidInputError(msg)
        import warnings

        warnings.warn(msg, stacklevel=3)

    def assembly_mode(self, q) -> int:
        """The assembly mode (+1 or -1; 0 where none is defined) of the assembled ``q``: the
        sign of the determinant :mod:`hexarot.core.continuation` describes. ClosureError when
        ``q`` does not close the loops (to ``manifold_tolerance``): a mode is a property of
        an assembly."""
        q = self._q(q)
        res = float(np.abs(self._closure_residual(q)).max()) if self.n_closure_rows else 0.0
        if res > self.manifold_tolerance:
            raise ClosureError(f"assembly_mode: q does not close the loops (residual {res:.3g}, "
                               f"tolerance {self.manifold_tolerance:g}); assemble it first",
                               residual=res)
        return int(np.sign(mode_determinant(self, q, mode_source(self))))

    def _fk_start(self, guess, motors) -> tuple[np.ndarray, bool]:
        """An assembled start for FK, and whether it was assembled at ``motors`` directly."""
        if guess is None:
            return self.q_reference.copy(), False
        kinds = (f"a configuration ({self.model.nq} entries), task coordinates "
                 f"({self.task.size}), a 4x4 matrix or a pin.SE3")
        if not isinstance(guess, pin.SE3):
            try:
                shape = np.shape(np.asarray(guess, dtype=float))
            except (TypeError, ValueError):
                raise InvalidInputError(f"guess must be {kinds}; got {guess!r}") from None
            if shape not in ((self.model.nq,), (self.task.size,), (4, 4)):
                raise InvalidInputError(f"guess must be {kinds}; got shape {shape}")
            if shape == (self.model.nq,):
                q = self._guess(guess)
                try:
                    return self.assemble(self._motors_of(q), q), False
                except ClosureError:
                    return self.assemble(motors, q), True
        try:  # a task pose: its configuration by IK from the reference
            return self.inverse_kinematics(guess, return_configuration=True)[1], False
        except ClosureError as exc:
            raise ClosureError(
                f"forward_kinematics: the task guess cannot be reached by inverse kinematics "
                f"from the reference ({exc}); give the guess as a configuration "
                f"({self.model.nq} entries) instead", residual=exc.residual) from exc

    def _task_target(self, task) -> pin.SE3 | np.ndarray:
        if isinstance(task, pin.SE3):
            m = task
        else:
            a = np.asarray(task, dtype=float)
            if a.shape == (4, 4):
                if not np.isfinite(a).all():
                    raise InvalidInputError("task contains non-finite values")
                r = a[:3, :3]
                if np.abs(r.T @ r - np.eye(3)).max() > 1e-9 or np.linalg.det(r) < 0:
                    raise InvalidInputError("task matrix: its 3x3 block is not a rotation")
                m = pin.SE3(r, a[:3, 3])
            else:
                x = self._vec(a, self.task.size, f"task ({self.task.coordinates} coordinates)")
                if self.task.coordinates == "position":
                    return x.copy()
                m = pin.SE3(rotation_from_euler(x[3:]), x[:3])
        if self.task.coordinates == "position":
            return m.translation.copy()
        return m

    def _task_targets(self, task) -> list:
        """Per task frame, its target: a pin.SE3 (pose) or a position (3,)."""
        if len(self._task_parts) == 1:
            return [self._task_target(task)]
        x = self._vec(task, self.task.size, f"task ({' '.join(self.task.names)})")
        out, k = [], 0
        for _, coords in self._task_parts:
            n = 3 if coords == "position" else 6
            part = x[k:k + n]
            k += n
            out.append(part.copy() if n == 3 else
                       pin.SE3(rotation_from_euler(part[3:]), part[:3]))
        return out

    def inverse_kinematics(self, task, guess=None, return_configuration: bool = False):
        """Motor values that put the task frame at ``task`` (coordinates, a 4x4 matrix or a
        ``pin.SE3``; for a "position" task only the translation counts; several task frames:
        their coordinates one after the other).

        Damped Newton over all joints on the closure equations plus the task error
        (``p - p*`` and, for "pose", ``log3(R*^T R)``), minimum-norm steps from ``guess``.
        """
        self.check_task("inverse kinematics")
        targets = self._task_targets(task)
        q = self._guess(guess)
        model, data = self.model, self.data
        parts = [(f, isinstance(tg, pin.SE3), tg.translation if isinstance(tg, pin.SE3)
                  else tg, tg.rotation.T if isinstance(tg, pin.SE3) else None)
                 for (f, _), tg in zip(self._task_parts, targets, strict=True)]

        def residual(q):
            out = [self._closure_residual(q)]  # (FK done by the closure residual)
            for f, pose, p_star, r_star_t in parts:
                m = pin.updateFramePlacement(model, data, f)
                out.append(m.translation - p_star)
                if pose:
                    out.append(pin.log3(r_star_t @ m.rotation))
            return np.concatenate(out)

        def jacobian(q):
            pin.computeJointJacobians(model, data, q)
            rows = [self._closure_jacobian(q, computed=True)]
            for f, pose, _, r_star_t in parts:
                j = pin.getFrameJacobian(model, data, f, _LWA)
                rows.append(j[:3])
                if pose:
                    m = pin.updateFramePlacement(model, data, f)
                    rows.append(pin.Jlog3(r_star_t @ m.rotation) @ m.rotation.T @ j[3:])
            return np.vstack(rows)

        q, _, _ = self._newton(q, residual, jacobian, slice(None), "inverse_kinematics")
        motors = self._motors_of(q)
        return (motors, q) if return_configuration else motors

    # ---- projections ----------------------------------------------------------------------
    def _selection(self) -> np.ndarray:
        s = np.zeros((self.n_actuators, self.model.nv))
        s[np.arange(self.n_actuators), self._act_v] = 1.0
        return s

    def _project(self, a: np.ndarray, b: np.ndarray, what: str) -> np.ndarray:
        x, res = _min_norm_solve(a, b, self.rank_rtol)
        scale = max(1.0, float(np.max(np.abs(b)))) if b.size else 1.0
        if res > 1e-8 * scale:
            raise SingularConfigurationError(
                f"{what}: the closure equations cannot be met (residual {res:.3g}); the "
                "configuration is singular or off the closure manifold", measure=res)
        return x

    def velocity_from_motors(self, q, motor_rates) -> np.ndarray:
        """The minimum-norm v with ``J v = 0`` and the motors' rates ``motor_rates``."""
        q = self._q(q)
        rates = self._vec(motor_rates, self.n_actuators, "motor_rates")
        a = np.vstack([self._closure_jacobian(q), self._selection()])
        return self._project(a, np.concatenate([np.zeros(self.n_closure_rows), rates]),
                             "velocity_from_motors")

    def velocity_from_task(self, q, task_rates) -> np.ndarray:
        """The minimum-norm v with ``J v = 0`` and the task coordinates' rates."""
        self.check_task("velocity_from_task")
        q = self._q(q)
        rates = self._vec(task_rates, self.task.size, "task_rates")
        pin.computeJointJacobians(self.model, self.data, q)
        a = np.vstack([self._closure_jacobian(q, True), self._task_jacobian(q, True)])
        return self._project(a, np.concatenate([np.zeros(self.n_closure_rows), rates]),
                             "velocity_from_task")

    def acceleration_from_motors(self, q, v, motor_acc) -> np.ndarray:
        """The minimum-norm a with ``J a + J_dot v = 0`` and the motors' accelerations."""
        q, v = self._q(q), self._v(v)
        acc = self._vec(motor_acc, self.n_actuators, "motor_acc")
        a = np.vstack([self._closure_jacobian(q), self._selection()])
        return self._project(a, np.concatenate([-self.closure_bias(q, v), acc]),
                             "acceleration_from_motors")

    def acceleration_from_task(self, q, v, task_acc) -> np.ndarray:
        """The minimum-norm a with ``J a + J_dot v = 0`` and the task coordinates'
        accelerations ``task_acc``."""
        self.check_task("acceleration_from_task")
        q, v = self._q(q), self._v(v)
        acc = self._vec(task_acc, self.task.size, "task_acc")
        pin.computeJointJacobians(self.model, self.data, q)
        a = np.vstack([self._closure_jacobian(q, True), self._task_jacobian(q, True)])
        b = np.concatenate([-self.closure_bias(q, v), acc - self.task_bias(q, v)])
        return self._project(a, b, "acceleration_from_task")

    def actuator_task_jacobian(self, q) -> np.ndarray:
        """``n_task x n_actuators``: task-coordinate rates from motor rates at ``q``."""
        self.check_task("actuator_task_jacobian")
        q = self._q(q)
        pin.computeJointJacobians(self.model, self.data, q)
        jc = self._closure_jacobian(q, True)
        jt = self._task_jacobian(q, True)
        a = np.vstack([jc, self._selection()])
        rhs = np.zeros((self.n_closure_rows + self.n_actuators, self.n_actuators))
        rhs[self.n_closure_rows:] = np.eye(self.n_actuators)
        t = np.linalg.lstsq(a, rhs, rcond=self.rank_rtol)[0]
        res = float(np.max(np.abs(a @ t - rhs)))
        if res > 1e-8:
            raise SingularConfigurationError(
                f"actuator_task_jacobian: the motors' rates cannot all be met on the closure "
                f"manifold (residual {res:.3g}): a serial singularity or an assembly error",
                measure=res)
        return jt @ t

    # ---- singularity -----------------------------------------------------------------------
    def singularity(self, q) -> SingularityMeasures:
        """Serial and parallel singularity measures at ``q`` (see SingularityMeasures;
        without a task, the motions the motors leave free count as idle)."""
        q = self._q(q)
        pin.computeJointJacobians(self.model, self.data, q)
        jc = self._closure_jacobian(q, True)
        jt = (np.zeros((0, self.model.nv)) if self.task is None
              else self._task_jacobian(q, True))
        s = self._selection()
        idle = _null_space(np.vstack([jc, s, jt]), self.rank_rtol)
        # an orthonormal basis of the complement of the idle motions
        comp = _null_space(idle.T, self.rank_rtol) if idle.size else np.eye(self.model.nv)

        def measure(a):
            sv = np.linalg.svd(a @ comp, compute_uv=False)
            k = comp.shape[1]
            sig = sv[k - 1] if sv.size >= k else 0.0
            return float(sig), float(sv[0] / sig) if sig > 0 else np.inf

        ss, sc = measure(np.vstack([jc, jt]))
        ps, pc = measure(np.vstack([jc, s]))
        return SingularityMeasures(ss, sc, ps, pc, int(idle.shape[1]))
