"""Input limits: scene.json read strictly, magnitudes and strings bounded, each error located.

Every refusal names the file, the field and (inside ``objects``) the object; the
CLI turns it into exit 3, one line on stderr, and nothing written.
"""

from __future__ import annotations

import json

import pytest
import trimesh

from assetio.errors import SceneError
from assetio.importers import import_sam3d
from assetio.scene import MAX_DEPTH, json_schema, load_object_mesh, load_scene
from scenekit.cli import EXIT_INPUT, main

from .conftest import write_scene

OBJ = '{"id": "box", "mesh": "box.obj"'  # the start of one object, closed by each case


def _scene_file(folder, text: str):
    """``folder/scene.json`` holding ``text``, beside a 1 m cube ``box.obj``."""
    folder.mkdir(exist_ok=True)
    trimesh.creation.box(extents=(1.0, 1.0, 1.0)).export(folder / "box.obj")
    path = folder / "scene.json"
    path.write_text(text)
    return path


def _one(obj: str) -> str:
    return '{"name": "s", "objects": [' + OBJ + obj + "}]}"


# (scene.json's text, the exact message after "scene.json: ")
STRICT_JSON = {
    "repeated-top-key": (
        '{"name": "s", "name": "t", "objects": [' + OBJ + "}]}",
        "the key 'name' appears twice",
    ),
    "repeated-nested-key": (
        _one(', "pose": {"scale": 1, "scale": 2}'),
        "objects[0].pose: the key 'scale' appears twice",
    ),
    "nan-literal": (
        _one(', "pose": {"translation": [0, NaN, 0]}'),
        "objects[0].pose.translation[1]: Input should be a finite number (object 'box')",
    ),
    "infinity-literal": (
        _one(', "physics": {"density": Infinity}'),
        "objects[0].physics.density: Input should be a finite number (object 'box')",
    ),
    "too-deep": (
        '{"name": "s", "x": ' + "[" * MAX_DEPTH + "]" * MAX_DEPTH + ', "objects": []}',
        "x" + "[0]" * (MAX_DEPTH - 1) + f": nested more than {MAX_DEPTH} levels deep",
    ),
    "no-objects": (
        '{"name": "s", "objects": []}',
        "objects: List should have at least 1 item after validation, not 0",
    ),
    "yes-for-true": (
        _one(', "physics": {"fixed_base": "yes"}'),
        "objects[0].physics.fixed_base: Input should be a valid boolean (object 'box')",
    ),
    "1-for-true": (
        _one(', "physics": {"fixed_base": 1}'),
        "objects[0].physics.fixed_base: Input should be a valid boolean (object 'box')",
    ),
    "string-false-for-articulated": (
        _one(', "articulated": "false"'),
        "objects[0].articulated: must be \"auto\", true or false (object 'box')",
    ),
    "1-for-articulated": (
        _one(', "articulated": 1'),
        "objects[0].articulated: must be \"auto\", true or false (object 'box')",
    ),
    "string-for-number": (
        _one(', "pose": {"scale": "0.5"}'),
        "objects[0].pose.scale: Input should be a valid number (object 'box')",
    ),
    "boolean-for-number": (
        _one(', "pose": {"translation": [0, true, 0]}'),
        "objects[0].pose.translation[1]: Input should be a valid number (object 'box')",
    ),
    "float-for-integer": (
        '{"name": "s", "camera": {"fx": 1, "fy": 1, "cx": 0, "cy": 0, "width": 640.5, '
        '"height": 480}, "objects": [' + OBJ + "}]}",
        "camera.width: Input should be a valid integer",
    ),
}

MAGNITUDES = {
    "scale-huge": (
        _one(', "pose": {"scale": 1e15}'),
        "objects[0].pose.scale: Input should be less than or equal to 10000 (object 'box')",
    ),
    "scale-tiny": (
        _one(', "pose": {"scale": [1, 1e-9, 1]}'),
        "objects[0].pose.scale[1]: Input should be greater than or equal to 0.0001 (object 'box')",
    ),
    "scale-zero": (
        _one(', "pose": {"scale": 0}'),
        "objects[0].pose.scale: Input should be greater than 0 (object 'box')",
    ),
    "translation-far": (
        _one(', "pose": {"translation": [0, 0, 1e39]}'),
        "objects[0].pose.translation[2]: Input should be less than or equal to 10000 "
        "(object 'box')",
    ),
    "density-huge": (
        _one(', "physics": {"density": 1e40}'),
        "objects[0].physics.density: Input should be less than or equal to 100000 (object 'box')",
    ),
    "density-tiny": (
        _one(', "physics": {"density": 1e-300}'),
        "objects[0].physics.density: Input should be greater than or equal to 1 (object 'box')",
    ),
}

STRINGS = {
    "control-in-category": (
        _one(', "category": "Cabinet\\u0007"'),
        "objects[0].category: character 7 is a control character (U+0007) (object 'box')",
    ),
    "newline-in-name": (
        '{"name": "s\\nt", "objects": [' + OBJ + "}]}",
        "name: character 1 is a control character (U+000A)",
    ),
    "surrogate-in-category": (
        _one(', "category": "a\\ud800"'),
        "objects[0].category: character 1 is a lone surrogate U+D800, not text (object 'box')",
    ),
    "nul-in-mesh": (
        '{"name": "s", "objects": [{"id": "box", "mesh": "box\\u0000.obj"}]}',
        "objects[0].mesh: character 3 is NUL (U+0000) (object 'box')",
    ),
    "surrogate-in-mask": (
        _one(', "mask": "\\udc80.png"'),
        "objects[0].mask: character 0 is a lone surrogate U+DC80, not text (object 'box')",
    ),
    "name-of-256-bytes": (
        '{"name": "' + "é" * 128 + '", "objects": [' + OBJ + "}]}",
        "name: 256 bytes long, more than 255",
    ),
    "path-part-of-256-bytes": (
        '{"name": "s", "objects": [{"id": "box", "mesh": "m/' + "x" * 252 + '.obj"}]}',
        "objects[0].mesh: a part of the path is 256 bytes long, more than 255 (object 'box')",
    ),
    "odd-unknown-key": (
        _one(', "\\n\\u0000": 1'),
        "objects[0].'\\n\\x00': unknown field (object 'box')",
    ),
}

CASES = {**STRICT_JSON, **MAGNITUDES, **STRINGS}


@pytest.mark.parametrize(("text", "message"), CASES.values(), ids=CASES.keys())
def test_bad_input_is_a_located_scene_error(tmp_path, text, message):
    path = _scene_file(tmp_path / "scene", text)
    with pytest.raises(SceneError) as e:
        load_scene(path)
    assert str(e.value) == f"scene.json: {message}"


@pytest.mark.parametrize(("text", "message"), CASES.values(), ids=CASES.keys())
def test_the_cli_exits_3_with_one_line_and_writes_nothing(tmp_path, capsys, text, message):
    path = _scene_file(tmp_path / "scene", text)
    out = tmp_path / "out"
    assert main(["build", str(path), "-o", str(out), "--reconstructor", "rigid"]) == EXIT_INPUT
    assert capsys.readouterr().err == f"scenekit build: scene.json: {message}\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["scene"]
    assert sorted(p.name for p in (tmp_path / "scene").iterdir()) == ["box.obj", "scene.json"]


def test_python_json_that_is_not_json(tmp_path):
    path = _scene_file(tmp_path / "scene", _one(', "pose": {"scale": ' + "1" * 5000 + "}"))
    with pytest.raises(SceneError, match=r"scene\.json: not JSON: Exceeds the limit"):
        load_scene(path)
    deep = '{"name": "s", "x": ' + "[" * 100_000 + "]" * 100_000 + "}"
    path.write_text(deep)  # deeper than Python's own reader goes
    with pytest.raises(SceneError, match=rf"scene\.json: nested more than {MAX_DEPTH} levels"):
        load_scene(path)


def test_the_deepest_allowed_nesting_is_read(tmp_path):
    nested = "[" * (MAX_DEPTH - 1) + "]" * (MAX_DEPTH - 1)  # the top-level object is one
    path = _scene_file(tmp_path / "scene", '{"name": "s", "x": ' + nested + "}")
    with pytest.raises(SceneError) as e:
        load_scene(path)
    assert "nested" not in str(e.value)  # refused for its unknown field, not its depth


def test_the_schema_documents_the_bounds():
    defs = json_schema()["$defs"]
    scale = defs["ScenePose"]["properties"]["scale"]["anyOf"][0]
    assert (scale["minimum"], scale["maximum"]) == (1e-4, 1e4)
    translation = defs["ScenePose"]["properties"]["translation"]["items"]
    assert (translation["minimum"], translation["maximum"]) == (-1e4, 1e4)
    density = defs["Physics"]["properties"]["density"]["anyOf"][0]
    assert (density["minimum"], density["maximum"]) == (1.0, 1e5)
    assert "1000 m across" in defs["SceneObject"]["properties"]["mesh"]["description"]
    assert json_schema()["properties"]["objects"]["minItems"] == 1
    assert json_schema()["properties"]["name"]["maxLength"] == 255


# -- what only the mesh tells: the object's size at its scale, its mass at its density ---------


def _loaded(tmp_path, mesh: trimesh.Trimesh, obj: dict):
    folder = tmp_path / "scene"
    folder.mkdir()
    trimesh.creation.box().export(folder / "ok.obj")
    mesh.export(folder / "m.obj")
    objects = [{"id": "first", "mesh": "ok.obj"}, {"id": "thing", "mesh": "m.obj", **obj}]
    (folder / "scene.json").write_text(json.dumps({"name": "s", "objects": objects}))
    return load_scene(folder / "scene.json")


@pytest.mark.parametrize(
    ("extent", "obj", "message"),
    [
        (
            1.0,
            {"pose": {"scale": 5e-4}},
            "objects[1].pose.scale: the mesh is 0.0005 m across at scale 0.0005, "
            "outside 0.001 to 1000 m (object 'thing')",
        ),
        (
            100.0,
            {"pose": {"scale": [1, 20, 1]}},
            "objects[1].pose.scale: the mesh is 2e+03 m across at scale [1.0, 20.0, 1.0], "
            "outside 0.001 to 1000 m (object 'thing')",
        ),
        (
            1.0,
            {"pose": {"scale": 30}, "physics": {"density": 1e5}},
            "objects[1].physics.density: the object weighs 2.7e+09 kg at 100000 kg/m^3, "
            "more than 1e+06 kg (object 'thing')",
        ),
        (
            20.0,
            {},  # at the default density, 500
            "objects[1].physics.density: the object weighs 4e+06 kg at 500 kg/m^3, "
            "more than 1e+06 kg (object 'thing')",
        ),
    ],
    ids=["too-small", "too-large", "too-heavy", "too-heavy-by-default"],
)
def test_size_and_mass_are_checked_where_the_mesh_is_loaded(tmp_path, extent, obj, message):
    scene = _loaded(tmp_path, trimesh.creation.box(extents=(extent,) * 3), obj)
    assert load_object_mesh(scene, 0) is not None  # the first object, a plain box, is fine
    with pytest.raises(SceneError) as e:
        load_object_mesh(scene, 1)
    assert str(e.value) == f"scene.json: {message}"


def test_mass_is_the_solid_not_its_bounding_box(tmp_path):
    # An icosahedron of radius 8 m fills half its box: at 500 kg/m^3 the box would
    # weigh 1.3e6 kg, the solid weighs 6.5e5 kg, under the limit.
    ico = trimesh.creation.icosphere(subdivisions=0, radius=8.0)
    scene = _loaded(tmp_path, ico, {})
    assert len(load_object_mesh(scene, 1).faces) == len(ico.faces)


def test_a_bad_mesh_names_the_scene_file(tmp_path):
    scene = _loaded(tmp_path, trimesh.creation.box(), {})
    (tmp_path / "scene" / "m.obj").write_text("not a mesh\n")
    with pytest.raises(SceneError, match=r"^scene\.json: objects\[1\]\.mesh 'm\.obj': the mesh"):
        load_object_mesh(scene, 1)


# -- importers read their JSON as strictly ------------------------------------------------------


@pytest.mark.parametrize(
    ("pose", "message"),
    [
        ('{"rotation": [1, 0, 0, 0], "translation": [0, 0, 0], "scale": 1, "scale": 2}',
         "box.json: the key 'scale' appears twice"),
        ('{"rotation": [1, 0, 0, 0], "translation": [0, 0, 0], "scale": "1"}',
         "box.json: scale must be a number or a list of numbers"),
        ('{"rotation": [1, 0, 0, true], "translation": [0, 0, 0], "scale": 1}',
         "box.json: rotation must be a number or a list of numbers"),
        ("[1, 2, 3]", "box.json: expected an object of rotation, translation and scale"),
    ],
    ids=["repeated-key", "string-scale", "boolean-rotation", "not-an-object"],
)  # fmt: skip
def test_sam3d_pose_files_are_read_strictly(tmp_path, pose, message):
    folder = tmp_path / "sam3d"
    folder.mkdir()
    trimesh.creation.box().export(folder / "box.glb")
    (folder / "box.json").write_text(pose)
    with pytest.raises(SceneError) as e:
        import_sam3d(folder, tmp_path / "scene.json")
    assert str(e.value) == message
    assert not (tmp_path / "scene.json").exists()


def test_the_test_scene_passes_every_limit(tmp_path):
    scene = load_scene(write_scene(tmp_path / "scene"))
    assert [len(load_object_mesh(scene, k).faces) > 0 for k in range(3)] == [True] * 3
