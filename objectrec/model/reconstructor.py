"""MonoArtReconstructor: one object's mesh in, an articulated object out.

``reconstruct(mesh)`` reads as its steps::

    frame = canonical_frame(mesh)                 # centre + scale, exact inverse
    sample = sample_surface(mesh, M, seed, share)  # points, normals, face ids
    pred = predict(model, frame.forward(points))  # one forward pass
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
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from assetio import ArticulatedObject, Joint, JointType, Link
from objectrec import sampling
from objectrec.protocol import ReconstructionError

from .checkpoint import DEFAULT_CHECKPOINT, CheckpointError, load_checkpoint, read_config
from .network import MonoArtNet
from .tree import build_tree

__all__ = [
    "MonoArtReconstructor", "Prediction", "ReconstructorConfig", "checkpoint_confidence",
    "split_components",
]  # fmt: skip

log = logging.getLogger(__name__)

PAPER_CONFIDENCE = 0.5
"""The paper's confidence threshold, for a checkpoint that records none."""

CHECKPOINT_ENV = "OBJECTREC_CHECKPOINT"
"""Environment variable naming the checkpoint folder a default-built reconstructor loads."""

POINT_LABELS_KEY = "point_labels"
"""Metadata key the evaluator reads per-point labels from (``objectrec.eval.matching``)."""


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


@torch.no_grad()
def predict(
    model: MonoArtNet, points: np.ndarray, normals: np.ndarray, amp: bool = False
) -> Prediction:
    """One forward pass on canonical points (M, 3) and normals (M, 3)."""
    device = next(model.parameters()).device
    p = torch.as_tensor(points, dtype=torch.float32, device=device)[None]
    n = torch.as_tensor(normals, dtype=torch.float32, device=device)[None]
    with torch.autocast(device.type, dtype=torch.bfloat16, enabled=amp):
        out = model(p, n)
    centre, span = out.limits[0, :, 0], out.limits[0, :, 1]
    limits = torch.stack([centre - span, centre + span], dim=-1)
    cats = model.cfg.categories
    return Prediction(
        masks=out.masks[0].float().cpu().numpy(),
        confidence=out.confidence[0].float().sigmoid().cpu().numpy(),
        joint_type=out.type_logits[0].argmax(-1).cpu().numpy(),
        fixed_logprob=out.type_logits[0].float().log_softmax(-1)[:, 0].cpu().numpy().astype(float),
        axis=out.axis[0].float().cpu().numpy().astype(np.float64),
        pivot=out.pivot[0].float().cpu().numpy().astype(np.float64),
        limits=limits.float().cpu().numpy().astype(np.float64),
        part_class=out.part_logits[0].argmax(-1).cpu().numpy(),
        parent_logits=out.parent_logits[0].float().cpu().numpy().astype(np.float64),
        centroids=out.centroids[0].float().cpu().numpy().astype(np.float64),
        category=cats[int(out.category_logits[0].argmax())],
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
    pred: Prediction, cfg: ReconstructorConfig
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(kept query ids (K,), parent (K,) into them, point labels (M,) into them).

    Queries with confidence >= ``cfg.confidence`` (None: the paper's 0.5) are
    kept; each point goes to the kept query with the largest mask logit if
    that logit is positive, else to the base (the tree's root). Parts with
    fewer than ``min_points`` points give them back and the tree is rebuilt.
    With no kept query the base is the most confident one.
    """
    threshold = PAPER_CONFIDENCE if cfg.confidence is None else cfg.confidence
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
        small = [k for k in range(len(kept)) if k != root and counts[k] < cfg.min_points]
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
    metadata = {
        "confidence": {names[k]: float(pred.confidence[q]) for k, q in enumerate(kept)},
        "predicted_category": pred.category,
        POINT_LABELS_KEY: {"points": points, "labels": point_labels},
    }
    return ArticulatedObject(
        "monoart",
        tuple(links),
        tuple(joints),
        category=category or pred.category,
        metadata=metadata,
    )


def checkpoint_confidence(folder: str | Path) -> float:
    """The confidence threshold recorded in ``folder/config.json`` (the paper's 0.5 if none).

    The confidence head is trained towards the IoU of its query's mask
    (quality focal loss), not towards the probability that the query is a
    part, so the threshold that keeps the right parts belongs to the network
    and is chosen on held-out data when it is trained.
    """
    path = Path(folder) / "config.json"
    value = read_config(folder).get("reconstructor", {}).get("confidence", PAPER_CONFIDENCE)
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not 0 <= value <= 1:
        raise CheckpointError(f"{path}: reconstructor.confidence must be in [0, 1], got {value!r}")
    return float(value)


class MonoArtReconstructor:
    """The trained network as a :class:`~objectrec.Reconstructor`.

    Args:
        checkpoint: a checkpoint folder (``config.json`` + ``model.safetensors``);
            default: ``$OBJECTREC_CHECKPOINT`` if set (so ``objectrec eval -r
            monoart`` can score any run), else the one shipped in
            ``objectrec/weights``.
        config: inference settings.
        device: torch device.
        **settings: :class:`ReconstructorConfig` fields that override
            ``config``'s (``objectrec eval -r monoart -O confidence=0.4``).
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
        if unknown := sorted(set(settings) - known):
            raise TypeError(
                f"MonoArtReconstructor: unknown settings {unknown} (known: {sorted(known)})"
            )
        self.config = dataclasses.replace(config or ReconstructorConfig(), **settings)
        if self.config.threads > 0:
            torch.set_num_threads(self.config.threads)
        checkpoint = checkpoint or os.environ.get(CHECKPOINT_ENV) or DEFAULT_CHECKPOINT
        self.model = load_checkpoint(checkpoint, device=device)
        if self.config.confidence is None:
            threshold = checkpoint_confidence(checkpoint)
            self.config = dataclasses.replace(self.config, confidence=threshold)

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
        pred = predict(self.model, canonical, normals, cfg.amp)
        pred, (kept, parent, point_labels) = split_components(
            pred, select_parts(pred, cfg), canonical, self.model.cfg.joint_types, cfg
        )
        face_labels = label_faces(mesh, points, point_labels)
        return assemble(
            mesh, frame, pred, kept, parent, face_labels, points, point_labels,
            self.model.cfg.part_classes, self.model.cfg.joint_types, category,
        )  # fmt: skip
