"""The virial as a tensor (pfsph.measure.virial): its sum is sum_i r_i (x) F_i of the
simulation's own pair forces, a uniform liquid reads its EOS pressure on every axis,
a droplet's whole virial vanishes at rest (the virial theorem) while its interior
reads more than the r_v = R_eq - h sphere, and a planar film carries no normal
pressure, with the same Kirkwood-Buff sigma whichever axis it lies across.  The
energy route (pfsph.measure.energy): the particles' energies sum to the conserved
energy, and the surface excess energy is one sigma for films and a droplet."""
from __future__ import annotations

import numpy as np
import pytest

from pfsph.case import case_from_dict
from pfsph.geometry import lattice_points
from pfsph.measure import (interior_pressure, kirkwood_buff_tension, particle_virial,
                           particle_virial_tensor, virial_pressure)
from pfsph.measure.energy import film_surface_energy, internal_energy, particle_energy
from pfsph.measure.snapshot import measure_state
from pfsph.particles import ParticleSet
from pfsph.io.vtk import read_snapshot, write_snapshot
from pfsph.run import list_snapshots, run_case
from pfsph.simulation import Simulation
from pfsph.studies.film import film_case, measure_film

DX = 5e-5
S_FF = 5.338e-6


def _blob_case(radius=3e-4, **extra):
    return case_from_dict({
        "case": {"name": "blob"}, "resolution": {"lattice_spacing": DX},
        "forces": {"fluid_fluid_strength": S_FF}, "gravity": {"magnitude": 0.0},
        "bodies": [{"kind": "fluid_sphere", "centre": [0.0, 0.0, 0.0], "radius": radius}],
        "time": {"time_step": 1e-6, "steps": 1}, **extra})


def _last(out_dir):
    return read_snapshot(list_snapshots(out_dir)[-1])


def test_summed_tensor_is_position_times_pair_force_and_its_trace_the_scalar():
    # sum over pairs of r_ij (x) f_ij = sum_i r_i (x) F_i for antisymmetric pair forces:
    # the tensor against the forces the simulation integrates (SPH pressure, viscous
    # and pair force of Eq. 9, 11), with a random flow so that the viscous part counts
    case = _blob_case()
    pos = Simulation.from_case(case).fluid_pos.copy()
    rng = np.random.default_rng(3)
    pos += rng.normal(scale=0.05 * DX, size=pos.shape)
    vel = rng.normal(scale=0.05, size=pos.shape)
    sim = Simulation(case, ParticleSet(pos, vel, np.zeros((0, 3))))
    w = particle_virial_tensor(sim)
    expect = np.einsum("ia,ib->ab", sim.fluid_pos, sim.mass * sim.fluid_acc)
    assert np.abs(expect).max() > 0
    np.testing.assert_allclose(w.sum(axis=0), expect, rtol=0, atol=1e-9 * np.abs(expect).max())
    np.testing.assert_allclose(np.trace(w, axis1=1, axis2=2), particle_virial(sim), rtol=1e-12,
                               atol=1e-12 * np.abs(w).max())
    # the viscous force is along v_ij, so with a flow the tensor is not symmetric; at
    # rest every force is central and it is
    assert not np.allclose(w, np.swapaxes(w, 1, 2), atol=1e-6 * np.abs(w).max())
    rest = Simulation(case, ParticleSet(pos, np.zeros_like(pos), np.zeros((0, 3))))
    w0 = particle_virial_tensor(rest)
    np.testing.assert_allclose(w0, np.swapaxes(w0, 1, 2), atol=1e-12 * np.abs(w0).max())


def test_uniform_liquid_reads_its_eos_pressure_on_every_axis():
    n = 16
    case = case_from_dict({
        "forces": {"fluid_fluid_strength": 0.0},
        "bodies": [{"kind": "fluid_box", "lower": [0.0] * 3, "upper": [(n - 1) * 0.95 * DX] * 3}],
        "domain": {"lower": [0.0] * 3, "upper": [n * 0.95 * DX] * 3, "periodic_x": True,
                   "periodic_y": True, "periodic_z": True},
        "time": {"time_step": 1e-6, "steps": 1}})
    pos = lattice_points((0.0,) * 3, ((n - 0.5) * 0.95 * DX,) * 3, 0.95 * DX)
    sim = Simulation(case, ParticleSet(pos, np.zeros_like(pos), np.zeros((0, 3))))
    p_eos = float(sim.fluid_pres.mean())
    assert p_eos > 1e3                                      # compressed by 0.95^-3
    diag = particle_virial_tensor(sim).sum(axis=0).diagonal()
    np.testing.assert_allclose(diag, diag.mean(), rtol=1e-9)           # cubic: isotropic
    centre = [0.5 * n * 0.95 * DX] * 3
    p_in = interior_pressure(sim, centre, 3 * DX)
    # the lattice's SPH estimate of sum_j (m/rho) r_ij . grad W_ij = -3 is -3.08
    assert p_in == pytest.approx(p_eos, rel=0.04)
    # the same sum over the same particles as virial_pressure, over the SPH volume
    vp = virial_pressure(sim, centre, 3 * DX)
    volume = vp.n_particles * sim.mass / float(sim.fluid_rho.mean())
    assert p_in == pytest.approx(vp.pressure * (4 / 3 * np.pi * (3 * DX) ** 3) / volume, rel=1e-9)
    with pytest.raises(ValueError, match="interior radius"):
        interior_pressure(sim, centre, 0.0)
    with pytest.raises(ValueError, match="periodic along x and z"):
        kirkwood_buff_tension(Simulation.from_case(_blob_case()))


@pytest.fixture(scope="module")
def settled_droplet(tmp_path_factory):
    """A free droplet (R0 = 0.5 mm, s_ff = 5.338e-6 N) settled 4 ms damped, 1 ms free."""
    out = tmp_path_factory.mktemp("droplet")
    case = _blob_case(5e-4, relaxation={"duration": 4e-3, "damping_time": 1e-5,
                                         "final_damping_time": 1e-3},
                      guard={"max_compression": 0.5})
    case = case_from_dict({**case.to_dict(), "time": {"time_step": "auto", "end_time": 5e-3},
                           "output": {"snapshot_every": 10_000, "checkpoint_every": 100_000}})
    run_case(case, out, overwrite=True, progress=False)
    snap = _last(out)
    f = snap.fields
    m = measure_state(case, snap.positions, f["velocity"], f["density"], np.asarray(f["kind"]))
    sim = Simulation(case, ParticleSet(snap.positions, f["velocity"], np.zeros((0, 3))))
    return sim, m


@pytest.fixture(scope="module")
def settled_films(tmp_path_factory):
    """14 x L x 14 films (L = 16 and 24 layers) settled 4 ms damped + 2 ms free."""
    out = tmp_path_factory.mktemp("films")
    films = {}
    for layers in (16, 24):
        case = film_case(out / "starts", cells=14, layers=layers, fluid_fluid_strength=S_FF)
        run_case(case, out / f"L{layers}", overwrite=True, progress=False)
        films[layers] = (case, out / f"L{layers}", measure_film(out / f"L{layers}"))
    return films


def test_settled_droplet_whole_virial_vanishes_interior_reads_above_r_v(settled_droplet):
    # summed over all its particles the virial is 3 P_out V = 0 (the virial theorem;
    # what is left is (1/2) d^2 I / dt^2 of its remaining oscillation), while the
    # interior within R_eq - 2h holds the Laplace pressure; the sphere r_v = R_eq - h
    # takes in part of the surface's tension and reads less
    sim, m = settled_droplet
    w = particle_virial_tensor(sim).sum(axis=0)
    v = sim.fluid_vel
    whole = (np.trace(w) + sim.mass * float(np.einsum("ij,ij->", v, v))) / (
        3 * sim.mass * float(np.sum(sim.fluid_inv_rho)))
    p_in = m["interior_pressure"]
    assert 250 < p_in < 700                 # 2 sigma / R for sigma = 60-160 mN/m
    assert abs(whole) < 0.03 * p_in
    assert m["virial_pressure"] < p_in - 15


def test_film_has_no_normal_pressure_and_one_sigma_on_either_axis(settled_films, tmp_path):
    # the middle third's normal pressure is 0 (a free surface on either side); the
    # settled film turned to lie across x (x and y swapped in its particles and its
    # box) gives the same Kirkwood-Buff sigma
    case, run, film = settled_films[16]
    assert abs(film["middle_normal_pressure"]) < 15.0          # against a 5 kPa EOS pressure
    assert film["middle_density"] > 1200                        # settled compressed (s_ff)
    snap = _last(run)
    sim_y = Simulation(case, ParticleSet(snap.positions, snap.fields["velocity"], np.zeros((0, 3))))
    raw = case.to_dict()
    swapped = tmp_path / "film_x.vtu"
    write_snapshot(swapped, snap.positions[:, [1, 0, 2]], snap.fields, 0.0, 0)
    dom = raw["domain"]
    raw["domain"] = {"lower": [dom["lower"][1], dom["lower"][0], dom["lower"][2]],
                     "upper": [dom["upper"][1], dom["upper"][0], dom["upper"][2]],
                     "periodic_x": False, "periodic_y": True, "periodic_z": True}
    b = raw["bodies"][0]
    raw["bodies"] = [{**b, "lower": [b["lower"][1], b["lower"][0], b["lower"][2]],
                      "upper": [b["upper"][1], b["upper"][0], b["upper"][2]]}]
    raw["initial"] = {"snapshot": str(swapped)}
    across_x = case_from_dict(raw)
    sim_x = Simulation(across_x, ParticleSet(snap.positions[:, [1, 0, 2]],
                                             snap.fields["velocity"][:, [1, 0, 2]], np.zeros((0, 3))))
    sigma_y = kirkwood_buff_tension(sim_y)
    assert kirkwood_buff_tension(sim_x, normal_axis=0) == pytest.approx(sigma_y, rel=1e-9)
    assert film_surface_energy(sim_x, normal_axis=0) == pytest.approx(
        film_surface_energy(sim_y), rel=1e-9)
    # the wrong axis: the film's tension counted along its width is not sigma
    with pytest.raises(ValueError, match="periodic along y and z"):
        kirkwood_buff_tension(sim_y, normal_axis=0)


def test_particle_energies_sum_to_the_conserved_energy(settled_droplet):
    # against the energy of tests/test_energy.py, computed independently (k-d tree
    # pairs, closed-form e(rho)), which the integrator conserves
    from test_energy import total_energy
    sim, _ = settled_droplet
    assert particle_energy(sim).sum() == pytest.approx(total_energy(sim)["total"], rel=1e-9)
    e = internal_energy(np.array([900.0, 1000.0, 1300.0]), 1000.0, 4.5, 3.0)
    assert e[1] == 0.0 and e[0] > 0.0 and e[2] > 0.0             # minimum at rho0 (P = 0)


def test_energy_route_gives_one_sigma_for_films_and_droplet(settled_films, settled_droplet):
    # the surface excess energy per area is a property of the liquid's surface: two
    # films of different thickness and a droplet give the same sigma (2-3 %), where
    # the mechanical readings do not (the droplet's Young-Laplace reading over
    # r_v = R_eq - h, 2 sigma = P_T R_eq, is about 20 % lower)
    thin, thick = settled_films[16][2], settled_films[24][2]
    assert thick["sigma"] == pytest.approx(thin["sigma"], rel=0.03)
    sim, m = settled_droplet
    assert m["surface_energy"] == pytest.approx(thin["sigma"], rel=0.05)
    assert m["laplace_two_sigma"] / 2 < 0.9 * m["surface_energy"]


def test_film_tension_command_refuses_bad_sizes(tmp_path, capsys):
    from pfsph import cli
    for bad in ("16by20", "16x0", "16x20x3"):
        status = cli.main(["calibrate", "film-tension", "--sizes", bad, "-o", str(tmp_path),
                           "--results", str(tmp_path / "results")])
        assert status == 2
        assert "CELLSxLAYERS" in capsys.readouterr().err
    assert not (tmp_path / "results").exists()
