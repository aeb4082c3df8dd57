"""A closed-loop mechanism built from a :class:`~hexarot.core.description.MechanismDescription`:
the Pinocchio model of the URDF tree (locked joints removed), the closures as Pinocchio
constraint models, the actuated joints and the task frame, checked at load.

Checks (each a typed error naming the culprit): the URDF parses; every named frame and joint
exists (close names suggested); a closure joins two different rigid bodies; an actuated joint
is a one-dof revolute or prismatic joint; the reference configuration closes with the motors
held at their reference values (or, when the description gives no reference configuration and
the motors at zero cannot close the loops, with the motors free too: the assembly nearest the
neutral configuration; ClosureError with the residual reached); the mechanism can
move (mobility = nv - rank of the closure Jacobian at the reference > 0); with the motors
locked the task frame cannot move (else the free task directions are named); with the task
held the motors cannot move (else the actuators do not control the task).
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import numpy as np
import pinocchio as pin

from ..errors import ClosureError, DescriptionError, InvalidInputError
from .description import MechanismDescription, read_description
from .drive_train import DriveTrain
from .dynamics import Dynamics
from .kinematics import Kinematics, _null_space
from .names import close_names, joint_id

__all__ = ["Mechanism", "load_mechanism"]

#: Pinocchio joint models an actuator may be (one-dof revolute or prismatic)
_REVOLUTE = {"JointModelRX", "JointModelRY", "JointModelRZ", "JointModelRevoluteUnaligned",
             "JointModelRUBX", "JointModelRUBY", "JointModelRUBZ",
             "JointModelRevoluteUnboundedUnaligned"}
_PRISMATIC = {"JointModelPX", "JointModelPY", "JointModelPZ", "JointModelPrismaticUnaligned"}
_CONTINUOUS = {"JointModelRUBX", "JointModelRUBY", "JointModelRUBZ",
               "JointModelRevoluteUnboundedUnaligned"}


def _read_text(path: Path) -> str:
    try:
        return Path(path).read_text(encoding="utf-8")
    except OSError as exc:
        raise DescriptionError(f"cannot read the URDF {path}: {exc}") from exc


def _joint_kind(model: pin.Model, jid: int) -> str:
    short = model.joints[jid].shortname()
    if short in _PRISMATIC:
        return "prismatic"
    if short in _CONTINUOUS:
        return "continuous"
    if short in _REVOLUTE:
        return "revolute"
    return {"JointModelSpherical": "spherical", "JointModelSphericalZYX": "spherical_zyx",
            "JointModelFreeFlyer": "free", "JointModelPlanar": "planar",
            "JointModelTranslation": "translation"}.get(short, short.removeprefix("JointModel"))


def _set_joint(model: pin.Model, q: np.ndarray, jid: int, value: float, what: str) -> None:
    j = model.joints[jid]
    kind = _joint_kind(model, jid)
    if j.nq == 1:
        q[j.idx_q] = value
    elif kind == "continuous":
        q[j.idx_q: j.idx_q + 2] = (np.cos(value), np.sin(value))
    else:
        raise DescriptionError(
            f"{what}: joint {model.names[jid]!r} is {kind} ({j.nv} dof); a value can only be "
            "given to a one-dof joint (revolute, continuous or prismatic)")


class Mechanism(Kinematics, Dynamics):
    """A closed-loop mechanism: a Pinocchio tree, its closures, motors and task.

    Holds its own Pinocchio Datas and a warm-start cache: not thread-safe (load one per
    thread or process).

    Attributes:
        description: what it was built from.
        model: the Pinocchio model (locked joints removed); ``data`` its scratch Data.
        joint_names: the model's joints (Pinocchio order, no universe).
        q_names, v_names: a name per entry of q and v (``joint`` or ``joint[k]``).
        constraint_models: one ``RigidConstraintModel`` per closure (CONTACT_3D for point_3d,
            CONTACT_6D for frame_6d), between the frames' parent joints, LOCAL.
        actuated_v: the motors' indices in v (motor order).
        task_frame_id: the task frame's id.
        q_reference: the reference configuration, assembled.
        mobility: nv minus the rank of the closure Jacobian at q_reference.
        idle_motions: how many of those motions move neither a motor nor the task.
    """

    def __init__(self, description: MechanismDescription, urdf_xml: str | None = None):
        """``urdf_xml``: the URDF's text, when it is generated in memory (then
        ``description.urdf_path`` only names it)."""
        self.description = desc = description
        #: the URDF's text (what the viewer and the exporters read the visual geometry from)
        self.urdf = urdf_xml if urdf_xml is not None else _read_text(desc.urdf_path)
        self.task = desc.task
        self.name = desc.name
        model = self._build_model(desc, urdf_xml)
        self.model = model
        self.data = model.createData()
        self.joint_names = tuple(model.names[1:])
        self.q_names, self.v_names = self._entry_names(model)
        self._frames(desc)
        self._actuators(desc)
        self.drive = DriveTrain.build(model, desc, self.actuated_joints)
        self._init_dynamics()
        self.q_reference = self._reference(desc)
        self._check_task_joints()
        self._check_mobility()

    # ---- construction -------------------------------------------------------------------
    @staticmethod
    def _build_model(desc: MechanismDescription, urdf_xml: str | None = None) -> pin.Model:
        root = () if desc.root == "fixed" else (pin.JointModelFreeFlyer(),)
        try:
            full = (pin.buildModelFromUrdf(str(desc.urdf_path), *root) if urdf_xml is None
                    else pin.buildModelFromXML(urdf_xml, *root))
        except (RuntimeError, ValueError) as exc:
            raise DescriptionError(
                f"Pinocchio cannot parse the URDF {desc.urdf_path}: {exc}") from exc
        if desc.spherical_joints:
            full = _with_spherical_joints(full, desc.spherical_joints)
        if not desc.locked_joints:
            return full
        q = pin.neutral(full)
        ids = []
        for name, value in desc.locked_joints.items():
            jid = joint_id(full, name, "locked_joints")
            _set_joint(full, q, jid, value, "locked_joints")
            ids.append(jid)
        return pin.buildReducedModel(full, sorted(ids), q)

    @staticmethod
    def _entry_names(model: pin.Model) -> tuple[tuple[str, ...], tuple[str, ...]]:
        qn, vn = [""] * model.nq, [""] * model.nv
        for jid in range(1, model.njoints):
            j, name = model.joints[jid], model.names[jid]
            for k in range(j.nq):
                qn[j.idx_q + k] = name if j.nq == 1 else f"{name}[{k}]"
            for k in range(j.nv):
                vn[j.idx_v + k] = name if j.nv == 1 else f"{name}[{k}]"
        return tuple(qn), tuple(vn)

    def _frame(self, name: str, what: str) -> int:
        model = self.model
        if not model.existFrame(name):
            names = sorted({f.name for f in model.frames})
            raise DescriptionError(
                f"{what} names frame {name!r}, which the URDF does not have"
                f"{close_names(name, names)}; available frames are {names}")
        # a link named like its joint gives two frames of that name (BODY and JOINT), and
        # getFrameId without a type refuses ("Several frames match"): prefer the body's
        matches = [i for i, f in enumerate(model.frames) if f.name == name]
        if len(matches) > 1:
            for kind in (pin.FrameType.BODY, pin.FrameType.OP_FRAME, pin.FrameType.JOINT,
                         pin.FrameType.FIXED_JOINT):
                typed = [i for i in matches if model.frames[i].type == kind]
                if len(typed) == 1:
                    return typed[0]
            raise DescriptionError(
                f"{what} names frame {name!r}, which {len(matches)} frames of the model bear "
                f"(types {[str(model.frames[i].type) for i in matches]}): rename one")
        return matches[0]

    def _frames(self, desc: MechanismDescription) -> None:
        model = self.model
        specs, cms, start = [], [], 0
        frame_ids = []
        for c in desc.closures:
            what = f"closure {c.name!r}"
            fa, fb = self._frame(c.frame_a, what), self._frame(c.frame_b, what)
            ja, jb = model.frames[fa].parentJoint, model.frames[fb].parentJoint
            if ja == jb:
                raise DescriptionError(
                    f"{what}: frames {c.frame_a!r} and {c.frame_b!r} are on the same rigid "
                    f"body (both move with joint {model.names[ja]!r}"
                    f"{', with the locked joints welded' if desc.locked_joints else ''}): "
                    "a closure must join two different bodies")
            rows = slice(start, start + c.size)
            start += c.size
            specs.append((c.size, fa, fb, rows))
            frame_ids.append((fa, fb))
            kind = pin.ContactType.CONTACT_3D if c.size == 3 else pin.ContactType.CONTACT_6D
            f1, f2 = model.frames[fa], model.frames[fb]
            cm = pin.RigidConstraintModel(kind, model, f1.parentJoint, f1.placement,
                                          f2.parentJoint, f2.placement, pin.ReferenceFrame.LOCAL)
            cm.name = c.name
            cms.append(cm)
        if not specs:
            raise DescriptionError("the sidecar names no closures: a tree needs no hexarot")
        self._closure_specs = tuple(specs)
        # frames a then frames b when every closure is a point (the residual's fast path)
        self._point_frames = (tuple(f for _, f, _, _ in specs) + tuple(f for _, _, f, _ in specs)
                              if all(k == 3 for k, *_ in specs) else None)
        self.closure_frame_ids = tuple(frame_ids)
        self.constraint_models = tuple(cms)
        self.n_closure_rows = start
        self._res_buf = np.empty(start)
        self.closure_names = tuple(c.name for c in desc.closures)
        #: (frame id, coordinates) of each task frame (several: a composite task)
        self._task_parts = (() if desc.task is None else tuple(
            (self._frame(p.frame, "the task"), p.coordinates) for p in desc.task.singles))
        self.task_frame_id = self._task_parts[0][0] if self._task_parts else None
        self._task_joints(desc)

    def _task_joints(self, desc: MechanismDescription) -> None:
        """The q and v indices of the task's ``joints`` (every part names them), else None:
        then the task is read off the state (:class:`~hexarot.core.description.Task`)."""
        self._task_q = self._task_v = self._task_rows = None
        parts = () if desc.task is None else desc.task.singles
        if not parts or not all(p.joints for p in parts):
            named = [p.frame for p in parts if p.joints]
            if named:
                raise DescriptionError(
                    f"the task names 'joints' for {named} but not for every frame: give them "
                    "for all or none")
            return
        iq, iv = [], []
        for p in parts:
            for name in p.joints:
                jid = joint_id(self.model, name, f"the task of frame {p.frame!r} ('joints')")
                j = self.model.joints[jid]
                if j.nq != 1 or j.nv != 1:
                    raise DescriptionError(
                        f"the task of frame {p.frame!r} names joint {name!r} in 'joints', "
                        f"which has nq={j.nq}, nv={j.nv}: only one-dof joints carry a "
                        "coordinate")
                iq.append(j.idx_q)
                iv.append(j.idx_v)
        self._task_q, self._task_v = np.array(iq), np.array(iv)
        rows = np.zeros((len(iv), self.model.nv))
        rows[np.arange(len(iv)), iv] = 1.0
        self._task_rows = rows

    def _actuators(self, desc: MechanismDescription) -> None:
        model = self.model
        act_q, act_v, cont = [], [], []
        if not desc.actuated_joints:
            raise DescriptionError("the sidecar names no actuated_joints")
        for name in desc.actuated_joints:
            jid = joint_id(model, name, "actuated_joints")
            kind = _joint_kind(model, jid)
            if kind not in ("revolute", "prismatic", "continuous"):
                raise DescriptionError(
                    f"actuated joint {name!r} is {kind} ({model.joints[jid].nv} dof); an "
                    "actuated joint must be a one-dof revolute or prismatic joint")
            act_q.append(model.joints[jid].idx_q)
            act_v.append(model.joints[jid].idx_v)
            cont.append(kind == "continuous")
        self._act_q = np.array(act_q, dtype=int)
        self._act_v = np.array(act_v, dtype=int)
        self._act_continuous = np.array(cont, dtype=bool)
        self._has_continuous = bool(self._act_continuous.any())
        self.actuated_v = self._act_v.copy()
        self.n_actuators = len(act_v)
        self.actuated_joints = tuple(desc.actuated_joints)
        self._passive_v = np.setdiff1d(np.arange(model.nv), self._act_v)

    def _reference(self, desc: MechanismDescription) -> np.ndarray:
        model = self.model
        q = pin.neutral(model)
        for name, value in desc.reference_configuration.items():
            jid = joint_id(model, name, "reference_configuration", "model")
            _set_joint(model, q, jid, value, "reference_configuration")
        motors = self._motors_of(q)
        self.q_reference = q
        try:
            return self.assemble(motors, q)
        except ClosureError as exc:
            if not desc.reference_configuration:
                # no reference given: an assembly near neutral with the motors free too (a
                # linkage's motors at 0 may not close it at all)
                try:
                    return self._far_solve(q, np.arange(model.nv), "assemble the reference")
                except ClosureError:
                    pass
            raise ClosureError(
                f"the reference configuration{' of ' + desc.name if desc.name else ''} cannot "
                f"be closed with the motors at {np.array2string(motors, precision=4)}: "
                f"residual reached {exc.residual:.3g}; give a reference_configuration nearer "
                "an assembly", residual=exc.residual) from exc

    #: how far the task's ``joints`` may differ from the frame's coordinates (m, rad) at the
    #: check's configurations: the frame's Euler angles carry a few eps of round-off per
    #: joint near the reference (|phi| far from pi/2), a wrong joint, axis or order an error
    #: of the order of the 0.3 perturbation; 1e-9 sits between, far from both
    TASK_JOINT_TOLERANCE = 1e-9

    def _check_task_joints(self) -> None:
        """The task's ``joints`` against its frame: coordinates and Jacobian at the reference
        and at three configurations drawn about it (seeded: a load is deterministic)."""
        if self._task_q is None:
            return
        angles, start = [], 0
        for p in self.task.singles:
            if p.coordinates == "pose":
                angles += [start + 3, start + 4, start + 5]
            start += p.size
        rng = np.random.default_rng(0)
        for k in range(4):
            dv = np.zeros(self.model.nv) if k == 0 else rng.uniform(-0.3, 0.3, self.model.nv)
            q = pin.integrate(self.model, self.q_reference, dv)
            frame = self._frame_task_coordinates(q)
            gap = self._task_q_of(q) - frame
            gap[angles] = (gap[angles] + np.pi) % (2 * np.pi) - np.pi  # (modulo 2 pi)
            jac_gap = self._task_rows - self._frame_task_jacobian(q)
            worst = max(float(np.abs(gap).max()), float(np.abs(jac_gap).max()))
            if not worst <= self.TASK_JOINT_TOLERANCE:
                i = int(np.argmax(np.maximum(np.abs(gap), np.abs(jac_gap).max(axis=1))))
                joints = [j for p in self.task.singles for j in p.joints]
                raise DescriptionError(
                    f"the task's 'joints' are not its frame's coordinates: joint "
                    f"{joints[i]!r} is {self._task_q_of(q)[i]:.6g} where the frame "
                    f"{self.task.singles[0].frame!r} gives {self.task.names[i]} = "
                    f"{frame[i]:.6g} (or its rate differs by {np.abs(jac_gap[i]).max():.3g});"
                    " name the joints of the frame's virtual chain in the order "
                    f"{list(self.task.names)}, or drop 'joints'")

    def _check_mobility(self) -> None:
        q = self.q_reference
        pin.computeJointJacobians(self.model, self.data, q)
        jc = self._closure_jacobian(q, True)
        s = self._selection()
        sv = np.linalg.svd(jc, compute_uv=False)
        rank = int(np.sum(sv > self.rank_rtol * max(sv[0], 1e-300))) if sv.size else 0
        self.closure_rank = rank
        self.mobility = self.model.nv - rank
        if self.mobility == 0:
            raise DescriptionError(
                f"the mechanism is over-constrained at the reference: its {self.model.nv} "
                f"dof are all fixed by the closures {list(self.closure_names)} (rank {rank})")
        #: motions with the motors locked: passive chains, or the task's idle motions
        rows = [jc, s] if self.task is None else [jc, s, self._task_jacobian(q, True)]
        self.idle_motions = int(_null_space(np.vstack(rows), self.rank_rtol).shape[1])
        self._task_checked: str | None = None

    def check_task(self, what: str = "a task-space computation",
                   single_frame: bool = False) -> None:
        """Raise unless the motors determine the task frame and it in turn sets them, at the
        reference: what a task-space law, task IK or the task-space dynamics need (a leg's
        foot or a biped's pelvis need not be such a task: the mechanism loads, simulates
        and is joint-space controlled without one). ``what`` names the caller in the
        message; ``single_frame``: it also needs the task to be one frame (a task-space
        law), not several. DescriptionError names the free directions; InvalidInputError
        when there is no task or several frames. Checked once; the result is kept."""
        if self.task is None:
            raise InvalidInputError(
                f"{what} needs a task, and {self.name or 'this mechanism'} has none: name "
                "one in the sidecar ('task': {'frame': ..., 'coordinates': 'pose' or "
                "'position'})")
        if single_frame and self.task.parts:
            raise InvalidInputError(
                f"{what} takes one task frame; {self.name!r} has {len(self.task.parts)} "
                f"({', '.join(p.frame for p in self.task.parts)})")
        if self._task_checked is None:
            self._task_checked = self._task_problem() or ""
        if self._task_checked:
            raise DescriptionError(f"{what}: {self._task_checked}")

    def _task_problem(self) -> str | None:
        """Why the task is not one the motors control (None if it is)."""
        q = self.q_reference
        pin.computeJointJacobians(self.model, self.data, q)
        jc = self._closure_jacobian(q, True)
        jt = self._task_jacobian(q, True)
        s = self._selection()
        names = self.task.names
        # task motions with the motors locked
        n_locked = _null_space(np.vstack([jc, s]), self.rank_rtol)
        free = jt @ n_locked if n_locked.size else np.zeros((len(names), 0))
        if free.size:
            u, sv, _ = np.linalg.svd(free)
            scale = max(1.0, float(np.max(np.abs(jt))))
            k = int(np.sum(sv > 1e-7 * scale))
            if k:
                dirs = "; ".join(_combination(u[:, i], names) for i in range(k))
                return (f"with the actuated joints {list(self.actuated_joints)} locked, the "
                        f"task frame {self.task.frame!r} can still move along {dirs}: the "
                        "motors do not determine the task (add actuators or closures)")
        # motor motions with the task held
        n_task = _null_space(np.vstack([jc, jt]), self.rank_rtol)
        if n_task.size:
            moving = s @ n_task
            u, sv, _ = np.linalg.svd(moving)
            k = int(np.sum(sv > 1e-7))
            if k:
                dirs = "; ".join(_combination(u[:, i], self.actuated_joints) for i in range(k))
                return (f"with the task frame {self.task.frame!r} held, the actuated joints "
                        f"can still move along {dirs}: those actuators do not control the "
                        "task")
        return None

    # ---- reports ------------------------------------------------------------------------
    def describe(self) -> str:
        """A table of the joints, closures, motors, mobility and task."""
        model, q = self.model, self.q_reference
        act = set(self.actuated_joints)
        urdf = self.description.urdf_path
        where = urdf.name if urdf.is_file() else f"{urdf.name} (generated in memory)"
        lines = [f"mechanism {self.name or '(unnamed)'}: {where}, "
                 f"nq = {model.nq}, nv = {model.nv}", "",
                 f"{'joint':<24} {'type':<12} {'nv':>3}  {'role':<9} {'reference':>10}"]
        for jid in range(1, model.njoints):
            j, name = model.joints[jid], model.names[jid]
            ref = f"{q[j.idx_q]:10.4f}" if j.nq == 1 else ""
            role = "actuated" if name in act else "passive"
            lines.append(f"{name:<24} {_joint_kind(model, jid):<12} {j.nv:>3}  {role:<9} {ref}")
        for name, value in self.description.locked_joints.items():
            lines.append(f"{name:<24} {'locked':<12} {0:>3}  {'locked':<9} {value:10.4f}")
        lines += ["", f"{'closure':<16} {'type':<9} {'frame_a':<20} {'frame_b':<20} rows"]
        for c in self.description.closures:
            lines.append(f"{c.name:<16} {c.type:<9} {c.frame_a:<20} {c.frame_b:<20} {c.size}")
        res = float(np.max(np.abs(self._closure_residual(q))))
        lines += ["", f"closure rows {self.n_closure_rows}, rank {self.closure_rank} at the "
                  f"reference (residual {res:.2g})",
                  f"motors ({self.n_actuators}): {', '.join(self.actuated_joints)}",
                  f"mobility {self.mobility} = nv {model.nv} - rank {self.closure_rank}"
                  + (f" ({self.mobility - self.idle_motions} + {self.idle_motions} idle "
                     "motions that move neither a motor nor the task)"
                     if self.idle_motions and self.task is not None else
                     f" ({self.mobility - self.idle_motions} + {self.idle_motions} motions "
                     "the motors leave free)" if self.idle_motions else ""),
                  "task: none (kinematics, dynamics and joint-space control need none)"
                  if self.task is None else
                  "task: " + ", ".join(f"frame {p.frame!r} {p.coordinates}"
                                       for p in self.task.singles)
                  + f" [{' '.join(self.task.names)}] = "
                  f"{np.array2string(self.task_coordinates(q), precision=4)}"]
        if self.task is None:
            return "\n".join(lines)
        problem = self._task_problem()
        if problem:
            lines.append(f"not a task the motors control: {problem}")
        sm = self.singularity(q)
        lines.append(f"singularity at the reference: serial sigma_min {sm.serial_sigma:.3g} "
                     f"(cond {sm.serial_condition:.3g}), parallel sigma_min "
                     f"{sm.parallel_sigma:.3g} (cond {sm.parallel_condition:.3g})")
        return "\n".join(lines)

    def __repr__(self) -> str:
        return (f"Mechanism({self.name!r}, nv={self.model.nv}, closures={len(self.closure_names)}"
                f", motors={self.n_actuators}, mobility={self.mobility}, "
                f"task={self._task_label()})")

    def _task_label(self) -> str:
        if self.task is None:
            return "none"
        return "+".join(f"{p.coordinates}@{p.frame}" for p in self.task.singles)

    @property
    def closure_row_names(self) -> tuple[str, ...]:
        """A name per closure residual row: ``closure.x`` ... (``.rx`` ... for frame_6d)."""
        axes = {3: ("x", "y", "z"), 6: ("x", "y", "z", "rx", "ry", "rz")}
        return tuple(f"{c.name}.{a}" for c in self.description.closures for a in axes[c.size])

    def named(self, values, kind: str = "v") -> dict[str, float]:
        """``values`` as a ``{name: value}`` table; ``kind`` says what they are: "q", "v"
        (also accelerations and joint torques), "closure" (residual rows, closure forces),
        "motors" or "task"."""
        names = {"q": self.q_names, "v": self.v_names, "closure": self.closure_row_names,
                 "motors": self.actuated_joints,
                 "task": () if self.task is None else self.task.names}
        if kind not in names:
            raise InvalidInputError(f"unknown kind {kind!r}; valid kinds are {list(names)}")
        x = self._vec(values, len(names[kind]), f"values ({kind})")
        return dict(zip(names[kind], (float(v) for v in x), strict=True))

    def configuration(self, values: Mapping[str, float], base=None) -> np.ndarray:
        """A q with the named one-dof joints set (others from ``base``, default the
        assembled reference). Not closed: pass it to assemble() as a guess."""
        q = self.q_reference.copy() if base is None else self._q(base).copy()
        for name, value in values.items():
            jid = joint_id(self.model, name, "configuration", "model")
            _set_joint(self.model, q, jid, float(value), "configuration")
        return q


def _combination(vec: np.ndarray, names) -> str:
    order = np.argsort(-np.abs(vec))
    vec = vec * np.sign(vec[order[0]])
    terms = [f"{vec[i]:+.3g} {names[i]}" for i in order if abs(vec[i]) > 1e-3]
    return " ".join(terms)


def _with_spherical_joints(model: pin.Model, names) -> pin.Model:
    """``model`` with each joint of ``names`` (one-dof placeholders of the URDF) replaced by
    a JointModelSpherical at the same placement, carrying the same body; every other joint,
    its limits, damping and friction, and every frame are copied in order (so joint and frame
    ids are unchanged)."""
    for name in names:
        if model.joints[joint_id(model, name, "spherical_joints")].nv != 1:
            raise DescriptionError(f"spherical_joints: {name!r} must be a one-dof placeholder "
                                   "joint in the URDF (revolute or prismatic)")
    new = pin.Model()
    new.name, new.gravity = model.name, model.gravity
    damping, friction = [], []
    for jid in range(1, model.njoints):
        j, name = model.joints[jid], model.names[jid]
        iq, iv = slice(j.idx_q, j.idx_q + j.nq), slice(j.idx_v, j.idx_v + j.nv)
        if name in names:
            nid = new.addJoint(model.parents[jid], pin.JointModelSpherical(),
                               model.jointPlacements[jid], name)
            damping += [0.0] * 3
            friction += [0.0] * 3
        else:
            nid = new.addJoint(model.parents[jid], j, model.jointPlacements[jid], name,
                               model.effortLimit[iv], model.velocityLimit[iv],
                               model.lowerPositionLimit[iq], model.upperPositionLimit[iq])
            damping += list(model.damping[iv])
            friction += list(model.friction[iv])
        new.appendBodyToJoint(nid, model.inertias[jid], pin.SE3.Identity())
    for f in list(model.frames)[1:]:  # (frame 0, the universe, exists already)
        new.addFrame(pin.Frame(f.name, f.parentJoint, f.parentFrame, f.placement, f.type,
                               f.inertia), False)
    new.damping, new.friction = np.array(damping), np.array(friction)
    return new


def load_mechanism(path: str | Path) -> Mechanism:
    """Load a mechanism from a sidecar (``hexarot-mechanism/2`` or ``hexarot-closures/1``)
    or a directory holding exactly one sidecar."""
    return Mechanism(read_description(path))
