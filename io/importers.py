"""Upstream scene reconstructors' outputs → ``scene.json``.

Both importers write, beside the ``scene.json`` they make, ``meshes/<id>.obj``
in scenekit's conventions (+Z up, metres), so nothing downstream needs to
know where a scene came from.

SAM 3D Objects (``import_sam3d``)
---------------------------------
What we understand of its output (``facebookresearch/sam-3d-objects``; its
``SceneVisualizer.object_pointcloud`` and GLB export): per object, a mesh in
the object's local frame and a layout ``rotation`` (wxyz quaternion),
``translation`` and ``scale`` (three equal numbers) that place it in the
camera frame. Three frame facts matter:

1. the GLB is written **Y-up**: its exporter maps the local Z-up frame by
   ``(x, y, z) -> (x, z, -y)``; we undo that: ``(x, y, z)_glb -> (x, -z, y)``;
2. the pose composes **row vectors** (PyTorch3D ``Transform3d``:
   scale, then rotate, then translate), ``p_cam = s * p @ R + t`` with ``R``
   the quaternion's matrix, i.e. ``p_cam = R.T @ (s * p) + t`` for column
   vectors;
3. the camera frame is PyTorch3D's: +X left, +Y up, +Z forward (into the
   image). We make the world Z-up with X right and Y forward:
   ``x_w = -x_cam, y_w = z_cam, z_w = y_cam``.

So ``R_scene = C @ R.T`` and ``t_scene = C @ t`` with ``C`` that camera-to-world
map. The camera is assumed level (its up is gravity's opposite); finally
every object is lifted by one shared offset so the lowest point of the scene
rests at z = 0.

The folder layout read (one file set per object, matched by stem)::

    DIR/<name>.glb          the object's mesh (local frame, Y-up)
    DIR/<name>.json         {"rotation": [w, x, y, z], "translation": [x, y, z],
                             "scale": [s, s, s] | s}
    DIR/<name>.png          optional mask
    DIR/image.png           optional: the input image

MIDI (``import_midi``)
----------------------
MIDI writes one GLB with every object already placed, one mesh per object,
glTF's Y-up. Each mesh becomes an object with the identity pose; the Z-up
conversion ``(x, y, z) -> (x, -z, y)`` and the lift to z = 0 are baked into
its vertices.
"""

from __future__ import annotations

import json
import os
import shutil
from pathlib import Path

import numpy as np
import trimesh

from .errors import PoseError, SceneError
from .naming import safe_names
from .scene import read_json
from .transforms import quat_wxyz, rotation_from_quat

__all__ = ["CAMERA_TO_WORLD", "GLB_TO_ZUP", "import_midi", "import_sam3d"]

#: glTF's Y-up axes -> Z-up: (x, y, z) -> (x, -z, y).
GLB_TO_ZUP = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])
#: PyTorch3D camera (+X left, +Y up, +Z forward) -> world (+X right, +Y forward, +Z up).
CAMERA_TO_WORLD = np.array([[-1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, 1.0, 0.0]])


def _load_meshes(path: Path, where: str) -> dict[str, trimesh.Trimesh]:
    """Every mesh of a GLB with its node transform applied, by node name."""
    try:
        loaded = trimesh.load(path, process=False)
    except Exception as e:
        raise SceneError(f"{where}: cannot read {path.name} ({e})") from e
    if isinstance(loaded, trimesh.Trimesh):
        return {path.stem: loaded}
    meshes = {}
    for node in loaded.graph.nodes_geometry:
        transform, geometry = loaded.graph[node]
        mesh = loaded.geometry[geometry]
        if isinstance(mesh, trimesh.Trimesh) and len(mesh.faces):
            meshes[node] = mesh.copy().apply_transform(transform)
    if not meshes:
        raise SceneError(f"{where}: {path.name} holds no triangle mesh")
    return meshes


def _write_scene(out: Path, name: str, objects: list[dict], meshes: dict, extra: dict) -> Path:
    out = Path(out)
    (out.parent / "meshes").mkdir(parents=True, exist_ok=True)
    for obj in objects:
        meshes[obj["id"]].export(out.parent / obj["mesh"])
    scene = {"name": name, **extra, "objects": objects}
    tmp = out.with_name(f".{out.name}.tmp")
    tmp.write_text(json.dumps(scene, indent=2) + "\n")
    os.replace(tmp, out)
    return out


def _pose_file(path: Path) -> tuple[np.ndarray, np.ndarray, float]:
    where = path.name
    data = read_json(path)  # strictly, as scene.json
    if not isinstance(data, dict):
        raise SceneError(f"{where}: expected an object of rotation, translation and scale")
    missing = [k for k in ("rotation", "translation", "scale") if k not in data]
    if missing:
        raise SceneError(f"{where}: missing {', '.join(missing)}")
    for key in ("rotation", "translation", "scale"):
        values = data[key] if isinstance(data[key], list) else [data[key]]
        if not all(isinstance(v, int | float) and not isinstance(v, bool) for v in values):
            raise SceneError(f"{where}: {key} must be a number or a list of numbers")
    try:
        R = rotation_from_quat(data["rotation"], f"{where}: rotation")
    except PoseError as e:
        raise SceneError(str(e)) from e
    t = np.asarray(data["translation"], dtype=float)
    if t.shape != (3,) or not np.all(np.isfinite(t)):
        raise SceneError(f"{where}: translation must be 3 finite numbers")
    s = np.atleast_1d(np.asarray(data["scale"], dtype=float))
    if s.shape not in ((1,), (3,)) or not np.all(np.isfinite(s)) or np.any(s <= 0):
        raise SceneError(f"{where}: scale must be one number or three equal numbers > 0")
    if not np.allclose(s, s[0], rtol=1e-4):
        raise SceneError(f"{where}: scale {s.tolist()} is not uniform (SAM 3D's always is)")
    return R, t, float(s[0])


def import_sam3d(folder: str | os.PathLike, out: str | os.PathLike) -> Path:
    """A ``scene.json`` at ``out`` from a SAM 3D Objects output folder (see the module doc)."""
    folder = Path(folder)
    if not folder.is_dir():
        raise SceneError(f"{folder}: not a folder")
    glbs = sorted(folder.glob("*.glb"))
    if not glbs:
        raise SceneError(f"{folder}: no .glb files (expected <name>.glb + <name>.json per object)")
    ids = safe_names([g.stem for g in glbs])
    objects, meshes, lows, copies = [], {}, [], {}
    for glb in glbs:
        pose = glb.with_suffix(".json")
        if not pose.is_file():
            raise SceneError(f"{folder}: {glb.name} has no pose file {pose.name}")
        R, t, s = _pose_file(pose)
        parts = _load_meshes(glb, glb.name)
        mesh = trimesh.util.concatenate(list(parts.values()))
        mesh.vertices = mesh.vertices @ GLB_TO_ZUP.T  # the local frame, Z-up again
        rotation = CAMERA_TO_WORLD @ R.T
        translation = CAMERA_TO_WORLD @ t
        world = (s * mesh.vertices) @ rotation.T + translation
        lows.append(world[:, 2].min())
        oid = ids[glb.stem]
        meshes[oid] = mesh
        entry = {
            "id": oid,
            "mesh": f"meshes/{oid}.obj",
            "pose": {
                "rotation": quat_wxyz(rotation).tolist(),
                "translation": translation.tolist(),
                "scale": s,
            },
        }
        if glb.with_suffix(".png").is_file():
            entry["mask"] = f"masks/{oid}.png"
            copies[entry["mask"]] = glb.with_suffix(".png")
        objects.append(entry)
    lift = -min(lows)
    for obj in objects:
        t = np.asarray(obj["pose"]["translation"]) + np.array([0.0, 0.0, lift])
        obj["pose"]["translation"] = t.tolist()
    extra = {}
    if (folder / "image.png").is_file():
        extra["image"] = "image.png"
        copies["image.png"] = folder / "image.png"
    for rel, src in copies.items():
        dst = Path(out).parent / rel
        dst.parent.mkdir(parents=True, exist_ok=True)
        if src.resolve() != dst.resolve():
            shutil.copyfile(src, dst)
    return _write_scene(Path(out), folder.name or "sam3d", objects, meshes, extra)


def import_midi(glb: str | os.PathLike, out: str | os.PathLike) -> Path:
    """A ``scene.json`` at ``out`` from MIDI's one-GLB scene (see the module doc)."""
    glb = Path(glb)
    if not glb.is_file():
        raise SceneError(f"{glb}: no such file")
    parts = _load_meshes(glb, glb.name)
    ids = safe_names(parts)
    meshes = {}
    for name, mesh in parts.items():
        mesh.vertices = mesh.vertices @ GLB_TO_ZUP.T
        meshes[ids[name]] = mesh
    lift = -min(m.vertices[:, 2].min() for m in meshes.values())
    objects = []
    for oid, mesh in meshes.items():
        mesh.vertices = mesh.vertices + np.array([0.0, 0.0, lift])
        objects.append({"id": oid, "mesh": f"meshes/{oid}.obj"})
    return _write_scene(Path(out), glb.stem, objects, meshes, {})
