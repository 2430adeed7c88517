"""Exact staleness test of Verlet lists (:func:`missed_pair`).

The lists of :mod:`pfsph.neighbours` hold every pair within ``support_radius +
skin`` at their build.  When the two largest displacements since then add up to
more than the skin, a pair within the support radius may be missing; this module
decides whether one is, from the particles that moved more than half the skin
(:meth:`pfsph.simulation.Simulation._lists_stale`).
"""
from __future__ import annotations

import numpy as np
from numba import njit

from .neighbours import wrap


@njit(cache=True, inline="always")
def _cell_of(x, lower, cell_size, n):
    c = int(np.floor((x - lower) / cell_size))
    return min(max(c, 0), n - 1)


@njit(cache=True, inline="always")
def _came_within(xi, yi, zi, rx, ry, rz, now, then, j, h2, listed_cutoff2, length, inv_length):
    """Particle j (at ``now[j]``, built at ``then[j]``) is within h of the point (xi, yi,
    zi) while its build distance to (rx, ry, rz) was at or above the list cutoff."""
    dx = wrap(xi - now[j, 0], length[0], inv_length[0])
    dy = wrap(yi - now[j, 1], length[1], inv_length[1])
    dz = wrap(zi - now[j, 2], length[2], inv_length[2])
    if dx * dx + dy * dy + dz * dz >= h2:
        return False
    bx = wrap(rx - then[j, 0], length[0], inv_length[0])
    by = wrap(ry - then[j, 1], length[1], inv_length[1])
    bz = wrap(rz - then[j, 2], length[2], inv_length[2])
    return bx * bx + by * by + bz * bz >= listed_cutoff2


@njit(cache=True)
def missed_pair(suspects, suspect_mask, fluid_pos, ref_pos, ref_start, solid_pos, solid_start,
                check_solid, lower, cell_size, dims, periodic, length, inv_length, support_radius,
                half_skin, listed_cutoff2):
    """True if some pair within the support radius is missing from Verlet lists built
    at ``ref_pos`` with cutoff h + skin (``listed_cutoff2`` a hair under its square).

    A pair the lists lack was at least h + skin apart at the build; it is within h now
    only if the two displacements since then add up to more than the skin, so one of
    them moved more than skin/2.  ``suspects`` are those particles
    (``suspect_mask`` marks them).  For every suspect i:

    * fluid j that moved at most skin/2 are within h + skin/2 of i's position now at
      their build positions: they are found in the cells of the build grid
      (``ref_start``), and each is tested at the current positions;
    * suspect j are tested against every other suspect;
    * solid s (static; when i moved more than the skin: ``check_solid``, one entry
      per suspect, in the order of ``suspects``) are found in the solid cells within h.

    A pair within h now whose build distance is at or above the list cutoff means the
    lists are stale.  The test is exact: where it says False, every pair closer than
    h is in the lists (the criterion of "two largest displacements > skin" is only
    sufficient).  A periodic window wider than its axis would visit cells twice,
    which is harmless (and :func:`make_grid`'s check rules it out)."""
    h2 = support_radius * support_radius
    nx, ny, nz = dims[0], dims[1], dims[2]
    n_dims = (nx, ny, nz)
    lo = np.empty(3, dtype=np.int64)
    hi = np.empty(3, dtype=np.int64)
    for a_s in range(suspects.shape[0]):
        i = suspects[a_s]
        xi, yi, zi = fluid_pos[i, 0], fluid_pos[i, 1], fluid_pos[i, 2]
        rx, ry, rz = ref_pos[i, 0], ref_pos[i, 1], ref_pos[i, 2]
        for other in range(2):           # 0: fluid build cells, 1: solid cells
            if other == 1 and not check_solid[a_s]:
                continue
            radius = support_radius + (half_skin if other == 0 else 0.0)
            cand = ref_pos if other == 0 else solid_pos      # where they were at the build
            now = fluid_pos if other == 0 else solid_pos     # and where they are
            start = ref_start if other == 0 else solid_start
            centre = (xi, yi, zi)
            for a in range(3):
                c = _cell_of(centre[a], lower[a], cell_size[a], n_dims[a])
                reach = int(np.ceil(radius / cell_size[a] - 1e-12))
                if periodic[a]:
                    lo[a], hi[a] = c - reach, c + reach
                else:
                    lo[a], hi[a] = max(c - reach, 0), min(c + reach, n_dims[a] - 1)
            for z in range(lo[2], hi[2] + 1):
                zc = z % nz
                for y in range(lo[1], hi[1] + 1):
                    yc = y % ny
                    for x in range(lo[0], hi[0] + 1):
                        cell = x % nx + nx * (yc + ny * zc)
                        for j in range(start[cell], start[cell + 1]):
                            if other == 0 and (j == i or suspect_mask[j]):
                                continue
                            if _came_within(xi, yi, zi, rx, ry, rz, now, cand, j, h2,
                                            listed_cutoff2, length, inv_length):
                                return True
        for b_s in range(a_s + 1, suspects.shape[0]):
            if _came_within(xi, yi, zi, rx, ry, rz, fluid_pos, ref_pos, suspects[b_s], h2,
                            listed_cutoff2, length, inv_length):
                return True
    return False
