"""Appliances: Refrigerator, Dishwasher, Oven, WashingMachine, Microwave, Safe."""

from __future__ import annotations

import numpy as np

from assetio import JointType

from .cabinetry import FrontStyle, carcass, drawer, fill_cell, front_gap, inner_drawer
from .controls import (
    button_strip,
    control_knob,
    display,
    face_button,
    keypad,
    knob_groups,
    panel_button,
)
from .parts import (
    GLASS,
    PLASTIC,
    SHEET,
    STEEL,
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
    ring,
    rounded_box,
    spread,
)

__all__ = [
    "DISHWASHER_VARIANTS",
    "FRIDGE_VARIANTS",
    "MICROWAVE_VARIANTS",
    "OVEN_VARIANTS",
    "SAFE_VARIANTS",
    "WASHER_VARIANTS",
    "control_knob",
    "dishwasher",
    "microwave",
    "oven",
    "panel_button",
    "refrigerator",
    "safe",
    "washing_machine",
]

FRIDGE_VARIANTS = ("top_freezer", "bottom_freezer", "side_by_side", "single_door", "french_door")
DISHWASHER_VARIANTS = ("two_rack", "three_rack", "compact", "double_drawer")
OVEN_VARIANTS = ("single", "with_drawer", "double", "range", "front_panel", "backguard")
WASHER_VARIANTS = (
    "front_loader",
    "front_loader_drawer",
    "top_loader",
    "top_loader_window",
    "front_loader_panel",
    "top_loader_panel",
)
MICROWAVE_VARIANTS = (
    "button_panel",
    "dial_panel",
    "flatbed",
    "drawer",
    "keypad_strip",
    "dial_keypad",
)
SAFE_VARIANTS = ("dial", "keypad", "dial_drawer", "wheel", "keypad_knob", "keypad_wheel")


def _style(
    rng, size, thickness, handle_len, bevel=0.006, door=(80, 120), handle="bar"
) -> FrontStyle:
    """Fronts for an appliance whose longest side is ``size`` m (reveals: cabinetry.front_gap)."""
    return FrontStyle(
        gap=front_gap(rng, size),
        thickness=float(thickness),
        bevel=bevel,
        handle=handle,
        handle_len=float(handle_len),
        door_max=float(np.radians(rng.uniform(*door))),
        drawer_frac=float(rng.uniform(0.5, 0.8)),
    )


def _feet(width, depth, h=0.015) -> list:
    return [cylinder((x, y, 0), (x, y, h), 0.02, 10)
            for x in (-width / 2 + 0.05, width / 2 - 0.05)
            for y in (-depth / 2 + 0.05, depth / 2 - 0.05)]  # fmt: skip


# --- Refrigerator ----------------------------------------------------------------


def refrigerator(rng: np.random.Generator, variant: str) -> Assembly:
    """Fridges: 1-2 doors, top or bottom freezer, side-by-side, French doors."""
    wide = variant in ("side_by_side", "french_door")
    width = spread(rng, 0.8, 0.95) if wide else spread(rng, 0.55, 0.75)
    depth, height = spread(rng, 0.6, 0.75), spread(rng, 1.5, 1.9)
    style = _style(
        rng,
        max(width, depth, height),
        rng.uniform(0.045, 0.07),
        rng.uniform(0.25, 0.6),
        handle="bar",
    )
    zb = 0.015
    hinge = str(rng.choice(["door_left", "door_right"]))
    cols, rows, kinds = [1.0], [[1.0]], [[hinge]]
    f = rng.uniform(0.25, 0.34)
    if variant == "top_freezer":
        rows, kinds = [[1 - f, f]], [[hinge, hinge]]
    elif variant == "bottom_freezer":
        rows, kinds = [[f, 1 - f]], [["drawer", hinge]]
    elif variant == "side_by_side":
        s = rng.uniform(0.4, 0.48)
        cols, rows, kinds = [s, 1 - s], [[1.0], [1.0]], [["door_left"], ["door_right"]]
    elif variant == "french_door":
        rows, kinds = [[f, 1 - f]], [["drawer", "door_pair"]]
    body = carcass(-width / 2, width / 2, -depth / 2, depth / 2, zb, height, 0.04, cols, rows,
                   back=0.04)  # fmt: skip
    asm = Assembly()
    asm.add("body", "body", [*body.meshes, *_feet(width, depth, zb)], density=SHEET)
    fixed = []
    for c, column in enumerate(body.cells):
        for r, cell in enumerate(column):
            fixed += fill_cell(asm, "body", f"c{c}r{r}", cell, kinds[c][r], style, rng)
    asm.parts["body"].meshes += fixed
    return asm


# --- Dishwasher ------------------------------------------------------------------


def _rack(x0, x1, y0, y1, z0, z1, rod=0.006, n=5) -> list:
    """A wire basket: bottom frame, cross rods, corner posts and a top rim."""
    r = rod
    out = [
        box((x0, y0, z0), (x1, y0 + r, z0 + r)),
        box((x0, y1 - r, z0), (x1, y1, z0 + r)),
        box((x0, y0 + r, z0), (x0 + r, y1 - r, z0 + r)),
        box((x1 - r, y0 + r, z0), (x1, y1 - r, z0 + r)),
    ]
    for k in range(1, n):
        x = x0 + (x1 - x0) * k / n
        out.append(box((x - r / 2, y0 + r, z0), (x + r / 2, y1 - r, z0 + r * 0.8)))
    for x in (x0, x1 - r):
        for y in (y0, y1 - r):
            out.append(box((x, y, z0 + r), (x + r, y + r, z1 - r)))
    out += [
        box((x0, y0, z1 - r), (x1, y0 + r, z1)),
        box((x0, y1 - r, z1 - r), (x1, y1, z1)),
        box((x0, y0 + r, z1 - r), (x0 + r, y1 - r, z1)),
        box((x1 - r, y0 + r, z1 - r), (x1, y1 - r, z1)),
    ]
    return out


def dishwasher(rng: np.random.Generator, variant: str) -> Assembly:
    """Dishwashers: a bottom-hinged door over sliding racks, or two drawers."""
    if variant == "compact":
        width, depth, height = (
            spread(rng, 0.42, 0.55),
            spread(rng, 0.45, 0.5),
            spread(rng, 0.43, 0.5),
        )
        kick = 0.02
    else:
        width, depth, height = (
            spread(rng, 0.45, 0.6),
            spread(rng, 0.55, 0.62),
            spread(rng, 0.8, 0.87),
        )
        kick = rng.uniform(0.07, 0.11)
    t = 0.02
    rows = [[0.5, 0.5]] if variant == "double_drawer" else [[1.0]]
    body = carcass(-width / 2, width / 2, -depth / 2, depth / 2, kick, height, t, [1.0], rows, t)
    plinth = box((-width / 2 + t, -depth / 2 + 0.04, 0), (width / 2 - t, depth / 2, kick))
    asm = Assembly()
    asm.add("body", "body", [*body.meshes, plinth], density=SHEET)
    handle = str(rng.choice(["bar", "recess"]))
    style = _style(
        rng,
        max(width, depth, height),
        rng.uniform(0.04, 0.06),
        rng.uniform(0.25, 0.4),
        door=(80, 90),
        handle=handle,
    )
    cell = body.cells[0][0]
    if variant == "double_drawer":
        for r, c in enumerate(body.cells[0]):
            fill_cell(asm, "body", f"drawer_{r}", c, "drawer", style, rng)
        return asm
    g = style.gap
    leaf = front_leaf(cell.fx0 + g, cell.fx1 - g, cell.fz0 + g, cell.fz1 - g,
                      cell.y_front - g, style.thickness, "bottom", 0.004)  # fmt: skip
    yf = cell.y_front - g - style.thickness
    strip_z = cell.fz1 - g - 0.05
    meshes = list(leaf.meshes)
    if handle == "bar":
        meshes += bar_handle((0, yf, strip_z - 0.04), -Y, X, style.handle_len, 0.025, 0.007)
    else:  # a grip lip under the top edge
        meshes.append(box((-0.12, yf - 0.02, strip_z - 0.01), (0.12, yf, strip_z)))
    asm.add("door", "door", meshes, parent="body", joint=JointType.REVOLUTE, pivot=leaf.pivot,
            axis=leaf.axis, limits=(0.0, style.door_max), density=SHEET)  # fmt: skip
    for k in range(int(rng.integers(2, 5))):  # buttons on the top strip, depth 2
        x = -width / 2 + 0.06 + k * 0.035
        panel_button(asm, "door", f"door_button_{k}", (x, strip_z + 0.02), yf, (0.02, 0.012), 0.002)
    n_racks = {"two_rack": 2, "three_rack": 3, "compact": 1}[variant]
    h = cell.z1 - cell.z0
    tops = {1: [0.8], 2: [0.42, 0.85], 3: [0.4, 0.78, 0.95]}[n_racks]
    c = 0.012
    x0, x1 = cell.x0 + c, cell.x1 - c
    y0, y1 = cell.y_front + 0.02, cell.y_back - 0.03
    runner = []
    z_lo = cell.z0 + 0.02
    for k, top in enumerate(tops):
        z_hi = cell.z0 + h * top - 0.01
        tray = k == 2
        z0 = z_hi - 0.05 if tray else z_lo
        rack = _rack(x0, x1, y0, y1, z0, z_hi, n=9 if tray else 6)
        name = "cutlery_tray" if tray else f"rack_{k}"
        asm.add(name, "rack", rack, parent="body", joint=JointType.PRISMATIC, axis=-Y,
                limits=(0.0, rng.uniform(0.6, 0.8) * (y1 - y0)), density=STEEL)  # fmt: skip
        # runners on both side walls, just under the rack's rim
        for xa, xb in ((cell.x0, x0 - 0.002), (x1 + 0.002, cell.x1)):
            runner.append(box((xa, y0, z0 - 0.012), (xb, y1, z0 - 0.004)))
        z_lo = z_hi + 0.02
    asm.parts["body"].meshes += runner
    return asm


# --- Oven ------------------------------------------------------------------------


def _glass_door(asm, parent, name, cell, style, hinge="bottom", handle_at="top") -> str:
    g = style.gap
    x0, x1, z0, z1 = cell.fx0 + g, cell.fx1 - g, cell.fz0 + g, cell.fz1 - g
    leaf = front_leaf(x0, x1, z0, z1, cell.y_front - g, style.thickness, hinge, 0.004)
    yf = cell.y_front - g - style.thickness
    m = 0.06
    glass = box((x0 + m, yf - 0.002, z0 + m), (x1 - m, yf, z1 - m * 1.6))
    meshes = [*leaf.meshes, glass]
    if handle_at == "top":
        meshes += bar_handle(((x0 + x1) / 2, yf, z1 - 0.035), -Y, X, 0.75 * (x1 - x0), 0.04, 0.009)
    elif handle_at == "side":
        hx = leaf.free_edge[0] + leaf.inward[0] * 0.035
        meshes += bar_handle((hx, yf, (z0 + z1) / 2), -Y, Z, 0.6 * (z1 - z0), 0.035, 0.008)
    asm.add(name, "door", meshes, parent=parent, joint=JointType.REVOLUTE, pivot=leaf.pivot,
            axis=leaf.axis, limits=(0.0, style.door_max), density=SHEET)  # fmt: skip
    return name


_OVEN_HEIGHT = {
    "single": (0.55, 0.62),
    "with_drawer": (0.75, 0.9),
    "double": (0.85, 1.0),
    "range": (0.85, 0.92),
    "front_panel": (0.85, 0.95),
    "backguard": (0.85, 0.92),
}
_OVEN_ROWS = {
    "single": [1.0],
    "with_drawer": [0.22, 0.78],
    "double": [0.5, 0.5],
    "range": [0.2, 0.8],
    "front_panel": [0.2, 0.8],
    "backguard": [0.2, 0.8],
}
_RANGES = ("range", "front_panel", "backguard")
"""Oven variants that are freestanding cookers: burners on top, a drawer under the oven."""


def oven(rng: np.random.Generator, variant: str) -> Assembly:
    """Ovens: bottom-hinged glass doors, continuous knobs, optional drawer or cooktop.

    ``front_panel`` groups the knobs left and right of a display and a button
    row, as most cookers do; ``backguard`` puts a row of knobs on a panel
    rising behind the cooktop.
    """
    width, depth = spread(rng, 0.5, 0.76), spread(rng, 0.55, 0.65)
    height = spread(rng, *_OVEN_HEIGHT[variant])
    strip = rng.uniform(0.08, 0.12)
    if variant == "backguard":
        strip = 0.03  # a cooktop slab; the controls stand behind it
    zb = 0.02 if variant in ("with_drawer", *_RANGES) else 0.0
    h = height - strip
    body = carcass(-width / 2, width / 2, -depth / 2, depth / 2, zb, h, 0.03, [1.0],
                   [_OVEN_ROWS[variant]], 0.03)  # fmt: skip
    panel = box((-width / 2, -depth / 2, h), (width / 2, depth / 2, height))
    asm = Assembly()
    meshes = [*body.meshes, panel]
    if zb:
        meshes += _feet(width, depth, zb)
    if variant in _RANGES:  # burners on the cooktop
        for x in (-width / 4, width / 4):
            for y in (-depth / 5, depth / 5):
                meshes.append(
                    cylinder((x, y, height), (x, y, height + 0.012), rng.uniform(0.04, 0.07))
                )
    asm.add("body", "body", meshes, density=SHEET)
    style = _style(rng, max(width, depth, height), rng.uniform(0.035, 0.05), 0.4, door=(80, 90))
    cells = body.cells[0]
    doors = cells[1:] if len(cells) == 2 and variant != "double" else cells
    for k, cell in enumerate(doors):
        _glass_door(asm, "body", f"door_{k}", cell, style)
    if doors is not cells:
        fill_cell(asm, "body", "drawer", cells[0], "drawer", style, rng)
    r = rng.uniform(0.014, 0.022)
    if variant == "front_panel":
        _cooker_panel(rng, asm, width, -depth / 2, h + strip / 2, strip, r)
    elif variant == "backguard":
        _backguard(rng, asm, width, depth, height, r)
    else:
        n = int(rng.integers(2, 6))
        for k in range(n):
            x = -width / 2 + width * (k + 0.5) / n
            control_knob(asm, "body", f"knob_{k}", (x, -depth / 2, h + strip / 2), r)
    return asm


def _knob_counts(rng, span: float, r: float, groups: int) -> list[int]:
    """Knobs per group that fit ``span`` m of panel at a pitch of at least 2.6 ``r``."""
    most = int(np.clip(span / groups // (2.6 * r), 1, 3 if groups == 2 else 6))
    k = int(rng.integers(max(1, most - 1), most + 1))
    return [k] * groups


def _cooker_panel(rng, asm, width, y_face, zc, strip, r) -> None:
    """Knobs left and right of a display with a row of buttons under it."""
    middle = min(rng.uniform(0.12, 0.22), 0.45 * width)
    x0, x1 = -width / 2 + 0.03, width / 2 - 0.03
    span = x1 - x0 - middle
    counts = _knob_counts(rng, span, r, 2)
    knob_groups(asm, "body", "knob", x0, x1, zc, y_face, counts, r, middle=middle)
    m0, m1 = -middle / 2 + 0.01, middle / 2 - 0.01
    top = zc + strip / 2 - 0.012
    asm.parts["body"].meshes += display(m0, m1, zc + 0.004, min(top, zc + 0.03), y_face)
    n = int(rng.integers(2, 5))
    button_strip(asm, "body", "button", m0, m1, zc - 0.018, y_face, n,
                 (min(0.018, 0.7 * (m1 - m0) / n), 0.01))  # fmt: skip


def _backguard(rng, asm, width, depth, height, r) -> None:
    """A panel rising at the back of the cooktop with a row of knobs on its front."""
    bg_d, bg_h = rng.uniform(0.05, 0.08), rng.uniform(0.1, 0.18)
    y_face = depth / 2 - bg_d
    asm.parts["body"].meshes.append(
        box((-width / 2, y_face, height), (width / 2, depth / 2, height + bg_h))
    )
    zc = height + bg_h / 2
    x0, x1 = -width / 2 + 0.03, width / 2 - 0.03
    if rng.random() < 0.5:  # a clock between two groups
        middle = min(rng.uniform(0.1, 0.16), 0.4 * width)
        counts = _knob_counts(rng, x1 - x0 - middle, r, 2)
        knob_groups(asm, "body", "knob", x0, x1, zc, y_face, counts, r, middle=middle)
        asm.parts["body"].meshes += display(-middle / 2 + 0.01, middle / 2 - 0.01, zc - 0.015,
                                            zc + 0.015, y_face)  # fmt: skip
    else:
        counts = _knob_counts(rng, x1 - x0, r, 1)
        knob_groups(asm, "body", "knob", x0, x1, zc, y_face, counts, r)


# --- WashingMachine ------------------------------------------------------------------


def washing_machine(rng: np.random.Generator, variant: str) -> Assembly:
    """Washers: front loaders with a round door, top loaders with a lid; knobs.

    The ``_panel`` variants have a real control panel: a program dial beside a
    display over a strip of buttons (and a small knob or two).
    """
    width, depth, height = spread(rng, 0.55, 0.62), spread(rng, 0.5, 0.65), spread(rng, 0.82, 0.9)
    if variant.startswith("top"):
        return _top_loader(rng, variant, width, depth, height)
    strip = rng.uniform(0.1, 0.15) / height
    left = rng.uniform(0.3, 0.4)
    cols, rows = [left, 1 - left], [[1 - strip, strip]] * 2
    body = carcass(
        -width / 2, width / 2, -depth / 2, depth / 2, 0.02, height, 0.02, cols, rows, 0.02
    )
    asm = Assembly()
    asm.add("body", "body", [*body.meshes, *_feet(width, depth, 0.02)], density=SHEET)
    meshes = asm.parts["body"].meshes
    style = _style(rng, max(width, depth, height), 0.02, 0.1)
    flat = FrontStyle(0.0, 0.02, 0.0, "bar", 0.1, 0.0, 0.5)
    for c in range(2):
        meshes += fill_cell(asm, "body", f"panel_{c}", body.cells[c][0], "panel", flat, rng)
    yf = -depth / 2 - 0.02  # front face of the panels
    if variant == "front_loader_drawer":
        drawer_cell = body.cells[0][1]
        rect = (drawer_cell.fx0 + 0.004, drawer_cell.fx1 - 0.004,
                drawer_cell.fz0 + 0.004, drawer_cell.fz1 - 0.004)  # fmt: skip
        drawer(asm, "body", "detergent_drawer", drawer_cell, rect, -depth / 2 - 0.004,
               FrontStyle(0.004, 0.016, 0.0, "recess", 0.08, 0.0, 0.7), -depth / 2)  # fmt: skip
    else:
        meshes += fill_cell(asm, "body", "strip_l", body.cells[0][1], "panel", flat, rng)
    meshes += fill_cell(asm, "body", "strip_r", body.cells[1][1], "panel", flat, rng)
    # porthole: a gasket ring on the panel, the door ring and glass in front of it
    z_top = body.cells[0][0].fz1
    R = min(width * 0.36, (z_top - 0.02) * 0.4)
    zc = 0.02 + (z_top - 0.02) * rng.uniform(0.48, 0.55)
    gasket = ring((0, yf, zc), (0, yf - 0.008, zc), R * 0.8, R * 0.95, 28)
    meshes.append(gasket)
    g = style.gap
    yb = yf - 0.008 - g
    tr = rng.uniform(0.03, 0.05)
    door_ring = ring((0, yb, zc), (0, yb - tr, zc), R * 0.72, R, 32)
    glass = cylinder((0, yb + 0.01, zc), (0, yb - tr + 0.004, zc), R * 0.72, 32)
    side = rng.choice([-1.0, 1.0])  # hinge on the left (-1) or right
    grip = box(
        (-side * R - 0.012, yb - tr - 0.015, zc - 0.04), (-side * R + 0.012, yb - tr, zc + 0.04)
    )
    u = X if side < 0 else -X  # from the hinge into the door
    asm.add("door", "door", [door_ring, glass, grip], parent="body", joint=JointType.REVOLUTE,
            pivot=(side * R, yb - tr, zc), axis=hinge_axis(u, -Y),
            limits=(0.0, float(np.radians(rng.uniform(90, 120)))), density=GLASS)  # fmt: skip
    zs = height - strip * height / 2
    if variant == "front_loader_panel":
        cell = body.cells[1][1]
        _washer_panel(rng, asm, cell.fx0 + 0.01, cell.fx1 - 0.01, zs, strip * height, yf)
        return asm
    control_knob(asm, "body", "program_knob", (width / 2 - 0.12, yf, zs), rng.uniform(0.025, 0.035))
    for k in range(int(rng.integers(1, 5))):
        panel_button(
            asm, "body", f"button_{k}", (width / 2 - 0.2 - 0.03 * k, zs), yf, (0.018, 0.012)
        )
    return asm


def _washer_panel(rng, asm, x0, x1, zc, strip_h, y_face) -> None:
    """Program dial at one end, a display beside it over a strip of 3-6 buttons."""
    r = min(rng.uniform(0.025, 0.035), strip_h / 2 - 0.012)
    left = rng.random() < 0.5
    xd = x0 + r + 0.01 if left else x1 - r - 0.01
    control_knob(asm, "body", "program_knob", (xd, y_face, zc), r)
    a, b = (xd + r + 0.02, x1) if left else (x0, xd - r - 0.02)
    if rng.random() < 0.5 and b - a > 0.16:  # a small temperature or spin knob at the far end
        rs = min(0.015, strip_h / 4)
        xs = b - rs - 0.005 if left else a + rs + 0.005
        control_knob(asm, "body", "option_knob", (xs, y_face, zc), rs)
        a, b = (a, xs - rs - 0.015) if left else (xs + rs + 0.015, b)
    asm.parts["body"].meshes += display(a, b, zc + 0.004, zc + min(0.03, strip_h / 2 - 0.008),
                                        y_face)  # fmt: skip
    n = int(rng.integers(3, 7))
    size = (min(0.018, 0.7 * (b - a) / n), min(0.01, strip_h / 5))
    button_strip(asm, "body", "button", a, b, zc - 0.018, y_face, n, size)


def _top_loader(rng, variant, width, depth, height) -> Assembly:
    t, deck = 0.02, 0.02
    zd = height - deck  # underside of the deck
    console_d, console_h = rng.uniform(0.08, 0.12), rng.uniform(0.1, 0.16)
    yc = depth / 2 - console_d  # console front face
    x0, x1, y0, y1 = -width / 2, width / 2, -depth / 2, depth / 2
    hole = (x0 + 0.06, x1 - 0.06, y0 + 0.05, yc - 0.05)
    meshes = [
        box((x0, y0, 0.02), (x1, y1, 0.02 + t)),  # bottom
        box((x0, y0, 0.02 + t), (x0 + t, y1, zd)),
        box((x1 - t, y0, 0.02 + t), (x1, y1, zd)),
        box((x0 + t, y0, 0.02 + t), (x1 - t, y0 + t, zd)),
        box((x0 + t, y1 - t, 0.02 + t), (x1 - t, y1, zd)),
        # deck around the opening
        box((x0, y0, zd), (x1, hole[2], height)),
        box((x0, hole[3], zd), (x1, y1, height)),
        box((x0, hole[2], zd), (hole[0], hole[3], height)),
        box((hole[1], hole[2], zd), (x1, hole[3], height)),
        # tub rim under the opening
        ring(
            (0, (hole[2] + hole[3]) / 2, zd - 0.15),
            (0, (hole[2] + hole[3]) / 2, zd - 0.002),
            min(hole[1] - hole[0], hole[3] - hole[2]) / 2 - 0.01,
            min(hole[1] - hole[0], hole[3] - hole[2]) / 2,
            28,
        ),
        rounded_box((x0, yc, height), (x1, y1, height + console_h), 0.01),  # console
        *_feet(width, depth, 0.02),
    ]
    asm = Assembly()
    asm.add("body", "body", meshes, density=SHEET)
    g, lt = rng.uniform(0.003, 0.006), rng.uniform(0.015, 0.03)
    lx0, lx1, ly0, ly1 = x0 + 0.01, x1 - 0.01, y0 + 0.01, yc - g
    lid = [rounded_box((lx0, ly0, height + g), (lx1, ly1, height + g + lt), 0.005)]
    if variant == "top_loader_window":
        lid = [
            box((lx0, ly0, height + g), (lx1, ly0 + 0.06, height + g + lt)),
            box((lx0, ly1 - 0.06, height + g), (lx1, ly1, height + g + lt)),
            box((lx0, ly0 + 0.06, height + g), (lx0 + 0.06, ly1 - 0.06, height + g + lt)),
            box((lx1 - 0.06, ly0 + 0.06, height + g), (lx1, ly1 - 0.06, height + g + lt)),
            box((lx0 + 0.06, ly0 + 0.06, height + g + lt * 0.3),
                (lx1 - 0.06, ly1 - 0.06, height + g + lt * 0.7)),
        ]  # fmt: skip
    lid.append(box((-0.06, ly0 - 0.012, height + g + lt * 0.3), (0.06, ly0, height + g + lt)))
    asm.add("lid", "lid", lid, parent="body", joint=JointType.REVOLUTE,
            pivot=(0, ly1, height + g + lt), axis=hinge_axis(-Y, Z),
            limits=(0.0, float(np.radians(rng.uniform(75, 88)))), density=PLASTIC)  # fmt: skip
    # dials on the console's top, clear of the lid at any angle
    yk = (yc + y1) / 2
    if variant == "top_loader_panel":  # a dial, a display and a strip of buttons
        zt = height + console_h
        r = min(rng.uniform(0.02, 0.03), console_d / 2 - 0.012)
        control_knob(asm, "body", "program_knob", (x0 + 0.1, yk, zt), r, normal=Z)
        a, b = x0 + 0.1 + r + 0.03, x1 - 0.06
        asm.parts["body"].meshes.append(box((a, yk, zt), (b, y1 - 0.012, zt + 0.003)))
        n = int(rng.integers(3, 7))
        bw = min(0.018, 0.7 * (b - a) / n)
        for k in range(n):
            at = (a + (b - a) * (k + 0.5) / n, yc + 0.02, zt)
            face_button(asm, "body", f"button_{k}", at, Z, (bw, 0.012))
        return asm
    for k, x in enumerate(np.linspace(x0 + 0.1, x1 - 0.1, int(rng.integers(1, 4)))):
        r = min(rng.uniform(0.02, 0.03), console_d / 2 - 0.012)
        control_knob(asm, "body", f"knob_{k}", (x, yk, height + console_h), r, normal=Z)
    return asm


# --- Microwave -----------------------------------------------------------------------


def microwave(rng: np.random.Generator, variant: str) -> Assembly:
    """Microwaves: side-hinged door (or a drawer), turntable, buttons or dials.

    ``keypad_strip`` and ``dial_keypad`` have the panel most microwaves have: a
    display, a number keypad and function keys (under a dial), and a large
    door-release button instead of a handle on the door.
    """
    width, depth, height = spread(rng, 0.45, 0.6), spread(rng, 0.35, 0.45), spread(rng, 0.26, 0.35)
    panel = rng.uniform(0.22, 0.3)
    t = 0.015
    body = carcass(-width / 2, width / 2, -depth / 2, depth / 2, 0.01, height, t,
                   [1 - panel, panel], [[1.0], [1.0]], t)  # fmt: skip
    asm = Assembly()
    flat = FrontStyle(0.0, 0.012, 0.0, "bar", 0.1, 0.0, 0.5)
    meshes = [*body.meshes, *_feet(width, depth, 0.01)]
    meshes += fill_cell(asm, "body", "panel", body.cells[1][0], "panel", flat, rng)
    asm.add("body", "body", meshes, density=SHEET)
    cavity = body.cells[0][0]
    style = _style(rng, max(width, depth, height), rng.uniform(0.02, 0.035), 0.18)
    released = variant in ("keypad_strip", "dial_keypad")
    if variant == "drawer":
        fill_cell(asm, "body", "drawer", cavity, "drawer", style, rng)
    else:
        handle = "none" if released else "side"
        _glass_door(asm, "body", "door", cavity, style, hinge="left", handle_at=handle)
    turntable = variant in ("button_panel", "dial_panel") or (released and rng.random() < 0.7)
    if turntable:
        r = min(cavity.x1 - cavity.x0, cavity.y_back - cavity.y_front) * 0.45
        c = ((cavity.x0 + cavity.x1) / 2, (cavity.y_front + cavity.y_back) / 2)
        asm.parts["body"].meshes.append(cylinder((*c, cavity.z0), (*c, cavity.z0 + 0.01), 0.02, 12))
        plate = lathe([(0, 0), (r, 0), (r, 0.006), (0, 0.006)], (*c, cavity.z0 + 0.01), Z, 32)
        asm.add("turntable", "turntable", plate, parent="body", joint=JointType.CONTINUOUS,
                pivot=(*c, cavity.z0 + 0.01), axis=Z, density=GLASS)  # fmt: skip
    cell = body.cells[1][0]
    yf = cell.y_front - 0.012
    px = (cell.fx0 + cell.fx1) / 2
    if released:
        _microwave_panel(rng, asm, cell, yf, dial=variant == "dial_keypad")
    elif variant == "dial_panel":
        for k, z in enumerate(np.linspace(cell.z1 - 0.06, cell.z0 + 0.06, 2)):
            control_knob(asm, "body", f"dial_{k}", (px, yf, z), rng.uniform(0.018, 0.025), "dial")
    else:
        # a keypad of at most 4 x 2: PartNet microwaves have a door and a few buttons
        rows, cols = int(rng.integers(2, 5)), int(rng.integers(1, 3))
        pw = cell.fx1 - cell.fx0
        bw = pw / cols * 0.7
        for i in range(rows):
            for j in range(cols):
                x = cell.fx0 + pw * (j + 0.5) / cols
                z = cell.z1 - 0.04 - i * 0.03
                panel_button(asm, "body", f"button_{i}_{j}", (x, z), yf, (bw, 0.018))
    return asm


def _microwave_panel(rng, asm, cell, y_face, dial: bool) -> None:
    """Top to bottom: a display (or a dial), a keypad, function keys, the door release."""
    x0, x1, z0, z1 = cell.fx0 + 0.01, cell.fx1 - 0.01, cell.z0 + 0.01, cell.z1 - 0.01
    xc, pw = (x0 + x1) / 2, x1 - x0
    release_h = 0.022
    asm_z = z0 + release_h / 2 + 0.01
    panel_button(asm, "body", "door_release", (xc, asm_z), y_face, (0.7 * pw, release_h), 0.005)
    top = z1
    if dial:
        r = min(rng.uniform(0.018, 0.025), 0.3 * pw)
        control_knob(asm, "body", "dial", (xc, y_face, top - r - 0.005), r, "dial")
        top -= 2 * r + 0.02
    else:
        asm.parts["body"].meshes += display(x0 + 0.005, x1 - 0.005, top - 0.03, top - 0.005, y_face)
        top -= 0.04
    room = top - (asm_z + release_h / 2 + 0.045)  # keep a row of function keys free
    rows, cols = int(np.clip(room // 0.018, 1, 2 if dial else 4)), 3
    pitch = min(0.026, pw / cols, room / (rows + 0.5))
    bottom = keypad(asm, "body", "key", xc, top - pitch / 2, y_face, rows, cols, 0.65 * pitch,
                    pitch)  # fmt: skip
    zf = (bottom - pitch / 2 + asm_z + release_h / 2) / 2
    button_strip(asm, "body", "function", x0, x1, zf, y_face, 2, (0.35 * pw, 0.012))


# --- Safe --------------------------------------------------------------------------


def _lever(asm, parent, name, at, length, pointing) -> None:
    """A lever handle on a front face (normal -Y) turning down about -Y."""
    at, u = np.asarray(at, dtype=float), np.asarray(pointing, dtype=float)
    hub = cylinder(at, at - Y * 0.03, 0.015, 16)
    arm = box(at - Y * 0.022 - Z * 0.01, at - Y * 0.036 + Z * 0.01 + u * length)
    asm.add(name, "handle", [hub, arm], parent=parent, joint=JointType.REVOLUTE, pivot=at,
            axis=hinge_axis(u, -Z), limits=(0.0, float(np.radians(60))), density=STEEL)  # fmt: skip


def safe(rng: np.random.Generator, variant: str) -> Assembly:
    """Safes: a thick door with a continuous dial, a lever or wheel, or a keypad.

    ``keypad_knob`` is the digital safe: a keypad over a round knob handle.
    """
    width, depth, height = spread(rng, 0.35, 0.6), spread(rng, 0.35, 0.55), spread(rng, 0.3, 0.9)
    wall = rng.uniform(0.035, 0.06)
    body = carcass(-width / 2, width / 2, -depth / 2, depth / 2, 0.0, height, wall, [1.0], [[1.0]],
                   wall)  # fmt: skip
    asm = Assembly()
    asm.add("body", "body", body.meshes, density=STEEL)
    cell = body.cells[0][0]
    g, dt = rng.uniform(0.002, 0.004), rng.uniform(0.05, 0.08)
    hinge = str(rng.choice(["left", "right"]))
    leaf = front_leaf(cell.fx0 + g, cell.fx1 - g, cell.fz0 + g, cell.fz1 - g, cell.y_front - g, dt,
                      hinge, 0.006)  # fmt: skip
    asm.add("door", "door", leaf.meshes, parent="body", joint=JointType.REVOLUTE, pivot=leaf.pivot,
            axis=leaf.axis, limits=(0.0, float(np.radians(rng.uniform(80, 120)))),
            density=STEEL)  # fmt: skip
    yf = leaf.pivot[1]
    zc = (cell.fz0 + cell.fz1) / 2
    xc = (cell.fx0 + cell.fx1) / 2
    to_free_edge = -leaf.inward
    hd = cell.fz1 - cell.fz0  # door height: dial, keys and handle are sized to fit it
    if variant.startswith("keypad"):  # 4 x 3 keys in the door's upper part
        pitch = min(0.022, 0.11 * hd)
        x = xc + to_free_edge[0] * 0.02
        keypad(asm, "door", "key", x, zc + 0.075 * pitch / 0.022, yf, 4, 3, 0.73 * pitch, pitch)
    else:
        r_dial = min(rng.uniform(0.03, 0.045), 0.12 * hd)
        control_knob(asm, "door", "dial", (xc, yf, zc + 0.25 * hd), r_dial, "dial")
    handle_at = (xc, yf, zc - 0.2 * hd)
    if variant in ("wheel", "keypad_wheel"):
        at, spoke = np.asarray(handle_at), min(0.09, 0.2 * hd)
        spokes = [cylinder(at, at - Y * 0.05, 0.02, 16)]
        for a in np.linspace(0, 2 * np.pi, 4, endpoint=False):
            d = np.array([np.cos(a), 0.0, np.sin(a)])
            spokes.append(cylinder(at - Y * 0.04, at - Y * 0.04 + d * spoke, 0.007, 8))
            spokes.append(
                box(at - Y * 0.03 + d * spoke - 0.012, at - Y * 0.054 + d * spoke + 0.012)
            )
        asm.add("wheel", "handle", spokes, parent="door", joint=JointType.CONTINUOUS, pivot=at,
                axis=-Y, density=STEEL)  # fmt: skip
    elif variant == "keypad_knob":
        r = min(rng.uniform(0.03, 0.045), 0.12 * hd)
        control_knob(asm, "door", "knob", handle_at, r)
    else:
        _lever(asm, "door", "lever", handle_at, rng.uniform(0.08, 0.12), to_free_edge)
    if variant == "dial_drawer":
        style = FrontStyle(g, 0.015, 0.0, "recess", 0.1, 0.0, 0.7)
        asm.parts["body"].meshes += inner_drawer(asm, "body", "inner_drawer", cell, style)
    return asm
