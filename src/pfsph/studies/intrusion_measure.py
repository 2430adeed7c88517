"""The measures of the capillary-intrusion study (:mod:`pfsph.studies.intrusion`): the
state of a layer's liquid in the pits (wet fraction, depth in lattice layers, Delta P on
the mouth plane, the meniscus pressure), a run's history, the pressures that pushed the
liquid on, a run's outcome and a study's thresholds."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

#: solid under the pits' floors (lattice spacings); > h / dx
SOLID_THICKNESS = 4


def mouth_plane(lattice_spacing) -> float:
    """y of the plane Delta P acts on: the nominal surface, dx/2 above the tops at 0."""
    return 0.5 * lattice_spacing


def pit_area_fraction(surface) -> float:
    """The pits' share of the patch's area: 1 - (l / (l + d))^2 between square blocks,
    d / (l + d) between bars."""
    share = surface.width / (surface.width + surface.gap)
    return 1.0 - share ** 2 if surface.pattern == "dual_rectangular" else 1.0 - share


def measure_state(fluid, solid, case) -> dict:
    """phi, reach, floor fraction, depth in layers, Delta P (Pa) on the mouth plane and
    the *meniscus pressure* (Pa) of one state.

    The body force acts on the liquid in the pits too (unless ``[gravity] above`` keeps
    it off), so under the mouth plane the pressure goes on rising: the meniscus
    pressure is Delta P plus the weight of the pressed liquid below the mouth plane over
    the pits' area (``pit_area_fraction``), the pressure under the pits' liquid were it
    a column of even depth.  With g set by
    Delta P = M g / A it adds about 10 % of Delta P for a meniscus 2 layers down in the
    1 mm layer."""
    from ..measure.wetting import classify_wetting
    dx = case.resolution.lattice_spacing
    w = classify_wetting(fluid, solid, dx, rings=0)
    area = (case.domain.upper[0] - case.domain.lower[0]) * (case.domain.upper[2] - case.domain.lower[2])
    plane = w.roughness_top + mouth_plane(dx)
    layers = round((w.roughness_top - solid[:, 1].min()) / dx) - SOLID_THICKNESS
    weight = case.resolution.particle_mass * abs(case.gravity[1])
    body = next(b for b in case.bodies if b.kind == "rough_surface")
    pits = area * pit_area_fraction(body)
    pressed = (fluid[:, 1] > case.gravity_above if case.gravity_above is not None
               else np.ones(len(fluid), bool))
    high = fluid[:, 1] > plane
    pressure = np.count_nonzero(pressed & high) * weight / area
    return {"wet_fraction": w.wet_fraction, "reach": w.reach, "floor_fraction": w.floor_fraction,
            "depth_layers": w.reach * layers, "pit_layers": layers, "pressure": pressure,
            "meniscus_pressure": pressure + np.count_nonzero(pressed & ~high) * weight / pits}


def measure_run(run_dir) -> dict:
    """The history of a run (every snapshot) and its states at the last snapshot of the
    damping and at the end (picklable: the sweep's ``measure``)."""
    from ..case_file import load_case
    from ..io.vtk import read_snapshot
    from ..run import list_snapshots
    run_dir = Path(run_dir)
    case = load_case(run_dir / "case.toml")
    history = []
    for f in list_snapshots(run_dir):
        snap = read_snapshot(f)
        fluid = np.asarray(snap.fields["kind"]) == 0
        history.append({"time": snap.time, **measure_state(snap.positions[fluid],
                                                          snap.positions[~fluid], case)})
    if not history:
        raise RuntimeError(f"{run_dir}: no snapshot")
    damped = case.relaxation.duration * (1 + 1e-9)
    at_damped = [h for h in history if h["time"] <= damped][-1]       # the last damped one
    return {"history": history, "start": history[0], "damped": at_damped, "end": history[-1]}


def passing_pressures(history, start_layers, pressure="pressure") -> dict:
    """Delta P (Pa; ``pressure="meniscus_pressure"``: the meniscus pressure, keys
    ``*_meniscus_pressure``) at the snapshot before the liquid first went past the
    mouth layer (or, from a start deeper than that, a layer deeper than the start) and
    before a pit floor first got wet under most of the patch: the pressure that pushed
    it on (None: it never did).  Delta P falls as liquid enters, so the end's is lower."""
    names = {"past_mouth": f"past_mouth_{pressure}", "floor": f"floor_{pressure}"}
    out = dict.fromkeys(names.values())
    for before, h in zip(history, history[1:]):
        if out[names["past_mouth"]] is None and _deeper(h, start_layers):
            out[names["past_mouth"]] = before[pressure]
        if out[names["floor"]] is None and _on_floor(h, start_layers):
            out[names["floor"]] = before[pressure]
    return out


def _deeper(state, start_layers) -> bool:
    """At least a layer deeper than the start; the mouth layer counts as the start of
    empty pits (see :func:`outcome`)."""
    return state["depth_layers"] >= max(start_layers, 1) + 1 - 1e-9


def _on_floor(state, start_layers) -> bool:
    """A pit floor wet under most of the patch, from a start that did not have it."""
    return state["floor_fraction"] >= 0.5 and start_layers < state["pit_layers"]


def outcome(start_layers, end) -> str:
    """'fills' (a pit floor wet under most of the patch), 'enters' (at least a layer
    deeper than at the start, the mouth layer, level with the tops, counted as the
    start of empty pits: a Cassie meniscus sags into it, see
    :mod:`pfsph.measure.wetting`), 'rises' (at least a layer higher), 'holds'."""
    if _on_floor(end, start_layers):
        return "fills"
    if _deeper(end, start_layers):
        return "enters"
    return "rises" if end["depth_layers"] <= start_layers - 1 + 1e-9 else "holds"


def start_label(r) -> str:
    """A row's start: 'empty' pits, or 'from R1' for a run lowered from the run at R1."""
    return "empty" if r["from_ratio"] is None else f"from {r['from_ratio']:g}"


def thresholds(result, pressure="pressure") -> dict:
    """Per (pattern, grade, start), in units of p_c, of ``pressure`` (Delta P on the
    mouth plane, or ``"meniscus_pressure"``): for going past the mouth layer and for
    wetting the floor, the largest at the end of a run that did not
    (``*_stays_up_to``) and the smallest that pushed one on (``*_from``,
    :func:`passing_pressures`); of a lowered start, the largest at the start of a run
    whose liquid rose (``out_up_to``), the smallest at the end of one whose liquid
    held below the mouth layer (``held_down_to``; runs that started with every pit full
    are left out: no air can reach them in an endless layer) and the smallest at the
    start of one whose liquid went deeper (``deeper_from``)."""
    out = {}
    for r in result["rows"]:
        if r["status"] != "finished" or f"past_mouth_{pressure}" not in r:
            continue
        o = out.setdefault((r["pattern"], r["grade"], start_label(r)), {})
        p_c = r["critical_pressure"]
        end = r["end"][pressure] / p_c
        if r["from_ratio"] is not None:
            if r.get("outcome") == "rises":
                o["out_up_to"] = max(r["start"][pressure] / p_c, o.get("out_up_to", -1.0))
            elif (r.get("outcome") == "holds"
                  and 2 - 1e-9 <= r["start"]["depth_layers"] < r["pit_layers"] - 1e-9):
                o["held_down_to"] = min(end, o.get("held_down_to", math.inf))
            elif r.get("outcome") in ("enters", "fills"):
                o["deeper_from"] = min(r["start"][pressure] / p_c, o.get("deeper_from", math.inf))
            continue
        for what in ("past_mouth", "floor"):
            passed = r[f"{what}_{pressure}"]
            if passed is None:
                o[f"{what}_stays_up_to"] = max(end, o.get(f"{what}_stays_up_to") or -1.0)
            else:
                o[f"{what}_from"] = min(passed / p_c, o.get(f"{what}_from") or math.inf)
    return out
