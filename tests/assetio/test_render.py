"""assetio.render's ray casting: open3d's RaycastingScene sees what trimesh's own tracer sees."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh
from trimesh.ray.ray_triangle import RayMeshIntersector

from assetio import examples
from assetio.kinematics import link_meshes
from assetio.render import PinholeCamera, _first_hits, render

pytest.importorskip("open3d")


@pytest.fixture(scope="module")
def cabinet():
    return trimesh.util.concatenate(list(link_meshes(examples.cabinet(), {}).values()))


def test_open3d_hits_the_faces_trimesh_numpy_tracer_hits(cabinet):
    camera = PinholeCamera.oblique(cabinet.bounds, size=48)
    origins, dirs = camera.rays()
    fast = _first_hits(cabinet, origins, dirs)
    slow = RayMeshIntersector(cabinet).intersects_first(origins, dirs)
    assert fast.dtype == np.int64 and fast.shape == (48 * 48,)
    assert 0.2 < (slow >= 0).mean() < 0.9  # the object is in view, not filling it
    # equal face, or (an edge pixel) a face of the same plane at the same point
    same = (fast == slow) | (
        (fast >= 0)
        & (slow >= 0)
        & np.all(
            np.isclose(cabinet.face_normals[fast], cabinet.face_normals[np.maximum(slow, 0)]),
            axis=1,
        )
    )
    assert same.mean() > 0.995


def test_a_ray_that_misses_is_minus_one_and_the_image_is_background(cabinet):
    far = cabinet.bounds[1] + 10.0
    camera = PinholeCamera(
        eye=tuple(far), target=tuple(far + np.array([1.0, 0.0, 0.0])), width=8, height=8
    )
    image, ids = render([cabinet], [(1.0, 0.0, 0.0)], camera)
    assert np.all(ids == -1)
    assert np.all(image == np.round(np.array([0.96, 0.96, 0.95]) * 255).astype(np.uint8))
