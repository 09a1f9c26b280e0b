"""Scoring cost: seconds per object of ``evaluate_object`` at several point counts.

    python benchmarks/bench_eval.py [--count 4] [--points 3000 10000 30000 100000]

Scores the ``rigid`` baseline on the first ``count`` objects of the assetio
examples, observed plainly, at each ``EvalConfig.points``; prints seconds per
object and the overall CD and F-score, so the cost of a point count can be
set against how much the scores move (the default is 10,000; the paper uses
100,000). The first row is the baseline the ratio column divides by.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from assetio import examples
from objectrec.eval import EvalConfig, RigidBaseline, evaluate_sample, observe

OBJECTS = ("cabinet", "laptop", "door_with_handle")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--count", type=int, default=len(OBJECTS), help="objects per row")
    parser.add_argument("--points", type=int, nargs="+", default=[3000, 10_000, 30_000, 100_000])
    args = parser.parse_args()
    names = OBJECTS[: args.count]
    samples = [observe(getattr(examples, n)(), seed=k) for k, n in enumerate(names)]
    rows = []
    for points in args.points:
        config = EvalConfig(points=points)
        t = time.perf_counter()
        results = [evaluate_sample(RigidBaseline(), s, config) for s in samples]
        seconds = (time.perf_counter() - t) / len(samples)
        cd = float(np.mean([r.metrics.cd for r in results]))
        f = float(np.mean([r.metrics.fscore for r in results]))
        rows.append((points, seconds, cd, f))
    print(f"{'points':>8} {'s/object':>9} {'ratio':>6} {'CD':>9} {'F@0.05':>7}")
    for points, seconds, cd, f in rows:
        print(f"{points:>8} {seconds:>9.3f} {seconds / rows[0][1]:>6.2f} {cd:>9.5f} {f:>7.3f}")


if __name__ == "__main__":
    main()
