"""Run a reconstructor over a dataset and score every object.

:func:`evaluate_dataset` is the library entry point: no printing, no progress
bar; it calls ``progress(done, total, result)`` after each object. With
``workers > 1`` objects are spread over a :func:`objectrec.workers.process_pool`
(spawned, each worker with its share of the cores; the dataset and the
reconstructor are pickled once to each; each worker builds its own samples).
Results come back in dataset order whatever the number of workers, and are
the same for any number of workers (every sampling is seeded).

With ``keep_worst=N`` the results of the N worst-scored objects (the order of
:func:`.worst.worst_order`) also carry the prediction and the truth, in the
frame the metrics used, for :func:`.worst.write_worst_cases`. Only those N are
held: a result that drops out of the N worst loses its objects as soon as a
worse one arrives. With ``atlas=True`` every scored result carries its
:class:`.atlas.ObjectAtlas` and keeps its prediction and truth (for the
atlas's contact sheets).
"""

from __future__ import annotations

import functools
import logging
import math
import time
from collections.abc import Callable
from concurrent.futures import as_completed
from dataclasses import dataclass, field, replace

from assetio import ArticulatedObject, AssetError
from objectrec.protocol import ReconstructionError, Reconstructor
from objectrec.workers import process_pool

from .atlas import ObjectAtlas, atlas_object
from .datasets import Dataset
from .matching import LabelError
from .metrics import EvalConfig, ObjectMetrics, evaluate_object
from .samples import EvalSample
from .worst import worst_order

__all__ = ["ObjectResult", "evaluate_dataset", "evaluate_sample", "reconstruct_sample"]

log = logging.getLogger(__name__)

Progress = Callable[[int, int, "ObjectResult"], None]


@dataclass(frozen=True)
class ObjectResult:
    """The outcome for one object.

    Attributes:
        name, category: the sample's.
        seconds: wall time of ``reconstruct`` alone (the paper's s/object).
        eval_seconds: wall time of scoring it.
        metrics: the scores, or None when it failed.
        error: why it failed (the reconstructor or the scoring raised), or None.
        prediction, truth: the predicted and true objects in the observation's
            frame, kept only when asked (``keep=True``, ``keep_worst``), else None.
        variant: the true object's structural variant (its ``metadata``), None
            when it has none (PartNet-Mobility, examples) or did not load.
        atlas: its parts classified (:mod:`.atlas`), only when asked, else None.
    """

    name: str
    category: str | None
    seconds: float
    eval_seconds: float
    metrics: ObjectMetrics | None
    error: str | None = None
    prediction: ArticulatedObject | None = field(default=None, repr=False, compare=False)
    truth: ArticulatedObject | None = field(default=None, repr=False, compare=False)
    variant: str | None = None
    atlas: ObjectAtlas | None = field(default=None, repr=False)

    @property
    def ok(self) -> bool:
        return self.metrics is not None


def reconstruct_sample(reconstructor: Reconstructor, sample: EvalSample) -> ArticulatedObject:
    """``reconstructor`` on the sample's mesh; the truth goes along only if it asks for it."""
    if getattr(reconstructor, "needs_ground_truth", False):
        return reconstructor.reconstruct(
            sample.mesh.copy(), category=sample.category, ground_truth=sample
        )
    return reconstructor.reconstruct(sample.mesh.copy(), category=sample.category)


def evaluate_sample(
    reconstructor: Reconstructor,
    sample: EvalSample,
    config: EvalConfig | None = None,
    *,
    keep: bool = False,
    atlas: bool = False,
) -> ObjectResult:
    """Reconstruct and score one sample; failures are recorded, not raised.

    ``keep``: a scored result also carries the prediction and the truth;
    ``atlas``: and its :class:`.atlas.ObjectAtlas`.
    """
    config = config or EvalConfig()
    variant = sample.gt.metadata.get("variant")
    result = functools.partial(
        ObjectResult,
        sample.name,
        sample.category,
        variant=str(variant) if variant is not None else None,
    )
    t0 = time.perf_counter()
    try:
        pred = reconstruct_sample(reconstructor, sample)
    except (ReconstructionError, AssetError) as e:
        log.warning("%s: %s failed: %s", sample.name, reconstructor.name, e)
        return result(time.perf_counter() - t0, 0.0, None, str(e))
    seconds = time.perf_counter() - t0
    t1 = time.perf_counter()
    kept: dict = {}
    try:
        metrics = evaluate_object(pred, sample.gt, sample.points, sample.labels, config)
        if atlas:
            points, labels = sample.points, sample.labels
            kept["atlas"] = atlas_object(pred, sample.gt, points, labels, metrics, config)
    except (LabelError, AssetError) as e:
        log.warning("%s: cannot score the prediction: %s", sample.name, e)
        return result(seconds, time.perf_counter() - t1, None, str(e))
    if keep:
        kept.update(prediction=pred, truth=sample.gt)
    return result(seconds, time.perf_counter() - t1, metrics, **kept)


def _run_one(
    reconstructor: Reconstructor,
    dataset: Dataset,
    i: int,
    config: EvalConfig,
    keep: bool,
    atlas: bool = False,
) -> ObjectResult:
    try:
        sample = dataset.load(i)
    except Exception as e:  # a broken dataset item must not end a long run
        name, category = dataset.keys[i][:2]
        log.warning("%s: cannot load: %s", name, e)
        return ObjectResult(name, category, math.nan, 0.0, None, f"load: {e}")
    return evaluate_sample(reconstructor, sample, config, keep=keep, atlas=atlas)


_WORKER: dict[str, object] = {}
"""A pool worker's reconstructor and dataset, set once by :func:`_init_worker`."""


def _init_worker(reconstructor: Reconstructor, dataset: Dataset) -> None:
    _WORKER.update(reconstructor=reconstructor, dataset=dataset)


def _run_in_worker(i: int, config: EvalConfig, keep: bool, atlas: bool) -> ObjectResult:
    return _run_one(_WORKER["reconstructor"], _WORKER["dataset"], i, config, keep, atlas)


def evaluate_dataset(
    reconstructor: Reconstructor,
    dataset: Dataset,
    *,
    config: EvalConfig | None = None,
    workers: int = 1,
    progress: Progress | None = None,
    keep_worst: int = 0,
    atlas: bool = False,
) -> list[ObjectResult]:
    """Every object of ``dataset`` reconstructed and scored, in dataset order.

    ``keep_worst``: the N worst results keep their prediction and truth (module doc);
    ``atlas``: every result carries its atlas, and every one its prediction and truth.
    """
    config = config or EvalConfig()
    total = len(dataset)
    keep = keep_worst > 0 or atlas
    results: list[ObjectResult | None] = [None] * total
    kept: dict[int, tuple] = {}  # index -> worst_order key, at most keep_worst of them

    def collect(i: int, result: ObjectResult) -> None:
        if result.prediction is not None and not atlas:
            kept[i] = worst_order(result.metrics, i)
            if len(kept) > keep_worst:  # drop the least bad of them
                least = max(kept, key=kept.__getitem__)
                del kept[least]
                if least != i:
                    results[least] = replace(results[least], prediction=None, truth=None)
                else:
                    result = replace(result, prediction=None, truth=None)
        results[i] = result

    if workers <= 1 or total <= 1:
        for i in range(total):
            collect(i, _run_one(reconstructor, dataset, i, config, keep, atlas))
            if progress is not None:
                progress(i + 1, total, results[i])
        return results  # type: ignore[return-value]
    with process_pool(workers, _init_worker, (reconstructor, dataset)) as pool:
        futures = {pool.submit(_run_in_worker, i, config, keep, atlas): i for i in range(total)}
        for done, future in enumerate(as_completed(futures), start=1):
            i = futures[future]
            collect(i, future.result())
            if progress is not None:
                progress(done, total, results[i])
    return results  # type: ignore[return-value]
