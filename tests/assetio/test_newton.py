"""The USD stage in Newton on the CPU: it loads, FK matches, drives reach their targets."""

from __future__ import annotations

import math

import numpy as np
import pytest

pytest.importorskip("newton")
from assetio import Pose, examples, place, write_usd
from assetio.sim import drive_newton, load_newton, newton_body_poses

pytestmark = pytest.mark.sim
J = "/World/Objects/{}/joints/{}"

# (object id, joint, target, (stiffness, damping)) — every target inside the joint's limits
DRIVES = [
    ("cabinet", "door_left_hinge", 1.0, (200.0, 20.0)),
    ("cabinet", "drawer_1_slide", 0.25, (2000.0, 200.0)),
    ("laptop", "lid_hinge", 1.6, (100.0, 5.0)),
    ("door", "leaf_hinge", 0.9, (800.0, 100.0)),
    ("door", "handle_turn", 0.6, (20.0, 1.0)),
    ("big_cabinet", "door_right_hinge", 1.2, (2000.0, 200.0)),
    ("big_cabinet", "drawer_0_slide", 0.5, (5000.0, 500.0)),  # beyond the unscaled 0.35 m travel
]


@pytest.fixture(scope="module")
def stage_path(tmp_path_factory, scene_objects):
    loose = place(
        examples.laptop(), Pose(translation=(3.0, 0.0, 0.3)), id="loose", fixed_base=False
    )
    return write_usd([*scene_objects, loose], tmp_path_factory.mktemp("newton") / "scene.usda")


@pytest.fixture(scope="module")
def driven(stage_path):
    targets = {J.format(o, j): q for o, j, q, _ in DRIVES}
    gains = {J.format(o, j): g for o, j, _, g in DRIVES}
    return drive_newton(stage_path, targets, gains, seconds=2.0)


def test_stage_loads_with_every_body_and_joint(stage_path, scene_objects):
    stage = load_newton(stage_path)
    model = stage.finalize()
    n_links = sum(len(p.object.links) for p in scene_objects) + 2
    assert model.body_count == n_links
    assert model.articulation_count == len(scene_objects) + 1
    movable = sum(len(p.object.movable_joints) for p in scene_objects) + 1
    assert model.joint_dof_count == movable + 6  # the loose laptop's free joint has 6 dofs


def test_forward_kinematics_reproduces_authored_poses(stage_path, scene_objects):
    poses = newton_body_poses(load_newton(stage_path))
    for placed in scene_objects:
        for name, T in placed.link_world_poses().items():
            assert np.abs(poses[f"/World/Objects/{placed.id}/{name}"] - T).max() < 1e-4, name


def test_drives_settle_at_their_targets(driven, scene_objects):
    assert driven.finite
    objects = {p.id: p.object for p in scene_objects}
    for obj_id, joint, target, _ in DRIVES:
        q = driven.q[J.format(obj_id, joint)]
        if objects[obj_id].joint(joint).type.angular:
            assert abs(math.degrees(q - target)) < 2.0, (obj_id, joint, q, target)
        else:
            assert abs(q - target) < 0.005, (obj_id, joint, q, target)


def test_undriven_joints_stay_at_rest(driven):
    # the stage's own drives (target 0, assetio.physics gains) hold the rest state
    for obj_id, joint in [("cabinet", "door_right_hinge"), ("cabinet", "drawer_0_slide")]:
        assert abs(driven.q[J.format(obj_id, joint)]) < 1e-3


def test_fixed_bases_do_not_move_and_a_free_one_falls(driven, scene_objects):
    for placed in scene_objects:
        assert driven.body_drift[f"/World/Objects/{placed.id}/{placed.object.root.name}"] < 1e-6
    fallen = driven.body_drift["/World/Objects/loose/base"]
    assert 0.2 < fallen < 0.35  # dropped 0.3 m onto the ground plane, and stopped there
