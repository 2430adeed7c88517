"""Quick-look PNG rendering of particle snapshots (no display needed).

:func:`render_snapshot_png` draws a ``.vtu`` snapshot written by
:func:`pfsph.io.vtk.write_snapshot` as two panels:

(a) side view -- every particle projected onto the x-y plane (y vertical), solid
    particles grey, fluid particles coloured by their speed |v| [m/s];
(b) cross-section -- only particles in the slab |z - z_c| < w/2 around the z of the
    fluid centre of mass, fluid coloured by density [kg/m^3], solid grey.

Particles are drawn back to front (increasing z, viewer on the +z side) so that, e.g.,
pillars of a rough surface in front of the droplet hide the fluid behind them.  Marker
sizes follow the particle spacing on screen, so small (~10^3 particles) and large
(~10^5 particles) cases both look like continuous bodies without blotting.

The figure is built with matplotlib's Agg canvas directly (pyplot is not used, so no
display or global backend change is involved) and written atomically.
"""
from __future__ import annotations

import io
import os

import numpy as np
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.cm import ScalarMappable
from matplotlib.colors import Normalize, to_rgba
from matplotlib.figure import Figure
from scipy.spatial import cKDTree

from pfsph.io.atomic import atomic_write_bytes
from pfsph.io.vtk import Snapshot, read_snapshot

__all__ = ["render_snapshot_png", "median_neighbour_spacing"]

#: Value of the "kind" field marking fluid particles (1 = solid).
FLUID_KIND = 0
#: Colour of solid (wall) particles.
SOLID_COLOUR = "0.62"
#: Colour of fluid particles when the colouring field is missing.
PLAIN_FLUID_COLOUR = "tab:blue"
#: Metres -> millimetres.
MM_PER_M = 1.0e3
#: Output resolution [dots per inch]; figure width, nominal panel width and margins [inch].
FIGURE_DPI = 110
FIGURE_WIDTH_INCH = 13.0
PANEL_WIDTH_INCH = 4.9
MARGIN_BOTTOM_INCH, MARGIN_TOP_INCH = 0.6, 0.9
#: Gap between a panel and its colour bar, and colour-bar width [figure fraction].
COLORBAR_GAP, COLORBAR_WIDTH = 0.008, 0.012
#: Bounds of the scatter marker area [points^2].
MIN_MARKER_AREA, MAX_MARKER_AREA = 0.05, 60.0


def median_neighbour_spacing(positions: np.ndarray) -> float:
    """Median distance [m] from each particle to its nearest neighbour (k=2 KD-tree query).

    Falls back to a tenth of the bounding-box diagonal (or 1 mm) for fewer than two
    distinct particles.
    """
    points = np.asarray(positions, dtype=float)
    if points.shape[0] >= 2:
        distances, _ = cKDTree(points).query(points, k=2)
        spacing = float(np.median(distances[:, 1]))
        if spacing > 0.0 and np.isfinite(spacing):
            return spacing
    if points.shape[0] >= 1:
        diagonal = float(np.linalg.norm(np.ptp(points, axis=0)))
        if diagonal > 0.0:
            return 0.1 * diagonal
    return 1.0e-3


def _fit_axes(axes: Axes, x_limits, y_limits, figure: Figure) -> tuple[Axes, float]:
    """Set equal-aspect limits and add a colour-bar axes just right of ``axes``.

    Returns the colour-bar axes and the drawing scale [points per mm].
    """
    axes.set_xlim(*x_limits)
    axes.set_ylim(*y_limits)
    axes.set_aspect("equal", adjustable="box")
    axes.apply_aspect()
    box = axes.get_position()
    colorbar_axes = figure.add_axes([box.x1 + COLORBAR_GAP, box.y0, COLORBAR_WIDTH, box.height])
    width_points = box.width * figure.get_figwidth() * 72.0
    return colorbar_axes, width_points / (x_limits[1] - x_limits[0])


def _figure_for_domain(x_range: float, y_range: float) -> Figure:
    """Figure whose height fits two side-by-side equal-aspect panels of the domain."""
    aspect = y_range / x_range if x_range > 0.0 else 1.0
    panel_height = float(np.clip(PANEL_WIDTH_INCH * aspect, 2.0, 7.0))
    height = panel_height + MARGIN_BOTTOM_INCH + MARGIN_TOP_INCH
    figure = Figure(figsize=(FIGURE_WIDTH_INCH, height), dpi=FIGURE_DPI)
    FigureCanvasAgg(figure)
    figure.subplots_adjust(left=0.06, right=0.91, wspace=0.42,
                           bottom=MARGIN_BOTTOM_INCH / height, top=1.0 - MARGIN_TOP_INCH / height)
    return figure


def _scatter_back_to_front(axes: Axes, positions_mm: np.ndarray, colours: np.ndarray,
                           marker_area: float) -> None:
    """Scatter x-y of the particles, drawn in order of increasing z."""
    order = np.argsort(positions_mm[:, 2], kind="stable")
    axes.scatter(positions_mm[order, 0], positions_mm[order, 1], c=colours[order],
                 s=marker_area, marker="o", linewidths=0.0, rasterized=True)


def _particle_colours(is_fluid: np.ndarray, values: np.ndarray | None, mappable) -> np.ndarray:
    """RGBA colours: solids grey, fluid from ``values`` through ``mappable`` (or plain)."""
    colours = np.empty((is_fluid.size, 4))
    colours[:] = to_rgba(SOLID_COLOUR)
    if values is None:
        colours[is_fluid] = to_rgba(PLAIN_FLUID_COLOUR)
    else:
        colours[is_fluid] = mappable.to_rgba(values[is_fluid])
    return colours


def _colour_scale(values: np.ndarray | None, cmap: str, lower: float | None = None):
    """ScalarMappable spanning the fluid ``values`` (lower bound fixed when given)."""
    if values is None or values.size == 0:
        return None
    low = float(np.min(values)) if lower is None else lower
    high = float(np.max(values))
    if not high > low:  # constant field: give the colour bar a non-empty range
        pad = max(abs(high), 1.0) * 1.0e-6
        low, high = low - pad, high + pad
    return ScalarMappable(norm=Normalize(vmin=low, vmax=high), cmap=cmap)


def _draw_colorbar(figure: Figure, colorbar_axes: Axes, mappable, label: str) -> None:
    """Colour bar into ``colorbar_axes``, or hide the axes when there is nothing to show."""
    if mappable is None:
        colorbar_axes.set_visible(False)
        return
    figure.colorbar(mappable, cax=colorbar_axes, label=label)


def render_snapshot_png(
    snapshot_path: str | os.PathLike,
    png_path: str | os.PathLike,
    title: str | None = None,
    slab_width: float | None = None,
) -> dict:
    """Render a ``.vtu`` snapshot to a two-panel PNG (side view + cross-section).

    Parameters
    ----------
    snapshot_path:
        Snapshot written by :func:`pfsph.io.vtk.write_snapshot`.  Uses the fields
        "kind" (0 fluid, 1 solid; all fluid if absent), "velocity" (n, 3) [m/s] and
        "density" [kg/m^3]; missing colour fields give plain-coloured fluid.  A "mass"
        field, if present, weights the fluid centre of mass (equal masses otherwise).
    png_path:
        Output PNG file (written atomically).
    title:
        Optional text placed before "step ..., t = ... ms" in the figure title.
    slab_width:
        Thickness w [m] of the cross-section slab; default: median nearest-neighbour
        spacing of the fluid particles.

    Returns
    -------
    dict
        ``z_c`` [m], ``slab_width`` [m], ``particle_spacing`` [m], ``marker_area``
        [points^2], ``time`` [s], ``step`` and the counts ``n_particles``, ``n_fluid``,
        ``n_solid``, ``n_section``, ``n_section_fluid``, ``n_section_solid``.
    """
    snapshot = snapshot_path if isinstance(snapshot_path, Snapshot) else read_snapshot(snapshot_path)
    positions = snapshot.positions
    particle_count = positions.shape[0]
    kind = snapshot.fields.get("kind")
    is_fluid = np.ones(particle_count, bool) if kind is None else (np.asarray(kind) == FLUID_KIND)
    fluid_positions = positions[is_fluid]
    reference_positions = fluid_positions if fluid_positions.shape[0] else positions

    spacing = median_neighbour_spacing(reference_positions)
    if slab_width is None:
        slab_width = spacing
    slab_width = float(slab_width)
    if not (slab_width > 0.0 and np.isfinite(slab_width)):
        raise ValueError(f"slab_width must be positive and finite, got {slab_width}")

    if fluid_positions.shape[0]:
        masses = snapshot.fields.get("mass")
        weights = None if masses is None else np.asarray(masses, dtype=float)[is_fluid]
        z_centre = float(np.average(fluid_positions[:, 2], weights=weights))
    elif particle_count:
        z_centre = float(np.mean(positions[:, 2]))
    else:
        z_centre = 0.0
    if particle_count:
        # centre the slab on the particle layer nearest the centre of mass (a centre
        # half-way between two lattice layers would leave the slab empty)
        z_centre = float(positions[np.argmin(np.abs(positions[:, 2] - z_centre)), 2])
    in_section = np.abs(positions[:, 2] - z_centre) < 0.5 * slab_width

    velocity = snapshot.fields.get("velocity")
    speed = None
    if velocity is not None and np.ndim(velocity) == 2:
        speed = np.linalg.norm(np.asarray(velocity, dtype=float), axis=1)
    density = snapshot.fields.get("density")
    density = None if density is None else np.asarray(density, dtype=float)

    positions_mm = positions * MM_PER_M
    margin_mm = spacing * MM_PER_M
    if particle_count:
        low, high = positions_mm.min(axis=0) - margin_mm, positions_mm.max(axis=0) + margin_mm
    else:
        low, high = -np.ones(3), np.ones(3)
    x_limits, y_limits = (low[0], high[0]), (low[1], high[1])

    # ---- figure layout: [side view | bar]   [cross-section | bar]
    figure = _figure_for_domain(high[0] - low[0], high[1] - low[1])
    side_axes, section_axes = figure.subplots(1, 2)
    side_bar, side_scale = _fit_axes(side_axes, x_limits, y_limits, figure)
    section_bar, section_scale = _fit_axes(section_axes, x_limits, y_limits, figure)
    points_per_mm = min(side_scale, section_scale)
    marker_diameter = 1.1 * spacing * MM_PER_M * points_per_mm
    marker_area = float(np.clip(marker_diameter ** 2, MIN_MARKER_AREA, MAX_MARKER_AREA))

    # ---- (a) side view, fluid coloured by speed
    speed_scale = _colour_scale(None if speed is None else speed[is_fluid], "viridis", lower=0.0)
    _scatter_back_to_front(side_axes, positions_mm,
                           _particle_colours(is_fluid, speed, speed_scale), marker_area)
    _draw_colorbar(figure, side_bar, speed_scale, "|velocity| [m/s]")
    side_axes.set_title("(a) side view: all particles projected on x–y")

    # ---- (b) cross-section, fluid coloured by density
    section_fluid = is_fluid & in_section
    density_scale = _colour_scale(None if density is None else density[section_fluid], "plasma")
    section_colours = _particle_colours(is_fluid[in_section],
                                        None if density is None else density[in_section],
                                        density_scale)
    _scatter_back_to_front(section_axes, positions_mm[in_section], section_colours, marker_area)
    _draw_colorbar(figure, section_bar, density_scale, "density [kg/m³]")
    decimals = max(0, 1 - int(np.floor(np.log10(spacing * MM_PER_M))))
    section_axes.set_title(f"(b) cross-section |z − z_c| < {0.5 * slab_width * MM_PER_M:.3g} mm,"
                           f" z_c = {round(z_centre * MM_PER_M, decimals) + 0.0:.{decimals}f} mm")

    for axes in (side_axes, section_axes):
        axes.set_xlabel("x [mm]")
        axes.set_ylabel("y [mm]")
    heading = f"step {snapshot.step}, t = {snapshot.time * 1.0e3:.4g} ms"
    figure.suptitle(heading if not title else f"{title} — {heading}")

    buffer = io.BytesIO()
    figure.savefig(buffer, format="png", dpi=FIGURE_DPI)
    atomic_write_bytes(png_path, buffer.getvalue())

    section_count = int(np.count_nonzero(in_section))
    section_fluid_count = int(np.count_nonzero(section_fluid))
    fluid_count = int(np.count_nonzero(is_fluid))
    return {
        "z_c": z_centre,
        "slab_width": slab_width,
        "particle_spacing": spacing,
        "marker_area": marker_area,
        "time": snapshot.time,
        "step": snapshot.step,
        "n_particles": int(particle_count),
        "n_fluid": fluid_count,
        "n_solid": int(particle_count) - fluid_count,
        "n_section": section_count,
        "n_section_fluid": section_fluid_count,
        "n_section_solid": section_count - section_fluid_count,
    }


def render_case_png(case_path: str | os.PathLike, png_path: str | os.PathLike) -> dict:
    """Draw a case's initial particles (its geometry: droplet, plate or roughness) the
    same way as a snapshot; nothing is run."""
    from .case import load_case
    from .particles import build_particles
    case = load_case(case_path)
    ps = build_particles(case)
    positions = np.concatenate([ps.fluid_positions, ps.solid_positions])
    kind = np.concatenate([np.zeros(ps.n_fluid, np.int32), np.ones(ps.n_solid, np.int32)])
    snap = Snapshot(positions, {"kind": kind}, 0.0, 0)
    return render_snapshot_png(snap, png_path, title=f"case {case.name} (initial particles)")
