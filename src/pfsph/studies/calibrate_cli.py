"""``pfsph calibrate surface-tension`` and ``pfsph calibrate contact-angle`` (the parsers
are in :mod:`pfsph.studies.cli`): the smooth-surface calibration of s_ff against the
Young-Laplace fit (SPEC.md S4, paper Fig. 1) and of s_sf against a target theta_0 by
inverting the stored Table I curve, each with verification runs."""
from __future__ import annotations

import sys
from pathlib import Path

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


def film_tension_command(args) -> int:
    from . import film
    sizes = film.SIZES
    if args.sizes:
        try:
            sizes = tuple(tuple(int(v) for v in size.lower().split("x")) for size in args.sizes)
        except ValueError:
            sizes = ()
        if not sizes or any(len(s) != 2 or min(s) < 1 for s in sizes):
            print(f"error: --sizes {' '.join(args.sizes)}: each must read CELLSxLAYERS, "
                  "two positive whole numbers (e.g. 16x20)", file=sys.stderr)
            return 2
    def study(out, strength, name):
        result = film.run_study(out, sizes=sizes, lattice_spacing=args.lattice_spacing,
                                fluid_fluid_strength=strength, workers=args.workers,
                                scheduler=args.scheduler, progress=not args.quiet,
                                results_dir=args.results, name=name, **_model_kwargs(args))
        print(film.format_study(result))
        return result

    result = study(args.out, args.strength, args.name)
    if args.target is None:
        return 0
    target = args.target * 1e-3
    history = [(result["fluid_fluid_strength"], result["sigma"])]
    strength = history[0][0] * target / history[0][1]     # first guess sigma ~ s_ff
    ok = abs(history[0][1] - target) <= args.tolerance * target
    for it in range(1, args.iterations + 1):
        if ok:
            break
        print(f"iteration {it}: s_ff = {strength:.4g} N")
        check = study(Path(args.out) / f"verify_{it}", strength, f"{args.name}_calibration_{it}")
        history.append((strength, check["sigma"]))
        ok = abs(check["sigma"] - target) <= args.tolerance * target
        (s0, g0), (s1, g1) = history[-2], history[-1]
        if not ok:
            strength = s1 + (target - g1) * (s1 - s0) / (g1 - g0)
    print("calibration (energy route): " + ", ".join(f"s_ff = {s:.4g} N -> {g * 1e3:.2f} mN/m"
                                                    for s, g in history))
    final_strength, final_sigma = history[-1]
    print(f"{'calibrated' if ok else 'not converged'}: s_ff = {final_strength:.4g} N gives sigma = "
          f"{final_sigma * 1e3:.2f} mN/m (target {args.target:g}"
          f"{'' if ok else f'; next secant guess {strength:.4g} N'})")
    return 0 if ok else 1


def invert_angle(rows, target):
    """s_sf giving ``target`` degrees by linear interpolation of the stored Table I
    curve (theta falls with s_sf; outside the measured range: an error) between two
    neighbouring strengths whose angles bracket the target.  Where the measured angles
    are not monotonic in s_sf (the damped advance scatters by a few degrees) and several
    neighbouring pairs bracket it, the pair closest together in s_sf."""
    pts = sorted((r["solid_fluid_strength"], r["theta"]) for r in rows if r["theta"] is not None)
    if len(pts) < 2:
        raise ValueError("the stored Table I study has fewer than two finished strengths")
    th = [p[1] for p in pts]
    if not min(th) <= target <= max(th):
        raise ValueError(f"target {target:g} deg lies outside the measured range "
                         f"{min(th):.1f} - {max(th):.1f} deg (s_sf {pts[0][0]:g} - {pts[-1][0]:g} N)")
    brackets = [(s1 - s0, s0, t0, s1, t1) for (s0, t0), (s1, t1) in zip(pts, pts[1:])
                if min(t0, t1) <= target <= max(t0, t1)]
    _, s0, t0, s1, t1 = min(brackets)
    return float(s0) if t1 == t0 else float(s0 + (target - t0) / (t1 - t0) * (s1 - s0))


def nearest_step(steps, target):
    """The (s_sf, theta_0) of the verification steps ``steps`` (a stored
    ``calibration_history``; unfinished steps, theta None, skipped) nearest ``target``
    degrees: the strength an iterated calibration gives (None: no finished step)."""
    done = [(s, t) for s, t in steps if t is not None]
    return min(done, key=lambda p: abs(p[1] - target)) if done else None


def _same_setting(verification, source) -> bool:
    """Whether a stored verification run was made with the stored Table I study's
    lattice spacing, s_ff, placement and solid density (only then may its point join
    that study's curve)."""
    from .common import solid_density_of
    sff_v, sff_s = verification.get("fluid_fluid_strength"), source.get("fluid_fluid_strength")
    return (verification.get("lattice_spacing") == source.get("lattice_spacing")
            and (sff_v == sff_s or (sff_v is not None and sff_s is not None
                                    and abs(sff_v - sff_s) <= 1e-9 * abs(sff_s)))
            and verification.get("placement", "contact") == source.get("placement", "contact")
            and solid_density_of(verification) == solid_density_of(source)
            and all(verification.get("model", {}).get(k) == source.get("model", {}).get(k)
                    for k in ("kernel", "density_kernel"))
            and verification.get("eos_exponent") == source.get("eos_exponent"))


def _model_of(source) -> dict:
    """The stored Table I study's kernel, density kernel, solid density and EOS exponent
    as :func:`table1.run_study` keywords, so a verification run repeats its model."""
    from .common import solid_density_of
    kw = {k: source["model"][k] for k in ("kernel", "density_kernel")
          if source.get("model", {}).get(k)}
    if solid_density_of(source) != "summation":
        kw["solid_density"] = solid_density_of(source)
    if source.get("eos_exponent") is not None:
        kw["material"] = {"eos_exponent": source["eos_exponent"]}
    return kw


def contact_angle_command(args) -> int:
    """s_sf for ``--target`` degrees: linear interpolation of the stored Table I curve
    (paper Table I, Fig. 3), then up to ``--iterations`` verification runs.  Each run's
    (s_sf, theta_0) joins the curve and the next strength is interpolated on it again
    (regula falsi between the two measured points that bracket the target), until a
    run lands within ``--tolerance`` degrees.  Runs stored earlier under the same name
    with the same setting join the curve too, so a second call goes on from the first.
    The last run is stored as results/contact_angle_<T>deg[_<source>].json with every
    step in ``calibration_history``; the rough studies take the step nearest the target."""
    from . import table1
    from .common import store_result
    if args.iterations < 1 or not args.tolerance > 0:
        print("pfsph: error: --iterations must be >= 1 and --tolerance > 0 deg", file=sys.stderr)
        return 2
    stored = load_result(args.source, args.results)
    if stored is None:
        print(f"pfsph: error: no stored Table I study (results/{args.source}.json); run "
              f"'pfsph study table1 --name {args.source}' first", file=sys.stderr)
        return 2
    name = f"contact_angle_{args.target:g}deg" + ("" if args.source == "table1" else f"_{args.source}")
    curve = [r for r in stored["rows"] if r["theta"] is not None]
    gaps = tuple(args.gaps) if args.gaps else tuple(stored.get("gaps_in_spacings") or (2,))
    if min(gaps) < 0 or len(set(gaps)) != len(gaps):
        print("pfsph: error: --gaps must be distinct whole numbers of spacings >= 0", file=sys.stderr)
        return 2
    history = []
    earlier = load_result(name, args.results)
    if (earlier is not None and _same_setting(earlier, stored)
            and tuple(earlier.get("gaps_in_spacings") or (2,)) == gaps):
        history = [tuple(p) for p in earlier.get("calibration_history", [])] or [
            (earlier["rows"][0]["solid_fluid_strength"], earlier["rows"][0]["theta"])]
        history = [(s, t) for s, t in history if t is not None]

    def points():
        return curve + [{"solid_fluid_strength": s, "theta": t} for s, t in history]
    try:
        strength = invert_angle(points(), args.target)
    except ValueError as exc:
        print(f"pfsph: error: {exc}", file=sys.stderr)
        return 2
    sff = stored.get("fluid_fluid_strength")
    print(f"s_sf = {strength:.4g} N for theta_0 = {args.target:g} deg (interpolated from the "
          f"stored Table I study '{args.source}' at dx = {stored['lattice_spacing']:g} m"
          + (f", s_ff = {sff:.4g} N" if sff is not None else "")
          + (f", and {len(history)} earlier verification run(s) stored as {name}" if history else "")
          + ")")
    if args.no_verify:
        return 0
    best = nearest_step(history, args.target)
    if best is not None and abs(best[1] - args.target) <= args.tolerance:
        print(f"a stored verification run is within {args.tolerance:g} deg already: s_sf = "
              f"{best[0]:.4g} N gives {best[1]:.2f} deg")
        return 0
    for it in range(1, args.iterations + 1):
        if any(abs(strength - s) <= 1e-6 * s for s, _ in history):
            print(f"pfsph: error: the next strength {strength:.4g} N was measured already; the "
                  "curve is too noisy here to go on", file=sys.stderr)
            return 1
        result = table1.run_study(Path(args.out), strengths=(strength,), gaps=gaps,
                                  **_model_of(stored),
                                  placement=stored.get("placement", "contact"),
                                  lattice_spacing=stored["lattice_spacing"], workers=args.workers,
                                  scheduler=args.scheduler, progress=not args.quiet,
                                  results_dir=args.results, fluid_fluid_strength=sff, name=name)
        theta = result["rows"][0]["theta"]
        if theta is None:
            print("pfsph: error: the verification run failed (see its meta.json in "
                  f"{args.out}/runs)", file=sys.stderr)
            return 1
        history.append((strength, theta))
        record = {k: v for k, v in result.items()
                  if k not in ("study", "pfsph_version", "git_commit", "date", "stored_as")}
        record["calibration_history"] = [list(p) for p in history]
        store_result(name, record, args.results)
        print(f"verification run {it}: theta_0 = {theta:.2f} deg at s_sf = {strength:.4g} N "
              f"(target {args.target:g} deg, difference {theta - args.target:+.2f} deg)")
        if abs(theta - args.target) <= args.tolerance:
            return 0
        try:
            strength = invert_angle(points(), args.target)
        except ValueError as exc:     # cannot happen while the curve brackets the target
            print(f"pfsph: error: {exc}", file=sys.stderr)
            return 1
    print(f"not converged within {args.tolerance:g} deg after {args.iterations} run(s); "
          f"next guess s_sf = {strength:.4g} N (run the command again to go on)")
    return 0 if args.iterations == 1 else 1
