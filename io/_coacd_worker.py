"""Runs one convex decomposition in a child process (see :mod:`assetio.collision`).

Run as ``python PATH/TO/_coacd_worker.py PARENT_PID``; it ends itself soon
after that process dies. Run by path, not as ``-m assetio._coacd_worker``: the
package's imports (trimesh, scipy, ...) would cost every child about a
second of CPU, as much as a small decomposition. Reads an ``.npz`` (vertices, faces, the method,
``"coacd"`` or ``"vhacd"``, and the library's keyword arguments as a JSON
string) on stdin and writes an ``.npz`` of pieces (``v0``, ``f0``, ``v1``, ...)
on stdout. Running the library out of process lets the parent stop it at
once and survive a crash inside the C++ code.
"""

from __future__ import annotations

import importlib.util
import io
import json
import sys
from pathlib import Path

import numpy as np


def _exit_with_parent(parent: int) -> None:
    """:func:`assetio.processes.exit_with_parent`, loaded from its file alone."""
    path = Path(__file__).with_name("processes.py")
    spec = importlib.util.spec_from_file_location("_assetio_processes", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    module.exit_with_parent(parent)


def _coacd(vertices: np.ndarray, faces: np.ndarray, kwargs: dict) -> list:
    import coacd

    coacd.set_log_level("error")
    mesh = coacd.Mesh(vertices.astype(np.float64), faces.astype(np.int32))
    return coacd.run_coacd(mesh, **kwargs)


def _vhacd(vertices: np.ndarray, faces: np.ndarray, kwargs: dict) -> list:
    from vhacdx import compute_vhacd

    # V-HACD takes VTK-style polygons: (3, a, b, c) per triangle, flattened
    polygons = np.column_stack((np.full(len(faces), 3), faces)).ravel().astype(np.uint32)
    return compute_vhacd(vertices.astype(np.float64), polygons, **kwargs)


def main() -> None:
    _exit_with_parent(int(sys.argv[1]))  # a killed build leaves no decomposition running
    data = np.load(io.BytesIO(sys.stdin.buffer.read()))
    run = {"coacd": _coacd, "vhacd": _vhacd}[str(data["method"])]
    parts = run(data["vertices"], data["faces"], json.loads(str(data["kwargs"])))
    out = {}
    for k, (v, f) in enumerate(parts):
        out[f"v{k}"] = np.asarray(v, dtype=np.float64)
        out[f"f{k}"] = np.asarray(f, dtype=np.int64).reshape(-1, 3)
    buf = io.BytesIO()
    np.savez(buf, **out)
    sys.stdout.buffer.write(buf.getvalue())


if __name__ == "__main__":
    main()
