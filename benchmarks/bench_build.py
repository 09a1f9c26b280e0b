"""The kitchen end to end: ``scenekit build`` as a user runs it, against an older commit's.

    python benchmarks/bench_build.py [--baseline 79ab9e2] [--workers 1 2]
        [--decomposition off on] [--reps 1]

Every row is one ``scenekit build examples/kitchen/scene.json`` in a fresh
process (so it includes importing, loading the network and starting any
workers, as a user waits for them), timed from outside; its ``report.json``
gives the time per stage, summed over the objects (``reconstruct``,
``collision``, ``export``; with several workers these overlap, so they add up
to more than the wall time). CPU seconds are the build's and its workers'
together: a loaded machine inflates the wall time, not them. The baseline
is the same build by the commit ``--baseline`` (default: main when issue #31
was taken up), checked out into a temporary git worktree and run there in the
same session, serially and with each decomposition setting; the last column
is the baseline's wall time over each row's with the same decomposition
setting (the speed-up). The median of ``--reps`` runs is reported.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
KITCHEN = ROOT / "examples" / "kitchen" / "scene.json"
STAGES = ("reconstruct", "collision", "export")


def _build(code: Path, out: Path, decomposition: bool, workers: int | None) -> dict:
    """One build by the code in ``code`` (a checkout); wall seconds and report.json's."""
    paths = Path(out.parent, f"paths_{code.name}")
    paths.mkdir(exist_ok=True)
    if not (paths / "assetio").exists():
        (paths / "assetio").symlink_to(code / "io")  # the import name of io/
    env = {**os.environ, "PYTHONPATH": f"{code}{os.pathsep}{paths}"}
    args = ["build", str(KITCHEN), "-o", str(out), "--allow-partial"]
    args += [] if decomposition else ["--no-collision-decomposition"]
    args += [] if workers is None else ["--workers", str(workers)]
    run = f"import sys; from scenekit.cli import main; sys.exit(main({args!r}))"
    cmd = [sys.executable, "-c", run]
    start, used = time.perf_counter(), _children_cpu()
    subprocess.run(cmd, check=True, cwd=code, env=env, capture_output=True)
    wall, cpu = time.perf_counter() - start, _children_cpu() - used
    report = json.loads((out / "report.json").read_text())
    stages = {s: sum(o["timings"].get(s, 0.0) for o in report["objects"]) for s in STAGES}
    return {"wall": wall, "cpu": cpu, "report": report["seconds"], **stages}


def _children_cpu() -> float:
    """CPU seconds of the finished child processes (and the workers they waited for)."""
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def _median(runs: list[dict]) -> dict:
    return {k: statistics.median(r[k] for r in runs) for k in runs[0]}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--baseline", default="79ab9e2", help="the git commit to compare with")
    parser.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    parser.add_argument("--decomposition", nargs="+", choices=("off", "on"), default=["off", "on"])
    parser.add_argument("--reps", type=int, default=1)
    args = parser.parse_args()

    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        base = Path(tmp, "baseline")
        subprocess.run(
            ["git", "worktree", "add", "--detach", str(base), args.baseline],
            check=True, cwd=ROOT, capture_output=True,
        )  # fmt: skip
        try:
            for decomposition in args.decomposition:
                on = decomposition == "on"
                configs = [(f"baseline {args.baseline}", base, None)]
                configs += [(f"this tree, {w} worker(s)", ROOT, w) for w in args.workers]
                for name, code, workers in configs:
                    runs = []
                    for rep in range(args.reps):
                        out = Path(tmp, f"out_{len(rows)}_{rep}")
                        runs.append(_build(code, out, on, workers))
                    rows.append((decomposition, name, _median(runs)))
        finally:
            subprocess.run(
                ["git", "worktree", "remove", "--force", str(base)], cwd=ROOT, capture_output=True
            )

    print(f"kitchen ({KITCHEN.relative_to(ROOT)}), {os.cpu_count()} cores, median of {args.reps}")
    print("| decomposition | build | wall s | CPU s | report s | reconstruct Σ | collision Σ "
          "| export Σ | speed-up vs baseline |")  # fmt: skip
    print("|---|---|---:|---:|---:|---:|---:|---:|---:|")
    baseline = {d: r["wall"] for d, name, r in rows if name.startswith("baseline")}
    for decomposition, name, r in rows:
        print(
            f"| {decomposition} | {name} | {r['wall']:.1f} | {r['cpu']:.1f} | {r['report']:.1f} "
            f"| {r['reconstruct']:.1f} | {r['collision']:.1f} | {r['export']:.1f} "
            f"| {baseline[decomposition] / r['wall']:.2f}x |"
        )


if __name__ == "__main__":
    main()
