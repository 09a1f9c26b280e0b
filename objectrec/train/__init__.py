"""objectrec.train: matching, losses and the four-stage training of the network."""

from .config import LOSS_TERMS, StageConfig, TrainConfig, default_stages
from .criterion import SetCriterion
from .loop import StepInfo, learning_rate, train
from .matcher import HungarianMatcher, mask_cost
from .targets import Batch, PartTargets, TrainingSet, collate_parts, rigid_parts

__all__ = [
    "LOSS_TERMS",
    "Batch",
    "HungarianMatcher",
    "PartTargets",
    "SetCriterion",
    "StageConfig",
    "StepInfo",
    "TrainConfig",
    "TrainingSet",
    "collate_parts",
    "default_stages",
    "learning_rate",
    "mask_cost",
    "rigid_parts",
    "train",
]
