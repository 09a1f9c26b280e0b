"""Levelling an object's footprint about +Z (the frame refinement snaps axes onto)."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from objectrec.model.orient import LEVEL_GAIN, level_angle, rotation_z


def _box_points(yaw_deg: float, seed: int = 0) -> np.ndarray:
    box = trimesh.creation.box([0.8, 0.4, 1.0])
    box.apply_transform(trimesh.transformations.rotation_matrix(np.radians(yaw_deg), [0, 0, 1]))
    return box.sample(2000, seed=seed)


@pytest.mark.parametrize("yaw", [-40.0, -10.0, 5.0, 30.0, 44.0, 120.0])
def test_level_angle_lays_a_turned_box_square(yaw):
    angle = np.degrees(level_angle(_box_points(yaw)))
    assert -45.0 <= angle < 45.0
    residual = (yaw + angle + 45.0) % 90.0 - 45.0  # square up to a quarter turn
    assert abs(residual) < 0.5


def test_level_angle_leaves_square_and_round_objects_alone():
    assert level_angle(_box_points(0.0)) == 0.0
    assert level_angle(_box_points(90.0)) == 0.0
    cylinder = trimesh.creation.cylinder(radius=0.3, height=1.0, sections=64)
    assert level_angle(cylinder.sample(3000, seed=1)) == 0.0  # gains less than LEVEL_GAIN
    assert LEVEL_GAIN < 0.1
    assert level_angle(np.zeros((10, 3))) == 0.0  # degenerate footprint


def test_rotation_z_turns_x_towards_y():
    np.testing.assert_allclose(rotation_z(np.pi / 2) @ [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], atol=1e-12)
