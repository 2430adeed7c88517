"""Measurements of one snapshot of a run directory (pfsph or ``--engine lammps``
output alike: both hold ``case.toml`` and ``snapshots/``): ``pfsph measure OUT``.

* every droplet: number of particles in the droplet (the largest cluster), particles
  outside it, centre of mass, SPH volume sum m/rho, equivalent radius R_eq, height;
* on a solid: contact angles theta_x, theta_z (Eq. 20), theta_0, epsilon (Eq. 22),
  fitted circle radii, contact radius, the spherical-cap cross-check;
* without a solid (a free droplet): the virial pressure P_T over r_v = R_eq - h
  (Eq. 19), and 2 sigma = P_T R_eq (Young-Laplace, Eq. 18) for a quick look; the
  interior pressure within R_eq - 2h, which holds none of the surface's tension
  (:func:`pfsph.measure.virial.interior_pressure`), and sigma by the energy route
  (``surface_energy``, :func:`pfsph.measure.energy.droplet_surface_energy`; both None
  in a droplet too small for an interior);
* on a rough surface, with ``pressure=True`` (``pfsph measure --pressure``): the
  liquid's virial pressure in the slab h .. 2h above the tops of the roughness, over
  the contact area and in the rings of the wet fractions (``slab_pressure``,
  ``slab_pressure_ring1..4``; :func:`pfsph.measure.virial.slab_pressure`).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from ..case import load_case
from ..particles import ParticleSet
from .droplet import (droplet_members, edge_clearance, equivalent_radius, inside_solid_lattice,
                      plate_reference_plane, contact_angle, sph_volume)
from .energy import droplet_surface_energy
from .virial import interior_pressure, particle_virial, slab_pressure, virial_pressure
from .wetting import RINGS


def measure_state(case, positions, velocities, density, kind, *, pressure=False) -> dict:
    """The measurements of one particle state (arrays over all particles; ``kind`` 0
    fluid, 1 solid) as a flat dict of numbers (SI, angles in degrees); ``pressure``:
    also the slab pressure over a rough surface (module doc; it rebuilds the
    neighbour lists and densities: about 0.6 s for 2 x 10^5 particles on 2 cores)."""
    res = case.resolution
    dx, h, m = res.lattice_spacing, res.support_radius, res.particle_mass
    fluid = kind == 0
    fpos, fvel, frho = positions[fluid], velocities[fluid], density[fluid]
    spos = positions[~fluid]
    members = droplet_members(fpos, h)
    dpos = fpos[members]
    volume = sph_volume(frho[members], m)
    out = {"lattice_spacing": dx, "n_droplet": int(members.sum()), "n_stray": int((~members).sum()),
           "centre": dpos.mean(axis=0).tolist(), "volume": volume,
           "equivalent_radius": equivalent_radius(volume),
           "mean_density": float(frho[members].mean()),
           "rms_speed": float(np.sqrt(np.mean(np.einsum("ij,ij->i", fvel, fvel))))}
    if len(spos):
        plane = plate_reference_plane(spos, 0.5 * dx)
        ca = contact_angle(dpos, plane, lattice_spacing=dx)
        fx, fz = ca.fits
        out.update(reference_plane=plane, theta_x=ca.theta_x, theta_z=ca.theta_z,
                   theta=ca.theta, epsilon=ca.asymmetry, height=ca.height,
                   circle_radius_x=fx.radius, circle_radius_z=fz.radius,
                   contact_radius_x=fx.contact_radius, contact_radius_z=fz.contact_radius,
                   footprint_radius=ca.footprint_radius, cap_angle=ca.cap_angle,
                   fit_rms_x=fx.rms_residual, fit_rms_z=fz.rms_residual)
        # how near the liquid came to the end of the solid (liquid running along
        # grooves to the plate's end: the angle is then set by the plate's size)
        clearance = edge_clearance(dpos, spos, case.domain.periodic_x, case.domain.periodic_z)
        out.update(edge_clearance=clearance if np.isfinite(clearance) else None,
                   reaches_solid_edge=bool(clearance < h))
        # fluid that went into the solid (more than dx/4 inside its outer particle layer)
        out["n_in_solid"] = int(inside_solid_lattice(spos, fpos, dx).sum())
        rough = [b for b in case.bodies if b.kind == "rough_surface"]
        if rough:
            from .wetting import NO_CONTACT, classify_wetting
            ws = classify_wetting(dpos, spos, dx)
            out.update(wetting_state=ws.state, wet_fraction=ws.wet_fraction,
                       depression_sites=ws.depression_sites, contact_columns=ws.contact_columns,
                       contact_area=ws.contact_columns * dx * dx,
                       wet_reach=ws.reach, floor_fraction=ws.floor_fraction,
                       **_by_ring("wet_fraction_ring", ws.ring_wet_fraction))
            if pressure:
                out.update(_slab_pressures(case, fpos, fvel, spos, out["centre"], ws))
            if rough[0].rough_surface().is_rectangular and ws.state != NO_CONTACT:
                out.update(_contact_line(dpos, spos, dx))
            spheres = [b for b in case.bodies if b.kind == "fluid_sphere"]
            if len(spheres) == 1:
                out["roughness_ratio"] = rough[0].rough_surface().roughness_ratio(spheres[0].radius)
    else:
        out["height"] = float(dpos[:, 1].max() - dpos[:, 1].min()) + dx
        from ..simulation import Simulation
        sim = Simulation(case, ParticleSet(dpos, fvel[members], np.zeros((0, 3))))
        r_v = out["equivalent_radius"] - h
        w = particle_virial(sim)                 # shared by the two readings below
        vp = virial_pressure(sim, np.asarray(out["centre"]), r_v, virial=w)
        literal = virial_pressure(sim, np.asarray(out["centre"]), r_v, pairs="both_inside")
        inner = out["equivalent_radius"] - 2 * h
        p_in = (interior_pressure(sim, np.asarray(out["centre"]), inner, virial=w) if inner > 0
                else float("nan"))
        energy = (droplet_surface_energy(sim, np.asarray(out["centre"]), out["equivalent_radius"])
                  if inner > 0 else float("nan"))
        out.update(virial_pressure=vp.pressure, virial_kinetic=vp.kinetic, virial_radius=r_v,
                   virial_pressure_both_inside=literal.pressure,
                   interior_pressure=_number(p_in), interior_radius=inner,
                   surface_energy=_number(energy),
                   virial_particles=vp.n_particles,
                   laplace_two_sigma=vp.pressure * out["equivalent_radius"])
    return out


def _contact_line(droplet_positions, solid_positions, dx) -> dict:
    """contact_line_{x,z}_{minus,plus} (m), edge_offset_... (m, outwards from the
    outer edge of the top under the line; None without a top) and pinned_x / pinned_z
    (ends on a top within dx of its edge): :mod:`pfsph.measure.pinning`."""
    from .pinning import contact_line_edges
    out = {"pinned_x": 0, "pinned_z": 0}
    measured = {"x": False, "z": False}
    for e in contact_line_edges(droplet_positions, solid_positions, dx):
        end = f"{e.axis}_{'plus' if e.side > 0 else 'minus'}"
        out[f"contact_line_{end}"] = _number(e.position)
        out[f"edge_offset_{end}"] = _number(e.edge_offset)
        out[f"pinned_{e.axis}"] += int(e.pinned(dx))
        measured[e.axis] |= e.position == e.position
    for axis, seen in measured.items():     # no line in that plane: not "0 pinned"
        if not seen:
            out[f"pinned_{axis}"] = None
    return out


def _slab_pressures(case, fluid_pos, fluid_vel, solid_pos, centre, wetting) -> dict:
    """slab_pressure, slab_pressure_ring1..RINGS and slab_normal_pressure (P_yy over
    the whole disc; None where not measured): the slab h .. 2h above the roughness
    tops, out to the contact area's equivalent radius."""
    from ..simulation import Simulation
    h = case.resolution.support_radius
    out = {"slab_pressure": None, **{f"slab_pressure_ring{i}": None for i in range(1, RINGS + 1)},
           "slab_normal_pressure": None}
    radius = wetting.contact_radius
    if radius > 0:
        sim = Simulation(case, ParticleSet(fluid_pos, fluid_vel, solid_pos))
        sp = slab_pressure(sim, (centre[0], centre[2]), wetting.roughness_top + h,
                           wetting.roughness_top + 2 * h, radius, rings=RINGS)
        out["slab_pressure"] = _number(sp.pressure)
        out.update(_by_ring("slab_pressure_ring", sp.ring_pressure))
        out["slab_normal_pressure"] = _number(sp.normal_pressure)
    return out


def measure_snapshot(out_dir, step: int | None = None, *, pressure=False) -> dict:
    """:func:`measure_state` of a run directory's snapshot (default: the last)."""
    from ..run import load_snapshot
    case = load_case(Path(out_dir) / "case.toml")
    snap, path = load_snapshot(out_dir, step)
    f = snap.fields
    result = measure_state(case, snap.positions, f["velocity"], f["density"],
                           np.asarray(f["kind"]), pressure=pressure)
    result.update(step=int(snap.step), time=float(snap.time), snapshot=str(path))
    return result


#: the columns of :func:`measure_history`'s table and CSV (SI units, angles in degrees)
HISTORY_COLUMNS = ("step", "time", "theta_x", "theta_z", "height", "equivalent_radius",
                   "centre_y", "rms_speed", "mean_density", "wet_fraction", "wet_reach",
                   "floor_fraction", "n_stray", "n_in_solid", "contact_area") + tuple(
                       f"wet_fraction_ring{i}" for i in range(1, RINGS + 1))
#: the columns added with ``pressure`` (Pa)
PRESSURE_COLUMNS = (("slab_pressure",) + tuple(f"slab_pressure_ring{i}" for i in range(1, RINGS + 1))
                    + ("slab_normal_pressure",))
#: the columns added on bars and blocks (m; pinned_*: ends at a top's edge, 0-2)
CONTACT_LINE_COLUMNS = tuple(f"{q}_{a}_{e}" for q in ("contact_line", "edge_offset")
                             for a in "xz" for e in ("minus", "plus")) + ("pinned_x", "pinned_z")


def measure_history(out_dir, every: int = 1, *, pressure=False) -> list[dict]:
    """:func:`measure_state` of every ``every``-th snapshot of a run directory (the
    first and the last always included), in time order: how the angles, the height
    and the wetting state of a droplet develop (e.g. when the pits fill)."""
    from ..run import list_snapshots
    if every < 1:
        raise ValueError(f"every = {every}: must be a positive whole number")
    snaps = list_snapshots(out_dir)
    if not snaps:
        raise ValueError("no snapshots")
    picked = sorted(set(range(0, len(snaps), every)) | {len(snaps) - 1})
    rows = []
    for i in picked:
        step = int(snaps[i].stem.split("_")[1])
        m = measure_snapshot(out_dir, step, pressure=pressure)
        m["centre_y"] = m["centre"][1]
        rows.append(m)
    return rows


def format_history(rows: list[dict]) -> str:
    lines = ["    step   t [ms]  theta_x  theta_z  height[mm]  R_eq[mm]  y_c[mm]  rms v[m/s]  "
             "state (wet)"]
    for m in rows:
        ang = (f"{m['theta_x']:7.2f}  {m['theta_z']:7.2f}  {m['height'] * 1e3:10.4f}"
               if "theta_x" in m else f"{'-':>7s}  {'-':>7s}  {m['height'] * 1e3:10.4f}")
        rings = f"; rings {_rings(m)}" if "wet_fraction_ring1" in m else ""
        if "slab_pressure" in m:
            rings += (f"; P {_text(m['slab_pressure'], '.0f')} "
                      f"({_rings(m, 'slab_pressure_ring', '.0f')}) Pa")
        if "pinned_x" in m:
            rings += (f"; x line {_mm(m['contact_line_x_minus'])}/{_mm(m['contact_line_x_plus'])} mm, "
                      f"{_text(m['pinned_x'], 'd')} at an edge")
        state = (f"{m['wetting_state']} ({m['wet_fraction']:.2f}; reach {m['wet_reach']:.2f}, "
                 f"floor {m['floor_fraction']:.2f}{rings})" if "wetting_state" in m else "")
        lines.append(f"  {m['step']:6d}  {m['time'] * 1e3:7.3f}  {ang}  "
                     f"{m['equivalent_radius'] * 1e3:8.4f}  {m['centre_y'] * 1e3:7.4f}  "
                     f"{m['rms_speed']:10.4g}  {state}")
    return "\n".join(lines)


def _mm(value) -> str:
    return "-" if value is None else f"{value * 1e3:.3f}"


def _dx(value, m) -> str:
    """An edge offset (m) in lattice spacings of the measured run, as +a.bc."""
    return "-" if value is None else f"{round(value / m['lattice_spacing'], 2) + 0.0:+.2f}"


def _rings(m: dict, name: str = "wet_fraction_ring", spec: str = ".2f") -> str:
    """'a/b/c/d': phi (or another ring quantity) by ring, centre first ('-' for a ring
    without depression sites, or without enough liquid to measure)."""
    return "/".join(_text(m.get(f"{name}{i}"), spec) for i in range(1, RINGS + 1))


def _text(value, spec: str) -> str:
    """A measured number as text, '-' where it was not measured (None)."""
    return "-" if value is None else format(value, spec)


def _number(value):
    """A float for the results dict: None in place of NaN (JSON has no NaN)."""
    return None if value != value else value


def _by_ring(name: str, values) -> dict:
    """{name1: v1, name2: v2, ...} for ring values, centre first, NaN as None."""
    return {f"{name}{i + 1}": _number(v) for i, v in enumerate(values)}


def history_csv(rows: list[dict]) -> str:
    """The history as CSV (header line of :data:`HISTORY_COLUMNS`; empty where a
    quantity does not apply, e.g. no wet fraction on a smooth plate), followed by
    :data:`PRESSURE_COLUMNS` when the rows were measured with ``pressure`` and
    :data:`CONTACT_LINE_COLUMNS` when a row has a contact line measured on bars or
    blocks (the droplet touched them)."""
    columns = (HISTORY_COLUMNS + (PRESSURE_COLUMNS if any("slab_pressure" in m for m in rows) else ())
               + (CONTACT_LINE_COLUMNS if any("pinned_x" in m for m in rows) else ()))
    out = [",".join(columns)]
    for m in rows:
        out.append(",".join("" if m.get(c) is None else f"{m[c]:.10g}" for c in columns))
    return "\n".join(out) + "\n"


def format_measurement(m: dict) -> str:
    mm = 1e3
    lines = [f"step {m['step']}, t = {m['time'] * 1e3:.4g} ms ({m['snapshot']})",
             f"  droplet          {m['n_droplet']} particles ({m['n_stray']} elsewhere), "
             f"centre [{', '.join(f'{c * mm:.4f}' for c in m['centre'])}] mm",
             f"  volume           {m['volume'] * 1e9:.4f} mm^3, R_eq = "
             f"{m['equivalent_radius'] * mm:.4f} mm, mean density {m['mean_density']:.1f} kg/m^3, "
             f"rms speed {m['rms_speed']:.3g} m/s"]
    if "theta" in m:
        lines += [f"  contact angle    theta_x = {m['theta_x']:.2f} deg, theta_z = {m['theta_z']:.2f} deg, "
                  f"theta_0 = {m['theta']:.2f} deg, epsilon = {m['epsilon']:.2f} deg",
                  f"  circle fits      R = {m['circle_radius_x'] * mm:.4f} / {m['circle_radius_z'] * mm:.4f} mm, "
                  f"contact radius {m['contact_radius_x'] * mm:.4f} / {m['contact_radius_z'] * mm:.4f} mm, "
                  f"rms residual {m['fit_rms_x'] * mm:.4f} / {m['fit_rms_z'] * mm:.4f} mm",
                  f"  spherical cap    height {m['height'] * mm:.4f} mm, footprint radius "
                  f"{m['footprint_radius'] * mm:.4f} mm -> {m['cap_angle']:.2f} deg"]
        if m.get("reaches_solid_edge"):
            lines.append(f"  WARNING          the liquid is {m['edge_clearance'] * mm:.3f} mm from the "
                         f"end of the solid: the contact line is set by the plate's size")
        if m.get("n_in_solid"):
            lines.append(f"  WARNING          {m['n_in_solid']} fluid particles are inside the solid "
                         f"(more than dx/4 inside its outer particle layer): they went into the wall")
        if "wetting_state" in m:
            lines.append(f"  wetting state    {m['wetting_state']}: liquid in {m['wet_fraction']:.1%} of "
                         f"the {m['depression_sites']} depression sites under the contact area"
                         + (f"; wet down to {m['wet_reach']:.0%} of the depth (median column), "
                            f"floor wet in {m['floor_fraction']:.0%} of the columns"
                            if "wet_reach" in m else "")
                         + (f"; lambda = {m['roughness_ratio']:.4f}" if "roughness_ratio" in m else ""))
            if "wet_fraction_ring1" in m:
                lines.append(f"  wet by ring      {_rings(m)} (phi in {RINGS} rings from the centre out to "
                             f"the contact area's equivalent radius)")
            if "pinned_x" in m:
                lines.append("  contact line     " + "; ".join(
                    f"{a}: at {_mm(m[f'contact_line_{a}_minus'])} / {_mm(m[f'contact_line_{a}_plus'])} mm, "
                    f"{_dx(m[f'edge_offset_{a}_minus'], m)} / {_dx(m[f'edge_offset_{a}_plus'], m)} dx "
                    f"from a top's outer edge, {_text(m[f'pinned_{a}'], 'd')} of 2 at it" for a in "xz")
                    + " (offsets outwards; pinning, pfsph.measure.pinning)")
            if "slab_pressure" in m:
                lines.append(f"  slab pressure    P = {_text(m['slab_pressure'], '.1f')} Pa in the "
                             f"liquid h .. 2h above the tops, "
                             f"by ring {_rings(m, 'slab_pressure_ring', '.1f')} Pa (local virial, "
                             f"Eq. 19; set beside p_c of Eq. 30; '-': under 10 particles)")
    else:
        lines += [f"  virial pressure  P_T = {m['virial_pressure']:.2f} Pa over r_v = "
                  f"{m['virial_radius'] * mm:.4f} mm ({m['virial_particles']} particles; kinetic "
                  f"{m['virial_kinetic']:.3g} Pa); P_T R_eq / 2 = {m['laplace_two_sigma'] / 2 * 1e3:.2f} mN/m"]
    return "\n".join(lines)
