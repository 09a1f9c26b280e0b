"""objectrec: per-object articulated reconstruction (network, data, evaluation).

:class:`Reconstructor` is what a reconstructor is (a ``name`` and a
``reconstruct(mesh, *, category=None)`` method); :class:`MonoArtReconstructor`
is the trained network (loads the shipped checkpoint by default)::

    from objectrec import MonoArtReconstructor
    obj = MonoArtReconstructor().reconstruct(mesh)

Reconstructors by name, with a device and options, come from
:func:`objectrec.registry.create`. torch is imported only when
``MonoArtReconstructor`` is first used.
"""

from .errors import ObjectrecError
from .protocol import ReconstructionError, Reconstructor

__all__ = ["MonoArtReconstructor", "ObjectrecError", "ReconstructionError", "Reconstructor"]


def __getattr__(name: str):
    if name == "MonoArtReconstructor":
        from .model.reconstructor import MonoArtReconstructor

        return MonoArtReconstructor
    raise AttributeError(f"module 'objectrec' has no attribute {name!r}")
