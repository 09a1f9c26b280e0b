"""Reconstructors by name: the one place a reconstructor is made.

``create(name, device=..., **options)`` finds the factory called ``name`` and
calls it. Names come from, in this order:

1. the built-in baselines (``rigid``, ``oracle``, ``front-panels``) and the
   names given to :func:`register` in this process;
2. the entry points of the ``objectrec.reconstructors`` group of installed
   distributions, whose target is the factory (this project's
   ``pyproject.toml`` declares the network this way)::

       [project.entry-points."objectrec.reconstructors"]
       monoart = "objectrec.model.reconstructor:MonoArtReconstructor"

3. a name of the form ``module:attr``, imported directly.

A factory is called with the keyword ``options`` (``-O KEY=VALUE`` on the
command lines) and, if it takes a ``device`` argument (or ``**kwargs``), with
``device=``. It returns an object that satisfies
:class:`objectrec.Reconstructor`. A factory without a ``device`` argument
runs on the CPU: asking it for another device is an :class:`UnknownOption`.

Every error here is a :class:`RegistryError` (a ``ValueError``).
"""

from __future__ import annotations

import importlib
import inspect
import json
from collections.abc import Callable, Iterable
from importlib.metadata import entry_points

from .errors import ObjectrecError
from .protocol import Reconstructor

__all__ = [
    "ENTRY_POINT_GROUP",
    "DeviceUnavailable",
    "RegistryError",
    "UnknownOption",
    "UnknownReconstructor",
    "available",
    "check_device",
    "create",
    "parse_options",
    "register",
]

ENTRY_POINT_GROUP = "objectrec.reconstructors"

Factory = Callable[..., Reconstructor]

_FACTORIES: dict[str, Factory | str] = {
    "rigid": "objectrec.eval.baselines:RigidBaseline",
    "oracle": "objectrec.eval.baselines:OracleBaseline",
    "front-panels": "objectrec.eval.baselines:FrontPanelBaseline",
}
"""Built-ins (as ``module:attr``, imported when first made) and registered factories."""


class RegistryError(ObjectrecError, ValueError):
    """A reconstructor cannot be made as asked; the message says which and why."""


class UnknownReconstructor(RegistryError):
    """No reconstructor of that name is registered, installed or importable."""


class UnknownOption(RegistryError, TypeError):
    """A reconstructor was given options its factory does not take.

    Also a ``TypeError``, as Python's own unexpected keyword argument is.
    """

    def __init__(self, name: str, unknown: Iterable[str], known: Iterable[str] | None = None):
        self.name, self.unknown = name, sorted(unknown)
        self.known = None if known is None else sorted(known)
        what = ", ".join(repr(k) for k in self.unknown)
        plural = "s" if len(self.unknown) > 1 else ""
        takes = f" (it takes: {', '.join(self.known) or 'none'})" if self.known is not None else ""
        super().__init__(f"reconstructor {name!r}: unknown option{plural} {what}{takes}")


class DeviceUnavailable(RegistryError):
    """The device asked for is not there (e.g. ``cuda`` on a machine without CUDA)."""


def register(name: str, factory: Factory) -> None:
    """Make ``factory`` available as ``create(name, ...)``; a name registered again is replaced."""
    if not name or ":" in name:
        raise ValueError(f"reconstructor name {name!r}: must be non-empty, without ':'")
    if not callable(factory):
        raise TypeError(f"reconstructor {name!r}: the factory {factory!r} is not callable")
    _FACTORIES[name] = factory


def parse_options(pairs: Iterable[str]) -> dict:
    """``["KEY=VALUE", ...]`` (``-O KEY=VALUE`` on the command lines) as keyword options.

    VALUE is read as JSON when it parses (``3``, ``0.5``, ``true``, ``[1, 2]``),
    else kept as a string; a pair without ``=`` or whose KEY is not a Python
    identifier is a ``ValueError`` naming it.
    """
    options = {}
    for pair in pairs:
        key, sep, value = pair.partition("=")
        if not sep or not key.isidentifier():
            raise ValueError(f"--option {pair!r}: expected KEY=VALUE, KEY a Python identifier")
        try:
            options[key] = json.loads(value)
        except ValueError:
            options[key] = value
    return options


def _entry_points() -> dict[str, object]:
    return {ep.name: ep for ep in entry_points(group=ENTRY_POINT_GROUP)}


def available() -> list[str]:
    """Every name :func:`create` knows without ``module:attr``: built-ins, registered, installed."""
    return sorted(set(_FACTORIES) | set(_entry_points()))


def check_device(device: str) -> None:
    """A :class:`DeviceUnavailable` unless torch can run on ``device`` here.

    ``"cpu"`` is always there (and needs no torch); ``"cuda"`` or ``"cuda:N"``
    needs a CUDA build of torch that sees that GPU.
    """
    if device == "cpu":
        return
    try:
        import torch
    except ImportError as e:
        raise DeviceUnavailable(f"device {device!r}: torch is not installed") from e
    try:
        parsed = torch.device(device)
    except (RuntimeError, TypeError) as e:
        raise DeviceUnavailable(f"device {device!r}: not a torch device ({e})") from e
    if parsed.type == "cuda":
        if not torch.cuda.is_available():
            raise DeviceUnavailable(
                f"device {device!r}: CUDA is not available (torch {torch.__version__} "
                "sees no CUDA GPU); use device 'cpu'"
            )
        count = torch.cuda.device_count()
        if parsed.index is not None and parsed.index >= count:
            raise DeviceUnavailable(f"device {device!r}: there are {count} CUDA device(s)")


def create(name: str, device: str = "cpu", **options) -> Reconstructor:
    """A new reconstructor ``name`` on ``device``, made with the keyword ``options``.

    Raises:
        UnknownReconstructor: no such name, or ``module:attr`` cannot be imported.
        UnknownOption: an option (or a device other than ``"cpu"``) its factory does not take.
        DeviceUnavailable: ``device`` is not there (``"cuda"`` without CUDA).
        RegistryError: the factory failed (e.g. its checkpoint is missing) or
            returned something that is not a :class:`~objectrec.Reconstructor`.
    """
    check_device(device)
    factory = _factory(name)
    kwargs = _arguments(name, factory, device, options)
    try:
        made = factory(**kwargs)
    except RegistryError:
        raise
    except TypeError as e:
        raise RegistryError(f"reconstructor {name!r}: bad options {options}: {e}") from e
    except Exception as e:  # e.g. a network whose checkpoint is missing
        raise RegistryError(
            f"reconstructor {name!r}: cannot be made ({type(e).__name__}: {e})"
        ) from e
    if not isinstance(made, Reconstructor):
        raise RegistryError(
            f"reconstructor {name!r}: {factory!r} returned {type(made).__name__}, which has no "
            "'name' and 'reconstruct(mesh, *, category=None)'"
        )
    return made


def _arguments(name: str, factory: Factory, device: str, options: dict) -> dict:
    """The keyword arguments ``factory`` is called with; an :class:`UnknownOption`
    for an option its signature cannot take (a ``**kwargs`` factory checks its own)."""
    try:
        params = inspect.signature(factory).parameters.values()
    except (TypeError, ValueError):  # no signature to read: let the call decide
        return {**options, "device": device} if device != "cpu" else dict(options)
    if any(p.kind is p.VAR_KEYWORD for p in params):
        return {**options, "device": device}
    known = {p.name for p in params if p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY)}
    unknown = set(options) - known
    if device != "cpu" and "device" not in known:
        unknown.add("device")
    if unknown:
        raise UnknownOption(name, unknown, known)
    return {**options, "device": device} if "device" in known else dict(options)


def _factory(name: str) -> Factory:
    target = _FACTORIES.get(name)
    if target is None:
        eps = _entry_points()
        if name in eps:
            return _load(name, eps[name].load)
        if ":" not in name:
            raise UnknownReconstructor(
                f"unknown reconstructor {name!r} (available: {', '.join(available())}; "
                "or module:factory)"
            )
        target = name
    if isinstance(target, str):
        module, _, attr = target.partition(":")
        return _load(name, lambda: getattr(importlib.import_module(module), attr))
    return target


def _load(name: str, load: Callable[[], Factory]) -> Factory:
    try:
        return load()
    except (ImportError, AttributeError) as e:
        raise UnknownReconstructor(f"reconstructor {name!r}: cannot load ({e})") from e
