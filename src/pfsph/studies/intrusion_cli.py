"""Printing, drawing and the command line of ``pfsph study intrusion``
(:mod:`pfsph.studies.intrusion`)."""
from __future__ import annotations

import math
from pathlib import Path

from .common import new_figure, save_figure, solid_density_label
from .intrusion import PATTERNS, PRESSES, PROTOCOL, RATIOS, run_study
from .intrusion_measure import start_label, thresholds
from .rough_paper import PAPER_PIT_DEPTH


def format_study(result) -> str:
    """The study's table and, per grade, the thresholds (:func:`thresholds`)."""
    p = result["protocol"]
    depth = p.get("pit_depth", PAPER_PIT_DEPTH)
    whose = "the paper's" if math.isclose(depth, PAPER_PIT_DEPTH, rel_tol=1e-9) else "not the paper's"
    piston = p.get("press") == "piston"
    press = ("a piston (the body force on the liquid above the mouth plane only)" if piston
             else "its weight (the body force on all of the liquid)")
    at = (f", from its first checkpoint {p['lower_at_depth']} layers down, the flow stopped"
          if p.get("lower_at_depth") else "")
    men = ("dP: the piston leaves the pits' liquid unpressed" if piston else
           "dP plus the weight of the pits' liquid over their area: the body force presses "
           "that too")
    dx = result["lattice_spacing"]
    shape = "".join(f", {what} {p[key] * 1e3:g} mm = {round(p[key] / dx)} dx (not the grade's)"
                    for key, what in (("gap", "gaps d"), ("block_width", "tops l"))
                    if p.get(key) is not None)
    lines = [f"Capillary intrusion under a set pressure (not in the paper): a liquid layer "
             f"{p['layer_thickness'] * 1e3:g} mm thick on {p['cells']} x {p['cells']} periods "
             f"(pits {depth * 1e3:g} mm = {round(depth / dx)} lattice "
             f"layers deep, {whose}{shape}), periodic, pressed by {press}; sigma = "
             f"{result['surface_tension'] * 1e3:.2f} mN/m, theta_0 = "
             f"{result['contact_angle']:.1f} deg, s_sf = {result['solid_fluid_strength']:.4g} N, "
             f"solid density {solid_density_label(result)}; "
             f"overdamped (tau = {p['damping_time']:g} s) to {p['damped_until'] * 1e3:g} ms, "
             f"free to {p['end_time'] * 1e3:g} ms; a lowered run (start 'from R1': a branch of "
             f"the run at R1{at}) is overdamped for {p['damped_until'] * 1e3:g} ms",
             "  depth = liquid in the pits in lattice layers (median column; the mouth layer, "
             "level with the tops, is 1); dP/p_c on the mouth plane, set at the start, measured "
             f"at the end; men = the meniscus pressure / p_c ({men})",
             f"  {'surface':24s} {'p_c Pa':>6s} {'start':>8s} {'dP/p_c':>6s} {'depth':>5s} {'men':>5s} | "
             f"{'end: dP/p_c':>11s} {'men':>5s} {'phi':>5s} {'depth':>5s} {'floor':>5s} {'outcome':8s} "
             f"{'wall s':>6s}"]
    for r in result["rows"]:
        head = (f"  {r['pattern'] + ' ' + r['grade']:24s} {r['critical_pressure']:6.1f} "
                f"{start_label(r):>8s} {r['ratio']:6.2f} ")
        if r["status"] != "finished":
            lines.append(head + f"{r['status']}: {r.get('message')}")
            continue
        e, p_c = r["end"], r["critical_pressure"]
        lines.append(head + f"{r['start']['depth_layers']:5.1f} {_men(r['start'], p_c)} | "
                     f"{e['pressure'] / p_c:11.2f} {_men(e, p_c)} {e['wet_fraction']:5.2f} "
                     f"{e['depth_layers']:5.1f} {e['floor_fraction']:5.2f} {r['outcome']:8s} "
                     f"{r['wall_time'] or 0:6.0f}")
    at_meniscus = thresholds(result, "meniscus_pressure")
    for group, o in thresholds(result).items():
        pattern, grade, start = group
        m = at_meniscus.get(group, {})

        def txt(key):
            both = [f"{t[key]:.2f}" if t.get(key) is not None else "-" for t in (m, o)]
            return f"{both[0]} p_c at the meniscus ({both[1]} on the mouth plane)"
        if start == "empty":
            lines.append(f"  {pattern} {grade}, start {start}: past the mouth layer: not up to "
                         f"{txt('past_mouth_stays_up_to')}, pushed on from "
                         f"{txt('past_mouth_from')}; to the floor: not up to "
                         f"{txt('floor_stays_up_to')}, pushed on from {txt('floor_from')}")
        else:
            lines.append(f"  {pattern} {grade}, lowered {start}: back out from up to "
                         f"{txt('out_up_to')}; held past the mouth layer down to "
                         f"{txt('held_down_to')} (full patches left out); goes deeper from "
                         f"{txt('deeper_from')}")
    total = sum(r.get("wall_time") or 0 for r in result["rows"])
    lines.append(f"  wall time of the runs {total:.0f} s (this call: {result['study_wall_time_s']:.0f} s)")
    return "\n".join(lines)


def _men(state, p_c) -> str:
    """The meniscus pressure / p_c of a state, '-' for rows stored without it."""
    return f"{state['meniscus_pressure'] / p_c:5.2f}" if "meniscus_pressure" in state else f"{'-':>5s}"


def plot_study(result, png) -> Path:
    """Depth of the liquid in the pits at the end against the meniscus pressure / p_c
    there (Delta P on the mouth plane for rows stored without it)."""
    fig = new_figure(5.4, 3.8)
    ax = fig.add_subplot()
    groups = {}
    for r in result["rows"]:
        if r["status"] == "finished":
            groups.setdefault((r["pattern"], r["grade"], start_label(r)), []).append(r)
    for n, ((pattern, grade, start), rows) in enumerate(sorted(groups.items())):
        rows.sort(key=lambda r: r["ratio"])
        x = [r["end"].get("meniscus_pressure", r["end"]["pressure"]) / r["critical_pressure"]
             for r in rows]
        y = [r["end"]["depth_layers"] for r in rows]
        ax.plot(x, y, "o-" if start == "empty" else "s--", color=f"C{n % 10}",
                label=f"{pattern.replace('_', '-')} {grade}, {start}")
    ax.axvline(1.0, color="0.6", lw=0.8)
    ax.set_xlabel(r"meniscus pressure / $p_c$ (Eq. 30) at the end")
    ax.set_ylabel("liquid depth in the pits [lattice layers]")
    ax.legend(fontsize=7)
    return save_figure(fig, png)


def add_parser(ssub) -> None:
    q = ssub.add_parser("intrusion", help="a periodic liquid layer pressed onto the roughness "
                        "by a body force: how deep the liquid goes into the pits at a set Delta P, "
                        "and whether it comes back out when Delta P is lowered (Eq. 30 without "
                        "a droplet; not a study of the paper)")
    q.add_argument("-o", "--out", default="studies/intrusion")
    q.add_argument("--name", default="intrusion")
    q.add_argument("--calibration", default="table1_calibrated_sff",
                   help="the stored Table I study whose s_ff, s_sf (122.7 deg) and solid "
                   "density the layer runs with (default table1_calibrated_sff; "
                   "table1_solid_reference: the reference solid density)")
    q.add_argument("--patterns", nargs="+", default=["dual_rectangular"], choices=PATTERNS)
    q.add_argument("--grades", nargs="+", default=["fine"], choices=("fine", "medium", "coarse"))
    q.add_argument("--ratios", type=float, nargs="+", default=list(RATIOS),
                   help="Delta P / p_c at the start")
    q.add_argument("--lower-from", type=float, default=None, metavar="R1",
                   help="branch the run at this ratio (one of --ratios) with Delta P lowered ...")
    q.add_argument("--lower-to", type=float, nargs="+", default=[], metavar="R2",
                   help="... to these ratios")
    for key, text in (("damping_time", "tau of -v/tau (s)"),
                      ("damped_until", "end of the damping (s)"),
                      ("end_time", "end of the free run (s)"),
                      ("layer_thickness", "liquid above the tops at the start (m)"),
                      ("pit_depth", "the blocks' or bars' height H (m; a whole number of "
                       "lattice spacings; runs named ..._H<n>dx_p<ratio> if not the paper's)")):
        q.add_argument("--" + key.replace("_", "-"), type=float, default=PROTOCOL[key],
                       help=f"{text} (default {PROTOCOL[key]:g})")
    for key, letter, text in (("gap", "d", "the pits' width d"),
                              ("block_width", "l", "the blocks' or bars' width l")):
        q.add_argument("--" + key.replace("_", "-"), type=float, default=None,
                       help=f"{text} (m; a whole number of lattice spacings; default the "
                       f"grade's; runs named ..._{letter}<n>dx_p<ratio>; not the paper's)")
    q.add_argument("--press", default=PROTOCOL["press"], choices=PRESSES,
                   help="weight: the body force on all of the liquid (default); piston: on "
                   "the liquid above the mouth plane only, so the pits' liquid adds nothing "
                   "(runs named ..._piston_p<ratio>)")
    q.add_argument("--lower-at-depth", type=int, default=PROTOCOL["lower_at_depth"],
                   metavar="N", help="start the lowered runs from the first checkpoint of "
                   "the run at R1 whose liquid is N lattice layers down, the flow stopped there "
                   "(default 0: its last checkpoint; N > 0 keeps every checkpoint of the runs: "
                   "use another -o than for N = 0)")
    q.add_argument("--cells", type=int, default=PROTOCOL["cells"],
                   help=f"periods of the patch in x and in z (default {PROTOCOL['cells']})")
    q.add_argument("--results", default=None, help="results directory (default: results/)")
    q.add_argument("--quiet", action="store_true")


def command(args) -> int:
    from .cli import _calibrated, run_and_print
    params = _calibrated(args)
    if params is None:
        return 2
    protocol = {k: getattr(args, k) for k in PROTOCOL}
    return run_and_print(args, lambda: run_study(
        args.out, params=params, patterns=tuple(args.patterns), grades=tuple(args.grades),
        ratios=tuple(args.ratios), lower_from=args.lower_from, lower_to=tuple(args.lower_to),
        protocol=protocol, lattice_spacing=params["lattice_spacing"], progress=not args.quiet,
        results_dir=args.results, name=args.name), format_study, plot_study)
