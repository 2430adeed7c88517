"""LAMMPS hand-off: export of any case, ``--engine lammps``, and parity of pfsph's
LAMMPS-compatible mode with LAMMPS (real LAMMPS runs from the PyPI wheels)."""
from __future__ import annotations

import json

import numpy as np
import pytest

from pfsph import cli
from pfsph.case import CaseError, case_from_dict
from pfsph.lammps import engine, export
from pfsph.lammps.parity import parity_case, run_parity
from pfsph.lammps.runner import LammpsNotAvailable
from pfsph.particles import build_particles
from pfsph.run import load_diagnostics, load_snapshot, run_case

import tomli_w


def tiny_case(edit=None):
    """About 250 fluid + 1100 solid particles, 40 steps (LAMMPS-compatible model)."""
    d = parity_case(radius=0.2e-3, steps=40, time_step=5e-7).to_dict()
    if edit is not None:
        edit(d)
    return case_from_dict(d)


def write_case(directory, case_dict):
    path = directory / "case.toml"
    path.write_text(tomli_w.dumps(case_dict))
    return path


# --------------------------------------------------------------------------- parity
@pytest.mark.parametrize("n_procs", [1, 2])
def test_parity_with_lammps(n_procs):
    # identical particles (a settled droplet touching the plate, gravity on), 200
    # steps in both engines; targets of issue 3: positions within 1e-6 dx, densities
    # within 1e-9 relative.  Measured: 4e-14 dx and 1e-14 (rounding: summation order).
    result = run_parity(parity_case(radius=0.3e-3, steps=200), n_procs=n_procs)
    assert [r.step for r in result.rows] == list(range(0, 201, 20))
    worst_pos = max(r.max_position_error for r in result.rows)
    worst_rho = max(max(r.max_fluid_density_error, r.max_solid_density_error)
                    for r in result.rows)
    assert worst_pos < 1e-6, worst_pos
    assert worst_rho < 1e-9, worst_rho
    # the particles did move (measured 1.4 dx at most over the 200 steps): the errors
    # above are of a moving state, not of a frozen one
    assert result.n_fluid > 800 and result.n_solid > 3000
    assert [r.max_displacement for r in result.rows][0] == 0.0
    assert result.rows[-1].max_displacement > 0.5


def test_parity_detects_a_model_difference():
    # the same comparison with pfsph's analytic pair force instead of LAMMPS' table
    # (2000 points, linear in r^2: ~1e-6 relative force error) fails the parity
    # targets within 60 steps (measured 2e-5 dx): the test can see formula differences
    case = parity_case(radius=0.3e-3, steps=60)
    d = case.to_dict()
    d["model"]["pair_force"] = "analytic"
    analytic = case_from_dict(d)
    from pfsph.lammps.parity import settled_particles
    particles = settled_particles(case, steps=100)
    # LAMMPS always uses the table; pfsph here does not
    result = run_parity(analytic, particles, n_procs=1)
    assert max(r.max_position_error for r in result.rows) > 1e-6


# --------------------------------------------------------------------------- export
def test_export_any_case_lists_model_differences(tmp_path):
    default = case_from_dict({
        "bodies": [{"kind": "fluid_sphere", "centre": [0, 3e-4, 0], "radius": 2e-4},
                   {"kind": "solid_plate", "x_range": [-4e-4, 4e-4], "z_range": [-4e-4, 4e-4],
                    "top": 0.0, "thickness": 2e-4}],
        "time": {"time_step": 1e-6, "steps": 10},
        "relaxation": {"duration": 4e-6, "damping_time": 1e-4},
        "domain": {"lower": [-4e-4, -3e-4, -4e-4], "upper": [4e-4, 6e-4, 4e-4],
                   "periodic_x": True, "periodic_z": True},
    })
    deck = export.export_case(default, tmp_path / "deck")
    text = (tmp_path / "deck" / "in.pfsph").read_text()
    commands = [line.split() for line in text.splitlines() if line and not line.startswith("#")]
    assert ["boundary", "p", "m", "p"] in commands
    # relaxation: 4 damped steps with fix viscous (gamma = m / tau), then 6 free ones
    viscous = [c for c in commands if c[:1] == ["fix"] and "viscous" in c]
    assert len(viscous) == 1
    assert float(viscous[0][4]) == pytest.approx(default.resolution.particle_mass / 1e-4)
    runs = [c for c in commands if c[0] == "run"]
    assert runs == [["run", "0", "post", "no"], ["run", "4"], ["run", "6"]]
    assert ["unfix", viscous[0][1]] in commands
    # the default model is not LAMMPS': every difference is named
    # (kernel, density kernel, EOS exponent, analytic pair force, relaxation damping)
    heads = sorted(note.split(":")[0] for note in deck.notes)
    assert heads == sorted(["pressure/viscosity kernel", "density kernel", "EOS exponent",
                            "pair force", "relaxation"]), deck.notes
    assert "wendland_c2" in text and "gamma = 3" in text
    # data file: every particle, ids = pfsph id + 1
    data = (tmp_path / "deck" / "particles.data").read_text()
    assert f"{deck.n_fluid + deck.n_solid} atoms" in data
    # the LAMMPS-compatible case has none
    assert export.model_differences(tiny_case()) == []


def test_export_needs_a_fixed_time_step(tmp_path):
    def to_auto(d):
        d["time"] = {"time_step": "auto", "end_time": 1e-5}
    auto = tiny_case(to_auto)
    with pytest.raises(CaseError, match="LAMMPS needs a fixed time step"):
        export.export_case(auto, tmp_path / "deck")
    assert not (tmp_path / "deck").exists()


def test_cli_export(tmp_path, capsys):
    case_file = write_case(tmp_path, tiny_case().to_dict())
    assert cli.main(["export", "lammps", str(case_file), "-o", str(tmp_path / "d")]) == 0
    assert "in.pfsph" in capsys.readouterr().out
    # the command writes the deck of export_case for the same case, file for file, with
    # every particle of the case in the data file
    deck = export.export_case(tiny_case(), tmp_path / "api")
    names = sorted(p.name for p in (tmp_path / "api").iterdir() if p.is_file())
    assert names == sorted(p.name for p in (tmp_path / "d").iterdir() if p.is_file())
    assert "in.pfsph" in names and "particles.data" in names
    for name in names:
        ours, api = ((tmp_path / d / name).read_text() for d in ("d", "api"))
        if name == "export.json":                # names its own directory
            ours, api = (json.loads(t) for t in (ours, api))
            ours.pop("directory"), api.pop("directory")
        assert ours == api, name
    particles = build_particles(tiny_case())
    data = (tmp_path / "d" / "particles.data").read_text()
    assert f"{particles.n_fluid + particles.n_solid} atoms" in data
    assert (deck.n_fluid, deck.n_solid) == (particles.n_fluid, particles.n_solid)


# --------------------------------------------------------------------------- --engine lammps
def test_run_with_lammps_gives_pfsph_output(tmp_path):
    case = tiny_case()
    case_file = write_case(tmp_path, case.to_dict())
    out = tmp_path / "lmp"
    assert cli.main(["run", str(case_file), "-o", str(out), "--engine", "lammps", "--np", "2",
                     "--quiet"]) == 0
    pf = run_case(case, tmp_path / "pf", progress=False)
    assert pf.status == "finished"
    # the same snapshots, readable by pfsph's own loaders, and agreeing with pfsph
    snap_l, _ = load_snapshot(out)
    snap_p, _ = load_snapshot(tmp_path / "pf")
    assert snap_l.step == snap_p.step == 40
    np.testing.assert_array_equal(snap_l.fields["id"], snap_p.fields["id"])
    np.testing.assert_array_equal(snap_l.fields["kind"], snap_p.fields["kind"])
    dx = case.resolution.lattice_spacing
    assert np.abs(snap_l.positions - snap_p.positions).max() < 1e-6 * dx
    np.testing.assert_allclose(snap_l.fields["density"], snap_p.fields["density"], rtol=1e-9)
    np.testing.assert_allclose(snap_l.fields["pressure"], snap_p.fields["pressure"],
                               rtol=1e-6, atol=1e-6)
    diag = load_diagnostics(out)
    assert list(diag["step"]) == list(range(0, 41, 4))
    assert np.all(diag["kinetic_energy"][1:] > 0)
    # and `pfsph show` draws it
    assert cli.main(["show", str(out), "--png", str(tmp_path / "l.png")]) == 0
    assert (tmp_path / "l.png").stat().st_size > 1000


def test_missing_lammps_is_one_line(tmp_path, monkeypatch, capsys):
    def missing():
        raise LammpsNotAvailable("no 'lmp' executable in /nowhere")
    monkeypatch.setattr(engine, "find_lammps", missing)
    case_file = write_case(tmp_path, tiny_case().to_dict())
    status = cli.main(["run", str(case_file), "-o", str(tmp_path / "o"), "--engine", "lammps"])
    err = capsys.readouterr().err.strip()
    assert status == 3
    assert len(err.splitlines()) == 1 and 'pip install "pfsph[lammps]"' in err
    assert not (tmp_path / "o").exists()


def test_export_writes_the_last_step_when_off_the_dump_cadence(tmp_path):
    def ten_steps(d):
        d["time"]["steps"] = 10
        d["output"]["snapshot_every"] = 4
    export.export_case(tiny_case(ten_steps), tmp_path / "deck")
    text = (tmp_path / "deck" / "in.pfsph").read_text()
    assert "write_dump      all custom dumps/dump.10.txt" in text
    export.export_case(tiny_case(), tmp_path / "deck2")        # 40 steps, every 4
    assert "write_dump" not in (tmp_path / "deck2" / "in.pfsph").read_text()
