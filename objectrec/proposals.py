"""Movable parts the surface shows by itself: knobs and buttons standing off a face.

A network misses small parts (a knob is a few dozen of its 4,096 points), but
the geometry shows them: a compact bump standing clear of a flat face. This
module finds such bumps on any mesh, scores them and merges them into a
reconstructor's result (the network is untouched):

1. :func:`sample`: the surface as ``points`` samples with normals, by area.
2. :func:`find_proposals`: per face direction of the object (its footprint
   laid square about +Z, :func:`objectrec.model.orient.level_angle`: the four
   sides and the top; nothing turns underneath), the *faces* are the heights
   where many samples facing that way lie (a histogram of heights, peaks
   holding :attr:`ProposalConfig.plane_share` of the samples). Samples more
   than :attr:`ProposalConfig.stand` cells in front of a face are grouped
   into pieces (a nearest-neighbour graph without jumps); a piece is a
   *proposal* when it is small (:attr:`ProposalConfig.max_extent`), not a
   sliver, not elongated (:attr:`ProposalConfig.handle_ratio`: an elongated
   one is a handle, which moves with whatever it is on), and its face shows
   on every side around it (it stands on the face, not at its edge). A
   piece as tall as :attr:`ProposalConfig.knob_ratio` of its width is a
   *knob*: continuous about the face's normal through its centre; a flatter
   one a *button*: prismatic into the face by half its height. Its score
   grows with how far it stands off (saturating at three cells beyond the
   threshold) and how round it is.
3. :func:`merge_proposals`: each proposal against the result's links (IoU
   over the samples, labelled by the result's own labelled points). One the
   result also sees (IoU >= :attr:`ProposalConfig.match_iou`, or a movable
   link at least half of which lies inside it: a fragment of it) raises that
   link's confidence (noisy-or with the proposal's score); one lying mostly
   on a movable link moves with it and is left alone. One lying mostly on
   the base becomes a new link, carved from the base's own faces (a door's
   mask spilling onto it keeps its share), if its motion passes
   :func:`objectrec.refine.sweep` against the object at rest (a knob turning
   half a turn, a button pressed in): every state within
   :class:`~objectrec.refine.RefineConfig`'s tolerance.

Every verdict is reported in the result's ``metadata["proposals"]``
(:data:`PROPOSALS_KEY`). The result keeps every face once: a new link's
faces leave its host.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np
import trimesh
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from assetio import ArticulatedObject, Joint, JointType, Link, forward_kinematics, link_meshes
from objectrec.model.orient import level_angle, rotation_z
from objectrec.protocol import CONFIDENCE_KEY, POINT_LABELS_KEY, PROPOSALS_KEY
from objectrec.refine import Occupancy, RefineConfig, sweep

__all__ = [
    "PROPOSALS_KEY",
    "Proposal",
    "ProposalConfig",
    "Surface",
    "find_proposals",
    "merge_proposals",
    "propose",
    "sample",
]


@dataclass(frozen=True)
class ProposalConfig:
    """How proposals are found and when one is added. Lengths in *cells*
    are in units of the object's longest side / :attr:`cells` (the
    resolution the network's view resolves)."""

    points: int = 16_384
    """Surface samples (a 5 cm knob on a 1 m cabinet gets about a dozen)."""
    cells: int = 96
    """Cells along the object's longest side: the unit of the lengths below."""
    facing_degrees: float = 20.0
    """A sample whose normal is within this angle of a direction faces it."""
    plane_share: float = 0.02
    """A face holds at least this share of all samples."""
    stand: float = 1.5
    """Cells a sample must stand in front of a face to belong to a bump."""
    max_height: float = 12.0
    """Cells: a bump stands off its face by at most this much."""
    max_extent: float = 0.12
    """A bump's footprint is at most this long (a share of the longest side)."""
    min_width: float = 2.0
    """Cells: a bump's footprint is at least this wide (not a sliver or a seam's lip)."""
    handle_ratio: float = 1.8
    """A footprint longer than this times its width is a handle, not proposed."""
    knob_ratio: float = 0.3
    """A bump standing off at least this share of its width is a knob, else a button."""
    ring: float = 3.0
    """Cells around a bump's footprint in which its face must show on every side."""
    flat_degrees: float = 5.0
    """... and be flat: its normals there at most this far from the face's direction
    on average (a handle on a pot's curved side is not a knob)."""
    min_points: int = 6
    """Samples a bump holds at least."""
    match_iou: float = 0.3
    """A link whose samples overlap a proposal's this much (IoU) is the same part."""
    turn: float = math.pi
    """A knob must turn this far (either way) to be added."""
    seed: int = 0


@dataclass(frozen=True, eq=False)
class Surface:
    """Samples of a mesh: ``points`` (N, 3), unit ``normals`` (N, 3), ``faces`` (N,)
    the face each lies on; the mesh's longest side ``size`` and its ``area``."""

    points: np.ndarray
    normals: np.ndarray
    faces: np.ndarray
    size: float
    area: float


@dataclass(frozen=True, eq=False)
class Proposal:
    """A candidate movable part, in the mesh's frame.

    ``members`` (P,) indices into the :class:`Surface`'s samples; ``joint``,
    ``axis`` (3,) unit (outward for a knob, inward for a button), ``pivot``
    (3,) on its face, ``limits`` as :class:`~assetio.Joint` takes them."""

    kind: str
    score: float
    members: np.ndarray
    joint: JointType
    axis: np.ndarray
    pivot: np.ndarray
    limits: tuple[float, float] | None = None


def sample(mesh: trimesh.Trimesh, cfg: ProposalConfig | None = None) -> Surface:
    """``cfg.points`` samples of ``mesh`` by area (seeded); only the sampled
    faces' corners are read, so a large mesh costs its face areas (which
    checking it already cached) and little more."""
    cfg = cfg or ProposalConfig()
    rng = np.random.default_rng(cfg.seed)
    area_faces = np.asarray(mesh.area_faces)
    cumulative = np.cumsum(area_faces)
    area = float(cumulative[-1])
    faces = np.searchsorted(cumulative, rng.random(cfg.points) * area, side="right")
    faces = np.minimum(faces, len(area_faces) - 1)
    vertices = np.asarray(mesh.vertices, dtype=np.float64)
    a, b, c = (vertices[np.asarray(mesh.faces)[faces, k]] for k in range(3))
    u, v = rng.random((2, cfg.points, 1))
    flip = (u + v) > 1.0
    u, v = np.where(flip, 1.0 - u, u), np.where(flip, 1.0 - v, v)
    points = a + u * (b - a) + v * (c - a)
    normals = np.cross(b - a, c - a)
    normals /= np.maximum(np.linalg.norm(normals, axis=1, keepdims=True), 1e-300)
    size = float(np.ptp(vertices, axis=0).max())
    return Surface(points, normals, faces, size, area)


def _directions(points: np.ndarray) -> np.ndarray:
    """(5, 3): the object's four sides (its footprint laid square) and the top."""
    frame = rotation_z(-level_angle(points[:: max(1, len(points) // 2048)]))
    x, y = frame[:, 0], frame[:, 1]
    return np.array([x, -x, y, -y, [0.0, 0.0, 1.0]])


def _faces_along(h: np.ndarray, facing: np.ndarray, cell: float, least: int) -> list[float]:
    """Heights of the faces along one direction: peaks of the histogram (half
    a cell per bin, smoothed over three) of the facing samples' heights
    holding at least ``least`` samples within a cell, each its samples' median."""
    hf = h[facing]
    if len(hf) < least:
        return []
    start, width = float(hf.min()) - cell, cell / 2
    counts = np.bincount(((hf - start) / width).astype(np.int64))
    edges = start + width * np.arange(len(counts) + 1)
    smooth = np.convolve(counts, np.ones(3), mode="same")
    padded = np.r_[-1.0, smooth, -1.0]
    peaks = np.flatnonzero((smooth >= least) & (smooth >= padded[:-2]) & (smooth > padded[2:]))
    heights = []
    for i in peaks:
        centre = 0.5 * (edges[i] + edges[i + 1])
        near = hf[np.abs(hf - centre) <= cell]
        heights.append(float(np.median(near)))
    return heights


def _basis(d: np.ndarray) -> np.ndarray:
    helper = np.array([0.0, 0.0, 1.0]) if abs(d[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
    u = np.cross(d, helper)
    u /= np.linalg.norm(u)
    return np.stack([u, np.cross(d, u)])


def _surrounded(face: tuple[np.ndarray, np.ndarray], centre: np.ndarray, radius: float,
                cell: float, cfg: ProposalConfig) -> bool:  # fmt: skip
    """Whether the face's samples (``face``: their (K, 2) places and (K,) normals'
    cosines to the face's direction) lie in all four quadrants of the ring
    :attr:`ProposalConfig.ring` cells wide around a footprint of ``radius``
    about ``centre``, and the face is flat there (their mean cosine within
    :attr:`ProposalConfig.flat_degrees`)."""
    places, cosines = face
    off = places - centre
    r = np.linalg.norm(off, axis=1)
    ring = (r >= radius) & (r <= radius + cfg.ring * cell)
    near = off[ring]
    if len(near) < 4:
        return False
    quadrant = (near[:, 0] >= 0).astype(int) * 2 + (near[:, 1] >= 0).astype(int)
    if len(np.unique(quadrant)) < 4:
        return False
    return float(cosines[ring].mean()) >= math.cos(math.radians(cfg.flat_degrees))


def find_proposals(surface: Surface, cfg: ProposalConfig | None = None) -> list[Proposal]:
    """Knobs and buttons on ``surface`` (see the module doc), best first."""
    cfg = cfg or ProposalConfig()
    pts, nrm = surface.points, surface.normals
    if len(pts) < 2 * cfg.min_points:
        return []
    cell = surface.size / cfg.cells
    cos = math.cos(math.radians(cfg.facing_degrees))
    least = max(cfg.min_points, int(cfg.plane_share * len(pts)))
    # neighbours: within 1.5 times the spacing of N samples spread evenly over
    # the area (a row of knobs a few centimetres apart stays a row of pieces)
    jump = 1.5 * math.sqrt(surface.area / len(pts))
    pairs = cKDTree(pts).query_pairs(jump, output_type="ndarray")
    found: list[Proposal] = []
    taken = np.zeros(len(pts), dtype=bool)
    for d in _directions(pts):
        h = pts @ d
        facing = nrm @ d >= cos
        basis = _basis(d)
        for h0 in _faces_along(h, facing, cell, least):
            ahead = (h > h0 + cfg.stand * cell) & (h <= h0 + cfg.max_height * cell) & ~taken
            if ahead.sum() < cfg.min_points:
                continue
            on_face = facing & (np.abs(h - h0) <= cell)
            face = (pts[on_face] @ basis.T, nrm[on_face] @ d)
            for members in _pieces(pairs, ahead, cfg.min_points):
                prop = _proposal(members, pts, h, h0, d, basis, face, cell, cfg)
                if prop is not None:
                    found.append(prop)
                    taken[members] = True
    return sorted(found, key=lambda p: -p.score)


def _pieces(pairs: np.ndarray, ahead: np.ndarray, least: int) -> list[np.ndarray]:
    """The connected pieces (index arrays) of the samples marked ``ahead``,
    linked by the neighbour ``pairs`` (E, 2) between two of them."""
    idx = np.flatnonzero(ahead)
    local = np.cumsum(ahead) - 1  # sample -> its place among idx
    edges = local[pairs[ahead[pairs[:, 0]] & ahead[pairs[:, 1]]]]
    n = len(idx)
    graph = coo_matrix((np.ones(len(edges)), (edges[:, 0], edges[:, 1])), (n, n))
    count, piece = connected_components(graph, directed=False)
    sizes = np.bincount(piece, minlength=count)
    return [idx[piece == c] for c in np.flatnonzero(sizes >= least)]


def _proposal(members, pts, h, h0, d, basis, face, cell, cfg) -> Proposal | None:
    flat = pts[members] @ basis.T
    longest = cfg.max_extent * cfg.cells * cell
    aligned = np.ptp(flat, axis=0)
    # cheap bounds first: the least-area rectangle is at least the aligned box's
    # longest side / sqrt(2) long and at most its shortest side wide
    if aligned.max() > math.sqrt(2.0) * longest or aligned.min() < cfg.min_width * cell:
        return None
    try:  # the footprint's least-area rectangle
        to_rect, extents = trimesh.bounds.oriented_bounds_2D(flat)
    except Exception:  # a degenerate (collinear) footprint
        return None
    length, width = float(max(extents)), float(min(extents))
    if length > longest or width < cfg.min_width * cell or length > cfg.handle_ratio * width:
        return None
    centre2 = (np.linalg.inv(to_rect) @ [0.0, 0.0, 1.0])[:2]  # the rectangle's centre
    if not _surrounded(face, centre2, 0.5 * length, cell, cfg):
        return None
    height = float(h[members].max() - h0)
    stand_off = np.clip((height / cell - cfg.stand) / 3.0, 0.0, 1.0)
    score = float(stand_off * width / length)
    pivot = centre2 @ basis + h0 * d
    if height >= cfg.knob_ratio * width:
        return Proposal("knob", score, members, JointType.CONTINUOUS, d.copy(), pivot)
    return Proposal("button", score, members, JointType.PRISMATIC, -d, pivot, (0.0, 0.5 * height))


def _sample_links(obj: ArticulatedObject, surface: Surface) -> np.ndarray:
    """(N,) each sample's link (index into ``obj.links``): that of the nearest of
    the result's labelled points, else of the nearest face centre of its links."""
    labelled = obj.metadata.get(POINT_LABELS_KEY)
    if labelled is not None and len(labelled["points"]):
        _, near = cKDTree(labelled["points"]).query(surface.points, k=1)
        return np.asarray(labelled["labels"])[near]
    rest = link_meshes(obj)
    index = {link.name: i for i, link in enumerate(obj.links)}
    centres = [np.asarray(m.triangles_center) for m in rest.values()]
    owner = np.concatenate([np.full(len(c), index[n]) for n, c in zip(rest, centres, strict=True)])
    _, near = cKDTree(np.concatenate(centres)).query(surface.points, k=1)
    return owner[near]


def _motion_passes(occupancy, part: trimesh.Trimesh, prop: Proposal, tol: float, turn: float,
                   rcfg: RefineConfig) -> bool:  # fmt: skip
    """Whether ``part`` moves through its proposal's motion, every state within
    ``tol`` of penetrating the object (:func:`objectrec.refine.sweep`)."""
    points, _ = trimesh.sample.sample_surface(part, rcfg.points, seed=rcfg.seed)
    dense, _ = trimesh.sample.sample_surface(part, 4 * rcfg.points, seed=rcfg.seed + 1)
    own = cKDTree(dense)
    fractions = np.arange(1, rcfg.steps + 1) / rcfg.steps
    if prop.joint is JointType.PRISMATIC:
        motions = [(JointType.PRISMATIC, prop.axis, prop.limits[1])]
    else:  # a knob turns either way
        motions = [(JointType.REVOLUTE, s * prop.axis, turn) for s in (1.0, -1.0)]
    for kind, axis, span in motions:
        depth = sweep(occupancy, own, points, kind, axis, prop.pivot, span, fractions, tol,
                      rcfg.share)  # fmt: skip
        if (depth > tol).any():
            return False
    return True


def merge_proposals(
    obj: ArticulatedObject,
    mesh: trimesh.Trimesh,
    surface: Surface,
    proposals: list[Proposal],
    cfg: ProposalConfig | None = None,
) -> ArticulatedObject:
    """``obj`` (at rest the same surface as ``mesh``, in its frame) with the
    proposals merged in (see the module doc), each reported in
    ``metadata["proposals"]`` with a verdict: ``matched`` (its link's
    confidence raised), ``on_part`` (it lies mostly on a movable link),
    ``no_faces``, ``immobile`` (its motion penetrates the object), or
    ``added`` (the new link's name in ``link``)."""
    cfg = cfg or ProposalConfig()
    rcfg = RefineConfig()
    tol = rcfg.tolerance * surface.size
    if not proposals:
        return dataclasses.replace(obj, metadata={**obj.metadata, PROPOSALS_KEY: []})
    links, joints = list(obj.links), list(obj.joints)
    root = links.index(obj.root)
    owner = _sample_links(obj, surface)
    confidence = dict(obj.metadata.get(CONFIDENCE_KEY, {}))
    labelled = obj.metadata.get(POINT_LABELS_KEY)
    labels = None if labelled is None else np.asarray(labelled["labels"]).copy()
    poses = forward_kinematics(obj)
    tree = cKDTree(surface.points)
    occupancy = None
    reports = []
    for prop in proposals:
        report = {
            "kind": prop.kind, "score": prop.score,
            "centre": [float(v) for v in surface.points[prop.members].mean(0)],
            "verdict": "", "link": None,
        }  # fmt: skip
        reports.append(report)
        inside = np.zeros(len(owner), dtype=bool)
        inside[prop.members] = True
        held = np.bincount(owner[prop.members], minlength=len(links))
        ious = []
        for j in range(len(links)):
            on = owner == j
            ious.append(0.0 if j == root else float((inside & on).sum() / (inside | on).sum()))
        best = int(np.argmax(ious))
        sizes = np.bincount(owner, minlength=len(links))
        within = held / np.maximum(sizes, 1)  # each link's share lying in the proposal
        within[root] = 0.0
        if ious[best] < cfg.match_iou and within.max() >= 0.5:
            best = int(np.argmax(within))  # the result sees it, as a fragment
        if ious[best] >= cfg.match_iou or within[best] >= 0.5:
            name = links[best].name
            c = float(confidence.get(name, 0.0))
            confidence[name] = 1.0 - (1.0 - c) * (1.0 - prop.score)
            report.update(verdict="matched", link=name)
            continue
        host = int(np.argmax(held))
        if host != root:
            report.update(verdict="on_part", link=links[host].name)
            continue
        part_faces, pose = _carve(links[root], poses[links[root].name], surface, tree, prop, cfg)
        if part_faces is None:
            report["verdict"] = "no_faces"
            continue
        part = _submesh(links[root].mesh, part_faces, pose)
        if occupancy is None:
            occupancy = Occupancy(mesh)
        if not _motion_passes(occupancy, part, prop, tol, cfg.turn, rcfg):
            report["verdict"] = "immobile"
            continue
        name = _unique(f"{prop.kind}_p{len(links)}", {link.name for link in links})
        links, joints = _add_link(links, joints, root, part_faces, pose, prop, name)
        owner[prop.members] = len(links) - 1
        confidence[name] = prop.score
        if labels is not None:
            _, near = tree.query(labelled["points"], k=1)
            labels[(labels == root) & inside[near]] = len(links) - 1
        report.update(verdict="added", link=name)
    metadata = {**obj.metadata, CONFIDENCE_KEY: confidence, PROPOSALS_KEY: reports}
    if labels is not None:
        metadata[POINT_LABELS_KEY] = {"points": labelled["points"], "labels": labels}
    return dataclasses.replace(obj, links=tuple(links), joints=tuple(joints), metadata=metadata)


def _carve(host: Link, pose: np.ndarray, surface: Surface, tree: cKDTree, prop: Proposal,
           cfg: ProposalConfig):  # fmt: skip
    """(faces of ``host``'s mesh that are the proposal's, ``pose``): a face is the
    proposal's when the sample nearest its centre is one of the proposal's."""
    if host.mesh is None:
        return None, pose
    centres = np.asarray(host.mesh.triangles_center) @ pose[:3, :3].T + pose[:3, 3]
    own = surface.points[prop.members]
    pad = 2.0 * surface.size / cfg.cells
    box = np.all((centres >= own.min(0) - pad) & (centres <= own.max(0) + pad), axis=1)
    candidates = np.flatnonzero(box)
    if not len(candidates):
        return None, pose
    _, near = tree.query(centres[candidates], k=1)
    mine = np.zeros(len(surface.points), dtype=bool)
    mine[prop.members] = True
    faces = candidates[mine[near]]
    if not len(faces) or len(faces) == len(host.mesh.faces):
        return None, pose
    return faces, pose


def _submesh(mesh: trimesh.Trimesh, faces: np.ndarray, pose: np.ndarray) -> trimesh.Trimesh:
    """``faces`` of ``mesh`` as a mesh of their own, placed by ``pose``."""
    f = np.asarray(mesh.faces)[faces]
    used, inverse = np.unique(f.ravel(), return_inverse=True)
    vertices = np.asarray(mesh.vertices, dtype=np.float64)[used] @ pose[:3, :3].T + pose[:3, 3]
    return trimesh.Trimesh(vertices=vertices, faces=inverse.reshape(-1, 3), process=False)


def _unique(name: str, taken: set[str]) -> str:
    out, k = name, 1
    while out in taken:
        out, k = f"{name}_{k}", k + 1
    return out


def _add_link(links, joints, root, faces, pose, prop: Proposal, name: str):
    """``links`` and ``joints`` with ``faces`` moved from link ``root`` to a new
    link ``name``, jointed to it by the proposal's motion; its frame has the
    root's orientation and sits at the proposal's pivot."""
    host = links[root]
    R, t = pose[:3, :3], pose[:3, 3]
    local_pivot = R.T @ (prop.pivot - t)
    keep = np.ones(len(host.mesh.faces), dtype=bool)
    keep[faces] = False
    identity = np.eye(4)
    rest = _submesh(host.mesh, np.flatnonzero(keep), identity)
    part = _submesh(host.mesh, faces, identity)
    part.vertices = np.asarray(part.vertices) - local_pivot
    links = list(links)
    links[root] = dataclasses.replace(host, mesh=rest)
    links.append(Link(name, part, label=prop.kind))
    origin = np.eye(4)
    origin[:3, 3] = local_pivot
    joint = Joint(f"joint_{name}", prop.joint, host.name, name, origin, R.T @ prop.axis,
                  prop.limits)  # fmt: skip
    return links, [*joints, joint]


def propose(
    obj: ArticulatedObject, mesh: trimesh.Trimesh, cfg: ProposalConfig | None = None
) -> ArticulatedObject:
    """:func:`merge_proposals` of :func:`find_proposals` on ``mesh``'s samples."""
    cfg = cfg or ProposalConfig()
    surface = sample(mesh, cfg)
    return merge_proposals(obj, mesh, surface, find_proposals(surface, cfg), cfg)
