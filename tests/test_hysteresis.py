"""`pfsph study hysteresis`: the Table I droplet at two strengths, then each switched to
the other strength at its trunk's latest checkpoint.  The pipeline on a tiny droplet:
the switched runs start from the trunks' states with the other s_sf, the stored
angles are those of the runs, a second call reruns nothing, bad input is refused."""
from __future__ import annotations

import json
import math

import numpy as np
import pytest

from pfsph.case import load_case
from pfsph.io.vtk import read_snapshot
from pfsph.studies import hysteresis
from pfsph.studies.table1 import measure_sessile_run

LOW, HIGH = 0.0, 6e-6
TINY = dict(radius=3e-4, lattice_spacing=1e-4, end_time=1.5e-3, min_time=1e-3,
            plate_half_width=8e-4)


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    work = tmp_path_factory.mktemp("hysteresis")
    result = hysteresis.run_study(work / "out", strengths=(LOW, HIGH), switch_duration=5e-4,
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
        trunk_meta = json.loads((trunk / "meta.json").read_text())
        last_ckpt = trunk_meta["steps"] - trunk_meta["steps"] % trunk_case.output.checkpoint_every
        assert done["step"] == last_ckpt
        # and the switched run's first snapshot is the trunk's state there
        name = f"step_{done['step']:08d}.vtu"
        np.testing.assert_array_equal(read_snapshot(run / "snapshots" / name).positions,
                                      read_snapshot(trunk / "snapshots" / name).positions)
        assert load_case(run / "case.toml").time.end_time == pytest.approx(done["time"] + 5e-4)


def test_the_stored_rows_are_the_runs_angles(study):
    work, result = study
    stored = json.loads((work / "results" / "hysteresis.json").read_text())
    assert [r["solid_fluid_strength"] for r in stored["rows"]] == [LOW, HIGH]
    assert [r["approach"] for r in stored["rows"]] == ["receding", "advancing"]
    out = work / "out"
    for row, trunk, switched in ((stored["rows"][0], f"ssf{LOW:g}", "recede"),
                                 (stored["rows"][1], f"ssf{HIGH:g}", "advance")):
        assert row["theta_trunk"] == pytest.approx(
            measure_sessile_run(out / "trunks" / "runs" / trunk)["theta"], abs=1e-9)
        assert row["theta_switched"] == pytest.approx(
            measure_sessile_run(out / "switched" / switched)["theta"], abs=1e-9)
        assert row["width"] == pytest.approx(abs(row["theta_trunk"] - row["theta_switched"]))
    low = stored["rows"][0]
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
    again = hysteresis.run_study(out, strengths=(LOW, HIGH), switch_duration=5e-4,
                                 results_dir=work / "results", progress=False, **TINY)
    assert {p: p.stat().st_mtime_ns for p in out.rglob("meta.json")} == before
    assert [r["theta_switched"] for r in again["rows"]] == [r["theta_switched"] for r in result["rows"]]


@pytest.mark.parametrize("kwargs, needle", [
    ({"strengths": (6e-6, 1e-6)}, "need 0 <= s_low < s_high"),
    ({"strengths": (-1e-7, 1e-6)}, "need 0 <= s_low < s_high"),
    ({"strengths": (0.0, float("nan"))}, "need 0 <= s_low < s_high"),
    ({"strengths": (0.0, 1e-6), "switch_duration": 0.0}, "switch_duration = 0 s: must be > 0"),
])
def test_bad_requests_are_refused_before_anything_runs(tmp_path, kwargs, needle):
    with pytest.raises(ValueError, match=needle):
        hysteresis.run_study(tmp_path / "out", results_dir=tmp_path, progress=False, **kwargs)
    assert not (tmp_path / "out").exists()


def test_cli_refuses_bad_strengths_in_one_line(tmp_path):
    from pathlib import Path
    from test_cli_run import assert_one_line_error, pfsph_cli
    results = Path(__file__).resolve().parents[1] / "results"     # the stored calibration
    proc = pfsph_cli("study", "hysteresis", "-o", tmp_path / "out", "--results", results,
                     "--strengths", 6e-6, 1e-6, "--quiet", cwd=tmp_path)
    assert_one_line_error(proc, "strengths = (6e-06, 1e-06) N: need 0 <= s_low < s_high")
    assert not (tmp_path / "out").exists()
    proc = pfsph_cli("study", "hysteresis", "-o", tmp_path / "out", "--results", tmp_path,
                     "--quiet", cwd=tmp_path)
    assert_one_line_error(proc, "no stored Table I study")
