"""The fused observation: one outer surface, labelled from the parts."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh
from scipy.spatial import cKDTree

from assetio import JointType, examples, link_meshes
from objectrec.data.observation import ObservationConfig, canonicalize, observe
from objectrec.data.targets import JOINT_TYPES, part_targets

RES = 64
H = 1.0 / RES


@pytest.fixture(scope="module")
def cabinet():
    return examples.cabinet()


@pytest.fixture(scope="module")
def cabinet_obs(cabinet):
    return observe(cabinet, ObservationConfig(resolution=RES, points=3000), seed=3)


def _rest_in_obs_frame(obj, obs) -> dict[str, trimesh.Trimesh]:
    return {k: m.apply_transform(obs.transform) for k, m in link_meshes(obj).items()}


def _dense(mesh: trimesh.Trimesh, n: int, seed: int = 0) -> np.ndarray:
    return trimesh.sample.sample_surface(mesh, n, seed=seed)[0]


@pytest.mark.parametrize("make", [examples.cabinet, examples.laptop, examples.door_with_handle])
def test_fused_mesh_is_one_closed_surface(make):
    obs = observe(make(), ObservationConfig(resolution=RES, points=500))
    assert obs.mesh.is_watertight
    assert obs.mesh.is_winding_consistent
    assert obs.mesh.body_count == 1
    assert obs.mesh.volume > 0  # outward normals


def test_fused_mesh_is_canonical(cabinet_obs):
    lo, hi = cabinet_obs.mesh.bounds
    assert np.allclose((lo + hi) / 2, 0.0, atol=1e-9)
    assert np.isclose((hi - lo).max(), 1.0)


def test_fused_mesh_drops_the_interior_and_keeps_the_outside(cabinet, cabinet_obs):
    rest = _rest_in_obs_frame(cabinet, cabinet_obs)
    union = trimesh.util.concatenate(list(rest.values()))
    fused_tree = cKDTree(_dense(cabinet_obs.mesh, 200_000))
    union_pts = _dense(union, 20_000)
    # drawer boxes, shelves, the insides of the panels: far from the fused surface
    interior = fused_tree.query(union_pts)[0] > 2 * H
    assert interior.mean() > 0.2
    # while the fused surface lies on the parts (to within a cell: caps over the gaps)
    union_tree = cKDTree(_dense(union, 400_000))
    d = union_tree.query(_dense(cabinet_obs.mesh, 5000, seed=1))[0]
    assert np.median(d) < 0.3 * H and np.percentile(d, 95) < 0.5 * H and d.max() < 1.5 * H


def _agreement_with_the_nearest_part(obj, obs, n: int = 600) -> float:
    """Share of the first ``n`` points whose label is the link nearest them at rest."""
    rest = _rest_in_obs_frame(obj, obs)
    names = [link.name for link in obj.links]
    pts = obs.points[:n].astype(float)
    dist = np.stack([trimesh.proximity.closest_point(m, pts)[1] for m in rest.values()], axis=1)
    nearest = np.array([names.index(k) for k in rest])[dist.argmin(axis=1)]
    return float((nearest == obs.labels[:n]).mean())


def test_point_labels_are_the_nearest_part_at_rest(cabinet, cabinet_obs):
    names = [link.name for link in cabinet.links]
    assert _agreement_with_the_nearest_part(cabinet, cabinet_obs) >= 0.95
    assert set(np.unique(cabinet_obs.labels)) == set(range(len(names)))


def test_drawer_points_lie_on_the_drawer_front(cabinet, cabinet_obs):
    names = [link.name for link in cabinet.links]
    rest = _rest_in_obs_frame(cabinet, cabinet_obs)
    for drawer in ("drawer_0", "drawer_1"):
        y = cabinet_obs.points[cabinet_obs.labels == names.index(drawer), 1]
        assert len(y) > 20
        # the drawer front panel (2 cm of a 1 m cabinet, at the drawer's -Y end) and its
        # pull: none of the box behind it, hidden in the body, is seen
        front = rest[drawer].bounds[0, 1]
        assert y.max() < front + 0.02 + H


def test_normals_are_unit_and_face_outwards(cabinet, cabinet_obs):
    n = cabinet_obs.normals.astype(float)
    assert np.allclose(np.linalg.norm(n, axis=1), 1.0, atol=1e-3)
    # on the side panel (+X) the normals point to +X
    side = cabinet_obs.points[:, 0] > cabinet_obs.mesh.bounds[1, 0] - 0.3 * H
    assert side.sum() > 10
    assert (n[side, 0] > 0.9).mean() > 0.9


def test_face_labels_cover_every_face(cabinet, cabinet_obs):
    assert cabinet_obs.face_labels.shape == (len(cabinet_obs.mesh.faces),)
    assert cabinet_obs.face_labels.min() >= 0
    assert cabinet_obs.face_labels.max() < len(cabinet.links)


def test_same_seed_same_observation(cabinet):
    cfg = ObservationConfig(resolution=32, points=200)
    a, b = observe(cabinet, cfg, seed=5), observe(cabinet, cfg, seed=5)
    assert np.array_equal(a.points, b.points) and np.array_equal(a.labels, b.labels)


def test_rotation_about_z_moves_the_targets_with_the_points(cabinet):
    obs = observe(cabinet, ObservationConfig(resolution=48, points=2000, rotate=True), seed=11)
    T = obs.transform
    s = np.cbrt(np.linalg.det(T[:3, :3]))
    assert np.allclose(T[2, :3], [0, 0, s]) and not np.allclose(T[:3, :3] / s, np.eye(3))
    lo, hi = obs.mesh.bounds
    assert np.isclose((hi - lo).max(), 1.0)
    # the rest parts, mapped by the transform, are where the observed points are
    union = trimesh.util.concatenate(list(_rest_in_obs_frame(cabinet, obs).values()))
    d = cKDTree(_dense(union, 200_000)).query(obs.points)[0]
    assert np.percentile(d, 99) < 1.0 / 48
    # the drawer slides along its (rotated) axis, by limits scaled with the object
    t = part_targets(cabinet, T)
    k = t.names.index("drawer_0")
    assert JOINT_TYPES[t.joint_type[k]] == JointType.PRISMATIC.value
    assert np.allclose(t.axis[k], T[:3, :3] @ [0, -1, 0] / s, atol=1e-9)
    assert np.allclose(t.limits[k], np.array(cabinet.joint("drawer_0_slide").limits) * s)


def test_noise_perturbs_the_points(cabinet):
    cfg = ObservationConfig(resolution=32, points=2000)
    clean = observe(cabinet, cfg, seed=2)
    noisy = observe(cabinet, ObservationConfig(resolution=32, points=2000, noise=0.01), seed=2)
    assert np.isclose(np.std(noisy.points - clean.points), 0.01, rtol=0.1)


def test_crease_share_samples_small_parts_more_and_labels_them_alike():
    """A crease share draws more points on buttons and handles, labelled like the rest."""
    from objectrec.data import procedural

    microwave = procedural.generate("Microwave", seed=1, variant="button_panel")
    small = [
        k for k, link in enumerate(microwave.links) if link.label in ("button", "knob", "handle")
    ]
    assert small
    counts = []
    for share in (0.0, 0.5):
        obs = observe(microwave, ObservationConfig(points=3000, crease_share=share))
        assert obs.points.shape == (3000, 3)
        counts.append(int(np.isin(obs.labels, small).sum()))
    assert counts[1] > 2 * counts[0]
    assert _agreement_with_the_nearest_part(microwave, obs) >= 0.95
    with pytest.raises(ValueError, match="crease_share"):
        ObservationConfig(crease_share=1.0)


def test_decimation_reduces_faces_and_keeps_labels(cabinet):
    pytest.importorskip("fast_simplification")
    obs = observe(cabinet, ObservationConfig(resolution=48, points=500, decimate=3000))
    assert len(obs.mesh.faces) <= 3300
    assert obs.face_labels.shape == (len(obs.mesh.faces),)


def test_part_targets_of_the_laptop():
    laptop = examples.laptop()
    t = part_targets(laptop)
    assert t.parent.tolist() == [-1, 0]
    assert JOINT_TYPES[t.joint_type[1]] == "revolute"
    assert np.allclose(t.pivot[1], laptop.joint("lid_hinge").origin[:3, 3])
    assert np.isnan(t.limits[0]).all() and np.allclose(t.limits[1], (0.0, 2.1))
    assert t.labels == ("base", "lid")


def test_canonicalize_maps_every_configuration():
    door = examples.door_with_handle()
    canon, T = canonicalize(door)
    lo, hi = trimesh.util.concatenate(list(link_meshes(canon).values())).bounds
    assert np.allclose((lo + hi) / 2, 0.0) and np.isclose((hi - lo).max(), 1.0)
    q = {"leaf_hinge": 1.0, "handle_turn": 0.5}
    for name, mesh in link_meshes(canon, q).items():
        expected = link_meshes(door, q)[name].apply_transform(T)
        assert np.allclose(mesh.vertices, expected.vertices, atol=1e-9)


@pytest.mark.parametrize(
    ("category", "variant"),
    [("StorageFurniture", "wardrobe"), ("Safe", "dial"), ("Door", "lever"), ("Laptop", "open")],
)
def test_procedural_objects_fuse_to_one_surface_labelled_by_the_nearest_part(category, variant):
    procedural = pytest.importorskip("objectrec.data.procedural")
    obj = procedural.generate(category, 1, variant)
    obs = observe(obj, ObservationConfig(resolution=64, points=800), seed=1)
    assert obs.mesh.is_watertight and obs.mesh.body_count == 1, category
    rest = _rest_in_obs_frame(obj, obs)
    names = [link.name for link in obj.links]
    pts = obs.points.astype(float)
    dist = np.stack([trimesh.proximity.closest_point(m, pts)[1] for m in rest.values()], axis=1)
    nearest = np.array([names.index(k) for k in rest])[dist.argmin(axis=1)]
    assert (nearest == obs.labels).mean() >= 0.95
    # every door, lid and screen shows its front, so it gets points
    fronts = {k for k, link in enumerate(obj.links) if link.label in ("door", "screen")}
    assert fronts and fronts <= set(np.unique(obs.labels).tolist())


def test_a_dataset_that_records_the_ray_carve_still_reads():
    """Datasets made while ``carve`` was an option record ``"carve": "rays"``:
    they read as before; one made with the flood fill is refused by name."""
    from objectrec.data.errors import ShardError
    from objectrec.data.shards import DatasetSpec

    spec = DatasetSpec("train", ("Laptop",), 2, observation=ObservationConfig(points=512))
    old = spec.to_json()
    old["observation"]["carve"] = "rays"
    assert DatasetSpec.from_json(old) == spec
    old["observation"]["carve"] = "flood"
    with pytest.raises(ShardError, match=r"dataset.json: observation.carve: only 'rays'"):
        DatasetSpec.from_json(old)
