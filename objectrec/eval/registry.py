"""Reconstructors by name, for ``objectrec eval --reconstructor NAME``.

The built-in baselines are always there. Others are found in three ways:

1. a module calls :func:`register` when it is imported. The packages named in
   :data:`PLUGIN_MODULES` (the network, ``objectrec.model``) are imported the
   first time a name is looked up, so registering there is enough::

       # objectrec/model/__init__.py
       from objectrec.eval import register
       register("monoart", MonoArtReconstructor.from_checkpoint)

2. an installed distribution declares an entry point in the
   ``objectrec.reconstructors`` group whose target is the factory::

       [project.entry-points."objectrec.reconstructors"]
       monoart = "objectrec.model.reconstructor:MonoArtReconstructor"

3. a name of the form ``module:attr`` is imported directly.

A factory is called with the keyword options of ``create(name, **options)``
(``--option KEY=VALUE`` on the command line; none by default) and returns an
object that satisfies :class:`objectrec.protocol.Reconstructor`
(``objectrec.ReconstructorProtocol``).
"""

from __future__ import annotations

import importlib
import logging
from collections.abc import Callable
from importlib.metadata import entry_points

from objectrec.protocol import Reconstructor

from .baselines import FrontPanelBaseline, OracleBaseline, RigidBaseline

__all__ = [
    "ENTRY_POINT_GROUP",
    "PLUGIN_MODULES",
    "UnknownReconstructor",
    "available",
    "create",
    "register",
]

log = logging.getLogger(__name__)

ENTRY_POINT_GROUP = "objectrec.reconstructors"

PLUGIN_MODULES = ("objectrec.model",)
"""Packages imported before a name is looked up, so that their ``register`` calls run."""

Factory = Callable[..., Reconstructor]

_FACTORIES: dict[str, Factory] = {
    "rigid": RigidBaseline,
    "oracle": OracleBaseline,
    "front-panels": FrontPanelBaseline,
}
_PLUGIN_ERRORS: dict[str, str] = {}
_plugins_loaded = False


class UnknownReconstructor(KeyError):
    """No reconstructor of that name can be made."""

    def __str__(self) -> str:
        return str(self.args[0])


def register(name: str, factory: Factory) -> None:
    """Make ``factory(**options)`` available as ``--reconstructor name``.

    Registering a name again replaces the earlier factory.
    """
    if not name or ":" in name:
        raise ValueError(f"reconstructor name {name!r}: must be non-empty, without ':'")
    if not callable(factory):
        raise TypeError(f"reconstructor {name!r}: the factory {factory!r} is not callable")
    _FACTORIES[name] = factory


def _load_plugins() -> None:
    global _plugins_loaded
    if _plugins_loaded:
        return
    _plugins_loaded = True
    for module in PLUGIN_MODULES:
        try:
            importlib.import_module(module)
        except ModuleNotFoundError as e:
            if e.name is not None and module.startswith(e.name):
                continue  # the package is not there (yet): nothing to register
            _PLUGIN_ERRORS[module] = f"{type(e).__name__}: {e}"
        except Exception as e:  # a broken plug-in must not hide the baselines
            _PLUGIN_ERRORS[module] = f"{type(e).__name__}: {e}"
        if module in _PLUGIN_ERRORS:
            log.warning("cannot import %s: %s", module, _PLUGIN_ERRORS[module])


def _entry_points() -> dict[str, object]:
    return {ep.name: ep for ep in entry_points(group=ENTRY_POINT_GROUP)}


def available() -> list[str]:
    """Every registered name: built-ins, plug-in modules and entry points."""
    _load_plugins()
    return sorted(set(_FACTORIES) | set(_entry_points()))


def create(name: str, **options) -> Reconstructor:
    """A new reconstructor for ``name`` (a registered name or ``module:attr``).

    ``options`` are passed to its factory as keyword arguments.
    """
    _load_plugins()
    factory = _factory(name)
    try:
        made = factory(**options)
    except TypeError as e:
        raise UnknownReconstructor(f"reconstructor {name!r}: bad options {options}: {e}") from e
    except Exception as e:  # e.g. a network whose checkpoint is missing
        raise UnknownReconstructor(
            f"reconstructor {name!r}: cannot be made ({type(e).__name__}: {e})"
        ) from e
    if not isinstance(made, Reconstructor):
        raise UnknownReconstructor(
            f"reconstructor {name!r}: {factory!r} returned {type(made).__name__}, which has no "
            "'name' and 'reconstruct(mesh, *, category=None)'"
        )
    return made


def _factory(name: str) -> Factory:
    if name in _FACTORIES:
        return _FACTORIES[name]
    eps = _entry_points()
    if name in eps:
        return eps[name].load()
    if ":" in name:
        module, _, attr = name.partition(":")
        try:
            return getattr(importlib.import_module(module), attr)
        except (ImportError, AttributeError) as e:
            raise UnknownReconstructor(f"reconstructor {name!r}: cannot load ({e})") from e
    broken = "".join(f"; {m} failed to import ({err})" for m, err in _PLUGIN_ERRORS.items())
    raise UnknownReconstructor(
        f"unknown reconstructor {name!r} (available: {', '.join(available())}){broken}"
    )
