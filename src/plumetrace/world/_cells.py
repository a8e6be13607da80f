"""The plume's cell list and its concentration queries (numba, typed, cached).

Cells are squares of a lattice anchored at the domain's corner (``north0``, ``east0``): cell (I, J) covers north
in [north0 + I * cell, north0 + (I + 1) * cell) and the like in east. A build keeps the block of cells
I0 <= I < I0 + n_ci, J0 <= J < J0 + n_cj that covers the filaments it sorts, and local cell c = (I - I0) * n_cj +
(J - J0). Because the lattice does not depend on the block, a filament's cell and the order in which a query
adds its terms do not either. ``meta`` = [north0, east0, cell, 1 / cell, I0, J0, n_ci, n_cj].

``table`` rows (one per contributing filament, in cell order and, within a cell, in the filaments' order):
north, east, z, cut2, 1/(2 R^2), peak. ``cell_box`` rows (one per cell): the lowest and highest z of its
filaments and their largest cut2.

- :func:`cut2_max`, :func:`cell_side`: the largest squared cut-off distance of filaments whose R^2 lies in a
  range, and the cell side it asks for.
- :func:`build_cells`: counting sort of the filaments into the cells, with the per-filament values a query needs.
- :func:`query_point`, ``query_points``, ``query_points_parallel``: concentration at one or many points.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt
from numba import float64, int64, njit, prange, void

from plumetrace.world._kernels import serial_and_parallel

FArray = npt.NDArray[np.float64]
IArray = npt.NDArray[np.int64]

_A = float64[::1]
_A2 = float64[:, ::1]
_I = int64[::1]
_F = float64

T_NORTH, T_EAST, T_Z, T_CUT2, T_INV_2R2, T_PEAK = range(6)
B_ZLO, B_ZHI, B_CUT2 = range(3)
M_NORTH0, M_EAST0, M_CELL, M_INV_CELL, M_I0, M_J0, M_NI, M_NJ = range(8)
REACH = 2
"""Cells searched on each side of a query's cell: the cell side is at least the largest cut-off / REACH."""


@njit(_F(_F, _F, _F, _F), cache=True)
def cut2_max(r2_lo: float, r2_hi: float, amplitude: float, cutoff_level: float) -> float:
    """Largest cut2 = 2 R^2 ln(peak / cutoff_level), peak = amplitude / R^3, over R^2 in [r2_lo, r2_hi] (m^2).

    cut2 is unimodal in ln R^2, largest at ln R^2 = 2 ln(amplitude / cutoff_level) / 3 - 1; 0 where the peak is
    below ``cutoff_level`` (sensor units; amplitude in sensor units m^3).
    """
    r2 = min(max(math.exp(2.0 * math.log(amplitude / cutoff_level) / 3.0 - 1.0), r2_lo), r2_hi)
    pk = amplitude / (r2 * math.sqrt(r2))
    return 2.0 * r2 * math.log(pk / cutoff_level) if pk > cutoff_level else 0.0


@njit(_F(_F, _F, _F, _F, _F, _F, _F), cache=True)
def cell_side(
    age_lo: float, age_hi: float, r0_sq: float, gamma: float, amplitude: float, cutoff_level: float, min_cell: float
) -> float:
    """Cell side (m) for filaments of ages in [age_lo, age_hi] (s): their largest cut-off / REACH, >= ``min_cell``."""
    if not age_lo <= age_hi:  # no filaments
        return min_cell
    c2 = cut2_max(r0_sq + gamma * age_lo, r0_sq + gamma * age_hi, amplitude, cutoff_level)
    return max(math.sqrt(c2 * (1.0 + 1e-12)) / REACH, min_cell)


@njit(void(int64, _A, _A, _A, _A, _F, _F, _F, _F, _F, _F, _F, _F, _F, _A, _I, _I, _A2, _A2), cache=True)
def build_cells(
    n: int,
    north: FArray,
    east: FArray,
    z: FArray,
    age: FArray,
    age_lo: float,
    age_hi: float,
    r0_sq: float,
    gamma: float,
    amplitude: float,
    cutoff_level: float,
    north0: float,
    east0: float,
    min_cell: float,
    meta: FArray,
    cell_start: IArray,
    cell_of: IArray,
    cell_box: FArray,
    table: FArray,
) -> None:
    """Counting sort of the filaments in slots [0, n) into the cells (see above); fills ``meta``.

    A filament of age a (s) has R^2 = r0_sq + gamma * a (m^2, m^2/s) and peak amplitude / R^3 (sensor units);
    holes (negative age) and filaments whose peak is not above ``cutoff_level`` contribute nothing anywhere and
    are left out. The cell side is the largest cut-off distance (:func:`cut2_max`) over the live filaments'
    ages [age_lo, age_hi] (s) / REACH, at least ``min_cell`` (m): it depends on the plume, not on the filaments
    sorted. Afterwards the filaments of cell c are ``table[cell_start[c]:cell_start[c + 1]]`` and
    ``cell_box[c]`` bounds them. ``cell_of`` is scratch of at least n entries, ``table`` has at least n rows,
    ``cell_start`` at least one entry more than ``cell_box`` has rows, and ``cell_box`` must have a row for
    every cell of the block (raises ``ValueError`` if not).
    """
    lo_n, hi_n, lo_e, hi_e = math.inf, -math.inf, math.inf, -math.inf
    for k in range(n):
        a = age[k]
        r2 = r0_sq + gamma * a
        if a >= 0.0 and amplitude / (r2 * math.sqrt(r2)) > cutoff_level:
            cell_of[k] = 0
            lo_n = min(lo_n, north[k])
            hi_n = max(hi_n, north[k])
            lo_e = min(lo_e, east[k])
            hi_e = max(hi_e, east[k])
        else:
            cell_of[k] = -1
    cell = cell_side(age_lo, age_hi, r0_sq, gamma, amplitude, cutoff_level, min_cell)
    if lo_n > hi_n:  # nothing to sort: one empty cell
        lo_n, hi_n, lo_e, hi_e = north0, north0, east0, east0
    inv_cell = 1.0 / cell
    i0 = math.floor((lo_n - north0) * inv_cell)
    j0 = math.floor((lo_e - east0) * inv_cell)
    n_ci = math.floor((hi_n - north0) * inv_cell) - i0 + 1
    n_cj = math.floor((hi_e - east0) * inv_cell) - j0 + 1
    n_cells = n_ci * n_cj
    if n_cells > cell_box.shape[0]:
        raise ValueError("build_cells: more cells than cell_box has rows (min_cell too small)")
    meta[M_NORTH0], meta[M_EAST0], meta[M_CELL], meta[M_INV_CELL] = north0, east0, cell, inv_cell
    meta[M_I0], meta[M_J0], meta[M_NI], meta[M_NJ] = i0, j0, n_ci, n_cj
    cell_start[: n_cells + 1] = 0
    for k in range(n):
        if cell_of[k] >= 0:
            c = (math.floor((north[k] - north0) * inv_cell) - i0) * n_cj + math.floor((east[k] - east0) * inv_cell) - j0
            cell_of[k] = c
            cell_start[c + 1] += 1
    for c in range(n_cells):
        cell_start[c + 1] += cell_start[c]
    for k in range(n):  # cell_start[c] runs from the start to the end of cell c
        c = cell_of[k]
        if c >= 0:
            m = cell_start[c]
            cell_start[c] = m + 1
            r2 = r0_sq + gamma * age[k]
            pk = amplitude / (r2 * math.sqrt(r2))
            table[m, T_NORTH] = north[k]
            table[m, T_EAST] = east[k]
            table[m, T_Z] = z[k]
            table[m, T_CUT2] = 2.0 * r2 * math.log(pk / cutoff_level)
            table[m, T_INV_2R2] = 0.5 / r2
            table[m, T_PEAK] = pk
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
    north0, east0, cell, inv_cell = meta[M_NORTH0], meta[M_EAST0], meta[M_CELL], meta[M_INV_CELL]
    i0, j0, n_ci, n_cj = int(meta[M_I0]), int(meta[M_J0]), int(meta[M_NI]), int(meta[M_NJ])
    gi = (pn - north0) * inv_cell
    gj = (pe - east0) * inv_cell
    total = 0.0
    if not (i0 - REACH - 1.0 < gi < i0 + n_ci + REACH and j0 - REACH - 1.0 < gj < j0 + n_cj + REACH):
        return total
    ci = math.floor(gi) - i0
    cj = math.floor(gj) - j0
    for i in range(max(ci - REACH, 0), min(ci + REACH, n_ci - 1) + 1):
        lo = north0 + (i0 + i) * cell
        dn = max(lo - pn, pn - lo - cell, 0.0)
        for j in range(max(cj - REACH, 0), min(cj + REACH, n_cj - 1) + 1):
            c = i * n_cj + j
            start = cell_start[c]
            end = cell_start[c + 1]
            if start == end:
                continue
            le = east0 + (j0 + j) * cell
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


_QUERIES_SIG = void(_A, _A, _A, _A, _A, _I, _A2, _A2)


def _query_points(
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
    for p in prange(q_north.shape[0]):
        out[p] = query_point(q_north[p], q_east[p], q_z[p], meta, cell_start, cell_box, table)


query_points, query_points_parallel = serial_and_parallel(_QUERIES_SIG, _query_points)
