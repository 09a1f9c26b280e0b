"""Batch scaling: ``build_scenes`` on 20 scenes with 1 and with 2 worker processes.

    python benchmarks/bench_batch.py [--scenes 20] [--reconstructor auto] [--decompose]

The scenes are copies of ``examples/kitchen`` (7 objects each). Each worker
count gets a fresh process pool, so its time includes starting the workers and
loading the reconstructor once per worker. The baseline is 1 worker, measured
in the same run; the ratio is its time over the row's (the speed-up) and the
efficiency is that over the worker count. Collision decomposition is off by
default (``--decompose`` turns it on) so the network and the export dominate.
"""

from __future__ import annotations

import argparse
import shutil
import tempfile
import time
from pathlib import Path

from assetio.collision import CollisionConfig
from scenekit import BuildOptions
from scenekit.batch import build_scenes
from scenekit.pipeline import BUILD_COLLISION

KITCHEN = Path(__file__).resolve().parents[1] / "examples" / "kitchen"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--scenes", type=int, default=20)
    parser.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    parser.add_argument("--reconstructor", default="auto")
    parser.add_argument("--decompose", action="store_true")
    args = parser.parse_args()
    collision = BUILD_COLLISION if args.decompose else CollisionConfig(method="hull")
    options = BuildOptions(reconstructor=args.reconstructor, collision=collision)

    with tempfile.TemporaryDirectory() as tmp:
        scenes = []
        for k in range(args.scenes):
            folder = Path(tmp, "scenes", f"kitchen_{k:02d}")
            shutil.copytree(KITCHEN, folder, ignore=shutil.ignore_patterns("*.py"))
            scenes.append(str(folder / "scene.json"))
        rows = []
        for workers in args.workers:
            out = Path(tmp, f"out_{workers}")
            start = time.perf_counter()
            results = build_scenes(scenes, out, workers=workers, options=options)
            seconds = time.perf_counter() - start
            failed = [r.scene for r in results if r.report is None]
            if failed:
                raise SystemExit(f"{len(failed)} scenes failed: {results[0].error}")
            rows.append((workers, seconds, results[0].report.reconstructor))

    base = rows[0][1]
    print("| workers | scenes | seconds | scenes/s | speed-up vs 1 | efficiency | reconstructor |")
    print("|---:|---:|---:|---:|---:|---:|---|")
    for workers, seconds, name in rows:
        print(
            f"| {workers} | {args.scenes} | {seconds:.1f} | {args.scenes / seconds:.2f} "
            f"| {base / seconds:.2f} | {base / seconds / workers:.2f} | {name} |"
        )


if __name__ == "__main__":
    main()
