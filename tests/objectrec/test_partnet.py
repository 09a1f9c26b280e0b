"""The PartNet-Mobility loader, on the 16 real objects in shared/data (skipped without them)."""

from __future__ import annotations

import json
import xml.etree.ElementTree as ET
from functools import cache
from pathlib import Path

import numpy as np
import pytest
import trimesh

from assetio import JointType, forward_kinematics, joint_axes, link_meshes
from objectrec.data.errors import PartNetError
from objectrec.data.observation import ObservationConfig, observe
from objectrec.data.partnet import load_partnet, partnet_folders

DATA = Path(__file__).resolve().parents[2] / ".." / "shared" / "data" / "partnet-dev"
pytestmark = pytest.mark.skipif(not DATA.is_dir(), reason=f"{DATA} is absent")

FOLDERS = sorted(p.parent.name for p in DATA.glob("*/mobility.urdf")) if DATA.is_dir() else []

# movable joints per object, from the dataset's README
MOVABLE = {
    "StorageFurniture_40147": {"revolute": 1, "prismatic": 1},
    "StorageFurniture_41003": {"revolute": 1, "continuous": 3},
    "StorageFurniture_41083": {"revolute": 2, "prismatic": 2},
    "StorageFurniture_44781": {"revolute": 2, "prismatic": 1},
    "StorageFurniture_45001": {"revolute": 2},
    "StorageFurniture_45780": {"revolute": 2},
    "StorageFurniture_45940": {"revolute": 2, "prismatic": 1},
    "Door_9128": {"revolute": 2},
    "Kettle_1305": {"prismatic": 1},
    "KitchenPot_15": {"prismatic": 1},
    "Scissors_10495": {"revolute": 1},
    "Switch_2872": {"revolute": 1},
    "Bottle_3763": {"prismatic": 1, "continuous": 1},
    "Bottle_4064": {"prismatic": 1, "continuous": 1},
    "Bottle_8848": {"prismatic": 1},
    "Pen_2939": {"prismatic": 1},
}


@cache
def _load(name: str):
    return load_partnet(DATA / name)


def test_all_sixteen_folders_are_found():
    assert [p.name for p in partnet_folders(DATA)] == FOLDERS
    assert set(FOLDERS) == set(MOVABLE)


@pytest.mark.parametrize("name", FOLDERS)
def test_every_object_loads_with_its_category_labels_and_joints(name):
    obj = _load(name)
    folder = DATA / name
    assert obj.category == json.loads((folder / "meta.json").read_text())["model_cat"]
    for line in (folder / "semantics.txt").read_text().split("\n"):
        if line.strip():
            link, _, label = line.split()
            assert obj.link(link).label == label
    # joint types are the URDF's
    urdf = {j.get("name"): j.get("type") for j in ET.parse(folder / "mobility.urdf").iter("joint")}
    assert {j.name: j.type.value for j in obj.joints} == urdf
    kinds: dict[str, int] = {}
    for j in obj.movable_joints:
        kinds[j.type.value] = kinds.get(j.type.value, 0) + 1
    assert kinds == MOVABLE[name]
    # canonical: centred on the bounding box, longest side 1
    lo, hi = trimesh.util.concatenate(list(link_meshes(obj).values())).bounds
    assert np.allclose((lo + hi) / 2, 0.0, atol=1e-9) and np.isclose((hi - lo).max(), 1.0)
    for j in obj.joints:
        if j.limits is not None:
            assert j.limits[0] <= 0.0 <= j.limits[1]


def test_a_rest_pose_outside_the_limits_moves_the_joint_origin():
    raw = load_partnet(DATA / "Bottle_3763", canonical=False)
    joint = raw.joint("joint_2")  # prismatic [-0.108, -0.008] in the URDF: q = 0 is outside
    assert raw.metadata["rest_shift"] == {"joint_2": pytest.approx(-0.008)}
    assert joint.limits == pytest.approx((-0.1, 0.0))
    urdf_origin = np.array([-0.005474442099535147, 0, -0.001057485751011103])
    assert np.allclose(joint.origin[:3, 3], urdf_origin - 0.008 * np.array([0, 1, 0]))
    # the reachable poses are the URDF's: its upper limit is our q = 0
    cap_rest = forward_kinematics(raw)["link_0"]
    cap_low = forward_kinematics(raw, {"joint_2": -0.1})["link_0"]
    assert np.isclose(np.linalg.norm(cap_rest[:3, 3] - cap_low[:3, 3]), 0.1)


def test_a_slide_and_turn_cap_is_a_chain_through_a_helper_link():
    obj = _load("Bottle_4064")
    helper = obj.link("link_0_helper")
    assert helper.mesh is None and helper.label == "rotation_lid"
    slide, turn = obj.parent_joint("link_0_helper"), obj.parent_joint("link_0")
    assert slide.type is JointType.PRISMATIC and slide.parent == "link_1"
    assert turn.type is JointType.CONTINUOUS and turn.parent == "link_0_helper"
    axes = joint_axes(obj)
    assert np.allclose(axes[slide.name][1], axes[turn.name][1])
    assert np.allclose(np.abs(axes[turn.name][1]), [0, 0, 1], atol=1e-9)  # a cap turns about up


def test_objects_are_z_up_and_face_minus_y():
    bottle = link_meshes(_load("Bottle_3763"))
    assert bottle["link_0"].bounds[0, 2] > bottle["link_1"].centroid[2]  # the cap sits on top
    cabinet = link_meshes(_load("StorageFurniture_45001"))
    for door in ("link_0", "link_1"):
        assert cabinet[door].centroid[1] < cabinet["link_2"].bounds[0, 1] + 0.05


def test_mesh_scale_in_the_urdf_is_applied():
    # Bottle_8848's handle is an OBJ drawn at 10x, scaled by 0.1 in the URDF
    meshes = link_meshes(_load("Bottle_8848"))
    handle, body = meshes["link_2"].extents, meshes["link_1"].extents
    assert handle.max() < body.max()
    assert _load("Bottle_8848").link("link_2").label == "handle"  # from its visual's name


def test_errors_name_the_file(tmp_path):
    with pytest.raises(PartNetError, match=r"no mobility\.urdf"):
        load_partnet(tmp_path)
    (tmp_path / "mobility.urdf").write_text(
        '<robot name="r"><link name="base"/><link name="a"/>'
        '<joint name="j" type="revolute"><parent link="base"/><child link="a"/></joint></robot>'
    )
    with pytest.raises(PartNetError, match=r"mobility.urdf: joint 'j': a revolute joint needs"):
        load_partnet(tmp_path)


@pytest.mark.parametrize("name", FOLDERS)
def test_every_object_fuses_into_one_labelled_surface(name):
    obj = _load(name)
    obs = observe(obj, ObservationConfig(resolution=48, points=1024))
    assert obs.mesh.is_watertight
    assert obs.mesh.body_count == 1
    movable = {k for k, link in enumerate(obj.links) if obj.parent_joint(link.name) is not None}
    seen = set(np.unique(obs.labels).tolist())
    assert seen & movable, "no points on any moving part"


def test_a_partnet_drawer_is_seen_by_its_front_and_top_only():
    # the drawer sits at the top of a cabinet without a top panel: its front and its
    # inside show, while its underside and sides, inside the body, must not
    obj = _load("StorageFurniture_45940")
    obs = observe(obj, ObservationConfig(resolution=64, points=4096))
    names = [link.name for link in obj.links]
    rest = {k: m.apply_transform(obs.transform) for k, m in link_meshes(obj).items()}
    on_drawer = obs.labels == names.index("link_2")
    y, normals = obs.points[on_drawer, 1], obs.normals[on_drawer]
    assert on_drawer.sum() > 50
    front, depth = rest["link_2"].bounds[0, 1], rest["link_2"].extents[1]
    assert np.mean(y < front + 0.05 * depth) > 0.03
    assert np.mean(normals[:, 2] < -0.5) < 0.1
    assert np.mean(np.abs(normals[:, 0]) > 0.9) < 0.1
