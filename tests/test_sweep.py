"""`pfsph sweep`: sweep files (overrides, grids, one-line errors), a sweep killed with
SIGKILL mid-way and resumed without redoing finished runs, failed runs recorded while
the others go on, and changed cases refused unless restarted."""
from __future__ import annotations

import json
import logging
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import tomli_w

from pfsph.case import load_case
from pfsph.sweep import SweepError, load_sweep, run_sweep, sweep_from_cases
from pfsph.sweep import _main as sweep_main

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
TIMEOUT = 300            # s per command; generous for a first (compiling) Numba run
DT, TAU = 2e-6, 1e-5     # time step, damping time of the relaxation


def tiny_case(steps=60) -> dict:
    """Droplet (R = 0.4 mm, dx = 0.1 mm: ~260 fluid) above a plate (~1400 solid),
    damped (a -= v / TAU) for the whole run: it sinks at the terminal speed g TAU."""
    return {
        "case": {"name": "tiny"},
        "resolution": {"lattice_spacing": 1e-4},
        "gravity": {"magnitude": 9.81},
        "bodies": [
            {"kind": "fluid_sphere", "centre": [0.0, 6e-4, 0.0], "radius": 4e-4},
            {"kind": "solid_plate", "x_range": [-8e-4, 8e-4], "z_range": [-8e-4, 8e-4],
             "top": 0.0, "thickness": 4e-4},
        ],
        "relaxation": {"duration": 1.0, "damping_time": TAU},
        "time": {"time_step": DT, "steps": steps},
        "output": {"snapshot_every": 20, "checkpoint_every": 20},
    }


def write_sweep(directory: Path, sweep: dict, base: dict | None = None) -> Path:
    (directory / "base.toml").write_text(tomli_w.dumps(base or tiny_case()))
    path = directory / "sweep.toml"
    path.write_text(tomli_w.dumps(sweep))
    return path


def sweep_cli(*args, cwd, **kwargs):
    return subprocess.run([sys.executable, "-m", "pfsph.sweep", *map(str, args)], cwd=cwd,
                          capture_output=True, text=True, timeout=TIMEOUT, **kwargs)


def file_state(paths) -> dict:
    return {p.name: (p.read_bytes(), p.stat().st_mtime_ns) for p in paths}


# ------------------------------------------------------------------ sweep files
def test_overrides_are_applied_to_every_run(tmp_path):
    base = tiny_case()
    base["gravity"] = {"vector": [0.0, -9.81, 0.0]}
    path = write_sweep(tmp_path, {
        "sweep": {"name": "s", "base": "base.toml", "set": {"time.end_time": 1e-4}},
        "run": [{"name": "plain"},
                {"name": "big", "set": {"bodies.0.radius": 3e-4, "gravity.magnitude": 20.0,
                                        "forces.solid_fluid_strength": 2e-6}},
                {"name": "fine", "set": {"resolution.lattice_spacing": 8e-5}}]}, base)
    sweep = load_sweep(path)
    assert [r.name for r in sweep.runs] == ["plain", "big", "fine"]
    plain, big, fine = (r.case for r in sweep.runs)
    reference = load_case(tmp_path / "base.toml")
    # time.end_time replaces the base file's time.steps (exclusive keys)
    assert all(c.time.end_time == 1e-4 for c in (plain, big, fine))
    assert plain.bodies[0].radius == reference.bodies[0].radius == 4e-4
    assert big.bodies[0].radius == 3e-4 and big.forces.solid_fluid_strength == 2e-6
    assert big.gravity == pytest.approx((0.0, -20.0, 0.0))   # magnitude replaced the vector
    assert plain.gravity == reference.gravity
    # derived defaults follow an overridden lattice spacing
    assert fine.resolution.support_radius == pytest.approx(3.42 * 8e-5)
    assert fine.resolution.particle_mass == pytest.approx(1000.0 * 8e-5 ** 3)
    assert sweep.runs[1].overrides == {"time.end_time": 1e-4, "bodies.0.radius": 3e-4,
                                       "gravity.magnitude": 20.0,
                                       "forces.solid_fluid_strength": 2e-6}


def test_grid_is_the_cartesian_product_with_readable_names(tmp_path):
    path = write_sweep(tmp_path, {
        "sweep": {"base": "base.toml",
                  "grid": {"forces.solid_fluid_strength": [0.0, 2e-6, 4e-6],
                           "gravity.magnitude": [9.81, 20]}},
        "run": [{"name": "r"}, {"name": "big", "set": {"bodies.0.radius": 3e-4}}]})
    sweep = load_sweep(path)
    assert sweep.name == "sweep"
    assert len(sweep.runs) == 12
    names = [r.name for r in sweep.runs]
    assert names[:2] == ["r__solid_fluid_strength_0.0__magnitude_9.81",
                         "r__solid_fluid_strength_0.0__magnitude_20"]
    assert "big__solid_fluid_strength_4e-06__magnitude_20" in names
    run = sweep.runs[names.index("big__solid_fluid_strength_2e-06__magnitude_9.81")]
    assert run.case.forces.solid_fluid_strength == 2e-6 and run.case.bodies[0].radius == 3e-4
    assert run.case.gravity[1] == pytest.approx(-9.81)
    assert len({tuple(sorted(r.overrides.items())) for r in sweep.runs}) == 12


def test_example_sweep_loads():
    sweep = load_sweep(EXAMPLES / "sweep_plate_strength.toml")
    assert [r.case.forces.solid_fluid_strength for r in sweep.runs] == [0.0, 2e-6, 4e-6]
    assert all(r.case.time.n_steps == 200 and r.case.time.end_time is None for r in sweep.runs)


BAD_SWEEPS = [
    ("unknown_case_key", {"time.stepz": 3}, ["run 'bad'", "time.stepz", "unknown key"]),
    ("bad_value", {"resolution.lattice_spacing": "fine"},
     ["run 'bad'", "resolution.lattice_spacing", "'fine'", "must be a number"]),
    ("negative_value", {"forces.solid_fluid_strength": -1.0},
     ["run 'bad'", "forces.solid_fluid_strength", "must be >= 0"]),
    ("unknown_section", {"solver.threads": 2}, ["run 'bad'", "solver.threads", "unknown section"]),
    ("bad_index", {"bodies.5.radius": 1e-4}, ["run 'bad'", "bodies.5.radius", "not an index"]),
    ("body_index_key", {"bodies.0.radiuz": 1e-4},
     ["run 'bad'", "bodies.0.radiuz", "bodies[0].radiuz", "unknown key"]),
]


@pytest.mark.parametrize("override, needles", [b[1:] for b in BAD_SWEEPS],
                         ids=[b[0] for b in BAD_SWEEPS])
def test_bad_override_names_run_and_key(tmp_path, override, needles):
    path = write_sweep(tmp_path, {"sweep": {"base": "base.toml"},
                                  "run": [{"name": "good"}, {"name": "bad", "set": override}]})
    with pytest.raises(SweepError) as err:
        load_sweep(path)
    message = str(err.value)
    assert "\n" not in message
    for needle in needles:
        assert needle in message, message


BAD_FILES = [
    ("unknown_sweep_key", {"sweep": {"base": "base.toml", "bases": 1}, "run": [{"name": "a"}]},
     ["sweep.bases", "unknown key"]),
    ("unknown_run_key", {"sweep": {"base": "base.toml"}, "run": [{"name": "a", "sett": {}}]},
     ["run[0].sett", "unknown key"]),
    ("unknown_section", {"sweep": {"base": "base.toml"}, "runs": [{"name": "a"}]},
     ["[runs]", "unknown section"]),
    ("duplicate_names", {"sweep": {"base": "base.toml"}, "run": [{"name": "a"}, {"name": "a"}]},
     ["run 'a'", "duplicate"]),
    ("grid_duplicates_name", {"sweep": {"base": "base.toml", "grid": {"time.steps": [10, 10]}}},
     ["run 'steps_10'", "duplicate"]),
    ("bad_name", {"sweep": {"base": "base.toml"}, "run": [{"name": "a/b"}]}, ["'a/b'"]),
    ("missing_base", {"sweep": {"base": "nowhere.toml"}, "run": [{"name": "a"}]},
     ["sweep.base", "nowhere.toml", "cannot read"]),
    ("no_runs", {"sweep": {"base": "base.toml"}}, ["no runs"]),
    ("grid_not_list", {"sweep": {"base": "base.toml", "grid": {"time.steps": 10}}},
     ["time.steps", "non-empty list"]),
    ("run_and_grid_same_key", {"sweep": {"base": "base.toml", "grid": {"time.steps": [10]}},
                               "run": [{"name": "a", "set": {"time.steps": 5}}]},
     ["run 'a__steps_10'", "time.steps", "both"]),
]


@pytest.mark.parametrize("sweep, needles", [b[1:] for b in BAD_FILES], ids=[b[0] for b in BAD_FILES])
def test_bad_sweep_file_rejected(tmp_path, sweep, needles):
    with pytest.raises(SweepError) as err:
        load_sweep(write_sweep(tmp_path, sweep))
    message = str(err.value)
    assert "\n" not in message and message.startswith(str(tmp_path / "sweep.toml"))
    for needle in needles:
        assert needle in message, message


def test_cli_bad_sweep_one_line_error_exit_2_nothing_written(tmp_path):
    write_sweep(tmp_path, {"sweep": {"base": "base.toml"},
                           "run": [{"name": "ok"}, {"name": "x", "set": {"time.stepz": 3}}]})
    proc = sweep_cli("sweep.toml", "-o", "OUT", cwd=tmp_path)
    assert proc.returncode == 2
    assert "Traceback" not in proc.stdout + proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("pfsph: error:"), proc.stderr
    assert "run 'x'" in lines[0] and "time.stepz" in lines[0]
    assert not (tmp_path / "OUT").exists()


@pytest.mark.parametrize("options, needle", [(["--workers", "0"], "must be >= 1"),
                                             (["--measure", "no_such_module:f"], "--measure")])
def test_cli_bad_options_exit_2_nothing_written(tmp_path, capsys, options, needle):
    write_sweep(tmp_path, {"sweep": {"base": "base.toml"}, "run": [{"name": "a"}]})
    assert sweep_main([str(tmp_path / "sweep.toml"), "-o", str(tmp_path / "OUT"), *options]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("pfsph: error:") and needle in err and "\n" not in err
    assert not (tmp_path / "OUT").exists()


# ------------------------------------------------------------------ interrupt and resume
def _group_alive(pgid: int) -> list[int]:
    """Processes (not zombies) of a process group (Linux /proc: without it this check
    would find nothing and pass, so it fails instead)."""
    assert Path("/proc/self/stat").exists(), "this test reads the process table from /proc"
    alive = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[2]) == pgid and fields[0] != "Z":
            alive.append(int(stat.parent.name))
    return alive


def _checkpoint_steps(run_dir: Path) -> list[int]:
    return [int(p.stem.split("_")[1]) for p in run_dir.glob("checkpoints/checkpoint_*.npz")]


def test_sigkill_mid_sweep_then_resume_redoes_nothing_finished(tmp_path):
    # two short runs, then two four times longer: the kill comes once the short ones are
    # done and a long one has checkpointed, a window of about 3 s (about 0.7 s when all
    # four were short: one suspect of a rare failure of this test on the 2-core CI)
    gravities, lengths = [0.0, 1000.0, 0.0, 250.0], [1500, 1500, 6000, 6000]
    base = tiny_case(1500)
    base["output"] = {"snapshot_every": 500, "checkpoint_every": 100}
    names = [f"g{i}" for i in range(len(gravities))]
    write_sweep(tmp_path, {"sweep": {"name": "g", "base": "base.toml"},
                           "run": [{"name": n, "set": {"gravity.magnitude": g, "time.steps": k}}
                                   for n, g, k in zip(names, gravities, lengths)]}, base)
    out = tmp_path / "OUT"
    cmd = [sys.executable, "-m", "pfsph.sweep", "sweep.toml", "-o", "OUT", "--workers", "2",
           "--threads-per-worker", "1", "--quiet"]
    with open(tmp_path / "log", "w") as log:
        proc = subprocess.Popen(cmd, cwd=tmp_path, stdout=log, stderr=log, start_new_session=True)
        deadline = time.monotonic() + TIMEOUT
        try:
            while True:
                log_text = (tmp_path / "log").read_text
                assert proc.poll() is None, f"the sweep ended before the kill:\n{log_text()}"
                assert time.monotonic() < deadline, f"no progress:\n{log_text()}"
                done = {p.stem for p in out.glob("results/*.json")}
                assert len(done) < len(names), f"all done before the kill:\n{log_text()}"
                midway = [n for n in names if n not in done
                          and max(_checkpoint_steps(out / "runs" / n), default=0) >= 100]
                if len(done) >= 2 and midway:
                    break
                time.sleep(0.02)
        finally:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    deadline = time.monotonic() + 20
    while _group_alive(proc.pid) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert not _group_alive(proc.pid), "workers outlived the SIGKILL"

    before = file_state(sorted(out.glob("results/*.json")))
    assert 2 <= len(before) < len(names)
    interrupted = [n for n in names if f"{n}.json" not in before
                   and max(_checkpoint_steps(out / "runs" / n), default=0) >= 100]
    assert interrupted
    # (a kill inside an atomic write may leave a hidden .tmp file; targets are complete)
    assert all(json.loads(data)["status"] == "finished" for data, _ in before.values())

    proc = sweep_cli(*cmd[3:], cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert "Traceback" not in proc.stdout + proc.stderr, proc.stdout + proc.stderr
    after = file_state(out / "results" / f"{n}.json" for n in names)
    for name, state in before.items():
        assert after[name] == state, f"{name} was redone"
    results = {n: json.loads((out / "results" / f"{n}.json").read_text()) for n in names}
    for name, res in results.items():
        i = names.index(name)
        assert res["status"] == "finished" and res["steps"] == lengths[i], res
        assert res["overrides"] == {"gravity.magnitude": gravities[i], "time.steps": lengths[i]}
        assert res["git_commit"] is None or len(res["git_commit"]) == 40
        assert json.loads((out / "runs" / name / "meta.json").read_text())["status"] == "finished"
    for name in interrupted:
        assert results[name]["resumed_from"] >= 100
        # the stored wall time is the whole run's: the killed segment's share up to the
        # checkpoint plus the resumed segment
        assert results[name]["wall_time"] > results[name]["segment_wall_time"] > 0.0
    for name in before:
        res = json.loads(before[name][0])
        assert res["wall_time"] == res["segment_wall_time"] > 0.0     # one segment
    table = dict(line.split(None, 1) for line in proc.stdout.splitlines()[1:])
    assert all(("stored" in table[n]) == (f"{n}.json" in before) for n in names), proc.stdout
    sweep_json = json.loads((out / "sweep.json").read_text())
    assert [r["name"] for r in sweep_json["runs"]] == names

    # physics: damped sinking at g TAU over the run, against the run of the same length
    # without gravity (the plate's pull, acting from the start, cancels): 30 um each
    com_y = np.array([results[n]["measure"]["centre_of_mass"][1] for n in names])
    drop = np.array([com_y[0] - com_y[1], com_y[2] - com_y[3]])
    expected = np.array([gravities[1] * lengths[1], gravities[3] * lengths[3]]) * TAU * DT
    np.testing.assert_allclose(drop, expected, rtol=0.15)


# ------------------------------------------------------------------ failures, changed cases
def measure_fluid_height(run_dir) -> dict:
    """A custom measure: the centre-of-mass height from the diagnostics file."""
    with np.load(Path(run_dir) / "diagnostics.npz") as d:
        return {"height": float(d["centre_of_mass"][-1][1]), "rows": int(len(d["step"]))}


def test_failed_run_is_recorded_others_go_on_and_changed_cases(tmp_path, capsys):
    (tmp_path / "base.toml").write_text(tomli_w.dumps(tiny_case()))
    good = load_case(tmp_path / "base.toml")
    data = tiny_case()
    data["guard"] = {"max_speed": 1e-3}                  # any motion trips the guard
    (tmp_path / "bad.toml").write_text(tomli_w.dumps(data))
    bad = load_case(tmp_path / "bad.toml")
    sweep = sweep_from_cases("f", {"a": good, "bad": bad, "c": good})
    out = tmp_path / "OUT"
    dask_logger = logging.getLogger("distributed")
    dask_logger.setLevel(logging.INFO)
    results = run_sweep(sweep, out, n_workers=1, threads_per_worker=1, progress=False,
                        measure=measure_fluid_height)
    # the local cluster is made quiet for its shutdown only: the caller's level is back
    assert dask_logger.level == logging.INFO
    assert {n: r["status"] for n, r in results.items()} == {"a": "finished", "bad": "failed",
                                                            "c": "finished"}
    assert "guard.max_speed" in results["bad"]["message"] and results["bad"]["measure"] is None
    stored = json.loads((out / "results" / "bad.json").read_text())
    assert stored["status"] == "failed" and stored["message"] == results["bad"]["message"]
    assert 1 <= stored["steps"] < 60
    for name in "ac":
        assert results[name]["steps"] == 60 and results[name]["measure"]["rows"] >= 2
    # "a" and "c" are the same case: the failure between them changes nothing
    assert results["a"]["measure"] == results["c"]["measure"]

    # the CLI on the finished sweep: nothing redone, table and failure listed, exit 1
    (tmp_path / "s.toml").write_text(tomli_w.dumps({
        "sweep": {"name": "f", "base": "base.toml"},
        "run": [{"name": "a"}, {"name": "bad", "set": {"guard.max_speed": 1e-3}}, {"name": "c"}]}))
    before = file_state(sorted(out.glob("results/*.json")))
    assert sweep_main([str(tmp_path / "s.toml"), "-o", str(out), "--quiet"]) == 1
    printed = capsys.readouterr()
    rows = {line.split()[0]: line.split()[1:] for line in printed.out.splitlines()[1:]}
    assert rows == {"a": ["finished", "60", rows["a"][2], "stored"],
                    "bad": ["failed", str(stored["steps"]), rows["bad"][2], "stored"],
                    "c": ["finished", "60", rows["c"][2], "stored"]}, printed.out
    assert printed.err.strip() == f"pfsph: run 'bad' failed: {stored['message']}"
    assert file_state(sorted(out.glob("results/*.json"))) == before

    # a changed case is refused (nothing rewritten), then redone with restart_changed
    sweep = sweep_from_cases("f", {"a": good, "bad": good, "c": good})
    with pytest.raises(SweepError, match="bad.*different case"):
        run_sweep(sweep, out, progress=False)
    assert file_state(sorted(out.glob("results/*.json"))) == before
    results = run_sweep(sweep, out, n_workers=1, threads_per_worker=1, progress=False,
                        restart_changed=True)
    assert all(r["status"] == "finished" and r["steps"] == 60 for r in results.values())
    after = file_state(sorted(out.glob("results/*.json")))
    assert after["a.json"] == before["a.json"] and after["c.json"] == before["c.json"]
    assert after["bad.json"] != before["bad.json"]
    assert results["bad"]["measure"]["n_outside"] == 0       # the default measure


def test_each_running_run_prints_a_named_progress_line_on_the_clients_stderr(tmp_path):
    # the worker processes of the local cluster write to the client's stderr: every
    # --progress-every seconds (here: every step) a line that names the run, and none
    # with --progress-every 0 (only the lines as the runs end)
    path = write_sweep(tmp_path, {"sweep": {"base": "base.toml"},
                                  "run": [{"name": "alpha"}, {"name": "beta"}]}, tiny_case(30))
    proc = sweep_cli(path, "-o", tmp_path / "OUT", "--progress-every", "1e-9",
                     "--threads-per-worker", "1", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    for run in ("alpha", "beta"):
        lines = [ln for ln in proc.stderr.splitlines() if ln.startswith(f"{run}: [")]
        steps = [int(ln.split("step ")[1].split("/")[0]) for ln in lines]
        assert steps == list(range(1, 31)), proc.stderr
        assert "step 30/30  t = 0.06 ms" in lines[-1] and "ETA 00:00" in lines[-1]
    proc = sweep_cli(path, "-o", tmp_path / "OUT2", "--progress-every", "0",
                     "--threads-per-worker", "1", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert not [ln for ln in proc.stderr.splitlines() if ": [" in ln], proc.stderr
    assert sum("/2 done" in ln for ln in proc.stderr.splitlines()) == 2
    proc = sweep_cli(path, "-o", tmp_path / "OUT3", "--progress-every", "-1", cwd=tmp_path)
    assert proc.returncode == 2 and "must be a number of seconds >= 0" in proc.stderr
    assert not (tmp_path / "OUT3").exists()
