"""Tanner spreading (paper §IV, Fig. 4): a droplet of R0 = 1.2 mm equilibrates on a
smooth plate at the hydrophobic s_sf, then s_sf is raised (the paper: to 3e-6 N) and
the droplet spreads; its height falls as H(t) ~ t^(-2n/3) (SPEC.md §2).  Tanner's
law R ~ t^(1/10) with H ~ V / R^2 for a thin cap gives H ~ t^(-1/5), n = 0.3.

Stage 1 is the Table I set-up (:func:`pfsph.studies.table1.sessile_case`) run until
static; stage 2 starts from its last snapshot (``[initial] snapshot``) with the new
s_sf and no damping, and writes a snapshot every ``snapshot_interval``.  H(t) is the
droplet's top above the plate surface; t counts from the switch.  The exponent is the
least-squares slope of log H against log t over the fit window (default: from 1 ms to
the time H has made 90 % of its total fall, the Tanner regime before the droplet
nears its new equilibrium); n = -3/2 slope.
"""
from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np

from ..case import case_from_dict
from ..integrator import sound_speed_limit
from .common import STUDY_MAX_COMPRESSION, linear_fit, new_figure, save_figure, store_result

PAPER_N = 0.274
THEORY_N = 0.3
PAPER_SPREADING_STRENGTH = 3e-6      # N, at the paper's s_ff = 3.5e-6 N


def spreading_case(initial_snapshot, equilibrated_case, spreading_strength, *,
                   duration=0.04, snapshot_interval=2.5e-4):
    """Stage 2: the equilibrated droplet with s_sf = ``spreading_strength``."""
    d = equilibrated_case.to_dict()
    d["case"]["name"] = f"tanner_spreading_ssf{spreading_strength:.4g}"
    d["forces"]["solid_fluid_strength"] = spreading_strength
    d["initial"] = {"snapshot": str(initial_snapshot)}
    d["relaxation"] = {"duration": 0.0}
    d["guard"]["max_compression"] = max(d["guard"]["max_compression"], STUDY_MAX_COMPRESSION)
    # the spreading ends at the new static angle (a few ms at R0 = 1.2 mm): stop then
    d["equilibrium"] = {"check_every": 1e-3, "max_rms_speed": 5e-3, "max_angle_drift": 0.3,
                        "min_time": min(5e-3, duration)}
    d["time"] = {"time_step": "auto", "safety": 0.8, "end_time": duration}
    res = equilibrated_case.resolution
    guess = 0.8 * sound_speed_limit(res.support_radius, equilibrated_case.material.sound_speed)
    d["output"]["snapshot_every"] = max(1, int(round(snapshot_interval / guess)))
    return case_from_dict(d)


def height_history(run_dir) -> dict:
    """t, H (droplet top above the plate surface), footprint radius of every snapshot."""
    from ..case import load_case
    from ..io.vtk import read_snapshot
    from ..measure.droplet import droplet_members, plate_reference_plane
    from ..run import list_snapshots
    case = load_case(Path(run_dir) / "case.toml")
    dx, h = case.resolution.lattice_spacing, case.resolution.support_radius
    t, height, radius = [], [], []
    for p in list_snapshots(run_dir):
        snap = read_snapshot(p)
        kind = np.asarray(snap.fields["kind"])
        fluid, solid = snap.positions[kind == 0], snap.positions[kind == 1]
        drop = fluid[droplet_members(fluid, h)]
        plane = plate_reference_plane(solid, 0.5 * dx)
        base = drop[drop[:, 1] < plane + dx]
        c = drop.mean(axis=0)
        t.append(snap.time)
        height.append(float(drop[:, 1].max()) + 0.5 * dx - plane)
        radius.append(float(np.mean([np.abs(base[:, a] - c[a]).max() for a in (0, 2)])) + 0.5 * dx
                      if len(base) else 0.0)
    return {"time": t, "height": height, "footprint_radius": radius}


def fit_tanner(time_s, height, window=None) -> dict:
    """n of H ~ t^(-2n/3) over ``window`` = (t1, t2) (see the module doc for the default)."""
    t, hgt = np.asarray(time_s, float), np.asarray(height, float)
    if window is None:
        fall = hgt[0] - hgt[-1]
        if fall <= 0:
            raise ValueError("the droplet did not spread (its height did not fall)")
        t2 = float(t[np.argmax(hgt <= hgt[0] - 0.9 * fall)])
        window = (1e-3, t2)
    sel = (t >= window[0]) & (t <= window[1]) & (t > 0)
    if sel.sum() < 4:
        raise ValueError(f"fewer than 4 snapshots in the fit window {window}")
    a, b, _, sb = linear_fit(np.log(t[sel]), np.log(hgt[sel]))
    return {"n": -1.5 * b, "n_se": 1.5 * sb, "slope": b, "window": list(window),
            "points": int(sel.sum()), "prefactor": math.exp(a)}


def run_study(out_dir, *, params=None, radius=1.2e-3, lattice_spacing=5e-5,
              spreading_strength=None, duration=0.04, workers=1, scheduler=None,
              progress=True, results_dir=None, name="tanner", stage1_options=None) -> dict:
    from ..run import list_snapshots
    from ..sweep import run_sweep, sweep_from_cases
    from .rough import calibrated_parameters
    from .table1 import sessile_case
    params = params or calibrated_parameters(results_dir)
    sff = params["fluid_fluid_strength"]
    if spreading_strength is None:       # the paper's s_sf / s_ff ratio
        spreading_strength = PAPER_SPREADING_STRENGTH * sff / 3.5e-6
    out = Path(out_dir)
    t0 = time.perf_counter()
    stage1 = sessile_case(params["hydrophobic"]["solid_fluid_strength"], 2, radius=radius,
                          lattice_spacing=lattice_spacing, fluid_fluid_strength=sff,
                          plate_half_width=2.5 * radius, **(stage1_options or {}))
    r1 = run_sweep(sweep_from_cases(f"{name}_equilibrate", {"equilibrate": stage1}), out / "stage1",
                   scheduler=scheduler, n_workers=workers, progress=progress)["equilibrate"]
    if r1["status"] != "finished":
        raise RuntimeError(f"the equilibration run failed: {r1.get('message')}")
    last = list_snapshots(out / "stage1" / "runs" / "equilibrate")[-1]
    stage2 = spreading_case(last, stage1, spreading_strength, duration=duration)
    r2 = run_sweep(sweep_from_cases(f"{name}_spread", {"spread": stage2}), out / "stage2",
                   scheduler=scheduler, n_workers=workers, progress=progress,
                   measure=height_history)["spread"]
    if r2["status"] != "finished":
        raise RuntimeError(f"the spreading run failed: {r2.get('message')}")
    hist = r2["measure"]
    fit = fit_tanner(hist["time"], hist["height"])
    payload = {"radius": radius, "lattice_spacing": lattice_spacing, "parameters": params,
               "spreading_strength": spreading_strength, "history": hist, "fit": fit,
               "paper_n": PAPER_N, "theory_n": THEORY_N,
               "wall_times": {"equilibrate": r1.get("wall_time"), "spread": r2.get("wall_time")},
               "study_wall_time_s": time.perf_counter() - t0}
    payload["stored_as"] = str(store_result(name, payload, results_dir))
    return payload


def format_study(result) -> str:
    f = result["fit"]
    return (f"Tanner spreading: R0 = {result['radius'] * 1e3:g} mm, s_sf raised to "
            f"{result['spreading_strength']:.4g} N; H(t) ~ t^(-2n/3) over t = "
            f"{f['window'][0] * 1e3:.2f} - {f['window'][1] * 1e3:.2f} ms ({f['points']} snapshots): "
            f"n = {f['n']:.3f} +- {f['n_se']:.3f} (paper {PAPER_N}, Tanner {THEORY_N})\n"
            f"  wall time of the runs: equilibration {result['wall_times']['equilibrate'] or 0:.0f} s, "
            f"spreading {result['wall_times']['spread'] or 0:.0f} s")


def plot_study(result, png) -> Path:
    """Fig. 4: H(t) on log-log axes with the fitted power law."""
    fig = new_figure()
    ax = fig.add_subplot()
    t = np.asarray(result["history"]["time"])
    hgt = np.asarray(result["history"]["height"])
    ax.loglog(t[t > 0] * 1e3, hgt[t > 0] * 1e3, "o", ms=3, label="pfsph")
    f = result["fit"]
    tw = np.linspace(*f["window"], 50)
    ax.loglog(tw * 1e3, f["prefactor"] * tw ** f["slope"] * 1e3, "k-",
              label=f"fit n = {f['n']:.3f} (paper {PAPER_N})")
    ax.set_xlabel("t since s_sf switch [ms]")
    ax.set_ylabel("droplet height H [mm]")
    ax.legend()
    return save_figure(fig, png)
