"""The training loop: stages in order, AdamW, warm-up + cosine, clipping, resume.

``train(cfg, model_cfg)`` runs every stage of ``cfg.stages`` in order. In
each, only the stage's module groups learn (the others are frozen, as in the
paper's schedule), a fresh AdamW starts with a linear warm-up from 1% of the
stage's rate and a cosine decay to ``min_lr``, and gradients are clipped to
``grad_clip``. Every ``checkpoint_every`` steps and at the end of each stage
``out/last/`` gets ``config.json`` + ``model.safetensors`` +
``optimizer.safetensors``; ``train(..., resume=True)`` continues from there.
``out/final/`` is the trained network alone. ``out/log.csv`` has one row per
``log_every`` steps.
"""

from __future__ import annotations

import csv
import logging
import math
import random
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, replace
from pathlib import Path

import torch
from safetensors.torch import load_file, save_file
from torch.utils.data import DataLoader, RandomSampler

from objectrec.model.checkpoint import (
    load_checkpoint,
    load_weights,
    read_config,
    save_checkpoint,
)  # fmt: skip
from objectrec.model.config import ModelConfig
from objectrec.model.network import MonoArtNet, build_model
from objectrec.model.reconstructor import RECORDED_OPTIONS

from .config import LOSS_TERMS, StageConfig, TrainConfig
from .criterion import SetCriterion
from .targets import Batch, TrainingSet, collate_parts

__all__ = ["StepInfo", "learning_rate", "train"]

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class StepInfo:
    """What the progress callback receives after every step."""

    step: int
    """Global step, 1-based."""
    total: int
    stage: str
    stage_step: int
    loss: float
    terms: dict[str, float]
    lr: float
    seconds: float
    """Wall time of this step."""


def learning_rate(stage: StageConfig, step: int, min_lr: float) -> float:
    """Rate at ``step`` (0-based): warm-up from 1% of ``stage.lr``, then cosine to ``min_lr``."""
    if stage.warmup > 0 and step < stage.warmup:
        return stage.lr * (0.01 + 0.99 * step / stage.warmup)
    rest = max(stage.steps - stage.warmup, 1)
    t = min(max(step - stage.warmup, 0) / rest, 1.0)
    return min_lr + (stage.lr - min_lr) * 0.5 * (1 + math.cos(math.pi * t))


def _batches(loader: DataLoader) -> Iterator[Batch]:
    while True:
        yield from loader


def _set_trainable(model: MonoArtNet, groups: tuple[str, ...]) -> list[torch.nn.Parameter]:
    params = []
    for name, group in model.parameter_groups().items():
        for p in group:
            p.requires_grad_(name in groups)
            if name in groups:
                params.append(p)
    return params


def _optimizer(params, cfg: TrainConfig, lr: float) -> torch.optim.AdamW:
    return torch.optim.AdamW(params, lr=lr, weight_decay=cfg.weight_decay)


def _save_optimizer(path: Path, model: MonoArtNet, opt: torch.optim.Optimizer) -> None:
    names = {id(p): n for n, p in model.named_parameters()}
    tensors = {}
    for p, state in opt.state.items():
        for key, value in state.items():
            if torch.is_tensor(value):
                tensors[f"{names[id(p)]}::{key}"] = value.detach().cpu().contiguous()
    tmp = path.with_suffix(".tmp")
    save_file(tensors, str(tmp))
    tmp.replace(path)


def _load_optimizer(path: Path, model: MonoArtNet, opt: torch.optim.Optimizer) -> None:
    if not path.exists():
        return
    saved = load_file(str(path))
    params = dict(model.named_parameters())
    for key, value in saved.items():
        name, _, field = key.partition("::")
        p = params[name]
        if any(p is q for g in opt.param_groups for q in g["params"]):
            opt.state[p][field] = value.to(p.device)


class _FeaturesOnly:
    """What stage I's criterion needs when only the triplet loss is on."""

    def __init__(self, h: torch.Tensor) -> None:
        self.point_features = h


def _inherited_options(init: str | Path | None) -> dict | None:
    """The reconstructor options recorded with ``init`` (its threshold, its
    mirror ensemble), marked as inherited, for the checkpoint that continues it;
    None when there are none. Its notes on how they were chosen are not copied:
    they were measured on the init's network, not on this one."""
    if init is None:
        return None
    recorded = read_config(init).get("reconstructor", {})
    options = {k: recorded[k] for k in RECORDED_OPTIONS if k in recorded}
    return {**options, "inherited_from": str(init)} if options else None


def _crease_share(roots: Sequence[str | Path]) -> float:
    """The ``crease_share`` every dataset in ``roots`` was sampled with (they must agree).

    The network is fed points drawn the way its training points were, so the
    share goes into its :class:`ModelConfig` for the reconstructor.
    """
    from objectrec.data.shards import read_spec

    shares = {str(root): read_spec(root).observation.crease_share for root in roots}
    if len(set(shares.values())) > 1:
        listed = ", ".join(f"{root} {share}" for root, share in shares.items())
        raise ValueError(f"training data sampled with different crease shares: {listed}")
    return next(iter(shares.values()))


def train(
    cfg: TrainConfig,
    model_cfg: ModelConfig | None = None,
    *,
    resume: bool = False,
    init: str | Path | None = None,
    progress: Callable[[StepInfo], None] | None = None,
) -> Path:
    """Train and return the folder of the final checkpoint (``out/final``).

    ``init`` warm-starts from a checkpoint folder: its weights are loaded into
    the network ``model_cfg`` builds; parameters the checkpoint lacks (a branch
    it was trained without) keep their initialisation. ``resume`` wins over it.
    """
    from objectrec.data.dataset import ShardDataset

    out = Path(cfg.out)
    last = out / "last"
    start_stage, start_step = 0, 0
    saved: dict = {}
    share = _crease_share(cfg.data)
    if resume and (last / "config.json").exists():
        saved = read_config(last)
        model = load_checkpoint(last).train()
        model_cfg = model.cfg
        if share != model_cfg.crease_share:
            raise ValueError(
                f"cannot resume {last}: its network was trained on points with crease share "
                f"{model_cfg.crease_share}, the data given now has {share}"
            )
        start_stage, start_step = saved["state"]["stage"], saved["state"]["stage_step"]
        log.info("resuming %s at stage %d step %d", last, start_stage, start_step)
    else:
        model_cfg = replace(model_cfg or ModelConfig(), crease_share=share)
        torch.manual_seed(cfg.seed)
        model = build_model(model_cfg)
        if init is not None:
            new = load_weights(model, init, partial=True)
            log.info("warm start from %s (%d new tensors)", init, len(new))
    if cfg.threads > 0:
        torch.set_num_threads(cfg.threads)
    device = torch.device(cfg.device)
    model.to(device).train()
    random.seed(cfg.seed)

    shards = ShardDataset(list(cfg.data), classes=model_cfg.part_classes, cache_shards=10**6)
    data = TrainingSet(
        shards, cfg.points, cfg.flip, model_cfg.categories, seed=cfg.seed + start_step
    )
    generator = torch.Generator().manual_seed(cfg.seed * 1000 + start_stage * 100 + start_step)
    loader = DataLoader(
        data, batch_size=cfg.batch_size, sampler=RandomSampler(data, generator=generator),
        collate_fn=collate_parts, drop_last=True,
    )  # fmt: skip
    batches = _batches(loader)
    criterion = SetCriterion(cfg, model.reasoner.log_temperature)
    out.mkdir(parents=True, exist_ok=True)
    log_path = out / "log.csv"
    new_log = not (resume and log_path.exists())
    log_file = log_path.open("w" if new_log else "a", newline="")
    writer = csv.writer(log_file)
    if new_log:
        writer.writerow(["step", "stage", "stage_step", "lr", "loss", *LOSS_TERMS, "s_per_step"])
    total = cfg.total_steps
    done = sum(s.steps for s in cfg.stages[:start_stage]) + start_step
    extra = {"train": cfg.to_dict()}
    warm_from = saved.get("init") if saved else init
    if warm_from is not None:
        extra["init"] = str(warm_from)  # where the weights started, for the record
    options = saved.get("reconstructor") if saved else _inherited_options(init)
    if options:
        extra["reconstructor"] = options

    def checkpoint(stage_index: int, stage_step: int, opt) -> None:
        state = {"stage": stage_index, "stage_step": stage_step, "step": done}
        save_checkpoint(last, model, {**extra, "state": state})
        _save_optimizer(last / "optimizer.safetensors", model, opt)

    try:
        for si in range(start_stage, len(cfg.stages)):
            stage = cfg.stages[si]
            params = _set_trainable(model, stage.trainable)
            first = start_step if si == start_stage else 0
            opt = _optimizer(params, cfg, stage.lr)
            if first > 0:
                _load_optimizer(last / "optimizer.safetensors", model, opt)
            features_only = set(stage.losses) == {"triplet"}
            for k in range(first, stage.steps):
                t0 = time.perf_counter()
                lr = learning_rate(stage, k, cfg.min_lr)
                for g in opt.param_groups:
                    g["lr"] = lr
                batch = next(batches).to(device)
                motion = min(1.0, (k + 1) / stage.motion_ramp) if stage.motion_ramp else 1.0
                with torch.autocast(device.type, dtype=torch.bfloat16, enabled=cfg.amp):
                    if features_only:
                        _, h = model.features(batch.points, batch.normals)
                        output = _FeaturesOnly(h)
                    else:
                        output = model(batch.points, batch.normals)
                loss, terms = criterion(output, batch, stage.losses, motion_scale=motion)
                loss_value = float(loss.detach())
                if not math.isfinite(loss_value):
                    raise FloatingPointError(f"stage {stage.name} step {k}: loss is {loss_value}")
                opt.zero_grad(set_to_none=True)
                loss.backward()
                torch.nn.utils.clip_grad_norm_(params, cfg.grad_clip)
                opt.step()
                done += 1
                seconds = time.perf_counter() - t0
                values = {n: float(v.detach()) for n, v in terms.items()}
                if (k + 1) % cfg.log_every == 0 or k == 0:
                    row = [done, stage.name, k + 1, f"{lr:.3g}", f"{loss_value:.5f}"]
                    row += [f"{values[n]:.5f}" if n in values else "" for n in LOSS_TERMS]
                    writer.writerow([*row, f"{seconds:.3f}"])
                    log_file.flush()
                if progress is not None:
                    progress(
                        StepInfo(done, total, stage.name, k + 1, loss_value, values, lr, seconds)
                    )
                if (k + 1) % cfg.checkpoint_every == 0 and k + 1 < stage.steps:
                    checkpoint(si, k + 1, opt)
            checkpoint(si + 1, 0, opt)
    finally:
        log_file.close()
    final = out / "final"
    save_checkpoint(final, model, {**extra, "state": {"stage": len(cfg.stages), "step": done}})
    return final
