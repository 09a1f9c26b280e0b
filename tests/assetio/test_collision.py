"""Collision shapes: convex pieces that keep openings, a bounded CoACD, fallbacks, cache,
vertex limits, and pieces that do not depend on the machine's load."""

from __future__ import annotations

import logging

import numpy as np
import pytest
import trimesh
from hypothesis import given
from hypothesis import strategies as st

from assetio import collision, examples
from assetio.collision import CollisionConfig, CollisionError, decompose, with_collision
from assetio.model import ArticulatedObject, Link
from assetio.placement import scale_object

pytest.importorskip("coacd")


def _u_shape() -> trimesh.Trimesh:
    """One closed concave surface: a U of voxels, 3 x 1 x 3 with the middle top open."""
    grid = np.ones((3, 1, 3), dtype=bool)
    grid[1, 0, 1:] = False
    mesh = trimesh.voxel.VoxelGrid(np.pad(grid, 1)).marching_cubes
    mesh.apply_scale(0.1)
    assert len(mesh.split(only_watertight=False)) == 1 and not mesh.is_convex
    return mesh


QUICK = dict(max_pieces=4, resolution=200, mcts_iterations=3, mcts_depth=2, seed=5)
"""A small CoACD search: cheap enough to run twice in a test."""

FAST = dict(method="coacd", resolution=200, mcts_iterations=3, mcts_depth=2)


def _inside_any(pieces, point) -> bool:
    return any(bool(p.contains([point])[0]) for p in pieces)


def test_cabinet_pieces_are_convex_and_keep_the_opening():
    body = examples.cabinet().link("body").mesh
    pieces = decompose(body, CollisionConfig(method="coacd"))
    assert len(pieces) > 1
    assert all(p.is_convex for p in pieces)
    cavity = [0.0, 0.0, 0.75]
    assert body.convex_hull.contains([cavity])[0]
    assert not _inside_any(pieces, cavity)
    # every vertex of the body lies in (or on) some piece
    covered = np.zeros(len(body.vertices), dtype=bool)
    for p in pieces:
        covered |= trimesh.proximity.signed_distance(p, body.vertices) > -1e-6
    assert covered.all()


def test_concave_surface_goes_through_coacd_and_keeps_the_notch():
    mesh = _u_shape()
    pieces = decompose(mesh, CollisionConfig(method="coacd", max_pieces=8))
    assert len(pieces) >= 2
    assert all(p.is_convex for p in pieces)
    notch = mesh.bounds.mean(axis=0) + np.array([0.0, 0.0, 0.1])
    assert mesh.convex_hull.contains([notch])[0]
    assert not _inside_any(pieces, notch)


def test_cache_returns_the_same_pieces():
    mesh = _u_shape()
    config = CollisionConfig(max_pieces=4, seed=3, **FAST)
    assert decompose(mesh, config) is decompose(mesh, config)
    other = CollisionConfig(max_pieces=4, seed=4, **FAST)
    assert decompose(mesh, config) is not decompose(mesh, other)


def test_a_hang_is_an_error_naming_the_link_never_a_hull():
    """The safety timeout fails the build; it never swaps in a different (hull) result."""
    obj = ArticulatedObject(name="bin", links=(Link("tub", mesh=_u_shape()),))
    config = CollisionConfig(method="coacd", timeout=0.001, seed=21)  # keys no other test caches
    with pytest.raises(CollisionError, match=r"^bin: link 'tub': coacd ran past its 0.001 s"):
        with_collision(obj, config)


@pytest.mark.parametrize(
    ("module", "body", "message", "seed"),
    [
        ("coacd", "raise ModuleNotFoundError(\"No module named 'coacd'\")", "not installed", 11),
        ("coacd", "raise RuntimeError('degenerate mesh')", "degenerate mesh", 12),
        ("coacd", "import os\nos.abort()", "coacd failed", 13),
        ("vhacdx", "raise ModuleNotFoundError(\"No module named 'vhacdx'\")", "not installed", 14),
    ],
    ids=["missing", "raises", "crashes", "vhacd-missing"],
)
def test_library_trouble_falls_back_to_the_hull(
    tmp_path, monkeypatch, caplog, module, body, message, seed
):
    (tmp_path / f"{module}.py").write_text(body + "\n")
    monkeypatch.setenv("PYTHONPATH", str(tmp_path))
    mesh = _u_shape()
    with caplog.at_level(logging.WARNING, logger="assetio.collision"):
        method = "coacd" if module == "coacd" else "vhacd"
        pieces = decompose(mesh, CollisionConfig(method=method, seed=seed))  # a key of its own
    assert len(pieces) == 1 and pieces[0].is_convex
    assert message in caplog.text


def test_hull_method_and_bad_config():
    assert len(decompose(_u_shape(), CollisionConfig(method="hull"))) == 1
    with pytest.raises(ValueError, match="method must be one of coacd, vhacd"):
        CollisionConfig(method="qhull")
    with pytest.raises(ValueError, match="timeout must be > 0"):
        CollisionConfig(timeout=0)
    with pytest.raises(ValueError, match=r"max_piece_vertices must be in \[4, 255\], got 256"):
        CollisionConfig(max_piece_vertices=256)
    with pytest.raises(ValueError, match="mcts_iterations must be >= 1, got 0"):
        CollisionConfig(mcts_iterations=0)


def test_stored_pieces_scale_with_the_link():
    obj = with_collision(examples.cabinet())
    body = obj.link("body")
    scaled = scale_object(obj, (2.0, 1.0, 0.5)).link("body")
    assert len(scaled.collision) == len(body.collision)
    for a, b in zip(body.collision, scaled.collision, strict=True):
        assert np.allclose(b.bounds, a.bounds * [2.0, 1.0, 0.5])
        assert b.is_convex


def test_overlapping_pairs_skip_parent_child():
    obj = with_collision(examples.door_with_handle())
    adjacent = {frozenset((j.parent, j.child)) for j in obj.joints}
    for pair in collision.overlapping_pairs(obj):
        assert frozenset(pair) not in adjacent


def test_a_hull_keeps_at_most_255_vertices_and_stays_inside():
    from assetio.collision import MAX_HULL_VERTICES, convex_hull

    sphere = trimesh.creation.icosphere(subdivisions=5)  # 10,242 vertices, all on its hull
    hull = convex_hull(sphere)
    assert len(hull.vertices) <= MAX_HULL_VERTICES and hull.is_convex
    assert hull.volume == pytest.approx(sphere.volume, rel=0.03)  # still the sphere
    assert np.all(np.linalg.norm(hull.vertices, axis=1) <= 1 + 1e-9)  # inside it
    assert np.array_equal(convex_hull(sphere).vertices, hull.vertices)  # deterministic
    box = trimesh.creation.box()
    assert len(convex_hull(box).vertices) == 8  # a small hull is kept as it is


def _signature(pieces) -> list[bytes]:
    return [np.asarray(p.vertices).tobytes() + np.asarray(p.faces).tobytes() for p in pieces]


def _burn_both_cores():
    """Two busy child processes: the full load of the 2-core machines we build on."""
    import subprocess
    import sys

    code = "while True: pass"
    return [subprocess.Popen([sys.executable, "-c", code]) for _ in range(2)]


@pytest.mark.parametrize("method", ["coacd", "vhacd"])
def test_pieces_do_not_depend_on_load_or_the_timeout(method):
    mesh = _u_shape()
    idle = decompose(mesh, CollisionConfig(method=method, **QUICK))
    assert len(idle) >= 2
    busy = _burn_both_cores()
    try:  # a different timeout is a different cache key: decomposed again, under load
        loaded = decompose(mesh, CollisionConfig(method=method, timeout=599.0, **QUICK))
    finally:
        for proc in busy:
            proc.kill()
            proc.wait()
    assert loaded is not idle
    assert _signature(loaded) == _signature(idle)


def test_vhacd_and_components_methods():
    mesh = _u_shape()
    notch = mesh.bounds.mean(axis=0) + np.array([0.0, 0.0, 0.1])
    pieces = decompose(mesh, CollisionConfig(method="vhacd", **QUICK))
    assert 2 <= len(pieces) <= QUICK["max_pieces"]
    assert all(p.is_convex and len(p.vertices) <= 64 for p in pieces)
    assert not _inside_any(pieces, notch)
    # one hull per connected component: the U's hull fills the notch, a far box is its own piece
    box = trimesh.creation.box(extents=(0.1, 0.1, 0.1))
    box.apply_translation((2.0, 0.0, 0.0))
    pieces = decompose(trimesh.util.concatenate([mesh, box]), CollisionConfig(method="components"))
    assert len(pieces) == 2
    assert _inside_any(pieces, notch)


def test_coacd_pieces_keep_to_the_vertex_limit():
    sphere = trimesh.creation.icosphere(subdivisions=2)
    bowl = trimesh.Trimesh(sphere.vertices, sphere.faces[sphere.triangles_center[:, 2] < 0.3])
    pieces = decompose(bowl, CollisionConfig("coacd", max_piece_vertices=12, **QUICK))
    assert all(len(p.vertices) <= 12 and p.is_convex for p in pieces)


def test_an_object_keeps_to_its_vertex_budget():
    balls = [trimesh.creation.icosphere(subdivisions=3, radius=r) for r in (0.1, 0.2)]
    balls[1].apply_translation((1.0, 0.0, 0.0))
    obj = ArticulatedObject(name="balls", links=(Link("two", trimesh.util.concatenate(balls)),))
    free = with_collision(obj, CollisionConfig(method="components"))
    counts = [len(p.vertices) for link in free.links for p in link.collision]
    budget = sum(counts) * 2 // 3
    kept = with_collision(obj, CollisionConfig(method="components", object_vertices=budget))
    for a, b in zip(free.links, kept.links, strict=True):
        assert len(a.collision) == len(b.collision)
        for big, small in zip(a.collision, b.collision, strict=True):
            assert small.is_convex and len(small.vertices) <= len(big.vertices)
            # simplified by choosing among the piece's own vertices: inside it
            assert np.all(trimesh.proximity.signed_distance(big, small.vertices) > -1e-9)
    assert sum(len(p.vertices) for link in kept.links for p in link.collision) <= budget


@given(
    counts=st.lists(st.integers(1, 300), min_size=1, max_size=30),
    budget=st.integers(1, 3000),
)
def test_largest_cap_is_the_largest_that_fits(counts, budget):
    counts = np.array(counts)
    cap = collision._largest_cap(counts, budget)
    if cap > 0:
        assert np.minimum(counts, cap).sum() <= budget
    if cap < counts.max():
        assert np.minimum(counts, cap + 1).sum() > budget
