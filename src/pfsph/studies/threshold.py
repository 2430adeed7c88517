"""The model's static Cassie -> Wenzel threshold, measured with the flow stopped (not a
study of the paper; it tests Eq. 30 in the model).

After the undamped contact of Table III the pits fill during the droplet's collapse
from sphere to cap, also far below p_c (README, rough surfaces), so Table III does not
show where the model's *static* threshold lies.  Here each droplet (the Table III case
of :func:`pfsph.studies.rough.rough_case`, undamped contact, over a block) is run for
``trunk_until`` (10 ms) with a checkpoint every :data:`CHECKPOINT_EVERY` steps.  At the first
checkpoint at which its central pits are filled to ``stop_fill`` (ring 1 or ring 2 of
the wet fraction at least ``stop_fill``, no pit floor wet; among those, the first
with the liquid at least half-way down, if there is one) every fluid velocity is set
to 0 and the flow is overdamped by -v/tau (tau = ``damping_time``) to ``damped_until``
(:func:`pfsph.branch.branch_run`), then it runs free to ``released_until``.  The
droplet *fills* if a pit floor under it is wet at the end (floor fraction > 0), and
*holds* if not.  A grade's threshold lies between the largest Delta P / p_c (Eq. 30-31)
that holds and the smallest that fills.

Stopping the flow is an intervention, not a placement of the paper; the stopped state
differs from droplet to droplet in how far the collapse had gone (``stop_fill``
chooses how far the pits had filled).  The runs of one droplet are
``OUT/runs/<grade>_R<r>mm/{trunk,stopped,released}``; a second call skips finished
runs and resumes interrupted ones.
"""
from __future__ import annotations

import math
import time
from pathlib import Path

from ..case import CaseError, case_from_dict
from ..measure.wetting import NO_CONTACT, NO_DEPRESSION
from ..rough import PAPER_SURFACES, RoughSurface, critical_pressure, laplace_pressure
from .common import load_result, new_figure, save_figure, store_result
from .rough import GRADES, _check_surface_tension, calibrated_parameters, rough_case

CHECKPOINT_EVERY = 80      # steps (about 0.2 ms)
SNAPSHOT_EVERY = 40
#: the trunk's checkpoints, all kept (about 50 at dx = 5e-5 m); the branches inherit it
KEEP_CHECKPOINTS = 100
#: trunk_until (s): the trunk's end (every droplet tried fills its central pits within
#: it when left alone); the others: see the module doc
PROTOCOL = {"trunk_until": 0.010, "stop_fill": 0.45, "damping_time": 1e-4,
            "damped_until": 0.040, "released_until": 0.055}


def threshold_case(grade, radius, params, *, lattice_spacing=5e-5,
                   trunk_until=PROTOCOL["trunk_until"], **case_options):
    """The trunk: the Table III case of R0 = ``radius`` (m) on the hydrophobic
    dual-rectangular surface of ``grade`` (:func:`pfsph.studies.rough.rough_case`, which
    takes ``case_options``), to ``trunk_until``, with every checkpoint kept."""
    case = rough_case(f"dual_rectangular_{grade}", params["hydrophobic"]["solid_fluid_strength"],
                      radius=radius, lattice_spacing=lattice_spacing,
                      fluid_fluid_strength=params["fluid_fluid_strength"], end_time=trunk_until,
                      **case_options)
    d = case.to_dict()
    d["output"].update(snapshot_every=SNAPSHOT_EVERY, checkpoint_every=CHECKPOINT_EVERY,
                       keep_checkpoints=KEEP_CHECKPOINTS)
    return case_from_dict(d)


def stop_step(run_dir, stop_fill=PROTOCOL["stop_fill"]) -> dict | None:
    """The checkpoint to stop the flow at (module doc) and the state measured there,
    or None when the pits never fill to ``stop_fill`` with the floor dry at a
    checkpoint (they stay dry, or fill to the floor between two checkpoints)."""
    from ..measure.snapshot import measure_snapshot
    run_dir = Path(run_dir)
    steps = sorted(int(p.stem.split("_")[1]) for p in run_dir.glob("checkpoints/checkpoint_*.npz"))
    have = {int(p.stem.split("_")[1]) for p in run_dir.glob("snapshots/step_*.vtu")}
    candidates = []
    for step in (s for s in steps if s in have):
        m = measure_snapshot(run_dir, step)
        rings = [m.get(f"wet_fraction_ring{i}") for i in (1, 2)]
        rings = [r for r in rings if r is not None and not math.isnan(r)]
        floor = m.get("floor_fraction") or 0.0
        if floor > 0:
            break                            # past the point: the floor is wet already
        if rings and max(rings) >= stop_fill:
            candidates.append(m)
            if (m.get("wet_reach") or 0.0) >= 0.5:
                return _state(m)
    return _state(candidates[0]) if candidates else None


def _state(m) -> dict:
    keys = ("step", "time", "wetting_state", "theta_x", "theta_z", "wet_fraction", "wet_reach", "floor_fraction",
            "equivalent_radius", "rms_speed") + tuple(f"wet_fraction_ring{i}" for i in range(1, 5))
    return {k: m.get(k) for k in keys}


def _run_or_resume(case_or_none, run_dir, threads, progress):
    """Run ``case_or_none`` into ``run_dir`` (None: the directory holds a branch), or
    resume it, unless it finished.  Returns the run's own wall time (0 if skipped)."""
    import json
    from ..run import latest_checkpoint, resume_run, run_case
    meta = run_dir / "meta.json"
    status = json.loads(meta.read_text()).get("status") if meta.exists() else None
    if status == "finished":
        return 0.0
    t0 = time.perf_counter()
    if case_or_none is not None and (status is None or latest_checkpoint(run_dir) is None):
        result = run_case(case_or_none, run_dir, threads=threads, progress=progress, overwrite=True)
    else:
        result = resume_run(run_dir, threads=threads, progress=progress)
    if result.status != "finished":
        raise RuntimeError(f"{run_dir}: run {result.status}: {result.message}")
    return time.perf_counter() - t0


def run_droplet(out_dir, grade, radius, params, *, protocol=PROTOCOL, lattice_spacing=5e-5,
                threads=None, progress=True, **case_options) -> dict:
    """One droplet through the protocol of the module doc; its row."""
    from ..branch import branch_run
    from ..measure.snapshot import measure_snapshot
    base = Path(out_dir) / "runs" / f"{grade}_R{radius * 1e3:g}mm"
    trunk, stopped, released = base / "trunk", base / "stopped", base / "released"
    case = threshold_case(grade, radius, params, lattice_spacing=lattice_spacing,
                          trunk_until=protocol["trunk_until"], **case_options)
    wall = _run_or_resume(case, trunk, threads, progress)
    geo = RoughSurface(**PAPER_SURFACES[f"dual_rectangular_{grade}"])
    row = {"grade": grade, "radius": radius,
           "critical_pressure": critical_pressure(params["surface_tension"],
                                                  params["hydrophobic"]["theta"],
                                                  geo.width, geo.gap)}
    stop = stop_step(trunk, protocol["stop_fill"])
    if stop is None:
        end = measure_snapshot(trunk)
        row.update(outcome="no stop", stop=None, trunk_end=_state(end), wall_time=wall)
        return row
    if not (stopped / "case.toml").exists():
        branch_run(trunk, stopped, step=stop["step"], end_time=protocol["damped_until"],
                   velocity="zero", damping_time=protocol["damping_time"],
                   snapshot_every=4 * SNAPSHOT_EVERY, overwrite=True)   # 1 GB less a droplet
    _check_branch(stopped, step=stop["step"], end_time=protocol["damped_until"],
                  damping_time=protocol["damping_time"])
    wall += _run_or_resume(None, stopped, threads, progress)
    if not (released / "case.toml").exists():
        branch_run(stopped, released, end_time=protocol["released_until"], run_to_end=True,
                   overwrite=True)
    _check_branch(released, end_time=protocol["released_until"])
    wall += _run_or_resume(None, released, threads, progress)
    for branch in (stopped, released):       # only the last checkpoint is of any use
        for old in sorted(branch.glob("checkpoints/checkpoint_*.npz"))[:-1]:
            old.unlink()
    damped_end, end = _state(measure_snapshot(stopped)), _state(measure_snapshot(released))
    row.update(stop=stop, damped_end=damped_end, end=end, wall_time=wall,
               outcome=_outcome(end),
               equivalent_radius=end["equivalent_radius"],
               laplace_pressure=laplace_pressure(params["surface_tension"], end["equivalent_radius"]))
    row["pressure_ratio"] = row["laplace_pressure"] / row["critical_pressure"]
    return row


def _check_branch(run_dir, **expected):
    """Refuse a branch left in ``run_dir`` by a call with another protocol."""
    import json
    done = json.loads((run_dir / "meta.json").read_text()).get("branched_from", {})
    for key, value in expected.items():
        if not math.isclose(done.get(key, math.nan), value, rel_tol=1e-9):
            raise CaseError(f"{run_dir}: a branch with {key} = {done.get(key)!r}, not {value!r} "
                            "(made by a call with another protocol): use another output directory")


def _outcome(end) -> str:
    if end["wetting_state"] in (NO_CONTACT, NO_DEPRESSION):
        return end["wetting_state"]
    return "fills" if (end["floor_fraction"] or 0.0) > 0 else "holds"


def brackets(rows) -> dict:
    """Per grade: the largest Delta P / p_c that holds below the smallest that fills
    (``consistent``: no droplet holds above one that fills)."""
    out = {}
    for g in GRADES:
        held = [r["pressure_ratio"] for r in rows if r["grade"] == g and r["outcome"] == "holds"]
        filled = [r["pressure_ratio"] for r in rows if r["grade"] == g and r["outcome"] == "fills"]
        if not held and not filled:
            continue
        out[g] = {"holds_up_to": max(held) if held else None,
                  "fills_from": min(filled) if filled else None,
                  "consistent": not (held and filled and max(held) > min(filled))}
    return out


def run_threshold(out_dir, *, grades=("fine",), radii_mm=(0.5, 0.6, 0.7), params=None,
                  protocol=None, lattice_spacing=5e-5, threads=None, progress=True,
                  results_dir=None, name="static_threshold", **case_options) -> dict:
    """The droplets of ``grades`` x ``radii_mm`` through the protocol; rows of earlier
    calls under ``name`` with the same protocol and strengths are kept (a study run
    in parts)."""
    protocol = {**PROTOCOL, **(protocol or {})}
    _check_protocol(protocol)
    bad = [g for g in grades if g not in GRADES]
    if bad:
        raise CaseError(f"grade {bad[0]!r}: one of {', '.join(GRADES)}")
    bad = [r for r in radii_mm if not (r > 0 and math.isfinite(r))]
    if bad:
        raise CaseError(f"radius {bad[0]!r} mm: must be a positive length")
    params = params or calibrated_parameters(results_dir)
    _check_surface_tension(params, results_dir)
    t0 = time.perf_counter()
    rows = [run_droplet(out_dir, g, r * 1e-3, params, protocol=protocol,
                        lattice_spacing=lattice_spacing, threads=threads, progress=progress,
                        **case_options)
            for g in grades for r in radii_mm]
    wall = time.perf_counter() - t0
    old = load_result(name, results_dir)
    if (old is not None and old.get("protocol") == protocol
            and old.get("lattice_spacing") == lattice_spacing
            and math.isclose(old["parameters"]["hydrophobic"]["solid_fluid_strength"],
                             params["hydrophobic"]["solid_fluid_strength"], rel_tol=1e-9)):
        done = {(r["grade"], round(r["radius"] * 1e9)) for r in rows}
        rows = [r for r in old["rows"] if (r["grade"], round(r["radius"] * 1e9)) not in done] + rows
    rows.sort(key=lambda r: (GRADES.index(r["grade"]), r["radius"]))
    payload = {"lattice_spacing": lattice_spacing, "parameters": params, "protocol": protocol,
               "rows": rows, "brackets": brackets(rows),
               "study_wall_time_s": wall}
    payload["stored_as"] = str(store_result(name, payload, results_dir))
    return payload


def _check_protocol(p):
    if not 0 < p["stop_fill"] <= 1:
        raise CaseError(f"stop_fill = {p['stop_fill']!r}: a wet fraction in (0, 1]")
    if not p["damping_time"] > 0:
        raise CaseError(f"damping_time = {p['damping_time']!r}: must be > 0 (s)")
    if not 0 < p["trunk_until"] < p["damped_until"] < p["released_until"]:
        raise CaseError(f"trunk_until = {p['trunk_until']!r} s, damped_until = "
                        f"{p['damped_until']!r} s, released_until = {p['released_until']!r} s: "
                        "need 0 < trunk_until < damped_until < released_until")


def _rings(s) -> str:
    return "/".join("-" if v is None or math.isnan(v) else f"{v:.2f}"
                    for v in (s.get("wet_fraction_ring1"), s.get("wet_fraction_ring2")))


def _phi(s) -> str:
    if not s or s.get("wet_fraction") is None:
        return (s or {}).get("wetting_state") or "-"
    return f"phi {s['wet_fraction']:.2f} reach {s['wet_reach']:.2f} floor {s['floor_fraction']:.2f}"


def format_threshold(result) -> str:
    p = result["protocol"]
    lines = [f"Static threshold (flow stopped when ring 1 or 2 is {p['stop_fill']:g} wet, no floor; "
             f"damped tau = {p['damping_time']:g} s to {p['damped_until'] * 1e3:g} ms, free to "
             f"{p['released_until'] * 1e3:g} ms)",
             "  grade   R0 [mm]  dP [Pa]  dP/p_c  stop [ms]  rings 1/2  at the stop                   "
             "damped end                    end                           outcome"]
    for r in result["rows"]:
        if r["stop"] is None:
            lines.append(f"  {r['grade']:7s} {r['radius'] * 1e3:<7.3g}  -        -       -          "
                         f"no checkpoint with the pits {p['stop_fill']:g} full and the floor dry "
                         f"(at {p['trunk_until'] * 1e3:g} ms: {_phi(r['trunk_end'])})")
            continue
        lines.append(f"  {r['grade']:7s} {r['radius'] * 1e3:<7.3g}  {r['laplace_pressure']:<7.1f}  "
                     f"{r['pressure_ratio']:<6.2f}  {r['stop']['time'] * 1e3:<9.2f}  "
                     f"{_rings(r['stop']):9s}  "
                     f"{_phi(r['stop']):28s}  {_phi(r['damped_end']):28s}  {_phi(r['end']):28s}  "
                     f"{r['outcome']}")
    for g, b in result["brackets"].items():
        lo = "-" if b["holds_up_to"] is None else f"{b['holds_up_to']:.2f}"
        hi = "-" if b["fills_from"] is None else f"{b['fills_from']:.2f}"
        note = "" if b["consistent"] else "  (not monotonic: a droplet holds above one that fills)"
        lines.append(f"  {g}: holds up to {lo} p_c, fills from {hi} p_c{note}")
    lines.append(f"  study wall time {result['study_wall_time_s']:.0f} s")
    return "\n".join(lines)


def plot_threshold(result, png) -> Path:
    """Delta P / p_c of each droplet by grade, marked by outcome."""
    fig = new_figure(5.5, 3.2)
    ax = fig.add_subplot(111)
    for i, g in enumerate(GRADES):
        for r in (r for r in result["rows"] if r["grade"] == g and r["outcome"] in ("fills", "holds")):
            filled = r["outcome"] == "fills"
            ax.plot(r["pressure_ratio"], i, "o", ms=8, mfc="C3" if filled else "white",
                    mec="C3" if filled else "C0")
    ax.axvline(1.0, color="k", lw=0.8)
    ax.set_yticks(range(len(GRADES)), GRADES)
    ax.set_ylim(-0.5, len(GRADES) - 0.5)
    ax.set_xlabel(r"$\Delta P / p_c$ (Eq. 30-31)")
    ax.set_title("flow stopped at half-full pits: filled (red) / held (open)", fontsize=9)
    return save_figure(fig, png)
