"""Surface tension of planar liquid films, by the energy route and mechanically
(Kirkwood-Buff): the check of the Young-Laplace fit of
:mod:`pfsph.studies.surface_tension` (paper Eq. 18-19).

A liquid film, periodic in x and z with a free surface above and below, no gravity,
settles (damped 4 ms, the damping time ramped from 10 us to 1 ms, then 2 ms free).
Over the snapshots of the last ms:

* ``sigma``: the energy of its particles above that of as many bulk particles (its
  middle third's mean), per area of its two surfaces
  (:func:`pfsph.measure.energy.film_surface_energy`), the surface tension of
  Young's and Laplace's laws; it agrees between films and with free droplets to 2-3 %;
* ``sigma_kirkwood_buff``: the film's P_N - P_T summed over all its particles
  (:func:`pfsph.measure.virial.kirkwood_buff_tension`), which also counts the static
  stress that the particles' packing holds at rest and so scatters by 30 % with the
  film's start and size;
* the middle third's normal pressure P_N, 0 at rest (a check).

``--target`` calibrates s_ff on the energy route (secant steps, each a full study).

The film starts on a cubic lattice at the liquid's mean-field bulk density
(:func:`pfsph.info.cohesion_estimate`), spacing dx (rho0 / rho_b)^(1/3), so that it
need not settle by squeezing: started at rho0 it can only shrink in thickness, not in
its periodic width.  The particles keep the mass rho0 dx^3 of the case's lattice.
The Kirkwood-Buff sum still depends on the start, by about 30 % between starts (the
static stress that the packing holds at rest is of first order in its strain); the
energy route, of second order, agrees to 2-3 % (docs/validation.md, *Surface
tension, by the energy route*).
"""
from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from ..case import case_from_dict
from .common import PAPER, last_window, model_record, store_result

SIZES = ((16, 20), (24, 20), (16, 30), (24, 30))   # (periodic cells, layers)


def film_start(path, cells, layers, spacing) -> Path:
    """Write the film's start: ``cells`` x ``layers`` x ``cells`` particles on a cubic
    lattice of ``spacing`` (m), its lowest layer at y = 0, at rest."""
    from ..io.vtk import write_snapshot
    g = (np.arange(cells) + 0.5) * spacing
    x, y, z = np.meshgrid(g, np.arange(layers) * spacing, g, indexing="ij")
    pos = np.column_stack([x.ravel(), y.ravel(), z.ravel()])
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    write_snapshot(path, pos, {"kind": np.zeros(len(pos), dtype=np.int32),
                               "velocity": np.zeros_like(pos),
                               "density": np.full(len(pos), 1000.0)}, 0.0, 0)
    return path


def film_case(start_dir, *, cells=16, layers=20, lattice_spacing=5e-5,
              fluid_fluid_strength=None, settle_time=4e-3, end_time=6e-3, density=None,
              material=None, **model):
    """The film case; its start (``film_start``) is written into ``start_dir``.
    ``density``: the lattice's density (default: the bulk density of
    :func:`pfsph.info.cohesion_estimate`); ``material`` / ``model``: entries of the
    case's [material] / [model] sections."""
    if cells < 1 or layers < 1:
        raise ValueError(f"film of {cells} cells and {layers} layers: both must be >= 1")
    dx = lattice_spacing
    name = f"film_{cells}x{layers}"
    forces = {} if fluid_fluid_strength is None else {"fluid_fluid_strength": fluid_fluid_strength}

    def raw(spacing, start=None):
        width, thickness = cells * spacing, layers * spacing
        d = {"case": {"name": name},
             "resolution": {"lattice_spacing": dx},
             "forces": forces,
             "gravity": {"magnitude": 0.0},
             "domain": {"lower": [0.0, -thickness, 0.0], "upper": [width, 2 * thickness, width],
                        "periodic_x": True, "periodic_z": True},
             "bodies": [{"kind": "fluid_box", "lower": [0.0, 0.0, 0.0],
                         "upper": [width - spacing / 2, thickness - spacing / 2, width - spacing / 2]}],
             "time": {"time_step": "auto", "safety": 0.8, "end_time": end_time},
             "relaxation": {"duration": settle_time, "damping_time": 1e-5,
                            "final_damping_time": 1e-3},
             "output": {"snapshot_every": 20, "checkpoint_every": 5000, "diagnostics_every": 20},
             "guard": {"max_compression": 0.5}}
        if model:
            d["model"] = dict(model)
        if material:
            d["material"] = dict(material)
        if start is not None:
            d["initial"] = {"snapshot": str(Path(start).resolve())}
        return d

    if density is None:
        from ..info import cohesion_estimate
        density = cohesion_estimate(case_from_dict(raw(dx)))["bulk_density"]
    if not 0 < density < float("inf"):
        raise ValueError(f"film lattice density {density!r} kg/m^3: must be positive and finite")
    spacing = dx * (1000.0 / density) ** (1.0 / 3.0) if density != 1000.0 else dx
    start = film_start(Path(start_dir) / f"{name}_start.vtu", cells, layers, spacing)
    return case_from_dict(raw(spacing, start))


def measure_film(run_dir, window=1e-3) -> dict:
    """Mean sigma (energy route; Kirkwood-Buff: ``sigma_kirkwood_buff``) over the
    snapshots of the last ``window`` seconds of a film run, its standard error over
    them, the middle third's normal pressure P_N (0 at rest), its mean density and the
    film's thickness."""
    from ..measure.energy import film_surface_energy
    from ..measure.virial import kirkwood_buff_tension, particle_virial_tensor
    from ..particles import ParticleSet
    from ..simulation import Simulation
    case, snaps = last_window(run_dir, window)
    rows = []
    for snap in snaps:
        fluid = np.asarray(snap.fields["kind"]) == 0
        sim = Simulation(case, ParticleSet(snap.positions[fluid], snap.fields["velocity"][fluid],
                                           np.zeros((0, 3))))
        y = sim.fluid_pos[:, 1]
        lo, hi = np.percentile(y, (100 / 3, 200 / 3))
        mid = (y >= lo) & (y <= hi)
        w = particle_virial_tensor(sim)
        v = sim.fluid_vel[mid] - sim.fluid_vel[mid].mean(axis=0)
        normal = ((w[mid, 1, 1].sum() + sim.mass * float(v[:, 1] @ v[:, 1]))
                  / (sim.mass * float(np.sum(sim.fluid_inv_rho[mid]))))
        rows.append((snap.time, kirkwood_buff_tension(sim), normal,
                     float(np.mean(1.0 / sim.fluid_inv_rho[mid])), float(y.max() - y.min()),
                     film_surface_energy(sim)))
    rows = np.array(rows)
    n = len(rows)
    def se(col):
        return float(rows[:, col].std(ddof=1) / np.sqrt(n)) if n > 1 else 0.0
    return {"times": rows[:, 0].tolist(), "sigma": float(rows[:, 5].mean()), "sigma_se": se(5),
            "sigma_kirkwood_buff": float(rows[:, 1].mean()), "sigma_kirkwood_buff_se": se(1),
            "middle_normal_pressure": float(rows[:, 2].mean()),
            "middle_density": float(rows[:, 3].mean()), "thickness": float(rows[:, 4].mean()),
            "n_fluid": int(sim.n_fluid)}


def run_study(out_dir, *, sizes=SIZES, lattice_spacing=5e-5, fluid_fluid_strength=None,
              workers=1, scheduler=None, progress=True, results_dir=None, store=True,
              name="surface_tension_film", **model) -> dict:
    """Run the films of ``sizes`` ((cells, layers), ...) through the sweep runner,
    measure each and store sigma's mean over them with the spread between films."""
    from ..sweep import run_sweep, sweep_from_cases
    out_dir = Path(out_dir)
    cases = {f"film_{c}x{n}": film_case(out_dir / "starts", cells=c, layers=n,
                                         lattice_spacing=lattice_spacing,
                                         fluid_fluid_strength=fluid_fluid_strength, **model)
             for c, n in sizes}
    t0 = time.perf_counter()
    results = run_sweep(sweep_from_cases(name, cases), out_dir, scheduler=scheduler,
                        n_workers=workers, progress=progress)
    failed = [n for n, r in results.items() if r["status"] != "finished"]
    if failed:
        raise RuntimeError(f"film runs failed: {', '.join(failed)}")
    films = []
    for (run, r), (c, n) in zip(results.items(), sizes):
        m = measure_film(out_dir / "runs" / run)
        films.append({"run": run, "cells": c, "layers": n, **m, "wall_time": r["wall_time"]})
    sig = np.array([f["sigma"] for f in films])
    kb = np.array([f["sigma_kirkwood_buff"] for f in films])
    case0 = cases[next(iter(cases))]
    payload = {"lattice_spacing": lattice_spacing,
               "fluid_fluid_strength": case0.forces.fluid_fluid_strength,
               "model": model_record(case0), "films": films, "sigma": float(sig.mean()),
               "sigma_spread": float(sig.std(ddof=1)) if len(sig) > 1 else 0.0,
               "sigma_kirkwood_buff": float(kb.mean()),
               "sigma_kirkwood_buff_spread": float(kb.std(ddof=1)) if len(kb) > 1 else 0.0,
               "paper_sigma": PAPER["surface_tension"],
               "study_wall_time_s": time.perf_counter() - t0,
               "run_wall_time_s": float(sum(f["wall_time"] or 0.0 for f in films))}
    if store:
        payload["stored_as"] = str(store_result(name, payload, results_dir))
    return payload


def format_study(result: dict) -> str:
    lines = [f"surface tension of planar films at dx = {result['lattice_spacing']:g} m, "
             f"s_ff = {result['fluid_fluid_strength']:g} N",
             "  cells x layers   particles   thickness [mm]   mean rho   P_N middle [Pa]"
             "   sigma, energy [mN/m]   Kirkwood-Buff [mN/m]"]
    for f in result["films"]:
        lines.append(f"  {f['cells']:5d} x {f['layers']:<5d}   {f['n_fluid']:9d}   {f['thickness'] * 1e3:14.3f}"
                     f"   {f['middle_density']:8.1f}   {f['middle_normal_pressure']:15.1f}"
                     f"   {f['sigma'] * 1e3:12.2f} +- {f['sigma_se'] * 1e3:.2f}"
                     f"   {f['sigma_kirkwood_buff'] * 1e3:13.2f} +- {f['sigma_kirkwood_buff_se'] * 1e3:.2f}")
    lines.append(f"  sigma (energy route) = {result['sigma'] * 1e3:.2f} mN/m (spread between films "
                 f"{result['sigma_spread'] * 1e3:.2f}; paper {result['paper_sigma'] * 1e3:.2f}); "
                 f"Kirkwood-Buff {result['sigma_kirkwood_buff'] * 1e3:.2f} (spread "
                 f"{result['sigma_kirkwood_buff_spread'] * 1e3:.2f}); wall time of the runs "
                 f"{result['run_wall_time_s']:.0f} s")
    return "\n".join(lines)
