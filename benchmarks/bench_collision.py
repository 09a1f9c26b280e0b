"""Collision shapes on every kitchen link: time, pieces and quality per method.

    python benchmarks/bench_collision.py [--build /tmp/kit_coll] [--methods a,b,...]
        [--grid 64] [--samples 20000] [--json out.json]

The links are the parts of the example kitchen as a build writes them
(``objects/<id>/parts/<link>.obj``, world frame, scale baked in); without
``--build`` the kitchen is built once into a temporary folder with
``--no-collision-decomposition``. Every link is decomposed by every method,
one link at a time, the cache cleared before each.

Methods (``assetio.collision.CollisionConfig``):

- ``coacd-today``: the build's CoACD settings before #31 (threshold 0.08,
  resolution 500, 20 MCTS iterations, at most 16 pieces) under its 10 s
  wall-clock budget, a link that runs past it getting its hull (counted in
  ``fallbacks``): what a build gave, and load-dependent by construction;
- ``coacd-today-unbounded``: the same settings with no budget (what those
  settings give when they are allowed to finish);
- ``coacd-fast``: CoACD with settings that finish: threshold 0.15, surface
  resolution 300, preprocessing at 30 voxels, 5 MCTS iterations of depth 2;
- ``vhacd``: V-HACD (``vhacdx``, trimesh's backend), 20k voxels, 16 pieces:
  the default, ``CollisionConfig()``;
- ``components``: one convex hull per connected component;
- ``hull``: one convex hull per link.

Columns: ``wall`` and ``cpu`` (this process and its children) seconds;
``pieces``; ``vol`` the volume of the pieces' union over the part's, on a
grid of ``--grid`` points along the part's longest side (a point is in the
part when open3d's RaycastingScene votes it inside over 5 rays or it lies
within half a cell's diagonal of the surface; in the pieces when it is inside
any piece's half-spaces or as near a piece's surface), 1 is exact and above
1 is filled openings; ``iou`` the same grids' intersection over union;
``haus`` the symmetric Hausdorff distance between the part's surface and the
pieces' surfaces (``--samples`` points on each, seeded), in % of the part's
bounding-box diagonal. The summary gives each method's totals and means and
its ratios against ``coacd-today`` measured in the same run.
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import trimesh

from assetio import collision
from assetio.collision import CollisionConfig, CollisionError, convex_hull

REPO = Path(__file__).resolve().parents[1]
KITCHEN = REPO / "examples" / "kitchen" / "scene.json"

_TODAY = dict(method="coacd", threshold=0.08, max_pieces=16, resolution=500, mcts_iterations=20)
METHODS = {
    "coacd-today": CollisionConfig(**_TODAY, timeout=10.0),
    "coacd-today-unbounded": CollisionConfig(**_TODAY),
    "coacd-fast": CollisionConfig(
        method="coacd",
        threshold=0.15,
        resolution=300,
        preprocess_resolution=30,
        mcts_iterations=5,
        mcts_depth=2,
    ),
    "vhacd": CollisionConfig(),
    "components": CollisionConfig(method="components"),
    "hull": CollisionConfig(method="hull"),
}
BASELINE = "coacd-today"


def kitchen_links(build: Path | None) -> dict[str, trimesh.Trimesh]:
    """``"<object>/<link>"`` → the link's mesh, from a build of the kitchen."""
    if build is None:
        build = Path(tempfile.mkdtemp(prefix="bench_collision_")) / "kitchen"
        cmd = ["scenekit", "build", str(KITCHEN), "-o", str(build), "--no-collision-decomposition"]
        subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
    files = sorted(build.glob("objects/*/parts/*.obj"))
    if not files:
        raise SystemExit(f"{build}: no objects/*/parts/*.obj (not a scenekit build?)")
    return {
        f"{f.parent.parent.name}/{f.stem}": trimesh.load(f, process=False, force="mesh")
        for f in files
    }


def _cpu() -> float:
    use = [resource.getrusage(who) for who in (resource.RUSAGE_SELF, resource.RUSAGE_CHILDREN)]
    return sum(u.ru_utime + u.ru_stime for u in use)


def run(mesh: trimesh.Trimesh, config: CollisionConfig) -> tuple[tuple, float, float, bool]:
    """Pieces, wall and CPU seconds, and whether the link fell back to its hull
    for lack of time (``coacd-today``'s budget)."""
    collision._cache.clear()
    wall, cpu = time.perf_counter(), _cpu()
    try:
        pieces, fell_back = collision.decompose(mesh, config), False
    except CollisionError:
        pieces, fell_back = (convex_hull(mesh),), True
    return pieces, time.perf_counter() - wall, _cpu() - cpu, fell_back


def _scene(meshes):
    import open3d as o3d

    scene = o3d.t.geometry.RaycastingScene()
    for m in meshes:
        scene.add_triangles(
            o3d.core.Tensor(np.asarray(m.vertices, np.float32)),
            o3d.core.Tensor(np.asarray(m.faces, np.uint32)),
        )
    return scene


def _distance(scene, points: np.ndarray) -> np.ndarray:
    import open3d as o3d

    return scene.compute_distance(o3d.core.Tensor(points.astype(np.float32))).numpy()


def quality(part: trimesh.Trimesh, pieces, grid: int, samples: int) -> dict[str, float]:
    """Union-volume ratio, IoU and symmetric Hausdorff (% of the diagonal)."""
    import open3d as o3d

    lo, hi = part.bounds
    pitch = float((hi - lo).max()) / grid
    axes = [np.arange(a - pitch, b + 1.5 * pitch, pitch) for a, b in zip(lo, hi, strict=True)]
    points = np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, 3)
    band = 0.5 * np.sqrt(3) * pitch
    part_scene, piece_scene = _scene([part]), _scene(pieces)
    query = o3d.core.Tensor(points.astype(np.float32))
    in_part = part_scene.compute_occupancy(query, nsamples=5).numpy() > 0.5
    in_part |= _distance(part_scene, points) <= band
    in_pieces = _distance(piece_scene, points) <= band
    for p in pieces:  # a convex piece: inside all of its faces' half-spaces
        planes = np.einsum("fk,fk->f", p.face_normals, p.triangles[:, 0])
        in_pieces |= np.all(points @ p.face_normals.T <= planes + 1e-9, axis=1)
    union = np.logical_or(in_part, in_pieces).sum()
    rng = np.random.default_rng(0)
    on_part, _ = trimesh.sample.sample_surface(part, samples, seed=rng)
    surface = trimesh.util.concatenate(pieces)
    on_pieces, _ = trimesh.sample.sample_surface(surface, samples, seed=rng)
    haus = max(_distance(piece_scene, on_part).max(), _distance(part_scene, on_pieces).max())
    return {
        "vol": float(in_pieces.sum() / max(in_part.sum(), 1)),
        "iou": float(np.logical_and(in_part, in_pieces).sum() / max(union, 1)),
        "haus": float(100 * haus / np.linalg.norm(hi - lo)),
    }


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--build", type=Path, help="a kitchen build (default: build one)")
    ap.add_argument("--methods", default=",".join(METHODS), help="comma-separated")
    ap.add_argument("--grid", type=int, default=64)
    ap.add_argument("--samples", type=int, default=20000)
    ap.add_argument("--json", type=Path, help="write every row here")
    args = ap.parse_args(argv)
    methods = [m.strip() for m in args.methods.split(",") if m.strip()]
    unknown = sorted(set(methods) - set(METHODS))
    if unknown:
        ap.error(f"--methods: unknown {', '.join(unknown)} (choose from {', '.join(METHODS)})")
    links = kitchen_links(args.build)
    rows = []
    print("| link | faces | method | wall s | cpu s | pieces | max verts | vol | iou | haus % |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for name, mesh in links.items():
        for method in methods:
            pieces, wall, cpu, fell_back = run(mesh, METHODS[method])
            row = {"link": name, "faces": len(mesh.faces), "method": method, "wall": wall,
                   "cpu": cpu, "pieces": len(pieces), "fallback": fell_back,
                   "max_vertices": max(len(p.vertices) for p in pieces),
                   **quality(mesh, pieces, args.grid, args.samples)}  # fmt: skip
            rows.append(row)
            cells = [name, row["faces"], method + " (hull: budget)" * fell_back, f"{wall:.2f}",
                     f"{cpu:.2f}", row["pieces"], row["max_vertices"], f"{row['vol']:.3f}",
                     f"{row['iou']:.3f}", f"{row['haus']:.2f}"]  # fmt: skip
            print("| " + " | ".join(map(str, cells)) + " |", flush=True)
    print()
    _summary(rows, methods)
    if args.json:
        args.json.write_text(json.dumps(rows, indent=1) + "\n")


def _summary(rows: list[dict], methods: list[str]) -> None:
    def total(method: str, key: str) -> float:
        return sum(r[key] for r in rows if r["method"] == method)

    def mean(method: str, key: str) -> float:
        return float(np.mean([r[key] for r in rows if r["method"] == method]))

    n = len({r["link"] for r in rows})
    print(f"{n} links; ratios against {BASELINE} in the same run")
    print("| method | wall s | cpu s | ×wall | pieces | fallbacks | mean vol | mean iou | "
          "mean haus % | max haus % | ×haus |")  # fmt: skip
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    base = BASELINE if BASELINE in methods else None
    for m in methods:
        of = [r for r in rows if r["method"] == m]
        cells = [m, f"{total(m, 'wall'):.1f}", f"{total(m, 'cpu'):.1f}",
                 f"{total(m, 'wall') / total(base, 'wall'):.2f}" if base else "-",
                 f"{total(m, 'pieces'):.0f}", sum(r["fallback"] for r in of),
                 f"{mean(m, 'vol'):.3f}", f"{mean(m, 'iou'):.3f}", f"{mean(m, 'haus'):.2f}",
                 f"{max(r['haus'] for r in of):.2f}",
                 f"{mean(m, 'haus') / mean(base, 'haus'):.2f}" if base else "-"]  # fmt: skip
        print("| " + " | ".join(map(str, cells)) + " |")


if __name__ == "__main__":
    sys.exit(main())
