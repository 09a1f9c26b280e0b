"""Which way an object's footprint lies about +Z.

Up is +Z (the scene knows gravity), but an object's sides need not lie
along x and y. :func:`level_angle` is the turn about +Z that lays the
footprint (the minimum-area rectangle around the points seen from above,
trimesh's ``oriented_bounds_2D``) along x and y, taken only where it shrinks
the axis-aligned footprint by more than :data:`LEVEL_GAIN`, so an object that
already stands square, or a round one, is left as it is.
:mod:`objectrec.refine` snaps joint axes onto the frame it gives.
"""

from __future__ import annotations

import numpy as np
import trimesh

__all__ = ["LEVEL_GAIN", "level_angle", "rotation_z"]

LEVEL_GAIN = 0.03
"""The levelling turn is taken when the minimum-area footprint is this share
smaller than the axis-aligned one (an object turned 2° about +Z shrinks its
footprint by about 3 %; a square cabinet with a handle, by nothing)."""


def rotation_z(angle: float) -> np.ndarray:
    """(3, 3) rotation by ``angle`` radians about +Z."""
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def level_angle(points: np.ndarray) -> float:
    """The turn about +Z (radians, in [-π/4, π/4)) that lays ``points`` (N, 3)
    square in x and y; 0.0 where that gains less than :data:`LEVEL_GAIN` of
    the footprint's area (see the module doc)."""
    xy = np.asarray(points, dtype=np.float64)[:, :2]
    if len(xy) < 3:
        return 0.0
    aligned = float(np.prod(np.ptp(xy, axis=0)))
    if aligned <= 0.0:
        return 0.0
    try:
        transform, extents = trimesh.bounds.oriented_bounds_2D(xy)
    except Exception:  # a degenerate footprint (collinear points): qhull refuses it
        return 0.0
    if float(np.prod(extents)) >= (1.0 - LEVEL_GAIN) * aligned:
        return 0.0
    angle = float(np.arctan2(transform[1, 0], transform[0, 0]))
    return float((angle + np.pi / 4) % (np.pi / 2) - np.pi / 4)
