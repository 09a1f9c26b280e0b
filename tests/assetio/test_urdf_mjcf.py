"""URDF round trip and MuJoCo: the MJCF loads and drives; the URDF loads too."""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET

import numpy as np
import pytest

from assetio import FormatError, examples, read_urdf, write_mjcf, write_urdf

mujoco = pytest.importorskip("mujoco")
from assetio.sim import drive_mujoco  # noqa: E402

OBJECTS = [examples.cabinet(), examples.laptop(), examples.door_with_handle()]


@pytest.mark.parametrize("obj", OBJECTS, ids=lambda o: o.name)
def test_urdf_round_trip(tmp_path, obj):
    path = write_urdf(obj, tmp_path / f"{obj.name}.urdf")
    back = read_urdf(path)
    assert back.isclose(obj, atol=1e-6)
    assert [link.label for link in back.links] == [link.label for link in obj.links]
    assert back.category == obj.category


def test_urdf_mesh_paths_are_relative(tmp_path):
    path = write_urdf(examples.laptop(), tmp_path / "laptop" / "laptop.urdf")
    files = [m.get("filename") for m in ET.parse(path).getroot().iter("mesh")]
    assert files and all(f.startswith("meshes/") for f in files)
    assert all((path.parent / f).is_file() for f in files)
    moved = tmp_path / "elsewhere"
    path.parent.rename(moved)
    assert read_urdf(moved / "laptop.urdf").isclose(examples.laptop(), atol=1e-6)


def test_urdf_errors_name_the_file_and_element(tmp_path):
    path = write_urdf(examples.laptop(), tmp_path / "laptop.urdf")
    (tmp_path / "meshes" / "lid_visual.obj").unlink()
    with pytest.raises(
        FormatError, match=r"laptop.urdf: link 'lid'.visual\[0\]: mesh file .* does not exist"
    ):
        read_urdf(path)
    path = write_urdf(examples.laptop(), tmp_path / "laptop.urdf")
    text = path.read_text().replace('lower="0.0"', 'lower="0.5"')
    path.write_text(text)
    with pytest.raises(
        FormatError, match=r"joint 'lid_hinge'.limits: rest state q = 0 lies outside"
    ):
        read_urdf(path)


def test_urdf_loads_in_mujoco(tmp_path):
    cab = examples.cabinet()
    model = mujoco.MjModel.from_xml_path(str(write_urdf(cab, tmp_path / "cabinet.urdf")))
    assert model.njnt == 4
    hinge = model.joint("door_left_hinge")
    assert model.jnt_type[hinge.id] == mujoco.mjtJoint.mjJNT_HINGE
    assert np.allclose(model.jnt_range[hinge.id], [0.0, math.pi / 2])
    assert model.jnt_type[model.joint("drawer_0_slide").id] == mujoco.mjtJoint.mjJNT_SLIDE
    assert math.isclose(model.body_mass.sum(), cab.mass, rel_tol=1e-6)


def test_mjcf_structure(scene_objects, tmp_path):
    big = scene_objects[3]
    model = mujoco.MjModel.from_xml_path(str(write_mjcf(big, tmp_path / "big.xml")))
    assert model.njnt == 4
    slide = model.joint("drawer_0_slide").id
    assert np.allclose(model.jnt_range[slide], [0.0, 0.35 * 1.7])
    assert math.isclose(model.body_mass.sum(), big.object.mass, rel_tol=1e-6)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    for name, T in big.link_world_poses().items():
        assert np.allclose(data.xpos[model.body(name).id], T[:3, 3], atol=1e-6)


@pytest.mark.parametrize(
    ("index", "targets", "gains"),
    [
        (
            0,
            {"door_left_hinge": 1.0, "drawer_1_slide": 0.25},
            {"door_left_hinge": (200, 20), "drawer_1_slide": (2000, 200)},
        ),
        (1, {"lid_hinge": 1.6}, {"lid_hinge": (100, 5)}),
        (
            2,
            {"leaf_hinge": 0.9, "handle_turn": 0.6},
            {"leaf_hinge": (800, 100), "handle_turn": (20, 1)},
        ),
        (
            3,
            {"door_right_hinge": 1.2, "drawer_0_slide": 0.5},
            {"door_right_hinge": (2000, 200), "drawer_0_slide": (5000, 500)},
        ),
    ],
    ids=["cabinet", "laptop", "door", "big_cabinet"],
)
def test_mjcf_drive_reaches_targets(scene_objects, tmp_path, index, targets, gains):
    placed = scene_objects[index]
    result = drive_mujoco(
        write_mjcf(placed, tmp_path / f"{placed.id}.xml"), targets, gains, seconds=2.0
    )
    assert result.finite
    for name, target in targets.items():
        tol = math.radians(2.0) if placed.object.joint(name).type.angular else 0.005
        assert abs(result.q[name] - target) < tol, (name, result.q[name], target)
    root = placed.object.root.name
    assert result.body_drift[root] < 1e-9  # the fixed base stays put
