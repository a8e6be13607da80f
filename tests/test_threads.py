"""The thread limit of the world's kernels: nested limits take the smallest, per calling thread."""

from __future__ import annotations

import threading

import numba
import pytest

from plumetrace.world.threads import limit_threads, thread_limit, twin


def test_limits_nest_restore_and_belong_to_the_calling_thread() -> None:
    pool = numba.config.NUMBA_NUM_THREADS
    assert thread_limit() == pool
    other: list[int] = []
    with limit_threads(1):
        assert thread_limit() == 1
        with limit_threads(3):
            assert thread_limit() == 1  # a looser limit inside does not widen it
        t = threading.Thread(target=lambda: other.append(thread_limit()))
        t.start()
        t.join()
        assert thread_limit() == 1
    assert other == [pool] and thread_limit() == pool
    with limit_threads(10**6):
        assert thread_limit() == pool  # never more than numba's pool
    with pytest.raises(ValueError, match="n >= 1"), limit_threads(0):
        pass


def test_twin_runs_the_serial_kernel_on_one_thread_and_sets_the_pool_for_the_parallel_one() -> None:
    def serial() -> str:
        return "serial"

    def parallel() -> str:
        return "parallel"

    assert twin(serial, parallel, 1) is serial
    assert twin(serial, parallel, 0) is serial
    if numba.config.NUMBA_NUM_THREADS >= 2:
        before = numba.get_num_threads()
        try:
            assert twin(serial, parallel, 2) is parallel
            assert numba.get_num_threads() == 2
        finally:
            numba.set_num_threads(before)
