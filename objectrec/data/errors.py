"""Exceptions raised by :mod:`objectrec.data`."""

from __future__ import annotations

from ..errors import ObjectrecError

__all__ = ["DataError", "PartNetError", "ShardError"]


class DataError(ObjectrecError):
    """Base class of every error raised by :mod:`objectrec.data`."""


class ShardError(DataError):
    """A shard directory cannot be written or read (wrong contents, mismatched settings)."""


class PartNetError(DataError):
    """A PartNet-Mobility object folder cannot be loaded; the message names the file."""
