"""Matching, targets, losses and a CPU smoke test of the four-stage training."""

from __future__ import annotations

import csv
import dataclasses
import itertools

import numpy as np
import pytest
import torch

from objectrec.model import ModelConfig
from objectrec.train import (
    HungarianMatcher,
    StageConfig,
    TrainConfig,
    learning_rate,
    mask_cost,
    rigid_parts,
    train,
)
from objectrec.train.cli import main
from objectrec.train.targets import PartTargets, flip_x

TINY = ModelConfig(
    grid=16, encoder_width=8, triplane=8, triplane_width=16, d2=32, queries=6,
    decoder_layers=1, ffn=64, local_k=0, position_bands=0,
)  # fmt: skip
TINY_ARGS = ["--queries", "4", "--d2", "32", "--triplane", "8", "--local-k", "0",
             "--position-bands", "0"]  # fmt: skip
"""The command-line options of a network as small as :data:`TINY` (with ``--decoder-layers``)."""

STAGE3 = (
    "triplet",
    "mask_focal",
    "mask_dice",
    "score",
    "part_class",
    "type",
    "axis",
    "origin",
    "limits",
)
ALL_GROUPS = ("encoder", "reasoner", "query_init", "decoder", "regressor")


@pytest.fixture(scope="module")
def shards(tmp_path_factory):
    from objectrec.data.observation import ObservationConfig
    from objectrec.data.shards import DatasetSpec, write_shards

    out = tmp_path_factory.mktemp("shards")
    spec = DatasetSpec(
        "train", ("StorageFurniture", "Laptop"), 2, shard_size=2,
        observation=ObservationConfig(resolution=32, points=512),
    )  # fmt: skip
    write_shards(spec, out)
    return out


# --- matcher --------------------------------------------------------------------


def _random_masks(P, M, g):
    labels = torch.randint(P, (M,), generator=g)
    labels[:P] = torch.arange(P)
    return labels[None, :] == torch.arange(P)[:, None]


def test_matcher_recovers_a_permutation():
    """Queries that are the true masks, shuffled, are matched back to them."""
    g = torch.Generator().manual_seed(0)
    masks = _random_masks(4, 200, g)
    perm = torch.tensor([2, 0, 3, 1])
    logits = torch.full((6, 200), -8.0)
    logits[perm] = torch.where(masks, 8.0, -8.0)
    ((q, p),) = HungarianMatcher()(logits[None], [masks])
    assert sorted(q.tolist()) == sorted(perm.tolist())
    assert all(perm[pp] == qq for qq, pp in zip(q.tolist(), p.tolist(), strict=True))


def test_matcher_batched_equals_per_sample():
    g = torch.Generator().manual_seed(1)
    logits = torch.randn(3, 7, 100, generator=g)
    masks = [_random_masks(P, 100, g) for P in (2, 5, 7)]
    batched = HungarianMatcher()(logits, masks)
    for b in range(3):
        ((q, p),) = HungarianMatcher()(logits[b : b + 1], masks[b : b + 1])
        assert q.tolist() == batched[b][0].tolist() and p.tolist() == batched[b][1].tolist()
        assert len(q) == len(masks[b]) and len(set(q.tolist())) == len(q)


def test_matcher_empty_targets():
    ((q, p),) = HungarianMatcher()(torch.randn(1, 5, 50), [torch.zeros(0, 50, dtype=torch.bool)])
    assert len(q) == len(p) == 0


def test_matcher_minimises_the_cost():
    """The assignment's total cost is the least over every assignment."""
    import itertools

    g = torch.Generator().manual_seed(2)
    logits, masks = torch.randn(4, 60, generator=g), _random_masks(3, 60, g)
    cost = mask_cost(logits, masks)
    ((q, p),) = HungarianMatcher()(logits[None], [masks])
    best = min(
        sum(cost[qq, pp] for pp, qq in enumerate(c)) for c in itertools.permutations(range(4), 3)
    )
    assert float(cost[q, p].sum()) == pytest.approx(float(best), rel=1e-6)


def test_matcher_confidence_breaks_ties_between_duplicates():
    """Two queries with the same mask: the paper's cost cannot tell them apart,
    the confidence reward gives the part to the confident one."""
    masks = torch.tensor([[1, 1, 0, 0]], dtype=torch.bool)
    logits = torch.where(masks, 5.0, -5.0).repeat(2, 1)[None]
    for confident in (0, 1):
        confidence = torch.full((1, 2), -3.0)
        confidence[0, confident] = 3.0
        ((q, _),) = HungarianMatcher(score=1.0)(logits, [masks], confidence)
        assert q.tolist() == [confident]
    # a much better mask still wins over a confident poor one
    logits[0, 1] = torch.where(masks[0], -5.0, 5.0)
    ((q, _),) = HungarianMatcher(score=1.0)(logits, [masks], torch.tensor([[-3.0, 3.0]]))
    assert q.tolist() == [0]


def test_mask_cost_prefers_the_right_mask():
    masks = torch.tensor([[1, 1, 0, 0], [0, 0, 1, 1]], dtype=torch.bool)
    logits = torch.where(masks, 5.0, -5.0)
    cost = mask_cost(logits, masks)
    assert cost[0, 0] < cost[0, 1] and cost[1, 1] < cost[1, 0]


# --- targets ----------------------------------------------------------------------


def _item(parent, jtype, labels):
    P = len(parent)
    return {
        "labels": torch.tensor(labels),
        "part_parent": torch.tensor(parent),
        "part_type": torch.tensor(jtype),
        "part_axis": torch.eye(3)[torch.arange(P) % 3],
        "part_pivot": torch.arange(P * 3, dtype=torch.float32).view(P, 3),
        "part_limits": torch.zeros(P, 2),
        "part_class": torch.arange(P),
    }


def test_rigid_parts_merge_fixed_links_and_drop_hidden_ones():
    # 0 body; 1 door (revolute) with 2 handle (fixed); 3 drawer box (prismatic, no
    # points) with 4 knob (revolute) on it
    item = _item([-1, 0, 1, 0, 3], [0, 1, 0, 2, 1], [0, 0, 1, 2, 2, 4])
    labels, parts = rigid_parts(item)
    assert labels.tolist() == [0, 0, 1, 1, 1, 2]
    assert parts.parent.tolist() == [-1, 0, 0]  # the knob hangs from the body now
    assert parts.joint_type.tolist() == [0, 1, 1]
    assert parts.part_class.tolist() == [0, 1, 4]
    assert parts.masks.sum(0).eq(1).all()


def _rotate(x, axis, pivot, angle):
    from scipy.spatial.transform import Rotation

    R = torch.tensor(Rotation.from_rotvec(axis.numpy() * angle).as_matrix(), dtype=torch.float32)
    return (x - pivot) @ R.T + pivot


def test_flip_twice_is_identity_and_keeps_motion():
    parts = PartTargets(
        torch.ones(2, 3, dtype=torch.bool), torch.tensor([-1, 0]), torch.tensor([0, 1]),
        torch.nn.functional.normalize(torch.tensor([[0.0, 0, 1], [0.3, 0.2, 0.9]]), dim=-1),
        torch.tensor([[0.0, 0, 0], [0.2, -0.1, 0.0]]),
        torch.zeros(2, 2),
        torch.zeros(2, dtype=torch.long),
    )  # fmt: skip
    p = torch.tensor([[0.4, 0.3, 0.1], [0.1, -0.2, 0.3], [0.0, 0.0, 0.2]])
    n = torch.nn.functional.normalize(p, dim=-1)
    p1, _, f1 = flip_x(*flip_x(p, n, parts))
    torch.testing.assert_close(p1, p)
    torch.testing.assert_close(f1.axis, parts.axis)

    pm, _, fm = flip_x(p, n, parts)
    mirror = torch.tensor([-1.0, 1, 1])
    moved_then_mirrored = _rotate(p, parts.axis[1], parts.pivot[1], 0.7) * mirror
    mirrored_then_moved = _rotate(pm, fm.axis[1], fm.pivot[1], 0.7)
    torch.testing.assert_close(moved_then_mirrored, mirrored_then_moved, atol=1e-5, rtol=0)


def test_learning_rate_warms_up_and_decays():
    stage = StageConfig("III", 100, ("mask_dice",), ("decoder",), lr=1e-3, warmup=10)
    rates = [learning_rate(stage, k, 1e-6) for k in range(100)]
    assert rates[0] == pytest.approx(1e-5)
    assert max(rates) == pytest.approx(1e-3, rel=1e-2)
    assert all(a >= b for a, b in itertools.pairwise(rates[10:]))
    assert rates[-1] < 1e-4


def test_stage_config_rejects_unknown_names():
    with pytest.raises(ValueError, match="unknown loss terms \\['bogus'\\]"):
        StageConfig("I", 1, ("bogus",), ("encoder",))
    with pytest.raises(ValueError, match="unknown module groups \\['head'\\]"):
        StageConfig("I", 1, ("triplet",), ("head",))


def test_limits_are_read_along_the_predicted_axis_sign():
    """A drawer predicted about -a must open over [-hi, -lo]: the same motion."""
    from types import SimpleNamespace

    from objectrec.train.criterion import SetCriterion

    criterion = SetCriterion(TrainConfig(), torch.zeros(()))
    parts = SimpleNamespace(
        joint_type=torch.tensor([2]), axis=torch.tensor([[0.0, 1.0, 0.0]]),
        pivot=torch.zeros(1, 3), limits=torch.tensor([[0.0, 0.3]]),
    )  # fmt: skip
    batch = SimpleNamespace(parts=(parts,))
    matches = [(torch.tensor([0]), torch.tensor([0]))]

    def loss(axis, lo, hi):
        out = SimpleNamespace(
            type_logits=torch.tensor([[[0.0, 0.0, 9.0, 0.0]]]), axis=torch.tensor([[axis]]),
            pivot=torch.zeros(1, 1, 3), limits=torch.tensor([[[(lo + hi) / 2, (hi - lo) / 2]]]),
        )  # fmt: skip
        return criterion.loss_motion(out, batch, matches)

    same = loss([0.0, 1.0, 0.0], 0.0, 0.3)
    flipped = loss([0.0, -1.0, 0.0], -0.3, 0.0)
    assert float(same["limits"]) < 1e-6 and float(flipped["limits"]) < 1e-6
    assert float(same["axis"]) < 1e-6 and float(flipped["axis"]) < 1e-6
    # the flipped axis with the unflipped limits slides into the body: penalised
    assert float(loss([0.0, -1.0, 0.0], 0.0, 0.3)["limits"]) > 0.25


# --- training ------------------------------------------------------------------------


def _losses(out):
    with (out / "log.csv").open() as f:
        return [float(r["loss"]) for r in csv.DictReader(f)]


def test_two_step_training_smoke(shards, tmp_path):
    """Two steps on one batch: the loss is finite and falls."""
    stages = (StageConfig("III", 2, STAGE3, ALL_GROUPS, lr=2e-3, warmup=0),)
    cfg = TrainConfig(
        data=(str(shards),), out=str(tmp_path / "run"), stages=stages, batch_size=2,
        points=512, flip=False, log_every=1, checkpoint_every=100, grad_clip=1.0,
    )  # fmt: skip
    torch.manual_seed(0)
    final = train(cfg, TINY)
    losses = _losses(tmp_path / "run")
    assert len(losses) == 2 and all(np.isfinite(losses))
    assert losses[1] < losses[0]
    assert (final / "config.json").exists() and (final / "model.safetensors").exists()


def test_the_network_records_how_its_training_points_were_sampled(shards, tmp_path):
    """The data's crease share goes into the checkpoint; datasets that disagree are refused."""
    from objectrec.data.observation import ObservationConfig
    from objectrec.data.shards import DatasetSpec, write_shards
    from objectrec.model import load_checkpoint

    creased = tmp_path / "creased"
    obs = ObservationConfig(resolution=32, points=512, crease_share=0.5)
    write_shards(DatasetSpec("train", ("Laptop",), 2, shard_size=2, observation=obs), creased)
    stages = (StageConfig("III", 1, STAGE3, ALL_GROUPS, lr=1e-3, warmup=0),)
    cfg = TrainConfig(
        data=(str(creased),), out=str(tmp_path / "run"), stages=stages, batch_size=2,
        points=256, checkpoint_every=100,
    )  # fmt: skip
    assert load_checkpoint(train(cfg, TINY)).cfg.crease_share == 0.5
    mixed = dataclasses.replace(cfg, data=(str(shards), str(creased)))
    with pytest.raises(ValueError, match=r"different crease shares: .* 0\.0, .*creased 0\.5"):
        train(mixed, TINY)
    # a resumed run is refused data sampled differently from its network's
    plain = dataclasses.replace(cfg, data=(str(shards),))
    with pytest.raises(ValueError, match=r"cannot resume .*run/last: .* crease share 0\.5, "
                       r"the data given now has 0\.0"):  # fmt: skip
        train(plain, TINY, resume=True)


def test_stages_freeze_and_resume(shards, tmp_path):
    """Each stage changes only its own modules, and a resumed run continues the schedule."""
    from objectrec.model import load_checkpoint

    stages = (
        StageConfig("I", 1, ("triplet",), ("encoder", "reasoner"), warmup=0),
        StageConfig("II", 2, ("category",), ("query_init",), warmup=0),
        StageConfig("IV", 1, ("structure",), ("tree",), warmup=0),
    )
    out = tmp_path / "run"
    cfg = TrainConfig(
        data=(str(shards),), out=str(out), stages=stages, batch_size=2, points=256,
        log_every=1, checkpoint_every=1,
    )  # fmt: skip
    previous = None
    for n, changed in ((1, ("encoder.", "reasoner.")), (2, ("decoder.init.",)), (3, ("tree.",))):
        train(cfg.replace(stages=stages[:n]), TINY, resume=n > 1)
        params = dict(load_checkpoint(out / "final").named_parameters())
        if previous is not None:
            moved = {name for name, p in params.items() if not torch.equal(p, previous[name])}
            assert moved and all(name.startswith(changed) for name in moved), moved
        previous = params
    rows = list(csv.DictReader((out / "log.csv").open()))
    assert [r["stage"] for r in rows] == ["I", "II", "II", "IV"]


def test_cli(shards, tmp_path):
    out = tmp_path / "cli"
    code = main(["--data", str(shards), "--out", str(out), "--steps", "1,1,1,1",
                 "--batch-size", "2", "--points", "256", *TINY_ARGS,
                 "--decoder-layers", "1"])  # fmt: skip
    assert code == 0
    assert (out / "final" / "model.safetensors").exists()
    assert len(_losses(out)) == 4
    assert main(["--data", str(shards), "--out", str(out), "--steps", "1,2"]) == 2
    assert main(["--data", str(shards), "--out", str(out), "--steps", "1,1,1,1,1"]) == 2


def test_cli_warm_start_adds_the_local_branch_and_the_position_term(shards, tmp_path):
    from objectrec.model import load_checkpoint

    first = tmp_path / "first"
    args = ["--data", str(shards), "--batch-size", "2", "--points", "256"]
    tiny = [*TINY_ARGS, "--decoder-layers", "1"]
    assert main([*args, *tiny, "--out", str(first), "--steps", "0,0,1,0"]) == 0
    second = tmp_path / "second"
    code = main([*args, "--out", str(second), "--steps", "0,0,1,0", "--init",
                 str(first / "final"), "--local-k", "4", "--position-bands", "3"])  # fmt: skip
    assert code == 0
    before = load_checkpoint(first / "final")
    after = load_checkpoint(second / "final")
    assert after.cfg.local_k == 4 and after.cfg.d2 == before.cfg.d2 == 32
    assert after.cfg.position_bands == 3 and before.cfg.position_bands == 0
    from objectrec.model.checkpoint import read_config

    assert read_config(second / "final")["init"] == str(first / "final")
    assert after.reasoner.local is not None and before.reasoner.local is None
    assert main([*args, "--out", str(tmp_path / "x"), "--init", str(tmp_path / "none")]) == 2


def test_warm_start_keeps_the_reconstructor_options_of_its_init(shards, tmp_path):
    """The threshold and the mirror ensemble recorded with --init carry over to
    the checkpoint that continues it (not the notes on how they were chosen), and
    through --resume; a start from scratch records none."""
    import json

    from objectrec.model.reconstructor import checkpoint_confidence, checkpoint_mirror

    args = ["--data", str(shards), "--batch-size", "2", "--points", "256", "--steps", "0,0,1,0"]
    tiny = [*TINY_ARGS, "--decoder-layers", "1"]
    first = tmp_path / "first"
    assert main([*args, *tiny, "--out", str(first)]) == 0
    config = json.loads((first / "final" / "config.json").read_text())
    assert "reconstructor" not in config
    config["reconstructor"] = {"confidence": 0.3, "mirror": True, "chosen_on": "val, by hand"}
    (first / "final" / "config.json").write_text(json.dumps(config))
    warm = tmp_path / "warm"
    assert main([*args, "--init", str(first / "final"), "--out", str(warm)]) == 0
    for folder in (warm / "final", warm / "last"):
        recorded = json.loads((folder / "config.json").read_text())["reconstructor"]
        assert recorded == {
            "confidence": 0.3, "mirror": True, "inherited_from": str(first / "final")
        }  # fmt: skip
        assert checkpoint_confidence(folder) == 0.3 and checkpoint_mirror(folder)
    longer = ["--data", str(shards), "--batch-size", "2", "--points", "256", "--steps", "0,0,2,0"]
    assert main([*longer, "--out", str(warm), "--resume"]) == 0
    assert checkpoint_confidence(warm / "final") == 0.3 and checkpoint_mirror(warm / "final")


def test_cli_warm_start_deepens_the_decoder(shards, tmp_path):
    from objectrec.model import load_checkpoint

    first = tmp_path / "first"
    args = ["--data", str(shards), "--batch-size", "2", "--points", "256", "--steps", "0,0,1,0"]
    tiny = [*TINY_ARGS, "--decoder-layers", "2"]
    assert main([*args, *tiny, "--out", str(first)]) == 0
    deep = tmp_path / "deep"
    init = ["--init", str(first / "final")]
    assert main([*args, *init, "--decoder-layers", "3", "--out", str(deep)]) == 0
    assert load_checkpoint(deep / "final").cfg.decoder_layers == 3
    assert load_checkpoint(deep / "final").cfg.triplane == 8  # --init's, not the default
    finer = tmp_path / "finer"
    assert main([*args, *init, "--triplane", "12", "--out", str(finer)]) == 0
    assert load_checkpoint(finer / "final").cfg.triplane == 12
    assert main([*args, *init, "--decoder-layers", "1", "--out", str(tmp_path / "x")]) == 2


# --- warm start ------------------------------------------------------------------------

WARM = dataclasses.replace(TINY, decoder_layers=2)
"""A network with two refinement blocks, to be deepened."""


def _points(B=2, M=256, seed=0):
    g = torch.Generator().manual_seed(seed)
    p = torch.rand(B, M, 3, generator=g) - 0.5
    n = torch.nn.functional.normalize(torch.randn(B, M, 3, generator=g), dim=-1)
    return p, n


def test_warm_start_deepens_the_decoder(tmp_path):
    """A checkpoint with L blocks loads into a network with more: its last block
    stays last, the inserted ones start as the identity, and every output is the
    same until they train; a network with fewer blocks is refused."""
    from objectrec.model import build_model, save_checkpoint
    from objectrec.model.checkpoint import CheckpointError
    from objectrec.train.warmstart import warm_start

    torch.manual_seed(0)
    shallow = build_model(WARM).eval()
    save_checkpoint(tmp_path, shallow)
    deep = build_model(dataclasses.replace(WARM, decoder_layers=4)).eval()
    new = warm_start(deep, tmp_path)
    assert new and {k.split(".")[2] for k in new} == {"1", "2"}  # the two inserted blocks
    torch.testing.assert_close(
        deep.decoder.blocks[3].to_text.weight, shallow.decoder.blocks[1].to_text.weight
    )
    p, n = _points(B=1)
    a, b = shallow(p, n), deep(p, n)
    for field in ("masks", "confidence", "type_logits", "axis", "pivot", "limits", "part_logits"):
        torch.testing.assert_close(getattr(a, field), getattr(b, field), msg=field)
    finite = torch.isfinite(a.parent_logits)
    torch.testing.assert_close(a.parent_logits[finite], b.parent_logits[finite])
    assert len(b.aux_part_logits) == 3
    # the inserted blocks are trainable: a nudge to one of them changes the result
    with torch.no_grad():
        deep.decoder.blocks[1].ffn[-1].weight.normal_()
    assert not torch.allclose(a.masks, deep(p, n).masks)
    with pytest.raises(CheckpointError, match="no place for"):
        warm_start(build_model(dataclasses.replace(WARM, decoder_layers=1)), tmp_path)


def test_warm_start_resamples_the_triplane_embedding(tmp_path):
    """A checkpoint at N_t = 8 loads into a network at N_t = 12: each plane's
    learned cell embedding is resampled on its own (corners kept, a constant
    plane stays constant)."""
    from objectrec.model import build_model, save_checkpoint
    from objectrec.train.warmstart import warm_start

    torch.manual_seed(0)
    coarse = build_model(WARM).eval()
    with torch.no_grad():
        coarse.reasoner.position.view(3, 8, 8, -1)[1] = 5.0
    save_checkpoint(tmp_path, coarse)
    fine = build_model(dataclasses.replace(WARM, triplane=12)).eval()
    assert warm_start(fine, tmp_path) == []
    old = coarse.reasoner.position.view(3, 8, 8, -1)
    new = fine.reasoner.position.view(3, 12, 12, -1)
    torch.testing.assert_close(new[1], torch.full_like(new[1], 5.0))
    for plane in (0, 2):
        for i, j in ((0, 0), (0, -1), (-1, 0), (-1, -1)):
            torch.testing.assert_close(new[plane, i, j], old[plane, i, j])
        # cell (5, 6) of 12 lies at (5, 6) * 7 / 11 of 8, between cells 3 and 4
        u, v = 5 * 7 / 11 - 3, 6 * 7 / 11 - 3
        o = old[plane]
        expected = (1 - u) * ((1 - v) * o[3, 3] + v * o[3, 4]) + u * (
            (1 - v) * o[4, 3] + v * o[4, 4]
        )
        torch.testing.assert_close(new[plane, 5, 6], expected)
    torch.testing.assert_close(fine.reasoner.lift.weight, coarse.reasoner.lift.weight)
    p, n = _points(B=1)
    assert torch.isfinite(fine(p, n).masks).all()


# --- recipes ---------------------------------------------------------------------------


def test_the_recipe_the_defaults_and_the_shipped_checkpoint_are_one_network():
    """objectrec/configs/monoart.json's model section, ModelConfig() and the
    shipped config.json's model section are equal; its train section is the
    shipped checkpoint's (less the run's folders), its data section a dataset
    spec sampled as the network's points are."""
    from objectrec.model.checkpoint import DEFAULT_CHECKPOINT, read_config
    from objectrec.train import load_recipe

    shipped = read_config(DEFAULT_CHECKPOINT)
    recipe = load_recipe("monoart")
    assert recipe.model == ModelConfig() == ModelConfig.from_dict(shipped["model"])
    ran = TrainConfig.from_dict(shipped["train"])
    assert recipe.train == dataclasses.replace(ran, data=(), out=TrainConfig.out)
    spec = recipe.dataset_spec()
    assert spec.split == "train" and spec.observation.crease_share == recipe.model.crease_share


def test_a_recipe_is_read_strictly(tmp_path):
    import json

    from objectrec.train import RecipeError, load_recipe
    from objectrec.train.recipe import recipe_path

    with pytest.raises(RecipeError, match=r"nosuch\.json: no such recipe \(shipped: .*monoart"):
        load_recipe("nosuch")
    good = json.loads(recipe_path("monoart").read_text())
    for section, key in (("model", "dropout"), ("train", "roll"), ("train", "out")):
        bad = json.loads(json.dumps(good))
        bad[section][key] = 0.0
        path = tmp_path / "bad.json"
        path.write_text(json.dumps(bad))
        with pytest.raises(RecipeError, match=rf"bad\.json: {section}: unknown fields \['{key}'\]"):
            load_recipe(path)
    del good["data"]
    path.write_text(json.dumps(good))
    with pytest.raises(RecipeError, match=r"expected the sections \['model', 'train', 'data'\]"):
        load_recipe(path)


def test_cli_recipe_with_a_tiny_override_trains_two_steps(shards, tmp_path):
    """--recipe monoart gives the shipped recipe; the options given override it."""
    from objectrec.model.checkpoint import read_config
    from objectrec.train import load_recipe

    out = tmp_path / "run"
    code = main(["--recipe", "monoart", "--data", str(shards), "--out", str(out),
                 "--steps", "0,0,2,0", "--batch-size", "2", "--points", "256", "--threads", "0",
                 *TINY_ARGS, "--decoder-layers", "1"])  # fmt: skip
    assert code == 0
    saved = read_config(out / "final")
    assert saved["state"]["step"] == 2 and all(np.isfinite(_losses(out)))
    recipe = load_recipe("monoart")
    model = ModelConfig.from_dict(saved["model"])
    assert (model.d2, model.decoder_layers, model.local_k) == (32, 1, 0)
    assert (model.grid, model.ffn, model.points) == (recipe.model.grid, 256, 8192)
    train_cfg = TrainConfig.from_dict(saved["train"])
    assert [s.steps for s in train_cfg.stages] == [0, 0, 2, 0]
    assert [s.lr for s in train_cfg.stages] == [s.lr for s in recipe.train.stages]
    assert train_cfg.grad_clip == recipe.train.grad_clip and train_cfg.threads == 0


def test_cli_help_offers_only_what_the_recipe_holds(capsys):
    """Every option of objectrec train is a field of the recipe (model or
    train), or says where the run reads and writes and how it starts."""
    from objectrec.train.cli import _MODEL_OPTIONS, _TRAIN_OPTIONS, _parser

    with pytest.raises(SystemExit):
        main(["--help"])
    shown = capsys.readouterr().out
    for removed in ("--local-motion", "--local-draws", "--local-mask-noise", "--masked-attention",
                    "--roll", "--stretch", "--no-triplet"):  # fmt: skip
        assert removed not in shown
    dests = {a.dest for a in _parser()._actions} - {"help"}
    run = {"data", "out", "recipe", "steps", "lr", "init", "resume", "verbose"}
    assert dests == run | set(_MODEL_OPTIONS) | set(_TRAIN_OPTIONS)
    assert set(_MODEL_OPTIONS) <= {f.name for f in dataclasses.fields(ModelConfig)}
    assert set(_TRAIN_OPTIONS) <= {f.name for f in dataclasses.fields(TrainConfig)}
