"""afa.core.sched: the scheduling policy of every thread is the same after keep_scheduling() as before,
whatever the block did to it; checked with real policy changes (root or CAP_SYS_NICE) and with the real
SVT-AV1 encoder that LeRobot's video writer uses."""

from __future__ import annotations

import os
import threading

import numpy as np
import pytest

from afa.core.sched import keep_scheduling, realtime_threads, reset_realtime_threads


def _can_go_realtime() -> bool:
    try:
        before = os.sched_getscheduler(0), os.sched_getparam(0)
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(1))
        os.sched_setscheduler(0, before[0], before[1])
        return True
    except PermissionError:
        return False


needs_rt = pytest.mark.skipif(not _can_go_realtime(), reason="needs root or CAP_SYS_NICE to set SCHED_FIFO")


@needs_rt
def test_the_calling_thread_gets_its_policy_back():
    assert os.sched_getscheduler(0) == os.SCHED_OTHER
    with keep_scheduling():
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(7))
        assert realtime_threads() == [threading.get_native_id()]
    assert os.sched_getscheduler(0) == os.SCHED_OTHER and os.sched_getparam(0).sched_priority == 0
    assert realtime_threads() == []


@needs_rt
def test_a_non_default_policy_is_restored_not_reset():
    os.sched_setscheduler(0, os.SCHED_BATCH, os.sched_param(0))
    try:
        with keep_scheduling():
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(50))
        assert os.sched_getscheduler(0) == os.SCHED_BATCH
    finally:
        os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))


@needs_rt
def test_a_thread_started_inside_goes_back_to_sched_other():
    """A thread started while the caller was real-time inherits FIFO; it was not there on entry."""
    stop, started, seen = threading.Event(), threading.Event(), {}

    def worker():
        seen["tid"] = threading.get_native_id()
        seen["inherited"] = os.sched_getscheduler(0)
        started.set()
        stop.wait(30)

    with keep_scheduling():
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(3))
        t = threading.Thread(target=worker)
        t.start()
        assert started.wait(30)  # blocks, never spins: a spinning FIFO thread could starve the worker on one core
    try:
        assert seen["inherited"] == os.SCHED_FIFO
        assert os.sched_getscheduler(seen["tid"]) == os.SCHED_OTHER
        assert realtime_threads() == []
    finally:
        stop.set()
        t.join()


@needs_rt
def test_reset_realtime_threads_names_what_it_changed():
    os.sched_setscheduler(0, os.SCHED_RR, os.sched_param(2))
    assert reset_realtime_threads() == [threading.get_native_id()]
    assert os.sched_getscheduler(0) == os.SCHED_OTHER and reset_realtime_threads() == []


def test_an_svt_av1_encode_leaves_no_realtime_thread():
    """The encoder LeRobot's writer uses (PyAV's libsvtav1), as the recorder opens it: afterwards no thread
    of the process is real-time (as root, SVT-AV1 itself switches the opening thread to SCHED_FIFO 99)."""
    from afa.robots.codec_gap import roundtrip

    frames = np.random.default_rng(0).integers(0, 255, (4, 64, 64, 3), dtype=np.uint8)
    dec = roundtrip(frames, "libsvtav1", "yuv420p", {"crf": "30", "preset": "8"})
    assert dec.shape == frames.shape
    assert realtime_threads() == []
