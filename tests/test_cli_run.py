"""The command line end to end (subprocesses): one-line errors for bad cases, the output
directory of `pfsph run`, bitwise resume after a real SIGKILL, the blow-up guard,
`pfsph info` and `pfsph show`."""
from __future__ import annotations

import json
import os
import re
import shutil
import signal
import subprocess
import sys
import xml.etree.ElementTree as ElementTree
from pathlib import Path

import numpy as np
import pytest
import tomli_w

import pfsph
from pfsph.case import case_from_dict, load_case
from pfsph.io.vtk import read_snapshot
from pfsph.particles import build_particles
from pfsph.simulation import Simulation
from case_edits import set_body, set_section

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
TIMEOUT = 300            # s per command; generous for a first (compiling) Numba run
DT = 2e-6
STEPS = 60


def tiny_case() -> dict:
    """Droplet (R = 0.4 mm, dx = 0.1 mm: ~260 fluid) above a plate (~1400 solid), with
    gravity and a short damped start; 60 steps of 2 us run in well under a second."""
    return {
        "case": {"name": "tiny"},
        "resolution": {"lattice_spacing": 1e-4},
        "gravity": {"magnitude": 9.81},
        "bodies": [
            {"kind": "fluid_sphere", "centre": [0.0, 6e-4, 0.0], "radius": 4e-4},
            {"kind": "solid_plate", "x_range": [-8e-4, 8e-4], "z_range": [-8e-4, 8e-4],
             "top": 0.0, "thickness": 4e-4},
        ],
        "relaxation": {"duration": 1e-3, "damping_time": 1e-5},
        "time": {"time_step": DT, "steps": STEPS},
        "output": {"snapshot_every": 20, "checkpoint_every": 20},
    }


def write_case(directory: Path, data: dict, name: str = "case.toml") -> Path:
    path = directory / name
    path.write_text(tomli_w.dumps(data))
    return path


def pfsph_cli(*args, cwd, env_extra=None) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if k != "PFSPH_DEBUG_KILL_AT_STEP"}
    env.update(env_extra or {})
    return subprocess.run([sys.executable, "-m", "pfsph.cli", *map(str, args)], cwd=cwd,
                          env=env, capture_output=True, text=True, timeout=TIMEOUT)


def files_under(root: Path) -> list[Path]:
    return [Path(d, f) for d, _, names in os.walk(root) for f in names]


def assert_no_tmp_files(root: Path):
    leftovers = [p for p in files_under(root) if p.name.endswith(".tmp")]
    assert not leftovers, leftovers


def assert_one_line_error(proc, *needles):
    assert proc.returncode != 0
    everything = proc.stdout + proc.stderr
    assert "Traceback" not in everything, everything
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    assert lines[0].startswith("pfsph: error:"), lines[0]
    for needle in needles:
        assert needle in lines[0], f"{needle!r} missing from {lines[0]!r}"
    return lines[0]


def snapshot_steps(out: Path) -> list[int]:
    return [int(p.stem.split("_")[1]) for p in sorted((out / "snapshots").glob("step_*.vtu"))]


@pytest.fixture(scope="module")
def reference_run(tmp_path_factory):
    """The tiny case run uninterrupted with two threads (directory A)."""
    work = tmp_path_factory.mktemp("reference")
    write_case(work, tiny_case())
    proc = pfsph_cli("run", "case.toml", "-o", "A", "--threads", 2, "--quiet", cwd=work)
    assert proc.returncode == 0, proc.stderr
    return work, work / "A", proc


# ------------------------------------------------------------------ bad case files


BAD_CASES = [
    ("unknown_key", set_section("time", stepz=3), ["time.stepz", "unknown key"]),
    ("unknown_section", set_section("solver", threads=2), ["[solver]", "unknown section"]),
    ("string_for_number", set_section("resolution", lattice_spacing="fine"),
     ["resolution.lattice_spacing", "'fine'", "number"]),
    ("time_step_above_eq17a", set_section("time", time_step=1e-5),
     ["time.time_step", "1e-05", "Eq. 17a"]),
    ("plate_thinner_than_h", set_body(1, thickness=1e-4), ["bodies[1].thickness", "0.0001"]),
    ("periodic_without_bounds", set_section("domain", periodic_z=True), ["domain.periodic_z"]),
    ("droplet_overlaps_plate", set_body(0, centre=[0.0, 1e-4, 0.0]), ["bodies", "overlaps"]),
    # the initial state already violates the guard (raised while building the simulation)
    ("initial_speed_above_guard",
     lambda d: (d["bodies"][0].update(velocity=[1.0, 0.0, 0.0]),
                d.update(guard={"max_speed": 0.5})),
     ["guard.max_speed", "step 0", "particle"]),
]


@pytest.mark.parametrize("change, needles", [b[1:] for b in BAD_CASES],
                         ids=[b[0] for b in BAD_CASES])
def test_run_bad_case_one_line_error_and_no_output(tmp_path, change, needles):
    data = tiny_case()
    change(data)
    write_case(tmp_path, data)
    proc = pfsph_cli("run", "case.toml", "-o", "out/run", "--quiet", cwd=tmp_path)
    assert_one_line_error(proc, *needles)
    assert not (tmp_path / "out").exists()


def test_run_unreadable_or_malformed_case_file(tmp_path):
    proc = pfsph_cli("run", "missing.toml", "-o", "out", cwd=tmp_path)
    assert_one_line_error(proc, "missing.toml", "cannot read")
    (tmp_path / "broken.toml").write_text("[time\nsteps = 3\n")
    proc = pfsph_cli("run", "broken.toml", "-o", "out", cwd=tmp_path)
    assert_one_line_error(proc, "broken.toml", "not valid TOML")
    proc = pfsph_cli("resume", "nowhere", cwd=tmp_path)
    assert_one_line_error(proc, "nowhere", "case.toml")
    assert not (tmp_path / "out").exists() and not (tmp_path / "nowhere").exists()


# ------------------------------------------------------------------ output directory
def test_run_writes_complete_output(reference_run):
    work, out, proc = reference_run
    assert "finished: 60 steps" in proc.stdout
    assert "Traceback" not in proc.stderr
    case = load_case(work / "case.toml")

    # case.toml: the fully resolved case, equal to the input one
    assert load_case(out / "case.toml").to_dict() == case.to_dict()

    meta = json.loads((out / "meta.json").read_text())
    assert meta["status"] == "finished"
    assert meta["pfsph_version"] == pfsph.__version__
    assert meta["steps"] == STEPS and meta["threads"] == 2
    particles = build_particles(case)
    assert (meta["n_fluid"], meta["n_solid"]) == (particles.n_fluid, particles.n_solid)
    n = particles.n_fluid + particles.n_solid

    # snapshots every 20 steps, listed in order by the pvd
    steps = snapshot_steps(out)
    assert steps == [0, 20, 40, 60]
    root = ElementTree.parse(out / "particles.pvd").getroot()
    datasets = root.findall("./Collection/DataSet")
    assert [d.get("file") for d in datasets] == [f"snapshots/step_{s:08d}.vtu" for s in steps]
    times = [float(d.get("timestep")) for d in datasets]
    assert times == pytest.approx([s * DT for s in steps], rel=1e-9, abs=1e-15)

    for step, ds in zip(steps, datasets):
        snap = read_snapshot(out / ds.get("file"))
        assert snap.step == step and snap.time == pytest.approx(step * DT, abs=1e-15)
        assert snap.positions.shape == (n, 3)
        assert {"velocity", "density", "pressure", "kind", "id"} <= set(snap.fields)
        assert snap.fields["velocity"].shape == (n, 3)
        for name in ("density", "pressure", "kind", "id"):
            assert snap.fields[name].shape == (n,)
        np.testing.assert_array_equal(snap.fields["id"], np.arange(n))
        assert int(np.count_nonzero(snap.fields["kind"] == 0)) == particles.n_fluid
        assert np.all(np.isfinite(snap.positions)) and np.all(snap.fields["density"] > 0)
        if step == 0:   # the lattice start, ordered by id: fluid first, then solid
            np.testing.assert_allclose(snap.positions[:particles.n_fluid],
                                       particles.fluid_positions, rtol=0, atol=1e-15)
    assert np.any(snap.fields["velocity"][:particles.n_fluid] != 0)   # it moved

    with np.load(out / "diagnostics.npz") as diag:
        d = {k: diag[k] for k in diag.files}
    length = len(d["step"])
    assert length >= 2
    for key in ("time", "kinetic_energy", "momentum"):
        assert len(d[key]) == length, key
    assert d["momentum"].shape == (length, 3)
    assert d["step"][0] == 0 and d["step"][-1] == STEPS and np.all(np.diff(d["step"]) > 0)
    np.testing.assert_allclose(d["time"], d["step"] * DT, rtol=1e-9, atol=1e-15)
    # the diagnostics' energy, momentum and centre of mass at the last step are those of
    # the last snapshot's fluid (written at step STEPS, in float64)
    assert snap.step == STEPS
    fluid = snap.fields["kind"] == 0
    v = snap.fields["velocity"][fluid]
    mass = case.resolution.particle_mass
    assert d["kinetic_energy"][-1] == pytest.approx(0.5 * mass * np.sum(v * v), rel=1e-9)
    np.testing.assert_allclose(d["momentum"][-1], mass * v.sum(axis=0), rtol=1e-9, atol=1e-20)
    np.testing.assert_allclose(d["centre_of_mass"][-1], snap.positions[fluid].mean(axis=0),
                               rtol=1e-9, atol=1e-15)

    checkpoints = sorted((out / "checkpoints").glob("checkpoint_*.npz"))
    assert 1 <= len(checkpoints) <= case.output.keep_checkpoints
    for ckpt in checkpoints:
        with np.load(ckpt) as state:
            assert int(state["step_count"]) == int(ckpt.stem.split("_")[1])
            assert state["fluid_pos"].shape == (particles.n_fluid, 3)

    assert_no_tmp_files(out)


def test_run_refuses_non_empty_output_directory(reference_run, tmp_path):
    work, out, _ = reference_run
    shutil.copytree(out, tmp_path / "A")
    shutil.copy(work / "case.toml", tmp_path / "case.toml")
    before = sorted(p.relative_to(tmp_path) for p in files_under(tmp_path / "A"))
    proc = pfsph_cli("run", "case.toml", "-o", "A", "--quiet", cwd=tmp_path)
    assert_one_line_error(proc, "A", "not empty")
    assert sorted(p.relative_to(tmp_path) for p in files_under(tmp_path / "A")) == before


# ------------------------------------------------------------------ resume after SIGKILL
def test_resume_after_sigkill_is_bitwise_identical(reference_run, tmp_path):
    work, out_a, _ = reference_run
    write_case(tmp_path, tiny_case())
    killed = pfsph_cli("run", "case.toml", "-o", "B", "--threads", 2, "--quiet", cwd=tmp_path,
                       env_extra={"PFSPH_DEBUG_KILL_AT_STEP": "50"})
    assert killed.returncode == -signal.SIGKILL, killed.stderr
    out_b = tmp_path / "B"

    # the kill left only complete files behind
    assert_no_tmp_files(out_b)
    assert json.loads((out_b / "meta.json").read_text())["status"] == "running"
    assert snapshot_steps(out_b) == [0, 20, 40]
    for vtu in (out_b / "snapshots").glob("*.vtu"):
        read_snapshot(vtu)
    ckpts = sorted((out_b / "checkpoints").glob("*.npz"))
    assert ckpts[-1].name == "checkpoint_00000040.npz"
    walls = []
    for ckpt in ckpts:
        with np.load(ckpt) as state:
            [state[k] for k in state.files]
            walls.append(float(state["run_wall_time_s"]))
    # each checkpoint stores the run's wall time up to it: 0 at the start, then growing
    assert walls[0] < walls[-1] and np.all(np.diff(walls) > 0) and walls[-1] > 0, walls

    resumed = pfsph_cli("resume", "B", "--quiet", cwd=tmp_path)
    assert resumed.returncode == 0, resumed.stderr
    assert "Traceback" not in resumed.stderr
    meta = json.loads((out_b / "meta.json").read_text())
    assert meta["status"] == "finished" and meta["resumed_from"] == 40 and meta["steps"] == STEPS
    assert meta["threads"] == 2
    # the whole run's wall time: the killed segment up to step 40 plus the resumed one
    assert meta["run_wall_time_s"] > meta["wall_time_s"] > 0.0
    assert meta["run_wall_time_s"] - meta["wall_time_s"] >= walls[-1] - 1e-9
    assert meta["run_wall_time_s"] - meta["wall_time_s"] <= walls[-1] + 0.05
    fresh = json.loads((out_a / "meta.json").read_text())
    assert fresh["run_wall_time_s"] == fresh["wall_time_s"]      # not resumed: one segment

    assert snapshot_steps(out_b) == snapshot_steps(out_a) == [0, 20, 40, 60]
    for step in snapshot_steps(out_a):
        name = f"snapshots/step_{step:08d}.vtu"
        a, b = read_snapshot(out_a / name), read_snapshot(out_b / name)
        assert (a.step, a.time) == (b.step, b.time)
        np.testing.assert_array_equal(a.positions, b.positions)
        assert set(a.fields) == set(b.fields)
        for key in a.fields:
            assert a.fields[key].dtype == b.fields[key].dtype, key
            np.testing.assert_array_equal(a.fields[key], b.fields[key], err_msg=key)
    assert (out_a / "particles.pvd").read_text() == (out_b / "particles.pvd").read_text()

    with np.load(out_a / "diagnostics.npz") as da, np.load(out_b / "diagnostics.npz") as db:
        assert sorted(da.files) == sorted(db.files)
        for key in da.files:
            np.testing.assert_array_equal(da[key], db[key], err_msg=key)
    assert_no_tmp_files(out_b)


# ------------------------------------------------------------------ blow-up guard
def _speed_guard(d):
    d["guard"] = {"max_speed": 1e-3}


def _strong_cohesion(d):
    d["forces"] = {"fluid_fluid_strength": 1e-4}
    d["output"] = {"snapshot_every": 5, "checkpoint_every": 2, "keep_checkpoints": 3}


@pytest.mark.parametrize("change", [_speed_guard, _strong_cohesion],
                         ids=["max_speed_1e-3", "huge_fluid_fluid_strength"])
def test_blow_up_guard_stops_the_run(tmp_path, change):
    data = tiny_case()
    change(data)
    write_case(tmp_path, data)
    proc = pfsph_cli("run", "case.toml", "-o", "out", "--quiet", cwd=tmp_path)
    assert proc.returncode == 1, proc.stderr
    assert "Traceback" not in proc.stdout + proc.stderr
    lines = [line for line in proc.stderr.strip().splitlines() if line.startswith("pfsph: ")]
    # the huge s_ff is predicted to trip the compression guard before the run starts
    warned = [line for line in lines if line.startswith("pfsph: warning:")]
    assert bool(warned) == (change is _strong_cohesion), proc.stderr
    failed = [line for line in lines if line.startswith("pfsph: run failed:")]
    assert len(failed) == 1, proc.stderr
    first = failed[0]
    step = int(re.search(r"\bstep (\d+)\b", first).group(1))
    particle = int(re.search(r"\bparticle (\d+)\b", first).group(1))

    out = tmp_path / "out"
    meta = json.loads((out / "meta.json").read_text())
    assert meta["status"] == "failed"
    assert meta["steps"] == step and 1 <= step < STEPS
    assert meta["message"] in first
    assert 0 <= particle < meta["n_fluid"]

    checkpoints = sorted((out / "checkpoints").glob("checkpoint_*.npz"))
    assert checkpoints
    for ckpt in checkpoints:
        with np.load(ckpt) as state:
            arrays = {k: state[k] for k in state.files}
        assert int(arrays["step_count"]) < step
        assert np.all(np.isfinite(arrays["fluid_pos"])) and np.all(np.isfinite(arrays["fluid_vel"]))
    assert_no_tmp_files(out)

    # resuming the failed run reproduces the same failure from the last good checkpoint
    again = pfsph_cli("resume", "out", "--quiet", cwd=tmp_path)
    assert again.returncode == 1
    assert again.stderr.strip().splitlines()[0] == first


# ------------------------------------------------------------------ info
def test_info_counts_and_time_step_limits(tmp_path):
    data = tiny_case()
    write_case(tmp_path, data)
    proc = pfsph_cli("info", "case.toml", "--threads", 2, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    text = proc.stdout
    case = case_from_dict(data)
    particles = build_particles(case)
    m = re.search(r"particles\s+(\d+) fluid, (\d+) solid", text)
    assert m, text
    assert (int(m.group(1)), int(m.group(2))) == (particles.n_fluid, particles.n_solid)

    h, c = case.resolution.support_radius, case.material.sound_speed
    sound = 0.25 * h / (3.0 * c)                           # Eq. 17a
    m = re.search(r"limits \(Eq\. 17\): sound speed (\S+) s, acceleration (\S+) s, "
                  r"viscous (\S+) s", text)
    assert m, text
    assert m.group(1) == f"{sound:.4g}"
    # Eq. 17b and 17c written out over the initial state's accelerations and densities
    sim = Simulation.from_case(case)
    a_max = np.sqrt(np.einsum("ij,ij->i", sim.fluid_acc, sim.fluid_acc)).max()
    assert a_max > 0
    assert m.group(2) == f"{0.25 * np.sqrt(h / (3.0 * a_max)):.4g}"
    mu = case.material.viscosity
    assert m.group(3) == f"{sim.fluid_rho.min() * h**2 / (9.0 * mu):.4g}"
    assert re.search(rf"time step\s+{DT:.4g} s", text)

    # mean neighbours within h per fluid particle, counted independently
    from scipy.spatial import cKDTree
    tree = cKDTree(particles.fluid_positions)
    nb = tree.query_ball_point(particles.fluid_positions, h, return_length=True) - 1
    m = re.search(r"neighbours\s+(\S+) fluid", text)
    assert m and m.group(1) == f"{nb.mean():.1f}", text

    # the cohesion line: the bulk density balances Eq. 14 against the pair forces
    from pfsph.forces import cohesive_pressure
    from pfsph.physics import pressure_from_density
    m = re.search(r"bulk density (\S+) kg/m\^3", text)
    assert m, text
    rho, f, mat = float(m.group(1)), case.forces, case.material
    p_f = cohesive_pressure(rho / case.resolution.particle_mass, h, f.fluid_fluid_strength,
                            f.fluid_fluid_ratio)
    eos = pressure_from_density(rho, mat.reference_density, c, mat.eos_exponent)
    assert rho > mat.reference_density and abs(eos + p_f) < 0.01 * abs(p_f)   # rho printed to 4 digits


# ------------------------------------------------------------------ show
def test_show_writes_png_and_rejects_missing_step(reference_run, tmp_path):
    _, out, _ = reference_run
    run_dir = tmp_path / "A"
    shutil.copytree(out, run_dir)
    proc = pfsph_cli("show", "A", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    png = run_dir / "show_step_60.png"
    assert proc.stdout.strip().endswith("show_step_60.png")
    assert png.read_bytes()[:8] == PNG_MAGIC and png.stat().st_size > 1000

    proc = pfsph_cli("show", "A", "--step", 20, "--png", "mid.png", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert (tmp_path / "mid.png").read_bytes()[:8] == PNG_MAGIC

    proc = pfsph_cli("show", "A", "--step", 999999, cwd=tmp_path)
    assert_one_line_error(proc, "999999", "no snapshot")
    assert not list(run_dir.glob("show_step_999999*"))
    assert_no_tmp_files(run_dir)


def test_output_into_a_closed_pipe_ends_quietly(tmp_path):
    """`pfsph info CASE | head -1`: the reader exits before pfsph writes; no traceback."""
    write_case(tmp_path, tiny_case())
    proc = subprocess.Popen([sys.executable, "-m", "pfsph.cli", "info", "case.toml"], cwd=tmp_path,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    proc.stdout.close()                      # the reader is gone before the first write
    err = proc.stderr.read()
    assert proc.wait(timeout=TIMEOUT) == 1
    assert "Traceback" not in err and "BrokenPipe" not in err, err
