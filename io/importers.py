"""Upstream scene reconstructors' outputs → ``scene.json``.

Both importers write, beside the ``scene.json`` they make, ``meshes/<id>.obj``
in scenekit's conventions (+Z up, metres), so nothing downstream needs to
know where a scene came from.

SAM 3D Objects (``save_sam3d``, ``import_sam3d``)
-------------------------------------------------
Upstream (``facebookresearch/sam-3d-objects``, ``notebook/inference.py``)
writes no files per object: ``Inference.__call__`` returns a dict of which we
use ``glb`` (a ``trimesh.Trimesh`` in the object's local frame, written Y-up),
``rotation`` (wxyz quaternion, shape (1, 4)), ``translation`` (1, 3), ``scale``
(1, 3, three equal numbers) and ``pointmap`` ((H, W, 3), the image's points in
the camera frame), as torch tensors. :func:`save_sam3d` writes one such dict
into a folder :func:`import_sam3d` reads, one call per object::

    from scenekit.importers import save_sam3d
    output = inference(image, mask, seed=42)
    save_sam3d(output, "sam3d_out", "chair", category="Chair", image=image, mask=mask)

The frame facts:

1. the GLB is written **Y-up**: upstream's ``to_glb`` maps the local Z-up
   frame by ``(x, y, z) -> (x, z, -y)``; we undo that: ``(x, y, z)_glb -> (x, -z, y)``;
2. the pose composes **row vectors** (PyTorch3D ``Transform3d``:
   scale, then rotate, then translate), ``p_cam = s * p @ R + t`` with ``R``
   the quaternion's matrix, i.e. ``p_cam = R.T @ (s * p) + t`` for column vectors;
3. the camera frame is PyTorch3D's: +X left, +Y up, +Z forward (into the
   image); the pointmap is in it too. The world is Z-up with X right and Y
   the camera's forward seen from above: ``W`` (rows: the world's axes in the
   camera frame) is :data:`CAMERA_TO_WORLD` for a level camera.

So ``R_scene = W @ R.T`` and ``t_scene = W @ t``. Gravity, i.e. ``W``'s last
row, comes from (in this order) ``up`` (the world's up in the camera frame,
``scenekit import sam3d --up X,Y,Z``), else the floor: the plane of the
pointmap (open3d's RANSAC ``segment_plane``) that faces the camera's up within
45°, has the camera above it and the most of the scene above it; else a level
camera (a warning). With a floor, the floor is z = 0 and an object whose bottom
is within :data:`FLOOR_SNAP` of it is put on it; without, the scene's lowest
point is z = 0.

``posed=True`` reads GLBs already placed in the camera frame (as upstream's
``notebook/meshes/.../3Dfy_results/0.glb``: glTF's camera frame, +X right, +Y up,
the camera looking down -Z), with no pose file.

The folder read (one file set per object, matched by stem)::

    DIR/<name>.glb          the object's mesh (local frame, Y-up; camera frame if posed)
    DIR/<name>.json | .npz  {"rotation": [w, x, y, z] | [[w, x, y, z]],
                             "translation": [x, y, z] | [[x, y, z]],
                             "scale": s | [s, s, s] | [[s, s, s]],
                             "category": "Chair"}          # optional, .json only
    DIR/<name>.png          optional mask
    DIR/image.png           optional: the input image
    DIR/pointmap.npz        optional: "pointmap" (H, W, 3), and "intrinsics" (3, 3),
                            normalised (cx = 0.5) as MoGe gives them, or in pixels

Intrinsics go into ``scene.json``'s ``camera`` (pixels of ``image.png``, else of
the pointmap): as given, else fitted to the pointmap's rays by least squares.

MIDI (``import_midi``)
----------------------
MIDI (``VAST-AI-Research/MIDI-3D``, ``scripts/inference_midi.py``) writes one
GLB, ``trimesh.Scene(meshes).export("output.glb")``: unnamed meshes, every
object already placed, glTF's Y-up, in a normalised box of [-1.005, 1.005]³,
not metres. Each mesh becomes an object ``<label>_<k>`` (``object_<k>``
without labels), ``k`` its order in the file; the Z-up conversion, the lift to
z = 0 and the metric scale are baked into its vertices. The scale is
``scale`` (metres per unit), or from ``room_height`` (the scene's geometry,
floor to top, is that tall: for a reconstruction that reaches the ceiling), or
from ``reference=(id, metres)`` (that object is that tall); else a warning and
a prior: the largest object is as tall as its category usually is
(:data:`CATEGORY_HEIGHTS`; :data:`DEFAULT_HEIGHT` unlabelled).
"""

from __future__ import annotations

import json
import logging
import os
import shutil
import struct
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import trimesh

from .errors import PoseError, SceneError
from .naming import safe_names
from .scene import read_json
from .transforms import quat_wxyz, rotation_from_quat

__all__ = [
    "CAMERA_TO_WORLD",
    "CATEGORY_HEIGHTS",
    "DEFAULT_HEIGHT",
    "FLOOR_SNAP",
    "GLB_TO_ZUP",
    "floor_up",
    "import_midi",
    "import_sam3d",
    "save_sam3d",
]

log = logging.getLogger(__name__)

#: glTF's Y-up axes -> Z-up: (x, y, z) -> (x, -z, y).
GLB_TO_ZUP = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])
#: PyTorch3D camera (+X left, +Y up, +Z forward) -> world (+X right, +Y forward, +Z up).
CAMERA_TO_WORLD = np.array([[-1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, 1.0, 0.0]])
#: glTF / OpenGL camera (+X right, +Y up, -Z forward) -> PyTorch3D camera.
_GL_TO_P3D = np.diag([-1.0, 1.0, -1.0])
FLOOR_SNAP = (0.05, 0.1)
"""An object rests on the floor if its bottom is within max(0.05 m, 0.1 x its height) of it."""
CATEGORY_HEIGHTS = {
    "refrigerator": 1.8, "fridge": 1.8, "storagefurniture": 0.9, "cabinet": 0.9,
    "wardrobe": 2.0, "bookshelf": 1.8, "shelf": 1.8, "table": 0.75, "desk": 0.75,
    "chair": 0.9, "sofa": 0.85, "bed": 0.6, "dishwasher": 0.85, "oven": 0.9,
    "washingmachine": 0.85, "microwave": 0.3, "door": 2.0, "window": 1.2, "toilet": 0.75,
    "lamp": 0.5, "trashcan": 0.6, "tv": 0.6, "nightstand": 0.55, "safe": 0.5,
}  # fmt: skip
"""Typical heights, metres, by lower-cased category (MIDI's scale prior)."""
DEFAULT_HEIGHT = 0.9
"""The prior height of an unlabelled largest object, metres (furniture's usual height)."""


def _load_meshes(path: Path, where: str) -> dict[str, trimesh.Trimesh]:
    """Every mesh of a GLB with its node transform applied, by node name, in file order."""
    try:
        loaded = trimesh.load(path, process=False)
    except Exception as e:
        raise SceneError(f"{where}: cannot read {path.name} ({e})") from e
    if isinstance(loaded, trimesh.Trimesh):
        return {path.stem: loaded}
    order = {name: k for k, name in enumerate(_glb_node_order(path))}
    nodes = sorted(loaded.graph.nodes_geometry, key=lambda n: order.get(n, len(order)))
    meshes = {}
    for node in nodes:
        transform, geometry = loaded.graph[node]
        mesh = loaded.geometry[geometry]
        if isinstance(mesh, trimesh.Trimesh) and len(mesh.faces):
            meshes[node] = mesh.copy().apply_transform(transform)
    if not meshes:
        raise SceneError(f"{where}: {path.name} holds no triangle mesh")
    return meshes


def _glb_node_order(path: Path) -> list[str]:
    """The names of a GLB's nodes, depth first from its scene (trimesh's graph loses it)."""
    data = path.read_bytes()
    if data[:4] != b"glTF" or len(data) < 20:
        return []
    (length,) = struct.unpack_from("<I", data, 12)
    gltf = json.loads(data[20 : 20 + length])
    nodes = gltf.get("nodes", [])
    scene = gltf.get("scenes", [{}])[gltf.get("scene", 0)]
    out, stack = [], list(reversed(scene.get("nodes", [])))
    while stack:
        k = stack.pop()
        out.append(nodes[k].get("name", f"node_{k}"))
        stack.extend(reversed(nodes[k].get("children", [])))
    return out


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


# -- SAM 3D Objects -------------------------------------------------------------------------------


def _array(value: Any) -> np.ndarray:
    """A numpy array of a torch tensor (any device, any float type) or an array-like."""
    if hasattr(value, "detach"):  # torch, without importing it
        value = value.detach().cpu().float().numpy()
    return np.asarray(value, dtype=float)


def save_sam3d(
    output: Mapping[str, Any],
    folder: str | os.PathLike,
    name: str,
    *,
    category: str | None = None,
    image: Any = None,
    mask: Any = None,
    intrinsics: Any = None,
) -> Path:
    """Write SAM 3D Objects' in-memory result for one object into ``folder`` (module doc).

    ``output``: the dict ``Inference.__call__`` returns (torch tensors or numpy
    arrays; ``glb`` a ``trimesh.Trimesh``); ``image``: the input image, (H, W, 3|4)
    uint8 or a path; ``mask``: the object's (H, W) mask; ``intrinsics``: (3, 3),
    normalised or in pixels. Writes ``<name>.glb``, ``<name>.json``, and, when
    given, ``<name>.png``, ``image.png`` and ``pointmap.npz`` (one per folder: the
    image's, shared by its objects). Returns the GLB's path.
    """
    folder = Path(folder)
    missing = [k for k in ("glb", "rotation", "translation", "scale") if output.get(k) is None]
    if missing:
        raise SceneError(f"save_sam3d({name!r}): the output has no {', '.join(missing)}")
    if not isinstance(output["glb"], trimesh.Trimesh):
        raise SceneError(
            f"save_sam3d({name!r}): output['glb'] is a {type(output['glb']).__name__}, "
            "not a trimesh.Trimesh (run inference with the mesh decoder on)"
        )
    pose = {k: _array(output[k]).tolist() for k in ("rotation", "translation", "scale")}
    _pose_values(pose, f"save_sam3d({name!r})")  # refuse a bad pose before writing
    if category is not None:
        pose["category"] = category
    folder.mkdir(parents=True, exist_ok=True)
    glb = folder / f"{name}.glb"
    output["glb"].export(glb)
    (folder / f"{name}.json").write_text(json.dumps(pose) + "\n")
    if mask is not None:
        _save_png(np.asarray(mask).astype(bool).astype(np.uint8) * 255, folder / f"{name}.png")
    if image is not None:
        if isinstance(image, str | os.PathLike):
            shutil.copyfile(image, folder / "image.png")
        else:
            _save_png(np.asarray(image)[..., :3], folder / "image.png")
    arrays = {}
    if output.get("pointmap") is not None:
        arrays["pointmap"] = _array(output["pointmap"]).astype(np.float32)
    if intrinsics is not None:
        arrays["intrinsics"] = _array(intrinsics)
    if arrays:
        np.savez_compressed(folder / "pointmap.npz", **arrays)
    return glb


def _save_png(pixels: np.ndarray, path: Path) -> None:
    from PIL import Image

    Image.fromarray(np.ascontiguousarray(pixels, dtype=np.uint8)).save(path)


def _numbers(value: Any) -> bool:
    """A number (not a boolean), a numeric array, or lists of them."""
    if isinstance(value, list):
        return all(_numbers(v) for v in value)
    if isinstance(value, np.ndarray):
        return value.dtype.kind in "iuf"
    return isinstance(value, int | float | np.integer | np.floating) and not isinstance(value, bool)


def _pose_values(data: Mapping[str, Any], where: str) -> tuple[np.ndarray, np.ndarray, float]:
    """(R, t, s) from rotation (4,)|(1, 4), translation (3,)|(1, 3), scale ()|(1,)|(3,)|(1, 3)."""
    missing = [k for k in ("rotation", "translation", "scale") if k not in data]
    if missing:
        raise SceneError(f"{where}: missing {', '.join(missing)}")
    values = {}
    for key in ("rotation", "translation", "scale"):
        try:
            if not _numbers(data[key]):
                raise ValueError
            values[key] = np.asarray(data[key], dtype=float)
        except (TypeError, ValueError):
            raise SceneError(f"{where}: {key} must be a number or a list of numbers") from None
    q = values["rotation"]
    if q.shape == (1, 4):  # upstream's batch of one
        q = q[0]
    try:
        R = rotation_from_quat(q, f"{where}: rotation")
    except PoseError as e:
        raise SceneError(str(e)) from e
    t = values["translation"]
    if t.shape == (1, 3):
        t = t[0]
    if t.shape != (3,) or not np.all(np.isfinite(t)):
        raise SceneError(f"{where}: translation must be 3 finite numbers, got shape {t.shape}")
    s = values["scale"]
    if s.shape in ((), (1, 1), (1, 3)):
        s = np.atleast_1d(s.ravel())
    if s.shape not in ((1,), (3,)) or not np.all(np.isfinite(s)) or np.any(s <= 0):
        raise SceneError(f"{where}: scale must be one number or three equal numbers > 0")
    if not np.allclose(s, s[0], rtol=1e-4):
        raise SceneError(f"{where}: scale {s.tolist()} is not uniform (SAM 3D's always is)")
    return R, t, float(s[0])


def _pose_file(path: Path) -> tuple[np.ndarray, np.ndarray, float, str | None]:
    """(R, t, s, category) from ``<name>.json`` (read strictly, as scene.json) or ``.npz``."""
    where = path.name
    if path.suffix == ".npz":
        try:
            with np.load(path, allow_pickle=False) as npz:
                data = {k: npz[k] for k in npz.files}
        except (OSError, ValueError) as e:
            raise SceneError(f"{where}: cannot read ({e})") from None
        return (*_pose_values(data, where), None)
    data = read_json(path)
    if not isinstance(data, dict):
        raise SceneError(f"{where}: expected an object of rotation, translation and scale")
    category = data.get("category")
    if category is not None and not isinstance(category, str):
        raise SceneError(f"{where}: category must be a string")
    return (*_pose_values(data, where), category)


def _world_axes(up: np.ndarray) -> np.ndarray:
    """W (rows: world x, y, z in PyTorch3D camera coordinates) for the world's ``up``."""
    z = up / np.linalg.norm(up)
    forward = np.array([0.0, 0.0, 1.0])
    y = forward - (forward @ z) * z
    if np.linalg.norm(y) < 1e-6:  # looking straight down or up: the image's top is forward
        y = np.array([0.0, 1.0, 0.0]) - z[1] * z
    y /= np.linalg.norm(y)
    return np.stack([np.cross(y, z), y, z])


def floor_up(points: np.ndarray, where: str = "pointmap") -> tuple[np.ndarray, float] | None:
    """The floor in ``points`` ((N, 3) or (H, W, 3), PyTorch3D camera frame): its unit
    normal ``n`` (pointing up) and offset ``d``, the floor being ``n @ p + d = 0`` with
    the camera at height ``d``; None when no plane qualifies (module doc)."""
    try:
        import open3d as o3d
    except ImportError as e:
        raise SceneError(
            f"{where}: finding the floor needs open3d (pip install 'scenekit[ml]'), "
            "or give the up direction (--up)"
        ) from e
    p = np.asarray(points, dtype=float).reshape(-1, 3)
    p = p[np.all(np.isfinite(p), axis=1) & (np.linalg.norm(p, axis=1) > 1e-6)]
    if len(p) < 100:
        raise SceneError(f"{where}: {len(p)} valid points, too few to find a floor")
    rng = np.random.default_rng(0)
    if len(p) > 50_000:
        p = p[rng.choice(len(p), 50_000, replace=False)]
    threshold = 0.01 * float(np.median(np.linalg.norm(p, axis=1)))
    o3d.utility.random.seed(0)
    rest, best, best_above = p, None, -1.0
    for _ in range(4):  # the largest planes, one after another
        if len(rest) < max(100, 0.05 * len(p)):
            break
        cloud = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(rest))
        plane, inliers = cloud.segment_plane(threshold, 3, 1000)
        if len(inliers) < 0.05 * len(p):
            break
        n, d = np.asarray(plane[:3]), float(plane[3])
        norm = np.linalg.norm(n)
        n, d = n / norm, d / norm
        if d < 0:  # the camera's side is up
            n, d = -n, -d
        if n[1] > np.cos(np.radians(45.0)):
            above = float(np.mean(p @ n + d > -3 * threshold))
            if above > best_above:
                best, best_above = (n, d), above
        rest = np.delete(rest, inliers, axis=0)
    return best


def _read_pointmap(folder: Path) -> dict[str, np.ndarray]:
    path = folder / "pointmap.npz"
    if not path.is_file():
        return {}
    try:
        with np.load(path, allow_pickle=False) as npz:
            data = {k: np.asarray(npz[k], dtype=float) for k in npz.files}
    except (OSError, ValueError) as e:
        raise SceneError(f"{path.name}: cannot read ({e})") from None
    pm = data.get("pointmap")
    if pm is not None and (pm.ndim != 3 or pm.shape[-1] != 3):
        raise SceneError(f"{path.name}: pointmap must be (H, W, 3), got {pm.shape}")
    K = data.get("intrinsics")
    if K is not None and (K.shape != (3, 3) or not np.all(np.isfinite(K)) or K[0, 0] <= 0):
        raise SceneError(f"{path.name}: intrinsics must be a (3, 3) matrix with fx > 0")
    return data


def _fit_intrinsics(pointmap: np.ndarray) -> np.ndarray:
    """(3, 3) pixel intrinsics of the pointmap's own grid: u = cx - fx X/Z, v = cy - fy Y/Z."""
    h, w, _ = pointmap.shape
    v, u = np.mgrid[0:h, 0:w] + 0.5
    p = pointmap.reshape(-1, 3)
    ok = np.all(np.isfinite(p), axis=1) & (p[:, 2] > 1e-6)
    if ok.sum() < 10:
        raise SceneError("pointmap.npz: too few valid points to fit intrinsics")
    x, y = p[ok, 0] / p[ok, 2], p[ok, 1] / p[ok, 2]
    ones = np.ones_like(x)
    fx, cx = np.linalg.lstsq(np.column_stack([-x, ones]), u.ravel()[ok], rcond=None)[0]
    fy, cy = np.linalg.lstsq(np.column_stack([-y, ones]), v.ravel()[ok], rcond=None)[0]
    return np.array([[fx, 0.0, cx], [0.0, fy, cy], [0.0, 0.0, 1.0]])


def _camera(data: dict[str, np.ndarray], size: tuple[int, int] | None) -> dict | None:
    """scene.json's ``camera`` (pixels of the image ``size`` (w, h), else of the pointmap)."""
    pm, K = data.get("pointmap"), data.get("intrinsics")
    if pm is None and K is None:
        return None
    if K is None:
        K = _fit_intrinsics(pm)
        grid = (pm.shape[1], pm.shape[0])
    else:
        grid = (1, 1) if K[0, 2] <= 1.0 else None  # normalised: cx is a fraction of the width
    if size is None:
        size = (pm.shape[1], pm.shape[0]) if pm is not None else None
    if size is None:
        return None
    if grid is None:  # in pixels of an unknown grid: taken as the image's own
        grid = size
    sx, sy = size[0] / grid[0], size[1] / grid[1]
    fx, fy = float(K[0, 0] * sx), float(K[1, 1] * sy)
    if not (fx > 0 and fy > 0):
        return None
    return {
        "fx": fx,
        "fy": fy,
        "cx": float(K[0, 2] * sx),
        "cy": float(K[1, 2] * sy),
        "width": int(size[0]),
        "height": int(size[1]),
    }


def _gravity(folder: Path, up, pointmap) -> tuple[np.ndarray, float | None]:
    """W and the camera's height above the floor (None: no floor known)."""
    if up is not None:
        up = np.asarray(up, dtype=float)
        if up.shape != (3,) or not np.all(np.isfinite(up)) or np.linalg.norm(up) < 1e-9:
            raise SceneError(f"up: expected three finite numbers not all 0, got {up.tolist()}")
        return _world_axes(up), None
    if pointmap is not None:
        floor = floor_up(pointmap, f"{folder.name}/pointmap.npz")
        if floor is not None:
            n, d = floor
            tilt = np.degrees(np.arccos(np.clip(n[1], -1.0, 1.0)))
            log.info(
                "%s: floor found, the camera %.2f m above it, tilted %.1f deg", folder, d, tilt
            )
            return _world_axes(n), d
        log.warning("%s: no floor in the pointmap; the camera is taken as level", folder)
    else:
        log.warning(
            "%s: no pointmap.npz and no --up: the camera is taken as level (a pitched camera "
            "tilts every object)",
            folder,
        )
    return CAMERA_TO_WORLD, None


def import_sam3d(
    folder: str | os.PathLike,
    out: str | os.PathLike,
    *,
    posed: bool = False,
    up: Sequence[float] | None = None,
) -> Path:
    """A ``scene.json`` at ``out`` from a SAM 3D Objects folder (see the module doc).

    ``posed``: the GLBs are already in the camera frame (no pose files);
    ``up``: the world's up in the camera frame (PyTorch3D: +X left, +Y up, +Z
    forward), instead of the floor of ``pointmap.npz``.
    """
    folder = Path(folder)
    if not folder.is_dir():
        raise SceneError(f"{folder}: not a folder")
    glbs = sorted(folder.glob("*.glb"))
    if not glbs:
        raise SceneError(f"{folder}: no .glb files (expected <name>.glb + <name>.json per object)")
    data = _read_pointmap(folder)
    W, height = _gravity(folder, up, data.get("pointmap"))
    ids = safe_names([g.stem for g in glbs])
    objects, meshes, copies = [], {}, {}
    for glb in glbs:
        mesh = trimesh.util.concatenate(list(_load_meshes(glb, glb.name).values()))
        category = None
        if posed:
            camera = mesh.vertices @ _GL_TO_P3D.T
            world = camera @ W.T
            anchor = np.array([*world[:, :2].mean(axis=0), world[:, 2].min()])
            mesh.vertices = world - anchor
            rotation, translation, s = np.eye(3), anchor, 1.0
        else:
            poses = [p for p in (glb.with_suffix(".json"), glb.with_suffix(".npz")) if p.is_file()]
            if not poses:
                raise SceneError(
                    f"{folder}: {glb.name} has no pose file {glb.stem}.json or {glb.stem}.npz "
                    "(--posed: the GLBs are already placed in the camera frame)"
                )
            R, t, s, category = _pose_file(poses[0])
            mesh.vertices = mesh.vertices @ GLB_TO_ZUP.T  # the local frame, Z-up again
            rotation, translation = W @ R.T, W @ t
        oid = ids[glb.stem]
        meshes[oid] = mesh
        entry = {
            "id": oid,
            "mesh": f"meshes/{oid}.obj",
            "pose": {
                "rotation": quat_wxyz(rotation).tolist(),
                "translation": np.asarray(translation, dtype=float).tolist(),
                "scale": s,
            },
        }
        if category is not None:
            entry["category"] = category
        if glb.with_suffix(".png").is_file():
            entry["mask"] = f"masks/{oid}.png"
            copies[entry["mask"]] = glb.with_suffix(".png")
        objects.append(entry)
    _rest_on_floor(objects, meshes, height)
    extra = {}
    size = None
    if (folder / "image.png").is_file():
        extra["image"] = "image.png"
        copies["image.png"] = folder / "image.png"
        from PIL import Image

        with Image.open(folder / "image.png") as im:
            size = im.size
    camera = _camera(data, size)
    if camera is not None:
        extra["camera"] = camera
    for rel, src in copies.items():
        dst = Path(out).parent / rel
        dst.parent.mkdir(parents=True, exist_ok=True)
        if src.resolve() != dst.resolve():
            shutil.copyfile(src, dst)
    return _write_scene(Path(out), folder.name or "sam3d", objects, meshes, extra)


def _rest_on_floor(objects: list[dict], meshes: dict, height: float | None) -> None:
    """Lift every translation: the floor to z = 0 (objects near it onto it), or the lowest point."""
    spans = {}
    for obj in objects:
        pose = obj["pose"]
        R = rotation_from_quat(pose["rotation"])
        world = (pose["scale"] * meshes[obj["id"]].vertices) @ R.T + pose["translation"]
        spans[obj["id"]] = (world[:, 2].min(), world[:, 2].max())
    shared = height if height is not None else -min(lo for lo, _ in spans.values())
    for obj in objects:
        lo, hi = spans[obj["id"]]
        lift = shared
        if height is not None and abs(lo + height) <= max(FLOOR_SNAP[0], FLOOR_SNAP[1] * (hi - lo)):
            lift = -lo  # it stands on the floor
        t = np.asarray(obj["pose"]["translation"]) + np.array([0.0, 0.0, lift])
        obj["pose"]["translation"] = t.tolist()


# -- MIDI -----------------------------------------------------------------------------------------


def import_midi(
    glb: str | os.PathLike,
    out: str | os.PathLike,
    *,
    scale: float | None = None,
    room_height: float | None = None,
    reference: tuple[str, float] | None = None,
    labels: Sequence[str] | None = None,
) -> Path:
    """A ``scene.json`` at ``out`` from MIDI's one-GLB scene (see the module doc).

    At most one of ``scale`` (metres per unit), ``room_height`` (metres, floor to
    the top of the scene) and ``reference`` (an object's id or mesh index, and its
    height in metres); ``labels``: one category per mesh, in file order.
    """
    glb = Path(glb)
    options = {"scale": scale, "room_height": room_height, "reference": reference}
    given = [k for k, v in options.items() if v is not None]
    if len(given) > 1:
        raise SceneError(f"{glb.name}: give one of scale, room height and reference, not {given}")
    if not glb.is_file():
        raise SceneError(f"{glb}: no such file")
    parts = list(_load_meshes(glb, glb.name).values())
    if labels is not None and len(labels) != len(parts):
        raise SceneError(
            f"{glb.name}: {len(labels)} labels for {len(parts)} meshes (one per mesh, in order)"
        )
    names = [f"{(labels[k] if labels else 'object').lower()}_{k}" for k in range(len(parts))]
    ids = list(safe_names(names).values())
    for mesh in parts:
        mesh.vertices = mesh.vertices @ GLB_TO_ZUP.T
    low = min(m.vertices[:, 2].min() for m in parts)
    heights = [float(np.ptp(m.vertices[:, 2])) for m in parts]
    metres = _midi_scale(glb.name, parts, ids, labels, heights, low, scale, room_height, reference)
    objects, meshes = [], {}
    for k, (oid, mesh) in enumerate(zip(ids, parts, strict=True)):
        v = (mesh.vertices - [0.0, 0.0, low]) * metres
        anchor = np.array([*v[:, :2].mean(axis=0), v[:, 2].min()])
        mesh.vertices = v - anchor
        meshes[oid] = mesh
        entry = {"id": oid, "mesh": f"meshes/{oid}.obj", "pose": {"translation": anchor.tolist()}}
        if labels:
            entry["category"] = labels[k]
        objects.append(entry)
    return _write_scene(Path(out), glb.stem, objects, meshes, {})


def _midi_scale(where, parts, ids, labels, heights, low, scale, room_height, reference) -> float:
    """Metres per MIDI unit, from the one option given, else the prior (a warning)."""
    for name, value in (("scale", scale), ("room height", room_height)):
        if value is not None and not (np.isfinite(value) and value > 0):
            raise SceneError(f"{where}: {name} must be a number > 0, got {value}")
    if scale is not None:
        return float(scale)
    if room_height is not None:
        top = max(m.vertices[:, 2].max() for m in parts)
        return float(room_height) / float(top - low)
    if reference is not None:
        key, size = reference
        if not (np.isfinite(size) and size > 0):
            raise SceneError(f"{where}: reference {key}: the size must be > 0, got {size}")
        k = int(key) if str(key).isdigit() else ids.index(key) if key in ids else None
        if k is None or not 0 <= k < len(parts):
            raise SceneError(f"{where}: reference {key!r}: no such object (have {', '.join(ids)})")
        return float(size) / heights[k]
    volumes = [float(np.prod(m.extents)) for m in parts]
    k = int(np.argmax(volumes))
    label = labels[k] if labels else None
    prior = CATEGORY_HEIGHTS.get(label.lower(), DEFAULT_HEIGHT) if label else DEFAULT_HEIGHT
    log.warning(
        "%s: MIDI's scene is normalised, not metric, and no scale was given (--scale, "
        "--room-height or --reference ID=METRES): taking its largest object, %s, as %.2f m "
        "tall (%s)",
        where,
        ids[k],
        prior,
        f"a usual {label}" if label and label.lower() in CATEGORY_HEIGHTS else "a guess",
    )
    return prior / heights[k]
