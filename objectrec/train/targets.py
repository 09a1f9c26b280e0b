"""From shard items to the network's targets: rigid parts, masks, joints.

The network predicts *rigid parts*, as the evaluation scores them: links
joined by fixed joints are one part (a door and its handle), and a part no
point lies on (a drawer box hidden in the body, a helper link between two
joints) is dropped, its children hanging from its nearest kept ancestor. The
root part is kept always; its joint is ``fixed`` (fixed to the world).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
import torch
from torch.utils.data import Dataset

from assetio import JointType
from objectrec.data.targets import JOINT_TYPES

__all__ = ["Batch", "PartTargets", "TrainingSet", "collate_parts", "flip_x", "rigid_parts"]

_FIXED, _REVOLUTE, _CONTINUOUS = (
    JOINT_TYPES.index(t) for t in (JointType.FIXED, JointType.REVOLUTE, JointType.CONTINUOUS)
)


@dataclass(frozen=True, eq=False)
class PartTargets:
    """The P rigid parts of one object.

    Attributes:
        masks: (P, M) bool, the points of each part.
        parent: (P,) int64 parent part, -1 for the root (part 0 is not
            necessarily the root).
        joint_type: (P,) int64 code into ``JOINT_TYPES``.
        axis: (P, 3) unit axis; pivot: (P, 3); limits: (P, 2) NaN where none.
        part_class: (P,) int64 index into ``PART_CLASSES``, -1 if unknown.
    """

    masks: torch.Tensor
    parent: torch.Tensor
    joint_type: torch.Tensor
    axis: torch.Tensor
    pivot: torch.Tensor
    limits: torch.Tensor
    part_class: torch.Tensor

    def to(self, device: torch.device | str) -> PartTargets:
        return PartTargets(**{k: v.to(device) for k, v in self.__dict__.items()})


@dataclass(frozen=True, eq=False)
class Batch:
    """B objects: points, normals (B, M, 3); labels (B, M) rigid-part index;
    category (B,) index (-1 unknown); one :class:`PartTargets` each."""

    points: torch.Tensor
    normals: torch.Tensor
    labels: torch.Tensor
    category: torch.Tensor
    parts: tuple[PartTargets, ...]

    def to(self, device: torch.device | str) -> Batch:
        return Batch(
            self.points.to(device), self.normals.to(device), self.labels.to(device),
            self.category.to(device), tuple(p.to(device) for p in self.parts),
        )  # fmt: skip


def rigid_parts(item: dict[str, Any]) -> tuple[torch.Tensor, PartTargets]:
    """(labels (M,) into the rigid parts, their :class:`PartTargets`) of a shard item."""
    parent = item["part_parent"].tolist()
    jtype = item["part_type"].tolist()
    P = len(parent)
    group = list(range(P))

    def top(k: int) -> int:
        while jtype[k] == _FIXED and parent[k] >= 0:
            k = parent[k]
        return k

    group = [top(k) for k in range(P)]
    link_labels = item["labels"]
    counts = np.bincount(np.asarray(group)[link_labels.numpy()], minlength=P)
    root = next(k for k in range(P) if parent[k] < 0)
    kept = [k for k in range(P) if group[k] == k and (counts[k] > 0 or k == root)]
    new_index = {k: i for i, k in enumerate(kept)}

    def kept_ancestor(k: int) -> int:
        k = parent[k]
        while k >= 0 and group[k] not in new_index:
            k = parent[group[k]]
        return -1 if k < 0 else new_index[group[k]]

    link_to_part = np.array([new_index.get(group[k], -1) for k in range(P)], dtype=np.int64)
    # points of a dropped group do not exist (dropped groups have no points)
    labels = torch.from_numpy(link_to_part[link_labels.numpy()])
    idx = torch.tensor(kept, dtype=torch.int64)
    masks = labels[None, :] == torch.arange(len(kept))[:, None]
    new_parent = torch.tensor([-1 if k == root else kept_ancestor(k) for k in kept])
    joint_type = item["part_type"][idx].clone()
    joint_type[new_parent < 0] = _FIXED
    return labels, PartTargets(
        masks=masks,
        parent=new_parent,
        joint_type=joint_type,
        axis=item["part_axis"][idx],
        pivot=item["part_pivot"][idx],
        limits=item["part_limits"][idx],
        part_class=item["part_class"][idx],
    )


def flip_x(points, normals, parts: PartTargets):
    """Mirror an object in x. Axes of angular joints are pseudo-vectors: they
    flip as ``-Mx a`` so that the limits (angles) stay as they are."""
    m = torch.tensor([-1.0, 1.0, 1.0])
    angular = (parts.joint_type == _REVOLUTE) | (parts.joint_type == _CONTINUOUS)
    axis = parts.axis * m
    axis = torch.where(angular[:, None], -axis, axis)
    return points * m, normals * m, replace(parts, axis=axis, pivot=parts.pivot * m)


class TrainingSet(Dataset):
    """A :class:`~objectrec.data.dataset.ShardDataset` as training examples.

    Each item: (points (M, 3), normals (M, 3), labels (M,), category index,
    :class:`PartTargets`), with ``points`` drawn at random from the item's
    points and, with ``flip``, mirrored in x half of the time (:func:`flip_x`).
    """

    def __init__(
        self, shards, points: int, flip: bool, categories: Sequence[str], seed: int = 0
    ) -> None:
        self.shards, self.points, self.flip = shards, points, flip
        self.categories = {c: k for k, c in enumerate(categories)}
        self.rng = np.random.default_rng(seed)

    def __len__(self) -> int:
        return len(self.shards)

    def __getitem__(self, i: int):
        item = self.shards[i]
        labels, parts = rigid_parts(item)
        M = len(labels)
        take = torch.from_numpy(self.rng.choice(M, size=min(self.points, M), replace=False))
        points, normals = item["points"][take], item["normals"][take]
        parts = replace(parts, masks=parts.masks[:, take])
        if self.flip and self.rng.random() < 0.5:
            points, normals, parts = flip_x(points, normals, parts)
        return points, normals, labels[take], self.categories.get(item["category"], -1), parts


def collate_parts(items) -> Batch:
    """Stack :class:`TrainingSet` items into a :class:`Batch`."""
    points, normals, labels, category, parts = zip(*items, strict=True)
    return Batch(
        torch.stack(points), torch.stack(normals), torch.stack(labels),
        torch.tensor(category, dtype=torch.int64), tuple(parts),
    )  # fmt: skip
