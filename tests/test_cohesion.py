"""The cohesive pressure of the pair forces and the bulk compression it causes
(forces.cohesive_pressure, info.cohesion_estimate, run.warn_cohesion)."""
import math

import numpy as np
import pytest
from scipy.integrate import quad
from scipy.spatial import cKDTree

from pfsph import forces
from pfsph.info import cohesion_estimate, sound_speed_for_compression
from pfsph.physics import pressure_from_density
from pfsph.run import warn_cohesion
from pfsph.studies.rough import rough_case
from pfsph.studies.table1 import sessile_case

DX, S_FF, RATIO = 5e-5, 5.338e-6, 8.0
H = 3.42 * DX


def test_cohesive_pressure_equals_virial_of_uncorrelated_points():
    """For g(r) = 1 (uniform random points in a periodic box) the pair-force virial
    (1/3V) sum r F(r) has the mean (2 pi/3) n^2 int F r^3 dr."""
    length = 20 * DX
    n = round((length / DX) ** 3)
    rng = np.random.default_rng(7)
    samples = []
    for _ in range(4):
        pos = rng.uniform(0.0, length, size=(n, 3))
        pairs = cKDTree(pos, boxsize=length).query_pairs(H, output_type="ndarray")
        d = pos[pairs[:, 0]] - pos[pairs[:, 1]]
        d -= length * np.rint(d / length)
        r = np.sqrt(np.einsum("ij,ij->i", d, d))
        samples.append(np.sum(r * forces.pair_force_curve(r, H, S_FF, RATIO)) / (3 * length**3))
    expected = forces.cohesive_pressure(n / length**3, H, S_FF, RATIO)
    assert expected < 0.0
    assert np.mean(samples) == pytest.approx(expected, rel=0.02)


def test_cohesive_pressure_scales_with_strength_density_and_support():
    p = forces.cohesive_pressure(1 / DX**3, H, S_FF, RATIO)
    assert forces.cohesive_pressure(2 / DX**3, H, S_FF, RATIO) == pytest.approx(4 * p, rel=1e-12)
    assert forces.cohesive_pressure(1 / DX**3, H, 2 * S_FF, RATIO) == pytest.approx(2 * p, rel=1e-12)
    # s n^2 h^4: at fixed h/dx with s ~ dx (sigma fixed) it doubles when dx halves
    half = forces.cohesive_pressure(8 / DX**3, H / 2, S_FF / 2, RATIO)
    assert half == pytest.approx(2 * p, rel=1e-12)


def test_bulk_density_balances_eos_and_cohesive_pressure():
    case = sessile_case(0.0, 2, fluid_fluid_strength=S_FF)
    est = cohesion_estimate(case)
    rho, mat = est["bulk_density"], case.material
    p_f = forces.cohesive_pressure(rho / case.resolution.particle_mass, H, S_FF, RATIO)
    eos = pressure_from_density(rho, mat.reference_density, mat.sound_speed, mat.eos_exponent)
    assert eos + p_f == pytest.approx(0.0, abs=1e-6 * abs(p_f))
    # (for the record, not asserted: a settled droplet of this case has a mean summation
    # density of 1281 kg/m^3, its surface less compressed, its interior more)
    assert rho > mat.reference_density          # the cohesion compresses the liquid
    # independently: P_F = K x^2 with x = rho/rho0 and K = (2 pi/3) n0^2 int F r^3 dr by
    # adaptive quadrature; Eq. 14 with gamma = 3 then makes the balance the cubic
    # P0 (x^3 - 1) + K x^2 = 0, whose one root above 1 is the bulk density
    assert mat.eos_exponent == 3.0
    n0 = mat.reference_density / case.resolution.particle_mass
    integral = sum(quad(lambda r: forces.pair_force_curve(np.array([r]), H, S_FF, RATIO)[0] * r**3,
                        a, b, epsabs=0.0, epsrel=1e-12)[0]
                   for a, b in ((0.0, H / 4), (H / 4, H / 2), (H / 2, H)))
    k = 2.0 * math.pi / 3.0 * n0**2 * integral
    p0 = mat.sound_speed**2 * mat.reference_density / 3.0
    roots = np.roots([p0, k, 0.0, -p0])
    (x,) = [z.real for z in roots if abs(z.imag) < 1e-9 and z.real > 1.0]
    assert rho == pytest.approx(x * mat.reference_density, rel=1e-8)
    assert est["cohesive_pressure"] == pytest.approx(k, rel=1e-10)


def test_compression_grows_with_resolution_unless_sound_speed_scales():
    coarse = rough_case("dual_rectangular_fine", 1e-6, fluid_fluid_strength=S_FF)
    fine = rough_case("dual_rectangular_fine", 0.5e-6, lattice_spacing=DX / 2,
                      fluid_fluid_strength=S_FF / 2)
    fine_c = rough_case("dual_rectangular_fine", 0.5e-6, lattice_spacing=DX / 2,
                        fluid_fluid_strength=S_FF / 2, sound_speed=4.5 * math.sqrt(2))
    base = cohesion_estimate(coarse)["bulk_compression"]
    assert cohesion_estimate(fine)["bulk_compression"] > 2 * base
    assert cohesion_estimate(fine_c)["bulk_compression"] == pytest.approx(base, rel=1e-9)
    assert sound_speed_for_compression(fine, base) == pytest.approx(4.5 * math.sqrt(2), rel=1e-9)
    with pytest.raises(ValueError, match="must be > 0"):
        sound_speed_for_compression(fine, 0.0)


def test_warning_for_a_case_that_will_trip_the_guard(capsys):
    fine = rough_case("dual_rectangular_fine", 0.5e-6, lattice_spacing=DX / 2,
                      fluid_fluid_strength=S_FF / 2)
    assert warn_cohesion(fine)
    err = capsys.readouterr().err
    assert "guard.max_compression = 1" in err and "sound speed of" in err
    assert not warn_cohesion(rough_case("dual_rectangular_fine", 1e-6, fluid_fluid_strength=S_FF))
    assert capsys.readouterr().err == ""
