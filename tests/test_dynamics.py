"""Dynamics of the PF-SPH solver: conservation, equilibrium, time integration (Eq. 16-17),
a relaxing droplet and the solid-density treatment (Eq. 13).

Systems are coarse (lattice_spacing 1e-4 m, h = 3.42e-4 m) and small (a few hundred
to ~2600 particles) so the whole file runs in seconds once numba's cache is warm.
"""
import math

import numpy as np
import pytest

from pfsph import integrator, physics
from pfsph.case import case_from_dict
from pfsph.kernels import kernel_id, kernel_value
from pfsph.simulation import Simulation

DX = 1e-4


def _case(bodies, *, dt=1e-6, steps=100, domain=None, model=None, relaxation=None,
          guard=None, gravity=0.0):
    d = {"resolution": {"lattice_spacing": DX}, "gravity": {"magnitude": gravity},
         "bodies": bodies, "time": {"time_step": dt, "steps": steps}}
    if domain is not None:
        d["domain"] = domain
    if model is not None:
        d["model"] = model
    if relaxation is not None:
        d["relaxation"] = relaxation
    if guard is not None:
        d["guard"] = guard
    return case_from_dict(d)


def _by_id(sim, array):
    """``array`` (a fluid array of ``sim``) in fluid-id order."""
    out = np.empty_like(array)
    out[sim.fluid_id] = array
    return out


def test_gravity_above_a_plane_acts_on_the_fluid_above_it_only():
    # [gravity] above = y0: the fluid above y0 is accelerated by g on top of the pair
    # forces, the fluid at or below it is not; the pair forces cancel in the sum, so the
    # total force is the pressed part's weight (what presses on the plane, M g)
    bodies = [{"kind": "fluid_sphere", "centre": [0, 0, 0], "radius": 5e-4}]
    g, y0 = np.array([0.0, -300.0, 0.0]), 1.5e-4
    free = Simulation.from_case(_case(bodies))
    pressed = Simulation.from_case(case_from_dict({
        "resolution": {"lattice_spacing": DX}, "bodies": bodies,
        "gravity": {"vector": list(g), "above": y0}, "time": {"time_step": 1e-6, "steps": 100}}))
    assert pressed.case.gravity_above == y0
    free.compute_rhs(free.fluid_vel)
    pressed.compute_rhs(pressed.fluid_vel)
    np.testing.assert_array_equal(pressed.fluid_pos, free.fluid_pos)
    above = pressed.fluid_pos[:, 1] > y0
    assert 50 < above.sum() < len(above) - 50
    scale = np.abs(free.fluid_acc).max()
    np.testing.assert_allclose(pressed.fluid_acc[above] - free.fluid_acc[above],
                               np.broadcast_to(g, (above.sum(), 3)), atol=1e-12 * scale)
    np.testing.assert_allclose(pressed.fluid_acc[~above], free.fluid_acc[~above], atol=1e-12 * scale)
    total = pressed.mass * pressed.fluid_acc.sum(axis=0)
    np.testing.assert_allclose(total, pressed.mass * above.sum() * g,
                               atol=1e-9 * pressed.mass * np.abs(pressed.fluid_acc).sum())


# ------------------------------------------------------------------ momentum conservation
@pytest.mark.parametrize("kernel", ["wendland_c2", "lucy"])
def test_pair_forces_conserve_momentum(kernel):
    # every term of Eq. 9 is antisymmetric in i <-> j, so without gravity, solid or
    # damping sum_i m a_i vanishes up to rounding (~1e-16 relative), whatever the
    # velocities.  The lattice start is violent (surface particles reach a few m/s in
    # 50 us at this resolution), so the speed guard is raised: it is not under test.
    case = _case([{"kind": "fluid_sphere", "centre": [0, 0, 0], "radius": 5e-4}],
                 model={"kernel": kernel}, guard={"max_speed": 50.0})
    sim = Simulation.from_case(case)
    assert sim.n_fluid > 400
    rng = np.random.default_rng(42)
    sim.fluid_vel[:] = rng.normal(0.0, 0.05, sim.fluid_vel.shape)
    sim.compute_rhs(sim.fluid_vel)
    ma = sim.mass * sim.fluid_acc
    assert np.abs(ma).sum() > 0
    assert np.all(np.abs(ma.sum(axis=0)) <= 1e-12 * np.abs(ma).sum())
    # the viscous term is really active: other velocities give other accelerations,
    # of the order nu |v| / dx^2 = 1.3e-6 * 0.05 / 1e-8 ~ 6 m/s^2 (rounding: ~1e-10)
    a_moving = sim.fluid_acc.copy()
    sim.compute_rhs(np.zeros_like(sim.fluid_vel))
    assert np.abs(a_moving - sim.fluid_acc).max() > 1.0
    sim.compute_rhs(sim.fluid_vel)

    p0 = sim.mass * sim.fluid_vel.sum(axis=0)
    scale = sim.mass * np.abs(sim.fluid_vel).sum()
    assert np.linalg.norm(p0) > 1e-3 * scale      # a non-trivial initial momentum
    for _ in range(50):
        sim.step()
    p = sim.diagnostics()["momentum"]
    np.testing.assert_allclose(p, p0, rtol=0, atol=1e-12 * scale)
    assert sim.n_rebuilds > 1          # the lists were rebuilt (and arrays re-sorted) on the way


# ------------------------------------------------------------------ fluid at rest
def test_periodic_lattice_at_rest_stays_at_rest():
    # a fluid_box that fills a triply periodic box: box [0, n dx)^3, body [0, (n-1) dx]
    # gives n lattice planes per axis, none duplicated by wrapping.  n = 12 is the
    # smallest box with 3 (h + skin) = 1.13e-3 m per periodic axis.
    n = 12
    box = {"lower": [0.0] * 3, "upper": [n * DX] * 3,
           "periodic_x": True, "periodic_y": True, "periodic_z": True}
    body = {"kind": "fluid_box", "lower": [0.0] * 3, "upper": [(n - 1) * DX] * 3}
    sim = Simulation.from_case(_case([body], domain=box, dt=1e-6))
    assert sim.n_fluid == n**3
    idx = np.rint(sim.fluid_pos / DX).astype(int)
    assert len({tuple(i) for i in idx}) == n**3 and idx.min() == 0 and idx.max() == n - 1
    # a body reaching the upper face gives the same particles (both ends wrap together)
    body_full = dict(body, upper=[n * DX] * 3)
    sim_full = Simulation.from_case(_case([body_full], domain=box, dt=1e-6))
    assert sim_full.n_fluid == n**3
    # every particle sees the same neighbourhood: one density, no net force
    rho = sim.fluid_rho
    assert np.ptp(rho) <= 1e-12 * rho.mean()
    w_sum = sum(kernel_value(DX * math.sqrt(i * i + j * j + k * k), sim.h, sim.kernel)
                for i in range(-4, 5) for j in range(-4, 5) for k in range(-4, 5))
    assert rho.mean() == pytest.approx(sim.mass * w_sum, rel=1e-12)

    pos0 = _by_id(sim, sim.fluid_pos).copy()
    for _ in range(100):
        sim.step()
    pos = _by_id(sim, sim.fluid_pos)
    moved = pos - pos0
    moved -= n * DX * np.rint(moved / (n * DX))      # a wrap across the box is no motion
    assert np.abs(sim.fluid_vel).max() < 1e-9
    assert np.abs(moved).max() < 1e-12
    assert np.ptp(sim.fluid_rho) <= 1e-12 * rho.mean()


# ------------------------------------------------------------------ integrator (Eq. 16)
def _oscillator(dt, t_end, omega, x0, v0):
    """Integrate a = -omega^2 x with kick_drift / final_kick; returns x, v at t_end."""
    pos = x0.copy()
    vel = v0.copy()
    acc = -omega**2 * pos
    ref = pos.copy()
    lower = np.full(3, -10.0)
    length = np.full(3, 20.0)
    periodic = np.zeros(3, dtype=np.bool_)
    vbar = np.empty_like(vel)
    disp2 = np.empty(pos.shape[0])
    n = int(round(t_end / dt))
    assert abs(n * dt - t_end) < 1e-12
    for _ in range(n):
        integrator.kick_drift(pos, vel, acc, dt, ref, lower, length, periodic, vbar, disp2)
        acc = -omega**2 * pos
        integrator.final_kick(vel, acc, dt)
    return pos, vel


def test_velocity_verlet_is_second_order():
    rng = np.random.default_rng(3)
    omega = 2.0 * math.pi
    x0 = rng.uniform(-1, 1, (5, 3))
    v0 = rng.uniform(-1, 1, (5, 3))
    t_end = 1.0                                    # one period
    exact_x = x0 * math.cos(omega * t_end) + v0 / omega * math.sin(omega * t_end)
    exact_v = -x0 * omega * math.sin(omega * t_end) + v0 * math.cos(omega * t_end)
    errors_x, errors_v = [], []
    for dt in (0.02, 0.01, 0.005):
        x, v = _oscillator(dt, t_end, omega, x0, v0)
        errors_x.append(np.abs(x - exact_x).max())
        errors_v.append(np.abs(v - exact_v).max())
    for err in (errors_x, errors_v):
        assert err[0] < 0.05                       # small, not just scaling
        for coarse, fine in zip(err, err[1:]):
            assert coarse / fine == pytest.approx(4.0, rel=0.05)


def test_kick_drift_substeps_and_displacement():
    rng = np.random.default_rng(8)
    pos = rng.uniform(0.0, 1.0, (6, 3))
    vel = rng.normal(size=(6, 3))
    acc = rng.normal(size=(6, 3))
    dt = 0.01
    ref = pos.copy()
    p0, v0 = pos.copy(), vel.copy()
    vbar = np.empty_like(vel)
    disp2 = np.empty(6)
    closing = integrator.kick_drift(pos, vel, acc, dt, ref, np.zeros(3), np.ones(3) * 10,
                                    np.zeros(3, dtype=np.bool_), vbar, disp2)
    np.testing.assert_allclose(vbar, v0 + dt * acc, rtol=1e-15, atol=1e-15)       # Eq. 16b
    np.testing.assert_allclose(vel, v0 + 0.5 * dt * acc, rtol=1e-15, atol=1e-15)  # Eq. 16a
    np.testing.assert_allclose(pos, p0 + dt * (v0 + 0.5 * dt * acc), rtol=1e-15, atol=1e-15)
    step = np.sort(np.linalg.norm(pos - p0, axis=1))
    assert closing == pytest.approx(step[-1] + step[-2], rel=1e-12)
    np.testing.assert_allclose(disp2, np.sum((pos - p0) ** 2, axis=1), rtol=1e-12)
    v_half = vel.copy()
    a_new = rng.normal(size=(6, 3))
    integrator.final_kick(vel, a_new, dt)
    np.testing.assert_allclose(vel, v_half + 0.5 * dt * a_new, rtol=1e-15, atol=1e-15)  # Eq. 16d


def test_kick_drift_wraps_periodic_axes():
    # one particle crosses the upper x face of a periodic box [0, 1): it re-enters at
    # the bottom and its displacement since ref_pos is the short (minimum-image) one
    pos = np.array([[0.999, 0.5, 0.5], [0.5, 0.5, 0.5]])
    vel = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 0.0]])
    acc = np.zeros((2, 3))
    ref = pos.copy()
    closing = integrator.kick_drift(pos, vel, acc, 0.002, ref, np.zeros(3), np.ones(3),
                                    np.array([True, False, False]), np.empty((2, 3)), np.empty(2))
    assert pos[0, 0] == pytest.approx(0.001, abs=1e-12)
    assert closing == pytest.approx(0.002, abs=1e-12)


def test_time_step_limits_eq17():
    h, c, mu, amax, rho_min = 1.71e-4, 4.5, 0.001296, 2.5e3, 950.0
    lim = integrator.time_step_limits(h, c, mu, amax, rho_min)
    assert lim["sound_speed"] == pytest.approx(0.25 * h / (3 * c), rel=1e-14)
    assert lim["acceleration"] == pytest.approx(0.25 * math.sqrt(h / (3 * amax)), rel=1e-14)
    assert lim["viscous"] == pytest.approx(rho_min * h**2 / (9 * mu), rel=1e-14)
    # the paper's dt ~ 9.26e-7 s obeys the sound-speed limit (3.17e-6 s)
    assert 9.26e-7 < lim["sound_speed"] == pytest.approx(3.1667e-6, rel=1e-4)
    none = integrator.time_step_limits(h, c, 0.0, 0.0, rho_min)
    assert none["acceleration"] == math.inf and none["viscous"] == math.inf


# ------------------------------------------------------------------ relaxing droplet
_N_DIR = 400
_k = np.arange(_N_DIR) + 0.5
_polar = np.arccos(1.0 - 2.0 * _k / _N_DIR)
_azim = math.pi * (1.0 + math.sqrt(5.0)) * _k
DIRECTIONS = np.column_stack([np.cos(_azim) * np.sin(_polar), np.sin(_azim) * np.sin(_polar),
                              np.cos(_polar)])          # near-uniform (Fibonacci) unit vectors


def _shape(pos):
    """(gyration anisotropy lambda_max/lambda_min - 1, support-function asphericity
    std(s)/mean(s) with s(u) = max_i x_i.u over many directions u, mean s)."""
    x = pos - pos.mean(axis=0)
    ev = np.linalg.eigvalsh(x.T @ x / len(x))
    s = (x @ DIRECTIONS.T).max(axis=0)
    return ev.max() / ev.min() - 1.0, s.std() / s.mean(), s.mean()


def test_relaxing_droplet_stays_together_and_round():
    # R = 6 dx (925 particles), zero gravity, damped relaxation over the whole run
    # (500 steps of 2e-6 s = 1 ms = 10 damping times).
    #
    # Shape measure: the gyration tensor of a start with cubic symmetry is isotropic
    # by symmetry (its eigenvalue ratio is 1 to rounding and stays so while the
    # symmetry lasts), so it cannot see the lattice's cubic (l = 4) anisotropy.  The
    # support function s(u) = max_i x_i.u can: a cube has std(s)/mean(s) = 0.101, the
    # lattice sphere 0.012 (lattice steps).  Measured on this run it does *not* fall:
    # the damped droplet settles into a slightly faceted state, 0.018 after 1 ms
    # (0.028 after 4 ms), i.e. it stays round but does not become rounder than the
    # lattice start.  The threshold 0.035 is a third of the cube's value and lies
    # above everything measured, so it catches a droplet that squares up or
    # deforms (a lost or wrongly-forced surface layer), not lattice noise.
    R = 6e-4
    case = _case([{"kind": "fluid_sphere", "centre": [0, 0, 0], "radius": R}], dt=2e-6,
                 steps=500, relaxation={"duration": 1.0e-3, "damping_time": 1e-4})
    sim = Simulation.from_case(case)
    n0 = sim.n_fluid
    i = np.arange(-6, 7)
    assert n0 == np.count_nonzero(i[:, None, None]**2 + i[None, :, None]**2
                                  + i[None, None, :]**2 <= 36)   # lattice points, |r| <= 6 dx
    gyr0, asph0, _ = _shape(sim.fluid_pos)
    assert gyr0 < 1e-12 and asph0 < 0.015
    peak_speed = 0.0
    for step in range(1, 501):
        sim.step()
        peak_speed = max(peak_speed, sim.report.max_speed)
        if step % 100 == 0:
            d = sim.diagnostics()
            assert d["n_isolated"] == 0
            # total momentum is zero at the start and conserved (damping -v/tau keeps
            # it zero), so the centre of mass stays put up to rounding (~1e-19 m)
            assert np.abs(d["centre_of_mass"]).max() < 1e-12
            gyr, asph, _ = _shape(sim.fluid_pos)
            assert gyr < 1e-6
            assert asph < 0.035
    d = sim.diagnostics()
    assert sim.n_fluid == n0 and sorted(sim.fluid_id.tolist()) == list(range(n0))
    assert d["n_isolated"] == 0 and d["n_outside"] == 0
    # compact: nobody far outside the initial radius (surface particles are pulled in)
    r = np.linalg.norm(sim.fluid_pos - sim.fluid_pos.mean(axis=0), axis=1)
    assert r.max() < R
    # settled: the lattice start reaches ~2 m/s, the damping leaves a few cm/s after
    # 10 damping times (0.04 m/s measured); 10 % of the peak leaves a wide margin
    assert peak_speed > 0.5
    assert d["max_speed"] < 0.1 * peak_speed
    gyr, asph, _ = _shape(sim.fluid_pos)
    assert asph < 0.035


# ------------------------------------------------------------------ solid density
PLATE = {"kind": "solid_plate", "x_range": [-8e-4, 8e-4], "z_range": [-8e-4, 8e-4],
         "top": 0.0, "thickness": 8e-4}          # 17 x 9 x 17 lattice sites


def _brute_density(points, sources, mass, h, kernel):
    """Eq. 13 by brute force: sum over all ``sources`` (self included) of m W(r)."""
    q = np.linalg.norm(points[:, None, :] - sources[None, :, :], axis=2) / h
    omq = np.clip(1.0 - q, 0.0, None)
    if kernel == kernel_id("wendland_c2"):
        w = 21.0 / (2.0 * math.pi * h**3) * omq**4 * (1.0 + 4.0 * q)
    else:
        w = 105.0 / (16.0 * math.pi * h**3) * (1.0 + 3.0 * q) * omq**3
    return mass * w.sum(axis=1)


def _closest(points, target):
    return int(np.argmin(np.linalg.norm(points - np.asarray(target), axis=1)))


def test_reference_solid_density_stays_rho0():
    drop = {"kind": "fluid_sphere", "centre": [0.0, 5e-4, 0.0], "radius": 4e-4}
    sim = Simulation.from_case(_case([PLATE, drop], model={"solid_density": "reference"}))
    assert sim.solid_mode == physics.REFERENCE
    assert sim.fs.n_pairs > 0                     # the droplet does see the wall
    for _ in range(20):
        sim.step()
        assert np.all(sim.solid_rho == sim.rho0)
        assert np.all(sim.solid_pres == 0.0)
        assert np.all(sim.solid_q == 0.0)


def test_summation_solid_density():
    far = {"kind": "fluid_sphere", "centre": [0.0, 3e-3, 0.0], "radius": 3e-4}
    sim = Simulation.from_case(_case([PLATE, far]))
    assert sim.solid_mode == physics.SUMMATION
    assert sim.n_solid == 17 * 9 * 17
    assert sim.fs.n_pairs == 0 and sim.active_solid.size == 0
    for _ in range(3):
        sim.step()
    # no fluid within reach: every solid density is its constant solid-solid part,
    # which is Eq. 13 over the solid particles alone
    np.testing.assert_array_equal(sim.solid_rho, sim.solid_part)
    top = _closest(sim.solid_pos, [0.0, 0.0, 0.0])
    interior = _closest(sim.solid_pos, [0.0, -4e-4, 0.0])      # >= h from every face
    corner = _closest(sim.solid_pos, [8e-4, 0.0, 8e-4])
    pick = np.array([top, interior, corner])
    expect = _brute_density(sim.solid_pos[pick], sim.solid_pos, sim.mass, sim.h, sim.kernel)
    np.testing.assert_allclose(sim.solid_rho[pick], expect, rtol=1e-12)
    # an uncovered top-layer particle misses half its support; the corner more
    assert sim.solid_rho[corner] < sim.solid_rho[top] < 0.75 * sim.solid_rho[interior]
    assert sim.solid_pres[top] < 0.0 and sim.solid_pres[top] < sim.solid_pres[interior]


def test_extrapolated_solid_pressure_equals_brute_force_and_inverts_eq14():
    # Adami et al. 2012, Eq. 27: P_s = [sum_f P_f W + g . sum_f rho_f (r_s - r_f) W] / sum_f W
    drop = {"kind": "fluid_sphere", "centre": [0.0, 5e-4, 0.0], "radius": 4e-4}
    sim = Simulation.from_case(_case([PLATE, drop], model={"solid_density": "extrapolated"},
                                     gravity=9.81))
    assert sim.solid_mode == physics.EXTRAPOLATED
    for _ in range(5):
        sim.step()
    r = sim.solid_pos[:, None, :] - sim.fluid_pos[None, :, :]
    q = np.linalg.norm(r, axis=2) / sim.h
    w = np.clip(1.0 - q, 0.0, None) ** 4 * (1.0 + 4.0 * q)       # Wendland C2 shape
    wsum = w.sum(axis=1)
    hydro = sim.fluid_rho[None, :] * (r @ sim.gravity)
    wet = wsum > 0
    assert 0 < wet.sum() < sim.n_solid
    expect = (w * (sim.fluid_pres[None, :] + hydro)).sum(axis=1)[wet] / wsum[wet]
    np.testing.assert_allclose(sim.solid_pres[wet], expect, rtol=1e-9, atol=1e-9)
    # a weighted mean: within the range of the fluid pressures it averages (up to the
    # hydrostatic term), and the solid nearest the droplet's foot follows its closest fluid
    touching = w > 0
    for s_ in np.flatnonzero(wet):
        pf = (sim.fluid_pres + hydro[s_])[touching[s_]]
        assert pf.min() - 1e-9 <= sim.solid_pres[s_] <= pf.max() + 1e-9
    assert np.ptp(sim.solid_pres[wet]) > 0.0
    # rho_s from the inverse of Eq. 14, and P/rho^2, 1/rho consistent
    p_back = physics.pressure_from_density(sim.solid_rho[wet], sim.rho0, sim.c, sim.gamma)
    np.testing.assert_allclose(p_back, sim.solid_pres[wet], rtol=1e-9, atol=1e-6)
    np.testing.assert_allclose(sim.solid_q[wet], sim.solid_pres[wet] / sim.solid_rho[wet] ** 2,
                               rtol=1e-12)
    # solids with no fluid within h: rho0 and P = 0 (no pull from uncovered edges)
    assert np.all(sim.solid_rho[~wet] == sim.rho0) and np.all(sim.solid_pres[~wet] == 0.0)


@pytest.mark.parametrize("kernel", ["wendland_c2", "lucy"])
def test_fluid_and_solid_density_equal_brute_force_sum(kernel):
    # droplet one lattice spacing above the plate: the lowest fluid particles have
    # solid within h, and the plate's top particles below them have fluid within h
    drop = {"kind": "fluid_sphere", "centre": [0.0, 5e-4, 0.0], "radius": 4e-4}
    sim = Simulation.from_case(_case([PLATE, drop], model={"kernel": kernel}))
    assert sim.kernel == kernel_id(kernel)
    for n_steps in (0, 5):
        for _ in range(n_steps):
            sim.step()
        every = np.vstack([sim.fluid_pos, sim.solid_pos])
        expect = _brute_density(sim.fluid_pos, every, sim.mass, sim.h, sim.kernel)
        np.testing.assert_allclose(sim.fluid_rho, expect, rtol=1e-12)
        # the solid really contributes to the lowest fluid particle
        low = int(np.argmin(sim.fluid_pos[:, 1]))
        fluid_only = _brute_density(sim.fluid_pos[[low]], sim.fluid_pos, sim.mass, sim.h,
                                    sim.kernel)[0]
        assert sim.fluid_rho[low] > 1.2 * fluid_only
        # solid particles under the droplet: solid part + fluid part, also by brute force
        wet = sim.active_solid
        assert wet.size > 0
        expect_s = _brute_density(sim.solid_pos[wet], every, sim.mass, sim.h, sim.kernel)
        np.testing.assert_allclose(sim.solid_rho[wet], expect_s, rtol=1e-12)
        assert np.any(sim.solid_rho[wet] > sim.solid_part[wet])


def test_interacting_pair_lists_are_the_list_pairs_within_h():
    # the density pass writes, row by row, the Verlet-list pairs with 0 < r < h; the
    # force pass sums over those only.  After some steps (lists built with a skin,
    # particles moved since) they must be exactly the brute-force pairs within h.
    from pfsph.neighbours import brute_force_pairs
    drop = {"kind": "fluid_sphere", "centre": [0.0, 5e-4, 0.0], "radius": 4e-4}
    sim = Simulation.from_case(_case([PLATE, drop]))
    for _ in range(8):
        sim.step()
    h = sim.h

    def listed(nl):
        rows, cols = nl.pairs()
        return list(zip(rows.tolist(), cols.tolist()))

    near_ff, near_fs = listed(sim._near_ff), listed(sim._near_fs)
    assert len(near_ff) == len(set(near_ff)) and len(near_fs) == len(set(near_fs))
    half = {(min(i, j), max(i, j)) for i, j in
            brute_force_pairs(sim.fluid_pos, sim.fluid_pos, h, same_set=True)}
    assert {(min(i, j), max(i, j)) for i, j in near_ff} == half
    assert set(near_fs) == brute_force_pairs(sim.fluid_pos, sim.solid_pos, h)
    assert len(near_fs) > 0 and sim.ff.n_pairs > len(near_ff)   # the skin pairs are left out
    # the rows keep the order of the Verlet list
    for i in range(0, sim.n_fluid, 97):
        full = sim.ff.index[sim.ff.start[i]:sim.ff.start[i] + sim.ff.count[i]].tolist()
        near = sim._near_ff.index[sim._near_ff.start[i]:sim._near_ff.start[i]
                                  + sim._near_ff.count[i]].tolist()
        assert near == [j for j in full if j in set(near)]


def test_thin_periodic_film_density_equals_brute_force_sum():
    # A film of three lattice planes, periodic in x and z (box 12 dx = 3 cells of
    # h + skin), in a domain only 3 dx tall in y (thinner than h + skin, so one grid
    # cell).  Eq. 13 by brute force (minimum image in x, z) must match; every
    # particle of a plane has the same density by translation symmetry.
    n = 12
    body = {"kind": "fluid_box", "lower": [0.0, 0.0, 0.0], "upper": [(n - 1) * DX, 2 * DX, (n - 1) * DX]}
    box = {"lower": [0.0, 0.0, 0.0], "upper": [n * DX, 3 * DX, n * DX],
           "periodic_x": True, "periodic_z": True}
    sim = Simulation.from_case(_case([body], domain=box, guard={"max_compression": 10.0}))
    assert sim.n_fluid == 3 * n * n
    d = sim.fluid_pos[:, None, :] - sim.fluid_pos[None, :, :]
    for a in (0, 2):
        d[..., a] -= n * DX * np.rint(d[..., a] / (n * DX))
    q = np.linalg.norm(d, axis=2) / sim.h
    omq = np.clip(1.0 - q, 0.0, None)
    expect = sim.mass * (21.0 / (2.0 * math.pi * sim.h**3) * omq**4 * (1.0 + 4.0 * q)).sum(axis=1)
    np.testing.assert_allclose(sim.fluid_rho, expect, rtol=1e-12)


def _brute_acceleration(sim, velocity):
    """Eq. 9 by brute force (NumPy, every fluid-fluid and fluid-solid pair with
    0 < r < h, minimum image), at the densities and pressures the solver holds."""
    from pfsph.forces import PairTable, pair_force_curve
    from pfsph.kernels import kernel_derivative
    dkernel = np.vectorize(lambda r: kernel_derivative(r, sim.h, sim.kernel))
    acc = np.tile(sim.gravity, (sim.n_fluid, 1))
    tables = sim.case.model.pair_force == "table"
    for pos, vel, rho, pres, (strength, ratio) in (
            (sim.fluid_pos, velocity, sim.fluid_rho, sim.fluid_pres, sim.ff_force),
            (sim.solid_pos, sim.solid_vel, sim.solid_rho, sim.solid_pres, sim.sf_force)):
        d = sim.fluid_pos[:, None, :] - pos[None, :, :]
        for axis in range(3):
            if sim.periodic[axis]:
                d[..., axis] -= sim.length[axis] * np.round(d[..., axis] / sim.length[axis])
        r = np.linalg.norm(d, axis=2)
        i, j = np.nonzero((r < sim.h) & (r > 0.0))
        rij, dij = r[i, j], d[i, j]
        grad_over_r = dkernel(rij) / rij
        q_sum = sim.fluid_pres[i] / sim.fluid_rho[i] ** 2 + pres[j] / rho[j] ** 2
        if tables:
            t = PairTable(sim.h, strength, ratio, sim.case.model.table_points,
                          sim.case.model.table_inner_radius or sim.h / sim.case.model.table_points)
            k = np.clip(((rij ** 2 - t.inner_sq) * t.inv_delta).astype(int), 0, t.n_points - 2)
            f_over_r = t.force_over_r[k] + (rij ** 2 - t.rsq[k]) * t.inv_delta * t.delta_force_over_r[k]
        else:
            f_over_r = pair_force_curve(rij, sim.h, strength, ratio) / rij
        term = ((-sim.mass * q_sum * grad_over_r + f_over_r / sim.mass)[:, None] * dij
                + (2.0 * sim.mu * sim.mass / (sim.fluid_rho[i] * rho[j]) * grad_over_r)[:, None]
                * (velocity[i] - vel[j]))
        np.add.at(acc, i, term)
    return acc


@pytest.mark.parametrize("kernel, pair_force, periodic", [
    ("wendland_c2", "analytic", False),   # the paper's model: its own compiled loop
    ("lucy", "table", False),             # LAMMPS' model: its own compiled loop
    ("wendland_c2", "analytic", True),    # the general loop (periodic x and z)
    ("lucy", "analytic", False),          # the general loop (another kernel / force pair)
])
def test_acceleration_equals_brute_force_eq9(kernel, pair_force, periodic):
    # fluid_acceleration is compiled in three versions (physics.fluid_acceleration):
    # each must give Eq. 9 exactly, fluid-fluid and fluid-solid terms, pressure,
    # viscosity (random velocities) and pair force, next to a plate
    drop = {"kind": "fluid_sphere", "centre": [2.5e-4 if periodic else 0.0, 4.6e-4, 0.0],
            "radius": 3.4e-4}
    # periodic: a 1.2 mm box, 12 lattice sites of plate per axis, so that the fluid at
    # the droplet's foot has solid neighbours across the boundary
    domain = ({"periodic_x": True, "periodic_z": True, "lower": [-6e-4, -1e-3, -6e-4],
               "upper": [6e-4, 1.5e-3, 6e-4]} if periodic else None)
    plate = dict(PLATE, x_range=[-6e-4, 5e-4], z_range=[-6e-4, 5e-4]) if periodic else PLATE
    sim = Simulation.from_case(_case([plate, drop], model={"kernel": kernel, "pair_force": pair_force},
                                     domain=domain, gravity=9.81))
    assert (sim.case.model.pair_force == "table") == (pair_force == "table")
    rng = np.random.default_rng(7)
    velocity = rng.normal(0.0, 0.05, sim.fluid_vel.shape)
    sim.fluid_pos += rng.normal(0.0, 2e-6, sim.fluid_pos.shape)   # off the lattice
    sim.rebuild()
    sim.compute_rhs(velocity)
    expect = _brute_acceleration(sim, velocity)
    scale = np.abs(expect).max()
    assert scale > 10.0
    np.testing.assert_allclose(sim.fluid_acc, expect, rtol=0, atol=1e-10 * scale)
    if periodic:      # pairs across the periodic boundary are really summed
        rows, cols = sim._near_fs.pairs()
        raw = np.abs(sim.fluid_pos[rows, 0] - sim.solid_pos[cols, 0])
        assert np.any(raw > 0.5 * sim.length[0])


def test_chunk_reach_reads_every_entry_of_periodic_rows():
    """With a periodic axis a half-list row is not in ascending order (a wrapped x
    range follows the row's main range), so physics.chunk_reach reads every entry;
    the windowed sums then equal the whole-buffer ones, bitwise."""
    from pfsph import physics
    n = 12
    box = {"lower": [0.0] * 3, "upper": [n * DX] * 3,
           "periodic_x": True, "periodic_y": True, "periodic_z": True}
    body = {"kind": "fluid_box", "lower": [0.0] * 3, "upper": [(n - 1) * DX] * 3}
    sim = Simulation.from_case(_case([body], domain=box))
    rng = np.random.default_rng(3)
    sim.fluid_pos += rng.normal(0.0, 2e-6, sim.fluid_pos.shape)
    sim.fluid_pos %= n * DX
    sim.rebuild()
    rows, cols = sim.ff.pairs()
    assert np.any((np.diff(cols) < 0) & (np.diff(rows) == 0))     # some row descends
    start = sim.chunk_start
    for c in range(physics.N_CHUNKS):
        mine = (rows >= start[c]) & (rows < start[c + 1])
        expected = max(start[c + 1], cols[mine].max() + 1 if mine.any() else 0)
        assert sim._chunk_reach[c] == expected
    velocity = rng.normal(0.0, 0.05, sim.fluid_vel.shape)
    sim._density_buffer[:] = np.nan
    sim._force_buffer[:] = np.nan
    sim.compute_rhs(velocity)
    windowed = sim.fluid_rho.copy(), sim.fluid_acc.copy()
    sim._chunk_reach = np.full(physics.N_CHUNKS, sim.n_fluid, dtype=np.int64)
    sim.compute_rhs(velocity)
    assert np.array_equal(windowed[0], sim.fluid_rho) and np.array_equal(windowed[1], sim.fluid_acc)


def test_chunks_split_the_pair_work_and_do_not_change_the_sums():
    """The density and force passes split the fluid into N_CHUNKS chunks of equal
    pair work (physics.balanced_chunks; a half list's last rows are the shortest).
    The chunks only regroup the sums: densities and accelerations with equal
    particle counts per chunk, or with every particle in one chunk, agree to
    rounding."""
    from pfsph import physics
    drop = {"kind": "fluid_sphere", "centre": [0.0, 4.6e-4, 0.0], "radius": 3.4e-4}
    sim = Simulation.from_case(_case([PLATE, drop], gravity=9.81))
    rng = np.random.default_rng(5)
    velocity = rng.normal(0.0, 0.05, sim.fluid_vel.shape)
    sim.fluid_pos += rng.normal(0.0, 2e-6, sim.fluid_pos.shape)
    sim.rebuild()
    start = sim.chunk_start
    n = sim.n_fluid
    assert start[0] == 0 and start[-1] == n and np.all(np.diff(start) >= 0)
    from pfsph.simulation import ROW_WORK
    weight = sim.ff.count + sim.fs.count + ROW_WORK
    chunk_work = lambda bounds: np.array([weight[a:b].sum() for a, b in zip(bounds[:-1], bounds[1:])])
    even = (np.arange(physics.N_CHUNKS + 1) * n) // physics.N_CHUNKS    # equal particle counts
    # equal to within one particle's work, and closer than equal particle counts
    assert np.ptp(chunk_work(start)) <= 2 * weight.max()
    assert np.ptp(chunk_work(start)) < 0.5 * np.ptp(chunk_work(even))
    results = []
    for chunks in (start, even, np.array([0] + [n] * physics.N_CHUNKS)):
        sim.chunk_start = chunks
        sim.compute_rhs(velocity)
        results.append((sim.fluid_rho.copy(), sim.fluid_acc.copy()))
    for rho, acc in results[1:]:
        np.testing.assert_allclose(rho, results[0][0], rtol=1e-13)
        np.testing.assert_allclose(acc, results[0][1], rtol=0, atol=1e-11 * np.abs(acc).max())
    # each chunk zeroes and sums only the buffer rows its pairs can reach
    # (physics.chunk_reach): the largest j + 1 of its half-list rows, or its end
    sim.chunk_start = start
    rows, cols = sim.ff.pairs()
    for c in range(physics.N_CHUNKS):
        mine = (rows >= start[c]) & (rows < start[c + 1])
        expected = max(start[c + 1], cols[mine].max() + 1 if mine.any() else 0)
        assert sim._chunk_reach[c] == expected
    # no periodic axis: reading only the rows' last entries gives the same reach
    full_read = physics.chunk_reach(start, sim.ff.start, sim.ff.count, sim.ff.index, False)
    assert not np.any(sim.periodic) and np.array_equal(full_read, sim._chunk_reach)
    assert sim._chunk_reach[:-1].min() < n     # the windows do skip rows here
    # ... and give the same sums, bitwise, as zeroing and summing whole buffers
    sim._density_buffer[:] = np.nan              # stale rows outside a window are never read
    sim._force_buffer[:] = np.nan
    sim.compute_rhs(velocity)
    windowed = sim.fluid_rho.copy(), sim.fluid_acc.copy()
    sim._chunk_reach = np.full(physics.N_CHUNKS, n, dtype=np.int64)
    sim.compute_rhs(velocity)
    assert np.array_equal(windowed[0], sim.fluid_rho) and np.array_equal(windowed[1], sim.fluid_acc)
