"""Shards: the split plan, writing, resuming, reading, the Dataset and the CLI.

This module is also the toy *catalogue* the writer is pointed at (it has
``CATEGORIES``, ``variants``, ``training_variants``, ``generate``), built
from the hand-made objects of :mod:`assetio.examples`, so that the shard
logic is tested apart from the procedural generators.
"""

from __future__ import annotations

import itertools
import sys
from types import MappingProxyType

import numpy as np
import pytest

from assetio import examples
from objectrec.data.cli import main
from objectrec.data.errors import ShardError
from objectrec.data.observation import ObservationConfig, canonicalize
from objectrec.data.shards import SPLITS, DatasetSpec, plan, read_shard, shard_paths, write_shards

CATEGORIES = ("Cabinet", "Laptop", "Door")
_VARIANTS = {"Cabinet": ("wide", "tall", "held"), "Laptop": ("small", "big"), "Door": ("plain",)}
HELD_OUT_VARIANTS = MappingProxyType({"Cabinet": ("held",)})
_CATALOGUE = __name__
OBS = ObservationConfig(resolution=24, points=128)


def variants(category: str) -> tuple[str, ...]:
    return _VARIANTS[category]


def training_variants(category: str) -> tuple[str, ...]:
    return tuple(v for v in _VARIANTS[category] if v not in HELD_OUT_VARIANTS.get(category, ()))


def generate(category: str, seed: int, variant: str | None = None):
    rng = np.random.default_rng(seed)
    if category == "Cabinet":
        width = {"wide": 1.2, "tall": 0.6, "held": 0.9}[variant]
        obj = examples.cabinet(width=width * rng.uniform(0.9, 1.1), name=f"cabinet_{seed}")
    elif category == "Laptop":
        obj = examples.laptop(width=0.3 if variant == "small" else 0.4, name=f"laptop_{seed}")
    else:
        obj = examples.door_with_handle(width=rng.uniform(0.7, 1.0), name=f"door_{seed}")
    return canonicalize(obj)[0]


def _spec(split="train", count=5, **kw) -> DatasetSpec:
    kw.setdefault("shard_size", 2)
    return DatasetSpec(split, CATEGORIES, count, observation=OBS, catalogue=_CATALOGUE, **kw)


# --- the plan -----------------------------------------------------------------


def test_train_never_holds_out_variants_and_test_has_them():
    module = sys.modules[__name__]
    train = plan(_spec("train", 60), module)
    test = plan(_spec("test", 30), module)
    assert all(it.variant != "held" for it in train)
    assert {it.variant for it in test if it.category == "Cabinet"} == {"wide", "tall", "held"}
    assert [it.category for it in train[:4]] == ["Cabinet", "Laptop", "Door", "Cabinet"]


def test_a_spec_with_variants_plans_only_those():
    module = sys.modules[__name__]
    only = lambda split, names, count=30: plan(  # noqa: E731
        DatasetSpec(split, ("Cabinet",), count, catalogue=_CATALOGUE, variants=names), module
    )
    assert {it.variant for it in only("train", ("wide",))} == {"wide"}
    assert [it.variant for it in only("test", ("tall", "held"), 4)] == ["tall", "held"] * 2
    # no variant given: the plan is the one of a spec without the field
    everything = DatasetSpec("train", ("Cabinet",), 30, catalogue=_CATALOGUE)
    assert plan(everything, module) == only("train", None)
    assert "variants" not in everything.to_json()
    refused = r"Cabinet: none of the variants held is among its training"
    with pytest.raises(ShardError, match=refused):
        only("train", ("held",))  # training never plans a held-out variant
    with pytest.raises(ShardError, match="variants: give at least one"):
        only("train", ())


def test_split_seed_ranges_are_disjoint_and_used():
    module = sys.modules[__name__]
    ranges = sorted(SPLITS.values())
    assert all(a[1] <= b[0] for a, b in itertools.pairwise(ranges))
    for split, (start, stop) in SPLITS.items():
        seeds = [it.seed for it in plan(_spec(split, 7, seed=3), module)]
        assert seeds == list(range(start + 3, start + 10))
        assert max(seeds) < stop


def test_a_spec_past_its_seed_range_is_refused():
    start, stop = SPLITS["val"]
    with pytest.raises(ShardError, match=r"runs past the val seed range \[1000000, 1100000\)"):
        _spec("val", 10, seed=stop - start - 5)


# --- writing and reading ------------------------------------------------------------


@pytest.fixture(scope="module")
def written(tmp_path_factory):
    out = tmp_path_factory.mktemp("shards")
    calls = []
    paths = write_shards(_spec(), out, progress=lambda d, t: calls.append((d, t)))
    return out, paths, calls


def test_shards_hold_every_object_in_compact_dtypes(written):
    out, paths, calls = written
    assert [p.name for p in paths] == ["train-00000.npz", "train-00001.npz", "train-00002.npz"]
    assert shard_paths(out) == paths
    assert calls[0] == (0, 5) and calls[-1] == (5, 5)
    with np.load(paths[0]) as z:
        assert z["points"].shape == (2, 128, 3) and z["points"].dtype == np.float16
        assert z["normals"].dtype == np.float16 and z["labels"].dtype == np.uint8
        assert z["part_offset"].tolist() == [0, 5, 7]  # a cabinet has 5 links, a laptop 2
        assert z["part_axis"].shape == (7, 3) and z["part_limits"].dtype == np.float32
        assert z["category"].tolist() == ["Cabinet", "Laptop"]


def test_read_shard_gives_each_object_its_parts(written):
    _, paths, _ = written
    items = [item for p in paths for item in read_shard(p)]
    assert [it["index"] for it in items] == [0, 1, 2, 3, 4]
    cab = items[0]
    assert cab["part_name"].tolist() == ["body", "door_left", "door_right", "drawer_0", "drawer_1"]
    assert cab["part_parent"].tolist() == [-1, 0, 0, 0, 0]
    assert cab["part_label"].tolist() == ["body", "door", "door", "drawer", "drawer"]
    assert cab["labels"].max() < 5
    assert np.allclose(np.linalg.norm(cab["part_axis"], axis=1), 1.0, atol=1e-3)
    assert np.isnan(cab["part_limits"][0]).all() and not np.isnan(cab["part_limits"][1:]).any()
    # the fused points are canonical: longest side 1, centred
    ext = cab["points"].max(axis=0) - cab["points"].min(axis=0)
    assert 0.95 < float(ext.max()) <= 1.001


def test_writing_again_resumes_only_the_missing_shards(written, tmp_path):
    out, paths, _ = written
    copy = tmp_path / "copy"
    copy.mkdir()
    for p in [*paths, out / "dataset.json"]:
        (copy / p.name).write_bytes(p.read_bytes())
    (copy / paths[1].name).unlink()
    (copy / ".train-00001.npz.123.tmp").write_bytes(b"half a shard")  # an interrupted write
    before = (copy / paths[0].name).stat().st_mtime_ns
    calls = []
    write_shards(_spec(), copy, progress=lambda d, t: calls.append(d))
    assert calls == [3, 4, 5]  # 3 objects were already done
    assert (copy / paths[0].name).stat().st_mtime_ns == before
    assert (copy / paths[1].name).read_bytes() == paths[1].read_bytes()
    assert [p.name for p in shard_paths(copy)] == [p.name for p in paths]


def test_a_different_spec_in_the_same_directory_is_an_error(written):
    out, _, _ = written
    with pytest.raises(ShardError, match=r"holds a different dataset: count 5 \(asked 6\)"):
        write_shards(_spec(count=6), out)


def test_workers_give_the_same_shards(written, tmp_path):
    _, paths, _ = written
    write_shards(_spec(), tmp_path, workers=2)
    for p in paths:
        a, b = read_shard(p), read_shard(tmp_path / p.name)
        for x, y in zip(a, b, strict=True):
            assert np.array_equal(x["points"], y["points"])
            assert np.array_equal(x["part_pivot"], y["part_pivot"])


def test_dataset_returns_tensors_and_collate_pads_parts(written):
    torch = pytest.importorskip("torch")
    from objectrec.data.dataset import ShardDataset, collate

    out, _, _ = written
    ds = ShardDataset(out)
    assert len(ds) == 5
    assert ds.classes == ("base", "body", "door", "drawer", "frame", "handle", "lid")
    item = ds[0]
    assert item["points"].dtype == torch.float32 and item["points"].shape == (128, 3)
    assert item["labels"].dtype == torch.int64
    assert item["part_class"].tolist() == [1, 2, 2, 3, 3]
    batch = collate([ds[1], ds[0]])
    assert batch["points"].shape == (2, 128, 3)
    assert batch["part_axis"].shape == (2, 5, 3)
    assert batch["part_mask"].tolist() == [[True, True, False, False, False], [True] * 5]
    assert batch["part_parent"][0].tolist() == [-1, 0, -1, -1, -1]
    assert batch["category"] == ["Laptop", "Cabinet"]


# --- the CLI ------------------------------------------------------------------------


def _generate_args(out, *extra):
    return [
        "generate", "--categories", "Laptop", "Door", "--count", "3", "--split", "test",
        "--out", str(out), "--points", "64", "--resolution", "20", "--catalogue", _CATALOGUE,
        *extra,
    ]  # fmt: skip


def test_cli_generate_writes_and_resumes(tmp_path, capsys):
    out = tmp_path / "ds"
    assert main(_generate_args(out, "--shard-size", "2")) == 0
    assert sorted(p.name for p in out.iterdir()) == [
        "dataset.json",
        "test-00000.npz",
        "test-00001.npz",
    ]
    assert "3 objects in 2 shards" in capsys.readouterr().out
    assert main(_generate_args(out, "--shard-size", "2")) == 0  # complete: nothing to do
    assert main(["inspect", str(out)]) == 0
    report = capsys.readouterr().out
    assert "3 objects in 2 shards, 64 points each" in report and "revolute 4" in report


def test_cli_generate_with_a_crease_share_records_it(tmp_path):
    from objectrec.data.shards import read_spec

    out = tmp_path / "ds"
    assert main(_generate_args(out, "--crease-share", "0.5")) == 0
    spec = read_spec(out)
    assert spec.observation.crease_share == 0.5
    assert spec.to_json()["observation"]["crease_share"] == 0.5
    # no share: dataset.json is written as before the field existed
    assert "crease_share" not in _spec().to_json()["observation"]
    with pytest.raises(ShardError, match=r"dataset\.json: no such file"):
        read_spec(tmp_path)
    assert main(_generate_args(tmp_path / "bad", "--crease-share", "1.5")) == 1


def test_cli_reports_bad_input_with_an_exit_code(tmp_path, capsys):
    out = tmp_path / "ds"
    assert main(_generate_args(out, "--categories", "Sofa")) == 1
    assert "unknown categories ['Sofa']" in capsys.readouterr().err
    assert main(["generate", "--count", "3", "--split", "holdout", "--out", str(out)]) == 2
    assert main(["inspect", str(tmp_path / "empty")]) == 1
    capsys.readouterr()
    assert main([*_generate_args(out)[:-2], "--catalogue", "no.such.module"]) == 1
    assert "--catalogue no.such.module: cannot import it" in capsys.readouterr().err
    assert main([*_generate_args(out)[:-2], "--catalogue", "json"]) == 1
    assert "not a catalogue (lacks CATEGORIES" in capsys.readouterr().err
    assert not out.exists()


def test_cli_generates_the_composite_catalogue_whose_category_training_ignores(tmp_path, capsys):
    from objectrec.data.dataset import ShardDataset
    from objectrec.model.vocab import CATEGORIES as HEAD_CATEGORIES
    from objectrec.train.targets import TrainingSet

    out = tmp_path / "ds"
    args = ["generate", "--count", "3", "--split", "train", "--out", str(out), "--points", "64",
            "--resolution", "20", "--catalogue", "objectrec.data.procedural.composite"]  # fmt: skip
    assert main(args) == 0
    assert main(["inspect", str(out)]) == 0
    assert "Composite" in capsys.readouterr().out
    items = TrainingSet(ShardDataset([out]), 32, flip=False, categories=HEAD_CATEGORIES)
    assert [items[k][3] for k in range(3)] == [-1, -1, -1]  # no category target


def test_cli_preview_draws_a_contact_sheet(tmp_path):
    from PIL import Image

    png = tmp_path / "sheet.png"
    args = ["preview", "--count", "2", "--size", "64", "--out", str(png), "--catalogue", _CATALOGUE]
    assert main(args) == 0
    image = np.asarray(Image.open(png).convert("RGB"))
    assert image.shape[1] > 2 * 2 * 64  # two objects, each at rest and open
    assert (image < 200).any(axis=2).mean() > 0.02  # something was drawn on the white


def test_contact_sheet_shows_each_object_at_rest_and_open(tmp_path):
    from PIL import Image

    from assetio.render import BACKGROUND
    from objectrec.data.preview import contact_sheet

    size, gap = 96, 6  # an object's views at (gap, gap) and (gap + size + gap, gap)
    png = contact_sheet([examples.laptop(), examples.cabinet()], tmp_path / "s.png", size=size)
    image = np.asarray(Image.open(png).convert("RGB"))
    assert image.shape == (size + 18 + 2 * gap, 2 * (2 * size + 2 * gap) + gap, 3)
    for k in range(2):
        x0 = gap + k * (2 * size + 2 * gap)
        rest = image[gap : gap + size, x0 : x0 + size]
        opened = image[gap : gap + size, x0 + size + gap : x0 + 2 * size + gap]
        seen = [(v != np.round(np.multiply(BACKGROUND, 255))).any(axis=2) for v in (rest, opened)]
        assert seen[0].mean() > 0.05 and seen[1].mean() > 0.05
        assert (seen[0] != seen[1]).mean() > 0.02  # the parts moved between the two views


def test_cli_with_the_procedural_generators(tmp_path):
    pytest.importorskip("objectrec.data.procedural")
    out = tmp_path / "proc"
    args = ["generate", "--categories", "StorageFurniture", "--count", "2", "--split", "train",
            "--out", str(out), "--points", "64", "--resolution", "24"]  # fmt: skip
    assert main(args) == 0
    (item, *_) = read_shard(out / "train-00000.npz")
    assert item["category"] == "StorageFurniture" and item["variant"]
