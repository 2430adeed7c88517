"""``pfsph bench``: pfsph against LAMMPS on the paper's reference sessile droplet.

The case: R0 = 0.8 mm droplet on the 5e-5 m lattice (about 17 000 fluid particles),
centre 0.9 mm above the top of a 4 x 4 x 0.2 mm plate, gravity on, dt = 1e-6 s.  Both
engines start from the identical particle set (the lattice start), run the same
number of steps on two cores (pfsph: two Numba threads;
LAMMPS: two MPI ranks) and are timed over their step loops only (LAMMPS' "Loop
time"; pfsph after one warm-up step).  Both run LAMMPS' model: pfsph in its
LAMMPS-compatible mode (Lucy kernel, quartic density sum, tabulated pair force,
gamma = 7; see :mod:`pfsph.lammps.export`), which agrees with LAMMPS to rounding.  With the paper's Wendland C2 and gamma = 3 the
undamped lattice start is not a stable stretch: its focusing compression wave takes
the centre past rho = 2 rho0 near step 145 (the paper's cases start with a settling
phase, ``[relaxation]``).  The per-step cost of the two pfsph kernels is the same.  The scaling part times pfsph alone on about 4k, 17k and 70k fluid particles.
"""
from __future__ import annotations

import tempfile
import time
from pathlib import Path

import numba

from .case import case_from_dict
from .simulation import Simulation


# LAMMPS neighbour settings of the anchor deck (shared/anchors/lammps-droplet): with a
# larger skin and a check every step, LAMMPS' dynamics bring two fluid particles
# closer than the table's inner cutoff near step 250 and it stops ("Pair distance <
# table inner cutoff"), as the anchor notes record; these settings run through.
LAMMPS_SKIN = 1e-5      # m
LAMMPS_EVERY = 5        # steps between neighbour-list checks


def reference_case(radius=0.8e-3, *, steps=200, plate_half_width=None, gap=1e-4, skin=0.1):
    """The reference sessile droplet (sizes scale the plate with the radius: 5 R0 wide)."""
    half = plate_half_width if plate_half_width is not None else 2.5 * radius
    return case_from_dict({
        "case": {"name": f"bench_R{radius * 1e3:.2f}mm"},
        # the model LAMMPS runs (pfsph's LAMMPS-compatible mode: Lucy kernel, quartic
        # density sum, tabulated pair force, Tait gamma = 7), so that both engines
        # compute the same thing and follow the same trajectory from the lattice start
        "model": {"neighbour_skin": skin, "kernel": "lucy", "density_kernel": "quartic",
                  "pair_force": "table"},
        "material": {"eos_exponent": 7.0},
        "bodies": [
            {"kind": "fluid_sphere", "centre": [0.0, radius + gap, 0.0], "radius": radius},
            {"kind": "solid_plate", "x_range": [-half, half], "z_range": [-half, half],
             "top": 0.0, "thickness": 2e-4},
        ],
        "time": {"time_step": 1e-6, "steps": steps},
        # the lattice start's inward compression wave focuses in the centre (rho/rho0 - 1
        # passes 0.5 near step 115 even with gamma = 7) and surface particles are flung
        # off faster than c (LAMMPS saw one at 11 m/s): allow both, as LAMMPS does
        "guard": {"max_compression": 1.0, "max_speed": 30.0},
    })


def time_pfsph(case, steps, warmup=1):
    """Seconds per step of pfsph over ``steps`` steps after ``warmup`` steps."""
    sim = Simulation.from_case(case)
    for _ in range(warmup):
        sim.step()
    t0 = time.perf_counter()
    for _ in range(steps):
        sim.step()
    return (time.perf_counter() - t0) / steps, sim


def time_lammps(case, steps, n_procs, workdir):
    """Seconds per step of LAMMPS on the same particles (its "Loop time")."""
    from .lammps import deck, runner
    from .particles import build_particles

    particles = build_particles(case)
    res, mat, frc = case.resolution, case.material, case.forces
    workdir = Path(workdir)
    deck.write_data_file(workdir / "droplet.data", particles.fluid_positions,
                         particles.solid_positions, res.particle_mass,
                         mat.reference_density, mat.reference_density,
                         case.domain.lower, case.domain.upper, particles.fluid_velocities)
    n_table = 2000
    deck.write_pair_table(workdir / "pf.table", res.support_radius, frc.fluid_fluid_strength,
                          frc.fluid_fluid_ratio, frc.solid_fluid_strength,
                          frc.solid_fluid_ratio, n_points=n_table)
    deck.write_input_script(workdir / "droplet.lmp", data_file="droplet.data",
                            table_file="pf.table", n_table_points=n_table,
                            support_radius=res.support_radius,
                            reference_density=mat.reference_density,
                            sound_speed=mat.sound_speed, viscosity=mat.viscosity,
                            gravity_vector=case.gravity, time_step=case.time.time_step,
                            neighbor_skin=LAMMPS_SKIN, neighbor_every=LAMMPS_EVERY,
                            thermo_every=max(steps // 3, 1))
    run = runner.run_deck(workdir, "droplet.lmp", n_procs=n_procs, variables={"nsteps": steps})
    return run.seconds_per_step, run


def run_benchmark(steps=200, scaling_steps=40, threads=2, n_procs=2, with_lammps=True,
                  scaling=True, repeats=3, echo=print) -> dict:
    """Run the benchmark; returns the numbers and prints a report through ``echo``.

    The two engines are timed alternately ``repeats`` times (pfsph, LAMMPS, pfsph, ...)
    and the ratio is that of the medians: on a shared machine the speed of both drifts
    by tens of percent over minutes, and alternating exposes both to the same drift."""
    import statistics
    if repeats < 1:
        raise ValueError(f"repeats = {repeats}: must be at least 1")
    numba.set_num_threads(min(threads, numba.config.NUMBA_NUM_THREADS))
    out = {"threads": numba.get_num_threads(), "steps": steps, "repeats": repeats}
    case = reference_case(steps=steps)
    # compile (or load the cache) outside the timing
    time_pfsph(reference_case(0.3e-3, steps=2), 1)
    pf_times, lmp_times = [], []
    sim = run = None
    for k in range(repeats):
        sps, sim = time_pfsph(case, steps)
        pf_times.append(sps)
        echo(f"run {k + 1}/{repeats}: pfsph  ({out['threads']} threads): {sps:.4f} s/step "
             f"({sim.n_rebuilds} neighbour-list builds)")
        if with_lammps:
            with tempfile.TemporaryDirectory(prefix="pfsph-bench-") as tmp:
                lsps, run = time_lammps(case, steps, n_procs, tmp)
            lmp_times.append(lsps)
            echo(f"run {k + 1}/{repeats}: LAMMPS ({n_procs} MPI ranks): {lsps:.4f} s/step")
    sps = statistics.median(pf_times)
    out.update(n_fluid=sim.n_fluid, n_solid=sim.n_solid, pfsph_s_per_step=sps,
               pfsph_s_per_step_all=pf_times, pfsph_rebuilds=sim.n_rebuilds)
    echo(f"reference droplet: {sim.n_fluid} fluid + {sim.n_solid} solid particles, "
         f"{steps} steps from the lattice start, dt = 1e-6 s")
    echo(f"pfsph  ({out['threads']} threads): median {sps:.4f} s/step = {1 / sps:.1f} steps/s")
    if scaling:
        rows = []
        for radius in (0.5e-3, 0.8e-3, 1.28e-3):
            s, ssim = time_pfsph(reference_case(radius, steps=scaling_steps), scaling_steps)
            rows.append((ssim.n_fluid, ssim.n_solid, s))
            echo(f"scaling: {ssim.n_fluid:6d} fluid + {ssim.n_solid:6d} solid: {s:.4f} s/step, "
                 f"{s / ssim.n_fluid * 1e6:.3f} us per fluid particle and step")
        out["scaling"] = rows
    if with_lammps:
        lsps = statistics.median(lmp_times)
        out["lammps_s_per_step"] = lsps
        out["lammps_s_per_step_all"] = lmp_times
        out["lammps_procs"] = n_procs
        echo(f"LAMMPS ({n_procs} MPI ranks): median {lsps:.4f} s/step = {1 / lsps:.1f} steps/s "
             f"({run.n_atoms} atoms)")
        out["ratio"] = lsps / sps
        echo(f"pfsph / LAMMPS speed ratio: {out['ratio']:.2f}")
    return out
