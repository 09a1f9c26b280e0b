"""Pictures of a run's worst cases: prediction beside truth, at rest and open.

:func:`worst_order` ranks scored objects, worst first: lowest F-score, ties
broken by highest axis error (an object without a movable part counts 0),
then by dataset order. ``evaluate_dataset(..., keep_worst=N)`` keeps the
prediction and the truth of the N first in that order, in the frame the
metrics used (the observation's), and :func:`write_worst_cases` draws each as
``worst/<rank>_<category>_<object>.png``:

- a caption band on top: rank, category and object, F-score, type accuracy
  and axis error, and which column is which;
- under it a 2x2 grid of ``size``-pixel views: prediction left, truth right;
  at rest on top, open below (every joint at the far end of its range,
  ``assetio.render.object_states(obj, 2)[-1]``, each object along its own
  joints);
- all four views from one camera (:meth:`assetio.render.PinholeCamera.oblique`)
  fitted to the union of both objects' bounds in both states, so the views
  compare pixel for pixel; parts coloured by
  :func:`assetio.render.part_colors` (each object's base grey); white
  1-pixel lines divide the views.

Characters of the category and object other than letters, digits, ``.``,
``_`` and ``-`` become ``-`` in the file name.
"""

from __future__ import annotations

import logging
import math
import re
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from assetio import ArticulatedObject, link_meshes
from assetio.render import BACKGROUND, PinholeCamera, object_states, part_colors, render

from .metrics import ObjectMetrics

if TYPE_CHECKING:
    from .runner import ObjectResult

__all__ = ["CAPTION_HEIGHT", "render_case", "worst_order", "write_worst_cases"]

log = logging.getLogger(__name__)

CAPTION_HEIGHT = 52
"""Pixels of caption above the grid: an image is (2 * size + 52) high, 2 * size wide."""


def worst_order(metrics: ObjectMetrics, index: int) -> tuple[float, float, int]:
    """Sort key, worst first: F-score up (NaN first), axis error down (NaN as 0), index up."""
    fscore = metrics.fscore if math.isfinite(metrics.fscore) else -math.inf
    axis = metrics.axis_err if math.isfinite(metrics.axis_err) else 0.0
    return (fscore, -axis, index)


def render_case(
    prediction: ArticulatedObject,
    truth: ArticulatedObject,
    size: int = 256,
    colors: tuple[dict, dict] | None = None,
) -> np.ndarray:
    """(2 * size, 2 * size, 3) uint8: prediction | truth, at rest (top) and open (bottom).

    ``colors``: (prediction's, truth's) RGB in [0, 1] per link name; default
    :func:`assetio.render.part_colors` of each.
    """
    objects = (prediction, truth)
    posed = [[link_meshes(obj, q) for q in (None, object_states(obj, 2)[-1])] for obj in objects]
    corners = np.vstack(
        [m.bounds for states in posed for meshes in states for m in meshes.values()]
    )
    camera = PinholeCamera.oblique(np.array([corners.min(0), corners.max(0)]), size)
    grid = np.empty((2 * size, 2 * size, 3), dtype=np.uint8)
    for col, (obj, states) in enumerate(zip(objects, posed, strict=True)):
        tint = part_colors(obj) if colors is None else colors[col]
        for row, meshes in enumerate(states):
            if meshes:
                tile, _ = render(list(meshes.values()), [tint[n] for n in meshes], camera)
            else:  # no link has a mesh: nothing to see
                tile = np.full((size, size, 3), np.round(np.multiply(BACKGROUND, 255)))
            grid[row * size : (row + 1) * size, col * size : (col + 1) * size] = tile
    return grid


def _fmt(value: float, digits: int) -> str:
    return f"{value:.{digits}f}" if math.isfinite(value) else "–"


def _caption(rank: int, result: ObjectResult) -> tuple[str, str]:
    m = result.metrics
    return (
        f"#{rank}  {result.category or '-'} / {result.name}",
        f"F {_fmt(m.fscore, 3)}   type acc {_fmt(m.type_acc, 2)}   "
        f"axis err {_fmt(m.axis_err, 3)} rad",
    )


def _file_part(text: str | None) -> str:
    return re.sub(r"[^A-Za-z0-9._-]+", "-", text or "none").strip("-.") or "none"


def write_worst_cases(
    out: str | Path, results: Sequence[ObjectResult], size: int = 256
) -> list[dict]:
    """Draw every result that carries its prediction and truth, worst first (module doc).

    PNGs left in ``out/worst/`` by an earlier run are removed first.

    Returns one record per image, worst first: ``rank``, ``name``,
    ``category``, ``image`` (relative to ``out``), ``fscore``, ``type_acc``,
    ``axis_err``.
    """
    from PIL import Image, ImageDraw, ImageFont

    folder = Path(out) / "worst"
    for stale in folder.glob("*.png"):  # an earlier run's pictures would mislead
        stale.unlink()
    cases = sorted(
        (i for i, r in enumerate(results) if r.prediction is not None and r.ok),
        key=lambda i: worst_order(results[i].metrics, i),
    )
    if not cases:
        return []
    folder.mkdir(parents=True, exist_ok=True)
    font = ImageFont.load_default(size=13)
    width = len(str(len(cases)))
    records = []
    for rank, i in enumerate(cases, start=1):
        r = results[i]
        grid = render_case(r.prediction, r.truth, size)
        image = Image.new("RGB", (2 * size, 2 * size + CAPTION_HEIGHT), "white")
        image.paste(Image.fromarray(grid), (0, CAPTION_HEIGHT))
        draw = ImageDraw.Draw(image)
        for line, text in enumerate(_caption(rank, r)):
            draw.text((4, 2 + 16 * line), text, fill=(20, 20, 20), font=font)
        draw.text((4, 34), "prediction (top: rest, bottom: open)", fill=(90, 90, 90), font=font)
        draw.text((size + 4, 34), "truth", fill=(90, 90, 90), font=font)
        draw.line([(size, CAPTION_HEIGHT), (size, 2 * size + CAPTION_HEIGHT)], fill="white")
        draw.line([(0, CAPTION_HEIGHT + size), (2 * size, CAPTION_HEIGHT + size)], fill="white")
        name = f"{rank:0{width}d}_{_file_part(r.category)}_{_file_part(r.name)}.png"
        image.save(folder / name)
        log.info("wrote %s", folder / name)
        records.append(
            {
                "rank": rank,
                "name": r.name,
                "category": r.category,
                "image": f"worst/{name}",
                "fscore": r.metrics.fscore,
                "type_acc": r.metrics.type_acc,
                "axis_err": r.metrics.axis_err,
            }
        )
    return records
