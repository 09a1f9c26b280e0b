"""The network's parts: voxel latent, tri-planes, shapes, the tree, checkpoints."""

from __future__ import annotations

import itertools
import json

import numpy as np
import pytest
import torch

from assetio import JointType
from objectrec.model import (
    DEFAULT_CHECKPOINT,
    PART_CLASSES,
    CheckpointError,
    ModelConfig,
    build_model,
    build_tree,
    is_tree,
    load_checkpoint,
    save_checkpoint,
)
from objectrec.model.geometry import sample_latent, voxelize
from objectrec.model.network import PROTOTYPES, load_prototypes
from objectrec.model.reasoner import LocalGeometry, fourier_features, project_triplanes, triquery

TINY = ModelConfig(
    grid=16, encoder_width=8, triplane=8, triplane_width=16, d2=32, queries=6,
    decoder_layers=2, ffn=64, heads=4, contrast_heads=2, local_k=0, position_bands=0,
)  # fmt: skip


def _points(B=2, M=256, seed=0):
    g = torch.Generator().manual_seed(seed)
    p = torch.rand(B, M, 3, generator=g) - 0.5
    n = torch.nn.functional.normalize(torch.randn(B, M, 3, generator=g), dim=-1)
    return p, n


def test_forward_shapes():
    torch.manual_seed(0)
    model = build_model(TINY).eval()
    p, n = _points()
    out = model(p, n)
    B, M, Q = 2, 256, TINY.queries
    assert out.masks.shape == (B, Q, M)
    assert out.confidence.shape == (B, Q)
    assert out.type_logits.shape == (B, Q, 4)
    assert out.axis.shape == out.pivot.shape == out.centroids.shape == (B, Q, 3)
    assert out.limits.shape == (B, Q, 2) and (out.limits[..., 1] >= 0).all()
    assert out.part_logits.shape == (B, Q, len(PART_CLASSES))
    assert len(out.aux_part_logits) == TINY.decoder_layers - 1
    assert out.parent_logits.shape == (B, Q, Q + 1)
    assert torch.isinf(out.parent_logits[:, torch.arange(Q), torch.arange(Q)]).all()
    assert out.category_logits.shape == (B, len(TINY.categories))
    assert out.point_features.shape == (B, M, TINY.d2)
    torch.testing.assert_close(out.axis.norm(dim=-1), torch.ones(B, Q))


def test_points_are_a_set():
    """Permuting the points permutes the masks and changes nothing else."""
    torch.manual_seed(0)
    model = build_model(TINY).eval()
    p, n = _points(B=1)
    perm = torch.randperm(p.shape[1])
    a, b = model(p, n), model(p[:, perm], n[:, perm])
    torch.testing.assert_close(a.masks[..., perm], b.masks, atol=1e-4, rtol=1e-4)
    torch.testing.assert_close(a.axis, b.axis, atol=1e-4, rtol=1e-4)


def test_local_branch_neighbours():
    p, _ = _points(B=2, M=100)
    d = torch.cdist(p, p) + torch.eye(100) * 10
    want = d.topk(5, largest=False).indices.sort(-1).values
    for chunk in (2048, 30):  # one block, and blocks of 30 (the last one short)
        idx = LocalGeometry.neighbours(p, 5, chunk=chunk)
        assert torch.equal(idx.sort(-1).values, want)


def test_local_branch_warm_starts_from_a_network_without_it():
    """The branch's output projection starts at zero: same outputs as without it."""
    from dataclasses import replace

    torch.manual_seed(0)
    plain = build_model(TINY).eval()
    local = build_model(replace(TINY, local_k=8)).eval()
    result = local.load_state_dict(plain.state_dict(), strict=False)
    assert result.missing_keys and all(k.startswith("reasoner.local.") for k in result.missing_keys)
    p, n = _points(B=1)
    torch.testing.assert_close(plain(p, n).masks, local(p, n).masks)
    with torch.no_grad():
        local.reasoner.local.out.weight.normal_()
    assert not torch.allclose(plain(p, n).masks, local(p, n).masks)
    # still a function of the point set
    perm = torch.randperm(p.shape[1])
    torch.testing.assert_close(
        local(p, n).masks[..., perm], local(p[:, perm], n[:, perm]).masks, atol=1e-4, rtol=1e-4
    )


def test_fourier_features_separate_points_a_cell_apart():
    """Two points 1/100 apart (a quarter of a tri-plane cell) get clearly different
    codes at the finest octave, and the code is periodic at the coarsest."""
    p = torch.tensor([[[0.10, 0.0, 0.0], [0.11, 0.0, 0.0], [0.10 - 2.0, 0.0, 0.0]]])
    f = fourier_features(p, 8)
    assert f.shape == (1, 3, 48)
    assert (f[0, 0] - f[0, 1]).abs().max() > 0.5
    torch.testing.assert_close(f[0, 0], f[0, 2], atol=1e-4, rtol=0)
    assert torch.allclose(f[..., :24].square() + f[..., 24:].square(), torch.ones(1, 3, 24))


def test_position_term_warm_starts_from_a_network_without_it():
    """The Fourier term's projection starts at zero: same outputs as without it."""
    from dataclasses import replace

    torch.manual_seed(0)
    plain = build_model(TINY).eval()
    fourier = build_model(replace(TINY, position_bands=4)).eval()
    result = fourier.load_state_dict(plain.state_dict(), strict=False)
    assert sorted(result.missing_keys) == ["reasoner.fourier.bias", "reasoner.fourier.weight"]
    p, n = _points(B=1)
    torch.testing.assert_close(plain(p, n).masks, fourier(p, n).masks)
    with torch.no_grad():
        fourier.reasoner.fourier.weight.normal_()
    assert not torch.allclose(plain(p, n).masks, fourier(p, n).masks)
    with pytest.raises(ValueError, match="position_bands"):
        replace(TINY, position_bands=-1)


def test_a_checkpoint_loads_only_into_the_network_it_fits(tmp_path):
    """Loading for inference is strict: a deeper decoder or a finer tri-plane
    than the checkpoint's is refused (a warm start is objectrec.train.warmstart)."""
    from dataclasses import replace

    from objectrec.model.checkpoint import load_weights

    torch.manual_seed(0)
    model = build_model(TINY)
    save_checkpoint(tmp_path, model)
    load_weights(build_model(TINY), tmp_path)
    for other in (replace(TINY, decoder_layers=4), replace(TINY, triplane=12)):
        with pytest.raises(CheckpointError, match=r"model\.safetensors: does not fit the config"):
            load_weights(build_model(other), tmp_path)


def test_joint_motion_is_the_heads_output_in_float32():
    """What the reconstructor reads: the type head's log-probabilities and the
    query's axis, pivot and limits."""
    torch.manual_seed(0)
    out = build_model(TINY).eval()(*_points(B=1))
    logp, axis, pivot, limits = out.joint_motion()
    torch.testing.assert_close(logp, out.type_logits.log_softmax(-1))
    assert torch.equal(axis, out.axis) and torch.equal(pivot, out.pivot)
    assert torch.equal(limits, out.limits) and logp.dtype == torch.float32


def test_latent_plugs_in():
    """A voxel latent from elsewhere (TRELLIS) replaces the encoder's."""
    torch.manual_seed(0)
    model = build_model(TINY).eval()
    p, n = _points(B=1)
    zero = torch.zeros(1, TINY.d1, 8, 8, 8)
    f_geo, _ = model.features(p, n, latent=zero)
    assert torch.count_nonzero(f_geo) == 0
    assert model(p, n, latent=zero).masks.shape == (1, TINY.queries, p.shape[1])


def test_voxelize_puts_a_point_in_its_voxel():
    p = torch.tensor([[[0.0, 0.0, 0.0]]])
    grid = voxelize(p, torch.tensor([[[0.0, 0.0, 1.0]]]), grid=5, extent=1.0)
    assert grid.shape == (1, 4, 5, 5, 5)
    occ = grid[0, 0]
    assert occ[2, 2, 2] > 0 and occ.sum() == occ[2, 2, 2]
    torch.testing.assert_close(grid[0, 1:, 2, 2, 2] / occ[2, 2, 2], torch.tensor([0.0, 0.0, 1.0]))


def test_sample_latent_is_trilinear():
    """Interpolating a grid of a linear function gives the function exactly."""
    N, e = 6, 0.5
    c = torch.linspace(-e, e, N)
    z, y, x = torch.meshgrid(c, c, c, indexing="ij")
    latent = torch.stack([x, 2 * y - z])[None]
    p = (torch.rand(1, 100, 3) - 0.5) * 0.9
    f = sample_latent(latent, p, e)
    torch.testing.assert_close(f[0, :, 0], p[0, :, 0], atol=1e-5, rtol=0)
    torch.testing.assert_close(f[0, :, 1], 2 * p[0, :, 1] - p[0, :, 2], atol=1e-5, rtol=0)


def test_triplanes_of_a_constant_are_constant():
    p, _ = _points(B=1, M=2000)
    feats = torch.full((1, 2000, 3), 0.7)
    planes = project_triplanes(p, feats, res=8, extent=0.55)
    assert planes.shape == (1, 3, 4, 8, 8)
    sampled = triquery(planes[:, :, :3], p, 0.55)
    torch.testing.assert_close(sampled, torch.full((1, 2000, 9), 0.7), atol=1e-5, rtol=0)


def test_prototypes_cover_the_classes():
    emb = load_prototypes(PART_CLASSES)
    assert emb.shape == (len(PART_CLASSES), 384)
    torch.testing.assert_close(emb.norm(dim=-1), torch.ones(len(PART_CLASSES)), atol=1e-4, rtol=0)
    with np.load(PROTOTYPES, allow_pickle=False) as z:
        assert tuple(str(x) for x in z["names"]) == PART_CLASSES
    with pytest.raises(ValueError, match="no prototype for part classes \\['gizmo'\\]"):
        load_prototypes(("door", "gizmo"))


# --- the kinematic tree -----------------------------------------------------------


def _total(scores, parent):
    n = len(parent)
    return sum(scores[i, n if parent[i] < 0 else parent[i]] for i in range(n))


def _brute_force(scores):
    n = scores.shape[0]
    trees = (np.array(p) for p in itertools.product(range(-1, n), repeat=n))
    return max(_total(scores, p) for p in trees if all(p[i] != i for i in range(n)) and is_tree(p))


@pytest.mark.parametrize("seed", range(30))
def test_tree_is_the_best_single_root_tree(seed):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(1, 6))
    scores = np.log(rng.random((n, n + 1)))
    parent = build_tree(scores)
    assert is_tree(parent)
    assert _total(scores, parent) == pytest.approx(_brute_force(scores))


def test_tree_never_has_two_roots():
    """Every part prefers the world: still exactly one root."""
    scores = np.full((5, 6), -10.0)
    scores[:, 5] = 0.0
    parent = build_tree(scores)
    assert is_tree(parent) and (parent == -1).sum() == 1


def test_tree_never_has_a_cycle():
    """Parts 0 and 1 prefer each other and 2, 3 form a 3-cycle with 0: broken."""
    scores = np.full((4, 5), -5.0)
    scores[0, 1] = scores[1, 0] = 0.0
    scores[2, 3] = scores[3, 2] = 0.0
    parent = build_tree(scores)
    assert is_tree(parent)


def test_tree_with_impossible_edges():
    scores = np.full((3, 4), -np.inf)
    scores[0, 3] = 0.0
    parent = build_tree(scores)
    assert is_tree(parent) and parent[0] == -1


@pytest.mark.parametrize(
    "parent, ok",
    [
        ([-1], True),
        ([-1, 0, 1], True),
        ([-1, -1], False),
        ([1, 0], False),
        ([-1, 2, 1], False),
        ([], False),
    ],
)
def test_is_tree(parent, ok):
    assert is_tree(np.array(parent, dtype=int)) is ok


# --- checkpoints --------------------------------------------------------------------


def test_checkpoint_round_trip(tmp_path):
    torch.manual_seed(0)
    model = build_model(TINY).eval()
    save_checkpoint(tmp_path / "ck", model, {"state": {"step": 3}})
    loaded = load_checkpoint(tmp_path / "ck")
    assert loaded.cfg == TINY
    p, n = _points(B=1)
    torch.testing.assert_close(model(p, n).masks, loaded(p, n).masks)


def test_checkpoint_errors(tmp_path):
    with pytest.raises(CheckpointError, match=r"config\.json: no such file"):
        load_checkpoint(tmp_path)
    (tmp_path / "config.json").write_text('{"model": {"grid": 16, "bogus": 1}}')
    with pytest.raises(CheckpointError, match="bad model config"):
        load_checkpoint(tmp_path)
    (tmp_path / "config.json").write_text('{"model": {"grid": 16}}')
    with pytest.raises(CheckpointError, match=r"model\.safetensors: no such file"):
        load_checkpoint(tmp_path)


def test_joint_types_are_one_order(tmp_path):
    """The shipped config.json records assetio.JointType's order; another order is refused."""
    shipped = json.loads((DEFAULT_CHECKPOINT / "config.json").read_text())["model"]
    assert shipped["joint_types"] == [t.value for t in JointType]
    assert ModelConfig().joint_types == tuple(t.value for t in JointType)
    (tmp_path / "config.json").write_text(
        '{"model": {"joint_types": ["fixed", "prismatic", "revolute", "continuous"]}}'
    )
    message = r"config\.json: bad model config \(ModelConfig\.joint_types: must be \['fixed', 'rev"
    with pytest.raises(CheckpointError, match=message):
        load_checkpoint(tmp_path)
