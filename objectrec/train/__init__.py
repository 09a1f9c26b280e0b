"""objectrec.train: matching, losses and the four-stage training of the network."""

from .config import LOSS_TERMS, StageConfig, TrainConfig, default_stages
from .criterion import SetCriterion
from .loop import StepInfo, learning_rate, train
from .matcher import HungarianMatcher, mask_cost
from .recipe import Recipe, RecipeError, load_recipe
from .targets import Batch, PartTargets, TrainingSet, collate_parts, rigid_parts

__all__ = [
    "LOSS_TERMS",
    "Batch",
    "HungarianMatcher",
    "PartTargets",
    "Recipe",
    "RecipeError",
    "SetCriterion",
    "StageConfig",
    "StepInfo",
    "TrainConfig",
    "TrainingSet",
    "collate_parts",
    "default_stages",
    "learning_rate",
    "load_recipe",
    "mask_cost",
    "rigid_parts",
    "train",
]
