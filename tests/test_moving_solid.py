"""Moving solid bodies (rigid translation at a constant velocity): kinematics, the
no-slip viscous coupling (plane Couette flow against the analytic linear profile),
bitwise continuation from a state, and the checks on bad set-ups."""
from __future__ import annotations

import numpy as np
import pytest

from pfsph.case import CaseError, case_from_dict
from pfsph.lammps.export import export_case
from pfsph.particles import build_particles
from pfsph.simulation import Simulation, SimulationError

DX = 1e-4
WALL = 4e-4          # >= h = 3.42 dx
L = 1.2e-3           # periodic length in x and z (>= 3 x (h + skin))


def couette(speed=0.02, gap=1e-3, steps=10, viscosity=0.1):
    """Liquid between a resting bottom wall and a top wall sliding along x; periodic in
    x and z; no gravity and no pair forces (plain SPH with no-slip walls)."""
    top = gap + DX
    return {
        "case": {"name": "couette"},
        "resolution": {"lattice_spacing": DX},
        "material": {"viscosity": viscosity},
        "forces": {"fluid_fluid_strength": 0.0, "solid_fluid_strength": 0.0},
        "gravity": {"vector": [0.0, 0.0, 0.0]},
        "domain": {"lower": [0.0, -WALL - 2 * DX, 0.0], "upper": [L, top + WALL + 2 * DX, L],
                   "periodic_x": True, "periodic_z": True},
        "bodies": [
            {"kind": "fluid_box", "lower": [0.0, DX, 0.0], "upper": [L, gap, L]},
            {"kind": "solid_box", "lower": [0.0, -WALL, 0.0], "upper": [L, 0.0, L]},
            {"kind": "solid_box", "lower": [0.0, top, 0.0], "upper": [L, top + WALL, L],
             "velocity": [speed, 0.0, 0.0]},
        ],
        "time": {"time_step": 5e-6, "steps": steps},
    }


def test_moving_wall_translates_rigidly_and_wraps():
    case = case_from_dict(couette(speed=0.5))
    sim = Simulation.from_case(case)
    order = np.argsort(sim.solid_id)
    start = sim.solid_pos[order].copy()
    moving = sim.solid_vel[order, 0] > 0
    for _ in range(40):                      # 40 x 5 us x 0.5 m/s = 1e-4 m = dx
        sim.step()
    order = np.argsort(sim.solid_id)
    end = sim.solid_pos[order]
    shift = np.mod(end[:, 0] - start[:, 0], L)
    assert np.allclose(shift[moving], 1e-4, atol=1e-12)
    assert np.array_equal(end[~moving], start[~moving])
    assert np.array_equal(end[:, 1:], start[:, 1:])
    assert sim.n_rebuilds > 1               # the lists follow the moving wall


def test_couette_flow_reaches_the_linear_profile():
    # nu = 4e-4 m^2/s, 1 mm between the wall surfaces: diffusion time gap^2/nu = 2.5 ms;
    # after 12 ms the start-up transient has decayed by exp(-pi^2 x 4.8)
    speed = 0.02
    case = case_from_dict(couette(speed=speed, steps=2400, viscosity=0.4))
    sim = Simulation.from_case(case)
    for _ in range(case.time.n_steps):
        sim.step()
    y, u = sim.fluid_pos[:, 1], sim.fluid_vel[:, 0]
    # no-slip surfaces half a spacing outside the wall particles: y = DX/2 and gap + DX/2
    bottom, top = 0.5 * DX, 1e-3 + 0.5 * DX
    exact = speed * (y - bottom) / (top - bottom)
    layers = np.unique(np.round(y / DX))
    profile = np.array([u[np.round(y / DX) == k].mean() for k in layers])
    expected = np.array([exact[np.round(y / DX) == k].mean() for k in layers])
    assert np.max(np.abs(profile - expected)) < 0.06 * speed
    assert abs(u.mean() - speed / 2) < 0.03 * speed
    # the transverse velocities stay small
    assert np.abs(sim.fluid_vel[:, 1:]).max() < 0.05 * speed


def test_continuation_from_a_state_with_a_moving_wall_is_bitwise():
    case = case_from_dict(couette(speed=0.5))
    a = Simulation.from_case(case)
    for _ in range(25):
        a.step()
    a.rebuild()                               # checkpoints are taken right after a rebuild
    b = Simulation.from_state(case, {k: np.copy(v) for k, v in a.state_arrays().items()})
    for _ in range(25):
        a.step()
        b.step()
    assert np.array_equal(a.fluid_pos, b.fluid_pos) and np.array_equal(a.solid_pos, b.solid_pos)
    assert np.array_equal(a.fluid_vel, b.fluid_vel)


def test_bad_moving_solid_setups():
    d = couette()
    d["bodies"][2]["lower"][1] = 2 * DX            # the moving wall within h of the floor
    d["bodies"][2]["upper"][1] = 6e-4
    d["bodies"][0]["lower"][1] = 7e-4              # the liquid above it
    d["bodies"][0]["upper"][1] = 1e-3
    with pytest.raises(CaseError, match="different velocities lie within the support radius"):
        build_particles(case_from_dict(d))
    d = couette()
    d["bodies"][2]["velocity"] = [0.0, 1.0, 0.0]          # lifts off through the top of the box
    case = case_from_dict(d)
    sim = Simulation.from_case(case)
    with pytest.raises(SimulationError, match="moving solid particle .* left the domain box on axis y"):
        for _ in range(200):
            sim.step()
    with pytest.raises(CaseError, match="moving solid bodies are not exported"):
        export_case(case_from_dict(couette()), "/tmp/never-written")
    d = couette()
    d["bodies"][1]["upper"][1] = -WALL + 2e-4
    with pytest.raises(CaseError, match="thinner than support_radius"):
        case_from_dict(d)


def test_a_snapshot_start_sets_a_settled_wall_in_motion(tmp_path):
    from pfsph.io.vtk import write_snapshot
    from pfsph.run import snapshot_fields
    d = couette(speed=0.0)
    sim = Simulation.from_case(case_from_dict(d))
    for _ in range(5):
        sim.step()
    positions, fields = snapshot_fields(sim)
    path = tmp_path / "settled.vtu"
    write_snapshot(path, positions, fields, time=sim.time, step=sim.step_count)
    d["bodies"][2]["velocity"] = [0.3, 0.0, 0.0]
    d["initial"] = {"snapshot": str(path)}
    ps = build_particles(case_from_dict(d))
    top = ps.solid_positions[:, 1] > 5e-4
    assert np.all(ps.solid_velocities[top] == [0.3, 0.0, 0.0])
    assert np.all(ps.solid_velocities[~top] == 0.0)
    assert np.array_equal(ps.fluid_velocities, fields["velocity"][fields["kind"] == 0])
