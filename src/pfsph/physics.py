"""Compiled PF-SPH right-hand side: density (Eq. 13), EOS (Eq. 14-15), momentum (Eq. 9).

Fluid-fluid pairs are visited once each (half Verlet lists) and their terms added to
both particles through per-chunk buffers (see N_CHUNKS): no atomics, no write
conflicts, and a result that does not depend on the number of threads.  Fluid-solid
terms are gathered by the fluid particle; solid densities by the solid particle.

Solid particles are static or translate rigidly at a constant velocity (``velocity`` of
a solid body, no-slip in the viscous term).  Their density is chosen by ``solid_density_mode``:

* ``SUMMATION`` (default, as LAMMPS' ``sph/rhosum`` does): rho_s = sum over fluid
  and solid neighbours of m W (Eq. 13 applied to the solid too).  The solid-solid
  part never changes and is computed once; only the fluid part is summed each step.
  Uncovered surface and edge solid particles then have rho < rho0 and a negative
  pressure (Eq. 14).
* ``REFERENCE``: rho_s = rho0 and P_s = 0 at all times.
* ``EXTRAPOLATED``: the solid takes the pressure of the fluid around it, the wall
  boundary condition of Adami, Hu & Adams, J. Comput. Phys. 231, 7057 (2012), Eq. 27:
  P_s = [sum_f P_f W_sf + g . sum_f rho_f (r_s - r_f) W_sf] / sum_f W_sf over the fluid
  within the support radius (walls do not accelerate), and rho_s from the inverse of
  Eq. 14.  A solid with no fluid within h has rho0 and P = 0.  Uncovered edges then
  exert no pull (unlike ``SUMMATION``) and covered walls push back as the liquid does
  (unlike ``REFERENCE``); adhesion comes from the pair force (s_sf) alone.
* ``FLOORED``: ``SUMMATION`` with each solid particle's constant solid part raised to
  at least that of a flat wall's particle at the same depth (:mod:`pfsph.solid_floor`):
  roughness edges and corners then pull no harder than the flat plate of the
  calibration.
"""
from __future__ import annotations

import numpy as np
from numba import njit, prange

from .kernels import (LUCY, QUARTIC, WENDLAND_C2, gradient_factor, kernel_gradient_shape, kernel_shape, kernel_shape_r2,
                      kernel_value, value_factor)
from .forces import table_force_over_r
from .neighbours import balanced_parts, wrap

# IEEE-safe fast-math: reassociation and contraction, but NaN/inf stay visible to the
# blow-up guard (no 'nnan'/'ninf').
FASTMATH = {"nsz", "arcp", "contract", "afn", "reassoc"}

SUMMATION = 0
REFERENCE = 1
EXTRAPOLATED = 2
FLOORED = 3
SOLID_DENSITY_MODES = {"summation": SUMMATION, "reference": REFERENCE, "extrapolated": EXTRAPOLATED,
                       "floored": FLOORED}
SUMMED_MODES = (SUMMATION, FLOORED)     # the solid density is summed every step


@njit(cache=True, inline="always")
def pressure_from_density(rho, reference_density, sound_speed, eos_exponent):
    """Eq. 14-15: P = P0 [(rho/rho0)^gamma - 1], P0 = c^2 rho0 / gamma (Pa).

    gamma = 3 (the paper's) and 7 (LAMMPS') are evaluated by multiplication, as
    LAMMPS' ``sph/taitwater/morris`` does (t^3 t^3 t), other exponents by ``pow``."""
    p0 = sound_speed * sound_speed * reference_density / eos_exponent
    t = rho / reference_density
    if eos_exponent == 3.0:
        power = t * t * t
    elif eos_exponent == 7.0:
        t3 = t * t * t
        power = t3 * t3 * t
    else:
        power = t ** eos_exponent
    return p0 * (power - 1.0)


# Fluid-fluid pairs are visited once (half Verlet list, j > i): the pair term is added
# to i and (with its sign) to j.  To do that without atomics the fluid is split into
# N_CHUNKS contiguous chunks, each adding into its own buffer row; the rows are then
# summed in a fixed order.  The result depends on the chunk bounds, never on the
# thread count.  The bounds (``chunk_start``, N_CHUNKS + 1 offsets) split the pair
# work evenly (:func:`balanced_chunks`): with half lists the last particles list the
# fewest pairs, and equal particle counts gave one of two threads 16 % more work.
N_CHUNKS = 8


def balanced_chunks(work) -> np.ndarray:
    """``chunk_start`` (N_CHUNKS + 1 offsets) splitting particles 0..n-1 into
    contiguous chunks of about equal total ``work`` (one number per particle, e.g.
    its Verlet row lengths); chunks may be empty."""
    return balanced_parts(work, N_CHUNKS, keep_empty=True)


@njit(cache=True)
def chunk_reach(chunk_start, ff_start, ff_count, ff_nb, ascending_rows):
    """One past the last buffer row each chunk can write: max(hi, 1 + the largest
    j in the chunk's rows of the half list ``ff``).  Chunk c adds only into rows
    lo..reach-1 of its buffer, so only those are zeroed and summed (the whole
    buffer, N_CHUNKS x n_fluid rows, is 8x the fluid's; with the fluid in cell
    order a chunk's pairs reach about one cell layer past it).  Valid for every
    sub-list of ``ff``, such as the interacting pairs of :func:`fluid_density`.
    ``ascending_rows``: every row is in ascending order (the scan's order when no
    axis is periodic), so its last entry is its largest; otherwise every entry
    is read."""
    reach = np.empty(N_CHUNKS, dtype=np.int64)
    for c in range(N_CHUNKS):
        top = chunk_start[c + 1]
        for i in range(chunk_start[c], chunk_start[c + 1]):
            first, count = ff_start[i], ff_count[i]
            if count == 0:
                continue
            if ascending_rows:
                top = max(top, np.int64(ff_nb[first + count - 1]) + 1)
            else:
                for k in range(first, first + count):
                    top = max(top, np.int64(ff_nb[k]) + 1)
        reach[c] = top
    return reach


@njit(cache=True, fastmath=FASTMATH)
def _density_chunk(lo, hi, acc, fluid_pos, solid_pos, ff_start, ff_count, ff_nb, fs_start,
                   fs_count, fs_nb, inv_h, inv_h2, h2, kernel, length, inv_length, periodic_any,
                   ff_near_count, ff_near, fs_near_count, fs_near):
    """The pair sums of :func:`fluid_density` for fluid particles lo..hi-1 into
    ``acc`` (one chunk's buffer row).  Called with constant ``kernel`` and
    ``periodic_any`` where the caller knows them, as :func:`_acceleration_chunk`."""
    for i in range(lo, hi):
        xi, yi, zi = fluid_pos[i, 0], fluid_pos[i, 1], fluid_pos[i, 2]
        own = 0.0
        row = ff_start[i]
        near = 0
        for k in range(row, row + ff_count[i]):
            j = np.uint64(ff_nb[k])      # unsigned: no negative-index wraparound code
            dx, dy, dz, r2 = _separation(xi, yi, zi, fluid_pos, j, length, inv_length, periodic_any)
            # branch-free: q is clamped to 1, where both kernels vanish exactly
            # (a list pair in the skin shell adds 0; 20 % faster than a branch)
            w = kernel_shape_r2(r2, inv_h, inv_h2, kernel)
            own += w
            acc[j] += w
            ff_near[row + near] = ff_nb[k]           # branch-free append
            near += (r2 < h2) & (r2 > 0.0)
        ff_near_count[i] = near
        row = fs_start[i]
        near = 0
        for k in range(row, row + fs_count[i]):
            j = np.uint64(fs_nb[k])      # unsigned: no negative-index wraparound code
            dx, dy, dz, r2 = _separation(xi, yi, zi, solid_pos, j, length, inv_length, periodic_any)
            own += kernel_shape_r2(r2, inv_h, inv_h2, kernel)
            fs_near[row + near] = fs_nb[k]
            near += (r2 < h2) & (r2 > 0.0)
        fs_near_count[i] = near
        acc[i] += own


@njit(cache=True, parallel=True, fastmath=FASTMATH)
def fluid_density(fluid_pos, solid_pos, ff_start, ff_count, ff_nb, fs_start, fs_count, fs_nb,
                  mass, h, kernel, length, inv_length, chunk_start, chunk_reach, buffer, rho_out,
                  ff_near_count, ff_near, fs_near_count, fs_near):
    """Eq. 13 for every fluid particle: self term plus fluid (half list) and solid
    neighbours.  ``chunk_start``: the N_CHUNKS + 1 chunk offsets (see N_CHUNKS),
    ``chunk_reach`` their :func:`chunk_reach` for ``ff``; ``buffer`` is scratch of
    shape (N_CHUNKS, n_fluid).

    On the way it writes the pairs that interact, 0 < r < h, as lists with the rows of
    ``ff_start`` / ``fs_start`` (``*_near``, same size as ``*_nb``) and their counts
    (``*_near_count``): the momentum pass then skips the skin pairs (a quarter of a
    Verlet list with a 0.1 h skin) without testing them.  The order within a row is
    that of the Verlet list, so the sums are the same as over the full list.

    The pair loop is specialised for each kernel without periodic axes (LAMMPS' model
    sums with the quartic kernel, the paper's with Wendland C2) and once for
    anything else, as in :func:`fluid_acceleration`."""
    inv_h = 1.0 / h
    inv_h2 = inv_h * inv_h
    h2 = h * h
    scale = mass * value_factor(h, kernel)
    periodic_any = _any_periodic(inv_length)
    n = fluid_pos.shape[0]
    for c in prange(N_CHUNKS):
        lo, hi = chunk_start[c], chunk_start[c + 1]
        acc = buffer[c]
        acc[lo:chunk_reach[c]] = 0.0
        if kernel == QUARTIC and not periodic_any:
            _density_chunk(lo, hi, acc, fluid_pos, solid_pos, ff_start, ff_count, ff_nb, fs_start,
                           fs_count, fs_nb, inv_h, inv_h2, h2, QUARTIC, length, inv_length, False,
                           ff_near_count, ff_near, fs_near_count, fs_near)
        elif kernel == WENDLAND_C2 and not periodic_any:
            _density_chunk(lo, hi, acc, fluid_pos, solid_pos, ff_start, ff_count, ff_nb, fs_start,
                           fs_count, fs_nb, inv_h, inv_h2, h2, WENDLAND_C2, length, inv_length,
                           False, ff_near_count, ff_near, fs_near_count, fs_near)
        else:
            _density_chunk(lo, hi, acc, fluid_pos, solid_pos, ff_start, ff_count, ff_nb, fs_start,
                           fs_count, fs_nb, inv_h, inv_h2, h2, kernel, length, inv_length,
                           periodic_any, ff_near_count, ff_near, fs_near_count, fs_near)
    w0 = kernel_shape(0.0, kernel)
    for i in prange(n):
        total = w0
        for c in range(N_CHUNKS):
            if _in_window(chunk_start, chunk_reach, c, i):
                total += buffer[c, i]
        rho_out[i] = scale * total


@njit(cache=True, inline="always")
def _in_window(chunk_start, chunk_reach, c, i):
    """Row i of chunk c's buffer was zeroed and may hold sums (see :func:`chunk_reach`)."""
    return chunk_start[c] <= i and i < chunk_reach[c]


@njit(cache=True, parallel=True, fastmath=FASTMATH)
def solid_density(solid_pos, fluid_pos, active, sf_start, sf_count, sf_nb, rho_solid_part,
                  mass, h, kernel, length, inv_length, rho_out):
    """Eq. 13 for the solid particles with fluid within reach (``active``): the
    constant solid part plus the fluid neighbours.  Others keep their solid part."""
    inv_h = 1.0 / h
    inv_h2 = inv_h * inv_h
    scale = mass * value_factor(h, kernel)
    periodic_any = _any_periodic(inv_length)
    for a in prange(active.shape[0]):
        s = active[a]
        xs, ys, zs = solid_pos[s, 0], solid_pos[s, 1], solid_pos[s, 2]
        acc = 0.0
        for k in range(sf_start[a], sf_start[a] + sf_count[a]):
            j = np.uint64(sf_nb[k])      # unsigned: no negative-index wraparound code
            dx, dy, dz, r2 = _separation(xs, ys, zs, fluid_pos, j, length, inv_length, periodic_any)
            acc += kernel_shape_r2(r2, inv_h, inv_h2, kernel)   # 0 for r >= h
        rho_out[s] = rho_solid_part[s] + scale * acc


@njit(cache=True, parallel=True, fastmath=FASTMATH)
def solid_extrapolated_pressure(solid_pos, fluid_pos, fluid_rho, fluid_pres, active, sf_start,
                                sf_count, sf_nb, h, kernel, gravity, reference_density,
                                sound_speed, eos_exponent, length, inv_length,
                                rho_out, p_out, q_out, inv_rho_out):
    """``EXTRAPOLATED`` solid density mode (module doc; Adami et al. 2012, Eq. 27):
    P_s = [sum_f P_f W_sf + g . sum_f rho_f (r_s - r_f) W_sf] / sum_f W_sf for the
    ``active`` solid particles, rho_s = rho0 (P_s / P0 + 1)^(1/gamma) (Eq. 14
    inverted), and P / rho^2, 1 / rho.  No fluid within h: rho0 and P = 0.  The
    kernel's constant factor cancels, so the kernel shape is enough."""
    inv_h = 1.0 / h
    inv_h2 = inv_h * inv_h
    p0 = sound_speed * sound_speed * reference_density / eos_exponent
    inv_gamma = 1.0 / eos_exponent
    periodic_any = _any_periodic(inv_length)
    for a in prange(active.shape[0]):
        s = active[a]
        xs, ys, zs = solid_pos[s, 0], solid_pos[s, 1], solid_pos[s, 2]
        wsum = 0.0
        psum = 0.0
        for k in range(sf_start[a], sf_start[a] + sf_count[a]):
            j = np.uint64(sf_nb[k])      # unsigned: no negative-index wraparound code
            dx, dy, dz, r2 = _separation(xs, ys, zs, fluid_pos, j, length, inv_length, periodic_any)
            w = kernel_shape_r2(r2, inv_h, inv_h2, kernel)   # 0 for r >= h
            wsum += w
            psum += w * (fluid_pres[j] + fluid_rho[j] * (gravity[0] * dx + gravity[1] * dy
                                                         + gravity[2] * dz))
        if wsum > 0.0:
            p = psum / wsum
            # the weighted mean of Eq. 14 pressures is >= -P0; only the (Pa-sized)
            # hydrostatic term could cross it: keep rho > 0
            ratio = max(p / p0 + 1.0, 1e-12)
            rho = reference_density * ratio ** inv_gamma
        else:
            p = 0.0
            rho = reference_density
        inv_rho = 1.0 / rho
        rho_out[s] = rho
        p_out[s] = p
        q_out[s] = p * inv_rho * inv_rho
        inv_rho_out[s] = inv_rho


@njit(cache=True, parallel=True)
def pressure_terms(rho, reference_density, sound_speed, eos_exponent, p_out, q_out, inv_rho_out):
    """P (Eq. 14), P / rho^2 and 1 / rho for every particle of one set."""
    for i in prange(rho.shape[0]):
        p = pressure_from_density(rho[i], reference_density, sound_speed, eos_exponent)
        p_out[i] = p
        inv_rho = 1.0 / rho[i]
        q_out[i] = p * inv_rho * inv_rho
        inv_rho_out[i] = inv_rho


@njit(cache=True, inline="always")
def _any_periodic(inv_length):
    return inv_length[0] != 0.0 or inv_length[1] != 0.0 or inv_length[2] != 0.0


@njit(cache=True, inline="always")
def _separation(xi, yi, zi, pos, j, length, inv_length, periodic_any):
    """Minimum-image separation r_i - r_j and its squared length (``periodic_any``
    False: no axis is periodic and the plain difference is returned, 10 % faster)."""
    if not periodic_any:
        dx = xi - pos[j, 0]
        dy = yi - pos[j, 1]
        dz = zi - pos[j, 2]
        return dx, dy, dz, dx * dx + dy * dy + dz * dz
    dx = wrap(xi - pos[j, 0], length[0], inv_length[0])
    dy = wrap(yi - pos[j, 1], length[1], inv_length[1])
    dz = wrap(zi - pos[j, 2], length[2], inv_length[2])
    return dx, dy, dz, dx * dx + dy * dy + dz * dz


@njit(cache=True, inline="always")
def _pair_coefficients(r2, inv_h, kernel, pres_q_sum, strength, ratio, inv_mass, visc_ij,
                       tabulated, table, table_consts, within):
    """Coefficients of one pair term of Eq. 9: a_i += radial d_ij + viscous v_ij.
    F/r is analytic (Eq. 11-12) or, when ``tabulated``, LAMMPS' linear table lookup
    in ``table``, the (N, 4) lookup rows of one pair kind (a plane of the
    ``pair_tables`` of :func:`fluid_acceleration`).  ``within``: the caller
    guarantees 0 < r2 < h^2 (the table index then needs no upper clamp)."""
    if tabulated:
        # the table gives F/r from r^2: no division needed
        g = kernel_gradient_shape(np.sqrt(r2) * inv_h, kernel)
        force_over_r = table_force_over_r(r2, table, table_consts[0], table_consts[1], within)
    else:
        inv_r = 1.0 / np.sqrt(r2)
        q = r2 * inv_r * inv_h
        g = kernel_gradient_shape(q, kernel)
        force_over_r = _pair_force_over_r(q, inv_r, strength, ratio)
    radial = pres_q_sum * g + inv_mass * force_over_r
    return radial, visc_ij * g


@njit(cache=True, inline="always")
def _pair_force_over_r(q, inv_r, strength, ratio):
    """F(r) / r of Eq. 11-12 with q = r/h (psi(r; h/2) vanishes for q >= 1/2)."""
    omq = 1.0 - q
    if q < 0.5:
        near = 1.0 - 6.0 * q * q + 6.0 * q * q * q         # psi(r; h)
        q2 = 2.0 * q                                       # r / (h/2)
        if q2 < 0.5:
            inner = 1.0 - 6.0 * q2 * q2 + 6.0 * q2 * q2 * q2
        else:
            om2 = 1.0 - q2
            inner = 2.0 * om2 * om2 * om2
        return strength * (ratio * inner - near) * inv_r
    return -strength * 2.0 * omq * omq * omq * inv_r


@njit(cache=True, inline="always")
def table_rows(pair_tables):
    """(tabulated, fluid-fluid lookup rows, solid-fluid lookup rows) of the (2, N, 4)
    ``pair_tables``; a (2, 0, 4) array means the analytic F (then the rows are
    empty and unused)."""
    return pair_tables.shape[1] > 0, pair_tables[0], pair_tables[1]


@njit(cache=True, fastmath=FASTMATH)
def _acceleration_chunk(lo, hi, acc, fluid_pos, fluid_vel, fluid_inv_rho, fluid_q, solid_pos,
                        solid_vel, solid_inv_rho, solid_q, ff_start, ff_count, ff_nb, fs_start,
                        fs_count, fs_nb, inv_h, pres, visc0, inv_mass, ff_strength, ff_ratio,
                        sf_strength, sf_ratio, ff_table, sf_table, table_consts,
                        length, inv_length, kernel, tabulated, periodic_any):
    """The pair sums of :func:`fluid_acceleration` for fluid particles lo..hi-1 into
    ``acc`` (one chunk's buffer row).  Called with constant ``kernel``,
    ``tabulated`` and ``periodic_any`` where the caller knows them: where LLVM
    inlines the call (Numba types the constants as plain integers, so only the
    inlining specialises it) their branches drop out of the pair loop; the measured
    gains (about 20 % here, 2.5 % for :func:`_density_chunk`) show it does."""
    for i in range(lo, hi):
        xi, yi, zi = fluid_pos[i, 0], fluid_pos[i, 1], fluid_pos[i, 2]
        vxi, vyi, vzi = fluid_vel[i, 0], fluid_vel[i, 1], fluid_vel[i, 2]
        qi = fluid_q[i]
        visc_i = visc0 * fluid_inv_rho[i]
        ax = 0.0
        ay = 0.0
        az = 0.0
        for k in range(ff_start[i], ff_start[i] + ff_count[i]):
            j = np.uint64(ff_nb[k])      # unsigned: no negative-index wraparound code
            dx, dy, dz, r2 = _separation(xi, yi, zi, fluid_pos, j, length, inv_length, periodic_any)
            radial, visc = _pair_coefficients(r2, inv_h, kernel, pres * (qi + fluid_q[j]),
                                              ff_strength, ff_ratio, inv_mass,
                                              visc_i * fluid_inv_rho[j], tabulated, ff_table,
                                              table_consts, True)
            fx = radial * dx + visc * (vxi - fluid_vel[j, 0])
            fy = radial * dy + visc * (vyi - fluid_vel[j, 1])
            fz = radial * dz + visc * (vzi - fluid_vel[j, 2])
            ax += fx
            ay += fy
            az += fz
            acc[j, 0] -= fx
            acc[j, 1] -= fy
            acc[j, 2] -= fz
        for k in range(fs_start[i], fs_start[i] + fs_count[i]):
            j = np.uint64(fs_nb[k])      # unsigned: no negative-index wraparound code
            dx, dy, dz, r2 = _separation(xi, yi, zi, solid_pos, j, length, inv_length, periodic_any)
            radial, visc = _pair_coefficients(r2, inv_h, kernel, pres * (qi + solid_q[j]),
                                              sf_strength, sf_ratio, inv_mass,
                                              visc_i * solid_inv_rho[j], tabulated, sf_table,
                                              table_consts, True)
            ax += radial * dx + visc * (vxi - solid_vel[j, 0])
            ay += radial * dy + visc * (vyi - solid_vel[j, 1])
            az += radial * dz + visc * (vzi - solid_vel[j, 2])
        acc[i, 0] += ax
        acc[i, 1] += ay
        acc[i, 2] += az


@njit(cache=True, parallel=True, fastmath=FASTMATH)
def fluid_acceleration(fluid_pos, fluid_vel, fluid_inv_rho, fluid_q, solid_pos, solid_vel,
                       solid_inv_rho, solid_q, ff_start, ff_count, ff_nb, fs_start, fs_count, fs_nb, mass, h,
                       kernel, viscosity, ff_strength, ff_ratio, sf_strength, sf_ratio,
                       pair_tables, table_consts, gravity, length, inv_length, chunk_start,
                       chunk_reach, buffer, acc_out):
    """Eq. 9 for every fluid particle i (j over fluid and solid neighbours):

    dv_i/dt = - sum_j m (P_i/rho_i^2 + P_j/rho_j^2) dW/dr e_ij
              + 2 mu sum_j m v_ij / (rho_i rho_j r_ij) dW/dr
              + g + (1/m) sum_j F_ij(r_ij) e_ij          (F_ij of Eq. 11-12)

    ``fluid_vel`` is the extrapolated velocity of Eq. 16b; ``solid_vel`` that of the
    solid particles (0 for walls at rest, no slip for moving ones).
    ``*_q`` hold P/rho^2 and ``*_inv_rho`` 1/rho.  With e_ij = d/r and
    (dW/dr)/r = G g(q), every pair term is a multiple of d or of v_ij.  All masses
    are equal, so each fluid-fluid term is antisymmetric: visited once (half list),
    added to i and subtracted from j.  ``chunk_start``: the chunk offsets (see
    N_CHUNKS), ``chunk_reach`` their :func:`chunk_reach`; ``buffer``: scratch
    (N_CHUNKS, n_fluid, 3).

    The lists must hold only interacting pairs, 0 < r < h: the lists that
    :func:`fluid_density` writes, as :class:`pfsph.simulation.Simulation` passes
    them.  The pair loop does not test r (a Verlet list's skin pairs would be
    summed with a kernel gradient continued past its support).

    ``pair_tables`` (2, N, 4): the lookup rows (r^2 node, F/r, bin increment, 0) of
    the fluid-fluid and the solid-fluid table (:attr:`pfsph.forces.PairTable.rows`),
    with ``table_consts`` = (r_in^2, 1/delta); shape (2, 0, 4) selects the analytic F.

    The pair loop is specialised three times: for LAMMPS' model (Lucy kernel, table)
    and for the paper's (Wendland C2, analytic F) without periodic axes, and for
    anything else; the first two carry no kernel, table or periodic branches
    (about 20 % faster).
    """
    inv_h = 1.0 / h
    grad = gradient_factor(h, kernel)
    inv_mass = 1.0 / mass
    pres = -mass * grad
    visc0 = 2.0 * viscosity * mass * grad
    periodic_any = _any_periodic(inv_length)
    tabulated, ff_table, sf_table = table_rows(pair_tables)
    n = fluid_pos.shape[0]
    for c in prange(N_CHUNKS):
        lo, hi = chunk_start[c], chunk_start[c + 1]
        acc = buffer[c]
        acc[lo:chunk_reach[c], :] = 0.0
        if kernel == LUCY and tabulated and not periodic_any:
            _acceleration_chunk(lo, hi, acc, fluid_pos, fluid_vel, fluid_inv_rho, fluid_q,
                                solid_pos, solid_vel, solid_inv_rho, solid_q, ff_start, ff_count,
                                ff_nb, fs_start, fs_count, fs_nb, inv_h, pres, visc0, inv_mass,
                                ff_strength, ff_ratio, sf_strength, sf_ratio, ff_table, sf_table,
                                table_consts, length, inv_length, LUCY, True, False)
        elif kernel == WENDLAND_C2 and not tabulated and not periodic_any:
            _acceleration_chunk(lo, hi, acc, fluid_pos, fluid_vel, fluid_inv_rho, fluid_q,
                                solid_pos, solid_vel, solid_inv_rho, solid_q, ff_start, ff_count,
                                ff_nb, fs_start, fs_count, fs_nb, inv_h, pres, visc0, inv_mass,
                                ff_strength, ff_ratio, sf_strength, sf_ratio, ff_table, sf_table,
                                table_consts, length, inv_length, WENDLAND_C2, False,
                                False)
        else:
            _acceleration_chunk(lo, hi, acc, fluid_pos, fluid_vel, fluid_inv_rho, fluid_q,
                                solid_pos, solid_vel, solid_inv_rho, solid_q, ff_start, ff_count,
                                ff_nb, fs_start, fs_count, fs_nb, inv_h, pres, visc0, inv_mass,
                                ff_strength, ff_ratio, sf_strength, sf_ratio, ff_table, sf_table,
                                table_consts, length, inv_length, kernel, tabulated,
                                periodic_any)
    for i in prange(n):
        ax, ay, az = gravity[0], gravity[1], gravity[2]
        for c in range(N_CHUNKS):
            if _in_window(chunk_start, chunk_reach, c, i):
                ax += buffer[c, i, 0]
                ay += buffer[c, i, 1]
                az += buffer[c, i, 2]
        acc_out[i, 0] = ax
        acc_out[i, 1] = ay
        acc_out[i, 2] = az


@njit(cache=True, parallel=True)
def solid_self_density(solid_pos, ss_start, ss_count, ss_nb, mass, h, kernel, length, inv_length):
    """Constant solid-solid part of Eq. 13 for every solid particle (self included)."""
    n = solid_pos.shape[0]
    out = np.empty(n)
    w0 = kernel_value(0.0, h, kernel)
    h2 = h * h
    for s in prange(n):
        acc = w0
        for k in range(ss_start[s], ss_start[s] + ss_count[s]):
            j = ss_nb[k]
            dx = wrap(solid_pos[s, 0] - solid_pos[j, 0], length[0], inv_length[0])
            dy = wrap(solid_pos[s, 1] - solid_pos[j, 1], length[1], inv_length[1])
            dz = wrap(solid_pos[s, 2] - solid_pos[j, 2], length[2], inv_length[2])
            r2 = dx * dx + dy * dy + dz * dz
            if r2 < h2:
                acc += kernel_value(np.sqrt(r2), h, kernel)
        out[s] = mass * acc
    return out
