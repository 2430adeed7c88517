"""The stored rows of the rough-surface studies (:mod:`pfsph.studies.rough`): a study
run in parts merges its rows with those stored under its name, and a call that would
be another experiment than the stored one is refused, with the difference named, before
anything runs (storing it would drop the stored rows)."""
from __future__ import annotations

import math

from ..case import CaseError
from .common import load_result, solid_density_of
from .rough_paper import PAPER_PIT_DEPTH


def stored_pit_depth(result) -> float:
    """The pit depth of a stored Table III study (rows stored before the option have the
    paper's)."""
    return result.get("pit_depth", PAPER_PIT_DEPTH)


def stored_difference(old, *, lattice_spacing, solid_density, params, slow_schedule, keys=(),
                      placement=None, over=None, pit_depth=None) -> str | None:
    """What makes the study stored as ``old`` another experiment than this call's, as
    the end of a sentence "the stored rows ..." (None: the same one, whose rows this
    call may keep): rows of another table (without this table's row ``keys``), the
    position over a block or a pit (Table II), the pits' depth (Table III), the
    placement (Tables II-III; stored without one: "contact"), the lattice spacing, the
    solid density mode, s_ff and the s_sf of the wettabilities its rows used, sigma
    and theta_0 where its rows carry p_c and Delta P (Tables III-IV), and the damping
    schedule of its slow rows (this version's: ``slow_schedule``)."""
    rows = old.get("rows", [])
    missing = [k for k in keys if any(k not in r for r in rows)]
    if missing:
        return f"are not rows of this table (they have no {missing[0]!r})"
    if over is not None and old.get("over", "block") != over:
        return f"are centred over a {old.get('over', 'block')}, this call's over a {over}"
    if pit_depth is not None and not math.isclose(stored_pit_depth(old), pit_depth, rel_tol=1e-9):
        return (f"have pits {stored_pit_depth(old) * 1e3:g} mm deep, this call's are "
                f"{pit_depth * 1e3:g} mm")
    if placement is not None and old.get("placement", "contact") != placement:
        return f"were placed {old.get('placement', 'contact')!r}, this call's {placement!r}"
    dx = old.get("lattice_spacing")
    if dx is None or not math.isclose(dx, lattice_spacing, rel_tol=1e-9):
        return f"were run at dx = {dx:g} m, this call's at {lattice_spacing:g} m" if dx else (
            "do not record their lattice spacing")
    if solid_density_of(old) != solid_density:
        return (f"were run with solid_density = {solid_density_of(old)}, this call's "
                f"with {solid_density}")
    stored = old.get("parameters", {})
    used = sorted({r.get("wettability", "hydrophobic") for r in rows})   # Tables III-IV: hydrophobic
    checks = [("s_ff", stored, params, "fluid_fluid_strength", 1.0, "N")]
    checks += [(f"the {w} s_sf", stored.get(w, {}), params.get(w, {}), "solid_fluid_strength", 1.0, "N")
               for w in used if w in stored]
    if any("critical_pressure" in r or "laplace_pressure" in r for r in rows):
        checks += [("sigma", stored, params, "surface_tension", 1e3, "mN/m"),
                   ("the hydrophobic theta_0", stored.get("hydrophobic", {}),
                    params.get("hydrophobic", {}), "theta", 1.0, "deg")]
    for what, then_of, now_of, key, scale, unit in checks:
        if key not in then_of:            # not recorded (a study stored before it was)
            continue
        then, now = then_of[key], now_of.get(key)
        if then is None and now is None:
            continue
        if (then is None or now is None
                or not math.isclose(then, now, rel_tol=1e-9, abs_tol=1e-15)):
            text = [("not set" if v is None else f"{v * scale:.4g} {unit}") for v in (then, now)]
            return f"were run with {what} = {text[0]}, this call's with {text[1]}"
    has_slow = old.get("placement") == "slow" or any(r.get("placement") == "slow" for r in rows)
    schedule = old.get("slow_schedule")
    if has_slow and schedule is not None and schedule != slow_schedule:
        return (f"were damped on another slow schedule ({schedule}), this version's is "
                f"{slow_schedule}")
    return None


def refuse_another_study(name, results_dir, label, **this_call) -> dict | None:
    """Refuse, before anything runs, a call whose rows could not be stored beside the
    ones stored under ``name`` (:func:`stored_difference`): storing it would drop
    them.  Returns the stored study (None: none)."""
    old = load_result(name, results_dir)
    if old is not None:
        why = stored_difference(old, **this_call)
        if why:
            raise CaseError(f"{name}: the stored {label} rows {why}: store it under another "
                            f"name (--name)")
    return old


def merge_stored(name, results_dir, rows, label, **this_call):
    """Rows of this call plus the rows of an earlier call stored under the same name
    that this call did not redo (the same ``keys``): a study run in parts.  A stored
    study that is another experiment (:func:`stored_difference` of ``this_call``) is
    refused, not dropped; the run functions refuse it before they run
    (:func:`refuse_another_study`), this repeats the check in case the file changed
    meanwhile."""
    old = refuse_another_study(name, results_dir, label, **this_call)
    if old is None:
        return rows
    keys = this_call["keys"]
    done = {tuple(r[k] for k in keys) for r in rows}
    return [r for r in old["rows"] if tuple(r[k] for k in keys) not in done] + rows


#: what an imported run's case may differ in from the study's: its name (the sweep's
#: run naming) and the speed guard (a run that finishes under both limits is the
#: same run)
IMPORT_IGNORED = (("case", "name"), ("guard", "max_speed"))


#: what a Table II row takes from a run's measure (pfsph.studies.rough._row)
IMPORT_MEASURED = ("theta_x", "theta_z", "epsilon", "wetting_state", "height", "time",
                   "equilibrium_reached", "n_stray")


def _comparable(case_dict) -> dict:
    d = {k: (dict(v) if isinstance(v, dict) else v) for k, v in case_dict.items()}
    for section, key in IMPORT_IGNORED:
        if isinstance(d.get(section), dict):
            d[section].pop(key, None)
    return d


def _same(a, b, rel=1e-12) -> bool:
    if isinstance(a, dict) and isinstance(b, dict):
        return a.keys() == b.keys() and all(_same(a[k], b[k], rel) for k in a)
    if isinstance(a, (list, tuple)) and isinstance(b, (list, tuple)):
        return len(a) == len(b) and all(_same(x, y, rel) for x, y in zip(a, b))
    if isinstance(a, bool) or isinstance(b, bool) or not (
            isinstance(a, (int, float)) and isinstance(b, (int, float))):
        return a == b
    return math.isclose(a, b, rel_tol=rel, abs_tol=0.0)


def match_imported(imported, cases) -> dict:
    """The stored run results ``imported`` (the results/NAME.json of a sweep run with
    the rough studies' measure, ``pfsph.studies.table1:measure_sessile_run``) that are
    runs of this call's ``cases`` ({key: Case}), as {key: result}: a run matches a case
    when its stored, fully resolved case is the study's case but for
    :data:`IMPORT_IGNORED`.  A run that matches none, did not finish, or has no
    measured angles is refused with its name, before anything runs."""
    import json
    wanted = {key: _comparable(json.loads(json.dumps(c.to_dict(), default=float)))
              for key, c in cases.items()}
    out = {}
    for result in imported:
        label = result.get("name", "?")
        if result.get("status") != "finished":
            raise CaseError(f"imported run {label!r}: status {result.get('status')!r}, not finished")
        m = result.get("measure") or {}
        lacking = [k for k in IMPORT_MEASURED if k not in m]
        if lacking:
            raise CaseError(f"imported run {label!r}: no measured {', '.join(lacking)} (run its "
                            "sweep with --measure pfsph.studies.table1:measure_sessile_run)")
        stored = result.get("case")
        hits = [key for key, want in wanted.items()
                if isinstance(stored, dict) and _same(_comparable(stored), want)]
        if not hits:
            raise CaseError(f"imported run {label!r}: its case is none of this call's droplets "
                            "(another surface, strength, placement or droplet)")
        if hits[0] in out:
            raise CaseError(f"imported runs {out[hits[0]].get('name')!r} and {label!r} are the "
                            f"same droplet ({hits[0]})")
        out[hits[0]] = result
    return out
