"""Per-point part masks and Hungarian matching of predicted to true parts.

Every observation point belongs to exactly one true part (its label) and to
exactly one predicted part, so a part's mask is the set of points carrying its
index and the masks of one object partition the points. A predicted part's
points are found in one of two ways:

1. the reconstructor labelled points itself: ``pred.metadata["point_labels"]``
   is a mapping with ``points`` (K, 3) and ``labels`` (K,) (indices into
   ``pred.links``); each observation point takes the label of the nearest of
   those points (exact when they are the observation points themselves);
2. otherwise each observation point goes to the predicted link whose rest
   surface is nearest. A dense, seeded sampling of every link's surface
   (``surface_samples`` in all, area-weighted, at least ``min_link_samples``
   per link, plus its vertices) decides the clear cases; where samples of
   another link lie within twice the sample spacing of the nearest one, the
   exact point-to-surface distance to each such link decides.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
import trimesh
from scipy.optimize import linear_sum_assignment
from scipy.spatial import cKDTree

from assetio import ArticulatedObject, forward_kinematics

from ..errors import ObjectrecError
from ..protocol import POINT_LABELS_KEY

__all__ = [
    "POINT_LABELS_KEY",
    "LabelError",
    "Matching",
    "iou_matrix",
    "match_parts",
    "predicted_point_links",
]


class LabelError(ObjectrecError, ValueError):
    """A reconstructor's explicit point labelling is malformed."""


def predicted_point_links(
    pred: ArticulatedObject,
    points: np.ndarray,
    *,
    surface_samples: int = 20_000,
    min_link_samples: int = 256,
    seed: int = 0,
) -> np.ndarray:
    """(M,) index into ``pred.links`` of the predicted link owning each of ``points`` (M, 3)."""
    points = np.asarray(points, dtype=np.float64)
    explicit = pred.metadata.get(POINT_LABELS_KEY)
    if explicit is not None:
        return _transfer_labels(pred, explicit, points)
    poses = forward_kinematics(pred)
    meshes = [
        (i, link.mesh.copy().apply_transform(poses[link.name]))
        for i, link in enumerate(pred.links)
        if link.mesh is not None
    ]
    if not meshes:
        raise LabelError(f"prediction {pred.name!r}: no link has a mesh")
    if len(meshes) == 1:
        return np.full(len(points), meshes[0][0], dtype=np.int64)
    areas = np.array([max(float(m.area), 0.0) for _, m in meshes])
    total = float(areas.sum())
    share = areas / total if total > 0 else np.full(len(meshes), 1.0 / len(meshes))
    clouds, owners = [], []
    for k, (_, mesh) in enumerate(meshes):
        count = max(min_link_samples, round(surface_samples * share[k]))
        samples = [np.asarray(mesh.vertices)]
        if mesh.area > 0:
            samples.append(trimesh.sample.sample_surface(mesh, count, seed=seed + k)[0])
        clouds.append(np.vstack(samples))
        owners.append(np.full(len(clouds[-1]), k, dtype=np.int64))
    cloud, owner = np.vstack(clouds), np.concatenate(owners)
    tree = cKDTree(cloud)
    d1, nearest = tree.query(points, k=1)
    label = owner[nearest]

    # Points where another link has a sample almost as near are decided by the exact
    # distance to each candidate link's surface (the sampling alone cannot resolve
    # parts closer together than its spacing, e.g. a drawer inside its cabinet).
    spacing = math.sqrt(total / max(surface_samples, 1)) if total > 0 else 0.0
    balls = tree.query_ball_point(points, d1 + 2.0 * spacing + 1e-12)
    lengths = np.fromiter((len(b) for b in balls), dtype=np.int64, count=len(balls))
    flat = np.fromiter((j for b in balls for j in b), dtype=np.int64, count=int(lengths.sum()))
    pairs = np.unique(np.repeat(np.arange(len(points)), lengths) * len(meshes) + owner[flat])
    pair_point, pair_link = pairs // len(meshes), pairs % len(meshes)
    ambiguous = np.bincount(pair_point, minlength=len(points)) > 1
    if ambiguous.any():
        rows = np.flatnonzero(ambiguous)
        row_of = np.full(len(points), -1, dtype=np.int64)
        row_of[rows] = np.arange(len(rows))
        dist = np.full((len(rows), len(meshes)), np.inf)
        keep = ambiguous[pair_point]
        for k in np.unique(pair_link[keep]):
            which = pair_point[keep & (pair_link == k)]
            _, d, _ = trimesh.proximity.closest_point(meshes[k][1], points[which])
            dist[row_of[which], k] = d
        label[rows] = np.argmin(dist, axis=1)
    return np.array([i for i, _ in meshes], dtype=np.int64)[label]


def _transfer_labels(pred: ArticulatedObject, explicit, points: np.ndarray) -> np.ndarray:
    where = f"prediction {pred.name!r}: metadata[{POINT_LABELS_KEY!r}]"
    if not isinstance(explicit, Mapping) or "points" not in explicit or "labels" not in explicit:
        raise LabelError(f"{where}: expected a mapping with 'points' (K, 3) and 'labels' (K,)")
    src = np.asarray(explicit["points"], dtype=np.float64)
    labels = np.asarray(explicit["labels"])
    if src.ndim != 2 or src.shape[1] != 3 or labels.shape != (len(src),) or len(src) == 0:
        raise LabelError(f"{where}: points {src.shape} and labels {labels.shape} do not pair up")
    if not np.issubdtype(labels.dtype, np.integer):
        raise LabelError(f"{where}: labels must be integers, got {labels.dtype}")
    if labels.min() < 0 or labels.max() >= len(pred.links):
        raise LabelError(f"{where}: labels must index pred.links (0..{len(pred.links) - 1})")
    _, nearest = cKDTree(src).query(points, k=1)
    return labels.astype(np.int64)[nearest]


def iou_matrix(gt: np.ndarray, pred: np.ndarray, n_gt: int, n_pred: int) -> np.ndarray:
    """(n_gt, n_pred) IoU of the point masks given by per-point part indices.

    ``gt`` and ``pred`` are (M,) ints in ``[0, n_gt)`` and ``[0, n_pred)``;
    points labelled -1 (no part) belong to no mask.
    """
    keep = (gt >= 0) & (pred >= 0)
    inter = np.bincount(gt[keep] * n_pred + pred[keep], minlength=n_gt * n_pred)
    inter = inter.reshape(n_gt, n_pred).astype(np.float64)
    size_g = np.bincount(gt[gt >= 0], minlength=n_gt).astype(np.float64)
    size_p = np.bincount(pred[pred >= 0], minlength=n_pred).astype(np.float64)
    union = size_g[:, None] + size_p[None, :] - inter
    return np.divide(inter, union, out=np.zeros_like(inter), where=union > 0)


@dataclass(frozen=True)
class Matching:
    """A one-to-one assignment of predicted parts to true parts.

    Attributes:
        pairs: ``(gt_index, pred_index)`` of matched parts, by ``gt_index``.
        missed: true parts with no predicted part.
        spurious: predicted parts with no true part.
        iou: (n_gt, n_pred) the IoU matrix it was computed from.
    """

    pairs: tuple[tuple[int, int], ...]
    missed: tuple[int, ...]
    spurious: tuple[int, ...]
    iou: np.ndarray

    def pred_of(self, gt_index: int) -> int | None:
        return dict(self.pairs).get(gt_index)


def match_parts(iou: np.ndarray, *, min_iou: float = 0.0) -> Matching:
    """Hungarian assignment maximising total IoU; a pair with IoU <= ``min_iou`` is no match."""
    n_gt, n_pred = iou.shape
    rows, cols = linear_sum_assignment(-iou) if iou.size else ([], [])
    pairs = tuple(
        sorted((int(r), int(c)) for r, c in zip(rows, cols, strict=True) if iou[r, c] > min_iou)
    )
    matched_g = {g for g, _ in pairs}
    matched_p = {p for _, p in pairs}
    return Matching(
        pairs=pairs,
        missed=tuple(g for g in range(n_gt) if g not in matched_g),
        spurious=tuple(p for p in range(n_pred) if p not in matched_p),
        iou=iou,
    )
