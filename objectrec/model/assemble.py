"""The parts back onto the input mesh: faces labelled, links and joints in the input frame."""

from __future__ import annotations

import numpy as np
import torch
import trimesh
from scipy.spatial import cKDTree

from assetio import ArticulatedObject, Joint, JointType, Link
from objectrec.protocol import (
    CONFIDENCE_KEY,
    POINT_LABELS_KEY,
    PREDICTED_CATEGORY_KEY,
    ResultMetadata,
)

from .predict import Prediction
from .surface import Frame

__all__ = ["assemble", "label_faces"]


def label_faces(mesh: trimesh.Trimesh, points: np.ndarray, labels: np.ndarray) -> np.ndarray:
    """Each face takes the label of the sample point nearest its centroid
    (searched on torch's threads: the same labels for any count)."""
    centroids = np.asarray(mesh.vertices, dtype=np.float64)[np.asarray(mesh.faces)].mean(axis=1)
    _, nearest = cKDTree(points).query(centroids, k=1, workers=torch.get_num_threads())
    return labels[nearest]


def _submesh(
    mesh: trimesh.Trimesh, faces: np.ndarray, origin: np.ndarray
) -> trimesh.Trimesh | None:
    """The ``faces`` of ``mesh`` with the vertices they use, in the input's order."""
    if len(faces) == 0:
        return None
    f = np.asarray(mesh.faces)[faces]
    used = np.zeros(len(mesh.vertices), dtype=bool)
    used[f.ravel()] = True
    index = np.cumsum(used) - 1  # a mask and a running count: np.unique's result, unsorted
    vertices = np.asarray(mesh.vertices, dtype=np.float64)[used] - origin
    return trimesh.Trimesh(vertices=vertices, faces=index[f], process=False)


def assemble(
    mesh: trimesh.Trimesh,
    frame: Frame,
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
