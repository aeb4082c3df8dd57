"""MuJoCo MJCF for any closed-loop :class:`~hexarot.core.mechanism.Mechanism`: write and read.

**Writing** (:func:`mjcf_string`, :func:`write_mjcf`) builds the MJCF from the mechanism's
Pinocchio model (locked joints already removed), not through MuJoCo's URDF import, which
cannot remove locked joints, fuses fixed links and refuses massless moving links:

* every body sits where it is at the configuration ``q`` (default ``mech.q_reference``, the
  assembled reference) and every hinge/slide joint's ``ref`` is its value there, so ``qpos0``
  (what ``mj_resetData`` and a viewer start from) is the assembly, a hinge/slide's qpos is
  Pinocchio's joint value, and a keyframe ``nominal`` holds the same state;
* a body with no mass (Pinocchio ``mass == 0``) and one child joint is merged into its child:
  its joint becomes one more joint of the child body (MuJoCo composes the joints of a body in
  order), which keeps kinematics and dynamics exact. Any other massless moving body is
  refused (DescriptionError naming its joint) unless ``min_mass`` is given, which then gives
  it that mass and an inertia ``min_mass * (1 cm)^2`` (and changes the dynamics by that much);
* joints: revolute (also unbounded: a hinge whose qpos is the angle), prismatic (slide),
  spherical (``ball``; its qpos is the rotation relative to ``q``'s, see
  :func:`mujoco_state`), free-flyer on a root body (``freejoint``); other joint types are
  refused, naming the joint. A joint's range is written when the URDF bounds it, enforced
  only with ``joint_limits=True`` (hexarot's dynamics has no limit constraint);
* ``free_body`` names a root body whose joints, a chain of massless links merged into it
  (six one-dof joints spanning every motion, like a 6-DOF pose chain), become one
  ``<freejoint name="<body>_free">``: its qpos is the body's world pose, and the dynamics
  are the same (the chain has no mass); :func:`mujoco_state` maps onto it, and back
  (:func:`pinocchio_state`) is refused since that needs the chain's inverse kinematics;
* every closure frame and the task frame is a ``site`` named as the frame; ``point_3d`` ->
  ``<connect site1 site2>``, ``frame_6d`` -> ``<weld site1 site2>``, named as the closure,
  ``solref = (2 timestep, 1)`` (MuJoCo's stiffest safe time constant) and ``solimp`` 0.9999;
* each actuated joint gets ``<motor gear="...">`` with the motor's gear ratio (ctrl = the
  motor torque, the joint sees gear x ctrl), ``ctrlrange`` = the URDF effort limit (the
  joint's) over the gear (or ``torque_limit``, the motor's);
* every URDF visual (box, cylinder, sphere, capsule, mesh file) is a ``geom`` of its body,
  in group 1, colliding with nothing (``contype = conaffinity = 0``) and weighing nothing
  (``inertiafromgeom="false"``: the bodies' inertias are the URDF's ``<inertial>``), with the
  URDF material's colour; a mesh becomes an ``<asset><mesh>`` of its file (absolute path);
* a one-dof joint's drive train (:mod:`hexarot.core.drive_train`) is written as its
  ``armature``, ``damping``, ``stiffness`` and ``springref`` (MuJoCo's qpos of an exported
  hinge is Pinocchio's q); gravity is Pinocchio's; contacts are off; friction is not
  modelled;
* ``<custom><text name="hexarot_task">`` records the task (``frame coordinates``, then the
  task's ``joints`` if it names them), if there is one, so that :func:`read_mjcf` gets it
  back.

**Reading** (:func:`read_mjcf`) compiles the MJCF with MuJoCo (so defaults, classes, angle
units and Euler conventions are MuJoCo's own), writes the compiled tree as a URDF beside it
and returns the :class:`~hexarot.core.description.MechanismDescription` of that URDF:

* hinge and slide joints become revolute/prismatic URDF joints whose value is the MJCF qpos
  (``ref`` is folded into the joint origin); a body with several joints becomes a chain
  with massless intermediate links ``<joint>__link``; a free joint on a root body becomes a
  URDF ``floating`` joint; a ball joint becomes a one-dof placeholder listed in
  ``spherical_joints`` (built as Pinocchio's JointModelSpherical: one quaternion);
* every named site becomes a fixed link of that name, so sites are frames;
* ``<connect site1 site2>`` -> point_3d closure between the two site frames;
  ``<connect body1 body2 anchor>`` -> point_3d between the frames ``<eq>_a`` (the anchor, on
  body1) and ``<eq>_b`` (on body2, where the anchor is at qpos0: MuJoCo's own definition),
  ``<eq>`` being the equality's name or ``connect<i>``; every other equality (weld, joint,
  tendon, distance, flex) -> DescriptionError naming it;
* actuators with a joint transmission -> actuated_joints in actuator order, their gear
  ratios -> ``gear`` (ctrl = the motor torque); the URDF effort limit is
  ``|ctrlrange| * gear``;
* hinge and slide joints' ``armature``, ``damping``, ``stiffness`` and ``springref`` ->
  ``joint_dynamics`` (a free joint's are not read);
* the task comes from the ``task`` argument or the ``hexarot_task`` custom text (else none);
  the reference configuration from the keyframe ``keyframe`` (default ``nominal``, else
  qpos0).

``mujoco`` is imported only by the functions that need it (read_mjcf, load_mjcf).
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pinocchio as pin

from ..core.description import (
    TASK_COORDINATES,
    Closure,
    MechanismDescription,
    Task,
)
from ..errors import DescriptionError, InvalidInputError
from .generated import _atomic_write, write_generated_urdf

__all__ = ["mjcf_string", "write_mjcf", "read_mjcf", "mujoco_state", "pinocchio_state",
           "mujoco_acceleration", "load_mjcf", "CLOSURE_SOLIMP", "TASK_TEXT"]

#: solimp of the closures: impedance 0.9999 over the whole range (MuJoCo's maximum is 1)
CLOSURE_SOLIMP = (0.9999, 0.9999, 0.001, 0.5, 2.0)
#: name of the custom text that records the task
TASK_TEXT = "hexarot_task"
_INTEGRATORS = ("RK4", "implicit", "implicitfast", "Euler")
_AXES = {"X": (1.0, 0.0, 0.0), "Y": (0.0, 1.0, 0.0), "Z": (0.0, 0.0, 1.0)}


def _fmt(values) -> str:
    return " ".join(repr(round(float(v), 15) + 0.0) for v in np.ravel(values))  # no "-0.0"


def _quat_wxyz(rotation: np.ndarray) -> np.ndarray:
    q = pin.Quaternion(np.asarray(rotation))
    q.normalize()
    return np.array([q.w, q.x, q.y, q.z])


# ---- writing --------------------------------------------------------------------------------
def _joint_spec(model: pin.Model, jid: int) -> tuple[str, np.ndarray | None]:
    """MuJoCo joint type and axis (joint frame) of Pinocchio joint ``jid``."""
    j = model.joints[jid]
    short = j.shortname()
    if short in ("JointModelRX", "JointModelRY", "JointModelRZ", "JointModelRUBX",
                 "JointModelRUBY", "JointModelRUBZ"):
        return "hinge", np.array(_AXES[short[-1]])
    if short in ("JointModelRevoluteUnaligned", "JointModelRevoluteUnboundedUnaligned"):
        return "hinge", np.asarray(j.extract().axis, dtype=float)
    if short in ("JointModelPX", "JointModelPY", "JointModelPZ"):
        return "slide", np.array(_AXES[short[-1]])
    if short == "JointModelPrismaticUnaligned":
        return "slide", np.asarray(j.extract().axis, dtype=float)
    if short == "JointModelSpherical":
        return "ball", None
    if short == "JointModelFreeFlyer":
        return "free", None
    raise DescriptionError(
        f"joint {model.names[jid]!r} is a {short.removeprefix('JointModel')} joint, which the "
        "MJCF writer does not export; it exports revolute, prismatic, spherical and "
        "free-flyer joints")


def _hinge_value(model: pin.Model, jid: int, q: np.ndarray) -> float:
    j = model.joints[jid]
    if j.nq == 2:  # unbounded revolute: (cos, sin)
        return float(math.atan2(q[j.idx_q + 1], q[j.idx_q]))
    return float(q[j.idx_q])


@dataclass
class _Body:
    name: str
    joint: int  # the Pinocchio joint whose body this is
    placement: pin.SE3  # in the parent MJCF body's frame
    joints: list[tuple[int, pin.SE3]]  # (Pinocchio joint, its frame in this body's frame)
    children: list[_Body] = field(default_factory=list)


def _body_name(model: pin.Model, jid: int) -> str:
    for f in model.frames:
        if f.type == pin.FrameType.BODY and f.parentJoint == jid:
            return f.name
    return model.names[jid]


def _bodies(model: pin.Model, li_mi, site_joints: set[int], min_mass) -> list[_Body]:
    children: dict[int, list[int]] = {j: [] for j in range(model.njoints)}
    for j in range(1, model.njoints):
        children[model.parents[j]].append(j)

    def massless(j: int) -> bool:
        return model.inertias[j].mass <= 0.0

    def build(j: int, pending: list[tuple[int, pin.SE3]]) -> _Body:
        chain = [*pending, (j, pin.SE3(li_mi[j]))]
        if massless(j) and min_mass is None:
            kind, _ = _joint_spec(model, j)
            if len(children[j]) == 1 and j not in site_joints and kind != "free":
                return build(children[j][0], chain)
            why = (f"{len(children[j])} child joints" if len(children[j]) != 1 else
                   "a closure or task frame on it" if j in site_joints else "a free joint")
            raise DescriptionError(
                f"the link moved by joint {model.names[j]!r} has no mass and {why}: MuJoCo "
                "refuses massless moving bodies and it cannot be merged into a single child; "
                "give it a mass in the URDF, or pass min_mass (kg) to give it a small one")
        placement = pin.SE3.Identity()
        for _, m in chain:
            placement = placement * m
        joints, to_body = [], pin.SE3.Identity()  # frame of joint k -> the body frame
        for k, m in reversed(chain):
            joints.append((k, to_body.inverse()))
            to_body = m * to_body
        body = _Body(_body_name(model, j), j, placement, list(reversed(joints)))
        body.children = [build(c, []) for c in children[j]]
        return body

    return [build(c, []) for c in children[0]]


def _visuals(mech) -> dict[int, list]:
    """The URDF's visual GeometryObjects by parent joint (none when the URDF has no visual)."""
    try:
        gm = pin.buildGeomFromUrdfString(mech.model, mech.urdf, pin.GeometryType.VISUAL,
                                         package_dirs=[str(mech.description.urdf_path.parent)])
    except (RuntimeError, ValueError) as exc:
        raise DescriptionError(f"cannot read the URDF's visual geometry: {exc}") from exc
    out: dict[int, list] = {}
    for g in gm.geometryObjects:
        out.setdefault(int(g.parentJoint), []).append(g)
    return out


def _geom_attrs(g, pose: pin.SE3, assets: ET.Element) -> dict[str, str] | None:
    """MJCF attributes of the visual ``g`` at ``pose`` in its body (None: a shape MJCF has no
    primitive for and that is no mesh file)."""
    shape, kind = g.geometry, type(g.geometry).__name__
    if kind == "Box":
        attrs = {"type": "box", "size": _fmt(shape.halfSide)}
    elif kind == "Cylinder":
        attrs = {"type": "cylinder", "size": _fmt([shape.radius, shape.halfLength])}
    elif kind == "Capsule":
        attrs = {"type": "capsule", "size": _fmt([shape.radius, shape.halfLength])}
    elif kind == "Sphere":
        attrs = {"type": "sphere", "size": _fmt([shape.radius])}
    elif g.meshPath and Path(g.meshPath).is_file():
        mesh = f"mesh_{len(assets)}"
        ET.SubElement(assets, "mesh", name=mesh, file=str(Path(g.meshPath).resolve()),
                      scale=_fmt(g.meshScale))
        attrs = {"type": "mesh", "mesh": mesh}
    else:
        return None
    rgba = " ".join(f"{c:.4g}" for c in np.clip(np.asarray(g.meshColor, float), 0.0, 1.0))
    attrs.update(name=g.name, pos=_fmt(pose.translation), quat=_fmt(_quat_wxyz(pose.rotation)),
                 rgba=rgba, group="1", contype="0", conaffinity="0")
    return attrs


def _free_chain(model: pin.Model, data: pin.Data, body: _Body) -> None:
    """Refuse ``body`` as a ``free_body`` unless its joints are six one-dof joints under the
    world that move it in every direction (its frame's Jacobian on them has rank 6)."""
    kinds = [_joint_spec(model, k)[0] for k, _ in body.joints]
    jac = pin.getJointJacobian(model, data, body.joint, pin.ReferenceFrame.LOCAL)
    cols = [model.joints[k].idx_v for k, _ in body.joints]
    if (len(kinds) != 6 or not set(kinds) <= {"hinge", "slide"}
            or np.linalg.matrix_rank(jac[:, cols]) != 6):
        raise DescriptionError(
            f"free_body {body.name!r}: its joints {[model.names[k] for k, _ in body.joints]} "
            "are not six one-dof joints spanning every motion of the body, which one "
            "freejoint could replace")


def _check_options(timestep, integrator, torque_limit, min_mass, position_kp=None,
                   position_kv=None):
    if not isinstance(timestep, (int, float)) or not math.isfinite(timestep) or timestep <= 0:
        raise InvalidInputError(f"timestep must be a positive number of seconds, got "
                                f"{timestep!r}")
    if integrator not in _INTEGRATORS:
        raise InvalidInputError(f"unknown MuJoCo integrator {integrator!r}; valid ones are "
                                f"{list(_INTEGRATORS)}")
    for name, value in (("torque_limit", torque_limit), ("min_mass", min_mass),
                        ("position_kp", position_kp), ("position_kv", position_kv)):
        if value is not None and (isinstance(value, bool) or not isinstance(value, (int, float))
                                  or not math.isfinite(value) or value <= 0):
            raise InvalidInputError(f"{name} must be a positive number, got {value!r}")


def mjcf_string(mech, q=None, timestep: float = 1.0e-4, integrator: str = "RK4",
                torque_limit: float | None = None, min_mass: float | None = None,
                model_name: str | None = None, joint_limits: bool = False,
                free_body: str | None = None, position_kp: float | None = None,
                position_kv: float | None = None) -> str:
    """The MJCF of ``mech`` compiled at ``q`` (default the assembled reference); see the
    module docstring for what is written and why.

    Args:
        mech: a :class:`~hexarot.core.mechanism.Mechanism`.
        q: Pinocchio configuration (nq) at which bodies are placed and ``ref`` is taken;
            should close the loops (``mech.assemble``), since ``qpos0`` is this state.
        timestep: s; the closures' time constant is twice this.
        integrator: MuJoCo integrator (RK4, implicit, implicitfast, Euler).
        torque_limit: N m or N for every motor's ctrlrange; default the URDF effort limit.
        min_mass: kg given to massless links that cannot be merged (default: refuse them).
        model_name: the ``<mujoco model>``; default the mechanism's name.
        joint_limits: enforce the URDF's joint ranges in MuJoCo (written either way); off
            by default, like hexarot's dynamics.
        free_body: a root body whose merged six-joint chain becomes one freejoint
            ``<body>_free`` (default: none).
        position_kp, position_kv: also write a servo-style ``<position>`` actuator
            ``<motor>_servo`` per motor (N m/rad and N m s/rad, at the joint, after the
            torque motors; ctrl = the commanded angle, ctrlrange the joint's limits,
            forcerange its effort limit), as a hobby servo holds its reading; default none.
    """
    _check_options(timestep, integrator, torque_limit, min_mass, position_kp, position_kv)
    if position_kv is not None and position_kp is None:
        raise InvalidInputError("position_kv (--servo-kv) is the servo actuators' damping: "
                                "give their stiffness position_kp (--servo-kp) too")
    model = mech.model
    q = mech.q_reference.copy() if q is None else mech._q(q).copy()
    data = model.createData()
    pin.forwardKinematics(model, data, q)
    desc = mech.description
    frame_ids = sorted({*(f for pair in mech.closure_frame_ids for f in pair),
                        *(f for f, _ in mech._task_parts)})
    sites_of: dict[int, list[int]] = {}
    for f in frame_ids:
        sites_of.setdefault(model.frames[f].parentJoint, []).append(f)
    bodies = _bodies(model, data.liMi, set(sites_of) - {0}, min_mass)
    if free_body is not None:
        free = [b for b in bodies if b.name == free_body]
        if not free:
            raise InvalidInputError(f"free_body {free_body!r} is not a body under the world; "
                                    f"those are {[b.name for b in bodies]}")
        pin.computeJointJacobians(model, data, q)
        _free_chain(model, data, free[0])

    root = ET.Element("mujoco", model=model_name or mech.name or "mechanism")
    root.append(ET.Comment(f" Generated by hexarot.formats.mjcf from {desc.urdf_path.name} "
                           "and its closures; qpos0 is the assembled configuration. "))
    ET.SubElement(root, "compiler", angle="radian", autolimits="true", inertiafromgeom="false")
    opt = ET.SubElement(root, "option", timestep=_fmt([timestep]), integrator=integrator,
                        gravity=_fmt(model.gravity.linear), cone="elliptic", solver="Newton",
                        tolerance="1e-12", iterations="200")
    ET.SubElement(opt, "flag", contact="disable")
    default = ET.SubElement(root, "default")
    ET.SubElement(default, "site", size="0.01", rgba="1 0 0 1", group="3")
    if desc.task is not None and not desc.task.parts:  # (one task frame: the text reads it)
        custom = ET.SubElement(root, "custom")
        ET.SubElement(custom, "text", name=TASK_TEXT,
                      data=" ".join([desc.task.frame, desc.task.coordinates,
                                     *desc.task.joints]))

    qpos0: list[float] = []
    visuals = _visuals(mech)
    assets = ET.SubElement(root, "asset")

    def add_sites(el: ET.Element, jid: int, frame: pin.SE3) -> None:
        for f in sites_of.get(jid, []):
            m = frame * model.frames[f].placement
            ET.SubElement(el, "site", name=model.frames[f].name, pos=_fmt(m.translation),
                          quat=_fmt(_quat_wxyz(m.rotation)))
        for g in visuals.get(jid, []):
            attrs = _geom_attrs(g, frame * g.placement, assets)
            if attrs is not None:
                ET.SubElement(el, "geom", **attrs)

    def emit(parent: ET.Element, body: _Body) -> None:
        el = ET.SubElement(parent, "body", name=body.name, pos=_fmt(body.placement.translation),
                           quat=_fmt(_quat_wxyz(body.placement.rotation)))
        inertia = model.inertias[body.joint]
        mass, lever, rot = float(inertia.mass), inertia.lever, inertia.inertia
        if mass <= 0.0:  # only with min_mass (else _bodies refused it)
            mass, lever, rot = min_mass, np.zeros(3), np.eye(3) * min_mass * 1e-4
        ET.SubElement(el, "inertial", pos=_fmt(lever), mass=_fmt([mass]), fullinertia=_fmt(
            [rot[0, 0], rot[1, 1], rot[2, 2], rot[0, 1], rot[0, 2], rot[1, 2]]))
        chain_free = body.name == free_body  # a root body, checked by _free_chain
        if chain_free:
            ET.SubElement(el, "freejoint", name=f"{free_body}_free")
            m = data.oMi[body.joint]
            qpos0.extend([*m.translation, *_quat_wxyz(m.rotation)])
        for k, frame in () if chain_free else body.joints:
            kind, axis = _joint_spec(model, k)
            name = model.names[k]
            if kind == "free":
                if parent.tag != "worldbody" or len(body.joints) != 1:
                    raise DescriptionError(
                        f"free-flyer joint {name!r} must be the only joint of a body under the "
                        "world to be an MJCF freejoint")
                ET.SubElement(el, "freejoint", name=name)
                m = data.oMi[k]
                qpos0.extend([*m.translation, *_quat_wxyz(m.rotation)])
                continue
            attrs = {"name": name, "type": kind, "pos": _fmt(frame.translation)}
            if kind == "ball":
                qpos0.extend([1.0, 0.0, 0.0, 0.0])  # the rotation relative to q's
            else:
                value = _hinge_value(model, k, q)
                attrs.update(axis=_fmt(frame.rotation @ axis), ref=_fmt([value]))
                iq = model.joints[k].idx_q
                lo, hi = model.lowerPositionLimit[iq], model.upperPositionLimit[iq]
                if model.joints[k].nq == 1 and np.isfinite(lo) and np.isfinite(hi) and lo < hi:
                    attrs.update(range=_fmt([lo, hi]),
                                 limited="true" if joint_limits else "false")
                attrs.update(_drive_attrs(mech, k))
                qpos0.append(value)
            ET.SubElement(el, "joint", **attrs)
        for k, frame in body.joints:
            add_sites(el, k, frame)
        for child in body.children:
            emit(el, child)

    world = ET.SubElement(root, "worldbody")
    add_sites(world, 0, pin.SE3.Identity())
    for body in bodies:
        emit(world, body)

    if not len(assets):
        root.remove(assets)
    eq = ET.SubElement(root, "equality")
    solref, solimp = _fmt([2.0 * timestep, 1.0]), _fmt(CLOSURE_SOLIMP)
    for c, (fa, fb) in zip(desc.closures, mech.closure_frame_ids, strict=True):
        ET.SubElement(eq, "connect" if c.type == "point_3d" else "weld", name=c.name,
                      site1=model.frames[fa].name, site2=model.frames[fb].name, solref=solref,
                      solimp=solimp)

    act = ET.SubElement(root, "actuator")
    for name, iv, gear in zip(mech.actuated_joints, mech.actuated_v, mech.drive.gear,
                              strict=True):
        # (ctrl is the motor torque; the URDF's effort limit is the joint's, gear x ctrl)
        effort = (model.effortLimit[iv] / abs(gear) if torque_limit is None
                  else float(torque_limit))
        attrs = {"name": name, "joint": name, "gear": "1" if gear == 1.0 else _fmt([gear])}
        if np.isfinite(effort) and effort > 0:
            attrs["ctrlrange"] = _fmt([-effort, effort])
        ET.SubElement(act, "motor", **attrs)
    if position_kp is not None:
        for name, iq, iv in zip(mech.actuated_joints, mech._act_q, mech.actuated_v,
                                strict=True):
            attrs = {"name": f"{name}_servo", "joint": name, "kp": _fmt([position_kp])}
            if position_kv is not None:
                attrs["kv"] = _fmt([position_kv])
            lo, hi = model.lowerPositionLimit[iq], model.upperPositionLimit[iq]
            if np.isfinite(lo) and np.isfinite(hi) and lo < hi:
                attrs["ctrlrange"] = _fmt([lo, hi])
            # (a servo gives no more than its motor: the joint's effort limit)
            effort = model.effortLimit[iv]
            if np.isfinite(effort) and effort > 0:
                attrs["forcerange"] = _fmt([-effort, effort])
            ET.SubElement(act, "position", **attrs)

    ET.SubElement(ET.SubElement(root, "keyframe"), "key", name="nominal", qpos=_fmt(qpos0))
    ET.indent(root, space="  ")
    return ET.tostring(root, encoding="unicode") + "\n"


def _drive_attrs(mech, jid: int) -> dict[str, str]:
    """A one-dof joint's armature, damping and spring (:mod:`hexarot.core.drive_train`) as
    MJCF joint attributes (MuJoCo's qpos of an exported hinge is Pinocchio's q, so springref
    is the same number)."""
    drive, iv = mech.drive, mech.model.joints[jid].idx_v
    out = {}
    if drive.armature[iv]:
        out["armature"] = _fmt([drive.armature[iv]])
    if drive.damping[iv]:
        out["damping"] = _fmt([drive.damping[iv]])
    springs = np.flatnonzero(drive.spring_v == iv)
    if springs.size:
        out["stiffness"] = _fmt([drive.stiffness[springs[0]]])
        out["springref"] = _fmt([drive.springref[springs[0]]])
    return out


def write_mjcf(mech, path, q=None, **options) -> Path:
    """Write :func:`mjcf_string` (same options) to ``path``; returns the path."""
    return _atomic_write(Path(path), mjcf_string(mech, q, **options))


# ---- state mapping --------------------------------------------------------------------------
def _mj_joints(mech, mj_model):
    """(Pinocchio joint id, MuJoCo joint id, kind) for every MuJoCo joint, matched by name; a
    freejoint written for a ``free_body`` chain is (its body's joint, its id, ``"chain"``)."""
    import mujoco

    model = mech.model
    out, missing = [], set()
    for jid in range(1, model.njoints):
        mj = mujoco.mj_name2id(mj_model, mujoco.mjtObj.mjOBJ_JOINT, model.names[jid])
        if mj < 0:
            missing.add(jid)
        else:
            out.append((jid, mj, _joint_spec(model, jid)[0]))
    for mj in range(mj_model.njnt):  # a freejoint standing for the joints from the world
        if mj_model.jnt_type[mj] != mujoco.mjtJoint.mjJNT_FREE:
            continue
        body = mj_model.body(int(mj_model.jnt_bodyid[mj])).name
        for jb in [j for j in missing if _body_name(model, j) == body]:
            chain, j = set(), jb
            while j != 0:
                chain.add(j)
                j = model.parents[j]
            if chain <= missing:
                missing -= chain
                out.append((jb, mj, "chain"))
    if missing:
        raise InvalidInputError(f"the MuJoCo model has no joint {model.names[min(missing)]!r}: "
                                "not an export of this mechanism")
    if len(out) != mj_model.njnt:
        raise InvalidInputError(f"the MuJoCo model has {mj_model.njnt} joints, the mechanism "
                                f"{len(out)}: not an export of this mechanism")
    return out


def _chain_data(mech, joints, q, v, a=None):
    """Pinocchio's kinematics at (q, v[, a]) when a freejoint stands for a chain, else None."""
    if not any(kind == "chain" for _, _, kind in joints):
        return None
    data = mech.model.createData()
    if a is None:
        pin.forwardKinematics(mech.model, data, q, v)
    else:
        pin.forwardKinematics(mech.model, data, q, v, a)
    return data


def mujoco_state(mech, mj_model, q, v=None, q_export=None):
    """MuJoCo ``(qpos, qvel)`` of the Pinocchio state ``(q, v)`` for a model from
    :func:`mjcf_string`; joints matched by name. ``q_export`` is the configuration the model
    was written at (default ``mech.q_reference``), needed only for ball joints (their qpos is
    the rotation relative to it). Free joints: qvel's linear part is in world axes (MuJoCo),
    Pinocchio's in the body's."""
    model = mech.model
    q = mech._q(q)
    v = np.zeros(model.nv) if v is None else mech._v(v)
    q_exp = mech.q_reference if q_export is None else mech._q(q_export)
    qpos = np.array(mj_model.qpos0, dtype=float)
    qvel = np.zeros(mj_model.nv)
    joints = _mj_joints(mech, mj_model)
    data = _chain_data(mech, joints, q, v)
    for jid, mj, kind in joints:
        j = model.joints[jid]
        a, d = int(mj_model.jnt_qposadr[mj]), int(mj_model.jnt_dofadr[mj])
        if kind in ("hinge", "slide"):
            qpos[a] = _hinge_value(model, jid, q)
            qvel[d] = v[j.idx_v]
        elif kind == "chain":  # the body's world pose; MuJoCo's free qvel from its twist
            m, twist = data.oMi[jid], data.v[jid]
            qpos[a: a + 3], qpos[a + 3: a + 7] = m.translation, _quat_wxyz(m.rotation)
            qvel[d: d + 3], qvel[d + 3: d + 6] = m.rotation @ twist.linear, twist.angular
        elif kind == "ball":
            r0 = pin.Quaternion(q_exp[j.idx_q + 3], *q_exp[j.idx_q: j.idx_q + 3])
            r = pin.Quaternion(q[j.idx_q + 3], *q[j.idx_q: j.idx_q + 3])
            rel = r0.inverse() * r
            qpos[a: a + 4] = (rel.w, rel.x, rel.y, rel.z)
            qvel[d: d + 3] = v[j.idx_v: j.idx_v + 3]
        else:  # free
            qpos[a: a + 3] = q[j.idx_q: j.idx_q + 3]
            x, y, z, w = q[j.idx_q + 3: j.idx_q + 7]
            qpos[a + 3: a + 7] = (w, x, y, z)
            rot = pin.Quaternion(w, x, y, z).toRotationMatrix()
            qvel[d: d + 3] = rot @ v[j.idx_v: j.idx_v + 3]
            qvel[d + 3: d + 6] = v[j.idx_v + 3: j.idx_v + 6]
    return qpos, qvel


def mujoco_acceleration(mech, mj_model, q, v, a) -> np.ndarray:
    """MuJoCo ``qacc`` of the Pinocchio acceleration ``a`` at ``(q, v)`` (free joints:
    ``R (a_lin + w x v_lin)`` for the world-axes linear part)."""
    model = mech.model
    q, v, a = mech._q(q), mech._v(v), mech._v(a, "a")
    qacc = np.zeros(mj_model.nv)
    joints = _mj_joints(mech, mj_model)
    data = _chain_data(mech, joints, q, v, a)
    for jid, mj, kind in joints:
        j, d = model.joints[jid], int(mj_model.jnt_dofadr[mj])
        if kind == "chain":
            twist, acc, rot = data.v[jid], data.a[jid], data.oMi[jid].rotation
            qacc[d: d + 3] = rot @ (acc.linear + np.cross(twist.angular, twist.linear))
            qacc[d + 3: d + 6] = acc.angular
            continue
        n = j.nv
        qacc[d: d + n] = a[j.idx_v: j.idx_v + n]
        if kind == "free":
            x, y, z, w = q[j.idx_q + 3: j.idx_q + 7]
            rot = pin.Quaternion(w, x, y, z).toRotationMatrix()
            lin, ang = v[j.idx_v: j.idx_v + 3], v[j.idx_v + 3: j.idx_v + 6]
            qacc[d: d + 3] = rot @ (a[j.idx_v: j.idx_v + 3] + np.cross(ang, lin))
    return qacc


def pinocchio_state(mech, mj_model, qpos, qvel=None, q_export=None):
    """The Pinocchio ``(q, v)`` of MuJoCo's ``(qpos, qvel)``: the inverse of
    :func:`mujoco_state` (not for a ``free_body`` export: that needs the chain's inverse
    kinematics)."""
    model = mech.model
    qpos = np.asarray(qpos, dtype=float)
    qvel = np.zeros(mj_model.nv) if qvel is None else np.asarray(qvel, dtype=float)
    q_exp = mech.q_reference if q_export is None else mech._q(q_export)
    q, v = pin.neutral(model), np.zeros(model.nv)
    joints = _mj_joints(mech, mj_model)
    for jid, mj, kind in joints:
        if kind == "chain":
            raise InvalidInputError(
                f"MuJoCo's joint {mj_model.joint(mj).name!r} stands for the chain of joints up "
                f"to {model.names[jid]!r} (a free_body export): its qpos cannot be mapped back "
                "to them; export without free_body")
    for jid, mj, kind in joints:
        j = model.joints[jid]
        a, d = int(mj_model.jnt_qposadr[mj]), int(mj_model.jnt_dofadr[mj])
        if kind in ("hinge", "slide"):
            if j.nq == 2:
                q[j.idx_q: j.idx_q + 2] = (math.cos(qpos[a]), math.sin(qpos[a]))
            else:
                q[j.idx_q] = qpos[a]
            v[j.idx_v] = qvel[d]
        elif kind == "ball":
            r0 = pin.Quaternion(q_exp[j.idx_q + 3], *q_exp[j.idx_q: j.idx_q + 3])
            r = r0 * pin.Quaternion(*qpos[a: a + 4])
            q[j.idx_q: j.idx_q + 4] = (r.x, r.y, r.z, r.w)
            v[j.idx_v: j.idx_v + 3] = qvel[d: d + 3]
        else:
            w, x, y, z = qpos[a + 3: a + 7]
            q[j.idx_q: j.idx_q + 7] = (*qpos[a: a + 3], x, y, z, w)
            rot = pin.Quaternion(w, x, y, z).toRotationMatrix()
            v[j.idx_v: j.idx_v + 3] = rot.T @ qvel[d: d + 3]
            v[j.idx_v + 3: j.idx_v + 6] = qvel[d + 3: d + 6]
    return q, v


# ---- reading --------------------------------------------------------------------------------
def _xyz_rpy(m: pin.SE3) -> dict[str, str]:
    return {"xyz": _fmt(m.translation), "rpy": _fmt(pin.rpy.matrixToRpy(m.rotation))}


def _se3(pos, quat_wxyz) -> pin.SE3:
    w, x, y, z = (float(c) for c in quat_wxyz)
    return pin.SE3(pin.Quaternion(w, x, y, z).normalized().toRotationMatrix(),
                   np.asarray(pos, dtype=float))


def _motion(kind: str, axis: np.ndarray, value: float) -> pin.SE3:
    if kind == "hinge":
        return pin.SE3(pin.AngleAxis(value, axis).toRotationMatrix(), np.zeros(3))
    return pin.SE3(np.eye(3), axis * value)


def _text(mj_model, name: str) -> str | None:
    import mujoco

    i = mujoco.mj_name2id(mj_model, mujoco.mjtObj.mjOBJ_TEXT, name)
    if i < 0:
        return None
    adr, size = int(mj_model.text_adr[i]), int(mj_model.text_size[i])
    return bytes(mj_model.text_data[adr: adr + size]).split(b"\0")[0].decode()


def _name(mj_model, obj, i: int) -> str:
    import mujoco

    return mujoco.mj_id2name(mj_model, obj, i) or ""


def _joint_drive(m, jid: int) -> dict[str, float]:
    """A hinge or slide joint's armature, damping, stiffness and springref (the nonzero
    ones; springref with a spring)."""
    dof, qadr = int(m.jnt_dofadr[jid]), int(m.jnt_qposadr[jid])
    params = {"armature": float(m.dof_armature[dof]), "damping": float(m.dof_damping[dof]),
              "stiffness": float(m.jnt_stiffness[jid])}
    params = {k: v for k, v in params.items() if v}
    if "stiffness" in params:
        params["springref"] = float(m.qpos_spring[qadr])
    return params


def _task_of(task, mj_model, path: Path) -> Task | None:
    if task is None:
        text = _text(mj_model, TASK_TEXT)
        if text is None:
            return None  # (no task: task-space laws and task IK ask for one)
        parts = text.split()
        coords = parts[1] if len(parts) > 1 else "pose"
        joints = tuple(parts[2:])
        if coords not in TASK_COORDINATES or (joints and len(joints) !=
                                               len(TASK_COORDINATES[coords])):
            raise DescriptionError(
                f"{path}: the {TASK_TEXT} text {text!r} is not 'frame coordinates [one joint "
                f"per coordinate]'; valid coordinates are {sorted(TASK_COORDINATES)}")
        return Task(parts[0], coords, joints=joints)
    if isinstance(task, Task):
        return task
    if isinstance(task, str):
        return Task(task, "pose")
    frame, coords = task
    if coords not in TASK_COORDINATES:
        raise DescriptionError(f"task coordinates {coords!r}: valid values are "
                               f"{sorted(TASK_COORDINATES)}")
    return Task(str(frame), coords)


def read_mjcf(path, task=None, urdf_path=None, name: str | None = None,
              keyframe: str = "nominal") -> MechanismDescription:
    """A mechanism description from an MJCF whose ``<equality><connect>`` close the loops;
    writes the tree as a URDF at ``urdf_path`` (default ``<mjcf stem>.mjcf.urdf`` in hexarot's
    cache, :mod:`hexarot.formats.generated`: never beside the user's file).
    See the module docstring for the mapping. ``task``: a Task, ``(frame, coordinates)`` or a
    frame name (pose); default the file's ``hexarot_task`` text, else no task. ``keyframe``:
    the key whose qpos is the reference configuration (default "nominal", else qpos0 when the
    file has no key of that name; another name must exist). Load the result with
    ``Mechanism(desc)``."""
    import mujoco

    path = Path(path)
    if not path.is_file():
        raise DescriptionError(f"no such MJCF file: {path}")
    try:
        m = mujoco.MjModel.from_xml_path(str(path))
    except ValueError as exc:
        raise DescriptionError(f"MuJoCo cannot compile {path}: {exc}") from exc
    obj = mujoco.mjtObj
    where = f"{path.name}"
    # -- equalities first: a refusal writes nothing
    closures, anchors = [], []  # anchors: (frame name, body id, SE3 in body frame)
    for i in range(m.neq):
        kind = mujoco.mjtEq(m.eq_type[i]).name.removeprefix("mjEQ_").lower()
        eq_name = _name(m, obj.mjOBJ_EQUALITY, i)
        label = eq_name or f"#{i}"
        if kind != "connect":
            raise DescriptionError(
                f"{where}: equality <{kind}> {label!r} is not supported: only <connect> "
                "equalities (3-D loop closures) are read")
        if m.eq_objtype[i] == obj.mjOBJ_SITE:
            fa = _name(m, obj.mjOBJ_SITE, int(m.eq_obj1id[i]))
            fb = _name(m, obj.mjOBJ_SITE, int(m.eq_obj2id[i]))
            if not fa or not fb:
                raise DescriptionError(f"{where}: connect {label!r} joins an unnamed site: "
                                       "name its sites")
        else:
            base = eq_name or f"connect{i}"
            fa, fb = f"{base}_a", f"{base}_b"
            anchors.append((fa, int(m.eq_obj1id[i]), pin.SE3(np.eye(3), m.eq_data[i, 0:3])))
            anchors.append((fb, int(m.eq_obj2id[i]), pin.SE3(np.eye(3), m.eq_data[i, 3:6])))
        closures.append(Closure(eq_name or f"connect{i}", "point_3d", fa, fb))
    if not np.allclose(m.opt.gravity, [0.0, 0.0, -9.81], rtol=0, atol=1e-12):
        raise DescriptionError(f"{where}: gravity {m.opt.gravity.tolist()} is not Pinocchio's "
                               "(0, 0, -9.81), which a URDF cannot change")
    # -- actuators
    actuated = []
    effort: dict[str, float] = {}
    gears: dict[str, float] = {}
    for i in range(m.nu):
        aname = _name(m, obj.mjOBJ_ACTUATOR, i) or f"#{i}"
        if m.actuator_trntype[i] != mujoco.mjtTrn.mjTRN_JOINT:
            raise DescriptionError(f"{where}: actuator {aname!r} does not act on a joint: "
                                   "only joint actuators are read")
        gear = float(m.actuator_gear[i, 0])
        if gear == 0.0 or np.any(m.actuator_gear[i, 1:]):
            raise DescriptionError(f"{where}: actuator {aname!r} has gear "
                                   f"{m.actuator_gear[i].tolist()}; a joint actuator's gear is "
                                   "one nonzero ratio")
        jname = _name(m, obj.mjOBJ_JOINT, int(m.actuator_trnid[i, 0]))
        actuated.append(jname)
        if gear != 1.0:
            gears[jname] = gear
        if m.actuator_ctrllimited[i]:  # (the joint's limit: gear x the motor's)
            effort[jname] = float(np.max(np.abs(m.actuator_ctrlrange[i]))) * abs(gear)
    key = mujoco.mj_name2id(m, obj.mjOBJ_KEY, keyframe)
    if key < 0 and keyframe != "nominal":
        keys = [_name(m, obj.mjOBJ_KEY, k) for k in range(m.nkey)]
        raise DescriptionError(f"{where} has no keyframe {keyframe!r}; its keyframes are "
                               f"{keys}")
    qref = np.array(m.key_qpos[key] if key >= 0 else m.qpos0)
    drive: dict[str, dict[str, float]] = {}
    spherical: list[str] = []
    # -- the tree
    robot = ET.Element("robot", name=name or m.names[:m.names.find(b"\0")].decode() or
                       path.stem)
    ET.SubElement(robot, "link", name=_name(m, obj.mjOBJ_BODY, 0) or "world")
    link_names = {0: robot[0].get("name")}
    offsets = {0: pin.SE3.Identity()}  # body frame in the frame of its last URDF link
    used = {"link": {link_names[0]}, "joint": set()}
    reference: dict[str, float] = {}

    def unique(n: str, what: str) -> str:
        space = "joint" if what == "joint" else "link"
        if n in used[space]:
            raise DescriptionError(f"{where}: {what} name {n!r} is used twice (bodies, sites "
                                   "and generated links share the URDF's link names)")
        used[space].add(n)
        return n

    def link(parent: ET.Element, lname: str) -> ET.Element:
        return ET.SubElement(parent, "link", name=lname)

    def inertial(el: ET.Element, b: int, offset: pin.SE3) -> None:
        mass = float(m.body_mass[b])
        if mass <= 0.0:
            return
        box = ET.SubElement(el, "inertial")
        ET.SubElement(box, "origin", **_xyz_rpy(offset * _se3(m.body_ipos[b], m.body_iquat[b])))
        ET.SubElement(box, "mass", value=_fmt([mass]))
        ixx, iyy, izz = (float(x) for x in m.body_inertia[b])
        ET.SubElement(box, "inertia", ixx=_fmt([ixx]), iyy=_fmt([iyy]), izz=_fmt([izz]),
                      ixy="0", ixz="0", iyz="0")

    for b in range(1, m.nbody):
        bname = _name(m, obj.mjOBJ_BODY, b) or f"body{b}"
        parent = int(m.body_parentid[b])
        placement = offsets[parent] * _se3(m.body_pos[b], m.body_quat[b])
        prev = link_names[parent]
        jids = range(int(m.body_jntadr[b]), int(m.body_jntadr[b]) + int(m.body_jntnum[b]))
        post = pin.SE3.Identity()
        for n_j, jid in enumerate(jids):
            jname = _name(m, obj.mjOBJ_JOINT, jid) or f"{bname}_joint{n_j}"
            jtype = mujoco.mjtJoint(m.jnt_type[jid]).name.removeprefix("mjJNT_").lower()
            last = n_j == len(jids) - 1
            child = unique(bname if last else f"{jname}__link", "link")
            el = ET.SubElement(robot, "joint", name=unique(jname, "joint"))
            ET.SubElement(el, "parent", link=prev)
            ET.SubElement(el, "child", link=child)
            if jtype == "free":
                if parent != 0:
                    raise DescriptionError(f"{where}: free joint {jname!r} is not on a root "
                                           "body")
                el.set("type", "floating")
                ET.SubElement(el, "origin", xyz="0 0 0", rpy="0 0 0")
                # qpos0 of a free joint is the body's own pose: the link frame is the body's
                post = pin.SE3.Identity()
            elif jtype in ("hinge", "slide"):
                axis = np.asarray(m.jnt_axis[jid], dtype=float)
                anchor = pin.SE3(np.eye(3), np.asarray(m.jnt_pos[jid], dtype=float))
                ref = float(m.qpos0[m.jnt_qposadr[jid]])  # MuJoCo's qpos0 is the ref
                origin = placement * post * anchor * _motion(jtype, axis, -ref)
                el.set("type", "revolute" if jtype == "hinge" else "prismatic")
                ET.SubElement(el, "origin", **_xyz_rpy(origin))
                ET.SubElement(el, "axis", xyz=_fmt(axis))
                lo, hi = (float(x) for x in m.jnt_range[jid])
                if not lo < hi:
                    lo, hi = -1e9, 1e9
                ET.SubElement(el, "limit", lower=_fmt([lo]), upper=_fmt([hi]),
                              effort=_fmt([effort.get(jname, 1e9)]), velocity="1e9")
                placement, post = pin.SE3.Identity(), anchor.inverse()
                reference[jname] = float(qref[m.jnt_qposadr[jid]])
                if params := _joint_drive(m, jid):
                    drive[jname] = params
            elif jtype == "ball":
                # a one-dof placeholder at the ball's anchor, built as JointModelSpherical
                # (spherical_joints); its identity is MuJoCo's qpos (1 0 0 0): the body frame
                anchor = pin.SE3(np.eye(3), np.asarray(m.jnt_pos[jid], dtype=float))
                el.set("type", "revolute")
                ET.SubElement(el, "origin", **_xyz_rpy(placement * post * anchor))
                ET.SubElement(el, "axis", xyz="1 0 0")
                ET.SubElement(el, "limit", lower="-1e9", upper="1e9", effort="0",
                              velocity="1e9")
                placement, post = pin.SE3.Identity(), anchor.inverse()
                spherical.append(jname)
            else:
                raise DescriptionError(
                    f"{where}: joint {jname!r} is a {jtype} joint; read_mjcf reads hinge, "
                    "slide, ball and free joints")
            prev = child
        if not len(jids):  # a body welded to its parent: a fixed joint
            child = unique(bname, "link")
            el = ET.SubElement(robot, "joint", name=unique(f"{bname}__fixed", "joint"),
                               type="fixed")
            ET.SubElement(el, "origin", **_xyz_rpy(placement))
            ET.SubElement(el, "parent", link=prev)
            ET.SubElement(el, "child", link=child)
            post = pin.SE3.Identity()
        offsets[b] = post
        link_names[b] = prev if len(jids) else child
        for jn in range(len(jids) - 1):
            link(robot, f"{_name(m, obj.mjOBJ_JOINT, jids[jn]) or f'{bname}_joint{jn}'}__link")
        inertial(link(robot, link_names[b]), b, post)
    # sites and body anchors: fixed links
    frames = [(_name(m, obj.mjOBJ_SITE, s), int(m.site_bodyid[s]),
               _se3(m.site_pos[s], m.site_quat[s])) for s in range(m.nsite)]
    for fname, b, placement in [*frames, *anchors]:
        if not fname:
            continue
        if fname == link_names.get(b) and np.allclose(
                (offsets[b] * placement).homogeneous, np.eye(4), rtol=0, atol=1e-12):
            continue  # a site at its own body's frame, named as the body: the link is it
        link(robot, unique(fname, "site"))
        el = ET.SubElement(robot, "joint", name=unique(f"{fname}__fixed", "joint"),
                           type="fixed")
        ET.SubElement(el, "origin", **_xyz_rpy(offsets[b] * placement))
        ET.SubElement(el, "parent", link=link_names[b])
        ET.SubElement(el, "child", link=fname)
    task = _task_of(task, m, path)
    urdf = write_generated_urdf(robot, path, ".mjcf.urdf", urdf_path)
    return MechanismDescription(
        urdf_path=urdf, closures=tuple(closures), actuated_joints=tuple(actuated),
        task=task, reference_configuration=reference,
        name=name or robot.get("name"), gear=gears,
        joint_dynamics=drive, spherical_joints=tuple(spherical))


def load_mjcf(path, task=None, urdf_path=None, name: str | None = None):
    """:func:`read_mjcf` then the :class:`~hexarot.core.mechanism.Mechanism`."""
    from ..core.mechanism import Mechanism

    return Mechanism(read_mjcf(path, task=task, urdf_path=urdf_path, name=name))
