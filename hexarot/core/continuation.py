"""Mode-safe forward kinematics on any mechanism: continuation along the motor path.

A closed loop has several assemblies for the same motor values (assembly modes). They are
told apart by the sign of a determinant that vanishes only at a parallel singularity, where
the task (or the passive joints) can move with the motors locked:

* where the task is square (as many task coordinates as motors), ``det A`` of the actuation
  Jacobian ``A = d motors / d task`` on the closure manifold (idle motions, such as the spin
  of a rod between two spheres, quotiented out by the minimum-norm solve);
* otherwise, where the passive joints' closure columns ``J_p`` are independent (no idle
  motion), ``det(Q^T J_p)`` with ``Q`` a fixed basis of their span at the reference (the
  motors locked, the loops' own Jacobian; ``Q`` drops a planar loop's redundant rows);
* otherwise no mode is defined (``mode`` is 0): the continuation still follows the path.

:func:`follow_motor_path` starts from an assembled configuration and moves the motors along
the straight path to the target (the short way round for continuous joints): an Euler
predictor along the closure's tangent, then a Newton-LM corrector on the passive joints. A
step is halved when the corrector fails or the mode's sign changes, and doubles again after a
success, so that the result is in the start's mode or :class:`~hexarot.errors.AssemblyModeError`
says where the path meets a parallel singularity.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from ..errors import AssemblyModeError, ClosureError, InvalidInputError

__all__ = ["ForwardKinematics", "follow_motor_path"]

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
#: a start whose parallel condition number reaches this is at a parallel singularity: its
#: determinant's sign is round-off, so it names no mode (the shipped machines' references
#: are at 30-2000)
START_CONDITION = 1e8


@dataclass(frozen=True)
class ForwardKinematics:
    """What :meth:`~hexarot.core.Mechanism.forward_kinematics_result` found (arrays
    read-only).

    Attributes:
        task: the task coordinates at the result (m, rad; empty without a task).
        configuration: ``(nq,)`` the assembled configuration, the motors as given.
        mode: the assembly mode, ``sign(det)`` of :attr:`mode_source` (+1 or -1), always
            the start's; 0 where the mechanism defines none.
        det: that determinant at the result (its distance from 0 measures how far the
            parallel singularity is, in the units of its entries).
        mode_source: ``"actuation"`` (det of ``d motors / d task``), ``"passive"`` (det of
            the passive joints' closure Jacobian) or ``"none"``.
        residual: inf-norm of the closure residual at the result (m, rad).
        iterations: corrector iterations over all steps.
        steps: continuation steps taken along the motor path.
    """

    task: np.ndarray
    configuration: np.ndarray
    mode: int
    det: float
    mode_source: str
    residual: float
    iterations: int
    steps: int


def _read_only(a: np.ndarray) -> np.ndarray:
    a = np.array(a, dtype=float)
    a.setflags(write=False)
    return a


def mode_source(mech) -> str:
    """Which determinant tells ``mech``'s assembly modes apart (see the module docstring)."""
    if mech.task is not None and mech.task.size == mech.n_actuators:
        return "actuation"
    if _passive_rows(mech) is not None:
        return "passive"
    return "none"


def _passive_rows(mech) -> np.ndarray | None:
    """An orthonormal basis ``Q`` (n_closure_rows x n_passive) of the column space of the
    passive joints' closure Jacobian ``J_p`` at the reference, or None where ``J_p`` has
    fewer independent columns than passive joints there (idle motions, or the passive joints
    outnumbering the closure's rank). ``det(Q^T J_p)`` then changes sign only where ``J_p``
    loses rank, for loops whose redundant closure directions stay fixed (a planar loop closed
    by a 3-D point: its out-of-plane row); cached on the mechanism."""
    cached = getattr(mech, "_mode_rows", False)
    if cached is not False:
        return cached
    rows = None
    n = len(mech._passive_v)
    if mech.n_closure_rows >= n > 0:
        jp = mech._closure_jacobian(mech.q_reference)[:, mech._passive_v]
        u, sv, _ = np.linalg.svd(jp, full_matrices=False)
        if sv[-1] > mech.rank_rtol * sv[0]:
            rows = u
    mech._mode_rows = rows
    return rows


def mode_determinant(mech, q: np.ndarray, source: str) -> float:
    """The determinant named by ``source`` at the assembled configuration ``q``."""
    if source == "none":
        return 0.0
    pin.computeJointJacobians(mech.model, mech.data, q)
    jc = mech._closure_jacobian(q, True)
    if source == "passive":
        return float(np.linalg.det(_passive_rows(mech).T @ jc[:, mech._passive_v]))
    jt = mech._task_jacobian(q, True)
    a = np.vstack([jc, jt])
    rhs = np.zeros((a.shape[0], mech.task.size))
    rhs[mech.n_closure_rows:] = np.eye(mech.task.size)
    # the minimum-norm velocity for each task rate: the idle motions carry none of it
    v = np.linalg.lstsq(a, rhs, rcond=mech.rank_rtol)[0]
    return float(np.linalg.det(v[mech._act_v]))


def _mode(det: float) -> int:
    return int(np.sign(det))


def follow_motor_path(mech, q0: np.ndarray, motors: np.ndarray, max_motor_step: float = 0.1,
                      min_motor_step: float = 1e-6) -> ForwardKinematics:
    """Move the motors of the assembled ``q0`` to ``motors`` by continuation, keeping
    ``q0``'s assembly mode (see the module docstring).

    Args:
        mech: the :class:`~hexarot.core.Mechanism`.
        q0: an assembled configuration (``nq``), the start.
        motors: the target motor values (rad or m), ``n_actuators`` entries.
        max_motor_step: the largest motor change of one step (rad or m).
        min_motor_step: the step below which a failing step is given up.

    Raises:
        AssemblyModeError: below ``min_motor_step`` the step still changes the mode's sign, or
            the corrector still fails next to a parallel singularity (the parallel condition
            number at the last point reached over 10x the start's): the motors have no
            assembly in the start's mode along the path.
        ClosureError: the corrector still fails below ``min_motor_step`` away from a parallel
            singularity.
    """
    if not (0 < min_motor_step <= max_motor_step < np.inf):
        raise InvalidInputError(f"motor steps must be 0 < min_motor_step <= max_motor_step < "
                                f"inf, got max_motor_step={max_motor_step!r}, "
                                f"min_motor_step={min_motor_step!r}")
    model = mech.model
    source = mode_source(mech)
    q = q0.copy()
    start = mech._motors_of(q)
    delta = motors - start
    cont = mech._act_continuous
    delta[cont] = np.angle(np.exp(1j * delta[cont]))  # the short way round
    det = mode_determinant(mech, q, source)
    mode = _mode(det)
    if source != "none":
        cond0 = mech.singularity(q).parallel_condition
        if not cond0 < START_CONDITION:
            raise AssemblyModeError(
                f"forward kinematics: the start (the guess's assembly) is at a parallel "
                f"singularity (parallel condition number {cond0:.3g}): it has no assembly mode "
                "to keep; give a guess away from it, in the mode wanted", expected=0,
                found=None)
    span = float(np.abs(delta).max()) if delta.size else 0.0
    h_max = 1.0 if span <= max_motor_step else max_motor_step / span  # in path fraction
    s, h = 0.0, h_max
    iterations = steps = 0
    norm = float(np.abs(mech._closure_residual(q)).max()) if mech.n_closure_rows else 0.0
    dv = np.zeros(model.nv)
    passive = mech._passive_v
    while s < 1.0:
        h = min(h, 1.0 - s)
        last = h == 1.0 - s
        target = motors.copy() if last else start + (s + h) * delta
        trial = q.copy()
        # predictor: the passive joints' tangent, dv_p = -J_p^+ J_m d(motors)
        jc = mech._closure_jacobian(q)
        if jc.size:
            p = mech._lm_matrix(jc[:, passive], 0.0)
            dv[:] = 0.0
            dv[passive] = -(p @ (jc[:, mech._act_v] @ (target - mech._motors_of(q))))
            trial = pin.integrate(model, trial, dv)
        mech._set_motors(trial, target)
        try:
            counter = _Counter(mech._closure_residual)
            trial, norm_t, _ = mech._newton(trial, counter, mech._closure_jacobian, passive,
                                            "forward_kinematics")
            iterations += counter.calls
            det_t = mode_determinant(mech, trial, source)
            kept = mode == 0 or _mode(det_t) == mode
            converged = True
        except ClosureError:
            iterations += counter.calls
            converged, kept, det_t, norm_t = False, False, det, np.inf
        if converged and kept:
            q, det, norm, steps = trial, det_t, norm_t, steps + 1
            s = 1.0 if last else s + h
            h = min(2.0 * h, h_max)
            continue
        h *= 0.5
        if h * span < min_motor_step:
            where = (f"at {100 * s:.1f} % of the motor path from "
                     f"{np.array2string(start, precision=4)} to "
                     f"{np.array2string(motors, precision=4)}")
            cond = mech.singularity(q).parallel_condition
            cond0 = mech.singularity(q0).parallel_condition if source == "none" else cond0
            # a fold of the start's mode: the condition grows like 1/sqrt(distance) towards
            # it, so 10x the start's is reached well before the smallest step
            if converged or cond > 10.0 * cond0:
                raise AssemblyModeError(
                    f"forward kinematics meets a parallel singularity {where} (parallel "
                    f"condition number {cond:.3g} at the last point reached; "
                    + ("the mode's sign changes there" if converged
                       else "the loops do not close next to it")
                    + f"): the motors have no assembly in the start's mode {mode:+d} "
                    f"({source} determinant) along this path; give a guess in the mode "
                    "wanted, nearer the answer", expected=mode,
                    found=-mode if converged else None)
            raise ClosureError(
                f"forward kinematics did not converge {where}: the loops do not close to "
                f"{mech.closure_tolerance:g} even at a motor step of {h * span:.2g}; the "
                "motors may have no assembly near the guess", residual=norm)
    q, norm, extra = _polish(mech, q, norm)
    iterations += extra
    x = mech.task_coordinates(q) if mech.task is not None else np.zeros(0)
    return ForwardKinematics(_read_only(x), _read_only(q), mode, det, source, norm,
                             iterations, steps)


def _polish(mech, q: np.ndarray, norm: float, passes: int = 3):
    """Gauss-Newton steps on the passive joints past ``closure_tolerance`` while each halves
    the residual: the corrector stops as soon as the residual is under the tolerance, and the
    task error is that residual times the conditioning of the task-from-closure map (up to
    ~1e3 near a singularity), so a residual of 1e-12 could leave 1e-9 in the task; one or two
    more steps take it to round-off. Returns ``(q, residual, steps taken)``."""
    if not mech.n_closure_rows:
        return q, norm, 0
    passive = mech._passive_v
    dv = np.zeros(mech.model.nv)
    taken = 0
    for _ in range(passes):
        r = mech._closure_residual(q)
        jc = mech._closure_jacobian(q)
        dv[passive] = -mech._lm_solve(jc[:, passive], r, 0.0)
        trial = pin.integrate(mech.model, q, dv)
        n_trial = float(np.abs(mech._closure_residual(trial)).max())
        if not n_trial < 0.5 * norm:
            break
        q, norm, taken = trial, n_trial, taken + 1
    return q, norm, taken


class _Counter:
    """A residual function that counts its calls (the corrector's iterations)."""

    def __init__(self, f):
        self.f, self.calls = f, 0

    def __call__(self, q):
        self.calls += 1
        return self.f(q)
