"""Training data on disk: observations and part targets in compact ``.npz`` shards.

A dataset directory holds ``dataset.json`` (the :class:`DatasetSpec` it was
made with) and shards ``{split}-{k:05d}.npz``, each with up to
``shard_size`` objects (the format is in ``docs/data.md``). Shards are written
to a temporary file and renamed, so a shard that exists is complete: an
interrupted run started again skips them and makes only the rest.

Object ``i`` of a split is fully determined by the spec: its seed is
``SPLITS[split][0] + spec.seed + i``, its category ``categories[i % C]``, and
its variant is drawn from the category's *training* variants for ``train`` and
``val``, while ``test`` cycles through *all* variants, held-out ones included.
A spec with ``variants`` draws or cycles through only those.
"""

from __future__ import annotations

import dataclasses
import importlib
import json
import logging
import os
from collections.abc import Callable, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .errors import ShardError
from .observation import ObservationConfig, observe
from .targets import part_targets

__all__ = [
    "FORMAT_VERSION",
    "SPLITS",
    "DatasetSpec",
    "ObjectSpec",
    "make_record",
    "plan",
    "read_shard",
    "read_spec",
    "shard_paths",
    "write_shards",
]

log = logging.getLogger(__name__)

FORMAT_VERSION = 1

SPLITS: dict[str, tuple[int, int]] = {
    "train": (0, 1_000_000),
    "val": (1_000_000, 1_100_000),
    "test": (2_000_000, 2_100_000),
}
"""Seed range [start, stop) of each split; they never overlap."""

DEFAULT_CATALOGUE = "objectrec.data.procedural"

_NAME_WIDTH = 64


@dataclass(frozen=True)
class DatasetSpec:
    """Everything that determines a dataset directory's contents.

    Attributes:
        split: ``train``, ``val`` or ``test`` (see :data:`SPLITS`).
        categories: object categories, assigned round-robin.
        count: number of objects.
        seed: offset into the split's seed range.
        shard_size: objects per shard file.
        observation: how each object is fused and sampled.
        catalogue: module that makes the objects (``CATEGORIES``, ``variants``,
            ``training_variants``, ``generate``).
        variants: only these structural variants (None: all); every category
            must have at least one of them, among its training variants for
            ``train`` and ``val``.
    """

    split: str
    categories: tuple[str, ...]
    count: int
    seed: int = 0
    shard_size: int = 64
    observation: ObservationConfig = field(default_factory=ObservationConfig)
    catalogue: str = DEFAULT_CATALOGUE
    variants: tuple[str, ...] | None = None

    def __post_init__(self) -> None:
        if self.split not in SPLITS:
            raise ShardError(f"split {self.split!r}: must be one of {', '.join(SPLITS)}")
        object.__setattr__(self, "categories", tuple(self.categories))
        if self.variants is not None:
            object.__setattr__(self, "variants", tuple(self.variants))
            if not self.variants:
                raise ShardError("variants: give at least one, or None for all")
        if not self.categories:
            raise ShardError("categories: give at least one")
        if self.count < 1 or self.shard_size < 1 or self.seed < 0:
            raise ShardError("count and shard_size must be >= 1 and seed >= 0")
        start, stop = SPLITS[self.split]
        if start + self.seed + self.count > stop:
            raise ShardError(
                f"seed {self.seed} + count {self.count} runs past the {self.split} seed range "
                f"[{start}, {stop})"
            )

    @property
    def num_shards(self) -> int:
        return -(-self.count // self.shard_size)

    def to_json(self) -> dict[str, Any]:
        out = dataclasses.asdict(self)
        out["categories"] = list(self.categories)
        if self.variants is None:
            del out["variants"]  # as before the field existed: old datasets compare equal
        else:
            out["variants"] = list(self.variants)
        if self.observation.crease_share == 0.0:
            del out["observation"]["crease_share"]  # likewise
        out["format_version"] = FORMAT_VERSION
        return out

    @classmethod
    def from_json(cls, data: dict[str, Any]) -> DatasetSpec:
        data = dict(data)
        version = data.pop("format_version", None)
        if version != FORMAT_VERSION:
            raise ShardError(f"dataset.json: format_version {version!r}, expected {FORMAT_VERSION}")
        observation = dict(data["observation"])
        # datasets made before the flood-fill carve was removed record the rays they were made with
        if observation.pop("carve", "rays") != "rays":
            raise ShardError("dataset.json: observation.carve: only 'rays' is supported")
        data["observation"] = ObservationConfig(**observation)
        data["categories"] = tuple(data["categories"])
        return cls(**data)


@dataclass(frozen=True)
class ObjectSpec:
    """One object of a dataset: which generator call makes it."""

    index: int
    category: str
    seed: int
    variant: str


def plan(spec: DatasetSpec, catalogue: Any | None = None) -> list[ObjectSpec]:
    """The objects of ``spec``, in order (see the module doc for the rules)."""
    cat = catalogue or importlib.import_module(spec.catalogue)
    unknown = [c for c in spec.categories if c not in cat.CATEGORIES]
    if unknown:
        raise ShardError(f"unknown categories {unknown}; known: {', '.join(cat.CATEGORIES)}")
    choices = {c: _choices(spec, cat, c) for c in spec.categories}
    start = SPLITS[spec.split][0] + spec.seed
    n = len(spec.categories)
    out = []
    for i in range(spec.count):
        category = spec.categories[i % n]
        seed, names = start + i, choices[category]
        if spec.split == "test":
            variant = names[(i // n) % len(names)]
        else:
            variant = names[int(np.random.default_rng(seed).integers(len(names)))]
        out.append(ObjectSpec(i, category, seed, variant))
    return out


def _choices(spec: DatasetSpec, cat: Any, category: str) -> tuple[str, ...]:
    """The variants of ``category`` that ``spec``'s split may plan."""
    listed = cat.variants if spec.split == "test" else cat.training_variants
    names = tuple(listed(category))
    if spec.variants is None:
        return names
    picked = tuple(v for v in names if v in spec.variants)
    if not picked:
        which = "variants" if spec.split == "test" else "training variants"
        raise ShardError(
            f"{category}: none of the variants {', '.join(spec.variants)} is among its "
            f"{which} ({', '.join(names)})"
        )
    return picked


def make_record(
    item: ObjectSpec, observation: ObservationConfig, catalogue: str = DEFAULT_CATALOGUE
) -> dict[str, np.ndarray]:
    """Generate, fuse and sample one object: its arrays for a shard."""
    obj = importlib.import_module(catalogue).generate(item.category, item.seed, item.variant)
    if len(obj.links) > 255:
        raise ShardError(f"{item.category} seed {item.seed}: {len(obj.links)} parts (max 255)")
    obs = observe(obj, observation, seed=item.seed)
    t = part_targets(obj, obs.transform)
    return {
        "points": obs.points.astype(np.float16),
        "normals": obs.normals.astype(np.float16),
        "labels": obs.labels.astype(np.uint8),
        "transform": obs.transform.astype(np.float32),
        "part_name": np.array(t.names, dtype=f"<U{_NAME_WIDTH}"),
        "part_label": np.array(t.labels, dtype=f"<U{_NAME_WIDTH}"),
        "part_parent": t.parent.astype(np.int16),
        "part_joint_type": t.joint_type.astype(np.uint8),
        "part_axis": t.axis.astype(np.float32),
        "part_pivot": t.pivot.astype(np.float32),
        "part_limits": t.limits.astype(np.float32),
        "name": np.array(obj.name, dtype=f"<U{_NAME_WIDTH}"),
    }


_PER_PART = (
    "part_name",
    "part_label",
    "part_parent",
    "part_joint_type",
    "part_axis",
    "part_pivot",
    "part_limits",
)


def _pack(items: Sequence[ObjectSpec], records: Sequence[dict[str, np.ndarray]]) -> dict:
    counts = [len(r["part_parent"]) for r in records]
    arrays = {
        "points": np.stack([r["points"] for r in records]),
        "normals": np.stack([r["normals"] for r in records]),
        "labels": np.stack([r["labels"] for r in records]),
        "transform": np.stack([r["transform"] for r in records]),
        "part_offset": np.concatenate([[0], np.cumsum(counts)]).astype(np.int32),
        "name": np.array([str(r["name"]) for r in records], dtype=f"<U{_NAME_WIDTH}"),
        "category": np.array([it.category for it in items], dtype=f"<U{_NAME_WIDTH}"),
        "variant": np.array([it.variant for it in items], dtype=f"<U{_NAME_WIDTH}"),
        "seed": np.array([it.seed for it in items], dtype=np.int64),
        "index": np.array([it.index for it in items], dtype=np.int64),
    }
    for key in _PER_PART:
        arrays[key] = np.concatenate([r[key] for r in records])
    return arrays


def shard_paths(root: str | Path) -> list[Path]:
    """The complete shard files in ``root``, in order."""
    return sorted(p for p in Path(root).glob("*.npz") if not p.name.startswith("."))


def _shard_path(root: Path, spec: DatasetSpec, k: int) -> Path:
    return root / f"{spec.split}-{k:05d}.npz"


def _atomic_write(path: Path, write: Callable[[Any], None]) -> None:
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        with open(tmp, "wb") as f:
            write(f)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


def read_spec(root: str | Path) -> DatasetSpec:
    """The :class:`DatasetSpec` of the dataset directory ``root`` (its ``dataset.json``)."""
    path = Path(root) / "dataset.json"
    try:
        return DatasetSpec.from_json(json.loads(path.read_text()))
    except FileNotFoundError as e:
        raise ShardError(f"{path}: no such file (not a dataset directory)") from e
    except OSError as e:
        raise ShardError(f"{path}: cannot read ({e})") from e
    except (ValueError, TypeError, KeyError) as e:
        raise ShardError(f"{path}: not a dataset description ({e})") from e


def _check_or_write_spec(root: Path, spec: DatasetSpec) -> None:
    path = root / "dataset.json"
    if path.exists():
        existing = read_spec(root)
        if existing != spec:
            diff = [
                f"{key} {getattr(existing, key)!r} (asked {getattr(spec, key)!r})"
                for key in (f.name for f in dataclasses.fields(spec))
                if getattr(existing, key) != getattr(spec, key)
            ]
            raise ShardError(
                f"{path}: the directory holds a different dataset: {'; '.join(diff)}; "
                "use another --out or delete it"
            )
        return
    text = json.dumps(spec.to_json(), indent=2) + "\n"
    _atomic_write(path, lambda f: f.write(text.encode()))


def write_shards(
    spec: DatasetSpec,
    out: str | Path,
    workers: int = 1,
    progress: Callable[[int, int], None] | None = None,
) -> list[Path]:
    """Make the dataset ``spec`` in ``out``; return every shard path.

    Shards already complete are skipped (resuming a run), so calling this
    again with the same spec only makes what is missing; a different spec in
    the same directory is an error. ``workers`` processes generate objects in
    parallel (1: in this process). ``progress(done, total)`` counts objects.
    """
    items = plan(spec)  # before anything is written: a spec it refuses leaves no directory
    root = Path(out)
    root.mkdir(parents=True, exist_ok=True)
    _check_or_write_spec(root, spec)
    shards = [
        items[k * spec.shard_size : (k + 1) * spec.shard_size] for k in range(spec.num_shards)
    ]
    paths = [_shard_path(root, spec, k) for k in range(spec.num_shards)]
    todo = [k for k, path in enumerate(paths) if not path.exists()]
    done = spec.count - sum(len(shards[k]) for k in todo)
    if done:
        log.info("%s: %d of %d shards already complete", root, len(paths) - len(todo), len(paths))
    if progress is not None:
        progress(done, spec.count)

    buffers: dict[int, dict[int, dict]] = {k: {} for k in todo}

    def finish(k: int, j: int, record: dict) -> None:
        nonlocal done
        buffers[k][j] = record
        done += 1
        if len(buffers[k]) == len(shards[k]):
            buffer = buffers.pop(k)
            records = [buffer[j] for j in range(len(shards[k]))]
            arrays = _pack(shards[k], records)
            _atomic_write(paths[k], lambda f: np.savez_compressed(f, **arrays))
            log.debug("wrote %s", paths[k])
        if progress is not None:
            progress(done, spec.count)

    jobs = [(k, j) for k in todo for j in range(len(shards[k]))]
    if workers <= 1:
        for k, j in jobs:
            finish(k, j, _run(shards[k][j], spec))
        return paths

    with ProcessPoolExecutor(max_workers=workers) as pool:
        pending: dict[Future, tuple[int, int]] = {}
        queue = iter(jobs)
        try:
            while True:
                for k, j in queue:
                    pending[pool.submit(_run, shards[k][j], spec)] = (k, j)
                    if len(pending) >= 4 * workers:
                        break
                if not pending:
                    break
                finished, _ = wait(pending, return_when=FIRST_COMPLETED)
                for future in finished:
                    k, j = pending.pop(future)
                    finish(k, j, future.result())
        except BaseException:
            pool.shutdown(wait=False, cancel_futures=True)
            raise
    return paths


def _run(item: ObjectSpec, spec: DatasetSpec) -> dict[str, np.ndarray]:
    try:
        return make_record(item, spec.observation, spec.catalogue)
    except Exception as e:
        raise ShardError(
            f"object {item.index} ({item.category}, seed {item.seed}, variant {item.variant!r}): "
            f"{type(e).__name__}: {e}"
        ) from e


def read_shard(path: str | Path) -> list[dict[str, Any]]:
    """Every object of one shard as a dict of numpy arrays (per-part arrays sliced)."""
    try:
        with np.load(path, allow_pickle=False) as z:
            data = {key: z[key] for key in z.files}
    except (OSError, ValueError) as e:
        raise ShardError(f"{path}: cannot read shard ({e})") from e
    offset = data["part_offset"]
    out = []
    for i in range(len(data["seed"])):
        lo, hi = int(offset[i]), int(offset[i + 1])
        item = {key: data[key][i] for key in ("points", "normals", "labels", "transform")}
        item.update({key: str(data[key][i]) for key in ("name", "category", "variant")})
        item["seed"] = int(data["seed"][i])
        item["index"] = int(data["index"][i])
        item.update({key: data[key][lo:hi] for key in _PER_PART})
        out.append(item)
    return out
