"""Contact-angle hysteresis of the model on the smooth plate (not a study of the paper).

The paper reports one static angle theta_0 per s_sf (Table I) and takes pinning on the
smooth lattice plate to be negligible because the angles in x and z differ by less
than 1 deg (epsilon_0).  epsilon_0 does not measure hysteresis: a droplet can be
static at a range of angles, between the receding and the advancing angle, and the
one it ends at depends on how it got there.  Whether liquid that has been pushed into
a pit comes back out below p_c turns on that range (Eq. 30 with the wall's receding
angle in place of theta_0).

Protocol, for two strengths s_low < s_high (default: the calibrated hydrophobic and
hydrophilic s_sf of the rough-surface studies):

1. *Trunks*: the Table I droplet (:func:`pfsph.studies.table1.sessile_case`, R0 =
   0.8 mm released 2 dx above the plate) at s_low and at s_high, each run until static
   (the equilibrium rule) or 40 ms.  The droplet comes to its angle from 180 deg, by
   spreading (with the small overshoot and recoil of the impact).
2. *Switches* (:func:`pfsph.branch.branch_run` with ``solid_fluid_strength``): from
   the s_high trunk's latest checkpoint (the trunks write one with every snapshot, so
   it is at most 0.5 ms before their end) with s_sf set to s_low (the spread droplet now
   too flat: it *recedes*), and from the s_low trunk's with s_sf set to s_high (the
   droplet now too round: it *advances*), each run until static again or
   ``switch_duration`` after the switch.

The angles (:func:`pfsph.studies.table1.measure_sessile_run`: the mean over the last
millisecond) then bound the hysteresis at each strength from below: at s_low the
receding droplet stops at theta_recede, which is at most the receding angle, while the
trunk is static at its theta; at s_high likewise with the advancing droplet.  Each
width is |theta(trunk) - theta(switched)|, a lower bound of theta_a - theta_r there.

``holding_ratio`` = cos(theta_recede) / cos(theta_trunk at s_low) (both above 90 deg):
by Eq. 30 with the receding angle in place of theta_0, liquid that has entered pits
whose walls have s_low stays there for Delta P above this fraction of p_c, if the
walls pin as the plate does.  An estimate, not a measurement on the pits.
"""
from __future__ import annotations

import json
import math
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from .common import new_figure, save_figure, store_result

#: simulated time after the switch at most (s); the equilibrium rule stops earlier
SWITCH_DURATION = 0.05
#: the trunks' and switched runs' labels
PATHS = {"recede": "the s_high trunk switched to s_low", "advance": "the s_low trunk switched to s_high"}


def _finished(run_dir: Path, trunk: Path, strength: float) -> bool:
    """A switched run already done from this trunk with this strength (rerun-safe)."""
    meta_path = run_dir / "meta.json"
    if not meta_path.exists():
        return False
    meta = json.loads(meta_path.read_text())
    done = meta.get("branched_from") or {}
    return (meta.get("status") == "finished" and done.get("run") == str(trunk.resolve())
            and done.get("solid_fluid_strength") == strength)


def run_study(out_dir, *, params=None, strengths=None, switch_duration=SWITCH_DURATION,
              gap_spacings=2, progress=True, results_dir=None, name="hysteresis",
              **case_options) -> dict:
    """The trunks and the two switches of the module doc; stores ``results/<name>.json``.
    ``strengths`` = (s_low, s_high) in N; ``case_options`` go to ``sessile_case``
    (e.g. ``radius``, ``lattice_spacing``, ``end_time``, ``min_time`` for small tests)."""
    from ..branch import branch_run
    from ..run import resume_run
    from ..sweep import run_sweep, sweep_from_cases
    from .table1 import measure_sessile_run, sessile_case
    if strengths is None:
        if params is None:
            from .rough import calibrated_parameters
            params = calibrated_parameters(results_dir)
        strengths = (params["hydrophobic"]["solid_fluid_strength"],
                     params["hydrophilic"]["solid_fluid_strength"])
    low, high = (float(s) for s in strengths)
    if not (math.isfinite(low) and math.isfinite(high) and 0 <= low < high):
        raise ValueError(f"strengths = ({low:g}, {high:g}) N: need 0 <= s_low < s_high")
    if not switch_duration > 0:
        raise ValueError(f"switch_duration = {switch_duration:g} s: must be > 0")
    if params is not None:
        case_options.setdefault("fluid_fluid_strength", params["fluid_fluid_strength"])
        case_options.setdefault("lattice_spacing", params["lattice_spacing"])
        if params.get("solid_density", "summation") != "summation":
            case_options.setdefault("solid_density", params["solid_density"])
    out = Path(out_dir)
    t0 = time.perf_counter()
    labels = {low: f"ssf{low:g}", high: f"ssf{high:g}"}
    cases = {}
    for s in (low, high):
        case = sessile_case(s, gap_spacings, **case_options)
        # a checkpoint at every snapshot: the switch is made at most one snapshot
        # interval (0.5 ms) before the trunk's end, in the state its angle is from
        cases[labels[s]] = replace(case, output=replace(case.output,
                                                        checkpoint_every=case.output.snapshot_every))
    trunks = run_sweep(sweep_from_cases(f"{name}_trunks", cases), out / "trunks",
                       progress=progress, measure=measure_sessile_run)
    for key, r in trunks.items():
        if r["status"] != "finished":
            raise RuntimeError(f"trunk {key} did not finish: {r.get('message')}")
    switched = {}
    for path, trunk_s, new_s in (("recede", high, low), ("advance", low, high)):
        trunk = out / "trunks" / "runs" / labels[trunk_s]
        run = out / "switched" / path
        if not _finished(run, trunk, new_s):
            from ..run import latest_checkpoint
            with np.load(latest_checkpoint(trunk)) as c:
                t_switch = float(c["time"])
            branch_run(trunk, run, solid_fluid_strength=new_s, overwrite=True,
                       end_time=t_switch + switch_duration)
            resume_run(run, progress=progress)
        meta = json.loads((run / "meta.json").read_text())
        switched[path] = {"measure": measure_sessile_run(run), "status": meta["status"],
                          "switch_time": meta["branched_from"]["time"],
                          "wall_time": meta.get("wall_time_s")}
    rows = []
    for s, path, approach in ((low, "recede", "receding"), (high, "advance", "advancing")):
        t = trunks[labels[s]]
        sw = switched[path]
        th_trunk, th_switch = t["measure"]["theta"], sw["measure"]["theta"]
        rows.append({"solid_fluid_strength": s, "theta_trunk": th_trunk,
                     "trunk_static": t["measure"]["equilibrium_reached"],
                     "trunk_time": t["measure"]["time"], "trunk_wall_time": t["wall_time"],
                     "switched_from": high if s == low else low, "approach": approach,
                     "theta_switched": th_switch,
                     "switched_static": sw["measure"]["equilibrium_reached"],
                     "switch_time": sw["switch_time"], "switched_end_time": sw["measure"]["time"],
                     "switched_wall_time": sw["wall_time"],
                     "epsilon_trunk": t["measure"]["epsilon"],
                     "epsilon_switched": sw["measure"]["epsilon"],
                     "width": abs(th_trunk - th_switch)})
    phobic = rows[0]
    ratio = None
    if phobic["theta_trunk"] > 90 and phobic["theta_switched"] > 90:
        ratio = (math.cos(math.radians(phobic["theta_switched"]))
                 / math.cos(math.radians(phobic["theta_trunk"])))
    case = cases[labels[low]]
    payload = {"lattice_spacing": case.resolution.lattice_spacing,
               "fluid_fluid_strength": case.forces.fluid_fluid_strength,
               "solid_density": case.model.solid_density, "radius": case.bodies[0].radius,
               "gap_spacings": gap_spacings, "switch_duration": switch_duration,
               "parameters": params, "rows": rows, "holding_ratio": ratio,
               "study_wall_time_s": time.perf_counter() - t0}
    payload["stored_as"] = str(store_result(name, payload, results_dir))
    return payload


def format_study(result) -> str:
    lines = [f"Contact-angle hysteresis on the smooth plate (not in the paper): dx = "
             f"{result['lattice_spacing']:g} m, s_ff = {result['fluid_fluid_strength']:.4g} N, "
             f"R0 = {result['radius'] * 1e3:g} mm, solid density {result['solid_density']}",
             "  s_sf [N]    released as a sphere   switched from s_sf      path        "
             "theta after   width >="]
    for r in result["rows"]:
        flag = lambda ok: "" if ok else " (not static)"
        lines.append(f"  {r['solid_fluid_strength']:<10.4g}  {r['theta_trunk']:7.2f}{flag(r['trunk_static']):13s}"
                     f"  {r['switched_from']:<10.4g}            {r['approach']:10s}  "
                     f"{r['theta_switched']:7.2f}{flag(r['switched_static'])}   {r['width']:5.1f} deg")
    if result.get("holding_ratio") is not None:
        lines.append(f"  Eq. 30 with the receding angle: liquid in pits with these walls stays in "
                     f"for Delta P > {result['holding_ratio']:.2f} p_c (estimate)")
    total = sum((r["trunk_wall_time"] or 0) + (r["switched_wall_time"] or 0) for r in result["rows"])
    lines.append(f"  wall time of the runs {total:.0f} s (this call: {result['study_wall_time_s']:.0f} s)")
    return "\n".join(lines)


def plot_study(result, png) -> Path:
    """The static angle at each s_sf by the path that led to it: the hysteresis range."""
    fig = new_figure(5.0, 3.6)
    ax = fig.add_subplot()
    for i, r in enumerate(result["rows"]):
        lo, hi = sorted((r["theta_trunk"], r["theta_switched"]))
        ax.plot([i, i], [lo, hi], "-", color="0.7", lw=8, solid_capstyle="butt")
        ax.plot(i, r["theta_trunk"], "o", color="C0", label="released as a sphere" if i == 0 else None)
        ax.plot(i, r["theta_switched"], "s", color="C3" if r["approach"] == "receding" else "C2",
                label=f"after the switch ({r['approach']})")
    ax.set_xticks(range(len(result["rows"])),
                  [f"s_sf = {r['solid_fluid_strength']:.3g} N" for r in result["rows"]])
    ax.set_xlim(-0.6, len(result["rows"]) - 0.4)
    ax.set_ylabel("static contact angle [deg]")
    ax.legend(fontsize=8)
    return save_figure(fig, png)


def add_parser(ssub) -> None:
    h = ssub.add_parser("hysteresis", help="contact-angle hysteresis on the smooth plate: "
                        "the static angle approached by receding and by advancing (s_sf "
                        "switched at a checkpoint; not a study of the paper)")
    h.add_argument("-o", "--out", default="studies/hysteresis")
    h.add_argument("--name", default="hysteresis")
    h.add_argument("--calibration", default="table1_calibrated_sff",
                   help="stored Table I study whose hydrophobic / hydrophilic s_sf and s_ff "
                        "are used")
    h.add_argument("--strengths", type=float, nargs=2, default=None, metavar=("S_LOW", "S_HIGH"),
                   help="the two s_sf in N (default: the calibration's)")
    h.add_argument("--switch-duration", type=float, default=SWITCH_DURATION,
                   help=f"simulated time after the switch at most, s (default {SWITCH_DURATION:g})")
    h.add_argument("--results", default=None, help="results directory (default: results/)")
    h.add_argument("--quiet", action="store_true")


def command(args) -> int:
    import sys
    from .cli import _calibrated
    from .common import DEFAULT_RESULTS_DIR
    params = _calibrated(args)
    if params is None:
        return 2
    try:
        result = run_study(args.out, params=params, strengths=args.strengths,
                           switch_duration=args.switch_duration, progress=not args.quiet,
                           results_dir=args.results, name=args.name)
    except ValueError as exc:
        print(f"pfsph: error: {exc}", file=sys.stderr)
        return 2
    print(format_study(result))
    png = plot_study(result, Path(args.results or DEFAULT_RESULTS_DIR) / "figures" / f"{args.name}.png")
    print(f"figure: {png}")
    return 0
