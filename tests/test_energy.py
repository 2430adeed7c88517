"""Energy behaviour of the integrator (Eq. 16) on an SPH system.

Without viscosity, gravity, damping and solid, the model of Eq. 9 is conservative:
with the summed density (Eq. 13) and the symmetric pressure term, the total energy

    E = sum_i m v_i^2 / 2 + sum_i m e(rho_i) + sum_{i<j} U(r_ij)

is constant in time, where e(rho) = int_rho0^rho P / rho'^2 drho' is the EOS's
internal energy per unit mass (Eq. 14-15) and U(r) = int_r^h F(r') dr' the potential
of the pair force (Eq. 11-12, F > 0 repulsive; :func:`pfsph.forces.pair_energy_curve`).  The modified velocity Verlet of
Eq. 16 is then symplectic: the energy error stays small and shrinks as dt^2.  The energy here is computed independently of the solver (NumPy, a k-d tree
for the pairs, closed-form integrals checked against quadrature).
"""
from __future__ import annotations

import numpy as np
import pytest
from scipy import integrate
from scipy.spatial import cKDTree

from pfsph import forces
from pfsph.case import case_from_dict
from pfsph.simulation import Simulation

DX, RADIUS = 1e-4, 5e-4


def internal_energy(rho, rho0, sound_speed, gamma):
    """e(rho) = int_rho0^rho P / rho'^2 drho', P = c^2 rho0 / gamma [(rho/rho0)^gamma - 1]."""
    p0 = sound_speed**2 * rho0 / gamma
    def antiderivative(x):
        return p0 * (x ** (gamma - 1.0) / ((gamma - 1.0) * rho0**gamma) + 1.0 / x)
    return antiderivative(rho) - antiderivative(rho0)


def test_internal_energy_against_quadrature():
    # (the pair potential, forces.pair_energy_curve, is checked against quadrature in
    # tests/test_lammps_deck.py, where it fills the energy column of LAMMPS tables)
    rho0, c, gamma = 1000.0, 4.5, 3.0
    for rho in (900.0, 1100.0, 1400.0):
        want = integrate.quad(lambda x: c**2 * rho0 / gamma * ((x / rho0) ** gamma - 1) / x**2,
                              rho0, rho, epsrel=1e-12)[0]
        assert internal_energy(rho, rho0, c, gamma) == pytest.approx(want, rel=1e-10)


def total_energy(sim) -> dict:
    mat, f = sim.case.material, sim.case.forces
    v, pos = sim.fluid_vel, sim.fluid_pos
    kinetic = 0.5 * sim.mass * float(np.einsum("ij,ij->", v, v))
    internal = sim.mass * float(np.sum(internal_energy(sim.fluid_rho, mat.reference_density,
                                                       mat.sound_speed, mat.eos_exponent)))
    pairs = cKDTree(pos).query_pairs(sim.h, output_type="ndarray")
    r = np.linalg.norm(pos[pairs[:, 0]] - pos[pairs[:, 1]], axis=1)
    potential = float(np.sum(forces.pair_energy_curve(r, sim.h, f.fluid_fluid_strength,
                                                         f.fluid_fluid_ratio)))
    return {"kinetic": kinetic, "total": kinetic + internal + potential}


RELAXATION, START, END = 2e-4, 2.2e-4, 1.4e-3


def _energy_history(time_step):
    """E and the kinetic energy every 20 us from START to END; before START a short
    damped relaxation (off at RELAXATION) takes out the lattice start's violent first
    collapse, which, inviscid, trips the speed guard within 0.1 ms."""
    case = case_from_dict({
        "resolution": {"lattice_spacing": DX},
        "material": {"viscosity": 0.0},
        "gravity": {"magnitude": 0.0},
        "bodies": [{"kind": "fluid_sphere", "centre": [0.0, 0.0, 0.0], "radius": RADIUS}],
        "relaxation": {"duration": RELAXATION, "damping_time": 2e-5},
        "time": {"time_step": time_step, "end_time": END}})
    sim = Simulation.from_case(case)
    history = []
    every = round(2e-5 / time_step)
    for n in range(1, round(END / time_step) + 1):
        sim.step()
        if n % every == 0 and sim.time > START - 0.5 * time_step:
            history.append(total_energy(sim))
    return (np.array([e["total"] for e in history]), np.array([e["kinetic"] for e in history]),
            sim)


@pytest.fixture(scope="module")
def histories():
    # after the relaxation the droplet still rings (shape and sound modes): cohesion,
    # EOS and motion exchange energy through many sound crossings (R / c = 0.1 ms)
    return {dt: _energy_history(dt) for dt in (2e-6, 1e-6)}


def test_inviscid_droplet_conserves_energy(histories):
    total, kinetic, sim = histories[2e-6]
    assert sim.n_fluid > 400 and sim.n_solid == 0 and len(total) == 60
    swing = kinetic.max()
    assert swing > 0.0
    # the error is a small fraction of the energy that moves between the forms (measured
    # 3.7e-4); an unbalanced pressure or pair term would make it of order one
    assert np.abs(total - total[0]).max() < 1e-3 * swing


def test_energy_error_is_second_order_in_the_time_step(histories):
    coarse = np.abs(histories[2e-6][0] - histories[2e-6][0][0]).max()
    fine = np.abs(histories[1e-6][0] - histories[1e-6][0][0]).max()
    assert coarse / fine == pytest.approx(4.0, rel=0.35)     # measured 3.85
