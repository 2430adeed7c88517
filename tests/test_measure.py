"""Measurements: circle fit and contact angle on exact and noisy spherical caps,
droplet selection, virial pressure of a uniform block against the EOS."""
from __future__ import annotations

import math

import numpy as np
import pytest

from pfsph import forces
from pfsph.case import case_from_dict
from pfsph.kernels import kernel_derivative
from pfsph.measure import (angle_from_circle, cap_angle, contact_angle, droplet_members,
                           edge_clearance, equivalent_radius, fit_circle, slice_outline, virial_pressure)
from pfsph.simulation import Simulation

DX = 5e-5


def spherical_cap(theta_deg, radius=1e-3, plane=0.0, spacing=DX, rng=None, noise=0.0):
    """Points of a sessile spherical cap (sphere of ``radius`` cut by y = plane with
    contact angle theta): the curved surface sampled every ~spacing/2, a flat base and
    interior points on a lattice of ``spacing`` from plane + spacing/4 up; optional
    Gaussian noise (std ``noise``) on every point."""
    theta = math.radians(theta_deg)
    yc = plane - radius * math.cos(theta)           # sphere centre height
    # surface: golden-spiral points on the sphere, kept above the plane
    n = int(4 * math.pi * radius**2 / (0.5 * spacing) ** 2)
    k = np.arange(n) + 0.5
    polar = np.arccos(1 - 2 * k / n)
    azim = math.pi * (1 + 5**0.5) * k
    surf = radius * np.column_stack([np.sin(polar) * np.cos(azim), np.cos(polar),
                                     np.sin(polar) * np.sin(azim)])
    surf[:, 1] += yc
    surf = surf[surf[:, 1] > plane]
    g = np.arange(-radius, radius + spacing, spacing)
    lattice = np.stack(np.meshgrid(g, plane + 0.25 * spacing + np.arange(0.0, 2 * radius, spacing), g,
                                   indexing="ij"), -1).reshape(-1, 3)
    d = lattice - [0.0, yc, 0.0]
    inner = lattice[np.einsum("ij,ij->i", d, d) < (radius - 0.5 * spacing) ** 2]
    pts = np.vstack([surf, inner])
    if noise:
        pts = pts + (rng or np.random.default_rng(0)).normal(0.0, noise, pts.shape)
    return pts


def cap_radius_for(theta_deg, spacing=DX, layers=12):
    """A sphere radius that gives the cap at least ``layers`` spacings of height."""
    return max(1e-3, layers * spacing / (1 - math.cos(math.radians(theta_deg))))


def test_fit_circle_exact_and_angle_formula():
    t = np.linspace(0.3, 2.6, 40)
    pts = np.column_stack([2e-4 + 1e-3 * np.cos(t), -3e-4 + 1e-3 * np.sin(t)])
    xc, yc, r, rms = fit_circle(pts)
    assert (xc, yc, r) == pytest.approx((2e-4, -3e-4, 1e-3), rel=1e-10, abs=1e-15)
    assert rms < 1e-15
    # Eq. 20: centre on the plane -> 90 deg; above -> obtuse; below -> acute
    assert angle_from_circle(0.0, 1.0) == 90.0
    assert angle_from_circle(0.5, 1.0) == pytest.approx(120.0)
    assert angle_from_circle(-0.5, 1.0) == pytest.approx(60.0)
    assert cap_angle(1.0, 1.0) == pytest.approx(90.0)


@pytest.mark.parametrize("theta", [20, 45, 72.8, 90, 122.7, 160])
def test_contact_angle_of_exact_cap(theta):
    # the outline above the flat base (excluded: below plane + spacing/2) lies exactly
    # on the sphere, so the fit must recover theta to rounding; 0.01 deg stated
    radius = cap_radius_for(theta)
    spacing = DX * radius / 1e-3
    pts = spherical_cap(theta, radius=radius, spacing=spacing)
    ca = contact_angle(pts, 0.0, lattice_spacing=spacing, surface_offset=0.0,
                       wall_exclusion=0.5 * spacing)
    assert ca.theta_x == pytest.approx(theta, abs=0.01)
    assert ca.theta_z == pytest.approx(theta, abs=0.01)
    assert ca.asymmetry < 0.01
    for fit in ca.fits:
        assert fit.radius == pytest.approx(radius, rel=1e-4)


@pytest.mark.parametrize("theta", [60, 100.9, 150])
def test_contact_angle_with_particle_noise(theta):
    # particle-level disorder: 0.2 dx Gaussian noise on every point (equilibrated
    # PF-SPH droplets are disordered at about this level).  Stated tolerance: 1.5 deg
    # for the fitted angles, 4 deg for the spherical-cap cross-check (which rests on
    # the two extreme particles only).
    rng = np.random.default_rng(42)
    radius = cap_radius_for(theta)
    spacing = DX * radius / 1e-3
    pts = spherical_cap(theta, radius=radius, spacing=spacing, noise=0.2 * spacing, rng=rng)
    ca = contact_angle(pts, 0.0, lattice_spacing=spacing, surface_offset=0.0)
    assert ca.theta_x == pytest.approx(theta, abs=1.5)
    assert ca.theta_z == pytest.approx(theta, abs=1.5)
    if theta <= 90:   # the footprint is the widest part only for acute angles
        assert ca.cap_angle == pytest.approx(theta, abs=4.0)


def test_slice_outline_is_the_outline():
    # a filled disc: the envelope points lie on its rim; a flat bottom is not picked
    rng = np.random.default_rng(1)
    r = np.sqrt(rng.uniform(0, 1, 20000))
    phi = rng.uniform(0, 2 * np.pi, 20000)
    pts = np.column_stack([r * np.cos(phi), r * np.sin(phi)])
    edge = pts[slice_outline(pts, 0.05)]
    assert len(edge) > 80
    assert np.all(np.hypot(edge[:, 0], edge[:, 1]) > 0.9)
    half = pts[pts[:, 1] > 0.0]                    # a half disc on the line y = 0
    edge = half[slice_outline(half, 0.05)]
    on_base = edge[np.hypot(edge[:, 0], edge[:, 1]) < 0.9]
    assert np.all(on_base[:, 1] < 0.05)            # only the two rim strips touch the base


def test_droplet_members_drops_strays():
    rng = np.random.default_rng(3)
    blob = rng.normal(0, 1e-4, (500, 3))
    strays = np.array([[5e-3, 0, 0], [0, 6e-3, 0]])
    mask = droplet_members(np.vstack([blob, strays]), 1.71e-4)
    assert mask[:500].all() and not mask[500:].any()
    assert equivalent_radius(4 / 3 * math.pi * 2e-3**3) == pytest.approx(2e-3)


def _bulk_block(strength, n=16):
    case = case_from_dict({
        "forces": {"fluid_fluid_strength": strength},
        "bodies": [{"kind": "fluid_box", "lower": [0.0] * 3, "upper": [(n - 1) * DX] * 3}],
        "domain": {"lower": [0.0] * 3, "upper": [n * DX] * 3, "periodic_x": True,
                   "periodic_y": True, "periodic_z": True},
        "time": {"time_step": 1e-6, "steps": 1}})
    return Simulation.from_case(case), n


def _lattice_shell(support_radius) -> np.ndarray:
    """Distances from a lattice site to its neighbours within the support radius."""
    ijk = np.array([(i, j, k) for i in range(-4, 5) for j in range(-4, 5) for k in range(-4, 5)
                    if (i, j, k) != (0, 0, 0)])
    r = DX * np.sqrt((ijk**2).sum(axis=1))
    return r[r < support_radius]


def test_virial_pressure_of_uniform_block_is_the_eos_pressure():
    sim, n = _bulk_block(0.0)
    vp = virial_pressure(sim, [0.5 * n * DX] * 3, 3 * DX)
    p_eos = float(sim.fluid_pres.mean())
    rho = float(sim.fluid_rho.mean())
    # exact: W_i = -(m P / rho^2) m sum_j r_ij . grad W_ij over the lattice
    per_particle = -sim.mass**2 * p_eos / rho**2 * sum(
        kernel_derivative(r, sim.h, sim.kernel) * r for r in _lattice_shell(sim.h))
    expect = vp.n_particles * per_particle / (3 * 4 / 3 * math.pi * (3 * DX) ** 3)
    assert vp.pressure == pytest.approx(expect, rel=1e-9)
    # physics: the virial of the SPH pressure forces is the EOS pressure, to the
    # lattice's SPH estimate of sum_j (m/rho) r_ij . grad W_ij = -3 (-3.08 here)
    particles_volume = vp.n_particles * sim.mass / rho
    assert vp.pressure * (4 / 3 * math.pi * (3 * DX) ** 3) / particles_volume == pytest.approx(
        p_eos, rel=0.04)
    assert vp.kinetic == 0.0


def test_virial_pressure_includes_the_cohesive_pair_force():
    # s_ff = 3.5e-6 N: the attractive pair force (Eq. 11) adds sum_j r F(r) / 2 per
    # particle to the virial: exact lattice sums for both parts
    strength = 3.5e-6
    sim, n = _bulk_block(strength)
    vp = virial_pressure(sim, [0.5 * n * DX] * 3, 3 * DX)
    ratio = sim.case.forces.fluid_fluid_ratio
    shell = _lattice_shell(sim.h)
    p_eos, rho = float(sim.fluid_pres.mean()), float(sim.fluid_rho.mean())
    eos_part = -sim.mass**2 * p_eos / rho**2 * sum(kernel_derivative(r, sim.h, sim.kernel) * r
                                                   for r in shell)
    pair_part = 0.5 * float(np.sum(shell * forces.pair_force_curve(shell, sim.h, strength, ratio)))
    volume = 4 / 3 * math.pi * (3 * DX) ** 3
    assert vp.pressure == pytest.approx(vp.n_particles * (eos_part + pair_part) / (3 * volume),
                                        rel=1e-9)
    # the pair part is the cohesive pressure of the liquid, of SPEC.md §4's order
    # ("about -3 kPa"): about -3.6 kPa here
    pair_pressure = vp.n_particles * pair_part / (3 * volume)
    assert -5e3 < pair_pressure < -2e3


def test_edge_clearance_of_a_cap_and_of_liquid_run_to_the_plate_end():
    """The distance from the liquid to the end of the solid: an obtuse cap of sphere
    radius R centred at (x0, z0) on a plate |x|, |z| <= L, |x0| > |z0|, has clearance
    L - |x0| - R (its equator is its widest part); liquid run
    along a groove to the plate's end has none; periodic axes have no end."""
    g = np.arange(-40, 41) * DX                                # plate |x|, |z| <= 2 mm
    solid = np.stack(np.meshgrid(g, [-DX, 0.0], g, indexing="ij"), -1).reshape(-1, 3)
    cap = spherical_cap(120.0, radius=8e-4, plane=0.5 * DX)
    shifted = cap + [3e-4, 0.0, -2e-4]
    assert edge_clearance(shifted, solid) == pytest.approx(2e-3 - 3e-4 - cap[:, 0].max(), abs=1e-12)
    assert edge_clearance(shifted, solid) == pytest.approx(2e-3 - 3e-4 - 8e-4, abs=0.1 * DX)
    groove = np.column_stack([np.zeros(81), np.full(81, -0.5 * DX), g])   # along z, end to end
    wicked = np.vstack([cap, groove])
    assert edge_clearance(wicked, solid) == pytest.approx(0.0, abs=1e-12)
    assert edge_clearance(wicked, solid, periodic_z=True) == pytest.approx(
        edge_clearance(cap, solid, periodic_z=True))
    assert edge_clearance(wicked, solid, periodic_x=True, periodic_z=True) == math.inf


def test_fluid_inside_the_solid_lattice_is_counted():
    from pfsph.geometry import solid_plate
    from pfsph.measure.droplet import inside_solid_lattice
    from pfsph.rough import PAPER_SURFACES, RoughSurface, rough_surface_points
    dx = 1e-4
    # flat plate: top layer at y = 0, 5 layers, columns at x, z = -8 ... 8 dx
    plate = solid_plate((-8e-4, 8e-4), (-8e-4, 8e-4), 0.0, 4e-4, dx)
    pts = np.array([[0.0, 1e-4, 0.0],        # on the wall: out
                    [0.0, -0.2e-4, 0.0],     # less than dx/4 below the top layer: out
                    [0.0, -0.3e-4, 0.0],     # in
                    [5e-5, -2.5e-4, 5e-5],   # deep in, between lattice sites: in
                    [8.2e-4, -2e-4, 0.0],    # 0.2 dx outside the outer column: out
                    [7.7e-4, -2e-4, 0.0],    # between the outer two columns: in
                    [0.0, -3.8e-4, 0.0]])    # within dx/4 of the bottom layer: out
    np.testing.assert_array_equal(inside_solid_lattice(plate, pts, dx),
                                  [False, False, True, True, False, True, False])
    # medium bars (0.2 mm wide, 0.25 mm apart, 0.2 mm high) at dx = 5e-5: a bar's outer
    # columns are where the lattice puts them, not at the nominal edge x = +-0.1 mm
    dx = 5e-5
    surface = RoughSurface(**PAPER_SURFACES["rectangular_medium"])
    solid = rough_surface_points(surface, (-1e-3, 1e-3), (-5e-4, 5e-4), 2e-4, dx)
    block = solid[(np.abs(solid[:, 0]) < 2e-4) & (solid[:, 1] > -1e-4)]
    wall = block[:, 0].max()                                  # the bar's outer column
    y = -1e-4 + 0.5 * dx                                      # half-way up the bar
    pts = np.array([[wall - 0.5 * dx, y, 0.0],                # inside the bar: in
                    [wall + 0.3 * dx, y, 0.0],                # beside it, in the gap: out
                    [wall + 0.9 * dx, y, 0.0],                # where liquid sits: out
                    [wall - 0.2 * dx, y, 0.0]])               # within dx/4 of the wall: out
    np.testing.assert_array_equal(inside_solid_lattice(solid, pts, dx), [True, False, False, False])
    # no solid, or a bad margin
    assert not inside_solid_lattice(np.zeros((0, 3)), pts, dx).any()
    with pytest.raises(ValueError, match="margin"):
        inside_solid_lattice(solid, pts, dx, margin=0.5)
