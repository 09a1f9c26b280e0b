"""What a single-image reconstructor would hand us: one fused outer surface.

A generator such as SAM 3D Objects outputs an object as *one* surface — no
interior faces, no gaps between a door and its frame, no separate parts. To
train on what the network will see, :func:`observe` turns an
:class:`~assetio.ArticulatedObject` at rest into that kind of surface and
labels it from the parts:

1. place the parts at rest in the canonical frame (bbox centre, longest side 1,
   +Z up), optionally turned about +Z;
2. sample each part's surface densely (points tagged with their link);
3. mark the grid points those samples fall on (the *shell*), close gaps by
   dilating it ``close_gaps`` cells, carve the outside from the grid's border
   (by straight rays along the axes) and give back the
   dilation to the outside: everything not reached is solid — inside a part,
   inside a gap too narrow to see into, or a cave no view sees;
4. extract the solid's boundary with marching cubes (watertight by
   construction), smooth it, and pull each vertex onto the nearest part
   surface within one cell (a thin panel keeps ``min_thickness``);
5. re-normalise the fused mesh to the canonical frame (what the reconstructor
   does to its input), sample ``points`` on it with normals, and give each
   point and face the link whose surface is nearest at rest.

Only the outer surface survives: a drawer's box, hidden inside the body, gets
no points; its front does.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, replace
from functools import cached_property

import numpy as np
import trimesh
from scipy import ndimage
from scipy.spatial import cKDTree

from assetio import ArticulatedObject, Inertial, link_meshes, scale_object
from assetio.transforms import axis_angle, make_transform

from ..sampling import sample_surface

__all__ = [
    "Observation",
    "ObservationConfig",
    "canonical_transform",
    "canonicalize",
    "decimate",
    "fuse",
    "observe",
    "transform_object",
]

log = logging.getLogger(__name__)

_MAX_SAMPLES = 3_000_000
"""Cap on the dense part samples, so a huge mesh cannot exhaust memory."""


@dataclass(frozen=True)
class ObservationConfig:
    """How to fuse and sample an object.

    Attributes:
        resolution: grid cells along the longest side of the object; the fused
            surface resolves details of about one cell (1/resolution).
        points: M, surface points sampled on the fused mesh.
        close_gaps: cells of dilation used to close gaps before the outside is
            flood-filled: gaps up to about ``2 * close_gaps`` cells wide are
            closed over (a door's clearance, a drawer's reveal).
        smooth: Taubin smoothing iterations on the marching-cubes surface
            (removes the staircase) before vertices are pulled onto the parts.
        min_thickness: in cells: vertices are pulled onto the part surface but
            stay ``min_thickness / 2`` off it, so a panel thinner than a cell
            keeps a front and a back.
        rotate: turn the object by a random angle about +Z before fusing.
        noise: standard deviation of Gaussian noise added to the points, in
            canonical units (the longest side is 1).
        decimate: target face count of the fused mesh (quadric decimation,
            needs ``fast-simplification``), or None to keep it as extracted.
        samples_per_cell: dense part samples per cell area (h^2) used for the
            shell, the pull onto the parts and the label transfer.
        crease_share: share of the points drawn at creases rather than by area
            (:func:`objectrec.sampling.sample_surface`); 0: by area alone.
    """

    resolution: int = 96
    points: int = 4096
    close_gaps: int = 1
    smooth: int = 4
    min_thickness: float = 0.25
    rotate: bool = False
    noise: float = 0.0
    decimate: int | None = None
    samples_per_cell: float = 4.0
    crease_share: float = 0.0

    def __post_init__(self) -> None:
        if not 0.0 <= self.crease_share < 1.0:
            raise ValueError(
                f"ObservationConfig.crease_share: must be in [0, 1), got {self.crease_share}"
            )
        if self.resolution < 8:
            raise ValueError(f"ObservationConfig.resolution: must be >= 8, got {self.resolution}")
        if self.points < 1:
            raise ValueError(f"ObservationConfig.points: must be >= 1, got {self.points}")
        if self.close_gaps < 0 or self.smooth < 0:
            raise ValueError("ObservationConfig.close_gaps and .smooth: must be >= 0")
        if self.noise < 0 or self.min_thickness < 0 or self.samples_per_cell <= 0:
            raise ValueError(
                "ObservationConfig.noise, .min_thickness: >= 0; .samples_per_cell: > 0"
            )
        if self.decimate is not None and self.decimate < 4:
            raise ValueError(f"ObservationConfig.decimate: must be >= 4, got {self.decimate}")


@dataclass(frozen=True, eq=False)
class Observation:
    """An object as the reconstructor sees it, with per-point part labels.

    Attributes:
        mesh: the fused outer surface, in the observation frame (canonical:
            bbox centre at the origin, longest side 1, +Z up).
        points: (M, 3) float32 surface points on ``mesh`` (noise included).
        normals: (M, 3) float32 unit outward normals at ``points``.
        labels: (M,) int64 index into ``obj.links`` of the part each point
            belongs to (the part whose surface is nearest at rest).
        face_labels: (F,) int64 the same for every face of ``mesh``.
        transform: (4, 4) similarity (uniform scale, rotation about +Z,
            translation) from the object's frame to the observation frame.
    """

    mesh: trimesh.Trimesh
    points: np.ndarray
    normals: np.ndarray
    labels: np.ndarray
    face_labels: np.ndarray
    transform: np.ndarray


# --- frames -----------------------------------------------------------------


def _bounds(meshes) -> np.ndarray:
    return np.array(
        [
            np.min([m.bounds[0] for m in meshes], axis=0),
            np.max([m.bounds[1] for m in meshes], axis=0),
        ]
    )


def canonical_transform(bounds: np.ndarray) -> np.ndarray:
    """(4, 4) similarity taking the box ``bounds`` (2, 3) to the canonical frame."""
    lo, hi = np.asarray(bounds, dtype=float)
    size = float(np.max(hi - lo))
    if not size > 0:
        raise ValueError(f"cannot normalise an object of size {size}")
    T = np.eye(4) / size
    T[3, 3] = 1.0
    T[:3, 3] = -(lo + hi) / 2.0 / size
    return T


def transform_object(obj: ArticulatedObject, T: np.ndarray) -> ArticulatedObject:
    """``obj`` mapped by the similarity ``T`` (uniform scale, rotation, translation).

    The scale is baked into the geometry (:func:`assetio.scale_object`); the
    rigid part moves the root link's geometry and its child joints' origins, so
    every link frame follows. Joint axes stay what they are in their own
    frames.
    """
    T = np.asarray(T, dtype=float)
    scale = float(np.cbrt(np.linalg.det(T[:3, :3])))
    rigid = make_transform(T[:3, :3] / scale, T[:3, 3])
    obj = scale_object(obj, scale)
    if np.allclose(rigid, np.eye(4)):
        return obj
    root = obj.root
    R = rigid[:3, :3]
    inertial = root.inertial
    if inertial is not None:
        inertial = Inertial(
            inertial.mass, rigid[:3, :3] @ inertial.com + rigid[:3, 3], R @ inertial.inertia @ R.T
        )
    moved_root = replace(
        root,
        mesh=None if root.mesh is None else root.mesh.copy().apply_transform(rigid),
        collision=None
        if root.collision is None
        else tuple(p.copy().apply_transform(rigid) for p in root.collision),
        inertial=inertial,
    )
    links = tuple(moved_root if link.name == root.name else link for link in obj.links)
    joints = tuple(
        replace(j, origin=rigid @ j.origin) if j.parent == root.name else j for j in obj.joints
    )
    return replace(obj, links=links, joints=joints)


def canonicalize(obj: ArticulatedObject) -> tuple[ArticulatedObject, np.ndarray]:
    """``obj`` at rest centred at its bbox centre with its longest side 1, and the (4, 4) map."""
    meshes = list(link_meshes(obj).values())
    if not meshes:
        raise ValueError(f"object {obj.name!r}: no link has a mesh")
    T = canonical_transform(_bounds(meshes))
    return transform_object(obj, T), T


# --- fusing -----------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class _Samples:
    points: np.ndarray  # (N, 3)
    normals: np.ndarray  # (N, 3) face normals (orientation not trusted)
    links: np.ndarray  # (N,) index of the link each sample lies on

    @cached_property
    def tree(self) -> cKDTree:
        return cKDTree(self.points, balanced_tree=False, compact_nodes=False)

    def nearest_link(self, points: np.ndarray) -> np.ndarray:
        """(K,) the link of the sample nearest each of ``points`` (K, 3)."""
        return self.links[self.tree.query(points, k=1)[1]]


def _a_face_of_each_vertex(mesh: trimesh.Trimesh) -> np.ndarray:
    """(V,) the last face each vertex is a corner of, -1 for none: trimesh's
    ``vertex_faces[:, 0]``, without building all of ``vertex_faces`` (0.07 s
    at 300k faces against 0.003 s), where no face repeats a vertex (trimesh
    then takes another path, kept)."""
    faces = np.asarray(mesh.faces)
    if (
        len(faces)
        and (
            (faces[:, 0] == faces[:, 1])
            | (faces[:, 1] == faces[:, 2])
            | (faces[:, 0] == faces[:, 2])
        ).any()
    ):
        return mesh.vertex_faces[:, 0]
    out = np.full(len(mesh.vertices), -1, dtype=np.int64)
    np.maximum.at(out, faces.ravel(), np.repeat(np.arange(len(faces)), 3))
    return out


def _sample_parts(meshes: list[trimesh.Trimesh], links: list[int], spacing: float, rng) -> _Samples:
    areas = np.array([max(m.area, 0.0) for m in meshes])
    counts = np.ceil(areas / spacing**2).astype(np.int64)
    total = int(counts.sum())
    if total > _MAX_SAMPLES:
        counts = np.ceil(counts * (_MAX_SAMPLES / total)).astype(np.int64)
    pts, nrm, lab = [], [], []
    for mesh, link, count in zip(meshes, links, counts, strict=True):
        # vertices too, so that triangles far smaller than a cell are not missed
        p, fi = trimesh.sample.sample_surface(mesh, int(count), seed=rng)
        vf = _a_face_of_each_vertex(mesh)
        keep = vf >= 0
        p = np.concatenate([p, mesh.vertices[keep]])
        fi = np.concatenate([fi, vf[keep]])
        pts.append(p)
        nrm.append(mesh.face_normals[fi])
        lab.append(np.full(len(p), link, dtype=np.int64))
    return _Samples(np.concatenate(pts), np.concatenate(nrm), np.concatenate(lab))


def _visible(wall: np.ndarray) -> np.ndarray:
    """Grid points a straight axis-aligned ray from the border reaches without crossing ``wall``."""
    seen = np.zeros_like(wall)
    for axis in range(3):
        seen |= ~np.logical_or.accumulate(wall, axis=axis)
        flipped = np.flip(wall, axis=axis)
        seen |= np.flip(~np.logical_or.accumulate(flipped, axis=axis), axis=axis)
    return seen


def _solid(shell: np.ndarray, close_gaps: int) -> np.ndarray:
    """Grid points that are not outside the (gap-closed) shell.

    Outside is only what a straight ray along one of the six axis directions
    reaches from the border, so a cave that is open only through a bent or
    narrow path (the space around a drawer, seen through a slit) is filled as
    an image-based reconstruction would fill it.
    """
    cross = ndimage.generate_binary_structure(3, 1)
    wall = ndimage.binary_dilation(shell, cross, iterations=close_gaps) if close_gaps else shell
    outside = _visible(wall)
    if close_gaps:
        outside = ndimage.binary_dilation(outside, cross, iterations=close_gaps) & ~shell
    return ~outside


def fuse(
    meshes: list[trimesh.Trimesh],
    resolution: int = 96,
    close_gaps: int = 1,
    smooth: int = 4,
    min_thickness: float = 0.25,
    samples_per_cell: float = 4.0,
    seed: int | np.random.Generator = 0,
    links: list[int] | None = None,
) -> tuple[trimesh.Trimesh, _Samples]:
    """One watertight outer surface around the union of ``meshes`` (see the module doc).

    Returns the fused mesh and the dense part samples (tagged with ``links[k]``
    for ``meshes[k]``) used to build it.
    """
    if not meshes:
        raise ValueError("fuse: no meshes")
    rng = np.random.default_rng(seed)
    links = list(range(len(meshes))) if links is None else list(links)
    lo, hi = _bounds(meshes)
    h = float(np.max(hi - lo)) / resolution
    if not h > 0:
        raise ValueError("fuse: the meshes have zero extent")
    samples = _sample_parts(meshes, links, h / np.sqrt(samples_per_cell), rng)

    pad = close_gaps + 2
    origin = lo - pad * h
    shape = np.ceil((hi - lo) / h).astype(int) + 1 + 2 * pad
    idx = np.clip(np.rint((samples.points - origin) / h).astype(np.int64), 0, shape - 1)
    shell = np.zeros(shape, dtype=bool)
    shell[idx[:, 0], idx[:, 1], idx[:, 2]] = True
    solid = _solid(shell, close_gaps)
    # samples deep inside the solid can be nearest to no point of the surface: drop them
    deep = ndimage.binary_erosion(solid, iterations=close_gaps + 3)
    near = ~deep[idx[:, 0], idx[:, 1], idx[:, 2]]
    samples = _Samples(samples.points[near], samples.normals[near], samples.links[near])

    from skimage.measure import marching_cubes  # scikit-image: an optional, light dependency

    verts, faces, _, _ = marching_cubes(solid.astype(np.float32), 0.5)
    mesh = trimesh.Trimesh(verts * h + origin, faces[:, ::-1], process=True)
    if mesh.volume < 0:
        mesh.invert()
    if smooth:
        trimesh.smoothing.filter_taubin(mesh, iterations=smooth)
    _pull_onto(mesh, samples, max_move=h, keep=0.5 * min_thickness * h)
    log.debug("fused %d meshes: %d faces at h=%.4g", len(meshes), len(mesh.faces), h)
    return mesh, samples


def _pull_onto(mesh: trimesh.Trimesh, samples: _Samples, max_move: float, keep: float) -> None:
    """Move each vertex along the nearest sample's normal onto its tangent plane.

    The vertex stops ``keep`` short of the plane and moves at most ``max_move``
    (a vertex over a closed gap has no surface near it and stays put).
    """
    dist, nearest = samples.tree.query(mesh.vertices, k=1, distance_upper_bound=2.0 * max_move)
    near = np.isfinite(dist)
    v = mesh.vertices.copy()
    n = samples.normals[nearest[near]]
    s = np.einsum("ij,ij->i", v[near] - samples.points[nearest[near]], n)
    step = np.sign(s) * np.clip(np.abs(s) - keep, 0.0, max_move)
    v[near] -= step[:, None] * n
    mesh.vertices = v


# --- the observation ----------------------------------------------------------


def observe(
    obj: ArticulatedObject,
    config: ObservationConfig | None = None,
    seed: int = 0,
) -> Observation:
    """The fused, labelled rest-state surface of ``obj`` (see the module doc).

    Deterministic for a given ``seed``. ``labels`` index ``obj.links``.
    """
    cfg = config or ObservationConfig()
    rng = np.random.default_rng(seed)
    rest = link_meshes(obj)
    if not rest:
        raise ValueError(f"object {obj.name!r}: no link has a mesh")
    names = [link.name for link in obj.links]
    links = [names.index(name) for name in rest]

    T = canonical_transform(_bounds(list(rest.values())))
    if cfg.rotate:
        T = make_transform(axis_angle([0.0, 0.0, 1.0], rng.uniform(0.0, 2.0 * np.pi))) @ T
    meshes = [m.apply_transform(T) for m in rest.values()]
    mesh, samples = fuse(
        meshes,
        resolution=cfg.resolution,
        close_gaps=cfg.close_gaps,
        smooth=cfg.smooth,
        min_thickness=cfg.min_thickness,
        samples_per_cell=cfg.samples_per_cell,
        seed=rng,
        links=links,
    )
    if cfg.decimate is not None and len(mesh.faces) > cfg.decimate:
        mesh = decimate(mesh, cfg.decimate)

    points, faces = sample_surface(mesh, cfg.points, rng, cfg.crease_share)
    labels = _nearest_part(points, samples, dict(zip(links, meshes, strict=True)))
    face_labels = samples.nearest_link(mesh.triangles_center)

    # the reconstructor normalises what it is given: do the same to the fused mesh
    N = canonical_transform(mesh.bounds)
    mesh.apply_transform(N)
    points = trimesh.transform_points(points, N)
    normals = mesh.face_normals[faces]
    T = N @ T
    if cfg.noise:
        points = points + rng.normal(0.0, cfg.noise, size=points.shape)
    return Observation(
        mesh=mesh,
        points=points.astype(np.float32),
        normals=normals.astype(np.float32),
        labels=labels.astype(np.int64),
        face_labels=face_labels.astype(np.int64),
        transform=T,
    )


def _nearest_part(
    points: np.ndarray, samples: _Samples, meshes: dict[int, trimesh.Trimesh], k: int = 8
) -> np.ndarray:
    """(K,) the link whose surface is nearest each point.

    The ``k`` nearest dense samples decide where they agree; where they come
    from several links (near a part boundary, where random samples are too
    sparse to be sure), the exact distance to each candidate link's triangles
    does.
    """
    k = min(k, len(samples.points))
    candidates = samples.links[samples.tree.query(points, k=k)[1].reshape(len(points), k)]
    labels = candidates[:, 0].copy()
    unsure = np.flatnonzero((candidates != candidates[:, :1]).any(axis=1))
    if len(unsure) == 0:
        return labels
    best = np.full(len(unsure), np.inf)
    for link in np.unique(candidates[unsure]):
        rows = unsure[(candidates[unsure] == link).any(axis=1)]
        dist = trimesh.proximity.closest_point(meshes[int(link)], points[rows])[1]
        pos = np.searchsorted(unsure, rows)
        closer = dist < best[pos]
        best[pos[closer]] = dist[closer]
        labels[rows[closer]] = link
    return labels


def decimate(mesh: trimesh.Trimesh, faces: int) -> trimesh.Trimesh:
    """``mesh`` simplified to about ``faces`` faces (quadric decimation)."""
    try:
        return mesh.simplify_quadric_decimation(face_count=faces)
    except ImportError as e:
        raise ImportError(
            "decimating a mesh needs fast-simplification: pip install fast-simplification"
        ) from e
