"""Property tests: the parser and the published JSON Schema of scene.json agree.

- Any scene the schema accepts (its mesh made a file that exists) is parsed, or refused
  with a located :class:`SceneError` for one of the few rules a JSON Schema cannot state
  (a unit quaternion, an orthonormal matrix, ids unique, a UTF-8 name's byte length).
- Any value the parser accepts, the schema accepts too: the parser is never looser.
- A parsed scene written back as JSON parses to the same scene.
"""

from __future__ import annotations

import json

import jsonschema
import pytest
import trimesh
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from assetio.errors import SceneError
from assetio.scene import (
    DENSITY_RANGE,
    MAX_TRANSLATION,
    SCALE_RANGE,
    json_schema,
    parse_scene,
)

SCHEMA = json_schema()
VALIDATOR = jsonschema.Draft202012Validator(SCHEMA)
# What only the parser can check; every other refusal of a schema-valid scene is a bug.
BEYOND_SCHEMA = ("quaternion", "rotation", "already objects", "bytes long", "leaves the scene")
SETTINGS = settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])


@pytest.fixture(scope="module")
def root(tmp_path_factory):
    folder = tmp_path_factory.mktemp("schema")
    trimesh.creation.box().export(folder / "box.obj")
    return folder


# Scenes the schema accepts, drawn field by field within its bounds. (hypothesis-jsonschema
# would derive this from SCHEMA, but its 0.23 release breaks on current Hypothesis.)
_number = st.floats(allow_nan=False, allow_infinity=False)
_text = st.text(st.characters(codec="utf-8", exclude_categories=("Cc", "Cs")), max_size=12)
_id = st.from_regex(r"[A-Za-z_][A-Za-z0-9_]{0,20}", fullmatch=True)
_scale = st.floats(SCALE_RANGE[0], SCALE_RANGE[1])
_offset = st.floats(-MAX_TRANSLATION, MAX_TRANSLATION)
_pose = st.fixed_dictionaries(
    {},
    optional={
        "rotation": st.lists(_number, min_size=4, max_size=4)
        | st.lists(st.lists(_number, min_size=3, max_size=3), min_size=3, max_size=3),
        "translation": st.lists(_offset, min_size=3, max_size=3),
        "scale": _scale | st.lists(_scale, min_size=3, max_size=3),
    },
)
_physics = st.fixed_dictionaries(
    {},
    optional={
        "density": st.none() | st.floats(DENSITY_RANGE[0], DENSITY_RANGE[1]),
        "fixed_base": st.booleans(),
    },
)
_object = st.fixed_dictionaries(
    {"id": _id, "mesh": st.just("box.obj")},
    optional={
        "pose": _pose,
        "category": st.none() | _text,
        "articulated": st.sampled_from(["auto", True, False]),
        "physics": _physics,
    },
)
SCENES = st.fixed_dictionaries(
    {"name": _text.filter(bool), "objects": st.lists(_object, min_size=1, max_size=4)}
)


@SETTINGS
@given(SCENES)
def test_what_the_schema_accepts_is_parsed(root, scene):
    errors = [e.message for e in VALIDATOR.iter_errors(scene)]
    assert not errors, f"the strategy drew a scene the schema refuses: {errors}"
    try:
        parsed = parse_scene(scene, root=root, source="scene.json")
    except SceneError as e:
        assert any(reason in str(e) for reason in BEYOND_SCHEMA), str(e)
        assert str(e).startswith("scene.json: objects["), str(e)
        return
    assert len(parsed.objects) == len(scene["objects"])


JSON = st.recursive(
    st.none()
    | st.booleans()
    | st.integers(-(2**70), 2**70)
    | st.floats(allow_nan=False, allow_infinity=False)
    | st.text(max_size=8),
    lambda inner: (
        st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=6), inner, max_size=4)
    ),
    max_leaves=12,
)
FIELDS = st.sampled_from(
    [
        ("name",), ("camera",), ("objects",), ("objects", 0), ("objects", 0, "id"),
        ("objects", 0, "pose"), ("objects", 0, "pose", "rotation"),
        ("objects", 0, "pose", "scale"), ("objects", 0, "pose", "translation"),
        ("objects", 0, "category"), ("objects", 0, "articulated"), ("objects", 0, "physics"),
        ("objects", 0, "physics", "density"), ("objects", 0, "physics", "fixed_base"),
    ]
)  # fmt: skip
BASE = {
    "name": "s",
    "objects": [
        {
            "id": "box",
            "mesh": "box.obj",
            "pose": {"rotation": [1, 0, 0, 0], "translation": [0, 0, 0], "scale": 1},
            "physics": {"density": 500, "fixed_base": True},
        }
    ],
}


@SETTINGS
@given(FIELDS, JSON)
def test_the_parser_is_never_looser_than_the_schema(root, where, value):
    scene = json.loads(json.dumps(BASE))
    node = scene
    for key in where[:-1]:
        node = node[key]
    node[where[-1]] = value
    try:
        parse_scene(scene, root=root, source="scene.json")
    except SceneError:
        return
    errors = [e.message for e in VALIDATOR.iter_errors(scene)]
    assert not errors, f"parsed, but the schema refuses it: {errors}"


@SETTINGS
@given(SCENES)
def test_a_parsed_scene_round_trips(root, scene):
    try:
        parsed = parse_scene(scene, root=root, source="scene.json")
    except SceneError:
        return
    again = parse_scene(json.loads(parsed.model_dump_json()), root=root, source="again.json")
    assert again.model_dump() == parsed.model_dump()
