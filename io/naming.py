"""Names that are safe as USD prim names, MJCF names and file names."""

from __future__ import annotations

import re
from collections.abc import Iterable

__all__ = ["safe_names"]


def safe_names(names: Iterable[str], reserved: Iterable[str] = ()) -> dict[str, str]:
    """Map each name to a unique identifier (letters, digits, ``_``; not starting with a digit)."""
    taken = set(reserved)
    out: dict[str, str] = {}
    for name in names:
        base = re.sub(r"[^A-Za-z0-9_]", "_", name) or "_"
        if not (base[0].isalpha() or base[0] == "_"):
            base = "_" + base
        candidate, k = base, 1
        while candidate in taken:
            candidate, k = f"{base}_{k}", k + 1
        taken.add(candidate)
        out[name] = candidate
    return out
