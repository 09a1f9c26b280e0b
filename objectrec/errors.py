"""The root of every exception raised by :mod:`objectrec`.

Each subpackage raises a specific subclass that says what failed, e.g.
:class:`objectrec.protocol.ReconstructionError` (a mesh that cannot be
reconstructed), ``objectrec.model.checkpoint.CheckpointError``,
``objectrec.registry.RegistryError``, ``objectrec.data.errors.DataError``,
``objectrec.train.recipe.RecipeError``, ``objectrec.eval.datasets.DatasetError``
and ``objectrec.eval.matching.LabelError``. Those that describe a bad value
are also ``ValueError``\\ s, so ``except ValueError`` keeps catching them.
"""

from __future__ import annotations

__all__ = ["ObjectrecError"]


class ObjectrecError(Exception):
    """Base class of every error raised by :mod:`objectrec`."""
