"""MonoArtReconstructor: one object's mesh in, an articulated object out.

``reconstruct(mesh)`` reads as its steps::

    frame = canonical_frame(mesh)                 # centre + scale, exact inverse
    sample = sample_surface(mesh, M, seed, share)  # points, normals, face ids
    pred = predict(model, frame.forward(points), mirror)  # + its mirror image, merged
    parts = select_parts(pred, threshold)         # confident queries, tree, point labels
    pred, parts = split_components(pred, parts, ...)  # a row of buttons: one part each
    face_labels = label_faces(mesh, points, labels)
    return assemble(mesh, frame, parts, face_labels)

Every face of the input goes to exactly one link; link meshes keep the
input's vertices (shifted by their link frame's origin, which forward
kinematics at rest adds back), so the object at rest is the input mesh.
"""

from __future__ import annotations

import dataclasses
import logging
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
import trimesh
from scipy.optimize import linear_sum_assignment
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree
from scipy.special import expit

from assetio import ArticulatedObject, Joint, JointType, Link
from objectrec import sampling
from objectrec.protocol import (
    CONFIDENCE_KEY,
    POINT_LABELS_KEY,
    PREDICTED_CATEGORY_KEY,
    ReconstructionError,
    ResultMetadata,
)
from objectrec.registry import UnknownOption

from .checkpoint import DEFAULT_CHECKPOINT, CheckpointError, load_checkpoint, read_config
from .network import MonoArtNet
from .tree import build_tree

__all__ = [
    "RECORDED_OPTIONS", "MirrorConfig", "MonoArtReconstructor", "Prediction",
    "ReconstructorConfig", "checkpoint_confidence", "checkpoint_mirror", "recorded_options",
    "split_components",
]  # fmt: skip

log = logging.getLogger(__name__)

PAPER_CONFIDENCE = 0.5
"""The paper's confidence threshold, for a checkpoint that records none."""

CHECKPOINT_ENV = "OBJECTREC_CHECKPOINT"
"""Environment variable naming the checkpoint folder a default-built reconstructor loads."""


@dataclass(frozen=True)
class ReconstructorConfig:
    """Inference settings."""

    points: int | None = None
    """M surface points sampled (None: the checkpoint's ``ModelConfig.points``)."""
    confidence: float | None = None
    """Queries with a confidence below this are discarded. None: the threshold
    recorded with the checkpoint (``config.json``'s ``reconstructor.confidence``,
    chosen on the procedural val split), else 0.5 (the paper's)."""
    min_points: int = 4
    """A kept part with fewer points than this gives them back to the base (4,
    chosen on the procedural val split with the shipped checkpoint: 8 gives
    mIoU 0.886, 4 gives 0.888 and finds 37 of 88 buttons instead of 34)."""
    split: float = 0.25
    """A kept prismatic or continuous part whose points fall into separate
    pieces (connected through same-part neighbours) becomes one part per piece
    holding at least this share of its largest piece's points (and
    ``min_points``); 0 turns splitting off. See :func:`split_components`."""
    split_extent: float = 0.15
    """A piece split off is at most this long (its bounding box's longest
    side; the object's is 1): buttons and knobs, not fragments of a front."""
    split_neighbours: int = 8
    """k of the k-nearest-neighbour graph the pieces are connected in."""
    seed: int = 0
    """Seed of the surface sampling (the result is deterministic)."""
    threads: int = 0
    """torch CPU threads (0: leave torch's setting)."""
    amp: bool = False
    """Run the network under bf16 autocast."""
    mirror: bool | None = None
    """Average the predictions for the object and its mirror image in x
    (:func:`predict`, two objects through the network instead of one). None:
    as recorded with the checkpoint (``config.json``'s ``reconstructor.mirror``),
    else off."""


@dataclass(frozen=True)
class _Frame:
    """The similarity input frame -> canonical frame: ``(x - centre) / scale``."""

    centre: np.ndarray
    scale: float

    def forward(self, x: np.ndarray) -> np.ndarray:
        return (x - self.centre) / self.scale

    def inverse(self, x: np.ndarray) -> np.ndarray:
        return x * self.scale + self.centre


@dataclass(frozen=True, eq=False)
class Prediction:
    """The network's output for one object, as numpy, canonical frame.

    masks (Q, M) logits; confidence (Q,) probabilities; joint_type (Q,) codes;
    fixed_logprob (Q,) log-probability of the type head for ``fixed``;
    axis, pivot (Q, 3); limits (Q, 2) lower/upper; part_class (Q,) codes;
    parent_logits (Q, Q + 1); category: predicted category name. Q is the
    network's query count, plus the copies :func:`split_components` appends.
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


def _check_mesh(mesh: trimesh.Trimesh) -> None:
    if not isinstance(mesh, trimesh.Trimesh):
        raise ReconstructionError(f"monoart: expected a trimesh.Trimesh, got {type(mesh).__name__}")
    if len(mesh.faces) == 0 or len(mesh.vertices) == 0:
        raise ReconstructionError("monoart: the mesh is empty (no faces)")
    bad = int((~np.isfinite(np.asarray(mesh.vertices))).any(axis=1).sum())
    if bad:
        raise ReconstructionError(
            f"monoart: the mesh has {bad} vertices with non-finite coordinates"
        )
    faces = np.asarray(mesh.faces)
    if faces.min() < 0 or faces.max() >= len(mesh.vertices):
        raise ReconstructionError("monoart: the mesh has faces indexing missing vertices")
    extent = float(np.ptp(mesh.vertices[faces.ravel()], axis=0).max())
    if extent <= 1e-12:
        raise ReconstructionError("monoart: the mesh is degenerate (all faces collapse to a point)")
    if not float(mesh.area) > 1e-12 * extent**2:
        raise ReconstructionError("monoart: the mesh is degenerate (zero surface area)")


def canonical_frame(mesh: trimesh.Trimesh) -> _Frame:
    """Bounding-box centre at the origin, longest side 1 (the training data's frame)."""
    v = np.asarray(mesh.vertices, dtype=np.float64)[np.unique(np.asarray(mesh.faces))]
    lo, hi = v.min(0), v.max(0)
    return _Frame(centre=(lo + hi) / 2, scale=float((hi - lo).max()))


def sample_surface(mesh: trimesh.Trimesh, count: int, seed: int, crease_share: float = 0.0):
    """(points (M, 3), unit normals (M, 3), face index (M,)): by area, with
    ``crease_share`` of them drawn at creases (:func:`objectrec.sampling.sample_surface`)."""
    points, face = sampling.sample_surface(mesh, count, np.random.default_rng(seed), crease_share)
    normals = np.asarray(mesh.face_normals, dtype=np.float64)[face]
    return np.asarray(points, dtype=np.float64), normals, face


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


def label_faces(mesh: trimesh.Trimesh, points: np.ndarray, labels: np.ndarray) -> np.ndarray:
    """Each face takes the label of the sample point nearest its centroid."""
    _, nearest = cKDTree(points).query(np.asarray(mesh.triangles_center), k=1)
    return labels[nearest]


def _submesh(
    mesh: trimesh.Trimesh, faces: np.ndarray, origin: np.ndarray
) -> trimesh.Trimesh | None:
    if len(faces) == 0:
        return None
    f = np.asarray(mesh.faces)[faces]
    used, inverse = np.unique(f.ravel(), return_inverse=True)
    vertices = np.asarray(mesh.vertices, dtype=np.float64)[used] - origin
    return trimesh.Trimesh(vertices=vertices, faces=inverse.reshape(-1, 3), process=False)


def assemble(
    mesh: trimesh.Trimesh,
    frame: _Frame,
    pred: Prediction,
    kept: np.ndarray,
    parent: np.ndarray,
    face_labels: np.ndarray,
    points: np.ndarray,
    point_labels: np.ndarray,
    part_classes: tuple[str, ...],
    joint_types: tuple[str, ...],
    category: str | None,
) -> ArticulatedObject:
    """The :class:`ArticulatedObject` in the input frame, link k from query ``kept[k]``."""
    K = len(kept)
    root = int(np.flatnonzero(parent < 0)[0])
    labels = [part_classes[int(pred.part_class[q])] for q in kept]
    names = ["base" if k == root else f"{labels[k]}_{k}" for k in range(K)]
    types = [JointType(joint_types[int(pred.joint_type[q])]) for q in kept]
    origin = np.zeros((K, 3))
    for k, q in enumerate(kept):
        if k == root:
            continue
        if types[k].angular:
            origin[k] = frame.inverse(pred.pivot[q])
        else:
            # a prismatic or fixed joint has no pivot: the frame sits at the part's centroid
            inside = point_labels == k
            origin[k] = points[inside].mean(0) if inside.any() else frame.inverse(pred.centroids[q])
    links = []
    for k in range(K):
        part = _submesh(mesh, np.flatnonzero(face_labels == k), origin[k])
        links.append(Link(names[k], part, label=labels[k]))
    joints = []
    for k, q in enumerate(kept):
        if k == root:
            continue
        j = int(parent[k])
        T = np.eye(4)
        T[:3, 3] = origin[k] - origin[j]
        limits = None
        if types[k].limited:
            lo, hi = pred.limits[q]
            if types[k] is JointType.PRISMATIC:
                lo, hi = lo * frame.scale, hi * frame.scale
            limits = (min(float(lo), 0.0), max(float(hi), 0.0))
        axis = pred.axis[q] if np.linalg.norm(pred.axis[q]) > 1e-6 else np.array([0.0, 0.0, 1.0])
        joints.append(Joint(f"joint_{k}", types[k], names[j], names[k], T, axis, limits))
    metadata: ResultMetadata = {
        CONFIDENCE_KEY: {names[k]: float(pred.confidence[q]) for k, q in enumerate(kept)},
        PREDICTED_CATEGORY_KEY: pred.category,
        POINT_LABELS_KEY: {"points": points, "labels": point_labels},
    }
    return ArticulatedObject(
        "monoart",
        tuple(links),
        tuple(joints),
        category=category or pred.category,
        metadata=metadata,
    )


def _is_unit(v) -> bool:
    return not isinstance(v, bool) and isinstance(v, (int, float)) and 0 <= v <= 1


_RECORDED = {
    # option: (value when the checkpoint records none, what it must be, check)
    "confidence": (PAPER_CONFIDENCE, "in [0, 1]", _is_unit),
    "mirror": (False, "true or false", lambda v: isinstance(v, bool)),
}

RECORDED_OPTIONS: tuple[str, ...] = tuple(_RECORDED)
"""The options a checkpoint's ``config.json`` records for its reconstructor
(its ``reconstructor`` section), which a
:class:`ReconstructorConfig` leaves at None to mean "as recorded". They
belong to the network: the confidence head is trained towards the IoU of its
query's mask (quality focal loss), not towards the probability that the query
is a part, so the threshold that keeps the right parts is chosen on held-out
data when the network is trained; only a network trained on mirrored objects
predicts the same parts for an object and its mirror image. A warm start
(``objectrec train --init``) copies them, since they belong to the network it
continues."""


def recorded_options(
    folder: str | Path, config: ReconstructorConfig | None = None
) -> ReconstructorConfig:
    """``config`` with each of :data:`RECORDED_OPTIONS` it leaves at None read
    from ``folder/config.json``'s ``reconstructor`` section (if it records none:
    the paper's confidence 0.5, mirror off). The one place these are resolved;
    a recorded value of the wrong kind is a :class:`CheckpointError` naming the file."""
    config = config or ReconstructorConfig()
    missing = [key for key in RECORDED_OPTIONS if getattr(config, key) is None]
    if not missing:
        return config
    section = read_config(folder).get("reconstructor", {})
    resolved = {}
    for key in missing:
        default, expected, valid = _RECORDED[key]
        value = section.get(key, default)
        if not valid(value):
            path = Path(folder) / "config.json"
            raise CheckpointError(f"{path}: reconstructor.{key} must be {expected}, got {value!r}")
        resolved[key] = value
    return dataclasses.replace(config, **resolved)


def checkpoint_confidence(folder: str | Path) -> float:
    """The confidence threshold recorded with ``folder`` (:func:`recorded_options`)."""
    return float(recorded_options(folder).confidence)


def checkpoint_mirror(folder: str | Path) -> bool:
    """Whether ``folder`` records the mirror ensemble on (:func:`recorded_options`)."""
    return recorded_options(folder).mirror


class MonoArtReconstructor:
    """The trained network as an :class:`objectrec.Reconstructor`.

    Args:
        checkpoint: a checkpoint folder (``config.json`` + ``model.safetensors``);
            default: ``$OBJECTREC_CHECKPOINT`` if set (so ``objectrec eval -r
            monoart`` can score any run), else the one shipped in
            ``objectrec/weights``.
        config: inference settings; those left at None are the checkpoint's
            (:func:`recorded_options`), resolved here once.
        device: torch device the network runs on.
        **settings: :class:`ReconstructorConfig` fields that override
            ``config``'s (``objectrec eval -r monoart -O confidence=0.4``);
            any other name is an :class:`~objectrec.registry.UnknownOption`.
    """

    name = "monoart"

    def __init__(
        self,
        checkpoint: str | Path | None = None,
        config: ReconstructorConfig | None = None,
        device: str = "cpu",
        **settings,
    ) -> None:
        known = {f.name for f in dataclasses.fields(ReconstructorConfig)}
        if unknown := set(settings) - known:
            raise UnknownOption(self.name, unknown, known | {"checkpoint", "config", "device"})
        checkpoint = checkpoint or os.environ.get(CHECKPOINT_ENV) or DEFAULT_CHECKPOINT
        config = dataclasses.replace(config or ReconstructorConfig(), **settings)
        self.config = recorded_options(checkpoint, config)
        if self.config.threads > 0:
            torch.set_num_threads(self.config.threads)
        self.model = load_checkpoint(checkpoint, device=device)

    def reconstruct(
        self, mesh: trimesh.Trimesh, *, category: str | None = None
    ) -> ArticulatedObject:
        _check_mesh(mesh)
        cfg = self.config
        frame = canonical_frame(mesh)
        points, normals, _ = sample_surface(
            mesh, cfg.points or self.model.cfg.points, cfg.seed, self.model.cfg.crease_share
        )
        canonical = frame.forward(points)
        mirror = MirrorConfig() if cfg.mirror else None
        pred = predict(self.model, canonical, normals, cfg.amp, mirror)
        parts = select_parts(pred, cfg.confidence, cfg.min_points)
        pred, (kept, parent, point_labels) = split_components(
            pred, parts, canonical, self.model.cfg.joint_types, cfg
        )
        face_labels = label_faces(mesh, points, point_labels)
        return assemble(
            mesh, frame, pred, kept, parent, face_labels, points, point_labels,
            self.model.cfg.part_classes, self.model.cfg.joint_types, category,
        )  # fmt: skip
