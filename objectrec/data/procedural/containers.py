"""Containers: Box, TrashCan, Bucket, Kettle, Suitcase, KitchenPot."""

from __future__ import annotations

import numpy as np
import trimesh

from assetio import JointType
from assetio.transforms import axis_angle, make_transform

from .parts import (
    METAL,
    PLASTIC,
    STEEL,
    WOOD,
    Assembly,
    X,
    Y,
    Z,
    box,
    cylinder,
    hinge_axis,
    lathe,
    open_box,
    ring,
    rounded_box,
    spread,
)

__all__ = [
    "BOX_VARIANTS",
    "BUCKET_VARIANTS",
    "KETTLE_VARIANTS",
    "POT_VARIANTS",
    "SUITCASE_VARIANTS",
    "TRASH_VARIANTS",
    "bucket",
    "kettle",
    "kitchen_pot",
    "storage_box",
    "suitcase",
    "trash_can",
]

BOX_VARIANTS = ("hinged_lid", "chest", "cardboard", "jewelry")
TRASH_VARIANTS = ("flip_lid", "pedal", "swing_flap", "sliding_lid")
BUCKET_VARIANTS = ("round", "square", "pail_with_lid", "strap_bail", "folded_strap")
KETTLE_VARIANTS = ("electric", "stovetop", "gooseneck")
SUITCASE_VARIANTS = ("hardshell", "two_wheel", "briefcase", "top_handle", "side_handle")
POT_VARIANTS = ("stockpot", "saucepan", "dutch_oven", "pressure_cooker")


def _back_lid(asm, parent, name, x0, x1, y0, y1, z, t, top, label="lid", extra=()) -> None:
    """A lid resting at height ``z`` hinged at its back edge (``y1``), opening up."""
    meshes = [rounded_box((x0, y0, z), (x1, y1, z + t), min(0.004, t / 3)), *extra]
    asm.add(name, label, meshes, parent=parent, joint=JointType.REVOLUTE, pivot=(0, y1, z + t),
            axis=hinge_axis(-Y, Z), limits=(0.0, float(top)), density=WOOD)  # fmt: skip


# --- Box -------------------------------------------------------------------------


def storage_box(rng: np.random.Generator, variant: str) -> Assembly:
    """Boxes: a hinged lid, a chest, cardboard flaps, a jewellery box with a drawer."""
    small = variant == "jewelry"
    w = spread(rng, 0.15, 0.3) if small else spread(rng, 0.3, 0.9)
    d = w * spread(rng, 0.5, 0.9)
    h = w * spread(rng, 0.35, 0.7)
    t = rng.uniform(0.005, 0.01) if variant == "cardboard" else rng.uniform(0.01, 0.02)
    g = rng.uniform(0.002, 0.004)
    asm = Assembly()
    z_bottom = h * 0.35 if small else 0.0
    walls = open_box(-w / 2, w / 2, -d / 2, d / 2, z_bottom, h, t)
    if small:  # a drawer bay under the tray: sides, back and a floor
        walls += [
            box((-w / 2, -d / 2, 0), (-w / 2 + t, d / 2, z_bottom)),
            box((w / 2 - t, -d / 2, 0), (w / 2, d / 2, z_bottom)),
            box((-w / 2 + t, d / 2 - t, 0), (w / 2 - t, d / 2, z_bottom)),
            box((-w / 2 + t, -d / 2, 0), (w / 2 - t, d / 2 - t, t * 0.6)),
        ]
    asm.add("body", "body", walls, density=WOOD)
    top = np.radians(rng.uniform(95, 130))
    if variant == "cardboard":
        for k, (side, u) in enumerate(((-1.0, X), (1.0, -X))):
            x_hinge = side * w / 2
            x_in = side * g / 2
            lo, hi = (min(x_hinge, x_in), -d / 2, h), (max(x_hinge, x_in), d / 2, h + t)
            asm.add(f"flap_{k}", "lid", box(lo, hi), parent="body", joint=JointType.REVOLUTE,
                    pivot=(x_hinge, 0, h + t), axis=hinge_axis(u, Z),
                    limits=(0.0, float(np.radians(rng.uniform(150, 200)))))  # fmt: skip
        return asm
    o = 0.0 if small else rng.uniform(0.0, 0.015)
    lt = rng.uniform(0.01, 0.025)
    extra = []
    if variant == "chest":  # a domed top and a hasp
        lt = rng.uniform(0.02, 0.04)
        extra = [
            rounded_box(
                (-w / 2 - o + 0.01, -d / 2 - o + 0.01, h + g + lt),
                (w / 2 + o - 0.01, d / 2 - 0.01, h + g + lt + d * 0.12),
                d * 0.05,
                3,
            )
        ]
        extra.append(box((-0.02, -d / 2 - o - 0.01, h + g - 0.04), (0.02, -d / 2 - o, h + g + lt)))
    else:
        extra = [box((-0.025, -d / 2 - o - 0.012, h + g), (0.025, -d / 2 - o, h + g + lt * 0.6))]
    _back_lid(asm, "body", "lid", -w / 2 - o, w / 2 + o, -d / 2 - o, d / 2, h + g, lt, top,
              extra=extra)  # fmt: skip
    if small:
        c = 0.003
        dz0, dz1 = t * 0.6 + c, z_bottom - c
        front = box((-w / 2 + t + c, -d / 2 - 0.008, dz0), (w / 2 - t - c, -d / 2 + 0.004, dz1))
        tray = open_box(-w / 2 + t + c, w / 2 - t - c, -d / 2 + 0.004, d / 2 - t - c,
                         dz0, dz1 - 0.004, 0.004)  # fmt: skip
        pull = cylinder((0, -d / 2 - 0.008, (dz0 + dz1) / 2), (0, -d / 2 - 0.02, (dz0 + dz1) / 2),
                        0.006, 12)  # fmt: skip
        asm.add(
            "drawer",
            "drawer",
            [front, *tray, pull],
            parent="body",
            joint=JointType.PRISMATIC,
            axis=-Y,
            limits=(0.0, 0.7 * d),
            density=WOOD,
        )
    return asm


# --- TrashCan ----------------------------------------------------------------------


def trash_can(rng: np.random.Generator, variant: str) -> Assembly:
    """Bins: flip lid, pedal bin (lid + pedal), swinging flap, sliding lid."""
    round_body = rng.random() < 0.5
    r = spread(rng, 0.12, 0.2)
    h = spread(rng, 0.3, 0.7)
    t = rng.uniform(0.004, 0.01)
    asm = Assembly()
    if round_body:
        body = [lathe([(0, 0), (r * 0.92, 0), (r, h), (r - t, h), (r * 0.92 - t, t), (0, t)],
                      (0, 0, 0), Z, 28)]  # fmt: skip
    else:
        body = open_box(-r, r, -r * 0.8, r * 0.8, 0.0, h, t)
    half_y = r if round_body else r * 0.8
    g = 0.003
    lt = rng.uniform(0.01, 0.02)
    if variant in ("flip_lid", "pedal"):
        asm.add("body", "body", body, density=PLASTIC)
        lid = (cylinder((0, 0, h + g), (0, 0, h + g + lt), r + 0.005, 28) if round_body
               else rounded_box((-r - 0.005, -half_y - 0.005, h + g),
                                (r + 0.005, half_y + 0.005, h + g + lt), 0.004))  # fmt: skip
        back = half_y + 0.005
        asm.add(
            "lid",
            "lid",
            [lid],
            parent="body",
            joint=JointType.REVOLUTE,
            pivot=(0, back, h + g + lt),
            axis=hinge_axis(-Y, Z),
            limits=(0.0, float(np.radians(rng.uniform(80, 110)))),
            density=PLASTIC,
        )
        if variant == "pedal":
            # a pedal at the front bottom, pressed down about +X
            at = np.array([0.0, -half_y - 0.005, 0.03])
            pedal = [
                cylinder(at - X * 0.06, at + X * 0.06, 0.006, 10),
                box(at + np.array([-0.05, -0.08, -0.004]), at + np.array([0.05, -0.004, 0.008])),
            ]
            asm.add(
                "pedal",
                "pedal",
                pedal,
                parent="body",
                joint=JointType.REVOLUTE,
                pivot=at,
                axis=hinge_axis(-Y, -Z),
                limits=(0.0, float(np.radians(15))),
                density=STEEL,
            )
        return asm
    # a top cover with an opening; the flap or sliding lid sits in / on it
    cover_t = 0.015
    if round_body:
        cover = ring((0, 0, h), (0, 0, h + cover_t), r * 0.6, r + 0.004, 28)
    else:
        cover = ring((0, 0, h), (0, 0, h + cover_t), r * 0.55, r * 0.8 + 0.004, 28)
    asm.add("body", "body", [*body, cover], density=PLASTIC)
    ro = r * (0.6 if round_body else 0.55)
    if variant == "swing_flap":
        flap = cylinder((0, 0, h + 0.002), (0, 0, h + cover_t - 0.002), ro - 0.004, 24)
        asm.add(
            "flap",
            "lid",
            flap,
            parent="body",
            joint=JointType.REVOLUTE,
            pivot=(0, 0, h + cover_t / 2),
            axis=X,
            limits=(-0.9, 0.9),
            density=PLASTIC,
        )
    else:
        lid = cylinder((0, 0, h + cover_t + g), (0, 0, h + cover_t + g + lt), ro + 0.02, 24)
        knob = box((-0.03, -0.01, h + cover_t + g + lt), (0.03, 0.01, h + cover_t + g + lt + 0.015))
        asm.add("lid", "lid", [lid, knob], parent="body", joint=JointType.PRISMATIC, axis=Y,
                limits=(0.0, float(2 * ro + 0.02)), density=PLASTIC)  # fmt: skip
    return asm


# --- Bucket ------------------------------------------------------------------------


def _arc_handle(r, z_e, n=10, wire=0.004) -> list:
    """A wire bail over the top, from ear (-r, 0, z_e) to ear (r, 0, z_e)."""
    pts = [(r * np.cos(a), 0.0, z_e + r * np.sin(a)) for a in np.linspace(0, np.pi, n + 1)]
    out = [cylinder(pts[k], pts[k + 1], wire, 8) for k in range(n)]
    out.append(cylinder((-0.05, 0, z_e + r), (0.05, 0, z_e + r), wire * 3, 12))  # grip
    return out


def _strip(p0, p1, width: float, thick: float) -> trimesh.Trimesh:
    """A flat bar from ``p0`` to ``p1`` in the XZ plane, ``width`` along Y, ``thick`` across."""
    p0, p1 = np.asarray(p0, dtype=float), np.asarray(p1, dtype=float)
    d = (p1 - p0) / np.linalg.norm(p1 - p0)
    T = make_transform(np.column_stack([d, Y, np.cross(d, Y)]), (p0 + p1) / 2)
    return trimesh.creation.box((float(np.linalg.norm(p1 - p0)) + thick, width, thick), T)


def _strap_handle(r, z_e, width, thick, n=12) -> list:
    """A moulded plastic bail: a flat strap over the top and a round grip in its middle."""
    pts = [(r * np.cos(a), 0.0, z_e + r * np.sin(a)) for a in np.linspace(0, np.pi, n + 1)]
    out = [_strip(pts[k], pts[k + 1], width, thick) for k in range(n)]
    out.append(cylinder((-0.06, 0, z_e + r), (0.06, 0, z_e + r), 0.014, 16))
    return out


def bucket(rng: np.random.Generator, variant: str) -> Assembly:
    """Buckets with a bail handle on ears; square pails; a pail with a lid.

    ``strap_bail`` has the flat moulded strap and round grip of a plastic
    bucket; ``folded_strap`` rests with it folded down to one side.
    """
    rb, rt = spread(rng, 0.09, 0.14), spread(rng, 0.13, 0.18)
    rb = min(rb, rt)  # never wider at the foot than at the rim
    h, t = spread(rng, 0.2, 0.35), rng.uniform(0.003, 0.006)
    strap = variant in ("strap_bail", "folded_strap")
    square = variant == "square"
    asm = Assembly()
    if square:
        body = open_box(-rt, rt, -rt, rt, 0.0, h, t)
        half = rt
    else:
        body = [
            lathe([(0, 0), (rb, 0), (rt, h), (rt - t, h), (rb - t, t), (0, t)], (0, 0, 0), Z, 28)
        ]
        half = rt
    z_e = h - rng.uniform(0.02, 0.04)
    ear = 0.024 if strap else 0.012
    ears = [cylinder((s * half, 0, z_e), (s * (half + ear), 0, z_e), 0.01, 10) for s in (-1, 1)]
    asm.add("body", "body", [*body, *ears], density=PLASTIC)
    R = half + 0.018
    # a square pail's corners stop the bail earlier than a round rim does
    top = float(np.radians(rng.uniform(45, 50) if square else rng.uniform(80, 100)))
    bail, limits = _arc_handle(R, z_e), (-top, top)
    if strap:  # the wide grip would catch the rim past level: it stops short of it
        R += 0.012  # on longer ears: the strap's width turns downwards as it folds
        top = float(np.radians(rng.uniform(65, 80)))
        limits = (-top, top)
        bail = _strap_handle(R, z_e, rng.uniform(0.012, 0.02), rng.uniform(0.003, 0.005))
    if variant in ("pail_with_lid", "folded_strap"):  # resting folded down to one side
        fold = make_transform(translation=(0, 0, z_e)) @ make_transform(axis_angle(X, top))
        fold = fold @ make_transform(translation=(0, 0, -z_e))
        bail, limits = [m.apply_transform(fold) for m in bail], (-2 * top, 0.0)
    asm.add("handle", "handle", bail, parent="body", joint=JointType.REVOLUTE,
            pivot=(0, 0, z_e), axis=X, limits=limits, density=STEEL)  # fmt: skip
    if variant == "pail_with_lid":
        lid = lathe([(0, 0), (rt + 0.004, 0), (rt + 0.004, 0.015), (0, 0.015)], (0, 0, h), Z, 28)
        asm.add("lid", "lid", lid, parent="body", joint=JointType.PRISMATIC, axis=Z,
                limits=(0.0, 0.1), density=PLASTIC)  # fmt: skip
    return asm


# --- Kettle ------------------------------------------------------------------------


def kettle(rng: np.random.Generator, variant: str) -> Assembly:
    """Kettles: electric jug with a hinged lid and switch, stovetop and gooseneck lift lids."""
    r = rng.uniform(0.07, 0.1)
    h = rng.uniform(0.16, 0.25)
    asm = Assembly()
    z0 = 0.0
    meshes = []
    if variant == "electric":
        meshes.append(cylinder((0, 0, 0), (0, 0, 0.025), r * 1.15, 28))  # power base
        z0 = 0.025
    rt = r * (0.95 if variant == "electric" else 0.55)  # opening radius
    body = lathe(
        [
            (0, z0),
            (r, z0),
            (r * 1.02, z0 + h * 0.6),
            (rt + 0.01, z0 + h),
            (rt, z0 + h),
            (rt - 0.004, z0 + h * 0.5),
            (0, z0 + h * 0.5),
        ],
        (0, 0, 0),
        Z,
        28,
    )
    meshes.append(body)
    # spout towards -Y and a handle at +Y
    if variant == "gooseneck":
        meshes.append(cylinder((0, -r * 0.9, z0 + 0.03), (0, -r * 1.9, z0 + h * 1.05), 0.007, 10))
    else:  # a tapering spout rising from the lower front
        p0, p1 = np.array([0, -r * 0.85, z0 + h * 0.3]), np.array([0, -r * 1.55, z0 + h * 0.88])
        length = float(np.linalg.norm(p1 - p0))
        profile = [(0, 0), (0.022, 0), (0.009, length), (0, length)]
        meshes.append(lathe(profile, p0, (p1 - p0) / length, 14))
    yh = r * 1.02
    meshes += [
        box((-0.012, yh - 0.01, z0 + h * 0.2), (0.012, yh + 0.06, z0 + h * 0.28)),
        box((-0.012, yh + 0.04, z0 + h * 0.28), (0.012, yh + 0.06, z0 + h * 0.95)),
        box((-0.012, rt + 0.014, z0 + h * 0.95), (0.012, yh + 0.06, z0 + h * 1.0)),
    ]
    if variant == "stovetop":  # replaces the side handle with an arch over the top
        meshes = meshes[:-3]
        xp, z1 = rt + 0.022, z0 + h + 0.1
        meshes += [
            cylinder((-xp, 0, z0 + h * 0.9), (-xp, 0, z1), 0.008, 10),
            cylinder((xp, 0, z0 + h * 0.9), (xp, 0, z1), 0.008, 10),
            cylinder((-xp, 0, z1), (xp, 0, z1), 0.012, 12),
        ]
    asm.add("body", "body", meshes, density=STEEL)
    zl = z0 + h + 0.002
    lid = lathe([(0, 0), (rt + 0.008, 0), (rt + 0.008, 0.008), (0.015, 0.02), (0.015, 0.035),
                 (0, 0.035)], (0, 0, zl), Z, 24)  # fmt: skip
    if variant == "electric":
        asm.add(
            "lid",
            "lid",
            lid,
            parent="body",
            joint=JointType.REVOLUTE,
            pivot=(0, rt + 0.008, zl + 0.008),
            axis=hinge_axis(-Y, Z),
            limits=(0.0, float(np.radians(rng.uniform(70, 95)))),
            density=PLASTIC,
        )
        at = np.array([0.0, yh + 0.035, z0 + h * 0.2])
        switch = box(at + np.array([-0.008, -0.01, -0.012]), at + np.array([0.008, 0.01, 0.0]))
        asm.add("switch", "lever", switch, parent="body", joint=JointType.REVOLUTE,
                pivot=at, axis=X, limits=(-0.3, 0.0), density=PLASTIC)  # fmt: skip
    else:  # lifts off; under the arch handle of a stovetop kettle
        lift = float(rng.uniform(0.05, 0.12))
        if variant == "stovetop":
            lift = min(lift, (z0 + h + 0.1 - 0.012) - (zl + 0.035) - 0.005)
        asm.add("lid", "lid", lid, parent="body", joint=JointType.PRISMATIC, axis=Z,
                limits=(0.0, lift), density=STEEL)  # fmt: skip
    return asm


# --- Suitcase ----------------------------------------------------------------------


def _tube(x, y, z0, z1, s, wall) -> list:
    """A hollow square tube of outer side ``s`` centred at (x, y), z0..z1."""
    h = s / 2
    return [
        box((x - h, y - h, z0), (x + h, y - h + wall, z1)),
        box((x - h, y + h - wall, z0), (x + h, y + h, z1)),
        box((x - h, y - h + wall, z0), (x - h + wall, y + h - wall, z1)),
        box((x + h - wall, y - h + wall, z0), (x + h, y + h - wall, z1)),
    ]


def suitcase(rng: np.random.Generator, variant: str) -> Assembly:
    """Upright cases: telescoping handle (two stages), a clamshell lid, wheels; briefcases."""
    if variant == "briefcase":
        return _briefcase(rng)
    base = variant
    if variant in ("top_handle", "side_handle"):  # a carry handle on either kind of case
        base = "hardshell" if rng.random() < 0.5 else "two_wheel"
    w, d, h = spread(rng, 0.35, 0.5), spread(rng, 0.2, 0.3), spread(rng, 0.5, 0.75)
    zb = 0.07  # wheel height
    wall = 0.006
    back = _open_front(-w / 2, w / 2, 0.0, d / 2, zb, h, wall)  # opening faces -Y
    asm = Assembly()
    # handle housings on the back face (+Y), tubes slide inside them
    s, tw = rng.uniform(0.022, 0.03), 0.002
    xs = (-w * 0.3, w * 0.3)
    yt = d / 2 + s / 2 + 0.003
    housing = [m for x in xs for m in _tube(x, yt, zb + 0.05, h, s, tw)]
    feet = [] if base == "hardshell" else [
        box((x - 0.02, 0.005, zb - 0.035), (x + 0.02, 0.045, zb)) for x in xs]  # fmt: skip
    asm.add("body", "body", [*back, *housing, *feet], density=PLASTIC)
    # the front shell: an open box facing +Y, hinged at its left back edge
    g = 0.002
    shell = _open_front(-w / 2, w / 2, -d / 2, -g, zb, h, wall)
    shell = [m.apply_transform(_half_turn_z(-(d / 2 + g) / 2)) for m in shell]
    zip_grip = box((w / 2 - 0.002, -d / 4 - 0.01, h * 0.6), (w / 2 + 0.015, -d / 4 + 0.01, h * 0.7))
    asm.add(
        "front_shell",
        "lid",
        [*shell, zip_grip],
        parent="body",
        joint=JointType.REVOLUTE,
        pivot=(-w / 2, 0.0, (zb + h) / 2),
        axis=hinge_axis(X, -Y),
        limits=(0.0, float(np.radians(rng.uniform(100, 170)))),
        density=PLASTIC,
    )
    L = h - zb - 0.1
    s1 = s - 2 * tw - 0.002  # stage 1 tube fits inside the housing
    stage1 = [m for x in xs for m in _tube(x, yt, zb + 0.06, h + 0.01, s1, tw)]
    asm.add("handle_stage_1", "handle", stage1, parent="body", joint=JointType.PRISMATIC,
            axis=Z, limits=(0.0, float(L * rng.uniform(0.6, 0.85))), density=METAL)  # fmt: skip
    s2 = s1 - 2 * tw - 0.002
    rods = [
        box((x - s2 / 2, yt - s2 / 2, zb + 0.07), (x + s2 / 2, yt + s2 / 2, h + 0.02)) for x in xs
    ]
    grip = rounded_box((xs[0] - s, yt - 0.014, h + 0.02), (xs[1] + s, yt + 0.014, h + 0.05), 0.008)
    if base == "hardshell":
        asm.add("handle_stage_2", "handle", [*rods, grip], parent="handle_stage_1",
                joint=JointType.PRISMATIC, axis=Z, limits=(0.0, float(L * rng.uniform(0.6, 0.85))),
                density=METAL)  # fmt: skip
        for k, (x, y) in enumerate([(sx * (w / 2 - 0.04), sy * (d / 2 - 0.04))
                                    for sx in (-1, 1) for sy in (-1, 1)]):  # fmt: skip
            fork = box((x - 0.015, y - 0.015, zb - 0.026), (x + 0.015, y + 0.015, zb))
            asm.add(f"caster_{k}", "caster", fork, parent="body", joint=JointType.CONTINUOUS,
                    pivot=(x, y, zb), axis=Z, density=PLASTIC)  # fmt: skip
            wheel = cylinder((x - 0.01, y, zb - 0.048), (x + 0.01, y, zb - 0.048), 0.022, 16)
            asm.add(f"wheel_{k}", "wheel", wheel, parent=f"caster_{k}",
                    joint=JointType.CONTINUOUS, pivot=(x, y, zb - 0.048), axis=X)  # fmt: skip
    else:
        asm.parts["handle_stage_1"].meshes += [*rods, grip]
        for k, x in enumerate((-w / 2 + 0.03, w / 2 - 0.03)):
            c = (x, d / 2 - 0.035, zb - 0.035)
            wheel = cylinder((x - 0.012, c[1], c[2]), (x + 0.012, c[1], c[2]), 0.033, 16)
            asm.add(f"wheel_{k}", "wheel", wheel, parent="body", joint=JointType.CONTINUOUS,
                    pivot=c, axis=X, density=PLASTIC)  # fmt: skip
    length = rng.uniform(0.1, 0.14)
    if variant == "top_handle":  # on the top of the back shell, lying towards the front
        centre = (0.0, d / 2 - 0.03, h)
        _carry_handle(asm, "body", "carry_handle", centre, X, -Y, Z, length, 0.035)
    elif variant == "side_handle":  # on the side of the back shell, hanging down
        length = min(length, 0.35 * d)
        _carry_handle(asm, "body", "carry_handle", (w / 2, d / 4, (zb + h) / 2), Y, -Z, X, length,
                      0.035)  # fmt: skip
    return asm


def _carry_handle(asm, parent, name, centre, along, u, normal, length, reach) -> None:
    """A folding carry handle on a surface: two lugs (fixed to ``parent``) and a grip
    whose arms lie flat along ``u`` at rest and lift about the lugs' line towards ``normal``."""
    c, a, u, n = (np.asarray(v, dtype=float) for v in (centre, along, u, normal))
    lift = 0.014  # the pivot line's height over the surface
    lugs = []
    for s in (-1, 1):
        e = c + a * s * length / 2
        lugs.append(box(e - a * 0.008 - u * 0.008, e + a * 0.008 + u * 0.008 + n * (lift + 0.006)))
    asm.parts[parent].meshes += lugs
    pivot = c + n * lift
    grip = [cylinder(pivot + u * reach - a * length / 2, pivot + u * reach + a * length / 2,
                     0.009, 14)]  # fmt: skip
    for s in (-1, 1):
        e = pivot + a * s * (length / 2 - 0.014)
        grip.append(
            box(e - a * 0.003 - n * 0.004 + u * 0.006, e + a * 0.003 + n * 0.004 + u * reach)
        )
    asm.add(name, "handle", grip, parent=parent, joint=JointType.REVOLUTE, pivot=pivot,
            axis=hinge_axis(u, n), limits=(0.0, float(np.pi / 2)), density=PLASTIC)  # fmt: skip


def _open_front(x0, x1, y0, y1, z0, z1, t) -> list:
    """Five panels of a box open towards -Y (front plane ``y0``)."""
    return [
        box((x0, y0, z0), (x1, y1, z0 + t)),
        box((x0, y0, z1 - t), (x1, y1, z1)),
        box((x0, y0, z0 + t), (x0 + t, y1, z1 - t)),
        box((x1 - t, y0, z0 + t), (x1, y1, z1 - t)),
        box((x0 + t, y1 - t, z0 + t), (x1 - t, y1, z1 - t)),
    ]


def _half_turn_z(y: float) -> np.ndarray:
    """(4, 4) half turn about the vertical line x = 0, Y = ``y``."""
    T = np.eye(4)
    T[0, 0], T[1, 1], T[1, 3] = -1.0, -1.0, 2 * y
    return T


def _briefcase(rng) -> Assembly:
    w, d, h = rng.uniform(0.4, 0.5), rng.uniform(0.08, 0.14), rng.uniform(0.3, 0.38)
    asm = Assembly()
    wall = 0.006
    # lying flat: the lower shell is the body, the upper shell the lid (hinged at the back)
    lower = open_box(-w / 2, w / 2, -h / 2, h / 2, 0.0, d / 2, wall)
    asm.add("body", "body", lower, density=PLASTIC)
    g = 0.002
    upper = open_box(-w / 2, w / 2, -h / 2, h / 2, 0.0, d / 2, wall)
    flip = np.diag([1.0, -1.0, -1.0, 1.0])  # a half turn about X, onto the body
    flip[2, 3] = d + g
    upper = [m.apply_transform(flip) for m in upper]
    latches = [box((x - 0.015, -h / 2 - 0.006, d / 2 + g), (x + 0.015, -h / 2, d / 2 + g + 0.02))
               for x in (-w / 3, w / 3)]  # fmt: skip
    asm.add(
        "lid",
        "lid",
        [*upper, *latches],
        parent="body",
        joint=JointType.REVOLUTE,
        pivot=(0, h / 2, d / 2 + g),
        axis=hinge_axis(-Y, Z),
        limits=(0.0, float(np.radians(rng.uniform(90, 110)))),
        density=PLASTIC,
    )
    # a carry handle on lugs at the front of the body, folding down about X
    zc = d / 4
    at = np.array([0.0, -h / 2 - 0.013, zc])
    asm.parts["body"].meshes += [
        box((s * 0.066, -h / 2 - 0.016, zc - 0.008), (s * 0.078, -h / 2, zc + 0.008))
        for s in (-1, 1)
    ]
    bar = [
        cylinder((x, -h / 2 - 0.001, zc), (x, -h / 2 - 0.03, zc), 0.005, 8) for x in (-0.055, 0.055)
    ]
    bar.append(cylinder((-0.062, -h / 2 - 0.03, zc), (0.062, -h / 2 - 0.03, zc), 0.01, 12))
    asm.add(
        "handle",
        "handle",
        bar,
        parent="body",
        joint=JointType.REVOLUTE,
        pivot=at,
        axis=hinge_axis(-Y, -Z),
        limits=(0.0, float(np.pi / 2)),
        density=PLASTIC,
    )
    return asm


# --- KitchenPot ----------------------------------------------------------------------


def kitchen_pot(rng: np.random.Generator, variant: str) -> Assembly:
    """Pots: lift-off lids (prismatic), a twist-lock lid (prismatic + continuous)."""
    r = rng.uniform(0.08, 0.16)
    h = r * {"stockpot": 1.2, "saucepan": 0.7, "dutch_oven": 0.6, "pressure_cooker": 1.0}[variant]
    h *= rng.uniform(0.85, 1.15)
    t = rng.uniform(0.003, 0.006)
    body = lathe([(0, 0), (r, 0), (r, h), (r - t, h), (r - t, t), (0, t)], (0, 0, 0), Z, 32)
    meshes = [body]
    if variant == "saucepan":
        meshes.append(box((-0.012, r, h * 0.75), (0.012, r + rng.uniform(0.15, 0.22), h * 0.85)))
    else:
        for s in (-1, 1):
            if variant == "dutch_oven":
                meshes.append(ring((s * (r + 0.02), 0, h * 0.8), (s * (r + 0.02), 0, h * 0.86),
                                   0.012, 0.024, 16))  # fmt: skip
            else:
                meshes.append(box((s * r, -0.03, h * 0.8), (s * (r + 0.035), 0.03, h * 0.88)))
    asm = Assembly()
    asm.add("body", "body", meshes, density=STEEL)
    lt = 0.006
    dome = rng.uniform(0.01, 0.03)
    lid = lathe(
        [
            (0, 0),
            (r - t - 0.002, 0),
            (r - t - 0.002, 0.006),
            (r + 0.004, 0.006),
            (r + 0.004, 0.006 + lt),
            (0, 0.006 + lt + dome),
        ],
        (0, 0, h - 0.006),
        Z,
        32,
    )
    knob = cylinder((0, 0, h + lt + dome - 0.004), (0, 0, h + lt + dome + 0.02), 0.015, 16)
    top = float(rng.uniform(0.5, 1.0) * h)
    if variant == "pressure_cooker":
        asm.add("lid_lift", "helper", [], parent="body", joint=JointType.PRISMATIC,
                pivot=(0, 0, h), axis=Z, limits=(0.0, top))  # fmt: skip
        asm.add("lid", "lid", [lid, knob], parent="lid_lift", joint=JointType.CONTINUOUS,
                pivot=(0, 0, h), axis=Z, density=STEEL)  # fmt: skip
    else:
        asm.add("lid", "lid", [lid, knob], parent="body", joint=JointType.PRISMATIC,
                pivot=(0, 0, h), axis=Z, limits=(0.0, top), density=STEEL)  # fmt: skip
    return asm
