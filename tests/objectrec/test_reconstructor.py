"""MonoArtReconstructor: input checks, exact frames, face partition, and the shipped network."""

from __future__ import annotations

import numpy as np
import pytest
import torch
import trimesh

from assetio import JointType, link_meshes
from objectrec import ReconstructionError, Reconstructor, ReconstructorProtocol
from objectrec.model import DEFAULT_CHECKPOINT, ModelConfig, build_model, is_tree, save_checkpoint
from objectrec.model.reconstructor import (
    MonoArtReconstructor,
    Prediction,
    ReconstructorConfig,
    split_components,
)

TINY = ModelConfig(
    grid=16, encoder_width=8, triplane=8, triplane_width=16, d2=32, queries=6,
    decoder_layers=1, ffn=64, points=1024,
)  # fmt: skip


@pytest.fixture(scope="module")
def random_net(tmp_path_factory):
    """A checkpoint of an untrained tiny network, confident about every query:
    the structure of the output must be right whatever the weights say."""
    torch.manual_seed(0)
    model = build_model(TINY)
    with torch.no_grad():
        model.regressor.confidence[-1].bias.fill_(5.0)
    return save_checkpoint(tmp_path_factory.mktemp("ck") / "tiny", model)


@pytest.fixture(scope="module")
def cabinet():
    from objectrec.data import procedural
    from objectrec.data.observation import ObservationConfig, observe

    obj = procedural.generate("StorageFurniture", seed=2_000_003)
    return obj, observe(obj, ObservationConfig(), seed=2_000_003)


def _tilted(mesh: trimesh.Trimesh) -> trimesh.Trimesh:
    """The mesh scaled by 2.5 and moved: a frame that is not the canonical one."""
    m = mesh.copy()
    m.apply_scale(2.5)
    m.apply_translation([3.0, -1.0, 0.7])
    return m


def _parents(obj) -> np.ndarray:
    """Parent link index of each link (-1 for the root), in ``obj.links`` order."""
    parent = {j.child: j.parent for j in obj.joints}
    names = [link.name for link in obj.links]
    return np.array([names.index(parent[n]) if n in parent else -1 for n in names])


def _check_partition(obj, mesh):
    """Link meshes at rest are the input's faces, each exactly once, at the same place."""
    placed = link_meshes(obj)
    tris = np.concatenate([m.triangles for m in placed.values()])
    assert len(tris) == len(mesh.faces)
    key = lambda t: np.round(np.sort(t.reshape(len(t), -1), axis=1), 9)  # noqa: E731
    got = np.unique(key(tris), axis=0)
    want = np.unique(key(np.asarray(mesh.triangles)), axis=0)
    assert len(got) == len(want)
    np.testing.assert_allclose(got, want, atol=1e-9)


def test_is_a_reconstructor(random_net):
    r = MonoArtReconstructor(random_net)
    assert isinstance(r, ReconstructorProtocol) and r.name == "monoart"
    assert Reconstructor is MonoArtReconstructor


def test_structure_in_the_input_frame(random_net, cabinet):
    _, obs = cabinet
    mesh = _tilted(obs.mesh)
    obj = MonoArtReconstructor(random_net).reconstruct(mesh, category="StorageFurniture")
    _check_partition(obj, mesh)
    assert is_tree(_parents(obj))
    names = [link.name for link in obj.links]
    conf = obj.metadata["confidence"]
    assert set(conf) == set(names) and all(0.5 <= c <= 1 for c in conf.values())
    labels = obj.metadata["point_labels"]
    assert labels["points"].shape == (TINY.points, 3) and labels["labels"].max() < len(names)
    lo, hi = mesh.bounds
    assert (labels["points"] >= lo - 1e-9).all() and (labels["points"] <= hi + 1e-9).all()
    for joint in obj.joints:
        if joint.type.limited:
            assert joint.limits[0] <= 0 <= joint.limits[1]
    assert obj.category == "StorageFurniture"


def test_deterministic(random_net, cabinet):
    _, obs = cabinet
    r = MonoArtReconstructor(random_net)
    a, b = r.reconstruct(obs.mesh), r.reconstruct(obs.mesh)
    assert [link.name for link in a.links] == [link.name for link in b.links]
    np.testing.assert_array_equal(
        a.metadata["point_labels"]["labels"], b.metadata["point_labels"]["labels"]
    )


def test_a_network_trained_on_crease_samples_is_fed_them(cabinet, tmp_path):
    """It samples with the checkpoint's crease share; the output is still a partition."""
    from dataclasses import replace

    from objectrec.sampling import sample_surface

    _, obs = cabinet
    torch.manual_seed(0)
    ck = save_checkpoint(tmp_path / "creased", build_model(replace(TINY, crease_share=0.5)))
    obj = MonoArtReconstructor(ck, confidence=0.0).reconstruct(obs.mesh)
    want, _ = sample_surface(obs.mesh, TINY.points, np.random.default_rng(0), 0.5)
    np.testing.assert_array_equal(obj.metadata["point_labels"]["points"], want)
    _check_partition(obj, obs.mesh)


def test_nothing_confident_gives_one_rigid_part(random_net, cabinet):
    _, obs = cabinet
    r = MonoArtReconstructor(random_net, ReconstructorConfig(confidence=1.01))
    obj = r.reconstruct(obs.mesh)
    assert len(obj.links) == 1 and not obj.joints
    assert len(obj.links[0].mesh.faces) == len(obs.mesh.faces)


def test_settings_override_the_config(random_net):
    r = MonoArtReconstructor(random_net, ReconstructorConfig(points=512), confidence=0.3)
    assert r.config.points == 512 and r.config.confidence == 0.3
    with pytest.raises(TypeError, match="unknown settings \\['thresh'\\]"):
        MonoArtReconstructor(random_net, thresh=0.3)


def test_the_threshold_comes_with_the_checkpoint(random_net, cabinet, tmp_path):
    """No threshold given: the checkpoint's recorded one, else the paper's 0.5;
    a threshold given wins; a bad recorded one is a CheckpointError naming the file."""
    from objectrec.model import CheckpointError, load_checkpoint

    assert MonoArtReconstructor(random_net).config.confidence == 0.5
    model = load_checkpoint(random_net)
    with torch.no_grad():
        model.regressor.confidence[-1].bias.fill_(-0.5)  # every query between 0.2 and 0.5
    recorded = save_checkpoint(tmp_path / "ck", model, {"reconstructor": {"confidence": 0.2}})
    r = MonoArtReconstructor(recorded)
    assert r.config.confidence == 0.2
    assert len(r.reconstruct(cabinet[1].mesh).links) > 1
    strict = MonoArtReconstructor(recorded, confidence=0.5)
    assert strict.config.confidence == 0.5
    assert len(strict.reconstruct(cabinet[1].mesh).links) == 1
    bad = save_checkpoint(tmp_path / "bad", model, {"reconstructor": {"confidence": "high"}})
    with pytest.raises(CheckpointError, match=r"bad/config\.json: reconstructor\.confidence"):
        MonoArtReconstructor(bad)


def test_the_shipped_checkpoint_records_its_threshold():
    from objectrec.model.reconstructor import checkpoint_confidence

    assert 0 < checkpoint_confidence(DEFAULT_CHECKPOINT) <= 0.5


@pytest.mark.parametrize(
    "mesh, message",
    [
        (trimesh.Trimesh(), "the mesh is empty"),
        (
            trimesh.Trimesh([[0, 0, 0], [1, 0, 0], [np.nan, 1, 0]], [[0, 1, 2]], process=False),
            "1 vertices with non-finite coordinates",
        ),
        (trimesh.Trimesh([[0, 0, 0]] * 3, [[0, 1, 2]], process=False), "collapse to a point"),
        (
            trimesh.Trimesh([[0, 0, 0], [1, 0, 0], [2, 0, 0]], [[0, 1, 2]], process=False),
            "zero surface area",
        ),
        ("not a mesh", "expected a trimesh.Trimesh, got str"),
    ],
)
def test_bad_meshes(random_net, mesh, message):
    with pytest.raises(ReconstructionError, match=message):
        MonoArtReconstructor(random_net).reconstruct(mesh)


# --- one part per piece -------------------------------------------------------------

JOINT_TYPES = ModelConfig().joint_types


def _grid(centre, n=6, pitch=0.01):
    """n x n points on a square in the plane y = centre[1]."""
    u = (np.arange(n) - (n - 1) / 2) * pitch
    a, b = np.meshgrid(u, u)
    return np.stack([a.ravel(), np.zeros(a.size), b.ravel()], 1) + centre


def _two_pieces(joint: str, second: int = 6, pitch: float = 0.01):
    """A base plate and two square pieces 0.3 apart, both labelled query 1
    (``joint``); the second piece has ``second`` x ``second`` points ``pitch`` apart."""
    base = _grid((0, 0.2, 0), n=20, pitch=0.05)
    far = _grid((0.15 + 2.5 * (pitch - 0.01), 0, 0), n=second, pitch=pitch)
    points = np.concatenate([base, _grid((-0.15, 0, 0)), far])
    labels = np.r_[np.zeros(len(base), int), np.ones(len(points) - len(base), int)]
    Q, M = 2, len(points)
    logits = np.zeros((Q, Q + 1))
    pred = Prediction(
        masks=np.zeros((Q, M)), confidence=np.array([0.9, 0.8]),
        joint_type=np.array([0, JOINT_TYPES.index(joint)]), fixed_logprob=np.zeros(Q),
        axis=np.array([[0, 0, 1.0], [0, -1.0, 0]]), pivot=np.array([[0, 0, 0], [-0.1, 0, 0.0]]),
        limits=np.array([[0, 0], [0, 0.01]]), part_class=np.array([0, 1]),
        parent_logits=logits, centroids=np.zeros((Q, 3)), category="Safe",
    )  # fmt: skip
    return pred, (np.array([0, 1]), np.array([-1, 0]), labels), points


@pytest.mark.parametrize("joint", ["prismatic", "continuous"])
def test_separate_pieces_of_a_part_become_parts(joint):
    """Two buttons (or knobs) under one query: two parts with its motion, each
    knob's pivot moved by its own offset, both hanging from the base."""
    pred, parts, points = _two_pieces(joint)
    new, (kept, parent, labels) = split_components(
        pred, parts, points, JOINT_TYPES, ReconstructorConfig()
    )
    assert list(kept) == [0, 1, 2] and list(parent) == [-1, 0, 0] and is_tree(parent)
    piece = np.abs(points[:, 1]) < 1e-9
    first, second = piece & (points[:, 0] < 0), piece & (points[:, 0] > 0)
    assert set(labels[first]) == {1} and set(labels[second]) == {2}
    np.testing.assert_array_equal(labels[~(first | second)], 0)
    assert new.joint_type[2] == pred.joint_type[1] and new.part_class[2] == 1
    np.testing.assert_array_equal(new.axis[2], pred.axis[1])
    np.testing.assert_array_equal(new.limits[2], pred.limits[1])
    np.testing.assert_allclose(new.pivot[2], pred.pivot[1] + [0.15, 0, 0], atol=1e-12)
    assert new.parent_logits.shape == (3, 4) and new.parent_logits[2, 1] == -np.inf


def test_a_hinged_part_a_speck_or_splitting_off_keep_one_part():
    """A revolute part is never split (its pieces share one hinge), nor is a
    piece under ``split`` of the largest one's points or longer than
    ``split_extent`` (the piece is 0.2 long here), nor anything with split 0."""
    cfg = ReconstructorConfig()
    for pred, parts, points, c in [
        (*_two_pieces("revolute"), cfg),
        (*_two_pieces("prismatic", second=2), cfg),
        (*_two_pieces("prismatic", pitch=0.04), cfg),
        (*_two_pieces("prismatic"), ReconstructorConfig(split=0)),
    ]:
        new, (kept, _, labels) = split_components(pred, parts, points, JOINT_TYPES, c)
        assert new is pred and list(kept) == [0, 1]
        np.testing.assert_array_equal(labels, parts[2])


def test_the_split_parts_are_links_of_the_object(random_net, cabinet):
    """With splitting on, the reconstruct is still a partition of the input's
    faces and a tree; with it off there are never more links."""
    _, obs = cabinet
    on = MonoArtReconstructor(random_net).reconstruct(obs.mesh)
    off = MonoArtReconstructor(random_net, split=0).reconstruct(obs.mesh)
    _check_partition(on, obs.mesh)
    assert len(off.links) <= len(on.links)
    assert is_tree(_parents(on))


# --- the shipped network -----------------------------------------------------------


@pytest.mark.skipif(
    not (DEFAULT_CHECKPOINT / "model.safetensors").exists(), reason="no shipped checkpoint"
)
def test_shipped_network_recovers_the_parts():
    """The default checkpoint finds the door of a fridge from the test split's
    seed range (never trained on): its mask, type and hinge."""
    from objectrec.data import procedural
    from objectrec.data.observation import ObservationConfig, observe, transform_object
    from objectrec.eval import EvalConfig, evaluate_object

    seed = 2_000_002
    true = procedural.generate("Refrigerator", seed)
    obs = observe(true, ObservationConfig(), seed=seed)
    obj = Reconstructor().reconstruct(obs.mesh)
    _check_partition(obj, obs.mesh)
    movable = [j for j in obj.joints if j.type is not JointType.FIXED]
    assert movable and movable[0].type is JointType.REVOLUTE
    gt = transform_object(true, obs.transform)
    m = evaluate_object(obj, gt, obs.points, obs.labels, EvalConfig(points=2000, n_states=2))
    assert m.miou >= 0.7, m
    assert m.type_acc == 1.0, m
    assert m.axis_err <= 0.2 and m.pivot_err <= 0.1, m
