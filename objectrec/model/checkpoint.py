"""Checkpoints: a folder with ``config.json`` and ``model.safetensors`` (no pickle).

``config.json`` holds ``{"model": ModelConfig fields, "train": {...},
"state": {"stage": ..., "step": ...}}``; only ``model`` is needed to rebuild
the network. Optimiser state for resuming lives beside them in
``optimizer.safetensors`` (written by :mod:`objectrec.train`).
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path
from typing import Any

import torch
import torch.nn.functional as F
from safetensors.torch import load_file, save_file

from .config import ModelConfig
from .network import MonoArtNet, build_model

__all__ = [
    "DEFAULT_CHECKPOINT", "CheckpointError", "load_checkpoint", "load_weights", "save_checkpoint",
]  # fmt: skip

DEFAULT_CHECKPOINT = Path(__file__).resolve().parent.parent / "weights"
"""The trained checkpoint shipped with the package (``objectrec/weights``)."""


class CheckpointError(Exception):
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


def load_weights(model: MonoArtNet, folder: str | Path, *, partial: bool = False) -> list[str]:
    """Load ``folder/model.safetensors`` into ``model``; return the names it lacked.

    ``partial``: parameters the file lacks keep their values (a warm start
    into a network with a branch the checkpoint was trained without); a
    tensor of the file the network has no place for is an error either way.

    A partial load also deepens the decoder: a checkpoint with fewer refinement
    blocks than ``model`` keeps its first blocks in place and its last block
    last, and the blocks inserted before it start as the identity
    (:meth:`RefinementBlock.pass_through`, their part-class head copied from the
    block before them; the checkpoint's last block for a first block), so the
    deeper network computes what the checkpoint did.

    A partial load also changes the tri-plane resolution: the learned position
    embedding of the tri-plane cells (``reasoner.position``, one row per cell)
    is resampled bilinearly to ``model``'s N_t, plane by plane; every other
    weight of the reasoner does not depend on N_t.
    """
    weights = Path(folder) / "model.safetensors"
    if not weights.exists():
        raise CheckpointError(f"{weights}: no such file")
    state = load_file(str(weights), device="cpu")
    if partial and _POSITION in state:
        state[_POSITION] = _resample_planes(state[_POSITION], model.reasoner.res)
    have, want = (_decoder_depth(state) if partial else 0), len(model.decoder.blocks)
    inserted = range(have - 1, want - 1) if 0 < have < want else range(0)
    if inserted:
        state = {_move_block(k, have - 1, want - 1): v for k, v in state.items()}
    try:
        result = model.load_state_dict(state, strict=not partial)
    except RuntimeError as e:
        raise CheckpointError(f"{weights}: does not fit the config ({e})") from e
    if result.unexpected_keys:
        unexpected = ", ".join(result.unexpected_keys)
        raise CheckpointError(f"{weights}: weights the network has no place for: {unexpected}")
    blocks = model.decoder.blocks
    for i in inserted:
        block, before = blocks[i], blocks[i - 1]
        block.pass_through()
        block.norm_cls.load_state_dict(before.norm_cls.state_dict())
        block.to_text.load_state_dict(before.to_text.state_dict())
        with torch.no_grad():
            block.logit_scale.copy_(before.logit_scale)
    return list(result.missing_keys)


_BLOCK = "decoder.blocks."
_POSITION = "reasoner.position"


def _resample_planes(position: torch.Tensor, res: int) -> torch.Tensor:
    """A (3 N², w) tri-plane embedding resampled bilinearly to (3 res², w)."""
    n = math.isqrt(position.shape[0] // 3)
    if 3 * n * n != position.shape[0] or n == res:
        return position
    planes = position.reshape(3, n, n, -1).permute(0, 3, 1, 2)
    planes = F.interpolate(planes, size=(res, res), mode="bilinear", align_corners=True)
    return planes.permute(0, 2, 3, 1).reshape(3 * res * res, -1).contiguous()


def _decoder_depth(state: dict[str, torch.Tensor]) -> int:
    """The number of refinement blocks a state dict holds."""
    found = {int(k[len(_BLOCK) :].split(".", 1)[0]) for k in state if k.startswith(_BLOCK)}
    return max(found) + 1 if found else 0


def _move_block(key: str, old: int, new: int) -> str:
    """``key`` renamed from refinement block ``old`` to block ``new`` (others unchanged)."""
    prefix = f"{_BLOCK}{old}."
    return f"{_BLOCK}{new}.{key[len(prefix) :]}" if key.startswith(prefix) else key
