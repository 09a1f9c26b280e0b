"""Forward kinematics of an :class:`~assetio.model.ArticulatedObject`."""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
import trimesh

from .errors import ModelError
from .model import ArticulatedObject, Joint, JointType
from .transforms import axis_angle, make_transform

__all__ = ["articulate", "forward_kinematics", "joint_axes", "joint_motion", "link_meshes"]

_LIMIT_TOL = 1e-6

Configuration = Mapping[str, float]
"""Joint name -> position (rad or m); joints left out stay at 0."""


def joint_motion(joint: Joint, q: float) -> np.ndarray:
    """(4, 4) joint frame -> child frame displacement for position ``q``."""
    if joint.type.angular:
        return make_transform(axis_angle(joint.axis, q))
    if joint.type is JointType.PRISMATIC:
        return make_transform(translation=joint.axis * q)
    return np.eye(4)


def _positions(obj: ArticulatedObject, q: Configuration | None) -> dict[str, float]:
    q = dict(q or {})
    for name, value in q.items():
        joint = obj.joint(name)
        value = float(value)
        if not np.isfinite(value):
            raise ModelError(f"object {obj.name!r}: joint {name!r}: position is not finite")
        if joint.type is JointType.FIXED and value != 0.0:
            raise ModelError(f"object {obj.name!r}: joint {name!r} is fixed and cannot move")
        if joint.limits is not None:
            lo, hi = joint.limits
            if not lo - _LIMIT_TOL <= value <= hi + _LIMIT_TOL:
                raise ModelError(
                    f"object {obj.name!r}: joint {name!r}: position {value:g} "
                    f"outside limits [{lo:g}, {hi:g}]"
                )
        q[name] = value
    return q


def forward_kinematics(
    obj: ArticulatedObject, q: Configuration | None = None
) -> dict[str, np.ndarray]:
    """Pose (4, 4) of every link frame in the object frame at configuration ``q``."""
    q = _positions(obj, q)
    poses = {obj.root.name: np.eye(4)}
    for joint in obj.ordered_joints:
        poses[joint.child] = (
            poses[joint.parent] @ joint.origin @ joint_motion(joint, q.get(joint.name, 0.0))
        )
    return poses


def joint_axes(obj: ArticulatedObject, q: Configuration | None = None) -> dict[str, tuple]:
    """Per joint, ``(pivot (3,), direction (3,))`` in the object frame at ``q``."""
    poses = forward_kinematics(obj, q)
    out = {}
    for joint in obj.joints:
        frame = poses[joint.parent] @ joint.origin
        out[joint.name] = (frame[:3, 3].copy(), frame[:3, :3] @ joint.axis)
    return out


def link_meshes(
    obj: ArticulatedObject, q: Configuration | None = None
) -> dict[str, trimesh.Trimesh]:
    """Each link's visual mesh placed in the object frame at ``q`` (mesh-less links left out)."""
    poses = forward_kinematics(obj, q)
    return {
        link.name: link.mesh.copy().apply_transform(poses[link.name])
        for link in obj.links
        if link.mesh is not None
    }


def articulate(obj: ArticulatedObject, q: Configuration | None = None) -> trimesh.Trimesh:
    """The whole object's surface at configuration ``q``, in the object frame.

    ``result.metadata["link_faces"]`` maps each link name to its face range
    ``(start, stop)`` in the result.
    """
    meshes = link_meshes(obj, q)
    if not meshes:
        raise ModelError(f"object {obj.name!r}: no link has a mesh")
    ranges, start = {}, 0
    for name, mesh in meshes.items():
        ranges[name] = (start, start + len(mesh.faces))
        start += len(mesh.faces)
    merged = trimesh.util.concatenate(list(meshes.values()))
    merged.metadata["link_faces"] = ranges
    return merged
