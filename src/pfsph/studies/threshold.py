"""The model's static Cassie -> Wenzel threshold, measured with the flow stopped (not a
study of the paper; it tests Eq. 30 in the model).

After the undamped contact of Table III the pits fill during the droplet's collapse
from sphere to cap, also far below p_c (docs/validation.md, Rough surfaces), so Table III does not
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

import numpy as np

from ..case import CaseError, case_from_dict
from ..measure.wetting import NO_CONTACT, NO_DEPRESSION, RINGS
from ..rough import PAPER_SURFACES, RoughSurface, critical_pressure, laplace_pressure
from .common import (ensure_branch, load_result, new_figure, run_meta, run_or_resume, save_figure,
                     store_result)
from .rough import GRADES, _check_surface_tension, calibrated_parameters, rough_case

CHECKPOINT_EVERY = 80      # steps (about 0.2 ms)
SNAPSHOT_EVERY = 40
#: the trunk keeps all its checkpoints (about 50 at dx = 5e-5 m), a branch its last two
KEEP_CHECKPOINTS, BRANCH_KEEP_CHECKPOINTS = 100_000, 2
#: trunk_until (s): the trunk's end (every droplet tried fills its central pits within
#: it when left alone); the others: see the module doc
PROTOCOL = {"trunk_until": 0.010, "stop_fill": 0.45, "damping_time": 1e-4,
            "damped_until": 0.040, "released_until": 0.055}


def threshold_case(grade, radius, params, *, lattice_spacing=5e-5,
                   trunk_until=PROTOCOL["trunk_until"], plate_half_width=None):
    """The trunk: the Table III case of R0 = ``radius`` (m) on the hydrophobic
    dual-rectangular surface of ``grade`` (:func:`pfsph.studies.rough.rough_case`), to
    ``trunk_until``, with every checkpoint kept."""
    case = rough_case(f"dual_rectangular_{grade}", params["hydrophobic"]["solid_fluid_strength"],
                      radius=radius, lattice_spacing=lattice_spacing,
                      fluid_fluid_strength=params["fluid_fluid_strength"], end_time=trunk_until,
                      plate_half_width=plate_half_width)
    d = case.to_dict()
    d["output"].update(snapshot_every=SNAPSHOT_EVERY, checkpoint_every=CHECKPOINT_EVERY,
                       keep_checkpoints=KEEP_CHECKPOINTS)
    return case_from_dict(d)


def stop_step(run_dir, stop_fill=PROTOCOL["stop_fill"]) -> dict | None:
    """The checkpoint to stop the flow at (module doc) and the state measured there:
    among the checkpoints before the first one with a pit floor wet, the first with
    ring 1 or 2 at least ``stop_fill`` wet and the liquid at least half-way down, else
    the first with the rings that wet.  None when there is none (the pits never fill
    that far with the floor dry at a checkpoint, or fill to the floor between two)."""
    from ..measure.snapshot import measure_snapshot
    run_dir = Path(run_dir)
    steps = sorted(int(p.stem.split("_")[1]) for p in run_dir.glob("checkpoints/checkpoint_*.npz"))
    if steps and steps[0] != 0:
        raise CaseError(f"{run_dir}: its first checkpoints were removed (the earliest kept is "
                        f"step {steps[0]}): rerun it in a new output directory")
    have = {int(p.stem.split("_")[1]) for p in run_dir.glob("snapshots/step_*.vtu")}
    candidates = []
    for step in (s for s in steps if s in have):
        m = measure_snapshot(run_dir, step)
        rings = [m.get(f"wet_fraction_ring{i}") for i in (1, 2)]
        rings = [r for r in rings if r is not None and not math.isnan(r)]
        if (m.get("floor_fraction") or 0.0) > 0:
            break                            # past the point: the floor is wet already
        if rings and max(rings) >= stop_fill:
            candidates.append(m)
            if (m.get("wet_reach") or 0.0) >= 0.5:
                return _state(m)
    return _state(candidates[0]) if candidates else None


def _state(m) -> dict:
    keys = ("step", "time", "wetting_state", "theta_x", "theta_z", "wet_fraction", "wet_reach",
            "floor_fraction", "equivalent_radius", "rms_speed") + tuple(
                f"wet_fraction_ring{i}" for i in range(1, RINGS + 1))
    return {k: m.get(k) for k in keys}


def _own_wall_time(run_dir, parent_checkpoint=None):
    """The wall time (s) of a run's own steps: its run_wall_time_s less that of the
    checkpoint it was branched from (None where not recorded)."""
    total = (run_meta(run_dir) or {}).get("run_wall_time_s")
    before = 0.0
    if parent_checkpoint is not None:
        with np.load(parent_checkpoint) as data:
            before = float(data["run_wall_time_s"]) if "run_wall_time_s" in data.files else math.nan
    own = None if total is None else total - before
    return None if own is None or math.isnan(own) else own


def _comparable(case_dict):
    """A case dict without what does not change the run (how many checkpoints are kept)."""
    if isinstance(case_dict, dict):
        case_dict = {**case_dict, "output": {k: v for k, v in case_dict.get("output", {}).items()
                                             if k != "keep_checkpoints"}}
    return case_dict


def run_droplet(out_dir, grade, radius, params, *, protocol=PROTOCOL, lattice_spacing=5e-5,
                threads=None, progress=True, plate_half_width=None) -> dict:
    """One droplet through the protocol of the module doc; its row."""
    import shutil

    from ..branch import branch_run
    from ..measure.snapshot import measure_snapshot
    from ..run import latest_checkpoint
    from ..sweep import _jsonify, _run_dir_case
    base = Path(out_dir) / "runs" / f"{grade}_R{radius * 1e3:g}mm"
    trunk, stopped, released = base / "trunk", base / "stopped", base / "released"
    case = threshold_case(grade, radius, params, lattice_spacing=lattice_spacing,
                          trunk_until=protocol["trunk_until"], plate_half_width=plate_half_width)
    if _comparable(_run_dir_case(trunk)) not in (None, _comparable(_jsonify(case.to_dict()))):
        raise CaseError(f"{trunk}: made with another case (calibration, dx, trunk_until or "
                        "plate): use another output directory")
    run_or_resume(trunk, threads, progress, case)
    geo = RoughSurface(**PAPER_SURFACES[f"dual_rectangular_{grade}"])
    row = {"grade": grade, "radius": radius,
           "critical_pressure": critical_pressure(params["surface_tension"],
                                                  params["hydrophobic"]["theta"],
                                                  geo.width, geo.gap),
           "wall_time_runs": {"trunk": _own_wall_time(trunk)}}
    stop = stop_step(trunk, protocol["stop_fill"])
    if stop is None:
        end = _state(measure_snapshot(trunk))
        row.update(outcome="no stop", stop=None, trunk_end=end,
                   wall_time=row["wall_time_runs"]["trunk"])
        if end["equivalent_radius"]:
            row["laplace_pressure"] = laplace_pressure(params["surface_tension"],
                                                       end["equivalent_radius"])
            row["pressure_ratio"] = row["laplace_pressure"] / row["critical_pressure"]
        return row
    if ensure_branch(stopped, lambda: branch_run(
            trunk, stopped, step=stop["step"], end_time=protocol["damped_until"], velocity="zero",
            damping_time=protocol["damping_time"], snapshot_every=4 * SNAPSHOT_EVERY,
            keep_checkpoints=BRANCH_KEEP_CHECKPOINTS, overwrite=True),
            run=str(trunk.resolve()), step=stop["step"], velocity="zero",
            end_time=protocol["damped_until"], damping_time=protocol["damping_time"]):
        shutil.rmtree(released, ignore_errors=True)        # it continued the old one
    run_or_resume(stopped, threads, progress)
    ensure_branch(released, lambda: branch_run(
        stopped, released, end_time=protocol["released_until"], run_to_end=True,
        keep_checkpoints=BRANCH_KEEP_CHECKPOINTS, overwrite=True),
        run=str(stopped.resolve()), step=int(latest_checkpoint(stopped).stem.split("_")[1]),
        end_time=protocol["released_until"], run_to_end=True)
    run_or_resume(released, threads, progress)
    walls = row["wall_time_runs"]
    walls["stopped"] = _own_wall_time(
        stopped, trunk / "checkpoints" / f"checkpoint_{stop['step']:08d}.npz")
    walls["released"] = _own_wall_time(released, latest_checkpoint(stopped))
    damped_end, end = _state(measure_snapshot(stopped)), _state(measure_snapshot(released))
    row.update(stop=stop, damped_end=damped_end, end=end, outcome=_outcome(end),
               wall_time=None if None in walls.values() else sum(walls.values()),
               equivalent_radius=end["equivalent_radius"],
               laplace_pressure=laplace_pressure(params["surface_tension"], end["equivalent_radius"]))
    row["pressure_ratio"] = row["laplace_pressure"] / row["critical_pressure"]
    return row


def _outcome(end) -> str:
    """fills (a pit floor under the droplet wet), holds (none), or the state that
    leaves nothing to judge (no contact, no depression under it)."""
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


def _key(row):
    return row["grade"], round(row["radius"] * 1e9)


def run_threshold(out_dir, *, grades=("fine",), radii_mm=(0.5, 0.6, 0.7), params=None,
                  protocol=None, lattice_spacing=5e-5, threads=None, progress=True,
                  results_dir=None, name="static_threshold", plate_half_width=None) -> dict:
    """The droplets of ``grades`` x ``radii_mm`` through the protocol, stored after each
    one; the rows of earlier calls under ``name`` (same protocol, dx and strengths:
    otherwise refused) are kept, a study run in parts.  A droplet whose run fails gets
    a row with outcome "failed" and its message; the others go on."""
    from ..simulation import SimulationError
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
    old = load_result(name, results_dir)
    rows = []
    if old is not None:
        if (old.get("protocol") != protocol or old.get("lattice_spacing") != lattice_spacing
                or not all(math.isclose(old["parameters"][k], params[k], rel_tol=1e-9)
                           for k in ("fluid_fluid_strength", "surface_tension"))
                or not math.isclose(old["parameters"]["hydrophobic"]["solid_fluid_strength"],
                                    params["hydrophobic"]["solid_fluid_strength"], rel_tol=1e-9)):
            raise CaseError(f"stored study '{name}' was made with another protocol, dx or "
                            "calibration: give this one another --name")
        rows = old["rows"]
    calls = (old or {}).get("calls", [])
    t0 = time.perf_counter()
    payload = {}
    for g in grades:
        for r in dict.fromkeys(radii_mm):                  # each radius once
            try:
                row = run_droplet(out_dir, g, r * 1e-3, params, protocol=protocol,
                                  lattice_spacing=lattice_spacing, threads=threads,
                                  progress=progress, plate_half_width=plate_half_width)
            except (RuntimeError, SimulationError) as exc:
                row = {"grade": g, "radius": r * 1e-3, "outcome": "failed",
                       "message": " ".join(str(exc).split()), "stop": None}
            rows = sorted([x for x in rows if _key(x) != _key(row)] + [row],
                          key=lambda x: (GRADES.index(x["grade"]), x["radius"]))
            payload = {"lattice_spacing": lattice_spacing, "parameters": params,
                       "protocol": protocol, "rows": rows, "brackets": brackets(rows),
                       "calls": calls + [{"grades": list(grades), "radii_mm": list(radii_mm),
                                          "wall_time_s": time.perf_counter() - t0}]}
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


def _phi(s) -> str:
    if not s or s.get("wet_fraction") is None:
        return (s or {}).get("wetting_state") or "-"
    return f"phi {s['wet_fraction']:.2f} reach {s['wet_reach']:.2f} floor {s['floor_fraction']:.2f}"


def _pressure_text(r) -> str:
    if r.get("laplace_pressure") is None:
        return f"{'-':7s}  {'-':6s}"
    return f"{r['laplace_pressure']:<7.1f}  {r['pressure_ratio']:<6.2f}"


def format_threshold(result) -> str:
    from ..measure.snapshot import _rings
    p = result["protocol"]
    lines = [f"Static threshold (flow stopped when ring 1 or 2 is {p['stop_fill']:g} wet, no floor; "
             f"damped tau = {p['damping_time']:g} s to {p['damped_until'] * 1e3:g} ms, free to "
             f"{p['released_until'] * 1e3:g} ms)",
             "  grade   R0 [mm]  dP [Pa]  dP/p_c  stop [ms]  rings 1-4 at the stop  "
             "at the stop                   damped end                    end                  "
             "         outcome   wall [s]"]
    for r in result["rows"]:
        head = f"  {r['grade']:7s} {r['radius'] * 1e3:<7.3g}  {_pressure_text(r)}  "
        if r["outcome"] == "failed":
            lines.append(f"{head}run failed: {r['message']}")
        elif r["stop"] is None:
            lines.append(f"{head}-          no checkpoint with the pits {p['stop_fill']:g} full and "
                         f"the floor dry (at {p['trunk_until'] * 1e3:g} ms: {_phi(r['trunk_end'])})")
        else:
            wall = "-" if r.get("wall_time") is None else f"{r['wall_time']:.0f}"
            lines.append(f"{head}{r['stop']['time'] * 1e3:<9.2f}  {_rings(r['stop']):21s}  "
                         f"{_phi(r['stop']):28s}  {_phi(r['damped_end']):28s}  {_phi(r['end']):28s}  "
                         f"{r['outcome']:8s}  {wall}")
    for g, b in result["brackets"].items():
        lo = "-" if b["holds_up_to"] is None else f"{b['holds_up_to']:.2f}"
        hi = "-" if b["fills_from"] is None else f"{b['fills_from']:.2f}"
        note = "" if b["consistent"] else "  (not monotonic: a droplet holds above one that fills)"
        lines.append(f"  {g}: holds up to {lo} p_c, fills from {hi} p_c{note}")
    walls = [r["wall_time"] for r in result["rows"] if r.get("wall_time") is not None]
    lines.append(f"  wall time of the runs, summed: {sum(walls):.0f} s ({len(walls)} droplets; "
                 "each run's own steps, on this machine)")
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
    ax.set_title(f"flow stopped at ring fill {result['protocol']['stop_fill']:g}: "
                 "filled (red) / held (open)", fontsize=9)
    return save_figure(fig, png)


def command(args) -> int:
    """``pfsph study threshold`` (the parser is in :mod:`pfsph.studies.cli`)."""
    from .cli import _calibrated
    from .common import DEFAULT_RESULTS_DIR
    params = _calibrated(args, summation_only=True)
    if params is None:
        return 2
    protocol = {k: getattr(args, k) for k in PROTOCOL}
    result = run_threshold(args.out, grades=tuple(args.grades), radii_mm=tuple(args.radii),
                           params=params, protocol=protocol, threads=args.threads,
                           progress=not args.quiet, results_dir=args.results, name=args.name)
    print(format_threshold(result))
    png = plot_threshold(result, Path(args.results or DEFAULT_RESULTS_DIR) / "figures"
                         / f"{args.name}.png")
    print(f"figure: {png}")
    return 0
