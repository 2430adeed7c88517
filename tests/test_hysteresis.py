"""`pfsph study hysteresis`: the Table I droplet at two strengths, then each switched to
the other strength at its trunk's latest checkpoint.  The pipeline on a tiny droplet:
the switched runs start from the trunks' states with the other s_sf, the stored
angles are those of the runs, a second call reruns nothing, bad input is refused."""
from __future__ import annotations

import json
import math

import numpy as np
import pytest

from pathlib import Path

from pfsph.case import load_case
from pfsph.io.vtk import read_snapshot
from pfsph.run import latest_checkpoint
from pfsph.studies import hysteresis
from pfsph.studies.table1 import measure_sessile_run

LOW, HIGH = 0.0, 3e-6
# released 1 dx above the plate, undamped after 2 ms: it touches and spreads within the
# run, so the four angles differ (about 95, 81, 51, 78 deg; none static this soon)
TINY = dict(radius=3e-4, lattice_spacing=1e-4, end_time=3e-3, min_time=2.5e-3,
            plate_half_width=8e-4, gap_spacings=1)
SWITCH = 1e-3


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    work = tmp_path_factory.mktemp("hysteresis")
    result = hysteresis.run_study(work / "out", strengths=(LOW, HIGH), switch_duration=SWITCH,
                                  results_dir=work / "results", progress=False, **TINY)
    return work, result


def test_the_switched_runs_start_from_the_trunks_with_the_other_strength(study):
    work, result = study
    out = work / "out"
    for path, trunk_s, new_s in (("recede", HIGH, LOW), ("advance", LOW, HIGH)):
        run = out / "switched" / path
        trunk = out / "trunks" / "runs" / f"ssf{trunk_s:g}"
        assert load_case(trunk / "case.toml").forces.solid_fluid_strength == trunk_s
        assert load_case(run / "case.toml").forces.solid_fluid_strength == new_s
        meta = json.loads((run / "meta.json").read_text())
        done = meta["branched_from"]
        assert meta["status"] == "finished" and done["trunk_solid_fluid_strength"] == trunk_s
        # the switch is at the trunk's last checkpoint: one is written with every snapshot
        trunk_case = load_case(trunk / "case.toml")
        assert trunk_case.output.checkpoint_every == trunk_case.output.snapshot_every
        assert done["step"] == int(latest_checkpoint(trunk).stem.split("_")[1])
        # and the switched run's first snapshot is the trunk's state there
        name = f"step_{done['step']:08d}.vtu"
        np.testing.assert_array_equal(read_snapshot(run / "snapshots" / name).positions,
                                      read_snapshot(trunk / "snapshots" / name).positions)
        assert load_case(run / "case.toml").time.end_time == pytest.approx(done["time"] + SWITCH)
        # the rule starts afresh at the switch, with the trunk's settling allowance
        assert load_case(run / "case.toml").equilibrium.min_time == pytest.approx(
            done["time"] + trunk_case.equilibrium.min_time)


def test_the_stored_rows_are_the_runs_angles(study):
    work, result = study
    stored = json.loads((work / "results" / "hysteresis.json").read_text())
    assert [r["solid_fluid_strength"] for r in stored["rows"]] == [LOW, HIGH]
    assert [r["approach"] for r in stored["rows"]] == ["receding", "advancing"]
    thetas = [r[k] for r in stored["rows"] for k in ("theta_trunk", "theta_switched")]
    assert len({round(t, 6) for t in thetas}) == 4        # a mix-up would show
    for row, other in ((stored["rows"][0], HIGH), (stored["rows"][1], LOW)):
        # each row's angles are those of the runs at its strength: the trunk released
        # there, and the other trunk switched to it
        trunk, switched = Path(row["trunk_run"]), Path(row["switched_run"])
        assert load_case(trunk / "case.toml").forces.solid_fluid_strength == row["solid_fluid_strength"]
        assert load_case(switched / "case.toml").forces.solid_fluid_strength == row["solid_fluid_strength"]
        meta = json.loads((switched / "meta.json").read_text())
        assert meta["branched_from"]["trunk_solid_fluid_strength"] == other == row["switched_from"]
        assert row["switched_at"] == meta["branched_from"]["time"]
        assert row["theta_trunk"] == pytest.approx(measure_sessile_run(trunk)["theta"], abs=1e-9)
        assert row["theta_switched"] == pytest.approx(measure_sessile_run(switched)["theta"],
                                                      abs=1e-9)
        assert row["width"] == pytest.approx(abs(row["theta_trunk"] - row["theta_switched"]))
    low = stored["rows"][0]
    # no calibration given: theta_0 is the trunk's; 81 deg after the switch: no ratio
    assert stored["holding_ratio_theta_0"] == low["theta_trunk"]
    if low["theta_trunk"] > 90 and low["theta_switched"] > 90:
        assert stored["holding_ratio"] == pytest.approx(
            math.cos(math.radians(low["theta_switched"])) / math.cos(math.radians(low["theta_trunk"])))
    else:
        assert stored["holding_ratio"] is None
    text = hysteresis.format_study(stored)
    assert "receding" in text and "advancing" in text and f"{low['width']:.1f} deg" in text
    assert hysteresis.plot_study(stored, work / "h.png").stat().st_size > 1000


def test_a_second_call_reruns_nothing(study):
    work, result = study
    out = work / "out"
    before = {p: p.stat().st_mtime_ns for p in out.rglob("meta.json")}
    again = hysteresis.run_study(out, strengths=(LOW, HIGH), switch_duration=SWITCH,
                                 results_dir=work / "results", progress=False, **TINY)
    assert {p: p.stat().st_mtime_ns for p in out.rglob("meta.json")} == before
    assert [r["theta_switched"] for r in again["rows"]] == [r["theta_switched"] for r in result["rows"]]
    # switched runs made with another duration are refused, not silently reused
    with pytest.raises(ValueError, match="a branch with end_time"):
        hysteresis.run_study(out, strengths=(LOW, HIGH), switch_duration=2 * SWITCH,
                             results_dir=work / "results", progress=False, **TINY)
    assert {p: p.stat().st_mtime_ns for p in out.rglob("meta.json")} == before


@pytest.mark.parametrize("kwargs, needle", [
    ({"strengths": (6e-6, 1e-6)}, "need 0 <= s_low < s_high"),
    ({"strengths": (-1e-7, 1e-6)}, "need 0 <= s_low < s_high"),
    ({"strengths": (0.0, float("nan"))}, "need 0 <= s_low < s_high"),
    ({"strengths": (0.0, 1e-6), "switch_duration": 0.0}, "switch_duration = 0 s: must be > 0"),
    ({"strengths": (1e-6, 1.0000001e-6)}, "too close"),
])
def test_bad_requests_are_refused_before_anything_runs(tmp_path, kwargs, needle):
    with pytest.raises(ValueError, match=needle):
        hysteresis.run_study(tmp_path / "out", results_dir=tmp_path, progress=False, **kwargs)
    assert not (tmp_path / "out").exists()


def test_cli_refuses_bad_strengths_in_one_line(tmp_path):
    from test_cli_run import assert_one_line_error, pfsph_cli
    results = Path(__file__).resolve().parents[1] / "results"     # the stored calibration
    proc = pfsph_cli("study", "hysteresis", "-o", tmp_path / "out", "--results", results,
                     "--strengths", 6e-6, 1e-6, "--quiet", cwd=tmp_path)
    assert_one_line_error(proc, "strengths = (6e-06, 1e-06) N: need 0 <= s_low < s_high")
    assert not (tmp_path / "out").exists()
    proc = pfsph_cli("study", "hysteresis", "-o", tmp_path / "out", "--results", tmp_path,
                     "--quiet", cwd=tmp_path)
    assert_one_line_error(proc, "no stored Table I study")
