"""Headless previews: a contact sheet of objects at rest and fully open.

Each object is drawn by :mod:`assetio.render` (ray casting with trimesh, so
no GPU, display or OpenGL): one oblique camera per object, fitted to its
bounds at rest and open so that the two views compare pixel for pixel, each
moving part in its own colour and what is fixed to the root grey
(:func:`assetio.render.part_colors`). Pillow lays out the sheet and writes
the captions.
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np

from assetio import ArticulatedObject, JointType, link_meshes
from assetio.render import PinholeCamera, part_colors, render

__all__ = ["contact_sheet", "open_configuration"]

log = logging.getLogger(__name__)


def open_configuration(obj: ArticulatedObject) -> dict[str, float]:
    """Each movable joint at the end of its range farthest from rest.

    That is the upper limit unless it is 0 (a range like [-1, 0]); a
    continuous joint is turned a quarter turn.
    """
    q = {}
    for joint in obj.movable_joints:
        if joint.type is JointType.CONTINUOUS:
            q[joint.name] = np.pi / 2
        else:
            lower, upper = joint.limits
            q[joint.name] = upper if abs(upper) >= abs(lower) else lower
    return q


def _rest_and_open(obj: ArticulatedObject, size: int) -> list[np.ndarray]:
    """(size, size, 3) uint8 views of ``obj`` at rest and at :func:`open_configuration`."""
    posed = [link_meshes(obj, q) for q in (None, open_configuration(obj))]
    corners = np.vstack([m.bounds for meshes in posed for m in meshes.values()])
    camera = PinholeCamera.oblique(np.array([corners.min(0), corners.max(0)]), size)
    colors = part_colors(obj)
    return [render(list(m.values()), [colors[n] for n in m], camera)[0] for m in posed]


def contact_sheet(
    objects: Sequence[ArticulatedObject],
    path: str | Path,
    captions: Sequence[str] | None = None,
    size: int = 224,
    columns: int = 3,
    progress: Callable[[int, int], None] | None = None,
) -> Path:
    """Write a PNG of every object at rest (left) and fully open (right).

    ``progress(done, total)`` is called after each object.
    """
    try:
        from PIL import Image, ImageDraw
    except ImportError as e:
        raise ImportError("the contact sheet needs Pillow: pip install pillow") from e
    if not objects:
        raise ValueError("contact_sheet: no objects")
    captions = list(captions) if captions is not None else [o.name for o in objects]
    text_h, gap = 18, 6
    cell_w, cell_h = 2 * size + gap, size + text_h
    columns = max(1, min(columns, len(objects)))
    rows = (len(objects) + columns - 1) // columns
    sheet = Image.new("RGB", (columns * (cell_w + gap) + gap, rows * (cell_h + gap) + gap), "white")
    draw = ImageDraw.Draw(sheet)
    for k, obj in enumerate(objects):
        x0 = gap + (k % columns) * (cell_w + gap)
        y0 = gap + (k // columns) * (cell_h + gap)
        for j, view in enumerate(_rest_and_open(obj, size)):
            sheet.paste(Image.fromarray(view), (x0 + j * (size + gap), y0))
        draw.rectangle([x0, y0, x0 + cell_w - 1, y0 + size - 1], outline=(200, 200, 200))
        draw.text((x0 + 2, y0 + size + 3), captions[k][: cell_w // 6], fill=(20, 20, 20))
        if progress is not None:
            progress(k + 1, len(objects))
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    sheet.save(path)
    log.info("wrote %s (%d objects)", path, len(objects))
    return path
