"""Droplets on rough surfaces (paper §V-IX): Table II (12 surfaces x hydrophobic /
hydrophilic), Table III (Cassie-Wenzel transition against droplet size), Table IV
(placement: brought into contact or dropped, over a pit or over a block); the
resolution check of Fig. 14 is in :mod:`pfsph.studies.resolution`.

Every droplet is set up like the smooth-plate droplets of Table I
(:mod:`pfsph.studies.table1`): a damped 2 ms relaxation on the lattice, then gravity
brings it into contact from a gap of 2 dx above the top of the roughness (or, when
``dropped``, from a centre height of 1.75 mm), and the run continues until the
``[equilibrium]`` rule says it is static.  ``placement = "slow"`` reads the paper's
"slowly brought into contact" literally: the same start 2 dx above the tops, but the
relaxation damping -v/tau stays on: tau grows from 1e-5 to 3e-3 s over
:data:`SLOW_RAMP` = 30 ms and stays at 3e-3 s to :data:`SLOW_APPROACH` = 45 ms.  The
droplet sinks at most at g tau and touches the blocks damped (at 20-28 ms, the
adhesion pulling it down the last spacings; tau is then 0.5-2 ms) and collapses from
sphere to cap damped too (the hold: a first version without it, damped for 30 ms
only, let droplets that touch late collapse undamped); the free run follows.
Like the relaxation itself it is a numerical device, not part of the model: it
removes the inertia of the undamped collapse from sphere to cap, which is what fills
the pits in the undamped contact (docs/validation.md, Rough surfaces).  The effective angles are
measured relative to the top of the roughness (the nominal surface), the state from
the liquid fraction of the depressions under the contact area
(:mod:`pfsph.measure.wetting`).  The tables are printed by
:mod:`pfsph.studies.rough_tables`.

The strengths come from the stored calibrations (:func:`calibrated_parameters`): the
s_ff that gives water's sigma and the s_sf that give the paper's theta_0 = 122.7 deg
(hydrophobic) and 84.7 deg (hydrophilic) in pfsph, which differ from the paper's
s_ff = 3.5e-6, s_sf = 0 and 1.3e-6 (see results/ and report/REPORT.md).
"""
from __future__ import annotations

import dataclasses
import math
import numbers
import time

from ..case import CaseError, case_from_dict
from ..integrator import sound_speed_limit
from ..rough import PAPER_SURFACES, RoughSurface, critical_pressure, laplace_pressure
from .common import (DEFAULT_RESULTS_DIR, STUDY_MAX_COMPRESSION, load_result,
                     solid_density_of, store_result)
from .rough_paper import (C, CW, PAPER_PIT_DEPTH, PAPER_TABLE2, PAPER_TABLE3,  # noqa: F401
                          PAPER_TABLE4, W)
from .rough_store import match_imported, merge_stored, refuse_another_study

GRADES = ("fine", "medium", "coarse")
KINDS = ("rectangular", "dual_rectangular", "sinusoidal", "dual_sinusoidal")
SURFACES = tuple(f"{k}_{g}" for k in KINDS for g in GRADES)

DROP_HEIGHT = 1.75e-3
#: placement = "slow": the damped approach and contact (s), the ramp of tau (s) and
#: its final value, held after the ramp (s)
SLOW_APPROACH, SLOW_RAMP, SLOW_FINAL_DAMPING = 0.045, 0.03, 3e-3
SLOW_INITIAL_DAMPING = 1e-5
PLACEMENTS = ("contact", "slow", "dropped")
#: what identifies a row of each table (a study run in parts replaces rows by these)
TABLE2_KEYS, TABLE3_KEYS, TABLE4_KEYS = ("wettability", "surface"), ("grade", "radius"), (
    "radius", "placement", "over")
TARGET_PHOBIC, TARGET_PHILIC = 122.7, 84.7


# ------------------------------------------------------------------ parameters
def calibrated_parameters(results_dir=None, source="table1_calibrated_sff") -> dict:
    """s_ff, sigma and the hydrophobic / hydrophilic s_sf with their theta_0, from the
    stored studies: the Table I study ``source`` (run at the calibrated s_ff), its
    interpolated s_sf for 122.7 and 84.7 deg (a target outside its curve: the nearest
    measured strength with its measured angle), and the verification runs of
    ``pfsph calibrate contact-angle --from SOURCE`` where they exist (of an iterated
    calibration the run nearest the target); also the solid
    density mode the Table I study ran with (``solid_density``) and how its droplets
    met the plate (``calibration_placement``: "contact", released 2 dx above it, or
    "slow", brought in damped as the rough droplets of placement = "slow" are)."""
    from .calibrate_cli import invert_angle, nearest_step
    t1 = load_result(source, results_dir)
    if t1 is None:
        raise FileNotFoundError(f"no stored Table I study results/{source}.json: run "
                                f"'pfsph study table1 --fluid-fluid-strength S --name {source}'")
    sff = t1.get("fluid_fluid_strength")
    sigma, route = None, None
    # the Young-Laplace steps of `pfsph calibrate surface-tension --target`, then the
    # energy-route steps of `pfsph calibrate film-tension --target`, which win where
    # both are at this s_ff (docs/validation.md, *Surface tension, by the energy route*)
    for prefix, how in (("surface_tension", "young_laplace"), ("surface_tension_film", "energy")):
        for n in range(1, 10):
            st = load_result(f"{prefix}_calibration_{n}", results_dir)
            if st and sff and math.isclose(st["fluid_fluid_strength"], sff, rel_tol=1e-3):
                sigma, route = st["sigma"], how
    out = {"fluid_fluid_strength": sff, "surface_tension": sigma, "surface_tension_route": route,
           "source": source,
           "lattice_spacing": t1["lattice_spacing"],
           "solid_density": solid_density_of(t1),
           "calibration_placement": t1.get("placement", "contact")}
    for label, target in (("hydrophobic", TARGET_PHOBIC), ("hydrophilic", TARGET_PHILIC)):
        ver = load_result(f"contact_angle_{target:g}deg_{source}", results_dir)
        if ver is not None:
            # of the verification runs (calibration_history: every step of an
            # iterated calibration), the one nearest the target
            row = ver["rows"][0]
            s, theta = nearest_step(ver.get("calibration_history", []), target) or (
                row["solid_fluid_strength"], row["theta"])
            out[label] = {"solid_fluid_strength": s, "theta": theta, "verified": True}
        else:
            theta = target
            try:
                s = invert_angle(t1["rows"], target)
            except ValueError:       # target outside the curve: the nearest end, its angle
                rows = [r for r in t1["rows"] if r["theta"] is not None]
                nearest = min(rows, key=lambda r: abs(r["theta"] - target))
                s, theta = nearest["solid_fluid_strength"], nearest["theta"]
            out[label] = {"solid_fluid_strength": s, "theta": theta, "verified": False}
    return out


# ------------------------------------------------------------------ cases
def rough_case(surface: str | RoughSurface, solid_fluid_strength, *, radius=0.8e-3,
               lattice_spacing=5e-5, fluid_fluid_strength=None, placement="contact",
               over="block", drop_height=DROP_HEIGHT, gap_spacings=2, plate_half_width=None,
               name=None, end_time=None, solid_density="summation", sound_speed=None,
               max_speed=None):
    """A droplet of radius ``radius`` above a rough surface (top of the roughness at
    y = 0), centred ``over`` a block (crest) or a pit (trough), brought into contact
    (``placement="contact"``: released 2 dx above the tops), ``"slow"`` (released there
    with the relaxation damping kept on through the contact: :data:`SLOW_APPROACH`) or
    ``"dropped"`` (centre at ``drop_height``).  ``solid_density``: the ``[model]``
    option of the same name (``"reference"`` gives every solid particle rho0 and
    P = 0, ``"extrapolated"`` the pressure of the fluid around it; both test how much
    the summation density of the roughness edges matters).  ``sound_speed``:
    [material] sound_speed (default 4.5 m/s).  ``max_speed``: [guard] max_speed in m/s
    (default the sound speed; a guard, not part of the model: a run that finishes
    under both limits is the same run)."""
    dx = lattice_spacing
    if isinstance(surface, str) and surface not in PAPER_SURFACES:
        raise CaseError(f"surface = {surface!r}: allowed {', '.join(SURFACES)}")
    geo = RoughSurface(**PAPER_SURFACES[surface]) if isinstance(surface, str) else surface
    for key, value in (("radius", radius), ("lattice_spacing", dx)):
        if not (isinstance(value, numbers.Real) and not isinstance(value, bool)
                and value > 0 and math.isfinite(value)):
            raise CaseError(f"{key} = {value!r}: must be a positive length in m")
    if over not in ("block", "pit"):
        raise CaseError(f"over = {over!r}: 'block' or 'pit'")
    if placement not in PLACEMENTS:
        raise CaseError(f"placement = {placement!r}: one of {', '.join(PLACEMENTS)}")
    cx, cz = (0.0, 0.0) if over == "block" else geo.pit_centre_offset()
    cy = drop_height if placement == "dropped" else radius + gap_spacings * dx
    if cy - radius < gap_spacings * dx * (1 - 1e-9):
        raise CaseError(f"drop_height = {drop_height:g} m: the droplet (R0 = {radius:g} m) "
                        f"would start in the roughness (its bottom must be at least "
                        f"{gap_spacings} dx above the tops)")
    half = plate_half_width or max(2e-3, 1.6 * radius)
    # the lattice start's capillary time grows as R^1.5; the fall takes sqrt(2 h / g)
    scale = max(1.0, (radius / 0.8e-3) ** 1.5)
    fall = math.sqrt(2 * max(cy - radius, 0.0) / 9.81)
    relaxation = {"duration": 2e-3, "damping_time": 1e-5, "final_damping_time": 1e-3}
    if placement == "slow":      # the damped approach replaces the free fall
        fall = SLOW_APPROACH
        relaxation = slow_relaxation()
    step_guess = 0.8 * sound_speed_limit(3.42 * dx, 4.5)
    label = surface if isinstance(surface, str) else geo.pattern
    d = {
        "case": {"name": name or f"{label}_ssf{solid_fluid_strength:.4g}_R{radius * 1e3:g}mm"},
        "resolution": {"lattice_spacing": dx},
        "forces": {"solid_fluid_strength": solid_fluid_strength},
        "bodies": [
            {"kind": "fluid_sphere", "centre": [cx, cy, cz], "radius": radius},
            {"kind": "rough_surface", "pattern": geo.pattern, "x_range": [-half, half],
             "z_range": [-half, half], "top": 0.0, "thickness": 4 * dx, "height": geo.height,
             "block_centre": [0.0, 0.0],
             **({"width": geo.width, "gap": geo.gap} if geo.is_rectangular else
                {"period": geo.period})},
        ],
        "time": {"time_step": "auto", "safety": 0.8,
                 "end_time": fall + 0.04 * scale if end_time is None else end_time},
        "relaxation": relaxation,
        "output": {"snapshot_every": max(1, int(5e-4 / step_guess)), "checkpoint_every": 2000,
                   "diagnostics_every": 50},
        "equilibrium": {"check_every": 1e-3, "max_rms_speed": 5e-3, "max_angle_drift": 0.3,
                        "min_time": min(fall + 0.012 * scale, end_time or 1.0)},
        "guard": {"max_compression": STUDY_MAX_COMPRESSION},
    }
    if fluid_fluid_strength is not None:
        d["forces"]["fluid_fluid_strength"] = fluid_fluid_strength
    if sound_speed is not None:
        d["material"] = {"sound_speed": sound_speed}
    if max_speed is not None:
        d["guard"]["max_speed"] = max_speed
    if solid_density != "summation":
        d["model"] = {"solid_density": solid_density}
    return case_from_dict(d)


def _run(name, cases, out_dir, workers, scheduler, progress):
    from ..sweep import run_sweep, sweep_from_cases
    from .table1 import measure_sessile_run
    t0 = time.perf_counter()
    results = run_sweep(sweep_from_cases(name, cases), out_dir, scheduler=scheduler,
                        n_workers=workers, progress=progress, measure=measure_sessile_run)
    return results, time.perf_counter() - t0


def _row(result):
    """The numbers of one finished run (None values for a failed one)."""
    if result["status"] != "finished":
        return {"status": result["status"], "theta_x": None, "theta_z": None, "state": None,
                "wall_time": result.get("wall_time")}
    m = result["measure"]
    return {"status": "finished", "theta_x": m["theta_x"], "theta_z": m["theta_z"],
            "epsilon": m["epsilon"], "state": m.get("wetting_state"),
            "wet_fraction": m.get("wet_fraction"), "wet_reach": m.get("wet_reach"),
            "floor_fraction": m.get("floor_fraction"), "equivalent_radius": m.get("equivalent_radius"),
            "height": m["height"], "time": m["time"], "equilibrium_reached": m["equilibrium_reached"],
            "n_stray": m["n_stray"], "edge_clearance": m.get("edge_clearance"),
            "reaches_solid_edge": m.get("reaches_solid_edge"),
            **{k: m.get(k) for k in ("pinned_x", "pinned_z", "contact_line_x_minus",
                                     "contact_line_x_plus") if k in m},
            "wall_time": result.get("wall_time")}


# ------------------------------------------------------------------ Table II
def run_table2(out_dir, *, surfaces=SURFACES, wettabilities=("hydrophobic", "hydrophilic"),
               params=None, lattice_spacing=5e-5, workers=1, scheduler=None, progress=True,
               results_dir=None, name="table2", over="block", imported=(), **case_options) -> dict:
    """Table II: R0 = 0.8 mm on the 12 surfaces, hydrophobic and hydrophilic, centred
    ``over`` a block / crest (default) or a pit / trough: the paper does not say
    where its Table II droplets were centred, and its Table IV shows that this moves
    the effective angle by up to 17 deg (pinning).  ``imported``: stored results of
    runs made elsewhere (a sweep) that are droplets of this call; they are taken, not
    rerun (:func:`pfsph.studies.rough_store.match_imported` checks that their cases are
    this call's)."""
    params = params or calibrated_parameters(results_dir)
    if over not in ("block", "pit"):
        raise CaseError(f"over = {over!r}: 'block' or 'pit'")
    solid_density = case_options.get("solid_density", "summation")
    placement = case_options.get("placement", "contact")
    this_call = _refuse_stored(name, results_dir, "Table II", TABLE2_KEYS, params, lattice_spacing,
                               solid_density, over=over, placement=placement)
    suffix = "" if over == "block" else "_over_pit"
    cases = {}
    for w in wettabilities:
        s = params[w]["solid_fluid_strength"]
        for surf in surfaces:
            cases[f"{w}_{surf}"] = rough_case(surf, s, lattice_spacing=lattice_spacing,
                                              fluid_fluid_strength=params["fluid_fluid_strength"],
                                              over=over, **case_options)
    taken = match_imported(imported, cases)
    cases = {k + suffix: c for k, c in cases.items() if k not in taken}
    results, wall = _run(name, cases, out_dir, workers, scheduler, progress) if cases else ({}, 0.0)
    results = {k[:len(k) - len(suffix)] if suffix else k: v for k, v in results.items()}
    results.update(taken)
    rows = []
    for w in wettabilities:
        for surf in surfaces:
            paper = PAPER_TABLE2[surf][0 if w == "hydrophobic" else 1]
            geo = RoughSurface(**PAPER_SURFACES[surf])
            rows.append({"surface": surf, "wettability": w, "roughness_ratio": geo.roughness_ratio(0.8e-3),
                         "solid_fluid_strength": params[w]["solid_fluid_strength"],
                         "paper_theta_x": paper[0], "paper_theta_z": paper[1], "paper_state": paper[2],
                         **_row(results[f"{w}_{surf}"])})
    rows = merge_stored(name, results_dir, rows, "Table II", **this_call)
    order = {(w, s): i for i, (w, s) in enumerate((w, s) for w in ("hydrophobic", "hydrophilic")
                                                   for s in SURFACES)}
    rows.sort(key=lambda r: order.get((r["wettability"], r["surface"]), len(order)))
    payload = {"lattice_spacing": lattice_spacing, "parameters": params, "rows": rows,
               "study_wall_time_s": wall, "summary": table2_summary(rows),
               "solid_density": solid_density, "placement": placement, "over": over}
    if placement == "slow":
        payload["slow_schedule"] = _slow_schedule()
    payload["stored_as"] = str(store_result(name, payload, results_dir))
    return payload


def table2_summary(rows) -> dict:
    done = [r for r in rows if r["theta_x"] is not None]
    within = [abs(r[f"theta_{a}"] - r[f"paper_theta_{a}"]) <= 5.0 for r in done for a in "xz"]
    both = [abs(r["theta_x"] - r["paper_theta_x"]) <= 5 and abs(r["theta_z"] - r["paper_theta_z"]) <= 5
            for r in done]
    return {"droplets": len(rows), "finished": len(done),
            "state_matches": sum(r["state"] == r["paper_state"] for r in done),
            "angles_within_5deg": int(sum(within)), "angles": len(within),
            "droplets_both_within_5deg": int(sum(both))}


def _refuse_stored(name, results_dir, label, keys, params, lattice_spacing, solid_density,
                   **position) -> dict:
    """This call as :func:`pfsph.studies.rough_store.stored_difference` compares it
    (``position``: over / pit_depth / placement), after refusing it if the study stored
    under ``name`` is another experiment; pass it on to ``merge_stored``."""
    this_call = dict(keys=keys, params=params, lattice_spacing=lattice_spacing,
                     solid_density=solid_density, slow_schedule=_slow_schedule(), **position)
    refuse_another_study(name, results_dir, label, **this_call)
    return this_call


def slow_relaxation() -> dict:
    """The ``[relaxation]`` table of placement = "slow" (the rough droplets here, the
    smooth-plate droplets of ``pfsph study table1 --placement slow``): tau from
    :data:`SLOW_INITIAL_DAMPING` to :data:`SLOW_FINAL_DAMPING` over :data:`SLOW_RAMP`,
    held to :data:`SLOW_APPROACH`."""
    return {"duration": SLOW_APPROACH, "damping_time": SLOW_INITIAL_DAMPING,
            "final_damping_time": SLOW_FINAL_DAMPING, "ramp_time": SLOW_RAMP}


def _slow_schedule() -> dict:
    """The damping schedule of placement = "slow", stored with a study's results."""
    return {"damped_for": SLOW_APPROACH, "ramp_time": SLOW_RAMP,
            "initial_damping_time": SLOW_INITIAL_DAMPING, "final_damping_time": SLOW_FINAL_DAMPING}


# ------------------------------------------------------------------ Table III / IV
def paper_table3_index(radius_mm):
    """The column of PAPER_TABLE3 of a droplet of R0 = ``radius_mm`` (None: not one of
    the paper's radii)."""
    r = round(radius_mm, 6)
    return PAPER_TABLE3["radii_mm"].index(r) if r in PAPER_TABLE3["radii_mm"] else None


def _check_surface_tension(params, results_dir=None):
    """Tables III and IV need sigma for p_c (Eq. 30) and Delta P (Eq. 31): refuse to
    start their runs without a stored surface-tension calibration at the study's s_ff
    (:func:`calibrated_parameters` reads surface_tension_calibration_N and
    surface_tension_film_calibration_N, the studies of ``pfsph calibrate surface-tension
    --target`` and ``pfsph calibrate film-tension --target``)."""
    if params.get("surface_tension") is None:
        sff = params.get("fluid_fluid_strength")
        where = results_dir or DEFAULT_RESULTS_DIR
        raise CaseError(
            f"no stored surface-tension calibration at s_ff = "
            f"{'?' if sff is None else format(sff, '.4g')} N ({where}/surface_tension_calibration_N.json "
            "or surface_tension_film_calibration_N.json), needed for p_c and Delta P: run "
            "'pfsph calibrate film-tension --target SIGMA_mN_per_m' (or calibrate surface-tension) "
            "without --name, which stores its steps under that name; one must be at this s_ff")


def _transition_rows(results, keys, params, grade_of):
    sigma = params["surface_tension"]
    theta0 = params["hydrophobic"]["theta"]
    rows = []
    for key, meta in keys.items():
        row = {**meta, **_row(results[key])}
        geo = RoughSurface(**PAPER_SURFACES[f"dual_rectangular_{grade_of(meta)}"])
        row["critical_pressure"] = critical_pressure(sigma, theta0, geo.width, geo.gap)
        if row.get("equivalent_radius"):
            row["laplace_pressure"] = laplace_pressure(sigma, row["equivalent_radius"])
        rows.append(row)
    return rows


def check_pit_depth(pit_depth, lattice_spacing):
    """``pit_depth`` of :func:`run_table3`: None (the paper's H) or a positive length
    that is a whole number of lattice spacings (the solid fills y < S on the lattice,
    so any other depth would be rounded by the lattice)."""
    if pit_depth is None:
        return PAPER_PIT_DEPTH
    return whole_spacings("pit_depth", pit_depth, lattice_spacing)


def whole_spacings(what, value, lattice_spacing) -> float:
    """``value`` (m, named ``what`` in the error) checked to be a positive whole number
    of lattice spacings, at least one."""
    if not (isinstance(value, numbers.Real) and not isinstance(value, bool)
            and value > 0 and math.isfinite(value)):
        raise CaseError(f"{what} = {value!r}: must be a positive length in m")
    layers = value / lattice_spacing
    if round(layers) < 1 or abs(layers - round(layers)) > 1e-6 * max(1.0, layers):
        raise CaseError(f"{what} = {value:g} m: must be a whole number of lattice "
                        f"spacings (dx = {lattice_spacing:g} m; {layers:.3g} dx given)")
    return float(value)


def run_table3(out_dir, *, grades=GRADES, radii_mm=PAPER_TABLE3["radii_mm"], params=None,
               lattice_spacing=5e-5, workers=1, scheduler=None, progress=True, results_dir=None,
               name="table3", pit_depth=None, **case_options) -> dict:
    """Table III / Fig. 17-18: hydrophobic dual-rectangular surfaces, R0 = 0.5-1.6 mm.
    ``pit_depth``: the block height H in m (default the paper's 0.2 mm); not a study of
    the paper: it tests whether the pits' depth in support radii, which Eq. 30's p_c does
    not contain, decides the state.  Rows stored under ``name`` with another depth are
    refused before anything runs."""
    depth = check_pit_depth(pit_depth, lattice_spacing)
    params = params or calibrated_parameters(results_dir)
    solid_density = case_options.get("solid_density", "summation")
    placement = case_options.get("placement", "contact")
    this_call = _refuse_stored(name, results_dir, "Table III", TABLE3_KEYS, params, lattice_spacing,
                               solid_density, pit_depth=depth, placement=placement)
    _check_surface_tension(params, results_dir)
    s = params["hydrophobic"]["solid_fluid_strength"]
    cases, keys = {}, {}
    for g in grades:
        paper_geo = RoughSurface(**PAPER_SURFACES[f"dual_rectangular_{g}"])
        for r in radii_mm:
            key = f"{g}_R{r:g}mm"
            if math.isclose(depth, paper_geo.height, rel_tol=1e-9):
                surface, label = f"dual_rectangular_{g}", {}
            else:      # the paper's blocks, made taller; the name says so
                surface = dataclasses.replace(paper_geo, height=depth)
                label = {"name": f"dual_rectangular_{g}_H{depth * 1e3:g}mm_ssf{s:.4g}_R{r:g}mm"}
            cases[key] = rough_case(surface, s, radius=r * 1e-3,
                                    lattice_spacing=lattice_spacing,
                                    fluid_fluid_strength=params["fluid_fluid_strength"],
                                    **label, **case_options)
            i = paper_table3_index(r)
            keys[key] = {"grade": g, "radius": r * 1e-3,
                         "paper_theta_x": None if i is None else PAPER_TABLE3["theta_x"][g][i],
                         "paper_theta_z": None if i is None else PAPER_TABLE3["theta_z"][g][i],
                         "paper_equivalent_radius": None if i is None else PAPER_TABLE3["req_mm"][i] * 1e-3}
    results, wall = _run(name, cases, out_dir, workers, scheduler, progress)
    rows = _transition_rows(results, keys, params, lambda m: m["grade"])
    rows = merge_stored(name, results_dir, rows, "Table III", **this_call)
    rows.sort(key=lambda r: (GRADES.index(r["grade"]), r["radius"]))
    payload = {"lattice_spacing": lattice_spacing, "parameters": params, "rows": rows,
               "study_wall_time_s": wall,
               "summary": transition_summary(rows, pit_layers=round(depth / lattice_spacing)),
               "solid_density": solid_density, "placement": placement, "pit_depth": depth}
    if placement == "slow":
        payload["slow_schedule"] = _slow_schedule()
    payload["stored_as"] = str(store_result(name, payload, results_dir))
    return payload


def mouth_only(row, pit_layers=4) -> bool:
    """The liquid wets at most the mouth layer of the pits (median reach <= 1 / n for
    pits n lattice layers deep, 4 for the paper's H = 0.2 mm at dx = 5e-5 m) and no
    pit floor: a Cassie meniscus by its shape, whatever phi says (phi ~ 1 / n for it,
    see pfsph.measure.wetting).  False for rows stored without the depth measures."""
    reach, floor = row.get("wet_reach"), row.get("floor_fraction")
    return reach is not None and floor is not None and reach <= 1 / pit_layers + 1e-9 and floor == 0


def transition_summary(rows, band=30.0, pit_layers=4) -> dict:
    """The Table III targets: Wenzel above p_c + band, Cassie below p_c - band; also how
    many below the band are Cassie by shape (:func:`mouth_only`; ``pit_layers``: the
    pits' depth in lattice spacings)."""
    high = [r for r in rows if r.get("laplace_pressure") and r["laplace_pressure"] > r["critical_pressure"] + band]
    low = [r for r in rows if r.get("laplace_pressure") and r["laplace_pressure"] < r["critical_pressure"] - band]
    return {"above_band": len(high), "above_band_wenzel": sum(r["state"] == W for r in high),
            "below_band": len(low), "below_band_cassie": sum(r["state"] == C for r in low),
            "below_band_mouth_only": sum(r["state"] == C or mouth_only(r, pit_layers) for r in low)}


def table4_summary(rows) -> dict:
    """States matching the paper's Table IV, over the runs that have a paper row (a
    radius or placement the paper did not run is not compared)."""
    compared = [r for r in rows if r.get("paper_state") is not None]
    return {"state_matches": sum(r["state"] == r["paper_state"] for r in compared),
            "compared": len(compared), "runs": len(rows)}


def run_table4(out_dir, *, radii_mm=(0.7, 1.4), placements=("contact", "dropped"),
               positions=("pit", "block"), params=None, lattice_spacing=5e-5, workers=1,
               scheduler=None, progress=True, results_dir=None, name="table4",
               **case_options) -> dict:
    """Table IV: the R_eq = 0.64 and 1.3 mm droplets (R0 = 0.7, 1.4 mm) on the fine
    dual-rectangular hydrophobic surface, placed or dropped, over a pit or a block.
    ``placements``: any of :data:`PLACEMENTS` ("slow" rows are compared with the paper's
    "contact" ones); ``placements`` / ``positions`` select a subset of the four runs per radius; rows
    stored earlier under ``name`` that this call does not redo are kept (a study run
    in parts)."""
    params = params or calibrated_parameters(results_dir)
    _check_surface_tension(params, results_dir)
    solid_density = case_options.get("solid_density", "summation")
    this_call = _refuse_stored(name, results_dir, "Table IV", TABLE4_KEYS, params, lattice_spacing,
                               solid_density)
    s = params["hydrophobic"]["solid_fluid_strength"]
    cases, keys = {}, {}
    for r in radii_mm:
        for placement in placements:
            for over in positions:
                key = f"R{r:g}mm_{placement}_{over}"
                cases[key] = rough_case("dual_rectangular_fine", s, radius=r * 1e-3,
                                        lattice_spacing=lattice_spacing, placement=placement,
                                        over=over, fluid_fluid_strength=params["fluid_fluid_strength"],
                                        **case_options)
                # "slow" is the paper's "slowly brought into contact" done damped
                paper = PAPER_TABLE4.get((r, "contact" if placement == "slow" else placement, over))
                keys[key] = {"radius": r * 1e-3, "placement": placement, "over": over,
                             "paper_theta_x": paper and paper[0], "paper_theta_z": paper and paper[1],
                             "paper_state": paper and paper[2]}
    results, wall = _run(name, cases, out_dir, workers, scheduler, progress)
    rows = _transition_rows(results, keys, params, lambda m: "fine")
    rows = merge_stored(name, results_dir, rows, "Table IV", **this_call)
    payload = {"lattice_spacing": lattice_spacing, "parameters": params, "rows": rows,
               "study_wall_time_s": wall, "solid_density": solid_density,
               "summary": table4_summary(rows)}
    if any(r["placement"] == "slow" for r in rows):
        payload["slow_schedule"] = _slow_schedule()
    payload["stored_as"] = str(store_result(name, payload, results_dir))
    return payload
