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

``train`` reads as its table of contents: where the run starts (:func:`_start`:
a fresh network, a warm start from ``init`` by
:func:`~objectrec.train.warmstart.warm_start`, or ``out/last`` resumed), the
data (:func:`_batches`), each stage in turn (:func:`_run_stage`), the final save.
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
from typing import Any

import torch
from safetensors.torch import load_file, save_file
from torch.utils.data import DataLoader, RandomSampler

from objectrec.model.checkpoint import load_checkpoint, read_config, save_checkpoint
from objectrec.model.config import ModelConfig
from objectrec.model.network import MonoArtNet, build_model
from objectrec.model.reconstructor import RECORDED_OPTIONS

from .config import LOSS_TERMS, StageConfig, TrainConfig
from .criterion import SetCriterion
from .targets import Batch, TrainingSet, collate_parts
from .warmstart import warm_start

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
    the network ``model_cfg`` builds (:func:`~objectrec.train.warmstart.warm_start`);
    parameters the checkpoint lacks (a branch it was trained without) keep
    their initialisation. ``resume`` wins over it.
    """
    start = _start(cfg, model_cfg, resume=resume, init=init)
    device = _prepare(start.model, cfg)
    batches = _batches(cfg, start)
    criterion = SetCriterion(cfg, start.model.reasoner.log_temperature)
    out = Path(cfg.out)
    out.mkdir(parents=True, exist_ok=True)
    done = sum(s.steps for s in cfg.stages[: start.stage]) + start.step
    with _StepLog(out / "log.csv", resume, cfg.log_every) as step_log:
        run = _Run(cfg, start.model, criterion, batches, device, step_log, start.record, progress)
        for index in range(start.stage, len(cfg.stages)):
            done = _run_stage(run, index, start.step if index == start.stage else 0, done)
    final = out / "final"
    state = {"stage": len(cfg.stages), "step": done}
    save_checkpoint(final, start.model, {**start.record, "state": state})
    return final


@dataclass(frozen=True)
class _Start:
    """Where a run starts.

    Attributes:
        model: the network, built, warm-started or resumed.
        stage, step: the stage (index) and its step the run continues at.
        record: what every checkpoint of the run records beside the network and
            its state (``train``, ``init``, ``reconstructor``).
    """

    model: MonoArtNet
    stage: int
    step: int
    record: dict[str, Any]


def _start(
    cfg: TrainConfig, model_cfg: ModelConfig | None, *, resume: bool, init: str | Path | None
) -> _Start:
    """``out/last`` resumed if asked and there, else a new network (warm-started from ``init``)."""
    last = Path(cfg.out) / "last"
    share = _crease_share(cfg.data)
    if resume and (last / "config.json").exists():
        return _resumed(cfg, last, share)
    model_cfg = replace(model_cfg or ModelConfig(), crease_share=share)
    torch.manual_seed(cfg.seed)
    model = build_model(model_cfg)
    if init is not None:
        new = warm_start(model, init)
        log.info("warm start from %s (%d new tensors)", init, len(new))
    return _Start(model, 0, 0, _record(cfg, init, _inherited_options(init)))


def _resumed(cfg: TrainConfig, last: Path, share: float) -> _Start:
    """The run checkpointed in ``last``, where it stopped."""
    saved = read_config(last)
    model = load_checkpoint(last).train()
    if share != model.cfg.crease_share:
        raise ValueError(
            f"cannot resume {last}: its network was trained on points with crease share "
            f"{model.cfg.crease_share}, the data given now has {share}"
        )
    stage, step = saved["state"]["stage"], saved["state"]["stage_step"]
    log.info("resuming %s at stage %d step %d", last, stage, step)
    return _Start(model, stage, step, _record(cfg, saved.get("init"), saved.get("reconstructor")))


def _record(cfg: TrainConfig, init: str | Path | None, options: dict | None) -> dict[str, Any]:
    """The ``config.json`` sections of the run: its training config, where its
    weights started (for the record) and the reconstructor options it carries."""
    record: dict[str, Any] = {"train": cfg.to_dict()}
    if init is not None:
        record["init"] = str(init)
    if options:
        record["reconstructor"] = options
    return record


def _prepare(model: MonoArtNet, cfg: TrainConfig) -> torch.device:
    """Threads, device and seeds; the network on its device in training mode."""
    if cfg.threads > 0:
        torch.set_num_threads(cfg.threads)
    device = torch.device(cfg.device)
    model.to(device).train()
    random.seed(cfg.seed)
    return device


def _batches(cfg: TrainConfig, start: _Start) -> Iterator[Batch]:
    """Endless batches of ``cfg.data``, drawn as from ``start``'s stage and step."""
    from objectrec.data.dataset import ShardDataset

    model_cfg = start.model.cfg
    shards = ShardDataset(list(cfg.data), classes=model_cfg.part_classes, cache_shards=10**6)
    data = TrainingSet(
        shards, cfg.points, cfg.flip, model_cfg.categories, seed=cfg.seed + start.step
    )
    seed = cfg.seed * 1000 + start.stage * 100 + start.step
    loader = DataLoader(
        data, batch_size=cfg.batch_size,
        sampler=RandomSampler(data, generator=torch.Generator().manual_seed(seed)),
        collate_fn=collate_parts, drop_last=True,
    )  # fmt: skip
    while True:
        yield from loader


class _StepLog:
    """``log.csv``: a row at each stage's first step and every ``every`` steps."""

    def __init__(self, path: Path, resume: bool, every: int) -> None:
        new = not (resume and path.exists())
        self.every = every
        self.file = path.open("w" if new else "a", newline="")
        self.writer = csv.writer(self.file)
        if new:
            header = ["step", "stage", "stage_step", "lr", "loss", *LOSS_TERMS, "s_per_step"]
            self.writer.writerow(header)

    def __enter__(self) -> _StepLog:
        return self

    def __exit__(self, *exc) -> None:
        self.file.close()

    def write(self, info: StepInfo) -> None:
        if info.stage_step % self.every and info.stage_step != 1:
            return
        row = [info.step, info.stage, info.stage_step, f"{info.lr:.3g}", f"{info.loss:.5f}"]
        row += [f"{info.terms[n]:.5f}" if n in info.terms else "" for n in LOSS_TERMS]
        self.writer.writerow([*row, f"{info.seconds:.3f}"])
        self.file.flush()


@dataclass(frozen=True)
class _Run:
    """What every stage of a run uses."""

    cfg: TrainConfig
    model: MonoArtNet
    criterion: SetCriterion
    batches: Iterator[Batch]
    device: torch.device
    step_log: _StepLog
    record: dict[str, Any]
    progress: Callable[[StepInfo], None] | None

    @property
    def last(self) -> Path:
        return Path(self.cfg.out) / "last"


def _run_stage(run: _Run, index: int, first: int, done: int) -> int:
    """Stage ``index`` from its step ``first``, the run having made ``done``
    steps before; checkpoints on the way and at its end; returns the run's steps."""
    stage = run.cfg.stages[index]
    params = _set_trainable(run.model, stage.trainable)
    opt = _optimizer(params, run.cfg, stage.lr)
    if first > 0:
        _load_optimizer(run.last / "optimizer.safetensors", run.model, opt)
    for k in range(first, stage.steps):
        done += 1
        info = _step(run, stage, k, opt, params, done)
        run.step_log.write(info)
        if run.progress is not None:
            run.progress(info)
        if (k + 1) % run.cfg.checkpoint_every == 0 and k + 1 < stage.steps:
            _checkpoint(run, index, k + 1, done, opt)
    _checkpoint(run, index + 1, 0, done, opt)
    return done


def _step(
    run: _Run,
    stage: StageConfig,
    k: int,
    opt: torch.optim.Optimizer,
    params: list[torch.nn.Parameter],
    done: int,
) -> StepInfo:
    """One optimiser step, step ``k`` of ``stage`` and the run's ``done``-th."""
    t0 = time.perf_counter()
    lr = learning_rate(stage, k, run.cfg.min_lr)
    for g in opt.param_groups:
        g["lr"] = lr
    batch = next(run.batches).to(run.device)
    loss, terms = _loss(run, stage, k, batch)
    loss_value = float(loss.detach())
    if not math.isfinite(loss_value):
        raise FloatingPointError(f"stage {stage.name} step {k}: loss is {loss_value}")
    opt.zero_grad(set_to_none=True)
    loss.backward()
    torch.nn.utils.clip_grad_norm_(params, run.cfg.grad_clip)
    opt.step()
    seconds = time.perf_counter() - t0
    values = {n: float(v.detach()) for n, v in terms.items()}
    return StepInfo(done, run.cfg.total_steps, stage.name, k + 1, loss_value, values, lr, seconds)


def _loss(
    run: _Run, stage: StageConfig, k: int, batch: Batch
) -> tuple[torch.Tensor, dict[str, torch.Tensor]]:
    """The stage's loss on ``batch`` at its step ``k`` (ℓ_motion ramped), and its terms."""
    motion = min(1.0, (k + 1) / stage.motion_ramp) if stage.motion_ramp else 1.0
    model = run.model
    with torch.autocast(run.device.type, dtype=torch.bfloat16, enabled=run.cfg.amp):
        if set(stage.losses) == {"triplet"}:  # stage I: the point features alone
            output = _FeaturesOnly(model.features(batch.points, batch.normals)[1])
        else:
            output = model(batch.points, batch.normals)
    return run.criterion(output, batch, stage.losses, motion_scale=motion)


def _checkpoint(run: _Run, stage: int, stage_step: int, done: int, opt) -> None:
    """``out/last``: the network, its state and the optimiser's, to resume from."""
    state = {"stage": stage, "stage_step": stage_step, "step": done}
    save_checkpoint(run.last, run.model, {**run.record, "state": state})
    _save_optimizer(run.last / "optimizer.safetensors", run.model, opt)
