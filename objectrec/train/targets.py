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
import torch.nn.functional as F
from torch.utils.data import Dataset

__all__ = [
    "Batch", "PartTargets", "TrainingSet", "collate_parts", "flip_x", "perturb_masks",
    "rigid_parts", "roll_y", "stretch_xyz",
]  # fmt: skip

_FIXED, _REVOLUTE, _PRISMATIC, _CONTINUOUS = range(4)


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


def roll_y(points, normals, parts: PartTargets, quarters: int):
    """Turn an object by ``quarters`` x 90 degrees about the front axis (y).

    A proper rotation: points, normals, pivots and every joint axis turn with
    it and the limits stay. The front still faces -y and the canonical frame
    (centred bounding box, longest side 1) is unchanged, but what was upright
    lies on its side: a door hinged at its left edge becomes one hinged at its
    top, so the motion has to be read from the part's geometry (where its
    handle is) rather than from which way is up.
    """
    c, s = [(1, 0), (0, 1), (-1, 0), (0, -1)][quarters % 4]
    R = torch.tensor([[c, 0, s], [0, 1, 0], [-s, 0, c]], dtype=points.dtype)
    rolled = replace(parts, axis=parts.axis @ R.T, pivot=parts.pivot @ R.T)
    return points @ R.T, normals @ R.T, rolled


def stretch_xyz(points, normals, parts: PartTargets, factors, extent):
    """Scale an object by ``factors`` (3,) along x, y and z, then back to longest side 1.

    ``extent`` (3,) is the object's size before (its canonical bounding box,
    centred on the origin, so the scaling keeps it centred). Normals map by
    the inverse transpose; a prismatic axis is a direction, ``S a``; an
    angular axis is a pseudo-vector, ``S⁻¹ a`` up to length (exact for axes
    along x, y or z, which the generators' are); pivots scale with the points
    and prismatic limits with the length of ``S a``; angles stay. The same
    proportions of a part then belong to other shapes of the whole, so a
    stretched kettle's lid still lifts off and its motion has to be read from
    the lid, not from the kettle's outline.
    """
    f = torch.as_tensor(factors, dtype=points.dtype)
    scale = 1.0 / float((torch.as_tensor(extent, dtype=points.dtype) * f).max())
    angular = (parts.joint_type == _REVOLUTE) | (parts.joint_type == _CONTINUOUS)
    stretched = parts.axis * f
    length = stretched.norm(dim=-1).clamp_min(1e-12)
    axis = torch.where(
        angular[:, None], F.normalize(parts.axis / f, dim=-1), stretched / length[:, None]
    )
    limits = torch.where(angular[:, None], parts.limits, parts.limits * (length * scale)[:, None])
    moved = replace(parts, axis=axis, pivot=parts.pivot * f * scale, limits=limits)
    return points * f * scale, F.normalize(normals / f, dim=-1), moved


def perturb_masks(
    masks: torch.Tensor,
    points: torch.Tensor,
    strength: float,
    generator: torch.Generator | None = None,
    blobs: int = 4,
) -> torch.Tensor:
    """Mask logits (B, Q, M) made as wrong as a network's on a structure it never saw.

    Each query gets its own strength u drawn uniformly from [0, ``strength``],
    so clean and badly wrong masks both occur. To its logits this adds
    ``blobs`` Gaussian bumps over the object's ``points`` (B, M, 3), each
    centred on a point drawn mostly from the query's own mask (probability
    σ(logit) + 0.05), of width 0.03-0.15 (the object's longest side is 1) and
    height uniform in ±8 u, plus one shift of the whole row drawn from
    N(0, (2 u)²): a part that bleeds into its neighbour, loses a corner or
    shrinks. 0 returns ``masks`` unchanged. Nothing here needs a gradient;
    the result is detached.
    """
    if strength <= 0:
        return masks
    B, Q, M = masks.shape
    masks, points = masks.detach().float(), points.detach().float()

    # every draw is made where ``generator`` lives (the training loop's is on
    # the CPU) and then moved to the masks' device
    def uniform(*shape: int) -> torch.Tensor:
        return torch.rand(shape, generator=generator).to(masks.device)

    weights = (masks.sigmoid() + 0.05).view(B * Q, M).cpu()
    centre = torch.multinomial(weights, blobs, replacement=True, generator=generator)
    centre = centre.view(B, Q * blobs)
    index = centre.to(points.device)[..., None].expand(-1, -1, 3)
    mu = points.gather(1, index).view(B, Q, blobs, 3)
    width = 0.03 + 0.12 * uniform(B, Q, blobs)
    u = strength * uniform(B, Q, 1)
    height = u * 8.0 * (2.0 * uniform(B, Q, blobs) - 1.0)
    d2 = (points[:, None, None] - mu[..., None, :]).square().sum(-1)  # (B, Q, blobs, M)
    bumps = (height[..., None] * torch.exp(-d2 / (2.0 * width[..., None] ** 2))).sum(2)
    shift = u * 2.0 * torch.randn((B, Q, 1), generator=generator).to(masks.device)
    return masks + bumps + shift


class TrainingSet(Dataset):
    """A :class:`~objectrec.data.dataset.ShardDataset` as training examples.

    Each item: (points (M, 3), normals (M, 3), labels (M,), category index,
    :class:`PartTargets`), with ``points`` drawn at random from the item's
    points, with ``flip``, a random mirror in x, with ``stretch`` S > 0 a
    scaling along each axis by its own factor drawn log-uniformly from
    [1 / (1 + S), 1 + S] (:func:`stretch_xyz`) and, with probability ``roll``,
    a quarter turn either way about y (:func:`roll_y`).
    """

    def __init__(
        self, shards, points: int, flip: bool, categories: Sequence[str], seed: int = 0,
        roll: float = 0.0, stretch: float = 0.0,
    ):  # fmt: skip
        if not 0.0 <= roll <= 1.0:
            raise ValueError(f"TrainingSet: roll must be a probability in [0, 1], got {roll}")
        if not stretch >= 0.0:
            raise ValueError(f"TrainingSet: stretch must be >= 0, got {stretch}")
        self.shards, self.points, self.flip, self.roll = shards, points, flip, roll
        self.stretch = stretch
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
        if self.stretch:
            bound = np.log1p(self.stretch)
            factors = np.exp(self.rng.uniform(-bound, bound, size=3))
            extent = (item["points"].amax(0) - item["points"].amin(0)).numpy()
            points, normals, parts = stretch_xyz(points, normals, parts, factors, extent)
        # drawn only when asked, so that runs without it see the data they always saw
        if self.roll and self.rng.random() < self.roll:
            points, normals, parts = roll_y(points, normals, parts, int(self.rng.choice([1, 3])))
        return points, normals, labels[take], self.categories.get(item["category"], -1), parts


def collate_parts(items) -> Batch:
    """Stack :class:`TrainingSet` items into a :class:`Batch`."""
    points, normals, labels, category, parts = zip(*items, strict=True)
    return Batch(
        torch.stack(points), torch.stack(normals), torch.stack(labels),
        torch.tensor(category, dtype=torch.int64), tuple(parts),
    )  # fmt: skip
