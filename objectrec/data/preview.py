"""Headless previews: a contact sheet of objects at rest and fully open.

The renderer is a small software one, so it needs no GPU, display or OpenGL:
each part's surface is sampled densely, the samples are projected
orthographically, a z-buffer keeps the nearest per pixel, and a Lambert term
with the sample's face normal shades it. Pillow writes the PNG and the
captions.
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
import trimesh

from assetio import ArticulatedObject, JointType, link_meshes

__all__ = ["Camera", "contact_sheet", "open_configuration", "render_object", "render_parts"]

log = logging.getLogger(__name__)

_PALETTE = np.array(
    [
        (0.72, 0.72, 0.74),  # the root: neutral grey
        (0.89, 0.35, 0.24),
        (0.23, 0.53, 0.82),
        (0.30, 0.69, 0.36),
        (0.95, 0.70, 0.18),
        (0.60, 0.36, 0.75),
        (0.12, 0.70, 0.72),
        (0.85, 0.42, 0.62),
        (0.55, 0.45, 0.30),
    ]
)


@dataclass(frozen=True)
class Camera:
    """An orthographic view of the canonical frame.

    Attributes:
        azimuth: degrees about +Z from the front (-Y); positive turns towards +X.
        elevation: degrees above the horizon.
        extent: half the width of the view, in object units.
        centre: (3,) the point at the middle of the view.
    """

    azimuth: float = 35.0
    elevation: float = 25.0
    extent: float = 0.85
    centre: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def fit(self, points: np.ndarray, margin: float = 1.06) -> Camera:
        """The same view direction, centred on and framing ``points`` (N, 3)."""
        right, up, _ = self.basis()
        lo, hi = points.min(axis=0), points.max(axis=0)
        centre = (lo + hi) / 2.0
        d = points - centre
        extent = margin * max(np.abs(d @ right).max(), np.abs(d @ up).max(), 1e-6)
        return replace(self, extent=float(extent), centre=tuple(float(c) for c in centre))

    def basis(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(right, up, towards-the-camera) unit vectors."""
        az, el = np.radians(self.azimuth), np.radians(self.elevation)
        back = np.array([np.sin(az) * np.cos(el), -np.cos(az) * np.cos(el), np.sin(el)])
        right = np.cross([0.0, 0.0, 1.0], back)
        right /= np.linalg.norm(right)
        return right, np.cross(back, right), back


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


def render_parts(
    meshes: Sequence[trimesh.Trimesh],
    colors: Sequence[Sequence[float]],
    size: int = 256,
    camera: Camera | None = None,
    seed: int = 0,
) -> np.ndarray:
    """(size, size, 3) uint8 image of ``meshes``, each in its colour, on white."""
    cam = camera or Camera()
    right, up, back = cam.basis()
    rng = np.random.default_rng(seed)
    pixel = 2.0 * cam.extent / size
    points, normals, rgb = [], [], []
    for mesh, color in zip(meshes, colors, strict=True):
        count = int(np.clip(mesh.area / pixel**2 * 3.0, 1000, 600_000))
        p, f = trimesh.sample.sample_surface(mesh, count, seed=rng)
        points.append(p)
        normals.append(mesh.face_normals[f])
        rgb.append(np.broadcast_to(np.asarray(color, dtype=float), (len(p), 3)))
    p, n, c = np.concatenate(points), np.concatenate(normals), np.concatenate(rgb)

    n = np.where((n @ back)[:, None] < 0, -n, n)  # two-sided: face the camera
    light = back + 0.6 * up - 0.3 * right
    light /= np.linalg.norm(light)
    shade = 0.35 + 0.65 * np.clip(n @ light, 0.0, 1.0)
    color = c * shade[:, None]

    p = p - np.asarray(cam.centre)
    col = np.floor((p @ right + cam.extent) / pixel).astype(np.int64)
    row = np.floor((cam.extent - p @ up) / pixel).astype(np.int64)
    depth = -(p @ back)
    # each sample covers 2x2 pixels, so that the splats close the holes between them
    row = np.concatenate([row, row, row + 1, row + 1])
    col = np.concatenate([col, col + 1, col, col + 1])
    depth, color = np.tile(depth, 4), np.tile(color, (4, 1))
    inside = (row >= 0) & (row < size) & (col >= 0) & (col < size)
    pix, depth, color = row[inside] * size + col[inside], depth[inside], color[inside]
    order = np.lexsort((depth, pix))  # by pixel, nearest first
    nearest = order[np.r_[True, np.diff(pix[order]) != 0]]
    image = np.ones((size * size, 3))
    image[pix[nearest]] = color[nearest]
    return (image.reshape(size, size, 3) * 255).round().astype(np.uint8)


def render_object(
    obj: ArticulatedObject,
    q: dict[str, float] | None = None,
    size: int = 256,
    camera: Camera | None = None,
) -> np.ndarray:
    """(size, size, 3) uint8 image of ``obj`` at configuration ``q``, coloured by part.

    The object is drawn in its own frame; pass a canonical object (longest
    side 1, centred) for the default camera to frame it.
    """
    meshes = link_meshes(obj, q)
    colour = _part_colours(obj)
    colors = [_PALETTE[colour[name]] for name in meshes]
    return render_parts(list(meshes.values()), colors, size=size, camera=camera)


def _part_colours(obj: ArticulatedObject) -> dict[str, int]:
    """Palette index per link: 0 (grey) for links rigidly fixed to the root, such as
    a PartNet body under a mesh-less ``base``; the moving links take the other colours
    in turn."""
    out = {obj.root.name: 0}
    moving = 0
    for joint in obj.ordered_joints:
        if not joint.type.movable and out[joint.parent] == 0:
            out[joint.child] = 0
        else:
            out[joint.child] = 1 + moving % (len(_PALETTE) - 1)
            moving += 1
    return out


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
        states = (None, open_configuration(obj))
        corners = [
            trimesh.bounds.corners(m.bounds) for q in states for m in link_meshes(obj, q).values()
        ]
        camera = Camera().fit(np.concatenate(corners))
        for j, q in enumerate(states):
            tile = Image.fromarray(render_object(obj, q, size=size, camera=camera))
            sheet.paste(tile, (x0 + j * (size + gap), y0))
        draw.rectangle([x0, y0, x0 + cell_w - 1, y0 + size - 1], outline=(200, 200, 200))
        draw.text((x0 + 2, y0 + size + 3), captions[k][: cell_w // 6], fill=(20, 20, 20))
        if progress is not None:
            progress(k + 1, len(objects))
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    sheet.save(path)
    log.info("wrote %s (%d objects)", path, len(objects))
    return path
