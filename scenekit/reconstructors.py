"""Which reconstructor a build uses, loaded once per process.

``"auto"`` picks the shipped network (``monoart``) when it is installed with
its weights, else ``rigid`` (every object one rigid body) with a warning. Any
name that ``objectrec eval`` knows works (``rigid``, ``front-panels``,
``module:attr``, entry points). Workers of :func:`scenekit.build_scenes` keep
theirs between scenes, so the network is loaded once per worker.
"""

from __future__ import annotations

import logging
from functools import cache

from objectrec.protocol import Reconstructor

__all__ = ["get_reconstructor"]

log = logging.getLogger(__name__)

DEFAULT_NETWORK = "monoart"


@cache
def get_reconstructor(name: str = "auto", device: str = "cpu") -> Reconstructor:
    """The reconstructor called ``name`` (cached per process)."""
    from objectrec.eval.registry import available, create

    if name == "auto":
        if DEFAULT_NETWORK in available():
            name = DEFAULT_NETWORK
        else:
            log.warning("the articulation network is not installed: every object stays rigid")
            name = "rigid"
    reconstructor = create(name)
    to = getattr(reconstructor, "to", None)
    if callable(to):
        to(device)
    return reconstructor
