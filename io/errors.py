"""Exceptions raised by :mod:`assetio`.

Every message says *what* is wrong and *where* (object, link or joint name,
file and field), so a user can fix the input without reading the code.
"""

from __future__ import annotations

__all__ = ["AssetError", "FormatError", "ModelError", "PoseError", "SceneError"]


class AssetError(Exception):
    """Base class of every error raised by :mod:`assetio`."""


class ModelError(AssetError, ValueError):
    """An articulated object, link or joint breaks a construction rule."""


class PoseError(AssetError, ValueError):
    """A pose (rotation, translation, scale) is invalid."""


class FormatError(AssetError):
    """A file (URDF, MJCF, USD, mesh) cannot be read or written."""


class SceneError(AssetError, ValueError):
    """A scene description (``scene.json``) is invalid: the message names file, object, field."""
