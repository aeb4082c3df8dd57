"""The MJCF export carries the URDF's visual geometry (issue 18, point 5): every visual of the
shipped 6-UPS, Delta, maker 6-RUS and the paper machine is a geom that MuJoCo places where
Pinocchio places the URDF's visual, with the URDF's shape and size (read from the URDF with
xml.etree), visual only: no collision, no mass (the body masses stay the URDF's)."""

from __future__ import annotations

import xml.etree.ElementTree as ET

import mujoco
import numpy as np
import pinocchio as pin
import pytest

import hexarot
from hexarot import rus6, rus6_examples
from hexarot.core import load_mechanism
from hexarot.formats.mjcf import mjcf_string

#: geom poses: MuJoCo composes the written body and geom placements (15-decimal text) down
#: the tree, Pinocchio the URDF's joint placements; both are exact up to round-off of ~10
#: products of unit rotations and lengths <= 3 m: ~1e-14; measured <= 2.7e-15 (paper; ups6
#: 2.1e-15, delta 1.5e-15, maker 1.4e-15); bound 3e-14, ~10x the worst.
POSE_TOL = 3e-14
#: sizes are written with 15 decimals of the URDF's (<= 1 m) values: <= 5e-16; bound 1e-14.
SIZE_TOL = 1e-14


@pytest.fixture(scope="module", params=["ups6", "delta", "maker", "paper"])
def machine(request):
    shipped = hexarot.description_path()
    return {
        "ups6": lambda: load_mechanism(shipped / "ups6" / "ups6.json"),
        "delta": lambda: load_mechanism(shipped / "delta" / "delta.json"),
        "maker": lambda: rus6.load(rus6_examples.example_path("maker")),
        "paper": lambda: hexarot.load().mechanism,
    }[request.param]()


def _urdf_visuals(urdf: str) -> dict[str, tuple[str, list[float]]]:
    """Per link, the (shape, URDF size numbers) of its visuals, in order."""
    out: dict[str, list] = {}
    for link in ET.fromstring(urdf).iter("link"):
        for vis in link.iter("visual"):
            shape = next(iter(vis.find("geometry")))
            out.setdefault(link.get("name"), []).append((shape.tag, dict(shape.attrib)))
    return out


def test_every_visual_is_a_geom_where_pinocchio_puts_it(machine):
    mech = machine
    mj = mujoco.MjModel.from_xml_string(mjcf_string(mech))
    d = mujoco.MjData(mj)
    mujoco.mj_forward(mj, d)  # qpos0: the assembled reference
    gm = pin.buildGeomFromUrdfString(mech.model, mech.urdf, pin.GeometryType.VISUAL)
    gd = pin.GeometryData(gm)
    pin.forwardKinematics(mech.model, mech.data, mech.q_reference)
    pin.updateGeometryPlacements(mech.model, mech.data, gm, gd)
    urdf = _urdf_visuals(mech.urdf)
    assert mj.ngeom == gm.ngeoms == sum(len(v) for v in urdf.values()) >= 10
    for g, placement in zip(gm.geometryObjects, gd.oMg, strict=True):
        i = mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_GEOM, g.name)
        assert i >= 0, g.name
        np.testing.assert_allclose(d.geom_xpos[i], placement.translation, rtol=0,
                                   atol=POSE_TOL, err_msg=g.name)
        np.testing.assert_allclose(d.geom_xmat[i].reshape(3, 3), placement.rotation, rtol=0,
                                   atol=POSE_TOL, err_msg=g.name)
        # visual only
        assert (mj.geom_contype[i], mj.geom_conaffinity[i], mj.geom_group[i]) == (0, 0, 1)
    # sizes against the URDF text: box (full sides), cylinder (radius, length), sphere
    link_of = {g.name: mech.model.frames[g.parentFrame].name for g in gm.geometryObjects}
    seen: dict[str, int] = {}
    for g in gm.geometryObjects:
        link = link_of[g.name]
        k = seen.get(link, 0)
        seen[link] = k + 1
        tag, attrs = urdf[link][k]
        i = mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_GEOM, g.name)
        size = mj.geom_size[i]
        if tag == "box":
            want = [0.5 * float(x) for x in attrs["size"].split()]
            assert mj.geom_type[i] == mujoco.mjtGeom.mjGEOM_BOX
        elif tag == "cylinder":
            want = [float(attrs["radius"]), 0.5 * float(attrs["length"])]
            assert mj.geom_type[i] == mujoco.mjtGeom.mjGEOM_CYLINDER
            size = size[:2]
        else:
            assert tag == "sphere"
            want = [float(attrs["radius"])]
            assert mj.geom_type[i] == mujoco.mjtGeom.mjGEOM_SPHERE
            size = size[:1]
        np.testing.assert_allclose(size, want, rtol=0, atol=SIZE_TOL, err_msg=g.name)


def test_geoms_add_no_mass(machine):
    """The bodies' masses are the URDF's inertials (Pinocchio's total), geoms or not."""
    mech = machine
    mj = mujoco.MjModel.from_xml_string(mjcf_string(mech))
    total = pin.computeTotalMass(mech.model)
    # 15-decimal masses summed in another order: ~n eps |total|; bound 1e-12 relative
    assert abs(mj.body_mass.sum() - total) <= 1e-12 * total
