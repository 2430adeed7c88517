"""Static contact angle on a smooth plate (paper §IV, Table I, Fig. 2-3).

A droplet of R0 = 0.8 mm (17 077 particles at dx = 5e-5 m) starts on the lattice a
small gap above a 4 x 4 x 0.2 mm plate, settles in place during a damped phase
(2 ms, tau ramped from 10 us to 1 ms: the lattice start's compression wave is removed
and the shape relaxes, the droplet hardly moves), then falls onto the plate under gravity ("slowly brought into
contact": the impact speed is sqrt(2 g gap) = 3-7 cm/s for gaps of 1-5 dx) and runs
until it is static (``[equilibrium]``: rms speed and angle drift small) or 40 ms.
The contact angles are averaged over the snapshots of the last millisecond.  The
five release heights give the standard error of Eq. 21.

``placement = "slow"`` brings the droplet in as the rough-surface studies' slow
contact does (:func:`pfsph.studies.rough.slow_relaxation`): the relaxation damping
-v/tau stays on, tau growing from 1e-5 to 3e-3 s over 30 ms and held to 45 ms, so the
droplet sinks onto the plate at no more than g tau and spreads from sphere to cap
damped.  The plate holds a contact line over a range of angles (docs/validation.md,
contact-angle hysteresis), so this quasi-static advance stops at a larger angle than the released
droplet's; a calibration made so gives the s_sf whose slow rough droplets compare
with the same approach on the plate.
"""
from __future__ import annotations

import time
from dataclasses import asdict
from pathlib import Path

import numpy as np

from ..case import CaseError, case_from_dict
from ..integrator import sound_speed_limit
from ..measure.snapshot import measure_state
from .common import (PAPER, last_window, model_label, new_figure, save_figure, solid_density_label,
                     solid_density_of, standard_error, store_result)

STRENGTHS = (0.0, 1e-6, 1.3e-6, 1.8e-6, 2.2e-6, 2.8e-6)
GAPS_IN_SPACINGS = (1, 2, 3, 4, 5)


PLACEMENTS = ("contact", "slow")


def sessile_case(solid_fluid_strength, gap_spacings=2, *, radius=0.8e-3, lattice_spacing=5e-5,
                 end_time=None, min_time=None, plate_half_width=2e-3,
                 fluid_fluid_strength=None, material=None, placement="contact", **model):
    """The Table I droplet ``gap_spacings`` dx above the plate: released after the 2 ms
    relaxation (``placement="contact"``; ``end_time`` 40 ms, ``min_time`` 12 ms by
    default) or brought in damped (``"slow"``: the damping of the rough studies' slow
    contact; the defaults then count from the end of the damping, 45 ms)."""
    from .rough import SLOW_APPROACH, slow_relaxation
    if placement not in PLACEMENTS:
        raise CaseError(f"placement = {placement!r}: one of {', '.join(PLACEMENTS)}")
    dx = lattice_spacing
    approach = SLOW_APPROACH if placement == "slow" else 0.0
    end_time = approach + 0.04 if end_time is None else end_time
    min_time = approach + 0.012 if min_time is None else min_time
    relaxation = (slow_relaxation() if placement == "slow" else
                  {"duration": 2e-3, "damping_time": 1e-5, "final_damping_time": 1e-3})
    snapshot_dt = 5e-4
    step_guess = 0.8 * sound_speed_limit(3.42 * dx, 4.5)   # the "auto" step at the start
    d = {
        "case": {"name": f"sessile_ssf{solid_fluid_strength:g}_gap{gap_spacings}"
                         + ("_slow" if placement == "slow" else "")},
        "resolution": {"lattice_spacing": dx},
        "forces": {"solid_fluid_strength": solid_fluid_strength},
        "bodies": [
            {"kind": "fluid_sphere", "centre": [0.0, radius + gap_spacings * dx, 0.0],
             "radius": radius},
            {"kind": "solid_plate", "x_range": [-plate_half_width, plate_half_width],
             "z_range": [-plate_half_width, plate_half_width], "top": 0.0, "thickness": 4 * dx},
        ],
        "time": {"time_step": "auto", "safety": 0.8, "end_time": end_time},
        "relaxation": relaxation,
        "output": {"snapshot_every": max(1, int(snapshot_dt / step_guess)),
                   "checkpoint_every": 2000, "diagnostics_every": 50},
        "equilibrium": {"check_every": 1e-3, "max_rms_speed": 5e-3, "max_angle_drift": 0.3,
                        "min_time": min_time},
    }
    if fluid_fluid_strength is not None:
        d["forces"]["fluid_fluid_strength"] = fluid_fluid_strength
    if model:
        d["model"] = dict(model)
    if material:
        d["material"] = dict(material)
    return case_from_dict(d)


def measure_sessile_run(run_dir, window=1e-3) -> dict:
    """Contact angles averaged over the snapshots of the last ``window`` seconds."""
    import json
    case, snaps = last_window(run_dir, window)
    rows = []
    for snap in snaps:
        f = snap.fields
        rows.append(measure_state(case, snap.positions, f["velocity"], f["density"],
                                  np.asarray(f["kind"])))
    keys = ("theta_x", "theta_z", "theta", "epsilon", "cap_angle", "height",
            "footprint_radius", "contact_radius_x", "contact_radius_z", "mean_density")
    keys += tuple(k for k in ("wet_fraction", "wet_reach", "floor_fraction", "equivalent_radius")
                  if k in rows[-1])
    out = {k: float(np.mean([r[k] for r in rows])) for k in keys}
    if "wetting_state" in rows[-1]:                  # rough surfaces: the final state
        out["wetting_state"] = rows[-1]["wetting_state"]
        out["wetting_states"] = [r["wetting_state"] for r in rows]
    clearances = [r["edge_clearance"] for r in rows if r.get("edge_clearance") is not None]
    if clearances:                                  # the nearest the liquid came to the solid's end
        out["edge_clearance"] = float(min(clearances))
    out["reaches_solid_edge"] = any(r.get("reaches_solid_edge", False) for r in rows)
    # bars and blocks: where the contact line ends, last snapshot (pfsph.measure.pinning)
    out.update({k: v for k, v in rows[-1].items()
                if k.startswith(("contact_line_", "edge_offset_", "pinned_"))})
    out.update(theta_std=float(np.std([r["theta"] for r in rows])), n_snapshots=len(rows),
               time=float(snaps[-1].time), n_stray=int(rows[-1]["n_stray"]),
               rms_speed=float(rows[-1]["rms_speed"]))
    meta = json.loads((Path(run_dir) / "meta.json").read_text())
    eq = meta.get("equilibrium", {})
    out["equilibrium_reached"] = bool(eq.get("reached", False))
    out["steps"] = int(meta.get("steps", 0))
    return out


def run_study(out_dir, *, strengths=STRENGTHS, gaps=GAPS_IN_SPACINGS, lattice_spacing=5e-5,
              workers=1, scheduler=None, progress=True, results_dir=None, store=True,
              name="table1", fluid_fluid_strength=None, material=None, placement="contact",
              **model) -> dict:
    """Table I: the droplet at each s_sf of ``strengths``, released from each gap of
    ``gaps`` (or brought in damped from there: ``placement="slow"``), stored as
    results/NAME.json."""
    from ..sweep import run_sweep, sweep_from_cases
    cases = {f"ssf{s:g}_gap{g}": sessile_case(s, g, lattice_spacing=lattice_spacing,
                                              fluid_fluid_strength=fluid_fluid_strength,
                                              material=material, placement=placement, **model)
             for s in strengths for g in gaps}
    t0 = time.perf_counter()
    results = run_sweep(sweep_from_cases(name, cases), out_dir, scheduler=scheduler,
                        n_workers=workers, progress=progress, measure=measure_sessile_run)
    wall = time.perf_counter() - t0
    rows = []
    for s in strengths:
        runs = [results[f"ssf{s:g}_gap{g}"] for g in gaps]
        ok = [r for r in runs if r["status"] == "finished"]
        thetas = [r["measure"]["theta"] for r in ok]
        eps = [r["measure"]["epsilon"] for r in ok]
        paper = PAPER["table1"].get(s)
        rows.append({"solid_fluid_strength": s, "theta": float(np.mean(thetas)) if thetas else None,
                     "theta_se": standard_error(thetas), "epsilon": float(np.mean(eps)) if eps else None,
                     "thetas": thetas, "gaps": [g for g, r in zip(gaps, runs) if r["status"] == "finished"],
                     "n_runs": len(ok), "n_failed": len(runs) - len(ok),
                     "equilibrium_reached": [r["measure"]["equilibrium_reached"] for r in ok],
                     "simulated_times": [r["measure"]["time"] for r in ok],
                     "cap_angles": [r["measure"]["cap_angle"] for r in ok],
                     "paper_theta": paper[0] if paper else None,
                     "paper_epsilon": paper[1] if paper else None,
                     "wall_times": [r["wall_time"] for r in runs]})
    payload = {"lattice_spacing": lattice_spacing, "gaps_in_spacings": list(gaps),
               "fluid_fluid_strength": next(iter(cases.values())).forces.fluid_fluid_strength,
               "model": asdict(next(iter(cases.values())).model),
               "eos_exponent": next(iter(cases.values())).material.eos_exponent,
               "rows": rows, "study_wall_time_s": wall, "placement": placement}
    if placement == "slow":
        from .rough import _slow_schedule
        payload["slow_schedule"] = _slow_schedule()
    if store:
        payload["stored_as"] = str(store_result(name, payload, results_dir))
    return payload


def _row_gaps(row, study) -> list:
    """The release gap of each of a stored row's angles (rows stored before the
    ``gaps`` field: the study's gaps, which is only known when no run failed)."""
    if "gaps" in row:
        return list(row["gaps"])
    if row.get("n_failed", 0):
        raise ValueError(f"study {study['study']!r}: the row at s_sf = "
                         f"{row['solid_fluid_strength']:g} N has failed runs and no record "
                         "of which gaps finished")
    return list(study["gaps_in_spacings"])


def merge_studies(names, *, name, results_dir=None, strengths=None, rel_tol=1e-4) -> dict:
    """One Table I study from stored ones (``names``) made with the same setting
    (:func:`pfsph.studies.calibrate_cli._same_setting`: dx, s_ff, placement, solid
    density, kernels, EOS exponent), e.g. the release heights of one s_sf run in
    several calls.  Runs nothing.  Per s_sf (strengths within ``rel_tol`` of each
    other are one; the first study's value is kept), every study's runs pooled, each
    gap at most once; theta_0 and its SE (Eq. 21) over the pooled runs, epsilon the
    run-weighted mean.  ``strengths``: only these (matched within ``rel_tol``).
    Stored as results/NAME.json with ``merged_from`` (and ``sources`` per row)."""
    from .calibrate_cli import _same_setting
    from .common import load_result
    studies = []
    for n in names:
        st = load_result(n, results_dir)
        if st is None:
            raise ValueError(f"no stored Table I study results/{n}.json")
        st.setdefault("study", n)
        if studies and not _same_setting(st, studies[0]):
            raise ValueError(f"{n!r} was made with another setting than {names[0]!r} (dx, s_ff, "
                             "placement, solid density, kernels or EOS exponent)")
        studies.append(st)
    merged = []                                  # [strength, {gap: (theta, source, ...)}, rows]
    for st in studies:
        for row in st["rows"]:
            s = row["solid_fluid_strength"]
            if strengths is not None and not any(abs(s - x) <= rel_tol * abs(x) for x in strengths):
                continue
            entry = next((e for e in merged if abs(e[0] - s) <= rel_tol * abs(s)), None)
            if entry is None:
                entry = [s, {}, []]
                merged.append(entry)
            entry[2].append((st["study"], row))
            for k, g in enumerate(_row_gaps(row, st)):
                if g in entry[1]:
                    raise ValueError(f"s_sf = {s:g} N, gap {g} dx: in both {entry[1][g]['source']!r} "
                                     f"and {st['study']!r}; merge one run per gap")
                entry[1][g] = {"source": st["study"], "theta": row["thetas"][k],
                               "equilibrium_reached": row["equilibrium_reached"][k],
                               "simulated_time": row["simulated_times"][k],
                               "cap_angle": row["cap_angles"][k]}
    if not merged:
        raise ValueError("no rows to merge" + (" at the strengths asked for" if strengths else ""))
    rows = []
    for s, by_gap, sources in sorted(merged, key=lambda e: e[0]):
        gaps = sorted(by_gap)
        thetas = [by_gap[g]["theta"] for g in gaps]
        n_runs = sum(r["n_runs"] for _, r in sources)
        eps = [(r["epsilon"], r["n_runs"]) for _, r in sources if r["epsilon"] is not None]
        paper = PAPER["table1"].get(s)
        rows.append({"solid_fluid_strength": s, "theta": float(np.mean(thetas)),
                     "theta_se": standard_error(thetas),
                     "epsilon": sum(e * n for e, n in eps) / sum(n for _, n in eps) if eps else None,
                     "thetas": thetas, "gaps": gaps, "n_runs": n_runs,
                     "n_failed": sum(r.get("n_failed", 0) for _, r in sources),
                     "equilibrium_reached": [by_gap[g]["equilibrium_reached"] for g in gaps],
                     "simulated_times": [by_gap[g]["simulated_time"] for g in gaps],
                     "cap_angles": [by_gap[g]["cap_angle"] for g in gaps],
                     "paper_theta": paper[0] if paper else None,
                     "paper_epsilon": paper[1] if paper else None,
                     "wall_times": [w for _, r in sources for w in r["wall_times"]],
                     "sources": [by_gap[g]["source"] for g in gaps]})
    first = studies[0]
    payload = {k: first[k] for k in ("lattice_spacing", "fluid_fluid_strength", "model",
                                     "eos_exponent", "placement", "slow_schedule") if k in first}
    payload.update(gaps_in_spacings=sorted({g for r in rows for g in r["gaps"]}), rows=rows,
                   study_wall_time_s=0.0, merged_from=list(names))
    payload["stored_as"] = str(store_result(name, payload, results_dir))
    return payload


def merge_command(args) -> int:
    """``pfsph study table1 --merge STUDY ... --name N`` (see :func:`merge_studies`)."""
    import sys
    if args.name == "table1" or args.name in args.merge:
        print("pfsph: error: --merge needs its own --name (not table1 nor one of the "
              "merged studies)", file=sys.stderr)
        return 2
    if args.gaps:
        print("pfsph: error: --merge keeps every stored gap; --gaps does not apply",
              file=sys.stderr)
        return 2
    try:
        result = merge_studies(args.merge, name=args.name, results_dir=args.results,
                               strengths=args.strengths)
    except ValueError as exc:
        print(f"pfsph: error: {exc}", file=sys.stderr)
        return 2
    print(format_study(result))
    return 0


def format_study(result: dict) -> str:
    sff = result.get("fluid_fluid_strength")
    lines = [f"Table I: contact angle on a smooth plate, dx = {result['lattice_spacing']:g} m, "
             + (f"s_ff = {sff:.4g} N, " if sff is not None else "")
             + ("brought in damped (slow) from " if result.get("placement") == "slow" else "release ")
             + f"gaps {result['gaps_in_spacings']} dx"
             + ("" if solid_density_of(result) == "summation"
                else f", solid density {solid_density_label(result)}") + model_label(result),
             "  s_sf [N]     theta_0 (SE)        eps    paper theta_0  eps   diff   runs"]
    for r in result["rows"]:
        if r["theta"] is None:
            lines.append(f"  {r['solid_fluid_strength']:9.4g}   (all runs failed)")
            continue
        nan = float("nan")
        paper, paper_eps = r["paper_theta"], r["paper_epsilon"]
        diff = r["theta"] - paper if paper is not None else nan
        lines.append(f"  {r['solid_fluid_strength']:9.4g}   {r['theta']:7.2f} ({r['theta_se']:.2f})   "
                     f"{r['epsilon']:5.2f}   {paper if paper is not None else nan:7.1f}       "
                     f"{paper_eps if paper_eps is not None else nan:.1f}   {diff:+6.1f}   {r['n_runs']}")
    total = sum(w or 0.0 for r in result["rows"] for w in r["wall_times"])
    lines.append(f"  wall time of the runs {total:.0f} s (this call: "
                 f"{result['study_wall_time_s']:.0f} s)")
    return "\n".join(lines)


def plot_angles(result: dict, png) -> Path:
    """Fig. 3: theta_0 against s_sf, pfsph and the paper."""
    fig = new_figure()
    ax = fig.add_subplot()
    rows = [r for r in result["rows"] if r["theta"] is not None]
    s = np.array([r["solid_fluid_strength"] for r in rows]) * 1e6
    ax.errorbar(s, [r["theta"] for r in rows], yerr=[r["theta_se"] for r in rows], fmt="o-",
                label="pfsph")
    ax.plot(s, [r["paper_theta"] for r in rows], "s--", label="paper (Table I)")
    ax.set_xlabel("s_sf [1e-6 N]")
    ax.set_ylabel("theta_0 [deg]")
    ax.legend()
    return save_figure(fig, png)


def plot_cross_section(run_dir, png, step=None) -> Path:
    """Fig. 2: the particles of the xy and zy slabs through the droplet centre, the
    outline points used, the fitted circles and the reference plane."""
    from ..case import load_case
    from ..measure.droplet import sessile_angle
    from ..run import load_snapshot
    case = load_case(Path(run_dir) / "case.toml")
    snap, _ = load_snapshot(run_dir, step)
    kind = np.asarray(snap.fields["kind"])
    fluid, solid = snap.positions[kind == 0], snap.positions[kind == 1]
    res = case.resolution
    ca = sessile_angle(fluid, solid, res.support_radius, res.lattice_spacing)
    fig = new_figure(10, 4.2)
    for k, (fit, along, across) in enumerate(((ca.fits[0], 0, 2), (ca.fits[1], 2, 0))):
        ax = fig.add_subplot(1, 2, k + 1)
        c = ca.centre
        for pts, colour in ((fluid, "tab:blue"), (solid, "0.6")):
            sel = pts[np.abs(pts[:, across] - c[across]) < res.lattice_spacing]
            ax.scatter((sel[:, along] - c[along]) * 1e3, sel[:, 1] * 1e3, s=4, c=colour,
                       linewidths=0)
        ax.scatter((fit.points[:, 0] - c[along]) * 1e3, fit.points[:, 1] * 1e3, s=8, c="tab:red", zorder=3,
                   label="outline used")
        t = np.linspace(0, 2 * np.pi, 400)
        xc, yc = fit.centre
        r = fit.radius
        keep = yc + r * np.sin(t) >= ca.plane
        ax.plot((xc - c[along] + r * np.cos(t[keep])) * 1e3, (yc + r * np.sin(t[keep])) * 1e3,
                "k-", lw=1, label="fitted circle")
        ax.axhline(ca.plane * 1e3, color="k", ls=":", lw=1, label="reference plane")
        ax.set_aspect("equal")
        ax.set_xlabel(f"{'xz'[k]} - centre [mm]")
        ax.set_ylabel("y [mm]")
        ax.set_title(f"{fit.plane} plane: theta = {fit.angle:.1f} deg")
        if k == 0:
            ax.legend(loc="upper right", fontsize=7)
    return save_figure(fig, png)
