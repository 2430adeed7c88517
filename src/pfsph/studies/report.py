"""``pfsph report``: one Markdown page with every stored study beside the paper's
numbers, and its figures (drawn from the stored results, nothing is rerun)."""
from __future__ import annotations

import os
from pathlib import Path

from .common import DEFAULT_RESULTS_DIR, load_result, model_label, solid_density_label, solid_density_of


def _model_clause(r) -> str:
    """'kernel K ..., gamma = G, ' for a study run with another model than the paper's."""
    label = model_label(r)
    return label[2:] + ", " if label else ""


def _surface_tension_section(r, fig_dir) -> list[str]:
    from .surface_tension import plot_study
    png = plot_study(r, fig_dir / f"{r['study']}.png")
    dev = (r["sigma"] / r["paper_sigma"] - 1) * 100
    lines = [f"## Surface tension (Fig. 1) — `{r['study']}`", "",
             f"dx = {r['lattice_spacing']:g} m, s_ff = {r['fluid_fluid_strength']:g} N, "
             + _model_clause(r)
             + f"commit `{(r.get('git_commit') or 'unknown')[:10]}`, {r['date']}, "
             f"wall time of the runs {r.get('run_wall_time_s', r['study_wall_time_s']):.0f} s "
             "(2 cores).", "",
             "| R0 (mm) | R_eq (mm) | P_T (Pa) | std (Pa) | mean ρ (kg/m³) |",
             "|---|---|---|---|---|"]
    for p in r["points"]:
        lines.append(f"| {p['radius'] * 1e3:.2f} | {p['equivalent_radius'] * 1e3:.4f} | "
                     f"{p['pressure']:.1f} | {p['pressure_std']:.1f} | {p['mean_density']:.0f} |")
    lines += ["", f"**σ = {r['sigma'] * 1e3:.2f} ± {r['sigma_se'] * 1e3:.2f} mN/m** "
              f"(paper {r['paper_sigma'] * 1e3:.2f} mN/m, {dev:+.1f} %); intercept "
              f"{r['intercept']:.1f} ± {r['intercept_se']:.1f} Pa.", ""]
    if "sigma_energy" in r:
        lines += [f"Energy route (the droplets' surface excess energy per area, "
                  f"`pfsph.measure.energy`): σ = {r['sigma_energy'] * 1e3:.2f} mN/m (spread "
                  f"{r['sigma_energy_spread'] * 1e3:.2f} over the droplets)."
                  + (f"  Interior pressure (within R_eq − 2h): σ = {r['sigma_interior'] * 1e3:.2f} ± "
                     f"{r['sigma_se_interior'] * 1e3:.2f} mN/m, intercept "
                     f"{r['intercept_interior']:.1f} Pa." if "sigma_interior" in r else ""), ""]
    lines += [f"![Fig. 1]({png.relative_to(fig_dir.parent)})", ""]
    return lines


def _film_section(r, fig_dir) -> list[str]:
    from . import film
    return _text_section(f"Surface tension of planar films (energy route, Kirkwood-Buff; not in the "
                         f"paper) — `{r['study']}`",
                         film.format_study(r) + f"\ncommit `{(r.get('git_commit') or 'unknown')[:10]}`, "
                         f"{r['date']}", [], fig_dir)


def _table1_section(r, fig_dir, results_dir=DEFAULT_RESULTS_DIR) -> list[str]:
    from .table1 import plot_angles
    png = plot_angles(r, fig_dir / f"{r['study']}.png")
    sff = r.get("fluid_fluid_strength")
    lines = [f"## Contact angle on a smooth plate (Table I, Fig. 3) — `{r['study']}`", "",
             f"dx = {r['lattice_spacing']:g} m, "
             + (f"s_ff = {sff:.4g} N, " if sff is not None else "s_ff = 3.5e-6 N (the paper's), ")
             + ("brought in damped (`--placement slow`) from gaps" if r.get("placement") == "slow"
                else "release gaps")
             + f" {r['gaps_in_spacings']} × dx, "
             + ("" if solid_density_of(r) == "summation"
                else f"solid density {solid_density_label(r)}, ")
             + _model_clause(r)
             + f"commit `{(r.get('git_commit') or 'unknown')[:10]}`, {r['date']}, "
             f"wall time of the runs "
             f"{sum(w or 0.0 for row in r['rows'] for w in row['wall_times']):.0f} s (2 cores).", "",
             "| s_sf (N) | θ0 pfsph (°) | SE | ε pfsph | θ0 paper | ε paper | Δθ | runs | static |",
             "|---|---|---|---|---|---|---|---|---|"]
    for row in r["rows"]:
        if row["theta"] is None:
            lines.append(f"| {row['solid_fluid_strength']:g} | failed | | | | | | 0 | |")
            continue
        se = "" if row["theta_se"] != row["theta_se"] else f"{row['theta_se']:.2f}"
        paper = row["paper_theta"]
        diff = f"{row['theta'] - paper:+.1f}" if paper is not None else ""
        static = sum(bool(x) for x in row["equilibrium_reached"])
        lines.append(f"| {row['solid_fluid_strength']:g} | {row['theta']:.1f} | {se} | "
                     f"{row['epsilon']:.1f} | {paper if paper is not None else ''} | "
                     f"{row['paper_epsilon'] if paper is not None else ''} | {diff} | "
                     f"{row['n_runs']} | {static}/{row['n_runs']} |")
    steps = [(st, t) for st, t in r.get("calibration_history", []) if t is not None]
    if len(steps) > 1:            # an iterated calibration (pfsph calibrate contact-angle)
        from .calibrate_cli import nearest_step
        target = float(r["study"].split("_")[2].removesuffix("deg"))
        best = nearest_step(steps, target)
        lines += ["", "Calibration steps (s_sf → θ0): "
                  + ", ".join(f"{st:.4g} N → {t:.2f}°" for st, t in steps)
                  + f"; the rough studies take {best[0]:.4g} N ({best[1]:.2f}°), the step "
                  f"nearest {target:g}°; the table shows the last step."]
    lines += ["", f"![Fig. 3]({png.relative_to(fig_dir.parent)})", ""]
    if r["study"].startswith("table1"):
        prefix = "fig2" if r["study"] == "table1" else f"fig2_{r['study']}"
        for fig2 in sorted(Path(results_dir, "figures").glob(f"{prefix}_ssf*.png")):
            rel = os.path.relpath(fig2.resolve(), fig_dir.parent.resolve())
            lines += [f"Fig. 2 analogue (s_sf = {fig2.stem[len(prefix) + 4:]} N): the centre-plane "
                      "cross-sections with the fitted circles", "", f"![Fig. 2]({rel})", ""]
    return lines


def _text_section(title, text, figures, fig_dir) -> list[str]:
    lines = [f"## {title}", "", "```", text, "```", ""]
    for caption, png in figures:
        lines += [f"![{caption}]({os.path.relpath(Path(png).resolve(), fig_dir.parent.resolve())})", ""]
    return lines


def _rough_section(r, fig_dir) -> list[str]:
    from . import resolution, rough_figures, rough_tables
    name = r["study"]
    # the printed tables end with their wall time (rough_tables.wall_time_line)
    head = (f"commit `{(r.get('git_commit') or 'unknown')[:10]}`, {r['date']}; the runs' wall "
            "times are summed, each run on the 2-core machine")
    if name.startswith("table2"):
        figs = [("Fig. 12", rough_figures.plot_fig12(r, fig_dir / f"fig12_{name}.png")),
                ("Fig. 13", rough_figures.plot_fig13(r, fig_dir / f"fig13_{name}.png"))]
        return _text_section(f"Rough surfaces (Table II, Fig. 12-13) — `{name}`",
                             rough_tables.format_table2(r) + "\n" + head, figs, fig_dir)
    if name.startswith("table3"):
        figs = [("Fig. 17-18", rough_figures.plot_transition(r, fig_dir / f"fig17_18_{name}.png"))]
        return _text_section(f"Cassie-Wenzel transition (Table III, Fig. 17-18) — `{name}`",
                             rough_tables.format_table3(r) + "\n" + head, figs, fig_dir)
    if name.startswith("table4"):
        return _text_section(f"Initial conditions (Table IV) — `{name}`",
                             rough_tables.format_table4(r) + "\n" + head, [], fig_dir)
    return _text_section(f"Resolution (Fig. 14) — `{name}`", resolution.format_resolution(r) + "\n" + head,
                         [], fig_dir)


def _tanner_section(r, fig_dir) -> list[str]:
    from . import tanner
    png = tanner.plot_study(r, fig_dir / f"fig4_{r['study']}.png")
    return _text_section(f"Tanner spreading (Fig. 4) — `{r['study']}`",
                         tanner.format_study(r) + f"\ncommit `{(r.get('git_commit') or 'unknown')[:10]}`, "
                         f"{r['date']}", [("Fig. 4", png)], fig_dir)


def _cox_voinov_section(r, fig_dir) -> list[str]:
    from . import cox_voinov
    png = cox_voinov.plot_study(r, fig_dir / f"fig5_{r['study']}.png")
    return _text_section(f"Cox-Voinov plate withdrawal (Fig. 5) — `{r['study']}`",
                         cox_voinov.format_study(r) + f"\ncommit `{(r.get('git_commit') or 'unknown')[:10]}`, "
                         f"{r['date']}", [("Fig. 5", png)], fig_dir)


def _threshold_section(r, fig_dir) -> list[str]:
    from . import threshold
    png = threshold.plot_threshold(r, fig_dir / f"{r['study']}.png")
    return _text_section(f"Static Cassie-Wenzel threshold, flow stopped (not in the paper) — `{r['study']}`",
                         threshold.format_threshold(r) + f"\ncommit `{(r.get('git_commit') or 'unknown')[:10]}`, "
                         f"{r['date']}", [("Delta P / p_c by outcome", png)], fig_dir)


def _hysteresis_section(r, fig_dir) -> list[str]:
    from . import hysteresis
    png = hysteresis.plot_study(r, fig_dir / f"{r['study']}.png")
    return _text_section(f"Contact-angle hysteresis on the smooth plate (not in the paper) — `{r['study']}`",
                         hysteresis.format_study(r) + f"\ncommit `{(r.get('git_commit') or 'unknown')[:10]}`, "
                         f"{r['date']}", [("static angle by path", png)], fig_dir)


def _intrusion_section(r, fig_dir) -> list[str]:
    from . import intrusion_cli as intrusion
    png = intrusion.plot_study(r, fig_dir / f"{r['study']}.png")
    return _text_section(f"Capillary intrusion under a set pressure (not in the paper) — `{r['study']}`",
                         intrusion.format_study(r) + f"\ncommit `{(r.get('git_commit') or 'unknown')[:10]}`, "
                         f"{r['date']}", [("depth in the pits against the meniscus pressure / p_c", png)], fig_dir)


def _edge_section(r, fig_dir) -> list[str]:
    from . import edge
    png = edge.plot_study(r, fig_dir / f"{r['study']}.png")
    return _text_section(f"The block edge's wettability, mean-field estimate (not in the paper) — `{r['study']}`",
                         edge.format_study(r) + f"\ncommit `{(r.get('git_commit') or 'unknown')[:10]}`, "
                         f"{r['date']}", [("solid seen at the edge's sites", png)], fig_dir)


SECTIONS = (("surface_tension", _surface_tension_section),
            ("surface_tension_before_calibration", _surface_tension_section),
            ("table1", _table1_section),
            ("table1_heights", _table1_section),
            ("table1_calibrated_sff", _table1_section))
LATER = (("table2*", _rough_section), ("table3*", _rough_section), ("table4*", _rough_section),
         ("resolution*", _rough_section), ("tanner*", _tanner_section),
         ("cox_voinov*", _cox_voinov_section), ("static_threshold*", _threshold_section),
         ("hysteresis*", _hysteresis_section), ("intrusion*", _intrusion_section), ("edge_*", _edge_section))


def write_report(path="report/REPORT.md", results_dir=None) -> Path:
    path = Path(path)
    fig_dir = path.parent / "figures"
    fig_dir.mkdir(parents=True, exist_ok=True)
    results_dir = Path(results_dir) if results_dir is not None else DEFAULT_RESULTS_DIR
    lines = ["# pfsph against Shigorina, Kordilla & Tartakovsky, PRE 96, 033115 (2017)", "",
             f"Generated by `pfsph report` from the stored results in `{results_dir}/`.", ""]
    found = 0
    for name, section in SECTIONS:
        r = load_result(name, results_dir)
        if r is not None:
            lines += (section(r, fig_dir, results_dir) if section is _table1_section
                      else section(r, fig_dir))
            found += 1
    named = {name for name, _ in SECTIONS}
    for p in sorted(results_dir.glob("table1_*.json")):     # other Table I studies
        if p.stem not in named:
            lines += _table1_section(load_result(p.stem, results_dir), fig_dir, results_dir)
            found += 1
    for p in sorted(results_dir.glob("surface_tension_*.json")):       # calibrations, other models
        if p.stem not in named:
            r = load_result(p.stem, results_dir)
            lines += (_film_section if "films" in r else _surface_tension_section)(r, fig_dir)
            found += 1
    for p in sorted(results_dir.glob("contact_angle_*deg*.json")):
        r = load_result(p.stem, results_dir)
        lines += _table1_section(r, fig_dir, results_dir)
        found += 1
    from . import rough_figures
    bars = []                      # Table II results with the x contact line on the bars
    for pattern, section in LATER:
        for p in sorted(results_dir.glob(f"{pattern}.json")):
            r = load_result(p.stem, results_dir)
            lines += section(r, fig_dir)
            found += 1
            if pattern == "table2*" and rough_figures.has_bar_contact_lines(r):
                bars.append(r)
    if bars:
        png = rough_figures.plot_bar_pinning(bars, fig_dir / "bar_pinning.png")
        lines += _text_section("Where the contact line stops on the bars (Table II, not in the paper)",
                               "theta_eff^x against the half-width of the x contact line, from the "
                               "rows of " + ", ".join(r["study"] for r in bars),
                               [("theta_x against the x footprint", png)], fig_dir)
    if not found:
        lines.append("No stored studies yet: run `pfsph calibrate surface-tension` or "
                     "`pfsph study table1`.")
    path.write_text("\n".join(lines) + "\n")
    return path
