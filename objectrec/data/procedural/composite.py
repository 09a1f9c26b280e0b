"""Fronts recombined at random, tied to no category: a catalogue for training only.

Each category generator of :mod:`objectrec.data.procedural` fixes which fronts
go together: an oven's lower front is a drawer, a window's sash is hinged at a
side. A network trained on those alone learns the category's layout instead
of reading the geometry (a handle at the top edge means a hinge at the
bottom). This catalogue breaks that link. Most objects are a body with a
grid of openings, and every opening gets a front drawn on its own: a leaf
hinged at any of its four edges (glazed or not), a pair of leaves, a drawer,
a sliding sash, or nothing. Appliance bodies may also carry a strip of knobs
or buttons. The rest are open vessels whose lid is hinged at any edge, lifts
off, screws on or slides.

It has the interface a dataset's ``catalogue`` needs (``CATEGORIES``,
``variants``, ``training_variants``, ``generate``), so that
``objectrec data generate --catalogue objectrec.data.procedural.composite``
makes shards of it::

    from objectrec.data.procedural import composite
    obj = composite.generate("Composite", seed=7)

Its one category, ``Composite``, is not among the category head's
(:data:`objectrec.model.vocab.CATEGORIES`), so training ignores these
objects in the category loss and learns only their parts from them. It holds
nothing back: the procedural test split, which measures generalisation to
held-out structures, is made by :mod:`objectrec.data.procedural` alone.
"""

from __future__ import annotations

import numpy as np

from assetio import ArticulatedObject, JointType

from . import pick_variant
from .appliances import control_knob, panel_button
from .cabinetry import Cell, FrontStyle, carcass, drawer, front_gap, hinged_front
from .fixtures import sash_meshes
from .parts import (
    GLASS,
    PLASTIC,
    SHEET,
    WOOD,
    Assembly,
    X,
    Y,
    Z,
    bar_handle,
    box,
    cylinder,
    front_leaf,
    hinge_axis,
    lathe,
    normalise,
    open_box,
)

__all__ = ["CATEGORIES", "VARIANTS", "generate", "training_variants", "variants"]

CATEGORIES: tuple[str, ...] = ("Composite",)
VARIANTS: tuple[str, ...] = ("appliance", "cabinet", "frame", "container")
"""``appliance``: a sheet-metal body, thick fronts, an optional control strip;
``cabinet``: a wooden carcass with thin fronts; ``frame``: a shallow frame of
glazed sashes (a window, a glass door, a display case); ``container``: an
open round or square vessel whose lid is hinged at any edge, lifts off, screws
on or slides. (``container`` was added after the first three: a dataset made
before it names ``--variants appliance cabinet frame`` to plan the same
objects.)"""

_VARIANT_STREAM = 0xC0DE


def variants(category: str) -> tuple[str, ...]:
    _check(category)
    return VARIANTS


def training_variants(category: str) -> tuple[str, ...]:
    return variants(category)


def _check(category: str) -> None:
    if category not in CATEGORIES:
        valid = ", ".join(CATEGORIES)
        raise ValueError(f"unknown category {category!r}; valid categories: {valid}")


def generate(category: str, seed: int, variant: str | None = None) -> ArticulatedObject:
    """The composite object for ``seed``, in the canonical frame (as procedural.generate)."""
    _check(category)
    seed = int(seed)
    variant = pick_variant(category, seed, variant, VARIANTS, _VARIANT_STREAM)
    rng = np.random.default_rng([seed, 0xF2047])
    if variant == "frame":
        asm = _frame(rng)
    elif variant == "container":
        asm = _container(rng)
    else:
        asm = _boxed(rng, appliance=variant == "appliance")
    metric = asm.build(f"{category}_{variant}_{seed}", category)
    return normalise(metric, {"variant": variant, "seed": seed})


# --- bodies with a grid of fronts ---------------------------------------------------


def _grid(rng, width: float, height: float, max_cols: int, max_rows: int):
    """Column width fractions and, per column, row height fractions (bottom to top)."""
    ncol = int(rng.integers(1, min(max_cols, max(1, int(width / 0.3))) + 1))
    cols = rng.uniform(0.7, 1.3, ncol)
    rows = []
    for _ in range(ncol):
        n = int(rng.integers(1, min(max_rows, max(1, int(height / 0.22))) + 1))
        fracs = rng.uniform(0.6, 1.4, n)
        rows.append(list(fracs / fracs.sum()))
    return list(cols / cols.sum()), rows


def _front_kind(rng, w: float, h: float) -> str:
    """Any front that fits a ``w`` x ``h`` m opening, each kind about as likely."""
    options = ["left", "right"] if h > 0.15 else []
    if h > 0.1 and w > 0.15:
        options += ["bottom", "top"]
    if w > 0.5 and h > 0.3:
        options.append("pair")
    if h < 0.5:
        options += ["drawer", "drawer"]
    if not options:
        options.append("drawer")
    return str(rng.choice(options))


def _boxed(rng, appliance: bool) -> Assembly:
    """A carcass whose openings each get a front of their own."""
    if appliance:
        width, depth = rng.uniform(0.35, 0.95), rng.uniform(0.32, 0.7)
        height = rng.uniform(0.25, 1.9)
        wall, density = rng.uniform(0.015, 0.035), SHEET
        thickness, handle_len = rng.uniform(0.02, 0.05), rng.uniform(0.1, 0.5)
        handles = ("bar", "bar", "recess", "knob")
        strip = str(rng.choice(["none", "top", "side"]))
    else:
        width, depth = rng.uniform(0.35, 1.8), rng.uniform(0.3, 0.6)
        height = rng.uniform(0.3, 1.9)
        wall, density = rng.uniform(0.016, 0.025), WOOD
        thickness, handle_len = rng.uniform(0.016, 0.024), rng.uniform(0.08, 0.2)
        handles = ("bar", "knob", "recess")
        strip = "none"
    style = FrontStyle(
        gap=front_gap(rng, max(width, depth, height)),
        thickness=float(thickness),
        bevel=float(rng.choice([0.0, 0.002, 0.004])),
        handle=str(rng.choice(handles)),
        handle_len=float(handle_len),
        door_max=float(np.radians(rng.uniform(80, 110))),
        drawer_frac=float(rng.uniform(0.5, 0.8)),
    )
    zb = float(rng.choice([0.0, rng.uniform(0.01, 0.08)]))
    top_h = rng.uniform(0.06, 0.12) if strip == "top" else 0.0
    side_w = rng.uniform(0.18, 0.3) if strip == "side" else 0.0
    front_w = width * (1 - side_w)
    cols, rows = _grid(rng, front_w, height - zb - top_h, 2 if appliance else 3, 3)
    if strip == "side":
        cols, rows = [c * (1 - side_w) for c in cols] + [side_w], [*rows, [1.0]]
    x0, x1, yf, yb = -width / 2, width / 2, -depth / 2, depth / 2
    body = carcass(x0, x1, yf, yb, zb, height - top_h, wall, cols, rows, back=wall)
    meshes = list(body.meshes)
    if zb:
        meshes += [
            box((x, y, 0.0), (x + 0.04, y + 0.04, zb))
            for x in (x0 + 0.03, x1 - 0.07)
            for y in (yf + 0.03, yb - 0.07)
        ]
    if top_h:
        meshes.append(box((x0, yf, height - top_h), (x1, yb, height)))
    asm = Assembly()
    asm.add("body", "body", meshes, density=density)
    cells = body.cells[:-1] if strip == "side" else body.cells
    glazed = appliance and style.handle == "bar" and rng.random() < 0.5
    for c, column in enumerate(cells):
        for r, cell in enumerate(column):
            kind = _front_kind(rng, cell.x1 - cell.x0, cell.z1 - cell.z0)
            if not appliance and rng.random() < 0.12 and (c, r) != (0, 0):
                continue  # an open shelf (never the first cell: something moves)
            _fill(asm, f"c{c}r{r}", cell, kind, style, glazed, density)
    if strip == "top":
        _controls(rng, asm, (x0 + 0.03, x1 - 0.03), (height - top_h, height), yf, horizontal=True)
    elif strip == "side":
        cell = body.cells[-1][0]
        t = 0.012
        asm.parts["body"].meshes.append(
            box((cell.fx0, cell.y_front - t, cell.fz0), (cell.fx1, cell.y_front, cell.fz1))
        )
        span = (cell.fx0 + 0.02, cell.fx1 - 0.02)
        _controls(rng, asm, span, (cell.fz0 + 0.03, cell.fz1 - 0.03), cell.y_front - t, False)
    return asm


def _fill(asm, name: str, cell: Cell, kind: str, style: FrontStyle, glazed: bool, density):
    g = style.gap
    fx0, fx1 = cell.fx0 + g / 2, cell.fx1 - g / 2
    fz0, fz1 = cell.fz0 + g / 2, cell.fz1 - g / 2
    y_back = cell.y_front - g
    if kind == "drawer":
        drawer(asm, "body", name, cell, (fx0, fx1, fz0, fz1), y_back, style, cell.y_front)
        asm.parts[name].density = density
        return
    if kind == "pair":
        xm = (fx0 + fx1) / 2
        leaves = [
            (f"{name}_l", (fx0, xm - g / 2), "left"),
            (f"{name}_r", (xm + g / 2, fx1), "right"),
        ]
    else:
        leaves = [(name, (fx0, fx1), kind)]
    for leaf, (a, b), hinge in leaves:
        hinged_front(asm, "body", leaf, (a, b, fz0, fz1), y_back, hinge, style)
        asm.parts[leaf].density = density
        if glazed and (b - a) > 0.2 and (fz1 - fz0) > 0.2:
            m = min(0.07, 0.2 * (b - a), 0.2 * (fz1 - fz0))
            yf = y_back - style.thickness
            pane = box((a + m, yf - 0.002, fz0 + m), (b - m, yf, fz1 - m))
            asm.parts[leaf].meshes.append(pane)


def _controls(rng, asm, xs, zs, y_face: float, horizontal: bool) -> None:
    """Knobs, dials or buttons on a panel facing -Y spanning ``xs`` x ``zs``."""
    (xa, xb), (za, zb) = xs, zs
    kind = str(rng.choice(["knob", "dial", "button", "mixed"]))
    n = int(rng.integers(1, 6 if horizontal else 4))
    size = min(zb - za, xb - xa)
    if horizontal:
        spots = [(xa + (xb - xa) * (k + 0.5) / n, (za + zb) / 2) for k in range(n)]
    else:
        spots = [((xa + xb) / 2, zb - (zb - za) * (k + 0.5) / n) for k in range(n)]
    pitch = ((xb - xa) if horizontal else (zb - za)) / n
    for k, (x, z) in enumerate(spots):
        this = kind if kind != "mixed" else str(rng.choice(["knob", "button"]))
        if this == "button":
            bw = min(0.7 * pitch, 0.6 * size, 0.04)
            panel_button(asm, "body", f"button_{k}", (x, z), y_face, (bw, min(bw, 0.02)))
        else:
            r = float(min(0.4 * pitch, 0.4 * size, rng.uniform(0.012, 0.025)))
            control_knob(asm, "body", f"{this}_{k}", (x, y_face, z), r, this)


# --- shallow frames of sashes ------------------------------------------------------


def _frame(rng) -> Assembly:
    """A shallow frame split into 1-3 openings, each a hinged or sliding sash or fixed."""
    width, height = rng.uniform(0.4, 1.6), rng.uniform(0.4, 2.0)
    f, fd = rng.uniform(0.03, 0.07), rng.uniform(0.06, 0.18)
    rail, g = rng.uniform(0.03, 0.06), rng.uniform(0.003, 0.006)
    w2, h2 = width / 2, height / 2
    asm = Assembly()
    meshes = [
        box((-w2 - f, -fd / 2, -h2 - f), (w2 + f, fd / 2, -h2)),
        box((-w2 - f, -fd / 2, h2), (w2 + f, fd / 2, h2 + f)),
        box((-w2 - f, -fd / 2, -h2), (-w2, fd / 2, h2)),
        box((w2, -fd / 2, -h2), (w2 + f, fd / 2, h2)),
    ]
    along_x = (width >= height) == (rng.random() < 0.8)  # mostly split the long way
    n = int(rng.integers(1, min(3, max(1, int((width if along_x else height) / 0.35))) + 1))
    m = f * 0.6  # mullion width
    span = (2 * w2 if along_x else 2 * h2) - m * (n - 1)
    openings, lo = [], -w2 if along_x else -h2
    for k in range(n):
        hi = lo + span / n
        openings.append((lo, -h2, hi, h2) if along_x else (-w2, lo, w2, hi))
        if k < n - 1:
            meshes.append(
                box((hi, -fd / 2, -h2), (hi + m, fd / 2, h2))
                if along_x
                else box((-w2, -fd / 2, hi), (w2, fd / 2, hi + m))
            )
        lo = hi + m
    asm.add("frame", "frame", meshes, density=WOOD)
    moved = False
    for k, (ox0, oz0, ox1, oz1) in enumerate(openings):
        a, b, c, d = ox0 + g, ox1 - g, oz0 + g, oz1 - g
        kind = str(rng.choice(["left", "right", "bottom", "top", "slide", "fixed"]))
        if kind == "fixed" and not moved and k == n - 1:
            kind = "left"
        if kind == "fixed":
            asm.parts["frame"].meshes += sash_meshes(
                a, b, c, d, -0.005, 0.005, min(rail, (b - a) / 4)
            )
            continue
        moved = True
        r = min(rail, (b - a) / 4, (d - c) / 4)
        if kind == "slide":
            _sliding_sash(rng, asm, f"sash_{k}", (a, b, c, d), fd, r)
            continue
        y_back = fd / 2 - 0.01
        st = min(fd - 0.02, 0.06)
        leaf = front_leaf(a, b, c, d, y_back, st, kind)
        sash = sash_meshes(a, b, c, d, y_back - st, y_back, r)
        grip_at = leaf.free_edge + leaf.inward * r / 2
        along = Z if kind in ("left", "right") else X
        length = min(0.15, 0.5 * ((d - c) if kind in ("left", "right") else (b - a)))
        sash += bar_handle((grip_at[0], y_back - st, grip_at[2]), -Y, along, length, 0.03, 0.007)
        top = (70, 95) if kind in ("left", "right") else (35, 75)
        asm.add(f"sash_{k}", "sash", sash, parent="frame", joint=JointType.REVOLUTE,
                pivot=leaf.pivot, axis=leaf.axis,
                limits=(0.0, float(np.radians(rng.uniform(*top)))), density=WOOD)  # fmt: skip
    return asm


def _sliding_sash(rng, asm, name, rect, fd, rail) -> None:
    """A sash in the front track sliding over a fixed one in the back track."""
    a, b, c, d = rect
    st = fd / 2 - 0.01
    horizontal = rng.random() < 0.5
    if horizontal:  # halves side by side; the front one slides towards the back one
        mid = (a + b) / 2
        left_moves = rng.random() < 0.5
        back = (mid - rail / 2, b, c, d) if left_moves else (a, mid + rail / 2, c, d)
        front = (a, mid + rail / 2, c, d) if left_moves else (mid - rail / 2, b, c, d)
        axis, travel = (X if left_moves else -X), (b - a) / 2 - rail
    else:  # the lower half slides up in front of the upper half
        mid = (c + d) / 2
        back, front = (a, b, mid - rail / 2, d), (a, b, c, mid + rail / 2)
        axis, travel = Z, (d - c) / 2 - rail
    asm.parts["frame"].meshes += sash_meshes(*back, 0.005, 0.005 + st, rail)
    meshes = sash_meshes(*front, -0.005 - st, -0.005, rail)
    fa, fb, fc, fd_ = front
    if horizontal:  # an upright grip on the meeting rail
        gx = fb - rail / 2 if left_moves else fa + rail / 2
        grip, along = (gx, -0.005 - st, (fc + fd_) / 2), Z
    else:  # a level grip on the bottom rail
        grip, along = ((fa + fb) / 2, -0.005 - st, fc + rail / 2), X
    meshes += bar_handle(grip, -Y, along, 0.1, 0.025, 0.006)
    asm.add(name, "sash", meshes, parent="frame", joint=JointType.PRISMATIC, axis=axis,
            limits=(0.0, float(travel * rng.uniform(0.8, 0.95))), density=GLASS)  # fmt: skip


# --- vessels with a lid --------------------------------------------------------------


def _container(rng) -> Assembly:
    """An open round or square vessel and a lid: hinged at any edge, lifting, screwing, sliding."""
    square = rng.random() < 0.5
    r = rng.uniform(0.03, 0.25)  # half the width at the rim
    h = r * rng.uniform(0.6, 3.0)
    t = max(0.002, r * rng.uniform(0.03, 0.07))
    asm = Assembly()
    if square:
        d = r * rng.uniform(0.6, 1.0)  # half the depth
        body = open_box(-r, r, -d, d, 0.0, h, t)
    else:
        d, rb = r, r * rng.uniform(0.7, 1.0)
        body = [lathe([(0, 0), (rb, 0), (r, h), (r - t, h), (rb - t, t), (0, t)], (0, 0, 0), Z, 28)]
    if rng.random() < 0.4:  # two fixed side grips
        w = min(0.04, r * 0.4)
        body += [box((s * r - (s < 0) * w, -w / 2, h * 0.7), (s * r + (s > 0) * w, w / 2, h * 0.78))
                 for s in (-1.0, 1.0)]  # fmt: skip
    asm.add("body", "body", body, density=PLASTIC)
    kind = str(rng.choice(["hinged", "hinged", "lift", "slide" if square else "screw"]))
    lt = max(0.003, r * rng.uniform(0.04, 0.1))
    g = max(0.001, r * 0.01)
    over = 0.0 if kind in ("screw", "slide") else r * rng.uniform(0.0, 0.06)
    z = h + g
    if kind == "screw":  # a cap over the rim: slide to a helper, turn about it (PartNet style)
        skirt = min(h * 0.3, rng.uniform(0.3, 0.8) * r)
        rc = r + g + t
        profile = [(0, z + lt), (rc, z + lt), (rc, h - skirt), (r + g, h - skirt), (r + g, z),
                   (0, z)]  # fmt: skip
        lift = float(skirt + rng.uniform(0.2, 0.6) * r)
        asm.add("lid_lift", "helper", [], parent="body", joint=JointType.PRISMATIC,
                pivot=(0, 0, z), axis=Z, limits=(0.0, lift))  # fmt: skip
        asm.add("lid", "lid", [lathe(profile, (0, 0, 0), Z, 28)], parent="lid_lift",
                joint=JointType.CONTINUOUS, pivot=(0, 0, z), axis=Z, density=PLASTIC)  # fmt: skip
        return asm
    if square:
        lid = [box((-r - over, -d - over, z), (r + over, d + over, z + lt))]
    else:
        lid = [cylinder((0, 0, z), (0, 0, z + lt), r + over, 28)]
    if kind == "lift":
        k = min(0.02, r * 0.25)
        lid.append(cylinder((0, 0, z + lt), (0, 0, z + lt + k), k * 0.8, 12))  # a knob
        rise = float(rng.uniform(0.3, 1.0) * h)
        asm.add("lid", "lid", lid, parent="body", joint=JointType.PRISMATIC, pivot=(0, 0, z),
                axis=Z, limits=(0.0, rise), density=PLASTIC)  # fmt: skip
        return asm
    if kind == "slide":  # along its width either way, or out towards the front, over the rim
        if rng.random() < 0.5:
            axis, length = X * float(rng.choice([-1.0, 1.0])), 2 * r
        else:
            axis, length = -Y, 2 * d
        asm.add("lid", "lid", lid, parent="body", joint=JointType.PRISMATIC, pivot=(0, 0, z),
                axis=axis, limits=(0.0, float(rng.uniform(0.5, 0.85) * length)),
                density=PLASTIC)  # fmt: skip
        return asm
    # hinged at the back, front, left or right edge; a tab on the opposite edge
    side = [Y, -Y, X, -X][int(rng.integers(4))]
    reach = (r if abs(side[0]) > 0.5 else d) + over
    pivot = side * reach + Z * z
    free = -side * reach
    tab = min(0.02, r * 0.3)
    along = np.cross(Z, side)
    lo = free + Z * (z + lt * 0.4) - along * tab / 2
    hi = free - side * tab * 0.6 + Z * (z + lt) + along * tab / 2
    lid.append(box(np.minimum(lo, hi), np.maximum(lo, hi)))
    asm.add("lid", "lid", lid, parent="body", joint=JointType.REVOLUTE, pivot=pivot,
            axis=hinge_axis(-side, Z), limits=(0.0, float(np.radians(rng.uniform(90, 140)))),
            density=PLASTIC)  # fmt: skip
    return asm
