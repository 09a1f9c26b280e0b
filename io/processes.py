"""Child processes that do not outlive their parent.

A parent killed by a signal runs no clean-up, so a child it started (a CoACD
decomposition, a pool worker) would otherwise go on with work no one will
read. :func:`exit_with_parent` ends the calling process within
:data:`PARENT_POLL_S` of its parent's death.
"""

from __future__ import annotations

import os
import threading
import time

__all__ = ["PARENT_POLL_S", "exit_with_parent"]

PARENT_POLL_S = 0.5
"""How often a child checks that the process that started it is still alive."""


def _watch(parent: int) -> None:
    while os.getppid() == parent:
        time.sleep(PARENT_POLL_S)
    os._exit(1)  # orphaned: whatever it was doing has no one to return to


def exit_with_parent(parent: int) -> None:
    """End this process when ``parent`` is gone (at once, if it already is).

    ``parent`` comes from the parent (its ``os.getpid()``): one killed while
    this child was still starting has already left it to another process.
    """
    if os.getppid() != parent:
        os._exit(1)
    threading.Thread(target=_watch, args=(parent,), daemon=True, name="exit-with-parent").start()
