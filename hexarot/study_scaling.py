"""The paper's studies on a machine of one's own: taken about the machine's reference pose and
scaled to its size, as ``hexarot workspace`` and ``hexarot design`` score them
(:func:`hexarot.workspace.study_poses`), here as a trajectory with its rates and
accelerations for a closed-loop run.

A study pose ``p`` (the paper's, about its home ``[0 0 0.55 0 0 0]``) becomes, on a machine
whose reference task is ``x_ref``, ``x = x_ref + [k (p_xyz - home_xyz), p_angles -
home_angles]``: positions scaled by the machine's size ``k`` against the paper's, angles kept
(a position task takes the position rows). On the paper's machine ``k = 1`` and ``x_ref`` is
the home: the studies are the paper's.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .errors import InvalidInputError

__all__ = ["StudyMotion", "machine_study_scale", "scaled_study"]


@dataclass(frozen=True)
class StudyMotion:
    """A study on a machine: the desired task motion (a vectorized
    :class:`~hexarot.control.mechanism.TaskTrajectory`), the duration and transient (s), the
    start (task coordinates; the plant starts there at rest) and the scale applied."""

    name: str
    trajectory: object
    duration: float
    transient: float
    start: np.ndarray
    scale: float
    #: a step's constant target (task coordinates), None for a tracking motion
    target: np.ndarray | None = None
    #: one of the paper's studies (scaled_study), not a motion of one's own
    paper_study: bool = False
    #: the scale was given (not the machine's size against the paper's)
    scale_given: bool = False

    def describe(self) -> str:
        """What the motion is, in a sentence's words (messages)."""
        if self.paper_study:
            return (f"the paper's {self.name} study about the reference pose, positions "
                    f"scaled by {self.scale:.4g} ("
                    + ("given" if self.scale_given else "the machine's size against the "
                       "paper's") + ")")
        return f"the motion {self.name!r}"

    def study(self, duration: float | None = None):
        """The :class:`~hexarot.run_summary.Study` a run of it is summarised against (a
        step's overshoot and settling measured on the step from start to target)."""
        from .run_summary import Study

        d = self.duration if duration is None else duration
        step = self.target is not None
        return Study(self.name, d, min(self.transient, 0.25 * d),
                     tuple(self.start) if step else None,
                     tuple(self.target) if step else None)


def machine_study_scale(mech) -> float:
    """The machine's size against the paper's: for a rotary 6-RUS (a ``hexarot-rus6/1``
    file) its mean crank + rod length over the paper's (:func:`hexarot.workspace.machine_scale`,
    what ``workspace`` and ``design`` use); for any other machine the diagonal of its frames'
    box at the reference over the paper machine's (:func:`hexarot.machine_files.machine_size`).
    1 on the paper's machine either way."""
    if getattr(mech, "rus6", None) is not None:
        from .workspace import machine_scale

        return float(machine_scale(mech.rus6))
    from .machine_files import machine_size
    from .robot import load

    return machine_size(mech) / machine_size(load().mechanism)


def scaled_study(mech, name: str, scale: float | None = None) -> StudyMotion:
    """The paper's study ``name`` ("circle", "rotation", "step") on ``mech`` (module
    docstring); ``mech`` has a "pose" or "position" task of one frame. ``scale``: the
    positions' factor instead of the machine's size against the paper's."""
    from .control.mechanism import TaskTrajectory
    from .studies import SCENARIOS
    from .trajectories import STEP_START

    if name not in SCENARIOS:
        raise InvalidInputError(f"no study {name!r} to scale to a machine; valid studies are "
                                f"{sorted(SCENARIOS)}")
    mech.check_task(f"the {name} study on {mech.name!r}", single_frame=True)
    sc = SCENARIOS[name]
    if scale is not None and not (np.isfinite(scale) and scale > 0):
        raise InvalidInputError(f"the study's scale must be > 0, got {scale!r}")
    k = machine_study_scale(mech) if scale is None else float(scale)
    ref = mech.task_coordinates(mech.q_reference)
    n = ref.size
    home = STEP_START[:n]
    # rows' factors: positions by k, angles as they are
    gain = np.ones(n)
    gain[:3] = k

    def on_machine(p):
        return ref + gain * (p[..., :n] - home)

    def f(t):
        p, v, a = sc.trajectory(t)
        return on_machine(p), gain * v[..., :n], gain * a[..., :n]

    start = on_machine(sc.pose0)
    target = None if sc.target is None else on_machine(sc.target)
    return StudyMotion(name, TaskTrajectory(f, n, vectorized=True), sc.duration,
                       sc.transient, start, k, target, paper_study=True,
                       scale_given=scale is not None)
