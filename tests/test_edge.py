"""The block edge's wettability estimate (pfsph.studies.edge)."""
import json
import math

import numpy as np
import pytest

from pfsph.studies import edge

DX = 5e-5


def test_site_sums_follow_the_lattice_geometry():
    f = edge.site_fractions(DX)
    sums = edge.site_sums(DX)
    # the solid-fluid pair energy one spacing above a flat plate is attractive
    assert sums["flat"]["pair_energy"] < 0.0 and sums["flat"]["kernel_sum"] > 0.0
    # a site one spacing off a vertical wall, far below its edge, sees what one above a
    # flat top sees (the cubic lattice is the same in x and y)
    for key in ("f_pair", "f_kernel"):
        assert f["wall_deep"][key] == pytest.approx(1.0, abs=1e-12)
        # the 90 deg edge is symmetric about its diagonal: the site over the top's last
        # column and the one beside the wall's top layer see the same solid
        assert f["top_edge"][key] == pytest.approx(f["wall_top"][key], abs=1e-12)
        # the nearer a site is to the edge, the less solid it sees
        assert 0.0 < f["corner"][key] < f["top_edge"][key] < f["wall_second"][key] < 1.0


def test_site_sums_agree_with_a_brute_force_half_space():
    """The flat site's kernel sum against a direct sum over a large solid half-space
    lattice (every solid particle within h, whatever the bar's extent)."""
    h = 3.42 * DX
    n = np.arange(-5, 6)
    grid = np.stack(np.meshgrid(n, -np.arange(0, 6), n, indexing="ij"), -1).reshape(-1, 3) * DX
    r = np.linalg.norm(grid - np.array([0.0, DX, 0.0]), axis=1)
    q = r[r < h] / h
    kernel = 21.0 / (2.0 * math.pi * h ** 3) * np.sum((1 - q) ** 4 * (1 + 4 * q))
    assert edge.site_sums(DX)["flat"]["kernel_sum"] == pytest.approx(kernel, rel=1e-12)


def test_adhesion_line_recovers_a_known_line_and_leaves_clipped_rows_out():
    a, b = -0.25, 0.32e6
    rows = [{"solid_fluid_strength": s, "theta": math.degrees(math.acos(a + b * s - 1.0))}
            for s in (1.5e-6, 3e-6, 4.5e-6)]
    rows.append({"solid_fluid_strength": 4.6e-7, "theta": 179.2})     # clipped at 180 deg
    rows.append({"solid_fluid_strength": 5e-6, "theta": None})        # a failed row
    line = edge.adhesion_line(rows)
    assert line["n_rows"] == 3
    assert line["intercept"] == pytest.approx(a, abs=1e-9)
    assert line["slope"] == pytest.approx(b, rel=1e-9)
    assert line["zero_adhesion_strength"] == pytest.approx(-a / b, rel=1e-9)
    with pytest.raises(ValueError, match="at least 2"):
        edge.adhesion_line(rows[2:])


def test_site_angles_scale_the_plates_adhesion():
    line = {"intercept": -0.25, "slope": 0.32e6}
    s = 2.26e-6
    theta0 = math.degrees(math.acos(-0.25 + 0.32e6 * s - 1.0))
    out = edge.site_angles({"flat": {"f_pair": 1.0, "f_kernel": 1.0},
                            "none": {"f_pair": 0.0, "f_kernel": 0.0},
                            "half": {"f_pair": 0.5, "f_kernel": 0.5}}, line, s)
    assert out["flat"]["theta"] == pytest.approx(theta0) and out["flat"]["hold"] == pytest.approx(1.0)
    # no solid at all: no adhesion, 180 deg, Eq. 30's largest hold 1/|cos theta_0|
    assert out["none"]["theta"] == pytest.approx(180.0)
    assert out["none"]["hold"] == pytest.approx(-1.0 / math.cos(math.radians(theta0)))
    # half the solid: half the work of adhesion, sigma (1 + cos theta) (Young-Dupre)
    assert 1 + math.cos(math.radians(out["half"]["theta"])) == pytest.approx(
        0.5 * (1 + math.cos(math.radians(theta0))))


def test_summed_solid_density_is_low_at_the_dry_edge():
    p = edge.solid_pressures(DX)
    # full neighbourhoods (under the liquid, inside the bar) sum to rho0 on the lattice
    for site in ("covered_top", "deep"):
        assert p[site]["density"] == pytest.approx(1000.0, rel=0.01)
    # the dry wall misses the pit's liquid, the corner part of it
    assert p["dry_wall"]["density"] < p["corner"]["density"] < p["covered_top"]["density"]
    assert p["dry_wall"]["pressure"] < p["corner"]["pressure"] < 0.0


def test_edge_study_stores_the_estimate_for_a_reference_calibration(tmp_path, capsys):
    from pfsph.cli import main
    a, b = -0.25, 0.32e6
    rows = [{"solid_fluid_strength": s, "theta": math.degrees(math.acos(a + b * s - 1.0))}
            for s in (1.5e-6, 3e-6, 4.5e-6)]
    (tmp_path / "t1ref.json").write_text(json.dumps(
        {"lattice_spacing": DX, "fluid_fluid_strength": 5.3e-6, "rows": rows,
         "model": {"solid_density": "reference"}}))
    assert main(["study", "edge", "--calibration", "t1ref", "--results", str(tmp_path)]) == 0
    stored = json.loads((tmp_path / "edge_t1ref.json").read_text())
    # the 122.7 deg strength interpolated (linearly in theta) between the rows that
    # bracket it, and the line's angle there
    s = stored["solid_fluid_strength"]
    assert 1.5e-6 < s < 3e-6
    assert stored["line_theta"] == pytest.approx(math.degrees(math.acos(a + b * s - 1.0)), abs=1e-6)
    assert stored["angles"]["flat"]["hold"] == pytest.approx(1.0)
    assert stored["angles"]["corner"]["theta"] > stored["angles"]["top_edge"]["theta"] > 122.7
    mouth = stored["pits"]["fine"]["layers"][0]
    assert mouth["theta"] > stored["line_theta"] and mouth["hold"] > 1.0
    assert "corner" in capsys.readouterr().out
    # a summed-mode calibration gets no angle, only the solid pressures
    (tmp_path / "t1sum.json").write_text(json.dumps(
        {"lattice_spacing": DX, "fluid_fluid_strength": 5.3e-6, "rows": rows}))
    assert main(["study", "edge", "--calibration", "t1sum", "--results", str(tmp_path)]) == 0
    stored = json.loads((tmp_path / "edge_t1sum.json").read_text())
    assert "angles" not in stored and stored["solid_pressures"]["corner"]["pressure"] < 0
    assert main(["study", "edge", "--calibration", "missing", "--results", str(tmp_path)]) == 2


def test_pit_layers_count_the_solid_per_block_perimeter():
    fine = edge.pit_layers(DX, 3 * DX, 4 * DX, 8 * DX)
    assert [row["layer"] for row in fine] == list(range(8))
    assert all(row["sites"] == 7 * 7 - 3 * 3 for row in fine)      # one period, blocks out
    # the floor lies within h = 3.42 dx of the lowest three layers only
    assert [row["near_floor"] for row in fine] == [False] * 5 + [True] * 3
    # away from the mouth and the floor the layers are alike (the wall is uniform in y)
    for key in ("f_pair", "f_kernel"):
        assert fine[3][key] == pytest.approx(fine[4][key], rel=1e-12)
        # the mouth layer sees least; below it the blocks' vertical edges still take a
        # part of a flat wall's solid
        assert 0.0 < fine[0][key] < fine[1][key] < fine[3][key] < 1.0
    # every solid particle's pull on a layer lands on that layer's free sites however
    # wide the gap, so the ratio per perimeter does not depend on the gap (nor, at the
    # mouth, on the depth), as Eq. 30's contact-line force does not
    wide_gap = edge.pit_layers(DX, 3 * DX, 8 * DX, 4 * DX)
    shallow = edge.pit_layers(DX, 3 * DX, 4 * DX, 4 * DX)
    for key in ("f_pair", "f_kernel"):
        assert wide_gap[0][key] == pytest.approx(fine[0][key], rel=1e-9)
        assert shallow[0][key] == pytest.approx(fine[0][key], rel=1e-9)
    # wider blocks: the corners' share of the perimeter is smaller
    wide_top = edge.pit_layers(DX, 8 * DX, 4 * DX, 8 * DX)
    assert wide_top[3]["f_pair"] > fine[3]["f_pair"]
