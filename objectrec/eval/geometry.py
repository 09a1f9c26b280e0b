"""Motion-aware geometry: Chamfer distance and F-score over articulation states.

Following the paper (Sec. 4.1), each object is posed at ``n_states`` states
spread evenly along *its own* motion range, predicted and true objects each
along theirs, all joints moving together: at state ``k``
(``t = k / (n_states - 1)``) every limited joint is at ``start + t (end - start)``,
every continuous joint at ``2 pi k / n_states`` (evenly over one turn,
``[0, 2 pi)``), fixed joints stay. State ``k`` of the prediction is compared
with state ``k`` of the truth, and the distances averaged over states.

A limited joint travels from the limit nearer its rest state (``q = 0``, the
observed state) to the other one, so state 0 is as close to the observation as
the range allows and a door opens away from it, whichever sign its axis has.
A range centred on the rest state travels towards positive motion about the
*canonical* axis (its largest component positive); a range counts as centred
when its nearer limit is at least :data:`CENTRED` of the other's distance
from rest, so that a predicted (-1.21, 1.19) and (-1.19, 1.21), the same
joint as a true (-1.2, 1.2), travel the same way as the truth does (with an
exact test they went opposite ways, on a 0.01 rad difference).
Either way a joint described with its axis and its limits negated (the same
physical joint) moves through the same poses in the same order, so the scores
do not depend on the sign of an axis; a continuous joint turns positively about
its canonical axis for the same reason.

At each state ``count`` points are sampled uniformly by area on either
surface (link by link, each link seeded by its name: identical objects get
identical samples and the link order does not matter); with ``P`` the
predicted and ``G`` the true points,

- ``d(x, Y) = min_y ||x - y||_2`` (Euclidean),
- ``CD = (mean_{p in P} d(p, G)^2 + mean_{g in G} d(g, P)^2) / 2``: squared
  distances, the two directions averaged (kaolin's and PyTorch3D's
  ``chamfer_distance``, used by the works the paper follows, square too but
  *sum* the directions: twice this value),
- precision ``= |{p : d(p, G) < tau}| / |P|``, recall ``= |{g : d(g, P) < tau}| / |G|``,
  ``F = 2 precision recall / (precision + recall)`` (0 when both are 0),

with ``tau = 0.05``. Why squared: with plain Euclidean distances the sampling alone gives a
cabinet with drawers a CD of 0.005 at 100k points (0.014 at 10k), close to
the paper's best score (0.0077), so the paper's numbers only make sense
squared; squared, the sampling floor is 2e-4 at 10k points.
Lengths are in the *normalised* frame of the true
object: both objects are scaled by ``1 / L``, ``L`` the longest side of the
true object's bounding box at rest, so CD and ``tau`` are fractions of the
object's size (the paper evaluates in normalised object coordinates).
"""

from __future__ import annotations

import math
import zlib
from dataclasses import dataclass

import numpy as np
import trimesh
from scipy.spatial import cKDTree

from assetio import (
    ArticulatedObject,
    JointType,
    ModelError,
    articulate,
    joint_axes,
    link_meshes,
)

__all__ = [
    "GeometryScores",
    "chamfer_fscore",
    "geometry_scores",
    "motion_states",
    "normalising_scale",
    "sample_points",
]


CENTRED = 0.5
"""A range whose nearer limit is at least this share of the other's distance
from rest is centred (see the module doc)."""


def motion_states(obj: ArticulatedObject, n_states: int = 6) -> list[dict[str, float]]:
    """``n_states`` configurations evenly spread along ``obj``'s motion range (see module doc)."""
    if n_states < 1:
        raise ValueError(f"n_states must be >= 1, got {n_states}")
    axes = joint_axes(obj)
    paths = {}  # joint -> (q at t = 0, q at t = 1, sign of its canonical axis)
    for joint in obj.movable_joints:
        sign = _canonical_sign(axes[joint.name][1])
        if joint.type is JointType.CONTINUOUS:
            paths[joint.name] = (None, None, sign)
            continue
        lo, hi = (float(v) for v in joint.limits)
        if min(abs(lo), abs(hi)) >= CENTRED * max(abs(lo), abs(hi)):
            start, end = (lo, hi) if sign > 0 else (hi, lo)
        else:
            start, end = (lo, hi) if abs(lo) < abs(hi) else (hi, lo)
        paths[joint.name] = (start, end, sign)
    states = []
    for k in range(n_states):
        t = k / (n_states - 1) if n_states > 1 else 0.0
        q = {}
        for name, (start, end, sign) in paths.items():
            if start is None:
                q[name] = sign * 2.0 * math.pi * k / n_states
            else:
                q[name] = start + t * (end - start)
        states.append(q)
    return states


def _canonical_sign(direction) -> float:
    """+1 when the largest component of ``direction`` is positive, else -1 (first on ties)."""
    d = np.asarray(direction, dtype=np.float64)
    big = np.flatnonzero(np.abs(d) >= np.abs(d).max() - 1e-9)[0]
    return 1.0 if d[big] > 0 else -1.0


def normalising_scale(obj: ArticulatedObject) -> float:
    """``1 / L``, ``L`` the longest side of ``obj``'s bounding box at rest."""
    return 1.0 / max(float(np.max(articulate(obj).extents)), 1e-12)


def sample_points(obj: ArticulatedObject, q: dict[str, float], count: int, seed: int) -> np.ndarray:
    """(~count, 3) points uniform by area on ``obj``'s surface at configuration ``q``.

    Each link gets ``round(count * its share of the area)`` points from its own
    generator, seeded by ``seed`` and the link's name: the samples do not
    depend on the order of the links, and identical objects get identical
    samples. A link without area contributes its vertices.
    """
    meshes = link_meshes(obj, q)
    if not meshes:
        raise ModelError(f"object {obj.name!r}: no link has a mesh")
    areas = np.array([max(float(m.area), 0.0) for m in meshes.values()])
    total = float(areas.sum())
    out = []
    for (name, mesh), area in zip(meshes.items(), areas, strict=True):
        n = round(count * area / total) if total > 0 else 0
        if area <= 0 or n == 0:
            if area <= 0:
                out.append(np.asarray(mesh.vertices, dtype=np.float64))
            continue
        rng = np.random.default_rng([seed, zlib.crc32(name.encode())])
        out.append(np.asarray(trimesh.sample.sample_surface(mesh, n, seed=rng)[0]))
    return np.vstack(out)


def chamfer_fscore(pred: np.ndarray, gt: np.ndarray, tau: float = 0.05) -> tuple[float, float]:
    """``(CD, F-score@tau)`` of two point sets (N, 3) and (K, 3), as in the module doc."""
    d_pg, _ = cKDTree(gt).query(pred, k=1)
    d_gp, _ = cKDTree(pred).query(gt, k=1)
    cd = 0.5 * (float(np.mean(d_pg**2)) + float(np.mean(d_gp**2)))
    precision = float((d_pg < tau).mean())
    recall = float((d_gp < tau).mean())
    f = 2.0 * precision * recall / (precision + recall) if precision + recall > 0 else 0.0
    return cd, f


@dataclass(frozen=True)
class GeometryScores:
    """Per-state and averaged geometry scores of one prediction.

    Attributes:
        cd: Chamfer distance averaged over states (normalised units).
        fscore: F-score@tau averaged over states, in [0, 1].
        cd_states, fscore_states: the per-state values, state 0 first.
        scale: the factor ``1 / L`` that normalised both objects.
    """

    cd: float
    fscore: float
    cd_states: tuple[float, ...]
    fscore_states: tuple[float, ...]
    scale: float


def geometry_scores(
    pred: ArticulatedObject,
    gt: ArticulatedObject,
    *,
    n_states: int = 6,
    count: int = 10_000,
    tau: float = 0.05,
    seed: int = 0,
) -> GeometryScores:
    """CD and F-score of ``pred`` against ``gt`` over their articulation states."""
    scale = normalising_scale(gt)
    cds, fs = [], []
    for k, (q_p, q_g) in enumerate(
        zip(motion_states(pred, n_states), motion_states(gt, n_states), strict=True)
    ):
        p = sample_points(pred, q_p, count, seed + k) * scale
        g = sample_points(gt, q_g, count, seed + k) * scale
        cd, f = chamfer_fscore(p, g, tau)
        cds.append(cd)
        fs.append(f)
    return GeometryScores(
        cd=float(np.mean(cds)),
        fscore=float(np.mean(fs)),
        cd_states=tuple(cds),
        fscore_states=tuple(fs),
        scale=scale,
    )
