"""The network on one object's points, as numpy: alone or with its mirror image.

:func:`predict` runs the network on the canonical points; with a
:class:`MirrorConfig` it also runs it on the mirror image in x and averages
the two (:func:`merge_mirrored`, queries matched by :func:`match_views`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch
from scipy.optimize import linear_sum_assignment
from scipy.special import expit

from assetio import JointType

from .network import MonoArtNet

__all__ = ["MIRROR", "MirrorConfig", "Prediction", "match_views", "merge_mirrored", "predict"]


@dataclass(frozen=True, eq=False)
class Prediction:
    """The network's output for one object, as numpy, canonical frame.

    masks (Q, M) logits; confidence (Q,) probabilities; joint_type (Q,) codes;
    fixed_logprob (Q,) log-probability of the type head for ``fixed``;
    axis, pivot (Q, 3); limits (Q, 2) lower/upper; part_class (Q,) codes;
    parent_logits (Q, Q + 1); centroids (Q, 3); category: predicted category
    name. Q is the network's query count, plus the copies
    :func:`~objectrec.model.parts.split_components` appends.
    """

    masks: np.ndarray
    confidence: np.ndarray
    joint_type: np.ndarray
    fixed_logprob: np.ndarray
    axis: np.ndarray
    pivot: np.ndarray
    limits: np.ndarray
    part_class: np.ndarray
    parent_logits: np.ndarray
    centroids: np.ndarray
    category: str


MIRROR = np.array([-1.0, 1.0, 1.0])
"""The mirror in x (left-right) that training augments with (``train.targets.flip_x``)."""


@dataclass(frozen=True, eq=False)
class _View:
    """One forward pass's output for one object, as numpy (probabilities as logs)."""

    masks: np.ndarray  # (Q, M) logits
    confidence: np.ndarray  # (Q,) probabilities
    type_logprob: np.ndarray  # (Q, T)
    axis: np.ndarray  # (Q, 3)
    pivot: np.ndarray  # (Q, 3)
    limits: np.ndarray  # (Q, 2) lower/upper
    part_logprob: np.ndarray  # (Q, N_c)
    parent_logprob: np.ndarray  # (Q, Q + 1), each row normalised
    centroids: np.ndarray  # (Q, 3)
    category_logprob: np.ndarray  # (K,)


def _views(out, count: int) -> list[_View]:
    type_logprob, axis, pivot, limits = out.joint_motion()
    centre, span = limits[..., 0], limits[..., 1]
    limits = torch.stack([centre - span, centre + span], dim=-1)

    def np64(t: torch.Tensor) -> np.ndarray:
        return t.float().cpu().numpy().astype(np.float64)

    return [
        _View(
            masks=np64(out.masks[b]),
            confidence=np64(out.confidence[b].float().sigmoid()),
            type_logprob=np64(type_logprob[b]),
            axis=np64(axis[b]),
            pivot=np64(pivot[b]),
            limits=np64(limits[b]),
            part_logprob=np64(out.part_logits[b].float().log_softmax(-1)),
            parent_logprob=np64(out.parent_logits[b].float().log_softmax(-1)),
            centroids=np64(out.centroids[b]),
            category_logprob=np64(out.category_logits[b].float().log_softmax(-1)),
        )
        for b in range(count)
    ]


def _mean_logprob(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """log((P_a + P_b) / 2): the mixture of two distributions given as logs."""
    return np.logaddexp(a, b) - np.log(2.0)


def match_views(a: _View, b: _View) -> tuple[np.ndarray, np.ndarray]:
    """(``perm``, ``dice``) (Q,) each: ``b``'s query ``perm[i]`` is matched to
    ``a``'s query i, their soft masks' Dice is ``dice[i]``. The assignment
    (``linear_sum_assignment``) of least total cost, the Dice distance between
    the soft masks (over the same M points) plus the difference of the
    confidences, so that a diffuse unconfident query cannot take a confident
    query's partner."""
    sa, sb = expit(a.masks), expit(b.masks)
    dice = 2 * sa @ sb.T / (sa.sum(1)[:, None] + sb.sum(1)[None] + 1e-9)
    cost = 1 - dice + np.abs(a.confidence[:, None] - b.confidence[None])
    rows, cols = linear_sum_assignment(cost)
    perm = np.empty(len(rows), dtype=int)
    perm[rows] = cols
    return perm, dice[rows, cols][np.argsort(rows)]


@dataclass(frozen=True)
class MirrorConfig:
    """When two matched queries of :func:`merge_mirrored` are averaged."""

    dice: float = 0.5
    """Pairs whose masks agree less (Dice) keep ``a``'s query as it is."""
    axis: float = 0.2
    """Axes further apart (radians, unsigned) keep ``a``'s motion."""
    pivot: float = 0.05
    """Pivots further apart (canonical units, the object's longest side 1) keep ``a``'s motion."""
    limits: float = 0.5
    """Ranges overlapping less (intersection over union) keep ``a``'s motion."""


def _range_iou(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Intersection over union of the ranges (Q, 2) lower/upper, row by row."""
    inter = np.minimum(a[:, 1], b[:, 1]) - np.maximum(a[:, 0], b[:, 0])
    union = np.maximum(a[:, 1], b[:, 1]) - np.minimum(a[:, 0], b[:, 0])
    return np.clip(inter, 0.0, None) / np.maximum(union, 1e-9)


def merge_mirrored(
    a: _View, b: _View, angular: np.ndarray, cfg: MirrorConfig = MirrorConfig()
) -> _View:
    """``a`` averaged with ``b``, the prediction for the same points mirrored
    by :data:`MIRROR`, matched to ``a`` (:func:`match_views`) and mapped back.

    ``angular`` (T,) marks the joint types whose axis is a pseudo-vector
    (mirrored as ``-MIRROR * axis``, so the limits stay; a prismatic axis is
    mirrored as ``MIRROR * axis``); the rule follows the mean type of each pair.
    An axis pointing against ``a``'s is reversed, with its limits, before the
    two are averaged. Where the two views disagree (``cfg``) ``a`` is kept: the
    masks, confidence and classes of a pair whose masks differ, and the motion
    (axis, pivot and limits together) of a pair whose motions differ. A
    suitcase looks the same mirrored, so its mirror image says the lid is
    hinged on the other side; the mean of the two hinges is on neither.
    """
    perm, dice = match_views(a, b)
    Q = len(perm)
    cols = np.concatenate([perm, [Q]])
    pair = dice >= cfg.dice
    both = pair[:, None]
    mixed = _mean_logprob(a.type_logprob, b.type_logprob[perm])
    type_logprob = np.where(both, mixed, a.type_logprob)
    is_angular = angular[type_logprob.argmax(-1)]
    axis_b = b.axis[perm] * MIRROR
    axis_b[is_angular] *= -1
    limits_b = b.limits[perm].copy()
    against = (axis_b * a.axis).sum(-1) < 0
    axis_b[against] *= -1
    limits_b[against] = -limits_b[against][:, ::-1]
    pivot_b = b.pivot[perm] * MIRROR
    cos = np.clip((axis_b * a.axis).sum(-1), -1.0, 1.0)
    agree = (
        pair
        & (np.arccos(cos) <= cfg.axis)
        & (~is_angular | (np.linalg.norm(pivot_b - a.pivot, axis=-1) <= cfg.pivot))
        & (_range_iou(a.limits, limits_b) >= cfg.limits)
    )[:, None]
    axis = a.axis + axis_b
    axis = axis / np.maximum(np.linalg.norm(axis, axis=-1, keepdims=True), 1e-9)

    def mean(x: np.ndarray, y: np.ndarray, where: np.ndarray = both) -> np.ndarray:
        return np.where(where, (x + y) / 2, x)

    rows = np.where(both, b.parent_logprob[np.ix_(perm, cols)], a.parent_logprob)
    parts = np.where(both, _mean_logprob(a.part_logprob, b.part_logprob[perm]), a.part_logprob)
    return _View(
        masks=mean(a.masks, b.masks[perm]),
        confidence=np.where(pair, (a.confidence + b.confidence[perm]) / 2, a.confidence),
        type_logprob=type_logprob,
        axis=np.where(agree, axis, a.axis),
        pivot=mean(a.pivot, pivot_b, agree),
        limits=mean(a.limits, limits_b, agree),
        part_logprob=parts,
        parent_logprob=_mean_logprob(a.parent_logprob, rows),
        centroids=mean(a.centroids, b.centroids[perm] * MIRROR),
        category_logprob=_mean_logprob(a.category_logprob, b.category_logprob),
    )


@torch.no_grad()
def predict(
    model: MonoArtNet,
    points: np.ndarray,
    normals: np.ndarray,
    amp: bool = False,
    mirror: MirrorConfig | None = None,
) -> Prediction:
    """The network on canonical points (M, 3) and normals (M, 3).

    With ``mirror``, the object and its mirror image in x go through in one
    batch of two and the two predictions are averaged (:func:`merge_mirrored`
    with these settings):
    training mirrors every other object, so both are predictions of the same
    parts, and their mean does not depend on which way the object faces.
    """
    device = next(model.parameters()).device
    p = torch.as_tensor(points, dtype=torch.float32, device=device)[None]
    n = torch.as_tensor(normals, dtype=torch.float32, device=device)[None]
    if mirror is not None:
        m = torch.as_tensor(MIRROR, dtype=torch.float32, device=device)
        p, n = torch.cat([p, p * m]), torch.cat([n, n * m])
    with torch.autocast(device.type, dtype=torch.bfloat16, enabled=amp):
        out = model(p, n)
    views = _views(out, len(p))
    view = views[0]
    if mirror is not None:
        angular = np.array([JointType(t).angular for t in model.cfg.joint_types])
        view = merge_mirrored(views[0], views[1], angular, mirror)
    return Prediction(
        masks=view.masks.astype(np.float32),
        confidence=view.confidence.astype(np.float32),
        joint_type=view.type_logprob.argmax(-1),
        fixed_logprob=view.type_logprob[:, 0],
        axis=view.axis,
        pivot=view.pivot,
        limits=view.limits,
        part_class=view.part_logprob.argmax(-1),
        parent_logits=view.parent_logprob,
        centroids=view.centroids,
        category=model.cfg.categories[int(view.category_logprob.argmax())],
    )
