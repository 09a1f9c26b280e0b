"""Rigid transforms, rotations and object poses.

A pose places an object's canonical mesh in the scene:
``x_scene = R @ (S * x_obj) + t`` with ``S`` a uniform scale (float) or a
per-axis scale (3,). Rotations come as a wxyz quaternion or a 3x3 matrix;
an invalid rotation is an error, never silently repaired.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from scipy.spatial.transform import Rotation

from .errors import PoseError

__all__ = [
    "Pose",
    "axis_angle",
    "make_transform",
    "quat_wxyz",
    "rotation_from_quat",
    "rotation_to",
]


def make_transform(rotation: np.ndarray | None = None, translation=None) -> np.ndarray:
    """(4, 4) homogeneous transform from a (3, 3) rotation and a (3,) translation."""
    T = np.eye(4)
    if rotation is not None:
        T[:3, :3] = rotation
    if translation is not None:
        T[:3, 3] = translation
    return T


def axis_angle(axis: np.ndarray, angle: float) -> np.ndarray:
    """(3, 3) rotation by ``angle`` radians about unit ``axis`` (Rodrigues)."""
    return Rotation.from_rotvec(np.asarray(axis, dtype=float) * float(angle)).as_matrix()


def rotation_from_quat(wxyz: Sequence[float], where: str = "rotation") -> np.ndarray:
    """(3, 3) rotation from a wxyz quaternion; it must have unit norm (±1e-3)."""
    q = np.asarray(wxyz, dtype=float)
    if q.shape != (4,):
        raise PoseError(f"{where}: quaternion must have 4 numbers (w, x, y, z), got {q.shape}")
    if not np.all(np.isfinite(q)):
        raise PoseError(f"{where}: quaternion contains a non-finite number")
    norm = float(np.linalg.norm(q))
    if norm < 1e-9:
        raise PoseError(f"{where}: quaternion has norm 0")
    if abs(norm - 1.0) > 1e-3:
        raise PoseError(f"{where}: quaternion has norm {norm:.6g}, expected 1")
    return Rotation.from_quat(q / norm, scalar_first=True).as_matrix()


def quat_wxyz(rotation: np.ndarray) -> np.ndarray:
    """(4,) wxyz unit quaternion of a (3, 3) rotation, with w >= 0."""
    q = Rotation.from_matrix(rotation).as_quat(scalar_first=True)
    return -q if q[0] < 0 else q


def rotation_to(direction: np.ndarray, source=(1.0, 0.0, 0.0)) -> np.ndarray:
    """(3, 3) the smallest rotation taking unit ``source`` onto unit ``direction``."""
    a = np.asarray(source, dtype=float)
    b = np.asarray(direction, dtype=float)
    a = a / np.linalg.norm(a)
    b = b / np.linalg.norm(b)
    v = np.cross(a, b)
    c = float(np.dot(a, b))
    if np.linalg.norm(v) < 1e-12:
        if c > 0:
            return np.eye(3)
        # half turn about any axis perpendicular to a
        perp = np.cross(a, [1.0, 0.0, 0.0] if abs(a[0]) < 0.9 else [0.0, 1.0, 0.0])
        return axis_angle(perp / np.linalg.norm(perp), np.pi)
    angle = np.arctan2(np.linalg.norm(v), c)
    return axis_angle(v / np.linalg.norm(v), angle)


def _check_rotation(R: np.ndarray, where: str) -> np.ndarray:
    R = np.asarray(R, dtype=float)
    if R.shape != (3, 3):
        raise PoseError(f"{where}: rotation matrix must be 3x3, got {R.shape}")
    if not np.all(np.isfinite(R)):
        raise PoseError(f"{where}: rotation matrix contains a non-finite number")
    if np.abs(R).max() > 1.0 + 1e-5:  # also keeps R @ R.T below overflow
        raise PoseError(f"{where}: rotation matrix is not orthonormal")
    if not np.allclose(R @ R.T, np.eye(3), atol=1e-5):
        raise PoseError(f"{where}: rotation matrix is not orthonormal")
    if np.linalg.det(R) < 0:
        raise PoseError(f"{where}: rotation matrix is a reflection (det -1)")
    return R


@dataclass(frozen=True, eq=False)
class Pose:
    """Places an object's canonical frame in the scene.

    Attributes:
        rotation: (3, 3) proper rotation.
        translation: (3,) metres.
        scale: uniform scale (float) or per-axis (3,), all > 0, applied in the
            object frame before the rotation.
    """

    rotation: np.ndarray = field(default_factory=lambda: np.eye(3))
    translation: np.ndarray = field(default_factory=lambda: np.zeros(3))
    scale: float | np.ndarray = 1.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "rotation", _check_rotation(self.rotation, "pose.rotation"))
        t = np.asarray(self.translation, dtype=float)
        if t.shape != (3,):
            raise PoseError(f"pose.translation: expected 3 numbers, got shape {t.shape}")
        if not np.all(np.isfinite(t)):
            raise PoseError("pose.translation: contains a non-finite number")
        object.__setattr__(self, "translation", t)
        s = np.asarray(self.scale, dtype=float)
        if s.shape not in ((), (3,)):
            raise PoseError(f"pose.scale: expected a number or 3 numbers, got shape {s.shape}")
        if not np.all(np.isfinite(s)):
            raise PoseError("pose.scale: contains a non-finite number")
        if np.any(s <= 0):
            raise PoseError(f"pose.scale: must be > 0, got {s.tolist()}")
        object.__setattr__(self, "scale", float(s) if s.shape == () else s)

    @classmethod
    def from_quaternion(cls, wxyz, translation=(0.0, 0.0, 0.0), scale=1.0) -> Pose:
        return cls(rotation_from_quat(wxyz, "pose.rotation"), translation, scale)

    @property
    def scale_vector(self) -> np.ndarray:
        return np.broadcast_to(np.asarray(self.scale, dtype=float), (3,)).copy()

    @property
    def rigid(self) -> np.ndarray:
        """(4, 4) rotation + translation, without the scale."""
        return make_transform(self.rotation, self.translation)

    @property
    def matrix(self) -> np.ndarray:
        """(4, 4) the full affine map, scale included."""
        return make_transform(self.rotation @ np.diag(self.scale_vector), self.translation)
