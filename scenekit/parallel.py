"""The objects of one scene on every core: a spawned pool, the build's own process one of them.

:func:`run_all` is ``[local(item) for item in items]`` spread over this
process and a pool of spawned ones (:func:`objectrec.workers.process_pool`,
started by the caller, so that its workers start up while this process gets
ready): this process takes items from the same queue as the workers, so its
own reconstructor is not idle. A worker runs ``remote(item)`` per item.
Results come back in the order of ``items``; ``done(k, result)`` is called in
the calling thread as each finishes.

A worker that dies (its pool broken) hands its items back to the calling
process, with a warning; any other error raised by an item is raised here
once every started item has finished; an interrupt (a signal, Ctrl-C) at once.
"""

from __future__ import annotations

import logging
import queue
import threading
from collections import deque
from collections.abc import Callable, Sequence
from concurrent.futures import FIRST_COMPLETED, Executor, wait
from concurrent.futures.process import BrokenProcessPool
from typing import Any, TypeVar

__all__ = ["run_all"]

log = logging.getLogger(__name__)

T = TypeVar("T")
R = TypeVar("R")


def run_all(
    items: Sequence[T],
    local: Callable[[T], R],
    remote: Callable[[T], R],
    pool: tuple[Executor, int] | None,
    done: Callable[[int, R], None] = lambda _k, _r: None,
) -> list[R]:
    """``[local(x) for x in items]``, here and on ``pool`` (an executor and its
    worker count; None: all here). ``remote`` must be a module-level function
    and the items picklable (they are sent to spawned processes). The caller
    starts and shuts down the pool."""
    results: list[Any] = [None] * len(items)
    if pool is None or len(items) < 2:
        for k, item in enumerate(items):
            results[k] = local(item)
            done(k, results[k])
        return results
    executor, size = pool
    todo = deque(range(len(items)))
    lock = threading.Lock()
    finished: queue.Queue[tuple[int, Any, BaseException | None]] = queue.Queue()

    def take() -> int | None:
        with lock:
            return todo.popleft() if todo else None

    def give_back(k: int) -> None:
        with lock:
            todo.appendleft(k)

    feeder = threading.Thread(
        target=_feed, args=(executor, size, items, remote, take, give_back, finished), daemon=True
    )
    feeder.start()
    errors: list[BaseException] = []

    def drain(block: bool) -> None:
        while True:
            try:
                k, result, error = finished.get(block=block, timeout=0.05 if block else None)
            except queue.Empty:
                return
            if error is not None:
                errors.append(error)
                continue
            results[k] = result
            done(k, result)

    interrupted = True  # until the loop ends by itself: then the workers' items are waited for
    try:
        while not errors:
            k = take()
            if k is not None:
                try:
                    results[k] = local(items[k])
                except Exception as e:  # raised below, once the workers' items are in
                    errors.append(e)
                    break
                done(k, results[k])
                drain(block=False)
            elif feeder.is_alive():
                drain(block=True)
            else:
                drain(block=False)
                with lock:
                    if not todo:  # else a broken pool gave items back
                        break
        interrupted = False
    finally:
        with lock:
            todo.clear()  # nothing new is started once an error is raised
        if not interrupted:
            feeder.join()
    drain(block=False)
    if errors:
        raise errors[0]
    return results


def _feed(pool, size, items, remote, take, give_back, finished) -> None:
    """Keep ``size`` items running in ``pool`` until none is left to take."""
    running: dict = {}
    broken = False
    while True:
        while not broken and len(running) < size and (k := take()) is not None:
            try:
                running[pool.submit(remote, items[k])] = k
            except BrokenProcessPool:
                give_back(k)
                broken = True
        if not running:
            return
        ready, _ = wait(running, return_when=FIRST_COMPLETED)
        for future in ready:
            k = running.pop(future)
            try:
                finished.put((k, future.result(), None))
            except BrokenProcessPool as e:
                if not broken:
                    log.warning("a build worker died (%s): its objects are built here", e)
                broken = True
                give_back(k)
            except BaseException as e:  # the item's own error, raised by run_all
                finished.put((k, None, e))
