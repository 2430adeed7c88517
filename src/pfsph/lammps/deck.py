"""Writers for a LAMMPS deck of a PF-SPH droplet: data file, pair-force table, input.

The deck uses only mainline LAMMPS styles of the SPH package:

* ``atom_style sph``; data-file ``Atoms`` columns ``atom-ID atom-type rho esph cv x y z``
  (``fields_data_atom = "id type rho esph cv x"`` in ``src/SPH/atom_vec_sph.cpp``),
  ``Velocities`` columns ``atom-ID vx vy vz``;
* ``pair_style hybrid/overlay sph/rhosum 1 sph/taitwater/morris table linear N``:
  density by summation every step, Tait pressure with Morris viscosity, and the
  PF-SPH pair force (SPEC.md §1, Eq. 11-12) tabulated for ``pair_style table``;
* ``fix sph`` (fluid), ``fix sph/stationary`` (solid), ``fix gravity`` (fluid).

Atom type 1 is fluid, type 2 is solid.  The deck is a *different* model from pfsph's
default: LAMMPS' ``sph/taitwater/morris`` uses the Lucy kernel (pressure and Morris
viscosity) and the Tait EOS with gamma = 7 (B = c0^2 rho0 / 7), and ``sph/rhosum``
sums the density with the quartic kernel W = 3465/(512 pi h^3) (1 - r^2/h^2)^4
(checked on LAMMPS 22 Jul 2025: an isolated particle gets rho = 2.15419 m / h^3, not
Lucy's 2.08891 m / h^3), whereas pfsph defaults to the Wendland C2 kernel and gamma = 3.
It costs about the same per step, which is what it is used for (a performance anchor).

``dump custom`` has no keyword for the SPH per-atom fields (``rho``, ``esph``, ``cv``
... are rejected as "Invalid attribute"); they are reached through
``compute sph/rho/atom`` (density; also ``sph/e/atom``, ``sph/t/atom``) or
``compute property/atom rho drho esph desph cv``.

All quantities are SI (``units si``).
"""
from __future__ import annotations

import io
import os
from pathlib import Path
from typing import NamedTuple, Sequence

import numpy as np

from pfsph.forces import PairTable, pair_energy_curve

FLUID_TYPE = 1
SOLID_TYPE = 2

_FULL = "%.17g"


class PairTableKeywords(NamedTuple):
    """Section keywords of the pair-force table, as used in ``pair_coeff ... table``."""

    fluid_fluid: str = "FF"
    solid_fluid: str = "SF"


# --------------------------------------------------------------------------- helpers


def _as_positions(name: str, positions) -> np.ndarray:
    array = np.asarray(positions, dtype=np.float64)
    if array.size == 0:
        return np.zeros((0, 3))
    if array.ndim != 2 or array.shape[1] != 3:
        raise ValueError(f"{name} must have shape (n, 3), got {array.shape}")
    if not np.all(np.isfinite(array)):
        raise ValueError(f"{name} contains non-finite values")
    return array


def _per_particle(name: str, value, count: int) -> np.ndarray:
    array = np.asarray(value, dtype=np.float64)
    if array.ndim == 0:
        return np.full(count, float(array))
    if array.shape != (count,):
        raise ValueError(f"{name} must be a scalar or have shape ({count},), got {array.shape}")
    return array


def _format_path(path) -> str:
    """A file name for a LAMMPS command line, quoted if it contains whitespace."""
    text = os.fspath(path)
    if any(ch.isspace() for ch in text):
        if '"' in text:
            raise ValueError(f"cannot quote path for LAMMPS: {text!r}")
        return f'"{text}"'
    return text


def _rows_text(columns: Sequence[np.ndarray], formats: Sequence[str]) -> str:
    """Whitespace-separated rows built with np.savetxt (no per-particle Python loop)."""
    if len(columns[0]) == 0:
        return ""
    table = np.column_stack([np.asarray(c, dtype=np.float64) for c in columns])
    buffer = io.StringIO()
    np.savetxt(buffer, table, fmt=list(formats), delimiter=" ")
    return buffer.getvalue()


# --------------------------------------------------------------------------- data file


def write_data_file(path, fluid_positions, solid_positions, particle_mass,
                    fluid_density, solid_density, box_lo, box_hi,
                    fluid_velocities=None) -> Path:
    """Write a LAMMPS data file for ``atom_style sph``.

    Parameters
    ----------
    path:
        Output file.
    fluid_positions, solid_positions:
        Arrays of shape (n_fluid, 3) and (n_solid, 3) in metres (either may be empty).
        Fluid atoms get IDs 1..n_fluid and type 1; solid atoms get IDs
        n_fluid+1..n_fluid+n_solid and type 2.
    particle_mass:
        Mass per particle in kg: one value for both types, or a pair
        (fluid_mass, solid_mass); LAMMPS' sph style stores mass per type.
    fluid_density, solid_density:
        Initial densities in kg/m^3, scalars or per-particle arrays (the ``rho``
        column; ``sph/rhosum`` recomputes it at the first step anyway).
    box_lo, box_hi:
        Box corners (3 values each) in metres; every atom must lie inside.
    fluid_velocities:
        Optional (n_fluid, 3) velocities in m/s; if given, a ``Velocities`` section is
        written (solid velocities 0).

    The ``Atoms`` lines are ``atom-ID atom-type rho esph cv x y z`` with esph = 0 and
    cv = 1 (the value ``create_atoms`` would give); all reals are written with 17
    significant digits, so the file round-trips float64 exactly.

    Returns the path written.
    """
    fluid = _as_positions("fluid_positions", fluid_positions)
    solid = _as_positions("solid_positions", solid_positions)
    n_fluid, n_solid = len(fluid), len(solid)
    n_atoms = n_fluid + n_solid
    if n_atoms == 0:
        raise ValueError("no particles to write")

    masses = np.broadcast_to(np.asarray(particle_mass, dtype=np.float64), (2,))
    if not np.all(masses > 0.0):
        raise ValueError(f"particle_mass must be positive, got {particle_mass!r}")

    rho = np.concatenate([_per_particle("fluid_density", fluid_density, n_fluid),
                          _per_particle("solid_density", solid_density, n_solid)])
    lo = np.asarray(box_lo, dtype=np.float64).reshape(3)
    hi = np.asarray(box_hi, dtype=np.float64).reshape(3)
    if not np.all(hi > lo):
        raise ValueError(f"box_hi {hi} must exceed box_lo {lo} on every axis")
    positions = np.concatenate([fluid, solid])
    outside = np.any((positions < lo) | (positions > hi), axis=1)
    if np.any(outside):
        raise ValueError(f"{int(outside.sum())} particle(s) lie outside the box "
                         f"[{lo}, {hi}]")

    ids = np.arange(1, n_atoms + 1)
    types = np.concatenate([np.full(n_fluid, FLUID_TYPE), np.full(n_solid, SOLID_TYPE)])
    zeros = np.zeros(n_atoms)
    ones = np.ones(n_atoms)

    parts = [
        "LAMMPS data file (atom_style sph) written by pfsph: type 1 fluid, type 2 solid\n",
        f"\n{n_atoms} atoms\n2 atom types\n\n",
    ]
    for axis, label in enumerate("xyz"):
        parts.append(f"{lo[axis]:.17g} {hi[axis]:.17g} {label}lo {label}hi\n")
    parts.append(f"\nMasses\n\n{FLUID_TYPE} {masses[0]:.17g}\n{SOLID_TYPE} {masses[1]:.17g}\n")
    parts.append("\nAtoms # sph\n\n")
    parts.append(_rows_text([ids, types, rho, zeros, ones,
                             positions[:, 0], positions[:, 1], positions[:, 2]],
                            ["%d", "%d", _FULL, _FULL, _FULL, _FULL, _FULL, _FULL]))
    if fluid_velocities is not None:
        velocities = np.zeros((n_atoms, 3))
        fluid_v = np.asarray(fluid_velocities, dtype=np.float64)
        if fluid_v.shape != (n_fluid, 3):
            raise ValueError(f"fluid_velocities must have shape ({n_fluid}, 3), "
                             f"got {fluid_v.shape}")
        velocities[:n_fluid] = fluid_v
        parts.append("\nVelocities\n\n")
        parts.append(_rows_text([ids, velocities[:, 0], velocities[:, 1], velocities[:, 2]],
                                ["%d", _FULL, _FULL, _FULL]))

    path = Path(path)
    path.write_text("".join(parts))
    return path


# --------------------------------------------------------------------------- pair table


def write_pair_table(path, support_radius, fluid_fluid_strength, fluid_fluid_ratio,
                     solid_fluid_strength, solid_fluid_ratio, n_points=2000,
                     inner_radius=None) -> PairTableKeywords:
    """Write the PF-SPH pair force (SPEC.md §1, Eq. 11-12) as a ``pair_style table`` file.

    Two sections, ``FF`` (fluid-fluid: ``fluid_fluid_strength`` s_ff in N,
    ``fluid_fluid_ratio`` A_ff) and ``SF`` (solid-fluid: s_sf, A_sf), each with header
    ``N n RSQ rlo rhi`` and ``n`` lines ``i r E F``:

    * the nodes are evenly spaced in r^2 from rlo^2 to rhi^2 = h^2 (rlo =
      ``inner_radius``, default h / n_points), computed exactly as LAMMPS computes
      its own table nodes (:class:`pfsph.forces.PairTable`).  With the ``RSQ``
      keyword, n = N of ``pair_style table linear N`` and rhi = the cutoff, LAMMPS
      uses the file values unchanged (no spline re-interpolation), and pfsph's
      ``[model] pair_force = "table"`` interpolates the very same numbers;
    * F(r) = s [A psi(r; h/2) - psi(r; h)] in N from
      :func:`pfsph.forces.pair_force_curve` (positive = repulsive, as in LAMMPS);
    * E(r) = int_r^h F dr' in J, the analytic integral of the piecewise cubic
      (:func:`pair_energy_curve`), so -dE/dr = F and E(h) = 0.

    LAMMPS stops with "Pair distance < table inner cutoff" if two atoms come closer
    than rlo.  Use with ``pair_style table linear n_points``.

    Returns the section keywords (``PairTableKeywords("FF", "SF")``).
    """
    h = float(support_radius)
    n_points = int(n_points)
    if not h > 0.0:
        raise ValueError("support_radius must be positive")
    if n_points < 2:
        raise ValueError("n_points must be at least 2")
    r_lo = h / n_points if inner_radius is None else float(inner_radius)
    if not 0.0 < r_lo < h:
        raise ValueError(f"inner_radius must lie in (0, support_radius), got {r_lo}")

    keywords = PairTableKeywords()
    index = np.arange(1, n_points + 1)
    parts = [
        "# PF-SPH pairwise force for LAMMPS pair_style table (written by pfsph)\n",
        "# F(r) = s [A psi(r; h/2) - psi(r; h)] (N, > 0 repulsive), E(r) = int_r^h F dr' (J)\n",
        "# nodes evenly spaced in r^2 (RSQ): LAMMPS uses these values without re-splining\n",
        f"# support radius h = {h:.17g} m\n",
    ]
    sections = ((keywords.fluid_fluid, fluid_fluid_strength, fluid_fluid_ratio, "fluid-fluid"),
                (keywords.solid_fluid, solid_fluid_strength, solid_fluid_ratio, "solid-fluid"))
    for keyword, strength, ratio, label in sections:
        strength, ratio = float(strength), float(ratio)
        table = PairTable(h, strength, ratio, n_points, r_lo)
        energy = pair_energy_curve(table.radius, h, strength, ratio)
        parts.append(f"\n# {label}: s = {strength:.17g} N, A = {ratio:.17g}\n")
        parts.append(f"{keyword}\nN {n_points} RSQ {r_lo:.17g} {h:.17g}\n\n")
        parts.append(_rows_text([index, table.radius, energy, table.force],
                                ["%d", _FULL, _FULL, _FULL]))

    Path(path).write_text("".join(parts))
    return keywords


# --------------------------------------------------------------------------- input script


def write_input_script(path, *, data_file, table_file, n_table_points, support_radius,
                       reference_density, sound_speed, viscosity,
                       gravity_vector=(0.0, -9.81, 0.0), time_step,
                       n_steps_variable="nsteps", periodic=(False, False, False),
                       neighbor_skin, neighbor_every=1, thermo_every=100,
                       dump_every=None, dump_file=None, dump_digits=10,
                       stages=None, notes=(), final_dump_step=None,
                       table_keywords: PairTableKeywords = PairTableKeywords()) -> Path:
    """Write the LAMMPS input script of a PF-SPH droplet run (mainline styles only).

    Parameters
    ----------
    data_file, table_file:
        Paths as LAMMPS should open them (relative to the run directory, usually).
    n_table_points:
        ``N`` of ``pair_style table linear N`` (use the table's n_points).
    support_radius:
        h in m, the cutoff of ``sph/rhosum``, ``sph/taitwater/morris`` and the table.
    reference_density, sound_speed, viscosity:
        rho0 (kg/m^3), c0 (m/s) and the dynamic viscosity mu (Pa s) of
        ``sph/taitwater/morris`` (pair_coeff order ``rho0 c0 mu h``).
    gravity_vector:
        Acceleration (m/s^2) on the fluid, written as ``fix gravity |g| vector ...``;
        omitted if zero.
    time_step:
        Delta t in s.
    n_steps_variable:
        Name of the LAMMPS variable holding the step count: ``run ${nsteps}``; pass it
        with ``-var nsteps N`` (``run_deck(..., variables={"nsteps": N})``).
    periodic:
        Three flags; periodic axes get boundary ``p``, the others ``m`` (shrink-wrapped
        with a minimum, so the box never cuts off a particle).
    neighbor_skin, neighbor_every:
        ``neighbor SKIN bin`` and ``neigh_modify every E delay 0 check yes``.
    thermo_every:
        Thermo output interval (``thermo_style custom step atoms ke cpu``).
    dump_every, dump_file, dump_digits:
        If ``dump_every`` is given, a ``dump custom`` with columns
        ``id type x y z vx vy vz c_particle_props[1] c_particle_props[2]`` (rho and drho
        from ``compute property/atom rho drho``, since ``dump custom`` has no ``rho``
        keyword; sorted by id, ``dump_digits`` significant digits) goes to
        ``dump_file`` (default ``dump.lammpstrj``; a ``*`` in it gives one file per
        frame).  After a step, LAMMPS' rho is the summed density plus dt/2 drho
        (``fix sph`` integrates drho after the force computation; see
        :func:`pfsph.lammps.engine.summed_density`).
    final_dump_step:
        With ``dump_file`` containing ``*``: also write the state after the last run
        (``write_dump``) as that frame, for a run whose length is not a multiple of
        ``dump_every``.
    stages:
        None: one ``run ${nsteps}``.  Otherwise a list of ``(steps, damping)``: each
        stage is a ``run steps``; a stage with ``damping`` (kg/s) runs with ``fix
        viscous`` on the fluid (force -damping v), pfsph's ``[relaxation]``.
    notes:
        Extra comment lines for the header (e.g. how the case's model differs).
    table_keywords:
        Section names of the table (as returned by :func:`write_pair_table`).

    Returns the path written.
    """
    h = float(support_radius)
    if not h > 0.0:
        raise ValueError("support_radius must be positive")
    if not float(time_step) > 0.0:
        raise ValueError("time_step must be positive")
    if len(periodic) != 3:
        raise ValueError("periodic needs three flags (x, y, z)")
    if not n_steps_variable.isidentifier():
        raise ValueError(f"invalid LAMMPS variable name {n_steps_variable!r}")
    gravity = np.asarray(gravity_vector, dtype=np.float64).reshape(3)
    g_magnitude = float(np.linalg.norm(gravity))

    boundary = " ".join("p" if flag else "m" for flag in periodic)
    data = _format_path(data_file)
    table = _format_path(table_file)
    sph_args = f"{float(reference_density):.17g} {float(sound_speed):.17g} " \
               f"{float(viscosity):.17g} {h:.17g}"

    lines = [
        "# PF-SPH droplet deck written by pfsph (mainline LAMMPS SPH package styles only).",
        "# NOTE: this is a different model from pfsph's default, of about the same cost:",
        "#   sph/taitwater/morris uses the Lucy kernel and the Tait EOS with gamma = 7",
        "#   (B = c0^2 rho0 / 7) plus Morris viscosity; sph/rhosum sums the density with",
        "#   the quartic kernel 3465/(512 pi h^3) (1 - r^2/h^2)^4; pfsph defaults to the",
        "#   Wendland C2 kernel and gamma = 3 (SPEC.md §1).",
        "# The PF-SPH pair force F = s [A psi(r; h/2) - psi(r; h)] comes from the table",
        "#   (section FF: fluid-fluid, SF: solid-fluid); type 1 = fluid, type 2 = solid.",
        *(f"# {line}" for line in notes),
        (f"# Run: lmp -in <this file> -var {n_steps_variable} <steps>" if stages is None
         else "# Run: lmp -in <this file>"),
        "",
        "units           si",
        "atom_style      sph",
        "dimension       3",
        f"boundary        {boundary}",
        "atom_modify     map array",
        "comm_modify     vel yes",
        f"read_data       {data}",
        "",
        f"group           fluid type {FLUID_TYPE}",
        f"group           solid type {SOLID_TYPE}",
        "",
        "pair_style      hybrid/overlay sph/rhosum 1 sph/taitwater/morris "
        f"table linear {int(n_table_points)}",
        f"pair_coeff      * * sph/rhosum {h:.17g}",
        f"pair_coeff      1 1 sph/taitwater/morris {sph_args}",
        f"pair_coeff      1 2 sph/taitwater/morris {sph_args}",
        f"pair_coeff      2 2 sph/taitwater/morris {sph_args}",
        f"pair_coeff      1 1 table {table} {table_keywords.fluid_fluid}",
        f"pair_coeff      1 2 table {table} {table_keywords.solid_fluid}",
        "",
        f"neighbor        {float(neighbor_skin):.17g} bin",
        f"neigh_modify    every {int(neighbor_every)} delay 0 check yes",
        "",
        "fix             integrate_fluid fluid sph",
        "fix             hold_solid solid sph/stationary",
    ]
    if g_magnitude > 0.0:
        direction = gravity / g_magnitude
        lines.append(f"fix             gravity_fluid fluid gravity {g_magnitude:.17g} vector "
                     + " ".join(f"{c:.17g}" for c in direction))
    lines += [
        "",
        f"timestep        {float(time_step):.17g}",
        "compute         particle_props all property/atom rho drho",
        "variable        speed atom sqrt(vx*vx+vy*vy+vz*vz)",
        "compute         max_speed fluid reduce max v_speed",
        "compute         rho_max fluid reduce max c_particle_props[1]",
        "compute         rho_min fluid reduce min c_particle_props[1]",
        f"thermo          {int(thermo_every)}",
        "thermo_style    custom step time ke c_max_speed c_rho_max c_rho_min cpu",
        "thermo_modify   norm no flush yes",
    ]
    if dump_every is not None:
        target = _format_path(dump_file if dump_file is not None else "dump.lammpstrj")
        lines += [
            f"dump            particles all custom {int(dump_every)} {target} "
            "id type x y z vx vy vz c_particle_props[1] c_particle_props[2]",
            f'dump_modify     particles sort id format float "%.{int(dump_digits)}g"',
        ]
    lines.append("")
    if stages is None:
        lines.append(f"run             ${{{n_steps_variable}}}")
    else:
        # With more than one MPI rank, the first set-up computes forces before fix sph
        # copies v into vest (setup_pre_force runs after the ghost atoms were made, and
        # data files cannot set vest): ghost atoms then carry vest = 0 and a droplet
        # that starts moving gets wrong viscous forces at step 0 near sub-domain
        # boundaries.  A "run 0" first sets vest, and the real run's set-up sends it
        # to the ghosts.
        lines += ["# set vest = v everywhere, ghost atoms included, before the first step",
                  "run             0 post no"]
        for k, (steps, damping) in enumerate(stages):
            if int(steps) <= 0:
                continue
            if damping:
                lines.append(f"fix             relax_{k} fluid viscous {float(damping):.17g}")
            lines.append(f"run             {int(steps)}")
            if damping:
                lines.append(f"unfix           relax_{k}")
    if dump_every is not None and final_dump_step is not None:
        target = (dump_file if dump_file is not None else "dump.lammpstrj").replace(
            "*", str(int(final_dump_step)))
        lines += ["# the last step is not a multiple of the dump interval: write it too",
                  f"write_dump      all custom {_format_path(target)} id type x y z vx vy vz "
                  "c_particle_props[1] c_particle_props[2] modify sort id format float "
                  f'"%.{int(dump_digits)}g"']
    lines.append("")

    path = Path(path)
    path.write_text("\n".join(lines))
    return path
