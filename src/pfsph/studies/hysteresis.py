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
   spreading (with a small overshoot and recoil after the impact).
2. *Switches* (:func:`pfsph.branch.branch_run` with ``solid_fluid_strength``): from
   the s_high trunk's latest checkpoint (the trunks write one with every snapshot, so
   it is at most 0.5 ms before their end; the equilibrium rule starts afresh there) with s_sf set to s_low (the spread droplet now
   too flat: it *recedes*), and from the s_low trunk's with s_sf set to s_high (the
   droplet now too round: it *advances*), each run until static again or
   ``switch_duration`` after the switch.

The angles (:func:`pfsph.studies.table1.measure_sessile_run`: the mean over the last
millisecond) then bound the hysteresis at each strength from below: any two static
angles at one s_sf lie within [theta_r, theta_a], so each width |theta(trunk) -
theta(switched)| is a lower bound of theta_a - theta_r there.  A receding contact line
moves while theta < theta_r and stops once theta >= theta_r, so theta_recede >= theta_r
(an advancing one: theta_advance <= theta_a).  The released sphere is not the
advancing end: its impact can spread it past where a slow advance stops.

``holding_ratio`` = cos(theta_recede) / cos(theta_0) at s_low (both above 90 deg;
theta_0 the calibration's, which the rough studies' p_c uses, else the trunk's): by
Eq. 30 with the receding angle in place of theta_0, liquid that has entered pits whose
walls have s_low stays there for Delta P above (cos theta_r / cos theta_0) p_c, which
is at most ``holding_ratio`` p_c since theta_recede >= theta_r; so an upper bound, and
only if the walls pin as the plate does.  An estimate, not a measurement on the pits.
"""
from __future__ import annotations

import math
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from .common import ensure_branch, new_figure, run_meta, run_or_resume, save_figure, store_result

#: simulated time after the switch at most (s); the equilibrium rule stops earlier
SWITCH_DURATION = 0.05
#: the trunks' and switched runs' labels
PATHS = {"recede": "the s_high trunk switched to s_low", "advance": "the s_low trunk switched to s_high"}


def run_study(out_dir, *, params=None, strengths=None, switch_duration=SWITCH_DURATION,
              gap_spacings=2, progress=True, results_dir=None, name="hysteresis",
              **case_options) -> dict:
    """The trunks and the two switches of the module doc; stores ``results/<name>.json``.
    ``strengths`` = (s_low, s_high) in N; ``case_options`` go to ``sessile_case``
    (e.g. ``radius``, ``lattice_spacing``, ``end_time``, ``min_time`` for small tests)."""
    from ..branch import branch_run
    from ..run import latest_checkpoint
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
    if len(set(labels.values())) < 2:
        raise ValueError(f"strengths = ({low!r}, {high!r}) N: too close (the same to 6 "
                         "significant figures)")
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
        ckpt = latest_checkpoint(trunk)
        with np.load(ckpt) as c:
            t_switch, step = float(c["time"]), int(c["step_count"])
        # made once; resumed if interrupted; one made with another strength, trunk or
        # duration is refused (use another -o)
        ensure_branch(run, lambda: branch_run(trunk, run, step=step, solid_fluid_strength=new_s,
                                               end_time=t_switch + switch_duration, overwrite=True),
                       run=str(trunk.resolve()), step=step, solid_fluid_strength=new_s,
                       end_time=t_switch + switch_duration)
        run_or_resume(run, None, progress)          # raises unless it finished
        meta = run_meta(run)
        switched[path] = {"measure": measure_sessile_run(run), "run": str(run),
                          "switched_at": meta["branched_from"]["time"],
                          "wall_time": meta.get("wall_time_s")}
    rows = []
    for s, path, approach in ((low, "recede", "receding"), (high, "advance", "advancing")):
        t = trunks[labels[s]]
        sw = switched[path]
        th_trunk, th_switch = t["measure"]["theta"], sw["measure"]["theta"]
        rows.append({"solid_fluid_strength": s, "theta_trunk": th_trunk,
                     "trunk_run": str(out / "trunks" / "runs" / labels[s]),
                     "switched_run": sw["run"],
                     "trunk_static": t["measure"]["equilibrium_reached"],
                     "trunk_time": t["measure"]["time"], "trunk_wall_time": t["wall_time"],
                     "switched_from": high if s == low else low, "approach": approach,
                     "theta_switched": th_switch,
                     "switched_static": sw["measure"]["equilibrium_reached"],
                     # the switched run: branched at (the other trunk's checkpoint), ended at
                     "switched_at": sw["switched_at"], "switched_end_time": sw["measure"]["time"],
                     "switched_wall_time": sw["wall_time"],
                     "epsilon_trunk": t["measure"]["epsilon"],
                     "epsilon_switched": sw["measure"]["epsilon"],
                     "width": abs(th_trunk - th_switch)})
    phobic = rows[0]
    theta0 = phobic["theta_trunk"]
    if params is not None and math.isclose(low, params["hydrophobic"]["solid_fluid_strength"]):
        theta0 = params["hydrophobic"]["theta"]          # that of the rough studies' p_c
    ratio = None
    if theta0 > 90 and phobic["theta_switched"] > 90:
        ratio = math.cos(math.radians(phobic["theta_switched"])) / math.cos(math.radians(theta0))
    case = cases[labels[low]]
    payload = {"lattice_spacing": case.resolution.lattice_spacing,
               "fluid_fluid_strength": case.forces.fluid_fluid_strength,
               "solid_density": case.model.solid_density, "radius": case.bodies[0].radius,
               "gap_spacings": gap_spacings, "switch_duration": switch_duration,
               "parameters": params, "rows": rows, "holding_ratio": ratio,
               "holding_ratio_theta_0": theta0,
               "study_wall_time_s": time.perf_counter() - t0}
    payload["stored_as"] = str(store_result(name, payload, results_dir))
    return payload


def format_study(result) -> str:
    lines = [f"Contact-angle hysteresis on the smooth plate (not in the paper): dx = "
             f"{result['lattice_spacing']:g} m, s_ff = {result['fluid_fluid_strength']:.4g} N, "
             f"R0 = {result['radius'] * 1e3:g} mm, solid density {result['solid_density']}",
             f"  {'s_sf [N]':10s}  {'released as a sphere':22s}  {'switched from':13s}  "
             f"{'path':10s}  {'theta after':22s}  width at least"]
    for r in result["rows"]:
        def angle(theta, ok):
            return f"{theta:7.2f}" + ("" if ok else " (not static)")
        lines.append(f"  {r['solid_fluid_strength']:<10.4g}  {angle(r['theta_trunk'], r['trunk_static']):22s}"
                     f"  {r['switched_from']:<13.4g}  {r['approach']:10s}  "
                     f"{angle(r['theta_switched'], r['switched_static']):22s}  {r['width']:5.1f} deg")
    if result.get("holding_ratio") is not None:
        lines.append(f"  Eq. 30 with the receding angle (theta_0 = "
                     f"{result.get('holding_ratio_theta_0', float('nan')):.1f} deg): liquid that has "
                     f"entered pits with these walls stays for Delta P > at most "
                     f"{result['holding_ratio']:.2f} p_c (an estimate)")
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
    from .cli import _calibrated, run_and_print
    params = _calibrated(args)
    if params is None:
        return 2
    return run_and_print(args, lambda: run_study(
        args.out, params=params, strengths=args.strengths, switch_duration=args.switch_duration,
        progress=not args.quiet, results_dir=args.results, name=args.name), format_study, plot_study)
