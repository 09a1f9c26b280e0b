"""Construction rules of the articulated-object model, one case per rule."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from assetio import (
    ArticulatedObject,
    Inertial,
    Joint,
    JointType,
    Link,
    ModelError,
    articulate,
    examples,
    forward_kinematics,
    joint_axes,
)
from assetio.transforms import make_transform


def _link(name: str, **kw) -> Link:
    return Link(name, trimesh.creation.box(extents=(0.1, 0.1, 0.1)), **kw)


def _hinge(name="hinge", parent="a", child="b", **kw) -> Joint:
    kw.setdefault("limits", (0.0, 1.0))
    return Joint(name, JointType.REVOLUTE, parent, child, **kw)


def test_duplicate_link_name():
    with pytest.raises(ModelError, match=r"object 'o': duplicate link name 'a'"):
        ArticulatedObject("o", (_link("a"), _link("a")))


def test_duplicate_joint_name():
    with pytest.raises(ModelError, match=r"object 'o': duplicate joint name 'j'"):
        ArticulatedObject(
            "o",
            (_link("a"), _link("b"), _link("c")),
            (_hinge("j", "a", "b"), _hinge("j", "a", "c")),
        )


def test_unknown_link_reference():
    with pytest.raises(ModelError, match=r"joint 'hinge'.child refers to unknown link 'ghost'"):
        ArticulatedObject("o", (_link("a"),), (_hinge(child="ghost"),))


def test_two_roots():
    with pytest.raises(ModelError, match=r"exactly one root link, found \['a', 'b'\]"):
        ArticulatedObject("o", (_link("a"), _link("b")))


def test_no_root_is_a_cycle():
    with pytest.raises(ModelError, match=r"has no root link \(every link is a child: a cycle\)"):
        ArticulatedObject(
            "o", (_link("a"), _link("b")), (_hinge("j1", "a", "b"), _hinge("j2", "b", "a"))
        )


def test_detached_cycle():
    with pytest.raises(ModelError, match=r"links \['b', 'c'\] form a cycle not connected"):
        ArticulatedObject(
            "o",
            (_link("a"), _link("b"), _link("c")),
            (_hinge("j1", "b", "c"), _hinge("j2", "c", "b")),
        )


def test_link_with_two_parents():
    with pytest.raises(ModelError, match=r"link 'c' is the child of two joints"):
        ArticulatedObject(
            "o",
            (_link("a"), _link("b"), _link("c")),
            (_hinge("j1", "a", "b"), _hinge("j2", "a", "c"), _hinge("j3", "b", "c")),
        )


def test_zero_axis():
    with pytest.raises(ModelError, match=r"joint 'hinge'.axis: must be non-zero"):
        _hinge(axis=(0.0, 0.0, 0.0))


def test_axis_is_normalised():
    assert np.allclose(_hinge(axis=(0.0, 3.0, 4.0)).axis, [0.0, 0.6, 0.8])


def test_lower_above_upper():
    with pytest.raises(ModelError, match=r"joint 'hinge'.limits: lower 1 > upper 0.5"):
        _hinge(limits=(1.0, 0.5))


def test_rest_state_outside_limits():
    with pytest.raises(ModelError, match=r"rest state q = 0 lies outside \[0.1, 1\]"):
        _hinge(limits=(0.1, 1.0))


def test_limited_joint_needs_limits():
    with pytest.raises(ModelError, match=r"a prismatic joint needs \(lower, upper\)"):
        Joint("slide", JointType.PRISMATIC, "a", "b")


def test_continuous_joint_has_no_limits():
    with pytest.raises(ModelError, match=r"a continuous joint has no limits"):
        Joint("spin", JointType.CONTINUOUS, "a", "b", limits=(0.0, 1.0))


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"axis": (np.nan, 0.0, 1.0)}, r"joint 'hinge'.axis: contains a non-finite number"),
        ({"limits": (0.0, np.inf)}, r"joint 'hinge'.limits: contains a non-finite number"),
        (
            {"origin": make_transform(translation=(np.nan, 0, 0))},
            r"joint 'hinge'.origin: contains a non-finite number",
        ),
    ],
)
def test_non_finite_numbers(kwargs, message):
    with pytest.raises(ModelError, match=message):
        _hinge(**kwargs)


def test_non_finite_mesh():
    mesh = trimesh.creation.box()
    mesh.vertices[0, 0] = np.nan
    with pytest.raises(ModelError, match=r"link 'a'.mesh: 1 vertices have non-finite coordinates"):
        Link("a", mesh)


def test_origin_must_be_rigid():
    with pytest.raises(ModelError, match=r"joint 'hinge'.origin: rotation part is not a proper"):
        _hinge(origin=np.diag([2.0, 1.0, 1.0, 1.0]))


def test_unknown_joint_type():
    with pytest.raises(ModelError, match=r"joint 'j'.type: unknown joint type 'ball'"):
        Joint("j", "ball", "a", "b")


def test_negative_mass():
    with pytest.raises(ModelError, match=r"inertial.mass: must be a finite number > 0"):
        Inertial(mass=-1.0)


def test_mass_of_a_watertight_box():
    box = trimesh.creation.box(extents=(1.0, 2.0, 0.5))
    link = Link("a", box, density=100.0, wall_thickness=None)  # solid
    props = link.mass_properties
    assert props.mass == pytest.approx(100.0)
    assert np.allclose(props.inertia, np.diag([100 / 12 * 4.25, 100 / 12 * 1.25, 100 / 12 * 5]))


def test_open_mesh_uses_its_convex_hull():
    box = trimesh.creation.box(extents=(1.0, 1.0, 1.0))
    open_box = trimesh.Trimesh(box.vertices, box.faces[2:])  # one side missing
    assert not open_box.is_watertight
    solid = Link("a", open_box, density=10.0, wall_thickness=None)
    assert solid.mass_properties.mass == pytest.approx(10.0)


def test_flat_mesh_gets_a_thin_slab_mass():
    panel = trimesh.Trimesh([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], [[0, 1, 2], [0, 2, 3]])
    assert Link("a", panel, density=1000.0).mass_properties.mass == pytest.approx(1.0)


@pytest.mark.parametrize(("side", "edge_x"), [("left", 0.35), ("right", -0.35)])
def test_doors_swing_outwards(side, edge_x):
    cab = examples.cabinet()
    hinge = cab.joint(f"door_{side}_hinge")
    rest = forward_kinematics(cab)
    opened = forward_kinematics(cab, {hinge.name: np.pi / 2})
    pivot, _ = joint_axes(cab)[hinge.name]
    assert np.allclose(pivot, hinge.pivot)
    # a point on the door's far edge swings out of the front (-Y) about the hinge
    far_edge = np.array([edge_x, 0.0, 0.0, 1.0])
    before = rest[f"door_{side}"] @ far_edge
    after = opened[f"door_{side}"] @ far_edge
    assert after[1] < before[1] - 0.3
    assert np.isclose(np.linalg.norm(after[:3] - pivot), np.linalg.norm(before[:3] - pivot))


def test_articulate_moves_only_the_moving_part():
    cab = examples.cabinet()
    rest = articulate(cab)
    pulled = articulate(cab, {"drawer_0_slide": 0.2})
    lo, hi = rest.metadata["link_faces"]["drawer_0"]
    moved = np.abs(pulled.triangles - rest.triangles).max(axis=(1, 2)) > 1e-9
    assert moved[lo:hi].all() and moved.sum() == hi - lo
    assert np.allclose((pulled.triangles - rest.triangles)[lo:hi, :, 1], -0.2)


def test_configuration_outside_limits_is_rejected():
    with pytest.raises(ModelError, match=r"joint 'drawer_0_slide': position 2 outside limits"):
        forward_kinematics(examples.cabinet(), {"drawer_0_slide": 2.0})


def test_depth_and_structure():
    assert examples.door_with_handle().depth() == 2
    cab = examples.cabinet()
    assert cab.depth() == 1 and cab.root.name == "body" and len(cab.movable_joints) == 4


def test_objects_pickle_for_worker_processes():
    import pickle

    obj = examples.cabinet()
    obj = ArticulatedObject(obj.name, obj.links, obj.joints, category="X", metadata={"a": 1})
    back = pickle.loads(pickle.dumps(obj))
    assert back.isclose(obj)
    assert dict(back.metadata) == {"a": 1} and back.category == "X"
    with pytest.raises(TypeError):
        back.metadata["b"] = 2  # still read-only


def test_subtree_is_a_link_and_everything_below_it():
    obj = ArticulatedObject(
        "o",
        links=(_link("a"), _link("b"), _link("c"), _link("d")),
        joints=(
            _hinge("ab", "a", "b"),
            _hinge("bc", "b", "c"),
            Joint("ad", JointType.FIXED, "a", "d"),
        ),
    )
    assert set(obj.subtree("b")) == {"b", "c"}
    assert set(obj.subtree("a")) == {"a", "b", "c", "d"}
    assert obj.subtree("c") == ("c",)
