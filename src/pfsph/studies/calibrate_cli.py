"""``pfsph calibrate surface-tension`` and ``pfsph calibrate contact-angle`` (the parsers
are in :mod:`pfsph.studies.cli`): the smooth-surface calibration of s_ff against the
Young-Laplace fit (SPEC.md S4, paper Fig. 1) and of s_sf against a target theta_0 by
inverting the stored Table I curve, each with verification runs."""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from .cli import _model_kwargs
from .common import STUDY_MAX_COMPRESSION, load_result


def surface_tension_command(args) -> int:
    from . import surface_tension as st
    kw = {"radii": tuple(r * 1e-3 for r in args.radii)} if args.radii else {}
    kw.update(_model_kwargs(args))
    result = st.run_study(args.out, lattice_spacing=args.lattice_spacing,
                          fluid_fluid_strength=args.strength, workers=args.workers,
                          scheduler=args.scheduler, progress=not args.quiet,
                          results_dir=args.results,
                          name=args.name or ("surface_tension" if args.target is None else
                                             "surface_tension_before_calibration"), **kw)
    print(st.format_study(result))
    print(f"figure: {st.plot_study(result, Path(args.out) / 'fig1_pressure_vs_inverse_radius.png')}")
    if args.target is None:
        return 0
    target = args.target * 1e-3
    history = [(result["fluid_fluid_strength"], result["sigma"])]
    # first guess sigma ~ s_ff (SPEC.md §4), then secant steps on the measured pairs
    strength = history[0][0] * target / history[0][1]
    check = None
    for it in range(1, args.iterations + 1):
        print(f"iteration {it}: s_ff = {strength:.4g} N")
        check = st.run_study(Path(args.out) / f"verify_{it}", lattice_spacing=args.lattice_spacing,
                             fluid_fluid_strength=strength, workers=args.workers,
                             scheduler=args.scheduler, progress=not args.quiet,
                             results_dir=args.results,
                             name=f"{args.name or 'surface_tension'}_calibration_{it}",
                             max_compression=STUDY_MAX_COMPRESSION, **kw)
        print(st.format_study(check))
        history.append((strength, check["sigma"]))
        if abs(check["sigma"] - target) <= max(args.tolerance * target, check["sigma_se"]):
            break
        (s0, g0), (s1, g1) = history[-2], history[-1]
        strength = s1 + (target - g1) * (s1 - s0) / (g1 - g0)
    final_strength, final_sigma = history[-1]
    print("calibration: " + ", ".join(f"s_ff = {s:.4g} N -> {g * 1e3:.2f} mN/m" for s, g in history))
    ok = abs(final_sigma - target) <= max(args.tolerance * target, check["sigma_se"])
    print(f"{'calibrated' if ok else 'not converged'}: s_ff = {final_strength:.4g} N gives sigma = "
          f"{final_sigma * 1e3:.2f} +- {check['sigma_se'] * 1e3:.2f} mN/m (target {args.target:g}"
          f"{'' if ok else f'; next secant guess {strength:.4g} N'})")
    return 0 if ok else 1


def invert_angle(rows, target):
    """s_sf giving ``target`` degrees by linear interpolation of the stored Table I
    curve (theta falls with s_sf; outside the measured range: an error)."""
    pts = sorted((r["solid_fluid_strength"], r["theta"]) for r in rows if r["theta"] is not None)
    if len(pts) < 2:
        raise ValueError("the stored Table I study has fewer than two finished strengths")
    s = np.array([p[0] for p in pts])
    th = np.array([p[1] for p in pts])
    if not th.min() <= target <= th.max():
        raise ValueError(f"target {target:g} deg lies outside the measured range "
                         f"{th.min():.1f} - {th.max():.1f} deg (s_sf {s.min():g} - {s.max():g} N)")
    order = np.argsort(th)
    return float(np.interp(target, th[order], s[order]))


def contact_angle_command(args) -> int:
    from . import table1
    stored = load_result(args.source, args.results)
    if stored is None:
        print(f"pfsph: error: no stored Table I study (results/{args.source}.json); run "
              f"'pfsph study table1 --name {args.source}' first", file=sys.stderr)
        return 2
    try:
        strength = invert_angle(stored["rows"], args.target)
    except ValueError as exc:
        print(f"pfsph: error: {exc}", file=sys.stderr)
        return 2
    sff = stored.get("fluid_fluid_strength")
    print(f"s_sf = {strength:.4g} N for theta_0 = {args.target:g} deg (interpolated from the "
          f"stored Table I study '{args.source}' at dx = {stored['lattice_spacing']:g} m"
          + (f", s_ff = {sff:.4g} N)" if sff is not None else ")"))
    if args.no_verify:
        return 0
    from .common import solid_density_of
    mode = solid_density_of(stored)
    result = table1.run_study(args.out, strengths=(strength,), gaps=(2,),
                              **({} if mode == "summation" else {"solid_density": mode}),
                              placement=stored.get("placement", "contact"),
                              lattice_spacing=stored["lattice_spacing"], workers=args.workers,
                              scheduler=args.scheduler, progress=not args.quiet,
                              results_dir=args.results, fluid_fluid_strength=sff,
                              name=f"contact_angle_{args.target:g}deg"
                              + ("" if args.source == "table1" else f"_{args.source}"))
    theta = result["rows"][0]["theta"]
    if theta is None:
        print("pfsph: error: the verification run failed (see its meta.json in "
              f"{args.out}/runs)", file=sys.stderr)
        return 1
    print(f"verification run: theta_0 = {theta:.2f} deg (target {args.target:g} deg, "
          f"difference {theta - args.target:+.2f} deg)")
    return 0
