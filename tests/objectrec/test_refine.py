"""Joint refinement (#29): a cabinet's door and drawer, predicted a little wrong, come back
right; what cannot move is reported; nothing moves at rest; each step can be turned off."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import trimesh

from assetio import (
    ArticulatedObject,
    Joint,
    JointType,
    Link,
    forward_kinematics,
    joint_axes,
    link_meshes,
)
from objectrec.refine import REFINEMENT_KEY, RefineConfig, refine, refine_steps

# The cabinet: 0.6 (x) x 0.5 (y) x 0.8 (z) m, five wall slabs, open at the front (-y).
WIDTH, DEPTH, HEIGHT = 0.6, 0.5, 0.8
WALL = 0.04
"""Walls this thick: a penetration is at most half a wall deep, and the sweep's
tolerance is 1 % of the longest side (8 mm), so thinner walls hide the depth; the
sweep's tie-break (furthest from the base's centre) still turns a part outwards."""
WALLS = [pytest.param(WALL, id="wall-4cm"), pytest.param(0.02, id="wall-2cm")]
"""The two wall thicknesses the sense tests run on."""
X, Y = WIDTH / 2, DEPTH / 2
INNER_X = X - WALL
DOOR_THICKNESS = 0.02
HINGE = np.array([-INNER_X, -Y, 0.4])
"""The inset door's true hinge: its left edge's front corner (so that it opens
without hitting the side wall), at mid-height."""
UP = np.array([0.0, 0.0, 1.0])
OPEN_OUT = (0.0, math.pi / 2)
"""About -Z, positive angles swing the door's far (+x) edge out of the carcass (-y)."""


def _slab(lo, hi) -> trimesh.Trimesh:
    lo, hi = np.asarray(lo, dtype=np.float64), np.asarray(hi, dtype=np.float64)
    return trimesh.creation.box(hi - lo, trimesh.transformations.translation_matrix((lo + hi) / 2))


def _carcass(wall: float = WALL) -> trimesh.Trimesh:
    return trimesh.util.concatenate(
        [
            _slab([-X, -Y, 0.0], [X, Y, wall]),  # bottom
            _slab([-X, -Y, HEIGHT - wall], [X, Y, HEIGHT]),  # top
            _slab([-X, -Y, wall], [-X + wall, Y, HEIGHT - wall]),  # left
            _slab([X - wall, -Y, wall], [X, Y, HEIGHT - wall]),  # right
            _slab([-X + wall, Y - wall, wall], [X - wall, Y, HEIGHT - wall]),  # back
        ]
    )


def _door(wall: float = WALL) -> trimesh.Trimesh:
    """Inset in the opening, its front face flush with the carcass's front."""
    inner = X - wall
    return _slab([-inner, -Y, wall], [inner, -Y + DOOR_THICKNESS, HEIGHT - wall])


def _drawer(box_depth: float | None, wall: float = WALL) -> trimesh.Trimesh:
    """A front panel and, unless ``box_depth`` is None, an open-topped box of 1 cm
    panels behind it."""
    inner = X - wall
    parts = [_slab([-inner, -Y, 0.3], [inner, -Y + 0.02, 0.5])]
    if box_depth is not None:
        y0, y1, x0, x1 = -Y + 0.02, -Y + 0.02 + box_depth, -inner + 0.01, inner - 0.01
        parts += [
            _slab([x0, y0, 0.30], [x1, y1, 0.31]),
            _slab([x0, y0, 0.31], [x0 + 0.01, y1, 0.45]),
            _slab([x1 - 0.01, y0, 0.31], [x1, y1, 0.45]),
            _slab([x0 + 0.01, y1 - 0.01, 0.31], [x1 - 0.01, y1, 0.45]),
        ]
    return trimesh.util.concatenate(parts)


def _tilted(axis, degrees: float) -> np.ndarray:
    """``axis`` turned ``degrees`` about +X."""
    rot = trimesh.transformations.rotation_matrix(math.radians(degrees), [1.0, 0.0, 0.0])
    return rot[:3, :3] @ np.asarray(axis, dtype=np.float64)


def _jointed(
    part: trimesh.Trimesh,
    kind: JointType,
    axis,
    pivot,
    limits,
    *,
    base: trimesh.Trimesh | None = None,
    yaw: float = 0.0,
    extra: tuple[tuple[Link, Joint], ...] = (),
) -> ArticulatedObject:
    """A base and ``part`` (given in the object frame) on joint ``"j"``, whose frame sits at
    ``pivot`` turned ``yaw`` radians about +Z; ``axis`` is in the object frame."""
    origin = trimesh.transformations.rotation_matrix(yaw, UP)
    origin[:3, 3] = pivot
    mesh = part.copy().apply_transform(np.linalg.inv(origin))
    links = [Link("body", base if base is not None else _carcass()), Link("part", mesh)]
    joints = [
        Joint("j", kind, "body", "part", origin=origin, axis=origin[:3, :3].T @ axis, limits=limits)
    ]
    for link, joint in extra:
        links.append(link)
        joints.append(joint)
    return ArticulatedObject("cabinet", links=tuple(links), joints=tuple(joints))


def _door_object(axis, pivot, limits=OPEN_OUT, **kwargs) -> ArticulatedObject:
    return _jointed(_door(), JointType.REVOLUTE, axis, pivot, limits, **kwargs)


def _degrees(a: np.ndarray, b: np.ndarray) -> float:
    cos = abs(float(a @ b)) / (np.linalg.norm(a) * np.linalg.norm(b))
    return math.degrees(math.acos(min(1.0, cos)))


def _distance_to_line(point: np.ndarray, through: np.ndarray, direction: np.ndarray) -> float:
    d = point - through
    return float(np.linalg.norm(d - (d @ direction) * direction))


def _report(obj: ArticulatedObject, joint: str = "j") -> dict:
    return obj.metadata[REFINEMENT_KEY][joint]


# --- 1. snap and pivot -----------------------------------------------------------------


@pytest.mark.parametrize(
    "pivot_y",
    [
        pytest.param(-Y, id="predicted-on-front-face"),
        pytest.param(-Y + DOOR_THICKNESS / 2, id="predicted-mid-thickness"),
        pytest.param(
            -Y + DOOR_THICKNESS,
            id="predicted-on-back-face",
            marks=pytest.mark.xfail(
                strict=True,
                reason="place_pivot's corner nearest the prediction wins: the sweep cannot "
                "tell the back corner (at 90 degrees the door's front edge is 2 cm inside "
                "the side wall, but in a strip under RefineConfig.share of its points) from "
                "the front one",
            ),
        ),
    ],
)
def test_door_off_vertical_and_inside_its_edge_comes_back_on_its_hinge(pivot_y):
    predicted_axis = _tilted(-UP, 5.0)
    predicted_pivot = np.array([-INNER_X + 0.03, pivot_y, 0.4])  # 3 cm inside the edge
    obj = _door_object(predicted_axis, predicted_pivot)
    refined = refine(obj)
    pivot, axis = joint_axes(refined)["j"]
    report = _report(refined)
    assert _degrees(axis, UP) < 0.5
    assert report["snap_degrees"] == pytest.approx(5.0, abs=0.01)
    assert _distance_to_line(pivot, HINGE, UP) < 0.005
    assert report["pivot_moved"] > 0.02
    assert report["verdict"] in ("ok", "cut")


# --- 2. direction ----------------------------------------------------------------------


def _far_edge_y(obj: ArticulatedObject, q: float) -> float:
    """y of the door's far (+x) vertical edge at ``q``: the door's most +x points at rest."""
    door = obj.link("part").mesh
    rest = link_meshes(obj)["part"].vertices
    far = np.asarray(door.vertices)[rest[:, 0] > INNER_X - 1e-6]
    pose = forward_kinematics(obj, {"j": q})["part"]
    return float((far @ pose[:3, :3].T + pose[:3, 3])[:, 1].mean())


@pytest.mark.parametrize("wall", WALLS)
def test_door_predicted_to_open_inwards_comes_back_opening_outwards(wall):
    inner = X - wall
    obj = _jointed(
        _door(wall),
        JointType.REVOLUTE,
        UP,  # positive angles swing the far edge into the carcass (+y)
        [-inner, -Y, 0.4],
        OPEN_OUT,
        base=_carcass(wall),
    )
    assert _far_edge_y(obj, OPEN_OUT[1]) > 0.0  # the prediction opens inwards
    refined = refine(obj)
    report = _report(refined)
    assert report["reversed"] is True
    lo, hi = refined.joint("j").limits
    assert lo == pytest.approx(0.0) and hi == pytest.approx(OPEN_OUT[1])
    assert _far_edge_y(refined, hi) < -Y - 0.4  # swung out of the carcass, to -y


def test_door_predicted_to_open_outwards_is_left_so():
    obj = _door_object(-UP, HINGE)
    refined = refine(obj)
    assert _report(refined)["reversed"] is False
    assert _report(refined)["verdict"] == "ok"
    assert _far_edge_y(refined, refined.joint("j").limits[1]) < -Y - 0.4


# --- 3. drawer travel ------------------------------------------------------------------


@pytest.mark.parametrize(
    ("box_depth", "travel"),
    [
        (0.3, 0.32),  # its own depth: front 2 cm + box 30 cm
        (None, 0.16),  # a front only: its box unseen, the predicted travel stays
    ],
    ids=["box-30cm", "front-only"],
)
def test_drawer_predicted_with_half_its_travel_gets_its_cavitys(box_depth, travel):
    predicted = _tilted([0.0, -1.0, 0.0], 3.0)
    predicted_travel = 0.16 if box_depth is None else travel / 2
    obj = _jointed(
        _drawer(box_depth), JointType.PRISMATIC, predicted, [0.0, -Y, 0.4], (0.0, predicted_travel)
    )
    refined = refine(obj)
    _, axis = joint_axes(refined)["j"]
    lo, hi = refined.joint("j").limits
    assert _degrees(axis, np.array([0.0, 1.0, 0.0])) < 0.5
    assert axis[1] < 0.0  # out of the front
    assert lo == pytest.approx(0.0)
    assert hi == pytest.approx(travel, rel=0.1)
    assert _report(refined)["verdict"] == "ok"


@pytest.mark.parametrize("wall", WALLS)
def test_drawer_predicted_to_slide_inwards_comes_back_sliding_out(wall):
    obj = _jointed(
        _drawer(0.3, wall),
        JointType.PRISMATIC,
        [0.0, 1.0, 0.0],
        [0.0, -Y, 0.4],
        (0.0, 0.16),
        base=_carcass(wall),
    )
    refined = refine(obj)
    _, axis = joint_axes(refined)["j"]
    assert axis[1] < 0.0
    assert _report(refined)["reversed"] is True


# --- 4. immobile -----------------------------------------------------------------------


def _boxed_in_door(axis) -> ArticulatedObject:
    """The door between two 10 cm slabs, face to face: it hits one whichever way it turns."""
    base = trimesh.util.concatenate(
        [
            _slab([-X, -Y - 0.1, 0.0], [X, -Y, HEIGHT]),
            _slab([-X, -Y + DOOR_THICKNESS, 0.0], [X, -Y + DOOR_THICKNESS + 0.1, HEIGHT]),
        ]
    )
    return _door_object(axis, [-INNER_X + 0.03, -Y + 0.01, 0.4], base=base)


def test_part_that_can_move_nowhere_is_reported_immobile_and_keeps_its_limits():
    obj = _boxed_in_door(_tilted(-UP, 5.0))
    refined = refine(obj)
    report = _report(refined)
    assert report["verdict"] == "immobile"
    assert report["reversed"] is False
    assert refined.joint("j").limits == obj.joint("j").limits
    assert report["limits"] == list(obj.joint("j").limits)


def test_part_that_can_move_nowhere_keeps_its_predicted_axis_and_pivot():
    obj = _boxed_in_door(_tilted(-UP, 5.0))
    refined = refine(obj)
    assert _report(refined)["verdict"] == "immobile"
    (p0, a0), (p1, a1) = joint_axes(obj)["j"], joint_axes(refined)["j"]
    assert np.allclose(a1, a0, atol=1e-9)
    assert np.allclose(p1, p0, atol=1e-9)


# --- 5. geometry at rest ---------------------------------------------------------------


def _door_with_handle(axis, pivot, limits=OPEN_OUT) -> ArticulatedObject:
    """The door's frame turned 70 degrees about +Z, a handle on it (a fixed joint) and the
    door's own collision piece: all must stay where they were at rest."""
    handle_at = np.array([INNER_X - 0.05, -Y - 0.02, 0.4])
    yaw = math.radians(70.0)
    door_frame = trimesh.transformations.rotation_matrix(yaw, UP)
    door_frame[:3, 3] = pivot
    to_door = np.linalg.inv(door_frame)
    handle_origin = to_door.copy()
    handle_origin[:3, 3] = to_door[:3, :3] @ handle_at + to_door[:3, 3]
    handle_frame = door_frame @ handle_origin
    handle = _slab(handle_at - np.array([0.01, 0.02, 0.1]), handle_at + np.array([0.01, 0.0, 0.1]))
    handle.apply_transform(np.linalg.inv(handle_frame))
    extra = (
        (
            Link("handle", handle),
            Joint("h", JointType.FIXED, "part", "handle", origin=handle_origin),
        ),
    )
    obj = _door_object(axis, pivot, limits, yaw=yaw, extra=extra)
    door = obj.link("part")
    collision = (door.mesh.convex_hull,)
    links = tuple(
        Link(link.name, link.mesh, collision=collision) if link.name == "part" else link
        for link in obj.links
    )
    return ArticulatedObject(obj.name, links=links, joints=obj.joints)


def test_refined_object_keeps_every_link_where_it_was_at_rest():
    obj = _door_with_handle(_tilted(-UP, 5.0), [-INNER_X + 0.03, -Y, 0.4])
    refined = refine(obj)
    assert _report(refined)["pivot_moved"] > 0.02
    before, after = link_meshes(obj), link_meshes(refined)
    assert sorted(before) == sorted(after) == ["body", "handle", "part"]
    for name, mesh in before.items():
        assert np.array_equal(mesh.faces, after[name].faces)
        assert np.allclose(mesh.vertices, after[name].vertices, rtol=0.0, atol=1e-9), name
    poses = {"before": forward_kinematics(obj), "after": forward_kinematics(refined)}
    hulls = {
        key: obj_.link("part").collision[0].copy().apply_transform(poses[key]["part"])
        for key, obj_ in (("before", obj), ("after", refined))
    }
    assert np.allclose(hulls["before"].vertices, hulls["after"].vertices, rtol=0.0, atol=1e-9)
    assert refined.joint("h").type is JointType.FIXED


def test_refined_door_with_a_turned_frame_still_lands_on_its_hinge():
    obj = _door_with_handle(_tilted(-UP, 5.0), [-INNER_X + 0.03, -Y, 0.4])
    pivot, axis = joint_axes(refine(obj))["j"]
    assert _degrees(axis, UP) < 0.5
    assert _distance_to_line(pivot, HINGE, UP) < 0.005


# --- 6. steps off ----------------------------------------------------------------------


def _predicted() -> ArticulatedObject:
    """Off on every count: 5 degrees off vertical, 3 cm inside its edge, opening inwards."""
    return _door_object(_tilted(UP, 5.0), [-INNER_X + 0.03, -Y, 0.4])


def test_every_step_off_leaves_the_joints_unchanged():
    obj = _predicted()
    refined = refine(obj, RefineConfig(snap=False, pivot=False, sweep=False))
    for joint in obj.joints:
        assert refined.joint(joint.name).isclose(joint, atol=1e-9)
    report = _report(refined)
    assert report["snap_degrees"] == 0.0 and report["pivot_moved"] == 0.0
    assert report["reversed"] is False


@pytest.mark.parametrize("step", ["snap", "pivot", "sweep"])
def test_each_step_off_leaves_its_own_part_of_the_joint(step):
    obj = _predicted()
    refined = refine(obj, RefineConfig(**{step: False}))
    p0, _ = joint_axes(obj)["j"]
    p1, a1 = joint_axes(refined)["j"]
    report = _report(refined)
    if step == "snap":
        assert report["snap_degrees"] == 0.0
        assert _degrees(a1, UP) == pytest.approx(5.0, abs=1e-6)
    elif step == "pivot":
        assert report["pivot_moved"] == 0.0
        assert np.allclose(p1, p0, atol=1e-12)
        assert _degrees(a1, UP) < 0.5  # the other steps still run
    else:
        assert report["reversed"] is False
        assert np.allclose(a1, UP, atol=1e-9)  # snapped, sense kept
        assert refined.joint("j").limits == obj.joint("j").limits
        assert _distance_to_line(p1, HINGE, UP) < 0.005


def test_refine_steps_parses_names_and_refuses_others():
    assert refine_steps("snap,sweep") == ("snap", "sweep")
    assert refine_steps(" sweep , snap ") == ("snap", "sweep")  # in refine's order
    assert refine_steps("snap,pivot,sweep") == ("snap", "pivot", "sweep")
    assert refine_steps("") == refine_steps("none") == ()
    with pytest.raises(ValueError, match="bogus"):
        refine_steps("bogus")
    with pytest.raises(ValueError, match="bogus"):
        refine_steps("snap,bogus")


# --- 7. the report ---------------------------------------------------------------------


def test_report_per_movable_joint_is_json():
    obj = _door_with_handle(_tilted(-UP, 5.0), [-INNER_X + 0.03, -Y, 0.4])
    refined = refine(obj)
    reports = refined.metadata[REFINEMENT_KEY]
    assert set(reports) == {"j"}  # the handle's fixed joint has none
    report = reports["j"]
    assert {"snap_degrees", "pivot_moved", "penetration", "verdict"} <= set(report)
    assert set(report["penetration"]) == {"25", "50", "100"}
    assert all(isinstance(v, float) and v >= 0.0 for v in report["penetration"].values())
    assert report["verdict"] in ("ok", "cut", "fails", "immobile")
    assert json.loads(json.dumps(refined.metadata[REFINEMENT_KEY])) == reports


def test_object_without_movable_joints_gets_an_empty_report():
    obj = ArticulatedObject("box", links=(Link("body", _carcass()),), metadata={"source": "x"})
    refined = refine(obj)
    assert dict(refined.metadata) == {"source": "x", REFINEMENT_KEY: {}}
    assert refined.links == obj.links


# --- 8. two-sided ranges and spinning parts ---------------------------------------------


def test_two_sided_door_range_is_cut_on_the_side_that_swings_into_the_carcass():
    """A door on the front of a closed cabinet (a solid block behind it): about -Z at its
    hinge, positive angles swing it out; the negative half of a two-sided range swings it
    into the block: that side is cut to rest, the other kept."""
    block = _slab([-X, -Y + DOOR_THICKNESS, 0.0], [X, Y, HEIGHT])
    obj = _door_object(-UP, HINGE, limits=(-1.0, OPEN_OUT[1]), base=block)
    refined = refine(obj)
    report = _report(refined)
    lo, hi = refined.joint("j").limits
    assert report["verdict"] == "cut"
    assert lo == pytest.approx(0.0, abs=1e-9)
    assert hi == pytest.approx(OPEN_OUT[1])
    assert report["limits"] == [lo, hi]
    assert max(report["penetration"].values()) <= 0.01


def test_two_sided_range_free_on_both_sides_is_kept():
    """A 1 cm thin lever standing on the carcass's top, turning about +Z through its
    middle: free both ways."""
    handle = _slab([-0.1, -0.005, HEIGHT], [0.1, 0.005, HEIGHT + 0.05])
    obj = _jointed(handle, JointType.REVOLUTE, UP, [0.0, 0.0, HEIGHT], (-0.6, 0.6))
    refined = refine(obj)
    assert _report(refined)["verdict"] == "ok"
    assert refined.joint("j").limits == pytest.approx((-0.6, 0.6))


def _wheeled(axis) -> ArticulatedObject:
    """A 10 cm wheel (its axle along +X) against the carcass's right side, on a
    continuous joint about ``axis`` through its centre."""
    centre = np.array([X + 0.03, 0.0, 0.15])
    wheel = trimesh.creation.cylinder(radius=0.1, height=0.04, sections=48)
    wheel.apply_transform(trimesh.transformations.rotation_matrix(math.pi / 2, [0.0, 1.0, 0.0]))
    wheel.apply_translation(centre)
    return _jointed(wheel, JointType.CONTINUOUS, axis, centre, None)


def test_wheel_predicted_to_spin_through_the_carcass_comes_back_on_its_axle():
    refined = refine(_wheeled(UP))  # about +Z the wheel's rim sweeps 10 cm into the side
    report = _report(refined)
    _, axis = joint_axes(refined)["j"]
    assert _degrees(axis, np.array([1.0, 0.0, 0.0])) < 0.5
    assert report["verdict"] == "ok"
    assert report["snap_degrees"] == pytest.approx(90.0, abs=0.5)
    assert set(report["penetration"]) == {"25", "50", "100"}


def test_wheel_on_its_axle_is_left_so():
    refined = refine(_wheeled(np.array([1.0, 0.0, 0.0])))
    _, axis = joint_axes(refined)["j"]
    assert _degrees(axis, np.array([1.0, 0.0, 0.0])) < 1e-6
    assert _report(refined)["verdict"] == "ok"
    assert max(_report(refined)["penetration"].values()) <= 0.01


def test_thick_part_swivelling_about_an_upright_axis_through_its_body_keeps_its_range():
    """A 4 cm thick block on the carcass's top, turning about +Z through its middle: its
    surface passes through its own place at rest, which is no penetration."""
    block = _slab([-0.1, -0.02, HEIGHT], [0.1, 0.02, HEIGHT + 0.05])
    obj = _jointed(block, JointType.REVOLUTE, UP, [0.0, 0.0, HEIGHT], (-0.6, 0.6))
    refined = refine(obj)
    assert _report(refined)["verdict"] == "ok"
    assert refined.joint("j").limits == pytest.approx((-0.6, 0.6))


def _lamp() -> ArticulatedObject:
    """A desk lamp: a foot, an arm on a swivel about +X at the foot, and a head on a swivel
    about +X at the arm's tip, the arm's last 10 cm inside the head: each turns through its
    own place at rest."""
    foot = _slab([-0.2, -0.2, 0.0], [0.2, 0.2, 0.05])
    arm = _slab([-0.04, -0.04, 0.05], [0.04, 0.04, 0.6])
    head = _slab([-0.08, -0.08, 0.5], [0.08, 0.08, 0.66])
    at_foot, at_tip = np.array([0.0, 0.0, 0.05]), np.array([0.0, 0.0, 0.58])
    x = np.array([1.0, 0.0, 0.0])
    links = (
        Link("foot", foot),
        Link("arm", arm.copy().apply_translation(-at_foot)),
        Link("head", head.copy().apply_translation(-at_tip)),
    )
    joints = (
        Joint("arm_j", JointType.REVOLUTE, "foot", "arm",
              origin=trimesh.transformations.translation_matrix(at_foot), axis=x,
              limits=(-0.5, 0.5)),
        Joint("head_j", JointType.REVOLUTE, "arm", "head",
              origin=trimesh.transformations.translation_matrix(at_tip - at_foot), axis=x,
              limits=(-0.5, 0.5)),
    )  # fmt: skip
    return ArticulatedObject("lamp", links=links, joints=joints)


def test_lamp_arm_and_head_swivelling_through_their_own_bodies_keep_their_ranges():
    obj = _lamp()
    refined = refine(obj)
    for name in ("arm_j", "head_j"):
        assert _report(refined, name)["verdict"] == "ok", name
        assert refined.joint(name).limits == pytest.approx((-0.5, 0.5)), name
