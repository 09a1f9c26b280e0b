"""Laptop, Door, Window, Faucet, Toilet and Lamp."""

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
    front_leaf,
    hinge_axis,
    lathe,
    push_button,
    ring,
    rounded_box,
)

__all__ = [
    "DOOR_VARIANTS",
    "FAUCET_VARIANTS",
    "LAMP_VARIANTS",
    "LAPTOP_VARIANTS",
    "TOILET_VARIANTS",
    "WINDOW_VARIANTS",
    "door",
    "faucet",
    "lamp",
    "laptop",
    "sash_meshes",
    "toilet",
    "window",
]

LAPTOP_VARIANTS = ("closed", "open", "convertible", "thick")
DOOR_VARIANTS = ("lever", "knob", "double", "glazed")
WINDOW_VARIANTS = ("sliding", "double_hung", "casement", "awning")
FAUCET_VARIANTS = ("single_lever", "two_handle", "side_lever", "swivel_spout")
TOILET_VARIANTS = ("lever_tank", "button_tank", "wall_hung")
LAMP_VARIANTS = ("architect", "single_arm", "tilt_head", "floor_boom")


def _turned(meshes, pivot, axis, angle) -> list:
    """``meshes`` turned by ``angle`` about the line through ``pivot`` along ``axis``."""
    T = make_transform(translation=pivot) @ make_transform(axis_angle(axis, angle))
    T = T @ make_transform(translation=-np.asarray(pivot, dtype=float))
    return [m.copy().apply_transform(T) for m in meshes]


# --- Laptop ----------------------------------------------------------------------


def laptop(rng: np.random.Generator, variant: str) -> Assembly:
    """A base with keys and a screen lid on a back hinge; rest closed or open."""
    width, depth = rng.uniform(0.28, 0.4), rng.uniform(0.19, 0.27)
    tb = rng.uniform(0.025, 0.035) if variant == "thick" else rng.uniform(0.01, 0.018)
    tl = rng.uniform(0.005, 0.009)
    base = [rounded_box((-width / 2, -depth / 2, 0), (width / 2, depth / 2, tb), 0.004)]
    kw, kd = width * 0.85 / 14, depth * 0.45 / 5
    for i in range(5):
        for j in range(14):
            x = -width * 0.425 + kw * (j + 0.1)
            y = depth * 0.02 + kd * (i + 0.1)
            base.append(box((x, y, tb), (x + kw * 0.8, y + kd * 0.8, tb + 0.0015)))
    pad = box((-width * 0.15, -depth * 0.42, tb), (width * 0.15, -depth * 0.1, tb + 0.0008))
    base.append(pad)
    gap = 0.002
    pivot = np.array([0.0, depth / 2, tb + gap + tl])
    lid = [
        rounded_box(
            (-width / 2, -depth / 2, tb + gap), (width / 2, depth / 2, tb + gap + tl), 0.003
        )
    ]
    lid.append(box((-width * 0.45, -depth * 0.45, tb + gap - 0.0008),
                   (width * 0.45, depth * 0.42, tb + gap)))  # screen, facing down  # fmt: skip
    axis = hinge_axis(-Y, Z)
    top = {"closed": 2.2, "open": 2.3, "convertible": np.pi, "thick": 2.1}[variant]
    rest = 0.0 if variant == "closed" else float(rng.uniform(1.6, 2.0))
    lid = _turned(lid, pivot, axis, rest)
    asm = Assembly()
    asm.add("base", "base", base, density=PLASTIC)
    lo = 0.0 if rest == 0 else -rest
    hi = top - rest if variant == "convertible" else min(top, float(rng.uniform(2.0, 2.3))) - rest
    asm.add("screen", "screen", lid, parent="base", joint=JointType.REVOLUTE, pivot=pivot,
            axis=axis, limits=(lo, max(hi, 0.0)), density=PLASTIC)  # fmt: skip
    return asm


# --- Door ------------------------------------------------------------------------


def _lever_handle(asm, parent, name, at, pointing, label="handle") -> None:
    """A door lever on both faces of a leaf; turns down about the leaf's normal."""
    at, u = np.asarray(at, dtype=float), np.asarray(pointing, dtype=float)
    L = 0.12
    pieces = [
        cylinder(at, at - Y * 0.06, 0.01, 12),
        box(at - Y * 0.05 - Z * 0.009, at - Y * 0.068 + Z * 0.009 + u * L),
    ]
    asm.add(name, label, pieces, parent=parent, joint=JointType.REVOLUTE, pivot=at,
            axis=hinge_axis(u, -Z), limits=(0.0, float(np.radians(45))), density=STEEL)  # fmt: skip


def _knob_handle(asm, parent, name, at) -> None:
    at = np.asarray(at, dtype=float)
    r = 0.028
    body = lathe([(0, 0), (0.012, 0), (0.012, 0.03), (r, 0.04), (r * 0.9, 0.065), (0, 0.068)],
                 at, -Y, 20)  # fmt: skip
    asm.add(name, "knob", body, parent=parent, joint=JointType.REVOLUTE, pivot=at, axis=-Y,
            limits=(0.0, float(np.radians(80))), density=STEEL)  # fmt: skip


def door(rng: np.random.Generator, variant: str) -> Assembly:
    """A leaf (or two) in a frame, hinged at a jamb, with a lever or knob: depth 2."""
    n = 2 if variant == "double" else 1
    width = rng.uniform(0.7, 0.95) * n
    height = rng.uniform(1.95, 2.2)
    f, fd, t = rng.uniform(0.04, 0.08), rng.uniform(0.1, 0.16), rng.uniform(0.035, 0.05)
    g = rng.uniform(0.003, 0.006)
    y0 = -fd / 2  # leaf front face flush with the frame's front
    frame = [
        box((-width / 2 - f, y0, 0), (-width / 2, -y0, height + f)),
        box((width / 2, y0, 0), (width / 2 + f, -y0, height + f)),
        box((-width / 2, y0, height), (width / 2, -y0, height + f)),
        box(
            (-width / 2, y0 + t + 0.004, height - 0.015), (width / 2, y0 + t + 0.02, height)
        ),  # stop
    ]
    asm = Assembly()
    asm.add("frame", "frame", frame, density=WOOD)
    lim = (0.0, float(np.radians(rng.uniform(80, 120))))
    sides = ["left", "right"] if n == 2 else [str(rng.choice(["left", "right"]))]
    leaf_w = width / n
    for k, side in enumerate(sides):
        x0 = -width / 2 + k * leaf_w + g
        x1 = x0 + leaf_w - 2 * g
        # the leaf's back at y0 + t, its front face flush with the frame front
        leaf = front_leaf(x0, x1, g, height - g, y0 + t, t, side, 0.002)
        meshes = list(leaf.meshes)
        if variant == "glazed":
            m = 0.12
            lo, hi = (x0 + m, y0 - 0.003, height * 0.45), (x1 - m, y0, height - m)
            meshes.append(box(lo, hi))
        name = f"leaf_{side}" if n == 2 else "leaf"
        pivot = (leaf.pivot[0], y0, leaf.pivot[2])
        asm.add(name, "door", meshes, parent="frame", joint=JointType.REVOLUTE, pivot=pivot,
                axis=leaf.axis, limits=lim, density=WOOD)  # fmt: skip
        at = leaf.free_edge + leaf.inward * 0.07
        at = (at[0], y0, rng.uniform(0.95, 1.05))
        if variant == "knob":
            _knob_handle(asm, name, f"{name}_knob", at)
        else:
            _lever_handle(asm, name, f"{name}_handle", at, leaf.inward)  # points to the hinge
    return asm


# --- Window ----------------------------------------------------------------------


def sash_meshes(x0, x1, z0, z1, y0, y1, rail) -> list:
    """A glazed sash: four rails around a pane, y0..y1 deep."""
    return [
        box((x0, y0, z0), (x1, y1, z0 + rail)),
        box((x0, y0, z1 - rail), (x1, y1, z1)),
        box((x0, y0, z0 + rail), (x0 + rail, y1, z1 - rail)),
        box((x1 - rail, y0, z0 + rail), (x1, y1, z1 - rail)),
        box(
            (x0 + rail, (y0 + y1) / 2 - 0.003, z0 + rail),
            (x1 - rail, (y0 + y1) / 2 + 0.003, z1 - rail),
        ),
    ]


def window(rng: np.random.Generator, variant: str) -> Assembly:
    """A frame with sliding sashes or a hinged casement / awning sash."""
    width, height = rng.uniform(0.6, 1.6), rng.uniform(0.6, 1.5)
    f, fd = rng.uniform(0.04, 0.07), rng.uniform(0.1, 0.16)
    rail, g = rng.uniform(0.04, 0.07), rng.uniform(0.003, 0.005)
    w2, h2 = width / 2, height / 2
    frame = [
        box((-w2 - f, -fd / 2, -h2 - f), (w2 + f, fd / 2, -h2)),
        box((-w2 - f, -fd / 2, h2), (w2 + f, fd / 2, h2 + f)),
        box((-w2 - f, -fd / 2, -h2), (-w2, fd / 2, h2)),
        box((w2, -fd / 2, -h2), (w2 + f, fd / 2, h2)),
        box(
            (-w2 - f - 0.02, -fd / 2 - 0.05, -h2 - f - 0.02),
            (w2 + f + 0.02, -fd / 2, -h2 - f + 0.01),
        ),
    ]
    asm = Assembly()
    asm.add("frame", "frame", frame, density=WOOD)
    st = fd / 2 - 0.01  # sash depth in each of two tracks
    if variant == "sliding":
        # two sashes in two tracks; the front one slides over the back one
        sw = w2 + rail / 2
        back = sash_meshes(-w2 + g, -w2 + sw, -h2 + g, h2 - g, 0.005, 0.005 + st, rail)
        asm.parts["frame"].meshes += back
        front = sash_meshes(w2 - sw, w2 - g, -h2 + g, h2 - g, -0.005 - st, -0.005, rail)
        front.append(box((w2 - sw + 0.005, -0.005 - st - 0.02, -0.08),
                         (w2 - sw + rail - 0.005, -0.005 - st, 0.08)))  # fmt: skip
        travel = (2 * w2 - sw - g) * rng.uniform(0.8, 0.95)
        asm.add("sash", "sash", front, parent="frame", joint=JointType.PRISMATIC, axis=-X,
                limits=(0.0, travel - 0.01), density=WOOD)  # fmt: skip
    elif variant == "double_hung":
        sh = h2 + rail / 2
        upper = sash_meshes(-w2 + g, w2 - g, h2 - sh, h2 - g, 0.005, 0.005 + st, rail)
        asm.parts["frame"].meshes += upper
        lower = sash_meshes(-w2 + g, w2 - g, -h2 + g, -h2 + sh, -0.005 - st, -0.005, rail)
        lower.append(box((-0.06, -0.005 - st - 0.02, -h2 + sh - rail),
                         (0.06, -0.005 - st, -h2 + sh - rail + 0.012)))  # fmt: skip
        travel = (2 * h2 - sh - g) * rng.uniform(0.7, 0.95)
        asm.add("sash", "sash", lower, parent="frame", joint=JointType.PRISMATIC, axis=Z,
                limits=(0.0, travel - 0.01), density=WOOD)  # fmt: skip
    else:
        hinge = "top" if variant == "awning" else str(rng.choice(["left", "right"]))
        y_back = fd / 2 - 0.01
        st = fd - 0.02
        leaf = front_leaf(-w2 + g, w2 - g, -h2 + g, h2 - g, y_back, st, hinge)
        sash = sash_meshes(-w2 + g, w2 - g, -h2 + g, h2 - g, y_back - st, y_back, rail)
        top = (75, 90) if hinge != "top" else (35, 60)
        asm.add("sash", "sash", sash, parent="frame", joint=JointType.REVOLUTE, pivot=leaf.pivot,
                axis=leaf.axis, limits=(0.0, float(np.radians(rng.uniform(*top)))),
                density=WOOD)  # fmt: skip
        # the lever on the inside face (+Y) of the free edge rail, turning about +Y
        at = leaf.free_edge + leaf.inward * rail / 2
        at = np.array([at[0], y_back, at[2]])
        u = Z if hinge == "top" else -Z
        grip = [
            cylinder(at, at + Y * 0.03, 0.008, 10),
            box(at + Y * 0.022 - X * 0.007, at + Y * 0.034 + X * 0.007 + u * 0.09),
        ]
        asm.add("sash_handle", "lever", grip, parent="sash", joint=JointType.REVOLUTE, pivot=at,
                axis=hinge_axis(u, X if leaf.inward[0] >= 0 else -X),
                limits=(0.0, float(np.pi / 2)), density=METAL)  # fmt: skip
    return asm


# --- Faucet ----------------------------------------------------------------------


def _spout(rng, base_z, reach, height, r) -> list:
    """A column and a spout arching forward (towards -Y) and down."""
    col = cylinder((0, 0, base_z), (0, 0, height), r, 16)
    arm = cylinder((0, 0, height - r), (0, -reach, height - r), r * 0.8, 16)
    tip = cylinder((0, -reach, height - r), (0, -reach, height - r - 0.04), r * 0.7, 16)
    return [col, arm, tip]


def faucet(rng: np.random.Generator, variant: str) -> Assembly:
    """Taps: a lever on top or at the side, two handles, or a swivel spout."""
    r = rng.uniform(0.014, 0.022)
    height, reach = rng.uniform(0.15, 0.35), rng.uniform(0.12, 0.22)
    plate = rounded_box((-0.04, -0.04, 0), (0.04, 0.04, 0.012), 0.004)
    if variant == "two_handle":
        plate = rounded_box((-0.12, -0.035, 0), (0.12, 0.035, 0.012), 0.004)
    asm = Assembly()
    spout = _spout(rng, 0.012, reach, height, r)
    if variant == "swivel_spout":
        asm.add("base", "base", [plate, cylinder((0, 0, 0.012), (0, 0, 0.05), r * 1.2, 16)])
        asm.add("spout", "spout", _spout(rng, 0.052, reach, height, r), parent="base",
                joint=JointType.REVOLUTE, pivot=(0, 0, 0.05), axis=Z, limits=(-1.2, 1.2),
                density=METAL)  # fmt: skip
        lever_parent, lever_z = "spout", height
    else:
        asm.add("base", "base", [plate, *spout], density=METAL)
        lever_parent, lever_z = "base", height
    if variant in ("single_lever", "swivel_spout"):
        # a cartridge on top of the column, the lever on it lifting about X at its front edge
        top = np.array([0, 0, lever_z])
        asm.parts[lever_parent].meshes.append(cylinder(top, top + Z * 0.02, r * 0.7, 12))
        at = top + Z * 0.022 - Y * r * 0.7
        L = rng.uniform(0.08, 0.13)
        grip = [box(at - X * 0.008, at + X * 0.008 + Z * 0.008 + Y * L)]
        asm.add(
            "lever",
            "lever",
            grip,
            parent=lever_parent,
            joint=JointType.REVOLUTE,
            pivot=at,
            axis=hinge_axis(Y, Z),
            limits=(0.0, float(np.radians(30))),
            density=METAL,
        )
    elif variant == "side_lever":
        at = np.array([r, 0, height * 0.6])
        grip = [
            cylinder(at, at + X * 0.02, r * 0.6, 12),
            box(at + X * 0.012 - Y * 0.006 - Z * 0.006, at + X * 0.022 + Y * 0.006 + Z * 0.09),
        ]
        asm.add("lever", "lever", grip, parent="base", joint=JointType.REVOLUTE, pivot=at,
                axis=X, limits=(-0.8, 0.8), density=METAL)  # fmt: skip
    else:
        for k, x in enumerate((-0.085, 0.085)):
            at = np.array([x, 0, 0.012])
            stem = cylinder(at, at + Z * 0.035, 0.012, 14)
            cross = [
                box(at + Z * 0.03 - X * 0.035 - Y * 0.006, at + Z * 0.042 + X * 0.035 + Y * 0.006),
                box(at + Z * 0.03 - Y * 0.035 - X * 0.006, at + Z * 0.042 + Y * 0.035 + X * 0.006),
            ]
            asm.add(f"handle_{k}", "knob", [stem, *cross], parent="base",
                    joint=JointType.REVOLUTE, pivot=at, axis=Z if k else -Z,
                    limits=(0.0, float(np.pi / 2)), density=METAL)  # fmt: skip
    return asm


# --- Toilet ----------------------------------------------------------------------


def _oval(mesh: trimesh.Trimesh, centre, sy: float) -> trimesh.Trimesh:
    """``mesh`` stretched by ``sy`` along Y about ``centre``."""
    c = np.asarray(centre, dtype=float)
    S = np.diag([1.0, sy, 1.0, 1.0])
    return mesh.apply_transform(make_transform(translation=c) @ S @ make_transform(translation=-c))


def toilet(rng: np.random.Generator, variant: str) -> Assembly:
    """A bowl with seat and lid on a back hinge; a tank with lever or button, or wall-hung."""
    r, sy = rng.uniform(0.17, 0.2), rng.uniform(1.15, 1.3)
    zr = rng.uniform(0.38, 0.42)  # rim height
    wall = 0.03
    yc = 0.0
    z0 = zr - 0.3 if variant == "wall_hung" else 0.0
    profile = [(0, z0), (r * 0.55, z0), (r * 0.6, zr - 0.2), (r, zr - 0.05), (r, zr),
               (r - wall, zr), (r * 0.4, zr - 0.22), (0, zr - 0.22)]  # fmt: skip
    bowl = _oval(lathe(profile, (0, yc, 0), Z, 28), (0, yc, 0), sy)
    yb = yc + r * sy  # back of the bowl
    meshes = [bowl]
    tank_front = yb + rng.uniform(0.04, 0.07)
    if variant == "wall_hung":
        meshes.append(box((-0.2, yb + 0.01, z0 - 0.1), (0.2, yb + 0.1, zr + 0.4)))  # wall plate
        meshes.append(box((-0.1, yb - 0.06, z0 + 0.05), (0.1, yb + 0.01, zr - 0.03)))
        tank_front = yb + 0.01
    else:
        tw, td, th = rng.uniform(0.36, 0.45), rng.uniform(0.16, 0.22), rng.uniform(0.33, 0.42)
        meshes.append(box((-0.12, yb - 0.06, zr - 0.25), (0.12, tank_front, zr - 0.02)))
        meshes.append(rounded_box((-tw / 2, tank_front, zr - 0.05),
                                  (tw / 2, tank_front + td, zr + th), 0.012))  # fmt: skip
    asm = Assembly()
    asm.add("body", "body", meshes, density=2300.0)
    hinge_y = yb  # the seat's and lid's back edge
    gap, ts, tl = 0.003, rng.uniform(0.015, 0.025), rng.uniform(0.015, 0.025)
    seat = _oval(ring((0, yc, zr + gap), (0, yc, zr + gap + ts), r * 0.55, r, 32), (0, yc, 0), sy)
    lid = _oval(cylinder((0, yc, zr + 2 * gap + ts), (0, yc, zr + 2 * gap + ts + tl), r, 32),
                (0, yc, 0), sy)  # fmt: skip
    axis = hinge_axis(-Y, Z)
    for name, mesh, ztop in (("seat", seat, zr + gap + ts), ("lid", lid, zr + 2 * gap + ts + tl)):
        # opens until it would touch the tank (or the wall) behind the hinge line
        room = tank_front - hinge_y - 0.01
        reach = ztop - (zr - 0.05) if name == "seat" else tl
        del reach
        top = min(np.pi / 2 + np.arcsin(np.clip(room / (2 * r * sy), 0, 0.9)), np.radians(110))
        asm.add(name, name, mesh, parent="body", joint=JointType.REVOLUTE,
                pivot=(0, hinge_y, ztop), axis=axis, limits=(0.0, float(top)),
                density=PLASTIC)  # fmt: skip
    if variant == "lever_tank":
        at = np.array([-tw / 2 + 0.04, tank_front, zr + th - 0.06])
        grip = [cylinder(at, at - Y * 0.015, 0.012, 12),
                box(at - Y * 0.01 - Z * 0.006, at - Y * 0.02 + Z * 0.006 + X * 0.07)]  # fmt: skip
        asm.add("flush_lever", "lever", grip, parent="body", joint=JointType.REVOLUTE, pivot=at,
                axis=hinge_axis(X, -Z), limits=(0.0, 0.6), density=METAL)  # fmt: skip
    else:  # a button on the tank's top, or on the wall plate
        at, n = ((0, tank_front + td / 2, zr + th), Z) if variant == "button_tank" else (
            (0, yb + 0.01, zr + 0.25), -Y)  # fmt: skip
        button, collar = push_button(at, n, (0.06, 0.04), 0.004)
        asm.parts["body"].meshes += collar
        asm.add("flush_button", "button", button, parent="body", joint=JointType.PRISMATIC,
                pivot=at, axis=-n, limits=(0.0, 0.004), density=PLASTIC)  # fmt: skip
    return asm


# --- Lamp ------------------------------------------------------------------------


def _rod(p0, p1, r) -> trimesh.Trimesh:
    return cylinder(p0, p1, r, 12)


def _shade(at, direction, r, length) -> list:
    """A cone-like shade opening along ``direction`` from ``at``."""
    profile = [(0, 0), (r * 0.3, 0), (r, length), (r * 0.9, length), (0, length * 0.2)]
    return [lathe(profile, at, direction, 24)]


def lamp(rng: np.random.Generator, variant: str) -> Assembly:
    """Desk and floor lamps: revolute arms (depth up to 3) and a tilting head."""
    floor = variant == "floor_boom"
    br = rng.uniform(0.15, 0.2) if floor else rng.uniform(0.07, 0.11)
    base = lathe([(0, 0), (br, 0), (br, 0.02), (br * 0.6, 0.035), (0, 0.035)], (0, 0, 0), Z, 28)
    asm = Assembly()
    r = rng.uniform(0.006, 0.012)
    post_h = {"floor_boom": (1.0, 1.5), "tilt_head": (0.3, 0.5)}.get(variant, (0.07, 0.12))
    post_h = max(rng.uniform(*post_h), 0.035 + 2 * r + 0.015)  # the hub clears the base
    post = _rod((0, 0, 0.035), (0, 0, post_h - 2 * r - 0.003), r * 1.5)  # stops under the hub
    asm.add("base", "base", [base, post], density=STEEL)
    parent, joint_at = "base", np.array([0.0, 0.0, post_h])
    if variant in ("architect", "single_arm", "floor_boom"):
        n_arms = 2 if variant == "architect" else 1
        angles = [rng.uniform(0.9, 1.3), rng.uniform(-0.6, -0.1)] if n_arms == 2 else [
            rng.uniform(0.2, 0.5) if floor else rng.uniform(0.6, 1.1)]  # fmt: skip
        for k in range(n_arms):
            L = rng.uniform(0.7, 1.0) if floor else rng.uniform(0.28, 0.4)
            d = np.array([0.0, -np.cos(angles[k]), np.sin(angles[k])])
            end = joint_at + d * L
            hub = cylinder(joint_at - X * 0.015, joint_at + X * 0.015, r * 2, 14)
            rod_end = end - d * (2 * r + 0.003)  # clear of the next hub
            name = f"arm_{k}"
            # lower arms stay above horizontal; limits around the rest angle
            lo, hi = -min(0.5, angles[k] - 0.15) if k == 0 else -0.5, 0.5
            asm.add(name, "arm", [hub, _rod(joint_at, rod_end, r)], parent=parent,
                    joint=JointType.REVOLUTE, pivot=joint_at, axis=hinge_axis(-Y, Z),
                    limits=(lo, hi), density=STEEL)  # fmt: skip
            parent, joint_at = name, end
    tilt = rng.uniform(1.0, 1.4) if variant == "tilt_head" else rng.uniform(0.6, 1.2)
    d = np.array([0.0, -np.sin(tilt), -np.cos(tilt)])
    shade_r = rng.uniform(0.12, 0.2) if floor else rng.uniform(0.05, 0.09)
    start = joint_at + d * 0.07  # a neck keeps the shade clear of the post and arms
    head = [
        cylinder(joint_at - X * 0.015, joint_at + X * 0.015, r * 2, 14),
        _rod(joint_at, start, r),
    ]
    head += _shade(start, d, shade_r, shade_r * rng.uniform(1.0, 1.6))
    asm.add(
        "head",
        "lamp_head",
        head,
        parent=parent,
        joint=JointType.REVOLUTE,
        pivot=joint_at,
        axis=X,
        limits=(-0.5, float(np.clip(tilt - 0.75, 0.1, 0.5))),
        density=METAL,
    )
    return asm
