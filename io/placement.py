"""Placing an articulated object in a scene: bake the scale, keep a rigid pose.

Simulators do not scale joint limits, masses or drive targets with a prim's
scale, so the scale of a :class:`~assetio.transforms.Pose` is *baked*: meshes,
collision pieces, pivots, prismatic limits and mass properties are rescaled,
and only the rigid part (rotation + translation) remains as the object's
transform.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, replace

import numpy as np

from .errors import ModelError
from .kinematics import forward_kinematics
from .model import ArticulatedObject, Inertial, JointType
from .transforms import Pose, make_transform

__all__ = ["Placed", "place", "scale_object"]

_PRIM_NAME = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")


def _linear(mesh, A: np.ndarray):
    out = mesh.copy()
    out.apply_transform(make_transform(A))
    return out


def _scale_inertial(inertial: Inertial, A: np.ndarray) -> Inertial:
    """Mass properties of a body mapped by the linear map ``A`` (same density)."""
    det = float(abs(np.linalg.det(A)))
    second = 0.5 * np.trace(inertial.inertia) * np.eye(3) - inertial.inertia  # sum m x x^T
    second = det * A @ second @ A.T
    inertia = np.trace(second) * np.eye(3) - second
    return Inertial(
        mass=inertial.mass * det, com=A @ inertial.com, inertia=(inertia + inertia.T) / 2
    )


def scale_object(obj: ArticulatedObject, scale: float | np.ndarray) -> ArticulatedObject:
    """``obj`` with ``scale`` (uniform or per-axis in the object frame) baked in.

    Link frames keep their orientation and move with the scaled geometry;
    joint axes follow the scaled geometry; prismatic limits stretch by the
    scale along the axis; masses follow from the scaled volume.
    """
    S = np.diag(np.broadcast_to(np.asarray(scale, dtype=float), (3,)))
    if np.any(np.diag(S) <= 0) or not np.all(np.isfinite(S)):
        raise ModelError(f"object {obj.name!r}: scale must be finite and > 0, got {scale!r}")
    if np.allclose(S, np.eye(3)):
        return obj
    rest = forward_kinematics(obj)
    frames = {name: make_transform(T[:3, :3], S @ T[:3, 3]) for name, T in rest.items()}

    links = []
    for link in obj.links:
        R = rest[link.name][:3, :3]
        A = R.T @ S @ R  # the scale seen in this link's frame
        links.append(
            replace(
                link,
                mesh=None if link.mesh is None else _linear(link.mesh, A),
                collision=None
                if link.collision is None
                else tuple(_linear(piece, A) for piece in link.collision),
                inertial=None if link.inertial is None else _scale_inertial(link.inertial, A),
            )
        )

    joints = []
    for joint in obj.joints:
        R = rest[joint.child][:3, :3]
        stretched = R.T @ S @ R @ joint.axis
        stretch = float(np.linalg.norm(stretched))
        limits = joint.limits
        if joint.type is JointType.PRISMATIC:
            limits = (limits[0] * stretch, limits[1] * stretch)
        origin = np.linalg.inv(frames[joint.parent]) @ frames[joint.child]
        joints.append(replace(joint, origin=origin, axis=stretched / stretch, limits=limits))
    return replace(obj, links=tuple(links), joints=tuple(joints))


@dataclass(frozen=True, eq=False)
class Placed:
    """An object ready to export: scale baked, placed by a rigid transform.

    Attributes:
        id: prim-safe identifier, unique in a scene.
        object: the articulated object, scale already baked.
        transform: (4, 4) rigid object frame -> world.
        fixed_base: True bolts the root link to the world; False leaves it free.
    """

    id: str
    object: ArticulatedObject
    transform: np.ndarray
    fixed_base: bool = True

    def __post_init__(self) -> None:
        if not isinstance(self.id, str) or not _PRIM_NAME.match(self.id):
            raise ModelError(
                f"placed object id {self.id!r}: must start with a letter or '_' and hold only "
                "letters, digits and '_' (it names USD prims)"
            )
        T = np.asarray(self.transform, dtype=float)
        if T.shape != (4, 4) or not np.all(np.isfinite(T)):
            raise ModelError(f"placed object {self.id!r}: transform must be a finite 4x4 matrix")
        R = T[:3, :3]
        if not np.allclose(R @ R.T, np.eye(3), atol=1e-6) or np.linalg.det(R) < 0:
            raise ModelError(f"placed object {self.id!r}: transform must be rigid (no scale)")
        object.__setattr__(self, "transform", T)

    def link_world_poses(self, q=None) -> dict[str, np.ndarray]:
        """(4, 4) world pose of every link at configuration ``q``."""
        return {k: self.transform @ v for k, v in forward_kinematics(self.object, q).items()}


def place(
    obj: ArticulatedObject, pose: Pose | None = None, id: str | None = None, fixed_base: bool = True
) -> Placed:
    """Bake ``pose.scale`` into ``obj`` and keep its rotation + translation."""
    pose = pose or Pose()
    return Placed(
        id=id or obj.name,
        object=scale_object(obj, pose.scale),
        transform=pose.rigid,
        fixed_base=fixed_base,
    )
