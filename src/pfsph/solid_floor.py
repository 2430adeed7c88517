"""The ``"floored"`` solid density mode: summation (Eq. 13) with no solid particle's
solid-solid part below that of a flat wall's particle at the same depth.

Why.  With the summed solid density (``"summation"``, LAMMPS' ``sph/rhosum``) an
uncovered solid particle has rho < rho0 and so P < 0 (Eq. 14), and its pressure term
P_s / rho_s^2 in Eq. 9 pulls liquid toward it.  On the flat plate where s_sf is
calibrated (Table I) a top-layer particle has rho = 0.72 rho0 (Wendland C2,
h = 3.42 dx); on roughness of a few dx the block edges and corners have far fewer solid
neighbours (0.37 rho0 at a corner of the fine dual-rectangular blocks), pull several
times harder, and make the edges stickier than the flat wall: the microscopic angle is
then no longer the calibrated theta_0 along the whole surface, which Eq. 30 and the
Cassie / Wenzel pictures assume.  This mode raises each solid particle's constant
solid-solid part to at least the flat wall's value at its depth, so that edges pull
no harder than a flat wall.  A flat plate at least 2 floor(h/dx) + 1 layers thick keeps
its summed values away from its own edges; in a thinner one (Table I's and the rough
bases' 5 layers) the middle layer, which misses sites below the bottom face, is raised
too, by about 1e-4 of its value.  The Table I calibration thus nearly carries over
(measured: docs/validation.md, "Solid density, Table I").

Depth.  Each solid particle's depth layer n (0 = the surface layer) is
floor(d / dx) - 1, with d the distance from its lattice site to the nearest lattice
site not occupied by solid (:func:`scipy.ndimage.distance_transform_edt` on the
occupancy grid, wrapped across periodic sides; found per rigid body, as a wall moving
past another is not on its lattice): d = dx for a flat top layer, 2 dx for the layer
below.  The flat value of layer n, :func:`flat_wall_layer_densities`, is the lattice
sum of m W over a half-space of sites whose top layer lies n dx above the particle.
An open side counts as empty, and a periodic axis whose length is not a whole number
of spacings is treated as open: a depth can then only come out too small, which lowers the floor
there; the floor never raises a density above the flat wall's value.

This is a pfsph model option, not the paper's (which is silent on the solid density;
see the README, "Model").
"""
from __future__ import annotations

import numpy as np
from scipy import ndimage

from .case import CaseError
from .kernels import kernel_value

LATTICE_TOLERANCE = 1e-6        # of dx: how far a solid particle may sit off the lattice


def flat_wall_layer_densities(lattice_spacing, support_radius, kernel, particle_mass):
    """rho (kg/m^3) of the solid-solid sum (Eq. 13, self included) of a particle in
    depth layer n = 0, 1, ... of a flat half-space of solid on the cubic lattice, up to
    the first layer deeper than the support radius (whose value is the bulk sum)."""
    reach = int(np.floor(support_radius / lattice_spacing))
    g = np.arange(-reach, reach + 1)
    i, j, k = np.meshgrid(g, g, g, indexing="ij")
    r = lattice_spacing * np.sqrt(i * i + j * j + k * k)
    inside = r < support_radius
    w = np.vectorize(lambda x: kernel_value(float(x), support_radius, kernel))(r[inside])
    rows = j[inside]              # offset along the wall normal, + toward the surface
    return np.array([particle_mass * w[rows <= n].sum() for n in range(reach + 2)])


def depth_layers(solid_positions, lattice_spacing, periodic_lengths=(None, None, None), reach=6):
    """Depth layer of each solid particle (see module doc).  ``periodic_lengths``: the
    box length (m) of each periodic axis, None for the others; an axis whose length is
    a whole number of spacings is wrapped, another one treated as open (which can only
    make depths too small); depths are exact up to ``reach`` sites across a periodic
    seam (deeper ones may come out smaller).  Raises CaseError when the particles are
    not on one cubic lattice of spacing ``lattice_spacing`` or two share a site."""
    pos = np.asarray(solid_positions, dtype=np.float64)
    if len(pos) == 0:
        return np.zeros(0, dtype=np.int64)
    scaled = (pos - pos[0]) / lattice_spacing
    sites = np.rint(scaled)
    off = np.abs(scaled - sites).max(axis=1)
    worst = int(np.argmax(off))
    if off[worst] > LATTICE_TOLERANCE:
        raise CaseError(f"solid_density = 'floored': needs the solid particles on one cubic lattice "
                        f"of spacing lattice_spacing = {lattice_spacing:g} m; solid particle "
                        f"{worst} is {off[worst]:.3g} dx off it")
    sites = sites.astype(np.int64)
    period = [None] * 3
    for a, length in enumerate(periodic_lengths):
        if length is not None:
            n = length / lattice_spacing
            if abs(n - round(n)) < LATTICE_TOLERANCE * max(1.0, n) and round(n) >= 1:
                period[a] = int(round(n))
    shape, reps = [], []
    for a in range(3):
        if period[a] is None:                          # open: one empty layer around
            sites[:, a] -= sites[:, a].min() - 1
            shape.append(int(sites[:, a].max()) + 2)
            reps.append(1)
        else:                                          # wrapped onto one period
            sites[:, a] %= period[a]
            shape.append(period[a])
            reps.append(2 * int(np.ceil(reach / period[a])) + 1)
    occupied = np.zeros(shape, dtype=bool)
    occupied[tuple(sites.T)] = True
    if int(occupied.sum()) != len(pos):
        raise CaseError("solid_density = 'floored': two solid particles share a lattice site")
    # periodic axes: tile enough copies that every distance up to ``reach`` sites is
    # seen across the seam, and read the middle copy
    distance = ndimage.distance_transform_edt(np.tile(occupied, reps))
    middle = tuple(sites[:, a] + (reps[a] // 2) * shape[a] for a in range(3))
    return np.floor(distance[middle] + 1e-9).astype(np.int64) - 1


def floored_solid_part(solid_part, solid_positions, lattice_spacing, support_radius, kernel,
                       particle_mass, groups=None, periodic_lengths=(None, None, None)):
    """The constant solid-solid density part with each particle raised to at least the
    flat wall's value at its depth layer (deeper than the table: the bulk value).
    ``groups``: a label per particle (e.g. one per rigid body: a wall that moves past a
    static one is on its own lattice); depths are found within each group."""
    flat = flat_wall_layer_densities(lattice_spacing, support_radius, kernel, particle_mass)
    pos = np.asarray(solid_positions, dtype=np.float64)
    layer = np.empty(len(pos), dtype=np.int64)
    labels = np.zeros(len(pos), dtype=np.int64) if groups is None else np.asarray(groups)
    for g in np.unique(labels):
        members = np.flatnonzero(labels == g)
        layer[members] = depth_layers(pos[members], lattice_spacing, periodic_lengths,
                                      reach=len(flat) + 1)
    layer = np.minimum(layer, len(flat) - 1)
    return np.maximum(np.asarray(solid_part, dtype=np.float64), flat[layer])
