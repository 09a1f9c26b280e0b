"""scene.json: the schema file is the model's, and every field error names its place."""

from __future__ import annotations

import json

import numpy as np
import pytest

from assetio.errors import SceneError
from assetio.scene import json_schema, load_scene, parse_scene

from ..conftest import REPO


def test_committed_schema_is_generated_from_the_model():
    committed = json.loads((REPO / "docs" / "scene.schema.json").read_text())
    assert committed == json_schema(), "run: scenekit schema -o docs/scene.schema.json"


def _scene(**obj):
    return {"name": "s", "objects": [{"id": "a", "mesh": "a.obj", **obj}]}


@pytest.mark.parametrize(
    ("obj", "message"),
    [
        ({"pose": {"rotation": [[1, 0, 0], [0, 1, 0], [0, 0, 2]]}}, "pose.rotation: rotation"),
        ({"pose": {"rotation": [[1, 0, 0], [0, -1, 0], [0, 0, 1]]}}, "pose.rotation: rotation"),
        ({"pose": {"rotation": [1, 0, 0]}}, "pose.rotation"),
        ({"pose": {"rotation": [2, 0, 0, 0]}}, "quaternion has norm 2"),
        ({"pose": {"scale": [1, -1, 1]}}, r"pose.scale\[1\]: Input should be greater than 0"),
        ({"pose": {"translation": [0, 0]}}, "pose.translation: List should have at least 3"),
        ({"articulated": "maybe"}, "objects\\[0\\].articulated"),
        ({"physics": {"density": 0}}, "physics.density: Input should be greater than 0"),
        ({"physics": {"density": 0.5}}, "physics.density: .* greater than or equal to 1"),
        ({"id": "has space"}, "objects\\[0\\].id: String should match"),
    ],
)
def test_field_errors_name_the_field(obj, message):
    with pytest.raises(SceneError, match=message):
        parse_scene(_scene(**obj))


def test_duplicate_ids_and_missing_fields():
    data = {"name": "s", "objects": [{"id": "a", "mesh": "a.obj"}, {"id": "a", "mesh": "b.obj"}]}
    with pytest.raises(SceneError, match=r"objects\[1\]\.id: 'a' is already objects\[0\]\.id"):
        parse_scene(data)
    with pytest.raises(SceneError, match=r"objects\[0\]\.mesh: Field required"):
        parse_scene({"name": "s", "objects": [{"id": "a"}]})


def test_a_valid_scene_gives_its_pose(tmp_path):
    (tmp_path / "m.ply").write_text("ply")  # existence is checked here, content at build
    (tmp_path / "scene.json").write_text(
        json.dumps(
            {
                "name": "s",
                "camera": {"fx": 500, "fy": 500, "cx": 320, "cy": 240, "width": 640, "height": 480},
                "objects": [
                    {
                        "id": "a",
                        "mesh": "m.ply",
                        "pose": {
                            "rotation": [[0, -1, 0], [1, 0, 0], [0, 0, 1]],
                            "translation": [1, 2, 3],
                            "scale": [1, 2, 3],
                        },
                    }
                ],
            }
        )
    )
    scene = load_scene(tmp_path / "scene.json")
    pose = scene.objects[0].pose.to_pose()
    assert np.allclose(pose.rotation @ [1, 0, 0], [0, 1, 0])
    assert np.allclose(pose.scale, [1, 2, 3])
    assert scene.path("m.ply") == (tmp_path / "m.ply").resolve()
    with pytest.raises(SceneError, match="is not a GLB, glTF, OBJ or PLY"):
        (tmp_path / "m.stl").write_text("x")
        data = json.loads((tmp_path / "scene.json").read_text())
        data["objects"][0]["mesh"] = "m.stl"
        parse_scene(data, root=tmp_path)
