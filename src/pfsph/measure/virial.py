"""Total pressure inside a droplet from the virial (paper Eq. 19, prefactor corrected).

    P_T = 1/(3V) [ sum_i m |v_i|^2 + sum_i W_i ],   W_i = 1/2 sum_j r_ij . f_ij,

over the fluid particles within r_v = R_eq - h of the droplet centre, V = 4/3 pi r_v^3,
f_ij the force on i from j: SPH pressure, viscous and pair force (Eq. 9, 11).  Each
pair's virial is shared equally between its two particles.  For a uniform liquid at
rest without pair force this is the EOS pressure (the SPH estimate of
sum_j (m/rho) r_ij . grad W_ij = -3; tested), and for a droplet it is the pressure
jump of Young-Laplace, 2 sigma / R (Eq. 18).

:func:`slab_pressure` applies the same sum to the liquid in a slab, in rings around a
droplet's centre: the pressure over the pits of a rough surface while a droplet
lands (to set beside Eq. 30's p_c).  :func:`interior_pressure` applies it to a sphere
deep inside a free droplet, where the stress is isotropic.

The per-particle sums are tensors (:func:`particle_virial_tensor`), so that the
pressure's normal and tangential parts can be told apart: near a free surface they
differ (that difference is the surface tension), and the trace over a region that
reaches into the surface layer mixes the interface's tension into the pressure.
:func:`kirkwood_buff_tension` integrates that difference across a planar film, a
measure of sigma that needs no region at all (Kirkwood & Buff, J. Chem. Phys. 17,
338 (1949)).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from ..kernels import gradient_factor
from ..physics import _any_periodic, _pair_coefficients, _separation, table_rows
from .wetting import ring_index


@njit(cache=True)
def _particle_virial(fluid_pos, fluid_vel, fluid_inv_rho, fluid_q, solid_pos, solid_inv_rho,
                     solid_q, ff_start, ff_count, ff_nb, fs_start, fs_count, fs_nb, mass, h,
                     kernel, viscosity, ff_strength, ff_ratio, sf_strength, sf_ratio,
                     pair_tables, table_consts, length, inv_length, region, both_inside):
    """W_i,ab = 1/2 sum_j (r_ij)_a (f_ij)_b for every fluid particle, shape (n, 3, 3)
    (same pair terms as physics.fluid_acceleration, times the mass; its trace is the
    scalar W_i of Eq. 19); with ``both_inside`` only pairs whose two particles both
    lie in ``region`` count."""
    n = fluid_pos.shape[0]
    out = np.zeros((n, 3, 3))
    d = np.zeros(3)
    f = np.zeros(3)
    h2 = h * h
    inv_h = 1.0 / h
    grad = gradient_factor(h, kernel)
    inv_mass = 1.0 / mass
    pres = -mass * grad
    visc0 = 2.0 * viscosity * mass * grad
    periodic_any = _any_periodic(inv_length)
    tabulated, ff_table, sf_table = table_rows(pair_tables)
    for i in range(n):
        xi, yi, zi = fluid_pos[i, 0], fluid_pos[i, 1], fluid_pos[i, 2]
        vxi, vyi, vzi = fluid_vel[i, 0], fluid_vel[i, 1], fluid_vel[i, 2]
        visc_i = visc0 * fluid_inv_rho[i]
        for k in range(ff_start[i], ff_start[i] + ff_count[i]):
            j = np.uint64(ff_nb[k])
            if both_inside and not (region[i] and region[j]):
                continue
            dx, dy, dz, r2 = _separation(xi, yi, zi, fluid_pos, j, length, inv_length, periodic_any)
            if r2 >= h2 or r2 == 0.0:
                continue
            radial, visc = _pair_coefficients(r2, inv_h, kernel, pres * (fluid_q[i] + fluid_q[j]),
                                              ff_strength, ff_ratio, inv_mass,
                                              visc_i * fluid_inv_rho[j], tabulated, ff_table,
                                              table_consts, False)
            d[0], d[1], d[2] = dx, dy, dz
            f[0] = mass * (radial * dx + visc * (vxi - fluid_vel[j, 0]))
            f[1] = mass * (radial * dy + visc * (vyi - fluid_vel[j, 1]))
            f[2] = mass * (radial * dz + visc * (vzi - fluid_vel[j, 2]))
            for a in range(3):
                for b in range(3):
                    w = 0.5 * d[a] * f[b]
                    out[i, a, b] += w
                    out[j, a, b] += w
        for k in range(fs_start[i], fs_start[i] + fs_count[i]):
            if both_inside:
                break
            j = np.uint64(fs_nb[k])
            dx, dy, dz, r2 = _separation(xi, yi, zi, solid_pos, j, length, inv_length, periodic_any)
            if r2 >= h2 or r2 == 0.0:
                continue
            radial, visc = _pair_coefficients(r2, inv_h, kernel, pres * (fluid_q[i] + solid_q[j]),
                                              sf_strength, sf_ratio, inv_mass,
                                              visc_i * solid_inv_rho[j], tabulated, sf_table,
                                              table_consts, False)
            d[0], d[1], d[2] = dx, dy, dz
            f[0] = mass * (radial * dx + visc * vxi)
            f[1] = mass * (radial * dy + visc * vyi)
            f[2] = mass * (radial * dz + visc * vzi)
            for a in range(3):
                for b in range(3):
                    out[i, a, b] += 0.5 * d[a] * f[b]
    return out


def particle_virial_tensor(sim, region=None, both_inside=False) -> np.ndarray:
    """W_i,ab = 1/2 sum_j (r_ij)_a (f_ij)_b of every fluid particle of a
    :class:`pfsph.simulation.Simulation`, shape (n_fluid, 3, 3), in its internal,
    cell-sorted order (``sim.fluid_id`` maps to particle ids), at the densities of its
    last right-hand-side evaluation and its current velocities.  Summed over a region
    and divided by its volume (with the kinetic m v_a v_b) it is the region's pressure
    tensor; its trace is :func:`particle_virial`'s W_i."""
    ff, fs = sim.ff, sim.fs
    return _particle_virial(sim.fluid_pos, sim.fluid_vel, sim.fluid_inv_rho, sim.fluid_q,
                            sim.solid_pos, sim.solid_inv_rho, sim.solid_q, ff.start, ff.count,
                            ff.index, fs.start, fs.count, fs.index, sim.mass, sim.h, sim.kernel,
                            sim.mu, *sim.ff_force, *sim.sf_force, sim.pair_tables,
                            sim.table_consts, sim.length, sim.inv_length,
                            np.ones(sim.n_fluid, dtype=np.bool_) if region is None else region,
                            both_inside)


def particle_virial(sim, region=None, both_inside=False) -> np.ndarray:
    """W_i = 1/2 sum_j r_ij . f_ij of every fluid particle (the trace of
    :func:`particle_virial_tensor`; same order and arguments)."""
    return np.trace(particle_virial_tensor(sim, region, both_inside), axis1=1, axis2=2)


@dataclass
class VirialPressure:
    pressure: float          # P_T (Pa)
    kinetic: float           # kinetic part (Pa)
    radius: float            # r_v (m)
    n_particles: int         # fluid particles inside r_v


def virial_pressure(sim, centre, radius, pairs="shared", virial=None) -> VirialPressure:
    """P_T of Eq. 19 over the fluid particles of ``sim`` within ``radius`` of ``centre``.

    ``pairs = "shared"`` (default): every pair of a particle inside counts, half to
    each particle (the local virial; a uniform liquid gives its EOS pressure).
    ``"both_inside"``: the paper's literal reading, "the double summation is performed
    over all particles within r_v": pairs reaching out of the sphere are left out.
    ``virial``: :func:`particle_virial` of ``sim`` already computed (used with
    ``"shared"`` only)."""
    if not radius > 0:
        raise ValueError(f"virial radius {radius:g} m must be positive (R_eq - h > 0)")
    if pairs not in ("shared", "both_inside"):
        raise ValueError(f"pairs = {pairs!r}: 'shared' or 'both_inside'")
    d = sim.fluid_pos - np.asarray(centre)
    inside = np.einsum("ij,ij->i", d, d) < radius * radius
    w = (np.asarray(virial) if virial is not None and pairs == "shared"
         else particle_virial(sim, inside, pairs == "both_inside"))
    v = sim.fluid_vel[inside]
    kinetic = sim.mass * float(np.einsum("ij,ij->", v, v))
    volume = 4.0 / 3.0 * math.pi * radius**3
    return VirialPressure((kinetic + float(w[inside].sum())) / (3.0 * volume),
                          kinetic / (3.0 * volume), radius, int(inside.sum()))


@dataclass
class SlabPressure:
    pressure: float              # P over the whole slab within ``radius`` (Pa)
    ring_pressure: tuple         # P in each ring, centre first (Pa; NaN: too few particles)
    ring_particles: tuple        # fluid particles in each ring
    bottom: float                # y range of the slab (m)
    top: float
    radius: float                # outer radius of the rings (m)
    kinetic: float = math.nan    # the kinetic part of ``pressure`` (Pa)
    ring_kinetic: tuple = ()     # the kinetic part of each ring's (Pa)
    normal_pressure: float = math.nan   # P_yy, the vertical (normal) component (Pa)
    ring_normal_pressure: tuple = ()    # P_yy in each ring (Pa)


def slab_pressure(sim, centre_xz, bottom, top, radius, rings=4, virial=None,
                  min_particles=10) -> SlabPressure:
    """Local virial pressure (Eq. 19 applied to a region) of the liquid in the slab
    ``bottom <= y < top`` within ``radius`` of ``centre_xz`` = (x, z), over the whole
    disc and in ``rings`` rings of equal width (the rings of
    :attr:`pfsph.measure.wetting.WettingState.ring_wet_fraction`, except that liquid
    beyond ``radius`` is left out, where the wet fractions count such pits in the
    outer ring):

        P = [ sum_i m |v_i - <v>|^2 + sum_i W_i ] / (3 sum_i m / rho_i),

    W_i the shared pair virial of :func:`particle_virial`, <v> the region's mean
    velocity (a uniform flow carries momentum but is not pressure), sum m / rho the
    region's SPH volume.  Each region subtracts its own mean velocity, so the whole
    disc's P is not quite the volume-weighted mean of the rings'.  A flow that varies
    across a region (a spreading droplet) leaves its variance in the kinetic part;
    during the collapse of a 0.8–1.4 mm droplet on the fine dual-rectangular surface
    the kinetic part is 3–9 Pa a ring, and subtracting instead the mean velocity of
    each particle's neighbours within h changes it by less than 1.5 Pa (docs/validation.md,
    Rough surfaces).  In a uniform liquid P is its EOS pressure whatever its uniform flow;
    in a droplet at rest, the pressure that the Young-Laplace measurement reads
    (2 sigma / R, R the radius of curvature, plus the intercept of the free-droplet
    fit, see :mod:`pfsph.studies.surface_tension`) and the hydrostatic rho g H of the
    liquid above the slab (within +13 .. +23 Pa on two droplets; docs/validation.md).  A slab that
    begins one support radius above the roughness tops holds no solid-fluid pair: it
    is the liquid's pressure over the pit mouths, the one Eq. 30's p_c is to be
    compared with.  ``normal_pressure`` is the tensor's vertical component P_yy
    alone, [sum m (v_y - <v_y>)^2 + sum W_i,yy] / sum m / rho: the push on a
    horizontal plane (the mouth plane of Eq. 30).  In a liquid at rest the particles
    hold a static anisotropy: over a plate and over the fine blocks P_yy reads
    8-40 Pa above the horizontal components (docs/validation.md, *Surface tension,
    by the energy route*).  ``virial``: W_i already computed, (n,) (:func:`particle_virial`
    of ``sim``, in its order; the normal components are then NaN) or (n, 3, 3)
    (:func:`particle_virial_tensor`); a ring with fewer than ``min_particles`` gives
    NaN."""
    if not top > bottom:
        raise ValueError(f"slab {bottom:g} .. {top:g} m: the top must lie above the bottom")
    if not radius > 0:
        raise ValueError(f"slab radius {radius:g} m must be positive")
    if rings < 1:
        raise ValueError(f"rings = {rings}: must be >= 1")
    tensor = particle_virial_tensor(sim) if virial is None else np.asarray(virial, dtype=float)
    if tensor.shape not in ((sim.n_fluid,), (sim.n_fluid, 3, 3)):
        raise ValueError(f"virial has shape {tensor.shape}: one value or one 3 x 3 tensor per "
                         f"fluid particle ({sim.n_fluid}) expected")
    if tensor.ndim == 1:
        w, w_yy = tensor, None
    else:
        w, w_yy = np.trace(tensor, axis1=1, axis2=2), tensor[:, 1, 1]
    pos, vel = sim.fluid_pos, sim.fluid_vel
    r = np.hypot(pos[:, 0] - centre_xz[0], pos[:, 2] - centre_xz[1])
    in_slab = (pos[:, 1] >= bottom) & (pos[:, 1] < top) & (r < radius)
    ring = ring_index(r, radius, rings)

    def pressure(sel):
        if np.count_nonzero(sel) < min_particles:
            return math.nan, math.nan, math.nan
        v = vel[sel] - vel[sel].mean(axis=0)
        volume = sim.mass * float(np.sum(sim.fluid_inv_rho[sel]))
        kinetic = sim.mass * float(np.einsum("ij,ij->", v, v)) / (3.0 * volume)
        normal = (math.nan if w_yy is None else
                  (sim.mass * float(v[:, 1] @ v[:, 1]) + float(w_yy[sel].sum())) / volume)
        return kinetic + float(w[sel].sum()) / (3.0 * volume), kinetic, normal

    whole = pressure(in_slab)
    per_ring = [in_slab & (ring == k) for k in range(rings)]
    values = [pressure(s) for s in per_ring]
    return SlabPressure(whole[0], tuple(v[0] for v in values),
                        tuple(int(np.count_nonzero(s)) for s in per_ring), float(bottom),
                        float(top), float(radius), whole[1], tuple(v[1] for v in values),
                        whole[2], tuple(v[2] for v in values))


def _region_pressure(sim, sel, w_trace) -> float:
    """[sum m |v - <v>|^2 + sum W_i] / (3 sum m / rho) over the fluid particles ``sel``."""
    v = sim.fluid_vel[sel] - sim.fluid_vel[sel].mean(axis=0)
    volume3 = 3.0 * sim.mass * float(np.sum(sim.fluid_inv_rho[sel]))
    return (sim.mass * float(np.einsum("ij,ij->", v, v)) + float(w_trace[sel].sum())) / volume3


def interior_pressure(sim, centre, radius, min_particles=10, virial=None) -> float:
    """The liquid's pressure inside a free droplet: the local virial (shared pairs, as
    :func:`slab_pressure`) of the fluid particles within ``radius`` of ``centre`` over
    their SPH volume sum m / rho, the sphere's mean velocity subtracted.

    With ``radius`` = R_eq - 2h no pair of a particle inside reaches the droplet's
    outer layer (the particles within h of the free surface, whose kernels are cut),
    so the reading holds none of the interface's tension, which :func:`virial_pressure`
    over r_v = R_eq - h partly does (its pairs that reach into that layer carry the
    tangential tension of the surface in).  On the six free droplets of the
    surface-tension study a fit P = 2 sigma / R (Eq. 18) to it comes within 4-7 % of
    the energy route's sigma, with 16-19 Pa of scatter (docs/validation.md, *Surface
    tension, by the energy route*).  NaN with fewer than ``min_particles`` inside;
    ``virial``: :func:`particle_virial` of ``sim`` already computed."""
    if not radius > 0:
        raise ValueError(f"interior radius {radius:g} m must be positive (R_eq - 2h > 0)")
    d = sim.fluid_pos - np.asarray(centre)
    sel = np.einsum("ij,ij->i", d, d) < radius * radius
    if np.count_nonzero(sel) < min_particles:
        return math.nan
    return _region_pressure(sim, sel, particle_virial(sim) if virial is None else np.asarray(virial))


def kirkwood_buff_tension(sim, normal_axis=1) -> float:
    """Surface tension of a liquid film in a box periodic along the two axes other than
    ``normal_axis`` (0 x, 1 y, 2 z), with a free surface on either side, from the
    film's whole pressure tensor (Kirkwood & Buff 1949):

        sigma = [Pi_NN - (Pi_T1 + Pi_T2) / 2] / (2 A),

    Pi_ab = sum_i (m (v - <v>)_a (v - <v>)_b + W_i,ab) over every fluid particle
    (:func:`particle_virial_tensor`), A the periodic cross-section, 2 for the film's two
    surfaces.  This is the integral of P_N - P_T across each interface; summed over the
    whole film it does not depend on how a pair's virial is shared between its
    particles.  A film at rest has P_N = 0 inside it: a film squeezed on the lattice
    (its thickness shrinks while its periodic width cannot) keeps an elastic
    P_N - P_T in its bulk, which this sum counts; start it on a lattice at its
    equilibrium density (:func:`pfsph.studies.film.film_case`)."""
    if normal_axis not in (0, 1, 2):
        raise ValueError(f"normal_axis = {normal_axis!r}: 0, 1 or 2")
    tangential = [a for a in range(3) if a != normal_axis]
    if not all(sim.periodic[a] for a in tangential):
        names = "xyz"
        raise ValueError("a Kirkwood-Buff film must be periodic along "
                         + " and ".join(names[a] for a in tangential))
    w = particle_virial_tensor(sim).sum(axis=0)
    v = sim.fluid_vel - sim.fluid_vel.mean(axis=0)
    pi = w + sim.mass * np.einsum("ia,ib->ab", v, v)
    area = float(np.prod([sim.length[a] for a in tangential]))
    return float(pi[normal_axis, normal_axis]
                 - 0.5 * (pi[tangential[0], tangential[0]] + pi[tangential[1], tangential[1]])) / (2.0 * area)
