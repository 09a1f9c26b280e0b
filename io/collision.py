"""Collision shapes: a convex decomposition per link.

Simulators collide convex pieces. A link's convex hull is fast but fills
openings (a cabinet body's hull is a solid box, so its doors and drawers could
never close into it); CoACD (Wei et al., SIGGRAPH 2022) splits a mesh into
near-convex pieces that keep the openings.

A link mesh is first split into connected components. A component that is
already convex (a panel, a box, a cylinder: most of what the procedural
generator and CAD-like assets are made of) becomes its own hull at once; only
the concave rest goes to CoACD. CoACD runs in a child process with a
wall-clock budget (:attr:`CollisionConfig.time_budget`): when it runs out,
crashes, fails or is not installed, that part gets its convex hull and the
reason is logged. Its search effort is bounded by :class:`CollisionConfig`
(pieces, tree-search iterations, vertices per piece).

Results are cached in memory by mesh content and settings, so a link
exported to USD, URDF and MJCF is decomposed once. :func:`with_collision`
stores the pieces on the links; :func:`~assetio.placement.scale_object` then
scales them with the link (a scaled convex piece stays convex).
"""

from __future__ import annotations

import hashlib
import io
import json
import logging
import os
import subprocess
import sys
import threading
from collections import OrderedDict
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, replace

import numpy as np
import trimesh

from .kinematics import forward_kinematics
from .model import ArticulatedObject, Link

__all__ = [
    "MAX_HULL_VERTICES",
    "CollisionConfig",
    "collision_pieces",
    "convex_hull",
    "decompose",
    "overlapping_pairs",
    "with_collision",
]

log = logging.getLogger(__name__)

_CACHE_SIZE = 512
_cache: OrderedDict[str, tuple[trimesh.Trimesh, ...]] = OrderedDict()
_cache_lock = threading.Lock()


@dataclass(frozen=True)
class CollisionConfig:
    """How collision shapes are made.

    Attributes:
        method: ``"coacd"`` (convex decomposition, hull on failure) or
            ``"hull"`` (one convex hull per link).
        threshold: CoACD concavity threshold; smaller is finer and slower.
        max_pieces: upper bound on convex pieces per link.
        resolution: CoACD sampling resolution.
        mcts_iterations: CoACD tree-search iterations (its main cost).
        max_piece_vertices: vertices kept per convex piece.
        seed: CoACD's random seed (decompositions are deterministic with it).
        time_budget: seconds CoACD may spend on one link before its hull is
            used instead.
        convex_tolerance: a watertight component whose volume is within this
            fraction of its hull's counts as convex and skips CoACD.
    """

    method: str = "coacd"
    threshold: float = 0.08
    max_pieces: int = 16
    resolution: int = 1000
    mcts_iterations: int = 60
    max_piece_vertices: int = 64
    seed: int = 0
    time_budget: float = 30.0
    convex_tolerance: float = 0.02

    def __post_init__(self) -> None:
        if self.method not in ("coacd", "hull"):
            raise ValueError(f"collision method must be 'coacd' or 'hull', got {self.method!r}")
        if not self.time_budget > 0:
            raise ValueError(f"collision time_budget must be > 0 seconds, got {self.time_budget}")


MAX_HULL_VERTICES = 255
"""Vertices a convex piece may have: PhysX (Isaac Sim) takes at most 255 per convex mesh."""


def convex_hull(mesh: trimesh.Trimesh) -> trimesh.Trimesh:
    """The convex hull of ``mesh`` with at most :data:`MAX_HULL_VERTICES`
    vertices; a flat mesh gets a 1 mm thick box instead."""
    try:
        hull = mesh.convex_hull
        if hull.volume > 1e-12:
            return _at_most(hull, MAX_HULL_VERTICES)
    except Exception as e:  # qhull fails on flat or tiny point sets
        log.debug("convex hull failed (%s); using a thin box", e)
    lo, hi = mesh.bounds
    extents = np.maximum(hi - lo, 1e-3)
    return trimesh.creation.box(
        extents=extents, transform=trimesh.transformations.translation_matrix((lo + hi) / 2)
    )


def _at_most(hull: trimesh.Trimesh, count: int) -> trimesh.Trimesh:
    """``hull`` itself, or the hull of ``count`` of its vertices spread over it
    (farthest-point sampling from the vertex farthest from the centre:
    deterministic, and inside the original hull)."""
    v = np.asarray(hull.vertices)
    if len(v) <= count:
        return hull
    chosen = [int(np.argmax(np.linalg.norm(v - v.mean(0), axis=1)))]
    gap = np.linalg.norm(v - v[chosen[0]], axis=1)
    for _ in range(count - 1):
        chosen.append(int(np.argmax(gap)))
        gap = np.minimum(gap, np.linalg.norm(v - v[chosen[-1]], axis=1))
    return trimesh.convex.convex_hull(v[chosen])


def _key(mesh: trimesh.Trimesh, config: CollisionConfig) -> str:
    h = hashlib.blake2b(digest_size=16)
    h.update(np.ascontiguousarray(mesh.vertices, dtype=np.float64).tobytes())
    h.update(np.ascontiguousarray(mesh.faces, dtype=np.int64).tobytes())
    h.update(repr(config).encode())
    return h.hexdigest()


class _Children:
    """The CoACD processes of one call: an interrupt (Ctrl-C, SIGTERM) kills them all at once."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._live: set[subprocess.Popen] = set()
        self.stopped = False

    def run(self, args: list[str], data: bytes, timeout: float) -> subprocess.CompletedProcess:
        """``subprocess.run(args, input=data, timeout=timeout)``, killed by :meth:`stop`."""
        with self._lock:
            if self.stopped:
                raise RuntimeError("stopped")
            pipe = subprocess.PIPE
            proc = subprocess.Popen(args, stdin=pipe, stdout=pipe, stderr=pipe)
            self._live.add(proc)
        try:
            out, err = proc.communicate(data, timeout=timeout)
        except BaseException:  # its deadline, or an interrupt in this thread
            proc.kill()
            proc.communicate()
            raise
        finally:
            with self._lock:
                self._live.discard(proc)
        return subprocess.CompletedProcess(args, proc.returncode, out, err)

    def stop(self) -> None:
        with self._lock:
            self.stopped = True
            for proc in self._live:
                proc.kill()


def decompose(
    mesh: trimesh.Trimesh, config: CollisionConfig | None = None, children: _Children | None = None
) -> tuple[trimesh.Trimesh, ...]:
    """Convex pieces covering ``mesh`` (same frame), cached by content and settings."""
    config = config or CollisionConfig()
    key = _key(mesh, config)
    with _cache_lock:
        if key in _cache:
            _cache.move_to_end(key)
            return _cache[key]
    pieces = _decompose(mesh, config, children or _Children())
    if children is not None and children.stopped:
        return pieces  # cut short: not the decomposition the settings ask for
    with _cache_lock:
        pieces = _cache.setdefault(key, pieces)
        while len(_cache) > _CACHE_SIZE:
            _cache.popitem(last=False)
    return pieces


def _decompose(
    mesh: trimesh.Trimesh, config: CollisionConfig, children: _Children
) -> tuple[trimesh.Trimesh, ...]:
    if config.method == "hull" or mesh.is_convex:
        return (convex_hull(mesh),)
    convex, concave = [], []
    for part in mesh.split(only_watertight=False):
        (convex if _is_convex(part, config.convex_tolerance) else concave).append(part)
    pieces = [convex_hull(part) for part in convex]
    if concave:
        rest = trimesh.util.concatenate(concave) if len(concave) > 1 else concave[0]
        pieces.extend(_coacd(rest, config, children))
    return tuple(pieces)


def _is_convex(part: trimesh.Trimesh, tolerance: float) -> bool:
    if part.is_convex:
        return True
    if not part.is_watertight:
        return False
    try:
        hull = part.convex_hull.volume
    except Exception:  # qhull fails on flat point sets: a flat piece is its own hull
        return True
    return hull <= 1e-12 or abs(hull - abs(part.volume)) <= tolerance * hull


def _coacd(
    mesh: trimesh.Trimesh, config: CollisionConfig, children: _Children
) -> list[trimesh.Trimesh]:
    """CoACD pieces of ``mesh`` within the time budget; its hull otherwise."""
    kwargs = {
        "threshold": config.threshold,
        "max_convex_hull": config.max_pieces,
        "resolution": config.resolution,
        "mcts_iterations": config.mcts_iterations,
        "max_ch_vertex": config.max_piece_vertices,
        "decimate": True,
        "seed": config.seed,
    }
    buf = io.BytesIO()
    np.savez(buf, vertices=mesh.vertices, faces=mesh.faces, kwargs=json.dumps(kwargs))
    try:
        done = children.run(
            [sys.executable, "-m", "assetio._coacd_worker", str(os.getpid())],
            buf.getvalue(),
            config.time_budget,
        )
    except subprocess.TimeoutExpired:
        log.warning("coacd ran past its %.0f s budget: using the convex hull", config.time_budget)
        return [convex_hull(mesh)]
    if children.stopped:
        return [convex_hull(mesh)]
    if done.returncode != 0:
        err = done.stderr.decode(errors="replace").strip().splitlines()
        reason = err[-1] if err else f"exit status {done.returncode}"
        if "No module named 'coacd'" in reason:
            log.warning(
                "coacd is not installed (pip install 'scenekit[collision]'): using convex hulls"
            )
        else:
            log.warning("coacd failed (%s): using the convex hull", reason)
        return [convex_hull(mesh)]
    out = np.load(io.BytesIO(done.stdout))
    pieces = [
        convex_hull(trimesh.Trimesh(out[f"v{k}"], out[f"f{k}"], process=True))
        for k in range(len(out.files) // 2)
    ]
    if not pieces:
        log.warning("coacd returned no pieces: using the convex hull")
        return [convex_hull(mesh)]
    return pieces


def collision_pieces(link: Link) -> tuple[trimesh.Trimesh, ...]:
    """The link's collision pieces: stored ones, else its visual mesh's hull."""
    if link.collision is not None:
        return link.collision
    if link.mesh is None:
        return ()
    return (convex_hull(link.mesh),)


def with_collision(
    obj: ArticulatedObject, config: CollisionConfig | None = None, workers: int | None = None
) -> ArticulatedObject:
    """``obj`` with every link's collision pieces computed (see :func:`decompose`).

    Links are decomposed concurrently, ``workers`` at a time (default: the CPU
    count): CoACD runs in child processes, so threads suffice to keep every
    core busy. An exception in the calling thread (KeyboardInterrupt, the
    CLI's SIGTERM) kills the running children at once.
    """
    meshes = [link.mesh for link in obj.links if link.mesh is not None]
    workers = max(1, min(workers or os.cpu_count() or 1, len(meshes)))
    children = _Children()
    pool = ThreadPoolExecutor(max_workers=workers)
    try:
        pieces = iter(list(pool.map(lambda m: decompose(m, config, children), meshes)))
    except BaseException:  # Ctrl-C, SIGTERM: no decomposition outlives the call
        pool.shutdown(wait=False, cancel_futures=True)
        children.stop()
        raise
    finally:
        pool.shutdown(wait=True)
    links = tuple(
        link if link.mesh is None else replace(link, collision=next(pieces)) for link in obj.links
    )
    return replace(obj, links=links)


def overlapping_pairs(obj: ArticulatedObject, pad: float = 1e-3) -> list[tuple[str, str]]:
    """Pairs of links (not parent-child) whose collision bounding boxes overlap at rest."""
    rest = forward_kinematics(obj)
    boxes = {}
    for link in obj.links:
        pieces = collision_pieces(link)
        if not pieces:
            continue
        pts = np.vstack([p.vertices for p in pieces])
        pts = pts @ rest[link.name][:3, :3].T + rest[link.name][:3, 3]
        boxes[link.name] = (pts.min(0) - pad, pts.max(0) + pad)
    adjacent = {frozenset((j.parent, j.child)) for j in obj.joints}
    names = list(boxes)
    pairs = []
    for i, a in enumerate(names):
        for b in names[i + 1 :]:
            (alo, ahi), (blo, bhi) = boxes[a], boxes[b]
            if frozenset((a, b)) not in adjacent and np.all(alo <= bhi) and np.all(blo <= ahi):
                pairs.append((a, b))
    return pairs
