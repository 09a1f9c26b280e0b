"""Warm starts: a checkpoint's weights fitted into a network that grew since.

``warm_start(model, folder)`` loads ``folder/model.safetensors`` into ``model``
(``objectrec train --init``), which may differ from the checkpoint's network
in three ways, each made to start computing what the checkpoint did:

- a branch the checkpoint was trained without (``local_k``,
  ``position_bands``): its parameters keep their initialisation (their output
  projections start at zero);
- more refinement blocks: the checkpoint's first blocks stay in place and its
  last block stays last; the blocks inserted before it start as the identity
  (:meth:`~objectrec.model.decoder.RefinementBlock.pass_through`), their
  part-class head copied from the block before them (the checkpoint's last
  block for a first block);
- another tri-plane resolution: the learned embedding of the tri-plane cells
  (``reasoner.position``, one row per cell) is resampled bilinearly to the
  network's N_t, plane by plane; no other weight of the reasoner depends on N_t.

A tensor of the checkpoint the network has no place for is an error. Loading a
checkpoint for inference is :func:`objectrec.model.checkpoint.load_checkpoint`,
a plain strict load.
"""

from __future__ import annotations

import math
from pathlib import Path

import torch
import torch.nn.functional as F

from objectrec.model.checkpoint import CheckpointError, read_weights
from objectrec.model.network import MonoArtNet

__all__ = ["warm_start"]

_BLOCK = "decoder.blocks."
_POSITION = "reasoner.position"


def warm_start(model: MonoArtNet, folder: str | Path) -> list[str]:
    """Load ``folder``'s weights into ``model`` (see the module doc); return the
    names of the parameters the checkpoint lacked, which keep their values."""
    weights = Path(folder) / "model.safetensors"
    state = read_weights(folder)
    if _POSITION in state:
        state[_POSITION] = _resample_planes(state[_POSITION], model.reasoner.res)
    state, inserted = _deepen(state, len(model.decoder.blocks))
    try:
        result = model.load_state_dict(state, strict=False)
    except RuntimeError as e:
        raise CheckpointError(f"{weights}: does not fit the config ({e})") from e
    if result.unexpected_keys:
        unexpected = ", ".join(result.unexpected_keys)
        raise CheckpointError(f"{weights}: weights the network has no place for: {unexpected}")
    _start_as_identity(model, inserted)
    return list(result.missing_keys)


def _resample_planes(position: torch.Tensor, res: int) -> torch.Tensor:
    """A (3 N², w) tri-plane embedding resampled bilinearly to (3 res², w)."""
    n = math.isqrt(position.shape[0] // 3)
    if 3 * n * n != position.shape[0] or n == res:
        return position
    planes = position.reshape(3, n, n, -1).permute(0, 3, 1, 2)
    planes = F.interpolate(planes, size=(res, res), mode="bilinear", align_corners=True)
    return planes.permute(0, 2, 3, 1).reshape(3 * res * res, -1).contiguous()


def _deepen(state: dict[str, torch.Tensor], want: int) -> tuple[dict[str, torch.Tensor], range]:
    """``state`` with its last refinement block moved to block ``want - 1``, and
    the indices of the blocks left empty before it (none if it has ``want`` or more)."""
    have = _decoder_depth(state)
    if not 0 < have < want:
        return state, range(0)
    moved = {_move_block(k, have - 1, want - 1): v for k, v in state.items()}
    return moved, range(have - 1, want - 1)


def _start_as_identity(model: MonoArtNet, inserted: range) -> None:
    """Make the refinement blocks ``inserted`` the identity, with the part-class
    head of the block before each."""
    blocks = model.decoder.blocks
    for i in inserted:
        block, before = blocks[i], blocks[i - 1]
        block.pass_through()
        block.norm_cls.load_state_dict(before.norm_cls.state_dict())
        block.to_text.load_state_dict(before.to_text.state_dict())
        with torch.no_grad():
            block.logit_scale.copy_(before.logit_scale)


def _decoder_depth(state: dict[str, torch.Tensor]) -> int:
    """The number of refinement blocks a state dict holds."""
    found = {int(k[len(_BLOCK) :].split(".", 1)[0]) for k in state if k.startswith(_BLOCK)}
    return max(found) + 1 if found else 0


def _move_block(key: str, old: int, new: int) -> str:
    """``key`` renamed from refinement block ``old`` to block ``new`` (others unchanged)."""
    prefix = f"{_BLOCK}{old}."
    return f"{_BLOCK}{new}.{key[len(prefix) :]}" if key.startswith(prefix) else key
