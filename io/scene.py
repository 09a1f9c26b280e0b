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
``scene.json: objects[3].pose.rotation: quaternion has norm 0``.

The model is pydantic's; :func:`json_schema` is generated from it (the
committed ``docs/scene.schema.json`` is its output).
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Annotated, Any, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator

from .errors import PoseError, SceneError
from .transforms import Pose, _check_rotation, rotation_from_quat

__all__ = ["Camera", "Physics", "Scene", "SceneObject", "ScenePose", "json_schema", "load_scene"]

_Positive = Annotated[float, Field(gt=0)]
_Vec3 = Annotated[list[float], Field(min_length=3, max_length=3)]


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False, frozen=True)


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
    translation: _Vec3 = Field(default=[0.0, 0.0, 0.0], description="metres")
    scale: _Positive | Annotated[list[_Positive], Field(min_length=3, max_length=3)] = Field(
        default=1.0, description="uniform, or per axis of the object frame"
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

    density: _Positive | None = Field(default=None, description="kg/m^3; default 500")
    fixed_base: bool = Field(default=True, description="weld the object's root to the world")


class SceneObject(_Strict):
    """One masked object of the image."""

    id: Annotated[str, Field(pattern=r"^[A-Za-z_][A-Za-z0-9_]*$", max_length=64)]
    mesh: str = Field(description="GLB, OBJ or PLY in the object's canonical frame")
    mask: str | None = None
    pose: ScenePose = ScenePose()
    category: str | None = Field(default=None, description="category hint, e.g. 'Refrigerator'")
    articulated: Literal["auto"] | bool = Field(
        default="auto", description="false: one rigid body; auto/true: reconstruct its parts"
    )
    physics: Physics = Physics()


class Scene(_Strict):
    """A scene: its objects and, optionally, the image they come from."""

    name: Annotated[str, Field(min_length=1)]
    image: str | None = None
    camera: Camera | None = None
    objects: list[SceneObject]

    # Set by load_scene: the folder paths are relative to (not part of the schema).
    _root: Path | None = None

    @property
    def root(self) -> Path:
        """The folder the scene's paths are relative to."""
        return self._root or Path.cwd()

    def path(self, relative: str) -> Path:
        """An absolute path for one of the scene's (already checked) relative paths."""
        return (self.root / relative).resolve()


def _where(loc: tuple[Any, ...]) -> str:
    out = ""
    for part in loc:
        if isinstance(part, int):
            out += f"[{part}]"
        elif not str(part).startswith(("list[", "float", "constrained", "function-", "literal")):
            out += f".{part}" if out else str(part)
    return out


def _first_error(e: ValidationError) -> str:
    # A field with a union type reports one error per alternative; keep the
    # most specific (the deepest location), and every distinct field once.
    messages: dict[str, str] = {}
    for err in sorted(e.errors(), key=lambda err: -len(err["loc"])):
        where = _where(err["loc"]) or "scene"
        msg = err["msg"].removeprefix("Value error, ")
        if err["type"] == "extra_forbidden":
            msg = "unknown field"
        if not any(w.startswith((where + "[", where + ".")) for w in messages):
            messages.setdefault(where, msg)
    return "; ".join(f"{where}: {msg}" for where, msg in messages.items())


def parse_scene(data: Any, root: str | os.PathLike | None = None, source: str = "scene") -> Scene:
    """A :class:`Scene` from parsed JSON; paths are checked against ``root`` if given."""
    try:
        scene = Scene.model_validate(data)
    except ValidationError as e:
        raise SceneError(f"{source}: {_first_error(e)}") from None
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


def load_scene(path: str | os.PathLike) -> Scene:
    """Read and check ``scene.json`` (see the module doc); raises :class:`SceneError`."""
    path = Path(path)
    try:
        data = json.loads(path.read_text())
    except FileNotFoundError:
        raise SceneError(f"{path}: no such scene file") from None
    except (OSError, UnicodeDecodeError) as e:
        raise SceneError(f"{path}: cannot read ({e})") from None
    except json.JSONDecodeError as e:
        raise SceneError(f"{path}: not JSON: line {e.lineno} column {e.colno}: {e.msg}") from None
    return parse_scene(data, root=path.parent, source=path.name)


def json_schema() -> dict[str, Any]:
    """The JSON Schema of ``scene.json``, generated from :class:`Scene`."""
    schema = Scene.model_json_schema()
    schema["$schema"] = "https://json-schema.org/draft/2020-12/schema"
    schema["title"] = "scenekit scene.json"
    return schema
