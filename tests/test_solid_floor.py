"""The "floored" solid density mode (pfsph.solid_floor): flat-wall layer densities
against brute-force sums on a real plate, depth layers against a brute-force search for
the nearest empty lattice site, and what the floor changes (roughness edges) and what
it leaves alone (a flat wall away from its edges)."""
import itertools
import math

import numpy as np
import pytest

from pfsph import physics
from pfsph.case import CaseError, case_from_dict
from pfsph.geometry import solid_plate
from pfsph.kernels import kernel_id
from pfsph.rough import PAPER_SURFACES, RoughSurface, rough_surface_points
from pfsph.simulation import Simulation
from pfsph.solid_floor import depth_layers, flat_wall_layer_densities, floored_solid_part

DX = 5e-5
H = 3.42 * DX
MASS = 1000.0 * DX**3
WENDLAND = kernel_id("wendland_c2")


def _brute_density(points, sources, h=H, mass=MASS):
    """Eq. 13 written out with the Wendland C2 kernel: sum over all ``sources`` (self
    included) of m W(r)."""
    q = np.linalg.norm(points[:, None, :] - sources[None, :, :], axis=2) / h
    w = 21.0 / (2.0 * math.pi * h**3) * np.clip(1.0 - q, 0.0, None) ** 4 * (1.0 + 4.0 * q)
    return mass * w.sum(axis=1)


def _plate(half=10, layers=9):
    return solid_plate((-half * DX, half * DX), (-half * DX, half * DX), 0.0, (layers - 1) * DX, DX)


def test_flat_layer_densities_equal_sums_over_a_real_plate():
    flat = flat_wall_layer_densities(DX, H, WENDLAND, MASS)
    assert len(flat) == math.floor(H / DX) + 2
    plate = _plate()
    centre_column = plate[(np.abs(plate[:, 0]) < 1e-12) & (np.abs(plate[:, 2]) < 1e-12)]
    centre_column = centre_column[np.argsort(-centre_column[:, 1])]    # top layer first
    brute = _brute_density(centre_column[:len(flat)], plate)
    np.testing.assert_allclose(flat, brute, rtol=1e-12)
    # the top layer misses half its support, the next much less, the bulk nothing
    assert flat[0] < 0.75 * flat[-1] < flat[1] < flat[-1]
    assert np.all(np.diff(flat) >= 0.0)


def _brute_depth(points, dx=DX, reach=5):
    """floor(d / dx) - 1 with d the distance to the nearest lattice site without solid,
    found by trying every site within ``reach`` spacings."""
    sites = {tuple(s) for s in np.rint(points / dx).astype(int)}
    offsets = [o for o in itertools.product(range(-reach, reach + 1), repeat=3)
               if 0 < o[0] ** 2 + o[1] ** 2 + o[2] ** 2 <= reach ** 2]
    out = []
    for s in np.rint(points / dx).astype(int):
        d2 = min(o[0] ** 2 + o[1] ** 2 + o[2] ** 2 for o in offsets
                 if (s[0] + o[0], s[1] + o[1], s[2] + o[2]) not in sites)
        out.append(math.floor(math.sqrt(d2) + 1e-9) - 1)
    return np.array(out)


def test_depth_layers_equal_a_brute_force_search():
    s = RoughSurface(**PAPER_SURFACES["dual_rectangular_fine"])
    pts = rough_surface_points(s, (-4 * DX, 4 * DX), (-4 * DX, 4 * DX), 4 * DX, DX)
    layers = depth_layers(pts, DX)
    np.testing.assert_array_equal(layers, _brute_depth(pts))
    assert set(np.unique(layers)) >= {0, 1, 2}
    # the particle order does not matter
    perm = np.random.default_rng(1).permutation(len(pts))
    np.testing.assert_array_equal(depth_layers(pts[perm], DX), layers[perm])


def test_floor_keeps_a_flat_wall_and_raises_its_edges():
    plate = _plate()
    part = _brute_density(plate, plate)
    floored = floored_solid_part(part, plate, DX, H, WENDLAND, MASS)
    flat = flat_wall_layer_densities(DX, H, WENDLAND, MASS)
    assert np.all(floored >= part)
    # away from the sides (more than h in x and z) nothing changes
    inner = (np.abs(plate[:, 0]) < 10 * DX - H) & (np.abs(plate[:, 2]) < 10 * DX - H)
    np.testing.assert_allclose(floored[inner], part[inner], rtol=1e-12)
    # a top corner of the plate misses three quarters of its support: raised to the
    # flat top layer's value
    corner = np.flatnonzero((plate[:, 0] > 9.5 * DX) & (plate[:, 2] > 9.5 * DX)
                            & (plate[:, 1] > -0.5 * DX))
    assert len(corner) == 1
    assert part[corner[0]] < 0.7 * flat[0]
    assert np.isclose(floored[corner[0]], flat[0], rtol=1e-12)


def test_floor_on_the_fine_dual_rectangular_blocks():
    s = RoughSurface(**PAPER_SURFACES["dual_rectangular_fine"])
    pts = rough_surface_points(s, (-12 * DX, 12 * DX), (-12 * DX, 12 * DX), 4 * DX, DX)
    part = _brute_density(pts, pts)
    floored = floored_solid_part(part, pts, DX, H, WENDLAND, MASS)
    flat = flat_wall_layer_densities(DX, H, WENDLAND, MASS)
    layers = depth_layers(pts, DX)
    away = np.all(np.abs(pts[:, [0, 2]]) < 12 * DX - H, axis=1)      # not at the patch's sides
    surface = away & (layers == 0)
    # summed, the block edges are far less dense than a flat wall's top layer ...
    assert part[surface].min() < 0.6 * flat[0]
    # ... floored, no surface particle is below it, and every raised one sits on it
    assert floored[surface].min() >= flat[0] * (1 - 1e-12)
    raised = floored > part * (1 + 1e-12)
    np.testing.assert_allclose(floored[raised], flat[np.minimum(layers[raised], len(flat) - 1)],
                               rtol=1e-12)
    # the pit floors (concave, denser than a flat wall) keep their summed value
    pit_floor = away & (np.abs(pts[:, 1] - (s.top - s.depth)) < 1e-12) & (layers == 0)
    assert pit_floor.any()
    np.testing.assert_array_equal(floored[pit_floor], part[pit_floor])
    assert np.all(part[pit_floor] >= flat[0] * (1 - 1e-12))


def test_off_lattice_or_doubled_solid_is_refused():
    plate = _plate(half=3, layers=3)
    shifted = plate.copy()
    shifted[5, 0] += 0.3 * DX
    with pytest.raises(CaseError, match="0.3 dx off"):
        depth_layers(shifted, DX)
    with pytest.raises(CaseError, match="share a lattice site"):
        depth_layers(np.vstack([plate, plate[:1]]), DX)


def test_simulation_with_the_floored_mode():
    bodies = [{"kind": "solid_plate", "x_range": [-10 * DX, 10 * DX], "z_range": [-10 * DX, 10 * DX],
               "top": 0.0, "thickness": 8 * DX},
              {"kind": "fluid_sphere", "centre": [0.0, 4 * DX, 0.0], "radius": 3 * DX}]
    sims = {}
    for mode in ("summation", "floored"):
        d = {"resolution": {"lattice_spacing": DX}, "bodies": bodies, "model": {"solid_density": mode},
             "time": {"time_step": 1e-7, "steps": 10}}
        sim = Simulation.from_case(case_from_dict(d))
        for _ in range(3):
            sim.step()
        sims[mode] = sim
    summed, floored = sims["summation"], sims["floored"]
    assert floored.solid_mode == physics.FLOORED
    np.testing.assert_array_equal(summed.solid_pos, floored.solid_pos)
    flat = flat_wall_layer_densities(DX, H, WENDLAND, MASS)
    assert summed.solid_part.min() < 0.7 * flat[0]
    assert floored.solid_part.min() >= flat[0] * (1 - 1e-12)
    # under the droplet, far from the plate's sides, the two modes are the same model:
    # the same summed density (solid part + fluid part) on the same particles
    under = np.all(np.abs(floored.solid_pos[:, [0, 2]]) < 10 * DX - H, axis=1)
    assert floored.active_solid.size > 0
    np.testing.assert_allclose(floored.solid_rho[under], summed.solid_rho[under], rtol=1e-9)
    wet = np.zeros(floored.n_solid, bool)
    wet[floored.active_solid] = True
    # the listed solids (fluid within h + skin) add their fluid part
    assert np.all(floored.solid_rho[wet] >= floored.solid_part[wet])
    assert np.any(floored.solid_rho[wet] > floored.solid_part[wet] + 50.0)
    p = physics.pressure_from_density(floored.solid_rho, floored.rho0, floored.c, floored.gamma)
    np.testing.assert_allclose(floored.solid_pres, p, rtol=1e-9, atol=1e-6)


def test_thin_plate_middle_layer_is_raised_by_the_missing_bottom_row():
    # 5 layers (Table I's and the rough bases' thickness): the middle particle misses
    # the row 3 dx below as well as the one 3 dx above, so it sits below flat[2] by one
    # row's sum (flat[3] - flat[2], 1.4e-4 of it) and is raised to flat[2]; the top
    # and second layers are exactly the half-space values and stay
    plate = _plate(layers=5)
    part = _brute_density(plate, plate)
    floored = floored_solid_part(part, plate, DX, H, WENDLAND, MASS)
    flat = flat_wall_layer_densities(DX, H, WENDLAND, MASS)
    inner = (np.abs(plate[:, 0]) < 10 * DX - H) & (np.abs(plate[:, 2]) < 10 * DX - H)
    middle = inner & np.isclose(plate[:, 1], -2 * DX)
    upper = inner & (plate[:, 1] > -1.5 * DX)
    np.testing.assert_allclose(part[middle], flat[2] - (flat[3] - flat[2]), rtol=1e-12)
    np.testing.assert_allclose(floored[middle], flat[2], rtol=1e-12)
    assert 1e-4 < (flat[3] - flat[2]) / flat[2] < 2e-4
    np.testing.assert_allclose(floored[upper], part[upper], rtol=1e-12)


def test_periodic_axes_are_wrapped():
    # a plate spanning a periodic box in x (and z): seen across the seam, its x sides
    # are not edges, so the depths equal those of the middle copy of three copies
    n = 8
    plate = solid_plate((0.0, (n - 1) * DX), (0.0, (n - 1) * DX), 0.0, 6 * DX, DX)
    length = n * DX
    wrapped = depth_layers(plate, DX, periodic_lengths=(length, None, length))
    tiled = np.vstack([plate + [i * length, 0.0, k * length] for i in (-1, 0, 1) for k in (-1, 0, 1)])
    np.testing.assert_array_equal(wrapped, depth_layers(tiled, DX)[4 * len(plate):5 * len(plate)])
    np.testing.assert_array_equal(wrapped, np.rint(-plate[:, 1] / DX).astype(int).clip(0, 3)
                                  .clip(max=np.rint((plate[:, 1] + 6 * DX) / DX).astype(int)))
    open_sides = depth_layers(plate, DX)
    assert np.all(open_sides <= wrapped) and np.any(open_sides < wrapped)
    # a periodic length that is not a whole number of spacings: treated as open
    np.testing.assert_array_equal(depth_layers(plate, DX, periodic_lengths=(length + 0.5 * DX, None, None)),
                                  depth_layers(plate, DX, periodic_lengths=(None, None, None)))


def test_depths_are_found_per_body():
    # a second plate half a spacing off the first one's lattice (a wall that has slid
    # past a static one): refused as one lattice, floored body by body
    lower = _plate(half=4, layers=5)
    upper = lower + [0.5 * DX, 9 * DX, 0.0]
    both = np.vstack([lower, upper])
    part = _brute_density(both, both)
    with pytest.raises(CaseError, match="0.5 dx off"):
        floored_solid_part(part, both, DX, H, WENDLAND, MASS)
    groups = np.repeat([0, 1], len(lower))
    floored = floored_solid_part(part, both, DX, H, WENDLAND, MASS, groups=groups)
    alone = floored_solid_part(part[:len(lower)], lower, DX, H, WENDLAND, MASS)
    np.testing.assert_array_equal(floored[:len(lower)], alone)
    np.testing.assert_allclose(floored[len(lower):], alone, rtol=1e-12)     # the same plate


def test_a_run_with_a_moving_wall_resumes_with_its_solid_parts():
    # a static and a sliding plate, periodic in x and z: a state taken after the wall
    # moved (off the static lattice by 0.003 dx) resumes with the stored solid parts and
    # continues bitwise
    bodies = [{"kind": "solid_box", "lower": [0.0, -4 * DX, 0.0], "upper": [11 * DX, 0.0, 11 * DX]},
              {"kind": "solid_box", "lower": [0.0, 8 * DX, 0.0], "upper": [11 * DX, 12 * DX, 11 * DX],
               "velocity": [0.3, 0.0, 0.0]},
              {"kind": "fluid_box", "lower": [0.0, DX, 0.0], "upper": [11 * DX, 7 * DX, 11 * DX]}]
    d = {"resolution": {"lattice_spacing": DX}, "bodies": bodies, "model": {"solid_density": "floored"},
         "forces": {"fluid_fluid_strength": 0.0, "solid_fluid_strength": 0.0},
         "gravity": {"vector": [0.0, 0.0, 0.0]}, "material": {"viscosity": 0.1},
         "domain": {"lower": [0.0, -6 * DX, 0.0], "upper": [12 * DX, 14 * DX, 12 * DX],
                    "periodic_x": True, "periodic_z": True},
         "time": {"time_step": 1e-7, "steps": 10}}
    sim = Simulation.from_case(case_from_dict(d))
    flat = flat_wall_layer_densities(DX, H, WENDLAND, MASS)
    # periodic in x and z, 5 layers: the slabs' faces sit on flat[0], the next layers on
    # flat[1] and the middle layers are raised to flat[2]
    np.testing.assert_allclose(np.unique(np.round(sim.solid_part, 6)), flat[[0, 1, 2]], rtol=1e-8)
    for _ in range(5):
        sim.step()
    sim.rebuild()
    resumed = Simulation.from_state(sim.case, {k: np.copy(v) for k, v in sim.state_arrays().items()})
    np.testing.assert_array_equal(resumed.solid_part, sim.solid_part)
    for _ in range(3):
        sim.step()
        resumed.step()
    np.testing.assert_array_equal(resumed.fluid_pos, sim.fluid_pos)
    np.testing.assert_array_equal(resumed.solid_rho, sim.solid_rho)
