"""Runs one CoACD decomposition in a child process (see :mod:`assetio.collision`).

Run as ``python -m assetio._coacd_worker PARENT_PID``; it ends itself soon
after that process dies. Reads an ``.npz`` (vertices, faces, and the keyword
arguments as a JSON string) on stdin and writes an ``.npz`` of pieces
(``v0``, ``f0``, ``v1``, ...) on stdout. Running CoACD out of process lets
the parent stop it at a deadline and survive a crash inside the C++ library.
"""

from __future__ import annotations

import io
import json
import sys

import numpy as np

from assetio.processes import exit_with_parent


def main() -> None:
    exit_with_parent(int(sys.argv[1]))  # a killed build leaves no decomposition running
    data = np.load(io.BytesIO(sys.stdin.buffer.read()))
    kwargs = json.loads(str(data["kwargs"]))
    import coacd

    coacd.set_log_level("error")
    parts = coacd.run_coacd(
        coacd.Mesh(data["vertices"].astype(np.float64), data["faces"].astype(np.int32)), **kwargs
    )
    out = {}
    for k, (v, f) in enumerate(parts):
        out[f"v{k}"] = np.asarray(v, dtype=np.float64)
        out[f"f{k}"] = np.asarray(f, dtype=np.int64)
    buf = io.BytesIO()
    np.savez(buf, **out)
    sys.stdout.buffer.write(buf.getvalue())


if __name__ == "__main__":
    main()
