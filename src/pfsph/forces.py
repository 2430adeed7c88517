"""The PF-SPH pairwise interaction force (paper Eq. 11-12, corrected in SPEC.md §1).

F_ij = s_ij [A_ij psi(r_ij; h/2) - psi(r_ij; h)] e_ij, with e_ij = (r_i - r_j)/r_ij,
so positive F is repulsive.  psi is the un-normalised cubic spline with peak 1 and
support H, q = r/H:

    psi = 1 - 6 q^2 + 6 q^3      for q < 1/2
    psi = 2 (1 - q)^3            for 1/2 <= q < 1
    psi = 0                      for q >= 1

(the paper prints the same polynomials in the variable 2r/H with break points in r/H,
which reads as discontinuous).  s_ij, A_ij are the fluid-fluid values when j is
fluid and the solid-fluid values when j is solid.
"""
from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True, inline="always")
def spline_shape(r, support):
    """psi(r; H) of Eq. 12 (dimensionless, psi(0) = 1, psi = 0 for r >= H)."""
    q = r / support
    if q >= 1.0:
        return 0.0
    if q < 0.5:
        return 1.0 - 6.0 * q * q + 6.0 * q * q * q
    omq = 1.0 - q
    return 2.0 * omq * omq * omq


@njit(cache=True, inline="always")
def pair_force_magnitude(r, support_radius, strength, ratio):
    """Scalar F(r) = s [A psi(r; h/2) - psi(r; h)] in newtons (Eq. 11), > 0 repulsive."""
    return strength * (ratio * spline_shape(r, 0.5 * support_radius)
                       - spline_shape(r, support_radius))


def spline_shape_array(r, support):
    """Vectorised psi(r; H) of Eq. 12 (NumPy), for tables, plots and tests."""
    q = np.asarray(r, dtype=np.float64) / support
    inner = 1.0 - 6.0 * q**2 + 6.0 * q**3
    outer = 2.0 * (1.0 - q) ** 3
    return np.where(q < 0.5, inner, np.where(q < 1.0, outer, 0.0))


def pair_force_curve(r, support_radius, strength, ratio):
    """Vectorised F(r) = s [A psi(r; h/2) - psi(r; h)] (Eq. 11) for tables (LAMMPS
    export), plots and tests."""
    return strength * (ratio * spline_shape_array(r, 0.5 * support_radius)
                       - spline_shape_array(r, support_radius))
