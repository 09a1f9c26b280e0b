"""The objects of one scene on every core: threads of this process, the caller's one of them.

:func:`run_all` is ``[fn(item) for item in items]`` spread over the calling
thread and ``threads - 1`` more, all taking items from one queue. Threads,
not processes: the heavy steps of a build (torch's layers, the k-d trees,
open3d's ray casting, numpy) release the GIL, and the collision library
already runs in child processes (:func:`assetio.collision.with_collision`),
so a thread gains nearly what a process would, without a process's start-up
(Python, torch and the network again: about 3 s of CPU on two cores, more
than a kitchen's objects take) and with the one reconstructor, loaded once,
shared. A reconstructor given to a parallel build must therefore be safe to
call from several threads at once, as one that keeps no state per call is.

Results come back in the order of ``items``; ``done(k, result)`` is called in
the calling thread as each finishes. An error raised by an item is raised
here once every started item has finished, and nothing new starts after it;
an interrupt (a signal, Ctrl-C) is raised at once: the other threads are
daemons, so they do not hold the process open once it leaves.
"""

from __future__ import annotations

import queue
import threading
from collections import deque
from collections.abc import Callable, Sequence
from typing import Any, TypeVar

__all__ = ["run_all"]

T = TypeVar("T")
R = TypeVar("R")


def run_all(
    items: Sequence[T],
    fn: Callable[[T], R],
    threads: int = 1,
    done: Callable[[int, R], None] = lambda _k, _r: None,
) -> list[R]:
    """``[fn(x) for x in items]`` on ``threads`` threads, this one among them."""
    results: list[Any] = [None] * len(items)
    todo = deque(range(len(items)))
    lock = threading.Lock()
    finished: queue.Queue[tuple[int, BaseException | None]] = queue.Queue()
    errors: list[BaseException] = []

    def take() -> int | None:
        with lock:
            return todo.popleft() if todo and not errors else None

    def one(k: int) -> BaseException | None:
        try:
            results[k] = fn(items[k])
        except Exception as e:  # raised by run_all, once the started items are in
            with lock:
                errors.append(e)
            return e
        return None

    def work() -> None:
        while (k := take()) is not None:
            finished.put((k, one(k)))

    helpers = [
        threading.Thread(target=work, name=f"build-{n}", daemon=True)
        for n in range(1, min(threads, len(items)))
    ]
    for helper in helpers:
        helper.start()

    def drain(block: bool) -> None:
        while True:
            try:
                k, error = finished.get(block=block, timeout=0.05)
            except queue.Empty:
                return
            if error is None:
                done(k, results[k])

    while (k := take()) is not None:
        if one(k) is None:
            done(k, results[k])
        drain(block=False)
    while any(helper.is_alive() for helper in helpers):
        drain(block=True)
    drain(block=False)
    if errors:
        raise errors[0]
    return results
