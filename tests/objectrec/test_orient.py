"""Yaw: levelling a footprint, quarter turns, and training's turned targets."""

from __future__ import annotations

import numpy as np
import pytest
import torch
import trimesh

from objectrec.model.orient import LEVEL_GAIN, level_angle, quarter_turn, rotation_z
from objectrec.model.predict import view_transforms
from objectrec.model.surface import canonical_frame
from objectrec.model.view import network_view
from objectrec.train.targets import PartTargets, level, turn_z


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


def test_quarter_turns_are_exact_rotations():
    for k in range(4):
        r = quarter_turn(k)
        assert set(np.unique(r)) <= {-1.0, 0.0, 1.0}
        np.testing.assert_allclose(r, rotation_z(k * np.pi / 2), atol=1e-12)
    np.testing.assert_array_equal(quarter_turn(4), np.eye(3))
    assert len(view_transforms(4, mirror=True)) == 8
    assert len(view_transforms(2, mirror=False)) == 2
    np.testing.assert_array_equal(view_transforms(4, mirror=True)[0], np.eye(3))
    with pytest.raises(ValueError, match="turns"):
        view_transforms(3, mirror=False)


def test_levelled_view_and_frame_round_trip():
    box = trimesh.creation.box([0.8, 0.4, 1.0])
    box.apply_transform(trimesh.transformations.rotation_matrix(np.radians(25.0), [0, 0, 1]))
    view, rotation, _ = network_view(box, resolution=32, level=True)
    assert abs(np.degrees(np.arctan2(rotation[1, 0], rotation[0, 0])) + 25.0) < 1.0
    frame = canonical_frame(view, rotation)
    canonical = frame.forward(np.asarray(view.vertices))
    # laid square: the canonical box is the box's own extents over its longest side
    np.testing.assert_allclose(np.ptp(canonical, axis=0), [0.8, 0.4, 1.0], atol=0.05)
    np.testing.assert_allclose(frame.inverse(canonical), view.vertices, atol=1e-9)
    d = np.array([1.0, 0.0, 0.0])
    np.testing.assert_allclose(frame.direction(d), d @ rotation, atol=1e-12)


def _door_parts() -> PartTargets:
    return PartTargets(
        masks=torch.ones(2, 4, dtype=torch.bool),
        parent=torch.tensor([-1, 0]),
        joint_type=torch.tensor([0, 1]),
        axis=torch.tensor([[0.0, 0.0, 1.0], [0.0, 0.0, 1.0]]),
        pivot=torch.tensor([[0.0, 0.0, 0.0], [0.3, -0.2, 0.0]]),
        limits=torch.tensor([[float("nan")] * 2, [0.0, 1.5]]),
        part_class=torch.tensor([0, 3]),
    )


def test_turn_z_turns_points_and_joints_together():
    points = torch.tensor([[0.3, -0.2, 0.1], [0.1, 0.0, 0.0], [-0.4, 0.2, 0.3], [0.0, 0.1, -0.5]])
    parts = _door_parts()
    parts = PartTargets(**{**parts.__dict__, "axis": torch.tensor([[0.0, 0.0, 1.0], [1.0, 0, 0]])})
    p, _, turned = turn_z(points, points.clone(), parts, quarter_turn(1))
    np.testing.assert_allclose(p[0], [0.2, 0.3, 0.1], atol=1e-6)  # (x, y) -> (-y, x)
    np.testing.assert_allclose(turned.pivot[1], [0.2, 0.3, 0.0], atol=1e-6)
    np.testing.assert_allclose(turned.axis[1], [0.0, 1.0, 0.0], atol=1e-6)
    torch.testing.assert_close(turned.limits, parts.limits, equal_nan=True)


def test_level_puts_a_turned_object_back_in_the_canonical_frame():
    points = torch.as_tensor(_box_points(20.0), dtype=torch.float32)
    points = points / float((points.max(0).values - points.min(0).values).max())
    parts = _door_parts()
    p, _, levelled = level(points, points.clone(), parts)
    lo, hi = p.min(0).values, p.max(0).values
    np.testing.assert_allclose(((lo + hi) / 2).numpy(), 0.0, atol=1e-6)
    assert float((hi - lo).max()) == pytest.approx(1.0, abs=1e-6)
    np.testing.assert_allclose(np.ptp(p.numpy(), axis=0), [0.8, 0.4, 1.0], atol=0.02)
    # the hinge pivot keeps its place relative to the points (turned and scaled with them)
    before = torch.linalg.norm(points - parts.pivot[1], dim=1)
    after = torch.linalg.norm(p - levelled.pivot[1], dim=1)
    ratio = after / before
    np.testing.assert_allclose(ratio.numpy(), float(ratio.mean()), rtol=1e-4)
