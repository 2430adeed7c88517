"""``pfsph info``: what a case will cost before it is run."""
from __future__ import annotations

import time

import numpy as np

from .case import Case
from .simulation import Simulation


def neighbours_within_support(sim: Simulation) -> tuple[float, float]:
    """Mean number of fluid and of solid neighbours within h per fluid particle
    (the fluid list is a half list: every pair counts for both particles)."""
    def mean_inside(lst, cand):
        if sim.n_fluid == 0 or lst.index.size == 0:
            return 0.0
        rows, cols = lst.pairs()
        d = sim.fluid_pos[rows] - cand[cols]
        d -= sim.length * np.rint(d * sim.inv_length)
        return float(np.count_nonzero(np.einsum("ij,ij->i", d, d) < sim.h**2)) / sim.n_fluid
    return 2.0 * mean_inside(sim.ff, sim.fluid_pos), mean_inside(sim.fs, sim.solid_pos)


def case_info(case: Case, timing_steps: int = 10) -> dict:
    """Particle counts, neighbours, the Eq. 17 limits, memory and a run-time estimate
    (from ``timing_steps`` timed steps after a warm-up step)."""
    t0 = time.perf_counter()
    sim = Simulation.from_case(case)
    setup = time.perf_counter() - t0
    nb_fluid, nb_solid = neighbours_within_support(sim)
    limits = sim.time_step_limits()
    memory = sum(a.nbytes for a in sim.state_arrays().values() if isinstance(a, np.ndarray))
    memory += sum(lst.index.nbytes + lst.start.nbytes + lst.count.nbytes
                  for lst in (sim.ff, sim.fs, sim.sf))
    sim.step()
    t1 = time.perf_counter()
    steps = 0
    try:
        for steps in range(1, timing_steps + 1):
            sim.step()
    finally:
        per_step = (time.perf_counter() - t1) / max(steps, 1)
    dt = case.time.time_step or min(limits.values()) * case.time.safety
    return {
        "name": case.name,
        "n_fluid": sim.n_fluid,
        "n_solid": sim.n_solid,
        "lattice_spacing": case.resolution.lattice_spacing,
        "support_radius": case.resolution.support_radius,
        "particle_mass": case.resolution.particle_mass,
        "fluid_neighbours": nb_fluid,
        "solid_neighbours": nb_solid,
        "time_step": dt,
        "time_step_limits": limits,
        "steps": case.time.n_steps,
        "simulated_time": case.time.end_time or case.time.n_steps * dt,
        "memory_bytes": memory,
        "seconds_per_step": per_step,
        "estimated_run_time": per_step * case.time.n_steps,
        "setup_time": setup,
    }


def format_info(info: dict) -> str:
    lim = info["time_step_limits"]
    lines = [
        f"case {info['name']}",
        f"  particles        {info['n_fluid']} fluid, {info['n_solid']} solid",
        f"  resolution       dx = {info['lattice_spacing']:.4g} m, h = {info['support_radius']:.4g} m"
        f" ({info['support_radius'] / info['lattice_spacing']:.3g} dx), m = {info['particle_mass']:.4g} kg",
        f"  neighbours       {info['fluid_neighbours']:.1f} fluid + {info['solid_neighbours']:.1f} solid"
        " within h per fluid particle (initial)",
        f"  time step        {info['time_step']:.4g} s; limits (Eq. 17): sound speed "
        f"{lim['sound_speed']:.4g} s, acceleration {lim['acceleration']:.4g} s, "
        f"viscous {lim['viscous']:.4g} s",
        f"  run              {info['steps']} steps, {info['simulated_time'] * 1e3:.4g} ms simulated",
        f"  memory           {info['memory_bytes'] / 2**20:.1f} MiB for particles and neighbour lists",
        f"  cost             {info['seconds_per_step'] * 1e3:.2f} ms/step now (lattice start), "
        f"estimated run time {info['estimated_run_time']:.0f} s",
    ]
    return "\n".join(lines)
