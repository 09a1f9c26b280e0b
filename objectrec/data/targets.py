"""Per-part targets of the articulation network, in an observation's frame.

Parts are the links of the object, in ``obj.links`` order — the order point
labels index. Each part carries the joint that attaches it to its parent
(the root: none). Geometry is in the observation frame: ``transform`` (4x4, a
similarity) maps the object frame there, so pivots are mapped by it, axes by
its rotation and prismatic limits by its scale.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from assetio import ArticulatedObject, JointType, forward_kinematics

__all__ = ["JOINT_TYPES", "LinkTargets", "part_targets"]

JOINT_TYPES: tuple[str, ...] = tuple(t.value for t in JointType)
"""Joint type codes: the index of ``JointType.value`` in this tuple (0 = fixed)."""


@dataclass(frozen=True, eq=False)
class LinkTargets:
    """What the network should predict for each of the P parts, one per link.

    These are the links as a shard stores them (its ``part_*`` arrays);
    training merges links joined by fixed joints into rigid parts, its
    :class:`objectrec.train.targets.PartTargets`.

    Attributes:
        names: (P,) link names.
        labels: (P,) semantic class names ("" when the link has none).
        parent: (P,) int index of the parent part, -1 for the root.
        joint_type: (P,) int code into :data:`JOINT_TYPES` of the joint to the
            parent (the root: fixed).
        axis: (P, 3) unit joint direction in the observation frame (the root:
            +Z, meaningless for fixed joints).
        pivot: (P, 3) a point on the joint axis in the observation frame (the
            joint frame's origin; meaningless for prismatic and fixed joints).
        limits: (P, 2) (lower, upper) in rad or observation units; NaN for
            fixed and continuous joints and the root.
    """

    names: tuple[str, ...]
    labels: tuple[str, ...]
    parent: np.ndarray
    joint_type: np.ndarray
    axis: np.ndarray
    pivot: np.ndarray
    limits: np.ndarray


def part_targets(obj: ArticulatedObject, transform: np.ndarray | None = None) -> LinkTargets:
    """The :class:`LinkTargets` of ``obj`` at rest, mapped by ``transform`` (4, 4)."""
    T = np.eye(4) if transform is None else np.asarray(transform, dtype=float)
    scale = float(np.cbrt(np.linalg.det(T[:3, :3])))
    R = T[:3, :3] / scale
    index = {link.name: k for k, link in enumerate(obj.links)}
    poses = forward_kinematics(obj)
    P = len(obj.links)
    parent = np.full(P, -1, dtype=np.int64)
    joint_type = np.zeros(P, dtype=np.int64)
    axis = np.tile(np.array([0.0, 0.0, 1.0]), (P, 1))
    pivot = np.zeros((P, 3))
    limits = np.full((P, 2), np.nan)
    for joint in obj.joints:
        k = index[joint.child]
        frame = poses[joint.parent] @ joint.origin
        parent[k] = index[joint.parent]
        joint_type[k] = JOINT_TYPES.index(joint.type.value)
        axis[k] = R @ frame[:3, :3] @ joint.axis
        pivot[k] = T[:3, :3] @ frame[:3, 3] + T[:3, 3]
        if joint.limits is not None:
            factor = scale if joint.type is JointType.PRISMATIC else 1.0
            limits[k] = np.asarray(joint.limits) * factor
    return LinkTargets(
        names=tuple(link.name for link in obj.links),
        labels=tuple(link.label or "" for link in obj.links),
        parent=parent,
        joint_type=joint_type,
        axis=axis,
        pivot=pivot,
        limits=limits,
    )
