"""Mesh files beside a URDF or MJCF: exact OBJ export and order-preserving load."""

from __future__ import annotations

import os
from pathlib import Path

import trimesh

from .errors import FormatError

__all__ = ["load_mesh", "save_obj"]


def save_obj(mesh: trimesh.Trimesh, path: str | os.PathLike) -> Path:
    """Write ``mesh`` as a Wavefront OBJ with full float precision (no normals, no texture)."""
    path = Path(path)
    text = trimesh.exchange.obj.export_obj(
        mesh, include_normals=False, include_color=False, include_texture=False, digits=12
    )
    path.write_text(text)
    return path


def load_mesh(path: str | os.PathLike, where: str) -> trimesh.Trimesh:
    """Load one triangle mesh, keeping vertex and face order (``process=False``)."""
    path = Path(path)
    if not path.is_file():
        raise FormatError(f"{where}: mesh file {str(path)!r} does not exist")
    try:
        loaded = trimesh.load(path, process=False, force="mesh")
    except Exception as e:
        raise FormatError(f"{where}: cannot read mesh {str(path)!r}: {e}") from e
    if not isinstance(loaded, trimesh.Trimesh) or len(loaded.faces) == 0:
        raise FormatError(f"{where}: mesh {str(path)!r} has no triangles")
    return loaded
