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
from collections.abc import Callable, Iterable, Iterator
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


def map_groups(fn: Callable[[list], list], groups: list[list], workers: int) -> Iterable:
    """The items of ``fn(group)`` for every group: in this process where ``workers`` is 1
    or there is one group at most (in order), else in a :func:`process_pool` of
    ``workers``, as the groups finish. ``fn`` must be picklable (a module-level function,
    or a ``functools.partial`` of one); each worker builds its character on its first
    group (sweep cells, batch rows)."""
    if workers == 1 or len(groups) <= 1:
        for g in groups:
            yield from fn(g)
        return
    from concurrent.futures import as_completed

    with process_pool(workers) as ex:
        futs = [ex.submit(fn, g) for g in groups]
        for fut in as_completed(futs):
            yield from fut.result()
