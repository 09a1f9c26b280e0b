"""A single-root, acyclic kinematic tree from parent scores.

``build_tree(scores)`` takes ``scores`` (n, n + 1): ``scores[i, j]`` is the
log-probability that part j is the parent of part i, column n the root
candidate (the world). It returns ``parent`` (n,), -1 for the one root part,
maximising the total score over every tree in which exactly one part hangs
from the world (Chu-Liu/Edmonds via networkx, with a penalty on world edges
that makes the best arborescence use exactly one).
"""

from __future__ import annotations

import networkx as nx
import numpy as np

__all__ = ["build_tree", "is_tree"]


def build_tree(scores: np.ndarray) -> np.ndarray:
    """The best single-root tree: parent index per part, -1 for the root."""
    scores = np.asarray(scores, dtype=float)
    n = scores.shape[0]
    if scores.shape != (n, n + 1):
        raise ValueError(f"build_tree: scores must be (n, n + 1), got {scores.shape}")
    if n == 0:
        return np.zeros(0, dtype=np.int64)
    # Every part may hang from any other (a missing edge could leave no tree
    # with one root), so -inf scores become very unlikely edges instead.
    finite = np.isfinite(scores)
    floor = scores[finite].min() if finite.any() else 0.0
    span = (scores[finite].max() - floor) if finite.any() else 0.0
    scores = np.where(finite, scores, floor - 10.0 * (span + 1.0))
    # Each edge from the world pays a penalty larger than any gain another
    # such edge could bring, so the best arborescence uses exactly one: the
    # optimum over single-root trees, in one Chu-Liu/Edmonds call.
    penalty = 2.0 * n * (np.abs(scores).max() + 1.0)
    world = n
    g = nx.DiGraph()
    for child in range(n):
        g.add_edge(world, child, weight=float(scores[child, n] - penalty))
        for parent in range(n):
            if parent != child:
                g.add_edge(parent, child, weight=float(scores[child, parent]))
    tree = nx.maximum_spanning_arborescence(g, attr="weight")
    parent = np.full(n, -1, dtype=np.int64)
    for u, v in tree.edges():
        parent[v] = -1 if u == world else u
    return parent


def is_tree(parent: np.ndarray) -> bool:
    """True when ``parent`` has exactly one root (-1) and no cycle."""
    parent = np.asarray(parent)
    n = len(parent)
    if n == 0 or int((parent == -1).sum()) != 1:
        return False
    for start in range(n):
        seen, k = set(), start
        while k != -1:
            if k in seen or not -1 <= parent[k] < n:
                return False
            seen.add(k)
            k = int(parent[k])
    return True
