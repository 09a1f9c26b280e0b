"""What a per-object reconstructor is: a mesh in, an articulated object out."""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import trimesh

from assetio import ArticulatedObject

__all__ = ["ReconstructionError", "Reconstructor"]


class ReconstructionError(Exception):
    """A mesh cannot be reconstructed; the message says what is wrong with it."""


@runtime_checkable
class Reconstructor(Protocol):
    """Anything that turns one object's static mesh into an articulated object.

    ``reconstruct`` receives the mesh in the object's own frame and returns an
    :class:`~assetio.ArticulatedObject` in that same frame (link meshes that
    together cover the input's faces). It raises :class:`ReconstructionError`
    for a mesh it cannot handle.
    """

    name: str

    def reconstruct(
        self, mesh: trimesh.Trimesh, *, category: str | None = None
    ) -> ArticulatedObject: ...
