"""What one evaluation needs of an object: its truth, what the reconstructor sees, labelled points.

An :class:`EvalSample` is built from a true :class:`~assetio.ArticulatedObject`
and its observation: the surface the reconstructor receives and points on
it labelled with the true link they lie on. :func:`observe` makes a plain
observation (the object's link surfaces at rest, concatenated, and area-uniform
samples on them, labelled by face); the data package's fused single-surface
observation is used instead where it exists (:mod:`.datasets`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import trimesh

from assetio import ArticulatedObject, articulate

__all__ = ["DEFAULT_OBSERVATION_POINTS", "EvalSample", "observe"]

DEFAULT_OBSERVATION_POINTS = 8192
"""Labelled points per observation: enough that a 1% part gets ~80 points."""


@dataclass(frozen=True, eq=False)
class EvalSample:
    """One object to evaluate on.

    Attributes:
        name: unique within its dataset.
        category: the object category (the table's rows), or None.
        gt: the true object, in the observation's frame.
        mesh: the surface handed to ``Reconstructor.reconstruct``.
        points: (M, 3) points on ``mesh``.
        labels: (M,) int, index into ``gt.links`` of each point's true link.
    """

    name: str
    category: str | None
    gt: ArticulatedObject
    mesh: trimesh.Trimesh
    points: np.ndarray
    labels: np.ndarray

    def __post_init__(self) -> None:
        points = np.asarray(self.points, dtype=np.float64)
        labels = np.asarray(self.labels, dtype=np.int64)
        if points.ndim != 2 or points.shape[1] != 3 or labels.shape != (len(points),):
            raise ValueError(
                f"sample {self.name!r}: points {points.shape} and labels {labels.shape} "
                "do not pair up"
            )
        if len(labels) and (labels.min() < 0 or labels.max() >= len(self.gt.links)):
            raise ValueError(f"sample {self.name!r}: labels must index gt.links")
        object.__setattr__(self, "points", points)
        object.__setattr__(self, "labels", labels)


def observe(
    obj: ArticulatedObject,
    *,
    n_points: int = DEFAULT_OBSERVATION_POINTS,
    seed: int = 0,
    name: str | None = None,
) -> EvalSample:
    """A plain observation of ``obj`` at rest: its concatenated link surfaces, labelled samples."""
    mesh = articulate(obj)
    points, faces = trimesh.sample.sample_surface(mesh, n_points, seed=seed)
    index = {link.name: i for i, link in enumerate(obj.links)}
    face_link = np.empty(len(mesh.faces), dtype=np.int64)
    for link_name, (start, stop) in mesh.metadata["link_faces"].items():
        face_link[start:stop] = index[link_name]
    return EvalSample(
        name=name or obj.name,
        category=obj.category,
        gt=obj,
        mesh=mesh,
        points=points,
        labels=face_link[faces],
    )
