"""Importers: SAM 3D Objects' Y-up GLBs with camera-frame poses, and MIDI's one-GLB scene."""

from __future__ import annotations

import json

import numpy as np
import pytest
import trimesh
from scipy.spatial.transform import Rotation

from assetio.errors import SceneError
from assetio.importers import CAMERA_TO_WORLD, import_sam3d
from assetio.scene import load_scene
from scenekit.cli import EXIT_INPUT, EXIT_OK, main


def _tall_box():
    """A box 0.2 wide (x), 0.1 deep (y), 0.6 tall (z) in its local Z-up frame, base at z=0."""
    return trimesh.creation.box(
        extents=(0.2, 0.1, 0.6), transform=trimesh.transformations.translation_matrix((0, 0, 0.3))
    )


def _to_glb_yup(mesh):
    """What SAM 3D's exporter does: (x, y, z) -> (x, z, -y)."""
    out = mesh.copy()
    v = out.vertices.copy()
    out.vertices = np.column_stack([v[:, 0], v[:, 2], -v[:, 1]])
    return out


def _upright_in_camera(yaw: float) -> np.ndarray:
    """R with p_cam = R.T @ p_local: local +Z -> camera +Y (up), then a turn about camera up."""
    # columns: the camera-frame images of local x, y, z
    stand = np.column_stack([[1, 0, 0], [0, 0, -1], [0, 1, 0]]).astype(float)
    turn = Rotation.from_rotvec([0, yaw, 0]).as_matrix()
    return (turn @ stand).T  # R = (p_cam <- p_local).T


@pytest.fixture
def sam3d_folder(tmp_path):
    folder = tmp_path / "sam3d_out"
    folder.mkdir()
    truth = {}
    for name, yaw, t, s in (
        ("chair", 0.3, [0.4, -0.2, 2.5], 1.5),
        ("lamp", -1.0, [-0.6, 0.1, 3.0], 0.8),
    ):
        mesh = _tall_box()
        _to_glb_yup(mesh).export(folder / f"{name}.glb")
        R = _upright_in_camera(yaw)
        q = Rotation.from_matrix(R).as_quat(scalar_first=True)
        (folder / f"{name}.json").write_text(
            json.dumps({"rotation": q.tolist(), "translation": t, "scale": [s, s, s]})
        )
        cam = (s * mesh.vertices) @ R + np.asarray(t)  # PyTorch3D: row vectors
        truth[name] = cam @ CAMERA_TO_WORLD.T
    trimesh.creation.box().export(folder / "ignored.stl")
    return folder, truth


def test_sam3d_objects_land_upright_where_the_camera_saw_them(sam3d_folder, tmp_path):
    folder, truth = sam3d_folder
    scene = load_scene(import_sam3d(folder, tmp_path / "scene" / "scene.json"))
    assert [o.id for o in scene.objects] == ["chair", "lamp"]
    lift = -min(v[:, 2].min() for v in truth.values())
    for obj in scene.objects:
        mesh = trimesh.load(scene.path(obj.mesh), force="mesh", process=False)
        pose = obj.pose.to_pose()
        world = (mesh.vertices * pose.scale) @ pose.rotation.T + pose.translation
        expected = truth[obj.id] + [0, 0, lift]
        assert np.allclose(world, expected, atol=1e-6), obj.id
        # the object's local up is the world's up: the box stands
        assert np.allclose(pose.rotation @ [0, 0, 1], [0, 0, 1], atol=1e-6)
        assert np.allclose(np.ptp(world[:, 2]), 0.6 * pose.scale, atol=1e-6)
    assert min(
        (
            (trimesh.load(scene.path(o.mesh), force="mesh").vertices * o.pose.scale)
            @ o.pose.to_pose().rotation.T
            + o.pose.translation
        )[:, 2].min()
        for o in scene.objects
    ) == pytest.approx(0.0, abs=1e-9)


def test_sam3d_errors(tmp_path, sam3d_folder, capsys):
    folder, _ = sam3d_folder
    (folder / "lamp.json").unlink()
    with pytest.raises(SceneError, match=r"lamp\.glb has no pose file lamp\.json"):
        import_sam3d(folder, tmp_path / "s.json")
    (folder / "lamp.json").write_text(
        json.dumps({"rotation": [0, 0, 0, 0], "translation": [0, 0, 0], "scale": 1})
    )
    assert main(["import", "sam3d", str(folder), "-o", str(tmp_path / "s.json")]) == EXIT_INPUT
    assert "lamp.json: rotation: quaternion has norm 0" in capsys.readouterr().err
    assert not (tmp_path / "s.json").exists()


def test_midi_one_glb_becomes_one_object_per_mesh(tmp_path):
    scene = trimesh.Scene()
    a = _to_glb_yup(_tall_box())
    b = _to_glb_yup(trimesh.creation.box(extents=(0.5, 0.5, 0.2)))
    b.apply_translation([1.0, 0.0, 0.0])
    scene.add_geometry(a, node_name="table lamp")
    scene.add_geometry(b, node_name="box")
    scene.export(tmp_path / "midi.glb")
    assert (
        main(
            ["import", "midi", str(tmp_path / "midi.glb"), "-o", str(tmp_path / "m" / "scene.json")]
        )
        == EXIT_OK
    )
    loaded = load_scene(tmp_path / "m" / "scene.json")
    assert sorted(o.id for o in loaded.objects) == ["box", "table_lamp"]
    lamp = next(o for o in loaded.objects if o.id == "table_lamp")
    v = trimesh.load(loaded.path(lamp.mesh), force="mesh").vertices
    assert np.allclose(np.ptp(v, axis=0), [0.2, 0.1, 0.6], atol=1e-6)  # Z-up again
    assert lamp.pose.rotation == [1.0, 0.0, 0.0, 0.0]
    low = min(
        trimesh.load(loaded.path(o.mesh), force="mesh").vertices[:, 2].min() for o in loaded.objects
    )
    assert low == pytest.approx(0.0, abs=1e-9)
