"""Surface sampling: by area, and with a share drawn at creases."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from objectrec.sampling import crease_score, sample_surface


def _plate_with_button() -> tuple[trimesh.Trimesh, int]:
    """A 1 x 1 plate with a 2 cm button on top, finely tessellated; and the button's first face."""
    plate = trimesh.creation.box((1.0, 1.0, 0.02)).subdivide_to_size(0.02)
    button = trimesh.creation.box((0.02, 0.02, 0.01)).subdivide_to_size(0.005)
    button.apply_translation((0.2, 0.1, 0.015))
    return trimesh.util.concatenate([plate, button]), len(plate.faces)


def test_no_crease_share_is_trimesh_area_sampling():
    mesh, _ = _plate_with_button()
    points, faces = sample_surface(mesh, 500, np.random.default_rng(3))
    expected, expected_faces = trimesh.sample.sample_surface(
        mesh, 500, seed=np.random.default_rng(3)
    )
    np.testing.assert_array_equal(points, expected)
    np.testing.assert_array_equal(faces, expected_faces)


def test_crease_share_puts_more_points_on_a_small_part():
    mesh, first = _plate_with_button()
    on_button = []
    for share in (0.0, 0.5):
        points, faces = sample_surface(mesh, 4096, np.random.default_rng(0), share)
        assert points.shape == (4096, 3) and faces.shape == (4096,)
        assert len(np.unique(points, axis=0)) == 4096  # no point drawn twice
        on_button.append(int((faces >= first).sum()))
    assert on_button[1] >= 4 * max(on_button[0], 1)


def test_crease_sampling_is_deterministic_for_a_seed():
    mesh, _ = _plate_with_button()
    a = sample_surface(mesh, 1000, np.random.default_rng(7), 0.5)
    b = sample_surface(mesh, 1000, np.random.default_rng(7), 0.5)
    np.testing.assert_array_equal(a[0], b[0])


def test_crease_score_is_zero_on_a_plane_and_high_at_an_edge():
    g = np.random.default_rng(0)
    flat = np.c_[g.random((400, 2)), np.zeros(400)]
    assert crease_score(flat, np.tile([0.0, 0.0, 1.0], (400, 1))).max() < 1e-9
    # two half-planes meeting at a right angle along x = 0
    side = g.random((400, 2))
    pts = np.r_[np.c_[-side[:, 0], side[:, 1], np.zeros(400)], np.c_[np.zeros(400), side]]
    nrm = np.r_[np.tile([0.0, 0.0, 1.0], (400, 1)), np.tile([1.0, 0.0, 0.0], (400, 1))]
    score = crease_score(pts, nrm)
    near_edge = np.abs(pts[:, 0]) + np.abs(pts[:, 2]) < 0.02
    assert score[near_edge].mean() > 0.15 > score[~near_edge].mean()


@pytest.mark.parametrize("share", [-0.1, 1.0])
def test_a_share_outside_0_1_is_refused(share):
    mesh, _ = _plate_with_button()
    with pytest.raises(ValueError, match="crease_share"):
        sample_surface(mesh, 10, np.random.default_rng(0), share)
