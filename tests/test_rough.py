"""Rough surfaces (pfsph.rough), the Cassie / Wenzel classifier (pfsph.measure.wetting)
and the capillary numbers of Eq. 27-31, against analytic values and the paper."""
from __future__ import annotations

import math

import numpy as np
import pytest

from pfsph.case import CaseError, case_from_dict
from pfsph.geometry import lattice_points
from pfsph.measure.wetting import (CASSIE, CASSIE_WENZEL, NO_CONTACT, WENZEL,
                                   classify_wetting, solid_columns)
from pfsph.particles import build_particles
from pfsph.rough import (PAPER_SURFACES, RoughSurface, critical_pressure, laplace_pressure,
                         rough_surface_points)

DX = 5e-5
THICK = 4 * DX


def _whole_periods(surface, n=4):
    """x and z ranges spanning n whole periods (half-open: the last column dropped)."""
    p = surface.spatial_period
    lo = DX * round((surface.centre[0] - 0.5 * p) / DX)     # on the lattice
    return (lo, lo + n * p - DX), (lo, lo + n * p - DX)


@pytest.mark.parametrize("name", sorted(PAPER_SURFACES))
def test_builder_columns_follow_the_analytic_surface(name):
    s = RoughSurface(**PAPER_SURFACES[name])
    xr, zr = _whole_periods(s)
    pts = rough_surface_points(s, xr, zr, THICK, DX)
    keys, tops = solid_columns(pts, DX)
    x, z = keys[:, 0] * DX, keys[:, 1] * DX
    # every lattice column of the extent is present and filled from the bottom up
    nx = round((xr[1] - xr[0]) / DX) + 1
    assert len(keys) == nx * nx
    bottom = s.top - s.depth - THICK
    y_min = DX * math.ceil(bottom / DX - 1e-9)          # lowest lattice layer in the solid
    assert np.isclose(pts[:, 1].min(), y_min)
    _, inverse = np.unique(np.round(pts[:, [0, 2]] / DX).astype(np.int64), axis=0,
                           return_inverse=True)
    counts = np.bincount(inverse.ravel())
    assert np.array_equal(counts, np.rint((tops - y_min) / DX).astype(int) + 1)
    # each column's top particle lies on or within one spacing below S(x, z)
    surf = s.surface(x, z)
    assert np.all(tops <= surf + 1e-12) and np.all(tops > surf - DX)
    assert np.isclose(tops.max(), s.top) and np.isclose(pts[:, 1].max(), s.top)
    assert tops.min() <= s.top - s.depth + DX


@pytest.mark.parametrize("name", ["sinusoidal_fine", "sinusoidal_coarse", "dual_sinusoidal_medium"])
def test_sinusoid_columns_against_eq_25_26_written_out(name):
    # independent of RoughSurface.surface: Eq. 25 / 26 (SPEC.md S3) with A = 0.2 mm,
    # shifted so that the crest is at y = 0; each column's top particle is the highest
    # lattice layer at or below S, and the solid count is the sum over the columns
    geo = PAPER_SURFACES[name]
    a, t = geo["height"], geo["period"]
    s = RoughSurface(**geo)
    xr, zr = _whole_periods(s, n=2)
    pts = rough_surface_points(s, xr, zr, THICK, DX)
    keys, tops = solid_columns(pts, DX)
    x, z = keys[:, 0] * DX, keys[:, 1] * DX
    if name.startswith("dual"):
        surf = a / 2 * np.cos(2 * np.pi * x / t) + a / 2 * np.cos(2 * np.pi * z / t) - a
        lowest = -2 * a
    else:
        surf = a / 2 * np.cos(2 * np.pi * x / t) - a / 2
        lowest = -a
    assert np.allclose(tops, DX * np.floor(surf / DX + 1e-9), atol=1e-12)
    y_min = DX * math.ceil((lowest - THICK) / DX - 1e-9)
    assert len(pts) == int(np.sum(np.rint((tops - y_min) / DX) + 1))


@pytest.mark.parametrize("pattern, width, gap", [("rectangular", 1.5e-4, 2e-4),
                                                  ("dual_rectangular", 1.5e-4, 2e-4),
                                                  ("dual_rectangular", 2e-4, 2.5e-4)])
def test_block_columns_cover_the_area_fraction_exactly(pattern, width, gap):
    s = RoughSurface(pattern, 2e-4, width=width, gap=gap)
    xr, zr = _whole_periods(s, n=3)
    pts = rough_surface_points(s, xr, zr, THICK, DX)
    keys, tops = solid_columns(pts, DX)
    high = np.isclose(tops, s.top)
    frac = width / (width + gap)
    assert high.mean() == pytest.approx(frac if pattern == "rectangular" else frac ** 2, abs=1e-12)
    # the pits are exactly H deep and the blocks exactly H / dx layers above them
    assert np.allclose(tops[~high], s.top - s.height)
    # total count: analytic
    n_cols = len(keys)
    layers_low = round(THICK / DX) + 1
    expected = n_cols * layers_low + int(high.sum()) * round(s.height / DX)
    assert len(pts) == expected
    # a block centred at x = 0: its particle columns are symmetric when l/dx is odd
    if round(width / DX) % 2 == 1:
        xs = np.unique(np.round(keys[high & (np.abs(keys[:, 0] * DX) < width), 0]))
        assert np.array_equal(xs, -xs[::-1])


@pytest.mark.parametrize("name, paper", [("rectangular_fine", 0.0469), ("rectangular_medium", 0.0781),
                                         ("rectangular_coarse", 0.0977),
                                         ("dual_rectangular_fine", 0.0469),
                                         ("sinusoidal_fine", 0.0625), ("sinusoidal_medium", 0.0781),
                                         ("sinusoidal_coarse", 0.0938),
                                         ("dual_sinusoidal_coarse", 0.0938)])
def test_roughness_ratio_equals_table_ii(name, paper):
    s = RoughSurface(**PAPER_SURFACES[name])
    assert s.roughness_ratio(0.8e-3) == pytest.approx(paper, abs=5.1e-5)   # 4 digits


def test_critical_pressure_against_the_paper():
    # SPEC S5: p_c = 235.81, 193.49, 209.61 Pa.  At the paper's sigma = 73.14 mN/m and
    # theta_0 = 122.7 deg, fine is within 1 %; the paper's three numbers all follow
    # exactly from sigma = 72.75 mN/m (water at 20 C), which it must have used.
    fine = critical_pressure(0.07314, 122.7, 1.5e-4, 2e-4)
    assert fine == pytest.approx(235.81, rel=0.01)
    for (l, d), paper in (((1.5e-4, 2e-4), 235.81), ((2e-4, 2.5e-4), 193.49),
                          ((2.5e-4, 2.5e-4), 209.61)):
        assert critical_pressure(0.07275, 122.7, l, d) == pytest.approx(paper, abs=0.01)
    # a hydrophilic surface has no positive barrier
    assert critical_pressure(0.07275, 84.7, 1.5e-4, 2e-4) < 0
    # Table III: Delta P = 2 sigma / R_eq (330.68 Pa at R_eq = 0.44 mm, with sigma = 72.75)
    assert laplace_pressure(0.07275, 0.44e-3) == pytest.approx(330.68, rel=5e-3)


def test_bad_surface_parameters_are_refused():
    with pytest.raises(ValueError, match="pattern"):
        RoughSurface("zigzag", 2e-4, width=1e-4, gap=1e-4)
    with pytest.raises(ValueError, match="gap"):
        RoughSurface("rectangular", 2e-4, width=1e-4)
    with pytest.raises(ValueError, match="period"):
        RoughSurface("sinusoidal", 2e-4)


# ----------------------------------------------------------------------- case files
def _rough_case(**surface):
    body = {"kind": "rough_surface", "pattern": "dual_rectangular", "x_range": [-1e-3, 1e-3],
            "z_range": [-1e-3, 1e-3], "top": 0.0, "thickness": 4e-4, "height": 2e-4,
            "width": 3e-4, "gap": 4e-4}
    body.update(surface)
    return {"case": {"name": "r"}, "resolution": {"lattice_spacing": 1e-4},
            "bodies": [{"kind": "fluid_sphere", "centre": [0.0, 5e-4, 0.0], "radius": 3e-4}, body],
            "time": {"steps": 1}}


def test_a_periodic_box_must_hold_whole_periods_of_the_texture():
    # dual blocks, period l + d = 0.7 mm: a 2.1 mm periodic box tiles, 2.0 mm leaves a
    # seam; the texture must span the periodic box (less one spacing at its top end)
    def with_domain(x_half, periodic_z=False):
        d = _rough_case(x_range=[-x_half, x_half], z_range=[-1.05e-3, 1.05e-3])
        d["domain"] = {"lower": [-x_half, -1e-3, -1.05e-3], "upper": [x_half, 1.5e-3, 1.05e-3],
                       "periodic_x": True, "periodic_z": periodic_z}
        return d
    assert case_from_dict(with_domain(1.05e-3)).domain.periodic_x
    with pytest.raises(CaseError, match=r"periodic_x = true: the box is 0.002 m long on x, "
                                        r"not a whole number of bodies\[1\]'s surface period 0.0007 m"):
        case_from_dict(with_domain(1e-3))
    short = with_domain(1.05e-3)
    short["bodies"][1]["x_range"] = [-1.05e-3, 0.9e-3]       # 1.5 spacings short of the top
    with pytest.raises(CaseError, match=r"bodies\[1\].x_range = \[-0.00105, 0.0009\]: a rough_surface "
                                        r"in a box periodic on x must span it"):
        case_from_dict(short)
    short["bodies"][1]["x_range"] = [-1.05e-3, 0.95e-3]      # one spacing short: the wrap fills it
    assert case_from_dict(short).domain.periodic_x
    assert case_from_dict(with_domain(1.05e-3, periodic_z=True)).domain.periodic_z
    bars = with_domain(1.05e-3)
    bars["bodies"][1]["pattern"] = "rectangular"
    bars["domain"]["upper"][2] = 1.1e-3           # bars run along z: any z length tiles
    bars["domain"]["lower"][2] = -1.1e-3
    bars["domain"]["periodic_z"] = True
    bars["bodies"][1]["z_range"] = [-1.1e-3, 1.1e-3]
    assert case_from_dict(bars).domain.periodic_z
    blocks = {**bars, "bodies": [bars["bodies"][0], {**bars["bodies"][1], "pattern": "dual_rectangular"}]}
    with pytest.raises(CaseError, match="periodic_z = true: the box is 0.0022 m long on z"):
        case_from_dict(blocks)


def test_show_case_draws_the_rough_geometry_without_running(tmp_path, capsys):
    # `pfsph show CASE.toml`: the initial particles of the case, the roughness included,
    # drawn to a PNG next to it; nothing is run; a bad case is one line
    import tomli_w
    from pfsph.cli import main
    from pfsph.show import render_case_png
    d = _rough_case()
    (tmp_path / "r.toml").write_text(tomli_w.dumps(d))
    ps = build_particles(case_from_dict(d))
    info = render_case_png(tmp_path / "r.toml", tmp_path / "direct.png")
    assert (info["n_fluid"], info["n_solid"]) == (ps.n_fluid, ps.n_solid)
    assert info["particle_spacing"] == pytest.approx(1e-4) and info["n_section_solid"] > 0
    assert main(["show", str(tmp_path / "r.toml")]) == 0
    png = tmp_path / "r.png"
    assert capsys.readouterr().out.strip() == str(png)
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 10_000
    assert not (tmp_path / "r").exists()                      # no run directory
    d["bodies"][1]["pattern"] = "wavy"
    (tmp_path / "bad.toml").write_text(tomli_w.dumps(d))
    assert main(["show", str(tmp_path / "bad.toml")]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "bodies[1].pattern" in err and not (tmp_path / "bad.png").exists()


def test_rough_surface_case_builds_the_same_particles_as_the_builder():
    case = case_from_dict(_rough_case())
    ps = build_particles(case)
    direct = rough_surface_points(case.bodies[1].rough_surface(), (-1e-3, 1e-3), (-1e-3, 1e-3),
                                  4e-4, 1e-4)
    assert ps.n_solid == len(direct) > 0
    assert np.isclose(ps.solid_positions[:, 1].min(), -6e-4)
    # round trip through the stored case
    again = case_from_dict(case.to_dict())
    assert again.bodies[1] == case.bodies[1]


@pytest.mark.parametrize("edit, needle", [
    ({"pattern": "zigzag"}, "bodies[1].pattern = 'zigzag'"),
    ({"width": None}, "bodies[1].width: missing"),
    ({"thickness": 2e-4}, "below the lowest point"),
    ({"height": -1e-4}, "bodies[1].height"),
    ({"block_centre": [0.0]}, "bodies[1].block_centre"),
])
def test_bad_rough_surface_input_is_one_line(edit, needle):
    d = _rough_case(**{k: v for k, v in edit.items() if v is not None})
    for k, v in edit.items():
        if v is None:
            d["bodies"][1].pop(k)
    with pytest.raises(CaseError) as err:
        case_from_dict(d)
    assert needle in str(err.value) and "\n" not in str(err.value)


def test_fluid_in_a_block_is_an_overlap_but_fluid_in_a_pit_is_not():
    # over a block (centred at 0), a sphere reaching below the block top overlaps it
    d = _rough_case()
    d["bodies"][0].update(centre=[0.0, 1.5e-4, 0.0], radius=2.5e-4)
    with pytest.raises(CaseError, match="overlaps the solid"):
        build_particles(case_from_dict(d))
    # the same sphere over the middle of a pit (0.4 mm wide) dips into it: allowed,
    # and fluid particles do lie below the block tops
    d["bodies"][0].update(centre=[3.5e-4, 1.5e-4, 3.5e-4])
    ps = build_particles(case_from_dict(d))
    assert (ps.fluid_positions[:, 1] < 1e-9).sum() > 10     # at the block-top layer, in the pit


# ----------------------------------------------------------------------- classifier
def _synthetic(fill, seed=0):
    """Dual-rectangular solid and a liquid slab resting on it; ``fill`` in [0, 1] of
    the pit depth (from the bottom) is filled with liquid, on a jittered lattice
    of spacing 0.92 dx (a compressed liquid)."""
    rng = np.random.default_rng(seed)
    s = RoughSurface("dual_rectangular", 2e-4, width=1.5e-4, gap=2e-4)
    solid = rough_surface_points(s, (-1e-3, 1e-3), (-1e-3, 1e-3), THICK, DX)
    a = 0.92 * DX
    liquid = lattice_points((-6e-4, -2e-4 + 0.5 * a, -6e-4), (6e-4, 4e-4, 6e-4), a)
    liquid = liquid + rng.normal(0.0, 0.05 * DX, liquid.shape)
    surf = s.surface(liquid[:, 0], liquid[:, 2])
    in_pit = liquid[:, 1] < s.top + 0.5 * DX
    keep = ~in_pit & (liquid[:, 1] >= s.top + DX) | (in_pit & (liquid[:, 1] > surf + 0.5 * DX) &
                                                     (liquid[:, 1] < s.top - s.height + DX * 0.5
                                                      + fill * s.height))
    return liquid[keep], solid


@pytest.mark.parametrize("fill, state", [(0.0, CASSIE), (1.0, WENZEL), (0.5, CASSIE_WENZEL)])
def test_classifier_on_synthetic_states(fill, state):
    liquid, solid = _synthetic(fill)
    ws = classify_wetting(liquid, solid, DX)
    assert ws.state == state
    assert ws.wet_fraction == pytest.approx(fill, abs=0.08)
    assert ws.depression_sites > 1000


@pytest.mark.parametrize("fill", [0.0, 0.5, 1.0])
def test_reach_and_floor_fraction_on_synthetic_states(fill):
    """Filled from the floor to ``fill`` of the depth: the floor is wet in every pit
    column unless the pits are dry; a full pit is wet from the mouth down."""
    ws = classify_wetting(*_synthetic(fill), DX)
    assert ws.floor_fraction == pytest.approx(0.0 if fill == 0 else 1.0, abs=0.05)
    assert ws.reach == pytest.approx(fill if fill != 0.5 else 1.0, abs=0.05)


def test_a_sagging_meniscus_wets_the_mouth_layer_only():
    """A Cassie droplet whose liquid sags to the level of the block tops over the pits:
    phi = 1 / n of the sites (borderline Cassie / Cassie-Wenzel for these 4 dx deep
    pits), but the reach is the mouth layer only and no floor is wet."""
    liquid, solid = _synthetic(0.0)
    s = RoughSurface("dual_rectangular", 2e-4, width=1.5e-4, gap=2e-4)
    a = 0.92 * DX
    sag = lattice_points((-6e-4, -0.1 * DX, -6e-4), (6e-4, 0.1 * DX, 6e-4), a)
    sag = sag[s.surface(sag[:, 0], sag[:, 2]) < -0.5 * DX]
    ws = classify_wetting(np.vstack([liquid, sag]), solid, DX)
    n = round(s.height / DX)
    assert ws.wet_fraction == pytest.approx(1 / n, abs=0.05)
    assert ws.reach == pytest.approx(1 / n) and ws.floor_fraction == 0.0


def test_classifier_without_contact():
    liquid, solid = _synthetic(0.0)
    ws = classify_wetting(liquid + [0.0, 1e-3, 0.0], solid, DX)
    assert ws.state == NO_CONTACT


def test_ring_wet_fractions_say_where_under_the_droplet_the_pits_are_wet():
    """Pits filled only within 0.3 mm of the centre of a 1.2 mm square slab (contact
    area equivalent radius about 0.66 mm, rings 0.17 mm wide): the pits of the inner
    two rings are full, those of the outer two dry; uniformly filled or dry pits give the same phi in every ring."""
    liquid, solid = _synthetic(1.0)
    s = RoughSurface("dual_rectangular", 2e-4, width=1.5e-4, gap=2e-4)
    in_pit = liquid[:, 1] < s.top + 0.5 * DX
    far = np.hypot(liquid[:, 0], liquid[:, 2]) >= 3e-4
    ws = classify_wetting(liquid[~(in_pit & far)], solid, DX)
    r1, r2, r3, r4 = ws.ring_wet_fraction
    assert r1 > 0.85 and r2 > 0.5 and r3 < 0.05 and r4 < 0.05
    assert ws.contact_radius == pytest.approx(DX * math.sqrt(ws.contact_columns / math.pi))
    for fill in (0.0, 1.0):
        ws = classify_wetting(*_synthetic(fill), DX)
        assert np.allclose(ws.ring_wet_fraction, ws.wet_fraction, atol=0.1)
    assert classify_wetting(*_synthetic(1.0), DX, rings=0).ring_wet_fraction == ()
    with pytest.raises(ValueError, match="rings"):
        classify_wetting(*_synthetic(1.0), DX, rings=-1)
