"""What the evaluation calls a *part*: one rigid body of an articulated object.

Links joined by a fixed joint move together, so by default they form one part
(``merge_fixed=True``): a door and the handle fixed to it are one part, and a
reconstruction that predicts them as one mesh is not penalised. A part's
joint is the joint that connects its top link to the rest of the tree; the
root part has none and counts as ``fixed`` (fixed to the world). With
``merge_fixed=False`` every link is its own part and a non-root part joined
by a fixed joint has type ``fixed``.

Parts without any mesh (helper links between two joints) are left out: they
cover no surface, so no point can be assigned to them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from assetio import ArticulatedObject, JointType, joint_axes

__all__ = ["Part", "object_parts"]


@dataclass(frozen=True, eq=False)
class Part:
    """One rigid body of an object, at rest, in the object frame.

    Attributes:
        links: indices into ``obj.links`` of the links it is made of; the
            first is its top link.
        joint: name of the joint connecting it to its parent part; None for
            the root part.
        type: that joint's type; ``FIXED`` for the root part.
        pivot: (3,) a point on the joint's axis line, or None for the root.
        axis: (3,) unit direction of the joint's axis, or None for the root.
    """

    links: tuple[int, ...]
    joint: str | None
    type: JointType
    pivot: np.ndarray | None
    axis: np.ndarray | None

    @property
    def name(self) -> str:
        return self.joint or "<root>"


def object_parts(
    obj: ArticulatedObject, *, merge_fixed: bool = True
) -> tuple[list[Part], np.ndarray]:
    """The parts of ``obj`` and the part of each link.

    Returns:
        parts: parts that own at least one mesh, root part first when it has one.
        link_part: (L,) int, for each link in ``obj.links`` the index of its
            part in ``parts``, or -1 for a link in a part without mesh.
    """
    index = {link.name: i for i, link in enumerate(obj.links)}
    axes = joint_axes(obj)
    group_of = {obj.root.name: 0}
    groups: list[dict] = [{"links": [index[obj.root.name]], "joint": None}]
    for joint in obj.ordered_joints:
        if merge_fixed and joint.type is JointType.FIXED:
            gid = group_of[joint.parent]
            groups[gid]["links"].append(index[joint.child])
        else:
            gid = len(groups)
            groups.append({"links": [index[joint.child]], "joint": joint})
        group_of[joint.child] = gid

    parts: list[Part] = []
    link_part = np.full(len(obj.links), -1, dtype=np.int64)
    for group in groups:
        if all(obj.links[i].mesh is None for i in group["links"]):
            continue
        joint = group["joint"]
        if joint is None:
            part = Part(tuple(group["links"]), None, JointType.FIXED, None, None)
        else:
            pivot, axis = axes[joint.name]
            axis = np.asarray(axis, dtype=np.float64)
            part = Part(
                tuple(group["links"]),
                joint.name,
                joint.type,
                np.asarray(pivot, dtype=np.float64),
                axis / np.linalg.norm(axis),
            )
        link_part[list(part.links)] = len(parts)
        parts.append(part)
    return parts, link_part
