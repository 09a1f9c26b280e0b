"""Checkpoints: a folder with ``config.json`` and ``model.safetensors`` (no pickle).

``config.json`` holds ``{"model": ModelConfig fields, "train": {...},
"state": {"stage": ..., "step": ...}}``; only ``model`` is needed to rebuild
the network. Optimiser state for resuming lives beside them in
``optimizer.safetensors`` (written by :mod:`objectrec.train`).
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import torch
from safetensors.torch import load_file, save_file

from ..errors import ObjectrecError
from .config import ModelConfig
from .network import MonoArtNet, build_model

__all__ = [
    "DEFAULT_CHECKPOINT", "CheckpointError", "load_checkpoint", "load_weights", "read_config",
    "read_weights", "save_checkpoint",
]  # fmt: skip

DEFAULT_CHECKPOINT = Path(__file__).resolve().parent.parent / "weights"
"""The trained checkpoint shipped with the package (``objectrec/weights``)."""


class CheckpointError(ObjectrecError):
    """A checkpoint folder is missing, incomplete or does not fit the model."""


def save_checkpoint(
    folder: str | Path, model: MonoArtNet, extra: dict[str, Any] | None = None
) -> Path:
    """Write ``config.json`` and ``model.safetensors`` to ``folder`` (atomically per file)."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    state = {k: v.detach().to("cpu").contiguous() for k, v in model.state_dict().items()}
    tmp = folder / ".model.safetensors.tmp"
    save_file(state, str(tmp))
    os.replace(tmp, folder / "model.safetensors")
    config = {"model": model.cfg.to_dict(), **(extra or {})}
    tmp = folder / ".config.json.tmp"
    tmp.write_text(json.dumps(config, indent=2) + "\n")
    os.replace(tmp, folder / "config.json")
    return folder


def read_config(folder: str | Path) -> dict[str, Any]:
    path = Path(folder) / "config.json"
    try:
        return json.loads(path.read_text())
    except FileNotFoundError as e:
        raise CheckpointError(f"{path}: no such file (not a checkpoint folder)") from e
    except json.JSONDecodeError as e:
        raise CheckpointError(f"{path}: not valid JSON ({e})") from e


def load_checkpoint(folder: str | Path = DEFAULT_CHECKPOINT, device: str = "cpu") -> MonoArtNet:
    """Rebuild the network from ``folder`` and load its weights, in eval mode."""
    folder = Path(folder)
    config = read_config(folder)
    try:
        cfg = ModelConfig.from_dict(config["model"])
    except (KeyError, TypeError, ValueError) as e:
        raise CheckpointError(f"{folder / 'config.json'}: bad model config ({e})") from e
    model = build_model(cfg)
    load_weights(model, folder)
    return model.to(torch.device(device)).eval()


def read_weights(folder: str | Path) -> dict[str, torch.Tensor]:
    """The tensors of ``folder/model.safetensors``, on the CPU."""
    weights = Path(folder) / "model.safetensors"
    if not weights.exists():
        raise CheckpointError(f"{weights}: no such file")
    return load_file(str(weights), device="cpu")


def load_weights(model: MonoArtNet, folder: str | Path) -> None:
    """Load ``folder/model.safetensors`` into ``model``, which it must fit exactly.

    A warm start into a network that differs from the checkpoint's is
    :func:`objectrec.train.warmstart.warm_start`.
    """
    state = read_weights(folder)
    try:
        model.load_state_dict(state, strict=True)
    except RuntimeError as e:
        weights = Path(folder) / "model.safetensors"
        raise CheckpointError(f"{weights}: does not fit the config ({e})") from e
