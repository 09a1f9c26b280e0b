"""USD export: time and peak memory against NVIDIA's urdf-usd-converter.

    python benchmarks/bench_export.py [--reps 3] [--baseline-venv .scratch/uuc-venv]

The object is the shipped 5-link cabinet (a body, two doors, two drawers).
Every case runs in its own child process, which imports its libraries, warms
up once, then times ``--reps`` runs and reports the median wall time and the
peak resident memory (``ru_maxrss``), in all and above what the process held
once its libraries were imported (the work's own share). CoACD runs in child
processes (see ``assetio.collision``) whose memory is not counted here.

Cases, for 1 object and for 20 (ours: one stage of 20 placed cabinets; the
baseline: 20 conversions, one robot per call, as it works):

- ``hull``: ``write_usd`` with one convex hull per link (no decomposition);
- ``decompose``: ``with_collision`` (split into components, convex ones
  kept as they are) then ``write_usd``; cache cleared before every run;
- ``coacd``: as ``decompose`` on each link fused into one closed surface
  (voxelised), the form a single-image reconstructor gives, so CoACD does
  the work; cache cleared before every run;
- ``baseline``: ``urdf_usd_converter.Converter().convert`` on our URDF of the
  same object (with the same collision pieces as ``hull``), in its own
  virtual environment (it ships its own pxr). The venv is created with pip on
  first use.

The ratio column is each row's time (and memory) over the baseline's for the
same object count, measured in the same run.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import textwrap
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]

_PRELUDE = """
import json, resource, statistics, sys, time
def rss():
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
def measure(work, reps, before=lambda: None):
    imported = rss(); before(); work(); times = []
    for _ in range(reps):
        before(); t = time.perf_counter(); work(); times.append(time.perf_counter() - t)
    peak = rss()
    print(json.dumps({"seconds": statistics.median(times), "peak_mib": peak,
                      "work_mib": peak - imported}))
"""

_OURS = """
import numpy as np, trimesh
from dataclasses import replace
from assetio import collision, examples, write_usd, write_urdf
from assetio.collision import CollisionConfig, with_collision
from assetio.placement import place
from assetio.transforms import Pose

def fused(obj):
    links = []
    for link in obj.links:
        pitch = max(link.mesh.extents) / 48
        solid = link.mesh.voxelized(pitch).fill().marching_cubes
        solid.apply_transform(link.mesh.voxelized(pitch).transform)
        links.append(replace(link, mesh=solid, collision=None))
    return replace(obj, links=tuple(links))

case, count, out = sys.argv[1], int(sys.argv[2]), sys.argv[3]
obj = examples.cabinet()
if case == "coacd":
    obj = fused(obj)
config = CollisionConfig(method="hull" if case == "hull" else "coacd")

def work():
    ready = with_collision(obj, config)
    placed = [
        place(ready, Pose(translation=(1.2 * (i % 5), 1.0 * (i // 5), 0.0)), id=f"cab_{i}")
        for i in range(count)
    ]
    write_usd(placed, out + "/scene.usda")

if case == "urdf":
    write_urdf(with_collision(obj, config), out + "/cabinet.urdf")
else:
    measure(work, REPS, before=collision._cache.clear)
"""

_BASELINE = """
from urdf_usd_converter import Converter
urdf, count, out = sys.argv[1], int(sys.argv[2]), sys.argv[3]
def work():
    for i in range(count):
        Converter().convert(urdf, f"{out}/cab_{i}")
measure(work, REPS)
"""


def _child(python: str, body: str, args: list[str], reps: int) -> dict | None:
    code = _PRELUDE + f"REPS = {reps}\n" + textwrap.dedent(body)
    env = dict(os.environ, PYTHONWARNINGS="ignore")
    done = subprocess.run(
        [python, "-c", code, *args], capture_output=True, text=True, env=env, check=False
    )
    if done.returncode != 0:
        sys.exit(f"benchmark child failed ({args[0]}):\n{done.stderr[-2000:]}")
    lines = [ln for ln in done.stdout.splitlines() if ln.startswith("{")]
    return json.loads(lines[-1]) if lines else None


def _baseline_python(venv: Path) -> str:
    python = venv / "bin" / "python"
    if not python.exists():
        print(f"creating {venv} with urdf-usd-converter ...", file=sys.stderr)
        subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True)
        subprocess.run(
            [str(python), "-m", "pip", "install", "-q", "urdf-usd-converter"],
            check=True,
            stderr=subprocess.DEVNULL,
        )
    return str(python)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--reps", type=int, default=3)
    parser.add_argument("--counts", type=int, nargs="+", default=[1, 20])
    parser.add_argument("--baseline-venv", type=Path, default=REPO / ".scratch" / "uuc-venv")
    args = parser.parse_args()
    baseline = _baseline_python(args.baseline_venv)

    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        urdf_dir = Path(tmp, "urdf")
        urdf_dir.mkdir()
        _child(sys.executable, _OURS, ["urdf", "1", str(urdf_dir)], 1)
        for count in args.counts:
            out = Path(tmp, f"base_{count}")
            out.mkdir()
            base = _child(
                baseline,
                _BASELINE,
                [str(urdf_dir / "cabinet.urdf"), str(count), str(out)],
                args.reps,
            )
            rows.append(("baseline", count, base, base))
            for case in ("hull", "decompose", "coacd"):
                out = Path(tmp, f"{case}_{count}")
                out.mkdir()
                rows.append(
                    (
                        case,
                        count,
                        _child(sys.executable, _OURS, [case, str(count), str(out)], args.reps),
                        base,
                    )
                )

    print("| case | objects | seconds | x baseline | peak MiB | x baseline | work MiB |")
    print("|---|---:|---:|---:|---:|---:|---:|")
    for case, count, r, base in rows:
        print(
            f"| {case} | {count} | {r['seconds']:.3f} | {r['seconds'] / base['seconds']:.2f} "
            f"| {r['peak_mib']:.0f} | {r['peak_mib'] / base['peak_mib']:.2f} "
            f"| {r['work_mib']:.1f} |"
        )


if __name__ == "__main__":
    main()
