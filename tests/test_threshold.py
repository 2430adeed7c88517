"""The static-threshold study (pfsph.studies.threshold): which checkpoint the flow is
stopped at, the three runs of a droplet (trunk, stopped and overdamped, released) on a
tiny case, their reuse, the brackets and the refusals."""
from __future__ import annotations

import json
import math

import numpy as np
import pytest

from pfsph.case import CaseError
from pfsph.io.vtk import read_snapshot
from pfsph.measure import snapshot as measure_snapshot_module
from pfsph.run import list_snapshots
from pfsph.studies import threshold

PARAMS = {"fluid_fluid_strength": 7e-6, "surface_tension": 0.072, "lattice_spacing": 1e-4,
          "hydrophobic": {"solid_fluid_strength": 0.0, "theta": 122.7, "verified": False},
          "hydrophilic": {"solid_fluid_strength": 2e-6, "theta": 84.7, "verified": False}}


def _fake_run(tmp_path, states, monkeypatch):
    """A run directory with a checkpoint and a snapshot at each step of ``states``
    ({step: measurement}), measured by a stand-in for measure_snapshot."""
    (tmp_path / "checkpoints").mkdir()
    (tmp_path / "snapshots").mkdir()
    for step in states:
        (tmp_path / "checkpoints" / f"checkpoint_{step:08d}.npz").touch()
        (tmp_path / "snapshots" / f"step_{step:08d}.vtu").touch()
    seen = []

    def measure(run_dir, step=None, **kw):
        seen.append(step)
        return {"step": step, "time": step * 1e-6, **states[step]}
    monkeypatch.setattr(measure_snapshot_module, "measure_snapshot", measure)
    return seen


def _m(ring1, ring2, reach, floor):
    return {"wet_fraction_ring1": ring1, "wet_fraction_ring2": ring2, "wet_reach": reach,
            "floor_fraction": floor, "wet_fraction": 0.3}


def test_the_flow_is_stopped_at_the_first_half_full_checkpoint_with_the_liquid_half_way(
        tmp_path, monkeypatch):
    seen = _fake_run(tmp_path, {0: _m(None, None, 0.0, 0.0), 80: _m(math.nan, 0.2, 0.25, 0.0), 160: _m(0.46, 0.3, 0.25, 0.0),
                                240: _m(0.5, 0.5, 0.5, 0.0), 320: _m(0.9, 0.9, 1.0, 0.5)},
                     monkeypatch)
    stop = threshold.stop_step(tmp_path, 0.45)
    # 160 has the rings but the liquid only in the mouths; 240 is half-way down
    assert stop["step"] == 240 and stop["wet_reach"] == 0.5
    assert seen == [0, 80, 160, 240]           # no measurement past the stop


def test_without_a_half_way_checkpoint_the_first_half_full_one_is_taken(tmp_path, monkeypatch):
    seen = _fake_run(tmp_path, {0: _m(None, None, 0.0, 0.0), 80: _m(0.3, 0.47, 0.25, 0.0), 160: _m(0.5, 0.5, 0.25, 0.0),
                                240: _m(0.9, 0.9, 1.0, 0.2), 320: _m(0.5, 0.5, 0.5, 0.0)},
                     monkeypatch)
    # the floor is wet at 240: the search ends there, 320 (receded) is not a stop
    assert threshold.stop_step(tmp_path, 0.45)["step"] == 80
    assert seen == [0, 80, 160, 240]


def test_no_stop_when_the_pits_fill_between_two_checkpoints_or_stay_dry(tmp_path, monkeypatch):
    _fake_run(tmp_path, {0: _m(0.2, 0.3, 0.25, 0.0), 160: _m(0.9, 0.95, 1.0, 0.4)}, monkeypatch)
    assert threshold.stop_step(tmp_path, 0.45) is None
    assert threshold.stop_step(tmp_path, 0.95) is None


def test_a_snapshot_less_checkpoint_is_not_a_stop(tmp_path, monkeypatch):
    _fake_run(tmp_path, {0: _m(0.5, 0.5, 0.5, 0.0)}, monkeypatch)
    (tmp_path / "snapshots" / "step_00000000.vtu").unlink()
    assert threshold.stop_step(tmp_path) is None


def _rows(*items):
    return [{"grade": g, "pressure_ratio": x, "outcome": o} for g, x, o in items]


def test_brackets_give_the_largest_ratio_held_and_the_smallest_filled():
    b = threshold.brackets(_rows(("fine", 1.08, "holds"), ("fine", 0.92, "holds"),
                                 ("fine", 1.29, "fills"), ("fine", 1.5, "fills"),
                                 ("medium", 0.99, "holds"), ("coarse", 0.8, "no contact")))
    assert b["fine"] == {"holds_up_to": 1.08, "fills_from": 1.29, "consistent": True}
    assert b["medium"] == {"holds_up_to": 0.99, "fills_from": None, "consistent": True}
    assert "coarse" not in b                   # no droplet that touched and was judged
    # a droplet that holds above one that fills: no threshold
    assert not threshold.brackets(_rows(("fine", 1.2, "holds"), ("fine", 1.1, "fills")))["fine"]["consistent"]


@pytest.mark.parametrize("change, needle", [
    ({"stop_fill": 0.0}, "stop_fill"), ({"stop_fill": 1.5}, "stop_fill"),
    ({"damping_time": 0.0}, "damping_time"),
    ({"damped_until": 0.005}, "trunk_until < damped_until"),
    ({"released_until": 0.04}, "damped_until < released_until")])
def test_a_bad_protocol_is_refused_before_anything_runs(tmp_path, change, needle):
    with pytest.raises(CaseError, match=needle):
        threshold.run_threshold(tmp_path / "out", params=PARAMS, protocol=change,
                                results_dir=tmp_path, progress=False)
    assert not (tmp_path / "out").exists()


def test_a_bad_grade_or_radius_is_refused(tmp_path):
    with pytest.raises(CaseError, match="grade 'rough'"):
        threshold.run_threshold(tmp_path / "o", grades=("rough",), params=PARAMS, results_dir=tmp_path)
    with pytest.raises(CaseError, match="radius -0.5 mm"):
        threshold.run_threshold(tmp_path / "o", radii_mm=(-0.5,), params=PARAMS, results_dir=tmp_path)


def test_the_trunk_is_the_table3_case_with_every_checkpoint_kept():
    case = threshold.threshold_case("medium", 0.5e-3, PARAMS, lattice_spacing=1e-4,
                                    trunk_until=2e-3, plate_half_width=1.2e-3)
    assert case.time.end_time == 2e-3
    assert case.output.checkpoint_every == threshold.CHECKPOINT_EVERY
    assert case.output.snapshot_every == threshold.SNAPSHOT_EVERY
    assert threshold.CHECKPOINT_EVERY % threshold.SNAPSHOT_EVERY == 0   # a snapshot at each
    assert case.output.keep_checkpoints == threshold.KEEP_CHECKPOINTS
    assert case.forces.solid_fluid_strength == 0.0 and case.forces.fluid_fluid_strength == 7e-6


TINY = {"trunk_until": 1.6e-4, "stop_fill": 0.4, "damping_time": 1e-4,
        "damped_until": 3e-4, "released_until": 4e-4}


@pytest.fixture
def tiny(monkeypatch):
    """Checkpoints and snapshots every 4 steps, and the stop forced at step 8 (a tiny
    droplet still above the blocks never fills its pits), so that the three runs and
    their hand-overs are exercised in a few seconds."""
    monkeypatch.setattr(threshold, "CHECKPOINT_EVERY", 4)
    monkeypatch.setattr(threshold, "SNAPSHOT_EVERY", 4)
    found = {}

    def stop_at_8(run_dir, stop_fill):
        found["fill"] = stop_fill
        return threshold._state(measure_snapshot_module.measure_snapshot(run_dir, 8))
    monkeypatch.setattr(threshold, "stop_step", stop_at_8)

    def run(tmp_path, radii=(0.5,), name="static_threshold", protocol=TINY, plate=1.2e-3):
        return threshold.run_threshold(tmp_path / "out", grades=("medium",), radii_mm=radii,
                                       params=PARAMS, protocol=protocol, lattice_spacing=1e-4,
                                       progress=False, results_dir=tmp_path, name=name,
                                       plate_half_width=plate)
    run.found = found
    return run


def test_one_droplet_through_the_protocol_on_a_tiny_run(tmp_path, tiny):
    result = tiny(tmp_path)
    assert tiny.found["fill"] == 0.4
    base = tmp_path / "out" / "runs" / "medium_R0.5mm"
    (row,) = result["rows"]
    stopped = json.loads((base / "stopped" / "meta.json").read_text())
    released = json.loads((base / "released" / "meta.json").read_text())
    assert stopped["status"] == released["status"] == "finished"
    assert stopped["branched_from"]["step"] == 8 and stopped["branched_from"]["velocity"] == "zero"
    assert stopped["branched_from"]["damping_time"] == 1e-4
    assert released["branched_from"]["run"] == str((base / "stopped").resolve())
    assert released["branched_from"]["run_to_end"] and released["time"] == pytest.approx(4e-4)
    # the stopped run starts at rest from the trunk's positions at step 8
    first = read_snapshot(list_snapshots(base / "stopped")[0])
    trunk8 = read_snapshot(base / "trunk" / "snapshots" / "step_00000008.vtu")
    fluid = first.fields["kind"] == 0
    assert first.step == 8 and np.all(first.fields["velocity"][fluid] == 0)
    assert np.array_equal(first.positions, trunk8.positions)
    # the trunk keeps its checkpoints (step 0 on), the branches their last two
    trunk_ckpts = sorted((base / "trunk" / "checkpoints").glob("*.npz"))
    assert len(trunk_ckpts) > 2 and trunk_ckpts[0].name == "checkpoint_00000000.npz"
    for b in ("stopped", "released"):
        assert 1 <= len(list((base / b / "checkpoints").glob("*.npz"))) <= 2
    # the row: Delta P = 2 sigma / R_eq at the end, against the medium grade's p_c
    assert row["stop"]["step"] == 8 and row["end"]["time"] == pytest.approx(4e-4)
    assert row["laplace_pressure"] == pytest.approx(2 * 0.072 / row["end"]["equivalent_radius"])
    assert row["pressure_ratio"] == pytest.approx(row["laplace_pressure"] / row["critical_pressure"])
    assert row["outcome"] == "no contact"            # it never reached the blocks
    # each run's own wall time: the branches' exclude what they inherited
    walls = row["wall_time_runs"]
    assert all(w > 0 for w in walls.values())
    assert walls["stopped"] < stopped["run_wall_time_s"]
    assert row["wall_time"] == pytest.approx(sum(walls.values()))
    stored = json.loads((tmp_path / "static_threshold.json").read_text())
    assert stored["protocol"] == {**threshold.PROTOCOL, **TINY} and len(stored["rows"]) == 1
    text = threshold.format_threshold(result)
    assert "medium" in text and f"{row['laplace_pressure']:<7.1f}" in text and "no contact" in text
    from pfsph.studies.report import write_report
    report = write_report(tmp_path / "report" / "REPORT.md", tmp_path).read_text()
    assert "`static_threshold`" in report and text.splitlines()[2] in report
    assert (tmp_path / "report" / "figures" / "static_threshold.png").stat().st_size > 0
    # a second call reuses the finished runs, and its row is the same
    (row2,) = tiny(tmp_path)["rows"]
    assert row2 == row


def test_a_killed_branch_is_made_again_with_what_follows_it(tmp_path, tiny):
    (row,) = tiny(tmp_path)["rows"]
    base = tmp_path / "out" / "runs" / "medium_R0.5mm"
    (base / "stopped" / "meta.json").unlink()          # killed while being made
    old_released = (base / "released" / "meta.json").stat().st_mtime_ns
    (row2,) = tiny(tmp_path)["rows"]
    assert (base / "released" / "meta.json").stat().st_mtime_ns != old_released   # redone
    released = json.loads((base / "released" / "meta.json").read_text())
    assert released["status"] == "finished" and row2["end"] == row["end"]


def test_runs_made_with_another_case_or_protocol_are_refused(tmp_path, tiny):
    tiny(tmp_path)
    with pytest.raises(CaseError, match="another case"):                  # another plate
        tiny(tmp_path, name="other", plate=1.3e-3)
    with pytest.raises(CaseError, match="another case or protocol"):      # same -o, other tau
        tiny(tmp_path, name="other", protocol={**TINY, "damping_time": 2e-4})
    # and the stored rows of one protocol are not mixed with (or replaced by) another's
    with pytest.raises(CaseError, match="another --name"):
        tiny(tmp_path, protocol={**TINY, "damping_time": 2e-4})


def test_a_study_run_in_parts_keeps_the_other_droplets(tmp_path, tiny):
    tiny(tmp_path, radii=(0.5,))
    result = tiny(tmp_path, radii=(0.45, 0.45))                            # a radius once
    assert [round(r["radius"] * 1e3, 3) for r in result["rows"]] == [0.45, 0.5]
    assert len(result["calls"]) == 2


def test_a_failed_droplet_gets_a_row_and_the_others_go_on(tmp_path, monkeypatch):
    calls = []

    def fake(out_dir, grade, radius, params, **kw):
        calls.append(radius)
        if radius == 0.6e-3:
            raise RuntimeError("run failed: compression guard at step 12")
        return {"grade": grade, "radius": radius, "outcome": "no stop", "stop": None,
                "trunk_end": {"wetting_state": "no contact"}}
    monkeypatch.setattr(threshold, "run_droplet", fake)
    result = threshold.run_threshold(tmp_path / "o", radii_mm=(0.5, 0.6, 0.7), params=PARAMS,
                                     results_dir=tmp_path, progress=False)
    assert calls == [0.5e-3, 0.6e-3, 0.7e-3]
    failed = [r for r in result["rows"] if r["outcome"] == "failed"]
    assert [r["radius"] for r in failed] == [0.6e-3] and "compression guard" in failed[0]["message"]
    assert "run failed: run failed: compression guard" in threshold.format_threshold(result)
    assert len(result["rows"]) == 3 and "fine" not in result["brackets"]
    stored = json.loads((tmp_path / "static_threshold.json").read_text())
    assert [r["outcome"] for r in stored["rows"]] == ["no stop", "failed", "no stop"]


@pytest.mark.parametrize("end, outcome", [
    ({"wetting_state": "Wenzel", "floor_fraction": 0.55}, "fills"),
    ({"wetting_state": "Cassie-Wenzel", "floor_fraction": 0.01}, "fills"),
    ({"wetting_state": "Cassie-Wenzel", "floor_fraction": 0.0}, "holds"),
    ({"wetting_state": "Cassie", "floor_fraction": 0.0}, "holds"),
    ({"wetting_state": "no contact", "floor_fraction": None}, "no contact")])
def test_a_droplet_fills_when_a_pit_floor_is_wet_at_the_end(end, outcome):
    assert threshold._outcome(end) == outcome


def test_a_trunk_without_its_first_checkpoints_is_refused(tmp_path, monkeypatch):
    _fake_run(tmp_path, {80: _m(0.5, 0.5, 0.5, 0.0)}, monkeypatch)
    with pytest.raises(CaseError, match="first checkpoints were removed"):
        threshold.stop_step(tmp_path)


def test_the_command_refuses_a_bad_stop_fill_in_one_line(tmp_path, capsys):
    from pfsph.cli import main
    from test_rough_studies import _calibration
    _calibration(tmp_path, "t1")
    assert main(["study", "threshold", "--results", str(tmp_path), "-o", str(tmp_path / "o"),
                 "--calibration", "t1", "--stop-fill", "2"]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "stop_fill = 2.0" in err
    assert not (tmp_path / "o").exists()
