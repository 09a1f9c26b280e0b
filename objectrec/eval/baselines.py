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
        plane = self._front_plane(mesh)
        panels = self._panels(mesh, plane) if plane is not None else []
        owner = self._owners(mesh, panels, plane)
        body_faces = np.flatnonzero(owner < 0)
        if len(body_faces) == 0:
            raise ReconstructionError(f"{self.name}: the whole mesh is front panels, no body")
        links = [Link("body", _submesh(mesh, body_faces), label="body")]
        joints = []
        for k, panel in enumerate(panels):
            hinge = self._hinge(mesh, panel, category)
            link, joint = _hinged_part(mesh, np.flatnonzero(owner == k), hinge, k)
            links.append(link)
            joints.append(joint)
        return ArticulatedObject(self.name, tuple(links), tuple(joints), category=category)

    def _slab_width(self, mesh: trimesh.Trimesh) -> float:
        """The thickness of the front slab: ``slab`` of the object's depth."""
        lo, hi = mesh.bounds
        return self.slab * max(float(hi[1] - lo[1]), 1e-9)

    def _front_plane(self, mesh: trimesh.Trimesh) -> float | None:
        """The depth (y) at which most front-facing (-Y) area lies, or None when
        no face faces the front."""
        facing = mesh.face_normals[:, 1] < -0.9
        if not facing.any():
            return None
        y = mesh.triangles_center[facing, 1]
        return _dominant_depth(y, mesh.area_faces[facing], self._slab_width(mesh))

    def _panels(self, mesh: trimesh.Trimesh, plane: float) -> list[np.ndarray]:
        """The panels on the front ``plane``: connected pieces of front-facing faces
        within the slab that hold at least ``min_area`` of its area (face indices
        each, ordered by their lowest face index)."""
        centres, areas = mesh.triangles_center, mesh.area_faces
        facing = mesh.face_normals[:, 1] < -0.9
        near = np.abs(centres[:, 1] - plane) < self._slab_width(mesh)
        front = np.flatnonzero(facing & near)
        total = float(areas[front].sum())
        pieces = trimesh.graph.connected_components(mesh.face_adjacency, nodes=front, min_len=1)
        panels = []
        for piece in sorted(pieces, key=lambda p: int(np.min(p))):
            piece = np.asarray(piece, dtype=np.int64)
            if areas[piece].sum() >= self.min_area * total:
                panels.append(piece)
        return panels

    def _owners(
        self, mesh: trimesh.Trimesh, panels: list[np.ndarray], plane: float | None
    ) -> np.ndarray:
        """(F,) int: for each face the index of the panel whose part it joins, or -1
        for the body. A panel's part is its faces and the faces in front of the
        slab within its x-z extent (handles); an earlier panel claims first."""
        owner = np.full(len(mesh.faces), -1, dtype=np.int64)
        for k, piece in enumerate(panels):
            owner[piece] = k
        if plane is None:
            return owner
        centres = mesh.triangles_center
        ahead = np.flatnonzero((owner < 0) & (centres[:, 1] < plane - self._slab_width(mesh)))
        for k, piece in enumerate(panels):
            plo, phi = _face_bounds(mesh, piece)
            inside = (
                (centres[ahead, 0] >= plo[0])
                & (centres[ahead, 0] <= phi[0])
                & (centres[ahead, 2] >= plo[2])
                & (centres[ahead, 2] <= phi[2])
            )
            owner[ahead[inside & (owner[ahead] < 0)]] = k
        return owner

    def _hinge(self, mesh: trimesh.Trimesh, panel: np.ndarray, category: str | None) -> _Hinge:
        """The joint of ``panel`` (face indices): a flap, a drawer or a door, as the
        class doc says."""
        lo, hi = mesh.bounds
        depth = max(float(hi[1] - lo[1]), 1e-9)
        plo, phi = _face_bounds(mesh, panel)
        width, height = phi[0] - plo[0], phi[2] - plo[2]
        tall = height > self.flap_height * float(hi[2] - lo[2])
        if tall and (width > height or category in self.flap_categories):
            # rotating about +X turns the top edge towards -Y: the flap opens outwards
            pivot = np.array([(plo[0] + phi[0]) / 2, plo[1], plo[2]])
            return _Hinge("flap", JointType.REVOLUTE, pivot, (1.0, 0.0, 0.0), (0.0, np.pi / 2))
        if width > height:
            limits = (0.0, self.drawer_travel * depth)
            return _Hinge("drawer", JointType.PRISMATIC, (plo + phi) / 2, (0.0, -1.0, 0.0), limits)
        centre_x = float((lo[0] + hi[0]) / 2)
        left = abs(plo[0] - centre_x) > abs(phi[0] - centre_x)
        x = plo[0] if left else phi[0]
        pivot = np.array([x, plo[1], (plo[2] + phi[2]) / 2])
        # a left hinge opens outwards (towards -Y) turning about -Z, a right one about +Z
        axis = (0.0, 0.0, -1.0 if left else 1.0)
        return _Hinge("door", JointType.REVOLUTE, pivot, axis, (0.0, np.pi / 2))


@dataclass(frozen=True, eq=False)
class _Hinge:
    """How one front panel moves relative to the body."""

    label: str
    """``flap``, ``drawer`` or ``door``."""
    type: JointType
    pivot: np.ndarray
    """(3,) the joint origin, in the mesh's frame."""
    axis: tuple[float, float, float]
    limits: tuple[float, float]


def _hinged_part(
    mesh: trimesh.Trimesh, faces: np.ndarray, hinge: _Hinge, k: int
) -> tuple[Link, Joint]:
    """The link of panel ``k`` (its ``faces``, moved into the joint frame) and its
    joint to the body."""
    name = f"{hinge.label}_{k}"
    part = _submesh(mesh, faces)
    part.apply_translation(-hinge.pivot)
    origin = np.eye(4)
    origin[:3, 3] = hinge.pivot
    joint = Joint(f"{name}_joint", hinge.type, "body", name, origin, hinge.axis, hinge.limits)
    return Link(name, part, label=hinge.label), joint


def _face_bounds(mesh: trimesh.Trimesh, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The (3,) lower and upper corners of the box around ``faces``' vertices."""
    pts = mesh.vertices[mesh.faces[faces]].reshape(-1, 3)
    return pts.min(0), pts.max(0)


def _dominant_depth(y: np.ndarray, weight: np.ndarray, bin_width: float) -> float:
    """The y at which most of the weighted front-facing area lies (histogram mode)."""
    bins = max(1, int(np.ceil((y.max() - y.min()) / max(bin_width, 1e-9))))
    hist, edges = np.histogram(y, bins=bins, weights=weight)
    k = int(np.argmax(hist))
    sel = (y >= edges[k]) & (y <= edges[k + 1])
    return float(np.average(y[sel], weights=weight[sel]))


def _submesh(mesh: trimesh.Trimesh, faces: np.ndarray) -> trimesh.Trimesh:
    return mesh.submesh([faces], append=True, repair=False)
