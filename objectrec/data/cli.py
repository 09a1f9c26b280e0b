"""``objectrec data``: generate shards, preview objects, inspect a shard directory.

::

    objectrec data generate --categories StorageFurniture Table --count 1000 \\
        --seed 0 --split train --out data/train --workers 2
    objectrec data preview --categories StorageFurniture --count 6 --out sheet.png
    objectrec data preview --partnet ../shared/data/partnet-dev --out partnet.png
    objectrec data inspect data/train
"""

from __future__ import annotations

import argparse
import collections
import importlib
import logging
import sys
from collections.abc import Callable
from contextlib import contextmanager
from pathlib import Path

from .errors import DataError
from .observation import ObservationConfig
from .shards import (
    DEFAULT_CATALOGUE,
    SPLITS,
    DatasetSpec,
    plan,
    read_shard,
    shard_paths,
    write_shards,
)

log = logging.getLogger("objectrec.data")


def _categories(values: list[str] | None, catalogue) -> tuple[str, ...]:
    if not values or values == ["all"]:
        return tuple(catalogue.CATEGORIES)
    return tuple(c for value in values for c in value.split(",") if c)


_CATALOGUE_HELP = (
    f"module that makes the objects (default {DEFAULT_CATALOGUE}; "
    "objectrec.data.procedural.composite: fronts tied to no category, for training)"
)

_CATALOGUE_NEEDS = ("CATEGORIES", "variants", "training_variants", "generate")


def _catalogue(name: str):
    """The catalogue module ``name``, or a DataError saying why it cannot be one."""
    try:
        module = importlib.import_module(name)
    except ImportError as e:
        raise DataError(f"--catalogue {name}: cannot import it ({e})") from None
    missing = [attr for attr in _CATALOGUE_NEEDS if not hasattr(module, attr)]
    if missing:
        raise DataError(f"--catalogue {name}: not a catalogue (lacks {', '.join(missing)})")
    return module


def _parser() -> argparse.ArgumentParser:
    common = argparse.ArgumentParser(add_help=False)
    common.add_argument(
        "-v", "--verbose", action="count", default=0, help="more log output (-vv: debug)"
    )
    p = argparse.ArgumentParser(prog="objectrec data", description=__doc__.split("\n")[0])
    sub = p.add_subparsers(dest="command", required=True)

    def command(name: str, help: str) -> argparse.ArgumentParser:
        return sub.add_parser(name, help=help, parents=[common])

    g = command("generate", "write a split of procedural objects as .npz shards")
    g.add_argument("--categories", nargs="+", help="category names (default: all)")
    g.add_argument("--variants", nargs="+", help="only these structural variants (default: all)")
    g.add_argument("--count", type=int, required=True, help="number of objects")
    g.add_argument("--seed", type=int, default=0, help="offset into the split's seed range")
    g.add_argument("--split", choices=sorted(SPLITS), required=True)
    g.add_argument("--out", type=Path, required=True, help="dataset directory")
    g.add_argument("--workers", type=int, default=1, help="processes (default 1)")
    g.add_argument("--points", type=int, default=ObservationConfig.points, help="points per object")
    g.add_argument(
        "--resolution", type=int, default=ObservationConfig.resolution, help="fusing grid cells"
    )
    g.add_argument("--shard-size", type=int, default=64, help="objects per shard")
    g.add_argument("--rotate", action="store_true", help="random turn about +Z per object")
    g.add_argument("--noise", type=float, default=0.0, help="point noise std (canonical units)")
    g.add_argument(
        "--crease-share", type=float, default=0.0,
        help="share of the points drawn at creases, not by area (default 0)",
    )  # fmt: skip
    g.add_argument("--catalogue", default=DEFAULT_CATALOGUE, help=_CATALOGUE_HELP)

    v = command("preview", "contact sheet PNG: objects at rest and fully open")
    v.add_argument("--categories", nargs="+", help="category names (default: all)")
    v.add_argument("--count", type=int, default=6, help="number of objects")
    v.add_argument("--seed", type=int, default=0, help="offset into the split's seed range")
    v.add_argument("--split", choices=sorted(SPLITS), default="train")
    v.add_argument(
        "--partnet", type=Path, help="preview PartNet-Mobility folders under DIR instead"
    )
    v.add_argument("--size", type=int, default=224, help="pixels per view")
    v.add_argument("--columns", type=int, default=3, help="objects per row")
    v.add_argument("--out", type=Path, required=True, help="PNG to write")
    v.add_argument("--catalogue", default=DEFAULT_CATALOGUE, help=_CATALOGUE_HELP)

    i = command("inspect", "summarise a shard directory")
    i.add_argument("dir", type=Path)
    return p


@contextmanager
def _progress_bar(description: str, enabled: bool):
    """Yields a ``progress(done, total)`` callback drawing a rich bar with an ETA."""
    if not enabled:
        yield lambda done, total: None
        return
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        TextColumn,
        TimeElapsedColumn,
        TimeRemainingColumn,
    )

    columns = (
        TextColumn("{task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        TimeElapsedColumn(),
        TextColumn("ETA"),
        TimeRemainingColumn(),
    )
    with Progress(*columns, transient=False) as bar:
        task = bar.add_task(description, total=None)

        def update(done: int, total: int) -> None:
            bar.update(task, completed=done, total=total)

        yield update


def _generate(args) -> int:
    catalogue = _catalogue(args.catalogue)
    spec = DatasetSpec(
        split=args.split,
        categories=_categories(args.categories, catalogue),
        count=args.count,
        seed=args.seed,
        shard_size=args.shard_size,
        observation=ObservationConfig(
            resolution=args.resolution,
            points=args.points,
            rotate=args.rotate,
            noise=args.noise,
            crease_share=args.crease_share,
        ),
        catalogue=args.catalogue,
        variants=tuple(args.variants) if args.variants else None,
    )
    with _progress_bar(f"{spec.split}: objects", sys.stderr.isatty()) as progress:
        paths = write_shards(spec, args.out, workers=args.workers, progress=progress)
    print(f"{args.out}: {spec.count} objects in {len(paths)} shards ({spec.split})")
    return 0


def _preview(args) -> int:
    from .preview import contact_sheet

    if args.partnet is not None:
        from .partnet import load_partnet, partnet_folders

        folders = partnet_folders(args.partnet)[: args.count]
        if not folders:
            raise DataError(f"{args.partnet}: no PartNet-Mobility folders (with mobility.urdf)")
        objects = [load_partnet(f) for f in folders]
        captions = [f"{o.name}" for o in objects]
    else:
        catalogue = _catalogue(args.catalogue)
        spec = DatasetSpec(
            split=args.split,
            categories=_categories(args.categories, catalogue),
            count=args.count,
            seed=args.seed,
            catalogue=args.catalogue,
        )
        items = plan(spec, catalogue)
        objects = [catalogue.generate(it.category, it.seed, it.variant) for it in items]
        captions = [f"{it.category} / {it.variant} / seed {it.seed}" for it in items]
    with _progress_bar("rendering", sys.stderr.isatty()) as progress:
        contact_sheet(
            objects, args.out, captions, size=args.size, columns=args.columns, progress=progress
        )
    print(f"wrote {args.out} ({len(objects)} objects, rest | open)")
    return 0


def _inspect(args) -> int:
    paths = shard_paths(args.dir)
    if not paths:
        raise DataError(f"{args.dir}: no shards")
    by_kind: collections.Counter = collections.Counter()
    joints: collections.Counter = collections.Counter()
    n, points = 0, None
    from .targets import JOINT_TYPES

    for path in paths:
        for item in read_shard(path):
            n += 1
            points = len(item["points"])
            by_kind[(item["category"], item["variant"])] += 1
            joints.update(JOINT_TYPES[t] for t in item["part_joint_type"][item["part_parent"] >= 0])
    print(f"{args.dir}: {n} objects in {len(paths)} shards, {points} points each")
    for (category, variant), count in sorted(by_kind.items()):
        print(f"  {category:<20} {variant:<24} {count}")
    print("  joints: " + ", ".join(f"{k} {v}" for k, v in sorted(joints.items())))
    return 0


_COMMANDS: dict[str, Callable] = {"generate": _generate, "preview": _preview, "inspect": _inspect}


def main(argv: list[str] | None = None) -> int:
    parser = _parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as e:  # argparse exits on --help and on bad arguments
        return int(e.code or 0)
    level = (logging.WARNING, logging.INFO, logging.DEBUG)[min(args.verbose, 2)]
    logging.basicConfig(level=level, format="%(levelname)s %(name)s: %(message)s")
    try:
        return _COMMANDS[args.command](args)
    except (DataError, ValueError) as e:
        print(f"objectrec data {args.command}: {e}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("interrupted; run the same command again to resume", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
