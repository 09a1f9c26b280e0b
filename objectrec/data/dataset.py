"""A ``torch.utils.data.Dataset`` over shard directories (see :mod:`.shards`).

This is the one module of :mod:`objectrec.data` that imports torch.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch.utils.data import Dataset

from .errors import ShardError
from .shards import read_shard, shard_paths

__all__ = ["ShardDataset", "collate"]


class ShardDataset(Dataset):
    """Objects from one or more shard directories, as tensors.

    Each item is a dict:

    - ``points`` (M, 3) float32, ``normals`` (M, 3) float32, ``labels`` (M,)
      int64 index of the part of each point;
    - ``part_parent`` (P,) int64 (-1 for the root), ``part_type`` (P,) int64
      code into :data:`~objectrec.data.targets.JOINT_TYPES`, ``part_axis``
      (P, 3), ``part_pivot`` (P, 3), ``part_limits`` (P, 2) float32 (NaN
      where a joint has none), ``part_class`` (P,) int64 index into
      :attr:`classes` (-1 for a label not in it);
    - ``transform`` (4, 4) float32 object frame -> observation frame;
    - ``category``, ``variant``, ``name`` (str) and ``seed`` (int).

    Args:
        roots: shard directories.
        classes: the semantic class names ``part_class`` indexes; by default
            every part label found in the shards, sorted.
        cache_shards: how many decoded shards to keep in memory.
    """

    def __init__(
        self,
        roots: str | Path | Sequence[str | Path],
        classes: Sequence[str] | None = None,
        cache_shards: int = 2,
    ) -> None:
        roots = [roots] if isinstance(roots, (str, Path)) else list(roots)
        self.paths: list[Path] = [p for root in roots for p in shard_paths(root)]
        if not self.paths:
            raise ShardError(f"no shards in {', '.join(str(r) for r in roots)}")
        self._index: list[tuple[int, int]] = []
        labels: set[str] = set()
        for k, path in enumerate(self.paths):
            with np.load(path, allow_pickle=False) as z:
                n = len(z["seed"])
                if classes is None:
                    labels.update(str(x) for x in z["part_label"])
            self._index.extend((k, i) for i in range(n))
        self.classes: tuple[str, ...] = (
            tuple(classes) if classes is not None else tuple(sorted(labels))
        )
        self._class_index = {name: c for c, name in enumerate(self.classes)}
        self._cache: dict[int, list[dict[str, Any]]] = {}
        self._cache_size = max(1, cache_shards)

    def __len__(self) -> int:
        return len(self._index)

    def _shard(self, k: int) -> list[dict[str, Any]]:
        if k not in self._cache:
            if len(self._cache) >= self._cache_size:
                self._cache.pop(next(iter(self._cache)))
            self._cache[k] = read_shard(self.paths[k])
        return self._cache[k]

    def __getitem__(self, i: int) -> dict[str, Any]:
        k, j = self._index[i]
        r = self._shard(k)[j]
        cls = [self._class_index.get(str(x), -1) for x in r["part_label"]]
        return {
            "points": torch.from_numpy(r["points"].astype(np.float32)),
            "normals": torch.from_numpy(r["normals"].astype(np.float32)),
            "labels": torch.from_numpy(r["labels"].astype(np.int64)),
            "part_parent": torch.from_numpy(r["part_parent"].astype(np.int64)),
            "part_type": torch.from_numpy(r["part_joint_type"].astype(np.int64)),
            "part_axis": torch.from_numpy(r["part_axis"].astype(np.float32)),
            "part_pivot": torch.from_numpy(r["part_pivot"].astype(np.float32)),
            "part_limits": torch.from_numpy(r["part_limits"].astype(np.float32)),
            "part_class": torch.tensor(cls, dtype=torch.int64),
            "transform": torch.from_numpy(r["transform"].astype(np.float32)),
            "category": r["category"],
            "variant": r["variant"],
            "name": r["name"],
            "seed": r["seed"],
        }


def collate(batch: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """Stack items of a :class:`ShardDataset` into a batch.

    Point fields stack to (B, M, ...). Part fields are padded to the largest
    part count P: (B, P, ...), with ``part_mask`` (B, P) True for real parts;
    padding has type 0, parent -1, class -1, limits NaN. Strings and seeds
    become lists.
    """
    out: dict[str, Any] = {
        key: torch.stack([b[key] for b in batch])
        for key in ("points", "normals", "labels", "transform")
    }
    P = max(len(b["part_parent"]) for b in batch)
    fill = {
        "part_parent": -1,
        "part_type": 0,
        "part_axis": 0.0,
        "part_pivot": 0.0,
        "part_limits": float("nan"),
        "part_class": -1,
    }
    for key, value in fill.items():
        first = batch[0][key]
        padded = torch.full((len(batch), P, *first.shape[1:]), value, dtype=first.dtype)
        for i, b in enumerate(batch):
            padded[i, : len(b[key])] = b[key]
        out[key] = padded
    mask = torch.zeros(len(batch), P, dtype=torch.bool)
    for i, b in enumerate(batch):
        mask[i, : len(b["part_parent"])] = True
    out["part_mask"] = mask
    for key in ("category", "variant", "name", "seed"):
        out[key] = [b[key] for b in batch]
    return out
