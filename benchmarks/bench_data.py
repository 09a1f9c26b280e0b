"""Training-data throughput: objects per second for generation, fusing, and both in shards.

    python benchmarks/bench_data.py [--count 20] [--workers 2] [--categories all]

Prints one table. Fusing at resolution 64 is the baseline of the same run;
the ratio column is each row's objects/s over that baseline. The load average
is printed with it: on a shared machine the figures scale with the free cores.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time

from objectrec.data import procedural
from objectrec.data.observation import ObservationConfig, observe
from objectrec.data.shards import DatasetSpec, plan, write_shards


def _rate(count: int, seconds: float) -> float:
    return count / max(seconds, 1e-9)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--count", type=int, default=20, help="objects per row")
    parser.add_argument("--workers", type=int, default=2, help="processes for the shard row")
    parser.add_argument(
        "--categories", nargs="+", default=["all"], help="category names (default: all)"
    )
    args = parser.parse_args()
    categories = procedural.CATEGORIES if args.categories == ["all"] else tuple(args.categories)
    spec = DatasetSpec("train", categories, args.count)
    items = plan(spec)

    t = time.perf_counter()
    objects = [procedural.generate(it.category, it.seed, it.variant) for it in items]
    rows = [("generate", "-", _rate(len(objects), time.perf_counter() - t))]

    for resolution in (64, 96, 128):
        cfg = ObservationConfig(resolution=resolution)
        t = time.perf_counter()
        for it, obj in zip(items, objects, strict=True):
            observe(obj, cfg, seed=it.seed)
        rows.append(
            (
                f"fuse + sample, resolution {resolution}",
                "1",
                _rate(len(objects), time.perf_counter() - t),
            )
        )

    load_before = ", ".join(f"{x:.1f}" for x in os.getloadavg())
    with tempfile.TemporaryDirectory() as out:
        t = time.perf_counter()
        write_shards(spec, out, workers=args.workers)
        rows.append(
            (f"shards (generate + fuse 96), {args.workers} workers", str(args.workers),
             _rate(args.count, time.perf_counter() - t))
        )  # fmt: skip

    baseline = rows[1][2]
    load = ", ".join(f"{x:.1f}" for x in os.getloadavg())
    print(f"{args.count} objects of {len(categories)} categories")
    print(f"{os.cpu_count()} cores, load average {load} (before the last row: {load_before})")
    print(f"{'stage':<44}{'procs':>6}{'objects/s':>12}{'vs fuse 64':>12}")
    for name, procs, rate in rows:
        print(f"{name:<44}{procs:>6}{rate:>12.2f}{rate / baseline:>11.2f}x")


if __name__ == "__main__":
    main()
