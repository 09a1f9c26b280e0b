"""What the geometric part proposals cost per object, against the whole ``reconstruct``.

    python benchmarks/bench_proposals.py [--data ../shared/data/partnet-dev] [--reps 3]
        [--per-category 1]

For each object (the procedural test split's first ``--per-category`` of each
category and the PartNet-Mobility folders under ``--data`` if it exists,
observed as ``objectrec eval`` observes them): the reconstructor's result without
proposals, then :func:`objectrec.proposals.propose` on it (median of
``--reps``), beside the median ``reconstruct`` of the same run. Prints one row
per object (faces, seconds, the share of ``reconstruct``) and the medians.
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path


def _objects(data: Path, per_category: int):
    """(name, observed mesh): the procedural test split's first ``per_category``
    objects of each category, and the PartNet-Mobility folders under ``data``."""
    from objectrec.eval.datasets import open_dataset

    specs = [("procedural:test", per_category)]
    if data.is_dir():
        specs.append((str(data), None))
    for spec, count in specs:
        dataset = open_dataset(spec, per_category=count)
        for i in range(len(dataset)):
            sample = dataset.load(i)
            yield sample.name, sample.mesh


def _median_seconds(fn, reps: int) -> float:
    times = []
    for _ in range(reps):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", type=Path, default=Path("../shared/data/partnet-dev"))
    parser.add_argument("--reps", type=int, default=3)
    parser.add_argument("--per-category", type=int, default=1)
    args = parser.parse_args()

    from objectrec.model.reconstructor import MonoArtReconstructor
    from objectrec.proposals import PROPOSALS_KEY, propose

    net = MonoArtReconstructor(proposals=False)
    print("| object | faces | reconstruct s | proposals s | share | proposals (added) |")
    print("|---|---|---|---|---|---|")
    own, whole = [], []
    for name, mesh in _objects(args.data, args.per_category):
        result = net.reconstruct(mesh)
        t_whole = _median_seconds(lambda m=mesh: net.reconstruct(m), args.reps)
        t_own = _median_seconds(lambda r=result, m=mesh: propose(r, m), args.reps)
        reports = propose(result, mesh).metadata[PROPOSALS_KEY]
        added = sum(r["verdict"] == "added" for r in reports)
        own.append(t_own)
        whole.append(t_whole)
        print(f"| {name} | {len(mesh.faces)} | {t_whole:.3f} | {t_own:.3f} | "
              f"{t_own / t_whole:.3f} | {len(reports)} ({added}) |")  # fmt: skip
    print(
        f"median over {len(own)} objects: proposals {statistics.median(own):.3f} s, "
        f"reconstruct {statistics.median(whole):.3f} s, "
        f"share {statistics.median(o / w for o, w in zip(own, whole, strict=True)):.3f}"
    )


if __name__ == "__main__":
    main()
