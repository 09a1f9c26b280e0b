"""A tiny scene on disk: three shipped example objects as fused meshes, posed."""

from __future__ import annotations

import json
from dataclasses import dataclass

import pytest
import trimesh

from assetio import ArticulatedObject, articulate, examples

# The pose of every object in the scene (wxyz quaternion: 45 degrees about +Z).
POSES = {
    "cab": {
        "rotation": [0.9238795325, 0.0, 0.0, 0.3826834324],
        "translation": [1.0, 0.0, 0.0],
        "scale": 1.2,
    },
    "lap": {"translation": [-1.0, 0.0, 0.5]},
    "door": {"translation": [0.0, 2.0, 0.0], "scale": [1.0, 1.0, 0.9]},
}


def write_scene(folder, objects=None, **extra) -> str:
    """Write meshes and scene.json into ``folder``; returns the scene path."""
    folder.mkdir(parents=True, exist_ok=True)
    for name in ("cabinet", "laptop", "door_with_handle"):
        articulate(getattr(examples, name)()).export(folder / f"{name}.obj")
    objects = objects or [
        {"id": "cab", "mesh": "cabinet.obj", "pose": POSES["cab"], "category": "StorageFurniture"},
        {"id": "lap", "mesh": "laptop.obj", "pose": POSES["lap"], "physics": {"fixed_base": False}},
        {"id": "door", "mesh": "door_with_handle.obj", "pose": POSES["door"], "articulated": False},
    ]
    path = folder / "scene.json"
    path.write_text(json.dumps({"name": "tiny", "objects": objects, **extra}))
    return str(path)


@dataclass
class LookupReconstructor:
    """A test double: gives back the shipped example whose fused mesh it is handed."""

    name: str = "lookup"

    def reconstruct(self, mesh: trimesh.Trimesh, *, category=None) -> ArticulatedObject:
        for factory in (examples.cabinet, examples.laptop, examples.door_with_handle):
            obj = factory()
            if len(articulate(obj).faces) == len(mesh.faces):
                return obj
        raise ValueError("not one of the shipped examples")


@dataclass
class FailingReconstructor:
    name: str = "failing"

    def reconstruct(self, mesh, *, category=None):
        from objectrec.protocol import ReconstructionError

        raise ReconstructionError("the mesh is too thin to read")


@pytest.fixture
def scene_path(tmp_path):
    return write_scene(tmp_path / "scene")
