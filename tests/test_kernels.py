"""Each compiled kernel against a straightforward NumPy reference on random inputs."""

from __future__ import annotations

import math

import numpy as np
import pytest

from plumetrace.world import _kernels as kernels

CUTOFF_LEVEL = 1e-7  # sensor units


def random_grid(
    rng: np.random.Generator, nn: int = 6, ne: int = 9
) -> tuple[float, float, float, float, np.ndarray, np.ndarray]:
    return -30.0, 12.0, 7.5, 5.0, rng.normal(0.07, 0.03, (nn, ne)), rng.normal(-0.05, 0.03, (nn, ne))


def ref_interp(north: np.ndarray, east: np.ndarray, grid: tuple) -> tuple[np.ndarray, np.ndarray]:
    """Bilinear interpolation, clamped to the grid, written the obvious way."""
    n0, e0, dn, de, u, v = grid
    nn, ne = u.shape
    fi = np.clip((north - n0) / dn, 0, nn - 1)
    fj = np.clip((east - e0) / de, 0, ne - 1)
    i = np.minimum(np.floor(fi).astype(int), nn - 2)
    j = np.minimum(np.floor(fj).astype(int), ne - 2)
    a, b = fi - i, fj - j
    out = []
    for f in (u, v):
        out.append(
            (1 - a) * (1 - b) * f[i, j]
            + (1 - a) * b * f[i, j + 1]
            + a * (1 - b) * f[i + 1, j]
            + a * b * f[i + 1, j + 1]
        )
    return out[0], out[1]


@pytest.mark.parametrize("seed", range(3))
def test_interpolation_matches_reference(seed: int) -> None:
    rng = np.random.default_rng(seed)
    grid = random_grid(rng)
    north = rng.uniform(-60.0, 60.0, 500)  # also outside the grid: clamped
    east = rng.uniform(-20.0, 80.0, 500)
    out_n, out_e = np.empty(500), np.empty(500)
    kernels.interp_points(north, east, *grid, out_n, out_e)
    ref_n, ref_e = ref_interp(north, east, grid)
    np.testing.assert_allclose(out_n, ref_n, rtol=1e-13, atol=1e-16)
    np.testing.assert_allclose(out_e, ref_e, rtol=1e-13, atol=1e-16)


@pytest.mark.parametrize("seed", range(3))
def test_filament_update_matches_reference(seed: int) -> None:
    rng = np.random.default_rng(seed)
    n, cap = 3000, 3500
    grid = random_grid(rng)
    north = np.zeros(cap)
    east = np.zeros(cap)
    z = np.zeros(cap)
    age = np.zeros(cap)
    north[:n] = rng.uniform(-40.0, 40.0, n)
    east[:n] = rng.uniform(5.0, 60.0, n)
    z[:n] = rng.uniform(0.0, 4.0, n)
    age[:n] = rng.uniform(0.0, 3000.0, n)
    xi = rng.standard_normal(3 * n)
    dt, sigma_h, kz, r0_sq, gamma, amp, floor, top = 0.7, 0.3, 0.2, 0.01, 2.5e-3, 0.05, 0.02, 3.0
    box = (-35.0, 35.0, 10.0, 55.0)
    s0 = (north[:n].copy(), east[:n].copy(), z[:n].copy(), age[:n].copy())
    inv, peak, cut2 = np.empty(cap), np.empty(cap), np.empty(cap)
    live = kernels.update_filaments(
        n, north, east, z, age, inv, peak, cut2, xi, dt, sigma_h, kz, r0_sq, gamma, amp, floor, CUTOFF_LEVEL, top,
        *box, *grid,
    )  # fmt: skip

    # reference
    un, ve = ref_interp(s0[0], s0[1], grid)
    rn = s0[0] + un * dt + sigma_h * math.sqrt(dt) * xi[:n]
    re = s0[1] + ve * dt + sigma_h * math.sqrt(dt) * xi[n : 2 * n]
    rz = np.abs(s0[2] + math.sqrt(2 * kz * dt) * xi[2 * n :])
    rz = np.where(rz > top, 2 * top - rz, rz)
    ra = s0[3] + dt
    r2 = r0_sq + gamma * ra
    rp = amp / r2**1.5
    keep = (rp >= floor) & (rn >= box[0]) & (rn <= box[1]) & (re >= box[2]) & (re <= box[3])
    assert 0 < keep.sum() < n  # both removal causes and survivors are exercised
    assert (rp < floor).any() and ((rn < box[0]) | (re > box[3])).any()
    assert live == keep.sum()
    for got, want in ((north, rn), (east, re), (z, rz), (age, ra), (inv, 0.5 / r2), (peak, rp)):
        np.testing.assert_allclose(got[:live], want[keep], rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(cut2[:live], (2 * r2 * np.log(rp / CUTOFF_LEVEL))[keep], rtol=1e-12)
    assert np.all(z[:live] >= 0.0) and np.all(z[:live] <= top)


def random_filaments(rng: np.random.Generator, n: int) -> dict[str, np.ndarray]:
    radius = rng.uniform(0.05, 2.0, n)
    peak = np.exp(rng.uniform(np.log(1e-8), np.log(1e3), n))  # some below the cut-off level
    f = {
        "north": rng.uniform(-50.0, 50.0, n),
        "east": rng.uniform(0.0, 30.0, n),
        "z": rng.uniform(0.0, 5.0, n),
        "inv_2r2": 0.5 / radius**2,
        "peak": peak,
        "cut2": np.where(
            peak > CUTOFF_LEVEL, 2 * radius**2 * np.log(np.maximum(peak, CUTOFF_LEVEL) / CUTOFF_LEVEL), 0.0
        ),
    }
    # clusters: many filaments in one cell
    f["north"][: n // 4] = rng.normal(10.0, 0.5, n // 4)
    f["east"][: n // 4] = rng.normal(15.0, 0.5, n // 4)
    return f


def binned_query(
    f: dict[str, np.ndarray], pn: np.ndarray, pe: np.ndarray, pz: np.ndarray, min_cell: float, scalar: bool = False
) -> np.ndarray:
    n = f["north"].size
    north0, north1, east0, east1 = -50.0, 50.0, 0.0, 30.0
    cell = max(math.sqrt(f["cut2"].max()) / kernels.REACH if n else 0.0, min_cell)
    n_ci = max(1, math.ceil((north1 - north0) / cell))
    n_cj = max(1, math.ceil((east1 - east0) / cell))
    meta = np.array([north0, east0, cell, n_ci, n_cj], dtype=float)
    start = np.zeros(n_ci * n_cj + 1, dtype=np.int64)
    cell_of = np.zeros(max(n, 1), dtype=np.int64)
    box = np.empty((n_ci * n_cj, 3))
    table = np.empty((max(n, 1), 6))
    keys = ("north", "east", "z", "inv_2r2", "peak", "cut2")
    kernels.build_cells(n, *(np.ascontiguousarray(f[k]) for k in keys), meta, start, cell_of, box, table)
    if scalar:
        return np.array(
            [kernels.query_point(a, b, c, meta, start, box, table) for a, b, c in zip(pn, pe, pz, strict=True)]
        )
    out = np.empty(pn.size)
    kernels.query_points(pn, pe, pz, out, meta, start, box, table)
    return out


def brute_force(f: dict[str, np.ndarray], pn: np.ndarray, pe: np.ndarray, pz: np.ndarray, cut: bool) -> np.ndarray:
    d2 = (pn[:, None] - f["north"]) ** 2 + (pe[:, None] - f["east"]) ** 2 + (pz[:, None] - f["z"]) ** 2
    terms = f["peak"] * np.exp(-d2 * f["inv_2r2"])
    if cut:
        terms = np.where(d2 < f["cut2"], terms, 0.0)
    return terms.sum(axis=1)


@pytest.mark.parametrize(
    ("seed", "n", "min_cell"), [(0, 2000, 0.5), (1, 500, 3.0), (2, 1, 0.5), (3, 0, 0.5), (4, 3000, 40.0)]
)
def test_binned_query_matches_brute_force(seed: int, n: int, min_cell: float) -> None:
    """Same cut-off: equal to 1e-9 relative. No cut-off: within n * cutoff_level (each neglected term is smaller)."""
    rng = np.random.default_rng(seed)
    f = random_filaments(rng, n)
    m = 4000
    pn = np.concatenate([rng.uniform(-70.0, 70.0, m // 2), f["north"][: m // 2] + rng.normal(0, 1.0, min(n, m // 2))])
    pe = np.concatenate([rng.uniform(-20.0, 50.0, m // 2), f["east"][: m // 2] + rng.normal(0, 1.0, min(n, m // 2))])
    pz = rng.uniform(0.0, 5.0, pn.size)
    got = binned_query(f, pn, pe, pz, min_cell)
    np.testing.assert_array_equal(binned_query(f, pn[:300], pe[:300], pz[:300], min_cell, scalar=True), got[:300])
    same_cut = brute_force(f, pn, pe, pz, cut=True)
    np.testing.assert_allclose(got, same_cut, rtol=1e-9, atol=1e-300)
    uncut = brute_force(f, pn, pe, pz, cut=False)
    assert np.all(np.abs(got - uncut) <= n * CUTOFF_LEVEL + 1e-12 * uncut)
    if n > 100:
        assert (got > 0.0).sum() > m // 4  # the test is not vacuous


def test_query_of_nan_point_is_nan_and_far_points_are_zero() -> None:
    f = random_filaments(np.random.default_rng(5), 100)
    pn = np.array([math.nan, 1e9, -1e9, math.inf, 0.0])
    pe = np.array([0.0, 0.0, 10.0, 10.0, -math.inf])
    out = binned_query(f, pn, pe, np.zeros(5), 0.5)
    assert math.isnan(out[0])
    np.testing.assert_array_equal(out[1:], 0.0)


def ref_meander_substep(u, v, noise, rate, xi, h, dn, de, kn, ke, zeta, omega, forcing, mn, me):
    """One sub-step of the Farrell field written with array slices."""
    rate = rate + (-2 * zeta * omega * rate - omega**2 * noise) * h + forcing * math.sqrt(h) * xi.reshape(2, 4)
    noise = noise + rate * h
    out = []
    for f in (u, v):
        c = f[1:-1, 1:-1]
        uc, vc = u[1:-1, 1:-1], v[1:-1, 1:-1]
        d_n = np.where(uc > 0, (c - f[:-2, 1:-1]) / dn, (f[2:, 1:-1] - c) / dn)
        d_e = np.where(vc > 0, (c - f[1:-1, :-2]) / de, (f[1:-1, 2:] - c) / de)
        lap = (
            0.5 * kn * (f[2:, 1:-1] - 2 * c + f[:-2, 1:-1]) / dn**2
            + 0.5 * ke * (f[1:-1, 2:] - 2 * c + f[1:-1, :-2]) / de**2
        )
        g = f.copy()
        g[1:-1, 1:-1] = c + h * (lap - uc * d_n - vc * d_e)
        out.append(g)
    nn, ne = u.shape
    s = np.linspace(0, 1, nn)[:, None]
    r = np.linspace(0, 1, ne)[None, :]
    for k, (g, mean) in enumerate(zip(out, (mn, me), strict=True)):
        blend = (
            mean
            + (1 - s) * (1 - r) * noise[k, 0]
            + (1 - s) * r * noise[k, 1]
            + s * (1 - r) * noise[k, 2]
            + s * r * noise[k, 3]
        )
        g[0, :], g[-1, :], g[:, 0], g[:, -1] = blend[0, :], blend[-1, :], blend[:, 0], blend[:, -1]
    return out[0], out[1], noise, rate


def test_meander_substep_matches_reference_and_is_monotone() -> None:
    rng = np.random.default_rng(9)
    nn, ne = 7, 11
    u = np.ascontiguousarray(rng.normal(0.07, 0.05, (nn, ne)))
    v = np.ascontiguousarray(rng.normal(-0.03, 0.05, (nn, ne)))
    noise, rate = rng.normal(0, 0.04, (2, 4)), rng.normal(0, 0.001, (2, 4))
    xi = rng.standard_normal(8)
    args = (0.2, 8.0, 6.0, 100.0, 80.0, 0.3, 2 * math.pi / 900, 0.01, 0.05, -0.05)
    ref = ref_meander_substep(u.copy(), v.copy(), noise.copy(), rate.copy(), xi, *args)
    u2, v2, n2, r2 = u.copy(), v.copy(), noise.copy(), rate.copy()
    h, dn, de, kn, ke, zeta, omega, forcing, mn, me = args
    vmax = kernels.advance_meander(
        u2, v2, np.empty_like(u), np.empty_like(v), n2, r2, xi, h, 1, dn, de, kn, ke, zeta, omega, forcing, mn, me
    )
    for got, want in zip((u2, v2, n2, r2), ref, strict=True):
        np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-15)
    assert vmax == pytest.approx(max(np.abs(u2).max(), np.abs(v2).max()))
    # monotone at a stable sub-step: the interior stays inside the old field's range
    for old, new in ((u, u2), (v, v2)):
        assert old.min() - 1e-15 <= new[1:-1, 1:-1].min() and new[1:-1, 1:-1].max() <= old.max() + 1e-15
