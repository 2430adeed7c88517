"""Capillary intrusion under a set pressure (pfsph.studies.intrusion): the layer's
particles against the surface, Delta P of the start against ratio x p_c, p_c against
Eq. 30 and the groove balance, the outcome rule, and a short study end to end."""
from __future__ import annotations

import json
import math

import numpy as np
import pytest
from scipy.spatial import cKDTree

from pfsph.case import CaseError
from pfsph.io.vtk import read_snapshot
from pfsph.rough import critical_pressure
from pfsph.studies import intrusion, intrusion_cli, intrusion_measure

DX = 5e-5
PARAMS = {"fluid_fluid_strength": 5.338e-6, "surface_tension": 0.0759, "lattice_spacing": DX,
          "hydrophobic": {"solid_fluid_strength": 4.6e-7, "theta": 123.9, "verified": True},
          "hydrophilic": {"solid_fluid_strength": 2.85e-6, "theta": 84.1, "verified": True}}


@pytest.mark.parametrize("grade,columns,block", [("fine", 7, 3), ("medium", 9, 4), ("coarse", 10, 5)])
def test_layer_particles_fill_the_lattice_above_the_blocks(grade, columns, block):
    geo = intrusion.layer_surface("dual_rectangular", grade, DX)
    cells, layer = 2, 1e-3
    fluid, solid = intrusion.layer_particles(geo, cells=cells, layer_thickness=layer,
                                             lattice_spacing=DX)
    n = cells * columns                          # lattice columns along x and z
    gap_columns = n * n - (cells * block) ** 2
    assert len(fluid) == n * n * round(layer / DX)
    # every block column holds H / dx + 1 + SOLID_THICKNESS particles, a gap column 1 + thickness
    assert len(solid) == (cells * block) ** 2 * (4 + 1 + intrusion.SOLID_THICKNESS) + \
        gap_columns * (1 + intrusion.SOLID_THICKNESS)
    # the liquid rests one spacing above the tops, the pits empty
    d, _ = cKDTree(solid).query(fluid)
    assert d.min() == pytest.approx(DX) and fluid[:, 1].min() == pytest.approx(DX)
    with pytest.raises(CaseError, match="cells"):
        intrusion.layer_particles(geo, cells=0, layer_thickness=layer, lattice_spacing=DX)


def test_deeper_pits_add_solid_layers_to_the_blocks_only_and_name_their_runs(tmp_path):
    deep = intrusion.layer_surface("dual_rectangular", "fine", DX, pit_depth=8 * DX)
    fluid, solid = intrusion.layer_particles(deep, cells=2, layer_thickness=5e-4, lattice_spacing=DX)
    # 6 x 6 block columns of 8 + 1 + SOLID_THICKNESS particles, 14^2 - 36 gap columns
    assert len(solid) == 36 * (8 + 1 + intrusion.SOLID_THICKNESS) + \
        (14 ** 2 - 36) * (1 + intrusion.SOLID_THICKNESS)
    case, p_c = intrusion.intrusion_case("dual_rectangular", "fine", 1.0, PARAMS,
                                         tmp_path / "s.vtu", protocol={"pit_depth": 8 * DX})
    assert case.name == "dual_rectangular_fine_H8dx_p1"
    # Eq. 30 does not depend on the depth; the measured pits are 8 layers deep
    assert p_c == pytest.approx(intrusion.capillary_pressure(
        intrusion.layer_surface("dual_rectangular", "fine", DX), PARAMS["surface_tension"],
        PARAMS["hydrophobic"]["theta"]), rel=1e-12)
    snap = read_snapshot(tmp_path / "s.vtu")
    fl = np.asarray(snap.fields["kind"]) == 0
    assert intrusion_measure.measure_state(snap.positions[fl], snap.positions[~fl], case)["pit_layers"] == 8
    assert intrusion.intrusion_case("dual_rectangular", "fine", 1.0, PARAMS, tmp_path / "t.vtu")[0] \
        .name == "dual_rectangular_fine_p1"                   # the paper's depth: the old names
    with pytest.raises(CaseError, match="whole number of lattice spacings"):
        intrusion.layer_surface("dual_rectangular", "fine", DX, pit_depth=2.2e-4)


def test_another_gap_and_block_width_change_the_lattice_p_c_and_the_names(tmp_path):
    wide = intrusion.layer_surface("dual_rectangular", "fine", DX, gap=8 * DX, block_width=5 * DX)
    assert (wide.gap, wide.width, wide.height) == pytest.approx((8 * DX, 5 * DX, 4 * DX))
    fluid, solid = intrusion.layer_particles(wide, cells=2, layer_thickness=4e-4, lattice_spacing=DX)
    # a period of 13 columns: 2 x 2 blocks of 5 x 5 columns of 4 + 1 + thickness particles
    n = 2 * 13
    assert len(fluid) == n * n * 8
    assert len(solid) == 100 * (4 + 1 + intrusion.SOLID_THICKNESS) + \
        (n * n - 100) * (1 + intrusion.SOLID_THICKNESS)
    case, p_c = intrusion.intrusion_case("dual_rectangular", "fine", 1.0, PARAMS, tmp_path / "s.vtu",
                                         protocol={"gap": 8 * DX, "block_width": 5 * DX})
    assert case.name == "dual_rectangular_fine_d8dx_l5dx_p1"
    assert p_c == pytest.approx(critical_pressure(PARAMS["surface_tension"],
                                                  PARAMS["hydrophobic"]["theta"], 5 * DX, 8 * DX))
    # the gap alone; the measured pits are the case's, 4 layers deep
    case, _ = intrusion.intrusion_case("dual_rectangular", "fine", 1.0, PARAMS, tmp_path / "t.vtu",
                                       protocol={"gap": 6 * DX})
    assert case.name == "dual_rectangular_fine_d6dx_p1"
    snap = read_snapshot(tmp_path / "t.vtu")
    fl = np.asarray(snap.fields["kind"]) == 0
    state = intrusion_measure.measure_state(snap.positions[fl], snap.positions[~fl], case)
    assert state["pit_layers"] == 4 and state["wet_fraction"] == 0.0
    for bad, needle in ((dict(gap=2.2e-4), "gap = 0.00022 m: must be a whole number"),
                        (dict(block_width=-DX), "block_width = -5e-05: must be a positive"),
                        (dict(gap=0.2 * DX), "whole number")):
        with pytest.raises(CaseError, match=needle):
            intrusion.layer_surface("dual_rectangular", "fine", DX, **bad)


def test_the_capillary_pressure_is_eq_30_for_blocks_and_the_groove_balance_for_bars():
    blocks = intrusion.layer_surface("dual_rectangular", "fine", DX)
    bars = intrusion.layer_surface("rectangular", "fine", DX)
    sigma, theta = 0.07314, 122.7
    assert intrusion.capillary_pressure(blocks, sigma, theta) == pytest.approx(
        critical_pressure(sigma, theta, 1.5e-4, 2e-4))
    assert intrusion.capillary_pressure(blocks, sigma, theta) == pytest.approx(235.81, rel=0.01)
    # a groove d wide: 2 sigma |cos theta| per unit length over d
    assert intrusion.capillary_pressure(bars, sigma, theta) == pytest.approx(
        2 * sigma * -math.cos(math.radians(theta)) / 2e-4)
    with pytest.raises(CaseError, match="spacings"):
        intrusion.layer_surface("dual_rectangular", "medium", 1e-4)    # 0.45 mm = 4.5 dx


@pytest.mark.parametrize("pattern", ["dual_rectangular", "rectangular"])
@pytest.mark.parametrize("ratio", [0.0, 0.8, 1.3])
def test_the_body_force_gives_the_start_ratio_times_p_c(tmp_path, pattern, ratio):
    case, p_c = intrusion.intrusion_case(pattern, "fine", ratio, PARAMS, tmp_path / "s.vtu")
    snap = read_snapshot(tmp_path / "s.vtu")
    fluid = np.asarray(snap.fields["kind"]) == 0
    m = intrusion_measure.measure_state(snap.positions[fluid], snap.positions[~fluid], case)
    assert m["pressure"] == pytest.approx(ratio * p_c, rel=1e-12, abs=1e-12)
    assert case.gravity[0] == case.gravity[2] == 0 and case.gravity[1] <= 0
    assert m["depth_layers"] == 0.0 and m["wet_fraction"] == 0.0 and m["floor_fraction"] == 0.0
    assert case.domain.periodic == (True, False, True)
    with pytest.raises(CaseError, match="ratio"):
        intrusion.intrusion_case(pattern, "fine", -0.1, PARAMS, tmp_path / "t.vtu")
    with pytest.raises(CaseError, match="cells = 1: .* use 2 cells"):
        intrusion.intrusion_case(pattern, "fine", 1.0, PARAMS, tmp_path / "t.vtu",
                                 protocol={"cells": 1})


@pytest.mark.parametrize("pattern,pit_share", [("dual_rectangular", 1 - (3 / 7) ** 2),
                                               ("rectangular", 4 / 7)])
def test_the_meniscus_pressure_adds_the_pits_liquid_over_their_area(tmp_path, pattern, pit_share):
    case, p_c = intrusion.intrusion_case(pattern, "fine", 1.0, PARAMS, tmp_path / "s.vtu")
    body = next(b for b in case.bodies if b.kind == "rough_surface")
    assert intrusion_measure.pit_area_fraction(body) == pytest.approx(pit_share, rel=1e-12)
    snap = read_snapshot(tmp_path / "s.vtu")
    is_fluid = np.asarray(snap.fields["kind"]) == 0
    fluid, solid = snap.positions[is_fluid].copy(), snap.positions[~is_fluid]
    empty = intrusion_measure.measure_state(fluid, solid, case)
    assert empty["meniscus_pressure"] == pytest.approx(empty["pressure"], rel=1e-12)
    # move the top 40 particles into a pit column 1-3 layers under the tops: the mouth
    # plane carries their weight no more, the pits' liquid does over the pits' area
    top = np.argsort(fluid[:, 1])[-40:]
    fluid[top] = [2e-4 + 0.5 * DX, 0.0, 0.0]        # the gap next to the block at x = z = 0
    fluid[top, 1] = -DX * (1 + np.arange(40) % 3)
    weight = case.resolution.particle_mass * abs(case.gravity[1])
    area = (case.domain.upper[0] - case.domain.lower[0]) * (case.domain.upper[2] - case.domain.lower[2])
    m = intrusion_measure.measure_state(fluid, solid, case)
    assert empty["pressure"] - m["pressure"] == pytest.approx(40 * weight / area, rel=1e-9)
    assert m["meniscus_pressure"] - m["pressure"] == pytest.approx(40 * weight / (area * pit_share),
                                                                   rel=1e-9)


def test_a_piston_presses_the_liquid_above_the_mouth_plane_only(tmp_path):
    # press = "piston": [gravity] above the mouth plane; Delta P is set as before, and
    # liquid moved into the pits takes its weight off the mouth plane without adding it
    # under the pits (their meniscus pressure is Delta P)
    case, p_c = intrusion.intrusion_case("dual_rectangular", "fine", 1.0, PARAMS, tmp_path / "s.vtu",
                                         protocol={"press": "piston"})
    assert case.gravity_above == pytest.approx(intrusion_measure.mouth_plane(DX))
    assert case.name == "dual_rectangular_fine_piston_p1"
    snap = read_snapshot(tmp_path / "s.vtu")
    is_fluid = np.asarray(snap.fields["kind"]) == 0
    fluid, solid = snap.positions[is_fluid].copy(), snap.positions[~is_fluid]
    assert intrusion_measure.measure_state(fluid, solid, case)["pressure"] == pytest.approx(p_c, rel=1e-12)
    top = np.argsort(fluid[:, 1])[-40:]
    fluid[top] = [2e-4 + 0.5 * DX, 0.0, 0.0]
    fluid[top, 1] = -DX * (1 + np.arange(40) % 3)
    m = intrusion_measure.measure_state(fluid, solid, case)
    assert m["meniscus_pressure"] == m["pressure"] < p_c
    with pytest.raises(CaseError, match="press = 'spring'"):
        intrusion.intrusion_case("dual_rectangular", "fine", 1.0, PARAMS, tmp_path / "t.vtu",
                                 protocol={"press": "spring"})


def _state(depth, floor=0.0, layers=4):
    return {"depth_layers": depth, "floor_fraction": floor, "pit_layers": layers}


@pytest.mark.parametrize("start,end,expected", [
    (0, _state(1.0), "holds"),           # the mouth layer: a Cassie meniscus sags into it
    (1, _state(0.0), "rises"),
    (0, _state(2.0), "enters"),
    (0, _state(4.0, 0.9), "fills"),
    (2, _state(2.0), "holds"),
    (2, _state(1.0), "rises"),
    (2, _state(3.0), "enters"),
    (2, _state(4.0, 0.3), "enters"),     # the floor wet under a minority of the columns
    (4, _state(4.0, 1.0), "holds"),      # full from the start
])
def test_the_outcome_compares_the_end_with_the_start(start, end, expected):
    assert intrusion_measure.outcome(start, end) == expected


def test_the_passing_pressures_are_those_before_the_liquid_went_on():
    def h(depth, floor, pressure):
        return {"depth_layers": depth, "floor_fraction": floor, "pressure": pressure, "pit_layers": 4}
    history = [h(0, 0, 300), h(1, 0, 290), h(1, 0, 288), h(2, 0, 280), h(4, 0.3, 262),
               h(4, 0.8, 250), h(4, 0.9, 249)]
    assert intrusion_measure.passing_pressures(history, 0) == {"past_mouth_pressure": 288,
                                                       "floor_pressure": 262}
    assert intrusion_measure.passing_pressures(history[:3], 0) == {"past_mouth_pressure": None,
                                                           "floor_pressure": None}
    # from a start two layers deep, "past" means a layer deeper than the start
    assert intrusion_measure.passing_pressures(history[3:], 2)["past_mouth_pressure"] == 280
    rows = [{"status": "finished", "pattern": "p", "grade": "g", "from_ratio": None,
             "critical_pressure": 250.0, "end": {"pressure": end}, "past_mouth_pressure": mouth,
             "floor_pressure": floor}
            for end, mouth, floor in ((200.0, None, None), (230.0, 240.0, None),
                                      (240.0, 260.0, 270.0), (245.0, 250.0, 255.0))]
    t = intrusion_measure.thresholds({"rows": rows})[("p", "g", "empty")]
    assert t == {"past_mouth_stays_up_to": 0.8, "past_mouth_from": 0.96,
                 "floor_stays_up_to": 0.92, "floor_from": 1.02}
    assert intrusion_measure.passing_pressures(
        [{**x, "meniscus_pressure": x["pressure"] + 10} for x in history], 0, "meniscus_pressure") == {
        "past_mouth_meniscus_pressure": 298, "floor_meniscus_pressure": 272}


def test_the_exit_bracket_of_lowered_runs_leaves_full_patches_out():
    def row(outcome, start, end, start_depth, at_meniscus=0.0):
        return {"status": "finished", "pattern": "p", "grade": "g", "from_ratio": 1.0,
                "critical_pressure": 100.0, "outcome": outcome, "pit_layers": 4,
                "start": {"pressure": start, "meniscus_pressure": start + at_meniscus,
                          "depth_layers": start_depth},
                "end": {"pressure": end, "meniscus_pressure": end + at_meniscus},
                "past_mouth_pressure": None, "past_mouth_meniscus_pressure": None}
    rows = [row("rises", 50.0, 51.0, 2.0), row("rises", 80.0, 82.0, 2.0),
            row("holds", 90.0, 91.0, 2.0), row("holds", 95.0, 96.0, 2.0),
            row("holds", 20.0, 20.0, 4.0),                      # full: no air reaches it
            row("holds", 30.0, 30.0, 1.0),                      # in the mouth layer from the start
            row("enters", 97.0, 95.0, 2.0), row("fills", 99.0, 90.0, 2.0)]
    t = intrusion_measure.thresholds({"rows": rows})[("p", "g", "from 1")]
    assert t == {"out_up_to": 0.8, "held_down_to": 0.91, "deeper_from": 0.97}
    rows = [row(r["outcome"], r["start"]["pressure"], r["end"]["pressure"],
                r["start"]["depth_layers"], 9.0) for r in rows]
    assert intrusion_measure.thresholds({"rows": rows}, "meniscus_pressure")[("p", "g", "from 1")] == \
        pytest.approx({"out_up_to": 0.89, "held_down_to": 1.0, "deeper_from": 1.06})


def test_a_short_study_runs_lowers_stores_and_refuses_another_protocol(tmp_path):
    protocol = {"cells": 2, "damped_until": 4e-4, "end_time": 6e-4, "layer_thickness": 4e-4}
    kw = dict(params=PARAMS, protocol=protocol, progress=False, results_dir=tmp_path, name="intrusion_short")
    result = intrusion.run_study(tmp_path / "out", ratios=(0.5,), lower_from=0.5,
                                 lower_to=(0.25,), **kw)
    rows = result["rows"]
    assert [(r["from_ratio"], r["ratio"], r["status"]) for r in rows] == [
        (None, 0.5, "finished"), (0.5, 0.25, "finished")]
    trunk, low = rows
    assert trunk["start"]["pressure"] == pytest.approx(0.5 * trunk["critical_pressure"], rel=1e-9)
    assert trunk["start"]["time"] == 0.0 and trunk["end"]["time"] == pytest.approx(6e-4, abs=2e-5)
    assert 4e-4 - 2.6e-4 < trunk["damped"]["time"] <= 4e-4      # a snapshot every 0.25 ms
    # the lowered run starts at the trunk's last checkpoint (one with every snapshot, so
    # within a snapshot interval of its end) with Delta P halved there
    assert trunk["end"]["time"] - 2.6e-4 < low["start"]["time"] < trunk["end"]["time"]
    assert low["start"]["pressure"] == pytest.approx(0.25 * low["critical_pressure"], rel=1e-9)
    assert low["gravity"] == pytest.approx(0.5 * trunk["gravity"], rel=0.05)
    assert low["end"]["time"] == pytest.approx(low["start"]["time"] + 4e-4, abs=2e-5)
    stored = json.loads((tmp_path / "intrusion_short.json").read_text())
    assert len(stored["rows"]) == 2 and stored["protocol"]["cells"] == 2
    text = intrusion_cli.format_study(stored)
    assert "from 0.5" in text and "dual_rectangular fine" in text
    from pfsph.studies.report import write_report
    page = write_report(tmp_path / "report" / "REPORT.md", tmp_path).read_text()
    assert "Capillary intrusion under a set pressure" in page and "from 0.5" in page
    assert (tmp_path / "report" / "figures" / "intrusion_short.png").stat().st_size > 0
    # a second call keeps the stored rows it does not redo; another protocol is refused
    again = intrusion.run_study(tmp_path / "out", ratios=(0.5,), **kw)
    assert len(again["rows"]) == 2
    with pytest.raises(CaseError, match="another name"):
        intrusion.run_study(tmp_path / "o2", ratios=(0.5,),
                            **{**kw, "protocol": {**protocol, "end_time": 8e-4}})
    with pytest.raises(CaseError, match="press = 'weight', this call's 'piston'"):
        intrusion.run_study(tmp_path / "o2", ratios=(0.5,),
                            **{**kw, "protocol": {**protocol, "press": "piston"}})
    with pytest.raises(CaseError, match="pit_depth = 0.0002, this call's 0.0004"):
        intrusion.run_study(tmp_path / "o2", ratios=(0.5,),
                            **{**kw, "protocol": {**protocol, "pit_depth": 4e-4}})
    with pytest.raises(CaseError, match="gap = None, this call's 0.0003"):
        intrusion.run_study(tmp_path / "o2", ratios=(0.5,),
                            **{**kw, "protocol": {**protocol, "gap": 3e-4}})
    # a study stored before the pit depth, the press, the solid density, the gap and the
    # block width were options had the paper's depth, the weight, the summed solid
    # density and the grade's shape: the same protocol
    del stored["protocol"]["pit_depth"], stored["protocol"]["press"], stored["solid_density"]
    del stored["protocol"]["gap"], stored["protocol"]["block_width"]
    (tmp_path / "intrusion_short.json").write_text(json.dumps(stored))
    assert len(intrusion.run_study(tmp_path / "out", ratios=(0.5,), **kw)["rows"]) == 2
    with pytest.raises(CaseError, match="lower_from = 0.7: must be one of the ratios"):
        intrusion.run_study(tmp_path / "o3", ratios=(0.5,), lower_from=0.7, lower_to=(0.2,), **kw)


@pytest.mark.parametrize("options, needle", [
    (["--lower-from", "0.7", "--lower-to", "0.2"], "lower_from = 0.7: must be one of the ratios"),
    (["--lower-from", "0.5"], "go together"),
    (["--cells", "1"], "cells = 1"),
    (["--pit-depth", "2.2e-4"], "pit_depth = 0.00022 m: must be a whole number"),
    (["--gap", "2.2e-4"], "gap = 0.00022 m: must be a whole number"),
])
def test_the_cli_refuses_bad_requests_in_one_line_before_running(tmp_path, capsys, options, needle):
    from pfsph.cli import main
    from test_cox_voinov import write_stand_in_calibration
    write_stand_in_calibration(tmp_path)
    status = main(["study", "intrusion", "--results", str(tmp_path), "--calibration", "t1",
                   "-o", str(tmp_path / "o"), "--ratios", "0.5", *options])
    err = capsys.readouterr().err.strip()
    assert status == 2 and "\n" not in err and needle in err
    assert not (tmp_path / "o" / "runs").exists()


def test_the_branch_point_at_depth_is_the_first_checkpoint_so_deep(tmp_path):
    case, _ = intrusion.intrusion_case("dual_rectangular", "fine", 1.0, PARAMS, tmp_path / "s.vtu",
                                       protocol={"lower_at_depth": 2})
    assert case.output.keep_checkpoints > 10 ** 5              # the trunk keeps them all
    snap = read_snapshot(tmp_path / "s.vtu")
    is_fluid = np.asarray(snap.fields["kind"]) == 0
    fluid, solid = snap.positions[is_fluid], snap.positions[~is_fluid]
    # the pit columns: their top solid particle is the floor, 4 layers under the tops
    cols, inverse = np.unique(np.round(solid[:, [0, 2]] / DX).astype(int), axis=0, return_inverse=True)
    top = np.full(len(cols), -np.inf)
    np.maximum.at(top, inverse.ravel(), solid[:, 1])
    pits = cols[top < -0.5 * DX] * DX

    def filled(layers):                  # the pits wet from the mouth down ``layers`` layers
        extra = [np.column_stack([pits[:, 0], np.full(len(pits), -k * DX), pits[:, 1]])
                 for k in range(layers)]
        return np.concatenate([fluid, *extra])
    run = tmp_path / "trunk"
    (run / "checkpoints").mkdir(parents=True)
    for n, layers in enumerate((0, 1, 3, 2)):
        np.savez(run / "checkpoints" / f"checkpoint_{100 * n:08d}.npz", fluid_pos=filled(layers),
                 solid_pos=solid, time=1e-3 * n, step_count=100 * n)
    depth = [intrusion_measure.measure_state(filled(k), solid, case)["depth_layers"] for k in (1, 2, 3)]
    assert depth == [1.0, 2.0, 3.0]
    assert intrusion.branch_point(run, case, 2).name == "checkpoint_00000200.npz"   # 3 >= 2
    assert intrusion.branch_point(run, case, 1).name == "checkpoint_00000100.npz"
    assert intrusion.branch_point(run, case, 4) is None
    assert intrusion.branch_point(run, case, 0).name == "checkpoint_00000300.npz"   # the latest
    with pytest.raises(CaseError, match="lower_at_depth = -1"):
        intrusion.intrusion_case("dual_rectangular", "fine", 1.0, PARAMS, tmp_path / "t.vtu",
                                 protocol={"lower_at_depth": -1})


def test_a_lowered_run_at_a_depth_never_reached_is_recorded_as_such(tmp_path):
    protocol = {"cells": 2, "damped_until": 4e-4, "end_time": 6e-4, "layer_thickness": 4e-4,
                "lower_at_depth": 4}
    result = intrusion.run_study(tmp_path / "out", params=PARAMS, protocol=protocol, ratios=(0.5,),
                                 lower_from=0.5, lower_to=(0.25,), progress=False,
                                 results_dir=tmp_path, name="at_depth")
    trunk, low = result["rows"]
    assert trunk["status"] == "finished" and trunk["end"]["floor_fraction"] < 0.5
    assert low["status"] == "not reached" and "4 layers down" in low["message"]
    assert low["run"].endswith("_at4_to0.25")
    # the trunk kept every checkpoint (one with each snapshot) for the search
    assert len(list((tmp_path / "out" / "runs" / trunk["run"].split("/")[-1] / "checkpoints").glob("*.npz"))) > 2
    assert "not reached" in intrusion_cli.format_study(result)


def test_the_layer_runs_with_the_calibrations_solid_density(tmp_path):
    # a calibration made with the reference solid density gives its layer cases that
    # mode (its s_sf gives theta_0 only with it), a name that says so, and a store that
    # another mode may not join
    reference = {**PARAMS, "solid_density": "reference"}
    case, p_c = intrusion.intrusion_case("dual_rectangular", "fine", 1.0, reference,
                                         tmp_path / "s.vtu", protocol={"press": "piston"})
    assert case.model.solid_density == "reference"
    assert case.name == "dual_rectangular_fine_piston_reference_p1"
    plain, _ = intrusion.intrusion_case("dual_rectangular", "fine", 1.0, PARAMS,
                                                tmp_path / "t.vtu")
    assert plain.model.solid_density == "summation"
    with pytest.raises(CaseError, match="press = 'piston' needs"):
        intrusion.intrusion_case("dual_rectangular", "fine", 1.0,
                                 {**PARAMS, "solid_density": "extrapolated"},
                                 tmp_path / "u.vtu", protocol={"press": "piston"})
    protocol = {"cells": 2, "damped_until": 2e-4, "end_time": 2e-4, "layer_thickness": 3e-4}
    kw = dict(protocol=protocol, progress=False, results_dir=tmp_path, name="intrusion_mode")
    result = intrusion.run_study(tmp_path / "out", params=reference, ratios=(0.5,), **kw)
    assert result["solid_density"] == "reference"
    assert result["rows"][0]["run"].endswith("dual_rectangular_fine_reference_p0.5")
    assert "reference (rho0, P = 0)" in intrusion_cli.format_study(result)
    with pytest.raises(CaseError, match="solid_density = 'reference', this call's 'summation'"):
        intrusion.run_study(tmp_path / "out", params=PARAMS, ratios=(0.5,), **kw)


def test_a_calibration_of_another_solid_density_is_taken_by_the_layer_only(tmp_path, capsys):
    # the intrusion (and Cox-Voinov) cases take the calibration's mode; a study whose
    # cases have no solid density option (here the static threshold) still refuses it
    import json as _json
    from pfsph.cli import main
    from test_cox_voinov import write_stand_in_calibration
    write_stand_in_calibration(tmp_path)
    t1 = _json.loads((tmp_path / "t1.json").read_text())
    (tmp_path / "t1.json").write_text(_json.dumps({**t1, "model": {"solid_density": "reference"}}))
    status = main(["study", "intrusion", "--results", str(tmp_path), "--calibration", "t1",
                   "-o", str(tmp_path / "o"), "--ratios", "0.5", "--cells", "1"])
    err = capsys.readouterr().err.strip()
    assert status == 2 and "cells = 1" in err and "solid_density" not in err
    status = main(["study", "threshold", "--results", str(tmp_path), "--calibration", "t1",
                   "-o", str(tmp_path / "o2")])
    err = capsys.readouterr().err.strip()
    assert status == 2 and "made with solid_density = reference" in err
    with pytest.raises(CaseError, match="solid_density = 'bogus'"):
        intrusion.intrusion_case("dual_rectangular", "fine", 1.0, {**PARAMS, "solid_density": "bogus"},
                                 tmp_path / "b.vtu")
    case, _ = intrusion.intrusion_case("dual_rectangular", "fine", 1.0,
                                       {**PARAMS, "solid_density": "extrapolated"}, tmp_path / "e.vtu")
    assert case.model.solid_density == "extrapolated" and case.gravity_above is None
