"""The surfaces an object can be observed as: one small function per mesher.

A user's mesh comes from some generator or scanner, never from our own
fuser. To measure how much that matters, each mesher turns a true
:class:`~assetio.ArticulatedObject` at rest into a different kind of surface,
as an :class:`~objectrec.data.observation.Observation` (the mesh, points on
it drawn by area, each point's and face's true link, the map from the
object's frame into the observation's frame):

=========  ===================================================================
name       surface
=========  ===================================================================
``fused``  :func:`objectrec.data.observation.observe`: one watertight outer
           surface, smoothed and pulled onto the parts (what training sees)
``plain``  the true link surfaces at rest, concatenated (interiors, overlaps
           and gaps included), in the object's own frame; labelled by face
``mc``     marching cubes of the object's occupancy (the fuser's solid) at
           1/128 of the longest side, no smoothing, no pull onto the parts:
           a staircase surface
``coarse`` ``fused`` at resolution 48, decimated to 4,000 faces
``noisy``  ``fused`` remeshed (each face subdivided into four, then decimated
           back to the fused face count), then every vertex moved by Gaussian
           noise of 0.5 % of the longest side
=========  ===================================================================

Labels follow the surface each mesher makes: ``fused`` and ``coarse`` label
as the fuser does, ``plain`` by the link each face belongs to, ``mc`` and
``noisy`` by the nearest true-part surface (dense samples of the parts in
the observation frame; exact triangle distances where those disagree). Every
mesher but ``plain`` returns its mesh normalised to the canonical frame (bbox
centre at the origin, longest side 1), as the reconstructor normalises its
input.

:func:`turn` turns an object (links, joint axes and origins) about +Z
through its bbox centre; observing the turned object turns truth and
observation together.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import numpy as np
import trimesh

from assetio import ArticulatedObject, articulate, link_meshes
from assetio.transforms import axis_angle, make_transform

from ..sampling import sample_surface
from .observation import (
    Observation,
    ObservationConfig,
    _bounds,
    _nearest_part,
    _sample_parts,
    _solid,
    canonical_transform,
    decimate,
    observe,
    transform_object,
)

__all__ = [
    "COARSE_FACES",
    "COARSE_RESOLUTION",
    "MC_RESOLUTION",
    "MESHERS",
    "NOISE_SIGMA",
    "coarse",
    "fused",
    "mc",
    "noisy",
    "plain",
    "turn",
]

MC_RESOLUTION = 128
"""``mc``: grid cells along the object's longest side."""
COARSE_RESOLUTION = 48
"""``coarse``: the fuser's resolution."""
COARSE_FACES = 4000
"""``coarse``: faces after decimation."""
NOISE_SIGMA = 0.005
"""``noisy``: vertex noise, as a share of the longest side."""

Mesher = Callable[[ArticulatedObject, ObservationConfig, int], Observation]


def fused(obj: ArticulatedObject, config: ObservationConfig, seed: int = 0) -> Observation:
    """The training fuser's observation (:func:`objectrec.data.observation.observe`)."""
    return observe(obj, config, seed=seed)


def plain(obj: ArticulatedObject, config: ObservationConfig, seed: int = 0) -> Observation:
    """The true link surfaces at rest, concatenated, in the object's frame; points by area.

    Each point takes the link of the face it lies on (``config``'s
    ``points`` alone is used).
    """
    mesh = articulate(obj)
    points, faces = trimesh.sample.sample_surface(mesh, config.points, seed=seed)
    index = {link.name: i for i, link in enumerate(obj.links)}
    face_labels = np.empty(len(mesh.faces), dtype=np.int64)
    for name, (start, stop) in mesh.metadata["link_faces"].items():
        face_labels[start:stop] = index[name]
    return Observation(
        mesh=mesh,
        points=points.astype(np.float32),
        normals=mesh.face_normals[faces].astype(np.float32),
        labels=face_labels[faces],
        face_labels=face_labels,
        transform=np.eye(4),
    )


def mc(obj: ArticulatedObject, config: ObservationConfig, seed: int = 0) -> Observation:
    """Marching cubes of the occupancy at 1/:data:`MC_RESOLUTION` of the longest side.

    The occupancy is the fuser's solid (the parts' shell, gaps of
    ``config.close_gaps`` cells closed, the outside carved along the axes);
    its boundary is extracted at level 0.5 and kept as it is: every vertex
    lies on the lattice or half-way along one of its edges (a staircase).
    """
    rng = np.random.default_rng(seed)
    rest, links = _rest(obj)
    T = canonical_transform(_bounds(list(rest.values())))
    meshes = [m.apply_transform(T) for m in rest.values()]
    lo, hi = _bounds(meshes)
    h = float(np.max(hi - lo)) / MC_RESOLUTION
    samples = _sample_parts(meshes, links, h / np.sqrt(config.samples_per_cell), rng)
    pad = config.close_gaps + 2
    origin = lo - pad * h
    shape = np.ceil((hi - lo) / h).astype(int) + 1 + 2 * pad
    idx = np.clip(np.rint((samples.points - origin) / h).astype(np.int64), 0, shape - 1)
    shell = np.zeros(shape, dtype=bool)
    shell[idx[:, 0], idx[:, 1], idx[:, 2]] = True

    from skimage.measure import marching_cubes

    verts, faces, _, _ = marching_cubes(_solid(shell, config.close_gaps).astype(np.float32), 0.5)
    mesh = trimesh.Trimesh(verts * h + origin, faces[:, ::-1], process=True)
    if mesh.volume < 0:
        mesh.invert()
    return _labelled(mesh, obj, T, config, rng)


def coarse(obj: ArticulatedObject, config: ObservationConfig, seed: int = 0) -> Observation:
    """``fused`` at resolution :data:`COARSE_RESOLUTION`, decimated to :data:`COARSE_FACES`."""
    cfg = dataclasses.replace(config, resolution=COARSE_RESOLUTION, decimate=COARSE_FACES)
    return observe(obj, cfg, seed=seed)


def noisy(obj: ArticulatedObject, config: ObservationConfig, seed: int = 0) -> Observation:
    """``fused``, remeshed, with Gaussian vertex noise of :data:`NOISE_SIGMA` of the longest side.

    The remesh subdivides every face into four and decimates back to the
    fused face count (quadric decimation, fast-simplification), so no vertex
    or edge of the fuser's surface survives; the noise comes last, so every
    vertex of the result is off that surface by about the stated sigma.
    """
    rng = np.random.default_rng(seed)
    obs = observe(obj, config, seed=seed)
    count = len(obs.mesh.faces)
    verts, faces = trimesh.remesh.subdivide(obs.mesh.vertices, obs.mesh.faces)
    mesh = decimate(trimesh.Trimesh(verts, faces, process=True), count)
    sigma = NOISE_SIGMA * float(np.max(mesh.extents))
    mesh = trimesh.Trimesh(
        mesh.vertices + rng.normal(0.0, sigma, size=mesh.vertices.shape), mesh.faces, process=False
    )
    return _labelled(mesh, obj, obs.transform, config, rng)


MESHERS: dict[str, Mesher] = {
    "fused": fused,
    "plain": plain,
    "mc": mc,
    "coarse": coarse,
    "noisy": noisy,
}
"""Every mesher by name, in the robustness grid's order."""


def turn(obj: ArticulatedObject, degrees: float) -> ArticulatedObject:
    """``obj`` turned by ``degrees`` about +Z through the centre of its rest bbox.

    Links, joint origins and (with them) joint axes turn; the object stays
    where it was.
    """
    if degrees % 360.0 == 0.0:
        return obj
    rest, _ = _rest(obj)
    centre = _bounds(list(rest.values())).mean(axis=0)
    R = axis_angle([0.0, 0.0, 1.0], np.deg2rad(degrees))
    return transform_object(obj, make_transform(R, centre - R @ centre))


# --- helpers ------------------------------------------------------------------


def _rest(obj: ArticulatedObject) -> tuple[dict[str, trimesh.Trimesh], list[int]]:
    """The link meshes at rest and the index into ``obj.links`` of each."""
    rest = link_meshes(obj)
    if not rest:
        raise ValueError(f"object {obj.name!r}: no link has a mesh")
    names = [link.name for link in obj.links]
    return rest, [names.index(name) for name in rest]


def _labelled(
    mesh: trimesh.Trimesh,
    obj: ArticulatedObject,
    T: np.ndarray,
    config: ObservationConfig,
    rng: np.random.Generator,
) -> Observation:
    """``mesh`` (in ``T``'s frame) normalised, sampled, labelled by the nearest true part."""
    rest, links = _rest(obj)
    meshes = [m.apply_transform(T) for m in rest.values()]
    h = float(np.max(_bounds(meshes)[1] - _bounds(meshes)[0])) / config.resolution
    samples = _sample_parts(meshes, links, h / np.sqrt(config.samples_per_cell), rng)
    points, faces = sample_surface(mesh, config.points, rng, config.crease_share)
    labels = _nearest_part(points, samples, dict(zip(links, meshes, strict=True)))
    face_labels = samples.nearest_link(mesh.triangles_center)
    N = canonical_transform(mesh.bounds)
    mesh.apply_transform(N)
    return Observation(
        mesh=mesh,
        points=trimesh.transform_points(points, N).astype(np.float32),
        normals=mesh.face_normals[faces].astype(np.float32),
        labels=labels.astype(np.int64),
        face_labels=face_labels.astype(np.int64),
        transform=N @ T,
    )
