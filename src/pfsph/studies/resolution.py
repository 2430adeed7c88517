"""Fig. 14: the fine dual-rectangular hydrophobic droplet of Table II at the paper's
lattice spacing and at half of it, with the strengths scaled with dx (paper §VI;
SPEC.md §4).  The droplet is set up as in :mod:`pfsph.studies.rough`."""
from __future__ import annotations

import math

from ..case import CaseError, Material
from ..info import cohesion_estimate
from .common import SOUND_SPEED_SCALINGS, load_result, solid_density_of, store_result
from .rough import _row, _run, calibrated_parameters, rough_case
from .rough_tables import wall_time_line, wet_text

#: Fig. 14: lattice spacing (m) -> (theta_x, theta_z) in degrees
PAPER_RESOLUTION = {5e-5: (151.52, 150.84), 2.5e-5: (149.36, 150.28)}


def sound_speeds(spacings, lattice_spacing, scaling="fixed", sound_speed=None) -> dict:
    """The sound speed (m/s) of each lattice spacing: ``sound_speed`` (default the
    paper's 4.5 m/s) at every dx (``"fixed"``), or ``sound_speed`` at
    ``lattice_spacing`` and c ~ dx^(-1/2) elsewhere (``"compression"``)."""
    if scaling not in SOUND_SPEED_SCALINGS:
        raise ValueError(f"sound_speed_scaling = {scaling!r}: 'fixed' or 'compression'")
    c0 = Material().sound_speed if sound_speed is None else float(sound_speed)
    if not c0 > 0:
        raise ValueError(f"sound_speed = {sound_speed!r}: must be a positive speed in m/s")
    if scaling == "fixed":
        return {dx: c0 for dx in spacings}
    return {dx: c0 * math.sqrt(lattice_spacing / dx) for dx in spacings}


def run_resolution(out_dir, *, spacings=(5e-5, 2.5e-5), params=None, workers=1, scheduler=None,
                   progress=True, results_dir=None, name="resolution", sound_speed_scaling="fixed",
                   sound_speed=None, solid_fluid_strengths=None, **case_options) -> dict:
    """Fig. 14: the fine dual-rectangular hydrophobic droplet at two resolutions.  The
    strengths scale with dx (sigma ~ s n^2 h^5 at fixed h/dx, SPEC.md §4; the paper's
    2.5e-5 m run used s_ff = 1.9e-6 N, i.e. 0.54 x 3.5e-6).

    ``sound_speed_scaling``: ``"fixed"`` keeps c = 4.5 m/s (the paper); then the
    cohesive pressure of the pair forces, ~ s n^2 h^4 ~ 1/dx at fixed sigma, compresses
    the liquid more on the finer lattice (bulk rho/rho0 - 1 = 0.26 at 5e-5 m, 0.63 at
    2.5e-5 m with s_ff = 5.338e-6 x dx / 5e-5; :func:`pfsph.info.cohesion_estimate`).
    ``"compression"`` scales c ~ (dx0/dx)^(1/2), which keeps P_F / (rho0 c^2) and hence
    the compression of the coarse run (the time step then shrinks as dx^1.5).
    ``sound_speed``: c at dx0 (default 4.5 m/s); e.g. the fine run's c at dx0 as a
    control that separates the effect of c from that of dx.
    ``solid_fluid_strengths``: {dx: s_sf in N} in place of the scaled s_sf at those
    spacings, e.g. a value that restores the dx0 flat-plate theta0 on the finer lattice
    (the strengths ~ dx keep sigma, not theta0; docs/validation.md, "Resolution").  Such a run is
    named with ``_ssf<value>`` and its row says ``solid_fluid_strength_given``."""
    bad = [dx for dx in spacings if not (dx > 0 and math.isfinite(dx))]
    if bad:
        raise CaseError(f"spacings: {bad[0]!r} is not a positive lattice spacing in m")
    params = params or calibrated_parameters(results_dir)
    _refuse_another_resolution_study(name, results_dir, params,
                                     case_options.get("solid_density", "summation"))
    dx0 = params["lattice_spacing"]
    c0 = Material().sound_speed
    speed = sound_speeds(spacings, dx0, sound_speed_scaling, sound_speed)
    given = _given_strengths(solid_fluid_strengths, spacings, params)
    strength = {dx: given.get(dx, scaled_solid_fluid_strength(params, dx)) for dx in spacings}

    def run_name(dx):        # the paper's c keeps the name (and the stored run) of old calls
        base = f"dx{dx:g}" if math.isclose(speed[dx], c0) else f"dx{dx:g}_c{speed[dx]:.4g}"
        return f"{base}_ssf{strength[dx]:.6g}" if dx in given else base

    cases = {run_name(dx): rough_case("dual_rectangular_fine", strength[dx], lattice_spacing=dx,
                                      fluid_fluid_strength=params["fluid_fluid_strength"] * dx / dx0,
                                      sound_speed=speed[dx], **case_options)
             for dx in spacings}
    results, wall = _run(name, cases, out_dir, workers, scheduler, progress)
    rows = [{"lattice_spacing": dx, "sound_speed": speed[dx], "sound_speed_scaling": sound_speed_scaling,
             "solid_fluid_strength": strength[dx], "solid_fluid_strength_given": dx in given,
             "paper": PAPER_RESOLUTION.get(dx),
             "bulk_compression_estimate": cohesion_estimate(cases[run_name(dx)])["bulk_compression"],
             **_row(results[run_name(dx)])}
            for dx in spacings]
    solid_density = case_options.get("solid_density", "summation")
    rows = _merge_stored_resolution(name, results_dir, rows, params, solid_density)
    payload = {"parameters": params, "rows": rows, "study_wall_time_s": wall,
               "sound_speed_scaling": scaling_summary(rows), "solid_density": solid_density}
    payload["stored_as"] = str(store_result(name, payload, results_dir))
    return payload


def scaled_solid_fluid_strength(params, lattice_spacing) -> float:
    """The calibration's hydrophobic s_sf (N) scaled with dx, as s_ff is (SPEC.md §4)."""
    return params["hydrophobic"]["solid_fluid_strength"] * lattice_spacing / params["lattice_spacing"]


def _given_strengths(solid_fluid_strengths, spacings, params) -> dict:
    """Check ``{dx: s_sf}``: every dx among ``spacings`` and given once, every s_sf finite
    and >= 0.  A value equal to the scaled one is dropped (the run is the scaled run)."""
    given = {}
    for dx, value in dict(solid_fluid_strengths or {}).items():
        match = [s for s in spacings if math.isclose(s, dx, rel_tol=1e-9)]
        if not match:
            raise CaseError(f"solid-fluid strength given at dx = {dx:g} m: that dx is not among "
                            f"the spacings {', '.join(f'{s:g}' for s in spacings)}")
        if not (math.isfinite(value) and value >= 0):
            raise CaseError(f"solid-fluid strength {value!r} at dx = {dx:g} m: must be a "
                            "finite strength >= 0 in N")
        if match[0] in given:
            raise CaseError(f"solid-fluid strength given twice at dx = {dx:g} m")
        given[match[0]] = float(value)
    return {dx: v for dx, v in given.items()
            if not math.isclose(v, scaled_solid_fluid_strength(params, dx), rel_tol=1e-9)}


def scaling_summary(rows) -> str:
    """The study's sound-speed scaling: that of every row, or ``"per row"``."""
    scalings = {r.get("sound_speed_scaling", "fixed") for r in rows}
    return scalings.pop() if len(scalings) == 1 else "per row"


def _refuse_another_resolution_study(name, results_dir, params, solid_density) -> dict | None:
    """The resolution study stored under ``name`` (None: none), refused (CaseError) if
    its rows are another experiment than this call's: another solid density mode, dx0,
    s_ff or hydrophobic s_sf at dx0 (storing this call would drop them)."""
    old = load_result(name, results_dir)
    if old is None:
        return None
    why = None
    if solid_density_of(old) != solid_density:
        why = f"were run with solid_density = {solid_density_of(old)}, this call's with {solid_density}"
    else:
        stored = old["parameters"]
        for what, then, now in (
                ("the calibration's dx", stored["lattice_spacing"], params["lattice_spacing"]),
                ("s_ff", stored["fluid_fluid_strength"], params["fluid_fluid_strength"]),
                ("the hydrophobic s_sf", stored["hydrophobic"]["solid_fluid_strength"],
                 params["hydrophobic"]["solid_fluid_strength"])):
            if not math.isclose(then, now, rel_tol=1e-9):
                why = f"were scaled from {what} = {then:.4g}, this call's from {now:.4g}"
                break
    if why:
        raise CaseError(f"{name}: the stored resolution rows {why}: store it under another "
                        "name (--name)")
    return old


def _merge_stored_resolution(name, results_dir, rows, params, solid_density):
    """This call's rows plus those of an earlier call under the same name whose
    (dx, c, s_sf) this call did not redo: the study run in parts (e.g. ``--spacings
    2.5e-5`` alone); one with other strengths at dx0 or another solid density is
    refused (:func:`_refuse_another_resolution_study`).
    A kept row without its own ``sound_speed_scaling`` (stored before rows carried
    one) takes the stored file's, i.e. that of the call that stored it last, or
    ``"unknown"`` where that file's rows were of several."""
    old = _refuse_another_resolution_study(name, results_dir, params, solid_density)
    if old is None:
        return rows
    c0 = Material().sound_speed

    def key(r):              # rows stored before they carried s_sf used the scaled one
        s_sf = r.get("solid_fluid_strength", scaled_solid_fluid_strength(params, r["lattice_spacing"]))
        return (round(r["lattice_spacing"] * 1e9), round(r.get("sound_speed", c0) * 1e6),
                round(s_sf * 1e13))

    done = {key(r) for r in rows}
    old_scaling = old.get("sound_speed_scaling", "fixed")
    if old_scaling == "per row":
        old_scaling = "unknown"
    kept = [{"sound_speed_scaling": old_scaling, **r} for r in old["rows"] if key(r) not in done]
    return sorted(kept + rows, key=lambda r: (-r["lattice_spacing"], key(r)[1:]))


def format_resolution(result) -> str:
    lines = ["Fig. 14: fine dual-rectangular hydrophobic droplet by lattice spacing "
             f"(sound speed {result.get('sound_speed_scaling', 'fixed')})",
             "  dx [m]    c [m/s]  c scaling    s_sf [N]     bulk comp.  theta_x  theta_z  "
             "state (wet fraction)              paper theta_x / theta_z"]
    params = result.get("parameters")
    for r in result["rows"]:
        paper = r["paper"] or (float("nan"), float("nan"))
        scaling = r.get("sound_speed_scaling", result.get("sound_speed_scaling", "fixed"))
        s_sf = r.get("solid_fluid_strength")
        if s_sf is None and params is not None:
            s_sf = scaled_solid_fluid_strength(params, r["lattice_spacing"])
        s_sf_text = "?" if s_sf is None else f"{s_sf:.4g}" + ("*" if r.get("solid_fluid_strength_given") else "")
        head = (f"  {r['lattice_spacing']:<8.3g}  {r.get('sound_speed', 4.5):<7.3g}  "
                f"{scaling:<11s}  {s_sf_text:<11s}  "
                f"{r.get('bulk_compression_estimate', float('nan')):<10.3g}")
        if r["theta_x"] is None:
            lines.append(f"{head}  run {r['status']}")
            continue
        lines.append(f"{head}  {r['theta_x']:7.2f}  {r['theta_z']:7.2f}  "
                     f"{r['state'] + ' ' + wet_text(r):32s} {paper[0]:.2f} / {paper[1]:.2f}")
    if any(r.get("solid_fluid_strength_given") for r in result["rows"]):
        lines.append("  * s_sf given (--solid-fluid-strength), not the calibration's scaled with dx")
    lines.append(wall_time_line(result))
    return "\n".join(lines)
