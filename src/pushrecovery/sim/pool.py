"""Worker processes for many simulations: a pool of forked processes that stops at once.

Simulations are CPU-bound Python, so parallel runs go to processes. They are forked
(on POSIX): a worker starts from the parent's imported modules and costs no start-up;
each compiles a body's model on its first task. :func:`open_pool` returns a
``ProcessPoolExecutor``; :func:`stop_pool` ends one after an error or Ctrl-C without
waiting for the tasks still queued (a ``with`` block of the executor waits for all of
them: an interrupted ``validate`` went on for 80 s) and terminates the workers' running
tasks, whose results nobody will read.
"""

from __future__ import annotations

import contextlib
import multiprocessing as mp
import os
from collections.abc import Iterator
from concurrent.futures import ProcessPoolExecutor


def open_pool(workers: int) -> ProcessPoolExecutor:
    """A pool of ``workers`` forked processes (the platform's default start elsewhere)."""
    ctx = mp.get_context("fork") if os.name == "posix" else mp.get_context()
    return ProcessPoolExecutor(max_workers=workers, mp_context=ctx)


def stop_pool(pool: ProcessPoolExecutor) -> None:
    """End ``pool`` now: cancel its queued tasks and terminate its workers."""
    procs = list((getattr(pool, "_processes", None) or {}).values())  # shutdown forgets them
    pool.shutdown(wait=False, cancel_futures=True)
    for proc in procs:
        with contextlib.suppress(Exception):
            proc.terminate()


@contextlib.contextmanager
def process_pool(workers: int) -> Iterator[ProcessPoolExecutor]:
    """``open_pool`` in a ``with`` block: on a normal exit it waits for the pool's tasks,
    on an exception (``KeyboardInterrupt`` included, or a generator closed early) it
    stops the pool with :func:`stop_pool` and re-raises."""
    pool = open_pool(workers)
    try:
        yield pool
    except BaseException:
        stop_pool(pool)
        raise
    pool.shutdown(wait=True)
