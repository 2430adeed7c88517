"""Neighbour search: a uniform cell grid and Verlet lists with a skin.

Fluid particles are kept sorted by cell (re-sorted at every list rebuild); solid
particles are sorted once (they never move).  For every fluid particle the lists
hold the fluid and the solid particles within ``support_radius + skin``; for every
solid particle that has fluid within reach, the list of those fluid particles (for
its density, Eq. 13).  When the two largest displacements since the last build add
up to more than the skin, a pair within the support radius may be missing:
:func:`pfsph.staleness.missed_pair` then tests the particles that moved more than half the skin
exactly, and the lists are rebuilt only if one of them has met an unlisted
neighbour (or if there are too many to test; see
:meth:`pfsph.simulation.Simulation._lists_stale`).  No pair within the support
radius is ever missed.

Any axis may be periodic (x and z for flows along a plate; all three for bulk-liquid
checks); on a periodic axis positions must lie in the box (the solver wraps them).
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
    """Uniform grid over the domain box; cells are at least ``cutoff /
    cells_per_cutoff`` wide (see :func:`make_grid`)."""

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


@njit(cache=True)
def _counting_sort(cells, n_cells):
    """Stable counting sort of cell indices: (permutation, cell start offsets)."""
    start = np.zeros(n_cells + 1, dtype=np.int64)
    for i in range(cells.shape[0]):
        start[cells[i] + 1] += 1
    for c in range(n_cells):
        start[c + 1] += start[c]
    fill = start[:-1].copy()
    order = np.empty(cells.shape[0], dtype=np.int64)
    for i in range(cells.shape[0]):
        c = cells[i]
        order[fill[c]] = i
        fill[c] += 1
    return order, start


def sort_by_cell(pos, grid: CellGrid):
    """Stable permutation that orders ``pos`` by cell, and the cell start offsets
    (a counting sort: 4x faster than ``argsort`` + ``bincount`` on the 17k droplet)."""
    return _counting_sort(cell_index(pos, grid), grid.n_cells)


def cell_starts(pos_sorted, grid: CellGrid) -> np.ndarray:
    """Cell start offsets for positions already sorted by cell."""
    return sort_by_cell(pos_sorted, grid)[1]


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


@njit(cache=True, inline="always")
def _axis_window(c, reach, n, periodic, length):
    """Cells c - reach .. c + reach along one axis as up to two index ranges:
    [lo0, hi0] in the box and, where a periodic window wraps around, [lo1, hi1] on
    the far side, whose particles are images displaced by ``shift1`` (+-L); lo1 > hi1
    when there is none."""
    lo, hi = c - reach, c + reach
    if not periodic:
        return max(lo, 0), min(hi, n - 1), 1, 0, 0.0
    if lo < 0:
        return 0, hi, lo + n, n - 1, -length
    if hi >= n:
        return lo, n - 1, 0, hi - n, length
    return lo, hi, 1, 0, 0.0


@njit(cache=True, inline="always")
def _scan_range(xq, yq, zq, i, cand_pos, a, b, mode, cutoff2, out, base, capacity, k):
    """Test candidates a..b-1 against the query point (xq, yq, zq) (already shifted by
    the image displacement of the range); append the kept ones at out[base + k]."""
    if mode == HALF and a <= i:
        a = i + 1
    last = base + capacity - 1
    for j in range(a, b):
        dx = xq - cand_pos[j, 0]
        dy = yq - cand_pos[j, 1]
        dz = zq - cand_pos[j, 2]
        keep = dx * dx + dy * dy + dz * dz < cutoff2
        if mode == NOT_SELF:
            keep = keep and j != i
        # branch-free append: always write, advance only if kept (a full row keeps
        # overwriting its last slot; the caller retries with more room unless
        # every row has a slot to spare)
        out[min(base + k, last)] = j
        k += keep
    return k


# Rows and cells closer than this (a relative hair of the cutoff, plus a few
# roundings of the largest coordinate) are kept: cell bounds computed here may
# differ from the cell assignment by a rounding.
TRIM_MARGIN = 1e-9


@njit(cache=True, inline="always")
def _gap(q, c, lower, cell_size, n, periodic):
    """Distance from coordinate ``q`` to cell ``c``'s interval along one axis (0
    inside it).  On a non-periodic axis the edge cells reach to infinity, as they
    hold the particles clamped into them (:func:`cell_index`)."""
    lo = lower + c * cell_size
    below = lo - q
    above = q - (lo + cell_size)
    if not periodic:
        if c == 0:
            below = 0.0
        if c == n - 1:
            above = 0.0
    return max(below, above, 0.0)


@njit(cache=True, inline="always")
def _trim(q, half_width, lo, hi, lower, inv_cell_size):
    """The cells lo..hi of a row window that meet [q - half_width, q + half_width]:
    (first, last) (first > last: none)."""
    first = int(np.floor((q - half_width - lower) * inv_cell_size))
    last = int(np.floor((q + half_width - lower) * inv_cell_size))
    return max(first, lo), min(last, hi)


@njit(cache=True, inline="always", fastmath={"nsz", "contract", "reassoc"})
def _scan_part(p, query_pos, query_cells, part_start, query_start, cand_pos, cand_start, mode,
               dims, periodic, length, reach, lower, cell_size, cutoff, capacity, counts, out):
    """Part ``p`` of :func:`_scan` (inlined with a constant ``mode``)."""
    nx, ny, nz = dims[0], dims[1], dims[2]
    cutoff2 = cutoff * cutoff
    extent = max(abs(lower[0]) + length[0], abs(lower[1]) + length[1], abs(lower[2]) + length[2])
    margin = TRIM_MARGIN * cutoff + 1e-14 * extent
    keep2 = (cutoff + margin) * (cutoff + margin)
    inv_cx = 1.0 / cell_size[0]
    for ci in range(part_start[p], part_start[p + 1]):
        c0 = query_cells[ci]
        cx = c0 % nx
        cy = (c0 // nx) % ny
        cz = c0 // (nx * ny)
        x0, x1, x2, x3, sx = _axis_window(cx, reach[0], nx, periodic[0], length[0])
        y0, y1, y2, y3, sy = _axis_window(cy, reach[1], ny, periodic[1], length[1])
        z0, z1, z2, z3, sz = _axis_window(cz, reach[2], nz, periodic[2], length[2])
        for i in range(query_start[c0], query_start[c0 + 1]):
            base = i * capacity
            k = 0
            xq = query_pos[i, 0]
            for zpart in range(2):
                zlo, zhi, zq = (z0, z1, query_pos[i, 2]) if zpart == 0 else (z2, z3, query_pos[i, 2] - sz)
                if mode == HALF and zpart == 0:
                    zlo = max(zlo, cz)     # lower z-layers hold only j < i
                for z in range(zlo, zhi + 1):
                    gz = _gap(zq, z, lower[2], cell_size[2], nz, periodic[2])
                    for ypart in range(2):
                        if ypart == 0:
                            ylo, yhi, yq = y0, y1, query_pos[i, 1]
                            if mode == HALF and zpart == 0 and z == cz:
                                ylo = max(ylo, cy)     # so do the lower rows of i's layer
                        else:
                            ylo, yhi, yq = y2, y3, query_pos[i, 1] - sy
                        for y in range(ylo, yhi + 1):
                            gy = _gap(yq, y, lower[1], cell_size[1], ny, periodic[1])
                            left2 = keep2 - (gy * gy + gz * gz)
                            if left2 <= 0.0:
                                continue           # the row is out of reach
                            chord = np.sqrt(left2)
                            row = nx * (y + ny * z)
                            a, b = _trim(xq, chord, x0, x1, lower[0], inv_cx)
                            if not periodic[0]:    # clamped particles in the edge cells
                                a = min(a, x1)
                                b = max(b, x0)
                            if a <= b:
                                k = _scan_range(xq, yq, zq, i, cand_pos, cand_start[row + a],
                                                cand_start[row + b + 1], mode, cutoff2, out,
                                                base, capacity, k)
                            if x2 <= x3:
                                a, b = _trim(xq - sx, chord, x2, x3, lower[0], inv_cx)
                                if a <= b:
                                    k = _scan_range(xq - sx, yq, zq, i, cand_pos,
                                                    cand_start[row + a], cand_start[row + b + 1],
                                                    mode, cutoff2, out, base, capacity, k)
            counts[i] = k


@njit(cache=True, parallel=True, fastmath={"nsz", "contract", "reassoc"})
def _scan(query_pos, query_cells, part_start, query_start, cand_pos, cand_start, mode, dims, periodic,
          length, reach, lower, cell_size, cutoff, capacity, counts, out):
    """Fill fixed-capacity Verlet rows, one occupied query cell at a time.  Cells are
    numbered x fastest and the candidates are sorted by cell, so the cells of one
    (y, z) row within reach are one contiguous index range (two where a periodic x
    window wraps): each query particle scans a few such ranges directly, without
    gathering.  For each query the rows are trimmed to the sphere of radius
    ``cutoff``: a row whose (y, z) cell bounds are farther than the cutoff is
    skipped and the others are cut to the x cells within the remaining
    half-chord (a third fewer candidates at two cells per cutoff).  Ranges
    across a periodic boundary are tested against the query point shifted by the
    image displacement, so the distance test needs no minimum-image arithmetic.
    The neighbours of query ``i`` go to ``out[i * capacity:(i + 1) * capacity]``;
    ``counts[i]`` gets the true count (which may reach or exceed ``capacity``:
    the caller then retries).

    The occupied cells are processed in parts ``part_start[p]:part_start[p + 1]``
    of about equal work (a split by cell count would hand one thread the many
    near-empty cells of splashed particles).

    ``mode``: ALL_PAIRS, NOT_SELF (same set, j != i) or HALF (same set, j > i only:
    the candidates are the query set in the same order, so every unordered pair is
    found once)."""
    for p in prange(part_start.shape[0] - 1):
        # one copy of the loop per mode, without the mode branches in the pair test
        if mode == HALF:
            _scan_part(p, query_pos, query_cells, part_start, query_start, cand_pos, cand_start,
                       HALF, dims, periodic, length, reach, lower, cell_size, cutoff, capacity,
                       counts, out)
        elif mode == NOT_SELF:
            _scan_part(p, query_pos, query_cells, part_start, query_start, cand_pos, cand_start,
                       NOT_SELF, dims, periodic, length, reach, lower, cell_size, cutoff,
                       capacity, counts, out)
        else:
            _scan_part(p, query_pos, query_cells, part_start, query_start, cand_pos, cand_start,
                       ALL_PAIRS, dims, periodic, length, reach, lower, cell_size, cutoff,
                       capacity, counts, out)


# parts the occupied query cells are split into for the threads (equal particle
# counts, or equal expected work: see verlet_list)
SCAN_PARTS = 64
ROW_COST = 10


def balanced_parts(weights, n_parts, keep_empty=False):
    """Offsets splitting ``weights`` (one per item, in order) into contiguous parts of
    about equal total weight: part p is items ``offsets[p]:offsets[p + 1]``.  At most
    ``n_parts`` parts (empty ones dropped), or exactly ``n_parts`` with
    ``keep_empty``."""
    total = np.concatenate(([0], np.cumsum(weights)))
    targets = total[-1] * np.arange(1, n_parts) / n_parts
    inner = np.searchsorted(total, targets, side="left")
    offsets = np.concatenate(([0], inner, [len(weights)])).astype(np.int64)
    return offsets if keep_empty else np.unique(offsets)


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


@njit(cache=True)
def _occupied_cells(cell_start):
    """Indices of the cells that hold at least one point (``np.flatnonzero(np.diff(
    cell_start))`` in one pass)."""
    n = 0
    for c in range(cell_start.shape[0] - 1):
        n += cell_start[c + 1] > cell_start[c]
    out = np.empty(n, dtype=np.int64)
    n = 0
    for c in range(cell_start.shape[0] - 1):
        if cell_start[c + 1] > cell_start[c]:
            out[n] = c
            n += 1
    return out


@njit(cache=True)
def _bounds(pos):
    """Per-axis minimum and maximum of ``pos`` (n >= 1; 20x faster than NumPy's
    strided ``min(axis=0)``)."""
    low = pos[0].copy()
    high = pos[0].copy()
    for i in range(1, pos.shape[0]):
        for a in range(3):
            low[a] = min(low[a], pos[i, a])
            high[a] = max(high[a], pos[i, a])
    return low, high


def _within_reach(cells, cand_pos, grid: CellGrid, reach) -> np.ndarray:
    """Mask of the ``cells`` (linear indices) whose scan window (``reach`` cells on
    each side) meets the cell range of ``cand_pos`` on every non-periodic axis."""
    keep = np.ones(cells.size, dtype=bool)
    if cand_pos.shape[0] == 0:
        return ~keep
    nx, ny = grid.dims[0], grid.dims[1]
    coords = (cells % nx, (cells // nx) % ny, cells // (nx * ny))
    low, high = _bounds(cand_pos)
    if not (np.all(np.isfinite(low)) and np.all(np.isfinite(high))):
        return keep        # a non-finite candidate: no skipping (the guard reports it)
    lo = np.clip(np.floor((low - grid.lower) / grid.cell_size), 0, grid.dims - 1)
    hi = np.clip(np.floor((high - grid.lower) / grid.cell_size), 0, grid.dims - 1)
    for a in range(3):
        if not grid.periodic[a]:
            keep &= (coords[a] >= lo[a] - reach[a]) & (coords[a] <= hi[a] + reach[a])
    return keep


def verlet_list(query_pos, query_start, cand_pos, cand_start, grid: CellGrid, cutoff,
                same_set=False, capacity=None, half=False, reuse=None,
                expected=None) -> NeighbourList:
    """Verlet list of every query point: the candidates within ``cutoff``.

    Query and candidate points must both be sorted by cell of ``grid``
    (``*_start`` from :func:`sort_by_cell`).  One pass into fixed-capacity rows,
    repeated with more room if a row overflows.  ``same_set`` excludes ``j == i``;
    ``half`` (same set only) keeps each pair once, as j > i.  ``reuse``: a list this
    one replaces; its index buffer is overwritten if it is large enough (saves
    allocating and page-faulting tens of MB at every rebuild).  ``expected``: an
    estimate of each query's neighbour count (the last build's, say), used only to
    split the work evenly between threads (a half list's last rows are the
    shortest); by default the split is by particle count.
    """
    nq = query_pos.shape[0]
    # cells to scan on each side, per axis (a thin non-periodic axis has one short cell)
    reach = np.ceil(cutoff / grid.cell_size - 1e-12).astype(np.int64)
    occupied = _occupied_cells(query_start)
    counts = np.empty(nq, dtype=np.int64)
    if not same_set:
        # skip the query cells out of reach of every candidate on a non-periodic axis
        # (most of a droplet, for the solid of a flat plate): their windows hold no
        # candidate, so the lists are the same
        counts[:] = 0
        occupied = occupied[_within_reach(occupied, cand_pos, grid, reach)]
    weight = query_start[occupied + 1] - query_start[occupied]
    if expected is not None:
        # each query costs its window's row visits (~ ROW_COST candidates) plus its
        # candidates, which scale with its neighbours
        work = np.concatenate(([0], np.cumsum(expected)))
        weight = ROW_COST * weight + work[query_start[occupied + 1]] - work[query_start[occupied]]
    parts = balanced_parts(weight, SCAN_PARTS)
    if capacity is None:
        capacity = 64
    while True:
        start = np.arange(nq, dtype=np.int64) * capacity
        if reuse is not None and reuse.index.size >= nq * capacity:
            out = reuse.index
        else:
            out = np.empty(nq * capacity, dtype=np.int32)
        mode = HALF if half else (NOT_SELF if same_set else ALL_PAIRS)
        _scan(query_pos, occupied, parts, query_start, cand_pos, cand_start, mode, grid.dims,
              grid.periodic, grid.box_length, reach, grid.lower, grid.cell_size, cutoff,
              capacity, counts, out)
        largest = int(counts.max()) if nq else 0
        # a full row (count == capacity) may have had its last neighbour overwritten
        # by a later rejected candidate (the append writes every candidate): retry
        if largest < capacity:
            return NeighbourList(start, counts, out, capacity)
        capacity = int(largest * 1.25) + 8


@njit(cache=True)
def _transpose(start, count, index, n_cand):
    counts = np.zeros(n_cand, dtype=np.int64)
    for i in range(start.shape[0]):
        for k in range(start[i], start[i] + count[i]):
            counts[index[k]] += 1
    active = np.flatnonzero(counts)
    row = np.full(n_cand, -1, dtype=np.int64)
    t_start = np.empty(active.shape[0], dtype=np.int64)
    t_count = np.zeros(active.shape[0], dtype=np.int64)
    total = 0
    for a in range(active.shape[0]):
        row[active[a]] = a
        t_start[a] = total
        total += counts[active[a]]
    t_index = np.empty(total, dtype=np.int32)
    for i in range(start.shape[0]):          # ascending query index within every row
        for k in range(start[i], start[i] + count[i]):
            a = row[index[k]]
            t_index[t_start[a] + t_count[a]] = i
            t_count[a] += 1
    return active, t_start, t_count, t_index


def transpose(nl: NeighbourList, n_candidates: int):
    """The reverse relation of a Verlet list: for every candidate that appears in some
    row (``active``, ascending), the queries listing it, in ascending order.  Returns
    ``(active, NeighbourList)``; rows are packed (capacity = longest row)."""
    active, start, count, index = _transpose(nl.start, nl.count, nl.index, n_candidates)
    return active, NeighbourList(start, count, index, int(count.max()) if count.size else 0)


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
