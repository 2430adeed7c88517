"""Surface tension from Young-Laplace (paper §III, Eq. 18-19, Fig. 1).

Free droplets (no gravity, no solid) of radius R0 = 0.5 ... 1 mm start on the
lattice, settle (4 ms damped, with the damping time ramped from 10 us to 1 ms, then
3 ms free), and the virial pressure P_T inside r_v = R_eq - h (Eq. 19) is averaged
over the 16 snapshots of the last 2 ms.  A straight-line fit P_T = a + b / R_eq gives sigma = b / 2 (the intercept
a, ideally 0, is reported as a check).

The same fit is made to the interior pressure within R_eq - 2h
(:func:`pfsph.measure.virial.interior_pressure`), which none of the surface layer's
pairs reach: ``sigma_interior``.  P_T over r_v = R_eq - h takes in part of the
surface's tension through the pairs that reach into that layer; it reads 40-55 Pa
below the interior on every droplet tried, and its slope gives a sigma about a third
lower.  ``sigma_energy`` is the droplets' mean surface excess energy per area
(:func:`pfsph.measure.energy.droplet_surface_energy`), which planar films
(:mod:`pfsph.studies.film`) give to 2-3 % (docs/validation.md, *Surface tension, by
the energy route*).
"""
from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from ..case import case_from_dict
from ..integrator import sound_speed_limit
from ..measure.snapshot import measure_state
from .common import (PAPER, last_window, linear_fit, model_label, model_record, new_figure,
                     save_figure, store_result)

RADII = (0.5e-3, 0.6e-3, 0.7e-3, 0.8e-3, 0.9e-3, 1.0e-3)


def free_droplet_case(radius, *, lattice_spacing=5e-5, fluid_fluid_strength=None,
                      settle_time=4e-3, end_time=7e-3, average_window=2e-3, max_compression=0.5,
                      material=None, **model):
    """A zero-gravity droplet of ``radius`` settling from the lattice start.  A stronger
    s_ff compresses the lattice start's focus past the default guard (rho/rho0 - 1 =
    0.5) for a few steps; the calibration passes a looser ``max_compression``."""
    forces = {} if fluid_fluid_strength is None else {"fluid_fluid_strength": fluid_fluid_strength}
    snapshot_dt = average_window / 16
    step_guess = 0.8 * sound_speed_limit(3.42 * lattice_spacing, 4.5)   # the "auto" step
    d = {
        "case": {"name": f"free_R{radius * 1e3:.2f}mm"},
        "resolution": {"lattice_spacing": lattice_spacing},
        "forces": forces,
        "gravity": {"magnitude": 0.0},
        "bodies": [{"kind": "fluid_sphere", "centre": [0.0, 0.0, 0.0], "radius": radius}],
        "time": {"time_step": "auto", "safety": 0.8, "end_time": end_time},
        # damping ramps from 10 us (kills the lattice start's compression wave) to 1 ms
        # (about critical for the capillary modes), then 3 ms free
        "relaxation": {"duration": settle_time, "damping_time": 1e-5,
                       "final_damping_time": 1e-3},
        "output": {"snapshot_every": max(1, int(snapshot_dt / step_guess)),
                   "checkpoint_every": 2000, "diagnostics_every": 20},
        "guard": {"max_compression": max_compression},
    }
    if model:
        d["model"] = dict(model)
    if material:
        d["material"] = dict(material)
    return case_from_dict(d)


def measure_free_droplet(run_dir, window=2e-3) -> dict:
    """Mean and spread of P_T and R_eq over the snapshots of the last ``window``
    seconds of a free-droplet run."""
    case, snaps = last_window(run_dir, window)
    rows = []
    for snap in snaps:
        f = snap.fields
        m = measure_state(case, snap.positions, f["velocity"], f["density"], np.asarray(f["kind"]))
        interior, energy = m["interior_pressure"], m["surface_energy"]
        rows.append((snap.time, m["virial_pressure"], m["equivalent_radius"], m["rms_speed"],
                     m["n_stray"], m["mean_density"], m["virial_pressure_both_inside"],
                     np.nan if interior is None else interior, np.nan if energy is None else energy))
    rows = np.array(rows)
    return {"times": rows[:, 0].tolist(), "pressure": float(rows[:, 1].mean()),
            "pressure_both_inside": float(rows[:, 6].mean()),
            # None when the droplet is too small for the R_eq - 2h sphere in any snapshot
            "pressure_interior": (None if np.isnan(rows[:, 7]).any() else float(rows[:, 7].mean())),
            "surface_energy": (None if np.isnan(rows[:, 8]).any() else float(rows[:, 8].mean())),
            "pressure_std": float(rows[:, 1].std(ddof=1)) if len(rows) > 1 else 0.0,
            "equivalent_radius": float(rows[:, 2].mean()), "rms_speed": float(rows[-1, 3]),
            "n_stray": int(rows[-1, 4]), "mean_density": float(rows[:, 5].mean()),
            "n_fluid": int(np.count_nonzero(np.asarray(snaps[-1].fields["kind"]) == 0))}


def fit_surface_tension(points, key="pressure") -> dict:
    """sigma = slope / 2 of P_T (``points[k][key]``) against 1 / R_eq (Eq. 18), with its
    standard error."""
    inv_r = [1.0 / p["equivalent_radius"] for p in points]
    p = [p[key] for p in points]
    a, b, se_a, se_b = linear_fit(inv_r, p)
    return {"sigma": b / 2, "sigma_se": se_b / 2, "intercept": a, "intercept_se": se_a}


def run_study(out_dir, *, radii=RADII, lattice_spacing=5e-5, fluid_fluid_strength=None,
              workers=1, scheduler=None, progress=True, results_dir=None, store=True,
              name="surface_tension", max_compression=0.5, material=None, **model) -> dict:
    """Run the free droplets through the sweep runner, fit sigma, store the result.
    ``material`` / ``model``: entries of the cases' [material] / [model] sections."""
    from ..sweep import run_sweep, sweep_from_cases
    cases = {f"R{r * 1e3:.2f}mm": free_droplet_case(r, lattice_spacing=lattice_spacing,
                                                     fluid_fluid_strength=fluid_fluid_strength,
                                                     max_compression=max_compression,
                                                     material=material, **model)
             for r in radii}
    sweep = sweep_from_cases(name, cases)
    t0 = time.perf_counter()
    results = run_sweep(sweep, out_dir, scheduler=scheduler, n_workers=workers,
                        progress=progress)        # measured below, from the stored runs
    failed = [n for n, r in results.items() if r["status"] != "finished"]
    if failed:
        raise RuntimeError(f"surface-tension runs failed: {', '.join(failed)}")
    points = []
    for (run, r), radius in zip(results.items(), radii):
        # measured here from the stored runs (not the worker's copy), so that a changed
        # measurement applies to stored runs too
        m = measure_free_droplet(Path(out_dir) / "runs" / run)
        points.append({"run": run, "radius": radius, **m, "wall_time": r["wall_time"]})
    fit = fit_surface_tension(points)
    literal = fit_surface_tension(points, "pressure_both_inside")
    fit.update({f"{k}_both_inside": v for k, v in literal.items()})
    inner = [p for p in points if p["pressure_interior"] is not None]
    if len(inner) >= 3:
        fit.update({f"{k}_interior": v for k, v in fit_surface_tension(inner, "pressure_interior").items()})
    energies = [p["surface_energy"] for p in points if p["surface_energy"] is not None]
    if energies:
        fit["sigma_energy"] = float(np.mean(energies))
        fit["sigma_energy_spread"] = float(np.std(energies, ddof=1)) if len(energies) > 1 else 0.0
    wall = time.perf_counter() - t0
    case0 = cases[next(iter(cases))]
    payload = {"lattice_spacing": lattice_spacing,
               "fluid_fluid_strength": case0.forces.fluid_fluid_strength,
               "model": model_record(case0),
               "points": points, **fit, "paper_sigma": PAPER["surface_tension"],
               "study_wall_time_s": wall,
               "run_wall_time_s": float(sum(p["wall_time"] or 0.0 for p in points))}
    if store:
        payload["stored_as"] = str(store_result(name, payload, results_dir))
    return payload


def format_study(result: dict) -> str:
    lines = [f"surface tension at dx = {result['lattice_spacing']:g} m, s_ff = "
             f"{result['fluid_fluid_strength']:g} N" + model_label(result),
             "  R0 [mm]   R_eq [mm]   P_T [Pa]   (std)   mean rho   strays"]
    for p in result["points"]:
        lines.append(f"  {p['radius'] * 1e3:6.2f}   {p['equivalent_radius'] * 1e3:8.4f}   "
                     f"{p['pressure']:8.2f}   ({p['pressure_std']:.2f})   {p['mean_density']:7.1f}   "
                     f"{p['n_stray']}")
    lines.append(f"  sigma = slope / 2 = {result['sigma'] * 1e3:.2f} +- {result['sigma_se'] * 1e3:.2f} "
                 f"mN/m (paper: {result['paper_sigma'] * 1e3:.2f}); intercept "
                 f"{result['intercept']:.1f} +- {result['intercept_se']:.1f} Pa")
    dev = (result["sigma"] / result["paper_sigma"] - 1) * 100
    lines.append(f"  deviation from the paper: {dev:+.1f} %; wall time of the runs "
                 f"{result['run_wall_time_s']:.0f} s (this call: {result['study_wall_time_s']:.0f} s)")
    if "sigma_both_inside" in result:
        lines.append(f"  literal Eq. 19 (only pairs with both particles inside r_v): sigma = "
                     f"{result['sigma_both_inside'] * 1e3:.2f} +- "
                     f"{result['sigma_se_both_inside'] * 1e3:.2f} mN/m, intercept "
                     f"{result['intercept_both_inside']:.1f} Pa")
    if "sigma_energy" in result:
        lines.append(f"  energy route (surface excess energy, mean over the droplets): sigma = "
                     f"{result['sigma_energy'] * 1e3:.2f} mN/m (spread "
                     f"{result['sigma_energy_spread'] * 1e3:.2f})")
    if "sigma_interior" in result:
        lines.append(f"  interior pressure (within R_eq - 2h): sigma = "
                     f"{result['sigma_interior'] * 1e3:.2f} +- {result['sigma_se_interior'] * 1e3:.2f} "
                     f"mN/m, intercept {result['intercept_interior']:.1f} +- "
                     f"{result['intercept_se_interior']:.1f} Pa")
    return "\n".join(lines)


def plot_study(result: dict, png) -> Path:
    """Fig. 1: P_T against 1 / R_eq with the fitted line."""
    fig = new_figure()
    ax = fig.add_subplot()
    inv_r = np.array([1 / p["equivalent_radius"] for p in result["points"]])
    p = np.array([p["pressure"] for p in result["points"]])
    err = np.array([p["pressure_std"] for p in result["points"]])
    ax.errorbar(inv_r * 1e-3, p, yerr=err, fmt="o", label="pfsph (virial, Eq. 19)")
    x = np.linspace(0, inv_r.max() * 1.05, 50)
    ax.plot(x * 1e-3, result["intercept"] + 2 * result["sigma"] * x,
            label=f"fit: sigma = {result['sigma'] * 1e3:.1f} mN/m")
    ax.plot(x * 1e-3, 2 * result["paper_sigma"] * x, "--", label="paper: 73.14 mN/m")
    ax.set_xlabel("1 / R_eq [1/mm]")
    ax.set_ylabel("P_T [Pa]")
    ax.legend()
    return save_figure(fig, png)
