"""The scene description, ``scene.json``: posed objects from a single image.

A scene lists objects, each a mesh in its own canonical frame (GLB, OBJ or
PLY) and the pose that places it: ``x_scene = R @ (S * x_obj) + t``
(``../shared/DESIGN.md``, "Conventions")::

    {
      "name": "kitchen",
      "image": "image.png",                        # optional
      "camera": {"fx": 600, "fy": 600, "cx": 320, "cy": 240,
                 "width": 640, "height": 480},      # optional, pixels
      "objects": [
        {"id": "cabinet_0",
         "mesh": "meshes/cabinet_0.glb",
         "mask": "masks/cabinet_0.png",             # optional
         "pose": {"rotation": [1, 0, 0, 0],         # wxyz quaternion or 3x3 matrix
                  "translation": [1.0, 0.5, 0.0],   # metres
                  "scale": 0.8},                    # number or [sx, sy, sz]
         "category": "StorageFurniture",            # optional hint
         "articulated": "auto",                     # "auto" | true | false
         "physics": {"density": 600, "fixed_base": true}}   # optional
      ]
    }

Paths are relative to the scene file and must stay inside its folder.
:func:`load_scene` checks everything (schema, finite numbers, rotations,
scales, that every file exists) before any work starts, and raises
:class:`~assetio.errors.SceneError` naming the file, the object and the field:
``scene.json: objects[3].pose.rotation: quaternion has norm 0 (object 'oven')``.

The JSON is read strictly: no repeated key, no ``NaN``/``Infinity``, nesting
at most :data:`MAX_DEPTH` deep, booleans and numbers of their own JSON type
(not ``"yes"``, ``1`` or ``"0.5"``), at least one object. Magnitudes have
bounds, in the schema: scale :data:`SCALE_RANGE`, translation within
:data:`MAX_TRANSLATION` m, density :data:`DENSITY_RANGE` kg/m^3. Strings hold
no control character, NUL or lone surrogate; a name, and each part of a
path, is at most :data:`MAX_NAME_BYTES` bytes of UTF-8. What only the mesh
tells — the object's size at its scale (:data:`SIZE_RANGE` m, the longest
side) and its mass at its density (at most :data:`MAX_MASS` kg) — is checked
by :func:`load_object_mesh`, where the mesh is loaded.

The model is pydantic's; :func:`json_schema` is generated from it (the
committed ``docs/scene.schema.json`` is its output).
"""

from __future__ import annotations

import json
import math
import os
import re
from pathlib import Path
from typing import Annotated, Any, Literal

import numpy as np
import trimesh
from pydantic import (
    AfterValidator,
    BaseModel,
    ConfigDict,
    Field,
    ValidationError,
    field_validator,
)

from .errors import PoseError, SceneError
from .meshio import load_mesh
from .model import _MIN_THICKNESS, DEFAULT_DENSITY, mesh_inertial
from .transforms import Pose, _check_rotation, rotation_from_quat

__all__ = [
    "DENSITY_RANGE",
    "MAX_DEPTH",
    "MAX_MASS",
    "MAX_NAME_BYTES",
    "MAX_TRANSLATION",
    "SCALE_RANGE",
    "SIZE_RANGE",
    "Camera",
    "Physics",
    "Scene",
    "SceneObject",
    "ScenePose",
    "json_schema",
    "load_object_mesh",
    "load_scene",
    "read_json",
]

MAX_DEPTH = 32
"""Deepest nesting of arrays and objects in a scene file (a valid scene needs 6)."""
SCALE_RANGE = (1e-4, 1e4)
"""Each scale factor (mesh units to metres): a mesh in micrometres to one in 10 km units."""
MAX_TRANSLATION = 1e4
"""Largest translation component, metres: objects within 10 km of the origin."""
DENSITY_RANGE = (1.0, 1e5)
"""kg/m^3: lighter than any foam to four times osmium."""
SIZE_RANGE = (1e-3, 1e3)
"""An object's longest side at its scale, metres: 1 mm to 1 km."""
MAX_MASS = 1e6
"""Heaviest object at its density, kg (1000 t)."""
MAX_NAME_BYTES = 255
"""Longest name, category or path part, bytes of UTF-8 (the file systems' limit)."""

_CONTROL = re.compile(r"[\x00-\x1f\x7f-\x9f]")


def _utf8(value: str) -> bytes:
    """``value`` as UTF-8, if it is text without control characters; else ValueError."""
    try:
        encoded = value.encode("utf-8")
    except UnicodeEncodeError as e:
        bad = ord(value[e.start])
        raise ValueError(f"character {e.start} is a lone surrogate U+{bad:04X}, not text") from None
    control = _CONTROL.search(value)
    if control:
        bad = ord(control.group())
        name = "NUL" if bad == 0 else "a control character"
        raise ValueError(f"character {control.start()} is {name} (U+{bad:04X})")
    return encoded


def _name(value: str) -> str:
    size = len(_utf8(value))
    if size > MAX_NAME_BYTES:
        raise ValueError(f"{size} bytes long, more than {MAX_NAME_BYTES}")
    return value


def _relative_path(value: str) -> str:
    _utf8(value)
    for part in Path(value).parts:
        size = len(part.encode("utf-8"))
        if size > MAX_NAME_BYTES:
            raise ValueError(f"a part of the path is {size} bytes long, more than {MAX_NAME_BYTES}")
    return value


# The schema says what _utf8 checks; the check itself gives the located message.
_TEXT = {"pattern": r"^[^\x00-\x1f\x7f-\x9f]*$"}
_Name = Annotated[
    str,
    AfterValidator(_name),
    Field(max_length=MAX_NAME_BYTES, json_schema_extra=_TEXT),
]
_File = Annotated[
    str,
    AfterValidator(_relative_path),
    Field(min_length=1, max_length=4096, json_schema_extra=_TEXT),
]
_ID = r"^[A-Za-z_][A-Za-z0-9_]*$"
_Positive = Annotated[float, Field(gt=0)]
_Vec3 = Annotated[list[float], Field(min_length=3, max_length=3)]


def _at_least(low: float) -> AfterValidator:
    """A lower bound checked after ``gt=0``, so that a non-positive value is told so."""

    def check(value: float) -> float:
        if value < low:
            raise ValueError(f"Input should be greater than or equal to {low:g}")
        return value

    return AfterValidator(check)


_Scale = Annotated[
    float,
    Field(gt=0, le=SCALE_RANGE[1], json_schema_extra={"minimum": SCALE_RANGE[0]}),
    _at_least(SCALE_RANGE[0]),
]
_Density = Annotated[
    float,
    Field(gt=0, le=DENSITY_RANGE[1], json_schema_extra={"minimum": DENSITY_RANGE[0]}),
    _at_least(DENSITY_RANGE[0]),
]
_Offset = Annotated[float, Field(ge=-MAX_TRANSLATION, le=MAX_TRANSLATION)]


class _Strict(BaseModel):
    # strict: JSON types as they are (no "yes" for true, no "0.5" for 0.5).
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False, frozen=True, strict=True)


class Camera(_Strict):
    """Pinhole intrinsics of the image, in pixels."""

    fx: _Positive
    fy: _Positive
    cx: float
    cy: float
    width: Annotated[int, Field(gt=0)]
    height: Annotated[int, Field(gt=0)]


class ScenePose(_Strict):
    """Places the mesh: ``x_scene = R @ (S * x_obj) + t``."""

    rotation: (
        Annotated[list[float], Field(min_length=4, max_length=4)]
        | Annotated[list[_Vec3], Field(min_length=3, max_length=3)]
    ) = Field(
        default=[1.0, 0.0, 0.0, 0.0],
        description="wxyz unit quaternion, or a 3x3 rotation matrix (rows)",
    )
    translation: Annotated[list[_Offset], Field(min_length=3, max_length=3)] = Field(
        default=[0.0, 0.0, 0.0], description=f"metres, each within +-{MAX_TRANSLATION:g}"
    )
    scale: _Scale | Annotated[list[_Scale], Field(min_length=3, max_length=3)] = Field(
        default=1.0,
        description="mesh units to metres: uniform, or per axis of the object frame; "
        f"each in [{SCALE_RANGE[0]:g}, {SCALE_RANGE[1]:g}]",
    )

    @field_validator("rotation")
    @classmethod
    def _proper_rotation(cls, value):
        try:
            if len(value) == 4:
                rotation_from_quat(value, "quaternion")
            else:
                _check_rotation(np.asarray(value, dtype=float), "matrix")
        except PoseError as e:
            raise ValueError(str(e).removeprefix("quaternion: ").removeprefix("matrix: ")) from e
        return value

    def to_pose(self) -> Pose:
        """The :class:`~assetio.transforms.Pose` (rotation as a matrix)."""
        r = np.asarray(self.rotation, dtype=float)
        rotation = rotation_from_quat(r) if r.shape == (4,) else r
        return Pose(rotation=rotation, translation=self.translation, scale=self.scale)


class Physics(_Strict):
    """Physical hints for one object."""

    density: _Density | None = Field(
        default=None,
        description=f"kg/m^3, in [{DENSITY_RANGE[0]:g}, {DENSITY_RANGE[1]:g}]; "
        f"default {DEFAULT_DENSITY:g}",
    )
    fixed_base: bool = Field(default=True, description="weld the object's root to the world")


class SceneObject(_Strict):
    """One masked object of the image."""

    id: Annotated[str, Field(pattern=_ID, max_length=64)]
    mesh: _File = Field(
        description="GLB, OBJ or PLY in the object's canonical frame; at the object's scale "
        f"{SIZE_RANGE[0]:g} to {SIZE_RANGE[1]:g} m across (its longest side), and at most "
        f"{MAX_MASS:g} kg at its density"
    )
    mask: _File | None = None
    pose: ScenePose = ScenePose()
    category: _Name | None = Field(default=None, description="category hint, e.g. 'Refrigerator'")
    articulated: Literal["auto"] | bool = Field(
        default="auto", description="false: one rigid body; auto/true: reconstruct its parts"
    )
    physics: Physics = Physics()

    @field_validator("articulated", mode="before")
    @classmethod
    def _auto_or_boolean(cls, value):
        # One message for the union (pydantic gives one per alternative); `is`: 1 is not true.
        if value is True or value is False or value == "auto":
            return value
        raise ValueError('must be "auto", true or false')


class Scene(_Strict):
    """A scene: its objects and, optionally, the image they come from."""

    name: Annotated[_Name, Field(min_length=1)]
    image: _File | None = None
    camera: Camera | None = None
    objects: Annotated[list[SceneObject], Field(min_length=1)]

    # Set by parse_scene (not part of the schema): the folder paths are
    # relative to, and the file's name for error messages.
    _root: Path | None = None
    _source: str = "scene"

    @property
    def root(self) -> Path:
        """The folder the scene's paths are relative to."""
        return self._root or Path.cwd()

    def path(self, relative: str) -> Path:
        """An absolute path for one of the scene's (already checked) relative paths."""
        return (self.root / relative).resolve()


def _key(key: Any) -> str:
    # A key of the file's may hold anything; the message stays one printable line.
    return key if str(key).isidentifier() else ascii(key)


def _where(loc: tuple[Any, ...]) -> str:
    out = ""
    for part in loc:
        if isinstance(part, int):
            out += f"[{part}]"
        elif not str(part).startswith(("list[", "float", "constrained", "function-", "literal")):
            out += f".{_key(part)}" if out else _key(part)
    return out


def _object_id(data: Any, loc: tuple[Any, ...]) -> str:
    """`` (object 'ID')`` for an error inside ``objects[k]`` whose id is valid, else ``""``."""
    if len(loc) < 2 or loc[0] != "objects" or not isinstance(loc[1], int):
        return ""
    try:
        oid = data["objects"][loc[1]]["id"]
    except (KeyError, IndexError, TypeError):
        return ""
    valid = isinstance(oid, str) and len(oid) <= 64 and re.fullmatch(_ID, oid)
    return f" (object {oid!r})" if valid else ""


def _first_error(e: ValidationError, data: Any) -> str:
    # A field with a union type reports one error per alternative; keep the
    # most specific (the deepest location), and every distinct field once.
    messages: dict[str, str] = {}
    for err in sorted(e.errors(), key=lambda err: -len(err["loc"])):
        where = _where(err["loc"]) or "scene"
        msg = err["msg"].removeprefix("Value error, ")
        if err["type"] == "extra_forbidden":
            msg = "unknown field"
        if not any(w.startswith((where + "[", where + ".")) for w in messages):
            messages.setdefault(where, msg + _object_id(data, err["loc"]))
    return "; ".join(f"{where}: {msg}" for where, msg in messages.items())


def parse_scene(data: Any, root: str | os.PathLike | None = None, source: str = "scene") -> Scene:
    """A :class:`Scene` from parsed JSON; paths are checked against ``root`` if given."""
    try:
        scene = Scene.model_validate(data)
    except ValidationError as e:
        raise SceneError(f"{source}: {_first_error(e, data)}") from None
    scene._source = source
    seen: dict[str, int] = {}
    for k, obj in enumerate(scene.objects):
        if obj.id in seen:
            raise SceneError(
                f"{source}: objects[{k}].id: {obj.id!r} is already objects[{seen[obj.id]}].id"
            )
        seen[obj.id] = k
    if root is None:
        return scene
    root = Path(root).resolve()
    scene._root = root
    refs = [("image", scene.image)]
    for k, obj in enumerate(scene.objects):
        refs += [(f"objects[{k}].mesh", obj.mesh), (f"objects[{k}].mask", obj.mask)]
    for where, rel in refs:
        if rel is None:
            continue
        path = (root / rel).resolve()
        if not path.is_relative_to(root):
            raise SceneError(f"{source}: {where}: path {rel!r} leaves the scene's folder {root}")
        if not path.is_file():
            raise SceneError(f"{source}: {where}: file {rel!r} does not exist (looked in {root})")
    for k, obj in enumerate(scene.objects):
        if Path(obj.mesh).suffix.lower() not in (".glb", ".gltf", ".obj", ".ply"):
            raise SceneError(
                f"{source}: objects[{k}].mesh: {obj.mesh!r} is not a GLB, glTF, OBJ or PLY file"
            )
    return scene


def read_json(path: str | os.PathLike, error: type[Exception] = SceneError) -> Any:
    """The JSON value in ``path``, read strictly (see the module doc); else ``error``."""
    path = Path(path)
    repeated: dict[int, str] = {}  # id of a parsed object -> a key it had twice

    def pairs(items: list[tuple[str, Any]]) -> dict[str, Any]:
        out = dict(items)
        if len(out) < len(items):
            keys = [k for k, _ in items]
            repeated[id(out)] = next(k for k in keys if keys.count(k) > 1)
        return out

    try:
        # NaN and Infinity are read as floats, for the schema (allow_inf_nan=False) to
        # refuse where they stand, with their location.
        data = json.loads(path.read_text(), object_pairs_hook=pairs)
    except FileNotFoundError:
        raise error(f"{path}: no such file") from None
    except (OSError, UnicodeDecodeError) as e:
        raise error(f"{path}: cannot read ({e})") from None
    except json.JSONDecodeError as e:
        raise error(f"{path}: not JSON: line {e.lineno} column {e.colno}: {e.msg}") from None
    except RecursionError:
        raise error(f"{path}: nested more than {MAX_DEPTH} levels deep") from None
    except ValueError as e:  # an integer of more than 4300 digits
        raise error(f"{path}: not JSON: {e}") from None
    _check_tree(data, repeated, path.name, error)
    return data


def _check_tree(
    node: Any,
    repeated: dict[int, str],
    source: str,
    error: type[Exception],
    where: str = "",
    depth: int = 1,
) -> None:
    """Raise ``error`` at the first object with a repeated key, or nesting over MAX_DEPTH."""
    if not isinstance(node, dict | list):
        return
    at = f"{source}: {where}: " if where else f"{source}: "
    if depth > MAX_DEPTH:
        raise error(f"{at}nested more than {MAX_DEPTH} levels deep")
    if id(node) in repeated:
        raise error(f"{at}the key {repeated[id(node)]!a} appears twice")
    if isinstance(node, dict):
        children = [(f"{where}.{_key(k)}" if where else _key(k), v) for k, v in node.items()]
    else:
        children = [(f"{where}[{k}]", v) for k, v in enumerate(node)]
    for child, value in children:
        _check_tree(value, repeated, source, error, child, depth + 1)


def load_scene(path: str | os.PathLike) -> Scene:
    """Read and check ``scene.json`` (see the module doc); raises :class:`SceneError`."""
    path = Path(path)
    return parse_scene(read_json(path), root=path.parent, source=path.name)


def load_object_mesh(scene: Scene, k: int) -> trimesh.Trimesh:
    """Object ``k``'s mesh, checked (:func:`~assetio.meshio.check_mesh`), and its size at
    its scale and mass at its density within :data:`SIZE_RANGE` and :data:`MAX_MASS`."""
    obj = scene.objects[k]
    where = f"{scene._source}: objects[{k}]"
    named = f" (object {obj.id!r})"
    mesh = load_mesh(scene.path(obj.mesh), f"{where}.mesh {obj.mesh!r}", SceneError)
    scale = np.broadcast_to(np.asarray(obj.pose.scale, dtype=float), (3,))
    extents = (mesh.vertices.max(axis=0) - mesh.vertices.min(axis=0)) * scale
    size = float(extents.max())
    if not SIZE_RANGE[0] <= size <= SIZE_RANGE[1]:
        raise SceneError(
            f"{where}.pose.scale: the mesh is {size:.3g} m across at scale {obj.pose.scale}, "
            f"outside {SIZE_RANGE[0]:g} to {SIZE_RANGE[1]:g} m{named}"
        )
    density = obj.physics.density or DEFAULT_DENSITY
    # Its bounding box weighs at least as much as the solid; weigh the solid only if needed.
    if density * float(np.prod(np.maximum(extents, _MIN_THICKNESS))) <= MAX_MASS:
        return mesh
    scaled = trimesh.Trimesh(mesh.vertices * scale, mesh.faces, process=False)
    mass = mesh_inertial(scaled, density).mass
    if not (math.isfinite(mass) and mass <= MAX_MASS):
        raise SceneError(
            f"{where}.physics.density: the object weighs {mass:.3g} kg at {density:g} kg/m^3, "
            f"more than {MAX_MASS:g} kg{named}"
        )
    return mesh


def json_schema() -> dict[str, Any]:
    """The JSON Schema of ``scene.json``, generated from :class:`Scene`."""
    schema = Scene.model_json_schema()
    schema["$schema"] = "https://json-schema.org/draft/2020-12/schema"
    schema["title"] = "scenekit scene.json"
    return schema
