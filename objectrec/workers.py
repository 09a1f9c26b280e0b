"""Process pools for reconstruction work: spawned, each worker with its share of the cores.

Spawned, not forked: a child forked from a parent whose torch/OpenMP thread
pool has run can hang for ever. And torch otherwise starts one thread per
core in every worker; oversubscribed cores make it several times slower.
``objectrec eval --workers`` and ``scenekit.build_scenes`` both use
:func:`process_pool`.

A worker ends itself within a second of its parent's death (a parent killed
by a signal runs no clean-up, and its workers would otherwise go on with the
work already queued to them).
"""

from __future__ import annotations

import multiprocessing
import os
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor

from assetio.processes import exit_with_parent

__all__ = ["blas_threads", "process_pool", "share_cores"]


def blas_threads(count: int = 1):
    """A block in which numpy's BLAS (OpenBLAS) runs on ``count`` threads
    (``with blas_threads(): ...``; threadpoolctl).

    Our matrices are small (32 x 8192 masks, N x 3 points): a second BLAS
    thread gains nothing on them and, on a core another thread or process
    keeps busy, costs a great deal. Measured on this project's 2-core machine
    with one core busy: ``(32, 8192) @ (8192, 32)`` 0.26 s on OpenBLAS's two
    threads, 0.0009 s on one; ``(300000, 3) @ (3, 3)`` 0.08 s against 0.003 s.
    """
    from threadpoolctl import threadpool_limits

    return threadpool_limits(count, user_api="blas")


def share_cores(threads: int) -> None:
    """Limit this process's torch (and OpenMP) to ``threads`` threads, and its
    BLAS to one (:func:`blas_threads`), for good."""
    os.environ["OMP_NUM_THREADS"] = str(threads)
    blas_threads(1)  # a limit not used as a block stays
    try:
        import torch
    except ImportError:
        return
    torch.set_num_threads(threads)


def _start(parent: int, threads: int, initializer: Callable | None, initargs: tuple) -> None:
    # the parent's pid comes from the parent: one killed while this worker was
    # still starting has already left it to another parent
    exit_with_parent(parent)
    share_cores(threads)
    if initializer is not None:
        initializer(*initargs)


def process_pool(
    workers: int, initializer: Callable | None = None, initargs: tuple = ()
) -> ProcessPoolExecutor:
    """A spawned pool of ``workers`` processes, each given ``cpu_count // workers``
    torch threads, then ``initializer(*initargs)``."""
    threads = max(1, (os.cpu_count() or 1) // workers)
    return ProcessPoolExecutor(
        max_workers=workers, mp_context=multiprocessing.get_context("spawn"),
        initializer=_start, initargs=(os.getpid(), threads, initializer, initargs),
    )  # fmt: skip
