"""Compiled kernels of the flow and the filament plume (numba, one core, typed, cached).

Each kernel does one thing on structure-of-arrays float64 buffers and allocates nothing; random numbers come
from the caller's ``numpy.random.Generator`` (drawn by it or by :func:`standard_normals`, and passed in), so
the Generator stays the only source of randomness. Grids are indexed ``[i_north, j_east]``. Units as in the
callers: metres, seconds, m/s; the plume's concentrations are sensor units.

- :func:`interp_point`, :func:`interp_points`: bilinear interpolation of a gridded velocity (clamped at the
  grid's edges, i.e. constant outside it).
- :func:`set_bilinear`, :func:`advance_meander`: the Farrell flow field, its coloured-noise boundary values
  and its sub-steps.
- :func:`standard_normals`: the Generator's standard normals, drawn in compiled code.
- :func:`update_filaments`: advection, dispersion, growth and removal (in-place compaction) of filaments.
- :func:`build_cells`: counting sort of the filaments into square 2-D cells (a cell list) over their bounding
  box, with per-cell bounds for pruning.
- :func:`query_point`, :func:`query_points`: concentration at one or many points from the cell list.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt
from numba import boolean, float64, int64, njit, void
from numba.core.types import UniTuple, npy_rng

FArray = npt.NDArray[np.float64]
IArray = npt.NDArray[np.int64]

_A = float64[::1]
_A2 = float64[:, ::1]
_I = int64[::1]
_F = float64


@njit(UniTuple(_F, 2)(_F, _F, _F, _F, _F, _F, _A2, _A2), cache=True)
def interp_point(
    north: float,
    east: float,
    north0: float,
    east0: float,
    d_north: float,
    d_east: float,
    u: FArray,
    v: FArray,
) -> tuple[float, float]:
    """Bilinear (v_north, v_east) in m/s at (north, east) (m) on a grid whose node [0, 0] is (north0, east0).

    ``d_north``, ``d_east``: node spacing (m). Outside the grid the nearest edge value is used.
    """
    nn, ne = u.shape
    i, j, wi, wj = 0, 0, 0.0, 0.0
    if nn > 1:
        fi = min(max((north - north0) / d_north, 0.0), nn - 1.0)
        i = min(int(fi), nn - 2)
        wi = fi - i
    if ne > 1:
        fj = min(max((east - east0) / d_east, 0.0), ne - 1.0)
        j = min(int(fj), ne - 2)
        wj = fj - j
    i1 = min(i + 1, nn - 1)
    j1 = min(j + 1, ne - 1)
    a = (1.0 - wi) * (1.0 - wj)
    b = (1.0 - wi) * wj
    c = wi * (1.0 - wj)
    d = wi * wj
    un = a * u[i, j] + b * u[i, j1] + c * u[i1, j] + d * u[i1, j1]
    ve = a * v[i, j] + b * v[i, j1] + c * v[i1, j] + d * v[i1, j1]
    return un, ve


@njit(void(_A, _A, _F, _F, _F, _F, _A2, _A2, _A, _A), cache=True)
def interp_points(
    north: FArray,
    east: FArray,
    north0: float,
    east0: float,
    d_north: float,
    d_east: float,
    u: FArray,
    v: FArray,
    out_north: FArray,
    out_east: FArray,
) -> None:
    """:func:`interp_point` at every point of ``north``, ``east`` (m), written into the two outputs (m/s)."""
    for k in range(north.shape[0]):
        a, b = interp_point(north[k], east[k], north0, east0, d_north, d_east, u, v)
        out_north[k] = a
        out_east[k] = b


@njit(void(_A2, _A2, _A2, _F, _F, boolean), cache=True)
def set_bilinear(
    u: FArray, v: FArray, corners: FArray, mean_north: float, mean_east: float, boundary_only: bool
) -> None:
    """Set u (v_north) and v (v_east), m/s, to the mean plus the bilinear blend of the corner deviations.

    ``corners[c, k]`` (m/s): deviation of component c (0: north, 1: east) at corner k = 0 (i=0, j=0),
    1 (i=0, j=-1), 2 (i=-1, j=0), 3 (i=-1, j=-1). With ``boundary_only`` only the edge nodes are set.
    """
    nn, ne = u.shape
    for i in range(nn):
        s = i / (nn - 1.0)
        step_j = 1 if (not boundary_only or i == 0 or i == nn - 1) else ne - 1
        for j in range(0, ne, step_j):
            r = j / (ne - 1.0)
            a = (1.0 - s) * (1.0 - r)
            b = (1.0 - s) * r
            c = s * (1.0 - r)
            d = s * r
            u[i, j] = mean_north + a * corners[0, 0] + b * corners[0, 1] + c * corners[0, 2] + d * corners[0, 3]
            v[i, j] = mean_east + a * corners[1, 0] + b * corners[1, 1] + c * corners[1, 2] + d * corners[1, 3]


@njit(_F(_A2, _A2, _A2, _A2, _A2, _A2, _A, _F, int64, _F, _F, _F, _F, _F, _F, _F, _F, _F), cache=True)
def advance_meander(
    u: FArray,
    v: FArray,
    u_tmp: FArray,
    v_tmp: FArray,
    noise: FArray,
    noise_rate: FArray,
    xi: FArray,
    h: float,
    n_sub: int,
    d_north: float,
    d_east: float,
    k_north: float,
    k_east: float,
    zeta: float,
    omega: float,
    forcing: float,
    mean_north: float,
    mean_east: float,
) -> float:
    """Advance the Farrell field by ``n_sub`` explicit sub-steps of ``h`` s; return the new max |component|.

    Interior: du/dt = -(u.grad)u + 0.5 k_north u_nn + 0.5 k_east u_ee (m^2/s) for both components, first-order
    upwind advection and central diffusion: monotone when ``h`` keeps |u| h/dn + |v| h/de + k_north h/dn^2 +
    k_east h/de^2 <= 1, so the interior then stays within the range of the boundary values. Boundary: mean
    (m/s) plus the bilinear blend of the corners' coloured noise; each component at each corner obeys
    x'' + 2 zeta omega x' + omega^2 x = forcing * w(t) with w unit white noise (omega in rad/s, forcing in
    m/s^2.5), integrated by symplectic Euler-Maruyama. ``noise`` (m/s) and ``noise_rate`` (m/s^2), shape (2, 4),
    are the noise states (see :func:`set_bilinear`); ``xi`` holds 8 standard normals per sub-step.
    """
    nn, ne = u.shape
    sq = forcing * math.sqrt(h)
    inv_dn = 1.0 / d_north
    inv_de = 1.0 / d_east
    dif_n = 0.5 * k_north * inv_dn * inv_dn
    dif_e = 0.5 * k_east * inv_de * inv_de
    for s in range(n_sub):
        for c in range(2):
            for k in range(4):
                x = noise[c, k]
                dx = noise_rate[c, k]
                dx += (-2.0 * zeta * omega * dx - omega * omega * x) * h + sq * xi[8 * s + 4 * c + k]
                noise_rate[c, k] = dx
                noise[c, k] = x + dx * h
        for i in range(1, nn - 1):
            for j in range(1, ne - 1):
                uc = u[i, j]
                vc = v[i, j]
                if uc > 0.0:
                    du_n = (uc - u[i - 1, j]) * inv_dn
                    dv_n = (vc - v[i - 1, j]) * inv_dn
                else:
                    du_n = (u[i + 1, j] - uc) * inv_dn
                    dv_n = (v[i + 1, j] - vc) * inv_dn
                if vc > 0.0:
                    du_e = (uc - u[i, j - 1]) * inv_de
                    dv_e = (vc - v[i, j - 1]) * inv_de
                else:
                    du_e = (u[i, j + 1] - uc) * inv_de
                    dv_e = (v[i, j + 1] - vc) * inv_de
                lap_u = dif_n * (u[i + 1, j] - 2.0 * uc + u[i - 1, j]) + dif_e * (u[i, j + 1] - 2.0 * uc + u[i, j - 1])
                lap_v = dif_n * (v[i + 1, j] - 2.0 * vc + v[i - 1, j]) + dif_e * (v[i, j + 1] - 2.0 * vc + v[i, j - 1])
                u_tmp[i, j] = uc + h * (lap_u - uc * du_n - vc * du_e)
                v_tmp[i, j] = vc + h * (lap_v - uc * dv_n - vc * dv_e)
        for i in range(1, nn - 1):
            for j in range(1, ne - 1):
                u[i, j] = u_tmp[i, j]
                v[i, j] = v_tmp[i, j]
        set_bilinear(u, v, noise, mean_north, mean_east, True)
    vmax = 0.0
    for i in range(nn):
        for j in range(ne):
            vmax = max(vmax, abs(u[i, j]), abs(v[i, j]))
    return vmax


@njit(void(npy_rng, _A), cache=True)
def standard_normals(rng: np.random.Generator, out: FArray) -> None:
    """Fill ``out`` with standard normals from ``rng``, one after the other.

    The same numbers, leaving the Generator in the same state, as ``rng.standard_normal(out=out)`` (numba
    draws from the Generator's own bit generator with NumPy's algorithm), in about a third of the time.
    Like any compiled use of a Generator it does not take the Generator's lock: do not share ``rng`` with
    another thread meanwhile.
    """
    for k in range(out.shape[0]):
        out[k] = rng.standard_normal()


_UPDATE_SIG = int64(
    int64, _A, _A, _A, _A, _A, _A, _A, _A, _F, _F, _F, _F, _F, _F, _F, _F, _F, _F, _F, _F, _F, _F, _F, _F, _F,
    _A2, _A2,
)  # fmt: skip


@njit(_UPDATE_SIG, cache=True)
def update_filaments(
    n: int,
    north: FArray,
    east: FArray,
    z: FArray,
    age: FArray,
    inv_2r2: FArray,
    peak: FArray,
    cut2: FArray,
    xi: FArray,
    dt: float,
    sigma_h: float,
    kz: float,
    r0_sq: float,
    gamma: float,
    amplitude: float,
    floor: float,
    cutoff_level: float,
    top: float,
    north_min: float,
    north_max: float,
    east_min: float,
    east_max: float,
    grid_north0: float,
    grid_east0: float,
    grid_d_north: float,
    grid_d_east: float,
    grid_u: FArray,
    grid_v: FArray,
) -> int:
    """Advance the first ``n`` filaments by ``dt`` (s), drop the dead ones in place, return the live count.

    Each filament moves with the bilinearly interpolated flow (grid as in :func:`interp_point`, m/s) plus a
    white-noise velocity integrated exactly, ``sigma_h * sqrt(dt) * N(0, 1)`` per horizontal axis (``sigma_h``
    in m/s^0.5), and random-walks vertically by ``sqrt(2 kz dt) * N(0, 1)`` (``kz`` in m^2/s) above a
    reflecting bottom z = 0 and below a reflecting ``top`` (m; ``inf`` for none). ``xi`` holds 3n standard
    normals: north in [0, n), east in [n, 2n), vertical in [2n, 3n). Radius R^2 = r0_sq + gamma * age (m^2,
    m^2/s); peak = amplitude / R^3 (sensor units; amplitude in sensor units m^3). A filament is dropped when it
    leaves the box [north_min, north_max] x [east_min, east_max] (m) or its peak falls below ``floor``. Kept
    filaments get 1/(2 R^2) (1/m^2), their peak, and the squared distance (m^2) beyond which they contribute
    less than ``cutoff_level`` (sensor units; 0 when even the peak does).
    """
    sd_h = sigma_h * math.sqrt(dt)
    sd_z = math.sqrt(2.0 * kz * dt)
    w = 0
    for k in range(n):
        pn = north[k]
        pe = east[k]
        un, ve = interp_point(pn, pe, grid_north0, grid_east0, grid_d_north, grid_d_east, grid_u, grid_v)
        pn += un * dt + sd_h * xi[k]
        pe += ve * dt + sd_h * xi[n + k]
        pz = z[k] + sd_z * xi[2 * n + k]
        if pz < 0.0:
            pz = -pz
        if pz > top:
            pz = max(2.0 * top - pz, 0.0)
        a = age[k] + dt
        r2 = r0_sq + gamma * a
        pk = amplitude / (r2 * math.sqrt(r2))
        if pk < floor or pn < north_min or pn > north_max or pe < east_min or pe > east_max:
            continue
        north[w] = pn
        east[w] = pe
        z[w] = pz
        age[w] = a
        inv_2r2[w] = 0.5 / r2
        peak[w] = pk
        cut2[w] = 2.0 * r2 * math.log(pk / cutoff_level) if pk > cutoff_level else 0.0
        w += 1
    return w


# The cell list. ``meta`` = [north0, east0, cell side, n_ci, n_cj]: cell (i, j), index c = i * n_cj + j, covers
# north in [north0 + i * cell, north0 + (i + 1) * cell) and the like in east. ``table`` rows (one per filament,
# in cell order): north, east, z, cut2, 1/(2 R^2), peak. ``cell_box`` rows (one per cell): the lowest and
# highest z of its filaments and their largest cut2.
T_NORTH, T_EAST, T_Z, T_CUT2, T_INV_2R2, T_PEAK = range(6)
B_ZLO, B_ZHI, B_CUT2 = range(3)
REACH = 2
"""Cells searched on each side of a query's cell: the cell side is at least the largest cut-off / REACH."""


@njit(void(int64, _A, _A, _A, _A, _A, _A, _F, _A, _I, _I, _A2, _A2), cache=True)
def build_cells(
    n: int,
    north: FArray,
    east: FArray,
    z: FArray,
    inv_2r2: FArray,
    peak: FArray,
    cut2: FArray,
    min_cell: float,
    meta: FArray,
    cell_start: IArray,
    cell_of: IArray,
    cell_box: FArray,
    table: FArray,
) -> None:
    """Counting sort of the first ``n`` filaments into a cell list over their bounding box; fills ``meta``.

    Filaments with a zero cut-off (contributing nothing anywhere) are left out. The cells (see above) start
    at the lowest north and east of the others; their side is the largest cut-off distance / REACH, at
    least ``min_cell`` (m), and grows by 25 % steps while there would be more cells than ``cell_box`` has
    rows. Afterwards the filaments of cell c are ``table[cell_start[c]:cell_start[c + 1]]`` and
    ``cell_box[c]`` bounds them. ``cell_of`` is scratch of at least n entries, ``cell_start`` has at least
    ``len(cell_box) + 1`` entries, ``table`` at least n rows.
    """
    lo_n, hi_n, lo_e, hi_e, cut2_max = math.inf, -math.inf, math.inf, -math.inf, 0.0
    for k in range(n):
        if cut2[k] > 0.0:
            lo_n = min(lo_n, north[k])
            hi_n = max(hi_n, north[k])
            lo_e = min(lo_e, east[k])
            hi_e = max(hi_e, east[k])
            cut2_max = max(cut2_max, cut2[k])
    if cut2_max == 0.0:  # nothing to sort: one empty cell
        lo_n, hi_n, lo_e, hi_e = 0.0, 0.0, 0.0, 0.0
    cell = max(math.sqrt(cut2_max) / REACH, min_cell)
    n_ci = int((hi_n - lo_n) / cell) + 1
    n_cj = int((hi_e - lo_e) / cell) + 1
    while n_ci * n_cj > cell_box.shape[0]:
        cell *= 1.25
        n_ci = int((hi_n - lo_n) / cell) + 1
        n_cj = int((hi_e - lo_e) / cell) + 1
    meta[0], meta[1], meta[2], meta[3], meta[4] = lo_n, lo_e, cell, n_ci, n_cj
    inv_cell = 1.0 / cell
    n_cells = n_ci * n_cj
    cell_start[: n_cells + 1] = 0
    for k in range(n):
        if cut2[k] > 0.0:
            i = min(int((north[k] - lo_n) * inv_cell), n_ci - 1)
            j = min(int((east[k] - lo_e) * inv_cell), n_cj - 1)
            c = i * n_cj + j
            cell_of[k] = c
            cell_start[c + 1] += 1
        else:
            cell_of[k] = -1
    for c in range(n_cells):
        cell_start[c + 1] += cell_start[c]
    for k in range(n):  # cell_start[c] runs from the start to the end of cell c
        c = cell_of[k]
        if c >= 0:
            m = cell_start[c]
            cell_start[c] = m + 1
            table[m, T_NORTH] = north[k]
            table[m, T_EAST] = east[k]
            table[m, T_Z] = z[k]
            table[m, T_CUT2] = cut2[k]
            table[m, T_INV_2R2] = inv_2r2[k]
            table[m, T_PEAK] = peak[k]
    for c in range(n_cells, 0, -1):  # back to starts
        cell_start[c] = cell_start[c - 1]
    cell_start[0] = 0
    for c in range(n_cells):
        lo, hi, cut_max = math.inf, -math.inf, 0.0
        for m in range(cell_start[c], cell_start[c + 1]):
            lo = min(lo, table[m, T_Z])
            hi = max(hi, table[m, T_Z])
            cut_max = max(cut_max, table[m, T_CUT2])
        cell_box[c, B_ZLO] = lo
        cell_box[c, B_ZHI] = hi
        cell_box[c, B_CUT2] = cut_max


@njit(_F(_F, _F, _F, _A, _I, _A2, _A2), cache=True)
def query_point(
    pn: float, pe: float, pz: float, meta: FArray, cell_start: IArray, cell_box: FArray, table: FArray
) -> float:
    """Concentration (sensor units) at (pn, pe, pz) (m) from a cell list made by :func:`build_cells`.

    Sums peak * exp(-d^2 / (2 R^2)) over the filaments whose squared 3-D distance d^2 is below their cut-off,
    visiting the cells within REACH of the point's cell and skipping any cell whose box is farther from the
    point than its filaments' largest cut-off. A NaN coordinate gives NaN.
    """
    if math.isnan(pn) or math.isnan(pe) or math.isnan(pz):
        return math.nan
    north0, east0, cell = meta[0], meta[1], meta[2]
    n_ci, n_cj = int(meta[3]), int(meta[4])
    fi = (pn - north0) / cell
    fj = (pe - east0) / cell
    total = 0.0
    if not (-REACH - 1.0 < fi < n_ci + REACH and -REACH - 1.0 < fj < n_cj + REACH):
        return total
    ci = math.floor(fi)
    cj = math.floor(fj)
    for i in range(max(ci - REACH, 0), min(ci + REACH, n_ci - 1) + 1):
        lo = north0 + i * cell
        dn = max(lo - pn, pn - lo - cell, 0.0)
        for j in range(max(cj - REACH, 0), min(cj + REACH, n_cj - 1) + 1):
            c = i * n_cj + j
            start = cell_start[c]
            end = cell_start[c + 1]
            if start == end:
                continue
            le = east0 + j * cell
            de = max(le - pe, pe - le - cell, 0.0)
            dz = max(cell_box[c, B_ZLO] - pz, pz - cell_box[c, B_ZHI], 0.0)
            if dn * dn + de * de + dz * dz >= cell_box[c, B_CUT2]:
                continue
            for m in range(start, end):
                a = pn - table[m, T_NORTH]
                b = pe - table[m, T_EAST]
                h = pz - table[m, T_Z]
                d2 = a * a + b * b + h * h
                if d2 < table[m, T_CUT2]:
                    total += table[m, T_PEAK] * math.exp(-d2 * table[m, T_INV_2R2])
    return total


@njit(void(_A, _A, _A, _A, _A, _I, _A2, _A2), cache=True)
def query_points(
    q_north: FArray,
    q_east: FArray,
    q_z: FArray,
    out: FArray,
    meta: FArray,
    cell_start: IArray,
    cell_box: FArray,
    table: FArray,
) -> None:
    """:func:`query_point` at each point of ``q_north``, ``q_east``, ``q_z`` (m), into ``out`` (sensor units)."""
    for p in range(q_north.shape[0]):
        out[p] = query_point(q_north[p], q_east[p], q_z[p], meta, cell_start, cell_box, table)
