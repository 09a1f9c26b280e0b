"""Toaster: a slotted body, the carriage levers that slide down, a browning knob, buttons."""

from __future__ import annotations

import numpy as np

from assetio import JointType

from .controls import control_knob, face_button
from .parts import METAL, PLASTIC, Assembly, X, Y, Z, box, spread

__all__ = ["TOASTER_VARIANTS", "toaster"]

TOASTER_VARIANTS = ("two_slot", "four_slot", "long_slot")


def _slotted_body(w, d, h, z0, slot_x, slot_y, depth) -> list:
    """A block w x d from z0 to h with rectangular slots ``depth`` deep in its top.

    ``slot_x``: the slots' (x0, x1) ranges; ``slot_y``: their (y0, y1) ranges,
    the same in every x range. Abutting boxes, so the block stays closed.
    """
    zs = h - depth
    meshes = [box((-w / 2, -d / 2, z0), (w / 2, d / 2, zs))]
    xs = [-w / 2, *[x for r in slot_x for x in r], w / 2]
    for a, b in zip(xs[::2], xs[1::2], strict=True):  # between and beside the slot ranges
        meshes.append(box((a, -d / 2, zs), (b, d / 2, h)))
    ys = [-d / 2, *[y for r in slot_y for y in r], d / 2]
    for x0, x1 in slot_x:
        for a, b in zip(ys[::2], ys[1::2], strict=True):
            meshes.append(box((x0, a, zs), (x1, b, h)))
    return meshes


def _lever(asm, name, at, normal, along, travel) -> None:
    """A carriage lever standing off a face (outward ``normal``) at its top, sliding down -Z."""
    at, n, a = (np.asarray(v, dtype=float) for v in (at, normal, along))
    clear = 0.002
    stem = box(at + n * clear - a * 0.005 - Z * 0.006, at + n * 0.012 + a * 0.005 + Z * 0.006)
    grip = box(at + n * 0.012 - a * 0.02 - Z * 0.008, at + n * 0.032 + a * 0.02 + Z * 0.008)
    asm.add(name, "lever", [stem, grip], parent="body", joint=JointType.PRISMATIC, pivot=at,
            axis=-Z, limits=(0.0, float(travel)), density=PLASTIC)  # fmt: skip


def toaster(rng: np.random.Generator, variant: str) -> Assembly:
    """Pop-up toasters: two or four slots (a lever per pair) with the controls on the front,
    or two long slots with the lever, knob and buttons on the right end."""
    four = variant == "four_slot"
    w = spread(rng, 0.38, 0.45) if four else spread(rng, 0.26, 0.32)
    if variant == "long_slot":
        w = spread(rng, 0.36, 0.42)
    d, h = spread(rng, 0.15, 0.2), spread(rng, 0.17, 0.22)
    sw, sep = rng.uniform(0.028, 0.038), rng.uniform(0.018, 0.03)  # slot width, wall between
    sw = min(sw, (d - sep) / 2 - 0.025)
    slot_y = [(-sep / 2 - sw, -sep / 2), (sep / 2, sep / 2 + sw)]
    if four:
        sl = min(rng.uniform(0.12, 0.14), (w - 0.09) / 2)
        slot_x = [(-sl - 0.015, -0.015), (0.015, sl + 0.015)]
    else:
        end = 0.04 if variant == "long_slot" else rng.uniform(0.04, 0.07)
        slot_x = [(-w / 2 + end, w / 2 - end)]
    depth = min(rng.uniform(0.11, 0.14), h - 0.04)
    foot = 0.012
    corners = [(x, y) for x in (-w / 2 + 0.04, w / 2 - 0.04) for y in (-d / 2 + 0.04, d / 2 - 0.04)]
    feet = [box((x - 0.02, y - 0.02, 0.0), (x + 0.02, y + 0.02, foot)) for x, y in corners]
    asm = Assembly()
    asm.add("body", "body", [*_slotted_body(w, d, h, foot, slot_x, slot_y, depth), *feet],
            density=METAL)  # fmt: skip
    travel = rng.uniform(0.07, 0.1)
    z_rest = h - 0.025
    travel = min(travel, z_rest - foot - 0.035)
    zk = foot + 0.045  # the knob and buttons sit low, under the lever's lowest point
    r = rng.uniform(0.012, 0.018)
    n_buttons = int(rng.integers(1, 4))
    if variant == "long_slot":  # everything on the right end face
        xf, rk = w / 2, min(r, d / 4 - 0.01)
        _lever(asm, "lever", (xf, -d / 4, z_rest), X, Y, travel)
        control_knob(asm, "body", "knob", (xf, d / 4, zk), rk, normal=X)
        z0 = zk + rk + 0.015
        for k in range(min(n_buttons, int((h - 0.03 - z0) // 0.022) + 1)):
            face_button(asm, "body", f"button_{k}", (xf, d / 4, z0 + 0.022 * k), X, (0.016, 0.01))
        return asm
    yf = -d / 2
    side = 1.0 if rng.random() < 0.5 else -1.0  # the lever at the right or left
    sides = (-1.0, 1.0) if four else (side,)
    for k, s in enumerate(sides):
        x = s * (w / 2 - 0.045)
        _lever(asm, f"lever_{k}" if four else "lever", (x, yf, z_rest), -Y, X, travel)
        xk = s * (w / 2 - 0.105) if four else 0.0  # the knob beside the lever's track
        control_knob(asm, "body", f"knob_{k}" if four else "knob", (xk, yf, zk), r)
    xb = 0.0 if four else -side * (w / 2 - 0.05)  # a column of buttons
    z0 = zk + r + 0.015 if four else zk
    for k in range(n_buttons):
        face_button(asm, "body", f"button_{k}", (xb, yf, z0 + 0.022 * k), -Y, (0.016, 0.01))
    return asm
