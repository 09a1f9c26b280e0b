"""MonoArtReconstructor: input checks, exact frames, face partition, and the shipped network."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import torch
import trimesh
from scipy.optimize import linear_sum_assignment

import objectrec
from assetio import JointType, link_meshes
from objectrec import ReconstructionError, Reconstructor
from objectrec.model import DEFAULT_CHECKPOINT, ModelConfig, build_model, is_tree, save_checkpoint
from objectrec.model.parts import split_components
from objectrec.model.predict import (
    MIRROR,
    MirrorConfig,
    Prediction,
    _View,
    match_views,
    merge_mirrored,
)
from objectrec.model.reconstructor import MonoArtReconstructor
from objectrec.model.settings import ReconstructorConfig
from objectrec.proposals import PROPOSALS_KEY
from objectrec.protocol import (
    CLEANING_KEY,
    CONFIDENCE_KEY,
    POINT_LABELS_KEY,
    PREDICTED_CATEGORY_KEY,
    REFINEMENT_KEY,
)
from objectrec.registry import UnknownOption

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
    assert isinstance(r, Reconstructor) and r.name == "monoart"
    assert objectrec.MonoArtReconstructor is MonoArtReconstructor


def test_structure_in_the_input_frame(random_net, cabinet):
    _, obs = cabinet
    mesh = _tilted(obs.mesh)
    obj = MonoArtReconstructor(random_net).reconstruct(mesh, category="StorageFurniture")
    _check_partition(obj, mesh)
    assert is_tree(_parents(obj))
    names = [link.name for link in obj.links]
    assert set(obj.metadata) == {
        CLEANING_KEY,
        CONFIDENCE_KEY,
        POINT_LABELS_KEY,
        PREDICTED_CATEGORY_KEY,
        PROPOSALS_KEY,
        REFINEMENT_KEY,
    }
    conf = obj.metadata["confidence"]
    assert set(conf) == set(names) and all(0.5 <= c <= 1 for c in conf.values())
    labels = obj.metadata["point_labels"]
    assert labels["points"].shape == (TINY.points, 3) and labels["labels"].max() < len(names)
    lo, hi = mesh.bounds  # the points lie on the re-observed view: within a cell of the input
    cell = float(np.ptp(mesh.vertices, axis=0).max()) / ReconstructorConfig().reobserve
    assert (labels["points"] >= lo - cell).all() and (labels["points"] <= hi + cell).all()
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


@pytest.mark.skipif(
    not (DEFAULT_CHECKPOINT / "model.safetensors").exists(), reason="no shipped checkpoint"
)
def test_a_call_from_another_thread_gives_the_same_joints():
    """A build reconstructs on several threads (scenekit.parallel). OpenMP keeps
    torch's thread count per thread: unset there, a thread's second object came
    out a float32 step off in its limits (the kitchen's fridge after its cabinet)."""
    import threading
    from pathlib import Path

    meshes = Path(__file__).parents[2] / "examples" / "kitchen" / "meshes"
    cabinet, fridge = (
        trimesh.load(meshes / f"{n}.ply", process=False) for n in ("cabinet", "fridge")
    )
    r = MonoArtReconstructor()
    before = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        here = [(j.axis.tolist(), j.limits) for j in r.reconstruct(fridge).joints]
        there = []

        def work():
            r.reconstruct(cabinet)
            there.extend((j.axis.tolist(), j.limits) for j in r.reconstruct(fridge).joints)

        thread = threading.Thread(target=work)
        thread.start()
        thread.join()
    finally:
        torch.set_num_threads(before)
    assert there == here


def test_a_network_trained_on_crease_samples_is_fed_them(cabinet, tmp_path):
    """It samples with the checkpoint's crease share (here on the input itself,
    not re-observed); the output is still a partition."""
    from dataclasses import replace

    from objectrec.sampling import sample_surface

    _, obs = cabinet
    torch.manual_seed(0)
    ck = save_checkpoint(tmp_path / "creased", build_model(replace(TINY, crease_share=0.5)))
    obj = MonoArtReconstructor(ck, confidence=0.0, reobserve=0).reconstruct(obs.mesh)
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
    with pytest.raises(UnknownOption, match="'monoart': unknown option 'thresh' \\(it takes: amp,"):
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


def test_the_mirror_ensemble_comes_with_the_checkpoint(random_net, tmp_path):
    """Not given: on if the checkpoint records it, else off; given: it wins;
    a recorded value that is not a boolean is a CheckpointError naming the file."""
    from objectrec.model import CheckpointError, load_checkpoint

    assert MonoArtReconstructor(random_net).config.mirror is False
    model = load_checkpoint(random_net)
    on = save_checkpoint(tmp_path / "on", model, {"reconstructor": {"mirror": True}})
    assert MonoArtReconstructor(on).config.mirror is True
    assert MonoArtReconstructor(on, mirror=False).config.mirror is False
    bad = save_checkpoint(tmp_path / "bad", model, {"reconstructor": {"mirror": "yes"}})
    with pytest.raises(CheckpointError, match=r"bad/config\.json: reconstructor\.mirror"):
        MonoArtReconstructor(bad)


def test_the_shipped_checkpoint_records_its_settings():
    from objectrec.model.settings import checkpoint_confidence, checkpoint_mirror

    assert 0 < checkpoint_confidence(DEFAULT_CHECKPOINT) <= 0.5
    assert checkpoint_mirror(DEFAULT_CHECKPOINT) is True


@pytest.mark.parametrize(
    "mesh, message",
    [
        (trimesh.Trimesh(), "the mesh: the mesh has no triangles"),
        (
            trimesh.Trimesh([[0, 0, 0], [1, 0, 0], [np.nan, 1, 0]], [[0, 1, 2]], process=False),
            "1 vertices have non-finite coordinates",
        ),
        (
            trimesh.Trimesh([[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 1, 3]], process=False),
            "a face refers to vertex 3, outside the mesh's 3 vertices",
        ),
        (trimesh.Trimesh([[0, 0, 0]] * 3, [[0, 1, 2]], process=False), "collapse to a point"),
        (
            trimesh.Trimesh([[0, 0, 0], [1, 0, 0], [2, 0, 0]], [[0, 1, 2]], process=False),
            "zero surface area",
        ),
        ("not a mesh", "expected a triangle mesh, got str"),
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
    obj = MonoArtReconstructor().reconstruct(obs.mesh)
    _check_partition(obj, obs.mesh)
    movable = [j for j in obj.joints if j.type is not JointType.FIXED]
    assert movable and movable[0].type is JointType.REVOLUTE
    gt = transform_object(true, obs.transform)
    m = evaluate_object(obj, gt, obs.points, obs.labels, EvalConfig(points=2000, n_states=2))
    assert m.miou >= 0.7, m
    assert m.type_acc == 1.0, m
    assert m.axis_err <= 0.2 and m.pivot_err <= 0.1, m


# --- the mirror ensemble -----------------------------------------------------------

ANGULAR = np.array([JointType(t).angular for t in JOINT_TYPES])


def _random_view(rng, Q=5, M=40, T=4, C=3, K=2):
    axis = rng.normal(size=(Q, 3))
    lo = -rng.uniform(0, 1, Q)
    return _View(
        masks=rng.normal(size=(Q, M)) * 4,
        confidence=rng.uniform(size=Q),
        type_logprob=np.log(rng.dirichlet(np.ones(T), Q)),
        axis=axis / np.linalg.norm(axis, axis=1, keepdims=True),
        pivot=rng.normal(size=(Q, 3)),
        limits=np.stack([lo, lo + rng.uniform(0.5, 2, Q)], axis=1),
        part_logprob=np.log(rng.dirichlet(np.ones(C), Q)),
        parent_logprob=np.log(rng.dirichlet(np.ones(Q + 1), Q)),
        centroids=rng.normal(size=(Q, 3)),
        category_logprob=np.log(rng.dirichlet(np.ones(K))),
    )


def _mirrored(a: _View, perm: np.ndarray, reverse: np.ndarray) -> _View:
    """What a mirror-equivariant network predicts for the mirror image: ``a``'s
    query i as query ``perm[i]``, axes mirrored (pseudo-vectors for angular
    types), and the queries in ``reverse`` with their axis and limits reversed."""
    Q = len(perm)
    angular = ANGULAR[a.type_logprob.argmax(-1)]
    axis = a.axis * MIRROR
    axis[angular] *= -1
    limits = a.limits.copy()
    axis[reverse] *= -1
    limits[reverse] = -limits[reverse][:, ::-1]

    def put(x):
        out = np.empty_like(x)
        out[perm] = x
        return out

    parent = np.empty_like(a.parent_logprob)
    parent[np.ix_(perm, np.concatenate([perm, [Q]]))] = a.parent_logprob
    return _View(
        masks=put(a.masks), confidence=put(a.confidence), type_logprob=put(a.type_logprob),
        axis=put(axis), pivot=put(a.pivot * MIRROR), limits=put(limits),
        part_logprob=put(a.part_logprob), parent_logprob=parent,
        centroids=put(a.centroids * MIRROR), category_logprob=a.category_logprob,
    )  # fmt: skip


def test_the_mirror_ensemble_maps_the_mirror_image_back():
    """The mirror image's prediction, in another query order and with some axes
    reversed, matched and mapped back, averages with the original to itself."""
    rng = np.random.default_rng(3)
    a = _random_view(rng)
    perm = rng.permutation(5)
    b = _mirrored(a, perm, reverse=np.array([True, False, True, False, False]))
    np.testing.assert_array_equal(match_views(a, b)[0], perm)
    merged = merge_mirrored(a, b, ANGULAR)
    for field in dataclasses.fields(_View):
        np.testing.assert_allclose(
            getattr(merged, field.name), getattr(a, field.name), atol=1e-12, err_msg=field.name
        )


def _turned(v: np.ndarray, angle: float) -> np.ndarray:
    """``v`` (unit) turned by ``angle`` towards a direction perpendicular to it."""
    perp = np.cross(v, [0.3, 0.5, 0.8])
    perp /= np.linalg.norm(perp)
    return np.cos(angle) * v + np.sin(angle) * perp


def test_the_mirror_ensemble_averages_where_the_views_agree():
    """Where the two views differ a little, the merge is their mean (a prismatic
    axis mirrored as a vector, a revolute one as a pseudo-vector, the pivot
    mirrored); where they differ a lot, the unmirrored view is kept."""
    rng = np.random.default_rng(4)
    a = _random_view(rng, Q=2)
    a = dataclasses.replace(
        a, type_logprob=np.log(np.array([[0.1, 0.1, 0.7, 0.1], [0.1, 0.7, 0.1, 0.1]]))
    )
    b = _mirrored(a, np.array([0, 1]), reverse=np.zeros(2, bool))
    axis = np.stack([_turned(b.axis[0], 0.1), _turned(b.axis[1], 0.5)])
    pivot = b.pivot + np.array([[0.04, 0.0, 0.0], [0.2, 0.0, 0.0]])
    b = dataclasses.replace(b, axis=axis, pivot=pivot)
    merged = merge_mirrored(a, b, ANGULAR)
    back = axis[0] * MIRROR  # prismatic: a vector
    np.testing.assert_allclose(
        merged.axis[0], (a.axis[0] + back) / np.linalg.norm(a.axis[0] + back), atol=1e-12
    )
    np.testing.assert_allclose(merged.pivot[0], a.pivot[0] - [0.02, 0, 0], atol=1e-12)
    np.testing.assert_allclose(merged.axis[1], a.axis[1], atol=1e-12)
    np.testing.assert_allclose(merged.pivot[1], a.pivot[1], atol=1e-12)
    far = dataclasses.replace(b, masks=-b.masks)  # no mask in common: a is kept whole
    np.testing.assert_allclose(merge_mirrored(a, far, ANGULAR).masks, a.masks)
    np.testing.assert_allclose(merge_mirrored(a, far, ANGULAR).confidence, a.confidence)


def test_the_mirror_ensemble_does_not_depend_on_the_side(random_net, cabinet):
    """With ``mirror``, the prediction for the mirror image is the mirror of the
    prediction (queries in another order): the same masks, types and
    confidences, mirrored pivots and axes (up to sign)."""
    from objectrec.model import load_checkpoint
    from objectrec.model.predict import predict
    from objectrec.model.surface import sample_surface

    _, obs = cabinet
    model = load_checkpoint(random_net)
    points, normals, _ = sample_surface(obs.mesh, 512, seed=0)
    points = points - obs.mesh.bounds.mean(0)
    every = MirrorConfig(dice=0.0, axis=np.pi, pivot=np.inf, limits=0.0)  # every pair averaged
    one = predict(model, points, normals, mirror=every)
    two = predict(model, points * MIRROR, normals * MIRROR, mirror=every)
    plain = predict(model, points, normals)
    assert not np.allclose(one.masks, plain.masks, atol=1e-3)
    order = linear_sum_assignment(-(one.masks @ two.masks.T))[1]
    np.testing.assert_allclose(two.masks[order], one.masks, atol=1e-4)
    np.testing.assert_allclose(two.confidence[order], one.confidence, atol=1e-5)
    np.testing.assert_array_equal(two.joint_type[order], one.joint_type)
    np.testing.assert_allclose(two.pivot[order] * MIRROR, one.pivot, atol=1e-4)
    cos = np.abs((two.axis[order] * MIRROR * one.axis).sum(-1))
    np.testing.assert_allclose(cos, 1.0, atol=1e-4)
