"""How wetting a block's edge is in the model: a mean-field estimate from the lattice
(not a study of the paper; ``pfsph study edge``).

Eq. 30 balances the pressure on a pit's mouth against the contact line on the blocks'
perimeter at the flat plate's angle theta_0.  To go down a pit the contact line must
first pass the block's edge.  In PF-SPH the solid acts on the liquid only within the
support radius h (3.42 dx), so a liquid particle at a 90 deg edge has part of the
solid it would have over a flat plate.  How much less it is held there, and what angle
that is, is estimated here from the lattice alone, with nothing simulated:

1. *Site sums.*  On the lattice of a wide bar (:class:`pfsph.rough.RoughSurface`,
   ``rectangular``, 20 dx wide, 20 dx gaps, 8 dx high), the probe sites are lattice
   points next to the solid: ``flat`` (one spacing above the top, far from the edge),
   ``top_edge`` (above the top's last column), ``corner`` (diagonally off the edge),
   ``wall_top`` / ``wall_second`` (one spacing off the wall, level with the top layer /
   one layer down) and ``wall_deep`` (half-way down).  At each site: the pair energy of
   the solid-fluid force, E_sf = sum_j E(r_ij) (E = int_r^h F dr of Eq. 11), and the
   kernel sum K = sum_j W(r_ij) (Eq. 8), over the solid particles j.  ``f_pair`` and
   ``f_kernel`` are these relative to the ``flat`` site.
2. *The plate's adhesion line.*  With the reference solid density (rho_0 and P = 0 on
   every solid particle) a liquid particle i is held by the pair force and pushed off
   by the one-sided SPH pressure term -m_j P_i / rho_i^2 dW/dr (Eq. 9 with P_j = 0),
   whose energy at fixed P_i is proportional to K.  By Young-Dupre the work of adhesion
   is sigma (1 + cos theta): on the stored Table I curve 1 + cos theta_0 = a + b s_sf
   (least squares; rows with theta_0 in 10-170 deg, where the angle is not clipped by
   0 or 180 deg), b s_sf the pair force's part, a the SPH term's.
3. *The edge's angle.*  At a site, 1 + cos theta_site = b s_sf f_pair + a f_kernel
   (clipped to [0, 2]): the plate's adhesion scaled by the solid the site sees.  In
   Eq. 30 the edge then holds up to ``hold`` = cos theta_site / cos theta_0 times
   p_c (theta_0 the line's own at the calibration's s_sf), if the contact line must
   pass the site as it goes down the wall.
4. *The paper's pits* (:func:`pit_layers`, ``PITS``).  The same sums over every
   lattice site of one layer of the pits between dual-rectangular blocks, per period,
   over what the blocks' perimeter (4 l / dx columns) would hold as flat wall: the
   mouth layer, level with the tops' top layer, and the layers below it, whose walls
   the blocks' vertical edges make weaker than a flat wall too.

With the summed solid density the SPH part comes from the solid particles' own
pressures, which this estimate does not scale, so no angle is given there; instead
``solid_pressures`` lists the summed density and pressure (Eq. 13-15) of the solid
particles at the edge with the liquid on every site above the top and the pit dry:
the corner and the dry wall are under-dense, and their negative pressure pulls the
liquid over the edge.  (See *The edge's wettability* in docs/validation.md.)

An estimate: the sites are lattice points, P_i is held fixed, and Young-Dupre is used
for single sites.  It says how large the effect is, not what a droplet does.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..case import SUPPORT_RADIUS_FACTOR
from ..forces import pair_energy_curve
from ..kernels import kernel_id, kernel_value
from ..rough import RoughSurface, rough_surface_points
from .common import linear_fit, load_result, solid_density_of, store_result

#: probe sites as (column offset from the top's last column, layer offset from the top
#: layer), in lattice spacings; x > 0 is over the pit
SITES = {"flat": (-10, 1), "top_edge": (0, 1), "corner": (1, 1), "wall_top": (1, 0),
         "wall_second": (1, -1), "wall_deep": (1, -4)}
#: the bar's width and gap, its height and the extent along it, in lattice spacings
_WIDTH, _GAP, _HEIGHT, _HALF_LENGTH = 20, 20, 8, 6
#: the pits of the paper's dual-rectangular surfaces (SPEC.md S3; width l, gap d, height
#: H in m), and the fine blocks 8 dx deep (``pfsph study intrusion --pit-depth 4e-4``)
PITS = {"fine": (1.5e-4, 2e-4, 2e-4), "medium": (2e-4, 2.5e-4, 2e-4),
        "coarse": (2.5e-4, 2.5e-4, 2e-4), "fine_8dx_deep": (1.5e-4, 2e-4, 4e-4)}
#: Table I rows used for the adhesion line: 10 deg < theta_0 < 170 deg
ANGLE_RANGE = (10.0, 170.0)


@njit(cache=True)
def _kernel_values(distances, support_radius, kind):
    """W(r) (1/m^3) at each of the distances ``distances``."""
    out = np.empty(distances.size)
    for k in range(distances.size):
        out[k] = kernel_value(distances[k], support_radius, kind)
    return out


def _sums_at(sites, solid, support_radius, ratio, kind):
    """E_sf (J at s_sf = 1 N) and K (1/m^3) at each of ``sites`` (n, 3) over the solid
    particles ``solid`` within the support radius."""
    from scipy.spatial import cKDTree
    lists = cKDTree(solid).query_ball_point(sites, support_radius)
    owner = np.repeat(np.arange(len(sites)), [len(x) for x in lists])
    nb = np.fromiter((j for x in lists for j in x), dtype=np.int64, count=owner.size)
    r = np.linalg.norm(solid[nb] - sites[owner], axis=1)
    energy = np.bincount(owner, pair_energy_curve(r, support_radius, 1.0, ratio), len(sites))
    kernel = np.bincount(owner, _kernel_values(r, support_radius, kind), len(sites))
    return energy, kernel


def _edge_solid(dx):
    """Solid particles of the bar, and the x of its last column (the top is y = 0)."""
    surface = RoughSurface("rectangular", height=_HEIGHT * dx, width=_WIDTH * dx,
                           gap=_GAP * dx, centre=(0.0, 0.0), top=0.0)
    half = _WIDTH // 2
    solid = rough_surface_points(surface, (-half * dx, (half + _GAP - 1) * dx),
                                 (-_HALF_LENGTH * dx, _HALF_LENGTH * dx), 6 * dx, dx)
    return solid, (half - 1) * dx


def site_sums(dx, *, support_radius=None, ratio=24.0, kernel="wendland_c2") -> dict:
    """Per probe site: E_sf (J, at s_sf = 1 N) and K (1/m^3) of the module doc; also
    ``flat_column``: both summed over the sites 1-4 spacings above the flat plate (what
    one lattice column of a flat wall holds, the unit of :func:`pit_layers`)."""
    h = SUPPORT_RADIUS_FACTOR * dx if support_radius is None else float(support_radius)
    solid, x_edge = _edge_solid(dx)
    names = list(SITES)
    sites = np.array([[x_edge + SITES[n][0] * dx, SITES[n][1] * dx, 0.0] for n in names]
                     + [[x_edge + SITES["flat"][0] * dx, k * dx, 0.0] for k in (1, 2, 3, 4)])
    energy, ksum = _sums_at(sites, solid, h, ratio, kernel_id(kernel))
    out = {n: {"pair_energy": float(energy[i]), "kernel_sum": float(ksum[i])}
           for i, n in enumerate(names)}
    out["flat_column"] = {"pair_energy": float(energy[len(names):].sum()),
                          "kernel_sum": float(ksum[len(names):].sum())}
    return out


def pit_layers(dx, width, gap, height, *, support_radius=None, ratio=24.0,
               kernel="wendland_c2") -> list[dict]:
    """The pits between the square blocks of a dual-rectangular surface (widths in m,
    whole numbers of dx), layer by layer from the mouth (layer 0, level with the blocks'
    top layer) down: the layer's E_sf and K summed over its lattice sites in one period,
    over what the block's perimeter would hold as flat wall (4 l / dx columns of the
    flat plate, ``flat_column`` of :func:`site_sums`): ``f_pair``, ``f_kernel``.
    ``near_floor``: the pit floor lies within h of the layer (its pull is then counted
    too, and the ratio is not the wall's)."""
    h = SUPPORT_RADIUS_FACTOR * dx if support_radius is None else float(support_radius)
    n_l, n_d, n_h = (int(round(v / dx)) for v in (width, gap, height))
    period = n_l + n_d
    surface = RoughSurface("dual_rectangular", height=n_h * dx, width=n_l * dx, gap=n_d * dx,
                           centre=(0.0, 0.0), top=0.0)
    reach = period * (1 + int(math.ceil(h / (period * dx))))
    solid = rough_surface_points(surface, (-reach * dx, reach * dx), (-reach * dx, reach * dx),
                                 6 * dx, dx)
    cols = (np.arange(period) - period // 2) * dx
    gx, gz = (a.ravel() for a in np.meshgrid(cols, cols, indexing="ij"))
    column = site_sums(dx, support_radius=h, ratio=ratio, kernel=kernel)["flat_column"]
    out = []
    for layer in range(n_h):
        y = -layer * dx
        free = y > surface.surface(gx, gz) + 1e-9 * dx
        sites = np.stack([gx[free], np.full(int(free.sum()), y), gz[free]], axis=1)
        energy, ksum = _sums_at(sites, solid, h, ratio, kernel_id(kernel))
        wall = 4 * n_l
        out.append({"layer": layer, "sites": int(free.sum()),
                    "f_pair": float(energy.sum() / (wall * column["pair_energy"])),
                    "f_kernel": float(ksum.sum() / (wall * column["kernel_sum"])),
                    "near_floor": (n_h - layer) * dx < h})
    return out


def site_fractions(dx, **options) -> dict:
    """Per site: ``f_pair`` and ``f_kernel``, its E_sf and K over the flat site's."""
    sums = site_sums(dx, **options)
    flat = sums["flat"]
    return {name: {"f_pair": s["pair_energy"] / flat["pair_energy"],
                   "f_kernel": s["kernel_sum"] / flat["kernel_sum"]}
            for name, s in sums.items() if name in SITES}


def adhesion_line(rows, angle_range=ANGLE_RANGE) -> dict:
    """Fit 1 + cos theta_0 = a + b s_sf to Table I rows (``solid_fluid_strength``,
    ``theta``); ``zero_adhesion_strength`` = -a / b."""
    pts = [(r["solid_fluid_strength"], r["theta"]) for r in rows
           if r.get("theta") is not None and angle_range[0] < r["theta"] < angle_range[1]]
    if len(pts) < 2:
        raise ValueError(f"the adhesion line needs at least 2 Table I rows with theta_0 in "
                         f"{angle_range[0]:g}-{angle_range[1]:g} deg, found {len(pts)}")
    s = np.array([p[0] for p in pts])
    y = 1.0 + np.cos(np.radians([p[1] for p in pts]))
    a, b, a_se, b_se = linear_fit(s, y)
    resid = y - (a + b * s)
    return {"intercept": a, "slope": b, "intercept_se": a_se, "slope_se": b_se,
            "zero_adhesion_strength": -a / b if b else math.nan,
            "rms_residual": float(np.sqrt(np.mean(resid ** 2))), "n_rows": len(pts),
            "strengths": s.tolist(), "one_plus_cos": y.tolist()}


def site_angles(fractions, line, strength) -> dict:
    """Per site: theta_site (deg) and Eq. 30's ``hold`` = cos theta_site / cos theta_0."""
    a, b = line["intercept"], line["slope"]
    cos0 = a + b * strength - 1.0
    out = {}
    for name, f in fractions.items():
        one_plus = min(max(b * strength * f["f_pair"] + a * f["f_kernel"], 0.0), 2.0)
        cos_site = one_plus - 1.0
        out[name] = {"theta": math.degrees(math.acos(cos_site)),
                     "hold": cos_site / cos0 if cos0 else math.nan}
    return out


def solid_pressures(dx, *, support_radius=None, kernel="wendland_c2", sound_speed=4.5,
                    reference_density=1000.0, eos_exponent=3.0) -> dict:
    """Summed density (Eq. 13, fluid and solid, self included) and pressure (Eq. 14-15)
    of solid particles at the edge, with liquid on every lattice site above the top and
    none in the pit: ``covered_top`` (under the liquid, far from the edge), ``corner``
    (the top's last column, top layer), ``dry_wall`` (the wall's face half-way down),
    ``deep`` (inside the bar)."""
    h = SUPPORT_RADIUS_FACTOR * dx if support_radius is None else float(support_radius)
    solid, x_edge = _edge_solid(dx)
    half = _WIDTH // 2
    xs = np.arange(-half, half + _GAP) * dx
    zs = np.arange(-_HALF_LENGTH, _HALF_LENGTH + 1) * dx
    ys = np.arange(1, 6) * dx
    liquid = np.stack(np.meshgrid(xs, ys, zs, indexing="ij"), -1).reshape(-1, 3)
    every = np.concatenate([solid, liquid])
    mass = reference_density * dx ** 3
    kid = kernel_id(kernel)
    p0 = sound_speed ** 2 * reference_density / eos_exponent
    out = {}
    for name, (x, y) in {"covered_top": (x_edge - 10 * dx, 0.0), "corner": (x_edge, 0.0),
                         "dry_wall": (x_edge, -4 * dx), "deep": (x_edge - 10 * dx, -4 * dx)}.items():
        r = np.linalg.norm(every - np.array([x, y, 0.0]), axis=1)
        rho = mass * float(_kernel_values(r[r < h], h, kid).sum())
        out[name] = {"density": rho, "pressure": p0 * ((rho / reference_density) ** eos_exponent - 1.0)}
    return out


def run_study(calibration="table1_solid_reference", *, results_dir=None, name=None) -> dict:
    """The estimate of the module doc for a stored Table I study and its 122.7 deg
    strength (:func:`pfsph.studies.rough.calibrated_parameters`); stores
    ``results/<name>.json`` (default ``edge_<calibration>``)."""
    from .rough import calibrated_parameters
    table1 = load_result(calibration, results_dir)
    if table1 is None:
        raise ValueError(f"no stored Table I study results/{calibration}.json")
    params = calibrated_parameters(results_dir, calibration)
    dx = params["lattice_spacing"]
    strength = params["hydrophobic"]["solid_fluid_strength"]
    mode = solid_density_of(table1)
    model = table1.get("model", {})
    kernel = model.get("kernel") or "wendland_c2"          # of the pressure term (Eq. 9)
    density_kernel = model.get("density_kernel") or kernel  # of the density sum (Eq. 13)
    fractions = site_fractions(dx, kernel=kernel)
    result = {"study": name or f"edge_{calibration}", "calibration": calibration,
              "solid_density": mode, "lattice_spacing": dx, "solid_fluid_strength": strength,
              "calibration_theta": params["hydrophobic"]["theta"], "sites": SITES,
              "fractions": fractions, "solid_pressures": solid_pressures(dx, kernel=density_kernel)}
    result["pits"] = {grade: {"width": w, "gap": d, "height": hgt,
                              "layers": pit_layers(dx, w, d, hgt, kernel=kernel)}
                      for grade, (w, d, hgt) in PITS.items()}
    if mode == "reference":
        line = adhesion_line(table1["rows"])
        result["adhesion_line"] = line
        result["line_theta"] = math.degrees(math.acos(line["intercept"] + line["slope"] * strength - 1.0))
        result["angles"] = site_angles(fractions, line, strength)
        for pit in result["pits"].values():
            angles = site_angles({row["layer"]: row for row in pit["layers"]}, line, strength)
            for row in pit["layers"]:
                row.update(angles[row["layer"]])
    store_result(result["study"], result, results_dir)
    return result


def format_study(r) -> str:
    lines = [f"The block edge's wettability, mean-field estimate ({r['calibration']}, solid "
             f"density {r['solid_density']}, s_sf = {r['solid_fluid_strength']:.4g} N, "
             f"theta_0 = {r['calibration_theta']:.1f} deg)"]
    line = r.get("adhesion_line")
    if line:
        lines.append(f"1 + cos theta_0 = {line['intercept']:.3f} + {line['slope'] * 1e-6:.4f} "
                     f"s_sf/uN over {line['n_rows']} Table I rows (rms residual "
                     f"{line['rms_residual']:.3f}; no adhesion below "
                     f"{line['zero_adhesion_strength'] * 1e6:.3f} uN); the line's theta_0 at "
                     f"s_sf: {r['line_theta']:.1f} deg")
    lines += ["site          f_pair  f_kernel  theta_site  hold (x p_c, Eq. 30)"]
    for site, f in r["fractions"].items():
        a = r.get("angles", {}).get(site)
        tail = f"{a['theta']:8.1f}    {a['hold']:6.2f}" if a else "       -         -"
        lines.append(f"{site:12s}  {f['f_pair']:6.3f}  {f['f_kernel']:8.3f}  {tail}")
    lines.append("the pits between the blocks, layer by layer from the mouth (layer 0 level "
                 "with the tops' top layer); the layer's solid over its blocks' perimeter as "
                 "flat wall:")
    for name, pit in r.get("pits", {}).items():
        lines.append(f"  {name} (l {pit['width'] * 1e3:g} mm, d {pit['gap'] * 1e3:g} mm, "
                     f"H {pit['height'] * 1e3:g} mm):")
        for row in pit["layers"]:
            tail = (f"  theta {row['theta']:6.1f}  hold {row['hold']:5.2f}" if "theta" in row else "")
            lines.append(f"    layer {row['layer']}: f_pair {row['f_pair']:.3f}  f_kernel "
                         f"{row['f_kernel']:.3f}{tail}" + ("  (floor within h)" if row["near_floor"] else ""))
    if not line:
        lines.append("(no angle: with the summed solid density the SPH part of the adhesion "
                     "comes from the solid particles' own pressures; see below)")
    lines.append("summed solid density at the edge, liquid above the top, pit dry:")
    for site, p in r["solid_pressures"].items():
        lines.append(f"  {site:12s} rho = {p['density'] / 1000:.3f} rho0, P = {p['pressure']:7.0f} Pa")
    return "\n".join(lines)


def plot_study(r, png):
    from .common import new_figure, save_figure
    fig = new_figure(6.0, 3.6)
    ax = fig.add_subplot(1, 1, 1)
    names = list(r["fractions"])
    x = np.arange(len(names))
    ax.bar(x - 0.2, [r["fractions"][n]["f_pair"] for n in names], 0.4, label="f_pair (E_sf)")
    ax.bar(x + 0.2, [r["fractions"][n]["f_kernel"] for n in names], 0.4, label="f_kernel (sum W)")
    ax.set_xticks(x, names, rotation=20)
    ax.set_ylabel("solid seen, relative to the flat plate")
    if r.get("angles"):
        ax2 = ax.twinx()
        ax2.plot(x, [r["angles"][n]["theta"] for n in names], "ko-", label="theta_site")
        ax2.set_ylabel("theta_site (deg)")
    ax.set_ylim(0.0, 1.35)                  # room above the bars for the legend
    ax.legend(loc="upper right", fontsize=8, ncol=2)
    ax.set_title(f"edge wettability, {r['calibration']}", fontsize=9)
    return save_figure(fig, png)


def add_parser(ssub) -> None:
    e = ssub.add_parser("edge", help="how wetting a block's edge is in the model: a mean-field "
                        "estimate from the lattice and a stored Table I curve (seconds; not a "
                        "study of the paper)")
    e.add_argument("--calibration", default="table1_solid_reference",
                   help="stored Table I study: its adhesion line and 122.7 deg strength "
                        "(default table1_solid_reference)")
    e.add_argument("--name", default=None, help="stored result name (default edge_CALIBRATION)")
    e.add_argument("--results", default=None, help="results directory (default: results/)")


def command(args) -> int:
    from .cli import run_and_print
    args.name = args.name or f"edge_{args.calibration}"
    return run_and_print(args, lambda: run_study(args.calibration, results_dir=args.results,
                                                 name=args.name), format_study, plot_study)
