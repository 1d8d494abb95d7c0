"""The worker pool stops at once after an error or Ctrl-C (pushrecovery.sim.pool)."""

from __future__ import annotations

import time

import pytest

from pushrecovery.sim.pool import open_pool, process_pool, stop_pool


def _sleep(s: float) -> float:
    time.sleep(s)
    return s


def _all_ended(procs, within: float = 10.0) -> bool:
    """True once every process has ended (its pid is gone, or it has an exit code),
    within ``within`` seconds: far sooner than the 60 s tasks they were given. (The pool's
    own thread may reap a worker first, so ``is_alive`` can briefly answer wrongly.)"""
    import os

    def ended(p) -> bool:
        try:
            os.kill(p.pid, 0)
        except ProcessLookupError:
            return True
        return p.exitcode is not None

    deadline = time.monotonic() + within
    while time.monotonic() < deadline:
        if all(ended(p) for p in procs):
            return True
        time.sleep(0.05)
    return False


def test_stop_pool_cancels_the_queue_and_ends_the_running_tasks():
    pool = open_pool(2)
    futs = [pool.submit(_sleep, 60.0) for _ in range(8)]
    time.sleep(0.5)  # the first two are running
    procs = list(pool._processes.values())
    assert len(procs) == 2 and all(p.is_alive() for p in procs)
    stop_pool(pool)
    assert _all_ended(procs)
    # every task is cancelled, or (handed to a worker already) ends with the broken pool's
    # error: none of them runs to its end
    for f in futs:
        f.cancelled() or f.exception(timeout=10)
    assert not any(f.done() and not f.cancelled() and f.exception() is None for f in futs)
    assert any(f.cancelled() for f in futs)


def test_process_pool_stops_on_an_exception_and_waits_otherwise():
    with process_pool(2) as pool:
        assert pool.submit(_sleep, 0.01).result() == 0.01
    with pytest.raises(KeyboardInterrupt):
        with process_pool(2) as pool:
            futs = [pool.submit(_sleep, 60.0) for _ in range(8)]
            time.sleep(0.3)
            procs = list(pool._processes.values())
            raise KeyboardInterrupt
    assert _all_ended(procs) and futs[-1].cancelled()
