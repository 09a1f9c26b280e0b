"""``scenekit``: the command line.

    scenekit export-example cabinet -o out/     # a shipped object as USD + URDF + MJCF

``export-example`` writes one of :mod:`assetio.examples`' objects, with
convex-decomposed collision shapes, as ``out/<name>.usda`` (one stage,
fixed to the world, on a ground plane), ``out/urdf/<name>.urdf`` and
``out/mjcf/<name>.xml``, each beside its ``meshes/``. The folder appears whole
or not at all.

Exit codes: 0 done, 1 the export failed, 2 bad command line.
"""

from __future__ import annotations

import argparse
import logging
import shutil
import sys
import tempfile
from pathlib import Path

EXAMPLES = ("cabinet", "laptop", "door_with_handle")


def _export_example(name: str, out: Path, decompose: bool) -> list[Path]:
    from assetio import examples, write_mjcf, write_urdf, write_usd
    from assetio.collision import CollisionConfig, with_collision

    obj = with_collision(
        getattr(examples, name)(), CollisionConfig(method="coacd" if decompose else "hull")
    )
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.", dir=out.parent))
    try:
        files = [
            write_usd(tmp / f"{name}.usda", obj),
            write_urdf(obj, tmp / "urdf" / f"{name}.urdf"),
            write_mjcf(obj, tmp / "mjcf" / f"{name}.xml"),
        ]
        if out.exists():
            shutil.rmtree(out)
        tmp.rename(out)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return [out / f.relative_to(tmp) for f in files]


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="scenekit", description=__doc__.split("\n")[0])
    parser.add_argument("-v", "--verbose", action="store_true", help="log progress")
    sub = parser.add_subparsers(dest="command", required=True)
    ex = sub.add_parser("export-example", help="export a shipped example object")
    ex.add_argument("name", choices=EXAMPLES)
    ex.add_argument("-o", "--out", type=Path, required=True, help="output folder")
    ex.add_argument(
        "--no-collision-decomposition",
        action="store_true",
        help="one convex hull per link instead of a convex decomposition",
    )
    return parser


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    logging.basicConfig(
        level=logging.INFO if args.verbose else logging.WARNING, format="%(levelname)s %(message)s"
    )
    try:
        files = _export_example(args.name, args.out, not args.no_collision_decomposition)
    except Exception as e:
        print(f"scenekit {args.command}: {e}", file=sys.stderr)
        return 1
    for f in files:
        print(f)
    return 0


if __name__ == "__main__":
    sys.exit(main())
