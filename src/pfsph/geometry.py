"""Geometry builders: bodies as particles on a simple cubic lattice of spacing dx.

All bodies share one lattice, x = origin + i dx (the paper's initial condition and
LAMMPS' ``lattice sc``), so fluid and solid particles never overlap by accident.
Intervals are closed, as LAMMPS' ``region block`` and ``region sphere``; on periodic
axes positions are wrapped into the domain and duplicates removed.
"""
from __future__ import annotations

import numpy as np

_EPS = 1e-9  # relative tolerance, in lattice spacings


def lattice_points(lower, upper, dx, origin=(0.0, 0.0, 0.0)) -> np.ndarray:
    """Lattice points origin + i dx inside the closed box [lower, upper], shape (n, 3)."""
    lower = np.asarray(lower, float)
    upper = np.asarray(upper, float)
    origin = np.asarray(origin, float)
    axes = []
    for a in range(3):
        i0 = int(np.ceil((lower[a] - origin[a]) / dx - _EPS))
        i1 = int(np.floor((upper[a] - origin[a]) / dx + _EPS))
        axes.append(origin[a] + dx * np.arange(i0, i1 + 1, dtype=np.float64))
    gx, gy, gz = np.meshgrid(*axes, indexing="ij")
    return np.column_stack([gx.ravel(), gy.ravel(), gz.ravel()])


def fluid_sphere(centre, radius, dx, origin=(0.0, 0.0, 0.0)) -> np.ndarray:
    """Lattice points with |r - centre| <= radius."""
    centre = np.asarray(centre, float)
    pts = lattice_points(centre - radius, centre + radius, dx, origin)
    r2 = np.sum((pts - centre) ** 2, axis=1)
    return pts[r2 <= (radius + _EPS * dx) ** 2]


def fluid_box(lower, upper, dx, origin=(0.0, 0.0, 0.0)) -> np.ndarray:
    """Lattice points in the closed box [lower, upper]."""
    return lattice_points(lower, upper, dx, origin)


def solid_plate(x_range, z_range, top, thickness, dx, origin=(0.0, 0.0, 0.0)) -> np.ndarray:
    """Flat plate: lattice points with x in x_range, z in z_range, top - thickness <= y <= top."""
    lower = (x_range[0], top - thickness, z_range[0])
    upper = (x_range[1], top, z_range[1])
    return lattice_points(lower, upper, dx, origin)


def wrap_periodic(pos, lower, upper, periodic, dx) -> np.ndarray:
    """Wrap positions into [lower, upper) on periodic axes and drop duplicates
    (a closed interval spanning the whole period yields both ends)."""
    pos = np.array(pos, dtype=np.float64, copy=True)
    lower = np.asarray(lower, float)
    length = np.asarray(upper, float) - lower
    for a in range(3):
        if periodic[a]:
            pos[:, a] = lower[a] + np.mod(pos[:, a] - lower[a], length[a])
            near_top = pos[:, a] > lower[a] + length[a] - _EPS * dx
            pos[near_top, a] = lower[a]
    if not any(periodic):
        return pos
    keys = np.round(pos / (dx * 1e-3)).astype(np.int64)
    _, first = np.unique(keys, axis=0, return_index=True)
    return pos[np.sort(first)]
