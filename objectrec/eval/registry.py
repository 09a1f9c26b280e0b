"""Moved to :mod:`objectrec.registry`; this name stays for ``objectrec.eval``'s
exports (``from objectrec.eval import create``) and older imports."""

from objectrec.registry import (
    ENTRY_POINT_GROUP,
    DeviceUnavailable,
    RegistryError,
    UnknownOption,
    UnknownReconstructor,
    available,
    check_device,
    create,
    register,
)

__all__ = [
    "ENTRY_POINT_GROUP",
    "DeviceUnavailable",
    "RegistryError",
    "UnknownOption",
    "UnknownReconstructor",
    "available",
    "check_device",
    "create",
    "register",
]
