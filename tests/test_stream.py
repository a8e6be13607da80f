"""The counter-based random stream: splitmix64 by hand, the ziggurat's geometry, the normals' and counts' laws."""

from __future__ import annotations

import math

import numpy as np
import pytest
from numba import njit

from plumetrace.world import _stream

MASK = 2**64 - 1


def splitmix64(seed: int, count: int) -> list[int]:
    """splitmix64 written out with Python integers: state += golden, then the finaliser."""
    out, state = [], seed
    for _ in range(count):
        state = (state + 0x9E3779B97F4A7C15) & MASK
        x = state
        x = ((x ^ (x >> 30)) * 0xBF58476D1CE4E5B9) & MASK
        x = ((x ^ (x >> 27)) * 0x94D049BB133111EB) & MASK
        out.append(x ^ (x >> 31))
    return out


@njit(cache=True)
def _normals(key: int, n: int, j: int, stride: int) -> np.ndarray:
    out = np.empty(n)
    for k in range(n):
        out[k] = _stream.normal(_stream.mix(key, np.uint64(k)), j, stride)
    return out


def test_mix_is_splitmix64() -> None:
    # splitmix64 seeded with 0 begins 0xe220a8397b1dcdaf, 0x6e789e6aa1b965f4 (the published reference output)
    assert _stream.mix(0, 0) == 0xE220A8397B1DCDAF and _stream.mix(0, 1) == 0x6E789E6AA1B965F4
    for seed in (1, 0x0123456789ABCDEF, MASK):
        assert [_stream.mix(seed, i) for i in range(5)] == splitmix64(seed, 5)
    assert _stream.mix(7, 2**64 - 2) == splitmix64((7 - 2 * 0x9E3779B97F4A7C15) & MASK, 1)[0]  # wraps mod 2^64


def test_uniform_takes_the_top_53_bits() -> None:
    def uniform(bits: int) -> float:
        return float(_stream.uniform(np.uint64(bits)))

    assert uniform(0) == 0.0
    assert uniform(MASK) == 1.0 - 2.0**-53
    assert uniform(1 << 63) == 0.5
    assert uniform((1 << 11) - 1) == 0.0  # the low 11 bits are not used


def test_ziggurat_layers_have_equal_area() -> None:
    x, f, v = _stream.ZIG_X, _stream.ZIG_F, _stream.ZIG_V
    tail = math.sqrt(math.pi / 2.0) * math.erfc(_stream.ZIG_R / math.sqrt(2.0))  # integral of f beyond R
    assert x[0] * f[1] == pytest.approx(v, rel=1e-12)  # base: the rectangle under f(R) plus the tail
    assert _stream.ZIG_R * f[1] + tail == pytest.approx(v, rel=1e-9)
    areas = x[1:256] * (f[2:257] - f[1:256])
    np.testing.assert_allclose(areas, v, rtol=1e-9)
    assert x[256] == 0.0 and np.all(np.diff(x[1:]) < 0.0)


def test_normals_have_the_standard_normal_law() -> None:
    z = _normals(np.uint64(12345), 2_000_000, 0, 3)
    n = z.size
    assert abs(z.mean()) < 4.0 / math.sqrt(n)
    assert abs(z.var() - 1.0) < 4.0 * math.sqrt(2.0 / n)
    assert abs(np.mean(z**3)) < 4.0 * math.sqrt(15.0 / n)
    assert abs(np.mean(z**4) - 3.0) < 4.0 * math.sqrt(96.0 / n)
    # the tail beyond R comes from its own branch: its share is the normal's, 2.6e-4
    p = math.erfc(_stream.ZIG_R / math.sqrt(2.0))
    assert abs(np.mean(np.abs(z) > _stream.ZIG_R) - p) < 4.0 * math.sqrt(p / n)
    # chi-square over 60 equiprobable-ish bins in [-4, 4] and the two outer bins
    edges = np.concatenate([[-np.inf], np.linspace(-4.0, 4.0, 61), [np.inf]])
    counts = np.histogram(z, edges)[0]
    cdf = np.array([0.5 * math.erfc(-e / math.sqrt(2.0)) for e in edges])
    expected = np.diff(cdf) * n
    chi2 = ((counts - expected) ** 2 / expected).sum()
    assert chi2 < 61 + 5.0 * math.sqrt(2 * 61)  # 61 degrees of freedom: mean 61, sd 11


def test_normals_of_different_keys_and_draws_are_independent() -> None:
    n = 500_000
    streams = [_normals(np.uint64(1), n, 0, 3), _normals(np.uint64(1), n, 1, 3), _normals(np.uint64(2), n, 0, 3)]
    streams.append(np.roll(streams[0], 1))  # neighbouring counters of one key
    for a in range(len(streams)):
        for b in range(a + 1, len(streams)):
            assert abs(np.corrcoef(streams[a], streams[b])[0, 1]) < 4.0 / math.sqrt(n)
            assert abs(np.corrcoef(streams[a] ** 2, streams[b] ** 2)[0, 1]) < 4.0 / math.sqrt(n)
    assert not np.array_equal(streams[0], streams[2])


@pytest.mark.parametrize("lam", [0.0, 0.4, 6.0, 300.0])
def test_poisson_counts_have_mean_and_variance_lam(lam: float) -> None:
    counts = np.array([_stream.poisson(_stream.mix(99, k), lam) for k in range(20_000)])
    if lam == 0.0:
        assert not counts.any()
        return
    se = math.sqrt(lam / counts.size)
    assert abs(counts.mean() - lam) < 4.0 * se
    assert counts.var(ddof=1) == pytest.approx(lam, rel=4.0 * math.sqrt((2.0 + 1.0 / lam) / counts.size))
    if lam < 1.0:  # small means: the law itself, P(0) = exp(-lam), P(1) = lam exp(-lam)
        assert np.mean(counts == 0) == pytest.approx(math.exp(-lam), abs=0.015)
        assert np.mean(counts == 1) == pytest.approx(lam * math.exp(-lam), abs=0.015)
