"""The paper's evaluation protocol (Sec. 4.1) on one prediction and its truth.

:func:`evaluate_object` takes a predicted and a true
:class:`~assetio.ArticulatedObject` in one frame (the observation's), and the
observation's points with their true labels (index into ``gt.links``), and
returns an :class:`ObjectMetrics`:

1. both objects are cut into parts (:mod:`.parts`: rigid bodies, the root
   included and matched like any other part);
2. each observation point gets a predicted part (:mod:`.matching`), and
   predicted parts are matched one-to-one to true parts by Hungarian
   assignment on mask IoU; pairs with IoU 0 are no match;
3. kinematic scores over true parts; a *missed* true part (no match) is
   scored as the worst case: wrong type, axis error ``pi/2``, pivot error
   ``pivot_penalty``; *spurious* predicted parts (no match) are counted;
4. geometry scores over articulation states (:mod:`.geometry`).

Per true part ``g`` with matched predicted part ``p``:

- type: correct when ``type(p) == type(g)``; the root part's type is fixed.
  ``type_acc`` = correct / true parts (missed parts count as wrong, so a
  prediction cannot raise its accuracy by leaving parts out);
  ``type_acc_matched`` = correct / matched pairs (the accuracy over matched
  parts alone, as the paper words it);
- axis error, for ``g`` revolute, continuous or prismatic: the sign-free angle
  between the axes when ``p`` has one (any movable type), ``pi/2`` when ``p``
  is fixed or ``g`` is missed; ``axis_err`` is the mean over those parts;
- pivot error, for ``g`` revolute or continuous: the distance between the
  axis lines (normalised units) when ``p`` is revolute or continuous,
  ``pivot_penalty`` (default 1, the object's longest side) otherwise;
- IoU of the two masks (0 when missed); ``miou`` is the mean over true parts.

``axis_err_matched`` / ``pivot_err_matched`` are the same means over the
pairs where both joints define the quantity, without penalties.
Undefined means (no true part of the kind) are NaN.
True parts that no observation point touches (fully hidden inside the fused
surface) cannot be matched and are left out; ``n_unobserved`` counts them.
Likewise a predicted part that no observation point is assigned to is not
counted as spurious (it is hidden, like the true parts left out).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field

import numpy as np

from assetio import ArticulatedObject

from .geometry import geometry_scores, normalising_scale
from .kinematic import PARALLEL_TOL, axis_error, line_distance
from .matching import Matching, iou_matrix, match_parts, predicted_point_links
from .parts import Part, object_parts
from .penetration import swept_penetration

__all__ = ["MISSED", "EvalConfig", "ObjectMetrics", "PartScore", "evaluate_object"]

MISSED = "missed"
"""The predicted "type" of a true part that no predicted part matched."""


@dataclass(frozen=True)
class EvalConfig:
    """How objects are scored; defaults follow the paper where it says."""

    n_states: int = 6
    """Articulation states per object for CD and F-score (paper: 6)."""
    points: int = 10_000
    """Surface points sampled per object per state (paper: 100k). 10k is ~10x
    faster; its sampling floor (CD of a surface against itself resampled) is
    about 2e-4 for a cabinet with drawers, against 3e-5 at 100k."""
    fscore_tau: float = 0.05
    """F-score distance threshold, normalised units (paper: 0.05)."""
    merge_fixed: bool = True
    """Links joined by fixed joints form one part (see :mod:`.parts`)."""
    min_iou: float = 0.0
    """A matched pair needs IoU above this."""
    pivot_penalty: float = 1.0
    """Pivot error of a missed revolute/continuous part, or of one predicted
    with a non-angular joint (normalised units: the object's longest side)."""
    parallel_tol: float = PARALLEL_TOL
    """Axes with ``|a_p x a_g|`` below this use point-to-line pivot distance."""
    surface_samples: int = 20_000
    """Samples on the predicted surfaces for nearest-part point labelling."""
    seed: int = 0
    """Seed of every sampling, so that results are deterministic."""


@dataclass(frozen=True)
class PartScore:
    """The scores of one true part."""

    gt_part: str
    gt_type: str
    pred_part: str | None
    pred_type: str
    iou: float
    axis_err: float | None
    pivot_err: float | None
    gt_label: str | None = None
    """The semantic label of the true part's top link (None when it has none)."""


@dataclass(frozen=True)
class ObjectMetrics:
    """Every score of one prediction (see the module doc for the definitions)."""

    cd: float
    fscore: float
    type_acc: float
    axis_err: float
    pivot_err: float
    miou: float
    type_acc_matched: float
    axis_err_matched: float
    pivot_err_matched: float
    n_gt_parts: int
    n_pred_parts: int
    n_matched: int
    n_missed: int
    n_spurious: int
    n_unobserved: int
    cd_states: tuple[float, ...]
    fscore_states: tuple[float, ...]
    parts: tuple[PartScore, ...] = field(default_factory=tuple)
    n_pred_joints: int = 0
    """Movable joints of the prediction (:mod:`.penetration`)."""
    n_penetrating: int = 0
    """... of which move their part into the true base (swept penetration)."""

    def as_dict(self) -> dict:
        return asdict(self)


def _mean(values: list[float]) -> float:
    return float(np.mean(values)) if values else math.nan


@dataclass(frozen=True)
class _KinematicScores:
    """The means over true parts of step 3 (see the module doc)."""

    type_acc: float
    axis_err: float
    pivot_err: float
    miou: float
    type_acc_matched: float
    axis_err_matched: float
    pivot_err_matched: float


def evaluate_object(
    pred: ArticulatedObject,
    gt: ArticulatedObject,
    points: np.ndarray,
    labels: np.ndarray,
    config: EvalConfig = EvalConfig(),
) -> ObjectMetrics:
    """Score ``pred`` against ``gt``.

    Args:
        pred, gt: the predicted and true objects, in the same frame.
        points: (M, 3) observation points in that frame.
        labels: (M,) int, index into ``gt.links`` of the true link of each point.
    """
    points, labels = _checked_observation(points, labels, gt)
    # 1. parts
    gt_parts, gt_link_part = object_parts(gt, merge_fixed=config.merge_fixed)
    pred_parts, pred_link_part = object_parts(pred, merge_fixed=config.merge_fixed)
    gt_parts, gt_of_point, n_unobserved = _observed_parts(gt_parts, gt_link_part[labels])
    # 2. point labels and matching
    pred_links = predicted_point_links(
        pred, points, surface_samples=config.surface_samples, seed=config.seed
    )
    pred_of_point = pred_link_part[pred_links]
    matching = match_parts(
        iou_matrix(gt_of_point, pred_of_point, len(gt_parts), len(pred_parts)),
        min_iou=config.min_iou,
    )
    matches = _matches(matching, pred_parts, len(gt_parts))
    # 3. kinematic scores
    scale = normalising_scale(gt)
    scores = tuple(
        _score_part(gpart, ppart, iou, gt.links[gpart.links[0]].label, scale, config)
        for gpart, (ppart, iou) in zip(gt_parts, matches, strict=True)
    )
    kin = _kinematic_scores(gt_parts, [ppart for ppart, _ in matches], scores)
    # 4. geometry scores
    geo = geometry_scores(
        pred,
        gt,
        n_states=config.n_states,
        count=config.points,
        tau=config.fscore_tau,
        seed=config.seed,
    )
    # 5. physical plausibility: the predicted motions against the true base
    joints, penetrating = swept_penetration(
        pred, gt, scale, n_states=config.n_states, seed=config.seed
    )
    return ObjectMetrics(
        cd=geo.cd,
        fscore=geo.fscore,
        type_acc=kin.type_acc,
        axis_err=kin.axis_err,
        pivot_err=kin.pivot_err,
        miou=kin.miou,
        type_acc_matched=kin.type_acc_matched,
        axis_err_matched=kin.axis_err_matched,
        pivot_err_matched=kin.pivot_err_matched,
        n_gt_parts=len(gt_parts),
        n_pred_parts=len(pred_parts),
        n_matched=len(matching.pairs),
        n_missed=len(matching.missed),
        n_spurious=_visible_spurious(matching, pred_of_point, len(pred_parts)),
        n_unobserved=n_unobserved,
        cd_states=geo.cd_states,
        fscore_states=geo.fscore_states,
        parts=scores,
        n_pred_joints=joints,
        n_penetrating=penetrating,
    )


def _checked_observation(
    points: np.ndarray, labels: np.ndarray, gt: ArticulatedObject
) -> tuple[np.ndarray, np.ndarray]:
    """``points`` (M, 3) float64 and ``labels`` (M,) int64, or ValueError if they
    do not pair up or a label does not index ``gt.links``."""
    points = np.asarray(points, dtype=np.float64)
    labels = np.asarray(labels, dtype=np.int64)
    if points.ndim != 2 or points.shape[1] != 3 or labels.shape != (len(points),):
        raise ValueError(f"points {points.shape} and labels {labels.shape} do not pair up")
    if len(points) and (labels.min() < 0 or labels.max() >= len(gt.links)):
        raise ValueError(f"labels must index gt.links (0..{len(gt.links) - 1})")
    return points, labels


def _observed_parts(
    parts: list[Part], part_of_point: np.ndarray
) -> tuple[list[Part], np.ndarray, int]:
    """The true parts that some observation point touches, the points' part
    indices renumbered into that list (-1 stays -1), and how many were left out.

    Args:
        parts: the true parts.
        part_of_point: (M,) int, index into ``parts`` of each point's part, or -1.
    """
    observed = np.bincount(part_of_point[part_of_point >= 0], minlength=len(parts)) > 0
    keep = np.flatnonzero(observed)
    remap = np.full(len(parts) + 1, -1, dtype=np.int64)
    remap[keep] = np.arange(len(keep))
    part_of_point = remap[part_of_point]  # -1 stays -1 (index -1 hits the sentinel)
    return [parts[i] for i in keep], part_of_point, len(parts) - len(keep)


def _matches(
    matching: Matching, pred_parts: list[Part], n_gt: int
) -> list[tuple[Part | None, float]]:
    """For each true part, its matched predicted part and the pair's mask IoU,
    or ``(None, 0.0)`` when it is missed."""
    pairs = []
    for g in range(n_gt):
        p = matching.pred_of(g)
        pairs.append((pred_parts[p], float(matching.iou[g, p])) if p is not None else (None, 0.0))
    return pairs


def _score_part(
    gpart: Part,
    ppart: Part | None,
    iou: float,
    gt_label: str | None,
    scale: float,
    config: EvalConfig,
) -> PartScore:
    """The scores of true part ``gpart`` against its match ``ppart`` (None when
    missed), with the penalties of the module doc where a quantity is missing.

    Args:
        iou: the pair's mask IoU (0 when missed).
        scale: the normalising scale of the true object (pivot distances).
    """
    axis_err = pivot_err = None
    if gpart.type.movable:
        if ppart is not None and ppart.type.movable:
            axis_err = axis_error(ppart.axis, gpart.axis)
        else:
            axis_err = math.pi / 2
    if gpart.type.angular:
        if ppart is not None and ppart.type.angular:
            pivot_err = scale * line_distance(
                ppart.pivot,
                ppart.axis,
                gpart.pivot,
                gpart.axis,
                parallel_tol=config.parallel_tol,
            )
        else:
            pivot_err = config.pivot_penalty
    return PartScore(
        gt_part=gpart.name,
        gt_type=gpart.type.value,
        pred_part=ppart.name if ppart is not None else None,
        pred_type=ppart.type.value if ppart is not None else MISSED,
        iou=iou,
        axis_err=axis_err,
        pivot_err=pivot_err,
        gt_label=gt_label,
    )


def _kinematic_scores(
    gt_parts: list[Part], matches: list[Part | None], scores: tuple[PartScore, ...]
) -> _KinematicScores:
    """The means of the per-part ``scores`` over true parts, and over matched
    pairs without penalties.

    Args:
        gt_parts: the observed true parts.
        matches: the predicted part matched to each (None when missed).
        scores: the scores of each, from :func:`_score_part`.
    """
    matched = [
        (g, p, s) for g, p, s in zip(gt_parts, matches, scores, strict=True) if p is not None
    ]
    correct = [float(p.type is g.type) for g, p, _ in matched]
    n_gt = len(scores)
    return _KinematicScores(
        type_acc=sum(correct) / n_gt if n_gt else math.nan,
        axis_err=_mean([s.axis_err for s in scores if s.axis_err is not None]),
        pivot_err=_mean([s.pivot_err for s in scores if s.pivot_err is not None]),
        miou=_mean([s.iou for s in scores]),
        type_acc_matched=_mean(correct),
        axis_err_matched=_mean(
            [s.axis_err for g, p, s in matched if g.type.movable and p.type.movable]
        ),
        pivot_err_matched=_mean(
            [s.pivot_err for g, p, s in matched if g.type.angular and p.type.angular]
        ),
    )


def _visible_spurious(matching: Matching, pred_of_point: np.ndarray, n_pred: int) -> int:
    """Unmatched predicted parts that at least one observation point is assigned
    to (a hidden one is not counted, like the true parts left out).

    Args:
        pred_of_point: (M,) int, index of each point's predicted part, or -1.
    """
    size = np.bincount(pred_of_point[pred_of_point >= 0], minlength=n_pred)
    return sum(1 for p in matching.spurious if size[p] > 0)
