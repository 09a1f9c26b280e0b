"""The input mesh: its checks, its canonical frame and the surface points sampled on it."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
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
    faces = np.asarray(mesh.faces)
    extent = float(np.ptp(mesh.vertices[faces.ravel()], axis=0).max())
    if extent <= 1e-12:
        raise ReconstructionError("monoart: the mesh is degenerate (all faces collapse to a point)")
    if not float(mesh.area) > 1e-12 * extent**2:
        raise ReconstructionError("monoart: the mesh is degenerate (zero surface area)")


def canonical_frame(mesh: trimesh.Trimesh) -> Frame:
    """Bounding-box centre at the origin, longest side 1 (the training data's frame)."""
    v = np.asarray(mesh.vertices, dtype=np.float64)[np.unique(np.asarray(mesh.faces))]
    lo, hi = v.min(0), v.max(0)
    return Frame(centre=(lo + hi) / 2, scale=float((hi - lo).max()))


def sample_surface(mesh: trimesh.Trimesh, count: int, seed: int, crease_share: float = 0.0):
    """(points (M, 3), unit normals (M, 3), face index (M,)): by area, with
    ``crease_share`` of them drawn at creases (:func:`objectrec.sampling.sample_surface`)."""
    points, face = sampling.sample_surface(mesh, count, np.random.default_rng(seed), crease_share)
    normals = np.asarray(mesh.face_normals, dtype=np.float64)[face]
    return np.asarray(points, dtype=np.float64), normals, face
