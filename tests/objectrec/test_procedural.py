"""objectrec.data.procedural: every category and variant builds a valid, normalised,
labelled object whose moving parts neither start inside nor open into the body."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
import trimesh

from assetio import JointType
from assetio.kinematics import articulate, forward_kinematics, link_meshes
from objectrec.data import procedural
from objectrec.data.procedural import composite

ALL = [(c, v) for c in procedural.CATEGORIES for v in procedural.variants(c)]

DEEP_M = 0.002
"""A sample point more than this far (real metres) inside another part is a collision;
the generators leave gaps of at least 3 mm, so touching surfaces stay below it."""

_PROBES = np.vstack([np.zeros(3), np.eye(3), -np.eye(3)])


class _Solid:
    """A link's mesh as closed pieces (in the link frame), to ask how deep points are."""

    def __init__(self, mesh: trimesh.Trimesh):
        self.pieces = []
        for piece in mesh.split(only_watertight=False):
            hull = piece.convex_hull
            convex = piece.is_volume and piece.volume > 0.98 * hull.volume
            offsets = np.einsum("fk,fk->f", hull.face_normals, hull.triangles[:, 0])
            self.pieces.append((piece.bounds, convex, hull.face_normals, offsets, piece))

    def deep_inside(self, points: np.ndarray, tol: float) -> bool:
        """Whether any point lies deeper than ``tol`` inside a piece."""
        for (lo, hi), convex, normals, offsets, piece in self.pieces:
            near = np.all((points > lo + tol) & (points < hi - tol), axis=1)
            if not near.any():
                continue
            p = points[near]
            if convex:  # a point inside every face plane, by more than tol
                if ((p @ normals.T - offsets).max(axis=1) < -tol).any():
                    return True
            else:  # concave (a rim, a tub): the point and six probes around it all inside
                probes = (p[:, None, :] + tol * _PROBES[None]).reshape(-1, 3)
                if piece.contains(probes).reshape(len(p), -1).all(axis=1).any():
                    return True
        return False


def _subtree(obj, link: str) -> set[str]:
    names, frontier = {link}, [link]
    while frontier:
        parent = frontier.pop()
        for j in obj.joints:
            if j.parent == parent:
                names.add(j.child)
                frontier.append(j.child)
    return names


def _ancestors(obj, link: str) -> list[str]:
    out = []
    joint = obj.parent_joint(link)
    while joint is not None:
        out.append(joint.parent)
        joint = obj.parent_joint(joint.parent)
    return out


def _collisions(obj, solids, joint, q, against) -> list[str]:
    """Links in ``against`` that the subtree moved by ``joint`` reaches into at ``q``."""
    moving = _subtree(obj, joint.child)
    config = {joint.name: q} if q else None
    meshes = link_meshes(obj, config)
    parts = [meshes[n] for n in moving if n in meshes]
    if not parts:
        return []
    points = trimesh.sample.sample_surface(trimesh.util.concatenate(parts), 200, seed=0)[0]
    poses = forward_kinematics(obj, config)
    tol = DEEP_M / obj.metadata["scale_m"]
    hits = []
    for name in against:
        if name in solids:
            T = np.linalg.inv(poses[name])
            if solids[name].deep_inside(points @ T[:3, :3].T + T[:3, 3], tol):
                hits.append(name)
    return hits


@pytest.fixture(scope="module")
def objects():
    return {(c, v): procedural.generate(c, 3, v) for c, v in ALL}


def test_registry_lists_enough_categories_and_variants():
    assert len(procedural.CATEGORIES) >= 20
    assert list(procedural.PART_LABELS) == sorted(set(procedural.PART_LABELS))
    for category in procedural.CATEGORIES:
        names = procedural.variants(category)
        assert len(names) >= 3, category
        held = procedural.HELD_OUT_VARIANTS[category]
        assert held and set(held) <= set(names)
        assert procedural.training_variants(category) == tuple(v for v in names if v not in held)


def test_unknown_category_and_variant_are_named():
    with pytest.raises(ValueError, match=r"unknown category 'Spaceship'.*StorageFurniture"):
        procedural.generate("Spaceship", 0)
    with pytest.raises(ValueError, match=r"Laptop: unknown variant 'tablet'.*closed"):
        procedural.generate("Laptop", 0, "tablet")


@pytest.mark.parametrize("category", procedural.CATEGORIES)
def test_same_seed_same_object_different_seeds_differ(category):
    a, b = procedural.generate(category, 11), procedural.generate(category, 11)
    assert a.isclose(b)
    assert a.metadata["variant"] == b.metadata["variant"]
    variant = a.metadata["variant"]
    assert procedural.generate(category, 11, variant).isclose(a)  # the picked variant
    assert not procedural.generate(category, 12, variant).isclose(a)


def _assert_canonical_labelled_and_valid(obj) -> None:
    lo, hi = articulate(obj).bounds
    assert max(hi - lo) == pytest.approx(1.0, abs=1e-6)
    np.testing.assert_allclose((lo + hi) / 2, 0.0, atol=1e-6)
    size = np.asarray(obj.metadata["size_m"])
    np.testing.assert_allclose(size / size.max(), hi - lo, atol=1e-6)
    assert 0.05 < size.max() < 3.0  # realistic metres
    assert all(link.label in procedural.PART_LABELS for link in obj.links)
    assert obj.is_articulated
    for joint in obj.movable_joints:
        if joint.type.limited:
            lower, upper = joint.limits
            assert lower <= 0.0 <= upper and upper > lower, joint.name
        else:
            assert joint.limits is None
    assert sum(len(link.mesh.faces) for link in obj.links if link.mesh is not None) < 20_000


def _assert_parts_clear_the_body(obj) -> None:
    """At rest nothing moving reaches into another part; opened, nothing into its ancestors."""
    solids = {lk.name: _Solid(lk.mesh) for lk in obj.links if lk.mesh is not None}
    for joint in obj.movable_joints:
        others = [lk.name for lk in obj.links if lk.name not in _subtree(obj, joint.child)]
        assert _collisions(obj, solids, joint, 0.0, others) == [], f"{joint.name} at rest"
        if joint.type.limited and joint.limits[1] > 0:
            upper, ancestors = joint.limits[1], _ancestors(obj, joint.child)
            hit = _collisions(obj, solids, joint, upper, ancestors)
            assert hit == [], f"{joint.name} at its upper limit"


@pytest.mark.parametrize(("category", "variant"), ALL)
def test_object_is_canonical_labelled_and_valid(objects, category, variant):
    obj = objects[category, variant]
    assert obj.category == category
    assert obj.metadata["variant"] == variant and obj.metadata["seed"] == 3
    _assert_canonical_labelled_and_valid(obj)


@pytest.mark.parametrize(("category", "variant"), ALL)
def test_moving_parts_clear_the_body_at_rest_and_when_open(objects, category, variant):
    _assert_parts_clear_the_body(objects[category, variant])


COMPOSITE = [(v, s) for v in composite.VARIANTS for s in range(4)]


@pytest.mark.parametrize(("variant", "seed"), COMPOSITE)
def test_composite_objects_are_valid_and_their_parts_clear_the_body(variant, seed):
    obj = composite.generate("Composite", seed, variant)
    assert obj.category == "Composite" and obj.metadata["variant"] == variant
    assert composite.generate("Composite", seed, variant).isclose(obj)
    _assert_canonical_labelled_and_valid(obj)
    _assert_parts_clear_the_body(obj)


def test_composite_fronts_are_tied_to_no_layout_and_to_no_category():
    """Over a hundred objects, leaves turn about both horizontal and vertical axes,
    sashes both turn and slide, drawers and controls appear; and the category is
    one the category head does not know, so training leaves it out of that loss."""
    from objectrec.model.vocab import CATEGORIES as HEAD_CATEGORIES

    seen = set()
    for seed in range(100):
        obj = composite.generate("Composite", seed)
        for joint in obj.movable_joints:
            label = obj.link(joint.child).label
            axis = np.abs(np.asarray(joint.axis))
            seen.add((label, joint.type, "vertical" if axis[2] > 0.9 else "horizontal"))
    for hinge in ("vertical", "horizontal"):
        assert ("door", JointType.REVOLUTE, hinge) in seen
        assert ("sash", JointType.REVOLUTE, hinge) in seen
    assert any(label == "sash" and jt == JointType.PRISMATIC for label, jt, _ in seen)
    assert ("drawer", JointType.PRISMATIC, "horizontal") in seen
    assert {label for label, _, _ in seen} >= {"knob", "button"}
    assert set(composite.CATEGORIES).isdisjoint(HEAD_CATEGORIES)
    with pytest.raises(ValueError, match=r"unknown category 'Oven'.*Composite"):
        composite.generate("Oven", 0)
    with pytest.raises(ValueError, match=r"Composite: unknown variant 'sofa'.*appliance"):
        composite.generate("Composite", 0, "sofa")


def test_hinged_doors_open_outwards():
    """A front door turned by its upper limit moves towards -Y (out of the body)."""
    obj = procedural.generate("StorageFurniture", 5, "door_cabinet")
    for joint in obj.movable_joints:
        if obj.link(joint.child).label != "door":
            continue
        rest = link_meshes(obj)[joint.child].centroid
        opened = link_meshes(obj, {joint.name: joint.limits[1]})[joint.child].centroid
        assert opened[1] < rest[1] - 0.05


def test_neighbouring_drawer_fronts_keep_a_reveal_in_the_documented_range():
    """Two stacked drawers of a chest are FRONT_GAP of the longest side apart
    (within FRONT_GAP_M), so the seam between them survives fusing when it is wide."""
    from objectrec.data.procedural.cabinetry import FRONT_GAP, FRONT_GAP_M

    lo, hi = FRONT_GAP_M

    gaps = []
    for seed in range(8):
        obj = procedural.generate("StorageFurniture", seed, "drawer_chest")
        meshes = link_meshes(obj)
        drawers = sorted(
            (link.name for link in obj.links if link.label == "drawer"),
            key=lambda name: meshes[name].bounds[1][2],
        )
        a, b = meshes[drawers[0]], meshes[drawers[1]]
        if a.bounds[0][0] > b.bounds[1][0] or b.bounds[0][0] > a.bounds[1][0]:
            continue  # side by side in two columns: not stacked
        gaps.append(b.bounds[0][2] - a.bounds[1][2])  # canonical: a fraction of the longest side
        metres = gaps[-1] * obj.metadata["scale_m"]
        clipped = np.isclose(metres, lo) or np.isclose(metres, hi)
        assert lo - 1e-9 <= metres <= hi + 1e-9, (seed, metres)
        # the canonical longest side includes handles and overhangs: a little longer
        assert clipped or 0.9 * FRONT_GAP[0] <= gaps[-1] <= FRONT_GAP[1], (seed, gaps[-1])
    assert len(gaps) >= 3, "too few chests with stacked drawers among the seeds"
    assert max(gaps) - min(gaps) > 0.005, gaps  # the reveal varies between objects


def test_some_categories_have_kinematic_depth_two():
    deep = {c for c, v in ALL if procedural.generate(c, 0, v).depth() >= 2}
    assert {"Door", "Safe", "Lamp", "Suitcase"} <= deep


@pytest.mark.parametrize("category", procedural.CATEGORIES)
def test_variants_that_move_differently_look_different(category):
    """Two variants whose joint types differ never build the same geometry from one
    seed: a network could not tell their motions apart (once true of Bottle's screw
    and push caps)."""

    def looks(obj):
        mesh = trimesh.util.concatenate([lk.mesh for lk in obj.links if lk.mesh is not None])
        return round(mesh.area, 6), tuple(np.round(mesh.bounds.ravel(), 5))

    def moves(obj):
        return sorted(j.type.value for j in obj.movable_joints)

    for seed in range(3):
        built = {v: procedural.generate(category, seed, v) for v in procedural.variants(category)}
        for a, b in itertools.combinations(built, 2):
            if moves(built[a]) != moves(built[b]):
                assert looks(built[a]) != looks(built[b]), (a, b, seed)


def test_training_splits_never_plan_a_held_out_variant_and_test_plans_every_variant():
    from objectrec.data.shards import DatasetSpec, plan

    counts = max(len(procedural.variants(c)) for c in procedural.CATEGORIES)
    n = len(procedural.CATEGORIES) * counts
    for split in ("train", "val"):
        for item in plan(DatasetSpec(split, procedural.CATEGORIES, 10 * n)):
            assert item.variant in procedural.training_variants(item.category), item
    test = {(it.category, it.variant) for it in plan(DatasetSpec("test", procedural.CATEGORIES, n))}
    assert test == set(ALL)


def test_helper_links_have_no_mesh_but_a_label():
    obj = procedural.generate("KitchenPot", 0, "pressure_cooker")
    helper = obj.link("lid_lift")
    assert helper.mesh is None and helper.label == "helper"
    assert obj.joint("lid_joint").type is JointType.CONTINUOUS


# --- the structures real objects have (issue #32) -----------------------------------

R, P, C = JointType.REVOLUTE, JointType.PRISMATIC, JointType.CONTINUOUS

REAL_STRUCTURES = {
    ("StorageFurniture", "face_frame"): {("door", R): 1, ("drawer", P): 1},
    ("StorageFurniture", "face_frame_bank"): {("door", R): 1, ("drawer", P): 4},
    ("Table", "desk"): {("drawer", P): 1},
    ("Table", "desk_pedestal"): {("drawer", P): 3},
    ("Oven", "front_panel"): {("door", R): 1, ("drawer", P): 1, ("knob", C): 2, ("button", P): 2},
    ("Oven", "backguard"): {("door", R): 1, ("drawer", P): 1, ("knob", C): 2},
    ("WashingMachine", "front_loader_panel"): {("door", R): 1, ("knob", C): 1, ("button", P): 3},
    ("WashingMachine", "top_loader_panel"): {("lid", R): 1, ("knob", C): 1, ("button", P): 3},
    ("Microwave", "keypad_strip"): {("door", R): 1, ("button", P): 6},
    ("Microwave", "dial_keypad"): {("door", R): 1, ("dial", C): 1, ("button", P): 4},
    ("Safe", "keypad_knob"): {("door", R): 1, ("button", P): 12, ("knob", C): 1},
    ("Safe", "keypad_wheel"): {("door", R): 1, ("button", P): 12, ("handle", C): 1},
    ("Bucket", "strap_bail"): {("handle", R): 1},
    ("Bucket", "folded_strap"): {("handle", R): 1},
    ("Suitcase", "top_handle"): {("lid", R): 1, ("handle", R): 1, ("handle", P): 1},
    ("Suitcase", "side_handle"): {("lid", R): 1, ("handle", R): 1, ("handle", P): 1},
    ("Toaster", "two_slot"): {("lever", P): 1, ("knob", C): 1, ("button", P): 1},
    ("Toaster", "four_slot"): {("lever", P): 2, ("knob", C): 2, ("button", P): 1},
    ("Toaster", "long_slot"): {("lever", P): 1, ("knob", C): 1, ("button", P): 1},
}
"""The structural variants added for real PartNet-Mobility structures, with the moving
parts (label, joint type) each must have at least as many of."""


def test_every_real_structure_has_a_held_out_partner_and_only_those_stay_out_of_training():
    for category in {c for c, _ in REAL_STRUCTURES}:
        added = {v for c, v in REAL_STRUCTURES if c == category}
        held = added & set(procedural.HELD_OUT_VARIANTS[category])
        assert held and added - held, category  # one trains, one is kept for the test
        assert added - held <= set(procedural.training_variants(category)), category


@pytest.mark.parametrize(("category", "variant"), sorted(REAL_STRUCTURES))
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_real_structures_have_their_moving_parts_and_are_valid(category, variant, seed):
    """Over three more seeds than the catalogue-wide test: the parts are there, every
    joint's rest lies in its limits, and nothing moving starts inside or opens into
    the body (beyond DEEP_M)."""
    obj = procedural.generate(category, seed, variant)
    assert all(lk.mesh is not None and len(lk.mesh.faces) for lk in obj.links)
    counts = {}
    for joint in obj.movable_joints:
        key = (obj.link(joint.child).label, joint.type)
        counts[key] = counts.get(key, 0) + 1
    for key, least in REAL_STRUCTURES[category, variant].items():
        assert counts.get(key, 0) >= least, (key, counts)
    _assert_canonical_labelled_and_valid(obj)
    _assert_parts_clear_the_body(obj)


def _body_surface(obj) -> np.ndarray:
    """(N, 3) points on the body's surface (canonical): boxes have vertices only at corners."""
    return trimesh.sample.sample_surface(obj.root.mesh, 40_000, seed=0)[0]


@pytest.mark.parametrize("seed", range(4))
def test_face_frame_fronts_are_inset_under_an_overhanging_top_over_a_toe_kick(seed):
    """The doors sit inside the frame (their back behind its front face by the frame's
    thickness, where an overlay door's back is in front of it), the worktop stands out
    in front of the frame, and the kick board is recessed behind it."""
    obj = procedural.generate("StorageFurniture", seed, "face_frame")
    scale = obj.metadata["scale_m"]
    p = _body_surface(obj)
    lo, hi = p.min(axis=0), p.max(axis=0)
    band = (p[:, 2] > lo[2] + 0.3 * (hi[2] - lo[2])) & (p[:, 2] < lo[2] + 0.7 * (hi[2] - lo[2]))
    frame = p[band, 1].min()
    top = p[p[:, 2] > hi[2] - 0.002, 1].min()
    assert top < frame - 0.01 / scale  # worktops overhang 15-40 mm
    doors = [lk.name for lk in obj.links if lk.label == "door"]
    assert doors
    for door in doors:
        back = link_meshes(obj)[door].bounds[1][1]
        assert back > frame + 0.015 / scale, door  # frames are 18-22 mm thick
    # the kick board, between the two sides that run down to the floor
    low = p[(p[:, 2] < lo[2] + 0.05 / scale) & (np.abs(p[:, 0]) < 0.1)]
    assert low[:, 1].min() > frame + 0.04 / scale  # recessed 50-80 mm behind the frame


def test_main_dimensions_spread_past_each_category_s_usual_range():
    """Widths are drawn from the usual range widened by PROPORTION_SPREAD at each end:
    a safe's (usually 0.35-0.6 m) reach past both ends, and never past the widened ones."""
    from objectrec.data.procedural.parts import PROPORTION_SPREAD as f

    widths = [procedural.generate("Safe", s, "dial").metadata["size_m"][0] for s in range(150)]
    assert min(widths) < 0.35 and max(widths) > 0.6
    assert 0.35 / f - 1e-9 <= min(widths) and max(widths) <= 0.6 * f + 1e-9


# --- the simulator ------------------------------------------------------------------

SIM_SPACING_M = 3.0
"""Metres between neighbouring objects in the one stage that holds every category."""


def _main_joint(obj):
    """The movable joint that moves the most mass: the door, lid or drawer of the object."""

    def moved_mass(joint) -> float:
        return sum(obj.link(n).mass_properties.mass for n in _subtree(obj, joint.child))

    return max(obj.movable_joints, key=lambda j: (j.type.limited, moved_mass(j)))


@pytest.mark.sim
def test_every_category_exports_to_usd_and_a_driven_joint_moves_in_newton(tmp_path):
    """One object per category, in metres, in one stage (one Newton model to compile):
    every body and joint loads, and 1 s of driving each object's main joint stays finite,
    keeps the bases still and brings the joint most of the way to its target."""
    pytest.importorskip("newton")
    from assetio import Pose, place, scale_object, write_usd
    from assetio.naming import safe_names
    from assetio.sim import drive_newton, load_newton

    placed, drives = [], {}
    for k, category in enumerate(procedural.CATEGORIES):
        obj = procedural.generate(category, 0)
        obj = scale_object(obj, obj.metadata["scale_m"])
        lo = articulate(obj).bounds[0]
        x, y = (k % 5 - 2) * SIM_SPACING_M, (k // 5 - 2) * SIM_SPACING_M
        placed.append(place(obj, Pose(translation=(x, y, 0.02 - lo[2])), id=f"o{k}_{category}"))
        joint = _main_joint(obj)
        if joint.type.limited:
            lower, upper = joint.limits
            target = 0.6 * (upper if abs(upper) >= abs(lower) else lower)
        else:
            target = 1.0
        name = safe_names([j.name for j in obj.joints], reserved={"root"})[joint.name]
        path = f"/World/Objects/o{k}_{category}/joints/{name}"
        drives[path] = (category, joint, target)
    usd = write_usd(placed, tmp_path / "categories.usda")

    stage = load_newton(usd)
    assert len(stage.bodies) == sum(len(p.object.links) for p in placed)
    assert set(drives) <= set(stage.joints)

    # the drives as written (assetio.physics: gains from each joint's effective inertia)
    result = drive_newton(
        usd, {path: target for path, (_, _, target) in drives.items()}, seconds=1.0
    )
    assert result.finite
    for p in placed:
        assert result.body_drift[f"/World/Objects/{p.id}/{p.object.root.name}"] < 1e-6, p.id
    for path, (category, joint, target) in drives.items():
        q = result.q[path]
        assert abs(q - target) < 0.2 * abs(target), (category, joint.name, q, target)
        if joint.type.limited:
            assert joint.limits[0] - 0.02 <= q <= joint.limits[1] + 0.02, (category, q)
