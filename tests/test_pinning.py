"""Where a contact line stands relative to the edges of bars and blocks
(pfsph.measure.pinning), on particle sets whose line position is known by
construction: liquid lattice layers resting one spacing above fine bars (columns of
bar 0 at x = -0.05, 0, 0.05 mm, of bar 1 at 0.3, 0.35, 0.4 mm; its outer edge at
0.425 mm)."""
from __future__ import annotations

import math

import numpy as np
import pytest

from pfsph.measure.pinning import contact_line_edges, top_segments
from pfsph.rough import PAPER_SURFACES, RoughSurface, rough_surface_points

DX = 5e-5
MM = 1e-3


def _solid(name="rectangular_fine", centre=(0.0, 0.0)):
    geo = RoughSurface(**PAPER_SURFACES[name], centre=centre)
    return rough_surface_points(geo, (-1.2 * MM, 1.2 * MM), (-1.2 * MM, 1.2 * MM), 4 * DX, DX)


def _liquid(x_cols, z_cols, layers=4):
    """Lattice liquid over the columns x_cols, z_cols (in dx), layers 1.. above the tops."""
    g = np.array(np.meshgrid(np.asarray(x_cols) * DX, np.arange(1, layers + 1) * DX,
                             np.asarray(z_cols) * DX, indexing="ij")).reshape(3, -1).T
    return g


def _ends(edges):
    return {f"{e.axis}{'+' if e.side > 0 else '-'}": e for e in edges}


def test_top_segments_are_runs_of_columns_widened_by_half_a_spacing():
    seg = top_segments(np.array([0, 1, 2, 5, 6, 2]) * DX, DX)
    assert np.allclose(seg / DX, [[-0.5, 2.5], [4.5, 6.5]])
    assert top_segments(np.zeros(0), DX).shape == (0, 2)


def test_a_line_at_the_outer_edge_of_a_bar_is_pinned_there():
    # liquid over x = -0.4 .. 0.4 mm: the outermost resting particles stand on bar 1's
    # outer columns; the liquid over the gaps at the resting height spans them
    solid = _solid()
    e = _ends(contact_line_edges(_liquid(range(-8, 9), range(-6, 7)), solid, DX))
    for end, sign in (("x+", 1), ("x-", -1)):
        assert e[end].position == pytest.approx(sign * 0.425 * MM)
        assert e[end].top_edge == pytest.approx(sign * 0.425 * MM)
        assert e[end].edge_offset == pytest.approx(0.0, abs=1e-12)
        assert e[end].over_top and e[end].pinned(DX)
    # along the bars the top goes on to the end of the plate, which is no edge
    assert e["z+"].position == pytest.approx(6.5 * DX) and e["z+"].over_top
    assert math.isnan(e["z+"].top_edge) and math.isnan(e["z-"].edge_offset)
    assert not e["z+"].pinned(DX) and not e["z-"].pinned(DX)


@pytest.mark.parametrize("inside, pinned", [(0.1, True), (0.9, True), (1.1, False), (1.6, False)])
def test_the_line_is_at_the_edge_while_its_particle_stands_over_the_last_column(inside, pinned):
    # the outermost resting particle off the lattice, ``inside`` spacings inside bar
    # 1's outer edge (0.425 mm): over its last column (the cell [0.375, 0.425] mm),
    # i.e. at the edge (offset >= -dx/2), while inside <= 1
    solid = _solid()
    drop = _liquid(range(-6, 7), range(-6, 7))                # ends on 0.3 mm
    tip = np.array([[0.425 * MM - inside * DX, DX, 0.0]])
    e = _ends(contact_line_edges(np.vstack([drop, tip]), solid, DX))
    assert e["x+"].over_top
    assert e["x+"].edge_offset == pytest.approx((0.5 - inside) * DX)
    assert e["x+"].pinned(DX) is pinned


def test_a_meniscus_bulging_out_over_the_gap_does_not_move_the_line():
    solid = _solid()
    drop = _liquid(range(-8, 9), range(-6, 7))
    bulge = np.array([[0.45 * MM, 1.3 * DX, 0.0], [0.47 * MM, 1.45 * DX, DX]])
    e = _ends(contact_line_edges(np.vstack([drop, bulge]), solid, DX))
    assert e["x+"].edge_offset == pytest.approx(0.0, abs=1e-12) and e["x+"].pinned(DX)


def test_a_line_inside_a_bar_and_one_gone_into_the_gap():
    solid = _solid()
    # ends on bar 1's first column (0.3 mm): two spacings inside its outer edge
    e = _ends(contact_line_edges(_liquid(range(-6, 7), range(-6, 7)), solid, DX))
    assert e["x+"].edge_offset == pytest.approx(-2 * DX) and e["x+"].over_top
    assert not e["x+"].pinned(DX)
    # liquid that went down past bar 1's edge into the gap, to x = 0.5 mm
    into = np.array([[0.45 * MM, -DX, 0.0], [0.5 * MM, -DX, 0.0]])
    e = _ends(contact_line_edges(np.vstack([_liquid(range(-8, 9), range(-6, 7)), into]), solid, DX))
    assert not e["x+"].over_top and not e["x+"].pinned(DX)
    assert e["x+"].top_edge == pytest.approx(0.425 * MM)
    assert e["x+"].edge_offset == pytest.approx(2 * DX)
    assert e["x-"].pinned(DX)                     # the other side did not move


def test_blocks_pin_in_z_and_a_line_over_a_groove_has_no_edge():
    # dual-rectangular fine: blocks along z at z = -0.05..0.05, 0.3..0.4 mm (x = 0)
    blocks = _solid("dual_rectangular_fine")
    e = _ends(contact_line_edges(_liquid(range(-8, 9), range(-8, 9)), blocks, DX))
    assert all(e[k].pinned(DX) for k in ("x+", "x-", "z+", "z-"))
    assert e["z+"].position == pytest.approx(0.425 * MM)
    # a droplet centred over the groove between two bars: the zy plane through its
    # centre (x = 0.2 mm, mid-gap) has no top under it
    bars = _solid()
    drop = _liquid(range(-2, 11), range(-6, 7))
    sag = np.array([[0.2 * MM, -DX, 0.1 * MM]])          # liquid sagging into the groove
    drop = np.vstack([drop, sag, sag * [1, 1, -1]])
    e = _ends(contact_line_edges(drop, bars, DX))
    assert drop[:, 0].mean() == pytest.approx(0.2 * MM)
    assert math.isnan(e["z+"].top_edge) and math.isnan(e["z+"].edge_offset)
    assert math.isnan(e["z-"].position)
    assert not e["z+"].pinned(DX)
    with pytest.raises(ValueError, match="droplet and solid"):
        contact_line_edges(np.zeros((0, 3)), bars, DX)


def test_measure_reports_the_line_on_bars_and_not_on_sinusoids():
    from pfsph.measure.snapshot import format_measurement, measure_state
    from pfsph.studies.rough import rough_case
    drop = _liquid(range(-8, 9), range(-6, 7), layers=8)
    for name, has_line in (("rectangular_fine", True), ("sinusoidal_fine", False)):
        case = rough_case(name, 0.0, radius=0.3e-3, plate_half_width=1.2 * MM)
        solid = _solid(name) if has_line else rough_surface_points(
            case.bodies[1].rough_surface(), (-1.2 * MM, 1.2 * MM), (-1.2 * MM, 1.2 * MM), 4 * DX, DX)
        pos = np.vstack([drop, solid])
        kind = np.r_[np.zeros(len(drop), int), np.ones(len(solid), int)]
        m = measure_state(case, pos, np.zeros_like(pos), np.full(len(pos), 1000.0), kind)
        assert ("pinned_x" in m) == has_line
        if has_line:
            # along the bars the line ends far from any edge: measured, 0 of 2 at one
            assert m["pinned_x"] == 2 and m["pinned_z"] == 0
            assert m["contact_line_x_plus"] == pytest.approx(0.425 * MM)
            assert m["edge_offset_x_minus"] == pytest.approx(0.0, abs=1e-12)
            line = [ln for ln in format_measurement({**m, "step": 0, "time": 0.0,
                                                     "snapshot": "s"}).splitlines()
                    if "contact line" in ln][0]
            assert "x: at -0.425 / 0.425 mm, +0.00 / +0.00 dx from a top's outer edge, 2 of 2" in line
            assert "z: at -0.325 / 0.325 mm, - / - dx from a top's outer edge, 0 of 2" in line
    # blocks, the droplet centred over the crossing of two grooves: no top along either
    # plane through its centre, so no line is measured (None, not "0 of 2 pinned")
    case = rough_case("dual_rectangular_fine", 0.0, radius=0.3e-3, plate_half_width=1.2 * MM)
    solid = _solid("dual_rectangular_fine")
    drop = _liquid(range(-2, 11), range(-2, 11))                 # centre (0.2, 0.2) mm
    pos = np.vstack([drop, solid])
    kind = np.r_[np.zeros(len(drop), int), np.ones(len(solid), int)]
    m = measure_state(case, pos, np.zeros_like(pos), np.full(len(pos), 1000.0), kind)
    assert m["pinned_x"] is None and m["pinned_z"] is None and m["contact_line_x_plus"] is None
