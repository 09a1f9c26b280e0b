"""The network's view of a foreign mesh: cleaned, counted, re-observed; every face kept."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from objectrec.model.reconstructor import MonoArtReconstructor
from objectrec.model.view import FLOATER_AREA, clean, network_view
from objectrec.protocol import CLEANING_KEY

from .test_reconstructor import _check_partition, random_net  # noqa: F401 (a fixture)


def _messy() -> trimesh.Trimesh:
    """A body of two open boxes that overlap (multi-piece, not watertight), a
    knob touching it, a far floater, duplicated vertices and a zero-area face."""
    body = trimesh.creation.box(extents=(1.0, 0.5, 0.8))
    body.update_faces(np.arange(len(body.faces)) != 0)  # a hole: not watertight
    shelf = trimesh.creation.box(extents=(0.9, 0.45, 0.05))
    knob = trimesh.creation.icosphere(subdivisions=1, radius=0.03)
    knob.apply_translation([0.3, -0.27, 0.1])
    floater = trimesh.creation.icosphere(subdivisions=1, radius=0.01)
    floater.apply_translation([0.0, 0.0, 1.5])
    mesh = trimesh.util.concatenate([body, shelf, knob, floater])
    v, f = mesh.vertices, mesh.faces
    degenerate = len(v) + np.array([[0, 1, 2]])
    v = np.vstack([v, v[f[0, 0]], v[f[0, 0]], v[f[0, 1]]])  # duplicates, and a face of zero area
    return trimesh.Trimesh(v, np.vstack([f, degenerate]), process=False)


def test_clean_counts_what_it_removes_and_keeps_the_pieces_that_touch():
    mesh = _messy()
    view, cleaning = clean(mesh)
    assert cleaning.floater_pieces == 1 and cleaning.floater_faces == 80  # the far icosphere
    assert cleaning.zero_area_faces == 1
    assert cleaning.duplicate_vertices >= 3
    assert view.bounds[1, 2] == pytest.approx(0.4)  # the floater no longer stretches the frame
    assert len(view.faces) == len(mesh.faces) - 1 - 80  # the knob and the shelf stay


def test_a_soup_of_small_pieces_has_no_floaters():
    pieces = [trimesh.creation.box(extents=(0.1, 0.1, 0.1)) for _ in range(40)]
    for k, p in enumerate(pieces):
        p.apply_translation([k * 0.5, 0.0, 0.0])  # all apart, none a main body
    _, cleaning = clean(trimesh.util.concatenate(pieces))
    assert cleaning.floater_pieces == 0 and 1 / 40 > FLOATER_AREA


def test_the_view_is_one_watertight_surface_over_the_input():
    mesh = _messy()
    view, _ = network_view(mesh, resolution=48)
    assert view.is_watertight
    lo, hi = view.bounds
    assert np.allclose(lo, [-0.5, -0.27 - 0.03, -0.4], atol=2 / 48)
    assert np.allclose(hi, [0.5, 0.25, 0.4], atol=2 / 48)
    same, _ = network_view(mesh, resolution=0)
    assert len(same.faces) == len(mesh.faces) - 81  # cleaned only


def test_reconstruct_returns_every_input_face_exactly_once(random_net):  # noqa: F811
    mesh = _messy()
    mesh.update_faces(np.arange(len(mesh.faces)) != len(mesh.faces) - 1)  # checks refuse 0-area
    obj = MonoArtReconstructor(random_net, reobserve=48).reconstruct(mesh)
    _check_partition(obj, mesh)
    assert obj.metadata[CLEANING_KEY]["floater_pieces"] == 1


def _pieces(labels: np.ndarray) -> set[frozenset[int]]:
    return {frozenset(np.flatnonzero(labels == k).tolist()) for k in np.unique(labels)}


@pytest.mark.parametrize("seed", range(6))
def test_pieces_are_trimeshs_face_adjacency_components(seed):
    """clean's own edge pairing splits a mesh into the pieces trimesh finds: boxes
    touching at a corner stay apart, a fin on a non-manifold edge stands alone."""
    from objectrec.model.view import _components, _edge_pairs

    rng = np.random.default_rng(seed)
    parts = [trimesh.creation.box(extents=rng.uniform(0.2, 1.0, 3)) for _ in range(3)]
    parts += [trimesh.creation.icosphere(subdivisions=1, radius=0.1) for _ in range(2)]
    for part in parts:
        part.apply_translation(rng.uniform(-1, 1, 3))
    mesh = trimesh.util.concatenate(parts)
    corner = mesh.vertices[parts[0].faces[0, 0]]  # a tetra sharing only that vertex
    fin = np.array([mesh.faces[0, 0], mesh.faces[0, 1], len(mesh.vertices)])  # on face 0's edge
    offsets = np.array([[0.3, 0, 0], [0, 0, 0], [-0.2, 0, 0], [0, -0.2, 0], [0, 0, -0.2]])
    v = np.vstack([mesh.vertices, corner + offsets])
    n = len(mesh.vertices)
    tetra = np.array([[n + 1, n + 2, n + 3], [n + 1, n + 3, n + 4], [n + 1, n + 4, n + 2],
                      [n + 2, n + 4, n + 3]])  # fmt: skip
    mesh = trimesh.Trimesh(v, np.vstack([mesh.faces, fin, tetra]), process=False)
    mesh.merge_vertices()  # the tetra's corner becomes the box's vertex
    pairs, non_manifold = _edge_pairs(mesh.faces, len(mesh.vertices))
    ours = _components(pairs, len(mesh.faces))
    theirs = trimesh.graph.connected_component_labels(mesh.face_adjacency, len(mesh.faces))
    assert _pieces(ours) == _pieces(theirs)
    assert non_manifold == 1  # face 0's edge, with its two faces and the fin
    assert len(_pieces(ours)) == len(parts) + 2  # the fin and the tetra: pieces of their own
