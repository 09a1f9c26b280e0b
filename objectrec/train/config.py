"""Training configuration: frozen dataclasses, one docstring per field."""

from __future__ import annotations

from dataclasses import asdict, dataclass, field, fields, replace
from typing import Any

__all__ = [
    "LOSS_TERMS",
    "MODULE_GROUP_NAMES",
    "StageConfig",
    "TrainConfig",
    "default_stages",
]

LOSS_TERMS: tuple[str, ...] = (
    "triplet",
    "mask_focal",
    "mask_dice",
    "score",
    "category",
    "part_class",
    "type",
    "axis",
    "origin",
    "limits",
    "structure",
)
"""Every named loss term (see :class:`~objectrec.train.criterion.SetCriterion`)."""

MOTION_TERMS: tuple[str, ...] = ("type", "axis", "origin", "limits")
"""The terms of ℓ_motion, whose weight is ramped up in stage III."""

MODULE_GROUP_NAMES: tuple[str, ...] = (
    "encoder", "reasoner", "query_init", "decoder", "regressor", "tree",
)  # fmt: skip


@dataclass(frozen=True)
class StageConfig:
    """One training stage: which losses, which modules learn, for how long."""

    name: str
    """Shown in the log (``I``, ``II``, ...)."""
    steps: int
    """Optimiser steps of this stage."""
    losses: tuple[str, ...]
    """Loss terms optimised (names in :data:`LOSS_TERMS`)."""
    trainable: tuple[str, ...]
    """Module groups that learn (``MODULE_GROUPS`` of the network); the rest is frozen."""
    lr: float = 5e-4
    """Base learning rate."""
    warmup: int = 50
    """Steps of linear warm-up from 1% of ``lr``."""
    motion_ramp: int = 0
    """Steps over which the weight of ℓ_motion rises linearly from 0 to 1 (0: none)."""

    def __post_init__(self) -> None:
        bad = sorted(set(self.losses) - set(LOSS_TERMS))
        if bad:
            raise ValueError(f"stage {self.name}: unknown loss terms {bad}")
        bad = sorted(set(self.trainable) - set(MODULE_GROUP_NAMES))
        if bad:
            raise ValueError(f"stage {self.name}: unknown module groups {bad}")
        if self.steps < 0:
            raise ValueError(f"stage {self.name}: steps must be >= 0, got {self.steps}")


def default_stages(scale: float = 1.0, lr: float = 5e-4) -> tuple[StageConfig, ...]:
    """The paper's four stages (App. A.2), ``scale`` x 1000 steps in the paper's
    epoch proportions 100 : 20 : 100 : 30 ... compressed: stage III gets the
    largest share here, since it is where the parts and joints are learnt.
    """

    def n(x: float) -> int:
        return max(1, round(x * scale))

    stage3 = ("triplet", "mask_focal", "mask_dice", "score", "part_class", *MOTION_TERMS)
    return (
        StageConfig("I", n(150), ("triplet",), ("encoder", "reasoner"), lr, n(20)),
        StageConfig("II", n(50), ("category",), ("query_init",), lr, n(10)),
        StageConfig(
            "III",
            n(1000),
            stage3,
            ("encoder", "reasoner", "query_init", "decoder", "regressor"),
            lr,
            n(50),
            motion_ramp=n(400),
        ),
        StageConfig("IV", n(100), ("structure",), ("tree",), lr, n(10)),
    )


def _default_weights() -> dict[str, float]:
    # Paper A.1: λ_triplet 0.2; mask, score, motion 1 (focal 1, dice 1; type,
    # dir, origin, limit 1); object category and structure CE 1. The part-class
    # CE (not weighted in the paper) gets 1.
    return {name: 1.0 for name in LOSS_TERMS} | {"triplet": 0.2}


@dataclass(frozen=True)
class TrainConfig:
    """How to train (model sizes are in :class:`~objectrec.model.ModelConfig`)."""

    data: tuple[str, ...] = ()
    """Shard directories (``objectrec data generate`` output)."""
    out: str = "runs/monoart"
    """Run folder: checkpoints, ``log.csv``, ``config.json``."""
    stages: tuple[StageConfig, ...] = field(default_factory=default_stages)
    """The stages, run in order."""
    batch_size: int = 4
    """Objects per step (paper: 4)."""
    points: int = 2048
    """Points per object per step, drawn at random from the shard's."""
    weights: dict[str, float] = field(default_factory=_default_weights)
    """Weight of each named loss term, applied in one place."""
    focal_gamma: float = 2.0
    """γ of the focal mask loss."""
    score_beta: float = 2.0
    """β of the quality focal confidence loss."""
    match_bce: float = 1.0
    """Weight of the BCE cost in Hungarian matching."""
    match_dice: float = 1.0
    """Weight of the Dice cost in Hungarian matching."""
    match_score: float = 1.0
    """Weight of the confidence reward in Hungarian matching (Mask2Former's
    class cost; 0 is the paper's mask-only cost). Without it duplicate queries
    share the confidence target and stay below the 0.5 threshold for long."""
    triplets: int = 512
    """Triplets sampled per object for ℓ_triplet."""
    weight_decay: float = 0.01
    """AdamW weight decay."""
    min_lr: float = 1e-6
    """Learning rate at the end of each stage's cosine decay."""
    grad_clip: float = 0.1
    """Max gradient norm (paper: 0.1)."""
    flip: bool = True
    """Augment by mirroring objects in x (joints mirrored with them)."""
    checkpoint_every: int = 200
    """Steps between checkpoints (and at the end of every stage)."""
    log_every: int = 10
    """Steps between rows of ``log.csv``."""
    device: str = "cpu"
    """``cpu`` or ``cuda``."""
    amp: bool = False
    """bf16 autocast for the forward pass."""
    threads: int = 0
    """torch CPU threads (0: torch's default)."""
    seed: int = 0
    """Seed of the model's initialisation and the data order."""

    def __post_init__(self) -> None:
        bad = sorted(set(self.weights) - set(LOSS_TERMS))
        if bad:
            raise ValueError(f"TrainConfig.weights: unknown loss terms {bad}")
        if self.batch_size <= 0 or self.points <= 0:
            raise ValueError("TrainConfig: batch_size and points must be > 0")

    @property
    def total_steps(self) -> int:
        return sum(s.steps for s in self.stages)

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> TrainConfig:
        known = {f.name for f in fields(cls)}
        values = {k: v for k, v in data.items() if k in known}
        if "stages" in values:
            values["stages"] = tuple(
                StageConfig(**{k: tuple(v) if isinstance(v, list) else v for k, v in s.items()})
                for s in values["stages"]
            )
        if "data" in values:
            values["data"] = tuple(values["data"])
        return cls(**values)

    def replace(self, **changes: Any) -> TrainConfig:
        return replace(self, **changes)
