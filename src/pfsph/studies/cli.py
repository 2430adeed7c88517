"""The parsers of ``pfsph calibrate``, ``pfsph study`` and ``pfsph report``, and the
dispatch to each study (the calibration commands themselves are in
:mod:`pfsph.studies.calibrate_cli`)."""
from __future__ import annotations

import math
import sys
from pathlib import Path

from ..kernels import KERNEL_IDS
from ..physics import SOLID_DENSITY_MODES
from .common import SOUND_SPEED_SCALINGS


def add_cli(sub) -> None:
    c = sub.add_parser("calibrate", help="pair-force strengths for a target surface tension or "
                       "contact angle (or measure sigma at the given strength)")
    csub = c.add_subparsers(dest="what", required=True)
    st = csub.add_parser("surface-tension", help="Fig. 1: Young-Laplace fit on free droplets")
    st.add_argument("-o", "--out", default="studies/surface_tension", help="run directory")
    _sigma_options(st, 0.05, "")
    st.add_argument("--radii", type=float, nargs="+", default=None, help="R0 values in mm")
    st.add_argument("--name", default=None,
                    help="stored result name (default surface_tension, or "
                         "surface_tension_before_calibration with --target)")
    _model_options(st)
    _common(st)
    ft = csub.add_parser("film-tension", help="sigma of planar films by the energy route "
                         "(and Kirkwood-Buff): the check of the Young-Laplace fit")
    ft.add_argument("-o", "--out", default="studies/film_tension", help="run directory")
    ft.add_argument("--sizes", nargs="+", default=None, metavar="CELLSxLAYERS",
                    help="films as periodic cells x layers, e.g. 16x20 24x30 (default: "
                         "16x20 24x20 16x30 24x30)")
    _sigma_options(ft, 0.02, " (energy route)")
    ft.add_argument("--name", default="surface_tension_film",
                    help="stored result name (with --target the verifying studies are "
                         "stored as NAME_calibration_K)")
    _model_options(ft)
    _common(ft)
    ca = csub.add_parser("contact-angle", help="s_sf for a target static contact angle")
    ca.add_argument("--target", type=float, required=True, help="contact angle in degrees")
    ca.add_argument("-o", "--out", default="studies/contact_angle")
    ca.add_argument("--no-verify", action="store_true", help="skip the verification run")
    ca.add_argument("--iterations", type=int, default=1,
                    help="verification runs at most; after each, the next s_sf is "
                         "interpolated on the curve with the measured point added (default 1)")
    ca.add_argument("--tolerance", type=float, default=1.0,
                    help="stop when a run is within this many degrees of --target (default 1)")
    ca.add_argument("--from", dest="source", default="table1",
                    help="stored Table I study to interpolate (results/NAME.json; default "
                         "table1); its s_ff and dx are used for the verification run")
    ca.add_argument("--gaps", type=int, nargs="+", default=None,
                    help="release gaps (lattice spacings) of each verification, whose theta_0 "
                         "is their mean (default: the --from study's gaps, so that the "
                         "verification measures theta_0 as its curve did)")
    _common(ca)

    s = sub.add_parser("study", help="the paper's studies")
    ssub = s.add_subparsers(dest="which", required=True)
    t1 = ssub.add_parser("table1", help="Table I / Fig. 2-3: contact angle against s_sf")
    t1.add_argument("-o", "--out", default="studies/table1")
    t1.add_argument("--lattice-spacing", type=float, default=5e-5)
    t1.add_argument("--strengths", type=float, nargs="+", default=None, help="s_sf values (N)")
    t1.add_argument("--gaps", type=int, nargs="+", default=None,
                    help="release gaps in lattice spacings (default 1 2 3 4 5)")
    t1.add_argument("--fluid-fluid-strength", type=float, default=None,
                    help="s_ff in N (default: the paper's 3.5e-6 x dx / 5e-5)")
    t1.add_argument("--name", default="table1",
                    help="name of the stored result (results/NAME.json; default table1)")
    t1.add_argument("--solid-density", default="summation", choices=tuple(SOLID_DENSITY_MODES),
                    help="[model] solid_density of the cases (default summation)")
    t1.add_argument("--placement", default="contact", choices=("contact", "slow"),
                    help="contact: released after the 2 ms relaxation (the paper's Table I); "
                         "slow: brought in with the damping of the rough studies' "
                         "--placement slow (tau to 3e-3 s over 30 ms, held to 45 ms), a "
                         "calibration for them (default contact)")
    t1.add_argument("--merge", nargs="+", default=None, metavar="STUDY",
                    help="run nothing: store the stored Table I studies STUDY ... (made with "
                         "the same setting) as one under --name, their runs pooled per s_sf "
                         "(e.g. release heights run in several calls; with --strengths, only "
                         "those)")
    _model_options(t1)
    _common(t1)

    for which, helptext in (("table2", "Table II / Fig. 12-13: 12 rough surfaces, hydrophobic "
                                       "and hydrophilic (24 droplets)"),
                            ("table3", "Table III / Fig. 17-18: Cassie-Wenzel transition against "
                                       "droplet size (30 droplets)"),
                            ("table4", "Table IV: placed or dropped, over a pit or a block (8)"),
                            ("resolution", "Fig. 14: fine dual-rectangular droplet at dx and dx/2")):
        q = ssub.add_parser(which, help=helptext)
        q.add_argument("-o", "--out", default=f"studies/{which}")
        q.add_argument("--name", default=which, help=f"stored result name (default {which})")
        q.add_argument("--calibration", default="table1_calibrated_sff",
                       help="stored Table I study at the calibrated s_ff whose interpolated / "
                            "verified s_sf for 122.7 and 84.7 deg are used")
        q.add_argument("--solid-density", default=None, choices=tuple(SOLID_DENSITY_MODES),
                       help="[model] solid_density of the cases (default: that of the "
                            "calibration's Table I study)")
        if which in ("table2", "table3"):
            q.add_argument("--placement", default="contact", choices=("contact", "slow"),
                           help="contact: released 2 dx above the tops, undamped; slow: the "
                                "same start with the relaxation damping kept on for 45 ms, "
                                "so the droplet touches the roughness and collapses to a cap "
                                "damped (default contact)")
        if which == "table2":
            q.add_argument("--surfaces", nargs="+", default=None,
                           help="subset of the 12 surfaces, e.g. dual_rectangular_fine")
            q.add_argument("--wettability", nargs="+", default=None,
                           choices=("hydrophobic", "hydrophilic"))
            q.add_argument("--over", default="block", choices=("block", "pit"),
                           help="centre the droplets over a block / crest (default) or over a "
                                "pit / trough; the paper does not say which (Table IV shows "
                                "it matters); a stored study keeps one position, so give the "
                                "other its own --name")
            q.add_argument("--import-runs", nargs="+", default=None, metavar="JSON",
                           help="stored results (OUT/results/NAME.json) of sweep runs, made "
                                "with --measure pfsph.studies.table1:measure_sessile_run, whose "
                                "cases are droplets of this call (checked; the name and the "
                                "speed guard may differ): taken, not rerun")
            q.add_argument("--max-speed", type=float, default=None, metavar="V",
                           help="[guard] max_speed of the cases in m/s (default the sound "
                                "speed); one particle shed at contact can pass c and stop a "
                                "run that otherwise comes to rest")
        if which == "table3":
            q.add_argument("--grades", nargs="+", default=None, choices=("fine", "medium", "coarse"))
            q.add_argument("--radii", type=float, nargs="+", default=None, help="R0 in mm")
            q.add_argument("--pit-depth", type=float, default=None, metavar="H",
                           help="block height H in m, a whole number of dx (default the "
                                "paper's 2e-4); not the paper's surfaces: needs its own --name "
                                "and -o")
        if which == "table4":
            q.add_argument("--radii", type=float, nargs="+", default=None, help="R0 in mm")
            q.add_argument("--placements", nargs="+", default=None,
                           choices=("contact", "slow", "dropped"),
                           help="subset of the placements (default contact and dropped; "
                                "slow: contact with the damping kept on, see table3 --placement)")
            q.add_argument("--over", nargs="+", default=None, choices=("pit", "block"),
                           help="subset of the positions (default both)")
        if which == "resolution":
            q.add_argument("--spacings", type=float, nargs="+", default=None)
            q.add_argument("--sound-speed-scaling", default="fixed", choices=SOUND_SPEED_SCALINGS,
                           help="fixed: c = 4.5 m/s at every dx (the paper); compression: "
                                "c ~ dx^-1/2, which keeps the pair forces' bulk compression")
            q.add_argument("--sound-speed", type=float, default=None,
                           help="c (m/s) at the calibration's dx (default 4.5, the paper's)")
            q.add_argument("--solid-fluid-strength", action="append", default=None,
                           metavar="DX=S_SF",
                           help="s_sf (N) at lattice spacing DX (m) in place of the calibration's "
                                "scaled with dx, e.g. 2.5e-5=4.75e-7 (restores theta0 at dx/2 "
                                "with table1_calibrated_sff); one per DX, may be repeated")
        _common(q)

    tn = ssub.add_parser("tanner", help="Fig. 4: Tanner spreading after raising s_sf")
    tn.add_argument("-o", "--out", default="studies/tanner")
    tn.add_argument("--name", default="tanner")
    tn.add_argument("--calibration", default="table1_calibrated_sff",
                    help="stored Table I study at the calibrated s_ff (gives s_ff and the "
                         "hydrophobic s_sf of the equilibration)")
    tn.add_argument("--radius", type=float, default=1.2, help="R0 in mm (default 1.2)")
    tn.add_argument("--spreading-strength", type=float, default=None,
                    help="s_sf after the switch (default: the paper's 3e-6 N scaled by "
                         "s_ff / 3.5e-6 N)")
    tn.add_argument("--duration", type=float, default=0.04, help="spreading time in s")
    _common(tn)

    cv = ssub.add_parser("cox-voinov", help="Fig. 5: receding angle of a plate pulled from a pool "
                                            "(Ca < 0: advancing, the plate pushed in)")
    cv.add_argument("-o", "--out", default="studies/cox_voinov")
    cv.add_argument("--name", default="cox_voinov")
    cv.add_argument("--calibration", default="table1_calibrated_sff")
    cv.add_argument("--capillary-numbers", type=float, nargs="+", default=None,
                    help="Ca values (0: the plate at rest, gives theta_0; < 0: the plate "
                         "pushed into the pool, the advancing angle; its lower edge then starts "
                         "the longest immersion travel higher in every run)")
    cv.add_argument("--wettability", default="hydrophilic", choices=("hydrophobic", "hydrophilic"))
    cv.add_argument("--viscosity-factor", type=float, default=1.0,
                    help="multiplies the liquid's viscosity (100: a glycerol-like liquid, "
                         "Re << 1 and a steady meniscus within the run)")
    cv.add_argument("--pool-depth", type=float, default=2.5e-3,
                    help="liquid depth in m (the plate's travel must keep its lower edge "
                         "0.6 mm under the surface)")
    cv.add_argument("--duration", type=float, default=None,
                    help="simulated time of each moving run in s (default: by speed, see "
                         "withdrawal_case)")
    _common(cv)

    th = ssub.add_parser("threshold", help="the model's static Cassie-Wenzel threshold: droplets "
                         "stopped when their central pits are half full, overdamped, released "
                         "(not a study of the paper; see pfsph.studies.threshold)")
    from .threshold import PROTOCOL
    th.add_argument("-o", "--out", default="studies/threshold")
    th.add_argument("--name", default="static_threshold")
    th.add_argument("--calibration", default="table1_calibrated_sff")
    th.add_argument("--grades", nargs="+", default=["fine"], choices=("fine", "medium", "coarse"))
    th.add_argument("--radii", type=float, nargs="+", default=[0.5, 0.6, 0.7], help="R0 in mm")
    for key, text in (("stop_fill", "stop at the first checkpoint with ring 1 or 2 this wet, "
                                    "floor dry"),
                      ("damping_time", "tau of -v/tau (s)"), ("damped_until", "end of the damping (s)"),
                      ("released_until", "end of the free run (s)"),
                      ("trunk_until", "end of the undamped trunk run (s)")):
        th.add_argument("--" + key.replace("_", "-"), type=float, default=PROTOCOL[key],
                        help=f"{text} (default {PROTOCOL[key]:g})")
    th.add_argument("--threads", type=int, default=None)
    th.add_argument("--results", default=None, help="results directory (default: results/)")
    th.add_argument("--quiet", action="store_true")

    from .hysteresis import add_parser as add_hysteresis
    add_hysteresis(ssub)
    from .intrusion_cli import add_parser as add_intrusion
    add_intrusion(ssub)
    from .edge import add_parser as add_edge
    add_edge(ssub)

    r = sub.add_parser("report", help="Markdown page of every stored study beside the paper")
    r.add_argument("-o", "--out", default="report/REPORT.md")
    r.add_argument("--results", default=None, help="results directory (default: results/)")


def _sigma_options(p, tolerance, route) -> None:
    """--lattice-spacing, --strength and the --target calibration's options of the
    surface-tension commands."""
    p.add_argument("--lattice-spacing", type=float, default=5e-5)
    p.add_argument("--strength", type=float, default=None,
                   help="s_ff in N (default: 3.5e-6 x dx / 5e-5)")
    p.add_argument("--target", type=float, default=None,
                   help=f"target sigma in mN/m{route}: find the s_ff that gives it (first "
                        "guess sigma ~ s_ff, then secant steps, each a full study)")
    p.add_argument("--iterations", type=int, default=3, help="studies at most (with --target)")
    p.add_argument("--tolerance", type=float, default=tolerance,
                   help=f"relative tolerance on sigma (with --target; default {tolerance * 100:g} %%)")


def _model_options(p) -> None:
    p.add_argument("--kernel", default=None, choices=tuple(KERNEL_IDS),
                   help="[model] kernel of the pressure and viscosity terms (default wendland_c2)")
    p.add_argument("--density-kernel", default=None, choices=tuple(KERNEL_IDS),
                   help="[model] density_kernel of Eq. 13 (default: --kernel)")
    p.add_argument("--eos-exponent", type=float, default=None,
                   help="[material] eos_exponent gamma of Eq. 14 (default 3; LAMMPS' "
                        "sph/taitwater: 7)")


def _model_kwargs(args) -> dict:
    """The --kernel / --density-kernel / --eos-exponent options as study keywords."""
    kw = {}
    if args.kernel:
        kw["kernel"] = args.kernel
    if args.density_kernel:
        kw["density_kernel"] = args.density_kernel
    if args.eos_exponent is not None:
        kw["material"] = {"eos_exponent": args.eos_exponent}
    return kw


def _common(p) -> None:
    p.add_argument("--workers", type=int, default=1, help="Dask worker processes")
    p.add_argument("--scheduler", default=None, help="Dask scheduler address")
    p.add_argument("--results", default=None, help="results directory (default: results/)")
    p.add_argument("--quiet", action="store_true")


def main(args) -> int:
    if args.command == "report":
        from .report import write_report
        print(write_report(args.out, args.results))
        return 0
    if args.command == "calibrate" and args.what == "surface-tension":
        from .calibrate_cli import surface_tension_command
        return surface_tension_command(args)
    if args.command == "calibrate" and args.what == "film-tension":
        from .calibrate_cli import film_tension_command
        return film_tension_command(args)
    if args.command == "calibrate" and args.what == "contact-angle":
        from .calibrate_cli import contact_angle_command
        return contact_angle_command(args)
    if args.command == "study" and args.which == "threshold":
        from .threshold import command
        return command(args)
    if args.command == "study" and args.which == "hysteresis":
        from .hysteresis import command
        return command(args)
    if args.command == "study" and args.which == "edge":
        from .edge import command
        return command(args)
    if args.command == "study" and args.which == "intrusion":
        from .intrusion_cli import command
        return command(args)
    if args.command == "study" and args.which == "cox-voinov":
        from . import cox_voinov
        from .common import DEFAULT_RESULTS_DIR
        params = _calibrated(args)
        if params is None:
            return 2
        kw = {"capillary_numbers": tuple(args.capillary_numbers)} if args.capillary_numbers else {}
        if not args.viscosity_factor > 0 or (args.duration is not None and not args.duration > 0):
            print("pfsph: error: --viscosity-factor and --duration must be > 0", file=sys.stderr)
            return 2
        if args.duration is not None:
            kw["duration"] = args.duration
        if not args.pool_depth > 1e-3:
            print(f"pfsph: error: --pool-depth {args.pool_depth:g}: must exceed 1e-3 m",
                  file=sys.stderr)
            return 2
        kw["pool_depth"] = args.pool_depth
        try:
            result = cox_voinov.run_study(args.out, params=params, wettability=args.wettability,
                                          viscosity_factor=args.viscosity_factor,
                                          workers=args.workers, scheduler=args.scheduler,
                                          progress=not args.quiet, results_dir=args.results,
                                          name=args.name, **kw)
        except ValueError as exc:          # e.g. a travel the pool cannot take
            print(f"pfsph: error: {exc}", file=sys.stderr)
            return 2
        print(cox_voinov.format_study(result))
        png = cox_voinov.plot_study(result, Path(args.results or DEFAULT_RESULTS_DIR) / "figures"
                                    / f"fig5_{args.name}.png")
        print(f"figure: {png}")
        return 0
    if args.command == "study" and args.which == "tanner":
        from . import tanner
        params = _calibrated(args, summation_only=True)
        if params is None:
            return 2
        result = tanner.run_study(args.out, params=params, radius=args.radius * 1e-3,
                                  spreading_strength=args.spreading_strength,
                                  duration=args.duration, workers=args.workers,
                                  scheduler=args.scheduler, progress=not args.quiet,
                                  results_dir=args.results, name=args.name)
        print(tanner.format_study(result))
        from .common import DEFAULT_RESULTS_DIR
        png = tanner.plot_study(result, Path(args.results or DEFAULT_RESULTS_DIR) / "figures"
                                / f"fig4_{args.name}.png")
        print(f"figure: {png}")
        return 0
    if args.command == "study" and args.which in ("table2", "table3", "table4", "resolution"):
        return _rough(args)
    if args.command == "study" and args.which == "table1":
        from . import table1
        if args.merge:
            return table1.merge_command(args)
        kw = {}
        if args.strengths:
            kw["strengths"] = tuple(args.strengths)
        if args.gaps:
            kw["gaps"] = tuple(args.gaps)
        if args.solid_density != "summation":
            kw["solid_density"] = args.solid_density
        kw.update(_model_kwargs(args))
        result = table1.run_study(args.out, lattice_spacing=args.lattice_spacing,
                                  workers=args.workers, scheduler=args.scheduler,
                                  progress=not args.quiet, results_dir=args.results,
                                  name=args.name, placement=args.placement,
                                  fluid_fluid_strength=args.fluid_fluid_strength, **kw)
        print(table1.format_study(result))
        png = table1.plot_angles(result, Path(args.out) / "fig3_theta_vs_ssf.png")
        print(f"figure: {png}")
        from .common import DEFAULT_RESULTS_DIR
        fig_dir = Path(args.results or DEFAULT_RESULTS_DIR) / "figures"
        gap = result["gaps_in_spacings"][0]
        for row in result["rows"]:
            run_dir = Path(args.out) / "runs" / f"ssf{row['solid_fluid_strength']:g}_gap{gap}"
            if row["theta"] is not None and (run_dir / "case.toml").exists():
                prefix = "fig2" if args.name == "table1" else f"fig2_{args.name}"
                png = table1.plot_cross_section(
                    run_dir, fig_dir / f"{prefix}_ssf{row['solid_fluid_strength']:g}.png")
                print(f"figure: {png}")
        return 0
    raise AssertionError(args)


def _calibrated(args, summation_only=False):
    """The stored calibration a study uses (see rough.calibrated_parameters), or None
    after a one-line error.  ``summation_only``: the study's cases have no solid
    density option, so a calibration made with another mode is refused."""
    from . import rough
    try:
        params = rough.calibrated_parameters(args.results, args.calibration)
    except FileNotFoundError as exc:
        print(f"pfsph: error: {exc}", file=sys.stderr)
        return None
    if summation_only and params["solid_density"] != "summation":
        print(f"pfsph: error: --calibration {args.calibration}: made with solid_density = "
              f"{params['solid_density']}; this study runs with summation only",
              file=sys.stderr)
        return None
    return params


def run_and_print(args, run, format_study, plot_study) -> int:
    """Run a study (``run()`` returns its stored result), print its table and draw its
    figure into RESULTS/figures/NAME.png; a ValueError (CaseError) or RuntimeError it
    raises becomes a one-line error and exit status 2."""
    from .common import DEFAULT_RESULTS_DIR
    try:
        result = run()
    except (ValueError, RuntimeError) as exc:     # CaseError is a ValueError
        print(f"pfsph: error: {exc}", file=sys.stderr)
        return 2
    print(format_study(result))
    png = plot_study(result, Path(args.results or DEFAULT_RESULTS_DIR) / "figures" / f"{args.name}.png")
    print(f"figure: {png}")
    return 0


def _how_calibrated(entry, target) -> str:
    """', interpolated' (from the stored Table I curve), '' (a verification run), or
    the warning that ``target`` lies outside the stored curve (its nearest strength)."""
    if entry["verified"]:
        return ""
    if not math.isclose(entry["theta"], target, abs_tol=1e-6):
        return f"; {target:g} deg lies outside the stored curve: its nearest strength"
    return ", interpolated"


def _rough(args) -> int:
    from . import resolution, rough, rough_figures, rough_tables
    from .common import DEFAULT_RESULTS_DIR
    params = _calibrated(args)
    if params is None:
        return 2
    print("parameters ({} solid density): s_ff = {:.4g} N, sigma = {}, hydrophobic s_sf = {:.4g} N ({:.1f} deg{}), "
          "hydrophilic s_sf = {:.4g} N ({:.1f} deg{})".format(
              params["solid_density"], params["fluid_fluid_strength"],
              ("not calibrated at this s_ff" if params["surface_tension"] is None
               else f"{params['surface_tension'] * 1e3:.1f} mN/m"
               + {"energy": " (energy route)", "young_laplace": " (Young-Laplace)"}.get(
                   params.get("surface_tension_route"), "")),
              params["hydrophobic"]["solid_fluid_strength"], params["hydrophobic"]["theta"],
              _how_calibrated(params["hydrophobic"], rough.TARGET_PHOBIC),
              params["hydrophilic"]["solid_fluid_strength"], params["hydrophilic"]["theta"],
              _how_calibrated(params["hydrophilic"], rough.TARGET_PHILIC))
          + (f"; the calibration '{params['source']}' brought its droplets in damped (slow)"
             if params.get("calibration_placement") == "slow" else ""))
    common = dict(params=params, workers=args.workers, scheduler=args.scheduler,
                  progress=not args.quiet, results_dir=args.results, name=args.name)
    mode = getattr(args, "solid_density", None) or params["solid_density"]
    if mode != params["solid_density"]:
        print(f"pfsph: warning: the calibration '{args.calibration}' was made with "
              f"solid_density = {params['solid_density']}; these cases use {mode}",
              file=sys.stderr)
    if mode != "summation":
        common["solid_density"] = mode
    fig_dir = Path(args.results or DEFAULT_RESULTS_DIR) / "figures"
    if args.which == "table2":
        kw = {}
        if args.surfaces:
            bad = [s for s in args.surfaces if s not in rough.SURFACES]
            if bad:
                print(f"pfsph: error: --surfaces {bad[0]}: allowed {', '.join(rough.SURFACES)}",
                      file=sys.stderr)
                return 2
            kw["surfaces"] = tuple(args.surfaces)
        if args.wettability:
            kw["wettabilities"] = tuple(args.wettability)
        if args.placement != "contact":
            kw["placement"] = args.placement
        if args.over != "block":
            kw["over"] = args.over
        if args.max_speed is not None:
            if not (math.isfinite(args.max_speed) and args.max_speed > 0):
                print(f"pfsph: error: --max-speed {args.max_speed:g}: must be a positive "
                      "speed in m/s", file=sys.stderr)
                return 2
            kw["max_speed"] = args.max_speed
        if args.import_runs:
            import json
            try:
                kw["imported"] = [json.loads(Path(p).read_text()) for p in args.import_runs]
            except (OSError, ValueError) as exc:
                print(f"pfsph: error: --import-runs: {exc}", file=sys.stderr)
                return 2
        result = rough.run_table2(args.out, **common, **kw)
        print(rough_tables.format_table2(result))
        for png in (rough_figures.plot_fig12(result, fig_dir / f"fig12_{args.name}.png"),
                    rough_figures.plot_fig13(result, fig_dir / f"fig13_{args.name}.png")):
            print(f"figure: {png}")
    elif args.which == "table3":
        kw = {}
        if args.grades:
            kw["grades"] = tuple(args.grades)
        if args.radii:
            kw["radii_mm"] = tuple(args.radii)
        if args.placement != "contact":
            kw["placement"] = args.placement
        if args.pit_depth is not None:
            kw["pit_depth"] = args.pit_depth
        result = rough.run_table3(args.out, **common, **kw)
        print(rough_tables.format_table3(result))
        print(f"figure: {rough_figures.plot_transition(result, fig_dir / f'fig17_18_{args.name}.png')}")
    elif args.which == "table4":
        kw = {"radii_mm": tuple(args.radii)} if args.radii else {}
        if args.placements:
            kw["placements"] = tuple(args.placements)
        if args.over:
            kw["positions"] = tuple(args.over)
        result = rough.run_table4(args.out, **common, **kw)
        print(rough_tables.format_table4(result))
    else:
        if args.sound_speed is not None and not args.sound_speed > 0:
            print(f"pfsph: error: --sound-speed {args.sound_speed:g}: must be a positive speed "
                  "in m/s", file=sys.stderr)
            return 2
        kw = {"spacings": tuple(args.spacings)} if args.spacings else {}
        kw["sound_speed_scaling"] = args.sound_speed_scaling
        kw["sound_speed"] = args.sound_speed
        if args.solid_fluid_strength:
            kw["solid_fluid_strengths"] = given = {}
            for item in args.solid_fluid_strength:
                try:
                    dx, value = (float(v) for v in item.split("="))
                except ValueError:
                    print(f"pfsph: error: --solid-fluid-strength {item}: expected DX=S_SF, e.g. "
                          "2.5e-5=4.75e-7 (m and N)", file=sys.stderr)
                    return 2
                if dx in given:
                    print(f"pfsph: error: --solid-fluid-strength given twice at DX = {dx:g} m",
                          file=sys.stderr)
                    return 2
                given[dx] = value
        result = resolution.run_resolution(args.out, **common, **kw)
        print(resolution.format_resolution(result))
    return 0

