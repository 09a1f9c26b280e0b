"""The robustness grid: one reconstructor under every mesher and yaw.

``objectrec eval --grid`` runs a full evaluation per cell (each mesher of
:data:`objectrec.data.meshers.MESHERS` at each yaw of :data:`GRID_YAWS`),
writes every cell's usual files to ``<out>/<mesher>_yaw<deg>/`` and, with
:func:`write_grid`, one ``robustness.md`` (a row per cell: F, type %, axis,
pivot, mIoU, missed / spurious, and the spread between best and worst
cells), ``robustness.json`` and ``robustness.png`` (a heat map per figure)
under ``<out>``.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from objectrec.data.meshers import MESHERS

from .report import _fmt, _json_safe

__all__ = ["GRID_YAWS", "cell_dir", "cell_figures", "grid_markdown", "write_grid"]

GRID_YAWS = (0.0, 90.0, 180.0, 270.0)
"""The grid's yaws, in degrees about +Z."""

_FIGURES = (
    ("fscore", "F ↑", 1.0, 3),
    ("type_acc", "type % ↑", 100.0, 1),
    ("axis_err", "axis rad ↓", 1.0, 3),
    ("pivot_err", "pivot ↓", 1.0, 3),
    ("miou", "mIoU ↑", 1.0, 3),
)
"""(key, column, scale, digits) of each figure of a cell, missed / spurious aside."""

_WORST = {"fscore": 0.0, "type_acc": 0.0, "axis_err": math.pi / 2, "pivot_err": 1.0, "miou": 0.0}
"""The plot's colour scale runs from this (red) to the best value (green)."""


def cell_dir(mesher: str, yaw: float) -> str:
    """The sub-folder of a cell's own run: ``fused_yaw90``."""
    return f"{mesher}_yaw{yaw:g}"


def cell_figures(mesher: str, yaw: float, overall: dict) -> dict:
    """A cell's figures from a run's overall summary row (:func:`.report.summarize`)."""
    keys = ("fscore", "type_acc", "axis_err", "pivot_err", "miou", "objects", "failed")
    cell = {"mesher": mesher, "yaw": yaw, **{k: overall[k] for k in keys}}
    cell.update(
        missed=overall["n_missed"], spurious=overall["n_spurious"], parts=overall["n_gt_parts"]
    )
    return cell


def _spread(cells: list[dict], key: str) -> float:
    values = [c[key] for c in cells if c[key] is not None and math.isfinite(c[key])]
    return max(values) - min(values) if values else math.nan


def grid_markdown(cells: list[dict], title: str = "") -> str:
    """The grid as a table, a row per cell, and the spread between its best and worst cells."""
    lines = [f"### {title}", ""] if title else []
    head = [name for _, name, _, _ in _FIGURES] + ["missed / spurious", "N"]
    lines += ["| mesher | yaw | " + " | ".join(head) + " |", "|" + "---|" * (len(head) + 2)]
    for c in cells:
        figures = [_fmt(c[key], scale, digits) for key, _, scale, digits in _FIGURES]
        n = f"{c['objects']}" + (f" ({c['failed']} failed)" if c["failed"] else "")
        row = [c["mesher"], f"{c['yaw']:g}", *figures, f"{c['missed']} / {c['spurious']}", n]
        lines.append("| " + " | ".join(row) + " |")
    if cells:
        parts = max(c["parts"] for c in cells)
        lines += [
            "",
            f"Spread between best and worst cell: type {_fmt(_spread(cells, 'type_acc'), 100.0, 1)}"
            f" points, axis {_fmt(_spread(cells, 'axis_err'))} rad, F "
            f"{_fmt(_spread(cells, 'fscore'))}, mIoU {_fmt(_spread(cells, 'miou'))}; missed at "
            f"most {max(c['missed'] for c in cells)} of {parts} true parts.",
        ]
    return "\n".join(lines) + "\n"


def write_grid(out: Path, cells: list[dict], *, meta: dict, title: str = "") -> None:
    """``robustness.md``, ``robustness.json`` and ``robustness.png`` under ``out``."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "robustness.md").write_text(grid_markdown(cells, title))
    payload = {**meta, "cells": cells}
    (out / "robustness.json").write_text(json.dumps(_json_safe(payload), indent=2) + "\n")
    _plot(out / "robustness.png", cells, title)


def _plot(path: Path, cells: list[dict], title: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    meshers = [m for m in MESHERS if any(c["mesher"] == m for c in cells)]
    yaws = sorted({c["yaw"] for c in cells})
    figures = [*_FIGURES, ("missed", "missed ↓", 1.0, 0)]
    worst = {**_WORST, "missed": max(c["parts"] for c in cells) or 1}
    fig, axes = plt.subplots(2, 3, figsize=(13, 7.5), constrained_layout=True)
    for ax, (key, name, scale, digits) in zip(axes.flat, figures, strict=True):
        grid = np.full((len(meshers), len(yaws)), np.nan)
        for c in cells:
            value = c[key]
            if value is not None and math.isfinite(value):
                grid[meshers.index(c["mesher"]), yaws.index(c["yaw"])] = value * scale
        low_is_good = "↓" in name
        best = 0.0 if low_is_good else scale
        lo, hi = sorted((worst[key] * scale, best))
        cmap = "RdYlGn_r" if low_is_good else "RdYlGn"
        ax.imshow(grid, cmap=cmap, vmin=lo, vmax=hi, aspect="auto")
        for (i, j), value in np.ndenumerate(grid):
            text = "–" if not np.isfinite(value) else f"{value:.{digits}f}"
            ax.text(j, i, text, ha="center", va="center", fontsize=8)
        ax.set_xticks(range(len(yaws)), [f"{y:g}°" for y in yaws])
        ax.set_yticks(range(len(meshers)), meshers)
        ax.set_title(name)
    fig.suptitle(f"{title} — mesher × yaw" if title else "mesher × yaw")
    fig.savefig(path, dpi=110)
    plt.close(fig)
