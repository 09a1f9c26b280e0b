"""The proposals ablation: the reconstructor with proposals on, then off, in one process.

    python benchmarks/ablate_proposals.py [--partnet ../shared/data/partnet-dev]
        [--per-category 2] [--out /tmp]

Both runs import the same code (``objectrec eval`` run twice would pick up
whatever the tree holds when each starts). Each writes the usual report
(``metrics.json``, ``table.md``, ``objects.csv``) to ``<out>/abl_<set>_<0|1>``
and prints its overall figures: fused, yaw 0, on partnet-dev (if present)
and the procedural test split.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--partnet", type=Path, default=Path("../shared/data/partnet-dev"))
    parser.add_argument("--per-category", type=int, default=2)
    parser.add_argument("--out", type=Path, default=Path("/tmp"))
    args = parser.parse_args()

    from objectrec.eval.cli import _held_out_variants
    from objectrec.eval.datasets import open_dataset
    from objectrec.eval.report import write_report
    from objectrec.eval.runner import evaluate_dataset
    from objectrec.model.reconstructor import MonoArtReconstructor

    sets = [("pt", "procedural:test", args.per_category)]
    if args.partnet.is_dir():
        sets.insert(0, ("pn", str(args.partnet), None))
    keys = ("objects", "fscore", "type_acc", "axis_err", "pivot_err", "miou", "n_missed",
            "n_spurious", "seconds")  # fmt: skip
    for tag, spec, per_category in sets:
        dataset = open_dataset(spec, per_category=per_category)
        for on in (True, False):
            start = time.perf_counter()
            results = evaluate_dataset(MonoArtReconstructor(proposals=on), dataset)
            summary = write_report(
                args.out / f"abl_{tag}_{int(on)}", results,
                meta={"proposals": on, "dataset": spec},
                title=f"monoart proposals={int(on)} on {spec}", held_out=_held_out_variants(),
            )  # fmt: skip
            overall = summary["overall"]
            figures = ", ".join(f"{k} {overall[k]:.4g}" for k in keys)
            print(f"{spec} proposals={int(on)} ({time.perf_counter() - start:.0f} s): {figures}")


if __name__ == "__main__":
    main()
