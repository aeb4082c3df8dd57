"""Closed-loop kinematics on the Pinocchio tree (paper section III.A, eqs. 1-7).

All vectors here are in the paper's order (eq. 1): ``q = [pose(6), alpha(6), beta(6),
gamma(6)]``. The closure residual ``F(q)`` stacks, leg by leg, the world-frame vector from the
platform-side to the leg-side centre of each spherical joint (m), so ``F = 0`` on the
constraint manifold and ``J = dF/dq`` (18 x 24, eq. 3). Since every joint has one degree of
freedom, ``q_dot`` and Pinocchio's ``v`` coincide and ``J`` is the difference of the two
frames' linear Jacobians (world-aligned).
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from .core.continuation import follow_motor_path
from .errors import (
    AssemblyModeError,
    ClosureError,
    InvalidInputError,
    NearSingularityWarning,
    SingularConfigurationError,
)
from .geometry import NOMINAL_POSE, read_only
from .leg_kinematics import (
    check_euler,
    check_poses,
    jx_determinant,
    motor_jacobians,
    motor_jacobians_at,
    platform_conditioning,
    raise_if_unreachable,
    reach_ratios,
    solve_legs,
    twist_to_pose_rate,
)
from .model import ClosedLoopModel, _check_vector

__all__ = [
    "Kinematics",
    "SingularityReport",
    "ForwardKinematicsResult",
    "AssemblyModeError",
    "POSE",
    "MOTORS",
    "PASSIVE",
]

POSE = slice(0, 6)
MOTORS = slice(6, 12)
PASSIVE = slice(12, 24)
_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
#: Columns of q that FK solves for: the pose and the passive joints (motors held).
_FK_UNKNOWNS = np.r_[0:6, 12:24]


@dataclass(frozen=True)
class SingularityReport:
    """Distance of a pose to the singularities of the mechanism.

    Attributes:
        reach_ratio: ``(6,)`` per leg, 1 at the leg's serial singularity (see leg_kinematics).
        universal_cos: ``(6,)`` ``cos(gamma)`` per leg, 0 where the universal joint locks.
        condition: condition number of motor rates -> platform twist, angular rows scaled by
            ``length_scale`` (inf at a parallel singularity).
        det_jx: determinant of ``J_x`` (its sign flips across a parallel singularity).
    """

    reach_ratio: np.ndarray
    universal_cos: np.ndarray
    condition: float
    det_jx: float


def _mode_name(mode: int) -> str:
    return {1: "+1 (det J_x > 0)", -1: "-1 (det J_x < 0)"}.get(mode, "0 (det J_x = 0)")


@dataclass(frozen=True)
class ForwardKinematicsResult:
    """What :meth:`Kinematics.forward_kinematics_result` found (arrays read-only).

    Attributes:
        pose: ``(6,)`` ``[X, Y, Z, theta, phi, psi]``, m and rad.
        configuration: ``(24,)`` all coordinates, paper order, the motors as given.
        assembly_mode: sign of ``det J_x`` at the result, +1 or -1: always the start's
            (the guess's, or :attr:`Kinematics.nominal_mode` without a guess).
        det_jx: ``det J_x`` at the result (how far from a parallel singularity, unscaled).
        residual: inf-norm of the closure residual ``F(q)``, m.
        iterations: Newton iterations over all continuation steps.
        steps: continuation steps taken along the motor path.
    """

    pose: np.ndarray
    configuration: np.ndarray
    assembly_mode: int
    det_jx: float
    residual: float
    iterations: int
    steps: int


class Kinematics:
    """Closed-loop kinematics of one :class:`~hexarot.model.ClosedLoopModel`.

    Holds its own ``pinocchio.Data``; not thread-safe (make one per thread).
    """

    #: condition number above which a NearSingularityWarning is issued
    warn_condition: float = 1.0e3
    #: condition number above which a SingularConfigurationError is raised
    max_condition: float = 1.0e6
    #: reach ratio above which a leg counts as singular
    max_reach_ratio: float = 1.0 - 1.0e-6
    length_scale: float = 0.2

    def __init__(self, clm: ClosedLoopModel):
        self.clm = clm
        self.model = clm.model
        self.data = clm.model.createData()
        self.geometry = clm.geometry
        self._p2p = clm.paper_to_pin

    # ---- closure -------------------------------------------------------------------
    def _fk(self, q: np.ndarray) -> None:
        pin.forwardKinematics(self.model, self.data, self.clm.to_pinocchio(q))
        pin.updateFramePlacements(self.model, self.data)

    def constraint_residual(self, q: np.ndarray) -> np.ndarray:
        """``F(q)`` (18,), m: leg-side minus platform-side joint centre, world frame, per leg."""
        q = _check_vector(q, 24, "q")
        self._fk(q)
        of = self.data.oMf
        return np.concatenate(
            [of[a].translation - of[b].translation
             for a, b in zip(self.clm.leg_frames, self.clm.platform_frames, strict=True)]
        )

    def constraint_jacobian(self, q: np.ndarray) -> np.ndarray:
        """``J = dF/dq`` (18 x 24), paper order (eq. 3)."""
        q = _check_vector(q, 24, "q")
        qp = self.clm.to_pinocchio(q)
        pin.computeJointJacobians(self.model, self.data, qp)
        pin.updateFramePlacements(self.model, self.data)
        rows = []
        for a, b in zip(self.clm.leg_frames, self.clm.platform_frames, strict=True):
            ja = pin.getFrameJacobian(self.model, self.data, a, _LWA)[:3]
            jb = pin.getFrameJacobian(self.model, self.data, b, _LWA)[:3]
            rows.append(ja - jb)
        return np.vstack(rows)[:, self._p2p]

    def constraint_bias(self, q: np.ndarray, qdot: np.ndarray) -> np.ndarray:
        """``J_dot @ q_dot`` (18,), m/s^2: the closure's acceleration at zero ``q_ddot``."""
        q = _check_vector(q, 24, "q")
        qdot = _check_vector(qdot, 24, "qdot")
        to = self.clm.to_pinocchio
        pin.forwardKinematics(self.model, self.data, to(q), to(qdot), np.zeros(24))
        pin.updateFramePlacements(self.model, self.data)
        out = []
        for a, b in zip(self.clm.leg_frames, self.clm.platform_frames, strict=True):
            aa = pin.getFrameClassicalAcceleration(self.model, self.data, a, _LWA).linear
            ab = pin.getFrameClassicalAcceleration(self.model, self.data, b, _LWA).linear
            out.append(aa - ab)
        return np.concatenate(out)

    @staticmethod
    def split(jacobian: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(J_a, J_d)`` of eq. (4): columns of the pose (18 x 6) and of the joints (18 x 18)."""
        return jacobian[:, POSE], jacobian[:, 6:]

    # leg i's rows of J_d and its columns (alpha_i, beta_i, gamma_i), for the 3x3 blocks
    _LEG_ROWS = np.arange(18).reshape(6, 3)
    _LEG_COLS = np.array([[i, 6 + i, 12 + i] for i in range(6)])

    def _jd_solve(self, jd: np.ndarray, rhs: np.ndarray, q: np.ndarray) -> np.ndarray:
        # J_d is block diagonal by leg (leg i's joint moves with alpha_i, beta_i, gamma_i only):
        # six 3x3 solves in one batched call
        blocks = jd[self._LEG_ROWS[:, :, None], self._LEG_COLS[:, None, :]]
        det = np.linalg.det(blocks)
        scale = np.prod(np.linalg.norm(blocks, axis=1), axis=1)
        bad = (np.abs(det) < 1e-12) | (np.abs(det) < 1e-9 * scale)
        if bad.any():
            i = int(np.argmax(bad))
            raise SingularConfigurationError(
                f"leg {i + 1} is at a serial singularity (det of its 3x3 closure block "
                f"{det[i]:.3g}) at q = {np.array2string(q, precision=4)}",
                measure=float(abs(det[i])),
            )
        shaped = rhs.reshape((6, 3) + rhs.shape[1:])
        if rhs.ndim == 1:
            sol = np.linalg.solve(blocks, shaped[..., None])[..., 0]
        else:
            sol = np.linalg.solve(blocks, shaped)
        out = np.empty((18,) + rhs.shape[1:])
        out[self._LEG_COLS.ravel()] = sol.reshape((18,) + rhs.shape[1:])
        return out

    def dependent_rates(self, q: np.ndarray, pose_rate: np.ndarray) -> np.ndarray:
        """Eq. (5): ``q_dot_d = -J_d^-1 J_a q_dot_a`` (18,) joint rates from the pose rate."""
        pose_rate = _check_vector(pose_rate, 6, "pose_rate")
        check_euler(np.asarray(q, dtype=float)[:6])
        ja, jd = self.split(self.constraint_jacobian(q))
        return self._jd_solve(jd, -ja @ pose_rate, q)

    def full_rate(self, q: np.ndarray, pose_rate: np.ndarray) -> np.ndarray:
        """The 24 generalized velocities consistent with ``pose_rate``."""
        return np.concatenate([pose_rate, self.dependent_rates(q, pose_rate)])

    def dependent_accelerations(
        self, q: np.ndarray, pose_rate: np.ndarray, pose_acc: np.ndarray
    ) -> np.ndarray:
        """Eq. (6): ``q_ddot_d = -J_d^-1 (J_a q_ddot_a + J_dot q_dot)`` (18,)."""
        pose_acc = _check_vector(pose_acc, 6, "pose_acc")
        pose_rate = _check_vector(pose_rate, 6, "pose_rate")
        ja, jd = self.split(self.constraint_jacobian(q))
        qdot = np.concatenate([pose_rate, self._jd_solve(jd, -ja @ pose_rate, q)])
        return self._jd_solve(jd, -(ja @ pose_acc + self.constraint_bias(q, qdot)), q)

    # ---- inverse kinematics ---------------------------------------------------------
    def configuration(self, pose: np.ndarray, elbow: int | None = None) -> np.ndarray:
        """The 24 coordinates (paper order) of ``pose`` by closed-form IK; raises if unreachable."""
        poses = check_poses(pose)
        if poses.shape[0] != 1:
            raise InvalidInputError(f"one pose expected, got {poses.shape[0]}")
        sol = solve_legs(self.geometry, poses, elbow)
        raise_if_unreachable(sol, poses)
        return np.concatenate([poses[0], sol.alpha[0], sol.beta[0], sol.gamma[0]])

    def inverse_kinematics(self, pose: np.ndarray, elbow: int | None = None) -> np.ndarray:
        """Six motor angles (rad) for ``pose``; raises UnreachablePoseError naming the leg."""
        return self.configuration(pose, elbow)[MOTORS]

    # ---- forward kinematics ---------------------------------------------------------
    def _check_branch(self, q: np.ndarray, motor_angles: np.ndarray) -> None:
        sol = solve_legs(self.geometry, q[POSE])
        err = np.abs(np.angle(np.exp(1j * (sol.alpha[0] - motor_angles))))
        if not np.all(err < 1e-6):
            legs = [int(i) + 1 for i in np.flatnonzero(~(err < 1e-6))]
            raise ClosureError(
                f"forward kinematics converged to another working mode (legs {legs} are not on "
                f"the elbow={self.geometry.elbow} branch); try a guess closer to the expected pose"
            )

    def _det_jx(self, q: np.ndarray) -> float:
        """``det J_x`` of a configuration, its cranks where ``q``'s motors put them."""
        return float(jx_determinant(self.geometry, q[POSE], q[MOTORS])[0])

    def _jx_condition(self, q: np.ndarray) -> float:
        """Condition number of ``J_x`` at ``q`` (its own cranks, whatever their branch;
        angular columns over ``length_scale``): a parallel-singularity measure only (``J_q``,
        singular at a leg's reach limit, does not hinder FK)."""
        jx = motor_jacobians_at(self.geometry, q[POSE], q[MOTORS])[0][0]
        jx[:, 3:] /= self.length_scale
        return float(np.linalg.cond(jx))

    @property
    def nominal_mode(self) -> int:
        """Assembly mode (sign of ``det J_x``) of :data:`~hexarot.geometry.NOMINAL_POSE`:
        what FK without a guess returns."""
        return int(np.sign(self._det_jx(self.configuration(NOMINAL_POSE))))

    #: reach ratio an out-of-reach guess is pulled back to (5 % inside the worst leg's limit:
    #: nearer, the motor angles swing fast with the pose and the motor path strays)
    guess_reach_ratio: float = 0.95

    def start_configuration(self, guess: np.ndarray | None = None) -> np.ndarray:
        """The 24 coordinates FK starts from: the closed-form configuration of ``guess``
        (default :data:`~hexarot.geometry.NOMINAL_POSE`).

        A guess out of reach is only a starting point, not an error; having no assembly mode
        of its own, it is replaced by the furthest point of the straight pose segment from
        the nominal pose towards it (sampled every 1 %) reached before any leg's reach ratio
        exceeds :attr:`guess_reach_ratio`, ``det J_x`` changes sign or the condition number
        exceeds :attr:`warn_condition`: a start in the nominal pose's mode, clear of the
        singularities, as near the guess as that segment allows."""
        if guess is None:
            return self.configuration(NOMINAL_POSE)
        poses = check_poses(guess)
        if poses.shape[0] != 1:
            raise InvalidInputError(f"one guess pose expected, got {poses.shape[0]}")
        pose = poses[0]
        if reach_ratios(self.geometry, pose).max() > 1.0:
            path = NOMINAL_POSE + np.linspace(0.0, 1.0, 101)[:, None] * (pose - NOMINAL_POSE)
            inside = reach_ratios(self.geometry, path).max(axis=1) <= self.guess_reach_ratio
            path = path[: len(path) if inside.all() else int(np.argmin(inside))]
            if len(path) == 0:  # the nominal pose itself out of reach: configuration() says so
                return self.configuration(NOMINAL_POSE)
            sol = solve_legs(self.geometry, path)
            cond, det = platform_conditioning(self.geometry, path, sol, self.length_scale)
            good = (np.sign(det) == np.sign(det[0])) & (cond < self.warn_condition)
            # the last sample of the first good run (a singular nominal pose: the
            # continuation below says so)
            n_good = len(good) if good.all() else int(np.argmin(good))
            pose = path[max(n_good - 1, 0)]
        return self.configuration(pose)

    def forward_kinematics_result(
        self,
        motor_angles: np.ndarray,
        guess: np.ndarray | None = None,
        max_motor_step: float = 0.1,
        min_motor_step: float = 1e-6,
    ) -> ForwardKinematicsResult:
        """Pose from six motor angles, with the assembly mode it lies in.

        A parallel manipulator has several poses for the same motor angles; the sign of
        ``det J_x`` (:func:`~hexarot.leg_kinematics.jx_determinant`) tells its assembly modes
        apart and only changes through a parallel singularity. FK starts from
        :meth:`start_configuration` of ``guess`` (default the nominal pose, whose mode is
        :attr:`nominal_mode`) and follows the motor path from the start's motors to
        ``motor_angles`` (the short way round) by the generic core's continuation
        (:func:`hexarot.core.continuation.follow_motor_path`, on :attr:`mechanism`), which
        keeps the start's mode; here the mode is named by ``det J_x``.

        Raises:
            AssemblyModeError: the path meets a parallel singularity: the motors have no
                assembly in the start's mode along it (a guess in the mode wanted, nearer
                the answer, may help).
            ClosureError: the loops do not close along the path, or the end is on another
                elbow branch (working mode) of a leg.
        """
        motor_angles = _check_vector(motor_angles, 6, "motor_angles")
        q = self.start_configuration(guess)
        mech = self.clm.mechanism
        mode = int(np.sign(self._det_jx(q)))
        start = q[MOTORS].copy()
        target = start + np.angle(np.exp(1j * (motor_angles - start)))  # the short way round
        try:
            res = follow_motor_path(mech, self.clm.to_pinocchio(q), target, max_motor_step,
                                    min_motor_step)
        except AssemblyModeError as exc:
            raise AssemblyModeError(
                f"{exc} [in det J_x terms: the start's mode is {_mode_name(mode)}; the path "
                f"ends, if anywhere, in mode {_mode_name(-mode)}]", expected=mode,
                found=None if exc.found is None else -mode) from exc
        q = self.clm.from_pinocchio(np.asarray(res.configuration))
        q[MOTORS] = motor_angles
        self._check_branch(q, motor_angles)
        det = self._det_jx(q)
        return ForwardKinematicsResult(read_only(q[POSE]), read_only(q), int(np.sign(det)), det,
                                       res.residual, res.iterations, res.steps)

    def forward_kinematics(
        self,
        motor_angles: np.ndarray,
        guess: np.ndarray | None = None,
        max_motor_step: float = 0.1,
        return_configuration: bool = False,
    ) -> np.ndarray:
        """The pose (6,), or with ``return_configuration`` the 24 coordinates, of
        :meth:`forward_kinematics_result`: in the assembly mode of ``guess`` (default the
        nominal pose's), else AssemblyModeError."""
        res = self.forward_kinematics_result(motor_angles, guess, max_motor_step)
        return (res.configuration if return_configuration else res.pose).copy()

    def forward_kinematics_integrated(
        self,
        motor_angles: np.ndarray,
        start_pose: np.ndarray | None = None,
        rtol: float = 1e-10,
        atol: float = 1e-12,
        return_configuration: bool = False,
    ) -> np.ndarray:
        """The paper's method (section III.A): integrate eq. (5) along a motor path.

        With the motors as independent coordinates, ``d(pose, beta, gamma)/ds =
        -J_y^-1 J_alpha (alpha_target - alpha_start)`` along the straight motor path
        ``s in [0, 1]`` from :meth:`start_configuration` of ``start_pose``. No Newton
        correction is applied: the residual reports the integration's own accuracy. Raises
        AssemblyModeError if the end is not in the start's assembly mode.
        """
        from scipy.integrate import solve_ivp

        motor_angles = _check_vector(motor_angles, 6, "motor_angles")
        q0 = self.start_configuration(start_pose)
        dalpha = np.angle(np.exp(1j * (motor_angles - q0[MOTORS])))  # the short way round

        def rhs(s: float, y: np.ndarray) -> np.ndarray:
            q = np.empty(24)
            q[_FK_UNKNOWNS] = y
            q[MOTORS] = q0[MOTORS] + s * dalpha
            jac = self.constraint_jacobian(q)
            return np.linalg.solve(jac[:, _FK_UNKNOWNS], -jac[:, MOTORS] @ dalpha)

        sol = solve_ivp(rhs, (0.0, 1.0), q0[_FK_UNKNOWNS], method="DOP853", rtol=rtol, atol=atol)
        if not sol.success:
            raise ClosureError(f"integrating eq. (5) failed: {sol.message}")
        q = np.empty(24)
        q[_FK_UNKNOWNS] = sol.y[:, -1]
        q[MOTORS] = motor_angles
        res = np.linalg.norm(self.constraint_residual(q), np.inf)
        if not res < 1e-6:
            raise ClosureError(f"integrated FK drifted: closure residual {res:.3g} m", res)
        mode, found = (int(np.sign(self._det_jx(x))) for x in (q0, q))
        if found != mode:
            raise AssemblyModeError(
                f"integrated FK ended in assembly mode {_mode_name(found)}, not the start's "
                f"{_mode_name(mode)}: the motor path crossed a parallel singularity",
                expected=mode, found=found)
        return q if return_configuration else q[POSE].copy()

    # ---- motor <-> platform ---------------------------------------------------------
    def motor_to_pose_jacobian(self, pose: np.ndarray) -> np.ndarray:
        """6 x 6 ``J_m`` with ``pose_rate = J_m @ alpha_dot`` (from the Pinocchio closure)."""
        check_euler(pose)
        q = self.configuration(pose)
        jac = self.constraint_jacobian(q)
        dy = np.linalg.solve(jac[:, _FK_UNKNOWNS], -jac[:, MOTORS])
        return dy[:6]

    def singularity(self, pose: np.ndarray) -> SingularityReport:
        """Leg and platform singularity measures at ``pose`` (closed form)."""
        poses = check_poses(pose)
        sol = solve_legs(self.geometry, poses)
        raise_if_unreachable(sol, poses)
        cond, det = platform_conditioning(self.geometry, poses, sol, self.length_scale)
        return SingularityReport(sol.reach_ratio[0], np.cos(sol.gamma[0]), float(cond[0]),
                                 float(det[0]))

    def check_singularity(self, pose: np.ndarray, warn: bool = True) -> SingularityReport:
        """Raise SingularConfigurationError near a singularity (a leg at its reach limit, a
        locked universal joint, a parallel singularity, the Euler angles' phi = +-90 deg);
        warn when ill-conditioned."""
        check_euler(pose)
        rep = self.singularity(pose)
        worst = int(np.argmax(rep.reach_ratio))
        if rep.reach_ratio[worst] > self.max_reach_ratio:
            raise SingularConfigurationError(
                f"leg {worst + 1} is at its reach limit (reach ratio "
                f"{rep.reach_ratio[worst]:.7f}): serial singularity", rep.reach_ratio[worst])
        if np.min(np.abs(rep.universal_cos)) < 1e-6:
            leg = int(np.argmin(np.abs(rep.universal_cos))) + 1
            raise SingularConfigurationError(f"universal joint of leg {leg} is locked (gamma = "
                                             "+-90 deg)", float(np.min(rep.universal_cos)))
        if not rep.condition < self.max_condition:
            raise SingularConfigurationError(
                f"pose {np.array2string(check_poses(pose)[0], precision=4)} is at a parallel "
                f"singularity (condition number {rep.condition:.3g} >= {self.max_condition:.0e})",
                rep.condition,
            )
        if warn and rep.condition > self.warn_condition:
            warnings.warn(
                f"pose {np.array2string(check_poses(pose)[0], precision=4)} is close to a "
                f"parallel singularity (condition number {rep.condition:.3g})",
                NearSingularityWarning,
                stacklevel=2,
            )
        return rep

    def motor_to_pose_jacobian_closed_form(self, pose: np.ndarray) -> np.ndarray:
        """The same 6 x 6 map from the closed-form leg equations (an independent formulation)."""
        poses = check_poses(pose)
        jx, jq = motor_jacobians(self.geometry, poses)
        return (twist_to_pose_rate(poses) @ np.linalg.solve(jx, jq))[0]
