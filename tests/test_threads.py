"""The thread limit of the world's kernels: nested limits take the smallest, per calling thread."""

from __future__ import annotations

import threading

import numba
import pytest

from plumetrace.world.threads import limit_threads, thread_limit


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
