"""The input mesh: its checks, its canonical frame and the surface points sampled on it."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch
import trimesh

from assetio import meshio
from objectrec import sampling
from objectrec.protocol import ReconstructionError

__all__ = ["Frame", "canonical_frame", "check_mesh", "sample_surface"]


@dataclass(frozen=True)
class Frame:
    """The similarity input frame -> canonical frame: ``(x - centre) / scale``."""

    centre: np.ndarray
    scale: float

    def forward(self, x: np.ndarray) -> np.ndarray:
        return (x - self.centre) / self.scale

    def inverse(self, x: np.ndarray) -> np.ndarray:
        return x * self.scale + self.centre


def check_mesh(mesh: trimesh.Trimesh) -> None:
    """A :class:`ReconstructionError` unless ``mesh`` is a usable, non-degenerate triangle mesh."""
    meshio.check_mesh(mesh, "monoart: the mesh", ReconstructionError)
    vertices, faces = _used(mesh), np.asarray(mesh.faces)
    extent = float(np.ptp(vertices, axis=0).max())
    if extent <= 1e-12:
        raise ReconstructionError("monoart: the mesh is degenerate (all faces collapse to a point)")
    if not _has_area(np.asarray(mesh.vertices, dtype=np.float64), faces, 1e-12 * extent**2):
        raise ReconstructionError("monoart: the mesh is degenerate (zero surface area)")


def _used(mesh: trimesh.Trimesh) -> np.ndarray:
    """(V', 3) the vertices some face uses (a mask: no sort of the face indices)."""
    used = np.zeros(len(mesh.vertices), dtype=bool)
    used[np.asarray(mesh.faces).ravel()] = True
    return np.asarray(mesh.vertices, dtype=np.float64)[used]


def _has_area(vertices: np.ndarray, faces: np.ndarray, area: float, chunk: int = 8192) -> bool:
    """Whether the faces' total area exceeds ``area``, summed a chunk at a time until it does."""
    total = 0.0
    for start in range(0, len(faces), chunk):
        t = vertices[faces[start : start + chunk]]
        total += 0.5 * float(
            np.linalg.norm(np.cross(t[:, 1] - t[:, 0], t[:, 2] - t[:, 0]), axis=1).sum()
        )
        if total > area:
            return True
    return False


def canonical_frame(mesh: trimesh.Trimesh) -> Frame:
    """Bounding-box centre at the origin, longest side 1 (the training data's frame)."""
    v = _used(mesh)
    lo, hi = v.min(0), v.max(0)
    return Frame(centre=(lo + hi) / 2, scale=float((hi - lo).max()))


def sample_surface(mesh: trimesh.Trimesh, count: int, seed: int, crease_share: float = 0.0):
    """(points (M, 3), unit normals (M, 3), face index (M,)): by area, with
    ``crease_share`` of them drawn at creases (:func:`objectrec.sampling.sample_surface`,
    its neighbour search on torch's threads: the same points for any count)."""
    rng = np.random.default_rng(seed)
    points, face = sampling.sample_surface(mesh, count, rng, crease_share, torch.get_num_threads())
    normals = np.asarray(mesh.face_normals, dtype=np.float64)[face]
    return np.asarray(points, dtype=np.float64), normals, face
