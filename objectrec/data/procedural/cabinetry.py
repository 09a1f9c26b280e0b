"""Carcasses with a grid of openings, and the doors and drawers that fill them.

Shared by StorageFurniture and Table (pedestals). A :class:`Cell` is one clear
opening of a carcass; :func:`fill_cell` puts a door, a pair of doors, a flap
(a door hinged at its bottom or top edge), a drawer or shelves in it, as links of
an :class:`~.parts.Assembly`.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from assetio import JointType

from .parts import (
    WOOD,
    Assembly,
    Y,
    bar_handle,
    box,
    front_leaf,
    knob,
    open_box,
    recessed_front,
    rounded_box,
    tab_pull,
)

__all__ = [
    "Carcass",
    "Cell",
    "FrontStyle",
    "carcass",
    "drawer",
    "face_frame",
    "fill_cell",
    "hinged_front",
    "inner_drawer",
    "inset_drawer",
    "random_style",
]


@dataclass(frozen=True)
class Cell:
    """One opening of a carcass, seen from the front (-Y).

    Attributes:
        x0, x1, z0, z1: the clear opening between panels.
        fx0, fx1, fz0, fz1: the rectangle an overlay front may cover (to the
            middle of the panels around it), before gaps.
        y_front: the carcass's front plane; y_back: the inner back face.
    """

    x0: float
    x1: float
    z0: float
    z1: float
    fx0: float
    fx1: float
    fz0: float
    fz1: float
    y_front: float
    y_back: float


@dataclass(frozen=True)
class Carcass:
    meshes: list
    cells: list  # per column, bottom to top: list[list[Cell]]
    thickness: float


def carcass(
    x0: float,
    x1: float,
    yf: float,
    yb: float,
    z0: float,
    z1: float,
    t: float,
    columns: list[float],
    rows: list[list[float]],
    back: float = 0.006,
    open_top: bool = False,
) -> Carcass:
    """An open-front box of panels ``t`` thick, divided into columns and rows.

    ``columns`` are width fractions (summing to 1); ``rows[c]`` the height
    fractions of column ``c``'s cells, bottom to top. The front plane is
    ``y = yf``, the back face ``y = yb``. Panels abut without overlapping.
    ``open_top`` replaces the top panel by a front and a back rail, as a
    kitchen base unit waiting for its worktop is built (PartNet-Mobility has
    many): the cells show from above between the rails.
    """
    yi = yb - back  # inner face of the back panel
    if open_top:
        rail = min(0.08, (yb - yf) / 4)
        top = [
            box((x0 + t, yf, z1 - t), (x1 - t, yf + rail, z1)),
            box((x0 + t, yb - rail, z1 - t), (x1 - t, yb, z1)),
        ]
    else:
        top = [box((x0 + t, yf, z1 - t), (x1 - t, yb, z1))]
    meshes = [
        box((x0, yf, z0), (x0 + t, yb, z1)),  # left side
        box((x1 - t, yf, z0), (x1, yb, z1)),  # right side
        box((x0 + t, yf, z0), (x1 - t, yb, z0 + t)),  # bottom
        *top,
        box((x0 + t, yi, z0 + t), (x1 - t, yb, z1 - t)),  # back
    ]
    inner_w = x1 - x0 - 2 * t - t * (len(columns) - 1)
    cells, cx = [], x0 + t
    for c, frac in enumerate(columns):
        w = inner_w * frac
        if c > 0:  # vertical divider to the left of this column
            meshes.append(box((cx, yf, z0 + t), (cx + t, yi, z1 - t)))
            cx += t
        inner_h = z1 - z0 - 2 * t - t * (len(rows[c]) - 1)
        column, cz = [], z0 + t
        for r, hfrac in enumerate(rows[c]):
            h = inner_h * hfrac
            if r > 0:  # horizontal panel below this cell
                meshes.append(box((cx, yf, cz), (cx + w, yi, cz + t)))
                cz += t
            fx0 = x0 if c == 0 else cx - t / 2
            fx1 = x1 if c == len(columns) - 1 else cx + w + t / 2
            fz0 = z0 if r == 0 else cz - t / 2
            fz1 = z1 if r == len(rows[c]) - 1 else cz + h + t / 2
            column.append(Cell(cx, cx + w, cz, cz + h, fx0, fx1, fz0, fz1, yf, yi))
            cz += h
        cells.append(column)
        cx += w
    return Carcass(meshes, cells, t)


@dataclass(frozen=True)
class FrontStyle:
    """How the fronts of one piece of furniture look (shared by all its cells)."""

    gap: float
    thickness: float
    bevel: float
    handle: str  # "bar", "knob", "recess", "tab"
    handle_len: float
    door_max: float  # rad
    drawer_frac: float  # of the drawer box depth


FRONT_GAP = (0.004, 0.02)
"""Range of the reveal between neighbouring fronts, as a fraction of the
object's longest side (within FRONT_GAP_M). Real furniture has
2-5 mm; PartNet-Mobility's cabinets, which the network is judged on, are
modelled with 1.3-1.8 % of the object's size between two doors or drawers;
and a reveal narrower than a cell of the fused observation (1/96 of the
longest side, about 1 %) vanishes from it. The range spans both."""

FRONT_GAP_M = (0.003, 0.03)
"""The reveal's bounds in metres, whatever the object's size."""


def front_gap(rng: np.random.Generator, size: float) -> float:
    """A reveal (m) for fronts on an object whose longest side is ``size`` m."""
    return float(np.clip(size * rng.uniform(*FRONT_GAP), *FRONT_GAP_M))


def random_style(
    rng: np.random.Generator, size: float, handles=("bar", "knob", "recess", "tab")
) -> FrontStyle:
    """Fronts for an object whose longest side is ``size`` m."""
    return FrontStyle(
        gap=front_gap(rng, size),
        thickness=float(rng.uniform(0.016, 0.024)),
        bevel=float(rng.choice([0.0, 0.002, 0.004])),
        handle=str(rng.choice(handles)),
        handle_len=float(rng.uniform(0.08, 0.2)),
        door_max=float(np.radians(rng.uniform(80, 120))),
        drawer_frac=float(rng.uniform(0.5, 0.8)),
    )


def fill_cell(
    asm: Assembly, parent: str, name: str, cell: Cell, kind: str, style: FrontStyle, rng
) -> list:
    """Fill ``cell`` with ``kind``; returns fixed meshes to add to the carcass.

    ``kind``: "drawer", "door_left", "door_right", "door_pair", "flap_down"
    (hinged at its bottom edge, opening forward and down to level),
    "flap_up" (hinged at its top edge, lifting up to level), "shelves",
    "open", "panel" (a fixed front), or a door kind + "_inner_drawer" (the
    door hides a drawer).
    """
    g = style.gap
    fx0, fx1 = cell.fx0 + g / 2, cell.fx1 - g / 2
    fz0, fz1 = cell.fz0 + g / 2, cell.fz1 - g / 2
    y_back = cell.y_front - g
    fixed = []
    if kind == "drawer":
        drawer(asm, parent, name, cell, (fx0, fx1, fz0, fz1), y_back, style, cell.y_front)
    elif kind in ("flap_down", "flap_up"):
        hinge = "bottom" if kind == "flap_down" else "top"
        hinged_front(asm, parent, name, (fx0, fx1, fz0, fz1), y_back, hinge, style)
        if cell.z1 - cell.z0 > 0.45:
            fixed += _shelves(cell, rng, set_back=0.01)
    elif kind.startswith("door"):
        if kind.startswith("door_pair"):
            xm = (fx0 + fx1) / 2
            hinged_front(
                asm, parent, f"{name}_l", (fx0, xm - g / 2, fz0, fz1), y_back, "left", style
            )
            hinged_front(
                asm, parent, f"{name}_r", (xm + g / 2, fx1, fz0, fz1), y_back, "right", style
            )
        else:
            side = "left" if "left" in kind else "right"
            hinged_front(asm, parent, name, (fx0, fx1, fz0, fz1), y_back, side, style)
        if kind.endswith("inner_drawer"):
            fixed += inner_drawer(asm, parent, f"{name}_drawer", cell, style)
        elif cell.z1 - cell.z0 > 0.45:
            fixed += _shelves(cell, rng, set_back=0.01)
    elif kind == "panel":  # a fixed front: a table's apron rail
        t = style.thickness
        fixed.append(
            box((cell.fx0, cell.y_front - t, cell.fz0), (cell.fx1, cell.y_front, cell.fz1))
        )
    elif kind == "shelves":
        fixed += _shelves(cell, rng, set_back=0.0)
    elif kind != "open":
        raise ValueError(f"unknown cell kind {kind!r}")
    return fixed


def _shelves(cell: Cell, rng, set_back: float) -> list:
    h = cell.z1 - cell.z0
    n = int(np.clip(round(h / rng.uniform(0.28, 0.4)) - 1, 0, 4))
    t = 0.018
    out = []
    for k in range(1, n + 1):
        z = cell.z0 + h * k / (n + 1)
        out.append(
            box((cell.x0, cell.y_front + set_back, z - t / 2), (cell.x1, cell.y_back, z + t / 2))
        )
    return out


def _front_with_handle(rect, y_back, style: FrontStyle, horizontal: bool, at=None) -> list:
    """An overlay front slab with its handle; ``at`` (x, z) places the handle."""
    x0, x1, z0, z1 = rect
    t = style.thickness
    yf = y_back - t
    xc, zc = at if at is not None else ((x0 + x1) / 2, (z0 + z1) / 2)
    length = min(style.handle_len, 0.7 * ((x1 - x0) if horizontal else (z1 - z0)))
    along = np.array([1.0, 0, 0]) if horizontal else np.array([0, 0, 1.0])
    if style.handle == "recess":
        hw, hh = (length / 2, 0.018) if horizontal else (0.018, length / 2)
        hx = np.clip(xc, x0 + hw + 0.02, x1 - hw - 0.02)
        hz = np.clip(zc, z0 + hh + 0.02, z1 - hh - 0.02)
        return recessed_front(
            (x0, yf, z0), (x1, y_back, z1), (hx - hw, hz - hh), (hx + hw, hz + hh), t * 0.6
        )
    lo, hi = (x0, yf, z0), (x1, y_back, z1)
    slab = rounded_box(lo, hi, style.bevel, 1) if style.bevel else box(lo, hi)
    if style.handle == "tab" and horizontal:
        return [slab, *tab_pull(xc, z1, yf, length)]
    if style.handle == "knob" or (style.handle == "tab" and not horizontal):
        return [slab, *knob((xc, yf, zc), -Y, radius=0.014, height=0.028)]
    return [slab, *bar_handle((xc, yf, zc), -Y, along, length, standoff=0.03, radius=0.006)]


def hinged_front(asm, parent, name, rect, y_back, hinge, style: FrontStyle) -> None:
    """A leaf hinged at its ``hinge`` edge ("left", "right", "bottom", "top").

    A flap (bottom or top hinge) carries a horizontal handle near its free edge
    and opens to level at most, so that it never swings into the body or the top.
    """
    x0, x1, z0, z1 = rect
    leaf = front_leaf(x0, x1, z0, z1, y_back, style.thickness, hinge)
    side_hinged = hinge in ("left", "right")
    if side_hinged:
        inset = min(0.05, 0.2 * (x1 - x0))
        hx = leaf.free_edge[0] + leaf.inward[0] * inset
        hz = z0 + (z1 - z0) * (0.5 if z1 - z0 < 0.9 else 0.45)
        upper = style.door_max
    else:
        inset = min(0.05, 0.2 * (z1 - z0))
        hx, hz = (x0 + x1) / 2, leaf.free_edge[2] + leaf.inward[2] * inset
        upper = min(style.door_max, np.pi / 2)
        if style.handle == "tab" and hinge == "top":  # a tab pull sits on the top edge
            style = replace(style, handle="bar")
    meshes = _front_with_handle(rect, y_back, style, horizontal=not side_hinged, at=(hx, hz))
    asm.add(
        name,
        "door",
        meshes,
        parent=parent,
        joint=JointType.REVOLUTE,
        pivot=leaf.pivot,
        axis=leaf.axis,
        limits=(0.0, upper),
        density=WOOD,
    )


def drawer(asm, parent, name, cell: Cell, rect, y_back, style: FrontStyle, y_start) -> None:
    c = 0.004  # clearance to the carcass
    depth = (cell.y_back - 0.01) - y_start
    top = cell.z1 - max(0.01, 0.15 * (cell.z1 - cell.z0))
    meshes = open_box(cell.x0 + c, cell.x1 - c, y_back, y_start + depth, cell.z0 + c, top)
    meshes += _front_with_handle(rect, y_back, style, horizontal=True)
    x0, x1, z0, z1 = rect
    asm.add(
        name,
        "drawer",
        meshes,
        parent=parent,
        joint=JointType.PRISMATIC,
        pivot=((x0 + x1) / 2, y_back, (z0 + z1) / 2),
        axis=-Y,
        limits=(0.0, style.drawer_frac * depth),
        density=WOOD,
    )


def inner_drawer(asm, parent, name, cell: Cell, style: FrontStyle) -> list:
    """A low drawer on a shelf inside a door cabinet, set back behind the door."""
    h = min(0.18, 0.3 * (cell.z1 - cell.z0))
    y0 = cell.y_front + 0.02
    inner = Cell(
        cell.x0, cell.x1, cell.z0, cell.z0 + h,
        cell.x0 + 0.004, cell.x1 - 0.004, cell.z0 + 0.004, cell.z0 + h,
        y0, cell.y_back,
    )  # fmt: skip
    # a recessed pull: nothing may stand out towards the closed door
    drawer_style = FrontStyle(style.gap, 0.015, 0.0, "recess", 0.12, 0.0, style.drawer_frac)
    rect = (inner.fx0 + 0.003, inner.fx1 - 0.003, inner.fz0, inner.fz1 - 0.003)
    drawer(asm, parent, name, inner, rect, y0 + 0.015, drawer_style, y0 + 0.015)
    t = 0.018
    return [
        box((cell.x0, y0, cell.z0 + h + 0.004), (cell.x1, cell.y_back, cell.z0 + h + 0.004 + t))
    ]


def face_frame(body: Carcass, x0, x1, z0, z1, yf, ft, reveal) -> tuple[list, list]:
    """Stiles and rails ``ft`` thick on the front plane ``yf`` of ``body``, one opening per cell.

    The frame covers x0..x1, z0..z1 (the carcass's front) in front of ``yf``;
    each cell's opening is its clear opening shrunk by ``reveal`` on every
    side, so every panel behind is hidden. Returns (meshes, openings), with
    ``openings[c][r]`` = (x0, x1, z0, z1) of cell ``body.cells[c][r]``.
    """
    openings = [
        [(c.x0 + reveal, c.x1 - reveal, c.z0 + reveal, c.z1 - reveal) for c in column]
        for column in body.cells
    ]
    y0 = yf - ft
    edges = [x0, *[x for column in openings for x in column[0][:2]], x1]
    meshes = [box((a, y0, z0), (b, yf, z1)) for a, b in zip(edges[::2], edges[1::2], strict=True)]
    for column in openings:
        ox0, ox1 = column[0][:2]
        rails = [z0, *[z for opening in column for z in opening[2:]], z1]
        meshes += [
            box((ox0, y0, a), (ox1, yf, b)) for a, b in zip(rails[::2], rails[1::2], strict=True)
        ]
    return meshes, openings


def inset_drawer(asm, parent, name, cell: Cell, opening, yf, style: FrontStyle) -> None:
    """A drawer whose front sits inside a face-frame ``opening``, flush with the frame.

    The front is ``style.thickness`` (the frame's) deep in front of ``yf``;
    the box behind it is narrower than the opening, so it slides out through it.
    """
    ox0, ox1, oz0, oz1 = opening
    g = style.gap
    box_cell = Cell(ox0, ox1, oz0, oz1, ox0, ox1, oz0, oz1, yf, cell.y_back)
    drawer(asm, parent, name, box_cell, (ox0 + g, ox1 - g, oz0 + g, oz1 - g), yf, style, yf)
