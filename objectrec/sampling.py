"""Surface points for the network: by area, or with a share drawn at creases.

Small parts (buttons, knobs, handles) cover a tiny share of an object's
surface: a keypad button gets about 4 of 8,192 points drawn by area, too few
for a mask. :func:`sample_surface` with ``crease_share > 0`` draws a pool of
points by area, scores each by the spread of the normals among its nearest
pool neighbours (0 on a flat panel, about 0.3 at a right-angled edge), and
takes ``crease_share`` of the points with probability proportional to that
score squared, the rest by area, none twice. The pool has a fixed size, so
the scale of "near" is the same whatever the count: at 32,768 pool points
and k = 16 it is about 2 % of the object's longest side.

Training data (:class:`objectrec.data.observation.ObservationConfig`) and the
reconstructor (:class:`objectrec.model.config.ModelConfig`) record the share
they use; a network must be fed points drawn the way its training data were.
"""

from __future__ import annotations

import numpy as np
import trimesh
from scipy.spatial import cKDTree

__all__ = ["CREASE_NEIGHBOURS", "CREASE_POOL", "crease_score", "sample_surface"]

CREASE_POOL = 32_768
"""Pool points drawn by area before the crease-weighted pick (at least twice the count)."""

CREASE_NEIGHBOURS = 16
"""k of the normal spread: each pool point's k nearest pool points, itself included."""


def crease_score(
    points: np.ndarray, normals: np.ndarray, k: int = CREASE_NEIGHBOURS, workers: int = 1
) -> np.ndarray:
    """(N,) 1 - |mean unit normal| over each point's k nearest points, in [0, 1]
    (the neighbours found on ``workers`` threads: the same for any count)."""
    k = min(k, len(points))
    idx = cKDTree(points).query(points, k=k, workers=workers)[1].reshape(len(points), k)
    return 1.0 - np.linalg.norm(normals[idx].mean(axis=1), axis=1)


def sample_surface(
    mesh: trimesh.Trimesh,
    count: int,
    rng: np.random.Generator,
    crease_share: float = 0.0,
    workers: int = 1,
) -> tuple[np.ndarray, np.ndarray]:
    """(points (count, 3), face index (count,)) on ``mesh``.

    ``crease_share`` 0 is plain area sampling (``trimesh.sample.sample_surface``);
    above 0, that share of the points is drawn at creases (see the module doc);
    ``workers``: threads of the crease score's neighbour search.
    """
    if not 0.0 <= crease_share < 1.0:
        raise ValueError(f"crease_share: must be in [0, 1), got {crease_share}")
    if crease_share == 0.0:
        return trimesh.sample.sample_surface(mesh, count, seed=rng)
    pool = max(CREASE_POOL, 2 * count)
    points, faces = trimesh.sample.sample_surface(mesh, pool, seed=rng)
    score = crease_score(points, mesh.face_normals[faces], workers=workers)
    weight = score**2 + 1e-12  # every pool point can be drawn, so the pick never runs short
    n_crease = round(count * crease_share)
    crease = rng.choice(pool, size=n_crease, replace=False, p=weight / weight.sum())
    rest = np.ones(pool, dtype=bool)
    rest[crease] = False
    plain = rng.choice(np.flatnonzero(rest), size=count - n_crease, replace=False)
    pick = np.concatenate([crease, plain])
    return points[pick], faces[pick]
