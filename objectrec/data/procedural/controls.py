"""Appliance controls and the layouts real control panels put them in.

A single control (:func:`control_knob`, :func:`panel_button`) and the
arrangements PartNet-Mobility's appliances show: a row of knobs in one or two
groups around a display (:func:`knob_groups`, stoves and ovens), a strip of
buttons (:func:`button_strip`, washers and microwaves), a keypad
(:func:`keypad`, microwaves and safes). Every layout works on a face whose
outward normal is -Y, at ``y = y_face``; each control is its own link.
"""

from __future__ import annotations

import itertools

import numpy as np

from assetio import JointType

from .parts import PLASTIC, X, Y, Z, box, lathe, push_button

__all__ = [
    "button_strip",
    "control_knob",
    "display",
    "face_button",
    "keypad",
    "knob_groups",
    "panel_button",
]


def control_knob(asm, parent, name, at, radius, label="knob", normal=-Y) -> None:
    """A continuous knob on a surface at ``at`` whose outward normal is ``normal``."""
    at, n = np.asarray(at, dtype=float), np.asarray(normal, dtype=float)
    h = radius * 0.9
    body = lathe([(0, 0), (radius, 0), (radius * 0.85, h), (0, h)], at, n, sections=20)
    side = np.cross(n, Z) if abs(n[2]) < 0.9 else X
    ridge_lo = at + n * h - side * radius * 0.12
    ridge = box(ridge_lo, at + n * (h + 0.003) + side * radius * 0.12 + np.cross(n, side) * radius)
    asm.add(name, label, [body, ridge], parent=parent, joint=JointType.CONTINUOUS,
            pivot=at, axis=n, density=PLASTIC)  # fmt: skip


def panel_button(asm, parent, name, centre_xz, y_face, size, travel=0.003) -> None:
    """A push button in a collar on a front face at ``y = y_face``, pressing in along +Y."""
    x, z = centre_xz
    button, collar = push_button((x, y_face, z), -Y, size, travel)
    asm.parts[parent].meshes += collar
    asm.add(name, "button", button, parent=parent, joint=JointType.PRISMATIC,
            pivot=(x, y_face, z), axis=Y, limits=(0.0, travel), density=PLASTIC)  # fmt: skip


def face_button(asm, parent, name, at, normal, size, travel=0.003) -> None:
    """A push button in a collar at ``at`` on a face whose outward normal is ``normal``."""
    n = np.asarray(normal, dtype=float)
    button, collar = push_button(at, n, size, travel)
    asm.parts[parent].meshes += collar
    asm.add(name, "button", button, parent=parent, joint=JointType.PRISMATIC, pivot=at,
            axis=-n, limits=(0.0, travel), density=PLASTIC)  # fmt: skip


def display(x0: float, x1: float, z0: float, z1: float, y_face: float) -> list:
    """A display window standing 3 mm proud of the face (fixed geometry)."""
    return [box((x0, y_face - 0.003, z0), (x1, y_face, z1))]


def knob_groups(
    asm, parent, prefix, x0, x1, z, y_face, counts, radius, label="knob", middle=0.0
) -> list[float]:
    """Knobs in a row between ``x0`` and ``x1`` at height ``z``, in groups.

    ``counts`` is the number of knobs per group, left to right (one group: an
    even row; two: a cooker's left and right burner knobs). ``middle`` (m) is
    the space kept free between two groups (a display, buttons). Returns the
    knobs' x positions.
    """
    pitch_min = 2.4 * radius
    if len(counts) == 1:
        n = counts[0]
        xs = list(x0 + (x1 - x0) * (np.arange(n) + 0.5) / n)
    else:
        half = (x1 - x0 - middle) / 2
        left = x0 + half * (np.arange(counts[0]) + 0.5) / counts[0]
        right = x1 - half + half * (np.arange(counts[1]) + 0.5) / counts[1]
        xs = [*left, *right]
    assert all(b - a >= pitch_min - 1e-9 for a, b in itertools.pairwise(xs)), xs
    for k, x in enumerate(xs):
        control_knob(asm, parent, f"{prefix}_{k}", (x, y_face, z), radius, label)
    return [float(x) for x in xs]


def button_strip(asm, parent, prefix, x0, x1, z, y_face, n, size, travel=0.003) -> None:
    """``n`` buttons of ``size`` (w, h) spread evenly along x0..x1 at height ``z``."""
    for k in range(n):
        x = x0 + (x1 - x0) * (k + 0.5) / n
        panel_button(asm, parent, f"{prefix}_{k}", (x, z), y_face, size, travel)


def keypad(asm, parent, prefix, x_centre, z_top, y_face, rows, cols, key, pitch) -> float:
    """A ``rows`` x ``cols`` grid of square keys (side ``key``, ``pitch`` apart).

    The top row's centres are at ``z_top``; returns the bottom row's centre.
    """
    for i in range(rows):
        for j in range(cols):
            x = x_centre + (j - (cols - 1) / 2) * pitch
            panel_button(asm, parent, f"{prefix}_{i}_{j}", (x, z_top - i * pitch), y_face,
                         (key, key))  # fmt: skip
    return z_top - (rows - 1) * pitch
