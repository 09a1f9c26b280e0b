"""Shared building blocks of the procedural generators.

Every generator builds its object *in metres, in the object frame, at the rest
state*: each piece of geometry is made where it sits in the world, and each
moving part names its pivot and axis in that same frame. :class:`Assembly`
turns that into an :class:`~assetio.ArticulatedObject` (link frames are
translations to the pivots, so joint axes stay world-aligned), and
:func:`normalise` moves it into the canonical frame of DESIGN.md.

Conventions: +Z up, the front faces -Y, "left" is -X as seen from the front.
A hinge's axis is ``cross(u, n)``, with ``u`` the direction from the hinge line
into the leaf and ``n`` the direction the leaf leaves in: positive q then
opens the leaf outwards (:func:`hinge_axis`).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np
import trimesh

from assetio import DEFAULT_DENSITY, ArticulatedObject, Joint, JointType, Link, scale_object
from assetio.kinematics import articulate
from assetio.transforms import make_transform, rotation_to

__all__ = [
    "Assembly",
    "bar_handle",
    "box",
    "cylinder",
    "front_leaf",
    "hinge_axis",
    "knob",
    "lathe",
    "normalise",
    "open_box",
    "push_button",
    "recessed_front",
    "ring",
    "rounded_box",
    "spread",
    "tab_pull",
]

X, Y, Z = np.eye(3)

WOOD = 650.0
"""kg/m^3, solid wood / MDF panels."""
METAL = 2700.0
"""kg/m^3, aluminium: handles, hinges, appliance trim."""
STEEL = 7800.0
PLASTIC = 1100.0
GLASS = 2500.0
SHEET = 900.0
"""kg/m^3 of an appliance wall modelled as a solid slab (sheet metal + foam)."""


PROPORTION_SPREAD = 1.25
"""How much wider than a category's usual range its main dimensions are drawn: a
size whose usual range is [lo, hi] m is drawn from [lo / 1.25, hi * 1.25], each
dimension on its own, so an aspect ratio reaches 1.25² = 1.56 times past its
usual extremes (a squat oven, a tall narrow cabinet) and no real object is
outside the training distribution by its proportions alone."""


def spread(rng: np.random.Generator, lo: float, hi: float) -> float:
    """A size drawn from ``[lo, hi]`` widened by :data:`PROPORTION_SPREAD` (one draw)."""
    return float(rng.uniform(lo / PROPORTION_SPREAD, hi * PROPORTION_SPREAD))


# --- primitives -------------------------------------------------------------


def box(lo, hi) -> trimesh.Trimesh:
    """Axis-aligned box between corners ``lo`` and ``hi`` (3,), any order."""
    lo, hi = np.asarray(lo, dtype=float), np.asarray(hi, dtype=float)
    return trimesh.creation.box(bounds=np.stack([np.minimum(lo, hi), np.maximum(lo, hi)]))


def open_box(x0, x1, y0, y1, z0, z1, t: float = 0.012) -> list[trimesh.Trimesh]:
    """Bottom and four walls of an open-top box (abutting, watertight): drawers, bins, trays."""
    return [
        box((x0, y0, z0), (x1, y1, z0 + t)),
        box((x0, y0, z0 + t), (x0 + t, y1, z1)),
        box((x1 - t, y0, z0 + t), (x1, y1, z1)),
        box((x0 + t, y0, z0 + t), (x1 - t, y0 + t, z1)),
        box((x0 + t, y1 - t, z0 + t), (x1 - t, y1, z1)),
    ]


def _octant_directions(segments: int) -> np.ndarray:
    """Unit directions covering the (+,+,+) octant, ``segments`` steps per edge."""
    dirs = [(i, j, segments - i - j) for i in range(segments + 1) for j in range(segments + 1 - i)]
    dirs = np.asarray(dirs, dtype=float)
    return dirs / np.linalg.norm(dirs, axis=1, keepdims=True)


_CORNER_DIRS = {s: _octant_directions(s) for s in (1, 2, 3)}
_SIGNS = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], float)


def rounded_box(lo, hi, radius: float, segments: int = 2) -> trimesh.Trimesh:
    """Box between ``lo`` and ``hi`` with edges rounded to ``radius``.

    ``segments`` = 1 gives a chamfer. The radius is clipped to just under half
    the smallest side; a watertight convex hull of corner spheres.
    """
    lo, hi = np.minimum(lo, hi), np.maximum(lo, hi)
    half = (hi - lo) / 2
    r = min(float(radius), 0.49 * float(half.min()))
    if r <= 1e-5:
        return box(lo, hi)
    centre = (lo + hi) / 2
    inner = half - r
    dirs = _CORNER_DIRS[segments]
    pts = [centre + s * inner + r * s * dirs for s in _SIGNS]
    return trimesh.convex.convex_hull(np.concatenate(pts))


def cylinder(p0, p1, radius: float, sections: int = 20) -> trimesh.Trimesh:
    """Solid cylinder from point ``p0`` to point ``p1``."""
    return trimesh.creation.cylinder(
        radius=radius, segment=np.array([p0, p1], dtype=float), sections=sections
    )


def ring(p0, p1, r_in: float, r_out: float, sections: int = 24) -> trimesh.Trimesh:
    """Thick ring (annulus) from ``p0`` to ``p1`` along its axis."""
    return trimesh.creation.annulus(
        r_min=r_in, r_max=r_out, segment=np.array([p0, p1], dtype=float), sections=sections
    )


def lathe(profile, base=(0.0, 0.0, 0.0), axis=Z, sections: int = 24) -> trimesh.Trimesh:
    """Solid of revolution of a 2D ``profile`` [(r, h), ...] about ``axis``.

    The profile runs outwards from the axis and back to it, counter-clockwise
    in the (r, h) plane (start and end at r = 0), so the solid is closed.
    ``base`` is the point of the axis at h = 0.
    """
    mesh = trimesh.creation.revolve(np.asarray(profile, dtype=float), sections=sections)
    T = make_transform(rotation_to(axis, Z), base)
    return mesh.apply_transform(T)


# --- handles and knobs ----------------------------------------------------------


def bar_handle(
    at, normal, along, length: float, standoff: float = 0.03, radius: float = 0.006
) -> list[trimesh.Trimesh]:
    """A bar pull on a surface: two posts and a grip bar.

    ``at`` (3,) is the centre of the handle on the surface; ``normal`` points
    out of the surface; ``along`` is the bar's direction.
    """
    at, n, a = (np.asarray(v, dtype=float) for v in (at, normal, along))
    half = a * (length / 2 - radius * 1.5)
    bar_at = at + n * standoff
    pieces = [cylinder(bar_at - a * length / 2, bar_at + a * length / 2, radius, sections=12)]
    for end in (-half, half):
        pieces.append(cylinder(at + end, at + end + n * (standoff - radius), radius * 0.8, 10))
    return pieces


def knob(at, normal, radius: float = 0.015, height: float = 0.025) -> list[trimesh.Trimesh]:
    """A round pull knob: a neck and a cap, on a surface at ``at``."""
    at, n = np.asarray(at, dtype=float), np.asarray(normal, dtype=float)
    neck = height * 0.55
    return [
        cylinder(at, at + n * neck, radius * 0.45, sections=12),
        cylinder(at + n * neck, at + n * height, radius, sections=20),
    ]


def tab_pull(x: float, z_top: float, y_front: float, length: float) -> list[trimesh.Trimesh]:
    """A lip pull on a front face (normal -Y): a plate along the top edge and a drop lip."""
    t, depth, drop = 0.003, 0.022, 0.014
    x0, x1 = x - length / 2, x + length / 2
    return [
        box((x0, y_front - depth, z_top - t), (x1, y_front, z_top)),
        box((x0, y_front - depth, z_top - drop), (x1, y_front - depth + t, z_top - t)),
    ]


def recessed_front(lo, hi, hole_lo, hole_hi, recess: float) -> list[trimesh.Trimesh]:
    """A front panel (normal -Y) with a rectangular recessed pull cut in it.

    ``lo``/``hi`` bound the panel; ``hole_lo``/``hole_hi`` (x, z) bound the
    recess, ``recess`` m deep from the front face. Five abutting boxes, so the
    result is watertight.
    """
    (x0, y0, z0), (x1, y1, z1) = np.minimum(lo, hi), np.maximum(lo, hi)
    (hx0, hz0), (hx1, hz1) = hole_lo, hole_hi
    return [
        box((x0, y0, z0), (x1, y1, hz0)),
        box((x0, y0, hz1), (x1, y1, z1)),
        box((x0, y0, hz0), (hx0, y1, hz1)),
        box((hx1, y0, hz0), (x1, y1, hz1)),
        box((hx0, y0 + recess, hz0), (hx1, y1, hz1)),
    ]


def push_button(at, normal, size, travel: float) -> tuple[list, list]:
    """A push button standing in a collar on a surface; returns (button, collar) meshes.

    ``at`` is the button's centre on the surface, ``normal`` (an axis
    direction) points out of it, ``size`` (w, h) spans the two other axes.
    The collar (fixed, to add to the surface's link) is ``travel`` + 2 mm
    tall, so the pressed button stops short of the surface.
    """
    at, n = np.asarray(at, dtype=float), np.asarray(normal, dtype=float)
    t1, t2 = (X, Z) if abs(n[1]) > 0.5 else (X, Y) if abs(n[2]) > 0.5 else (Y, Z)
    half = t1 * size[0] / 2 + t2 * size[1] / 2
    lift = travel + 0.002
    button = box(at + n * lift - half, at + n * (lift + 0.004) + half)
    rim, wall = lift + 0.002, 0.0015
    outer = (t1 * (size[0] / 2 + 0.0005 + wall), t2 * (size[1] / 2 + 0.0005 + wall))
    inner = (t1 * (size[0] / 2 + 0.0005), t2 * (size[1] / 2 + 0.0005))
    collar = [
        box(at - outer[0] - outer[1], at + outer[0] - inner[1] + n * rim),
        box(at - outer[0] + inner[1], at + outer[0] + outer[1] + n * rim),
        box(at - outer[0] - inner[1], at - inner[0] + inner[1] + n * rim),
        box(at + inner[0] - inner[1], at + outer[0] + inner[1] + n * rim),
    ]
    return [button], collar


# --- hinged leaves ----------------------------------------------------------------


def hinge_axis(u, n) -> np.ndarray:
    """Axis of a hinge whose leaf extends along ``u`` and opens towards ``n``."""
    axis = np.cross(np.asarray(u, dtype=float), np.asarray(n, dtype=float))
    return axis / np.linalg.norm(axis)


_FRONT_HINGES = {
    "left": (X, lambda x0, x1, z0, z1: (x0, (z0 + z1) / 2)),
    "right": (-X, lambda x0, x1, z0, z1: (x1, (z0 + z1) / 2)),
    "bottom": (Z, lambda x0, x1, z0, z1: ((x0 + x1) / 2, z0)),
    "top": (-Z, lambda x0, x1, z0, z1: ((x0 + x1) / 2, z1)),
}


@dataclass(frozen=True)
class Leaf:
    """A front leaf (door) before it becomes a link.

    Attributes:
        meshes: the slab (and what the caller adds) in the object frame.
        pivot: (3,) a point of the hinge line, on the leaf's outer face.
        axis: (3,) hinge direction; positive angles open the leaf outwards.
        free_edge: (3,) centre of the edge opposite the hinge, outer face.
        inward: (3,) unit vector from the free edge towards the hinge.
    """

    meshes: list
    pivot: np.ndarray
    axis: np.ndarray
    free_edge: np.ndarray
    inward: np.ndarray


def front_leaf(
    x0: float,
    x1: float,
    z0: float,
    z1: float,
    y_back: float,
    thickness: float,
    hinge: str,
    bevel: float = 0.0,
) -> Leaf:
    """A door leaf facing -Y between ``x0..x1``, ``z0..z1``, its back at ``y_back``.

    ``hinge`` is "left", "right", "bottom" or "top" (seen from the front). The
    pivot is on the outer (front) face at the hinge edge, so a leaf turned by
    any angle in [0, pi] stays in front of the plane ``y = y_back``.
    """
    u, pivot_xz = _FRONT_HINGES[hinge]
    y_front = y_back - thickness
    lo, hi = (x0, y_front, z0), (x1, y_back, z1)
    slab = rounded_box(lo, hi, bevel, 1) if bevel > 0 else box(lo, hi)
    px, pz = pivot_xz(x0, x1, z0, z1)
    pivot = np.array([px, y_front, pz])
    span = (x1 - x0) if hinge in ("left", "right") else (z1 - z0)
    free = pivot + u * span
    return Leaf([slab], pivot, hinge_axis(u, -Y), free, -u)


# --- assembling the tree ----------------------------------------------------------


@dataclass
class _Part:
    name: str
    label: str
    meshes: list
    parent: str | None
    joint: JointType
    pivot: np.ndarray
    axis: np.ndarray
    limits: tuple[float, float] | None
    density: float


@dataclass
class Assembly:
    """Links and joints collected in the object frame at rest; see the module doc."""

    parts: dict[str, _Part] = field(default_factory=dict)

    def add(
        self,
        name: str,
        label: str,
        meshes,
        *,
        parent: str | None = None,
        joint: JointType = JointType.FIXED,
        pivot=None,
        axis=Z,
        limits: tuple[float, float] | None = None,
        density: float = DEFAULT_DENSITY,
    ) -> str:
        """Add a link; the first one added is the root. Returns ``name``.

        ``pivot`` (3,) is where the link frame and joint sit (a point on a
        revolute axis); by default the centre of the part's bounds. ``axis``
        is in the object frame.
        """
        meshes = [meshes] if isinstance(meshes, trimesh.Trimesh) else list(meshes)
        if self.parts and parent is None:
            raise ValueError(f"part {name!r}: every part but the root needs a parent")
        if pivot is None and not meshes:
            raise ValueError(f"part {name!r}: a part without geometry needs a pivot")
        if pivot is None:
            lo, hi = _bounds(meshes)
            pivot = (lo + hi) / 2
        if joint in (JointType.FIXED, JointType.CONTINUOUS):
            limits = None
        else:
            limits = (float(limits[0]), float(limits[1]))
        self.parts[name] = _Part(
            name,
            label,
            meshes,
            parent,
            JointType(joint),
            np.asarray(pivot, dtype=float),
            np.asarray(axis, dtype=float),
            limits,
            float(density),
        )
        return name

    def build(self, name: str, category: str) -> ArticulatedObject:
        """The metric :class:`ArticulatedObject`; the root frame is the object frame."""
        parts = list(self.parts.values())
        root = parts[0]
        links, joints = [], []
        for part in parts:
            frame = np.zeros(3) if part is root else part.pivot
            mesh = None  # a helper link between two joints has no geometry
            if part.meshes:
                mesh = trimesh.util.concatenate(part.meshes).apply_translation(-frame)
            links.append(Link(part.name, mesh, label=part.label, density=part.density))
            if part is root:
                continue
            parent = self.parts[part.parent]
            parent_frame = np.zeros(3) if parent is root else parent.pivot
            joints.append(
                Joint(
                    f"{part.name}_joint",
                    part.joint,
                    part.parent,
                    part.name,
                    origin=make_transform(translation=part.pivot - parent_frame),
                    axis=part.axis,
                    limits=part.limits,
                )
            )
        return ArticulatedObject(name, tuple(links), tuple(joints), category=category)


def _bounds(meshes) -> tuple[np.ndarray, np.ndarray]:
    lo = np.min([m.bounds[0] for m in meshes], axis=0)
    hi = np.max([m.bounds[1] for m in meshes], axis=0)
    return lo, hi


def normalise(obj: ArticulatedObject, metadata: dict) -> ArticulatedObject:
    """``obj`` (metres) in the canonical frame: centred, longest side 1, +Z up.

    The root frame moves to the rest state's bounding-box centre (the root
    mesh and the origins of the root's joints shift with it), then
    :func:`assetio.scale_object` bakes the scale. ``metadata`` gains
    ``size_m`` (the real extents, m) and ``scale_m`` (metres per canonical
    unit: ``scale_object(result, scale_m)`` gives the object back in metres).
    """
    lo, hi = articulate(obj).bounds
    centre, extents = (lo + hi) / 2, hi - lo
    longest = float(extents.max())
    links = []
    for link in obj.links:
        if link.name == obj.root.name:
            link = replace(link, mesh=link.mesh.copy().apply_translation(-centre))
        links.append(link)
    joints = []
    for joint in obj.joints:
        if joint.parent == obj.root.name:
            joint = replace(joint, origin=make_transform(translation=-centre) @ joint.origin)
        joints.append(joint)
    meta = {**metadata, "size_m": tuple(float(e) for e in extents), "scale_m": longest}
    shifted = replace(obj, links=tuple(links), joints=tuple(joints), metadata=meta)
    return scale_object(shifted, 1.0 / longest)
