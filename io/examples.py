"""Small hand-built articulated objects, in metres, for examples and tests.

Frame: +Z up, the front faces -Y, origin at the bottom centre (so an object
placed at z = 0 stands on the floor).
"""

from __future__ import annotations

import numpy as np
import trimesh

from .model import ArticulatedObject, Joint, JointType, Link
from .transforms import make_transform

__all__ = ["cabinet", "door_with_handle", "laptop"]


def _box(extents, centre) -> trimesh.Trimesh:
    return trimesh.creation.box(extents=extents, transform=make_transform(translation=centre))


def _union(*boxes) -> trimesh.Trimesh:
    return trimesh.util.concatenate(boxes)


def _open_box(
    width, depth, height, wall, centre=(0.0, 0.0, 0.0), open_side="-y"
) -> trimesh.Trimesh:
    """Five panels of a box with one open side, abutting, so the result is watertight."""
    cx, cy, cz = centre
    w, d, h, t = width, depth, height, wall
    panels = [
        _box((w, d, t), (cx, cy, cz - h / 2 + t / 2)),  # bottom
        _box((t, d, h - 2 * t), (cx - w / 2 + t / 2, cy, cz)),  # left
        _box((t, d, h - 2 * t), (cx + w / 2 - t / 2, cy, cz)),  # right
    ]
    if open_side == "-y":
        panels += [
            _box((w, d, t), (cx, cy, cz + h / 2 - t / 2)),  # top
            _box((w - 2 * t, t, h - 2 * t), (cx, cy + d / 2 - t / 2, cz)),  # back
        ]
    else:  # open at the top: a drawer
        panels += [
            _box((w - 2 * t, t, h - t), (cx, cy + d / 2 - t / 2, cz + t / 2)),  # back
            _box((w - 2 * t, t, h - t), (cx, cy - d / 2 + t / 2, cz + t / 2)),  # front wall
        ]
    return _union(*panels)


def cabinet(width=0.8, depth=0.5, height=1.0, name="cabinet") -> ArticulatedObject:
    """A cabinet: two hinged doors above, two drawers below.

    Left door turns about its left edge, right door about its right edge,
    both opening outwards up to 90 degrees; drawers slide out along -Y by up to
    70% of the depth.
    """
    t, gap = 0.02, 0.004
    body = _open_box(width, depth, height, t, centre=(0.0, 0.0, height / 2))
    shelf_z = height * 0.45
    body = _union(
        body,
        _box((width - 2 * t, depth - t, t), (0.0, t / 2, shelf_z)),
        _box((width - 2 * t, depth - t, t), (0.0, t / 2, shelf_z / 2)),
    )
    links = [Link("body", body, label="body")]
    joints = []

    door_h = height - shelf_z - t / 2 - t - 2 * gap
    door_w = width / 2 - gap * 1.5
    door_zc = (shelf_z + height - t) / 2 + t / 4
    for side, sign in (("left", -1.0), ("right", 1.0)):
        hinge = np.array([sign * width / 2, -depth / 2 - t / 2, door_zc])
        # the leaf extends from the hinge towards the middle; its frame sits on the hinge
        leaf = _box((door_w, t, door_h), (-sign * (door_w / 2 + gap), 0.0, 0.0))
        handle = _box((0.015, 0.03, 0.12), (-sign * (door_w - 0.05), -t / 2 - 0.015, 0.0))
        links.append(Link(f"door_{side}", _union(leaf, handle), label="door"))
        joints.append(
            Joint(
                f"door_{side}_hinge",
                JointType.REVOLUTE,
                "body",
                f"door_{side}",
                origin=make_transform(translation=hinge),
                axis=(0.0, 0.0, sign),
                limits=(0.0, np.pi / 2),
            )
        )

    drawer_h = shelf_z / 2 - t - 2 * gap
    for k, zc in enumerate(
        (t + (shelf_z / 2 - t) / 2, shelf_z / 2 + t / 2 + (shelf_z / 2 - t) / 2)
    ):
        box = _open_box(
            width - 2 * t - 2 * gap, depth - 2 * t, drawer_h - 0.01, 0.012, open_side="+z"
        )
        front = _box((width - 2 * gap, t, drawer_h), (0.0, -(depth - 2 * t) / 2 - t / 2, 0.005))
        pull = _box((0.16, 0.025, 0.02), (0.0, -(depth - 2 * t) / 2 - t - 0.0125, 0.005))
        links.append(Link(f"drawer_{k}", _union(box, front, pull), label="drawer"))
        joints.append(
            Joint(
                f"drawer_{k}_slide",
                JointType.PRISMATIC,
                "body",
                f"drawer_{k}",
                origin=make_transform(translation=(0.0, t / 2, zc)),
                axis=(0.0, -1.0, 0.0),
                limits=(0.0, 0.7 * depth),
            )
        )
    return ArticulatedObject(name, tuple(links), tuple(joints), category="StorageFurniture")


def laptop(width=0.34, depth=0.24, name="laptop") -> ArticulatedObject:
    """A laptop, closed at rest; the lid opens about the back edge up to 120 degrees."""
    t = 0.012
    base = _union(
        _box((width, depth, t), (0.0, 0.0, t / 2)),
        _box((width * 0.8, depth * 0.4, 0.002), (0.0, 0.03, t + 0.001)),  # keyboard
    )
    lid = _box((width, depth, t * 0.6), (0.0, -depth / 2, t * 0.3 + 0.002))
    hinge = make_transform(translation=(0.0, depth / 2, t))
    return ArticulatedObject(
        name,
        (
            Link("base", base, label="base", density=1200.0),
            Link("lid", lid, label="lid", density=1200.0),
        ),
        (
            Joint(
                "lid_hinge", JointType.REVOLUTE, "base", "lid", hinge, (-1.0, 0.0, 0.0), (0.0, 2.1)
            ),
        ),
        category="Laptop",
    )


def door_with_handle(width=0.9, height=2.0, name="door") -> ArticulatedObject:
    """A door leaf in a frame with a lever handle on the leaf: a chain of depth 2."""
    t, f = 0.04, 0.06
    frame = _union(
        _box((f, 0.1, height + f), (-width / 2 - f / 2, 0.0, (height + f) / 2)),
        _box((f, 0.1, height + f), (width / 2 + f / 2, 0.0, (height + f) / 2)),
        _box((width, 0.1, f), (0.0, 0.0, height + f / 2)),
    )
    leaf = _box((width - 0.01, t, height - 0.01), (width / 2, 0.0, 0.0))
    lever = _union(  # points back towards the hinge, as door levers do
        _box((0.02, 0.05, 0.02), (0.0, -0.025, 0.0)),
        _box((0.13, 0.02, 0.02), (-0.055, -0.06, 0.0)),
    )
    hinge = make_transform(translation=(-width / 2, 0.0, height / 2))
    handle_at = make_transform(translation=(width - 0.1, -t / 2, -0.05))
    return ArticulatedObject(
        name,
        (
            Link("frame", frame, label="frame"),
            Link("leaf", leaf, label="door"),
            Link("handle", lever, label="handle", density=7800.0),
        ),
        (
            Joint(
                "leaf_hinge",
                JointType.REVOLUTE,
                "frame",
                "leaf",
                hinge,
                (0.0, 0.0, -1.0),
                (0.0, 1.7),
            ),
            Joint(
                "handle_turn",
                JointType.REVOLUTE,
                "leaf",
                "handle",
                handle_at,
                (0.0, 1.0, 0.0),
                (0.0, 0.8),
            ),
        ),
        category="Door",
    )
