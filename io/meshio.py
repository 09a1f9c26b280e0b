"""Meshes in and out: the one loader and validity check, and exact OBJ export.

Every mesh that enters the project (a scene's input, a URDF's link, a mesh
handed to a reconstructor or to a :class:`~assetio.Link`) passes
:func:`check_mesh`: a ``trimesh.Trimesh`` with faces, finite vertices and
face indices inside its vertex list (trimesh loads a PLY face index of -1 or
99 as it is, and every writer would then write a broken file).
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import trimesh

from .errors import FormatError

__all__ = ["check_mesh", "load_mesh", "save_obj"]


def save_obj(mesh: trimesh.Trimesh, path: str | os.PathLike) -> Path:
    """Write ``mesh`` as a Wavefront OBJ with full float precision (no normals, no texture)."""
    path = Path(path)
    text = trimesh.exchange.obj.export_obj(
        mesh, include_normals=False, include_color=False, include_texture=False, digits=12
    )
    path.write_text(text)
    return path


def check_mesh(mesh: object, where: str, error: type[Exception] = FormatError) -> trimesh.Trimesh:
    """``mesh`` if it is a usable triangle mesh, else ``error`` naming ``where`` and the fault."""
    if not isinstance(mesh, trimesh.Trimesh):
        raise error(f"{where}: expected a triangle mesh, got {type(mesh).__name__}")
    faces = np.asarray(mesh.faces)
    if len(faces) == 0:
        raise error(f"{where}: the mesh has no triangles")
    bad = int((~np.isfinite(np.asarray(mesh.vertices))).any(axis=1).sum())
    if bad:
        raise error(f"{where}: {bad} vertices have non-finite coordinates (NaN or inf)")
    lo, hi = int(faces.min()), int(faces.max())
    if lo < 0 or hi >= len(mesh.vertices):
        index = lo if lo < 0 else hi
        raise error(
            f"{where}: a face refers to vertex {index}, outside the mesh's "
            f"{len(mesh.vertices)} vertices (0..{len(mesh.vertices) - 1})"
        )
    return mesh


def load_mesh(
    path: str | os.PathLike, where: str, error: type[Exception] = FormatError
) -> trimesh.Trimesh:
    """Load and check one triangle mesh, keeping vertex and face order (``process=False``)."""
    path = Path(path)
    if not path.is_file():
        raise error(f"{where}: mesh file {str(path)!r} does not exist")
    try:
        loaded = trimesh.load(path, process=False, force="mesh")
    except Exception as e:
        raise error(f"{where}: cannot read mesh {str(path)!r}: {e}") from e
    return check_mesh(loaded, where, error)
