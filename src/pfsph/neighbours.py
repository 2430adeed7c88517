"""Neighbour search: a uniform cell grid and Verlet lists with a skin.

Fluid particles are kept sorted by cell (re-sorted at every list rebuild); solid
particles are sorted once (they never move).  For every fluid particle the lists
hold the fluid and the solid particles within ``support_radius + skin``; for every
solid particle that has fluid within reach, the list of those fluid particles (for
its density, Eq. 13).  Lists are rebuilt when any fluid particle has moved more
than half the skin since the last build, so no pair within the support radius is
ever missed.

Any axis may be periodic (x and z for flows along a plate; all three for bulk-liquid
checks).
Particles outside a non-periodic side of the grid are counted in the edge cells
(cell indices are clamped), which keeps the search exact for them too.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit, prange


# Verlet-list modes of _scan
ALL_PAIRS = 0     # query and candidate sets differ
NOT_SELF = 1      # same set, j != i
HALF = 2          # same set, each pair once (j > i)


@dataclass(frozen=True)
class CellGrid:
    """Uniform grid over the domain box; cells are at least ``cutoff`` wide."""

    lower: np.ndarray        # (3,) m
    cell_size: np.ndarray    # (3,) m
    dims: np.ndarray         # (3,) int64
    periodic: np.ndarray     # (3,) bool
    box_length: np.ndarray   # (3,) m

    @property
    def n_cells(self) -> int:
        return int(np.prod(self.dims))


def make_grid(lower, upper, cutoff, periodic=(False, False, False), cells_per_cutoff=1) -> CellGrid:
    """Grid over [lower, upper) with cells >= ``cutoff / cells_per_cutoff`` (the search
    then scans 2 cells_per_cutoff + 1 cells per axis); periodic axes need at least
    three cutoffs."""
    lower = np.asarray(lower, dtype=np.float64)
    upper = np.asarray(upper, dtype=np.float64)
    length = upper - lower
    dims = np.maximum(np.floor(length * cells_per_cutoff / cutoff).astype(np.int64), 1)
    periodic = np.asarray(periodic, dtype=np.bool_)
    for axis in range(3):
        if periodic[axis] and dims[axis] < 3 * cells_per_cutoff:
            raise ValueError(
                f"periodic axis {'xyz'[axis]}: box length {length[axis]:.4g} m must be at least "
                f"3 x (support radius + skin) = {3 * cutoff:.4g} m")
    cell_size = length / dims
    return CellGrid(lower, cell_size, dims, periodic, length)


@njit(cache=True, parallel=True)
def _cell_coords(pos, lower, cell_size, dims):
    n = pos.shape[0]
    coords = np.empty((n, 3), dtype=np.int64)
    for i in prange(n):
        for a in range(3):
            c = int(np.floor((pos[i, a] - lower[a]) / cell_size[a]))
            if c < 0:
                c = 0
            elif c >= dims[a]:
                c = dims[a] - 1
            coords[i, a] = c
    return coords


def cell_index(pos, grid: CellGrid) -> np.ndarray:
    """Linear cell index (x fastest) of each position; clamped to the grid."""
    coords = _cell_coords(pos, grid.lower, grid.cell_size, grid.dims)
    nx, ny = grid.dims[0], grid.dims[1]
    return coords[:, 0] + nx * (coords[:, 1] + ny * coords[:, 2])


def sort_by_cell(pos, grid: CellGrid):
    """Stable permutation that orders ``pos`` by cell, and the cell start offsets."""
    cells = cell_index(pos, grid)
    order = np.argsort(cells, kind="stable")
    counts = np.bincount(cells, minlength=grid.n_cells)
    cell_start = np.zeros(grid.n_cells + 1, dtype=np.int64)
    np.cumsum(counts, out=cell_start[1:])
    return order, cell_start


def cell_starts(pos_sorted, grid: CellGrid) -> np.ndarray:
    """Cell start offsets for positions already sorted by cell."""
    counts = np.bincount(cell_index(pos_sorted, grid), minlength=grid.n_cells)
    cell_start = np.zeros(grid.n_cells + 1, dtype=np.int64)
    np.cumsum(counts, out=cell_start[1:])
    return cell_start


@njit(cache=True, inline="always")
def minimum_image(d, length, periodic):
    """Component ``d`` of a separation, wrapped to the nearest periodic image."""
    if periodic:
        d -= length * np.floor(d / length + 0.5)
    return d


@njit(cache=True, inline="always")
def wrap(d, length, inv_length):
    """Branch-free minimum image for the hot loops: ``inv_length`` is 1/L on a
    periodic axis and 0 on a non-periodic one (then ``d`` is returned unchanged)."""
    return d - length * np.rint(d * inv_length)


def inverse_lengths(grid: "CellGrid") -> np.ndarray:
    """1/L on periodic axes, 0 elsewhere (the ``inv_length`` of :func:`wrap`)."""
    return np.where(grid.periodic, 1.0 / grid.box_length, 0.0)


@njit(cache=True, parallel=True, fastmath={"nsz", "contract", "reassoc"})
def _scan(query_pos, query_cells, query_start, cand_pos, cand_start, mode, dims, periodic,
          length, inv_length, reach, cutoff2, capacity, counts, out):
    """Fill fixed-capacity Verlet rows, one occupied query cell at a time: the
    candidates of the surrounding cells are gathered once into a contiguous buffer,
    then every query particle of the cell is tested against it.  The neighbours of
    query ``i`` go to ``out[i * capacity:(i + 1) * capacity]``; ``counts[i]`` gets the
    true count (which may exceed ``capacity``: the caller then retries).

    ``mode``: ALL_PAIRS, NOT_SELF (same set, j != i) or HALF (same set, j > i only:
    cells with a lower index than the query cell are not gathered, so every unordered
    pair is found once)."""
    nx, ny, nz = dims[0], dims[1], dims[2]
    for ci in prange(query_cells.shape[0]):
        c0 = query_cells[ci]
        cx = c0 % nx
        cy = (c0 // nx) % ny
        cz = c0 // (nx * ny)
        # gather candidate cells
        n_cand = 0
        for pass_ in range(2):
            if pass_ == 1:
                buf_idx = np.empty(n_cand, dtype=np.int32)
                buf = np.empty((3, n_cand))
                n_cand = 0
            for dz in range(-reach[2], reach[2] + 1):
                z = cz + dz
                if z < 0 or z >= nz:
                    if not periodic[2]:
                        continue
                    z = (z + nz) % nz
                for dy in range(-reach[1], reach[1] + 1):
                    y = cy + dy
                    if y < 0 or y >= ny:
                        if not periodic[1]:
                            continue
                        y = (y + ny) % ny
                    for dx in range(-reach[0], reach[0] + 1):
                        x = cx + dx
                        if x < 0 or x >= nx:
                            if not periodic[0]:
                                continue
                            x = (x + nx) % nx
                        c = x + nx * (y + ny * z)
                        if mode == HALF and c < c0:
                            continue
                        if pass_ == 0:
                            n_cand += cand_start[c + 1] - cand_start[c]
                        else:
                            for j in range(cand_start[c], cand_start[c + 1]):
                                buf_idx[n_cand] = j
                                buf[0, n_cand] = cand_pos[j, 0]
                                buf[1, n_cand] = cand_pos[j, 1]
                                buf[2, n_cand] = cand_pos[j, 2]
                                n_cand += 1
        d2 = np.empty(n_cand)
        for i in range(query_start[c0], query_start[c0 + 1]):
            xi, yi, zi = query_pos[i, 0], query_pos[i, 1], query_pos[i, 2]
            for m in range(n_cand):      # branch-free, vectorisable distance pass
                ddx = wrap(xi - buf[0, m], length[0], inv_length[0])
                ddy = wrap(yi - buf[1, m], length[1], inv_length[1])
                ddz = wrap(zi - buf[2, m], length[2], inv_length[2])
                d2[m] = ddx * ddx + ddy * ddy + ddz * ddz
            k = 0
            base = i * capacity
            for m in range(n_cand):
                if d2[m] < cutoff2:
                    j = buf_idx[m]
                    if (mode == NOT_SELF and j == i) or (mode == HALF and j <= i):
                        continue
                    if k < capacity:
                        out[base + k] = j
                    k += 1
            counts[i] = k


@dataclass
class NeighbourList:
    """Verlet rows: the neighbours of query ``i`` are
    ``index[start[i]:start[i] + count[i]]`` (int32 indices into the candidate set, in
    cell-scan order)."""

    start: np.ndarray   # (nq,) int64
    count: np.ndarray   # (nq,) int64
    index: np.ndarray   # int32
    capacity: int

    @property
    def n_pairs(self) -> int:
        return int(self.count.sum())

    def pairs(self):
        """All (query, candidate) index pairs of the list as two arrays (vectorised)."""
        total = self.n_pairs
        rows = np.repeat(np.arange(self.count.size), self.count)
        first = np.zeros(self.count.size, dtype=np.int64)
        np.cumsum(self.count[:-1], out=first[1:])
        within = np.arange(total) - np.repeat(first, self.count)
        cols = self.index[np.repeat(self.start, self.count) + within]
        return rows, cols.astype(np.int64)


def verlet_list(query_pos, query_start, cand_pos, cand_start, grid: CellGrid, cutoff,
                same_set=False, capacity=None, half=False) -> NeighbourList:
    """Verlet list of every query point: the candidates within ``cutoff``.

    Query and candidate points must both be sorted by cell of ``grid``
    (``*_start`` from :func:`sort_by_cell`).  One pass into fixed-capacity rows,
    repeated with more room if a row overflows.  ``same_set`` excludes ``j == i``;
    ``half`` (same set only) keeps each pair once, as j > i.
    """
    nq = query_pos.shape[0]
    # cells to scan on each side, per axis (a thin non-periodic axis has one short cell)
    reach = np.ceil(cutoff / grid.cell_size - 1e-12).astype(np.int64)
    occupied = np.flatnonzero(np.diff(query_start)).astype(np.int64)
    if capacity is None:
        capacity = 64
    counts = np.zeros(nq, dtype=np.int64)
    while True:
        start = np.arange(nq, dtype=np.int64) * capacity
        out = np.empty(nq * capacity, dtype=np.int32)
        mode = HALF if half else (NOT_SELF if same_set else ALL_PAIRS)
        _scan(query_pos, occupied, query_start, cand_pos, cand_start, mode, grid.dims,
              grid.periodic, grid.box_length, inverse_lengths(grid), reach, cutoff * cutoff,
              capacity, counts, out)
        largest = int(counts.max()) if nq else 0
        if largest <= capacity:
            return NeighbourList(start, counts, out, capacity)
        capacity = int(largest * 1.25) + 8


def brute_force_pairs(query_pos, cand_pos, cutoff, box_length=None, periodic=(False, False, False),
                      same_set=False):
    """Reference O(N M) search (NumPy, for tests): set of (i, j) with r_ij < cutoff."""
    d = query_pos[:, None, :] - cand_pos[None, :, :]
    for axis in range(3):
        if periodic[axis]:
            d[..., axis] -= box_length[axis] * np.floor(d[..., axis] / box_length[axis] + 0.5)
    r2 = np.einsum("ijk,ijk->ij", d, d)
    close = r2 < cutoff * cutoff
    if same_set:
        np.fill_diagonal(close, False)
    i, j = np.nonzero(close)
    return set(zip(i.tolist(), j.tolist()))
