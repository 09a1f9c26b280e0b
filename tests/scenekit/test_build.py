"""scenekit build: objects where the scene says, jointed, reported; bad input rejected whole."""

from __future__ import annotations

import json
import logging
import math
import threading
import time
from dataclasses import dataclass, field, replace

import numpy as np
import pytest
import trimesh
from pxr import Usd, UsdGeom, UsdPhysics

from assetio import examples, read_urdf
from assetio.collision import CollisionConfig
from assetio.errors import SceneError
from assetio.transforms import rotation_from_quat
from scenekit import BuildOptions, build_scene
from scenekit.cli import EXIT_INPUT, EXIT_OK, EXIT_PARTIAL, main

from .conftest import POSES, FailingReconstructor, LookupReconstructor, write_scene

FAST = BuildOptions(collision=CollisionConfig(method="hull"))


def _posed_bounds(mesh_path, pose):
    mesh = trimesh.load(mesh_path, force="mesh", process=False)
    R = rotation_from_quat(pose.get("rotation", [1, 0, 0, 0]))
    s = np.broadcast_to(np.asarray(pose.get("scale", 1.0), dtype=float), (3,))
    pts = (mesh.vertices * s) @ R.T + np.asarray(pose.get("translation", [0, 0, 0]))
    return pts.min(0), pts.max(0)


def _stage_bounds(stage, prim_path):
    """World bounds of the visual (default-purpose) meshes under ``prim_path``."""
    pts = []
    for prim in Usd.PrimRange(stage.GetPrimAtPath(prim_path)):
        if not prim.IsA(UsdGeom.Mesh):
            continue
        mesh = UsdGeom.Mesh(prim)
        if mesh.ComputePurpose() != UsdGeom.Tokens.default_:
            continue
        T = np.array(mesh.ComputeLocalToWorldTransform(Usd.TimeCode.Default())).T
        local = np.array(mesh.GetPointsAttr().Get(), dtype=float)
        pts.append(local @ T[:3, :3].T + T[:3, 3])
    pts = np.vstack(pts)
    return pts.min(0), pts.max(0)


def test_build_places_every_object_where_the_scene_says(scene_path, tmp_path):
    out = tmp_path / "out"
    report = build_scene(scene_path, out, reconstructor=LookupReconstructor(), options=FAST)
    assert report.ok
    assert [o.status for o in report.objects] == ["articulated", "articulated", "rigid"]
    stage = Usd.Stage.Open(str(out / "scene.usda"))
    folder = out.parent / "scene"
    for oid, mesh in (
        ("cab", "cabinet.obj"),
        ("lap", "laptop.obj"),
        ("door", "door_with_handle.obj"),
    ):
        lo, hi = _stage_bounds(stage, f"/World/Objects/{oid}")
        want_lo, want_hi = _posed_bounds(folder / mesh, POSES[oid])
        assert np.allclose(lo, want_lo, atol=1e-4) and np.allclose(hi, want_hi, atol=1e-4), oid
    parsed = UsdPhysics.UsdPhysicsLoadStageFromPrimRange(stage, ["/World"])
    roots = sorted(str(p) for p in parsed[UsdPhysics.ObjectType.Articulation][0])
    # the laptop is jointed; the door, rigid, is welded to the world
    assert roots == ["/World/Objects/cab", "/World/Objects/door", "/World/Objects/lap"]


def test_report_gives_world_frame_joints(scene_path, tmp_path):
    out = tmp_path / "out"
    build_scene(scene_path, out, reconstructor=LookupReconstructor(), options=FAST)
    report = json.loads((out / "report.json").read_text())
    cab = next(o for o in report["objects"] if o["id"] == "cab")
    slide = next(j for j in cab["joints"] if j["name"] == "drawer_0_slide")
    R = rotation_from_quat(POSES["cab"]["rotation"])
    assert np.allclose(slide["axis"], R @ [0.0, -1.0, 0.0], atol=1e-6)
    assert math.isclose(slide["limits"][1], 0.35 * 1.2, rel_tol=1e-9)  # travel scales
    hinge = next(j for j in cab["joints"] if j["name"] == "door_left_hinge")
    origin = examples.cabinet().joint("door_left_hinge").origin[:3, 3]
    assert np.allclose(hinge["pivot"], R @ (1.2 * origin) + [1.0, 0.0, 0.0], atol=1e-6)
    assert set(cab["timings"]) == {"reconstruct", "collision", "export"}
    assert report["ok"] is True


def test_per_object_files(scene_path, tmp_path):
    out = tmp_path / "out"
    report = build_scene(scene_path, out, reconstructor=LookupReconstructor(), options=FAST)
    urdf = read_urdf(out / "objects" / "cab" / "urdf" / "cab.urdf")
    assert urdf.link("body").mesh.extents.max() == pytest.approx(1.2 * 1.0, rel=1e-6)
    assert (out / "objects" / "lap" / "mjcf" / "lap.xml").is_file()
    parts = sorted(p.name for p in (out / "objects" / "cab" / "parts").iterdir())
    assert parts == sorted(f"{link.name}.obj" for link in examples.cabinet().links)
    assert all((out / f).is_file() for f in report.files)


def test_density_hint_scales_mass(tmp_path):
    objects = [{"id": "lap", "mesh": "laptop.obj", "physics": {"density": 1000}}]
    dense = build_scene(
        write_scene(tmp_path / "a", objects),
        tmp_path / "oa",
        reconstructor=LookupReconstructor(),
        options=FAST,
    )
    objects[0]["physics"]["density"] = 250
    light = build_scene(
        write_scene(tmp_path / "b", objects),
        tmp_path / "ob",
        reconstructor=LookupReconstructor(),
        options=FAST,
    )
    m_dense = sum(p["mass_kg"] for p in dense.objects[0].parts)
    m_light = sum(p["mass_kg"] for p in light.objects[0].parts)
    assert m_dense == pytest.approx(4 * m_light, rel=1e-6)


def test_a_failed_reconstruction_is_exported_rigid_and_reported(scene_path, tmp_path):
    out = tmp_path / "out"
    report = build_scene(scene_path, out, reconstructor=FailingReconstructor(), options=FAST)
    assert not report.ok
    assert report.failed == ["cab", "lap"]
    cab = report.objects[0]
    assert cab.status == "failed" and "too thin" in cab.error
    stage = Usd.Stage.Open(str(out / "scene.usda"))
    assert stage.GetPrimAtPath("/World/Objects/cab/base").HasAPI(UsdPhysics.RigidBodyAPI)


def test_rebuild_replaces_the_old_output(scene_path, tmp_path):
    out = tmp_path / "out"
    build_scene(scene_path, out, reconstructor=FailingReconstructor(), options=FAST)
    build_scene(scene_path, out, reconstructor=LookupReconstructor(), options=FAST)
    assert json.loads((out / "report.json").read_text())["ok"] is True
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out", "scene"]


def test_cli_build_exit_codes(scene_path, tmp_path, monkeypatch, capsys):
    import scenekit.pipeline

    monkeypatch.setattr(scenekit.pipeline, "get_reconstructor", lambda *a: FailingReconstructor())
    args = ["build", scene_path, "--no-collision-decomposition", "-o"]
    assert main([*args, str(tmp_path / "a")]) == EXIT_PARTIAL
    assert "cab, lap" in capsys.readouterr().err
    assert main([*args, str(tmp_path / "b"), "--allow-partial"]) == EXIT_OK
    monkeypatch.setattr(scenekit.pipeline, "get_reconstructor", lambda *a: LookupReconstructor())
    assert main([*args, str(tmp_path / "c")]) == EXIT_OK
    assert main(["info", str(tmp_path / "c")]) == EXIT_OK
    assert "drawer_0_slide" in capsys.readouterr().out


def _mutate(data, field, value):
    target = data["objects"][0]
    *path, last = field.split(".")
    for key in path:
        target = target.setdefault(key, {})
    target[last] = value


@pytest.mark.parametrize(
    ("field", "value", "message"),
    [
        ("mesh", "nowhere.obj", r"objects\[0\]\.mesh: file 'nowhere.obj' does not exist"),
        ("pose.rotation", [0, 0, 0, 0], r"objects\[0\]\.pose\.rotation: quaternion has norm 0"),
        ("pose.scale", 0, r"objects\[0\]\.pose\.scale: Input should be greater than 0"),
        (
            "pose.translation",
            [0, float("nan"), 0],
            r"objects\[0\]\.pose\.translation\[1\]: .*finite",
        ),
        ("colour", "red", r"objects\[0\]\.colour: unknown field"),
        ("mesh", "../escape.obj", r"objects\[0\]\.mesh: path '../escape.obj' leaves the scene"),
    ],
    ids=["missing-mesh", "zero-quaternion", "zero-scale", "nan", "unknown-field", "escape"],
)
def test_bad_input_is_rejected_whole(tmp_path, capsys, field, value, message):
    path = write_scene(tmp_path / "scene")
    (tmp_path / "escape.obj").write_text((tmp_path / "scene" / "laptop.obj").read_text())
    data = json.loads((tmp_path / "scene" / "scene.json").read_text())
    _mutate(data, field, value)
    (tmp_path / "scene" / "scene.json").write_text(json.dumps(data))
    out = tmp_path / "out"
    with pytest.raises(SceneError, match=message):
        build_scene(path, out, reconstructor=LookupReconstructor(), options=FAST)
    assert main(["build", path, "-o", str(out), "--reconstructor", "rigid"]) == EXIT_INPUT
    err = capsys.readouterr().err
    assert "scene.json: objects[0]." in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["escape.obj", "scene"]  # nothing written


def test_unreadable_mesh_and_bad_json(tmp_path):
    path = write_scene(tmp_path / "scene")
    (tmp_path / "scene" / "laptop.obj").write_text("this is not a mesh\n")
    message = r"objects\[1\]\.mesh 'laptop.obj': the mesh has no triangles"
    with pytest.raises(SceneError, match=message):
        build_scene(path, tmp_path / "out", reconstructor=LookupReconstructor(), options=FAST)
    (tmp_path / "scene" / "scene.json").write_text('{"name": "x", ')
    with pytest.raises(SceneError, match=r"scene\.json: not JSON: line 1"):
        build_scene(path, tmp_path / "out", reconstructor=LookupReconstructor(), options=FAST)
    assert not (tmp_path / "out").exists()


def test_bad_options():
    with pytest.raises(ValueError, match="formats"):
        BuildOptions(formats=("usd", "gltf"))
    with pytest.raises(ValueError, match="device"):
        BuildOptions(device="tpu")


@pytest.mark.parametrize("index", [-1, 99])
def test_a_face_index_outside_the_mesh_is_rejected_whole(tmp_path, capsys, index):
    path = write_scene(tmp_path / "scene")
    ply = "\n".join(
        ["ply", "format ascii 1.0", "element vertex 3", "property float x", "property float y",
         "property float z", "element face 1", "property list uchar int vertex_indices",
         "end_header", "0 0 0", "1 0 0", "0 1 0", f"3 0 1 {index}", ""]
    )  # fmt: skip
    (tmp_path / "scene" / "bad.ply").write_text(ply)
    data = json.loads((tmp_path / "scene" / "scene.json").read_text())
    data["objects"][1]["mesh"] = "bad.ply"
    (tmp_path / "scene" / "scene.json").write_text(json.dumps(data))
    out = tmp_path / "out"
    assert main(["build", path, "-o", str(out), "--reconstructor", "rigid"]) == EXIT_INPUT
    err = capsys.readouterr().err
    assert f"objects[1].mesh 'bad.ply': a face refers to vertex {index}, outside" in err
    assert not out.exists()


def _joint_report(verdict, limits=(0.0, 1.2), deepest=0.0):
    return {
        "snap_degrees": 2.5,
        "pivot_moved": 0.03,
        "reversed": verdict == "cut",
        "limits_before": [0.0, 1.5707963267948966],
        "limits": list(limits),
        "penetration": {"25": 0.0, "50": deepest / 2, "100": deepest},
        "verdict": verdict,
    }


REFINEMENT = {
    "door_left_hinge": _joint_report("ok"),
    "door_right_hinge": _joint_report("cut"),
    "drawer_0_slide": _joint_report("fails", limits=(0.0, 0.35), deepest=0.042),
    "drawer_1_slide": _joint_report("immobile", limits=(0.0, 0.35), deepest=0.08),
}


@dataclass
class RefinedLookupReconstructor:
    """The shipped examples, the cabinet carrying a prepared refinement report."""

    name: str = "refined-lookup"

    def reconstruct(self, mesh, *, category=None):
        obj = LookupReconstructor().reconstruct(mesh, category=category)
        if obj.name != "cabinet":
            return obj
        return replace(obj, metadata={**obj.metadata, "refinement": REFINEMENT})


def test_report_carries_each_joints_refinement_under_its_exported_name(scene_path, tmp_path):
    out = tmp_path / "out"
    build_scene(scene_path, out, reconstructor=RefinedLookupReconstructor(), options=FAST)
    report = json.loads((out / "report.json").read_text())
    cab = next(o for o in report["objects"] if o["id"] == "cab")
    assert {j["name"]: j["refinement"] for j in cab["joints"] if j["type"] != "fixed"} == REFINEMENT
    # the names are those of the written files
    urdf = read_urdf(out / "objects" / "cab" / "urdf" / "cab.urdf")
    stage = Usd.Stage.Open(str(out / "scene.usda"))
    usd = {
        prim.GetAttribute("scenekit:name").Get()
        for prim in Usd.PrimRange(stage.GetPrimAtPath("/World/Objects/cab"))
        if prim.IsA(UsdPhysics.Joint) and prim.HasAttribute("scenekit:name")
    }
    assert set(REFINEMENT) <= {j.name for j in urdf.joints}
    assert set(REFINEMENT) <= usd
    lap = next(o for o in report["objects"] if o["id"] == "lap")
    assert [j["refinement"] for j in lap["joints"]] == [None]  # not refined: none reported
    assert lap["warnings"] == []


def test_a_joint_that_still_fails_is_warned_about(scene_path, tmp_path, caplog):
    out = tmp_path / "out"
    with caplog.at_level(logging.WARNING, logger="scenekit.pipeline"):
        report = build_scene(
            scene_path, out, reconstructor=RefinedLookupReconstructor(), options=FAST
        )
    cab = report.objects[0]
    assert report.ok and cab.status == "articulated"  # kept jointed, as predicted
    assert cab.warnings == [
        "joint drawer_0_slide: not physically possible (refinement verdict 'fails': the part "
        "penetrates the object by up to 4.2% of its longest side)",
        "joint drawer_1_slide: not physically possible (refinement verdict 'immobile': the part "
        "cannot move either way without penetrating the object)",
    ]
    assert json.loads((out / "report.json").read_text())["objects"][0]["warnings"] == cab.warnings
    logged = [r.getMessage() for r in caplog.records if r.levelno == logging.WARNING]
    assert logged == [f"cab: {w}" for w in cab.warnings]


def test_cli_build_shows_the_refinement_warning(scene_path, tmp_path, monkeypatch, caplog):
    import scenekit.pipeline

    monkeypatch.setattr(
        scenekit.pipeline, "get_reconstructor", lambda *a: RefinedLookupReconstructor()
    )
    args = ["build", scene_path, "--no-collision-decomposition", "-o", str(tmp_path / "out")]
    with caplog.at_level(logging.WARNING):
        assert main(args) == EXIT_OK  # a warning, not a failure
    logged = [r.getMessage() for r in caplog.records if r.name == "scenekit.pipeline"]
    assert any(m.startswith("cab: joint drawer_0_slide: not physically possible") for m in logged)


def _files(out):
    """Every file of a build by content; report.json without what differs run to run."""
    files = {str(p.relative_to(out)): p.read_bytes() for p in out.rglob("*") if p.is_file()}
    report = json.loads(files.pop("report.json"))
    for obj in report["objects"]:
        assert set(obj.pop("timings")) == {"reconstruct", "collision", "export"}
    del report["out"], report["seconds"]
    return files, report


def test_a_parallel_build_writes_the_same_files_as_a_serial_one(scene_path, tmp_path):
    from scenekit.reconstructors import get_reconstructor

    network = get_reconstructor("auto")  # the network when installed: its threads matter
    stages = {1: [], 2: []}
    for workers in (1, 2):
        build_scene(
            scene_path, tmp_path / f"out{workers}", reconstructor=network,
            options=replace(FAST, workers=workers),
            progress=lambda oid, stage, w=workers: stages[w].append((oid, stage)),
        )  # fmt: skip
    serial, parallel = _files(tmp_path / "out1"), _files(tmp_path / "out2")
    assert sorted(serial[0]) == sorted(parallel[0])
    for name, data in serial[0].items():
        assert parallel[0][name] == data, name
    assert serial[1] == parallel[1]
    every = {(o, s) for o in ("cab", "lap", "door") for s in STAGES}
    assert sorted(stages[1]) == sorted(stages[2]) == sorted(every)


STAGES = ("reconstruct", "collision", "place", "export")


@dataclass
class ThreadRecordingReconstructor:
    """LookupReconstructor that notes the thread of each call."""

    name: str = "threads"
    threads: set = field(default_factory=set)

    def reconstruct(self, mesh, *, category=None):
        self.threads.add(threading.get_ident())
        time.sleep(0.2)  # long enough that the other thread takes the next object
        return LookupReconstructor().reconstruct(mesh, category=category)


def test_objects_are_built_on_several_threads_with_the_one_reconstructor(scene_path, tmp_path):
    recorder = ThreadRecordingReconstructor()
    report = build_scene(
        scene_path, tmp_path / "out", reconstructor=recorder, options=replace(FAST, workers=2)
    )
    assert [o.status for o in report.objects] == ["articulated", "articulated", "rigid"]
    assert len(recorder.threads) == 2  # cab and lap at once: neither waited for the other
    serial = ThreadRecordingReconstructor()
    one = replace(FAST, workers=1)
    build_scene(scene_path, tmp_path / "one", reconstructor=serial, options=one)
    assert serial.threads == {threading.get_ident()}


def test_a_failure_in_a_worker_is_reported_as_in_a_serial_build(scene_path, tmp_path, caplog):
    with caplog.at_level(logging.WARNING, logger="scenekit.pipeline"):
        report = build_scene(
            scene_path, tmp_path / "out", reconstructor=FailingReconstructor(),
            options=replace(FAST, workers=2),
        )  # fmt: skip
    assert [o.status for o in report.objects] == ["failed", "failed", "rigid"]
    logged = sorted(r.getMessage() for r in caplog.records if r.levelno == logging.WARNING)
    assert logged == [
        f"{oid}: reconstruction failed (ReconstructionError: the mesh is too thin to read): "
        "exported as one rigid body"
        for oid in ("cab", "lap")
    ]


@pytest.mark.parametrize("workers", [0, -2, 1.5, True])
def test_workers_must_be_a_whole_number(workers):
    with pytest.raises(ValueError, match=f"workers must be a whole number >= 1, got {workers!r}"):
        BuildOptions(workers=workers)


def test_each_object_is_its_own_asset_that_the_scene_references(scene_path, tmp_path):
    from pxr import Sdf, UsdValidation

    out = tmp_path / "out"
    report = build_scene(scene_path, out, reconstructor=LookupReconstructor(), options=FAST)
    validators = UsdValidation.ValidationRegistry().GetOrLoadAllValidators()
    layer = Sdf.Layer.FindOrOpen(str(out / "scene.usda"))
    for oid in ("cab", "lap", "door"):
        rel = f"objects/{oid}/{oid}.usda"
        assert rel in report.files
        asset = Usd.Stage.Open(str(out / rel))
        errors = [
            e.GetMessage()
            for e in UsdValidation.ValidationContext(validators).Validate(asset)
            if e.GetType() == UsdValidation.ValidationErrorType.Error
        ]
        assert errors == [], oid
        root = asset.GetDefaultPrim()
        assert root.GetPath() == f"/{oid}" and root.HasAPI(UsdPhysics.ArticulationRootAPI)
        assert not [p for p in asset.Traverse() if p.IsA(UsdPhysics.Scene)]
        refs = layer.GetPrimAtPath(f"/World/Objects/{oid}").referenceList.prependedItems
        assert [r.assetPath for r in refs] == [rel]
    # the door is rigid, welded: a one-body articulation with its weld in the asset
    door = Usd.Stage.Open(str(out / "objects/door/door.usda"))
    assert door.GetPrimAtPath("/door/joints/root").IsA(UsdPhysics.FixedJoint)


def test_export_example_makes_collision_shapes_as_a_build_does(tmp_path, monkeypatch):
    import assetio.collision
    from scenekit.pipeline import BUILD_COLLISION

    seen = []
    real = assetio.collision.with_collision

    def recording(obj, config):
        seen.append(config)
        return real(obj, CollisionConfig(method="hull"))  # the hull keeps the test fast

    monkeypatch.setattr(assetio.collision, "with_collision", recording)
    assert main(["export-example", "laptop", "-o", str(tmp_path / "a")]) == EXIT_OK
    assert main(["export-example", "laptop", "-o", str(tmp_path / "b"),
                 "--no-collision-decomposition"]) == EXIT_OK  # fmt: skip
    assert seen == [BUILD_COLLISION, CollisionConfig(method="hull")]
    asset = Usd.Stage.Open(str(tmp_path / "a" / "objects" / "laptop" / "laptop.usda"))
    assert asset.GetDefaultPrim().HasAPI(UsdPhysics.ArticulationRootAPI)
