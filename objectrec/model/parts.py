"""Which queries become parts: confident ones in one tree, and one part per piece.

:func:`select_parts` keeps the confident queries, builds their tree and labels
the points; :func:`split_components` gives each separate piece of a
prismatic or continuous part (a row of buttons under one query) its own part.
"""

from __future__ import annotations

import dataclasses

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from assetio import JointType

from .predict import Prediction
from .settings import ReconstructorConfig
from .tree import build_tree

__all__ = ["SPLIT_TYPES", "select_parts", "split_components"]


def _tree(pred: Prediction, kept: np.ndarray) -> np.ndarray:
    """Parent (into ``kept``) of each kept query, -1 for the root: a single-root tree.

    Edge scores are log P(j | i) over the kept queries and the root candidate.
    Only the root part has a ``fixed`` joint in training, so the type head's
    log P(fixed | i) is added to the root column: two estimates of "i is the
    base" (a product of experts), which keeps a door from becoming the root.
    """
    cols = np.concatenate([kept, [pred.parent_logits.shape[1] - 1]])
    scores = pred.parent_logits[np.ix_(kept, cols)]
    scores = np.where(np.isfinite(scores), scores, -1e9)
    scores = scores - np.logaddexp.reduce(scores, axis=1, keepdims=True)
    scores[:, -1] += pred.fixed_logprob[kept]
    np.fill_diagonal(scores[:, : len(kept)], -np.inf)
    return build_tree(scores)


def select_parts(
    pred: Prediction, threshold: float, min_points: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(kept query ids (K,), parent (K,) into them, point labels (M,) into them).

    Queries with confidence >= ``threshold`` are kept; each point goes to the
    kept query with the largest mask logit if that logit is positive, else to
    the base (the tree's root). Parts with fewer than ``min_points`` points
    give them back and the tree is rebuilt. With no kept query the base is
    the most confident one.
    """
    kept = np.flatnonzero(pred.confidence >= threshold)
    if len(kept) == 0:
        kept = np.array([int(np.argmax(pred.confidence))])
    while True:
        parent = _tree(pred, kept)
        root = int(np.flatnonzero(parent < 0)[0])
        logits = pred.masks[kept]
        labels = logits.argmax(0)
        labels[logits.max(0) <= 0] = root
        counts = np.bincount(labels, minlength=len(kept))
        small = [k for k in range(len(kept)) if k != root and counts[k] < min_points]
        if not small:
            return kept, parent, labels
        kept = np.delete(kept, small)


SPLIT_TYPES = frozenset({JointType.PRISMATIC, JointType.CONTINUOUS})
"""Joint types whose parts :func:`split_components` splits: a row of buttons
pushes along one axis and a row of knobs turns about parallel axes through
their own centres, so each piece keeps its query's motion. A revolute part is
never split: two pieces of a door share its hinge, which moving a copy of the
joint to the second piece would get wrong."""


def _with_copies(pred: Prediction, source: np.ndarray, shift: np.ndarray) -> Prediction:
    """``pred`` with a copy of query ``source[r]`` appended for each r, its pivot
    and centroid moved by ``shift[r]`` (canonical frame); the copies' parent
    scores are their source's, and a copy cannot be its source's parent or child."""
    Q = len(pred.confidence)
    body, world = pred.parent_logits[:, :Q], pred.parent_logits[:, Q:]
    body = np.concatenate([body, body[:, source]], axis=1)
    body = np.concatenate([body, body[source]], axis=0)
    world = np.concatenate([world, world[source]], axis=0)
    copies = Q + np.arange(len(source))
    body[copies, source] = -np.inf
    body[source, copies] = -np.inf

    def extend(a: np.ndarray, add: np.ndarray | None = None) -> np.ndarray:
        rows = a[source] if add is None else a[source] + add
        return np.concatenate([a, rows], axis=0)

    return dataclasses.replace(
        pred,
        masks=extend(pred.masks), confidence=extend(pred.confidence),
        joint_type=extend(pred.joint_type), fixed_logprob=extend(pred.fixed_logprob),
        axis=extend(pred.axis), pivot=extend(pred.pivot, shift), limits=extend(pred.limits),
        part_class=extend(pred.part_class), parent_logits=np.concatenate([body, world], axis=1),
        centroids=extend(pred.centroids, shift),
    )  # fmt: skip


def _subtree(parent: np.ndarray, k: int) -> list[int]:
    """Part ``k`` and every part below it in the tree ``parent``."""
    out, frontier = [k], [k]
    while frontier:
        frontier = [int(c) for c in np.flatnonzero(np.isin(parent, frontier))]
        out += frontier
    return out


def split_components(
    pred: Prediction,
    parts: tuple[np.ndarray, np.ndarray, np.ndarray],
    points: np.ndarray,
    joint_types: tuple[str, ...],
    cfg: ReconstructorConfig,
) -> tuple[Prediction, tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """One part per separate piece of a prismatic or continuous query's points.

    A query's mask can cover a whole row of a keypad's buttons (the same
    motion, a few tri-plane cells apart). The points of each kept part are
    split into the pieces they form in the k-nearest-neighbour graph of all
    M canonical ``points``, keeping only edges between two points of that
    part or of the parts below it (which move with it) that are no longer
    than twice the median distance to the k-th neighbour. Every piece but
    the largest with at least ``cfg.split`` of the largest piece's points
    (and ``cfg.min_points``), and no longer than ``cfg.split_extent``,
    becomes a new part: it copies the query's type, axis, limits and class,
    hangs from the same parent, and has the pivot moved by its own
    centroid's offset from the part's. The largest piece
    keeps the query, its children and any smaller pieces. Returns the
    prediction with the copies appended as new queries and ``(kept, parent,
    labels)`` extended to them (the tree stays one tree: a copy is a leaf
    next to its source).
    """
    kept, parent, labels = parts
    candidates = [
        (k_part, q) for k_part, q in enumerate(kept)
        if parent[k_part] >= 0 and JointType(joint_types[int(pred.joint_type[q])]) in SPLIT_TYPES
    ]  # fmt: skip
    if cfg.split <= 0 or len(points) < 2 or not candidates:
        return pred, parts
    k = min(cfg.split_neighbours, len(points) - 1)
    dist, nearest = cKDTree(points).query(points, k=k + 1)
    i = np.repeat(np.arange(len(points)), k)
    j = nearest[:, 1:].ravel()
    # an edge longer than twice the typical k-th neighbour distance is a jump
    # across a gap, not a step along the surface
    near = dist[:, 1:].ravel() <= 2 * np.median(dist[:, -1])
    i, j = i[near], j[near]
    source, shift, members = [], [], []
    for k_part, q in candidates:
        # the part and what hangs from it move as one: a caster's two fork
        # prongs are one piece through the wheel between them
        moving = np.isin(labels, _subtree(parent, k_part))
        same = moving[i] & moving[j]
        graph = coo_matrix((np.ones(int(same.sum())), (i[same], j[same])), (len(points),) * 2)
        _, piece = connected_components(graph, directed=False)
        inside = np.flatnonzero(labels == k_part)
        ids, counts = np.unique(piece[inside], return_counts=True)
        floor = max(cfg.min_points, cfg.split * counts.max())
        order = np.argsort(-counts, kind="stable")
        big = ids[order][counts[order] >= floor]
        whole = points[inside].mean(0)
        for c in big[1:]:
            own = inside[piece[inside] == c]
            if np.ptp(points[own], axis=0).max() > cfg.split_extent:
                continue
            source.append(q)
            shift.append(points[own].mean(0) - whole)
            members.append((own, k_part))
    if not source:
        return pred, parts
    Q, K = len(pred.confidence), len(kept)
    labels = labels.copy()
    new_parent = [parent[k_part] for _, k_part in members]
    for r, (own, _) in enumerate(members):
        labels[own] = K + r
    kept = np.concatenate([kept, Q + np.arange(len(source))])
    parent = np.concatenate([parent, np.asarray(new_parent, dtype=parent.dtype)])
    pred = _with_copies(pred, np.asarray(source), np.asarray(shift))
    return pred, (kept, parent, labels)
