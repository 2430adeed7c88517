"""Parity of pfsph's LAMMPS-compatible mode with LAMMPS itself (``pfsph parity``).

Both engines start from identical particles and run the same steps; per-particle
positions and summed densities are compared at every dump.  The start is a droplet
touching a plate with gravity on, settled first by pfsph (a damped phase, which LAMMPS
does not model identically), so that the compared stretch is ordinary droplet
dynamics rather than the violent lattice start, where close encounters amplify
rounding differences by orders of magnitude within a few steps.

Sources of difference that remain are summation order (LAMMPS: full and half lists
in its own order, ghost atoms; pfsph: cell-sorted half lists and per-chunk sums) and
floating-point contraction; the formulas are the same (see
:mod:`pfsph.lammps.export`).
"""
from __future__ import annotations

import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..case import Case, case_from_dict
from ..particles import ParticleSet
from ..simulation import Simulation
from .engine import dump_files, read_dump, summed_density
from .export import export_case
from .runner import run_deck


def parity_case(radius=0.3e-3, steps=200, time_step=1e-6, spacing=5e-5) -> Case:
    """A small droplet touching a plate (LAMMPS-compatible model, gravity on)."""
    half = 2.0 * radius
    return case_from_dict({
        "case": {"name": "lammps_parity"},
        "resolution": {"lattice_spacing": spacing},
        "material": {"eos_exponent": 7.0},
        "model": {"kernel": "lucy", "density_kernel": "quartic", "pair_force": "table"},
        "forces": {"solid_fluid_strength": 1.3e-6 * spacing / 5e-5},
        "bodies": [
            {"kind": "fluid_sphere", "centre": [0.0, radius + spacing, 0.0], "radius": radius},
            {"kind": "solid_plate", "x_range": [-half, half], "z_range": [-half, half],
             "top": 0.0, "thickness": 4 * spacing},
        ],
        "time": {"time_step": time_step, "steps": steps},
        "output": {"snapshot_every": max(1, steps // 10), "diagnostics_every": max(1, steps // 10)},
        "guard": {"max_compression": 1.0, "max_speed": 30.0},
    })


def settled_particles(case: Case, steps=300, damping_time=2e-5) -> ParticleSet:
    """pfsph's state after ``steps`` damped steps (a -= v / damping_time) from the
    lattice start, as a new initial particle set (ordered by id)."""
    d = case.to_dict()
    d["time"]["steps"] = steps
    d["relaxation"] = {"duration": steps * case.time.time_step * 2, "damping_time": damping_time}
    sim = Simulation.from_case(case_from_dict(d))
    for _ in range(steps):
        sim.step()
    fo = np.argsort(sim.fluid_id, kind="stable")
    so = np.argsort(sim.solid_id, kind="stable")
    return ParticleSet(sim.fluid_pos[fo].copy(), sim.fluid_vel[fo].copy(), sim.solid_pos[so].copy())


@dataclass
class ParityRow:
    step: int
    max_position_error: float        # max |x_pfsph - x_lammps| / lattice spacing
    max_fluid_density_error: float   # max |rho_pfsph / rho_lammps - 1|
    max_solid_density_error: float
    max_displacement: float = 0.0    # max |x(step) - x(0)| / lattice spacing, pfsph fluid


@dataclass
class ParityResult:
    rows: list
    n_fluid: int
    n_solid: int
    pfsph_seconds: float
    lammps_seconds: float
    lammps_procs: int


def run_parity(case: Case | None = None, particles: ParticleSet | None = None, *,
               n_procs: int = 1, workdir=None) -> ParityResult:
    """Run ``case`` from ``particles`` in both engines and compare at every dump."""
    case = parity_case() if case is None else case
    particles = settled_particles(case) if particles is None else particles
    tmp = tempfile.TemporaryDirectory(prefix="pfsph-parity-") if workdir is None else None
    deck_dir = Path(workdir if workdir is not None else tmp.name)
    try:
        deck = export_case(case, deck_dir, particles=particles)
        t0 = time.perf_counter()
        run_deck(deck_dir, deck.input_file, n_procs=n_procs, timeout_s=600)
        lammps_seconds = time.perf_counter() - t0
        frames = dict(dump_files(deck_dir))

        t0 = time.perf_counter()
        sim = Simulation(case, particles)
        pfsph_seconds = time.perf_counter() - t0
        rows = []
        nf = sim.n_fluid
        dx = case.resolution.lattice_spacing
        start = sim.fluid_pos[np.argsort(sim.fluid_id, kind="stable")].copy()
        for step in range(deck.n_steps + 1):
            if step > 0:
                t0 = time.perf_counter()
                sim.step()
                pfsph_seconds += time.perf_counter() - t0
            if step not in frames:
                continue
            frame = read_dump(frames[step])
            rho = summed_density(frame, deck.time_step)
            fo = np.argsort(sim.fluid_id, kind="stable")
            so = np.argsort(sim.solid_id, kind="stable")
            dpos = np.abs(frame.positions[:nf] - sim.fluid_pos[fo]).max() / dx
            dfl = np.abs(rho[:nf] / sim.fluid_rho[fo] - 1.0).max()
            dso = np.abs(rho[nf:] / sim.solid_rho[so] - 1.0).max() if sim.n_solid else 0.0
            moved = np.sqrt(((sim.fluid_pos[fo] - start) ** 2).sum(axis=1)).max() / dx
            rows.append(ParityRow(step, float(dpos), float(dfl), float(dso), float(moved)))
    finally:
        if tmp is not None:
            tmp.cleanup()
    return ParityResult(rows, particles.n_fluid, particles.n_solid, pfsph_seconds,
                        lammps_seconds, n_procs)


def format_parity(result: ParityResult) -> str:
    lines = [f"parity: {result.n_fluid} fluid + {result.n_solid} solid particles, "
             f"LAMMPS on {result.lammps_procs} rank(s)",
             "  step   max|dx|/dx   max|drho/rho| fluid   max|drho/rho| solid   moved/dx"]
    for r in result.rows:
        lines.append(f"  {r.step:4d}   {r.max_position_error:10.3e}   "
                     f"{r.max_fluid_density_error:19.3e}   {r.max_solid_density_error:19.3e}   "
                     f"{r.max_displacement:8.3f}")
    lines.append(f"wall time: pfsph {result.pfsph_seconds:.2f} s (set-up and steps), "
                 f"LAMMPS {result.lammps_seconds:.2f} s (whole lmp process)")
    return "\n".join(lines)
