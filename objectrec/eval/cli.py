"""``objectrec eval``: score a reconstructor on a dataset, the paper's way.

    objectrec eval --reconstructor rigid --dataset procedural:test \\
        --per-category 2 --out runs/rigid

writes ``metrics.json``, ``table.md``, ``objects.csv``, ``categories.png`` and
``errors.png`` under ``--out``, and with ``--worst N`` pictures of the N worst
objects under ``--out/worst/`` (see docs/eval.md). ``--mesher NAME`` and
``--yaw DEG|random`` say how each object is observed; ``--grid`` runs every
mesher at every yaw of :data:`.grid.GRID_YAWS`, each cell's files in its own
sub-folder, and writes ``robustness.md``, ``robustness.json`` and
``robustness.png`` under ``--out``. ``--atlas`` also classifies every part
(:mod:`.atlas`): ``atlas.json``, ``atlas.md`` and ``atlas/<class>.png``;
``--held-out`` keeps a procedural split's held-out structural variants only.
"""

from __future__ import annotations

import argparse
import dataclasses
import logging
import math
import sys
import time
from pathlib import Path

from objectrec import registry
from objectrec.data.meshers import MESHERS

from .atlas import write_atlas
from .datasets import Dataset, DatasetError, open_dataset, parse_yaw
from .grid import GRID_YAWS, cell_dir, cell_figures, write_grid
from .metrics import EvalConfig
from .report import write_report
from .runner import evaluate_dataset
from .samples import DEFAULT_OBSERVATION_POINTS
from .worst import worst_order, write_worst_cases

log = logging.getLogger("objectrec.eval")


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="objectrec eval", description="Evaluate a reconstructor (paper Sec. 4.1 protocol)."
    )
    p.add_argument(
        "-r",
        "--reconstructor",
        required=True,
        help=f"registered name ({', '.join(registry.available())}) or module:factory",
    )
    p.add_argument(
        "-O",
        "--option",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="keyword option for the reconstructor's factory (repeatable; VALUE read as JSON "
        "when it parses, e.g. 3, 0.5, true, else as a string)",
    )
    p.add_argument(
        "-d",
        "--dataset",
        required=True,
        help="examples | procedural:SPLIT | partnet:DIR | DIR (PartNet-Mobility folders)",
    )
    p.add_argument("-o", "--out", required=True, type=Path, help="output folder")
    p.add_argument("--limit", type=int, default=None, help="evaluate the first N objects only")
    p.add_argument(
        "--per-category", type=int, default=None, help="procedural splits: N objects per category"
    )
    p.add_argument("--workers", type=int, default=1, help="worker processes (default 1)")
    p.add_argument(
        "--points", type=int, default=EvalConfig.points, help="surface points per state for CD/F"
    )
    p.add_argument("--states", type=int, default=EvalConfig.n_states, help="articulation states")
    p.add_argument(
        "--obs-points",
        type=int,
        default=DEFAULT_OBSERVATION_POINTS,
        help="labelled observation points per object (part masks)",
    )
    p.add_argument(
        "--mesher",
        choices=tuple(MESHERS),
        default=None,
        help="how each object is observed (default fused; see docs/eval.md)",
    )
    p.add_argument(
        "--plain", action="store_true", help="alias of --mesher plain (the true link surfaces)"
    )
    p.add_argument(
        "--yaw",
        type=_yaw,
        default=0.0,
        metavar="DEG|random",
        help="turn each object (truth and observation) by DEG about +Z through its bbox "
        "centre; random: a seeded uniform yaw per object (default 0)",
    )
    p.add_argument(
        "--grid",
        action="store_true",
        help="every mesher at yaws 0, 90, 180, 270: robustness.md/.json/.png under --out, "
        "each cell's run in <out>/<mesher>_yaw<deg>/",
    )
    p.add_argument("--no-merge-fixed", action="store_true", help="score every link as a part")
    p.add_argument("--seed", type=int, default=0, help="seed of every sampling")
    p.add_argument(
        "--worst",
        type=int,
        default=0,
        metavar="N",
        help="draw the N objects with the lowest F-score (ties: highest axis error) as "
        "worst/<rank>_<category>_<object>.png, prediction beside truth, at rest and open "
        "(default 0: none)",
    )
    p.add_argument(
        "--atlas",
        action="store_true",
        help="classify every true part (found, missed, split, wrong type/axis/pivot) and "
        "predicted part (matched, spurious): atlas.json, atlas.md, atlas/<class>.png",
    )
    p.add_argument(
        "--held-out",
        action="store_true",
        help="procedural splits: only the structural variants no training run sees",
    )
    p.add_argument("-v", "--verbose", action="count", default=0)
    return p


def _yaw(text: str) -> float | str:
    try:
        return parse_yaw(text)
    except ValueError as e:
        raise argparse.ArgumentTypeError(str(e)) from None


def _held_out_variants():
    """The procedural catalogue's held-out variants (None without the data package)."""
    try:
        from objectrec.data.procedural import HELD_OUT_VARIANTS
    except ImportError:
        return None
    return HELD_OUT_VARIANTS


def main(argv: list[str]) -> int:
    args = _parser().parse_args(argv)
    logging.basicConfig(
        level=logging.WARNING - 10 * min(args.verbose, 2),
        format="%(levelname)s %(name)s: %(message)s",
    )
    try:
        options = registry.parse_options(args.option)
        reconstructor = registry.create(args.reconstructor, **options)
    except ValueError as e:  # registry.RegistryError included
        sys.stderr.write(f"objectrec eval: {e}\n")
        return 2
    if args.worst < 0:
        sys.stderr.write(f"objectrec eval: --worst {args.worst}: expected N >= 0\n")
        return 2
    if args.plain and args.mesher not in (None, "plain"):
        sys.stderr.write(f"objectrec eval: --plain and --mesher {args.mesher} disagree\n")
        return 2
    mesher = "plain" if args.plain else (args.mesher or "fused")
    if args.grid and (args.mesher or args.plain or args.yaw != 0.0):
        sys.stderr.write(
            "objectrec eval: --grid runs every mesher and yaw: drop --mesher, --plain and --yaw\n"
        )
        return 2
    cells = [(m, y) for m in MESHERS for y in GRID_YAWS] if args.grid else [(mesher, args.yaw)]
    config = EvalConfig(
        n_states=args.states,
        points=args.points,
        merge_fixed=not args.no_merge_fixed,
        seed=args.seed,
    )
    figures = []
    t0 = time.perf_counter()
    for mesher, yaw in cells:
        out = args.out / cell_dir(mesher, yaw) if args.grid else args.out
        try:
            dataset = open_dataset(
                args.dataset,
                per_category=args.per_category,
                mesher=mesher,
                yaw=yaw,
                points=args.obs_points,
                seed=args.seed,
            )
            dataset = (_held_out_only(dataset) if args.held_out else dataset).head(args.limit)
        except DatasetError as e:
            sys.stderr.write(f"objectrec eval: {e}\n")
            return 2
        if len(dataset) == 0:
            sys.stderr.write(f"objectrec eval: {args.dataset}: no objects\n")
            return 2
        summary = _run(reconstructor, dataset, config, args, out, options)
        figures.append(cell_figures(mesher, yaw, summary["overall"]))
    if args.grid:
        meta = {
            "reconstructor": reconstructor.name,
            "reconstructor_spec": args.reconstructor,
            "reconstructor_options": options,
            "dataset": args.dataset,
            "wall_seconds": time.perf_counter() - t0,
        }
        title = f"{reconstructor.name} on {args.dataset}"
        write_grid(args.out, figures, meta=meta, title=title)
        sys.stdout.write(
            f"grid: {len(figures)} cells in {meta['wall_seconds']:.1f} s; wrote "
            f"{args.out}/robustness.md, robustness.json, robustness.png\n"
        )
    return 1 if all(f["failed"] == f["objects"] for f in figures) else 0


def _run(reconstructor, dataset, config: EvalConfig, args, out: Path, options: dict) -> dict:
    """One evaluation with a progress bar, its files written under ``out``; the summary."""
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TimeRemainingColumn

    what = f"{args.dataset} ({dataset.mesher}, yaw {dataset.yaw})"
    t0 = time.perf_counter()
    with Progress(
        "[progress.description]{task.description}",
        BarColumn(),
        MofNCompleteColumn(),
        TimeRemainingColumn(),
        transient=False,
    ) as bar:
        task = bar.add_task(f"{reconstructor.name} on {what}", total=len(dataset))

        def progress(done: int, total: int, result) -> None:
            bar.update(task, completed=done, description=f"{reconstructor.name}: {result.name}")

        results = evaluate_dataset(
            reconstructor,
            dataset,
            config=config,
            workers=args.workers,
            progress=progress,
            keep_worst=args.worst,
            atlas=args.atlas,
        )
    wall = time.perf_counter() - t0
    worst = write_worst_cases(out, _worst_only(results, args.worst) if args.atlas else results)
    meta = {
        "reconstructor": reconstructor.name,
        "reconstructor_spec": args.reconstructor,
        "reconstructor_options": options,
        "dataset": args.dataset,
        "objects": len(dataset),
        "workers": args.workers,
        "wall_seconds": wall,
        "observation": dataset.mesher,
        "yaw": dataset.yaw,
        "observation_points": args.obs_points,
        "config": {k: getattr(config, k) for k in config.__dataclass_fields__},
        "worst": worst,
    }
    summary = write_report(
        out,
        results,
        meta=meta,
        title=f"{reconstructor.name} on {what}",
        held_out=_held_out_variants(),
    )
    o = summary["overall"]
    sys.stdout.write(
        f"{reconstructor.name} on {what}: {o['objects']} objects ({o['failed']} failed) "
        f"in {wall:.1f} s; CD {o['cd']:.4f}, F {o['fscore']:.3f}, type acc "
        f"{o['type_acc']:.3f}, axis {o['axis_err']:.3f} rad, pivot {o['pivot_err']:.3f}, "
        f"mIoU {o['miou']:.3f}, penetrating {o['n_penetrating']}/{o['n_pred_joints']} joints"
        f"\nwrote {out}/metrics.json, table.md, objects.csv, "
        "categories.png, errors.png" + (f", worst/ ({len(worst)} images)" if worst else "") + "\n"
    )
    if args.atlas:
        a = write_atlas(
            out, results, title=f"{reconstructor.name} on {what}", held_out=_held_out_variants()
        )["overall"]
        share = a["small_missed_share"]
        sys.stdout.write(
            f"atlas: {a['true']} true movable parts: {a['found']} found, {a['missed']} missed "
            f"({a['missed_small']} under 3 % of the surface: "
            f"{100 * share if share is not None else math.nan:.1f} % of all), {a['split']} split, "
            f"{a['wrong_type']} wrong type, {a['wrong_axis']} wrong axis, "
            f"{a['wrong_pivot']} wrong pivot; {a['spurious']} spurious of {a['predicted']} "
            f"predicted\nwrote {out}/atlas.json, atlas.md, atlas/\n"
        )
    return summary


def _worst_only(results: list, n: int) -> list:
    """``results`` with the prediction and truth dropped from all but the ``n`` worst."""
    ranked = sorted(
        (i for i, r in enumerate(results) if r.ok), key=lambda i: worst_order(results[i].metrics, i)
    )
    drawn = set(ranked[:n])
    return [
        r if i in drawn else dataclasses.replace(r, prediction=None, truth=None)
        for i, r in enumerate(results)
    ]


def _held_out_only(dataset: Dataset) -> Dataset:
    """The objects of a procedural split (or shards) whose variant training never sees."""
    held = _held_out_variants()
    if held is None or not dataset.name.startswith(("procedural:", "shards:")):
        raise DatasetError(f"{dataset.name}: --held-out needs a procedural split or shards")
    # a procedural key's loader arguments are (category, seed, variant)
    keys = tuple(k for k in dataset.keys if k[2][2] in held.get(k[1], ()))
    return dataclasses.replace(dataset, keys=keys)
