"""Turn per-object results into the files of an evaluation run.

:func:`summarize` averages per category and overall; :func:`write_report`
writes ``metrics.json`` (config, summary, every object with its part scores),
``table.md`` (laid out like the paper's Table 1), ``objects.csv`` (one row per
object) and two plots (``categories.png``, ``errors.png``).

Averages are over objects (each object weighs the same, whatever its part
count), skipping objects where a metric is undefined (no movable part: no axis
error; no revolute/continuous part: no pivot error) and objects that failed;
``failed`` counts those. The overall row averages all objects, not the
category rows; when the run holds objects of the paper's seven-category
setting (:data:`PAPER_7`) and of others, a row for those seven alone is
added, as in the paper's Table 1; when ``held_out`` names variants and the run
holds objects of those and of others (the procedural test split), rows for
the seen and the held-out variants are added. s/object is the mean
reconstruction time.
"""

from __future__ import annotations

import csv
import json
import math
from collections import Counter
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from ..data.targets import JOINT_TYPES as _TYPES
from .metrics import MISSED
from .runner import ObjectResult

__all__ = ["METRICS", "PAPER_7", "summarize", "table_markdown", "write_report"]

METRICS = ("cd", "fscore", "type_acc", "axis_err", "pivot_err", "miou")
_EXTRA = ("type_acc_matched", "axis_err_matched", "pivot_err_matched")
_COUNTS = (
    "n_gt_parts", "n_pred_parts", "n_matched", "n_missed", "n_spurious", "n_unobserved",
    "n_pred_joints", "n_penetrating",
)  # fmt: skip

PAPER_7 = (
    "StorageFurniture",
    "Table",
    "Refrigerator",
    "Dishwasher",
    "Oven",
    "WashingMachine",
    "Microwave",
)
"""The paper's "partial 7 classes" setting (SINGAPO's), PartNet-Mobility names."""


def _nanmean(values) -> float:
    values = [v for v in values if v is not None and math.isfinite(v)]
    return float(np.mean(values)) if values else math.nan


def _group(results: list[ObjectResult]) -> dict:
    ok = [r for r in results if r.ok]
    row = {name: _nanmean(getattr(r.metrics, name) for r in ok) for name in METRICS + _EXTRA}
    row["seconds"] = _nanmean(r.seconds for r in results)
    row["eval_seconds"] = _nanmean(r.eval_seconds for r in ok)
    row["objects"] = len(results)
    row["failed"] = len(results) - len(ok)
    for name in _COUNTS:
        row[name] = int(sum(getattr(r.metrics, name) for r in ok))
    row["penetration"] = (
        row["n_penetrating"] / row["n_pred_joints"] if row["n_pred_joints"] else math.nan
    )
    return row


def confusion(results: list[ObjectResult]) -> dict:
    """Joint-type confusion over true parts: rows true type, columns predicted type or missed."""
    cols = (*_TYPES, MISSED)
    counts = Counter(
        (part.gt_type, part.pred_type) for r in results if r.ok for part in r.metrics.parts
    )
    return {
        "rows": list(_TYPES),
        "columns": list(cols),
        "matrix": [[counts.get((g, p), 0) for p in cols] for g in _TYPES],
    }


def by_label(results: list[ObjectResult]) -> dict:
    """Per semantic label of the true parts: how many, how many found, their mean IoU.

    ``recall`` is found / true; ``miou`` counts a missed part as 0, like the
    object mIoU; ``type_acc_matched`` is over found parts. Parts without a
    label are under "-".
    """
    groups: dict[str, list] = {}
    for r in results:
        if r.ok:
            for part in r.metrics.parts:
                groups.setdefault(part.gt_label or "-", []).append(part)
    out = {}
    for label in sorted(groups):
        parts = groups[label]
        found = [p for p in parts if p.pred_type != MISSED]
        out[label] = {
            "true": len(parts),
            "found": len(found),
            "recall": len(found) / len(parts),
            "miou": float(np.mean([p.iou for p in parts])),
            "type_acc_matched": _nanmean(float(p.pred_type == p.gt_type) for p in found),
        }
    return out


def summarize(
    results: list[ObjectResult], held_out: Mapping[str, Sequence[str]] | None = None
) -> dict:
    """Per-category and overall averages, the type confusion matrix and parts by label.

    ``held_out``: per category, the variants training never saw (for the seen
    and held-out rows).
    """
    categories = sorted({r.category or "-" for r in results})
    seven = [r for r in results if r.category in PAPER_7]
    subsets = {"7 classes": _group(seven)} if seven and len(seven) < len(results) else {}
    if held_out:
        is_held = [r.variant in held_out.get(r.category or "", ()) for r in results]
        held = [r for r, h in zip(results, is_held, strict=True) if h]
        seen = [r for r, h in zip(results, is_held, strict=True) if not h and r.variant]
        if held and seen:
            subsets["seen variants"] = _group(seen)
            subsets["held-out variants"] = _group(held)
    return {
        "overall": _group(results),
        "subsets": subsets,
        "categories": {
            c: _group([r for r in results if (r.category or "-") == c]) for c in categories
        },
        "confusion": confusion(results),
        "labels": by_label(results),
    }


def _fmt(value: float, scale: float = 1.0, digits: int = 3) -> str:
    return "–" if value is None or not math.isfinite(value) else f"{value * scale:.{digits}f}"


def table_markdown(summary: dict, title: str = "") -> str:
    """The paper's Table 1 layout: a row per category and one overall."""
    head = (
        "| Category | N | CD (×10⁻²) ↓ | F-Score ↑ | Type Acc. (%) ↑ | Axis Err. (rad) ↓ "
        "| Pivot Err. ↓ | mIoU ↑ | s/object |"
    )
    lines = [f"### {title}", ""] if title else []
    lines += [head, "|" + "---|" * 9]

    def row(name: str, r: dict) -> str:
        n = f"{r['objects']}" + (f" ({r['failed']} failed)" if r["failed"] else "")
        cells = [
            name,
            n,
            _fmt(r["cd"], 100.0, 2),
            _fmt(r["fscore"]),
            _fmt(r["type_acc"], 100.0, 2),
            _fmt(r["axis_err"]),
            _fmt(r["pivot_err"]),
            _fmt(r["miou"]),
            _fmt(r["seconds"], 1.0, 4),
        ]
        return "| " + " | ".join(cells) + " |"

    for name, r in summary["categories"].items():
        lines.append(row(name, r))
    for name, r in summary.get("subsets", {}).items():
        lines.append(row(f"*{name}*", r))
    lines.append(row("**Overall**", summary["overall"]))
    o = summary["overall"]
    lines += [
        "",
        f"Parts: {o['n_gt_parts']} true, {o['n_pred_parts']} predicted, {o['n_matched']} matched, "
        f"{o['n_missed']} missed, {o['n_spurious']} spurious, {o['n_unobserved']} unobserved. "
        f"Over matched pairs only: type acc. {_fmt(o['type_acc_matched'], 100.0, 2)} %, "
        f"axis err. {_fmt(o['axis_err_matched'])} rad, pivot err. "
        f"{_fmt(o['pivot_err_matched'])}. Swept penetration: {o['n_penetrating']} of "
        f"{o['n_pred_joints']} predicted joints move their part into the true base "
        f"({_fmt(o['penetration'], 100.0, 1)} %).",
        "",
        "Joint types (rows: true, columns: predicted):",
        "",
    ]
    conf = summary["confusion"]
    lines.append("| true \\ pred | " + " | ".join(conf["columns"]) + " |")
    lines.append("|" + "---|" * (len(conf["columns"]) + 1))
    for name, counts in zip(conf["rows"], conf["matrix"], strict=True):
        lines.append(f"| {name} | " + " | ".join(str(c) for c in counts) + " |")
    labels = summary.get("labels", {})
    if labels:
        lines += [
            "",
            "True parts by label (mIoU counts a missed part as 0; type acc. over found parts):",
            "",
            "| label | true | found | recall (%) | mIoU | type acc. (%) |",
            "|---|---|---|---|---|---|",
        ]
        for name, r in labels.items():
            cells = [name, str(r["true"]), str(r["found"]), _fmt(r["recall"], 100.0, 1)]
            cells += [_fmt(r["miou"]), _fmt(r["type_acc_matched"], 100.0, 1)]
            lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def _json_safe(value):
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: _json_safe(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_json_safe(v) for v in value]
    if isinstance(value, np.generic):
        return _json_safe(value.item())
    return value


def _object_record(r: ObjectResult) -> dict:
    record = {
        "name": r.name,
        "category": r.category,
        "variant": r.variant,
        "ok": r.ok,
        "error": r.error,
        "seconds": r.seconds,
        "eval_seconds": r.eval_seconds,
    }
    if r.ok:
        record.update(r.metrics.as_dict())
    return record


_CSV_FIELDS = (
    "name",
    "category",
    "variant",
    "ok",
    "error",
    "seconds",
    "eval_seconds",
    *METRICS,
    *_EXTRA,
    *_COUNTS,
)


def write_report(
    out: Path,
    results: list[ObjectResult],
    *,
    meta: dict,
    title: str = "",
    held_out: Mapping[str, Sequence[str]] | None = None,
) -> dict:
    """Write every file of a run under ``out``; returns the summary.

    ``held_out`` as for :func:`summarize`.
    """
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    summary = summarize(results, held_out)
    payload = {**meta, "summary": summary, "objects": [_object_record(r) for r in results]}
    (out / "metrics.json").write_text(json.dumps(_json_safe(payload), indent=2) + "\n")
    (out / "table.md").write_text(table_markdown(summary, title))
    with (out / "objects.csv").open("w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=_CSV_FIELDS, extrasaction="ignore")
        writer.writeheader()
        for r in results:
            rec = _object_record(r)
            writer.writerow({k: _csv_cell(rec.get(k)) for k in _CSV_FIELDS})
    _plot(out, results, summary, title)
    return summary


def _csv_cell(value):
    if isinstance(value, float):
        return "" if not math.isfinite(value) else f"{value:.6g}"
    return "" if value is None else value


def _plot(out: Path, results: list[ObjectResult], summary: dict, title: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = list(summary["categories"])
    labels = {
        "cd": "CD ↓",
        "fscore": "F-Score ↑",
        "type_acc": "Type acc. ↑",
        "axis_err": "Axis err. (rad) ↓",
        "pivot_err": "Pivot err. ↓",
        "miou": "mIoU ↑",
    }
    fig, axes = plt.subplots(2, 3, figsize=(13, 7), constrained_layout=True)
    for ax, metric in zip(axes.flat, METRICS, strict=True):
        values = [summary["categories"][c][metric] for c in names]
        ax.bar(range(len(names)), [v if math.isfinite(v) else 0.0 for v in values], color="C0")
        ax.set_xticks(range(len(names)), names, rotation=60, ha="right", fontsize=7)
        ax.set_title(labels[metric])
    fig.suptitle(f"{title} — per category" if title else "per category")
    fig.savefig(out / "categories.png", dpi=110)
    plt.close(fig)

    parts = [p for r in results if r.ok for p in r.metrics.parts]
    axis = [p.axis_err for p in parts if p.axis_err is not None]
    pivot = [p.pivot_err for p in parts if p.pivot_err is not None]
    cds = [r.metrics.cd for r in results if r.ok]
    fig, axes = plt.subplots(1, 3, figsize=(13, 3.8), constrained_layout=True)
    for ax, values, name in (
        (axes[0], axis, "axis error per part (rad)"),
        (axes[1], pivot, "pivot error per part"),
        (axes[2], cds, "CD per object"),
    ):
        if values:
            ax.hist(values, bins=20, color="C1")
        ax.set_title(name)
        ax.set_ylabel("count")
    fig.suptitle(f"{title} — error distributions" if title else "error distributions")
    fig.savefig(out / "errors.png", dpi=110)
    plt.close(fig)
