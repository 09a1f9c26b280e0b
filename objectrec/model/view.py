"""What the network looks at: the user's mesh cleaned and re-observed the way training data are.

A user's mesh comes from another mesher (SAM 3D Objects, MIDI, TRELLIS, a
scanner): a staircase of voxels, a decimated or noisy surface, a soup of
pieces with floaters. The network was trained on one kind of surface, the
fused observation of :func:`objectrec.data.observation.fuse`, and reads other
kinds badly. So :func:`network_view`:

1. cleans a copy (:func:`clean`): duplicated vertices merged, zero-area faces
   dropped, *floaters* dropped (small pieces standing clear of the rest,
   which would stretch the canonical frame), counting what it removed;
2. re-observes it through the training fuser at the training resolution:
   sample the surface densely, carve the outside, marching cubes, smooth,
   pull onto the input surface. ``fuse`` reads a surface by sampling it, so
   it needs no watertight, manifold or single-piece input.

The view only feeds the network: the result's links are cut from the user's
own faces (:func:`~objectrec.model.assemble.label_faces`), every face once.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import trimesh

from objectrec.data.observation import fuse

__all__ = ["Cleaning", "clean", "network_view"]

FLOATER_AREA = 0.01
"""A piece is a floater candidate below this share of the surface area."""
FLOATER_GAP = 2.0
"""... and a floater when its bounding box, grown by this many cells of the
re-observation grid, touches no large piece's bounding box."""
MAIN_SHARE = 0.2
"""Floaters are looked for only when the largest piece holds this share of the
area (a soup of small pieces has no main body to stand clear of)."""


@dataclass(frozen=True)
class Cleaning:
    """What :func:`clean` removed from the network's view (the result keeps every face)."""

    duplicate_vertices: int = 0
    zero_area_faces: int = 0
    floater_pieces: int = 0
    floater_faces: int = 0
    non_manifold_edges: int = 0
    """Edges shared by more than two faces (counted; the re-observation has none)."""

    def as_dict(self) -> dict[str, int]:
        return {k: int(v) for k, v in self.__dict__.items()}


def clean(mesh: trimesh.Trimesh, cells: int = 96) -> tuple[trimesh.Trimesh, Cleaning]:
    """A cleaned copy of ``mesh`` and what was removed (see the module doc).

    ``cells``: the re-observation grid's cells along the longest side, the
    unit of :data:`FLOATER_GAP`.
    """
    view = trimesh.Trimesh(
        np.asarray(mesh.vertices, dtype=np.float64), np.asarray(mesh.faces), process=False
    )
    before = len(view.vertices)
    view.merge_vertices()
    duplicates = before - len(view.vertices)
    t = np.asarray(view.vertices)[np.asarray(view.faces)]
    area = np.linalg.norm(np.cross(t[:, 1] - t[:, 0], t[:, 2] - t[:, 0]), axis=1) / 2  # no hashing
    keep = area > 1e-12 * max(float(area.sum()), 1e-300)
    zero = int((~keep).sum())
    if zero:
        view.update_faces(keep)
        view.remove_unreferenced_vertices()
    pairs, non_manifold = _edge_pairs(np.asarray(view.faces), len(view.vertices))
    view, pieces, faces = _drop_floaters(view, pairs, area[keep], cells)
    return view, Cleaning(duplicates, zero, pieces, faces, non_manifold)


def _edge_pairs(faces: np.ndarray, vertices: int) -> tuple[np.ndarray, int]:
    """((P, 2) the pairs of faces that share an edge no other face has, the
    number of edges more than two faces share), from one sort of 1-D edge keys
    (40x faster than sorting rows; trimesh's ``face_adjacency`` sorts again)."""
    edges = np.sort(np.asarray(faces, dtype=np.int64)[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2), axis=1)
    keys = edges[:, 0] * vertices + edges[:, 1]
    order = np.argsort(keys)  # not stable: which face of a pair comes first does not matter
    keys = keys[order]
    starts = np.flatnonzero(np.r_[True, keys[1:] != keys[:-1]])
    counts = np.diff(np.r_[starts, len(keys)])
    pairs = order[starts[counts == 2, None] + np.arange(2)] // 3  # edge k is face k // 3's
    return pairs, int((counts > 2).sum())


def _components(pairs: np.ndarray, count: int) -> np.ndarray:
    """(F,) piece of each of ``count`` faces, joined by the face ``pairs`` (P, 2):
    trimesh's ``connected_component_labels`` of its ``face_adjacency``."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    graph = coo_matrix((np.ones(len(pairs), dtype=bool), (pairs[:, 0], pairs[:, 1])),
                       shape=(count, count))  # fmt: skip
    return connected_components(graph, directed=False)[1]


def _drop_floaters(
    view: trimesh.Trimesh, pairs: np.ndarray, face_area: np.ndarray, cells: int
) -> tuple[trimesh.Trimesh, int, int]:
    """``view`` without its floaters; ``face_area`` (F,): its faces' areas
    (given: trimesh's ``area_faces`` hashes the mesh first, 0.03 s at 300k)."""
    labels = _components(pairs, len(view.faces))
    count = int(labels.max()) + 1 if len(labels) else 0
    if count < 2:
        return view, 0, 0
    area = np.bincount(labels, weights=face_area, minlength=count)
    share = area / area.sum()
    if share.max() < MAIN_SHARE:
        return view, 0, 0
    corners = np.asarray(view.vertices)[np.asarray(view.faces)]  # (F, 3, 3)
    lo = np.full((count, 3), np.inf)
    hi = np.full((count, 3), -np.inf)
    np.minimum.at(lo, labels, corners.min(axis=1))
    np.maximum.at(hi, labels, corners.max(axis=1))
    pad = FLOATER_GAP * float(np.ptp(view.vertices, axis=0).max()) / cells
    large = np.flatnonzero(share >= FLOATER_AREA)
    small = np.flatnonzero(share < FLOATER_AREA)
    touches = np.all(
        (lo[small, None] - pad <= hi[None, large]) & (hi[small, None] + pad >= lo[None, large]),
        axis=-1,
    ).any(axis=1)
    floaters = small[~touches]
    if len(floaters) == 0:
        return view, 0, 0
    drop = np.isin(labels, floaters)
    view.update_faces(~drop)
    view.remove_unreferenced_vertices()
    return view, len(floaters), int(drop.sum())


def network_view(
    mesh: trimesh.Trimesh, resolution: int, seed: int = 0
) -> tuple[trimesh.Trimesh, Cleaning]:
    """``mesh`` cleaned and, unless ``resolution`` is 0, re-observed through the
    training fuser at ``resolution`` cells (in the input's own coordinates)."""
    view, cleaning = clean(mesh, resolution or 96)
    if resolution:
        view, _ = fuse([view], resolution=resolution, seed=seed)
    return view, cleaning
