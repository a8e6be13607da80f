"""Counter-based random numbers for the plume (numba): a draw depends on a key and counters, not on a state.

The plume's randomness is a function of (key, step, filament, draw), so compiled loops over filaments give the
same numbers in any order and on any number of threads. The key is drawn once from the scenario's seeded
``numpy.random.Generator``; everything after is arithmetic.

- :func:`mix`: output ``i`` of splitmix64 seeded with ``key`` (Steele, Lea and Flood 2014): the Weyl sequence
  ``key + (i + 1) * golden`` put through a 64-bit finaliser. Keys nest: ``mix(mix(mix(key, step), filament),
  draw)``.
- :func:`uniform`: the top 53 bits of a draw as a uniform in [0, 1).
- :func:`normal`: a standard normal by the ziggurat (Marsaglia and Tsang 2000, 256 layers); one draw 99 % of
  the time, further draws (counters ``j + stride``, ``j + 2 stride``, ...) when it rejects.
- :func:`poisson`: a Poisson count by inversion of one uniform per part of mean at most 64.
"""

from __future__ import annotations

import math

import numpy as np
from numba import float64, int64, njit, uint64

U64 = int | np.uint64
"""A 64-bit unsigned key or counter: a Python int from Python, numba's uint64 inside compiled code."""

_GOLDEN = np.uint64(0x9E3779B97F4A7C15)
_M1 = np.uint64(0xBF58476D1CE4E5B9)
_M2 = np.uint64(0x94D049BB133111EB)
_S30, _S27, _S31, _S11, _S8 = (np.uint64(s) for s in (30, 27, 31, 11, 8))
_LOW8, _ONE = np.uint64(255), np.uint64(1)
_TWO_M53 = 2.0**-53

# The ziggurat of the half-normal density f(x) = exp(-x^2 / 2): 256 layers of equal area V, the base layer
# holding the tail beyond R (Marsaglia and Tsang's constants for 256 layers). X[0] = V / f(R) is the base
# layer's width, X[1] = R, X[i + 1] = f^-1(V / X[i] + f(X[i])) and X[256] = 0.
ZIG_R = 3.6541528853610088
ZIG_V = 4.92867323399e-3


def _ziggurat() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    x = np.zeros(257)
    x[0] = ZIG_V / math.exp(-0.5 * ZIG_R * ZIG_R)
    x[1] = ZIG_R
    for i in range(1, 255):
        x[i + 1] = math.sqrt(-2.0 * math.log(ZIG_V / x[i] + math.exp(-0.5 * x[i] * x[i])))
    return x, x[1:] / x[:-1], np.exp(-0.5 * x * x)


ZIG_X, ZIG_RATIO, ZIG_F = _ziggurat()
"""Layer widths X (257), the accept-at-once ratios X[i + 1] / X[i] (256) and f(X) (257)."""


@njit(uint64(uint64, uint64), cache=True, inline="always")
def mix(key: U64, i: U64) -> U64:
    """Output ``i`` (counting from 0) of splitmix64 seeded with ``key``: 64 well-mixed bits."""
    x = key + (i + _ONE) * _GOLDEN
    x = (x ^ (x >> _S30)) * _M1
    x = (x ^ (x >> _S27)) * _M2
    return x ^ (x >> _S31)


@njit(cache=True, inline="always")
def uniform(bits: U64) -> float:
    """The top 53 of 64 random bits as a uniform in [0, 1)."""
    return np.int64(bits >> _S11) * _TWO_M53


@njit(cache=True, inline="always")
def normal(key: U64, j: int, stride: int) -> float:
    """A standard normal from the draws ``mix(key, j)``, ``mix(key, j + stride)``, ... (ziggurat).

    The first draw gives the layer (its low 8 bits), the sign (bit 8) and the abscissa (its top 53 bits); it
    is accepted at once unless it falls in the layer's wedge or in the tail. Normals that use disjoint counter
    sequences (e.g. j = 0, 1, 2 with stride 3) are independent.
    """
    c = j
    while True:
        bits = mix(key, np.uint64(c))
        c += stride
        i = np.int64(bits & _LOW8)
        u = uniform(bits)
        x = u * ZIG_X[i]
        negative = ((bits >> _S8) & _ONE) == _ONE
        if u < ZIG_RATIO[i]:
            return -x if negative else x
        if i == 0:  # the tail beyond R, by Marsaglia's exponential method
            while True:
                a = -math.log(1.0 - uniform(mix(key, np.uint64(c)))) / ZIG_R
                b = -math.log(1.0 - uniform(mix(key, np.uint64(c + stride))))
                c += 2 * stride
                if 2.0 * b > a * a:
                    return -(ZIG_R + a) if negative else ZIG_R + a
        y = ZIG_F[i + 1] + uniform(mix(key, np.uint64(c))) * (ZIG_F[i] - ZIG_F[i + 1])
        c += stride
        if y < math.exp(-0.5 * x * x):
            return -x if negative else x


@njit(int64(uint64, float64), cache=True)
def poisson(key: U64, lam: float) -> int:
    """A Poisson count of mean ``lam`` (>= 0): the sum of ceil(lam / 64) parts, part c inverting ``mix(key, c)``."""
    parts = max(1, math.ceil(lam / 64.0))
    mu = lam / parts
    p0 = math.exp(-mu)
    total = 0
    for c in range(parts):
        u = uniform(mix(key, np.uint64(c)))
        k, p, cdf = 0, p0, p0
        while u >= cdf and p > 0.0:  # p underflows only if rounding keeps cdf below u: stop there
            k += 1
            p *= mu / k
            cdf += p
        total += k
    return total
