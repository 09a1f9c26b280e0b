"""Which reconstructor a build uses, made once per process.

``"auto"`` picks the shipped network (``monoart``) when it is installed with
its weights, else ``rigid`` (every object one rigid body) with a warning. Any
name that ``objectrec eval`` knows works (``rigid``, ``front-panels``,
``module:attr``, entry points), made by :func:`objectrec.registry.create`
with the device and the options given. Workers of
:func:`scenekit.build_scenes` keep theirs between scenes, so the network is
loaded once per worker.
"""

from __future__ import annotations

import logging
from collections.abc import Mapping
from typing import Any

from objectrec import Reconstructor

__all__ = ["clear_cache", "get_reconstructor"]

log = logging.getLogger(__name__)

DEFAULT_NETWORK = "monoart"

_CACHE: dict[tuple, Reconstructor] = {}


def get_reconstructor(
    name: str = "auto", device: str = "cpu", options: Mapping[str, Any] | None = None
) -> Reconstructor:
    """The reconstructor ``name`` on ``device``, made with the keyword ``options``.

    ``options`` are the reconstructor's own (``{"confidence": 0.4}``, as
    ``objectrec eval -O confidence=0.4``). One is made per process for each
    (name, device, options) and reused. Raises what
    :func:`objectrec.registry.create` raises, all ``ValueError``:
    ``UnknownReconstructor``, ``UnknownOption``, ``DeviceUnavailable`` (e.g.
    ``"cuda"`` without CUDA, whichever reconstructor ``"auto"`` picks),
    ``RegistryError``.
    """
    from objectrec import registry

    options = dict(options or {})
    key = (name, device, _freeze(options))
    if key not in _CACHE:
        registry.check_device(device)
        if name == "auto":
            name = _auto(registry.available())
            if name != DEFAULT_NETWORK:
                device = "cpu"  # the fallback has no network to place
        _CACHE[key] = registry.create(name, device=device, **options)
    return _CACHE[key]


def clear_cache() -> None:
    """Forget the reconstructors made so far (the next call makes a new one)."""
    _CACHE.clear()


def _auto(available: list[str]) -> str:
    if DEFAULT_NETWORK in available:
        return DEFAULT_NETWORK
    log.warning("the articulation network is not installed: every object stays rigid")
    return "rigid"


def _freeze(value: Any) -> Any:
    """A hashable stand-in for an option value: dicts and lists by content, and
    the type kept (``1``, ``1.0`` and ``True`` are different options)."""
    if isinstance(value, Mapping):
        return ("dict", tuple(sorted((str(k), _freeze(v)) for k, v in value.items())))
    if isinstance(value, (list, tuple)):
        return ("list", tuple(_freeze(v) for v in value))
    try:
        hash(value)
    except TypeError as e:
        raise TypeError(f"reconstructor option value {value!r} is not hashable") from e
    return (type(value).__qualname__, value)
