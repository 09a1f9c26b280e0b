"""``objectrec train``: train the articulation network on shard directories.

    objectrec train --data .scratch/data/train --out runs/monoart [--recipe monoart] \\
        [--steps 150,50,1000,100] [--lr 5e-4] [--batch-size 4] [--points 2048] \\
        [--queries 24] [--decoder-layers 6] [--triplane 24] [--d2 128] [--local-k 16] \\
        [--position-bands 8] [--match-score 1.0] [--init CHECKPOINT] [--device cpu|cuda] \\
        [--threads N] [--amp] [--resume] [-v]

Starts from a recipe (``--recipe NAME``: ``objectrec/configs/NAME.json`` or a
JSON path; :mod:`objectrec.train.recipe`), or without one from the defaults
(the shipped architecture, the paper's four stages); every option given
overrides it. Runs the stages in order, shows a progress bar with the ETA,
writes ``OUT/log.csv``, checkpoints to ``OUT/last/`` (``--resume`` continues
from it) and the trained network to ``OUT/final/``. Exit code 0 on success, 1
on a training error, 2 on bad arguments.
"""

from __future__ import annotations

import argparse
import logging
import sys
from dataclasses import replace

from objectrec.model.config import ModelConfig

from .config import TrainConfig
from .recipe import load_recipe

_MODEL_OPTIONS = ("queries", "d2", "decoder_layers", "triplane", "local_k", "position_bands")
_TRAIN_OPTIONS = (
    "batch_size", "points", "match_score", "checkpoint_every", "device", "threads", "amp", "seed",
)  # fmt: skip


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="objectrec train", description="train the articulation network",
        epilog="Options left out take the recipe's values (without --recipe: ModelConfig's and "
        "TrainConfig's defaults; with --init and no --recipe, the network is --init's).",
    )  # fmt: skip
    p.add_argument("--data", nargs="+", required=True, help="shard directories")
    p.add_argument("--out", required=True, help="run folder")
    p.add_argument(
        "--recipe", metavar="NAME",
        help="start from objectrec/configs/NAME.json (monoart: the shipped network) or a JSON file",
    )  # fmt: skip
    p.add_argument("--steps", help="steps of stages I,II,III,IV (default 150,50,1000,100)")
    p.add_argument("--lr", type=float, help="base learning rate of every stage (default 5e-4)")
    p.add_argument("--batch-size", type=int, help=f"default {TrainConfig.batch_size}")
    p.add_argument(
        "--points", type=int, help=f"points per object per step (default {TrainConfig.points})"
    )
    p.add_argument("--queries", type=int, help=f"N_q (default {ModelConfig.queries})")
    p.add_argument(
        "--decoder-layers", type=int,
        help=f"refinement blocks L (default {ModelConfig.decoder_layers}); more than --init's "
        "deepens its decoder, the new blocks starting as the identity",
    )  # fmt: skip
    p.add_argument(
        "--triplane", type=int,
        help=f"tri-plane resolution N_t (default {ModelConfig.triplane}); another than "
        "--init's resamples its learned cell embedding",
    )  # fmt: skip
    p.add_argument("--d2", type=int, help=f"width of H and the queries (default {ModelConfig.d2})")
    p.add_argument(
        "--local-k", type=int,
        help=f"k of the local point branch (0: off; default {ModelConfig.local_k})",
    )  # fmt: skip
    p.add_argument(
        "--position-bands", type=int,
        help=f"octaves of the Fourier position term of H (0: off; default "
        f"{ModelConfig.position_bands})",
    )  # fmt: skip
    p.add_argument(
        "--match-score", type=float,
        help="weight of the confidence reward in matching (0: the paper's mask-only cost; "
        f"default {TrainConfig.match_score})",
    )  # fmt: skip
    p.add_argument("--checkpoint-every", type=int, help="steps between checkpoints")
    p.add_argument("--device", help="cpu or cuda")
    p.add_argument("--threads", type=int, help="torch CPU threads (0: torch's default)")
    p.add_argument("--amp", action=argparse.BooleanOptionalAction, help="bf16 autocast")
    p.add_argument("--seed", type=int)
    p.add_argument(
        "--init", metavar="CHECKPOINT",
        help="warm start: its weights are loaded into the network (parameters it lacks keep "
        "their initialisation); the motion ramp is off",
    )  # fmt: skip
    p.add_argument("--resume", action="store_true", help="continue from OUT/last")
    p.add_argument("-v", "--verbose", action="store_true")
    return p


def _stages(base: TrainConfig, args: argparse.Namespace):
    """``base``'s stages with ``--steps`` and ``--lr`` applied (warm-up and
    motion ramp scaled with the steps; no ramp for a warm start)."""
    stages = base.stages
    if args.steps is not None:
        try:
            steps = [int(x) for x in args.steps.split(",")]
        except ValueError:
            steps = []
        if len(steps) != len(stages):
            raise ValueError(
                f"--steps: expected {len(stages)} comma-separated integers, got {args.steps!r}"
            )
        stages = tuple(
            replace(
                stage, steps=n, warmup=min(stage.warmup, n // 5),
                motion_ramp=round(stage.motion_ramp * n / max(stage.steps, 1)),
            )
            for stage, n in zip(stages, steps, strict=True)
        )  # fmt: skip
    if args.lr is not None:
        stages = tuple(replace(stage, lr=args.lr) for stage in stages)
    if args.init:  # a warm start has learnt motion already: no ramp
        stages = tuple(replace(stage, motion_ramp=0) for stage in stages)
    return stages


def _configs(args: argparse.Namespace) -> tuple[TrainConfig, ModelConfig]:
    """The run's configs: the recipe's (or the defaults, or --init's network),
    with every option given on the command line applied."""
    from objectrec.model.checkpoint import read_config

    init_cfg = ModelConfig.from_dict(read_config(args.init)["model"]) if args.init else None
    if args.recipe:
        recipe = load_recipe(args.recipe)
        train_cfg, model_cfg = recipe.train, recipe.model
    else:
        train_cfg, model_cfg = TrainConfig(), init_cfg or ModelConfig()
    given = {k: getattr(args, k) for k in _TRAIN_OPTIONS if getattr(args, k) is not None}
    train_cfg = replace(
        train_cfg, data=tuple(args.data), out=args.out, stages=_stages(train_cfg, args), **given
    )
    given = {k: getattr(args, k) for k in _MODEL_OPTIONS if getattr(args, k) is not None}
    model_cfg = replace(model_cfg, **given)
    if init_cfg is not None and model_cfg.decoder_layers < init_cfg.decoder_layers:
        raise ValueError(
            f"--decoder-layers {model_cfg.decoder_layers}: fewer than the "
            f"{init_cfg.decoder_layers} of --init {args.init} (a decoder only deepens)"
        )
    return train_cfg, model_cfg


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    logging.basicConfig(
        level=logging.INFO if args.verbose else logging.WARNING, format="%(message)s"
    )
    from objectrec.model.checkpoint import CheckpointError

    try:
        cfg, model_cfg = _configs(args)
    except (ValueError, KeyError, OSError, CheckpointError) as e:
        sys.stderr.write(f"objectrec train: {e}\n")
        return 2

    from rich.progress import (
        BarColumn,
        Progress,
        TextColumn,
        TimeElapsedColumn,
        TimeRemainingColumn,
    )

    from .loop import train

    columns = (
        TextColumn("stage {task.fields[stage]}"),
        BarColumn(),
        TextColumn("{task.completed}/{task.total}"),
        TextColumn("loss {task.fields[loss]:.4f}"), TimeElapsedColumn(), TextColumn("ETA"),
        TimeRemainingColumn(),
    )  # fmt: skip
    try:
        with Progress(*columns, disable=not sys.stderr.isatty()) as bar:
            task = bar.add_task("train", total=cfg.total_steps, stage="-", loss=float("nan"))

            def progress(info) -> None:
                bar.update(task, completed=info.step, stage=info.stage, loss=info.loss)

            final = train(cfg, model_cfg, resume=args.resume, init=args.init, progress=progress)
    except Exception as e:
        logging.getLogger(__name__).debug("training failed", exc_info=True)
        sys.stderr.write(f"objectrec train: {type(e).__name__}: {e}\n")
        return 1
    sys.stdout.write(f"{final}\n")
    return 0
