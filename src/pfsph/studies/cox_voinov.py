"""Cox-Voinov plate withdrawal (paper §III C, Eq. 23-24, Fig. 5): a vertical plate is
pulled out of a liquid pool at speed v; the receding contact angle theta_r follows
theta_0^3 - theta_r^3 ~ Ca^alpha with Ca = mu v / sigma and alpha = 1 in theory
(the paper: 0.9469).  Ca < 0 (not in the paper) pushes the plate into the pool
instead: the contact line advances over the plate and theta_a^3 - theta_0^3 ~ |Ca|^alpha.
The advancing angle on a vertical wall is the one liquid entering a pit meets (Eq. 30).

Set-up (a slab of the paper's 25 x 10 mm pool, quasi-2-D): periodic in x (the plate
splits an endless pool) and in z (``depth_z``, a few support radii); a floor; a plate
``plate_thickness`` thick, its lower edge well above the floor.  Stage 1 settles the
pool from the lattice with the plate at rest (4 ms damped, then free, 10 ms in all):
its last 40 % are kept as ``theta_settle``.  Each stage-2 run starts from stage 1's
last snapshot with the plate moving up at v (a moving solid body) and no damping.
theta_0 comes from a stage-2 control run with the plate at rest (v = 0), as long as
the longest moving run and averaged over the same late window: the pool is still
relaxing at the end of stage 1 (the angle drifted by about 3 deg over its last 4 ms
at 30 x water's viscosity), and the control sees the same relaxation as the moving
runs, so theta_0^3 - theta_r^3 measures the effect of the motion alone.

Angle (per snapshot, on both faces of the plate): for strips one spacing wide in x
next to the face, the top of the liquid is the median over z-layers of the topmost
particle; a parabola fitted to the strips within ``fit_width`` of the face gives the
slope y' of the interface at the face, and theta = 90 deg + atan(y') (measured
through the liquid; y' taken along the outward normal of the face).  The local
parabola plays the role of the paper's fitted circle.  theta_r is the mean over the
snapshots of the last ``average_fraction`` of the run.
"""
from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np

from ..case import case_from_dict
from ..integrator import sound_speed_limit
from .common import (STUDY_MAX_COMPRESSION, linear_fit, new_figure, save_figure, solid_density_label,
                     solid_density_of, store_result)

PAPER_ALPHA = 0.9469
# theta_0^3 - theta_r^3 ~ 9 Ca ln(L / l_micro) with ln ~ 3-5 here: below Ca ~ 0.004 the
# change (< 1 deg) drowns in the +-2 deg noise of the face angle; above 0.032 the plate
# moves at 0.4 c
CAPILLARY_NUMBERS = (0.0, 0.004, 0.008, 0.016, 0.032)


#: (m) the pool's default depth
POOL_DEPTH = 2.5e-3
#: the immersed plate's lower edge stays this many lattice spacings above the floor
#: (1.75 h, so that the moving plate and the resting floor never interact; see
#: particles._check_moving_solids)
IMMERSION_FLOOR_GAP = 6


def withdrawal_case(speed, solid_fluid_strength, *, fluid_fluid_strength=None, lattice_spacing=5e-5,
                    pool_length=2.4e-3, pool_depth=POOL_DEPTH, depth_z=6e-4, plate_thickness=2e-4,
                    plate_clearance=3e-4, plate_above_pool=1e-3, duration=None, name=None,
                    initial_snapshot=None, settle_time=4e-3, viscosity=None,
                    solid_density="summation"):
    """The plate-withdrawal case at plate speed ``speed`` (m/s, upward; < 0: the plate
    is pushed into the pool).  The plate's lower edge starts ``plate_clearance`` above
    the floor, its top ``plate_above_pool`` above the pool surface.  Default duration:
    6 ms or 1.2 mm of travel, whichever is longer, but at most the travel that keeps
    the lower edge 0.6 mm under the pool surface (withdrawal) or
    ``IMMERSION_FLOOR_GAP`` lattice spacings above the floor (immersion).
    ``viscosity`` (Pa s): the liquid's, when not the default (see :func:`run_study`).
    ``solid_density``: the ``[model]`` solid density of the plate and the floor."""
    dx = lattice_spacing
    if pool_depth - plate_clearance < 6e-4:
        raise ValueError(f"plate_clearance = {plate_clearance:g} m in a pool {pool_depth:g} m deep: "
                         "the plate's lower edge must start at least 0.6 mm under the surface; "
                         "deepen the pool")
    if speed == 0:
        room, limit = math.inf, ""
    elif speed > 0:
        room, limit = pool_depth - plate_clearance - 6e-4, "come within 0.6 mm of the pool surface"
    else:
        gap = IMMERSION_FLOOR_GAP * dx
        room, limit = plate_clearance - gap, \
            f"come within {gap * 1e3:g} mm of the floor (raise plate_clearance)"
    if speed < 0 and room <= 0:
        raise ValueError(f"plate_clearance = {plate_clearance:g} m: an immersed plate needs more "
                         f"than {gap:g} m under its lower edge")
    if duration is None:
        duration = min(max(6e-3, 1.2e-3 / abs(speed)), room / abs(speed)) if speed else 6e-3
    elif abs(speed) * duration > room + 1e-12:            # 1e-12 m: round-off of a derived room
        raise ValueError(f"duration = {duration:g} s: at {speed:g} m/s the plate's lower edge "
                         f"would {limit}; shorten the run")
    if speed < 0 and plate_above_pool + speed * duration < 2e-4:
        raise ValueError(f"plate_above_pool = {plate_above_pool:g} m: the immersed plate's top "
                         f"would sink to within 0.2 mm of the pool surface; raise it")
    wall = 4 * dx
    x0 = 0.5 * pool_length - 0.5 * plate_thickness
    x1 = x0 + plate_thickness
    plate_top = pool_depth + plate_above_pool + max(speed, 0.0) * duration
    bottom = plate_clearance
    lz = depth_z
    step_guess = 0.8 * sound_speed_limit(3.42 * dx, 4.5)
    d = {
        "case": {"name": name or f"withdrawal_v{speed:g}"},
        "resolution": {"lattice_spacing": dx},
        "forces": {"solid_fluid_strength": solid_fluid_strength},
        "domain": {"lower": [0.0, -wall - 4 * dx, 0.0],
                   "upper": [pool_length, plate_top + max(speed, 0.0) * duration + 8 * dx, lz],
                   "periodic_x": True, "periodic_z": True},
        "bodies": [
            {"kind": "solid_box", "lower": [0.0, -wall, 0.0], "upper": [pool_length, 0.0, lz]},
            {"kind": "solid_box", "lower": [x0, bottom, 0.0], "upper": [x1, plate_top, lz],
             "velocity": [0.0, speed, 0.0]},
            {"kind": "fluid_box", "lower": [0.0, dx, 0.0], "upper": [x0 - dx, pool_depth, lz]},
            {"kind": "fluid_box", "lower": [x1 + dx, dx, 0.0],
             "upper": [pool_length - 0.5 * dx, pool_depth, lz]},   # x = L is x = 0
            {"kind": "fluid_box", "lower": [x0, dx, 0.0], "upper": [x1, bottom - dx, lz]},
        ],
        "time": {"time_step": "auto", "safety": 0.8, "end_time": duration},
        "relaxation": ({"duration": 0.0} if initial_snapshot else
                       {"duration": settle_time, "damping_time": 1e-5, "final_damping_time": 1e-3}),
        "output": {"snapshot_every": max(1, int(min(2.5e-4, duration / 40) / step_guess)),
                   "checkpoint_every": 2000,
                   "diagnostics_every": 50},
        "guard": {"max_compression": STUDY_MAX_COMPRESSION},
    }
    if fluid_fluid_strength is not None:
        d["forces"]["fluid_fluid_strength"] = fluid_fluid_strength
    if viscosity is not None:
        d["material"] = {"viscosity": viscosity}
    if solid_density != "summation":
        d["model"] = {"solid_density": solid_density}
    if initial_snapshot is not None:
        d["initial"] = {"snapshot": str(initial_snapshot)}
    return case_from_dict(d)


def face_angles(fluid_positions, plate_positions, lattice_spacing, fit_width=None) -> tuple:
    """(theta on the face at smaller x, theta on the face at larger x) in degrees, and
    the contact-line heights (see the module doc)."""
    dx = lattice_spacing
    fit_width = 12 * dx if fit_width is None else fit_width
    faces = (plate_positions[:, 0].min() - 0.5 * dx, plate_positions[:, 0].max() + 0.5 * dx)
    plate_bottom = plate_positions[:, 1].min()
    out = []
    for side, face in ((-1, faces[0]), (1, faces[1])):
        dist = side * (fluid_positions[:, 0] - face)        # outward from the face
        near = (dist > 0) & (dist < fit_width + dx) & (fluid_positions[:, 1] > plate_bottom)
        pts = fluid_positions[near]
        s = side * (pts[:, 0] - face)
        strip = np.floor(s / dx).astype(int)
        layer = np.round(pts[:, 2] / dx).astype(int)
        xs, ys = [], []
        for k in np.unique(strip):
            sel = strip == k
            tops = [pts[sel & (layer == m), 1].max() for m in np.unique(layer[sel])]
            xs.append((k + 0.5) * dx)
            ys.append(float(np.median(tops)) + 0.5 * dx)
        xs, ys = np.asarray(xs), np.asarray(ys)
        if len(xs) < 4:
            out.append((float("nan"), float("nan")))
            continue
        c2, c1, c0 = np.polyfit(xs, ys, 2)
        out.append((90.0 + math.degrees(math.atan(c1)), float(c0)))
    return out[0][0], out[1][0], out[0][1], out[1][1]


def measure_withdrawal(run_dir, average_fraction=0.4) -> dict:
    """Face angles of every snapshot and their mean over the end of the run."""
    from ..case import load_case
    from ..io.vtk import read_snapshot
    from ..run import list_snapshots
    case = load_case(Path(run_dir) / "case.toml")
    dx = case.resolution.lattice_spacing
    t, left, right, heights = [], [], [], []
    for p in list_snapshots(run_dir):
        snap = read_snapshot(p)
        kind = np.asarray(snap.fields["kind"])
        plate = (kind == 1) & (snap.positions[:, 1] > dx)      # the floor's top is y = 0
        a, b, ha, hb = face_angles(snap.positions[kind == 0], snap.positions[plate], dx)
        t.append(snap.time)
        left.append(a)
        right.append(b)
        heights.append(0.5 * (ha + hb))
    t = np.asarray(t)
    late = t >= t[-1] * (1 - average_fraction)
    both = np.concatenate([np.asarray(left)[late], np.asarray(right)[late]])
    both = both[np.isfinite(both)]
    return {"time": t.tolist(), "theta_left": left, "theta_right": right, "contact_line_height": heights,
            "theta": float(both.mean()) if len(both) else None,
            "theta_std": float(both.std()) if len(both) else None, "n_samples": int(len(both))}


def fit_cox_voinov(capillary_numbers, theta, theta_0) -> dict:
    """alpha and prefactor of theta_0^3 - theta_r^3 = k Ca^alpha (radians), log-log fit,
    for receding runs (Ca > 0); for advancing runs (Ca < 0, the plate pushed in) of
    theta_a^3 - theta_0^3 = k |Ca|^alpha.  The runs must all be of one kind."""
    ca = np.asarray(capillary_numbers, float)
    if (ca > 0).any() and (ca < 0).any():
        raise ValueError("receding (Ca > 0) and advancing (Ca < 0) runs are fitted apart")
    d3 = np.sign(ca) * (math.radians(theta_0) ** 3 - np.radians(np.asarray(theta, float)) ** 3)
    ok = (ca != 0) & (d3 > 0)
    if ok.sum() < 2:
        raise ValueError("need at least two moving runs with theta_r < theta_0 (receding) "
                         "or theta_a > theta_0 (advancing)")
    a, b, _, sb = linear_fit(np.log(np.abs(ca[ok])), np.log(d3[ok]))
    return {"alpha": b, "alpha_se": sb, "prefactor": math.exp(a), "points": int(ok.sum())}


def run_study(out_dir, *, params=None, capillary_numbers=CAPILLARY_NUMBERS, wettability="hydrophilic",
              lattice_spacing=5e-5, workers=1, scheduler=None, progress=True, results_dir=None,
              name="cox_voinov", viscosity_factor=1.0, **case_options) -> dict:
    """Stage 1 (plate at rest, theta_0) and stage 2 (one run per Ca != 0), then the
    alpha fits (receding: Ca > 0; advancing: Ca < 0, the plate pushed into the pool).
    With Ca < 0 the plate's lower edge starts ``IMMERSION_FLOOR_GAP`` spacings plus the
    longest immersion travel above the floor, and its top that travel plus 1 mm above
    the pool, in every run of the study (unless ``plate_clearance`` / ``plate_above_pool``
    are given), so that all runs share the settled pool.  ``viscosity_factor``
    multiplies the liquid's viscosity.  Cox-Voinov is a law of viscous flow near the
    contact line (Re << 1); with water's viscosity the plate moves at 0.2-2 m/s for
    Ca = 0.004-0.032, Re = v L / nu is 10^2-10^3 and the meniscus needs L^2 / nu ~ 0.2 s
    to reach steady state.  A factor of 100 (a glycerol-like liquid) gives the same Ca
    at 100 x lower speeds, Re < 1e-3, and a steady state within ~ 10 ms; sigma and
    theta_0 do not depend on viscosity.  The solid density is the calibration's
    (``params["solid_density"]``, that of its Table I study: its s_sf gives theta_0 with
    that mode only)."""
    from ..sweep import run_sweep, sweep_from_cases
    from .rough import calibrated_parameters
    params = params or calibrated_parameters(results_dir)
    sigma = params["surface_tension"]
    if sigma is None:          # Ca = mu v / sigma needs it
        raise ValueError("the calibration has no surface tension at its s_ff: run 'pfsph "
                         "calibrate surface-tension --target 73.14' first")
    ssf = params[wettability]["solid_fluid_strength"]
    from ..run import list_snapshots
    sff = params["fluid_fluid_strength"]
    mode = case_options["solid_density"] = solid_density_of(params)
    out = Path(out_dir)
    t0 = time.perf_counter()
    moving_duration = case_options.pop("duration", None)      # None: per speed (withdrawal_case)
    if not viscosity_factor > 0:
        raise ValueError(f"viscosity_factor = {viscosity_factor}: must be > 0")
    from ..case import Material
    if viscosity_factor != 1.0:
        case_options["viscosity"] = Material().viscosity * viscosity_factor
    mu = case_options.get("viscosity", Material().viscosity)
    immersion = [abs(ca) * sigma / mu for ca in capillary_numbers if ca < 0]
    if immersion:
        travel = max(v * (moving_duration or max(6e-3, 1.2e-3 / v)) for v in immersion)
        case_options.setdefault("plate_clearance", IMMERSION_FLOOR_GAP * lattice_spacing + travel)
        case_options.setdefault("plate_above_pool", 1e-3 + travel)
        pool_depth = case_options.get("pool_depth", POOL_DEPTH)
        if pool_depth - case_options["plate_clearance"] < 6e-4:
            raise ValueError(f"Ca = {min(capillary_numbers):g} pushes the plate {travel * 1e3:.3g} mm "
                             f"into the pool; that needs a pool at least "
                             f"{(case_options['plate_clearance'] + 6e-4) * 1e3:.3g} mm deep, not "
                             f"{pool_depth * 1e3:.3g} mm: deepen it (--pool-depth) or shorten the "
                             "run (--duration)")
    settle = withdrawal_case(0.0, ssf, lattice_spacing=lattice_spacing, fluid_fluid_strength=sff,
                             duration=case_options.pop("settle_duration", 1e-2), **case_options)
    for ca in capillary_numbers:       # every moving case must fit the pool: check first
        if ca != 0:
            withdrawal_case(ca * sigma / mu, ssf, lattice_spacing=lattice_spacing,
                            fluid_fluid_strength=sff, duration=moving_duration, **case_options)
    r1 = run_sweep(sweep_from_cases(f"{name}_settle", {"Ca0": settle}), out / "stage1",
                   scheduler=scheduler, n_workers=workers, progress=progress,
                   measure=measure_withdrawal)["Ca0"]
    if r1["status"] != "finished":
        raise RuntimeError(f"the settling run failed: {r1.get('message')}")
    last = list_snapshots(out / "stage1" / "runs" / "Ca0")[-1]
    cases = {f"Ca{ca:g}": withdrawal_case(ca * sigma / mu, ssf, lattice_spacing=lattice_spacing,
                                          fluid_fluid_strength=sff, initial_snapshot=last,
                                          duration=moving_duration, **case_options)
             for ca in capillary_numbers if ca != 0}
    control_duration = max([c.time.end_time for c in cases.values()] or [moving_duration or 6e-3])
    cases["Ca0"] = withdrawal_case(0.0, ssf, lattice_spacing=lattice_spacing, fluid_fluid_strength=sff,
                                   initial_snapshot=last, duration=control_duration, **case_options)
    results = run_sweep(sweep_from_cases(name, cases), out / "stage2", scheduler=scheduler,
                        n_workers=workers, progress=progress, measure=measure_withdrawal)
    def angle_fields(r):
        m = r.get("measure") or {}
        return {"theta": m.get("theta"), "theta_std": m.get("theta_std"),
                "history": {k: m.get(k) for k in ("time", "theta_left", "theta_right")},
                "wall_time": r.get("wall_time")}

    rows = [{"capillary_number": ca, "speed": ca * sigma / mu, "status": results[f"Ca{ca:g}"]["status"],
             **angle_fields(results[f"Ca{ca:g}"])}
            for ca in (0.0,) + tuple(c for c in capillary_numbers if c != 0)]
    settle_row = angle_fields(r1)
    static = [r for r in rows if r["capillary_number"] == 0 and r["theta"] is not None]
    fits, monotonic = {}, {}
    for side, sign in (("receding", 1), ("advancing", -1)):
        moving = sorted((r for r in rows if sign * r["capillary_number"] > 0 and r["theta"] is not None),
                        key=lambda r: abs(r["capillary_number"]))
        fits[side] = None
        if static and len(moving) >= 2:
            try:
                fits[side] = fit_cox_voinov([r["capillary_number"] for r in moving],
                                            [r["theta"] for r in moving], static[0]["theta"])
            except ValueError:
                fits[side] = None
        # receding: theta falls below theta_0 as Ca grows; advancing: it rises above
        thetas = [sign * r["theta"] for r in moving]
        monotonic[side] = all(b < a for a, b in zip(thetas, thetas[1:])) and bool(static) and \
            all(t < sign * static[0]["theta"] for t in thetas)
    payload = {"lattice_spacing": lattice_spacing, "parameters": params, "wettability": wettability,
               "monotonic": monotonic["receding"], "viscosity_factor": viscosity_factor,
               "viscosity": mu, "solid_density": mode, "rows": rows, "settle": settle_row, "fit": fits["receding"],
               "theta_0_from": "stage-2 control run, plate at rest", "paper_alpha": PAPER_ALPHA,
               "study_wall_time_s": time.perf_counter() - t0}
    if immersion:
        payload.update(fit_advancing=fits["advancing"], monotonic_advancing=monotonic["advancing"],
                       plate_clearance=case_options["plate_clearance"])
    payload["stored_as"] = str(store_result(name, payload, results_dir))
    return payload


def format_study(result) -> str:
    lines = [f"Cox-Voinov plate withdrawal ({result['wettability']} s_sf = "
             f"{result['parameters'][result['wettability']]['solid_fluid_strength']:.4g} N, "
             f"viscosity {result['viscosity'] * 1e3:.4g} mPa s"
             + ("" if result.get("viscosity_factor", 1.0) == 1.0 else
                f" = {result['viscosity_factor']:g} x water's")
             + ("" if solid_density_of(result) == "summation" else
                f", solid density {solid_density_label(result)}") + ")",
             "  Ca        v [m/s]   theta [deg] (std)"]
    for r in result["rows"]:
        th = "failed" if r["theta"] is None else f"{r['theta']:.2f} ({r['theta_std']:.2f})"
        lines.append(f"  {r['capillary_number']:<8g}  {r['speed']:.3f}     {th}")
    st = result.get("settle") or {}
    if st.get("theta") is not None:
        lines.append(f"  (end of the settling run: {st['theta']:.2f} ({st['theta_std']:.2f}); theta_0 "
                     "above is the control run with the plate at rest over the moving runs' window)")
    if any(r["capillary_number"] < 0 for r in result["rows"]):
        lines.append("  (Ca < 0: the plate pushed into the pool, theta is the advancing angle)")
    def alpha(f):
        return ("(not enough runs)" if f is None else
                f"{f['alpha']:.3f} (two points, no error bar)" if f["points"] < 3
                else f"{f['alpha']:.3f} +- {f['alpha_se']:.3f}")
    wall = sum(r['wall_time'] or 0 for r in result['rows']) + (st.get('wall_time') or 0)
    advancing = "fit_advancing" in result
    sides = []
    if not advancing or any(r["capillary_number"] > 0 for r in result["rows"]):
        sides.append(("receding", "fit", "monotonic",
                      "theta_r does not fall monotonically below theta_0"))
    if advancing:
        sides.append(("advancing", "fit_advancing", "monotonic_advancing",
                      "theta_a does not rise monotonically above theta_0"))
    for side, fit_key, mono_key, warning in sides:
        label = f" ({side})" if advancing else ""
        lines.append(f"  alpha{label} = {alpha(result[fit_key])} (paper {PAPER_ALPHA}, theory 1)")
        if not result.get(mono_key, True):
            lines.append(f"  WARNING: {warning} with |Ca|: the angles are within their noise of each "
                         "other, alpha is not meaningful")
    lines.append(f"  wall time of the runs {wall:.0f} s")
    return "\n".join(lines)


def plot_study(result, png) -> Path:
    """Fig. 5: theta_0^3 - theta_r^3 against Ca (log-log) with the fit."""
    fig = new_figure()
    ax = fig.add_subplot()
    static = [r for r in result["rows"] if r["capillary_number"] == 0 and r["theta"] is not None]
    if static:
        th0 = math.radians(static[0]["theta"])
        for sign, fit_key, marker, side, line in ((1, "fit", "o", "receding", "k-"),
                                                  (-1, "fit_advancing", "s", "advancing", "k--")):
            pts = [(abs(r["capillary_number"]), sign * (th0 ** 3 - math.radians(r["theta"]) ** 3))
                   for r in result["rows"]
                   if sign * r["capillary_number"] > 0 and r["theta"] is not None]
            pts = [(c, d) for c, d in pts if d > 0]
            if pts:
                ax.loglog(*zip(*pts), marker, label=f"pfsph, {side}")
            f = result.get(fit_key)
            if f and pts:
                ca = np.geomspace(min(p[0] for p in pts), max(p[0] for p in pts), 20)
                ax.loglog(ca, f["prefactor"] * ca ** f["alpha"], line,
                          label=f"{side}: alpha = {f['alpha']:.3f} (paper {PAPER_ALPHA})")
    ax.set_xlabel("|Ca| = mu |v| / sigma")
    ax.set_ylabel("|theta_0^3 - theta^3| [rad^3]")
    ax.legend()
    return save_figure(fig, png)
