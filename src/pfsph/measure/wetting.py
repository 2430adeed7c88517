"""Cassie / Wenzel / Cassie-Wenzel classification from particle data (paper §V, Fig. 6).

The paper judges the state by eye; here it is measured.  Everything is derived from
the particles alone (works on pfsph and LAMMPS output and on any roughness):

1. The solid is cut into lattice columns (x, z); each column's top solid particle
   gives the local surface, the highest one the top of the roughness.
2. The *contact area* is the convex hull, in (x, z), of the droplet particles no more
   than 1.5 dx above the top of the roughness (its lowest layer, resting on the tops,
   plus any liquid in the depressions).
3. The *depressions under the contact area* are the empty lattice sites between each
   column's top solid particle and the top of the roughness, for the columns inside
   the contact area.
4. A site holds liquid when a droplet particle lies within ``wet_distance`` (default
   0.8 dx: a liquid compressed to 1300 kg/m^3 has spacing 0.92 dx, so every site
   inside it has a particle closer than that, while a site one spacing below a
   liquid layer does not).
5. The wet fraction phi = wet sites / sites gives the state: Cassie for
   phi < ``cassie_below`` (0.25), Wenzel for phi >= ``wenzel_above`` (0.75),
   Cassie-Wenzel in between (the depressions partly filled).
6. How deep the liquid goes, column by column (the shape phi alone does not give: on
   a pit only a few dx deep, a Cassie meniscus that sags a fraction of dx already
   wets the mouth layer, level with the block tops, which is 1 / n of the sites):
   ``reach`` is the median over the depression columns under the contact area of the
   fraction of the column's depth that is wet from the mouth down to its deepest wet
   site (0: dry, 1 / n: the mouth layer only, 1: down to the floor), ``floor_fraction``
   the fraction of those columns whose lowest site, on the floor, is wet.
7. Where under the droplet the liquid is: ``ring_wet_fraction`` is phi in ``rings``
   rings of equal width around the droplet's centre (x, z), out to the equivalent
   radius of the contact area, sqrt(columns dx^2 / pi); columns beyond it (a contact
   area that is not round) count in the outer ring.  Ring 1 is the centre; NaN for a
   ring with no depression site; empty without contact or without depressions.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import Delaunay, cKDTree

#: rings of :attr:`WettingState.ring_wet_fraction` by default (module doc, 7)
RINGS = 4

CASSIE, WENZEL, CASSIE_WENZEL, NO_DEPRESSION, NO_CONTACT = (
    "Cassie", "Wenzel", "Cassie-Wenzel", "no depression under the droplet", "no contact")


@dataclass
class WettingState:
    state: str
    wet_fraction: float          # phi: wet / all depression sites under the contact area
    depression_sites: int        # lattice sites in the depressions under the contact area
    wet_sites: int
    contact_columns: int         # lattice columns inside the contact area
    roughness_top: float         # y of the highest solid particle layer (m)
    reach: float = 0.0           # median wet depth fraction, mouth down (module doc, 6)
    floor_fraction: float = 0.0  # depression columns wet on their floor
    ring_wet_fraction: tuple = ()  # phi in rings around the centre, centre first (doc, 7)
    contact_radius: float = 0.0  # equivalent radius of the contact area, sqrt(columns dx^2 / pi)


def ring_index(r, radius, rings):
    """Ring (0 = centre) of points at distance ``r`` from the centre in ``rings`` rings
    of equal width out to ``radius``; points beyond it fall in the outer ring."""
    return np.minimum((np.asarray(r) / radius * rings).astype(np.int64), rings - 1)


def solid_columns(solid_positions: np.ndarray, lattice_spacing: float):
    """(ix, iz) lattice column indices and the top solid y of every column."""
    dx = lattice_spacing
    ij = np.round(solid_positions[:, [0, 2]] / dx).astype(np.int64)
    keys, inverse = np.unique(ij, axis=0, return_inverse=True)
    inverse = inverse.ravel()
    tops = np.full(len(keys), -np.inf)
    np.maximum.at(tops, inverse, solid_positions[:, 1])
    return keys, tops


def classify_wetting(droplet_positions: np.ndarray, solid_positions: np.ndarray,
                     lattice_spacing: float, *, wet_distance: float | None = None,
                     cassie_below: float = 0.25, wenzel_above: float = 0.75,
                     rings: int = RINGS) -> WettingState:
    """State of a droplet (its particles' positions) on a rough solid (see module doc)."""
    if not 0 <= cassie_below <= wenzel_above <= 1:
        raise ValueError("need 0 <= cassie_below <= wenzel_above <= 1")
    if rings < 0:
        raise ValueError(f"rings = {rings}: must be >= 0")
    dx = lattice_spacing
    wet_distance = 0.8 * dx if wet_distance is None else wet_distance
    keys, tops = solid_columns(solid_positions, dx)
    top = float(tops.max())
    drop = np.asarray(droplet_positions, float)
    band = drop[drop[:, 1] <= top + 1.5 * dx]
    if len(band) < 3:
        return WettingState(NO_CONTACT, 0.0, 0, 0, 0, top)
    xz = band[:, [0, 2]]
    try:
        hull = Delaunay(xz)
        in_area = hull.find_simplex(keys * dx) >= 0
    except Exception:                 # degenerate (collinear) band: no area
        return WettingState(NO_CONTACT, 0.0, 0, 0, 0, top)
    cols, col_tops = keys[in_area], tops[in_area]
    area_radius = dx * np.sqrt(len(cols) / np.pi)
    n_sites = np.rint((top - col_tops) / dx).astype(np.int64)
    total = int(n_sites.sum())
    if total == 0:
        return WettingState(NO_DEPRESSION, 0.0, 0, 0, int(in_area.sum()), top,
                            contact_radius=float(area_radius))
    col_index = np.repeat(np.arange(len(cols)), n_sites)
    # layer k = 1..n above the column's top particle
    first = np.repeat(np.cumsum(n_sites) - n_sites, n_sites)
    k = np.arange(total) - first + 1
    sites = np.column_stack([cols[col_index, 0] * dx, col_tops[col_index] + k * dx,
                             cols[col_index, 1] * dx])
    d, _ = cKDTree(drop).query(sites, k=1, distance_upper_bound=wet_distance)
    is_wet = d < wet_distance
    wet = int(np.count_nonzero(is_wet))
    phi = wet / total
    state = CASSIE if phi < cassie_below else WENZEL if phi >= wenzel_above else CASSIE_WENZEL
    # per column: the deepest wet site (smallest k) and whether the floor site k = 1 is wet
    lowest = np.full(len(cols), np.iinfo(np.int64).max)
    np.minimum.at(lowest, col_index[is_wet], k[is_wet])
    deep = n_sites > 0
    reached = np.where(lowest <= n_sites, n_sites - lowest + 1, 0)[deep] / n_sites[deep]
    floor = lowest[deep] == 1
    ring_phi = ()
    if rings:
        # phi by ring around the droplet's centre, out to the contact area's equivalent radius
        r = np.hypot(cols[:, 0] * dx - drop[:, 0].mean(), cols[:, 1] * dx - drop[:, 2].mean())
        ring = ring_index(r, area_radius, rings)[col_index]
        ring_sites = np.bincount(ring, minlength=rings)
        ring_wet = np.bincount(ring[is_wet], minlength=rings)
        ring_phi = tuple(float(v) for v in
                         np.where(ring_sites > 0, ring_wet / np.maximum(ring_sites, 1), np.nan))
    return WettingState(state, phi, total, wet, int(in_area.sum()), top,
                        float(np.median(reached)), float(np.mean(floor)), ring_phi,
                        float(area_radius))
