"""Collision shapes: a convex decomposition per link.

Simulators collide convex pieces. A link's convex hull is fast but fills
openings (a cabinet body's hull is a solid box, so its doors and drawers could
never close into it); CoACD (Wei et al., SIGGRAPH 2022) splits a mesh into
near-convex pieces that keep the openings.

A link mesh is first split into connected components. A component that is
already convex (a panel, a box, a cylinder: most of what the procedural
generator and CAD-like assets are made of) becomes its own hull at once; only
the concave rest goes to the decomposition (:attr:`CollisionConfig.method`:
CoACD, V-HACD, one hull per component, or one hull per link; docs/collision.md
has the measurements behind the default). CoACD and V-HACD run in a child
process bounded by iterations and sizes, never by the clock, so the pieces do
not depend on how busy the machine is; a generous wall-clock
:attr:`CollisionConfig.timeout` only turns a hang into a :class:`CollisionError`.
A decomposition that crashes, fails or is not installed gives that part its
convex hull, and the reason is logged.

Every piece has at most :data:`MAX_HULL_VERTICES` vertices (PhysX's limit), and
an object's pieces together at most :attr:`CollisionConfig.object_vertices`
(:func:`with_collision` simplifies the largest pieces first).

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
from pathlib import Path

import numpy as np
import trimesh

from .errors import AssetError
from .kinematics import forward_kinematics
from .model import ArticulatedObject, Link

__all__ = [
    "MAX_HULL_VERTICES",
    "METHODS",
    "CollisionConfig",
    "CollisionError",
    "collision_pieces",
    "convex_hull",
    "decompose",
    "overlapping_pairs",
    "with_collision",
]

log = logging.getLogger(__name__)

_WORKER = Path(__file__).with_name("_coacd_worker.py")
_CACHE_SIZE = 512
_cache: OrderedDict[str, tuple[trimesh.Trimesh, ...]] = OrderedDict()
_cache_lock = threading.Lock()


MAX_HULL_VERTICES = 255
"""Vertices a convex piece may have: PhysX (Isaac Sim) takes at most 255 per convex mesh."""


METHODS = ("coacd", "vhacd", "components", "hull")
"""The decompositions :class:`CollisionConfig` offers (docs/collision.md compares them)."""


class CollisionError(AssetError):
    """A decomposition ran past its safety timeout (a hang: the work itself is bounded)."""


@dataclass(frozen=True)
class CollisionConfig:
    """How collision shapes are made. Every bound is a count or a size, so the
    pieces are the same on an idle and on a loaded machine.

    Attributes:
        method: ``"coacd"`` (CoACD's convex decomposition), ``"vhacd"``
            (V-HACD through ``vhacdx``), ``"components"`` (one hull per
            connected component) or ``"hull"`` (one hull per link).
        threshold: CoACD concavity threshold (fraction of the part's size);
            smaller is finer and slower.
        max_pieces: upper bound on convex pieces per link (CoACD, V-HACD).
        resolution: CoACD's surface sampling resolution for the concavity.
        preprocess_resolution: CoACD's voxel resolution when it remeshes a
            non-manifold input into a manifold one.
        mcts_iterations: CoACD tree-search iterations per cut (its main cost).
        mcts_depth: CoACD tree-search depth.
        max_piece_vertices: vertices CoACD and V-HACD keep per convex piece
            (at most :data:`MAX_HULL_VERTICES`, which every hull keeps to).
        vhacd_resolution: V-HACD's voxel count.
        vhacd_error: V-HACD's allowed volume error, in percent.
        object_vertices: vertices all of one object's pieces may have together.
        seed: CoACD's random seed (decompositions are deterministic with it).
        timeout: wall-clock seconds after which a decomposition of one link is
            taken to hang and raises :class:`CollisionError`; a safety net that
            never changes a result.
        convex_tolerance: a watertight component whose volume is within this
            fraction of its hull's counts as convex and skips the decomposition.
    """

    method: str = "vhacd"
    threshold: float = 0.08
    max_pieces: int = 16
    resolution: int = 500
    preprocess_resolution: int = 50
    mcts_iterations: int = 20
    mcts_depth: int = 3
    max_piece_vertices: int = 64
    vhacd_resolution: int = 20_000
    vhacd_error: float = 1.0
    object_vertices: int = 8192
    seed: int = 0
    timeout: float = 600.0
    convex_tolerance: float = 0.02

    def __post_init__(self) -> None:
        if self.method not in METHODS:
            raise ValueError(
                f"collision method must be one of {', '.join(METHODS)}, got {self.method!r}"
            )
        if not self.timeout > 0:
            raise ValueError(f"collision timeout must be > 0 seconds, got {self.timeout}")
        if not 4 <= self.max_piece_vertices <= MAX_HULL_VERTICES:
            raise ValueError(
                f"collision max_piece_vertices must be in [4, {MAX_HULL_VERTICES}], "
                f"got {self.max_piece_vertices}"
            )
        if self.object_vertices < 8:
            raise ValueError(f"collision object_vertices must be >= 8, got {self.object_vertices}")
        for name in ("max_pieces", "resolution", "preprocess_resolution", "mcts_iterations"):
            if getattr(self, name) < 1:
                raise ValueError(f"collision {name} must be >= 1, got {getattr(self, name)}")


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

    def run(
        self, args: list[str], data: bytes, timeout: float, env: dict[str, str] | None = None
    ) -> subprocess.CompletedProcess:
        """``subprocess.run(args, input=data, timeout=timeout, env=env)``; :meth:`stop` kills it."""
        with self._lock:
            if self.stopped:
                raise RuntimeError("stopped")
            pipe = subprocess.PIPE
            proc = subprocess.Popen(args, stdin=pipe, stdout=pipe, stderr=pipe, env=env)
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
        if config.method == "components" or _is_convex(part, config.convex_tolerance):
            convex.append(part)
        else:
            concave.append(part)
    pieces = [convex_hull(part) for part in convex]
    if concave:
        rest = trimesh.util.concatenate(concave) if len(concave) > 1 else concave[0]
        pieces.extend(_in_child(rest, config, children))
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


def _arguments(config: CollisionConfig) -> dict:
    """The keyword arguments of the decomposition library (see ``_coacd_worker``)."""
    vertices = min(config.max_piece_vertices, MAX_HULL_VERTICES)
    if config.method == "vhacd":
        return {
            "maxConvexHulls": config.max_pieces,
            "resolution": config.vhacd_resolution,
            "minimumVolumePercentErrorAllowed": config.vhacd_error,
            "maxNumVerticesPerCH": vertices,
            "asyncACD": False,  # one thread, one order of work: the same pieces every run
        }
    return {
        "threshold": config.threshold,
        "max_convex_hull": config.max_pieces,
        "resolution": config.resolution,
        "preprocess_resolution": config.preprocess_resolution,
        "mcts_iterations": config.mcts_iterations,
        "mcts_max_depth": config.mcts_depth,
        "max_ch_vertex": vertices,
        "decimate": True,
        "seed": config.seed,
    }


def _in_child(
    mesh: trimesh.Trimesh, config: CollisionConfig, children: _Children
) -> list[trimesh.Trimesh]:
    """The pieces of ``mesh`` from CoACD or V-HACD in a child process; its hull
    when the library fails, crashes or is not installed."""
    name = {"coacd": "coacd", "vhacd": "vhacdx"}[config.method]
    buf = io.BytesIO()
    np.savez(
        buf,
        vertices=mesh.vertices,
        faces=mesh.faces,
        method=config.method,
        kwargs=json.dumps(_arguments(config)),
    )
    # one thread per child: with_collision already runs one child per core
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    # -P: the worker's folder (io/, modules named like ours) stays off sys.path
    args = [sys.executable, "-P", str(_WORKER), str(os.getpid())]
    try:
        done = children.run(args, buf.getvalue(), config.timeout, env)
    except subprocess.TimeoutExpired as e:
        raise CollisionError(
            f"{name} ran past its {config.timeout:g} s safety timeout on a mesh of "
            f"{len(mesh.faces)} faces (its work is bounded by iterations, so this is a hang)"
        ) from e
    if children.stopped:
        return [convex_hull(mesh)]
    if done.returncode != 0:
        err = done.stderr.decode(errors="replace").strip().splitlines()
        reason = err[-1] if err else f"exit status {done.returncode}"
        if f"No module named '{name}'" in reason:
            log.warning(
                "%s is not installed (pip install 'scenekit[collision]'): using convex hulls", name
            )
        else:
            log.warning("%s failed (%s): using the convex hull", name, reason)
        return [convex_hull(mesh)]
    out = np.load(io.BytesIO(done.stdout))
    pieces = [
        convex_hull(trimesh.Trimesh(out[f"v{k}"], out[f"f{k}"], process=True))
        for k in range(len(out.files) // 2)
    ]
    if not pieces:
        log.warning("%s returned no pieces: using the convex hull", name)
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
    """``obj`` with every link's collision pieces computed (see :func:`decompose`),
    at most :attr:`CollisionConfig.object_vertices` vertices in all.

    Links are decomposed concurrently, ``workers`` at a time (default: the CPU
    count): CoACD runs in child processes, so threads suffice to keep every
    core busy. An exception in the calling thread (KeyboardInterrupt, the
    CLI's SIGTERM) kills the running children at once.

    Raises:
        CollisionError: a link's decomposition ran past the safety timeout;
            the message names the object and the link.
    """
    config = config or CollisionConfig()
    named = [link for link in obj.links if link.mesh is not None]
    workers = max(1, min(workers or os.cpu_count() or 1, len(named)))
    children = _Children()

    def one(link: Link) -> tuple[trimesh.Trimesh, ...]:
        try:
            return decompose(link.mesh, config, children)
        except CollisionError as e:
            raise CollisionError(f"{obj.name}: link {link.name!r}: {e}") from e

    pool = ThreadPoolExecutor(max_workers=workers)
    try:
        found = list(pool.map(one, named))
    except BaseException:  # Ctrl-C, SIGTERM, a hang: no decomposition outlives the call
        pool.shutdown(wait=False, cancel_futures=True)
        children.stop()
        raise
    finally:
        pool.shutdown(wait=True)
    pieces = iter(_within(found, config.object_vertices))
    links = tuple(
        link if link.mesh is None else replace(link, collision=next(pieces)) for link in obj.links
    )
    return replace(obj, links=links)


def _within(
    links: list[tuple[trimesh.Trimesh, ...]], budget: int
) -> list[tuple[trimesh.Trimesh, ...]]:
    """The links' pieces with at most ``budget`` vertices together: every piece
    over a common cap (the largest that fits, at least 8) is simplified to it."""
    counts = np.array([len(p.vertices) for pieces in links for p in pieces], dtype=np.int64)
    if counts.sum() <= budget:
        return links
    cap = max(8, _largest_cap(counts, budget))
    log.info("collision: %d vertices over the budget of %d: cut to %d", counts.sum(), budget, cap)
    if np.minimum(counts, cap).sum() > budget:
        log.warning(
            "collision: %d pieces of at least 8 vertices cannot keep to the budget of %d vertices",
            len(counts),
            budget,
        )
    return [tuple(_at_most(p, cap) for p in pieces) for pieces in links]


def _largest_cap(counts: np.ndarray, budget: int) -> int:
    """The largest ``cap`` with ``sum(min(counts, cap)) <= budget`` (0 if none)."""
    lo, hi = 0, int(counts.max())
    while lo < hi:
        mid = (lo + hi + 1) // 2
        if np.minimum(counts, mid).sum() <= budget:
            lo = mid
        else:
            hi = mid - 1
    return lo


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
