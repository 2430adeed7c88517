"""The liquid's local virial pressure in a slab over a rough surface (the pressure over
the pit mouths, to set beside Eq. 30's p_c): a compressed liquid at rest reads its EOS
pressure in every ring, whatever its bulk flow, and ``measure_state(pressure=True)``
reports the same numbers."""
from __future__ import annotations

import numpy as np
import pytest

from pfsph.case import case_from_dict
from pfsph.geometry import lattice_points
from pfsph.measure import particle_virial, slab_pressure
from pfsph.measure.snapshot import (CONTACT_LINE_COLUMNS, PRESSURE_COLUMNS, history_csv,
                                    measure_state)
from pfsph.particles import ParticleSet
from pfsph.rough import RoughSurface, rough_surface_points
from pfsph.simulation import Simulation

DX = 5e-5
SURFACE = dict(pattern="dual_rectangular", height=2e-4, width=1.5e-4, gap=2e-4)


def _case(strength=0.0):
    return case_from_dict({
        "case": {"name": "slab"}, "resolution": {"lattice_spacing": DX},
        "forces": {"fluid_fluid_strength": strength, "solid_fluid_strength": 0.0},
        "bodies": [{"kind": "fluid_sphere", "centre": [0.0, 6e-4, 0.0], "radius": 4e-4},
                   {"kind": "rough_surface", "x_range": [-1e-3, 1e-3], "z_range": [-1e-3, 1e-3],
                    "top": 0.0, "thickness": 2e-4, **SURFACE}],
        "domain": {"lower": [-1.2e-3, -6e-4, -1.2e-3], "upper": [1.2e-3, 1.6e-3, 1.2e-3]},
        "time": {"time_step": 1e-6, "steps": 1}})


def _liquid_on_tops(spacing=0.95 * DX, half_width=8e-4):
    """A liquid compressed to (DX / spacing)^3 of the lattice density resting on the
    block tops (pits dry), |x|, |z| <= half_width, up to 1.1 mm."""
    return lattice_points((-half_width, 0.5 * spacing, -half_width),
                          (half_width, 1.1e-3, half_width), spacing)


def _solid():
    s = RoughSurface(**SURFACE)
    return rough_surface_points(s, (-1e-3, 1e-3), (-1e-3, 1e-3), 2e-4, DX)


def test_compressed_liquid_over_the_pits_reads_its_eos_pressure_in_every_ring():
    case = _case()
    liquid, solid = _liquid_on_tops(), _solid()
    sim = Simulation(case, ParticleSet(liquid, np.zeros_like(liquid), solid))
    h = sim.h
    sp = slab_pressure(sim, (0.0, 0.0), h, 2 * h, 5e-4)
    y = sim.fluid_pos[:, 1]
    r = np.hypot(sim.fluid_pos[:, 0], sim.fluid_pos[:, 2])
    inside = (y >= h) & (y < 2 * h) & (r < 5e-4)
    p_eos = float(sim.fluid_pres[inside].mean())
    assert p_eos > 2e3                               # compressed: a few kPa
    # no solid within h of the slab: uniform density there
    assert np.ptp(sim.fluid_pres[inside]) < 1e-6 * p_eos
    # the virial of the SPH pressure forces is the EOS pressure to the lattice's SPH
    # estimate of sum_j (m / rho) r_ij . grad W_ij = -3 (0.8 % here, 3 % in test_measure)
    assert sp.pressure == pytest.approx(p_eos, rel=0.02)
    assert np.allclose(sp.ring_pressure, sp.pressure, rtol=1e-3)
    # a cubic lattice at rest is isotropic: the vertical component alone reads the same,
    # to the 0.6 % that the pairs reaching down into the layer next to the tops (whose
    # pressure the solid changes) add to it
    assert sp.normal_pressure == pytest.approx(sp.pressure, rel=0.01)
    assert np.allclose(sp.ring_normal_pressure, sp.normal_pressure, rtol=3e-3)
    # given the trace only, the normal component is not known
    trace_only = slab_pressure(sim, (0.0, 0.0), h, 2 * h, 5e-4, virial=particle_virial(sim))
    assert trace_only.pressure == pytest.approx(sp.pressure, rel=1e-12)
    assert np.isnan(trace_only.normal_pressure)
    assert sum(sp.ring_particles) == int(inside.sum())
    assert sp.kinetic == 0.0 and sp.ring_kinetic == (0.0,) * 4      # at rest
    # a bulk flow is not pressure: the same liquid moving at 0.2 m/s reads the same
    moving = Simulation(case, ParticleSet(liquid, np.tile([0.2, -0.1, 0.05], (len(liquid), 1)), solid))
    flowing = slab_pressure(moving, (0.0, 0.0), h, 2 * h, 5e-4)
    assert flowing.pressure == pytest.approx(sp.pressure, rel=1e-9)
    assert abs(flowing.kinetic) < 1e-9
    # velocity fluctuations are: their kinetic part is m sum |dv - <dv>|^2 / (3 V)
    rng = np.random.default_rng(0)
    jitter = rng.normal(0.0, 0.05, liquid.shape)
    noisy = Simulation(case, ParticleSet(liquid, jitter, solid))
    jn = slab_pressure(noisy, (0.0, 0.0), h, 2 * h, 5e-4)
    sel = ((noisy.fluid_pos[:, 1] >= h) & (noisy.fluid_pos[:, 1] < 2 * h)
           & (np.hypot(noisy.fluid_pos[:, 0], noisy.fluid_pos[:, 2]) < 5e-4))
    dv = noisy.fluid_vel[sel] - noisy.fluid_vel[sel].mean(axis=0)
    expect = noisy.mass * np.sum(dv * dv) / (3 * noisy.mass * np.sum(noisy.fluid_inv_rho[sel]))
    assert jn.kinetic == pytest.approx(expect, rel=1e-12)
    assert jn.kinetic == pytest.approx(1000 * (DX / (0.95 * DX)) ** 3 * 0.05**2, rel=0.1)
    # a slab over empty space has too few particles: NaN, not a number from nothing
    empty = slab_pressure(sim, (0.0, 0.0), 2e-3, 2.2e-3, 5e-4)
    assert np.isnan(empty.pressure) and all(n == 0 for n in empty.ring_particles)


def test_the_cohesive_pair_force_lowers_the_slab_pressure_as_in_the_bulk():
    """With s_ff on, the pair force's virial (negative: cohesion) enters as in the
    free-droplet virial pressure of test_measure: the slab reads the EOS pressure plus
    a cohesive part of SPEC.md §4's order (kPa)."""
    liquid, solid = _liquid_on_tops(), _solid()
    off = Simulation(_case(0.0), ParticleSet(liquid, np.zeros_like(liquid), solid))
    on = Simulation(_case(3.5e-6), ParticleSet(liquid, np.zeros_like(liquid), solid))
    p_off = slab_pressure(off, (0.0, 0.0), off.h, 2 * off.h, 5e-4).pressure
    p_on = slab_pressure(on, (0.0, 0.0), on.h, 2 * on.h, 5e-4).pressure
    assert -6e3 < p_on - p_off < -1.5e3


def test_bad_slabs_are_refused():
    liquid, solid = _liquid_on_tops(), _solid()
    sim = Simulation(_case(), ParticleSet(liquid, np.zeros_like(liquid), solid))
    with pytest.raises(ValueError, match="top must lie above"):
        slab_pressure(sim, (0.0, 0.0), 2e-4, 1e-4, 5e-4)
    with pytest.raises(ValueError, match="radius"):
        slab_pressure(sim, (0.0, 0.0), 1e-4, 2e-4, 0.0)
    with pytest.raises(ValueError, match="rings"):
        slab_pressure(sim, (0.0, 0.0), 1e-4, 2e-4, 5e-4, rings=0)
    with pytest.raises(ValueError, match="one value or one 3 x 3 tensor per fluid particle"):
        slab_pressure(sim, (0.0, 0.0), 1e-4, 2e-4, 5e-4, virial=np.zeros(3))


def test_measure_state_reports_the_slab_pressure_by_ring():
    """A round compressed liquid column on the tops: measure_state's slab pressure is
    slab_pressure over the contact area, in the rings of the wet fractions; the inner
    rings read the EOS pressure, the outer one, within h of the liquid's free side,
    less (the local virial there includes the free surface's tension)."""
    case = _case()
    liquid = _liquid_on_tops()
    liquid = liquid[np.hypot(liquid[:, 0], liquid[:, 2]) < 7e-4]
    solid = _solid()
    pos = np.vstack([liquid, solid])
    kind = np.r_[np.zeros(len(liquid), np.int64), np.ones(len(solid), np.int64)]
    sim = Simulation(case, ParticleSet(liquid, np.zeros_like(liquid), solid))
    density = np.r_[sim.fluid_rho[np.argsort(sim.fluid_id)], np.full(len(solid), 1000.0)]
    m = measure_state(case, pos, np.zeros_like(pos), density, kind, pressure=True)
    assert m["wetting_state"] == "Cassie"
    radius = DX * np.sqrt(m["contact_columns"] / np.pi)
    assert radius == pytest.approx(7e-4, rel=0.05)
    sp = slab_pressure(sim, (m["centre"][0], m["centre"][2]), sim.h, 2 * sim.h, radius)
    assert m["slab_pressure"] == pytest.approx(sp.pressure, rel=1e-12)
    rings = [m[f"slab_pressure_ring{i}"] for i in range(1, 5)]
    assert rings == pytest.approx(list(sp.ring_pressure), rel=1e-12)
    p_eos = float(sim.fluid_pres.max())
    assert rings[0] == pytest.approx(p_eos, rel=0.04) and rings[1] == pytest.approx(p_eos, rel=0.04)
    assert rings[3] < 0.9 * rings[0]
    # without the flag nothing is computed; the CSV gains the columns only with it
    plain = measure_state(case, pos, np.zeros_like(pos), density, kind)
    assert "slab_pressure" not in plain
    m.update(step=0, time=0.0, centre_y=m["centre"][1])
    plain.update(step=0, time=0.0, centre_y=plain["centre"][1])
    # (on blocks the contact-line columns come last)
    assert history_csv([m]).splitlines()[0].endswith(",".join(PRESSURE_COLUMNS + CONTACT_LINE_COLUMNS))
    assert "slab_pressure" not in history_csv([plain]).splitlines()[0]


def test_a_ring_without_pits_or_liquid_is_none_and_drawn_as_a_dash():
    """A liquid column 0.4 mm square on the central block (0.15 mm wide) of the
    dual-rectangular surface: the inner two rings (0.06 mm wide) lie over the block,
    so they have no depression site: None, not a number, in measure_state and '-' in
    the text."""
    from pfsph.measure.snapshot import format_measurement
    case = _case()
    liquid = _liquid_on_tops()
    liquid = liquid[(np.abs(liquid[:, 0]) < 2e-4) & (np.abs(liquid[:, 2]) < 2e-4)]
    solid = _solid()
    pos = np.vstack([liquid, solid])
    kind = np.r_[np.zeros(len(liquid), np.int64), np.ones(len(solid), np.int64)]
    m = measure_state(case, pos, np.zeros_like(pos), np.full(len(pos), 1000.0), kind,
                      pressure=True)
    assert m["wet_fraction_ring1"] is None and m["wet_fraction_ring2"] is None
    assert m["wet_fraction_ring3"] is not None and m["wet_fraction_ring4"] is not None
    m.update(step=0, time=0.0, snapshot="-")
    line = next(s for s in format_measurement(m).splitlines() if "wet by ring" in s)
    assert line.split()[3].startswith("-/-/")
    # a narrower column (0.24 mm square): its central ring holds fewer than 10
    # particles of the slab, so no pressure there either
    narrow = liquid[(np.abs(liquid[:, 0]) < 1.2e-4) & (np.abs(liquid[:, 2]) < 1.2e-4)]
    pos = np.vstack([narrow, solid])
    kind = np.r_[np.zeros(len(narrow), np.int64), np.ones(len(solid), np.int64)]
    m = measure_state(case, pos, np.zeros_like(pos), np.full(len(pos), 1000.0), kind,
                      pressure=True)
    assert m["slab_pressure_ring1"] is None and m["slab_pressure"] is not None
    m.update(step=0, time=0.0, snapshot="-")
    line = next(s for s in format_measurement(m).splitlines() if "slab pressure" in s)
    assert "by ring -/" in line
