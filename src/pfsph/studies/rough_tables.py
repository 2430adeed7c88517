"""The printed Tables II, III and IV of the rough-surface studies
(:mod:`pfsph.studies.rough`): our angles and states beside the paper's, the wet
fraction phi and floor fraction of each droplet (:mod:`pfsph.measure.wetting`), the
hemiwicking angle theta_c of each Table II surface (:func:`pfsph.rough.hemiwicking_angle`)
and the notes on droplets whose liquid reached the end of the solid."""
from __future__ import annotations

import functools
import math

from ..rough import PAPER_SURFACES, RoughSurface, hemiwicking_angle
from .common import solid_density_label, solid_density_of
from .rough import _slow_schedule, paper_table3_index
from .rough_paper import PAPER_PIT_DEPTH, PAPER_TABLE3
from .rough_store import stored_pit_depth


def _placement_label(result) -> str:
    """How the study's droplets were brought into contact (Tables II-IV)."""
    sched = result.get("slow_schedule")
    if result.get("placement", "contact") == "slow" or sched:
        sched = sched or _slow_schedule()
        return (f"slow contact: damped for {sched['damped_for'] * 1e3:g} ms, tau "
                f"{sched['initial_damping_time']:g} -> {sched['final_damping_time']:g} s over "
                f"{sched['ramp_time'] * 1e3:g} ms")
    return "undamped contact"


def wet_text(row) -> str:
    """'(phi, floor f)': the wet fraction of the depression sites and the fraction of
    the depression columns wet on their floor (rows stored before the floor fraction
    was measured give phi alone)."""
    phi = row.get("wet_fraction") or 0.0
    if row.get("floor_fraction") is None:
        return f"({phi:.2f})"
    return f"({phi:.2f}, floor {row['floor_fraction']:.2f})"


EDGE_NOTE = ("  * the liquid reached the end of the solid (within one support radius): the "
             "angles are set by the plate's size")


def _edge(row) -> str:
    """' *' for a droplet whose liquid reached the end of the solid (see EDGE_NOTE;
    rows stored before this was measured give '')."""
    return " *" if row.get("reaches_solid_edge") else ""


def _edge_note(rows) -> list:
    return [EDGE_NOTE] if any(r.get("reaches_solid_edge") for r in rows) else []


WICK_NOTE = ("  theta_c: hemiwicking angle (Bico, Tordeux & Quere 2001); liquid that reached "
             "the end (*) with theta_0 > theta_c ran along grooves where a continuum liquid "
             "would not (with the summed solid density an artefact of roughness finer than "
             "the support radius: examples/groove_filament.toml)")


@functools.lru_cache(maxsize=None)
def _theta_c(surface_name) -> float:
    return hemiwicking_angle(RoughSurface(**PAPER_SURFACES[surface_name]))


def _wick_note(result) -> list:
    p = result["parameters"]
    odd = [r for r in result["rows"] if r.get("reaches_solid_edge")
           and p.get(r["wettability"], {}).get("theta", 0.0) > _theta_c(r["surface"])]
    return [WICK_NOTE] if odd else []


def _short(wettability: str) -> str:
    """'phobic' / 'philic' (their first six letters are the same)."""
    return f"{wettability.removeprefix('hydro'):6s}"


def _strengths_line(result) -> str:
    """Which s_sf the droplets used and where they come from; flags a calibration made
    in another solid-density mode than the study's (its theta_0 then does not hold)."""
    p = result["parameters"]
    ph, pl = p.get("hydrophobic", {}), p.get("hydrophilic", {})
    line = (f"  s_sf = {ph.get('solid_fluid_strength', float('nan')):.4g} N (hydrophobic), "
            f"{pl.get('solid_fluid_strength', float('nan')):.4g} N (hydrophilic), from "
            f"{p.get('source', 'given parameters')}: theta_0 = {ph.get('theta', float('nan')):.1f} / "
            f"{pl.get('theta', float('nan')):.1f} deg on the smooth plate"
            + (" brought in damped (slow)" if p.get("calibration_placement") == "slow" else ""))
    made_in = p.get("solid_density", "summation")
    if made_in != solid_density_of(result):
        line += (f" with solid density {made_in}; NOT calibrated for this study's "
                 f"{solid_density_of(result)} mode")
    return line


def _epsilon(row) -> float:
    """epsilon = |theta_x - theta_z| (Eq. 22, 29) of a row (stored with the row; rows
    stored without it get it from their angles)."""
    eps = row.get("epsilon")
    return abs(row["theta_x"] - row["theta_z"]) if eps is None else eps


def wall_time_line(result) -> str:
    """The summed wall time of the stored runs (a study run in parts adds its calls)
    and that of the last call."""
    runs = sum(r.get("wall_time") or 0 for r in result["rows"])
    line = f"  wall time of the stored runs {runs:.0f} s ({runs / 3600:.2f} h)"
    if result.get("study_wall_time_s") is not None:
        line += f"; last call {result['study_wall_time_s']:.0f} s"
    return line


def paper_table3_state(grade, equivalent_radius_mm):
    """The paper's state of a Table III droplet (SPEC.md S5: Wenzel for R_eq <= 0.64
    mm on all three grades, Cassie above it on the fine one and for R_eq >= 0.92 mm on
    all; None where the paper does not say: medium and coarse, 0.64 < R_eq < 0.92 mm).
    The paper's text is not quite consistent at 0.64 mm: it also says that fine droplets
    switch to Wenzel at R_eq < 0.62 mm and that the 0.64 mm one "can be in both Cassie
    and Wenzel states"; SPEC S5's Wenzel is kept."""
    if equivalent_radius_mm is None:
        return None
    if equivalent_radius_mm <= 0.64 + 1e-9:
        return "Wenzel"
    if grade == "fine" or equivalent_radius_mm >= 0.92 - 1e-9:
        return "Cassie"
    return None


def _solid_density_clause(result) -> str:
    """', solid density: LABEL' for a study not run with the summed solid density."""
    return ("" if solid_density_of(result) == "summation" else
            f", solid density: {solid_density_label(result)}")


def format_table2(result) -> str:
    p = result["parameters"]
    lines = [f"Table II: effective contact angles on rough surfaces, R0 = 0.8 mm, dx = "
             f"{result['lattice_spacing']:g} m, s_ff = {p['fluid_fluid_strength']:.4g} N"
             + _solid_density_clause(result)
             + f", {_placement_label(result)}"
             + (", centred over a pit / trough" if result.get("over", "block") == "pit" else ""),
             _strengths_line(result),
             "  surface                  lambda  theta_c  wett.    theta_x  paper  theta_z  paper   "
             "eps paper   state (wet, floor)         paper"]
    for r in result["rows"]:
        head = (f"  {r['surface']:24s} {r['roughness_ratio']:.4f}  {_theta_c(r['surface']):5.1f}   "
                f"{_short(r['wettability'])}  ")
        if r["theta_x"] is None:
            lines.append(head + f"run {r['status']}")
            continue
        lines.append(head +
                     f"{r['theta_x']:7.1f} {r['paper_theta_x']:6.1f}  {r['theta_z']:7.1f} "
                     f"{r['paper_theta_z']:6.1f}  {_epsilon(r):4.1f} "
                     f"{abs(r['paper_theta_x'] - r['paper_theta_z']):5.1f}   {r['state'] or '-':14s} {wet_text(r)}"
                     f"   {r['paper_state']}{_edge(r)}")
    lines += _edge_note(result["rows"]) + _wick_note(result)
    s = result["summary"]
    lines.append(f"  states matching the paper: {s['state_matches']} of {s['finished']}; angles within "
                 f"5 deg: {s['angles_within_5deg']} of {s['angles']} ({s['droplets_both_within_5deg']} "
                 f"droplet{'' if s['droplets_both_within_5deg'] == 1 else 's'} with both)")
    lines.append(wall_time_line(result))
    return "\n".join(lines)


def _pit_depth_clause(result) -> str:
    """', pits H = ... deep (not the paper's 0.2 mm)' for a study run with another
    block height (rough.run_table3's pit_depth); '' for the paper's."""
    depth = stored_pit_depth(result)
    if math.isclose(depth, PAPER_PIT_DEPTH, rel_tol=1e-9):
        return ""
    layers = depth / result["lattice_spacing"]
    return (f", pits H = {depth * 1e3:g} mm = {layers:.0f} dx deep (not the paper's "
            f"{PAPER_PIT_DEPTH * 1e3:g} mm; the wet fraction's mouth layer is 1/{layers:.0f})")


def format_table3(result) -> str:
    p = result["parameters"]
    lines = [f"Table III: hydrophobic dual-rectangular surfaces{_solid_density_clause(result)}, "
             f"{_placement_label(result)}, s_sf = "
             f"{p['hydrophobic']['solid_fluid_strength']:.4g} N (theta_0 = {p['hydrophobic']['theta']:.1f} deg), "
             f"sigma = {p['surface_tension'] * 1e3:.1f} mN/m{_pit_depth_clause(result)}",
             "  grade   R0[mm] R_eq[mm] (paper)  dP[Pa] (paper)  p_c[Pa] (paper)  theta_x paper  "
             "theta_z paper  state (wet, floor)          paper"]
    for r in result["rows"]:
        if r["theta_x"] is None:
            lines.append(f"  {r['grade']:7s} {r['radius'] * 1e3:5.2f}  run {r['status']}")
            continue
        pr = r["paper_equivalent_radius"]
        nan = float("nan")
        i = paper_table3_index(r["radius"] * 1e3)
        paper_dp = nan if i is None else PAPER_TABLE3["delta_p"][i]
        paper_state = paper_table3_state(r["grade"], pr * 1e3 if pr else None)
        lines.append(f"  {r['grade']:7s} {r['radius'] * 1e3:5.2f}  {r['equivalent_radius'] * 1e3:6.3f} "
                     f"({pr * 1e3 if pr else nan:4.2f})  {r['laplace_pressure']:6.1f} ({paper_dp:5.1f})  "
                     f"{r['critical_pressure']:6.1f} ({PAPER_TABLE3['p_c'].get(r['grade'], nan):5.1f})  "
                     f"{r['theta_x']:6.1f} {r['paper_theta_x'] or nan:6.1f}   {r['theta_z']:6.1f} "
                     f"{r['paper_theta_z'] or nan:6.1f}   {r['state'] or '-':13s} {wet_text(r):18s}  "
                     f"{paper_state or '-'}{_edge(r)}")
    lines += _edge_note(result["rows"])
    s = result["summary"]
    lines.append(f"  Delta P > p_c + 30 Pa: {s['above_band_wenzel']} of {s['above_band']} Wenzel; "
                 f"Delta P < p_c - 30 Pa: {s['below_band_cassie']} of {s['below_band']} Cassie"
                 + (f" ({s['below_band_mouth_only']} Cassie or wet in the pit mouths only)"
                    if "below_band_mouth_only" in s else ""))
    lines.append(wall_time_line(result))
    return "\n".join(lines)


def format_table4(result) -> str:
    lines = ["Table IV: fine dual-rectangular hydrophobic surface, placement and position"
             + _solid_density_clause(result)
             + (f" ({_placement_label(result)})" if "slow_schedule" in result else ""),
             "  R0[mm]  placement  over    theta_x paper  theta_z paper  state (wet, floor)            paper"]
    for r in result["rows"]:
        if r["theta_x"] is None:
            lines.append(f"  {r['radius'] * 1e3:5.2f}   {r['placement']:9s}  {r['over']:5s}  run {r['status']}")
            continue
        nan = float("nan")
        lines.append(f"  {r['radius'] * 1e3:5.2f}   {r['placement']:9s}  {r['over']:5s}  {r['theta_x']:6.1f} "
                     f"{r['paper_theta_x'] or nan:6.1f}   {r['theta_z']:6.1f} {r['paper_theta_z'] or nan:6.1f}   "
                     f"{r['state'] or '-':13s} {wet_text(r):18s}  {r['paper_state'] or '-'}{_edge(r)}")
    lines += _edge_note(result["rows"])
    s = result["summary"]
    compared = s.get("compared", s["runs"])
    lines.append(f"  states matching the paper: {s['state_matches']} of {compared}"
                 + (f" ({s['runs'] - compared} runs without a paper row)" if compared != s["runs"] else ""))
    lines.append(wall_time_line(result))
    return "\n".join(lines)
