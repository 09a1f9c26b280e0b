"""Swept penetration: does a predicted joint move its part through the true object?

A joint can score well on axis and pivot and still swing a door through its
frame. For each movable joint of the prediction, its part (the joint's child
and everything below it) is posed at the same ``n_states`` states as the
geometry scores (:func:`~objectrec.eval.geometry.motion_states`) and tested
against the *true base* at rest (the true root part: the links fixed to the
root, :func:`~objectrec.eval.parts.object_parts`). The joint penetrates when,
at any state, a share :data:`SHARE` of its part's surface points lies deeper
than ``tolerance`` (a share of the true object's longest side, 1 %) inside the
base; depth is :class:`objectrec.refine.Occupancy`'s (distance to the
surface, inside by a supermajority of nine rays' parity), which reads the true
meshes of real objects: soups of pieces, open-fronted carcasses, not
watertight. The share makes a few faces given to the wrong part harmless.

The swept penetration rate of a dataset is the share of its predicted movable
joints that penetrate (``n_penetrating / n_pred_joints``, summed over objects).
"""

from __future__ import annotations

import numpy as np
import trimesh

from assetio import ArticulatedObject, forward_kinematics, link_meshes
from objectrec.refine import Occupancy

from .geometry import motion_states
from .parts import object_parts

__all__ = ["SHARE", "swept_penetration"]

SHARE = 0.1
"""The share of a part's points that must lie deeper than the tolerance."""


def _base_scene(gt: ArticulatedObject) -> Occupancy | None:
    parts, _ = object_parts(gt)
    if not parts or parts[0].joint is not None:
        return None
    rest = link_meshes(gt)
    meshes = [rest[gt.links[i].name] for i in parts[0].links if gt.links[i].name in rest]
    if not meshes:
        return None
    return Occupancy(trimesh.util.concatenate(meshes))


def swept_penetration(
    pred: ArticulatedObject,
    gt: ArticulatedObject,
    scale: float,
    *,
    n_states: int = 6,
    tolerance: float = 0.01,
    points: int = 300,
    seed: int = 0,
) -> tuple[int, int]:
    """(movable joints of ``pred``, how many of them penetrate ``gt``'s base)
    (see the module doc); ``pred`` and ``gt`` in the same frame, ``scale``
    :func:`~objectrec.eval.geometry.normalising_scale` of ``gt`` (1 / its longest side)."""
    movable = list(pred.movable_joints)
    if not movable:
        return 0, 0
    scene = _base_scene(gt)
    if scene is None:
        return len(movable), 0
    tol = tolerance / scale
    local = {}
    for k, link in enumerate(pred.links):
        if link.mesh is not None and len(link.mesh.faces):
            sample, _ = trimesh.sample.sample_surface(link.mesh, points, seed=seed + k)
            local[link.name] = np.asarray(sample, dtype=np.float64)
    states = motion_states(pred, n_states)
    posed = [forward_kinematics(pred, q) for q in states]
    penetrating = 0
    for joint in movable:
        names = [n for n in pred.subtree(joint.child) if n in local]
        if not names:
            continue
        clouds = [
            np.concatenate([local[n] @ T[n][:3, :3].T + T[n][:3, 3] for n in names]) for T in posed
        ]
        depth = scene.depth(np.concatenate(clouds))
        per_state = np.split(depth, np.cumsum([len(c) for c in clouds])[:-1])
        if any(np.quantile(d, 1.0 - SHARE) > tol for d in per_state):
            penetrating += 1
    return len(movable), penetrating
