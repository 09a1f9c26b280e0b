"""Small hand-held things: Bottle, Pen, Scissors, Switch.

Their moving parts are few and small against the object (a cap, a click
button, a blade, a rocker), the hard case for a per-point segmentation, and
their motions are the ones furniture has too (lift-off and screw caps, a
button, a hinge about a pin) in other proportions.
"""

from __future__ import annotations

import numpy as np
import trimesh

from assetio import JointType

from .parts import (
    METAL,
    PLASTIC,
    STEEL,
    Assembly,
    X,
    Y,
    Z,
    box,
    cylinder,
    hinge_axis,
    lathe,
    push_button,
    ring,
)

__all__ = [
    "BOTTLE_VARIANTS",
    "PEN_VARIANTS",
    "SCISSORS_VARIANTS",
    "SWITCH_VARIANTS",
    "bottle",
    "pen",
    "scissors",
    "switch",
]

BOTTLE_VARIANTS = ("screw_cap", "push_cap", "flip_cap")
PEN_VARIANTS = ("click", "capped", "twist", "capped_click")
SCISSORS_VARIANTS = ("office", "kitchen", "safety")
SWITCH_VARIANTS = ("toggle", "rocker", "push", "double_rocker")

_CLEAR = 0.0006
"""Radial clearance (m) between a cap and what it covers."""


def _cup(r_in: float, r_out: float, closed: float, inner: float, open_end: float, base, axis):
    """A cup about ``axis`` from ``base``: its closed end's outer face at height
    ``closed``, inner face at ``inner``, its rim at ``open_end`` (heights along
    ``axis``; the rim may lie below or above the closed end)."""
    axis = np.asarray(axis, dtype=float)
    if open_end < closed:  # opening towards -axis: the same cup about -axis
        closed, inner, open_end, axis = -closed, -inner, -open_end, -axis
    profile = [(0, closed), (r_out, closed), (r_out, open_end), (r_in, open_end),
               (r_in, inner), (0, inner)]  # fmt: skip
    return lathe(profile, base, axis, sections=28)


def _domed_cup(r_in: float, r_out: float, shoulder: float, dome: float, inner: float, rim: float):
    """A cup about +Z whose closed end is a dome ``dome`` high above its outer
    shoulder at height ``shoulder``; inner face at ``inner``, rim at ``rim``."""
    t = np.linspace(np.pi / 2, 0.0, 7)
    crown = [(r_out * np.sin(a), shoulder + dome * np.cos(a)) for a in t]
    profile = [(0, inner), (r_in, inner), (r_in, rim), (r_out, rim), *crown]  # counter-clockwise
    return lathe(profile, sections=28)


# --- Bottle ------------------------------------------------------------------------


def bottle(rng: np.random.Generator, variant: str) -> Assembly:
    """Bottles with a screw cap (slides and turns), a push-on cap or a flip-top lid.

    The screw cap is short and flat-topped, the push-on cap domed, so that the
    two joints they carry can be told apart from the geometry alone.
    """
    r = rng.uniform(0.025, 0.05)
    h = r * rng.uniform(2.5, 5.5)
    rn = r * rng.uniform(0.3, 0.55)  # neck
    shoulder = h * rng.uniform(0.1, 0.3)
    neck = rng.uniform(0.015, 0.03)
    top = h + neck
    body = lathe([(0, 0), (r * 0.94, 0), (r, 0.005), (r, h - shoulder), (rn, h), (rn, top),
                  (0, top)], sections=32)  # fmt: skip
    asm = Assembly()
    asm.add("body", "body", [body], density=PLASTIC)
    wall = rng.uniform(0.0015, 0.003)
    skirt = min(0.85 * neck, rng.uniform(0.01, 0.022))
    rc = rn + _CLEAR + wall
    cap_top = top + _CLEAR + rng.uniform(0.002, 0.004)
    if variant == "screw_cap":  # short, as a threaded cap is
        skirt = min(0.85 * neck, rng.uniform(0.007, 0.014))
    if variant == "push_cap":  # a smooth domed overcap, told apart from a flat screw cap
        cap = _domed_cup(rn + _CLEAR, rc, cap_top, rc * rng.uniform(0.45, 0.9), top + _CLEAR,
                         top - skirt)  # fmt: skip
    else:
        cap = _cup(rn + _CLEAR, rc, cap_top, top + _CLEAR, top - skirt, (0, 0, 0), Z)
    lift = float(skirt + rng.uniform(0.01, 0.04))
    if variant == "screw_cap":  # as PartNet-Mobility's: slide to a helper, turn about it
        asm.add("cap_lift", "helper", [], parent="body", joint=JointType.PRISMATIC,
                pivot=(0, 0, top), axis=Z, limits=(0.0, lift))  # fmt: skip
        asm.add("cap", "lid", [cap], parent="cap_lift", joint=JointType.CONTINUOUS,
                pivot=(0, 0, top), axis=Z, density=PLASTIC)  # fmt: skip
    elif variant == "push_cap":
        asm.add("cap", "lid", [cap], parent="body", joint=JointType.PRISMATIC,
                pivot=(0, 0, top), axis=Z, limits=(0.0, lift), density=PLASTIC)  # fmt: skip
    else:  # a fixed cap whose top is a lid hinged at the back
        asm.parts["body"].meshes.append(cap)
        t = rng.uniform(0.003, 0.005)
        z = cap_top + 0.0008
        lid = cylinder((0, 0, z), (0, 0, z + t), rc, 28)
        tab = box((-0.004, -rc - 0.003, z + t - 0.0015), (0.004, -rc + 0.001, z + t))
        upper = float(np.radians(rng.uniform(100, 160)))
        asm.add("lid", "lid", [lid, tab], parent="body", joint=JointType.REVOLUTE,
                pivot=(0, rc, z), axis=hinge_axis(-Y, Z), limits=(0.0, upper),
                density=PLASTIC)  # fmt: skip
    return asm


# --- Pen ---------------------------------------------------------------------------


def pen(rng: np.random.Generator, variant: str) -> Assembly:
    """Pens lying along +X: a click button, a pull-off cap, a twisting rear barrel."""
    length = rng.uniform(0.12, 0.16)
    rp = rng.uniform(0.004, 0.0065)
    tip = rng.uniform(0.012, 0.025)
    axis_at = np.array([0.0, 0.0, rp])  # lying on the table
    clicks = variant in ("click", "capped_click")
    hollow = 0.009 if clicks else 0.0  # a bore at the back that the button presses into
    rb = rp * rng.uniform(0.45, 0.6)
    front = [lathe([(0, 0), (rp * 0.2, 0), (rp, tip), (rp, length - hollow), (0, length - hollow)],
                   axis_at, X, sections=24)]  # fmt: skip
    if clicks:
        bore = axis_at + X * (length - hollow)
        front.append(ring(bore, axis_at + X * length, rb + 0.0005, rp, 24))
    asm = Assembly()
    split = length * rng.uniform(0.5, 0.65)
    if variant == "twist":  # the rear barrel turns to push the refill out
        front = [lathe([(0, 0), (rp * 0.2, 0), (rp, tip), (rp, split), (0, split)], axis_at, X, 24)]
        asm.add("body", "body", front, density=PLASTIC)
        rear = cylinder(axis_at + X * (split + 0.0006), axis_at + X * length, rp, 24)
        clip = box((length - 0.04, -0.0015, 2 * rp), (length - 0.004, 0.0015, 2 * rp + 0.0015))
        asm.add("rear_barrel", "knob", [rear, clip], parent="body", joint=JointType.CONTINUOUS,
                pivot=axis_at + X * split, axis=X, density=PLASTIC)  # fmt: skip
        return asm
    asm.add("body", "body", front, density=PLASTIC)
    if clicks:
        travel = float(rng.uniform(0.003, 0.005))
        inner = length - hollow + travel + 0.0015  # pressed, it stops short of the bore's end
        stick_out = rng.uniform(0.004, 0.008)
        button = cylinder(axis_at + X * inner, axis_at + X * (length + stick_out), rb, 20)
        asm.add("button", "button", [button], parent="body", joint=JointType.PRISMATIC,
                pivot=axis_at + X * length, axis=-X, limits=(0.0, travel),
                density=PLASTIC)  # fmt: skip
        clip = box((length * 0.7, -0.0015, 2 * rp), (length - 0.01, 0.0015, 2 * rp + 0.0015))
        asm.parts["body"].meshes.append(clip)
    if variant in ("capped", "capped_click"):
        cover = tip + rng.uniform(0.015, 0.03)
        wall = rng.uniform(0.0008, 0.0015)
        cap = _cup(rp + _CLEAR, rp + _CLEAR + wall, -0.003, -0.001, cover, axis_at, X)
        r_out = rp + _CLEAR + wall
        clip = box((cover * 0.3, -0.0015, rp + r_out + 0.0008),
                   (cover - 0.002, 0.0015, rp + r_out + 0.0023))  # fmt: skip
        pull = float(cover + rng.uniform(0.01, 0.04))
        asm.add("cap", "lid", [cap, clip], parent="body", joint=JointType.PRISMATIC,
                pivot=axis_at, axis=-X, limits=(0.0, pull), density=PLASTIC)  # fmt: skip
    return asm


# --- Scissors ----------------------------------------------------------------------


def _slab(points_xy, z0: float, z1: float) -> trimesh.Trimesh:
    """The convex slab over ``points_xy`` between heights ``z0`` and ``z1``."""
    pts = np.asarray(points_xy, dtype=float)
    return trimesh.convex.convex_hull(
        np.vstack([np.c_[pts, np.full(len(pts), z0)], np.c_[pts, np.full(len(pts), z1)]])
    )


def _scissor_half(rng, side: float, z0: float, t: float, blade: float, handle: float, variant):
    """One blade and its handle in the layer ``z0..z0+t``; ``side`` (+-1) is the
    side of the handle's ring. The pivot is at the origin."""
    w = rng.uniform(0.012, 0.02)
    tip_w = 0.006 if variant == "safety" else 0.0015
    meshes = [_slab([(-0.006, -w / 2), (-0.006, w / 2), (blade, tip_w / 2 * side),
                     (blade, -tip_w / 2 * side)], z0, z0 + t)]  # fmt: skip
    r_out = rng.uniform(0.014, 0.02) if variant != "kitchen" else rng.uniform(0.018, 0.026)
    rx, ry = -handle, side * (r_out * 0.9 + 0.004)
    meshes.append(_slab([(-0.004, -0.004), (-0.004, 0.004), (rx + r_out * 0.5, ry - 0.004),
                         (rx + r_out * 0.5, ry + 0.004)], z0, z0 + t))  # fmt: skip
    meshes.append(ring((rx, ry, z0), (rx, ry, z0 + t * 1.6), r_out * 0.62, r_out, 24))
    return meshes


def scissors(rng: np.random.Generator, variant: str) -> Assembly:
    """Scissors lying flat: one half fixed, the other turning about the pin (+Z)."""
    scale = {"office": (0.07, 0.1), "kitchen": (0.09, 0.13), "safety": (0.04, 0.06)}[variant]
    blade = rng.uniform(*scale)
    handle = blade * rng.uniform(0.55, 0.8)
    t = rng.uniform(0.0015, 0.0025)
    gap = 0.0004
    lower = _scissor_half(rng, 1.0, 0.0, t, blade, handle, variant)
    lower.append(cylinder((0, 0, -0.001), (0, 0, 0.0002), 0.004, 16))  # the pin's head
    asm = Assembly()
    asm.add("body", "body", lower, density=STEEL)
    z1 = t * 1.6 + gap  # above the lower ring
    upper = _scissor_half(rng, -1.0, z1, t, blade, handle, variant)
    upper.append(cylinder((0, 0, z1 + t - 0.0002), (0, 0, z1 + t + 0.001), 0.004, 16))
    opening = float(np.radians(rng.uniform(35, 60)))
    asm.add("blade", "lever", upper, parent="body", joint=JointType.REVOLUTE,
            pivot=(0, 0, z1), axis=Z, limits=(0.0, opening), density=STEEL)  # fmt: skip
    return asm


# --- Switch ------------------------------------------------------------------------


def _rocker(asm, name: str, x: float, w: float, h: float, rng) -> float:
    """A rocker paddle ``w`` x ``h`` centred at (x, z = 0) in an opening of a plate
    whose front face is y = 0, standing 2 mm proud; returns the depth (y) that
    the switch body behind it must keep clear."""
    tilt = float(np.radians(rng.uniform(8, 14)))
    t = rng.uniform(0.005, 0.008)
    y_front, y_back = -0.002, t - 0.002
    paddle = box((x - w / 2, y_front, -h / 2), (x + w / 2, y_back, h / 2))
    asm.add(name, "lever", [paddle], parent="body", joint=JointType.REVOLUTE,
            pivot=(x, y_back, 0.0), axis=X, limits=(-tilt, tilt), density=PLASTIC)  # fmt: skip
    return y_back + h / 2 * np.sin(tilt) + 0.002  # tilted, a paddle end swings back


def switch(rng: np.random.Generator, variant: str) -> Assembly:
    """Wall switches facing -Y: a toggle, one or two rockers, or a push button."""
    gang = 2 if variant == "double_rocker" else 1
    pw = rng.uniform(0.07, 0.09) * (1.6 if gang == 2 else 1.0)
    ph = rng.uniform(0.07, 0.12)
    pt = rng.uniform(0.006, 0.01)
    asm = Assembly()
    asm.add("body", "body", [], pivot=(0.0, 0.0, 0.0), density=PLASTIC)
    fixed = []
    if variant in ("rocker", "double_rocker"):
        w = rng.uniform(0.025, 0.035)
        h = min(ph * rng.uniform(0.45, 0.65), 0.06)
        c = 0.0012  # clearance around a paddle
        xs = [0.0] if gang == 1 else [-pw / 4, pw / 4]
        clear = max(_rocker(asm, f"rocker_{k}", x, w, h, rng) for k, x in enumerate(xs))
        # the plate around the openings: bands above and below, posts between and beside
        z0, z1 = -h / 2 - c, h / 2 + c
        fixed += [box((-pw / 2, 0, -ph / 2), (pw / 2, pt, z0)),
                  box((-pw / 2, 0, z1), (pw / 2, pt, ph / 2))]  # fmt: skip
        edges = [-pw / 2, *[e for x in xs for e in (x - w / 2 - c, x + w / 2 + c)], pw / 2]
        posts = zip(edges[::2], edges[1::2], strict=True)
        fixed += [box((a, 0, z0), (b, pt, z1)) for a, b in posts]
        back = max(pt, clear)
        fixed.append(box((-pw / 2 + 0.005, back, -ph / 2 + 0.005),
                         (pw / 2 - 0.005, back + 0.015, ph / 2 - 0.005)))  # fmt: skip
    elif variant == "toggle":
        fixed.append(box((-pw / 2, 0, -ph / 2), (pw / 2, pt + 0.015, ph / 2)))
        r = rng.uniform(0.0025, 0.004)
        throw = float(np.radians(rng.uniform(15, 25)))
        y0 = -r * np.sin(throw) - 0.0015  # tilted, the lever's root stays off the plate
        stem = rng.uniform(0.012, 0.02)
        bat = [cylinder((0, y0, 0), (0, y0 - stem, 0), r, 16),
               cylinder((0, y0 - stem, 0), (0, y0 - stem - r * 1.2, 0), r * 1.3, 16)]  # fmt: skip
        fixed.append(ring((0, -0.004, 0), (0, 0, 0), r + 0.0015, r + 0.004, 20))  # the bushing
        asm.add("toggle", "lever", bat, parent="body", joint=JointType.REVOLUTE,
                pivot=(0, y0, 0), axis=X, limits=(-throw, throw), density=METAL)  # fmt: skip
    else:  # push
        fixed.append(box((-pw / 2, 0, -ph / 2), (pw / 2, pt + 0.015, ph / 2)))
        size = rng.uniform(0.02, 0.035, 2)
        travel = float(rng.uniform(0.002, 0.004))
        button, collar = push_button((0, 0, 0), -Y, size, travel)
        fixed += collar
        asm.add("button", "button", button, parent="body", joint=JointType.PRISMATIC,
                pivot=(0, 0, 0), axis=Y, limits=(0.0, travel), density=PLASTIC)  # fmt: skip
    asm.parts["body"].meshes = fixed
    return asm
