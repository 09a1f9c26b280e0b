"""The reconstructor's settings, and the ones a checkpoint records for it.

:class:`ReconstructorConfig` is every inference setting; the two that belong
to the network (:data:`RECORDED_OPTIONS`: the confidence threshold and the
mirror ensemble) may be left at None to mean "as the checkpoint's
``config.json`` records", which :func:`recorded_options` resolves, once.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path

from .checkpoint import CheckpointError, read_config

__all__ = [
    "PAPER_CONFIDENCE", "RECORDED_OPTIONS", "ReconstructorConfig", "checkpoint_confidence",
    "checkpoint_mirror", "recorded_options",
]  # fmt: skip

PAPER_CONFIDENCE = 0.5
"""The paper's confidence threshold, for a checkpoint that records none."""


@dataclass(frozen=True)
class ReconstructorConfig:
    """Inference settings."""

    points: int | None = None
    """M surface points sampled (None: the checkpoint's ``ModelConfig.points``)."""
    confidence: float | None = None
    """Queries with a confidence below this are discarded. None: the threshold
    recorded with the checkpoint (``config.json``'s ``reconstructor.confidence``,
    chosen on the procedural val split), else 0.5 (the paper's)."""
    min_points: int = 4
    """A kept part with fewer points than this gives them back to the base (4,
    chosen on the procedural val split with the shipped checkpoint: 8 gives
    mIoU 0.886, 4 gives 0.888 and finds 37 of 88 buttons instead of 34)."""
    split: float = 0.25
    """A kept prismatic or continuous part whose points fall into separate
    pieces (connected through same-part neighbours) becomes one part per piece
    holding at least this share of its largest piece's points (and
    ``min_points``); 0 turns splitting off. See :func:`split_components`."""
    split_extent: float = 0.15
    """A piece split off is at most this long (its bounding box's longest
    side; the object's is 1): buttons and knobs, not fragments of a front."""
    split_neighbours: int = 8
    """k of the k-nearest-neighbour graph the pieces are connected in."""
    reobserve: int = 96
    """The network looks at the input cleaned and re-observed through the
    training fuser at this many cells along its longest side (the training
    data's resolution), whatever mesher made it (:mod:`.view`); 0: at the
    input cleaned only. The result's links are the input's own faces either way."""
    seed: int = 0
    """Seed of the surface sampling (the result is deterministic)."""
    threads: int = 0
    """torch CPU threads (0: leave torch's setting)."""
    amp: bool = False
    """Run the network under bf16 autocast."""
    mirror: bool | None = None
    """Average the predictions for the object and its mirror image in x
    (:func:`predict`, two objects through the network instead of one). None:
    as recorded with the checkpoint (``config.json``'s ``reconstructor.mirror``),
    else off."""
    proposals: bool = True
    """Merge the geometric part proposals (:mod:`objectrec.proposals`: knobs
    and buttons standing off a face) into the network's parts before
    refinement (``-O proposals=0``: the network's parts alone). On the
    procedural test split (2 per category) it finds a microwave's missed dial
    (type 88.0 -> 88.5 %, no part spurious); partnet-dev is unchanged."""
    refine: str = "snap,pivot,sweep"
    """The steps of :func:`objectrec.refine.refine` taken on the result, comma
    separated (any of ``snap``, ``pivot``, ``sweep``; ``""`` or ``none``: the
    network's joints as predicted)."""


def _is_unit(v) -> bool:
    return not isinstance(v, bool) and isinstance(v, (int, float)) and 0 <= v <= 1


_RECORDED = {
    # option: (value when the checkpoint records none, what it must be, check)
    "confidence": (PAPER_CONFIDENCE, "in [0, 1]", _is_unit),
    "mirror": (False, "true or false", lambda v: isinstance(v, bool)),
}

RECORDED_OPTIONS: tuple[str, ...] = tuple(_RECORDED)
"""The options a checkpoint's ``config.json`` records for its reconstructor
(its ``reconstructor`` section), which a
:class:`ReconstructorConfig` leaves at None to mean "as recorded". They
belong to the network: the confidence head is trained towards the IoU of its
query's mask (quality focal loss), not towards the probability that the query
is a part, so the threshold that keeps the right parts is chosen on held-out
data when the network is trained; only a network trained on mirrored objects
predicts the same parts for an object and its mirror image. A warm start
(``objectrec train --init``) copies them, since they belong to the network it
continues."""


def recorded_options(
    folder: str | Path, config: ReconstructorConfig | None = None
) -> ReconstructorConfig:
    """``config`` with each of :data:`RECORDED_OPTIONS` it leaves at None read
    from ``folder/config.json``'s ``reconstructor`` section (if it records none:
    the paper's confidence 0.5, mirror off). The one place these are resolved;
    a recorded value of the wrong kind is a :class:`CheckpointError` naming the file."""
    config = config or ReconstructorConfig()
    missing = [key for key in RECORDED_OPTIONS if getattr(config, key) is None]
    if not missing:
        return config
    section = read_config(folder).get("reconstructor", {})
    resolved = {}
    for key in missing:
        default, expected, valid = _RECORDED[key]
        value = section.get(key, default)
        if not valid(value):
            path = Path(folder) / "config.json"
            raise CheckpointError(f"{path}: reconstructor.{key} must be {expected}, got {value!r}")
        resolved[key] = value
    return dataclasses.replace(config, **resolved)


def checkpoint_confidence(folder: str | Path) -> float:
    """The confidence threshold recorded with ``folder`` (:func:`recorded_options`)."""
    return float(recorded_options(folder).confidence)


def checkpoint_mirror(folder: str | Path) -> bool:
    """Whether ``folder`` records the mirror ensemble on (:func:`recorded_options`)."""
    return recorded_options(folder).mirror
