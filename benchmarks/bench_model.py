"""Network speed and memory on a CPU: forward and whole ``reconstruct`` at M points.

    python benchmarks/bench_model.py [--checkpoint objectrec/weights] [--points 4096]
        [--threads 2] [--reps 5] [--cases "foreign 300k" "face work 300k" ...]

Each case runs in its own process (so peak memory is its own), on one
generated cabinet's fused surface. Prints one table: median seconds (wall,
and CPU: all of the process's threads, which a loaded machine does not
inflate as it does the wall time), peak RSS (MiB, the process after loading
the network and the data, and at its peak), and the ratio of each case's
time to the fp32 forward of the same run.
"""

from __future__ import annotations

import argparse
import json
import re
import resource
import statistics
import subprocess
import sys
import time

CASES = (
    "forward fp32", "forward bf16", "forward fp32 M/2", "forward mirror", "reconstruct fp32",
    "reconstruct bf16", "reconstruct no split", "reconstruct mirror", "reconstruct no reobserve",
    "foreign 150k", "foreign 150k no reobserve", "reconstruct no refine", "refine",
    "foreign 65k", "foreign 300k", "face work 300k",
)  # fmt: skip
"""``reconstruct no split`` is fp32 with ``split=0``: the cost of one part per piece.
``mirror`` cases are fp32 with the mirror ensemble (``mirror=True``): the object and
its mirror image through the network in one batch of two, and the merge.
``no reobserve`` cases look at the input as it is (``reobserve=0``) instead of
re-observing it through the training fuser first. ``foreign 150k`` is the
whole ``reconstruct`` (the shipped settings: mirror and re-observation on) of
a mesh another mesher made: the cabinet's staircase marching-cubes surface
(``objectrec.data.meshers.mc``), subdivided and decimated to 150,000 faces;
``foreign 65k`` and ``foreign 300k`` the same at 65,000 and 300,000 faces.
``face work 300k`` is only what grows with the face count, on the 300k mesh:
the input's checks, its cleaning (:func:`objectrec.model.view.clean`), every
face labelled from the sample points and the faces split into links (the
re-observation, the network and refinement left out).
Every ``reconstruct`` case includes the joints' refinement (the default);
``reconstruct no refine`` leaves it out (``refine=""``), and ``refine`` is
:func:`objectrec.refine.refine` alone, on the cabinet's unrefined result."""


def _rss_mib() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def _foreign(obj, faces: int = 150_000):
    """A mesh another mesher made, of ``faces`` faces (see :data:`CASES`)."""
    import trimesh

    from objectrec.data.meshers import mc
    from objectrec.data.observation import ObservationConfig, decimate

    mesh = mc(obj, ObservationConfig(), seed=0).mesh
    mesh = trimesh.Trimesh(mesh.vertices, mesh.faces, process=False)
    while len(mesh.faces) < faces:
        mesh = mesh.subdivide()
    return decimate(mesh, faces)


def _face_work(mesh, points):
    """What ``reconstruct`` does per face, as it does it (see :data:`CASES`);
    ``points`` (M, 3): the sample points, in the mesh's frame."""
    import numpy as np

    from objectrec.model.assemble import _submesh, label_faces
    from objectrec.model.surface import check_mesh
    from objectrec.model.view import clean

    labels = (points[:, 0] > np.median(points[:, 0])).astype(np.int64)  # two links

    def work():
        check_mesh(mesh)
        clean(mesh)
        faces = label_faces(mesh, points, labels)
        for k in (0, 1):
            _submesh(mesh, np.flatnonzero(faces == k), np.zeros(3))

    return work


def _run_case(case: str, checkpoint: str | None, points: int, threads: int, reps: int) -> dict:
    import torch

    from objectrec.data import procedural
    from objectrec.data.observation import ObservationConfig, observe
    from objectrec.model.reconstructor import (
        MirrorConfig,
        MonoArtReconstructor,
        ReconstructorConfig,
        canonical_frame,
        predict,
        sample_surface,
    )

    torch.set_num_threads(threads)
    obj = procedural.generate("StorageFurniture", seed=2_000_001)
    if case.startswith("foreign") or case.startswith("face work"):
        mesh = _foreign(obj, 1000 * int(re.search(r"(\d+)k", case).group(1)))
    else:
        mesh = observe(obj, ObservationConfig(), seed=2_000_001).mesh
    amp = "bf16" in case
    m = points // 2 if "M/2" in case else points
    split = 0.0 if "no split" in case else ReconstructorConfig.split
    mirror = "mirror" in case or case.startswith("foreign")
    reobserve = 0 if "no reobserve" in case else ReconstructorConfig.reobserve
    refine = "" if case in ("reconstruct no refine", "refine") else ReconstructorConfig.refine
    settings = ReconstructorConfig(
        points=m, amp=amp, split=split, mirror=mirror, reobserve=reobserve, refine=refine
    )
    rec = MonoArtReconstructor(checkpoint, settings)
    frame = canonical_frame(mesh)
    raw, n, _ = sample_surface(mesh, m, 0, rec.model.cfg.crease_share)
    p = frame.forward(raw)
    if case.startswith("face work"):
        work = _face_work(mesh, raw)
    elif case.startswith("forward"):

        def work():
            predict(rec.model, p, n, amp, MirrorConfig() if mirror else None)
    elif case == "refine":
        from objectrec.refine import refine as refine_joints

        predicted = rec.reconstruct(mesh)

        def work():
            refine_joints(predicted)
    else:

        def work():
            rec.reconstruct(mesh)

    loaded = _rss_mib()
    work()
    times, cpu = [], []
    for _ in range(reps):
        t, c = time.perf_counter(), time.process_time()
        work()
        times.append(time.perf_counter() - t)
        cpu.append(time.process_time() - c)
    return {"seconds": statistics.median(times), "cpu": statistics.median(cpu),
            "loaded_mib": loaded, "peak_mib": _rss_mib(), "faces": len(mesh.faces),
            "points": m}  # fmt: skip


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--checkpoint", default=None, help="checkpoint folder (default: shipped)")
    parser.add_argument("--points", type=int, default=4096)
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--reps", type=int, default=5)
    parser.add_argument("--cases", nargs="+", default=list(CASES), help="a subset of the cases")
    parser.add_argument("--case", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.case:
        print(
            json.dumps(_run_case(args.case, args.checkpoint, args.points, args.threads, args.reps))
        )
        return
    rows = {}
    if unknown := set(args.cases) - set(CASES):
        parser.error(f"unknown cases {sorted(unknown)}: choose from {', '.join(CASES)}")
    cases = ["forward fp32"] + [c for c in args.cases if c != "forward fp32"]  # the baseline
    for case in cases:
        cmd = [sys.executable, __file__, "--case", case, "--points", str(args.points),
               "--threads", str(args.threads), "--reps", str(args.reps)]  # fmt: skip
        if args.checkpoint:
            cmd += ["--checkpoint", args.checkpoint]
        out = subprocess.run(cmd, check=True, capture_output=True, text=True).stdout
        rows[case] = json.loads(out.strip().splitlines()[-1])
    base = rows["forward fp32"]["seconds"]
    first = next(iter(rows.values()))
    faces = first["faces"]
    print(f"M = {args.points} points, {args.threads} threads, fused cabinet with {faces} faces")
    head = f"{'case':<26}{'faces':>8}{'M':>6}{'s (median)':>12}{'vs fwd fp32':>13}"
    print(f"{head}{'CPU s':>8}{'RSS loaded':>12}{'RSS peak':>10}")
    for case, r in rows.items():
        ratio = r["seconds"] / base
        print(f"{case:<26}{r['faces']:>8}{r['points']:>6}{r['seconds']:>12.3f}{ratio:>12.2f}x"
              f"{r['cpu']:>8.3f}{r['loaded_mib']:>10.0f}MB{r['peak_mib']:>8.0f}MB")  # fmt: skip


if __name__ == "__main__":
    main()
