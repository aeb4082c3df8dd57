"""The committed URDF + sidecar files of the generated machines: they are the generators'
output, load in five URDF tools, close at their reference and have the expected mobility."""

from __future__ import annotations

import json

import mujoco
import numpy as np
import pinocchio as pin
import pytest
import urchin
import yourdfpy
from _mech import COMMITTED, generated, nullspace, rank
from _text_numbers import assert_same_text
from urdf_parser_py.urdf import URDF as UrdfParserPy

from hexarot.mechanisms import FORMAT, delta, ups6

MODULES = {"ups6": ups6, "delta": delta}
NAMES = sorted(MODULES)
#: nv - rank of the closure Jacobian: ups6 has the platform's 6 freedoms and no idle spin (the
#: universal joint at the base blocks each leg's spin; the spherical joint is the closure);
#: delta has 3 translations + 6 idle rod spins, its 18 equations being of rank 15.
MOBILITY = {"ups6": 6, "delta": 9}
#: the same with the actuators locked: ups6 is rigid; delta keeps only the 6 rod spins
LOCKED_MOBILITY = {"ups6": 0, "delta": 6}


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    return {name: generated(tmp_path_factory, name) for name in NAMES}


@pytest.fixture(scope="module")
def machines(built):
    return {name: mach for name, (_, mach) in built.items()}


@pytest.mark.parametrize("name", NAMES)
def test_committed_files_are_the_generators_output(name, tmp_path):
    urdf, sidecar = MODULES[name].write(tmp_path)
    assert (urdf.name, sidecar.name) == (f"{name}.urdf", f"{name}.json")
    # against the committed files: the same text, numbers to the round-off another machine
    # gives them (tolerances derived in tests/_text_numbers.py)
    for path in (urdf, sidecar):
        assert_same_text((COMMITTED[name] / path.name).read_text(), path.read_text(),
                         f"robot_description/{name}/{path.name}")
    # against the same generator in this process: exact by construction (one code path, the
    # same inputs; the sidecar's floats are written with repr, which reads back exactly)
    assert MODULES[name].urdf_string() == urdf.read_text()
    assert MODULES[name].sidecar_dict() == json.loads(sidecar.read_text())


@pytest.mark.parametrize("name", NAMES)
def test_urdf_loads_unchanged_in_five_tools(name, built, machines):
    path = str(built[name][0] / f"{name}.urdf")
    m = machines[name].model
    assert m.nq == m.nv == 24
    assert len(yourdfpy.URDF.load(path, load_meshes=False).actuated_joint_names) == 24
    assert sum(j.type != "fixed" for j in UrdfParserPy.from_xml_file(path).joints) == 24
    assert len(urchin.URDF.load(path, lazy_load_meshes=True).actuated_joints) == 24
    mj = mujoco.MjModel.from_xml_path(path)
    assert mj.njnt == 24
    moving = mj.body_dofnum > 0
    assert np.all(mj.body_mass[moving] > 0) and np.all(mj.body_inertia[moving] > 0)
    # both engines carry the same masses (MuJoCo fuses the fixed frames into their parents);
    # the sums are of the same float values in another order: relative 1e-12 is round-off
    assert mj.body_mass[moving].sum() == pytest.approx(
        sum(m.inertias[j].mass for j in range(1, m.njoints)), rel=1e-12)


@pytest.mark.parametrize("name", NAMES)
def test_sidecar_names_exist_and_actuators_are_one_dof(name, machines):
    mach = machines[name]
    sc, m = mach.sidecar, mach.model
    assert sc["format"] == FORMAT and sc["urdf"] == f"{name}.urdf"
    for c in sc["closures"]:
        assert c["type"] == "point_3d"
        a, b = mach.frame(c["frame_a"]), mach.frame(c["frame_b"])
        assert m.frames[a].parentJoint != m.frames[b].parentJoint  # not one rigid body
    kind = {"ups6": "JointModelPZ", "delta": "JointModelRX"}[name]
    for j in sc["actuated_joints"]:
        assert m.joints[m.getJointId(j)].shortname() == kind
    mach.frame(sc["task"]["frame"])
    assert set(sc["reference_configuration"]) == {m.names[j] for j in range(1, m.njoints)}


@pytest.mark.parametrize("name", NAMES)
def test_reference_configuration_closes_every_loop(name, machines):
    mach = machines[name]
    # closed-form values: round-off of ~10 operations on lengths <= 4 m gives ~1e-15 m
    # (measured 1.7e-15); the bound is 1e-12 m
    assert mach.residuals(mach.q(mach.sidecar["reference_configuration"])).max() < 1e-12


@pytest.mark.parametrize("name", NAMES)
def test_mobility_and_locked_actuators_at_the_reference(name, machines):
    mach = machines[name]
    q = mach.q(mach.sidecar["reference_configuration"])
    jac = mach.closure_jacobian(q)
    assert jac.shape == (3 * len(mach.sidecar["closures"]), 24)
    assert 24 - rank(jac) == MOBILITY[name]
    # actuators locked: what the passive joints can still do moves no task coordinate
    free = nullspace(jac[:, mach.passive])
    assert free.shape[1] == LOCKED_MOBILITY[name]
    task_motion = mach.task_jacobian(q)[:, mach.passive] @ free
    # the nullspace is exact to round-off (singular values <= 3e-16 on entries ~1): its task
    # motion is of that order times lever arms <= 4 m; 1e-12 is a margin of ~1000
    assert free.size == 0 or np.abs(task_motion).max() < 1e-12
    if name == "delta":  # the free motions are exactly the six rod spins
        m = mach.model
        spins = [m.idx_vs[m.getJointId(f"rod{i}{s}_z")] for i in (1, 2, 3) for s in "ab"]
        basis = np.zeros((24, 6))
        basis[spins, range(6)] = 1.0
        embedded = np.zeros((24, free.shape[1]))
        embedded[mach.passive] = free
        assert rank(np.hstack([embedded, basis])) == 6


@pytest.mark.parametrize("name", NAMES)
def test_pinocchio_constraint_jacobian_has_the_same_rank(name, machines):
    """Pinocchio's own constraint Jacobian (RigidConstraintModel, LOCAL rows) agrees."""
    mach = machines[name]
    m, d = mach.model, mach.data
    q = mach.q(mach.sidecar["reference_configuration"])
    pin.framesForwardKinematics(m, d, q)
    cms = []
    for c in mach.sidecar["closures"]:
        fa, fb = (m.frames[mach.frame(c[k])] for k in ("frame_a", "frame_b"))
        cms.append(pin.RigidConstraintModel(pin.ContactType.CONTACT_3D, m, fa.parentJoint,
                                            fa.placement, fb.parentJoint, fb.placement,
                                            pin.ReferenceFrame.LOCAL))
    cds = [cm.createData() for cm in cms]
    pin.initConstraintDynamics(m, d, cms, cds)
    pin.computeJointJacobians(m, d, q)
    for cm, cd in zip(cms, cds, strict=True):
        cm.calc(m, d, cd)
    jac = pin.getConstraintsJacobian(m, d, cms, cds)
    assert 24 - rank(jac) == MOBILITY[name]
