"""Reference reconstructors that bracket what a real one should score.

- :class:`RigidBaseline` — the whole mesh as one fixed part: what a static
  reconstruction gives today (the floor a learned model has to beat).
- :class:`OracleBaseline` — the ground truth passed through, with its
  per-point labels: every metric at its best; it tests the evaluator itself.
  It is the one reconstructor that needs the truth, and says so with
  ``needs_ground_truth = True``: the evaluator then passes the sample as
  ``ground_truth=``.
- :class:`FrontPanelBaseline` — a geometric heuristic: flat panels on the
  front of the object become doors or drawers.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import trimesh

from assetio import ArticulatedObject, Joint, JointType, Link
from objectrec.protocol import ReconstructionError

from .matching import POINT_LABELS_KEY
from .samples import EvalSample

__all__ = ["FrontPanelBaseline", "OracleBaseline", "RigidBaseline"]


@dataclass(frozen=True)
class RigidBaseline:
    """The input mesh as a single fixed (root) part."""

    name: str = "rigid"

    def reconstruct(
        self, mesh: trimesh.Trimesh, *, category: str | None = None
    ) -> ArticulatedObject:
        if len(mesh.faces) == 0:
            raise ReconstructionError("rigid: the mesh has no faces")
        return ArticulatedObject(
            "rigid", (Link("body", mesh.copy(), label="body"),), (), category=category
        )


@dataclass(frozen=True)
class OracleBaseline:
    """The true object, with the observation's true point labels attached."""

    name: str = "oracle"
    needs_ground_truth: bool = True

    def reconstruct(
        self,
        mesh: trimesh.Trimesh,
        *,
        category: str | None = None,
        ground_truth: EvalSample | None = None,
    ) -> ArticulatedObject:
        if ground_truth is None:
            raise ReconstructionError("oracle: needs ground_truth= (an EvalSample)")
        gt = ground_truth.gt
        labels = {"points": ground_truth.points, "labels": ground_truth.labels}
        return ArticulatedObject(
            gt.name,
            gt.links,
            gt.joints,
            category=gt.category,
            metadata={**gt.metadata, POINT_LABELS_KEY: labels},
        )


@dataclass(frozen=True)
class FrontPanelBaseline:
    """Doors and drawers guessed from flat panels on the object's front.

    Assumes the canonical frame of :mod:`assetio.examples`: +Z up, the front
    facing -Y. The front plane is the depth (y) at which most front-facing
    area lies; faces within ``slab`` (a fraction of the object's depth) of it
    that face -Y, grouped into connected pieces, are panels; a panel with
    at least ``min_area`` of the front area becomes a part, together with the
    faces in front of it (handles). A panel taller than wide is a door hinged
    on its vertical edge farther from the centre; a wider one taller than
    ``flap_height`` of the object is a flap hinged on its bottom edge (as is
    any panel that tall on an object of a category in ``flap_categories``:
    oven and dishwasher doors); both open outwards by up to 90 degrees. Any other
    panel is a drawer (prismatic along -Y, up to ``drawer_travel`` of the
    depth). Everything else is the fixed body.
    """

    name: str = "front-panels"
    slab: float = 0.03
    min_area: float = 0.05
    drawer_travel: float = 0.6
    flap_height: float = 0.4
    flap_categories: tuple[str, ...] = ("Dishwasher", "Oven")

    def reconstruct(
        self, mesh: trimesh.Trimesh, *, category: str | None = None
    ) -> ArticulatedObject:
        if len(mesh.faces) == 0:
            raise ReconstructionError(f"{self.name}: the mesh has no faces")
        lo, hi = mesh.bounds
        depth = max(float(hi[1] - lo[1]), 1e-9)
        centres, normals, areas = mesh.triangles_center, mesh.face_normals, mesh.area_faces
        facing = normals[:, 1] < -0.9
        owner = np.full(len(mesh.faces), -1, dtype=np.int64)
        panels = []
        if facing.any():
            plane = _dominant_depth(centres[facing, 1], areas[facing], self.slab * depth)
            front = np.flatnonzero(facing & (np.abs(centres[:, 1] - plane) < self.slab * depth))
            total = float(areas[front].sum())
            pieces = trimesh.graph.connected_components(mesh.face_adjacency, nodes=front, min_len=1)
            for piece in sorted(pieces, key=lambda p: int(np.min(p))):
                piece = np.asarray(piece, dtype=np.int64)
                if areas[piece].sum() >= self.min_area * total:
                    owner[piece] = len(panels)
                    panels.append(piece)
            ahead = np.flatnonzero((owner < 0) & (centres[:, 1] < plane - self.slab * depth))
            for k, piece in enumerate(panels):
                pts = mesh.vertices[mesh.faces[piece]].reshape(-1, 3)
                plo, phi = pts.min(0), pts.max(0)
                inside = (
                    (centres[ahead, 0] >= plo[0])
                    & (centres[ahead, 0] <= phi[0])
                    & (centres[ahead, 2] >= plo[2])
                    & (centres[ahead, 2] <= phi[2])
                )
                owner[ahead[inside & (owner[ahead] < 0)]] = k
        body_faces = np.flatnonzero(owner < 0)
        if len(body_faces) == 0:
            raise ReconstructionError(f"{self.name}: the whole mesh is front panels, no body")
        links = [Link("body", _submesh(mesh, body_faces), label="body")]
        joints = []
        centre_x = float((lo[0] + hi[0]) / 2)
        for k in range(len(panels)):
            faces = np.flatnonzero(owner == k)
            pts = mesh.vertices[mesh.faces[panels[k]]].reshape(-1, 3)
            plo, phi = pts.min(0), pts.max(0)
            width, height = phi[0] - plo[0], phi[2] - plo[2]
            tall = height > self.flap_height * float(hi[2] - lo[2])
            if tall and (width > height or category in self.flap_categories):
                # rotating about +X turns the top edge towards -Y: the flap opens outwards
                pivot = np.array([(plo[0] + phi[0]) / 2, plo[1], plo[2]])
                joint_type, axis, limits, label = (
                    JointType.REVOLUTE,
                    (1.0, 0.0, 0.0),
                    (0.0, np.pi / 2),
                    "flap",
                )
            elif width > height:
                pivot = (plo + phi) / 2
                joint_type, axis, limits, label = (
                    JointType.PRISMATIC,
                    (0.0, -1.0, 0.0),
                    (0.0, self.drawer_travel * depth),
                    "drawer",
                )
            else:
                left = abs(plo[0] - centre_x) > abs(phi[0] - centre_x)
                x = plo[0] if left else phi[0]
                pivot = np.array([x, plo[1], (plo[2] + phi[2]) / 2])
                # a left hinge opens outwards (towards -Y) turning about -Z, a right one about +Z
                joint_type, axis, limits, label = (
                    JointType.REVOLUTE,
                    (0.0, 0.0, -1.0 if left else 1.0),
                    (0.0, np.pi / 2),
                    "door",
                )
            part = _submesh(mesh, faces)
            part.apply_translation(-pivot)
            origin = np.eye(4)
            origin[:3, 3] = pivot
            links.append(Link(f"{label}_{k}", part, label=label))
            joints.append(
                Joint(
                    f"{label}_{k}_joint", joint_type, "body", f"{label}_{k}", origin, axis, limits
                )
            )
        return ArticulatedObject(self.name, tuple(links), tuple(joints), category=category)


def _dominant_depth(y: np.ndarray, weight: np.ndarray, bin_width: float) -> float:
    """The y at which most of the weighted front-facing area lies (histogram mode)."""
    bins = max(1, int(np.ceil((y.max() - y.min()) / max(bin_width, 1e-9))))
    hist, edges = np.histogram(y, bins=bins, weights=weight)
    k = int(np.argmax(hist))
    sel = (y >= edges[k]) & (y <= edges[k + 1])
    return float(np.average(y[sel], weights=weight[sel]))


def _submesh(mesh: trimesh.Trimesh, faces: np.ndarray) -> trimesh.Trimesh:
    return mesh.submesh([faces], append=True, repair=False)
