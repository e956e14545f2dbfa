"""Keep the process's CPU scheduling as it was around code that opens an AV1 encoder.

SVT-AV1, the AV1 encoder that LeRobot's video writer reaches through PyAV, switches the thread that opens an
encoder to the real-time policy ``SCHED_FIFO`` at priority 99 whenever it runs as root (the library's
``switch_to_real_time``; measured here: ``os.sched_getscheduler(0)`` is 0 before an encode and 1 after).
Every thread and process that thread starts afterwards inherits the policy: a Mesa llvmpipe render thread,
a Snakemake job's child, a test's headless browser. Two busy threads at FIFO 99 own a 2-core machine outright,
so nothing else (not even a timeout) runs again until they stop: in CI, a headless Chromium started after
the LeRobot tests spun for over an hour and the run hit its time limit.

:func:`keep_scheduling` wraps every place that writes a LeRobot video (the recorder, the MetaWorld export,
the tests' tiny dataset) and puts each thread of the process back on the policy it had on entry; a thread
started inside the block that is left real-time goes back to ``SCHED_OTHER``. :func:`realtime_threads` lists
what would be left behind (the test suite checks it after every test). Scheduling changes no result.
"""

from __future__ import annotations

import os
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

__all__ = ["keep_scheduling", "realtime_threads", "reset_realtime_threads"]

_REALTIME = {getattr(os, "SCHED_FIFO", 1), getattr(os, "SCHED_RR", 2)}


def _threads() -> list[int]:
    """The thread ids of this process (Linux: /proc/self/task); only the calling thread elsewhere."""
    try:
        return sorted(int(t.name) for t in Path("/proc/self/task").iterdir())
    except OSError:
        return [0]


def _policy(tid: int) -> tuple[int, int] | None:
    """(policy, priority) of one thread, or None once it has ended."""
    try:
        return os.sched_getscheduler(tid), os.sched_getparam(tid).sched_priority
    except OSError:  # ProcessLookupError (ended), PermissionError
        return None


def _policies() -> dict[int, tuple[int, int]]:
    """Every thread's (policy, priority); empty where the OS has no scheduling calls (not Linux, where
    SVT-AV1's switch does not happen either)."""
    if not hasattr(os, "sched_getscheduler"):
        return {}
    found = {tid: _policy(tid) for tid in _threads()}
    return {tid: p for tid, p in found.items() if p is not None}


def realtime_threads() -> list[int]:
    """Threads of this process on a real-time policy (SCHED_FIFO or SCHED_RR)."""
    return [tid for tid, (policy, _) in _policies().items() if policy in _REALTIME]


def _set(tid: int, policy: int, priority: int) -> None:
    try:
        os.sched_setscheduler(tid, policy, os.sched_param(priority))
    except OSError:
        pass  # the thread ended, or this process may not change it: nothing left to restore


def reset_realtime_threads() -> list[int]:
    """Put every real-time thread of this process on SCHED_OTHER; returns the threads it changed."""
    changed = realtime_threads()
    for tid in changed:
        _set(tid, os.SCHED_OTHER, 0)
    return changed


@contextmanager
def keep_scheduling() -> Iterator[None]:
    """Each thread's scheduling policy on exit is the one it had on entry (new real-time threads: SCHED_OTHER)."""
    before = _policies()
    try:
        yield
    finally:
        for tid, now in _policies().items():
            want = before.get(tid)
            if want is None:
                if now[0] in _REALTIME:
                    _set(tid, os.SCHED_OTHER, 0)
            elif now != want:
                _set(tid, *want)
