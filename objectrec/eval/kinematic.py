"""Joint errors between one predicted and one true joint (paper Sec. 4.1).

Both take directions and points in the same frame; they are pure functions of
their arguments, so they can be checked by hand.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["PARALLEL_TOL", "axis_error", "line_distance"]

PARALLEL_TOL = 1e-4
"""Two unit directions with ``|a_p x a_g|`` below this (about 0.006 degrees
apart) are treated as parallel by :func:`line_distance`."""


def _unit(v, what: str) -> np.ndarray:
    v = np.asarray(v, dtype=np.float64).reshape(3)
    n = float(np.linalg.norm(v))
    if not math.isfinite(n) or n < 1e-12:
        raise ValueError(f"{what}: expected a finite non-zero 3-vector, got {v.tolist()}")
    return v / n


def axis_error(a_p, a_g) -> float:
    """Sign-free angle (rad, in [0, pi/2]) between two axis directions.

    ``min(arccos(a_p . a_g), arccos(-a_p . a_g))`` for the unit directions:
    an axis and its negation describe the same joint line.
    """
    c = abs(float(np.dot(_unit(a_p, "a_p"), _unit(a_g, "a_g"))))
    return math.acos(min(1.0, c))


def line_distance(o_p, a_p, o_g, a_g, *, parallel_tol: float = PARALLEL_TOL) -> float:
    """Distance between the lines ``o_p + s a_p`` and ``o_g + t a_g``.

    Skew or intersecting lines: ``|(o_p - o_g) . (a_p x a_g)| / |a_p x a_g|``,
    the paper's pivot error. When the directions are parallel
    (``|a_p x a_g| < parallel_tol`` for the unit directions) that formula is
    0/0, and the distance from ``o_p`` to the true line,
    ``|(o_p - o_g) x a_g|``, is used instead.
    """
    a_p, a_g = _unit(a_p, "a_p"), _unit(a_g, "a_g")
    d = np.asarray(o_p, dtype=np.float64).reshape(3) - np.asarray(o_g, dtype=np.float64).reshape(3)
    cross = np.cross(a_p, a_g)
    norm = float(np.linalg.norm(cross))
    if norm < parallel_tol:
        return float(np.linalg.norm(np.cross(d, a_g)))
    return abs(float(np.dot(d, cross))) / norm
