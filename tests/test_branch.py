"""`pfsph branch`: a run continued from one of its checkpoints in a new directory, with
the flow changed there.  Unchanged, it continues bitwise as the trunk did; each change
does exactly what it says to the checkpoint's state; the trunk is never touched; bad
requests are refused in one line."""
from __future__ import annotations

import hashlib
import json
import re

import numpy as np
import pytest

from pfsph.branch import branch_run
from pfsph.case import CaseError, case_from_dict, load_case
from pfsph.io.vtk import read_snapshot
from pfsph.run import resume_run, run_case
from test_cli_run import assert_one_line_error, pfsph_cli, tiny_case, write_case

DT = 2e-6


def _case():
    """The CLI tests' tiny droplet, damped for the first 20 of its 60 steps only."""
    d = tiny_case()
    d["relaxation"] = {"duration": 20 * DT, "damping_time": 1e-5}
    return d


def _digest(directory):
    return {p.relative_to(directory): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(directory.rglob("*")) if p.is_file()}


def _snapshot(out, step):
    return read_snapshot(out / "snapshots" / f"step_{step:08d}.vtu")


def _fluid(snap):
    fluid = np.asarray(snap.fields["kind"]) == 0
    return snap.positions[fluid], np.asarray(snap.fields["velocity"])[fluid]


@pytest.fixture(scope="module")
def trunk(tmp_path_factory):
    work = tmp_path_factory.mktemp("trunk")
    case = case_from_dict(_case())
    result = run_case(case, work / "T", progress=False)
    assert result.status == "finished" and result.steps == 60
    return work / "T"


def test_an_unchanged_branch_continues_bitwise_and_leaves_the_trunk_alone(trunk, tmp_path):
    before = _digest(trunk)
    done = branch_run(trunk, tmp_path / "B", step=20)
    assert done["step"] == 20 and done["velocity"] is None and done["fluid_changed"] == 0
    assert json.loads((tmp_path / "B" / "meta.json").read_text())["status"] == "branched"
    result = resume_run(tmp_path / "B", progress=False)
    assert result.status == "finished" and result.steps == 60
    for step in (40, 60):
        a, b = _snapshot(trunk, step), _snapshot(tmp_path / "B", step)
        np.testing.assert_array_equal(b.positions, a.positions)
        np.testing.assert_array_equal(b.fields["velocity"], a.fields["velocity"])
    assert _digest(trunk) == before


def test_a_branch_can_sample_a_window_more_densely(trunk, tmp_path):
    branch_run(trunk, tmp_path / "B", step=20, snapshot_every=10, checkpoint_every=15)
    resume_run(tmp_path / "B", progress=False)
    steps = sorted(int(p.stem.split("_")[1]) for p in (tmp_path / "B" / "snapshots").glob("*.vtu"))
    assert steps == [20, 30, 40, 50, 60]
    ckpts = sorted(p.name for p in (tmp_path / "B" / "checkpoints").glob("*.npz"))
    assert ckpts == ["checkpoint_00000030.npz", "checkpoint_00000045.npz"]   # keep 2
    # the extra checkpoints rebuild the neighbour lists (a re-sort), so the trajectory
    # after step 30 equals the trunk's to round-off only
    np.testing.assert_allclose(_snapshot(tmp_path / "B", 60).positions,
                               _snapshot(trunk, 60).positions, rtol=0, atol=1e-12)


def test_run_to_end_switches_the_equilibrium_stop_off(trunk, tmp_path):
    d = _case()
    d["equilibrium"] = {"check_every": 1e-5, "max_rms_speed": 1e3, "max_angle_drift": 1e3,
                        "min_time": 30 * DT}
    result = run_case(case_from_dict(d), tmp_path / "T", progress=False)
    assert 30 <= result.steps < 40              # the loose rule calls it static early
    ckpt = max(int(p.stem.split("_")[1]) for p in (tmp_path / "T" / "checkpoints").glob("*.npz"))
    again = branch_run(tmp_path / "T", tmp_path / "A", end_time=60 * DT)
    assert again["step"] == ckpt
    checks = json.loads((tmp_path / "A" / "meta.json").read_text())["equilibrium"]
    assert not checks["reached"] and checks["checks"]                 # the trunk's, up to
    assert max(c["step"] for c in checks["checks"]) <= ckpt            # the branch point
    assert resume_run(tmp_path / "A", progress=False).steps < 60      # the rule still applies
    branch_run(tmp_path / "T", tmp_path / "B", end_time=60 * DT, run_to_end=True)
    assert load_case(tmp_path / "B" / "case.toml").equilibrium.check_every == 0
    assert resume_run(tmp_path / "B", progress=False).steps == 60


def test_zero_velocity_stops_the_flow_at_the_checkpoint(trunk, tmp_path):
    done = branch_run(trunk, tmp_path / "B", step=40, velocity="zero")
    pos0, vel0 = _fluid(_snapshot(tmp_path / "B", 40))
    pos_t, vel_t = _fluid(_snapshot(trunk, 40))
    np.testing.assert_array_equal(pos0, pos_t)           # same particles, same places
    assert np.abs(vel_t).max() > 1e-3                     # the trunk's liquid was moving
    assert np.all(vel0 == 0.0) and done["fluid_changed"] == len(vel0)
    # the accelerations of the stopped state were recomputed (the viscous term is gone):
    # the branch's checkpoint differs from the trunk's, and a run stepped from the stopped
    # state by hand agrees with the branch
    with np.load(trunk / "checkpoints" / "checkpoint_00000040.npz") as a, \
            np.load(tmp_path / "B" / "checkpoints" / "checkpoint_00000040.npz") as b:
        assert np.abs(b["fluid_acc"] - a["fluid_acc"]).max() > 1.0        # m/s^2
        np.testing.assert_array_equal(b["fluid_pos"], a["fluid_pos"])
    rows = np.load(tmp_path / "B" / "diagnostics.npz")
    at = list(rows["step"]).index(40)
    assert rows["kinetic_energy"][at] == 0.0          # the diagnostics row of the changed state
    resume_run(tmp_path / "B", progress=False)
    _, vel_end = _fluid(_snapshot(tmp_path / "B", 60))
    _, vel_trunk_end = _fluid(_snapshot(trunk, 60))
    # the liquid accelerates again from rest, but 40 us later it is slower than the trunk
    assert 0 < np.sqrt((vel_end ** 2).sum(1).mean()) < np.sqrt((vel_trunk_end ** 2).sum(1).mean())


def test_remove_mean_velocity_keeps_the_relative_flow(trunk, tmp_path):
    branch_run(trunk, tmp_path / "B", step=40, velocity="remove-mean", end_time=50 * DT)
    _, vel0 = _fluid(_snapshot(tmp_path / "B", 40))
    _, vel_t = _fluid(_snapshot(trunk, 40))
    assert np.linalg.norm(vel_t.mean(axis=0)) > 1e-3      # the trunk's droplet falls
    np.testing.assert_allclose(vel0.mean(axis=0), 0.0, atol=1e-15)
    np.testing.assert_allclose(vel0 - vel0[0], vel_t - vel_t[0], rtol=0, atol=1e-14)
    assert resume_run(tmp_path / "B", progress=False).steps == 50      # the new end time


def test_zero_velocity_below_a_height_stops_only_the_liquid_near_the_solid(trunk, tmp_path):
    height = 4e-4
    done = branch_run(trunk, tmp_path / "B", step=40, velocity="zero-below", below=height,
                      end_time=50 * DT)
    snap = _snapshot(tmp_path / "B", 40)
    pos0, vel0 = _fluid(snap)
    _, vel_t = _fluid(_snapshot(trunk, 40))
    top = snap.positions[np.asarray(snap.fields["kind"]) != 0][:, 1].max()
    near = pos0[:, 1] < top + height
    assert 0 < near.sum() < len(near) and done["fluid_changed"] == near.sum()
    assert np.all(vel0[near] == 0.0)
    np.testing.assert_array_equal(vel0[~near], vel_t[~near])


def test_damping_from_the_branch_point_slows_the_liquid(trunk, tmp_path):
    branch_run(trunk, tmp_path / "free", step=40)
    branch_run(trunk, tmp_path / "damped", step=40, damping_time=1e-5)
    case = load_case(tmp_path / "damped" / "case.toml")
    assert case.relaxation.duration == pytest.approx(60 * DT)      # to the branch's end
    for name in ("free", "damped"):
        resume_run(tmp_path / name, progress=False)
    speed = {name: np.sqrt((_fluid(_snapshot(tmp_path / name, 60))[1] ** 2).sum(1).mean())
             for name in ("free", "damped")}
    # 40 us of -v/tau with tau = 10 us; the lattice start's forces keep driving the
    # liquid, so its speed tends to |a| tau instead of falling as e^(-t/tau): 0.29x here
    assert speed["damped"] < 0.5 * speed["free"], speed


def _acc_at(directory, step):
    with np.load(directory / "checkpoints" / f"checkpoint_{step:08d}.npz") as c:
        return c["fluid_pos"].copy(), c["fluid_acc"].copy(), c["solid_pos"].copy()


@pytest.fixture(scope="module")
def touching(tmp_path_factory):
    """The tiny droplet lowered so that its lower part is within h of the plate."""
    d = _case()
    d["bodies"][0]["centre"] = [0.0, 5e-4, 0.0]
    work = tmp_path_factory.mktemp("touching")
    assert run_case(case_from_dict(d), work / "T", progress=False).steps == 60
    return work / "T"


def test_switching_the_solid_fluid_strength_changes_only_the_liquid_near_the_solid(touching,
                                                                                    tmp_path):
    trunk = touching
    s0 = load_case(trunk / "case.toml").forces.solid_fluid_strength
    for name, s_sf in (("one", s0 + 1e-6), ("two", s0 + 2e-6)):
        done = branch_run(trunk, tmp_path / name, step=40, solid_fluid_strength=s_sf)
        assert done["solid_fluid_strength"] == s_sf and done["trunk_solid_fluid_strength"] == s0
        assert load_case(tmp_path / name / "case.toml").forces.solid_fluid_strength == s_sf
    pos, acc0, solid = _acc_at(trunk, 40)
    _, acc1, _ = _acc_at(tmp_path / "one", 40)
    _, acc2, _ = _acc_at(tmp_path / "two", 40)
    np.testing.assert_array_equal(_acc_at(tmp_path / "one", 40)[0], pos)   # same state
    # Eq. 11's solid-fluid force acts within the support radius h only, and nothing else
    # (densities, pressures, viscosity) depends on s_sf: the liquid farther than h from
    # every solid particle keeps its acceleration (to round-off: the checkpoint's was
    # summed before the re-sort that precedes a checkpoint), that within reach changes
    h = load_case(trunk / "case.toml").resolution.support_radius
    nearest = np.sqrt(((pos[:, None, :] - solid[None, :, :]) ** 2).sum(-1)).min(1)
    far, near = nearest > h * (1 + 1e-9), nearest < 0.9 * h
    assert far.sum() > 10 and near.sum() > 10
    np.testing.assert_allclose(acc1[far], acc0[far], rtol=1e-12, atol=1e-12 * np.abs(acc0).max())
    assert np.abs(acc1[near] - acc0[near]).max() > 1.0                  # m/s^2
    # and the force is linear in s_sf: twice the change of strength, twice the change
    np.testing.assert_allclose(acc2 - acc0, 2.0 * (acc1 - acc0), rtol=1e-9,
                               atol=1e-9 * np.abs(acc2 - acc0).max())
    # the branch runs on with the new strength, which resume reads back from its case
    assert resume_run(tmp_path / "one", progress=False).steps == 60
    assert not np.array_equal(_snapshot(tmp_path / "one", 60).positions,
                              _snapshot(trunk, 60).positions)


def test_a_new_gravity_adds_its_change_to_every_fluid_acceleration(touching, tmp_path):
    g0 = np.asarray(load_case(touching / "case.toml").gravity)
    g1 = g0 + np.array([0.5, -120.0, 0.0])
    done = branch_run(touching, tmp_path / "G", step=40, gravity=g1)
    assert done["gravity"] == list(g1) and done["trunk_gravity"] == list(g0)
    assert np.array_equal(load_case(tmp_path / "G" / "case.toml").gravity, g1)
    pos, acc0, _ = _acc_at(touching, 40)
    pos1, acc1, _ = _acc_at(tmp_path / "G", 40)
    np.testing.assert_array_equal(pos1, pos)
    # the body force is uniform and nothing else depends on it: every fluid particle's
    # acceleration changes by g1 - g0 (to round-off of the re-sort before a checkpoint)
    np.testing.assert_allclose(acc1 - acc0, np.broadcast_to(g1 - g0, acc0.shape),
                               atol=1e-9 * np.abs(acc0).max())
    assert resume_run(tmp_path / "G", progress=False).steps == 60
    with pytest.raises(CaseError, match="needs three finite components"):
        branch_run(touching, tmp_path / "H", gravity=(0.0, float("nan"), 0.0))


def test_a_switched_branch_starts_the_equilibrium_rule_afresh(tmp_path):
    d = _case()
    d["equilibrium"] = {"check_every": 1e-5, "max_rms_speed": 1e3, "max_angle_drift": 1e3,
                        "min_time": 30 * DT}
    result = run_case(case_from_dict(d), tmp_path / "T", progress=False)
    assert 30 <= result.steps < 40              # the loose rule calls it static early
    done = branch_run(tmp_path / "T", tmp_path / "B", end_time=100 * DT,
                      solid_fluid_strength=1e-6)
    assert done["step"] == 20
    # the trunk's checks are dropped and its settling allowance counts from the switch:
    # unswitched, the branch would stop at its first check after 30 DT
    assert json.loads((tmp_path / "B" / "meta.json").read_text())["equilibrium"]["checks"] == []
    case = load_case(tmp_path / "B" / "case.toml")
    assert case.equilibrium.min_time == pytest.approx(done["time"] + 30 * DT)
    steps = resume_run(tmp_path / "B", progress=False).steps
    assert 20 + 30 <= steps < 100
    assert branch_run(tmp_path / "T", tmp_path / "C", end_time=100 * DT)["step"] == 20
    assert resume_run(tmp_path / "C", progress=False).steps < 20 + 30


def test_the_same_solid_fluid_strength_is_an_unchanged_branch(trunk, tmp_path):
    s0 = load_case(trunk / "case.toml").forces.solid_fluid_strength
    branch_run(trunk, tmp_path / "B", step=20, solid_fluid_strength=s0)
    resume_run(tmp_path / "B", progress=False)
    np.testing.assert_array_equal(_snapshot(tmp_path / "B", 60).positions,
                                  _snapshot(trunk, 60).positions)


@pytest.mark.parametrize("kwargs, needle", [
    ({"step": 30}, "no checkpoint at step 30 (there are: 20, 40)"),
    ({"end_time": 30 * DT}, "must be after the checkpoint's time"),
    ({"velocity": "stop"}, "must be one of zero, remove-mean, zero-below"),
    ({"velocity": "zero-below"}, "needs a height 'below'"),
    ({"below": 1e-4}, "needs a height 'below'"),
    ({"velocity": "zero-below", "below": -1e-4}, "--zero-velocity-below -0.0001: the height"),
    ({"damping_time": 0.0}, "--damping-time 0: must be > 0"),
    ({"checkpoint_every": 0}, "--checkpoint-every 0: must be at least 1"),
    ({"solid_fluid_strength": -1e-7}, "--solid-fluid-strength -1e-07: must be a finite"),
    ({"solid_fluid_strength": float("nan")}, "--solid-fluid-strength nan: must be a finite"),
])
def test_bad_branch_requests_are_refused(trunk, tmp_path, kwargs, needle):
    with pytest.raises(CaseError, match=re.escape(needle)):
        branch_run(trunk, tmp_path / "B", **kwargs)
    assert not (tmp_path / "B").exists()


def test_zero_velocity_below_needs_a_solid(tmp_path):
    d = _case()
    d["bodies"] = d["bodies"][:1]
    d["gravity"] = {"magnitude": 0.0}
    run_case(case_from_dict(d), tmp_path / "T", progress=False)
    with pytest.raises(CaseError, match="no solid"):
        branch_run(tmp_path / "T", tmp_path / "B", velocity="zero-below", below=1e-4)
    with pytest.raises(CaseError, match="no solid particles"):
        branch_run(tmp_path / "T", tmp_path / "B", solid_fluid_strength=1e-6)
    assert not (tmp_path / "B").exists()


def test_overwrite_replaces_a_branch_entirely(trunk, tmp_path):
    branch_run(trunk, tmp_path / "B", step=20, velocity="zero")
    resume_run(tmp_path / "B", progress=False)
    branch_run(trunk, tmp_path / "B", step=40, overwrite=True)
    meta = json.loads((tmp_path / "B" / "meta.json").read_text())
    assert meta["status"] == "branched" and "steps" not in meta       # nothing left over
    assert meta["branched_from"]["step"] == 40 and meta["branched_from"]["velocity"] is None
    assert sorted(p.name for p in (tmp_path / "B" / "snapshots").glob("*.vtu")) == [
        "step_00000040.vtu"]


def test_adaptive_time_step_runs_branch_from_any_checkpoint_also_step_0(tmp_path):
    d = _case()
    d["time"] = {"time_step": "auto", "end_time": 1.2e-4}
    d["output"] = {"snapshot_every": 2, "checkpoint_every": 4, "keep_checkpoints": 20}
    trunk = run_case(case_from_dict(d), tmp_path / "T", progress=False)
    assert trunk.status == "finished" and trunk.steps > 8
    last = max(int(p.stem.split("_")[1]) for p in (tmp_path / "T" / "snapshots").glob("*.vtu"))
    # unchanged, from a mid-run checkpoint, to the trunk's end: bitwise the trunk's end
    branch_run(tmp_path / "T", tmp_path / "B", step=4, end_time=1.2e-4)
    assert resume_run(tmp_path / "B", progress=False).steps == trunk.steps
    np.testing.assert_array_equal(_snapshot(tmp_path / "B", last).positions,
                                  _snapshot(tmp_path / "T", last).positions)
    # from the start (the step-0 checkpoint: no time step taken yet), to half the time
    half = 0.5 * trunk.time
    done = branch_run(tmp_path / "T", tmp_path / "C", step=0, end_time=half, velocity="zero")
    assert done["time"] == 0.0
    result = resume_run(tmp_path / "C", progress=False)
    assert result.time == pytest.approx(half, rel=1e-9) and 0 < result.steps < trunk.steps


def test_a_branch_never_overwrites(trunk, tmp_path):
    with pytest.raises(CaseError, match="its own directory"):
        branch_run(trunk, trunk)
    (tmp_path / "B").mkdir()
    (tmp_path / "B" / "keep").write_text("x")
    with pytest.raises(CaseError, match="not empty"):
        branch_run(trunk, tmp_path / "B")
    assert (tmp_path / "B" / "keep").read_text() == "x"


def test_cli_branch_runs_the_branch_and_refuses_in_one_line(tmp_path):
    write_case(tmp_path, _case())
    assert pfsph_cli("run", "case.toml", "-o", "T", "--quiet", cwd=tmp_path).returncode == 0
    proc = pfsph_cli("branch", "T", "-o", "B", "--step", 40, "--zero-velocity",
                     "--damping-time", 1e-5, "--quiet", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert "at step 40" in proc.stdout and "velocity zero" in proc.stdout
    assert "damping time 1e-05 s" in proc.stdout
    meta = json.loads((tmp_path / "B" / "meta.json").read_text())
    assert meta["status"] == "finished" and meta["steps"] == 60
    assert meta["branched_from"]["velocity"] == "zero"
    bad = pfsph_cli("branch", "T", "-o", "C", "--step", 7, cwd=tmp_path)
    assert_one_line_error(bad, "no checkpoint at step 7")
    both = pfsph_cli("branch", "T", "-o", "C", "--zero-velocity", "--remove-mean-velocity",
                     cwd=tmp_path)
    assert both.returncode == 2 and "not allowed with" in both.stderr
