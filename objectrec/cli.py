"""``objectrec``: per-object tools (``objectrec data ...``, ``objectrec eval ...``)."""

from __future__ import annotations

import importlib
import sys

_COMMANDS = {
    "data": ("objectrec.data.cli", "generate, preview and inspect training data"),
    "eval": ("objectrec.eval.cli", "evaluate a reconstructor on a dataset"),
    "train": ("objectrec.train.cli", "train the articulation network"),
}


def _usage() -> str:
    rows = "\n".join(f"  {name:<8}{doc}" for name, (_, doc) in _COMMANDS.items())
    return f"usage: objectrec COMMAND [ARGS...]\n\ncommands:\n{rows}\n"


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or argv[0] in ("-h", "--help"):
        sys.stdout.write(_usage())
        return 0 if argv else 2
    name, rest = argv[0], argv[1:]
    if name not in _COMMANDS:
        sys.stderr.write(f"objectrec: unknown command {name!r}\n\n{_usage()}")
        return 2
    try:
        module = importlib.import_module(_COMMANDS[name][0])
    except ModuleNotFoundError as e:
        sys.stderr.write(f"objectrec {name}: not available ({e})\n")
        return 2
    return int(module.main(rest) or 0)


if __name__ == "__main__":
    sys.exit(main())
