"""Capillary intrusion into the roughness under a set pressure (not a study of the paper;
it tests Eq. 30 in the model without a droplet).

A droplet's Laplace pressure (Eq. 31) is not the only thing that acts on its pit
mouths: the collapse from sphere to cap drives liquid in too (docs/validation.md, Rough surfaces),
and where a droplet's liquid stops is a matter of both.  Here the pressure is set and
nothing else moves: a liquid layer ``layer_thickness`` thick lies on
``cells`` x ``cells`` periods of a rough surface, periodic in x and z (an endless
layer, so it has a flat free surface and no Laplace pressure of its own), and a body
force g on the liquid presses it onto the tops.  The pressure on the mouth plane (the
nominal surface, dx/2 above the top solid layer) is then, by the momentum balance of
the liquid above it, ``Delta P = M g / A``: M the mass of the liquid above the plane
(counted from the particles, so as liquid enters the pits the pressure falls a
little, as it would in an experiment with a finite reservoir) and A the patch's area.
It does not depend on the equation of state or on the liquid's density.

The body force is set so that the start has ``Delta P = ratio x p_c``: for square
blocks (``dual_rectangular``) p_c of Eq. 30, the force balance of a meniscus that
advances down the block walls, -sigma cos(theta_0) x block perimeter = Delta P x gap
area, with the calibrated sigma and theta_0; for bars (``rectangular``, grooves
along z, not the paper's Table III surfaces) the same balance per groove,
p_c = -2 sigma cos(theta_0) / d.  The liquid starts on the lattice, its lowest layer one
spacing above the tops (the pits empty).  The run is overdamped (-v/tau, tau growing
from 1e-5 s to ``damping_time`` over the first 2 ms, then held) to ``damped_until``:
quasi-static, no inertia; then free to ``end_time``.

*Lowered* runs (``lower_from`` R1, ``lower_to`` R2, ...) test whether liquid that has
gone in comes back out: each is a branch (:func:`pfsph.branch.branch_run`) of the run
at ratio R1 from its last checkpoint with the body force lowered so that Delta P =
R2 x p_c there, overdamped (tau = ``damping_time``) for ``damped_until``.  (A start
with the pits already part filled on the lattice is no substitute: the lattice start
contracts by about 10 % in each direction as the liquid settles to its density, about
1300 kg/m^3, and that alone pulls such liquid out of the pits.)

``gap`` and ``block_width`` set the pits' width d and the blocks' (or bars') width l
(whole numbers of lattice spacings; None: the grade's), so that the width of the pits
in support radii, which Eq. 30 does not contain, can be varied at a fixed resolution;
runs with either set are named ``..._d<n>dx_l<n>dx_p<ratio>``.

``pit_depth`` sets the blocks' or bars' height H (a whole number of lattice spacings;
the paper's 0.2 mm by default; Eq. 30 does not depend on H).  The body force presses
the liquid in the pits too: a layer of depth moves liquid of density rho from above
the mouth plane into the pits, which lowers Delta P by its weight over the whole area
and raises the pressure under the pits' liquid by its weight over the pits' share f of
it, so the meniscus pressure rises by g rho dx (1 - f) a layer (1.2 % of the start's
Delta P on the fine blocks at 1300 kg/m^3 in the 1 mm layer).  A meniscus that has
left the mouths of straight deep pits therefore goes on to the floor.  ``press =
"piston"`` applies the body force to the liquid above the mouth plane only
(``[gravity] above``): the pits' liquid then weighs nothing, the meniscus pressure is
Delta P, and it falls as liquid enters, so a meniscus can stop part way down.

The solid density (``[model] solid_density``) is the calibration's
(:func:`pfsph.studies.rough.calibrated_parameters`: that of its Table I study), so that
s_sf gives the theta_0 p_c is computed with; runs with another mode than the summation
are named ``..._<mode>_p<ratio>``.

``lower_at_depth`` N > 0 starts the lowered runs instead from the trunk's first
checkpoint whose liquid is N layers down (the trunk keeps every checkpoint for it),
with the flow stopped there: liquid caught on its way down, as a droplet's collapse
leaves it, relieved.

Per snapshot the wet fraction phi, the reach and the floor fraction of the pits under
the whole patch (:func:`pfsph.measure.wetting.classify_wetting`), Delta P on the mouth
plane and the meniscus pressure under the pits' liquid
(:func:`pfsph.studies.intrusion_measure.measure_state`).

By Eq. 30 a meniscus in straight-walled pits goes down to the floor when Delta P >
p_c cos(theta_a) / cos(theta_0) and comes back up to the mouths when Delta P <
p_c cos(theta_r) / cos(theta_0); in between it stays where it is.  The outcome of a
run is its pits' depth of liquid in lattice layers (reach x n) at the end, beside
the depth it started with (a lowered run: the depth at its branch point).
"""
from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np

from ..case import CaseError, case_from_dict
from ..integrator import sound_speed_limit
from ..rough import PAPER_SURFACES, RoughSurface, critical_pressure, rough_surface_points
from .common import STUDY_MAX_COMPRESSION, load_result, solid_density_of, store_result
from .intrusion_measure import (SOLID_THICKNESS, measure_run, measure_state, mouth_plane,
                                outcome, passing_pressures)
from .rough_paper import PAPER_PIT_DEPTH

PATTERNS = ("dual_rectangular", "rectangular")
#: the start's Delta P / p_c by default
RATIOS = (0.5, 0.7, 0.85, 1.0, 1.15, 1.3, 1.5)
#: the protocol (s, m; ``press`` a word): see the module doc; ``pit_depth`` is the height
#: H of the bars or blocks (the paper's 0.2 mm by default)
PROTOCOL = {"damping_time": 1e-4, "damped_until": 0.02, "end_time": 0.03,
            "layer_thickness": 1.0e-3, "cells": 2, "pit_depth": PAPER_PIT_DEPTH,
            "press": "weight", "lower_at_depth": 0, "gap": None, "block_width": None}
#: ``press``: "weight", the body force on all of the liquid, or "piston", on the liquid
#: above the mouth plane only ([gravity] above)
PRESSES = ("weight", "piston")
#: what a study stored before a protocol key existed had
LEGACY_PROTOCOL = {"pit_depth": PAPER_PIT_DEPTH, "press": "weight", "lower_at_depth": 0,
                   "gap": None, "block_width": None}
#: the keys of a stored row
ROW_KEYS = ("pattern", "grade", "from_ratio", "ratio")


def capillary_pressure(surface: RoughSurface, surface_tension, contact_angle_deg) -> float:
    """p_c of the module doc (Pa): Eq. 30 for square blocks, -2 sigma cos(theta) / d
    for bars."""
    if surface.pattern == "dual_rectangular":
        return critical_pressure(surface_tension, contact_angle_deg, surface.width, surface.gap)
    if surface.pattern == "rectangular":
        return -2.0 * surface_tension * math.cos(math.radians(contact_angle_deg)) / surface.gap
    raise CaseError(f"pattern = {surface.pattern!r}: the intrusion study needs one of "
                    f"{', '.join(PATTERNS)}")


def layer_surface(pattern, grade, lattice_spacing=5e-5, pit_depth=None, gap=None,
                  block_width=None) -> RoughSurface:
    """The paper's surface of ``pattern`` and ``grade`` (SPEC S3), top at y = 0, a block
    centred at x = z = 0, its height H set to ``pit_depth`` (m; None: the paper's
    0.2 mm), its gap d to ``gap`` and its blocks' or bars' width l to ``block_width``
    (m; None: the grade's); H, d and l must be whole numbers of lattice spacings."""
    from dataclasses import replace
    from .rough import check_pit_depth, whole_spacings
    if pattern not in PATTERNS:
        raise CaseError(f"pattern = {pattern!r}: one of {', '.join(PATTERNS)}")
    key = f"{pattern}_{grade}"
    if key not in PAPER_SURFACES:
        raise CaseError(f"grade = {grade!r}: one of fine, medium, coarse")
    paper = RoughSurface(**PAPER_SURFACES[key])
    geo = replace(paper, height=check_pit_depth(pit_depth, lattice_spacing),
                  gap=paper.gap if gap is None else whole_spacings("gap", gap, lattice_spacing),
                  width=paper.width if block_width is None else
                  whole_spacings("block_width", block_width, lattice_spacing))
    for what, value in (("period l + d", geo.spatial_period), ("height H", geo.height)):
        n = value / lattice_spacing
        if abs(n - round(n)) > 1e-6:
            raise CaseError(f"lattice_spacing = {lattice_spacing:g} m: the {key} surface's "
                            f"{what} = {value:g} m is not a whole number of spacings")
    return geo


def layer_particles(surface: RoughSurface, *, cells, layer_thickness, lattice_spacing):
    """(fluid, solid) lattice positions of the module doc: the patch x, z in
    [0, cells x period); the solid fills y <= S(x, z) down to SOLID_THICKNESS spacings
    under the floors; the liquid every lattice site from dx to ``layer_thickness``
    above the tops."""
    from ..geometry import lattice_points
    dx = lattice_spacing
    if not (isinstance(cells, (int, np.integer)) and cells >= 1):
        raise CaseError(f"cells = {cells!r}: a whole number of periods >= 1")
    if not layer_thickness >= 4 * dx:
        raise CaseError(f"layer_thickness = {layer_thickness:g} m: at least 4 dx")
    length = cells * surface.spatial_period
    half = 0.5 * dx
    solid = rough_surface_points(surface, (0.0, length - half), (0.0, length - half),
                                 SOLID_THICKNESS * dx, dx)
    fluid = lattice_points((0.0, dx, 0.0), (length - half, layer_thickness, length - half), dx)
    return fluid, solid


def intrusion_case(pattern, grade, ratio, params, snapshot, *, lattice_spacing=5e-5,
                   protocol=None, name=None):
    """The case of one run, with its start written to ``snapshot`` (a .vtu path); the
    body force gives Delta P = ``ratio`` x p_c at the start.  ``params``: the rough
    studies' calibration (:func:`pfsph.studies.rough.calibrated_parameters`)."""
    from ..io.vtk import write_snapshot
    p = {**PROTOCOL, **(protocol or {})}
    dx = lattice_spacing
    if not (math.isfinite(ratio) and ratio >= 0):
        raise CaseError(f"ratio = {ratio!r}: Delta P / p_c must be a finite number >= 0")
    if not 0 < p["damped_until"] <= p["end_time"]:
        raise CaseError(f"damped_until = {p['damped_until']:g} s: must be > 0 and at most "
                        f"end_time = {p['end_time']:g} s")
    if not p["damping_time"] > 0:
        raise CaseError(f"damping_time = {p['damping_time']:g} s: must be > 0")
    if p["press"] not in PRESSES:
        raise CaseError(f"press = {p['press']!r}: one of {', '.join(PRESSES)}")
    at_depth = p["lower_at_depth"]
    if not (isinstance(at_depth, (int, np.integer)) and not isinstance(at_depth, bool)
            and at_depth >= 0):
        raise CaseError(f"lower_at_depth = {at_depth!r}: a whole number of lattice layers >= 0")
    mode = solid_density_of(params)            # checked with the case (case_file)
    if mode == "extrapolated" and p["press"] == "piston":      # said in the study's terms
        raise CaseError("press = 'piston' needs [gravity] above, which solid_density = "
                        "'extrapolated' does not have: use press = 'weight'")
    geo = layer_surface(pattern, grade, dx, p["pit_depth"], p["gap"], p["block_width"])
    sigma, theta = params["surface_tension"], params["hydrophobic"]["theta"]
    if sigma is None:
        raise CaseError("the calibration has no surface tension: run 'pfsph calibrate "
                        "surface-tension --target 73.14' first")
    p_c = capillary_pressure(geo, sigma, theta)
    fluid, solid = layer_particles(geo, cells=p["cells"], layer_thickness=p["layer_thickness"],
                                   lattice_spacing=dx)
    length = p["cells"] * geo.spatial_period
    least = 3 * 1.1 * 3.42 * dx              # the cell lists' periodic box: 3 (h + skin)
    if length < least:
        raise CaseError(f"cells = {p['cells']}: a patch {length * 1e3:g} mm wide; the periodic "
                        f"box needs at least {least * 1e3:.3g} mm (3 x (support radius + skin)): "
                        f"use {math.ceil(least / geo.spatial_period)} cells or more")
    mass = 1000.0 * dx ** 3                      # the default reference density and mass
    above = np.count_nonzero(fluid[:, 1] > mouth_plane(dx)) * mass
    gravity = ratio * p_c * length ** 2 / above
    snapshot = Path(snapshot)
    snapshot.parent.mkdir(parents=True, exist_ok=True)
    positions = np.concatenate([fluid, solid])
    kind = np.concatenate([np.zeros(len(fluid), np.uint8), np.ones(len(solid), np.uint8)])
    write_snapshot(snapshot, positions, {"kind": kind, "velocity": np.zeros_like(positions)}, 0.0, 0)
    every = max(1, int(2.5e-4 / (0.8 * sound_speed_limit(3.42 * dx, 4.5))))
    half = 0.5 * dx
    d = {
        "case": {"name": name or _run_name(pattern, grade, ratio, p, dx, mode)},
        "resolution": {"lattice_spacing": dx},
        "forces": {"solid_fluid_strength": params["hydrophobic"]["solid_fluid_strength"],
                   "fluid_fluid_strength": params["fluid_fluid_strength"]},
        "gravity": {"vector": [0.0, -gravity, 0.0],
                    **({"above": mouth_plane(dx)} if p["press"] == "piston" else {})},
        "domain": {"lower": [0.0, -geo.depth - (SOLID_THICKNESS + 4) * dx, 0.0],
                   "upper": [length, p["layer_thickness"] + 1e-3, length],
                   "periodic_x": True, "periodic_z": True},
        # the bodies give the domain and the record of the geometry; the particles come
        # from the snapshot, which holds just these bodies' lattice (the study's start is a
        # file, as a lowered run's is a checkpoint)
        "bodies": [
            {"kind": "fluid_box", "lower": [0.0, dx, 0.0],
             "upper": [length - half, p["layer_thickness"], length - half]},
            {"kind": "rough_surface", "pattern": geo.pattern, "x_range": [0.0, length - half],
             "z_range": [0.0, length - half], "top": 0.0, "thickness": SOLID_THICKNESS * dx,
             "height": geo.height, "width": geo.width, "gap": geo.gap, "block_centre": [0.0, 0.0]},
        ],
        "initial": {"snapshot": str(snapshot.resolve())},
        "time": {"time_step": "auto", "safety": 0.8, "end_time": p["end_time"]},
        "relaxation": {"duration": p["damped_until"], "damping_time": 1e-5,
                       "final_damping_time": p["damping_time"],
                       "ramp_time": min(2e-3, p["damped_until"])},
        # a checkpoint with every snapshot (the last two kept): a lowered run branches
        # at most one snapshot interval before the run's end
        "output": {"snapshot_every": every, "checkpoint_every": every,
                   # every checkpoint where a lowered run starts part way down
                   "keep_checkpoints": 2 if not at_depth else 10 ** 6,
                   "diagnostics_every": 50},
        "guard": {"max_compression": STUDY_MAX_COMPRESSION},
    }
    if mode != "summation":
        d["model"] = {"solid_density": mode}
    return case_from_dict(d), p_c



def _run_name(pattern, grade, ratio, protocol=None, lattice_spacing=5e-5,
              solid_density="summation") -> str:
    """``<pattern>_<grade>_p<ratio>``, with ``_d<n>dx`` and ``_l<n>dx`` for a gap and a
    block width other than the grade's, ``_H<n>dx`` for pits of another depth than the
    paper's, ``_piston`` for a piston press and ``_<mode>`` for a solid density other
    than the summation, before the ratio."""
    p = {**PROTOCOL, **(protocol or {})}
    shape = "".join(f"_{letter}{round(p[key] / lattice_spacing)}dx"
                    for letter, key in (("d", "gap"), ("l", "block_width"))
                    if p[key] is not None)
    depth = "" if math.isclose(p["pit_depth"], PAPER_PIT_DEPTH, rel_tol=1e-9) else \
        f"_H{round(p['pit_depth'] / lattice_spacing)}dx"
    press = "_piston" if p["press"] == "piston" else ""
    mode = "" if solid_density == "summation" else f"_{solid_density}"
    return f"{pattern}_{grade}{shape}{depth}{press}{mode}_p{ratio:g}"


def _protocol_difference(old, payload) -> str | None:
    """What makes a stored study another experiment than this call (None: the same);
    the solid density first (another mode comes with another calibration's s_sf)."""
    if solid_density_of(old) != payload["solid_density"]:
        return f"solid_density = {solid_density_of(old)!r}, this call's {payload['solid_density']!r}"
    for key in ("lattice_spacing", "fluid_fluid_strength", "solid_fluid_strength",
                "surface_tension", "contact_angle"):
        a, b = old.get(key), payload[key]
        if a is None or not math.isclose(a, b, rel_tol=1e-9):
            return f"{key} = {a!r}, this call's {b!r}"
    for key, value in payload["protocol"].items():
        have = old.get("protocol", {}).get(key, LEGACY_PROTOCOL.get(key))
        if isinstance(value, str) or isinstance(have, str) or value is None:
            if have != value:
                return f"{key} = {have!r}, this call's {value!r}"
        elif have is None or not math.isclose(have, value, rel_tol=1e-9):
            return f"{key} = {have!r}, this call's {value!r}"
    return None


def _stages(m) -> dict:
    return {stage: {k: m[stage][k] for k in ("time", "wet_fraction", "reach", "floor_fraction",
                                             "depth_layers", "pressure", "meniscus_pressure")}
            for stage in ("start", "damped", "end")}


#: the stored history keeps every HISTORY_EVERY-th snapshot (1 ms) and the last, as
#: rows of HISTORY_COLUMNS
HISTORY_EVERY = 4
HISTORY_COLUMNS = ("time", "wet_fraction", "depth_layers", "floor_fraction", "pressure",
                   "meniscus_pressure")


def _measured(m, start_layers) -> dict:
    """A row's fields from a finished run's measures (:func:`measure_run`)."""
    kept = m["history"][::HISTORY_EVERY]
    if kept[-1] is not m["history"][-1]:
        kept.append(m["history"][-1])
    return {**_stages(m), "pit_layers": m["end"]["pit_layers"],
            "history": [[h[k] for k in HISTORY_COLUMNS] for h in kept],
            "outcome_damped": outcome(start_layers, m["damped"]),
            "outcome": outcome(start_layers, m["end"]),
            **passing_pressures(m["history"], start_layers),
            **passing_pressures(m["history"], start_layers, "meniscus_pressure")}


def branch_point(trunk_dir, case, layers=0):
    """The trunk's checkpoint a lowered run starts from: its latest (``layers`` = 0) or
    the first whose liquid is at least ``layers`` lattice layers down (None: none is)."""
    from ..run import latest_checkpoint
    if not layers:
        return latest_checkpoint(trunk_dir)
    for ckpt in sorted((Path(trunk_dir) / "checkpoints").glob("checkpoint_*.npz")):
        with np.load(ckpt) as c:
            if measure_state(c["fluid_pos"], c["solid_pos"], case)["depth_layers"] >= layers - 1e-9:
                return ckpt
    return None


def _lowered(trunk_dir, run_dir, ratio, p_c, protocol, progress) -> dict | None:
    """The lowered branch of the module doc (made once, resumed if interrupted) and its
    measures; with ``lower_at_depth`` N, from the trunk's first checkpoint N layers
    down, the flow stopped there (None: the trunk never got so deep)."""
    from ..branch import branch_run
    from ..case_file import load_case
    from .common import ensure_branch, run_meta, run_or_resume
    case = load_case(trunk_dir / "case.toml")
    at_depth = protocol["lower_at_depth"]
    ckpt = branch_point(trunk_dir, case, at_depth)
    if ckpt is None:
        return None
    with np.load(ckpt) as c:
        t0, step = float(c["time"]), int(c["step_count"])
        fluid, solid = c["fluid_pos"], c["solid_pos"]
        at_branch = measure_state(fluid, solid, case)
    g_trunk = -case.gravity[1]
    gravity = ratio * p_c / at_branch["pressure"] * g_trunk if at_branch["pressure"] > 0 else 0.0
    end = t0 + protocol["damped_until"]
    stop = {"velocity": "zero", "keep_checkpoints": 2} if at_depth else {}
    ensure_branch(run_dir, lambda: branch_run(trunk_dir, run_dir, step=step,
                                               gravity=(0.0, -gravity, 0.0),
                                               damping_time=protocol["damping_time"],
                                               end_time=end, run_to_end=True, overwrite=True,
                                               **stop),
                  run=str(trunk_dir.resolve()), step=step, end_time=end,
                  damping_time=protocol["damping_time"])
    run_or_resume(run_dir, None, progress)
    m = measure_run(run_dir)
    meta = run_meta(run_dir) or {}
    return {"measure": m, "at_branch": at_branch, "gravity": gravity,
            "wall_time": meta.get("wall_time_s")}


def run_study(out_dir, *, params, patterns=("dual_rectangular",), grades=("fine",), ratios=RATIOS,
              lower_from=None, lower_to=(), protocol=None, lattice_spacing=5e-5, progress=True,
              results_dir=None, name="intrusion", workers=1, scheduler=None) -> dict:
    """Every (pattern, grade, ratio) run of the module doc through the sweep runner
    (``OUT/runs/<run>``; a second call skips finished runs) and, with ``lower_from`` (one
    of ``ratios``), the lowered branches to each of ``lower_to`` (``OUT/lowered/``); the
    rows are merged with those stored under ``name`` by the same protocol (another
    protocol is refused before anything runs: give it another name) and stored as
    ``results/<name>.json``."""
    from ..sweep import run_sweep, sweep_from_cases
    p = {**PROTOCOL, **(protocol or {})}
    ratios = tuple(float(r) for r in ratios)
    if not ratios or not grades or not patterns:
        raise CaseError("patterns, grades and ratios: at least one value each")
    if (lower_from is None) != (not lower_to):
        raise CaseError("lower_from (--lower-from) and lower_to (--lower-to) go together")
    if lower_from is not None and not any(math.isclose(lower_from, r) for r in ratios):
        raise CaseError(f"lower_from = {lower_from:g}: must be one of the ratios of the call "
                        f"({', '.join(f'{r:g}' for r in ratios)})")
    if any(not (math.isfinite(r) and 0 <= r) for r in lower_to):
        raise CaseError(f"lower_to = {list(lower_to)}: ratios must be finite and >= 0")
    payload = {"lattice_spacing": lattice_spacing,
               "fluid_fluid_strength": params["fluid_fluid_strength"],
               "solid_fluid_strength": params["hydrophobic"]["solid_fluid_strength"],
               "surface_tension": params["surface_tension"],
               "contact_angle": params["hydrophobic"]["theta"],
               "solid_density": solid_density_of(params), "protocol": p,
               "parameters": params}
    old = load_result(name, results_dir)
    if old is not None:
        why = _protocol_difference(old, payload)
        if why:
            raise CaseError(f"{name}: the stored intrusion rows were run with {why}: store "
                            "this call under another name (--name)")
    out = Path(out_dir)
    t0 = time.perf_counter()
    cases, meta = {}, {}
    for pattern in patterns:
        for grade in grades:
            for ratio in ratios:
                key = _run_name(pattern, grade, ratio, p, lattice_spacing,
                                payload["solid_density"])
                case, p_c = intrusion_case(pattern, grade, ratio, params,
                                           out / "initial" / f"{key}.vtu",
                                           lattice_spacing=lattice_spacing, protocol=p, name=key)
                cases[key] = case
                meta[key] = {"pattern": pattern, "grade": grade, "from_ratio": None,
                             "ratio": ratio, "critical_pressure": p_c, "gravity": -case.gravity[1]}
    results = run_sweep(sweep_from_cases(name, cases), out, progress=progress, measure=measure_run,
                        n_workers=workers, scheduler=scheduler)
    rows = []
    for key, r in results.items():
        row = {**meta[key], "run": str(out / "runs" / key), "status": r["status"],
               "wall_time": r.get("wall_time")}
        if r["status"] == "finished":
            m = r["measure"]
            if "meniscus_pressure" not in m["end"]:     # measured before it was recorded
                m = measure_run(out / "runs" / key)
            row.update(_measured(m, m["start"]["depth_layers"]))
        else:
            row["message"] = r.get("message")
        rows.append(row)
    if lower_from is not None:
        for pattern in patterns:
            for grade in grades:
                key = _run_name(pattern, grade, lower_from, p, lattice_spacing,
                                payload["solid_density"])
                if results[key]["status"] != "finished":
                    continue
                at = f"_at{p['lower_at_depth']}" if p["lower_at_depth"] else ""
                for ratio in lower_to:
                    low_dir = out / "lowered" / f"{key}{at}_to{ratio:g}"
                    low = _lowered(out / "runs" / key, low_dir, ratio,
                                   meta[key]["critical_pressure"], p, progress)
                    row = {**meta[key], "from_ratio": float(lower_from), "ratio": float(ratio),
                           "run": str(low_dir)}
                    if low is None:
                        rows.append({**row, "status": "not reached", "message": (
                            f"the run at {lower_from:g} never had its liquid "
                            f"{p['lower_at_depth']} layers down")})
                        continue
                    # damped throughout: its last damped snapshot is its end
                    rows.append({**row, "gravity": low["gravity"], "status": "finished",
                                 "wall_time": low["wall_time"],
                                 **_measured(low["measure"], low["at_branch"]["depth_layers"])})
    if old is not None:
        done = {tuple(r[k] for k in ROW_KEYS) for r in rows}
        rows = [r for r in old["rows"] if tuple(r[k] for k in ROW_KEYS) not in done] + rows
    rows.sort(key=lambda r: (r["pattern"], r["grade"], r["from_ratio"] is not None,
                             r["from_ratio"] or 0.0, r["ratio"]))
    payload.update(rows=rows, history_columns=list(HISTORY_COLUMNS),
                   study_wall_time_s=time.perf_counter() - t0)
    payload["stored_as"] = str(store_result(name, payload, results_dir))
    return payload

