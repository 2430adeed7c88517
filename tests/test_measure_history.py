"""`pfsph measure OUT --history`: the measurements of every snapshot of a run, as a
table, CSV and JSON, each row equal to the single-snapshot measurement."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from pfsph.case import load_case
from pfsph.cli import main
from pfsph.history_plot import plot_history
from pfsph.measure.snapshot import (CONTACT_LINE_COLUMNS, HISTORY_COLUMNS, PRESSURE_COLUMNS,
                                    measure_history, measure_snapshot)
from pfsph.run import list_snapshots, run_case
from pfsph.studies.rough import rough_case


@pytest.fixture(scope="module")
def rough_run(tmp_path_factory):
    case = rough_case("dual_rectangular_fine", 0.0, radius=3e-4, lattice_spacing=1e-4,
                      plate_half_width=6e-4, end_time=2e-3)
    out = tmp_path_factory.mktemp("rough_run")
    assert run_case(case, out, progress=False).status == "finished"
    return out


def test_history_rows_are_the_snapshot_measurements_in_time_order(rough_run):
    snaps = list_snapshots(rough_run)
    assert len(snaps) >= 4
    rows = measure_history(rough_run)
    assert [r["step"] for r in rows] == [int(s.stem.split("_")[1]) for s in snaps]
    assert np.all(np.diff([r["time"] for r in rows]) > 0)
    last = measure_snapshot(rough_run)
    assert rows[-1]["theta_x"] == last["theta_x"] and rows[-1]["wet_fraction"] == last["wet_fraction"]
    # every 2nd snapshot, the last one always included
    picked = measure_history(rough_run, every=2)
    want = sorted(set(range(0, len(snaps), 2)) | {len(snaps) - 1})
    assert [r["step"] for r in picked] == [rows[i]["step"] for i in want]
    with pytest.raises(ValueError, match="positive"):
        measure_history(rough_run, every=0)


def test_snapshot_measures_how_near_the_liquid_came_to_the_solid_end(rough_run):
    from pfsph.measure import droplet_members, edge_clearance
    from pfsph.run import load_snapshot
    from pfsph.measure.snapshot import format_measurement
    m = measure_snapshot(rough_run)
    case = load_case(rough_run / "case.toml")
    snap, _ = load_snapshot(rough_run, None)
    kind = np.asarray(snap.fields["kind"])
    fluid, solid = snap.positions[kind == 0], snap.positions[kind != 0]
    drop = fluid[droplet_members(fluid, case.resolution.support_radius)]
    assert m["edge_clearance"] == pytest.approx(edge_clearance(drop, solid))
    assert m["reaches_solid_edge"] == (m["edge_clearance"] < case.resolution.support_radius)
    assert ("end of the solid" in format_measurement(m)) == m["reaches_solid_edge"]
    assert ("end of the solid" in format_measurement({**m, "reaches_solid_edge": True}))


def test_history_cli_writes_csv_and_json_that_agree(rough_run, tmp_path, capsys):
    csv, js = tmp_path / "h.csv", tmp_path / "h.json"
    assert main(["measure", str(rough_run), "--history", "--csv", str(csv), "--json", str(js)]) == 0
    table = capsys.readouterr().out.strip().splitlines()
    rows = json.loads(js.read_text())
    assert len(table) == len(rows) + 1
    data = np.genfromtxt(csv, delimiter=",", names=True)
    # on blocks: the contact line's ends and their edge offsets follow, where it touched
    assert data.dtype.names == HISTORY_COLUMNS + CONTACT_LINE_COLUMNS
    assert np.allclose(data["contact_line_x_plus"],
                       [r.get("contact_line_x_plus", np.nan) for r in rows], equal_nan=True)
    assert np.isfinite(data["pinned_x"]).any()
    assert np.array_equal(data["step"], [r["step"] for r in rows])
    assert np.allclose(data["theta_x"], [r.get("theta_x", np.nan) for r in rows], equal_nan=True)
    assert np.allclose(data["centre_y"], [r["centre"][1] for r in rows])
    assert np.isfinite(data["wet_fraction_ring4"]).any()      # the droplet touched the pits
    for col in ("contact_area", "wet_fraction_ring1", "wet_fraction_ring4"):
        assert np.allclose(data[col], [np.nan if r.get(col) is None else r[col] for r in rows],
                           equal_nan=True)
    case = load_case(rough_run / "case.toml")
    dx = case.resolution.lattice_spacing
    touched = [r for r in rows if r.get("contact_columns")]
    assert touched and all(r["contact_area"] == pytest.approx(r["contact_columns"] * dx * dx)
                           for r in touched)
    # the droplet's centre (mean of its member particles) is the centre of mass of the
    # fluid in each snapshot file (no strays here)
    from pfsph.io.vtk import read_snapshot
    assert all(r["n_stray"] == 0 for r in rows)
    com_y = []
    for path in list_snapshots(rough_run):
        snap = read_snapshot(path)
        com_y.append(snap.positions[snap.fields["kind"] == 0, 1].mean())
    np.testing.assert_allclose(data["centre_y"], com_y, rtol=1e-9, atol=1e-12)


def test_pressure_flag_adds_the_slab_pressure_and_changes_nothing_else(rough_run, tmp_path, capsys):
    plain = measure_snapshot(rough_run)
    with_p = measure_snapshot(rough_run, pressure=True)
    assert set(with_p) - set(plain) == set(PRESSURE_COLUMNS)
    assert all(with_p[k] == plain[k] for k in plain)
    assert all(v is None or np.isfinite(v) for v in (with_p[c] for c in PRESSURE_COLUMNS))
    assert with_p["slab_pressure"] is not None and with_p["slab_pressure_ring1"] is not None
    csv, png = tmp_path / "p.csv", tmp_path / "p.png"
    assert main(["measure", str(rough_run), "--history", "--every", "3", "--pressure",
                 "--csv", str(csv), "--png", str(png), "--critical-pressure", "250"]) == 0
    last = capsys.readouterr().out.strip().splitlines()[-1]
    assert f"; P {with_p['slab_pressure']:.0f} (" in last
    assert np.genfromtxt(csv, delimiter=",", names=True).dtype.names == (
        HISTORY_COLUMNS + PRESSURE_COLUMNS + CONTACT_LINE_COLUMNS)
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    rows = measure_history(rough_run, every=3, pressure=True)
    assert plot_history(rows, tmp_path / "q.png") == ["angles", "wet fraction", "slab pressure"]
    assert plot_history(measure_history(rough_run, every=3), tmp_path / "r.png") == [
        "angles", "wet fraction"]
    with pytest.raises(ValueError, match="no rows"):
        plot_history([], tmp_path / "s.png")
    assert main(["measure", str(rough_run), "--pressure"]) == 0
    assert "slab pressure" in capsys.readouterr().out
    # on a case without a rough surface it is refused in one line, before any measuring
    flat = tmp_path / "flat"
    flat.mkdir()
    example = Path(__file__).parents[1] / "examples" / "flat_plate_R0.5mm.toml"
    (flat / "case.toml").write_text(example.read_text())
    assert not any(b.kind == "rough_surface" for b in load_case(flat / "case.toml").bodies)
    assert main(["measure", str(flat), "--pressure"]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "rough surface" in err


@pytest.mark.parametrize("argv, message", [
    (["--history", "--every", "0"], "--every 0"),
    (["--history", "--step", "0"], "exclude each other"),
    (["--csv", "x.csv"], "go with --history"),
    (["--png", "x.png"], "go with --history"),
    (["--history", "--png", "x.png", "--critical-pressure", "250"], "add --pressure"),
    (["--history", "--pressure", "--png", "x.png", "--pressure-offset", "44"],
     "add --critical-pressure"),
    (["--history", "--critical-pressure", "250"], "go with --png")])
def test_history_bad_options_give_one_line(rough_run, argv, message, capsys, tmp_path):
    assert main(["measure", str(rough_run), *argv]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and message in err
    assert not (tmp_path / "x.csv").exists() and not (tmp_path / "x.png").exists()
