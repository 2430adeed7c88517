"""Hemiwicking in a groove narrower than the support radius (examples/groove_filament.toml).

A 1 mm filament of liquid released above one groove of the paper's fine sinusoid
(A = T = 0.2 mm, 4 dx).  The continuum rule (Bico, Tordeux & Quere 2001,
:func:`pfsph.rough.hemiwicking_angle`, 64.3 deg here) says it runs along the groove
only if theta_0 < theta_c.  With the reference solid density pfsph follows the rule
(both sides are tested), with the floored one it beads up above theta_c (only that side
is tested);
with the summed solid density the uncovered, under-dense solid pulls the liquid along
the groove whatever s_sf (docs/validation.md, Table II slow).  The flat-plate theta_0 of each s_sf
is the one stored by the smooth-plate calibrations (results/table1_*.json, the same
s_ff and dx as the example).  The summed-density test states the continuum result and
is a strict xfail: it records the known artefact, and a change of the solid model that
removes it turns it into an XPASS, which fails the run until the mark is removed.
"""
from __future__ import annotations

import math
import tomllib
from pathlib import Path

import numpy as np
import pytest
from scipy import integrate, special

from pfsph.case import case_from_dict
from pfsph.io.vtk import read_snapshot
from pfsph.rough import PAPER_SURFACES, RoughSurface, hemiwicking_angle
from pfsph.run import list_snapshots, run_case
from pfsph.studies.common import load_result

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "groove_filament.toml"


def test_sinusoid_area_ratio_against_the_elliptic_integral():
    s = RoughSurface(**PAPER_SURFACES["sinusoidal_fine"])
    k2 = (math.pi * s.height / s.period) ** 2
    exact = 2.0 / math.pi * math.sqrt(1.0 + k2) * special.ellipe(k2 / (1.0 + k2))
    assert s.area_ratio() == pytest.approx(exact, rel=1e-6)
    assert hemiwicking_angle(s) == pytest.approx(math.degrees(math.acos(1.0 / exact)), abs=1e-6)


def test_dual_sinusoid_area_ratio_against_quadrature():
    s = RoughSurface(**PAPER_SURFACES["dual_sinusoidal_medium"])
    a = math.pi * s.height / s.period
    f = lambda v, u: math.sqrt(1.0 + (a * math.sin(u)) ** 2 + (a * math.sin(v)) ** 2)
    exact = integrate.dblquad(f, 0, 2 * math.pi, 0, 2 * math.pi, epsabs=1e-10)[0] / (4 * math.pi ** 2)
    assert s.area_ratio() == pytest.approx(exact, rel=1e-6)


def test_bar_hemiwicking_angle_is_floor_over_floor_and_walls():
    # bars: liquid in a gap wets its floor d and two walls H: cos theta_c = d / (d + 2H)
    s = RoughSurface(**PAPER_SURFACES["rectangular_medium"])
    assert math.cos(math.radians(hemiwicking_angle(s))) == pytest.approx(s.gap / (s.gap + 2 * s.height))


def _filament_extent(tmp_path, solid_density, solid_fluid_strength):
    d = tomllib.loads(EXAMPLE.read_text())
    d["model"]["solid_density"] = solid_density
    d["forces"]["solid_fluid_strength"] = solid_fluid_strength
    d["time"]["end_time"] = 0.015
    out = tmp_path / f"{solid_density}_{solid_fluid_strength:g}"
    result = run_case(case_from_dict(d), out, progress=False)
    if result.status != "finished":       # not an AssertionError: see the xfail below
        raise RuntimeError(f"filament run {out.name}: {result.status}")
    first, last = (read_snapshot(p) for p in (list_snapshots(out)[0], list_snapshots(out)[-1]))
    def extent(snap):
        z = snap.positions[snap.fields["kind"] == 0, 2]
        return np.percentile(z, 95) - np.percentile(z, 5)
    return extent(first), extent(last)


def _flat_theta(study, solid_density, solid_fluid_strength):
    """theta_0 on a flat plate for this s_sf, as stored by the smooth-plate calibration
    ``study`` (made with the example's s_ff and dx and this solid density mode)."""
    stored = load_result(study, EXAMPLE.parents[1] / "results")
    case = tomllib.loads(EXAMPLE.read_text())
    # RuntimeError, not AssertionError: a wrong premise must fail the xfail test too
    if (stored["model"]["solid_density"] != solid_density
            or stored["fluid_fluid_strength"] != case["forces"]["fluid_fluid_strength"]
            or stored["lattice_spacing"] != case["resolution"]["lattice_spacing"]):
        raise RuntimeError(f"results/{study}.json was not made with the example's model, s_ff and dx")
    (row,) = [r for r in stored["rows"]
              if math.isclose(r["solid_fluid_strength"], solid_fluid_strength, abs_tol=1e-12)]
    return row["theta"]


@pytest.mark.parametrize("solid_fluid_strength", [3.0e-6, 6.0e-6])
def test_reference_solid_wicks_only_below_the_hemiwicking_angle(tmp_path, solid_fluid_strength):
    theta_c = hemiwicking_angle(RoughSurface(**PAPER_SURFACES["sinusoidal_fine"]))
    wicks = _flat_theta("table1_solid_reference", "reference", solid_fluid_strength) < theta_c
    # the two strengths straddle theta_c (more adhesion, lower theta_0), so both
    # branches below are exercised; a recalibration that moved them fails here
    assert wicks == (solid_fluid_strength == 6.0e-6)
    start, end = _filament_extent(tmp_path, "reference", solid_fluid_strength)
    if wicks:
        assert end > 2.0 * start      # theta_0 = 45.9 deg: measured 2.4 mm from 0.9 mm
    else:
        assert end < 0.75 * start     # theta_0 = 107.2 deg: beads up, 0.56 mm


@pytest.mark.xfail(strict=True, raises=AssertionError,
                   reason="summed solid density: the under-dense uncovered solid pulls the "
                   "liquid along sub-kernel grooves at any s_sf (docs/validation.md, Table II slow)")
def test_summed_solid_density_follows_the_hemiwicking_rule(tmp_path):
    # a continuum liquid beads up; pfsph's filament runs along the groove (2.7 mm from
    # 0.9 mm).  Only the last line may fail as expected (raises=AssertionError): a broken
    # premise, a run that does not finish or one that starts wrong raises RuntimeError
    # and fails the test.  The premise: s_sf = 0 gives theta_0 = 131 deg on a flat
    # plate, far above theta_c = 64.3 deg, so a continuum liquid does not wick
    theta_c = hemiwicking_angle(RoughSurface(**PAPER_SURFACES["sinusoidal_fine"]))
    theta_0 = _flat_theta("table1_calibrated_sff", "summation", 0.0)
    if not theta_0 > theta_c + 30.0:
        raise RuntimeError(f"theta_0 = {theta_0:.1f} deg is not well above theta_c = {theta_c:.1f}")
    start, end = _filament_extent(tmp_path, "summation", 0.0)
    if not 0.8e-3 < start < 1.0e-3:
        raise RuntimeError(f"the filament starts {start * 1e3:.2f} mm long, not 0.9 mm")
    assert end < start


def test_floored_solid_density_follows_the_hemiwicking_rule(tmp_path):
    # the same filament with the solid parts floored at the flat wall's (pfsph.solid_floor):
    # the crests (0.33 rho0 summed) pull no harder than a flat top layer, and a liquid
    # with theta_0 = 124.9 deg on a flat plate (results/table1_floored.json), far above
    # theta_c = 64.3 deg, beads up as a continuum liquid does (measured 0.37 mm from
    # 0.9 mm; the summed mode runs to 2.9 mm at this s_sf)
    strength = 4.602977341620882e-07
    theta_c = hemiwicking_angle(RoughSurface(**PAPER_SURFACES["sinusoidal_fine"]))
    assert _flat_theta("table1_floored", "floored", strength) > theta_c + 30.0
    start, end = _filament_extent(tmp_path, "floored", strength)
    assert 0.8e-3 < start < 1.0e-3
    assert end < 0.75 * start
