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


def _spline_tail_integral(r, support) -> np.ndarray:
    """Psi(r; H) = int_r^H psi(r'; H) dr' of the un-normalised cubic spline psi of
    Eq. 12 (peak 1, support H), analytically:

        q >= 1:        0
        1/2 <= q < 1:  H (1 - q)^4 / 2
        q < 1/2:       H [3/8 - (q - 2 q^3 + 3/2 q^4)]

    (int_0^1 psi dq = 3/8; both branches equal H/32 at q = 1/2).
    """
    q = np.asarray(r, dtype=np.float64) / support
    inner = 0.375 - (q - 2.0 * q**3 + 1.5 * q**4)
    outer = 0.5 * (1.0 - q) ** 4
    return support * np.where(q < 0.5, inner, np.where(q < 1.0, outer, 0.0))


def pair_energy_curve(r, support_radius, strength, ratio) -> np.ndarray:
    """E(r) = int_r^h F(r') dr' of the PF-SPH pair force F = s [A psi(r; h/2) - psi(r; h)]
    (joules), so that F = -dE/dr and E(h) = 0.  Analytic integral of the piecewise
    cubic, consistent with :func:`pair_force_curve`; the energy column of LAMMPS tables
    (:mod:`pfsph.lammps.deck`) and the energy budget of tests/test_energy.py."""
    return strength * (ratio * _spline_tail_integral(r, 0.5 * support_radius)
                       - _spline_tail_integral(r, support_radius))


# ---------------------------------------------------------------- tabulated F (LAMMPS)
# ``[model] pair_force = "table"`` evaluates F exactly as LAMMPS' ``pair_style table
# linear N`` does with a table written in its ``RSQ`` format with N points (then
# LAMMPS uses the file values unchanged, ``match`` in src/pair_table.cpp): N nodes
# evenly spaced in r^2 from r_in^2 to h^2, node values F(r_k)/r_k, and linear
# interpolation in r^2 between them.  pfsph's LAMMPS export writes the same nodes.

class PairTable:
    """Nodes of the tabulated pair force of one pair kind (fluid-fluid or solid-fluid).

    ``radius`` (m) and ``force`` (N) are the file rows; ``rsq``, ``force_over_r``
    and ``delta_force_over_r`` the arrays LAMMPS builds from them; ``inner_sq`` and
    ``inv_delta`` its bin constants (bins of width delta in r^2)."""

    def __init__(self, support_radius, strength, ratio, n_points, inner_radius):
        n = int(n_points)
        if n < 2:
            raise ValueError("a pair table needs at least 2 points")
        if not 0.0 < inner_radius < support_radius:
            raise ValueError("the table's inner radius must lie in (0, support_radius)")
        self.n_points = n
        self.inner_radius = float(inner_radius)
        self.support_radius = float(support_radius)
        self.inner_sq = self.inner_radius * self.inner_radius
        delta = (self.support_radius * self.support_radius - self.inner_sq) / (n - 1)
        if delta < 1e-12 * self.support_radius * self.support_radius:
            # table_force_over_r(within=True) relies on bins much wider than the rounding of r^2
            raise ValueError(f"the table's bins are too narrow ({delta:.3g} m^2 < 1e-12 h^2): "
                             "use a smaller inner radius or fewer points")
        self.inv_delta = 1.0 / delta
        self.rsq = self.inner_sq + np.arange(n) * delta
        self.radius = np.sqrt(self.rsq)
        self.force = pair_force_curve(self.radius, support_radius, strength, ratio)
        self.force_over_r = self.force / self.radius
        self.delta_force_over_r = np.append(np.diff(self.force_over_r), 0.0)

    @property
    def rows(self) -> np.ndarray:
        """(N, 4) lookup rows (r^2_k, F/r at node k, increment to node k + 1, 0): the
        three numbers one lookup needs in one 32-byte row (one cache line)."""
        rows = np.zeros((self.n_points, 4))
        rows[:, 0] = self.rsq
        rows[:, 1] = self.force_over_r
        rows[:, 2] = self.delta_force_over_r
        return rows


@njit(cache=True, inline="always")
def table_force_over_r(r2, rows, inner_sq, inv_delta, within=False):
    """F(r)/r at r^2 = ``r2`` from the lookup ``rows`` of a :class:`PairTable`
    (LAMMPS' linear lookup).  Below the inner radius, where LAMMPS stops with "Pair
    distance < table inner cutoff", the first bin is extrapolated linearly; beyond
    h the last bin is.  ``within``: the caller guarantees 0 < r2 < h^2 (pairs that
    interact, NaN excluded); then k <= N - 1, a valid row (whose increment is 0),
    and the upper clamp is left out (5 % of the force loop)."""
    k = max(int((r2 - inner_sq) * inv_delta), 0)
    if not within:
        k = min(k, rows.shape[0] - 2)
    return rows[k, 1] + (r2 - rows[k, 0]) * inv_delta * rows[k, 2]


# ---------------------------------------------------------------- cohesive pressure
def cohesive_pressure(number_density, support_radius, strength, ratio):
    """Virial pressure of the pair forces alone in a uniform fluid (Pa; < 0 when the
    forces are cohesive): the pair-force part of Eq. 19 for a pair distribution
    g(r) = 1,

        P_F = (2 pi / 3) n^2 int_0^h F(r) r^3 dr,

    with F of Eq. 11.  Eq. 11 is piecewise cubic in r with breaks at h/4, h/2, so a
    5-point Gauss-Legendre rule on each piece is exact.  At fixed h/dx, P_F ~ s n^2 h^4
    while sigma ~ s n^2 h^5 (SPEC.md §1): holding sigma while refining dx makes the
    cohesive pressure grow as 1/dx."""
    h = float(support_radius)
    nodes, weights = np.polynomial.legendre.leggauss(5)
    total = 0.0
    for a, b in ((0.0, 0.25 * h), (0.25 * h, 0.5 * h), (0.5 * h, h)):
        r = 0.5 * (b - a) * nodes + 0.5 * (a + b)
        total += 0.5 * (b - a) * float(np.sum(weights * pair_force_curve(r, h, strength, ratio) * r**3))
    return 2.0 * np.pi / 3.0 * float(number_density) ** 2 * total
