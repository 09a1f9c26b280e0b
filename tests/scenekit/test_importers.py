"""Importers, fed what upstream really gives.

SAM 3D Objects: the dict ``Inference.__call__`` returns (torch tensors of shapes
(1, 4), (1, 3), (1, 3); ``glb`` a Trimesh written Y-up by its ``to_glb``; a
(H, W, 3) pointmap in the PyTorch3D camera frame), made here from a known world
seen by a camera pitched 20° down. MIDI: ``trimesh.Scene(meshes).export(...)``
of unnamed meshes in a normalised box, as its ``scripts/inference_midi.py`` does.
"""

from __future__ import annotations

import json
import logging

import numpy as np
import pytest
import trimesh
from pxr import Usd, UsdGeom
from scipy.spatial.transform import Rotation

from assetio.errors import SceneError
from assetio.importers import import_midi, import_sam3d
from assetio.scene import load_scene
from scenekit.cli import EXIT_INPUT, EXIT_OK, EXIT_USAGE, main
from scenekit.importers import save_sam3d

PITCH = np.radians(20.0)
CAMERA = np.array([0.0, 0.0, 1.4])  # world position, metres
K = np.array([[150.0, 0.0, 80.0], [0.0, 150.0, 60.0], [0.0, 0.0, 1.0]])  # pixels of 160 x 120
#: world -> PyTorch3D camera (rows: the camera's +X left, +Y up, +Z forward in the world)
A = np.array(
    [[-1.0, 0.0, 0.0], [0.0, np.sin(PITCH), np.cos(PITCH)], [0.0, np.cos(PITCH), -np.sin(PITCH)]]
)
Y_UP = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])  # upstream to_glb: v @ Y_UP
# id, local extents (longest 1, SAM 3D's canonical box), yaw, scale, world xy; standing on z = 0
OBJECTS = (
    ("cabinet", (0.5, 0.4, 1.0), 0.4, 1.2, (-0.5, 2.6)),
    ("table", (1.0, 0.6, 0.7), -0.3, 1.1, (0.7, 3.0)),
)


def _world(extents, yaw, scale, xy):
    """The object's canonical mesh and its world pose (column vectors): R, t."""
    local = trimesh.creation.box(extents=extents)
    R = Rotation.from_rotvec([0.0, 0.0, yaw]).as_matrix()
    t = np.array([*xy, scale * extents[2] / 2])
    return local, R, t


def sam3d_output(extents, yaw, scale, xy, pointmap, as_tensor=True):
    """What upstream's Inference.__call__ returns for one object (the keys we use, and some)."""
    local, R_w, t_w = _world(extents, yaw, scale, xy)
    M = A @ R_w  # local -> camera
    R = M.T  # PyTorch3D composes row vectors: p_cam = s * p @ R + t
    t = A @ (t_w - CAMERA)
    glb = trimesh.Trimesh(local.vertices @ Y_UP, local.faces, process=False)
    glb.visual.vertex_colors = np.tile([200, 120, 40, 255], (len(glb.vertices), 1))
    out = {
        "rotation": Rotation.from_matrix(R).as_quat(scalar_first=True)[None],
        "translation": t[None],
        "scale": np.full((1, 3), scale),
        "glb": glb,
        "pointmap": pointmap,
        "pointmap_colors": np.zeros_like(pointmap),
        "downsample_factor": 1.0,
    }
    for key in ("rotation", "translation", "scale", "pointmap", "pointmap_colors"):
        out[key] = out[key].astype(np.float32)
    if as_tensor:
        torch = pytest.importorskip("torch")
        out = {k: torch.from_numpy(v) if isinstance(v, np.ndarray) else v for k, v in out.items()}
        out["coords"] = torch.zeros((5, 4), dtype=torch.int32)
    return out


def world_meshes():
    meshes = {}
    for oid, extents, yaw, scale, xy in OBJECTS:
        local, R, t = _world(extents, yaw, scale, xy)
        meshes[oid] = trimesh.Trimesh((scale * local.vertices) @ R.T + t, local.faces)
    return meshes


def scene_pointmap(noise=0.003):
    """(120, 160, 3) float32: the floor, a back wall and the objects, PyTorch3D camera frame."""
    import open3d as o3d

    floor = trimesh.creation.box(extents=(20, 20, 0.02), transform=_at(0, 0, -0.01))
    wall = trimesh.creation.box(extents=(20, 0.1, 3), transform=_at(0, 5.0, 1.5))
    scene = o3d.t.geometry.RaycastingScene()
    for mesh in [floor, wall, *world_meshes().values()]:
        scene.add_triangles(mesh.vertices.astype(np.float32), mesh.faces.astype(np.uint32))
    v, u = np.mgrid[0:120, 0:160] + 0.5
    d_cam = np.stack([-(u - K[0, 2]) / K[0, 0], -(v - K[1, 2]) / K[1, 1], np.ones_like(u)], -1)
    d_world = d_cam.reshape(-1, 3) @ A  # A.T @ d for each row
    rays = np.hstack([np.broadcast_to(CAMERA, d_world.shape), d_world]).astype(np.float32)
    hit = scene.cast_rays(o3d.core.Tensor(rays))["t_hit"].numpy().reshape(120, 160, 1)
    rng = np.random.default_rng(1)
    points = d_cam * hit * (1 + noise * rng.standard_normal(hit.shape))
    points[~np.isfinite(hit[..., 0])] = np.nan
    return points.astype(np.float32)


def _at(x, y, z):
    return trimesh.transformations.translation_matrix((x, y, z))


def _posed_world(scene, obj):
    mesh = trimesh.load(scene.path(obj.mesh), force="mesh", process=False)
    pose = obj.pose.to_pose()
    return (mesh.vertices * pose.scale) @ pose.rotation.T + pose.translation


def _tilt(scene, obj) -> float:
    up = obj.pose.to_pose().rotation @ [0.0, 0.0, 1.0]
    return float(np.degrees(np.arccos(np.clip(up[2], -1, 1))))


@pytest.fixture(scope="module")
def pointmap():
    pytest.importorskip("open3d")
    return scene_pointmap()


@pytest.fixture
def sam3d_folder(tmp_path, pointmap):
    folder = tmp_path / "sam3d_out"
    for oid, *args in OBJECTS:
        save_sam3d(
            sam3d_output(*args, pointmap),
            folder,
            oid,
            category="StorageFurniture" if oid == "cabinet" else "Table",
            image=np.zeros((240, 320, 3), np.uint8),
            mask=np.ones((240, 320), bool),
        )
    return folder


def test_save_sam3d_writes_upstreams_glb_and_pose_as_they_are(sam3d_folder):
    assert sorted(p.name for p in sam3d_folder.iterdir()) == [
        "cabinet.glb", "cabinet.json", "cabinet.png", "image.png", "pointmap.npz",
        "table.glb", "table.json", "table.png",
    ]  # fmt: skip
    pose = json.loads((sam3d_folder / "cabinet.json").read_text())
    assert np.shape(pose["rotation"]) == (1, 4) and np.shape(pose["scale"]) == (1, 3)
    assert pose["category"] == "StorageFurniture"
    glb = trimesh.load(sam3d_folder / "cabinet.glb", force="mesh", process=False)
    assert np.allclose(glb.extents, [0.5, 1.0, 0.4])  # Y-up: the 1.0 tall side is glTF's +Y


def test_a_camera_pitched_20_degrees_gives_upright_objects_on_the_floor(sam3d_folder, tmp_path):
    scene = load_scene(import_sam3d(sam3d_folder, tmp_path / "scene" / "scene.json"))
    truth = world_meshes()
    assert [o.id for o in scene.objects] == ["cabinet", "table"]
    assert [o.category for o in scene.objects] == ["StorageFurniture", "Table"]
    for obj in scene.objects:
        assert _tilt(scene, obj) < 0.5, obj.id
        world = _posed_world(scene, obj)
        assert world[:, 2].min() == pytest.approx(0.0, abs=1e-6)  # resting on the floor
        assert np.allclose(world, truth[obj.id].vertices, atol=0.03), obj.id
    # the camera: the pointmap's intrinsics, fitted, in pixels of the 320 x 240 image
    cam = scene.camera
    assert (cam.width, cam.height) == (320, 240)
    assert [cam.fx, cam.fy, cam.cx, cam.cy] == pytest.approx([300, 300, 160, 120], rel=0.01)


def test_without_the_floor_the_pitch_tilts_objects_and_up_straightens_them(
    sam3d_folder, tmp_path, caplog
):
    (sam3d_folder / "pointmap.npz").unlink()
    with caplog.at_level(logging.WARNING, logger="assetio.importers"):
        level = load_scene(import_sam3d(sam3d_folder, tmp_path / "a" / "scene.json"))
    assert "no pointmap.npz and no --up: the camera is taken as level" in caplog.text
    assert [_tilt(level, o) for o in level.objects] == pytest.approx([20.0, 20.0], abs=1e-3)
    up = f"0,{np.cos(PITCH)},{-np.sin(PITCH)}"
    out = tmp_path / "b" / "scene.json"
    assert main(["import", "sam3d", str(sam3d_folder), "-o", str(out), "--up", up]) == EXIT_OK
    upright = load_scene(out)
    assert [_tilt(upright, o) for o in upright.objects] == pytest.approx([0.0, 0.0], abs=1e-4)
    assert upright.camera is None  # no pointmap, no intrinsics


def test_the_dump_builds_with_its_objects_upright(sam3d_folder, tmp_path):
    scene = tmp_path / "scene" / "scene.json"
    assert main(["import", "sam3d", str(sam3d_folder), "-o", str(scene)]) == EXIT_OK
    out = tmp_path / "out"
    code = main(
        [
            *("build", str(scene), "-o", str(out), "--reconstructor", "rigid"),
            "--no-collision-decomposition",
        ]
    )
    assert code == EXIT_OK
    assert main(["validate", str(out)]) == EXIT_OK  # Newton and MuJoCo, gravity on
    stage = Usd.Stage.Open(str(out / "scene.usda"))
    cache = UsdGeom.BBoxCache(Usd.TimeCode.Default(), [UsdGeom.Tokens.default_])
    for oid, mesh in world_meshes().items():
        box = cache.ComputeWorldBound(
            stage.GetPrimAtPath(f"/World/Objects/{oid}")
        ).ComputeAlignedRange()
        lo, hi = np.array(box.GetMin()), np.array(box.GetMax())
        assert np.allclose(lo, mesh.bounds[0], atol=0.03), oid
        assert np.allclose(hi, mesh.bounds[1], atol=0.03), oid  # a 20° tilt: 0.2 m off


@pytest.mark.parametrize("form", ["json (1, 4) of numpy", "npz"])
def test_pose_files_as_upstream_tensors_would_be_saved(tmp_path, pointmap, form):
    folder = tmp_path / "dump"
    folder.mkdir()
    oid, *args = OBJECTS[0]
    output = sam3d_output(*args, pointmap, as_tensor=False)
    output["glb"].export(folder / f"{oid}.glb")
    pose = {k: output[k] for k in ("rotation", "translation", "scale")}
    if form == "npz":
        np.savez(folder / f"{oid}.npz", **pose)
    else:
        (folder / f"{oid}.json").write_text(json.dumps({k: v.tolist() for k, v in pose.items()}))
    scene = load_scene(import_sam3d(folder, tmp_path / "s" / "scene.json", up=A[:, 2]))
    (obj,) = scene.objects
    assert _tilt(scene, obj) < 1e-4
    assert np.allclose(np.ptp(_posed_world(scene, obj), axis=0)[2], 1.2, atol=1e-5)


def test_posed_glbs_in_the_camera_frame(tmp_path, pointmap):
    """As upstream's 3Dfy_results/0.glb: glTF's camera frame (+X right, +Y up, -Z forward)."""
    folder = tmp_path / "posed"
    folder.mkdir()
    for oid, mesh in world_meshes().items():
        camera = (mesh.vertices - CAMERA) @ A.T  # PyTorch3D camera
        gl = trimesh.Trimesh(camera * [-1.0, 1.0, -1.0], mesh.faces)
        gl.export(folder / f"{oid}.glb")
    np.savez(folder / "pointmap.npz", pointmap=pointmap, intrinsics=K / [[160], [120], [1]])
    out = tmp_path / "s" / "scene.json"
    assert main(["import", "sam3d", str(folder), "-o", str(out), "--posed"]) == EXIT_OK
    scene = load_scene(out)
    truth = world_meshes()
    for obj in scene.objects:
        assert np.allclose(_posed_world(scene, obj), truth[obj.id].vertices, atol=0.03), obj.id
    # normalised intrinsics (MoGe's) in pixels of the pointmap, there being no image
    assert [scene.camera.fx, scene.camera.cx, scene.camera.width] == pytest.approx([150, 80, 160])


def test_sam3d_errors(tmp_path, sam3d_folder, capsys):
    (sam3d_folder / "table.json").unlink()
    with pytest.raises(SceneError, match=r"table\.glb has no pose file table\.json or table\.npz"):
        import_sam3d(sam3d_folder, tmp_path / "s.json")
    (sam3d_folder / "table.json").write_text(
        json.dumps({"rotation": [[0, 0, 0, 0]], "translation": [[0, 0, 0]], "scale": [[1, 1, 1]]})
    )
    assert main(["import", "sam3d", str(sam3d_folder), "-o", str(tmp_path / "s.json")]) == 3
    assert "table.json: rotation: quaternion has norm 0" in capsys.readouterr().err
    (sam3d_folder / "table.json").write_text(
        json.dumps({"rotation": [1, 0, 0, 0], "translation": [[0, 0]], "scale": 1})
    )
    with pytest.raises(SceneError, match=r"table\.json: translation must be 3 finite numbers"):
        import_sam3d(sam3d_folder, tmp_path / "s.json")
    assert not (tmp_path / "s.json").exists()
    args = ["import", "sam3d", str(sam3d_folder), "-o", str(tmp_path / "s.json")]
    assert main([*args, "--up", "0,0,0"]) == EXIT_INPUT
    assert "up: expected three finite numbers not all 0" in capsys.readouterr().err
    assert main([*args, "--room-height", "2.7"]) == EXIT_USAGE
    assert "--room-height is not an option of the sam3d importer" in capsys.readouterr().err
    with pytest.raises(SceneError, match=r"save_sam3d\('x'\): the output has no glb"):
        save_sam3d({"rotation": [[1, 0, 0, 0]]}, tmp_path, "x")


# -- MIDI -----------------------------------------------------------------------------------------

KITCHEN = (  # label, extents (metres), centre xy; standing on the floor
    ("Refrigerator", (0.7, 0.7, 1.8), (-1.2, 1.5)),
    ("StorageFurniture", (1.2, 0.6, 0.9), (0.0, 1.6)),
    ("Table", (1.0, 0.8, 0.75), (0.3, 0.2)),
)


def midi_glb(path, wall=True):
    """MIDI's output.glb: the scene normalised into [-1.005, 1.005]^3, Y-up, unnamed meshes."""
    meshes = [trimesh.creation.box(extents=e, transform=_at(*xy, e[2] / 2)) for _, e, xy in KITCHEN]
    if wall:  # a wall to the ceiling, 2.7 m
        meshes.append(trimesh.creation.box(extents=(4, 0.1, 2.7), transform=_at(0, 2.2, 1.35)))
    lo = np.min([m.bounds[0] for m in meshes], axis=0)
    hi = np.max([m.bounds[1] for m in meshes], axis=0)
    unit = 2.0 / float(np.max(hi - lo))
    out = []
    for m in meshes:
        v = (m.vertices - (lo + hi) / 2) * unit
        out.append(trimesh.Trimesh((v @ Y_UP).astype(np.float32), m.faces))
    assert np.abs(np.vstack([m.vertices for m in out])).max() <= 1.005
    trimesh.Scene(out).export(path)
    return path


def _heights(scene):
    return {
        o.id: float(np.ptp(trimesh.load(scene.path(o.mesh), force="mesh").vertices[:, 2]))
        for o in scene.objects
    }


def test_midi_room_height_gives_metres(tmp_path):
    glb = midi_glb(tmp_path / "output.glb")
    out = tmp_path / "m" / "scene.json"
    labels = "Refrigerator,StorageFurniture,Table,Wall"
    code = main(
        ["import", "midi", str(glb), "-o", str(out), "--room-height", "2.7", "--labels", labels]
    )
    assert code == EXIT_OK
    scene = load_scene(out)
    assert [o.id for o in scene.objects] == [
        "refrigerator_0", "storagefurniture_1", "table_2", "wall_3",
    ]  # fmt: skip
    assert [o.category for o in scene.objects] == labels.split(",")
    heights = _heights(scene)
    assert 1.6 <= heights["refrigerator_0"] <= 2.0
    assert heights["refrigerator_0"] == pytest.approx(1.8, abs=1e-4)
    for obj in scene.objects:
        world = _posed_world(scene, obj)
        assert world[:, 2].min() == pytest.approx(0.0, abs=1e-5)  # all on the floor
        assert obj.pose.rotation == [1.0, 0.0, 0.0, 0.0]
    fridge = _posed_world(scene, scene.objects[0])
    table = _posed_world(scene, scene.objects[2])
    gap = table.mean(axis=0)[:2] - fridge.mean(axis=0)[:2]
    assert np.allclose(gap, [1.5, -1.3], atol=1e-4)  # where they stood, in metres


def test_midi_reference_scale_and_the_prior(tmp_path, caplog):
    glb = midi_glb(tmp_path / "output.glb", wall=False)
    heights = {}
    for name, extra in (
        ("reference", {"reference": ("1", 0.9)}),
        ("prior", {"labels": ["Refrigerator", "StorageFurniture", "Table"]}),
        ("unlabelled", {}),
    ):
        with caplog.at_level(logging.WARNING, logger="assetio.importers"):
            caplog.clear()
            scene = load_scene(import_midi(glb, tmp_path / name / "scene.json", **extra))
        heights[name] = sorted(_heights(scene).values())
        warned = "no scale was given" in caplog.text
        assert warned == (name != "reference"), name
    assert heights["reference"] == pytest.approx([0.75, 0.9, 1.8], abs=1e-4)
    assert heights["prior"] == pytest.approx([0.75, 0.9, 1.8], abs=1e-4)  # a usual fridge
    assert heights["unlabelled"][-1] == pytest.approx(0.9, abs=1e-4)  # the guess
    scene = load_scene(import_midi(glb, tmp_path / "s" / "scene.json", scale=1.0))
    assert [o.id for o in scene.objects] == ["object_0", "object_1", "object_2"]


def test_midi_errors(tmp_path, capsys):
    glb = midi_glb(tmp_path / "output.glb", wall=False)
    out = str(tmp_path / "m.json")
    with pytest.raises(SceneError, match=r"output\.glb: 2 labels for 3 meshes"):
        import_midi(glb, out, labels=["a", "b"])
    with pytest.raises(SceneError, match=r"reference 'sofa': no such object \(have object_0, "):
        import_midi(glb, out, reference=("sofa", 1.0))
    assert main(["import", "midi", str(glb), "-o", out, "--room-height", "-1"]) == EXIT_INPUT
    assert "room height must be a number > 0, got -1.0" in capsys.readouterr().err
    with pytest.raises(SystemExit):  # argparse: one of the three
        main(["import", "midi", str(glb), "-o", out, "--scale", "1", "--room-height", "2"])
    assert main(["import", "midi", str(glb), "-o", out, "--reference", "fridge"]) == EXIT_USAGE
    assert "--reference: expected OBJECT=METRES, got 'fridge'" in capsys.readouterr().err
    assert main(["import", "midi", str(glb), "-o", out, "--posed"]) == EXIT_USAGE
