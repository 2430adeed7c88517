"""``pfsph export lammps``: a complete LAMMPS deck for any pfsph case.

The deck directory holds::

    DIR/in.pfsph          input script (mainline SPH-package styles only)
    DIR/particles.data    atom_style sph data file: type 1 fluid (ids 1..n_fluid,
                          pfsph particle id + 1), type 2 solid
    DIR/pair_forces.table the PF-SPH pair force F(r) (Eq. 11-12) for pair_style table
    DIR/case.toml         the fully resolved pfsph case
    DIR/export.json       what the converter needs (steps, dt, dump cadence, notes)
    DIR/dumps/            written by LAMMPS: one dump file per snapshot

Run it with ``mpirun -np N lmp -in in.pfsph`` in DIR (or ``pfsph run CASE --engine
lammps``, which also converts the dumps into pfsph snapshots).

What LAMMPS computes (src/SPH of LAMMPS, read for this port): the density by
summation over all neighbours with the quartic kernel (``sph/rhosum``), the Tait EOS
with gamma = 7, pressure and Morris viscosity with the Lucy kernel
(``sph/taitwater/morris``, using the extrapolated velocity), the pair force by linear
interpolation in r^2 of the table (``table linear``), and the modified velocity
Verlet of Eq. 16 (``fix sph``; ``fix sph/stationary`` for the solid).  pfsph runs
exactly that model with ``kernel = "lucy"``, ``density_kernel = "quartic"``,
``pair_force = "table"``, ``eos_exponent = 7`` and ``solid_density = "summation"``
(see ``examples/lammps_parity.toml``).  Any other case is exported with LAMMPS'
model, and the deck's header lists every difference.
"""
from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
import tomli_w

from .. import __version__
from ..case import Case, CaseError
from ..integrator import time_step_limits
from ..particles import build_particles
from .deck import write_data_file, write_input_script, write_pair_table

INPUT_FILE = "in.pfsph"
DATA_FILE = "particles.data"
TABLE_FILE = "pair_forces.table"
DUMP_PATTERN = "dumps/dump.*.txt"
DUMP_DIGITS = 17          # positions and densities round-trip float64


@dataclass
class ExportedDeck:
    """A deck written by :func:`export_case`."""

    directory: Path
    n_steps: int
    time_step: float
    dump_every: int
    n_fluid: int
    n_solid: int
    notes: list = field(default_factory=list)
    input_file: str = INPUT_FILE

    def to_json(self) -> dict:
        d = asdict(self)
        d["directory"] = str(self.directory)
        return d


def model_differences(case: Case) -> list[str]:
    """How LAMMPS' SPH styles differ from the case's model (empty: identical model)."""
    m, mat = case.model, case.material
    notes = []
    if m.kernel != "lucy":
        notes.append(f"pressure/viscosity kernel: case {m.kernel}, LAMMPS Lucy "
                     "(sph/taitwater/morris)")
    density_kernel = m.density_kernel or m.kernel
    if density_kernel != "quartic":
        notes.append(f"density kernel: case {density_kernel}, LAMMPS quartic (sph/rhosum)")
    if mat.eos_exponent != 7.0:
        notes.append(f"EOS exponent: case gamma = {mat.eos_exponent:g}, LAMMPS 7 "
                     "(sph/taitwater/morris, B = c0^2 rho0 / 7)")
    if m.pair_force != "table":
        notes.append("pair force: case analytic Eq. 11-12, LAMMPS the table (linear in r^2, "
                     f"{m.table_points} points)")
    if m.solid_density != "summation":
        notes.append(f"solid density: case {m.solid_density}, LAMMPS summation over "
                     "fluid and solid neighbours")
    if case.relaxation.duration > 0:
        notes.append("relaxation: LAMMPS damps with fix viscous on v(t + dt/2), pfsph on "
                     "the extrapolated velocity of Eq. 16b")
        r = case.relaxation
        if r.final_damping_time != r.damping_time:
            notes.append("relaxation: LAMMPS damps with the initial damping_time throughout, "
                         "pfsph ramps it to final_damping_time")
    if case.equilibrium.check_every > 0:
        notes.append("[equilibrium]: LAMMPS runs all steps (no early stop when static)")
    if case.gravity_above is not None:
        notes.append(f"gravity: case on the fluid above y = {case.gravity_above:g} m only, "
                     "LAMMPS fix gravity on all of it")
    return notes


def _fixed_time_step(case: Case) -> float:
    tc = case.time
    if tc.time_step is not None:
        return tc.time_step
    res, mat = case.resolution, case.material
    lim = time_step_limits(res.support_radius, mat.sound_speed, mat.viscosity, 0.0,
                           mat.reference_density)
    suggest = tc.safety * min(lim["sound_speed"], lim["viscous"])
    raise CaseError(f"time.time_step = 'auto': LAMMPS needs a fixed time step; "
                    f"set time.time_step (e.g. {suggest:.3g} s, {tc.safety:g} x the Eq. 17a/17c "
                    "limits, if accelerations stay moderate)")


def export_case(case: Case, out_dir, *, particles=None, neighbor_every: int = 1) -> ExportedDeck:
    """Write the LAMMPS deck of ``case`` into ``out_dir`` (created; files replaced)."""
    moving = [n for n, b in enumerate(case.bodies) if not b.is_fluid and any(b.velocity)]
    if moving:
        raise CaseError(f"bodies[{moving[0]}].velocity: moving solid bodies are not exported "
                        "to LAMMPS yet (they would need 'fix move linear'); run this case "
                        "with the pfsph engine")
    dt = _fixed_time_step(case)
    n_steps = case.time.n_steps
    if particles is None:
        particles = build_particles(case)
    out = Path(out_dir)
    (out / "dumps").mkdir(parents=True, exist_ok=True)
    for stale in (out / "dumps").glob("dump.*.txt"):
        stale.unlink()

    res, mat, frc, model = case.resolution, case.material, case.forces, case.model
    h = res.support_radius
    write_data_file(out / DATA_FILE, particles.fluid_positions, particles.solid_positions,
                    res.particle_mass, mat.reference_density, mat.reference_density,
                    case.domain.lower, case.domain.upper, particles.fluid_velocities)
    keywords = write_pair_table(out / TABLE_FILE, h, frc.fluid_fluid_strength,
                                frc.fluid_fluid_ratio, frc.solid_fluid_strength,
                                frc.solid_fluid_ratio, n_points=model.table_points,
                                inner_radius=model.table_inner_radius)
    relax_steps = 0
    if case.relaxation.duration > 0:
        relax_steps = min(n_steps, int(np.ceil(case.relaxation.duration / dt - 1e-9)))
    damping = res.particle_mass / case.relaxation.damping_time if relax_steps else None
    stages = [(relax_steps, damping), (n_steps - relax_steps, None)]
    notes = model_differences(case)
    header = [f"case {case.name!r} exported by pfsph {__version__}; "
              f"{n_steps} steps of {dt:.6g} s"]
    header += (["the case's model differs from what LAMMPS computes:"]
               + [f"  - {n}" for n in notes]) if notes else \
        ["the case uses LAMMPS' model exactly (pfsph's LAMMPS-compatible mode)"]
    write_input_script(out / INPUT_FILE, data_file=DATA_FILE, table_file=TABLE_FILE,
                       n_table_points=model.table_points, support_radius=h,
                       reference_density=mat.reference_density, sound_speed=mat.sound_speed,
                       viscosity=mat.viscosity, gravity_vector=case.gravity, time_step=dt,
                       periodic=case.domain.periodic, neighbor_skin=model.neighbour_skin * h,
                       neighbor_every=neighbor_every,
                       thermo_every=max(1, min(case.output.diagnostics_every, n_steps)),
                       dump_every=case.output.snapshot_every, dump_file=DUMP_PATTERN,
                       dump_digits=DUMP_DIGITS, stages=stages, notes=header,
                       final_dump_step=(n_steps if n_steps % case.output.snapshot_every else None),
                       table_keywords=keywords)
    (out / "case.toml").write_text(tomli_w.dumps(case.to_dict()))
    deck = ExportedDeck(out, n_steps, dt, case.output.snapshot_every, particles.n_fluid,
                        particles.n_solid, notes)
    (out / "export.json").write_text(json.dumps(deck.to_json(), indent=2) + "\n")
    return deck
