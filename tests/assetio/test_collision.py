"""Collision shapes: convex pieces that keep openings, a bounded CoACD, fallbacks, cache."""

from __future__ import annotations

import logging

import numpy as np
import pytest
import trimesh

from assetio import collision, examples
from assetio.collision import CollisionConfig, decompose, with_collision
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


UNHURRIED = 600.0
"""A CoACD budget no loaded machine runs out of: tests that need CoACD's pieces
must not get the hull fallback because the CPU was busy (the budget is wall-clock)."""


def _inside_any(pieces, point) -> bool:
    return any(bool(p.contains([point])[0]) for p in pieces)


def test_cabinet_pieces_are_convex_and_keep_the_opening():
    body = examples.cabinet().link("body").mesh
    pieces = decompose(body, CollisionConfig(time_budget=UNHURRIED))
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
    pieces = decompose(mesh, CollisionConfig(max_pieces=8, time_budget=UNHURRIED))
    assert len(pieces) >= 2
    assert all(p.is_convex for p in pieces)
    notch = mesh.bounds.mean(axis=0) + np.array([0.0, 0.0, 0.1])
    assert mesh.convex_hull.contains([notch])[0]
    assert not _inside_any(pieces, notch)


def test_cache_returns_the_same_pieces():
    mesh = _u_shape()
    config = CollisionConfig(max_pieces=4, seed=3)
    assert decompose(mesh, config) is decompose(mesh, config)
    assert decompose(mesh, config) is not decompose(mesh, CollisionConfig(max_pieces=4, seed=4))


def test_budget_exceeded_falls_back_to_the_hull(caplog):
    mesh = _u_shape()
    with caplog.at_level(logging.WARNING, logger="assetio.collision"):
        pieces = decompose(mesh, CollisionConfig(time_budget=0.001))
    assert len(pieces) == 1
    assert np.isclose(pieces[0].volume, mesh.convex_hull.volume)
    assert "budget" in caplog.text


@pytest.mark.parametrize(
    ("body", "message", "seed"),
    [
        ("raise ModuleNotFoundError(\"No module named 'coacd'\")", "not installed", 11),
        ("raise RuntimeError('degenerate mesh')", "degenerate mesh", 12),
        ("import os\nos.abort()", "coacd failed", 13),
    ],
    ids=["missing", "raises", "crashes"],
)
def test_coacd_trouble_falls_back_to_the_hull(tmp_path, monkeypatch, caplog, body, message, seed):
    (tmp_path / "coacd.py").write_text(body + "\n")
    monkeypatch.setenv("PYTHONPATH", str(tmp_path))
    mesh = _u_shape()
    with caplog.at_level(logging.WARNING, logger="assetio.collision"):
        pieces = decompose(mesh, CollisionConfig(seed=seed))  # keys no other test caches
    assert len(pieces) == 1 and pieces[0].is_convex
    assert message in caplog.text


def test_hull_method_and_bad_config():
    assert len(decompose(_u_shape(), CollisionConfig(method="hull"))) == 1
    with pytest.raises(ValueError, match="method"):
        CollisionConfig(method="vhacd")
    with pytest.raises(ValueError, match="time_budget"):
        CollisionConfig(time_budget=0)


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
