"""objectrec: per-object articulated reconstruction (network, data, evaluation).

``objectrec.Reconstructor`` is the trained network (loads the shipped
checkpoint by default)::

    from objectrec import Reconstructor
    obj = Reconstructor().reconstruct(mesh)

Anything with a ``name`` and a ``reconstruct(mesh, *, category=None)`` method
satisfies :class:`ReconstructorProtocol` (``objectrec.protocol.Reconstructor``).
torch is imported only when ``Reconstructor`` is first used.
"""

from .protocol import ReconstructionError
from .protocol import Reconstructor as ReconstructorProtocol

__all__ = ["ReconstructionError", "Reconstructor", "ReconstructorProtocol"]


def __getattr__(name: str):
    if name == "Reconstructor":
        from .model.reconstructor import MonoArtReconstructor

        return MonoArtReconstructor
    raise AttributeError(f"module 'objectrec' has no attribute {name!r}")
