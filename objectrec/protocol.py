"""What a per-object reconstructor is: a mesh in, an articulated object out.

A reconstructor may describe its result in the returned object's
``metadata`` with these keys (:class:`ResultMetadata`; every key optional):

- ``"confidence"`` (:data:`CONFIDENCE_KEY`): ``{link name: float in [0, 1]}``,
  how sure it is of each part (``scenekit`` writes it to ``report.json``).
- ``"point_labels"`` (:data:`POINT_LABELS_KEY`): :class:`PointLabels`, the
  points it labelled and the link each belongs to (the evaluator scores
  part masks on them instead of re-labelling the link meshes).
- ``"predicted_category"`` (:data:`PREDICTED_CATEGORY_KEY`): the category it
  recognised, whatever category it was told.
- ``"cleaning"`` (:data:`CLEANING_KEY`): ``{what: count}`` of what it removed
  from the mesh before looking at it (duplicate vertices, zero-area faces,
  floaters; the result keeps every face of the input all the same).
- ``"refinement"`` (:data:`REFINEMENT_KEY`): per joint, what
  :func:`objectrec.refine.refine` changed and whether the joint is physically
  possible (``scenekit`` writes it to ``report.json``).
- ``"proposals"`` (:data:`PROPOSALS_KEY`): per geometric part proposal of
  :mod:`objectrec.proposals`, its kind, score, centre and what became of it.
"""

from __future__ import annotations

from typing import Protocol, TypedDict, runtime_checkable

import numpy as np
import trimesh

from assetio import ArticulatedObject

from .errors import ObjectrecError

__all__ = [
    "CLEANING_KEY",
    "CONFIDENCE_KEY",
    "POINT_LABELS_KEY",
    "PREDICTED_CATEGORY_KEY",
    "PROPOSALS_KEY",
    "REFINEMENT_KEY",
    "PointLabels",
    "ReconstructionError",
    "Reconstructor",
    "ResultMetadata",
]

CONFIDENCE_KEY = "confidence"
"""``metadata[CONFIDENCE_KEY]``: ``{link name: confidence in [0, 1]}``."""

POINT_LABELS_KEY = "point_labels"
"""``metadata[POINT_LABELS_KEY]``: a :class:`PointLabels`."""

PREDICTED_CATEGORY_KEY = "predicted_category"
"""``metadata[PREDICTED_CATEGORY_KEY]``: the category name the reconstructor recognised."""

CLEANING_KEY = "cleaning"
"""``metadata[CLEANING_KEY]``: ``{what: count}`` removed from the network's view of the mesh."""

REFINEMENT_KEY = "refinement"
"""``metadata[REFINEMENT_KEY]``: ``{joint name: report}`` of :func:`objectrec.refine.refine`."""

PROPOSALS_KEY = "proposals"
"""``metadata[PROPOSALS_KEY]``: a list of ``{kind, score, centre, verdict, link}`` per
proposal of :func:`objectrec.proposals.merge_proposals` (which gives the verdicts)."""


class PointLabels(TypedDict):
    """Labelled surface points of a result, in the input mesh's frame."""

    points: np.ndarray
    """(M, 3) float: points on (or, re-observed, within a cell of) the input mesh."""
    labels: np.ndarray
    """(M,) int: for each point, its link's index in ``ArticulatedObject.links``."""


class ResultMetadata(TypedDict, total=False):
    """The keys of a result's ``metadata`` that the pipeline and the evaluator read."""

    confidence: dict[str, float]
    point_labels: PointLabels
    predicted_category: str
    cleaning: dict[str, int]
    refinement: dict[str, dict]
    proposals: list[dict]


class ReconstructionError(ObjectrecError):
    """A mesh cannot be reconstructed; the message says what is wrong with it."""


@runtime_checkable
class Reconstructor(Protocol):
    """Anything that turns one object's static mesh into an articulated object.

    ``reconstruct`` receives the mesh in the object's own frame and returns an
    :class:`~assetio.ArticulatedObject` in that same frame (link meshes that
    together cover the input's faces), optionally described by the keys of
    :class:`ResultMetadata` in its ``metadata``. It raises
    :class:`ReconstructionError` for a mesh it cannot handle.
    """

    name: str

    def reconstruct(
        self, mesh: trimesh.Trimesh, *, category: str | None = None
    ) -> ArticulatedObject: ...
