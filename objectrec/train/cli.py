"""``objectrec train``: train the articulation network on shard directories.

    objectrec train --data .scratch/data/train --out runs/monoart \\
        [--steps 150,50,1000,100] [--lr 5e-4] [--batch-size 4] [--points 2048] \\
        [--queries 24] [--decoder-layers 3] [--triplane 24] [--d2 128] \\
        [--match-score 1.0] [--local-k 16] \\
        [--position-bands 8] [--init CHECKPOINT] [--device cpu|cuda] [--threads N] [--amp] \\
        [--resume] [-v]

Runs the four stages in order (``--steps`` gives each stage's step count),
shows a progress bar with the ETA, writes ``OUT/log.csv``, checkpoints to
``OUT/last/`` (``--resume`` continues from it) and the trained network to
``OUT/final/``. Exit code 0 on success, 1 on a
training error, 2 on bad arguments.
"""

from __future__ import annotations

import argparse
import logging
import sys
from dataclasses import replace

from objectrec.model.config import ModelConfig

from .config import TrainConfig, default_stages


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="objectrec train", description="train the articulation network"
    )
    p.add_argument("--data", nargs="+", required=True, help="shard directories")
    p.add_argument("--out", required=True, help="run folder")
    p.add_argument(
        "--steps", default="150,50,1000,100",
        help="steps of stages I,II,III,IV",
    )  # fmt: skip
    p.add_argument("--lr", type=float, default=5e-4, help="base learning rate of every stage")
    p.add_argument("--batch-size", type=int, default=4)
    p.add_argument("--points", type=int, default=2048, help="points per object per step")
    p.add_argument("--queries", type=int, default=ModelConfig.queries)
    p.add_argument(
        "--decoder-layers", type=int, default=None,
        help=f"refinement blocks L (default: {ModelConfig.decoder_layers}, or --init's; more than "
        "--init's deepens its decoder, the new blocks starting as the identity)",
    )  # fmt: skip
    p.add_argument(
        "--triplane", type=int, default=None,
        help=f"tri-plane resolution N_t (default: {ModelConfig.triplane}, or --init's; another "
        "than --init's resamples its learned cell embedding)",
    )  # fmt: skip
    p.add_argument("--d2", type=int, default=ModelConfig.d2)
    p.add_argument(
        "--match-score", type=float, default=1.0,
        help="weight of the confidence reward in matching (0: the paper's mask-only cost)",
    )  # fmt: skip
    p.add_argument("--checkpoint-every", type=int, default=200)
    p.add_argument("--device", default="cpu")
    p.add_argument("--threads", type=int, default=0, help="torch CPU threads (0: default)")
    p.add_argument("--amp", action="store_true", help="bf16 autocast")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument(
        "--local-k", type=int, default=None,
        help="k of the local point branch (0: off; default: ModelConfig's, or --init's)",
    )  # fmt: skip
    p.add_argument(
        "--position-bands", type=int, default=None,
        help="octaves of the Fourier position term of H (0: off; default: ModelConfig's, or "
        "--init's)",
    )  # fmt: skip
    p.add_argument(
        "--init", metavar="CHECKPOINT",
        help="warm start: the network is the checkpoint's (plus --local-k, --position-bands, "
        "--decoder-layers, --triplane), its weights loaded",
    )  # fmt: skip
    p.add_argument("--resume", action="store_true", help="continue from OUT/last")
    p.add_argument("-v", "--verbose", action="store_true")
    return p


def _stages(args: argparse.Namespace):
    try:
        steps = [int(x) for x in args.steps.split(",")]
    except ValueError:
        steps = []
    if len(steps) != 4:
        raise ValueError(f"--steps: expected four comma-separated integers, got {args.steps!r}")
    stages = []
    for stage, n in zip(default_stages(lr=args.lr), steps, strict=True):
        ratio = n / max(stage.steps, 1)
        stages.append(
            replace(
                stage, steps=n, warmup=min(stage.warmup, n // 5),
                # a warm start has learnt motion already: no ramp
                motion_ramp=0 if args.init else round(stage.motion_ramp * ratio),
            )
        )  # fmt: skip
    return tuple(stages)


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    logging.basicConfig(
        level=logging.INFO if args.verbose else logging.WARNING, format="%(message)s"
    )
    from objectrec.model.checkpoint import CheckpointError, read_config

    try:
        cfg = TrainConfig(
            data=tuple(args.data), out=args.out, stages=_stages(args), batch_size=args.batch_size,
            points=args.points, checkpoint_every=args.checkpoint_every, device=args.device,
            amp=args.amp, threads=args.threads, seed=args.seed, match_score=args.match_score,
        )  # fmt: skip
        if args.init:
            model_cfg = ModelConfig.from_dict(read_config(args.init)["model"])
            if args.decoder_layers is not None and args.decoder_layers < model_cfg.decoder_layers:
                raise ValueError(
                    f"--decoder-layers {args.decoder_layers}: fewer than the "
                    f"{model_cfg.decoder_layers} of --init {args.init} (a decoder only deepens)"
                )
        else:
            model_cfg = ModelConfig(queries=args.queries, d2=args.d2)
        if args.triplane is not None:
            model_cfg = replace(model_cfg, triplane=args.triplane)
        if args.decoder_layers is not None:
            model_cfg = replace(model_cfg, decoder_layers=args.decoder_layers)
        if args.local_k is not None:
            model_cfg = replace(model_cfg, local_k=args.local_k)
        if args.position_bands is not None:
            model_cfg = replace(model_cfg, position_bands=args.position_bands)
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
