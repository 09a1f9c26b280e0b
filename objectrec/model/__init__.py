"""objectrec.model: the MonoArt-style articulation network, sized for a CPU."""

from .checkpoint import DEFAULT_CHECKPOINT, CheckpointError, load_checkpoint, save_checkpoint
from .config import ModelConfig
from .geometry import GeometryEncoder, VoxelLatent
from .network import ModelOutput, MonoArtNet, build_model
from .tree import build_tree, is_tree
from .vocab import CATEGORIES, PART_CLASSES

__all__ = [
    "CATEGORIES",
    "DEFAULT_CHECKPOINT",
    "PART_CLASSES",
    "CheckpointError",
    "GeometryEncoder",
    "ModelConfig",
    "ModelOutput",
    "MonoArtNet",
    "VoxelLatent",
    "build_model",
    "build_tree",
    "is_tree",
    "load_checkpoint",
    "save_checkpoint",
]
