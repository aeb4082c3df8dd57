"""What every controller shares: the measurement it reads and the model it acts on."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..compiled import LOOP_KERNELS, announce_compilation, solve_with_det
from ..dynamics import ConstrainedSolver
from ..errors import InvalidInputError, SingularConfigurationError
from ..model import as_slice
from ..trajectories import Trajectory

__all__ = ["Measurement", "Controller", "KINEMATIC_FIELDS", "solve_with_det_sign"]


def singular_model_error(t: float) -> SingularConfigurationError:
    """The error for a singular ``M_bar^-1 B_bar`` met at time ``t`` (s)."""
    return SingularConfigurationError(
        f"M_bar^-1 B_bar is singular at t = {t:.4f} s: parallel singularity")


def solve_with_det_sign(g: np.ndarray, rhs: np.ndarray, t: float) -> tuple[np.ndarray, float]:
    """``(x, sign(det g))`` for the 6x6 ``g x = rhs`` from one factorisation (compiled: a hot
    path). Raises :class:`SingularConfigurationError` at a singular ``g``."""
    try:
        x, det = solve_with_det(np.asarray(g, dtype=float), np.asarray(rhs, dtype=float))
    except np.linalg.LinAlgError:
        raise singular_model_error(t) from None
    return x, float(np.sign(det))


#: Geometry fields that change the kinematics (not the masses): if a plant and a controller
#: agree on these, the plant's joint state is valid in the controller's model as it is.
KINEMATIC_FIELDS = (
    "lower_link_length", "upper_link_length", "base_radius", "base_half_angle",
    "platform_radius", "platform_half_angle", "platform_rotation", "motor_yaw", "motor_tilt",
    "joint_depth", "base_height", "elbow",
)


@dataclass(slots=True)
class Measurement:
    """What the controller sees at time ``t`` (s).

    ``pose``/``pose_rate`` (paper order, m and rad) may carry sensor noise. ``q_pin``/``v_pin``
    are the full tree state in Pinocchio's order as reconstructed from the measured pose
    (closed-form IK and eq. 5) -- or the plant's own when the kinematics agree and there is
    no noise.
    """

    t: float
    pose: np.ndarray
    pose_rate: np.ndarray
    q_pin: np.ndarray | None = None
    v_pin: np.ndarray | None = None
    #: the desired (pose, rate, acceleration) at ``t`` if the caller has tabulated them
    desired: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
    #: ``(a0, G)`` of the *controller's* model at ``(q_pin, v_pin)`` (accelerations
    #: ``a0 + G tau``), if the caller has it: a plant known to be that same model
    affine: tuple[np.ndarray, np.ndarray] | None = None


class Controller:
    """Base class. Subclasses implement :meth:`torque`; ``__call__`` refuses a non-finite
    torque and applies the optional limit.

    Args:
        robot: the controller's own (nominal) model, a :class:`~hexarot.robot.Hexarot`.
        trajectory: the desired motion.
        torque_limit: optional symmetric motor torque limit, N m. ``saturated_steps`` counts
            the calls that hit it (in continuous control, one per integrator stage; a closed
            loop reports its own count per control sample).
    """

    name = "controller"

    def __init__(self, robot, trajectory: Trajectory, torque_limit: float | None = None):
        announce_compilation(kernels=LOOP_KERNELS)
        if torque_limit is not None and not torque_limit > 0:
            raise InvalidInputError(f"torque_limit must be > 0 N m, got {torque_limit!r}")
        self.robot = robot
        self.trajectory = trajectory
        self.torque_limit = torque_limit
        self.saturated_steps = 0
        self.last: dict[str, np.ndarray] = {}
        self._solver: ConstrainedSolver | None = None
        self._pose_idx = as_slice(robot.closed_loop.paper_to_pin[:6])

    @property
    def solver(self) -> ConstrainedSolver:
        if self._solver is None:
            self._solver = ConstrainedSolver(self.robot.closed_loop)
        return self._solver

    def full_state(self, m: Measurement) -> tuple[np.ndarray, np.ndarray]:
        """The measurement's tree state in the controller's model (Pinocchio order)."""
        if m.q_pin is not None and m.v_pin is not None:
            return m.q_pin, m.v_pin
        q, qdot = self.robot.state(m.pose, m.pose_rate)
        return self.robot.to_pinocchio(q), self.robot.to_pinocchio(qdot)

    def torque(self, m: Measurement) -> np.ndarray:
        raise NotImplementedError

    def desired(self, m: Measurement) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(pose, rate, acc)`` desired at the measurement's time."""
        return m.desired if m.desired is not None else self.trajectory(m.t)

    def __call__(self, m: Measurement) -> np.ndarray:
        tau = self.torque(m)
        if type(tau) is not np.ndarray or tau.dtype != np.float64:
            tau = np.asarray(tau, dtype=float)
        if tau.shape != (6,):
            raise InvalidInputError(f"{type(self).__name__}.torque must return 6 torques, got "
                                    f"shape {tau.shape}")
        # one product shows a NaN or inf anywhere (or |tau| > 1e154, then check properly)
        if not math.isfinite(tau @ tau) and not np.all(np.isfinite(tau)):
            from ..errors import SimulationError

            raise SimulationError(f"the controller produced a non-finite torque at t = "
                                  f"{m.t:.4f} s (non-finite measurement or model): {tau}", m.t,
                                  "divergence")
        if self.torque_limit is not None:
            lim = self.torque_limit
            if np.any(np.abs(tau) > lim):
                self.saturated_steps += 1
                tau = np.clip(tau, -lim, lim)
        return tau

    def reset(self) -> None:
        self.saturated_steps = 0
        self.last = {}

    def task_space_affine(self, m: Measurement) -> tuple[np.ndarray, np.ndarray]:
        """``(a0, G)``: pose acceleration ``a0 + G tau`` (paper order) of the controller's
        model at the measured state, from one constrained-dynamics call and a back-solve (or
        from the measurement, when the caller has it)."""
        if m.affine is not None:
            a0, g = m.affine
        else:
            q, v = self.full_state(m)
            a0, g = self.solver.affine(q, v)
        idx = self._pose_idx
        return a0[idx], g[idx]
