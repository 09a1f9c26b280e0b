"""StorageFurniture and Table: carcasses with doors and drawers, legs, tops."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from .cabinetry import carcass, face_frame, fill_cell, hinged_front, inset_drawer, random_style
from .parts import WOOD, Assembly, box, cylinder, rounded_box, spread

__all__ = ["STORAGE_VARIANTS", "TABLE_VARIANTS", "storage_furniture", "table"]

STORAGE_VARIANTS = (
    "drawer_chest",
    "door_cabinet",
    "doors_over_drawers",
    "sideboard",
    "wardrobe",
    "hutch",
    "face_frame_bank",
    "mixed",
    "face_frame",
)
TABLE_VARIANTS = ("apron", "pedestal", "door_pedestal", "side_table", "desk", "desk_pedestal")
BASE_UNIT_VARIANTS = ("door_cabinet", "doors_over_drawers", "sideboard")
"""StorageFurniture variants that are sometimes kitchen base units (deep, no top panel)."""


def _legs(rng, x0, x1, y0, y1, z1, size, round_legs: bool, inset=0.0) -> list:
    """Four legs under the rectangle x0..x1, y0..y1, from the floor to ``z1``."""
    out = []
    for x in (x0 + inset, x1 - inset - size):
        for y in (y0 + inset, y1 - inset - size):
            if round_legs:
                c = (x + size / 2, y + size / 2)
                out.append(cylinder((*c, 0.0), (*c, z1), size / 2, sections=12))
            else:
                out.append(box((x, y, 0.0), (x + size, y + size, z1)))
    return out


def _base(rng, width, depth) -> tuple[list, float]:
    """Plinth, legs or nothing under a carcass; returns meshes and its height."""
    kind = rng.choice(["plinth", "legs", "none"])
    if kind == "plinth":
        h, s = rng.uniform(0.05, 0.12), rng.uniform(0.02, 0.05)
        return [box((-width / 2 + s, -depth / 2 + s, 0), (width / 2 - s, depth / 2, h))], h
    if kind == "legs":
        h, size = rng.uniform(0.08, 0.25), rng.uniform(0.03, 0.05)
        legs = _legs(rng, -width / 2, width / 2, -depth / 2, depth / 2, h, size, rng.random() < 0.5,
                     inset=rng.uniform(0.0, 0.04))  # fmt: skip
        return legs, h
    return [], 0.0


def _top(rng, width, depth, height) -> tuple[list, float]:
    """An overhanging top slab ending at ``height``, or none; returns its thickness."""
    if rng.random() < 0.5:
        return [], 0.0
    t, o = rng.uniform(0.018, 0.04), rng.uniform(0.01, 0.04)
    lo, hi = (-width / 2 - o, -depth / 2 - o, height - t), (width / 2 + o, depth / 2, height)
    return [rounded_box(lo, hi, 0.005)], t


def _storage_layout(rng, variant: str, width: float, height: float):
    """Columns, rows and cell kinds of one StorageFurniture variant."""
    door = "door_pair" if width > 0.6 else str(rng.choice(["door_left", "door_right"]))
    if variant == "drawer_chest":
        ncol = 2 if width > 0.8 and rng.random() < 0.5 else 1
        n = int(rng.integers(3, 7 - ncol))
        rows = [list(np.linspace(1.3, 0.8, n) / np.linspace(1.3, 0.8, n).sum())] * ncol
        return [1 / ncol] * ncol, rows, [["drawer"] * n] * ncol
    if variant == "door_cabinet":
        n = int(rng.integers(1, 3))
        return [1.0], [[1 / n] * n], [[door] * n]
    if variant == "doors_over_drawers":
        k = int(rng.integers(1, 4))
        dh = rng.uniform(0.12, 0.2)
        rows = [dh] * k + [1 - dh * k]
        kinds = ["drawer"] * k + [door]
        if rng.random() < 0.4:  # kitchen base unit: drawer above the door
            rows, kinds = rows[::-1], kinds[::-1]
        return [1.0], [rows], [kinds]
    if variant == "sideboard":
        ncol = int(rng.integers(2, 5))
        cols, rows, kinds = [1 / ncol] * ncol, [], []
        for _ in range(ncol):
            choice = rng.choice(["drawers", "door", "door_pair"])
            if choice == "drawers":
                n = int(rng.integers(2, 4))
                rows.append([1 / n] * n)
                kinds.append(["drawer"] * n)
            else:
                single = str(rng.choice(["door_left", "door_right"]))
                rows.append([1.0])
                kinds.append([single if choice == "door" or width / ncol < 0.5 else "door_pair"])
        return cols, rows, kinds
    if variant == "wardrobe":
        ncol = 2 if width > 1.1 else 1
        dh = rng.uniform(0.12, 0.2)
        tall = [f"{door}_inner_drawer" if rng.random() < 0.5 else door]
        if ncol == 2:
            tall = [f"{s}_inner_drawer" if rng.random() < 0.5 else s
                    for s in ("door_left", "door_right")]  # fmt: skip
        return (
            [1 / ncol] * ncol,
            [[dh, 1 - dh]] * ncol,
            [["drawer", tall[c]] for c in range(ncol)],
        )
    if variant == "hutch":
        low = rng.uniform(0.35, 0.5)
        return [1.0], [[low, 1 - low]], [[door, "shelves"]]
    if variant == "mixed":
        return _mixed_layout(rng, width, height)
    raise AssertionError(variant)


def _mixed_layout(rng, width: float, height: float):
    """Columns of unequal widths, each a stack of cells, each cell any front that fits.

    The other variants fix which fronts go together; this one draws every cell
    on its own (doors either side, pairs, flaps hinged at either edge, drawers,
    open shelves), so that no layout is tied to a category.
    """
    ncol = int(rng.integers(1, min(3, max(1, int(width / 0.35))) + 1))
    cols = rng.uniform(0.7, 1.3, ncol)
    cols = list(cols / cols.sum())
    rows, kinds = [], []
    for c in range(ncol):
        n = int(rng.integers(1, min(4, max(1, int(height / 0.2))) + 1))
        fracs = rng.uniform(0.6, 1.4, n)
        fracs = fracs / fracs.sum()
        rows.append(list(fracs))
        column = []
        for f in fracs:
            w, h = cols[c] * width, f * height
            options = ["door_left", "door_right", "open"] if h > 0.25 else ["open"]
            if h > 0.45:
                options.append("shelves")
            if w > 0.6 and h > 0.25:
                options.append("door_pair")
            if 0.12 < h < 0.6 and w < 1.0:
                options += ["flap_down", "flap_up"]
            if h < 0.45 and w < 1.0:
                options += ["drawer", "drawer"]
            column.append(str(rng.choice(options)))
        kinds.append(column)
    if all(k in ("open", "shelves") for column in kinds for k in column):  # nothing moves
        kinds[0][0] = "drawer" if rows[0][0] * height < 0.45 else "door_left"
    return cols, rows, kinds


_STORAGE_SIZE = {  # width, depth, height ranges (m)
    "drawer_chest": ((0.45, 1.2), (0.38, 0.55), (0.6, 1.3)),
    "door_cabinet": ((0.4, 1.0), (0.3, 0.6), (0.5, 1.2)),
    "doors_over_drawers": ((0.4, 1.0), (0.45, 0.6), (0.75, 1.4)),
    "sideboard": ((1.1, 2.0), (0.38, 0.5), (0.65, 0.9)),
    "wardrobe": ((0.7, 1.6), (0.5, 0.65), (1.7, 2.2)),
    "hutch": ((0.6, 1.2), (0.3, 0.45), (1.4, 2.0)),
    "mixed": ((0.4, 1.8), (0.35, 0.6), (0.4, 1.8)),
}


def storage_furniture(rng: np.random.Generator, variant: str) -> Assembly:
    """Cabinets, chests, sideboards and wardrobes of doors, drawers and shelves."""
    if variant.startswith("face_frame"):
        return _face_frame_cabinet(rng, variant)
    (w0, w1), (d0, d1), (h0, h1) = _STORAGE_SIZE[variant]
    width, depth, height = spread(rng, w0, w1), spread(rng, d0, d1), spread(rng, h0, h1)
    # a kitchen base unit, as most of PartNet-Mobility's cabinets are: deep, counter
    # height, waiting for its worktop (no top panel: the inside shows from above)
    base_unit = variant in BASE_UNIT_VARIANTS and rng.random() < 0.4
    if base_unit:
        depth, height = rng.uniform(0.5, 0.65), rng.uniform(0.78, 0.95)
    style = random_style(rng, max(width, depth, height))
    base, zb = _base(rng, width, depth)
    top, tt = ([], 0.0) if base_unit else _top(rng, width, depth, height)
    cols, rows, kinds = _storage_layout(rng, variant, width, height)
    t = rng.uniform(0.016, 0.025)
    yf, yb = -depth / 2, depth / 2
    x0, x1 = -width / 2, width / 2
    body = carcass(x0, x1, yf, yb, zb, height - tt, t, cols, rows, open_top=base_unit)
    asm = Assembly()
    fixed = []
    # the body goes first (the root); cells add fixed parts (shelves) to it
    asm.add("body", "body", [*body.meshes, *base, *top], density=WOOD)
    for c, column in enumerate(body.cells):
        for r, cell in enumerate(column):
            fixed += fill_cell(asm, "body", f"c{c}r{r}", cell, kinds[c][r], style, rng)
    asm.parts["body"].meshes += fixed
    return asm


def _face_frame_layout(rng, variant: str, width: float, inner_h: float):
    """Columns, rows and kinds of a face-frame base unit, drawers about 10-16 cm tall.

    ``face_frame``: every column a drawer over a door (a pair in a wide single
    column); ``face_frame_bank``: a bank of 3-4 drawers, shallow at the top,
    beside a drawer over a door.
    """
    drawer = float(np.clip(rng.uniform(0.1, 0.16) / inner_h, 0.12, 0.3))
    if variant == "face_frame":
        ncol = 1 if width < 0.75 else int(rng.integers(1, 3))
        if ncol == 2:
            doors = ["door_left", "door_right"]
        else:
            doors = ["door_pair" if width > 0.6 else str(rng.choice(["door_left", "door_right"]))]
        return [1 / ncol] * ncol, [[1 - drawer, drawer]] * ncol, [[d, "drawer"] for d in doors]
    n = int(rng.integers(3, 5))
    bank = np.linspace(1.4, 0.8, n)  # bottom to top: the deep drawers below
    bank = list(bank / bank.sum())
    split = rng.uniform(0.4, 0.55)
    if rng.random() < 0.5:  # the bank on the left
        return (
            [split, 1 - split],
            [bank, [1 - drawer, drawer]],
            [["drawer"] * n, ["door_right", "drawer"]],
        )
    return (
        [1 - split, split],
        [[1 - drawer, drawer], bank],
        [["door_left", "drawer"], ["drawer"] * n],
    )


def _face_frame_cabinet(rng, variant: str) -> Assembly:
    """A kitchen or vanity base unit as built in the Americas: a face frame of stiles and
    rails over the carcass, doors and drawers inset in it flush with the frame, a
    recessed toe-kick plinth and a worktop overhanging the front and sides."""
    width = spread(rng, 0.45, 1.2) if variant == "face_frame" else spread(rng, 0.75, 1.3)
    depth, height = spread(rng, 0.5, 0.62), spread(rng, 0.8, 0.92)
    style = random_style(rng, max(width, depth, height))
    ft, fw = rng.uniform(0.018, 0.022), rng.uniform(0.035, 0.06)  # frame thickness, stile width
    style = replace(style, thickness=ft, bevel=0.0, gap=min(style.gap, 0.2 * fw))
    kick_h, kick_d = rng.uniform(0.08, 0.12), rng.uniform(0.05, 0.08)
    tt, over, side = rng.uniform(0.02, 0.04), rng.uniform(0.015, 0.04), rng.uniform(0.0, 0.02)
    t = rng.uniform(0.016, 0.02)
    x0, x1, yf, yb = -width / 2, width / 2, -depth / 2 + ft, depth / 2
    zt = height - tt
    cols, rows, kinds = _face_frame_layout(rng, variant, width, zt - kick_h - 2 * t)
    body = carcass(x0, x1, yf, yb, kick_h, zt, t, cols, rows)
    frame, openings = face_frame(body, x0, x1, kick_h, zt, yf, ft, (fw - t) / 2)
    worktop = rounded_box((x0 - side, -depth / 2 - over, zt), (x1 + side, yb, height), 0.004)
    kick = [
        box((x0, yf, 0.0), (x0 + t, yb, kick_h)),  # the sides run down to the floor
        box((x1 - t, yf, 0.0), (x1, yb, kick_h)),
        box((x0 + t, yf + kick_d, 0.0), (x1 - t, yb, kick_h)),  # the recessed kick board
    ]
    asm = Assembly()
    asm.add("body", "body", [*body.meshes, *frame, *kick, worktop], density=WOOD)
    g = style.gap
    for c, column in enumerate(body.cells):
        for r, cell in enumerate(column):
            name, (ox0, ox1, oz0, oz1) = f"c{c}r{r}", openings[c][r]
            if kinds[c][r] == "drawer":
                inset_drawer(asm, "body", name, cell, openings[c][r], yf, style)
                continue
            rect = (ox0 + g, ox1 - g, oz0 + g, oz1 - g)
            if kinds[c][r] == "door_pair":
                xm = (ox0 + ox1) / 2
                left, right = (rect[0], xm - g / 2, *rect[2:]), (xm + g / 2, *rect[1:])
                hinged_front(asm, "body", f"{name}_l", left, yf, "left", style)
                hinged_front(asm, "body", f"{name}_r", right, yf, "right", style)
            else:
                hinge = "left" if kinds[c][r] == "door_left" else "right"
                hinged_front(asm, "body", name, rect, yf, hinge, style)
            asm.parts["body"].meshes += fill_cell(asm, "body", name, cell, "shelves", style, rng)
    return asm


def _apron(rng, asm, x0, x1, yf, yb, z0, z1, n_drawers: int, style) -> list:
    """A drawer housing under a table top: a shallow carcass, ``n_drawers`` openings."""
    n_cells = max(n_drawers, 1)
    cols, rows = [1 / n_cells] * n_cells, [[1.0]] * n_cells
    housing = carcass(x0, x1, yf, yb, z0, z1, 0.018, cols, rows)
    fixed = list(housing.meshes)
    for c, column in enumerate(housing.cells):
        kind = "drawer" if c < n_drawers else "panel"
        fixed += fill_cell(asm, "body", f"drawer_{c}", column[0], kind, style, rng)
    return fixed


def table(rng: np.random.Generator, variant: str) -> Assembly:
    """Tables and desks: a top on legs or pedestals, 0-4 drawers, optional doors."""
    if variant.startswith("desk"):
        return _desk(rng, variant)
    small = variant == "side_table"
    width = spread(rng, 0.4, 0.65) if small else spread(rng, 0.9, 1.8)
    depth = spread(rng, 0.35, 0.5) if small else spread(rng, 0.5, 0.85)
    height = spread(rng, 0.5, 0.7) if small else rng.uniform(0.7, 0.77)
    tt, over = rng.uniform(0.02, 0.045), rng.uniform(0.0, 0.05)
    style = random_style(rng, max(width, depth, height), handles=("bar", "knob", "tab"))
    leg = rng.uniform(0.035, 0.06)
    round_legs = rng.random() < 0.4
    zt = height - tt  # underside of the top
    top = rounded_box((-width / 2, -depth / 2, zt), (width / 2, depth / 2, height), 0.006)
    x0, x1 = -width / 2 + over, width / 2 - over
    # legs' front faces flush with the drawer fronts
    y0 = -depth / 2 + over
    y1 = depth / 2 - over
    fixed = [top]
    asm = Assembly()
    asm.add("body", "body", [top], density=WOOD)
    front = style.gap + style.thickness
    apron_h = rng.uniform(0.1, 0.16)
    if variant in ("apron", "side_table"):
        fixed += _legs(rng, x0, x1, y0, y1, zt, leg, round_legs)
        n = int(rng.choice([1, 1, 2, 2, 3, 4])) if not small else 1
        fixed += _apron(rng, asm, x0 + leg, x1 - leg, y0 + front, y1, zt - apron_h, zt, n, style)
        if small and rng.random() < 0.7:  # a lower shelf between the legs
            zs = rng.uniform(0.1, 0.25)
            fixed.append(box((x0 + leg, y0 + leg, zs), (x1 - leg, y1 - leg, zs + 0.018)))
    else:
        side = rng.choice([-1.0, 1.0])
        pw = rng.uniform(0.36, 0.46)
        px0, px1 = (x0, x0 + pw) if side < 0 else (x1 - pw, x1)
        if variant == "pedestal":
            n = int(rng.integers(2, 5))
            rows, kinds = [[1 / n] * n], [["drawer"] * n]
        else:
            hinge = "door_left" if side > 0 else "door_right"
            dh = rng.uniform(0.15, 0.25)
            rows, kinds = [[1 - dh, dh]], [[hinge, "drawer"]]
            if rng.random() < 0.3:  # a door alone, floor to top: a table with no drawer
                rows, kinds = [[1.0]], [[hinge]]
        ped = carcass(px0, px1, y0 + front, y1, 0.0, zt, 0.018, [1.0], rows)
        fixed += ped.meshes
        for r, cell in enumerate(ped.cells[0]):
            fixed += fill_cell(asm, "body", f"ped_{r}", cell, kinds[0][r], style, rng)
        # legs on the free side
        lx = x1 - leg if side < 0 else x0
        for y in (y0, y1 - leg):
            fixed.append(box((lx, y, 0.0), (lx + leg, y + leg, zt)))
        gx0, gx1 = (px1, lx) if side < 0 else (lx + leg, px0)
        if rng.random() < 0.6:  # a centre drawer between pedestal and legs
            fixed += _apron(rng, asm, gx0, gx1, y0 + front, y1, zt - apron_h * 0.8, zt, 1, style)
        else:  # a back rail
            fixed.append(box((gx0, y1 - 0.02, zt - apron_h), (gx1, y1, zt)))
    asm.parts["body"].meshes = fixed
    return asm


def _desk(rng, variant: str) -> Assembly:
    """A panel-end desk: two side panels and a modesty panel under a top that overhangs
    the front, a row of 1-3 drawers hung under the top between the panels.

    ``desk_pedestal`` stands a pedestal of 2-3 drawers under one end of that row.
    """
    width, depth = spread(rng, 0.8, 1.6), spread(rng, 0.45, 0.75)
    height = rng.uniform(0.72, 0.77)
    style = random_style(rng, max(width, depth, height), handles=("bar", "knob", "tab", "recess"))
    tt, over, side = rng.uniform(0.02, 0.04), rng.uniform(0.02, 0.06), rng.uniform(0.0, 0.03)
    pt = rng.uniform(0.018, 0.04)  # end panel thickness
    x0, x1 = -width / 2 + side, width / 2 - side
    y0, y1 = -depth / 2 + over, depth / 2
    zt = height - tt
    top = rounded_box((-width / 2, -depth / 2, zt), (width / 2, depth / 2, height), 0.005)
    ends = [box((x0, y0, 0.0), (x0 + pt, y1, zt)), box((x1 - pt, y0, 0.0), (x1, y1, zt))]
    apron_h = rng.uniform(0.1, 0.16)
    modesty = box((x0 + pt, y1 - 0.02, zt * rng.uniform(0.3, 0.5)), (x1 - pt, y1, zt - apron_h))
    asm = Assembly()
    asm.add("body", "body", [top], density=WOOD)
    fixed = [top, *ends, modesty]
    front = style.gap + style.thickness  # drawer fronts flush with the panels' fronts
    least = int(np.ceil((x1 - x0 - 2 * pt) / 0.75))  # no drawer wider than 0.75 m
    n = int(rng.integers(least, max(least, 3) + 1))
    fixed += _apron(rng, asm, x0 + pt, x1 - pt, y0 + front, y1 - 0.02, zt - apron_h, zt, n, style)
    if variant == "desk_pedestal":
        pw = min(rng.uniform(0.36, 0.46), 0.4 * (x1 - x0))
        left = rng.random() < 0.5
        px0, px1 = (x0 + pt, x0 + pt + pw) if left else (x1 - pt - pw, x1 - pt)
        k = int(rng.integers(2, 4))
        ped = carcass(
            px0, px1, y0 + front, y1 - 0.02, 0.0, zt - apron_h, 0.018, [1.0], [[1 / k] * k]
        )
        fixed += ped.meshes
        for r, cell in enumerate(ped.cells[0]):
            fixed += fill_cell(asm, "body", f"ped_{r}", cell, "drawer", style, rng)
    asm.parts["body"].meshes = fixed
    return asm
