"""Figures of the rough-surface studies: Fig. 12 (theta_eff against lambda), Fig. 13
(epsilon_eff against lambda), Fig. 17-18 (Delta P against R_eq with p_c, one panel per
grade).  Marker fill follows the paper: filled Cassie, open Wenzel, plus / cross
Cassie-Wenzel."""
from __future__ import annotations

from pathlib import Path

from .common import new_figure, save_figure
from .rough_paper import PAPER_TABLE2, PAPER_TABLE3
from .rough_tables import paper_table3_state


def _marker(ax, x, y, state, colour, shape, label=None):
    if state == "Cassie-Wenzel":
        ax.plot([x], [y], "+" if shape == "o" else "x", color=colour, ms=9, mew=2, label=label)
    else:
        ax.plot([x], [y], shape, color=colour, ms=7, label=label,
                mfc="none" if state != "Cassie" else colour)


def plot_fig12(result, png) -> Path:
    """Fig. 12: theta_eff^x (x direction) and theta_eff^z against lambda, four panels:
    hydrophobic / hydrophilic x rectangular kinds / sinusoidal kinds; pfsph in colour,
    the paper in grey."""
    fig = new_figure(11, 8)
    panels = [("hydrophobic", "rectangular"), ("hydrophilic", "rectangular"),
              ("hydrophobic", "sinusoidal"), ("hydrophilic", "sinusoidal")]
    for k, (wett, family) in enumerate(panels):
        ax = fig.add_subplot(2, 2, k + 1)
        for r in result["rows"]:
            if r["wettability"] != wett or family not in r["surface"]:
                continue
            dual = r["surface"].startswith("dual")
            for axis, colour in (("x", "tab:blue"), ("z", "tab:red")):
                shape = "s" if dual else "o"
                if r[f"theta_{axis}"] is not None:
                    _marker(ax, r["roughness_ratio"], r[f"theta_{axis}"], r["state"], colour, shape)
                _marker(ax, r["roughness_ratio"], r[f"paper_theta_{axis}"], r["paper_state"], "0.6", shape)
        ax.set_title(f"{wett}, {family} (squares dual); blue x, red z, grey paper", fontsize=9)
        ax.set_xlabel("lambda")
        ax.set_ylabel("theta_eff [deg]")
    return save_figure(fig, png)


def plot_fig13(result, png) -> Path:
    """Fig. 13: epsilon_eff = |theta_x - theta_z| against lambda (red hydrophilic, blue
    hydrophobic, squares rectangular, circles sinusoidal, filled dual)."""
    fig = new_figure(6, 4.5)
    ax = fig.add_subplot()
    for r in result["rows"]:
        colour = "tab:red" if r["wettability"] == "hydrophilic" else "tab:blue"
        shape = "s" if "rectangular" in r["surface"] else "o"
        fill = colour if r["surface"].startswith("dual") else "none"
        if r["theta_x"] is not None:
            ax.plot([r["roughness_ratio"]], [abs(r["theta_x"] - r["theta_z"])], shape, color=colour,
                    mfc=fill, ms=7)
        ax.plot([r["roughness_ratio"]], [abs(r["paper_theta_x"] - r["paper_theta_z"])], shape,
                color="0.6", mfc="0.6" if fill != "none" else "none", ms=5)
    ax.set_xlabel("lambda")
    ax.set_ylabel("epsilon_eff [deg]")
    ax.set_title("pfsph in colour, paper in grey", fontsize=9)
    return save_figure(fig, png)


def plot_transition(result, png) -> Path:
    """Fig. 17-18 (see :func:`transition_figure`) written to ``png``."""
    return save_figure(transition_figure(result), png)


def transition_figure(result):
    """Fig. 17-18: Delta P = 2 sigma / R_eq of every droplet against R_eq, with the
    critical pressure p_c (Eq. 30) of its grade (line) and the +-30 Pa band.  One panel
    per grade, since the three grades share the radii and so Delta P; filled Cassie,
    open Wenzel, plus Cassie-Wenzel, each droplet labelled with its wet fraction phi;
    the paper's droplets and p_c in grey."""
    colours = {"fine": "tab:blue", "medium": "tab:orange", "coarse": "tab:green"}
    by_grade = {g: [r for r in result["rows"] if r.get("grade", "fine") == g and r.get("laplace_pressure")]
                for g in colours}
    by_grade = {g: rows for g, rows in by_grade.items() if rows}
    fig = new_figure(4 * max(len(by_grade), 1), 4.8)
    axes = fig.subplots(1, max(len(by_grade), 1), sharey=True, squeeze=False)[0]
    for ax, (grade, rows) in zip(axes, by_grade.items()):
        colour = colours[grade]
        pc = rows[0]["critical_pressure"]
        ax.axhline(pc, color=colour, lw=1, label=f"p_c = {pc:.0f} Pa")
        ax.axhspan(pc - 30, pc + 30, color=colour, alpha=0.1, label="p_c +- 30 Pa")
        # the paper: its droplets (R_eq, Delta P) with the states SPEC.md S5 gives
        # (squares; a dot where the paper does not say) and its p_c (dashed)
        paper_pc = PAPER_TABLE3["p_c"][grade]
        ax.axhline(paper_pc, color="grey", lw=1, ls="--", label=f"paper p_c = {paper_pc:.0f} Pa")
        for req, dp in zip(PAPER_TABLE3["req_mm"], PAPER_TABLE3["delta_p"]):
            state = paper_table3_state(grade, req)
            if state is None:
                ax.plot([req], [dp], ".", color="grey", ms=5)
            else:
                _marker(ax, req, dp, state, "grey", "s")
        for r in rows:
            x, y = r["equivalent_radius"] * 1e3, r["laplace_pressure"]
            _marker(ax, x, y, r["state"], colour, "o")
            if r.get("wet_fraction") is not None:
                ax.annotate(f"{r['wet_fraction']:.2f}", (x, y), xytext=(6, 4),
                            textcoords="offset points", fontsize=7)
        ax.set_xlim(0.35, 1.65)
        ax.set_xticks([0.4, 0.6, 0.8, 1.0, 1.2, 1.4, 1.6])
        ax.set_xlabel("R_eq [mm]")
        ax.set_title(grade, fontsize=9)
        ax.legend(fontsize=7, loc="upper right")
    axes[0].set_ylabel("Delta P = 2 sigma / R_eq [Pa]")
    fig.suptitle("filled Cassie, open Wenzel, + Cassie-Wenzel (label: wet fraction phi); colour: "
                 "pfsph, grey squares: the paper (states of SPEC.md S5; dot: not stated)", fontsize=8)
    return fig


def has_bar_contact_lines(result) -> bool:
    """A Table II result with rows that record the x contact line on the bars."""
    return any(r.get("contact_line_x_plus") is not None and r["surface"].startswith("rectangular")
               for r in result.get("rows", ()))


def plot_bar_pinning(results, png) -> Path:
    """:func:`bar_pinning_figure` written to ``png``."""
    return save_figure(bar_pinning_figure(results), png)


def bar_pinning_figure(results):
    """theta_eff^x on the bars against the half-width of the x contact line
    ((contact_line_x_plus - contact_line_x_minus) / 2, :mod:`pfsph.measure.pinning`),
    for every bar row of the given Table II results; one panel per wettability,
    colour by grade, circles centred over a bar, triangles over a groove, filled
    where both x ends stand at a bar's outer edge; the paper's theta_eff^x of each
    grade as a dashed line (its footprints are not known)."""
    colours = {"fine": "tab:blue", "medium": "tab:orange", "coarse": "tab:green"}
    fig = new_figure(10, 4.5)
    axes = fig.subplots(1, 2, sharey=True)
    for ax, wett in zip(axes, ("hydrophobic", "hydrophilic")):
        for grade, colour in colours.items():
            paper = PAPER_TABLE2[f"rectangular_{grade}"][0 if wett == "hydrophobic" else 1][0]
            ax.axhline(paper, color=colour, ls="--", lw=1, label=f"paper, {grade}")
        for result in results:
            shape = "^" if result.get("over", "block") == "pit" else "o"
            for r in result["rows"]:
                if (r["wettability"] != wett or not r["surface"].startswith("rectangular")
                        or r.get("contact_line_x_plus") is None or r.get("contact_line_x_minus") is None
                        or r["theta_x"] is None):
                    continue
                colour = colours[r["surface"].rsplit("_", 1)[1]]
                half = 0.5 * (r["contact_line_x_plus"] - r["contact_line_x_minus"]) * 1e3
                ax.plot([half], [r["theta_x"]], shape, color=colour, ms=8,
                        mfc=colour if r.get("pinned_x") == 2 else "none")
        ax.set_xlabel("half-width of the x contact line [mm]")
        ax.set_title(f"{wett} bars: o over a bar, ^ over a groove; filled: both ends at an edge",
                     fontsize=8)
        ax.legend(fontsize=7)
    axes[0].set_ylabel("theta_eff^x [deg]")
    return fig
