"""Many scenes at once: a local process pool, or any ``concurrent.futures.Executor``.

    results = build_scenes(["a/scene.json", "b/scene.json"], out_dir="out/")
    with Client("tcp://scheduler:8786") as client:          # a Dask cluster
        results = build_scenes(paths, out_dir="out/", executor=client.get_executor())

Each scene is one task: it is built into ``out_dir/<scene file's folder name>``
(or the paths in ``outs``). Each worker process loads the reconstructor once
(:func:`scenekit.reconstructors.get_reconstructor` caches it) and reuses it
for every scene it gets. One scene failing never stops the others: its
:class:`SceneResult` carries the error.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from concurrent.futures import Executor, as_completed
from dataclasses import dataclass, replace
from pathlib import Path

from objectrec.workers import process_pool

from .pipeline import BuildOptions, BuildReport, build_scene

__all__ = ["SceneResult", "build_scenes"]


@dataclass
class SceneResult:
    """One scene of a batch: its report, or why it could not be built."""

    scene: str
    out: str
    report: BuildReport | None = None
    error: str | None = None

    @property
    def ok(self) -> bool:
        return self.report is not None and self.report.ok


def _build_one(scene: str, out: str, options: BuildOptions, force: bool) -> SceneResult:
    try:
        report = build_scene(scene, out, options=options, force=force)
        return SceneResult(scene, out, report=report)
    except Exception as e:  # reported per scene; the batch goes on
        return SceneResult(scene, out, error=f"{type(e).__name__}: {e}")


def _outs(scenes: Sequence[str], out_dir: str | os.PathLike | None, outs) -> list[str]:
    if outs is not None:
        if len(outs) != len(scenes):
            raise ValueError(f"outs: {len(outs)} paths for {len(scenes)} scenes")
        return [str(o) for o in outs]
    if out_dir is None:
        raise ValueError("give out_dir or outs")
    names = [Path(s).resolve().parent.name or Path(s).stem for s in scenes]
    if len(set(names)) != len(names):  # scenes in one folder: name them by file
        names = [f"{Path(s).resolve().parent.name}_{Path(s).stem}" for s in scenes]
    if len(set(names)) != len(names):
        raise ValueError("two scenes would be written to the same folder: pass outs=")
    return [str(Path(out_dir) / n) for n in names]


def build_scenes(
    scenes: Sequence[str | os.PathLike],
    out_dir: str | os.PathLike | None = None,
    *,
    outs: Sequence[str | os.PathLike] | None = None,
    executor: Executor | None = None,
    workers: int | None = None,
    options: BuildOptions | None = None,
    on_done: Callable[[SceneResult], None] | None = None,
    force: bool = False,
) -> list[SceneResult]:
    """Build every scene; results in the order given.

    Each output folder is guarded as :func:`~scenekit.build_scene` guards it
    (``force`` as there): a scene whose folder is refused gets its error.

    Without ``executor``, a pool of ``workers`` local processes (default: the
    CPU count) is started for the call (spawned, so torch's threads are safe),
    each with its share of the cores for torch; each scene's objects are built
    one by one in its worker (``options.workers`` is set to 1).
    ``on_done(result)`` is called as each scene finishes.
    """
    scenes = [str(s) for s in scenes]
    targets = _outs(scenes, out_dir, outs)
    options = replace(options or BuildOptions(), workers=1)  # the scenes are what runs at once
    own = executor is None
    if own:
        workers = max(1, min(workers or os.cpu_count() or 1, len(scenes)))
        executor = process_pool(workers)
    try:
        futures = {
            executor.submit(_build_one, s, o, options, force): k
            for k, (s, o) in enumerate(zip(scenes, targets, strict=True))
        }
        results: list[SceneResult | None] = [None] * len(scenes)
        for future in as_completed(futures):
            k = futures[future]
            try:
                results[k] = future.result()
            except Exception as e:  # the worker itself died or the task was lost
                results[k] = SceneResult(scenes[k], targets[k], error=f"{type(e).__name__}: {e}")
            if on_done is not None:
                on_done(results[k])
        return results  # type: ignore[return-value]
    finally:
        if own:
            executor.shutdown()
