"""The failure atlas of a run: every true movable part and every predicted part, classified.

:func:`atlas_object` takes what :func:`.metrics.evaluate_object` scored (the
prediction, the truth, the observation's points and labels, and the
:class:`~.metrics.ObjectMetrics`) and, with the eval's own parts
(:mod:`.parts`), point labels and Hungarian matching (:mod:`.matching`),
classifies each true *movable* part (revolute, prismatic, continuous; the
root and what is fixed to it are not classified) as the first that applies of

- ``missed``: no predicted part matched it;
- ``split``: two or more predicted parts are *pieces* of it: at least half of
  a piece's observation points lie on the part, and they are at least
  :data:`PIECE_COVER` of the part's points;
- ``wrong_type``: its match has another joint type (the eval's type accuracy);
- ``wrong_axis``: the eval's axis error is above :data:`AXIS_TOL`;
- ``wrong_pivot``: the eval's pivot error (the distance between the axis
  lines, in units of the object's longest side) is above :data:`PIVOT_TOL`;
- ``found`` otherwise.

``flags`` keeps every class that applies. Each predicted part is ``matched``,
``spurious`` (unmatched, and some observation point is assigned to it: the
eval's ``n_spurious``) or ``hidden`` (unmatched, no point). A part's ``share``
is its share of the observation points, that is of the observed surface (the
points are drawn by area); a missed part is *small* under :data:`SMALL_SHARE`.

:func:`summarize_atlas` counts the classes per category (and overall, and for
seen and held-out variants); :func:`write_atlas` writes ``atlas.json``,
``atlas.md`` and one contact sheet per failure class, ``atlas/<class>.png``
(:func:`.worst.render_case` with the part highlighted).
"""

from __future__ import annotations

import json
import logging
import math
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from assetio import ArticulatedObject

from .matching import iou_matrix, match_parts, predicted_point_links
from .metrics import MISSED, EvalConfig, ObjectMetrics
from .parts import object_parts
from .worst import render_case

if TYPE_CHECKING:
    from .runner import ObjectResult

__all__ = [
    "AXIS_TOL",
    "FAILURES",
    "OUTCOMES",
    "PIECE_COVER",
    "PIVOT_TOL",
    "SMALL_SHARE",
    "ObjectAtlas",
    "PredictedPart",
    "TruePart",
    "atlas_object",
    "summarize_atlas",
    "write_atlas",
]

log = logging.getLogger(__name__)

OUTCOMES = ("found", "missed", "split", "wrong_type", "wrong_axis", "wrong_pivot")
"""The classes of a true movable part, in the order the first that applies is taken."""
FAILURES = (*OUTCOMES[1:], "spurious")
"""The failure classes that get a contact sheet (``spurious``: a predicted part's)."""
AXIS_TOL = 0.3
"""rad: a matched part's axis error above this is a wrong axis."""
PIVOT_TOL = 0.05
"""Object's longest side: a pivot error above this is a wrong pivot (the
F-score's distance threshold, ``EvalConfig.fscore_tau``, in the same units)."""
PIECE_COVER = 0.1
"""Share of a true part's points a predicted part must hold to be one of its pieces."""
SMALL_SHARE = 0.03
"""Share of the observed surface under which a missed part is *small*."""

_HIGHLIGHT = (0.89, 0.20, 0.16)
_PIECE = (0.95, 0.62, 0.12)
_OTHER = (0.80, 0.80, 0.82)


@dataclass(frozen=True)
class TruePart:
    """One true movable part and what became of it.

    Attributes:
        name: its joint's name; type, label: its joint type and top link's label.
        outcome: its class (:data:`OUTCOMES`); flags: every class that applies.
        share: its share of the observation points.
        pred_part, pred_type: its match (None, ``"missed"`` when missed).
        iou, axis_err, pivot_err: the eval's scores of it.
        pieces: the predicted parts that are pieces of it, most points first.
        links: its links' names.
    """

    name: str
    type: str
    label: str | None
    outcome: str
    flags: tuple[str, ...]
    share: float
    pred_part: str | None
    pred_type: str
    iou: float
    axis_err: float | None
    pivot_err: float | None
    pieces: tuple[str, ...]
    links: tuple[str, ...]


@dataclass(frozen=True)
class PredictedPart:
    """One predicted part: ``matched``, ``spurious`` or ``hidden``.

    Attributes:
        match: the true part it is matched to (None when unmatched).
        lies_on: the true part most of its points lie on (None when hidden).
        share: its share of the observation points.
    """

    name: str
    type: str
    outcome: str
    share: float
    match: str | None
    lies_on: str | None
    links: tuple[str, ...]


@dataclass(frozen=True)
class ObjectAtlas:
    """The atlas of one object; ``n_unobserved`` true parts no point touches are left out."""

    true_parts: tuple[TruePart, ...]
    pred_parts: tuple[PredictedPart, ...]
    n_unobserved: int

    def as_dict(self) -> dict:
        return asdict(self)


def atlas_object(
    pred: ArticulatedObject,
    gt: ArticulatedObject,
    points: np.ndarray,
    labels: np.ndarray,
    metrics: ObjectMetrics,
    config: EvalConfig | None = None,
) -> ObjectAtlas:
    """Classify the parts of ``pred`` and ``gt`` as ``metrics`` scored them (module doc).

    Args:
        points: (M, 3) the observation points ``metrics`` was computed on.
        labels: (M,) int, index into ``gt.links`` of each point's true link.
        config: the config ``metrics`` was computed with (default ``EvalConfig()``).
    """
    config = config or EvalConfig()
    labels = np.asarray(labels, dtype=np.int64)
    gt_parts, gt_link_part = object_parts(gt, merge_fixed=config.merge_fixed)
    pred_parts, pred_link_part = object_parts(pred, merge_fixed=config.merge_fixed)
    gt_of_point = gt_link_part[labels]
    seen = np.unique(gt_of_point[gt_of_point >= 0])  # as the eval: unobserved parts left out
    remap = np.full(len(gt_parts) + 1, -1, dtype=np.int64)
    remap[seen] = np.arange(len(seen))
    gt_parts, gt_of_point = [gt_parts[i] for i in seen], remap[gt_of_point]
    pred_links = predicted_point_links(
        pred, points, surface_samples=config.surface_samples, seed=config.seed
    )
    pred_of_point = pred_link_part[pred_links]
    n_gt, n_pred = len(gt_parts), len(pred_parts)
    keep = (gt_of_point >= 0) & (pred_of_point >= 0)
    inter = np.bincount(
        gt_of_point[keep] * n_pred + pred_of_point[keep], minlength=n_gt * n_pred
    ).reshape(n_gt, n_pred)
    size_g = np.bincount(gt_of_point[gt_of_point >= 0], minlength=n_gt)
    size_p = np.bincount(pred_of_point[pred_of_point >= 0], minlength=n_pred)
    iou = iou_matrix(gt_of_point, pred_of_point, n_gt, n_pred)
    matching = match_parts(iou, min_iou=config.min_iou)
    scores = metrics.parts
    assert [s.gt_part for s in scores] == [g.name for g in gt_parts], "atlas parts differ"
    assert [s.pred_part for s in scores] == [
        pred_parts[p].name if (p := matching.pred_of(g)) is not None else None for g in range(n_gt)
    ], "atlas matching differs from the eval's"

    total = max(len(labels), 1)
    true_parts = []
    for g, (part, score) in enumerate(zip(gt_parts, scores, strict=True)):
        if not part.type.movable:
            continue
        pieces = [
            p
            for p in np.argsort(-inter[g], kind="stable")
            if inter[g, p] > 0
            and 2 * inter[g, p] >= size_p[p]
            and inter[g, p] >= PIECE_COVER * size_g[g]
        ]
        flags = _flags(score, len(pieces))
        true_parts.append(
            TruePart(
                name=part.name,
                type=part.type.value,
                label=score.gt_label,
                outcome=flags[0] if flags else "found",
                flags=flags,
                share=float(size_g[g]) / total,
                pred_part=score.pred_part,
                pred_type=score.pred_type,
                iou=score.iou,
                axis_err=score.axis_err,
                pivot_err=score.pivot_err,
                pieces=tuple(pred_parts[p].name for p in pieces),
                links=tuple(gt.links[i].name for i in part.links),
            )
        )
    matched = {p: g for g, p in matching.pairs}
    predicted = []
    for p, part in enumerate(pred_parts):
        if p in matched:
            outcome = "matched"
        else:
            outcome = "spurious" if size_p[p] > 0 else "hidden"
        predicted.append(
            PredictedPart(
                name=part.name,
                type=part.type.value,
                outcome=outcome,
                share=float(size_p[p]) / total,
                match=gt_parts[matched[p]].name if p in matched else None,
                lies_on=gt_parts[int(np.argmax(inter[:, p]))].name if size_p[p] > 0 else None,
                links=tuple(pred.links[i].name for i in part.links),
            )
        )
    assert sum(p.outcome == "spurious" for p in predicted) == metrics.n_spurious
    return ObjectAtlas(tuple(true_parts), tuple(predicted), metrics.n_unobserved)


def _flags(score, n_pieces: int) -> tuple[str, ...]:
    """The failure classes that apply to a true part's ``score``, in :data:`OUTCOMES` order."""
    if score.pred_type == MISSED:
        return ("missed",)
    flags = ["split"] if n_pieces >= 2 else []
    if score.pred_type != score.gt_type:
        flags.append("wrong_type")
    if score.axis_err is not None and score.axis_err > AXIS_TOL:
        flags.append("wrong_axis")
    if score.pivot_err is not None and score.pivot_err > PIVOT_TOL:
        flags.append("wrong_pivot")
    return tuple(flags)


# --- summary ----------------------------------------------------------------


def _counts(results: Sequence[ObjectResult]) -> dict:
    atlases = [r.atlas for r in results if r.atlas is not None]
    true = [t for a in atlases for t in a.true_parts]
    pred = [p for a in atlases for p in a.pred_parts if p.outcome != "hidden"]
    row = {"objects": len(results), "failed": len(results) - len(atlases), "true": len(true)}
    row.update({o: sum(t.outcome == o for t in true) for o in OUTCOMES})
    row["missed_small"] = sum(t.outcome == "missed" and t.share < SMALL_SHARE for t in true)
    row["small_missed_share"] = row["missed_small"] / len(true) if true else None
    row["predicted"] = len(pred)
    row["matched"] = sum(p.outcome == "matched" for p in pred)
    row["spurious"] = sum(p.outcome == "spurious" for p in pred)
    return row


def summarize_atlas(
    results: Sequence[ObjectResult], held_out: Mapping[str, Sequence[str]] | None = None
) -> dict:
    """Class counts per category, overall, for seen / held-out variants, and per true label.

    ``held_out``: per category, the variants training never saw (as
    :func:`.report.summarize`). ``small_missed_share`` is the share of true
    movable parts missed while under :data:`SMALL_SHARE` of the surface.
    """
    categories = sorted({r.category or "-" for r in results})
    subsets = {}
    if held_out:
        is_held = [r.variant in held_out.get(r.category or "", ()) for r in results]
        held = [r for r, h in zip(results, is_held, strict=True) if h]
        seen = [r for r, h in zip(results, is_held, strict=True) if not h and r.variant]
        if held and seen:
            subsets = {"seen variants": _counts(seen), "held-out variants": _counts(held)}
    labels: dict[str, dict] = {}
    for r in results:
        for t in r.atlas.true_parts if r.atlas is not None else ():
            row = labels.setdefault(t.label or "-", {"true": 0, **dict.fromkeys(OUTCOMES, 0)})
            row["true"] += 1
            row[t.outcome] += 1
    return {
        "overall": _counts(results),
        "subsets": subsets,
        "categories": {
            c: _counts([r for r in results if (r.category or "-") == c]) for c in categories
        },
        "labels": dict(sorted(labels.items())),
    }


def _pct(n: int, d: int) -> str:
    return f"{100.0 * n / d:.1f}" if d else "–"


def atlas_markdown(summary: dict, results: Sequence[ObjectResult], title: str = "") -> str:
    """``atlas.md``: the small-miss share, the classes by category and by label, the misses."""
    o = summary["overall"]
    lines = [f"# Failure atlas{': ' + title if title else ''}", ""]
    lines += [
        f"**Missed for being small (< {SMALL_SHARE:.0%} of the observed surface): "
        f"{o['missed_small']} of {o['true']} true movable parts "
        f"({_pct(o['missed_small'], o['true'])} %)**; missed in all: {o['missed']} "
        f"({_pct(o['missed'], o['true'])} %). Spurious: {o['spurious']} of {o['predicted']} "
        "visible predicted parts.",
        "",
        f"Classes (the first that applies): missed; split (≥ 2 predicted parts each lying "
        f"≥ 50 % on it and holding ≥ {PIECE_COVER:.0%} of it); wrong type; wrong axis "
        f"(> {AXIS_TOL} rad); wrong pivot (axis lines > {PIVOT_TOL} of the longest side "
        "apart); found.",
        "",
        "| category | objects | true parts | found | missed | … small | split | wrong type "
        "| wrong axis | wrong pivot | predicted | spurious |",
        "|" + "---|" * 12,
    ]

    def row(name: str, r: dict) -> str:
        n = f"{r['objects']}" + (f" ({r['failed']} failed)" if r["failed"] else "")
        cells = [name, n, str(r["true"]), *(str(r[k]) for k in OUTCOMES[:2])]
        cells += [str(r["missed_small"]), *(str(r[k]) for k in OUTCOMES[2:])]
        cells += [str(r["predicted"]), str(r["spurious"])]
        return "| " + " | ".join(cells) + " |"

    lines += [row(c, r) for c, r in summary["categories"].items()]
    lines += [row(f"*{c}*", r) for c, r in summary["subsets"].items()]
    lines += [row("**Overall**", o), "", "By the true part's label:", ""]
    lines += ["| label | true | " + " | ".join(OUTCOMES) + " |", "|" + "---|" * 8]
    for name, r in summary["labels"].items():
        lines.append(f"| {name} | {r['true']} | " + " | ".join(str(r[k]) for k in OUTCOMES) + " |")
    missed = sorted(
        (t.share, r.category or "-", r.name, t.name, t.label or "-", t.type)
        for r in results
        if r.atlas is not None
        for t in r.atlas.true_parts
        if t.outcome == "missed"
    )
    if missed:
        lines += ["", "Missed parts, smallest first:", ""]
        lines += ["| share (%) | category | object | part | label | type |", "|" + "---|" * 6]
        for share, *rest in missed:
            lines.append(f"| {100 * share:.2f} | " + " | ".join(rest) + " |")
    return "\n".join(lines) + "\n"


# --- contact sheets -----------------------------------------------------------

_CAPTION = 36


@dataclass(frozen=True)
class _Case:
    result: ObjectResult
    part: TruePart | PredictedPart
    lines: tuple[str, str]


def _severity(outcome: str, part) -> float:
    """Larger is drawn first: the largest miss, split or wrong type; the worst axis or pivot."""
    if outcome == "wrong_axis":
        return part.axis_err
    if outcome == "wrong_pivot":
        return part.pivot_err
    return part.share + (len(part.pieces) if outcome == "split" else 0)


def _cases(results: Sequence[ObjectResult], outcome: str, limit: int) -> list[_Case]:
    """Up to ``limit`` cases of ``outcome``, one per object, the most severe first."""
    found = []
    for i, r in enumerate(results):
        if r.atlas is None or r.prediction is None:
            continue
        parts = r.atlas.pred_parts if outcome == "spurious" else r.atlas.true_parts
        for part in parts:
            if part.outcome == outcome:
                found.append((-_severity(outcome, part), i, r, part))
    found.sort(key=lambda c: c[:2])
    cases, shown = [], set()
    for _, i, r, part in found:
        if i not in shown and len(cases) < limit:
            shown.add(i)
            cases.append(_Case(r, part, _caption(r, part)))
    return cases


def _caption(r: ObjectResult, part) -> tuple[str, str]:
    if isinstance(part, PredictedPart):
        return f"{r.name}: {part.name}", f"{part.type} on {part.lies_on}, {100 * part.share:.1f} %"
    text = f"{part.type} -> {part.pred_type}, {100 * part.share:.1f} %"
    if part.axis_err is not None and part.pred_type != MISSED:
        text += f", axis {part.axis_err:.2f}"
    if part.pivot_err is not None and part.pred_type != MISSED:
        text += f", pivot {part.pivot_err:.2f}"
    return f"{r.name}: {part.name} ({part.label or '-'})", text


def _colors(case: _Case) -> tuple[dict, dict]:
    """(prediction's, truth's) link colours: the case's part red, its pieces orange."""
    r, part = case.result, case.part
    pred = dict.fromkeys((lk.name for lk in r.prediction.links), _OTHER)
    truth = dict.fromkeys((lk.name for lk in r.truth.links), _OTHER)
    if isinstance(part, PredictedPart):
        pred.update(dict.fromkeys(part.links, _HIGHLIGHT))
        on = next((t for t in r.atlas.true_parts if t.name == part.lies_on), None)
        truth.update(dict.fromkeys(on.links if on else (), _PIECE))
        return pred, truth
    truth.update(dict.fromkeys(part.links, _HIGHLIGHT))
    links = {p.name: p.links for p in r.atlas.pred_parts}
    for name in part.pieces:
        pred.update(dict.fromkeys(links[name], _PIECE))
    if part.pred_part is not None:
        pred.update(dict.fromkeys(links[part.pred_part], _HIGHLIGHT))
    return pred, truth


def _sheet(path: Path, cases: list[_Case], title: str, size: int, columns: int) -> None:
    from PIL import Image, ImageDraw, ImageFont

    font = ImageFont.load_default(size=12)
    cell_w, cell_h = 2 * size, 2 * size + _CAPTION
    cols = min(columns, len(cases))
    rows = math.ceil(len(cases) / cols)
    sheet = Image.new("RGB", (cols * cell_w, 20 + rows * cell_h), "white")
    draw = ImageDraw.Draw(sheet)
    draw.text((4, 3), title, fill=(20, 20, 20), font=font)
    for k, case in enumerate(cases):
        x, y = (k % cols) * cell_w, 20 + (k // cols) * cell_h
        grid = render_case(case.result.prediction, case.result.truth, size, _colors(case))
        sheet.paste(Image.fromarray(grid), (x, y + _CAPTION))
        for line, text in enumerate(case.lines):
            draw.text((x + 4, y + 3 + 15 * line), text, fill=(20, 20, 20), font=font)
    sheet.save(path)


def write_atlas(
    out: str | Path,
    results: Sequence[ObjectResult],
    *,
    title: str = "",
    held_out: Mapping[str, Sequence[str]] | None = None,
    per_sheet: int = 6,
    size: int = 200,
) -> dict:
    """Write ``atlas.json``, ``atlas.md`` and ``atlas/<class>.png`` under ``out``; the summary.

    A sheet shows up to ``per_sheet`` objects that carry their prediction and
    truth, one case each, the most severe first (the largest miss, split,
    wrong type or spurious part; the largest axis or pivot error): the
    prediction left, the truth right, at rest above and open below, the part
    red (in the truth; its match in the prediction), its other pieces orange.
    A class without a case has no sheet; sheets of an earlier run are removed.
    """
    out = Path(out)
    folder = out / "atlas"
    for stale in folder.glob("*.png"):
        stale.unlink()
    summary = summarize_atlas(results, held_out)
    sheets = {}
    for outcome in FAILURES:
        cases = _cases(results, outcome, per_sheet)
        if cases:
            folder.mkdir(parents=True, exist_ok=True)
            caption = (
                f"{outcome}: prediction left, truth right; rest above, open below; "
                "the part red, its other pieces orange"
            )
            _sheet(folder / f"{outcome}.png", cases, caption, size, columns=3)
            sheets[outcome] = f"atlas/{outcome}.png"
    payload = {
        "thresholds": {
            "axis_rad": AXIS_TOL,
            "pivot": PIVOT_TOL,
            "piece_cover": PIECE_COVER,
            "small_share": SMALL_SHARE,
        },
        "summary": summary,
        "sheets": sheets,
        "objects": [
            {
                "name": r.name,
                "category": r.category,
                "variant": r.variant,
                "error": r.error,
                **(r.atlas.as_dict() if r.atlas is not None else {}),
            }
            for r in results
        ],
    }
    (out / "atlas.json").write_text(json.dumps(payload, indent=2) + "\n")
    text = atlas_markdown(summary, results, title)
    if sheets:
        text += "\nContact sheets: " + ", ".join(f"[{k}]({v})" for k, v in sheets.items()) + "\n"
    (out / "atlas.md").write_text(text)
    return summary
