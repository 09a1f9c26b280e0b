"""Headless renders of articulated objects: each at several states across its range.

Used by ``scenekit render`` (previews of a build) and ``objectrec eval``
(worst cases). Rendering casts one ray per pixel from a pinhole camera, so it
needs no display, GPU or OpenGL: with open3d's ``RaycastingScene`` (Embree
inside open3d, which the ``ml`` extra installs), else with trimesh's ray
intersector (fast only with ``embreex``; its pure-numpy fallback is some
hundred times slower and logs a warning). Shading is Lambert from
a light over the camera's shoulder; every part has its own colour, the base is
grey. The camera is fixed per object: oblique from the front (azimuth 35°,
elevation 25°), fitted to the object's bounds over all its states, so the
states of one strip are comparable pixel for pixel.

States: joint ``k`` of ``n`` goes from its rest value 0 to the end of its
range farthest from rest, ``q = t * end`` with ``t = k / (n - 1)``; a
continuous joint turns from 0 to a half turn. All movable joints move
together.
"""

from __future__ import annotations

import functools
import logging
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import trimesh

from .kinematics import link_meshes
from .model import ArticulatedObject, JointType

__all__ = ["PinholeCamera", "object_states", "part_colors", "render", "render_object_strip"]

log = logging.getLogger(__name__)

BACKGROUND = (0.96, 0.96, 0.95)
_BASE = (0.70, 0.70, 0.72)
_PALETTE = (
    (0.89, 0.35, 0.24), (0.23, 0.53, 0.82), (0.30, 0.69, 0.36), (0.93, 0.67, 0.18),
    (0.58, 0.40, 0.74), (0.10, 0.70, 0.72), (0.85, 0.42, 0.63), (0.55, 0.45, 0.30),
)  # fmt: skip


@dataclass(frozen=True)
class PinholeCamera:
    """A camera at ``eye`` looking at ``target``, +Z up, square pixels."""

    eye: tuple[float, float, float]
    target: tuple[float, float, float]
    width: int = 320
    height: int = 320
    focal: float = 400.0

    @classmethod
    def oblique(
        cls, bounds: np.ndarray, size: int = 320, azimuth: float = 35.0, elevation: float = 25.0
    ) -> PinholeCamera:
        """Looks at the centre of ``bounds`` (2, 3) from the front (-Y), the box filling it."""
        centre = bounds.mean(axis=0)
        radius = max(float(np.linalg.norm(bounds[1] - bounds[0])) / 2, 1e-3)
        az, el = np.radians(azimuth), np.radians(elevation)
        back = np.array([np.sin(az) * np.cos(el), -np.cos(az) * np.cos(el), np.sin(el)])
        focal = size * 1.2
        distance = radius / np.sin(np.arctan(size / 2 / focal))  # the bounding sphere fits
        eye = centre + distance * back
        return cls(tuple(eye), tuple(centre), size, size, focal)

    def rays(self) -> tuple[np.ndarray, np.ndarray]:
        eye, target = np.asarray(self.eye), np.asarray(self.target)
        forward = (target - eye) / np.linalg.norm(target - eye)
        right = np.cross(forward, [0.0, 0.0, 1.0])
        if np.linalg.norm(right) < 1e-9:  # looking straight down or up
            right = np.array([1.0, 0.0, 0.0])
        right /= np.linalg.norm(right)
        up = np.cross(right, forward)
        j, i = np.mgrid[0 : self.height, 0 : self.width]
        u = (i + 0.5 - self.width / 2) / self.focal
        v = (j + 0.5 - self.height / 2) / self.focal
        dirs = forward + u[..., None] * right - v[..., None] * up
        dirs = (dirs / np.linalg.norm(dirs, axis=-1, keepdims=True)).reshape(-1, 3)
        return np.broadcast_to(eye, dirs.shape), dirs


def render(
    meshes: Sequence[trimesh.Trimesh], colors: Sequence[Sequence[float]], camera: PinholeCamera
) -> tuple[np.ndarray, np.ndarray]:
    """(H, W, 3) uint8 image and (H, W) index of the mesh seen at each pixel (-1: none)."""
    scene = trimesh.util.concatenate(
        [trimesh.Trimesh(m.vertices, m.faces, process=False) for m in meshes]
    )
    owner = np.concatenate([np.full(len(m.faces), k) for k, m in enumerate(meshes)])
    origins, dirs = camera.rays()
    hit = _first_hits(scene, origins, dirs)
    seen = hit >= 0
    ids = np.where(seen, owner[np.maximum(hit, 0)], -1)
    normals = scene.face_normals[np.maximum(hit, 0)]
    light = -dirs.mean(axis=0) + np.array([0.0, 0.0, 0.6])
    light /= np.linalg.norm(light)
    shade = 0.35 + 0.65 * np.abs(np.einsum("ij,j->i", normals, light))
    rgb = np.asarray(colors, dtype=float)[np.maximum(ids, 0)] * shade[:, None]
    rgb[~seen] = BACKGROUND
    image = (np.clip(rgb, 0.0, 1.0) * 255).round().astype(np.uint8)
    shape = (camera.height, camera.width)
    return image.reshape(*shape, 3), ids.reshape(shape)


def _first_hits(mesh: trimesh.Trimesh, origins: np.ndarray, dirs: np.ndarray) -> np.ndarray:
    """(N,) index of the face each ray (``origins``, ``dirs``: (N, 3)) hits first; -1: none."""
    try:
        import open3d as o3d
    except ImportError:
        return _trimesh_hits(mesh, origins, dirs)
    scene = o3d.t.geometry.RaycastingScene()
    scene.add_triangles(
        o3d.core.Tensor(np.asarray(mesh.vertices, dtype=np.float32)),
        o3d.core.Tensor(np.asarray(mesh.faces, dtype=np.uint32)),
    )
    rays = np.hstack([origins, dirs]).astype(np.float32)
    cast = scene.cast_rays(o3d.core.Tensor(rays))
    seen = np.isfinite(cast["t_hit"].numpy())
    return np.where(seen, cast["primitive_ids"].numpy().astype(np.int64), -1)


@functools.cache
def _warn_slow() -> None:  # once per process, not once per image
    log.warning(
        "rendering without open3d or embreex: trimesh's numpy ray tracer is slow "
        "(pip install 'scenekit[ml]' or 'scenekit[view]')"
    )


def _trimesh_hits(mesh: trimesh.Trimesh, origins: np.ndarray, dirs: np.ndarray) -> np.ndarray:
    if not trimesh.ray.has_embree:
        _warn_slow()
    # Without Embree, trimesh's fallback intersector holds every ray-box candidate
    # at once: batches keep its memory bounded.
    batch = len(dirs) if trimesh.ray.has_embree else 2048
    return np.concatenate(
        [
            mesh.ray.intersects_first(origins[k : k + batch], dirs[k : k + batch])
            for k in range(0, len(dirs), batch)
        ]
    ).astype(np.int64)


def object_states(obj: ArticulatedObject, n: int) -> list[dict[str, float]]:
    """``n`` configurations from rest to the far end of every joint's range (module doc)."""
    if n < 2:
        raise ValueError(f"states: need at least 2, got {n}")
    ends = {}
    for joint in obj.movable_joints:
        if joint.type is JointType.CONTINUOUS:
            ends[joint.name] = np.pi
        else:
            lower, upper = joint.limits
            ends[joint.name] = upper if abs(upper) >= abs(lower) else lower
    return [{name: end * k / (n - 1) for name, end in ends.items()} for k in range(n)]


def part_colors(obj: ArticulatedObject) -> dict[str, tuple[float, float, float]]:
    """The base (and parts fixed to it) grey, every moving part its own colour."""
    colors, k = {}, 0
    for link in obj.links:
        joint = obj.parent_joint(link.name)
        if joint is None or (joint.type is JointType.FIXED and joint.parent == obj.root.name):
            colors[link.name] = _BASE
        else:
            colors[link.name] = _PALETTE[k % len(_PALETTE)]
            k += 1
    return colors


def render_object_strip(
    obj: ArticulatedObject, states: int = 6, size: int = 240
) -> tuple[np.ndarray, list[np.ndarray]]:
    """A (size, states * size, 3) strip of ``obj`` at ``states`` states; and each state's ids."""
    configs = object_states(obj, states)
    posed = [link_meshes(obj, q) for q in configs]
    corners = np.vstack([m.bounds for meshes in posed for m in meshes.values()])
    camera = PinholeCamera.oblique(np.array([corners.min(0), corners.max(0)]), size)
    colors = part_colors(obj)
    images, ids = [], []
    for meshes in posed:
        image, seen = render(list(meshes.values()), [colors[n] for n in meshes], camera)
        images.append(image)
        ids.append(seen)
    return np.concatenate(images, axis=1), ids
