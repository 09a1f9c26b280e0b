"""objectrec: per-object articulated reconstruction (network, data, evaluation)."""

from .protocol import ReconstructionError, Reconstructor

__all__ = ["ReconstructionError", "Reconstructor"]
