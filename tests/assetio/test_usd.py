"""The USD stage, checked by meaning: validators, the UsdPhysics parser, the layout."""

from __future__ import annotations

import math
import os
import stat

import numpy as np
import pytest
from pxr import Usd, UsdGeom, UsdPhysics, UsdValidation

from assetio import Pose, examples, place, write_usd
from assetio.transforms import quat_wxyz


@pytest.fixture(scope="module")
def stage_path(tmp_path_factory, scene_objects):
    floating = place(
        examples.laptop(), Pose(translation=(3.0, 0.0, 0.5)), id="loose", fixed_base=False
    )
    return write_usd([*scene_objects, floating], tmp_path_factory.mktemp("usd") / "scene.usda")


def _errors(stage):
    validators = UsdValidation.ValidationRegistry().GetOrLoadAllValidators()
    return [
        e
        for e in UsdValidation.ValidationContext(validators).Validate(stage)
        if e.GetType() == UsdValidation.ValidationErrorType.Error
    ]


def test_validators_report_no_errors(stage_path):
    assert [e.GetMessage() for e in _errors(Usd.Stage.Open(str(stage_path)))] == []


def test_validators_do_catch_a_broken_stage(stage_path):
    stage = Usd.Stage.Open(str(stage_path))
    hinge = UsdPhysics.Joint(stage.GetPrimAtPath("/World/Objects/laptop/joints/lid_hinge"))
    hinge.GetBody0Rel().SetTargets(["/World/nothing"])
    UsdPhysics.MassAPI(stage.GetPrimAtPath("/World/Objects/door/leaf")).GetMassAttr().Set(-1.0)
    names = sorted(e.GetName() for e in _errors(stage))
    assert names == ["JointInvalidPrimRel", "MassInvalidValues"]


def test_stage_metadata(stage_path):
    stage = Usd.Stage.Open(str(stage_path))
    assert UsdGeom.GetStageUpAxis(stage) == UsdGeom.Tokens.z
    assert UsdGeom.GetStageMetersPerUnit(stage) == 1.0
    assert UsdPhysics.GetStageKilogramsPerUnit(stage) == 1.0
    assert stage.GetDefaultPrim().GetPath() == "/World"
    scene = UsdPhysics.Scene(stage.GetPrimAtPath("/World/PhysicsScene"))
    assert tuple(scene.GetGravityDirectionAttr().Get()) == (0.0, 0.0, -1.0)


def test_physics_parser_sees_articulations_bodies_joints(stage_path):
    stage = Usd.Stage.Open(str(stage_path))
    parsed = UsdPhysics.UsdPhysicsLoadStageFromPrimRange(stage, ["/World"])
    paths = {str(kind).split(".")[-1]: sorted(str(p) for p in v[0]) for kind, v in parsed.items()}
    root = "/World/Objects"
    assert paths["Articulation"] == sorted(
        f"{root}/{i}" for i in ("cabinet", "laptop", "door", "big_cabinet", "loose")
    )
    assert len(paths["RigidBody"]) == 5 + 2 + 3 + 5 + 2
    assert len(paths["RevoluteJoint"]) == 2 + 1 + 2 + 2 + 1
    assert len(paths["PrismaticJoint"]) == 2 + 2
    # one root FixedJoint per fixed-base object, none for the floating one
    assert paths["FixedJoint"] == sorted(
        f"{root}/{i}/joints/root" for i in ("cabinet", "laptop", "door", "big_cabinet")
    )


def test_joint_bodies_axes_and_degree_limits(stage_path):
    stage = Usd.Stage.Open(str(stage_path))
    parsed = UsdPhysics.UsdPhysicsLoadStageFromPrimRange(stage, ["/World"])
    revolute = dict(zip(*parsed[UsdPhysics.ObjectType.RevoluteJoint], strict=True))
    hinge = revolute[stage.GetPrimAtPath("/World/Objects/door/joints/handle_turn").GetPath()]
    assert str(hinge.body0) == "/World/Objects/door/leaf"
    assert str(hinge.body1) == "/World/Objects/door/handle"
    assert hinge.axis == UsdPhysics.Axis.X
    assert math.isclose(hinge.limit.lower, 0.0) and math.isclose(
        hinge.limit.upper, math.degrees(0.8), rel_tol=1e-6
    )

    prismatic = dict(zip(*parsed[UsdPhysics.ObjectType.PrismaticJoint], strict=True))
    slide = prismatic[
        stage.GetPrimAtPath("/World/Objects/big_cabinet/joints/drawer_0_slide").GetPath()
    ]
    # the drawer's travel scales with the object: 0.35 m at scale 1 -> 0.595 m at 1.7
    assert math.isclose(slide.limit.upper, 0.35 * 1.7, rel_tol=1e-6)


def _world_axis(stage, joint_path):
    """The joint's X axis (its motion axis) in the world, from body0 and localRot0."""
    joint = UsdPhysics.Joint(stage.GetPrimAtPath(joint_path))
    body0 = stage.GetPrimAtPath(joint.GetBody0Rel().GetTargets()[0])
    world = np.array(UsdGeom.XformCache().GetLocalToWorldTransform(body0)).T  # column-major
    q = joint.GetLocalRot0Attr().Get()
    from scipy.spatial.transform import Rotation

    local = Rotation.from_quat([*q.GetImaginary(), q.GetReal()]).as_matrix()
    return world[:3, :3] @ local[:, 0]


def test_axes_point_the_right_way_in_the_world(stage_path, scene_objects):
    stage = Usd.Stage.Open(str(stage_path))
    assert np.allclose(
        _world_axis(stage, "/World/Objects/cabinet/joints/door_right_hinge"), [0, 0, 1], atol=1e-6
    )
    assert np.allclose(
        _world_axis(stage, "/World/Objects/cabinet/joints/drawer_0_slide"), [0, -1, 0], atol=1e-6
    )
    big = scene_objects[3]
    expected = big.transform[:3, :3] @ np.array([0.0, -1.0, 0.0])
    assert np.allclose(
        _world_axis(stage, "/World/Objects/big_cabinet/joints/drawer_0_slide"), expected, atol=1e-6
    )


def test_object_placed_by_translate_and_orient_only(stage_path, scene_objects):
    stage = Usd.Stage.Open(str(stage_path))
    xform = UsdGeom.Xformable(stage.GetPrimAtPath("/World/Objects/big_cabinet"))
    ops = [op.GetOpName() for op in xform.GetOrderedXformOps()]
    assert ops == ["xformOp:translate", "xformOp:orient"]
    q = xform.GetOrderedXformOps()[1].Get()
    assert np.allclose(
        [q.GetReal(), *q.GetImaginary()], quat_wxyz(scene_objects[3].transform[:3, :3])
    )


def test_links_carry_mass_collision_and_drives(stage_path, scene_objects):
    from assetio.physics import joint_dynamics

    stage = Usd.Stage.Open(str(stage_path))
    body = stage.GetPrimAtPath("/World/Objects/big_cabinet/body")
    small = stage.GetPrimAtPath("/World/Objects/cabinet/body")
    m_big = UsdPhysics.MassAPI(body).GetMassAttr().Get()
    m_small = UsdPhysics.MassAPI(small).GetMassAttr().Get()
    assert math.isclose(m_big / m_small, 1.7**3, rel_tol=1e-4)  # mass baked with the scale
    col = stage.GetPrimAtPath("/World/Objects/cabinet/body/collision_0")
    assert col.HasAPI(UsdPhysics.CollisionAPI) and col.HasAPI(UsdPhysics.MeshCollisionAPI)
    assert UsdGeom.Imageable(col).GetPurposeAttr().Get() == UsdGeom.Tokens.guide
    assert UsdPhysics.MeshCollisionAPI(col).GetApproximationAttr().Get() == "convexHull"
    # drives, friction and armature from assetio.physics; angular gains per degree
    laptop = joint_dynamics(scene_objects[1].object)["lid_hinge"]
    lid = stage.GetPrimAtPath("/World/Objects/laptop/joints/lid_hinge")
    drive = UsdPhysics.DriveAPI(lid, "angular")
    per_degree = math.pi / 180.0
    assert math.isclose(drive.GetStiffnessAttr().Get(), laptop.stiffness * per_degree, rel_tol=1e-6)
    assert math.isclose(drive.GetDampingAttr().Get(), laptop.damping * per_degree, rel_tol=1e-6)
    assert drive.GetTargetPositionAttr().Get() == 0.0
    assert math.isclose(lid.GetAttribute("newton:friction").Get(), laptop.friction, rel_tol=1e-6)
    assert math.isclose(lid.GetAttribute("newton:armature").Get(), laptop.armature, rel_tol=1e-6)
    assert laptop.friction > 0.0  # a horizontal hinge: its lid's weight held
    hinge = stage.GetPrimAtPath("/World/Objects/cabinet/joints/door_left_hinge")
    # PhysxSchema's JointStateAPI is not registered in usd-core: read the authored list
    assert (
        "PhysicsJointStateAPI:angular" in hinge.GetMetadata("apiSchemas").GetAddedOrExplicitItems()
    )
    assert hinge.GetAttribute("state:angular:physics:position").Get() == 0.0
    drawer = joint_dynamics(scene_objects[0].object)["drawer_0_slide"]
    slide = stage.GetPrimAtPath("/World/Objects/cabinet/joints/drawer_0_slide")
    stiffness = UsdPhysics.DriveAPI(slide, "linear").GetStiffnessAttr().Get()
    assert math.isclose(stiffness, drawer.stiffness, rel_tol=1e-6)  # N/m, not per degree


def test_write_is_atomic(tmp_path, monkeypatch):
    from pxr import Sdf

    target = tmp_path / "scene.usda"
    monkeypatch.setattr(Sdf.Layer, "Export", lambda self, path: False)
    with pytest.raises(Exception, match="USD export failed"):
        write_usd(examples.laptop(), target)
    assert list(tmp_path.iterdir()) == []  # no file, nor the asset's folders


def test_duplicate_ids_are_rejected(tmp_path):
    with pytest.raises(Exception, match=r"duplicate object ids \['laptop'\]"):
        write_usd([examples.laptop(), examples.laptop()], tmp_path / "s.usda")


# -- per-object assets ----------------------------------------------------------------------------

IDS = ("cabinet", "laptop", "door", "big_cabinet", "loose")


def _asset(stage_path, oid):
    return Usd.Stage.Open(str(stage_path.parent / "objects" / oid / f"{oid}.usda"))


def _world(prim) -> np.ndarray:
    return np.array(UsdGeom.XformCache().GetLocalToWorldTransform(prim)).T  # column-major


def _frame(pos, rot) -> np.ndarray:
    from scipy.spatial.transform import Rotation

    T = np.eye(4)
    T[:3, :3] = Rotation.from_quat([*rot.GetImaginary(), rot.GetReal()]).as_matrix()
    T[:3, 3] = pos
    return T


@pytest.mark.parametrize("oid", IDS)
def test_each_asset_opens_alone_as_its_own_articulation(stage_path, oid):
    asset = _asset(stage_path, oid)
    assert [e.GetMessage() for e in _errors(asset)] == []
    assert asset.GetDefaultPrim().GetPath() == f"/{oid}"
    assert UsdGeom.GetStageUpAxis(asset) == UsdGeom.Tokens.z
    assert UsdGeom.GetStageMetersPerUnit(asset) == 1.0
    assert UsdPhysics.GetStageKilogramsPerUnit(asset) == 1.0
    assert [p.GetPath() for p in asset.GetPseudoRoot().GetChildren()] == [f"/{oid}"]
    assert not [p for p in asset.Traverse() if p.IsA(UsdPhysics.Scene) or p.IsA(UsdGeom.Plane)]
    parsed = UsdPhysics.UsdPhysicsLoadStageFromPrimRange(asset, [f"/{oid}"])
    assert [str(p) for p in parsed[UsdPhysics.ObjectType.Articulation][0]] == [f"/{oid}"]
    assert asset.GetDefaultPrim().HasAPI(UsdPhysics.ArticulationRootAPI)


def test_an_asset_holds_what_the_scene_shows_of_it(stage_path):
    """The same bodies, joints, masses and drives, at the object's pose removed."""
    scene = Usd.Stage.Open(str(stage_path))
    for oid in IDS:
        asset = _asset(stage_path, oid)
        mine = [p for p in Usd.PrimRange(asset.GetDefaultPrim())]
        theirs = list(Usd.PrimRange(scene.GetPrimAtPath(f"/World/Objects/{oid}")))
        rel = [str(p.GetPath().MakeRelativePath(f"/{oid}")) for p in mine]
        assert rel == [str(p.GetPath().MakeRelativePath(f"/World/Objects/{oid}")) for p in theirs]
        pose = _world(scene.GetPrimAtPath(f"/World/Objects/{oid}"))
        for a, s in zip(mine, theirs, strict=True):
            if a.HasAPI(UsdPhysics.RigidBodyAPI):
                assert np.allclose(pose @ _world(a), _world(s), atol=1e-9), a.GetPath()
                mass = UsdPhysics.MassAPI(a).GetMassAttr().Get()
                assert mass == UsdPhysics.MassAPI(s).GetMassAttr().Get() > 0
            if a.HasAPI(UsdPhysics.DriveAPI, "angular"):
                k = UsdPhysics.DriveAPI(a, "angular").GetStiffnessAttr().Get()
                assert k == UsdPhysics.DriveAPI(s, "angular").GetStiffnessAttr().Get() > 0


@pytest.mark.parametrize("oid", ("cabinet", "big_cabinet"))
def test_the_weld_holds_the_root_where_it_stands_alone_and_in_the_scene(stage_path, oid):
    for stage, root in (
        (_asset(stage_path, oid), f"/{oid}"),
        (Usd.Stage.Open(str(stage_path)), f"/World/Objects/{oid}"),
    ):
        weld = UsdPhysics.FixedJoint(stage.GetPrimAtPath(f"{root}/joints/root"))
        assert weld.GetBody0Rel().GetTargets() == []  # the world
        (body,) = weld.GetBody1Rel().GetTargets()
        assert str(body) == f"{root}/body"
        world_side = _frame(weld.GetLocalPos0Attr().Get(), weld.GetLocalRot0Attr().Get())
        body_side = _frame(weld.GetLocalPos1Attr().Get(), weld.GetLocalRot1Attr().Get())
        assert np.allclose(world_side, _world(stage.GetPrimAtPath(body)) @ body_side, atol=1e-6)
    asset = _asset(stage_path, oid)
    assert tuple(UsdPhysics.Joint(asset.GetPrimAtPath(f"/{oid}/joints/root")).GetLocalPos0Attr()
                 .Get()) == (0.0, 0.0, 0.0)  # fmt: skip


def test_the_scene_references_each_asset_and_places_it(stage_path, scene_objects):
    from pxr import Sdf

    layer = Sdf.Layer.FindOrOpen(str(stage_path))
    for oid in IDS:
        spec = layer.GetPrimAtPath(f"/World/Objects/{oid}")
        refs = [r.assetPath for r in spec.referenceList.prependedItems]
        assert refs == [f"objects/{oid}/{oid}.usda"]
        # the scene layer holds the placement only: bodies and meshes live in the asset
        assert sorted(c.name for c in spec.nameChildren) == ([] if oid == "loose" else ["joints"])
    big = scene_objects[3].transform
    stage = Usd.Stage.Open(str(stage_path))
    assert np.allclose(_world(stage.GetPrimAtPath("/World/Objects/big_cabinet")), big, atol=1e-6)


def test_files_are_readable_by_all(tmp_path):
    old = os.umask(0o077)
    try:
        path = write_usd(examples.laptop(), tmp_path / "new" / "scene.usda")
    finally:
        os.umask(old)
    asset = tmp_path / "new" / "objects" / "laptop" / "laptop.usda"
    for p in (path, asset):
        assert stat.S_IMODE(p.stat().st_mode) == 0o644, p
    for p in (tmp_path / "new", asset.parent, asset.parent.parent):
        assert stat.S_IMODE(p.stat().st_mode) == 0o755, p


def test_a_rewrite_is_byte_identical(tmp_path, scene_objects):
    def tree(root):
        return {str(p.relative_to(root)): p.read_bytes() for p in root.rglob("*") if p.is_file()}

    write_usd(scene_objects, tmp_path / "a" / "scene.usda")
    write_usd(scene_objects, tmp_path / "b" / "scene.usda")
    a, b = tree(tmp_path / "a"), tree(tmp_path / "b")
    ids = sorted(p.id for p in scene_objects)
    assert sorted(a) == [*(f"objects/{i}/{i}.usda" for i in ids), "scene.usda"]
    assert a == b
