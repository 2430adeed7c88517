"""Energy of the liquid's particles and the surface tension by the energy route.

Without solid, gravity and viscosity the model of Eq. 9 (summed density, Eq. 13;
symmetric pressure term) conserves

    E = sum_i m v_i^2 / 2 + sum_i m e(rho_i) + sum_{i<j} U(r_ij),

e(rho) = int_rho0^rho P / rho'^2 drho' the internal energy per unit mass of the EOS
(Eq. 14-15) and U(r) = int_r^h F(r') dr' the pair force's potential (Eq. 11-12,
:func:`pfsph.forces.pair_energy_curve`); tests/test_energy.py checks the integrator
against it.  Shared out per particle (half of each pair's U to either particle) it
gives each particle's energy, and a liquid's surface tension is the energy of its
surface particles above the bulk's per unit of area:

    sigma = (sum_i eps_i - N eps_bulk) / area,

eps_bulk the mean energy of the particles deep inside (a film's middle third, a
droplet's sphere within R_eq - 2h).  Unlike the mechanical routes (the virial
pressure of Eq. 19 over a region, Kirkwood-Buff across a film; :mod:`.virial`) it
does not depend on the particles' packing: a liquid at rest on particles holds static
stresses of first order in the packing's strain, its energy changes only to second
order.  On films and free droplets the energy route agrees to 2-3 % where the
mechanical ones scatter by 30 % (docs/validation.md, *Surface tension, by the energy
route*).
"""
from __future__ import annotations

import math

import numpy as np

from ..forces import pair_energy_curve


def internal_energy(rho, reference_density, sound_speed, eos_exponent):
    """e(rho) = int_rho0^rho P / rho'^2 drho' (J/kg) for P = c^2 rho0 / gamma
    [(rho/rho0)^gamma - 1] (Eq. 14-15)."""
    rho = np.asarray(rho, dtype=float)
    rho0, gamma = float(reference_density), float(eos_exponent)
    p0 = sound_speed**2 * rho0 / gamma
    if gamma == 1.0:
        return p0 / rho0 * np.log(rho / rho0) + p0 * (1.0 / rho - 1.0 / rho0)

    def antiderivative(x):
        return p0 * (x ** (gamma - 1.0) / ((gamma - 1.0) * rho0**gamma) + 1.0 / x)
    return antiderivative(rho) - antiderivative(rho0)


def particle_energy(sim) -> np.ndarray:
    """eps_i = m |v_i|^2 / 2 + m e(rho_i) + (1/2) sum_j U(r_ij) of every fluid particle of
    a :class:`pfsph.simulation.Simulation` without solid (its internal order; densities
    of its last right-hand-side evaluation); periodic axes as the simulation has them.
    Sums to the conserved E above."""
    if sim.n_solid:
        raise ValueError("particle_energy: the energy route is for liquid alone "
                         f"({sim.n_solid} solid particles given)")
    mat, forces = sim.case.material, sim.case.forces
    rows, cols = sim.ff.pairs()
    d = sim.fluid_pos[rows] - sim.fluid_pos[cols]
    d -= sim.length * np.rint(d * sim.inv_length)
    r = np.sqrt(np.einsum("ij,ij->i", d, d))
    near = r < sim.h
    u = pair_energy_curve(r[near], sim.h, forces.fluid_fluid_strength, forces.fluid_fluid_ratio)
    n = sim.n_fluid
    half = 0.5 * (np.bincount(rows[near], u, n) + np.bincount(cols[near], u, n))
    v = sim.fluid_vel
    return (0.5 * sim.mass * np.einsum("ij,ij->i", v, v)
            + sim.mass * internal_energy(sim.fluid_rho, mat.reference_density, mat.sound_speed,
                                         mat.eos_exponent)
            + half)


def film_surface_energy(sim, normal_axis=1) -> float:
    """sigma of a film periodic along the two axes other than ``normal_axis``: the
    excess of its particles' energy over N times the mean of its middle third (along
    ``normal_axis``), over its two surfaces' area."""
    tangential = [a for a in range(3) if a != normal_axis]
    if normal_axis not in (0, 1, 2) or not all(sim.periodic[a] for a in tangential):
        raise ValueError(f"normal_axis = {normal_axis!r}: a film's energy needs a box periodic "
                         "along the two other axes")
    eps = particle_energy(sim)
    y = sim.fluid_pos[:, normal_axis]
    lo, hi = np.percentile(y, (100 / 3, 200 / 3))
    middle = (y >= lo) & (y <= hi)
    area = float(np.prod([sim.length[a] for a in tangential]))
    return float(eps.sum() - eps.size * eps[middle].mean()) / (2.0 * area)


def droplet_surface_energy(sim, centre, radius, inner_radius=None) -> float:
    """sigma of a free droplet of equivalent radius ``radius`` centred at ``centre``:
    the excess of its particles' energy over N times the mean of those within
    ``inner_radius`` (default R_eq - 2h), over 4 pi R_eq^2."""
    inner = radius - 2.0 * sim.h if inner_radius is None else inner_radius
    if not inner > 0:
        raise ValueError(f"droplet of R_eq = {radius:g} m: too small for an interior "
                         f"(R_eq - 2h = {radius - 2.0 * sim.h:g} m)")
    eps = particle_energy(sim)
    d = sim.fluid_pos - np.asarray(centre)
    core = np.einsum("ij,ij->i", d, d) < inner * inner
    if np.count_nonzero(core) < 10:
        return math.nan
    return float(eps.sum() - eps.size * eps[core].mean()) / (4.0 * math.pi * radius**2)
