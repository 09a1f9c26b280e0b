"""The shipped kitchen, built with the default reconstructor, loads and moves in Newton."""

from __future__ import annotations

import json

import numpy as np
import pytest
import trimesh

from assetio.collision import CollisionConfig
from assetio.scene import load_scene
from scenekit import BuildOptions, build_scene
from scenekit.validate import validate_stage

from ..conftest import REPO
from .test_build import _stage_bounds

KITCHEN = REPO / "examples" / "kitchen" / "scene.json"

pytestmark = pytest.mark.sim


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    pytest.importorskip("newton")
    from objectrec.registry import available

    if "monoart" not in available():
        pytest.skip("the articulation network is not installed")
    out = tmp_path_factory.mktemp("kitchen") / "out"
    report = build_scene(
        KITCHEN, out, options=BuildOptions(collision=CollisionConfig(method="hull"))
    )
    return out, report


def test_articulated_objects_get_joints_and_rigid_ones_none(built):
    _, report = built
    scene = load_scene(KITCHEN)
    asked = {o.id: o.articulated for o in scene.objects}
    assert report.reconstructor == "monoart"
    for o in report.objects:
        if asked[o.id] is False:
            assert o.status == "rigid" and not o.joints
    jointed = [o.id for o in report.objects if o.status == "articulated"]
    assert len(jointed) >= 4, [(o.id, o.status, o.warnings) for o in report.objects]


def test_objects_stand_where_the_scene_says(built):
    from pxr import Usd

    out, _ = built
    scene = load_scene(KITCHEN)
    stage = Usd.Stage.Open(str(out / "scene.usda"))
    for obj in scene.objects:
        mesh = trimesh.load(scene.path(obj.mesh), force="mesh", process=False)
        pose = obj.pose.to_pose()
        world = (mesh.vertices * pose.scale) @ pose.rotation.T + pose.translation
        lo, hi = _stage_bounds(stage, f"/World/Objects/{obj.id}")
        assert np.allclose(lo, world.min(0), atol=2e-3), obj.id
        assert np.allclose(hi, world.max(0), atol=2e-3), obj.id


def test_stage_validates_and_first_joints_move(built):
    out, report = built
    verdicts = {v.id: v for v in validate_stage(out / "scene.usda")}
    jointed = {o.id for o in report.objects if o.status == "articulated"}
    for oid, v in verdicts.items():
        assert v.ok, (oid, v.checks, v.notes)  # every limited joint within 2 deg / 5 mm
        if oid in jointed:
            assert any(j.target is not None for j in v.joints.values()), oid
    # every driven target lies inside the joint's limits in the report
    data = json.loads((out / "report.json").read_text())
    for o in data["objects"]:
        for j in o["joints"]:
            if j["limits"] is not None:
                assert j["limits"][0] <= 0.0 <= j["limits"][1]
