"""``pfsph info``: what a case will cost before it is run."""
from __future__ import annotations

import time

import numpy as np
from scipy.optimize import brentq

from .case import Case
from .forces import cohesive_pressure
from .physics import pressure_from_density
from .simulation import Simulation


def _fluid_cohesive_pressure(case: Case, rho) -> float:
    """The fluid-fluid pair forces' cohesive pressure (Pa) of the case's liquid at density rho."""
    f = case.forces
    return cohesive_pressure(rho / case.resolution.particle_mass, case.resolution.support_radius,
                             f.fluid_fluid_strength, f.fluid_fluid_ratio)


def cohesion_estimate(case: Case) -> dict:
    """How far the fluid-fluid pair forces compress the bulk liquid: the density at
    which the EOS pressure (Eq. 14) balances the cohesive pressure of the pair forces
    (:func:`pfsph.forces.cohesive_pressure`, g(r) = 1), P(rho) + P_F(rho / m) = 0,
    the Laplace pressure neglected.  With ``sound_speed`` fixed this grows with
    resolution at fixed sigma (P_F ~ 1/dx); a sound speed ~ dx^(-1/2) keeps it.

    Returns ``cohesive_pressure`` (Pa, at rho0), ``bulk_density`` (kg/m^3; inf when
    the EOS cannot balance it, eos_exponent <= 2) and ``bulk_compression``
    (rho/rho0 - 1).  On the Table I droplet (dx = 5e-5 m) at the calibrated s_ff =
    5.338e-6 N it gives 1259 kg/m^3 against a measured mean summation density of 1281."""
    mat = case.material
    rho0 = mat.reference_density

    def balance(rho):
        return (pressure_from_density(rho, rho0, mat.sound_speed, mat.eos_exponent)
                + _fluid_cohesive_pressure(case, rho))

    rho = float("inf")
    if balance(rho0) >= 0.0:
        rho = rho0
    else:
        hi = 2.0 * rho0
        while balance(hi) < 0.0 and hi < 100.0 * rho0:
            hi *= 2.0
        if balance(hi) >= 0.0:
            rho = brentq(balance, rho0, hi, xtol=1e-9 * rho0)
    return {"cohesive_pressure": _fluid_cohesive_pressure(case, rho0), "bulk_density": rho,
            "bulk_compression": rho / rho0 - 1.0}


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


def sound_speed_for_compression(case: Case, compression: float) -> float:
    """The sound speed (m/s) at which the bulk compression of :func:`cohesion_estimate`
    equals ``compression`` (rho/rho0 - 1 > 0): Eq. 14 solved for c at that density,
    c^2 = -P_F(rho) gamma / (rho0 [(rho/rho0)^gamma - 1])."""
    if not compression > 0.0:
        raise ValueError(f"compression = {compression!r}: must be > 0")
    mat = case.material
    p_f = _fluid_cohesive_pressure(case, mat.reference_density * (1.0 + compression))
    if p_f >= 0.0:
        return 0.0
    return float(np.sqrt(-p_f * mat.eos_exponent
                         / (mat.reference_density * ((1.0 + compression) ** mat.eos_exponent - 1.0))))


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
        **cohesion_estimate(case),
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
        f"  cohesion         pair-force pressure {info['cohesive_pressure']:.4g} Pa at rho0; bulk "
        f"density {info['bulk_density']:.4g} kg/m^3 (rho/rho0 - 1 = {info['bulk_compression']:.3g})",
        f"  memory           {info['memory_bytes'] / 2**20:.1f} MiB for particles and neighbour lists",
        f"  cost             {info['seconds_per_step'] * 1e3:.2f} ms/step now (lattice start), "
        f"estimated run time {info['estimated_run_time']:.0f} s",
    ]
    return "\n".join(lines)
