"""The rough-surface studies (pfsph.studies.rough): case set-up (placement over a pit
or a block, contact or dropped), the parameters read from stored calibrations, and
the pipeline case -> sweep -> measurement -> stored result -> figures on a tiny run."""
from __future__ import annotations

import json
import math

import numpy as np
import pytest

from pfsph.case import CaseError, load_case
from pfsph.io.vtk import read_snapshot
from pfsph.measure.wetting import NO_CONTACT
from pfsph.particles import build_particles
from pfsph.rough import PAPER_SURFACES, RoughSurface, hemiwicking_angle
from pfsph.run import list_snapshots
from pfsph.studies import rough, rough_figures, rough_tables

DX = 5e-5


@pytest.mark.parametrize("over", ["block", "pit"])
def test_droplet_is_centred_over_a_block_or_a_pit_and_released_two_spacings_above(over):
    case = rough.rough_case("dual_rectangular_fine", 0.0, radius=0.3e-3,
                            over=over, plate_half_width=6e-4)
    ps = build_particles(case)
    geo = case.bodies[1].rough_surface()
    centre = ps.fluid_positions.mean(axis=0)
    below = geo.surface(centre[0], centre[2])
    assert np.isclose(below, 0.0 if over == "block" else -2e-4)
    # the droplet's lowest particles are 2 dx above the top of the roughness (a pit
    # centre lies between lattice columns: no particle right under it, up to 3 dx)
    gap = ps.fluid_positions[:, 1].min() - ps.solid_positions[:, 1].max()
    assert np.isclose(gap, 2 * DX) if over == "block" else 2 * DX - 1e-12 <= gap <= 3 * DX + 1e-12
    assert case.bodies[1].pattern == "dual_rectangular"


def test_dropped_droplet_starts_at_the_drop_height_and_runs_longer():
    placed = rough.rough_case("dual_rectangular_fine", 0.0, radius=0.7e-3)
    dropped = rough.rough_case("dual_rectangular_fine", 0.0, radius=0.7e-3, placement="dropped")
    assert dropped.bodies[0].centre[1] == pytest.approx(rough.DROP_HEIGHT)
    fall = np.sqrt(2 * (rough.DROP_HEIGHT - 0.7e-3) / 9.81) - np.sqrt(2 * 2 * DX / 9.81)
    assert dropped.equilibrium.min_time == pytest.approx(placed.equilibrium.min_time + fall)
    assert dropped.time.end_time == pytest.approx(placed.time.end_time + fall)
    with pytest.raises(ValueError, match="drop_height"):
        rough.rough_case("dual_rectangular_fine", 0.0, radius=1.72e-3, placement="dropped")
    with pytest.raises(ValueError, match="over"):
        rough.rough_case("dual_rectangular_fine", 0.0, over="edge")


def test_slow_placement_touches_the_roughness_while_still_damped():
    placed = rough.rough_case("dual_rectangular_fine", 0.0, radius=0.7e-3)
    slow = rough.rough_case("dual_rectangular_fine", 0.0, radius=0.7e-3, placement="slow")
    # the same start 2 dx above the tops ...
    assert slow.bodies[0].centre == placed.bodies[0].centre
    # ... but the damping lasts the whole approach and the free run follows it
    relax = slow.relaxation
    assert relax.duration == rough.SLOW_APPROACH > placed.relaxation.duration
    assert relax.tau(0.0) == pytest.approx(1e-5) and relax.final_damping_time == rough.SLOW_FINAL_DAMPING
    assert slow.equilibrium.min_time > rough.SLOW_APPROACH
    assert slow.time.end_time > slow.equilibrium.min_time
    # the damped sink speed is at most g tau(t): the gap of 2 dx closes within the
    # ramp, not in its first half (no fast early contact), and the damping then lasts
    # at least 10 ms more, through the collapse from sphere to cap
    t = np.linspace(0.0, relax.duration, 20001)
    sunk = np.concatenate([[0.0], np.cumsum(np.diff(t) * 9.81 * np.array([relax.tau(x) for x in t[1:]]))])
    contact = t[np.searchsorted(sunk, 2 * DX)]
    assert 0.5 * rough.SLOW_RAMP < contact < rough.SLOW_RAMP
    assert relax.duration - contact > 0.01 and relax.ramp_time == rough.SLOW_RAMP
    with pytest.raises(ValueError, match="slow"):
        rough.rough_case("dual_rectangular_fine", 0.0, placement="gently")


def test_slow_table1_droplet_meets_the_plate_as_the_slow_rough_droplets_do():
    # a calibration for the slow rough studies must bring its smooth-plate droplet in
    # on the same damping schedule, from the same 2 dx gap
    from pfsph.studies.table1 import sessile_case
    released = sessile_case(4.6e-7, 2)
    slow = sessile_case(4.6e-7, 2, placement="slow")
    rough_slow = rough.rough_case("dual_rectangular_fine", 4.6e-7, placement="slow")
    assert slow.bodies[0].centre == released.bodies[0].centre == rough_slow.bodies[0].centre
    for t in np.linspace(0.0, 0.05, 51):
        assert slow.relaxation.tau(t) == rough_slow.relaxation.tau(t)
    assert slow.relaxation.duration == rough.SLOW_APPROACH > released.relaxation.duration
    # the free run and the earliest equilibrium check count from the end of the damping
    assert slow.time.end_time == pytest.approx(rough.SLOW_APPROACH + released.time.end_time)
    assert slow.equilibrium.min_time == pytest.approx(rough.SLOW_APPROACH
                                                       + released.equilibrium.min_time)
    assert slow.name.endswith("_slow") and not released.name.endswith("_slow")
    with pytest.raises(CaseError, match="placement = 'dropped'"):
        sessile_case(4.6e-7, 2, placement="dropped")


def test_a_slow_calibration_is_named_in_the_rough_tables(tmp_path):
    rows = [{"solid_fluid_strength": s, "theta": t} for s, t in
            ((1e-6, 123.5), (1.2e-6, 120.0), (2.849e-6, 95.0), (3.6e-6, 80.0))]
    _store(tmp_path, "t1", {"lattice_spacing": DX, "fluid_fluid_strength": 5.3e-6, "rows": rows})
    _store(tmp_path, "t1slow", {"lattice_spacing": DX, "fluid_fluid_strength": 5.3e-6,
                                "rows": rows, "placement": "slow"})
    released = rough.calibrated_parameters(tmp_path, "t1")
    slow = rough.calibrated_parameters(tmp_path, "t1slow")
    assert released["calibration_placement"] == "contact"
    assert slow["calibration_placement"] == "slow"
    assert slow["hydrophobic"]["solid_fluid_strength"] == pytest.approx(1e-6 + 0.8 / 3.5 * 2e-7)
    line = rough_tables._strengths_line({"parameters": slow})
    assert "from t1slow" in line and "brought in damped (slow)" in line
    assert "damped" not in rough_tables._strengths_line({"parameters": released})
    # the command line says how each strength was found
    from pfsph.studies.cli import _how_calibrated
    assert _how_calibrated(slow["hydrophilic"], rough.TARGET_PHILIC) == ", interpolated"
    assert _how_calibrated({"verified": True, "theta": 84.1}, rough.TARGET_PHILIC) == ""
    _store(tmp_path, "t1short", {"lattice_spacing": DX, "fluid_fluid_strength": 5.3e-6,
                                 "rows": rows[:3], "placement": "slow"})
    short = rough.calibrated_parameters(tmp_path, "t1short")["hydrophilic"]
    assert short["solid_fluid_strength"] == 2.849e-6
    assert "84.7 deg lies outside the stored curve" in _how_calibrated(short, rough.TARGET_PHILIC)


def test_verifying_a_slow_calibration_brings_its_droplet_in_slowly(tmp_path, monkeypatch):
    from pfsph import cli
    from pfsph.studies import table1
    rows = [{"solid_fluid_strength": s, "theta": t} for s, t in ((1e-6, 123.5), (1.2e-6, 120.0))]
    _store(tmp_path, "t1slow", {"lattice_spacing": DX, "fluid_fluid_strength": 5.3e-6,
                                "rows": rows, "placement": "slow"})
    seen = {}

    def fake_study(out, **kw):
        seen.update(kw)
        return {"rows": [{"theta": 122.9, "solid_fluid_strength": kw["strengths"][0]}]}
    monkeypatch.setattr(table1, "run_study", fake_study)
    cli.main(["calibrate", "contact-angle", "--target", "122.7", "--from", "t1slow",
              "--results", str(tmp_path), "-o", str(tmp_path / "out")])
    assert seen["placement"] == "slow" and seen["name"] == "contact_angle_122.7deg_t1slow"
    assert seen["strengths"][0] == pytest.approx(1e-6 + 0.8 / 3.5 * 2e-7)


def _curved_angle(s):
    """A smooth, monotone, curved theta_0(s_sf) (degrees) standing in for the droplet."""
    return 140.0 - 9e6 * s - 1.2e12 * s ** 2


def _fake_verification(seen):
    def fake_study(out, **kw):
        seen.append(kw)
        s = kw["strengths"][0]
        return {"lattice_spacing": kw["lattice_spacing"], "placement": kw["placement"],
                "fluid_fluid_strength": kw["fluid_fluid_strength"],
                "model": {"kernel": kw.get("kernel"), "density_kernel": kw.get("density_kernel")},
                "eos_exponent": kw.get("material", {}).get("eos_exponent"),
                "gaps_in_spacings": list(kw["gaps"]),
                "rows": [{"theta": _curved_angle(s), "solid_fluid_strength": s}]}
    return fake_study


def _curved_table1(tmp_path, name="t1c", **extra):
    rows = [{"solid_fluid_strength": s, "theta": _curved_angle(s)} for s in (1e-6, 2e-6, 4e-6)]
    _store(tmp_path, name, {"lattice_spacing": DX, "fluid_fluid_strength": 5.3e-6, "rows": rows,
                            "placement": "slow", "eos_exponent": 3.0,
                            "model": {"kernel": "wendland_c2", "density_kernel": "wendland_c2"},
                            **extra})


def test_contact_angle_calibration_iterates_to_the_target(tmp_path, monkeypatch):
    from pfsph import cli
    from pfsph.studies import table1
    _curved_table1(tmp_path)
    seen = []
    monkeypatch.setattr(table1, "run_study", _fake_verification(seen))
    argv = ["calibrate", "contact-angle", "--target", "122.7", "--from", "t1c", "--results",
            str(tmp_path), "-o", str(tmp_path / "out"), "--quiet"]
    assert cli.main(argv + ["--iterations", "6", "--tolerance", "0.05"]) == 0
    # the root of 140 - 9e6 s - 1.2e12 s^2 = 122.7
    root = (-9e6 + math.sqrt(81e12 + 4 * 1.2e12 * 17.3)) / (2 * 1.2e12)
    strengths = [kw["strengths"][0] for kw in seen]
    # linear interpolation between 1e-6 and 2e-6 falls short on a curve that bends down;
    # each step then interpolates between the measured points that bracket the target
    assert strengths[0] == pytest.approx(1e-6 + (_curved_angle(1e-6) - 122.7)
                                         / (_curved_angle(1e-6) - _curved_angle(2e-6)) * 1e-6)
    assert 2 <= len(strengths) <= 6
    assert abs(strengths[-1] - root) < abs(strengths[0] - root) / 10
    assert abs(_curved_angle(strengths[-1]) - 122.7) <= 0.05
    assert seen[0]["kernel"] == "wendland_c2" and seen[0]["material"] == {"eos_exponent": 3.0}
    stored = json.loads((tmp_path / "contact_angle_122.7deg_t1c.json").read_text())
    assert [p[0] for p in stored["calibration_history"]] == strengths
    # the rough studies take the verified strength nearest the target (here the last)
    phobic = rough.calibrated_parameters(tmp_path, "t1c")["hydrophobic"]
    assert phobic["verified"] and phobic["solid_fluid_strength"] == strengths[-1]
    # a second call finds the stored run within tolerance and runs nothing
    seen.clear()
    assert cli.main(argv + ["--tolerance", "0.05"]) == 0 and seen == []


def test_contact_angle_calibration_goes_on_from_a_stored_run(tmp_path, monkeypatch, capsys):
    from pfsph import cli
    from pfsph.studies import table1
    _curved_table1(tmp_path)
    seen = []
    monkeypatch.setattr(table1, "run_study", _fake_verification(seen))
    argv = ["calibrate", "contact-angle", "--target", "100", "--from", "t1c", "--results",
            str(tmp_path), "-o", str(tmp_path / "out"), "--quiet", "--tolerance", "0.01"]
    assert cli.main(argv) == 0                       # one run (the default), not converged
    assert "not converged" in capsys.readouterr().out
    first = seen[0]["strengths"][0]
    assert cli.main(argv) == 0
    second = seen[1]["strengths"][0]
    # the first run's point joined the curve: the bracket is now (first, 4e-6)
    t_first = _curved_angle(first)
    assert t_first > 100
    assert second == pytest.approx(first + (t_first - 100) / (t_first - _curved_angle(4e-6))
                                   * (4e-6 - first))
    stored = json.loads((tmp_path / "contact_angle_100deg_t1c.json").read_text())
    assert [p[0] for p in stored["calibration_history"]] == [first, second]
    # a stored run made at another lattice spacing does not join the curve
    _curved_table1(tmp_path, lattice_spacing=DX / 2)
    assert cli.main(argv) == 0
    assert seen[2]["strengths"][0] == pytest.approx(first)
    assert seen[2]["lattice_spacing"] == DX / 2


def test_contact_angle_calibration_verifies_at_the_curves_gaps(tmp_path, monkeypatch, capsys):
    """A curve of five-height means is verified with five heights (theta_0 of Eq. 21),
    unless --gaps says otherwise; runs at other gaps do not join the curve."""
    from pfsph import cli
    from pfsph.studies import table1
    _curved_table1(tmp_path, name="t1five", gaps_in_spacings=[1, 2, 3, 4, 5])
    seen = []
    monkeypatch.setattr(table1, "run_study", _fake_verification(seen))
    argv = ["calibrate", "contact-angle", "--target", "100", "--from", "t1five", "--results",
            str(tmp_path), "-o", str(tmp_path / "out"), "--quiet", "--tolerance", "0.01"]
    assert cli.main(argv) == 0
    assert seen[0]["gaps"] == (1, 2, 3, 4, 5)
    stored = json.loads((tmp_path / "contact_angle_100deg_t1five.json").read_text())
    assert stored["gaps_in_spacings"] == [1, 2, 3, 4, 5]
    # the same call goes on from that run; one at 2 dx only starts afresh
    assert cli.main(argv) == 0 and seen[1]["strengths"][0] != seen[0]["strengths"][0]
    assert cli.main(argv + ["--gaps", "2"]) == 0
    assert seen[2]["gaps"] == (2,) and seen[2]["strengths"][0] == pytest.approx(seen[0]["strengths"][0])
    assert cli.main(argv + ["--gaps", "2", "2"]) == 2
    assert "--gaps must be distinct" in capsys.readouterr().err


def test_contact_angle_calibration_checks_its_options(tmp_path, capsys):
    from pfsph import cli
    _curved_table1(tmp_path)
    for extra in (["--iterations", "0"], ["--tolerance", "0"]):
        assert cli.main(["calibrate", "contact-angle", "--target", "100", "--from", "t1c",
                         "--results", str(tmp_path)] + extra) == 2
        assert "--iterations must be >= 1" in capsys.readouterr().err


def test_slow_rows_are_compared_with_the_papers_contact_rows(monkeypatch):
    monkeypatch.setattr(rough, "_run", lambda name, cases, *a, **k: (
        {key: {"status": "failed"} for key in cases}, 0.0))
    monkeypatch.setattr(rough, "store_result", lambda name, payload, d: f"{d}/{name}.json")
    params = {"fluid_fluid_strength": 5.3e-6, "surface_tension": 0.075,
              "hydrophobic": {"solid_fluid_strength": 1e-7, "theta": 122.7, "verified": True}}
    out = rough.run_table4("unused", radii_mm=(1.4,), placements=("slow",), positions=("pit",),
                           params=params, results_dir="/nonexistent")
    (row,) = out["rows"]
    assert row["placement"] == "slow" and row["paper_state"] == rough.PAPER_TABLE4[(1.4, "contact", "pit")][2]


def test_every_paper_surface_has_table_ii_values():
    assert set(rough.PAPER_TABLE2) == set(PAPER_SURFACES) == set(rough.SURFACES)
    assert all(len(rough.PAPER_TABLE3["theta_x"][g]) == len(rough.PAPER_TABLE3["radii_mm"])
               for g in rough.GRADES)


def test_paper_table2_states_follow_the_papers_text():
    # the paper's text (Sec. V A: "All droplets on hydrophobic rectangular surfaces are in
    # a Cassie state"; the fine dual-rectangular droplet Cassie at ~151 deg, "the droplets
    # on medium- and coarse-roughness surfaces are in the Wenzel state"; Sec. V B: fine
    # sinusoidal Cassie, medium sinusoidal Cassie-Wenzel, "coarse sinusoidal and
    # dual-sinusoidal surfaces" Wenzel, read as every dual-sinusoidal one; Sec. VI:
    # "Wenzel droplets form on all considered microscopically hydrophilic surfaces")
    C, W, CW = "Cassie", "Wenzel", "Cassie-Wenzel"
    phobic = {("rectangular", g): C for g in rough.GRADES}
    phobic |= {("dual_rectangular", "fine"): C, ("dual_rectangular", "medium"): W,
               ("dual_rectangular", "coarse"): W, ("sinusoidal", "fine"): C,
               ("sinusoidal", "medium"): CW, ("sinusoidal", "coarse"): W}
    phobic |= {("dual_sinusoidal", g): W for g in rough.GRADES}
    for (kind, grade), state in phobic.items():
        (_, _, ours_phobic), (_, _, ours_philic) = rough.PAPER_TABLE2[f"{kind}_{grade}"]
        assert (ours_phobic, ours_philic) == (state, W), (kind, grade)
    assert len(phobic) == len(rough.PAPER_TABLE2)


def test_paper_table3_laplace_pressures_are_two_sigma_over_req():
    # the paper's Delta P column is Eq. 31, 2 sigma / R_eq, with its sigma = 72.75 mN/m
    # (test_rough.py: the same sigma gives its p_c), computed from the printed R_eq: all
    # ten agree within 0.05 % (the worst 269.33 against 269.44 Pa at 0.54 mm)
    t3 = rough.PAPER_TABLE3
    for req, dp in zip(t3["req_mm"], t3["delta_p"]):
        assert dp == pytest.approx(2 * 0.07275 / (req * 1e-3), rel=1e-3)
    # R_eq and Delta P rise and fall with R0 as a cap's must
    assert list(t3["req_mm"]) == sorted(t3["req_mm"])
    assert list(t3["delta_p"]) == sorted(t3["delta_p"], reverse=True)


def _store(tmp_path, name, payload):
    (tmp_path / f"{name}.json").write_text(json.dumps(payload))


def _calibration(tmp_path, name="t1", surface_tension=True, solid_density=None):
    """A stored Table I study ``name`` (in ``solid_density`` mode when given; and, unless
    told, a surface-tension calibration at its s_ff) in ``tmp_path``."""
    rows = [{"solid_fluid_strength": s, "theta": t} for s, t in ((0.0, 170.0), (3e-6, 80.0))]
    study = {"lattice_spacing": DX, "fluid_fluid_strength": 5.3e-6, "rows": rows}
    if solid_density is not None:
        study["model"] = {"solid_density": solid_density}
    _store(tmp_path, name, study)
    if surface_tension:
        _store(tmp_path, "surface_tension_calibration_1",
               {"fluid_fluid_strength": 5.3e-6, "sigma": 0.075})


def test_calibrated_parameters_interpolate_or_take_the_verified_runs(tmp_path):
    rows = [{"solid_fluid_strength": s, "theta": t} for s, t in
            ((0.0, 131.0), (1e-6, 110.0), (2e-6, 80.0))]
    _store(tmp_path, "t1", {"lattice_spacing": DX, "fluid_fluid_strength": 5.3e-6, "rows": rows})
    _store(tmp_path, "surface_tension_calibration_1", {"fluid_fluid_strength": 5.3e-6, "sigma": 0.075})
    p = rough.calibrated_parameters(tmp_path, "t1")
    assert p["surface_tension"] == 0.075 and p["surface_tension_route"] == "young_laplace"
    # an energy-route (film) calibration at another s_ff is not taken; at this one it wins
    _store(tmp_path, "surface_tension_film_calibration_1", {"fluid_fluid_strength": 4e-6, "sigma": 0.07})
    assert rough.calibrated_parameters(tmp_path, "t1")["surface_tension"] == 0.075
    _store(tmp_path, "surface_tension_film_calibration_2", {"fluid_fluid_strength": 5.3e-6, "sigma": 0.072})
    p = rough.calibrated_parameters(tmp_path, "t1")
    assert p["surface_tension"] == 0.072 and p["surface_tension_route"] == "energy"
    # 122.7 deg lies between 131 (0) and 110 (1e-6): linear interpolation
    assert p["hydrophobic"]["solid_fluid_strength"] == pytest.approx((131 - 122.7) / 21 * 1e-6)
    assert p["hydrophilic"]["solid_fluid_strength"] == pytest.approx(1e-6 + (110 - 84.7) / 30 * 1e-6)
    assert not p["hydrophobic"]["verified"]
    _store(tmp_path, "contact_angle_84.7deg_t1",
           {"rows": [{"solid_fluid_strength": 1.9e-6, "theta": 85.3}]})
    p = rough.calibrated_parameters(tmp_path, "t1")
    assert p["hydrophilic"] == {"solid_fluid_strength": 1.9e-6, "theta": 85.3, "verified": True}
    # of an iterated calibration's runs the one nearest the target, not the last
    _store(tmp_path, "contact_angle_122.7deg_t1",
           {"rows": [{"solid_fluid_strength": 1.2e-6, "theta": 120.9}],
            "calibration_history": [[1.0e-6, 123.1], [1.2e-6, 120.9]]})
    assert rough.calibrated_parameters(tmp_path, "t1")["hydrophobic"] == {
        "solid_fluid_strength": 1.0e-6, "theta": 123.1, "verified": True}
    with pytest.raises(FileNotFoundError, match="study table1"):
        rough.calibrated_parameters(tmp_path, "missing")
    # the solid density mode comes with the calibration (summation when not recorded)
    assert p["solid_density"] == "summation"
    _store(tmp_path, "t1ref", {"lattice_spacing": DX, "fluid_fluid_strength": 5.3e-6, "rows": rows,
                               "model": {"solid_density": "reference"}})
    assert rough.calibrated_parameters(tmp_path, "t1ref")["solid_density"] == "reference"
    # a target outside the measured curve takes its nearest end, with that end's
    # measured angle (Eq. 30's p_c uses it), not the target's
    _store(tmp_path, "t1short", {"lattice_spacing": DX, "fluid_fluid_strength": 5.3e-6,
                                 "rows": [{"solid_fluid_strength": 4.6e-7, "theta": 124.9}]})
    p = rough.calibrated_parameters(tmp_path, "t1short")
    assert p["hydrophobic"] == {"solid_fluid_strength": 4.6e-7, "theta": 124.9, "verified": False}
    assert p["hydrophilic"]["theta"] == 124.9


@pytest.mark.parametrize("study", ["tanner", "threshold"])
def test_summation_only_studies_refuse_a_reference_calibration(study, tmp_path, capsys):
    from pfsph.cli import main
    _calibration(tmp_path, "t1ref", surface_tension=False, solid_density="reference")
    assert main(["study", study, "--results", str(tmp_path), "-o", str(tmp_path / "o"),
                 "--calibration", "t1ref"]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "solid_density = reference" in err
    assert not (tmp_path / "o").exists()


def test_cox_voinov_takes_a_reference_calibration_but_needs_its_surface_tension(tmp_path, capsys):
    # the pool runs with the calibration's solid density (test_cox_voinov); Ca = mu v /
    # sigma, so a calibration without sigma is refused in one line before any run
    from pfsph.cli import main
    _calibration(tmp_path, "t1ref", surface_tension=False, solid_density="reference")
    assert main(["study", "cox-voinov", "--results", str(tmp_path), "-o", str(tmp_path / "o"),
                 "--calibration", "t1ref"]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "no surface tension" in err and "solid_density" not in err
    assert not (tmp_path / "o").exists()



def test_resolution_study_refuses_a_non_positive_sound_speed(tmp_path, capsys):
    from pfsph.cli import main
    _calibration(tmp_path, "t1ref", surface_tension=False, solid_density="reference")
    assert main(["study", "resolution", "--results", str(tmp_path), "-o", str(tmp_path / "o"),
                 "--calibration", "t1ref", "--sound-speed", "0"]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "--sound-speed 0" in err and "positive" in err
    assert not (tmp_path / "o").exists()

def test_table2_pipeline_on_a_tiny_run(tmp_path):
    params = {"fluid_fluid_strength": 7e-6, "surface_tension": 0.072, "lattice_spacing": 1e-4,
              "hydrophobic": {"solid_fluid_strength": 0.0, "theta": 122.7, "verified": False},
              "hydrophilic": {"solid_fluid_strength": 2e-6, "theta": 84.7, "verified": False}}
    result = rough.run_table2(tmp_path / "runs", surfaces=("rectangular_coarse",),
                              wettabilities=("hydrophobic",), params=params, lattice_spacing=1e-4,
                              progress=False, results_dir=tmp_path, end_time=2e-5,
                              plate_half_width=1.2e-3)
    (row,) = result["rows"]
    assert row["status"] == "finished"
    # 2e-5 s after release the droplet still hangs 2 dx above the bars
    assert row["state"] == NO_CONTACT
    assert row["roughness_ratio"] == pytest.approx(RoughSurface(**PAPER_SURFACES["rectangular_coarse"])
                                                   .roughness_ratio(0.8e-3))
    stored = json.loads((tmp_path / "table2.json").read_text())
    assert stored["summary"]["finished"] == 1 and stored["rows"][0]["paper_theta_x"] == 130.3
    text = rough_tables.format_table2(result)
    assert "rectangular_coarse" in text and "130.3" in text
    assert "angles within 5 deg: 0 of 2 (0 droplets with both)" in text
    one = {**result, "summary": {**result["summary"], "droplets_both_within_5deg": 1}}
    assert "(1 droplet with both)" in rough_tables.format_table2(one)
    assert "s_sf = 0 N (hydrophobic), 2e-06 N (hydrophilic)" in text and "NOT calibrated" not in text
    # a calibration made in another solid-density mode is flagged in the heading
    mixed = {**result, "solid_density": "reference"}
    assert "NOT calibrated for this study's reference mode" in rough_tables.format_table2(mixed)
    # the droplet hangs in the middle of the 2.4 mm plate: no edge flag, until it has one
    assert row["edge_clearance"] > 1e-4 and row["reaches_solid_edge"] is False
    assert rough_tables.EDGE_NOTE not in text
    edged = {**result, "rows": [{**row, "reaches_solid_edge": True}]}
    edged_text = rough_tables.format_table2(edged)
    assert rough_tables.EDGE_NOTE in edged_text
    # theta_0 = 122.7 deg is above the bars' hemiwicking angle, 67.4 deg: the run to the
    # end is flagged as wicking the continuum forbids; the same run at 50 deg is not
    row_line = [ln for ln in edged_text.splitlines() if "rectangular_coarse" in ln][0]
    assert f"{hemiwicking_angle(RoughSurface(**PAPER_SURFACES['rectangular_coarse'])):5.1f}" in row_line
    assert rough_tables.WICK_NOTE in edged_text and rough_tables.WICK_NOTE not in text
    wetting = {**edged, "parameters": {**params, "hydrophobic": {**params["hydrophobic"], "theta": 50.0}}}
    assert rough_tables.WICK_NOTE not in rough_tables.format_table2(wetting)
    assert row_line.endswith(" *")
    # epsilon = |theta_x - theta_z| (Eq. 22) beside the paper's |130.3 - 125.5| = 4.8
    assert row["epsilon"] == pytest.approx(abs(row["theta_x"] - row["theta_z"]), abs=1e-9)
    assert f"{row['epsilon']:4.1f}   4.8" in row_line
    assert rough_figures.plot_fig12(result, tmp_path / "f12.png").stat().st_size > 10_000
    assert rough_figures.plot_fig13(result, tmp_path / "f13.png").stat().st_size > 5_000


def test_table3_pipeline_on_a_tiny_run(tmp_path):
    # one Table III droplet, 2e-5 s after release (still hanging above the blocks): the
    # row carries Eq. 30's p_c of its grade, Eq. 31's Delta P of its measured R_eq and
    # the paper's angles of its radius; stored, summarised and printed
    params = {"fluid_fluid_strength": 7e-6, "surface_tension": 0.072, "lattice_spacing": 1e-4,
              "hydrophobic": {"solid_fluid_strength": 0.0, "theta": 122.7, "verified": False},
              "hydrophilic": {"solid_fluid_strength": 2e-6, "theta": 84.7, "verified": False}}
    result = rough.run_table3(tmp_path / "runs", grades=("medium",), radii_mm=(0.5,),
                              params=params, lattice_spacing=1e-4, progress=False,
                              results_dir=tmp_path, end_time=2e-5, plate_half_width=1.2e-3)
    (row,) = result["rows"]
    assert row["status"] == "finished" and row["state"] == NO_CONTACT
    l, d = 2e-4, 2.5e-4                                   # medium: SPEC.md S5
    f = l**2 / (l + d) ** 2
    assert row["critical_pressure"] == pytest.approx(
        -0.072 * f * math.cos(math.radians(122.7)) / ((1 - f) * l / 4), rel=1e-12)
    # R_eq from sum m / rho: on this coarse lattice (dx = R0 / 5) 9 % above R0; exactly
    # the mean over the snapshots of the last ms (here all of them) of the radius of
    # the sphere of the fluid's SPH volume
    assert row["equivalent_radius"] == pytest.approx(0.5e-3, rel=0.12)
    (run_dir,) = {p.parent for p in (tmp_path / "runs").rglob("case.toml")}
    mass = load_case(run_dir / "case.toml").resolution.particle_mass
    radii = []
    for path in list_snapshots(run_dir):
        snap = read_snapshot(path)
        volume = np.sum(mass / snap.fields["density"][snap.fields["kind"] == 0])
        radii.append((3 * volume / (4 * math.pi)) ** (1 / 3))
    assert row["n_stray"] == 0 and len(radii) > 1
    assert row["equivalent_radius"] == pytest.approx(np.mean(radii), rel=1e-9)
    assert row["laplace_pressure"] == pytest.approx(2 * 0.072 / row["equivalent_radius"], rel=1e-12)
    assert (row["paper_theta_x"], row["paper_theta_z"]) == (123.4, 124.1)
    assert row["paper_equivalent_radius"] == pytest.approx(0.44e-3)
    stored = json.loads((tmp_path / "table3.json").read_text())
    assert stored["rows"][0]["critical_pressure"] == row["critical_pressure"]
    # Delta P = 265 Pa > p_c + 30 = 222 Pa: one droplet above the band, not Wenzel
    assert stored["summary"]["above_band"] == 1 and stored["summary"]["above_band_wenzel"] == 0
    text = rough_tables.format_table3(result)
    line = [ln for ln in text.splitlines() if ln.strip().startswith("medium")][0]
    assert f"{row['critical_pressure']:6.1f}" in line and "123.4" in line
    # beside ours the paper's Delta P of R0 = 0.5 mm, p_c of the medium grade and its
    # state (R_eq = 0.44 mm <= 0.64 mm: Wenzel, SPEC.md S5)
    assert f"{row['laplace_pressure']:6.1f} (330.7)" in line and "(193.5)" in line
    assert line.rstrip().endswith("Wenzel") and f"{NO_CONTACT:13s}" in line
    assert "Delta P > p_c + 30 Pa: 0 of 1 Wenzel" in text
    assert f"wall time of the stored runs {row['wall_time']:.0f} s" in text
    # Fig. 17-18: one panel (one grade) with our p_c and the paper's (193.49 Pa), our
    # droplet at (R_eq, Delta P) and the paper's ten droplets
    (ax,) = rough_figures.transition_figure(result).axes
    ys = [tuple(ln.get_ydata()) for ln in ax.lines]
    assert (row["critical_pressure"],) * 2 in ys and (193.49, 193.49) in ys
    points = {(round(float(ln.get_xdata()[0]), 6), round(float(ln.get_ydata()[0]), 6))
              for ln in ax.lines if len(ln.get_xdata()) == 1}
    assert (round(row["equivalent_radius"] * 1e3, 6), round(row["laplace_pressure"], 6)) in points
    assert {(0.44, 330.68), (1.5, 97.0)} <= points and len(points) == 11


def test_tanner_fit_recovers_a_known_exponent():
    from pfsph.studies.tanner import fit_tanner
    t = np.linspace(0, 0.04, 161)
    h = 1e-3 * np.maximum(t, 1e-4) ** (-2 * 0.3 / 3) * 0.02 ** (2 * 0.3 / 3)
    h[t > 0.03] = h[np.argmax(t > 0.03)]          # the droplet stops spreading
    fit = fit_tanner(t, h, window=(1e-3, 0.03))
    assert fit["n"] == pytest.approx(0.3, abs=1e-9)
    noisy = h * (1 + 0.002 * np.random.default_rng(1).standard_normal(len(h)))
    assert fit_tanner(t, noisy)["n"] == pytest.approx(0.3, abs=0.02)
    with pytest.raises(ValueError, match="did not spread"):
        fit_tanner(t, np.ones_like(t))


def test_tanner_two_stage_pipeline_on_a_tiny_droplet(tmp_path):
    """Stage 2 starts from stage 1's last snapshot, with the new s_sf; the heights
    are measured on every stage-2 snapshot."""
    from pfsph.studies import tanner
    params = {"fluid_fluid_strength": 7e-6, "surface_tension": 0.072, "lattice_spacing": 1e-4,
              "hydrophobic": {"solid_fluid_strength": 0.0, "theta": 122.7, "verified": False},
              "hydrophilic": {"solid_fluid_strength": 2e-6, "theta": 84.7, "verified": False}}
    with pytest.raises(ValueError, match="fit window|did not spread"):   # 0.2 ms: too short to fit
        tanner.run_study(tmp_path / "t", params=params, radius=0.4e-3, lattice_spacing=1e-4,
                         duration=2e-4, progress=False, results_dir=tmp_path,
                         stage1_options={"end_time": 3e-4, "min_time": 0.0})
    stage2 = load_case(tmp_path / "t" / "stage2" / "runs" / "spread" / "case.toml")
    assert stage2.forces.solid_fluid_strength == pytest.approx(6e-6)     # 3e-6 x 7 / 3.5
    assert stage2.initial_snapshot.startswith(str((tmp_path / "t" / "stage1").resolve()))
    hist = tanner.height_history(tmp_path / "t" / "stage2" / "runs" / "spread")
    assert len(hist["time"]) >= 2 and hist["time"][0] == 0.0
    assert all(0.5e-3 < h < 1.0e-3 for h in hist["height"])     # ~2 R0, not yet spread


def test_report_renders_a_stored_rough_study(tmp_path):
    from pfsph.studies.report import write_report
    rows = [{"surface": "dual_rectangular_fine", "wettability": "hydrophobic", "roughness_ratio": 0.0469,
             "solid_fluid_strength": 1e-7, "paper_theta_x": 151.5, "paper_theta_z": 150.6,
             "paper_state": "Cassie", "status": "finished", "theta_x": 149.0, "theta_z": 147.5,
             "epsilon": 1.5, "state": "Cassie", "wet_fraction": 0.05, "wall_time": 600.0}]
    params = {"fluid_fluid_strength": 5.3e-6, "surface_tension": 0.075,
              "hydrophobic": {"solid_fluid_strength": 1e-7, "theta": 122.7, "verified": True}}
    _store(tmp_path, "table2_part1", {"study": "table2_part1", "date": "2026-12-15", "git_commit": "abc",
                                      "lattice_spacing": DX, "parameters": params, "rows": rows,
                                      "summary": rough.table2_summary(rows)})
    text = write_report(tmp_path / "rep" / "REPORT.md", tmp_path).read_text()
    assert "Rough surfaces (Table II, Fig. 12-13) — `table2_part1`" in text
    assert "states matching the paper: 1 of 1; angles within 5 deg: 2 of 2" in text
    assert (tmp_path / "rep" / "figures" / "fig12_table2_part1.png").stat().st_size > 10_000


def test_a_study_run_in_parts_keeps_the_earlier_rows(tmp_path):
    from pfsph.studies.rough_store import merge_stored
    params = {"fluid_fluid_strength": 5.3e-6, "surface_tension": 0.075,
              "hydrophobic": {"solid_fluid_strength": 1e-7, "theta": 122.7, "verified": True},
              "hydrophilic": {"solid_fluid_strength": 2e-6, "theta": 84.7, "verified": True}}

    def merge(name, rows, label="Table II", **kw):
        call = dict(keys=rough.TABLE2_KEYS, params=params, lattice_spacing=DX,
                    solid_density="summation", placement="contact",
                    slow_schedule=rough._slow_schedule())
        return merge_stored(name, tmp_path, rows, label, **{**call, **kw})

    first = [{"wettability": "hydrophobic", "surface": s, "theta_x": 1.0} for s in rough.SURFACES[:3]]
    _store(tmp_path, "t2", {"lattice_spacing": DX, "parameters": params, "rows": first})
    now = [{"wettability": "hydrophobic", "surface": rough.SURFACES[2], "theta_x": 2.0},
           {"wettability": "hydrophilic", "surface": rough.SURFACES[0], "theta_x": 3.0}]
    assert [(r["surface"], r["theta_x"]) for r in merge("t2", now)] == [
        (rough.SURFACES[0], 1.0), (rough.SURFACES[1], 1.0), (rough.SURFACES[2], 2.0),
        (rough.SURFACES[0], 3.0)]
    # another experiment under that name is refused, not dropped: other strengths,
    # solid-density mode, placement (stored without one: the undamped contact), dx,
    # rows of another table
    other = dict(params, hydrophobic={"solid_fluid_strength": 5e-7, "theta": 110, "verified": True})
    for kwargs, needle in [
            ({"params": other}, "were run with the hydrophobic s_sf = 1e-07 N, this call's with 5e-07 N"),
            ({"params": dict(params, fluid_fluid_strength=6e-6)}, "s_ff = 5.3e-06 N, this call's with 6e-06 N"),
            ({"params": dict(params, fluid_fluid_strength=None)}, "s_ff = 5.3e-06 N, this call's with not set"),
            ({"solid_density": "reference"}, "solid_density = summation, this call's with reference"),
            ({"placement": "slow"}, "were placed 'contact', this call's 'slow'"),
            ({"lattice_spacing": DX / 2}, "were run at dx = 5e-05 m, this call's at 2.5e-05 m"),
            ({"keys": rough.TABLE4_KEYS}, "are not rows of this table (they have no 'radius')")]:
        with pytest.raises(CaseError, match="^t2: the stored Table II rows ") as err:
            merge("t2", now, **kwargs)
        assert needle in str(err.value) and str(err.value).endswith("store it under another name (--name)")
    # the s_sf of a wettability no stored row used may differ: those rows are kept
    philic = dict(params, hydrophilic={"solid_fluid_strength": 3e-6, "theta": 80.0, "verified": True})
    assert len(merge("t2", now, params=philic)) == 4
    # slow rows damped on another schedule are another experiment too; rows made on
    # this schedule merge
    t4 = [{"radius": 7e-4, "placement": p, "over": "pit", "theta_x": 1.0} for p in ("slow", "dropped")]
    _store(tmp_path, "t4", {"lattice_spacing": DX, "parameters": params, "rows": t4,
                            "slow_schedule": dict(rough._slow_schedule(), damped_for=0.03)})
    redo = [dict(t4[1], theta_x=2.0)]
    with pytest.raises(CaseError, match="t4: the stored Table IV rows were damped on another slow schedule"):
        merge("t4", redo, "Table IV", keys=rough.TABLE4_KEYS, placement=None)
    _store(tmp_path, "t4", {"lattice_spacing": DX, "parameters": params, "rows": t4,
                            "slow_schedule": rough._slow_schedule()})
    assert merge("t4", redo, "Table IV", keys=rough.TABLE4_KEYS, placement=None) == [t4[0]] + redo
    # rows that carry p_c and Delta P (Tables III-IV) were evaluated with sigma and the
    # hydrophobic theta_0: other values are another evaluation; the hydrophilic s_sf,
    # which these tables do not use, is not compared
    t4 = [dict(r, critical_pressure=250.0, laplace_pressure=230.0) for r in t4]
    _store(tmp_path, "t4", {"lattice_spacing": DX, "parameters": params, "rows": t4,
                            "slow_schedule": rough._slow_schedule()})
    for changed, needle in [(dict(params, surface_tension=0.07), "sigma = 75 mN/m, this call's with 70 mN/m"),
                            (dict(params, hydrophobic=dict(params["hydrophobic"], theta=123.9)),
                             "hydrophobic theta_0 = 122.7 deg, this call's with 123.9 deg")]:
        with pytest.raises(CaseError, match=needle):
            merge("t4", redo, "Table IV", keys=rough.TABLE4_KEYS, placement=None, params=changed)
    assert len(merge("t4", redo, "Table IV", keys=rough.TABLE4_KEYS, placement=None,
                     params=philic)) == 2


def test_the_resolution_study_run_in_parts_keeps_the_other_spacing(tmp_path):
    from pfsph.studies import resolution
    params = {"lattice_spacing": 5e-5, "fluid_fluid_strength": 5.3e-6,
              "hydrophobic": {"solid_fluid_strength": 1e-7, "theta": 122.7, "verified": True}}
    coarse = {"lattice_spacing": 5e-5, "sound_speed": 4.5, "theta_x": 145.0}
    _store(tmp_path, "res", {"parameters": params, "rows": [coarse], "solid_density": "reference"})
    fine = [{"lattice_spacing": 2.5e-5, "sound_speed": 4.5 * 2 ** 0.5, "theta_x": 150.0}]
    merged = resolution._merge_stored_resolution("res", tmp_path, fine, params, "reference")
    assert [(r["lattice_spacing"], r["theta_x"]) for r in merged] == [(5e-5, 145.0), (2.5e-5, 150.0)]
    # a kept row without a scaling of its own takes the stored file's (that of the call
    # that stored it last; none stored: fixed), one with its own keeps it
    assert merged[0]["sound_speed_scaling"] == "fixed"
    _store(tmp_path, "res", {"parameters": params, "solid_density": "reference",
                             "sound_speed_scaling": "fixed",
                             "rows": [dict(coarse, sound_speed_scaling="compression")]})
    kept = resolution._merge_stored_resolution("res", tmp_path, fine, params, "reference")[0]
    assert kept["sound_speed_scaling"] == "compression"
    _store(tmp_path, "res", {"parameters": params, "rows": [coarse], "solid_density": "reference",
                             "sound_speed_scaling": "compression"})
    kept = resolution._merge_stored_resolution("res", tmp_path, fine, params, "reference")[0]
    assert kept["sound_speed_scaling"] == "compression" and "sound_speed_scaling" not in coarse
    _store(tmp_path, "res", {"parameters": params, "rows": [coarse], "solid_density": "reference"})
    # a row at the same dx and c is replaced, one at another c kept beside it
    redo = [{"lattice_spacing": 5e-5, "sound_speed": 4.5, "theta_x": 146.0}]
    assert resolution._merge_stored_resolution("res", tmp_path, redo, params, "reference") == redo
    other_c = [{"lattice_spacing": 5e-5, "sound_speed": 6.0, "theta_x": 140.0}]
    assert len(resolution._merge_stored_resolution("res", tmp_path, other_c, params, "reference")) == 2
    # other strengths or another solid-density mode: refused, not dropped
    other = dict(params, fluid_fluid_strength=3.5e-6)
    with pytest.raises(CaseError, match="^res: the stored resolution rows were scaled from "
                                        "s_ff = 5.3e-06, this call's from 3.5e-06: store it"):
        resolution._merge_stored_resolution("res", tmp_path, fine, other, "reference")
    with pytest.raises(CaseError, match="solid_density = reference, this call's with summation"):
        resolution._merge_stored_resolution("res", tmp_path, fine, params, "summation")


def test_resolution_study_takes_a_given_solid_fluid_strength_at_one_spacing(tmp_path, monkeypatch):
    from pfsph.cli import main
    from pfsph.studies import resolution

    class Built(Exception):
        pass

    def capture(name, cases, *args, **kwargs):
        raise Built({run: c.forces.solid_fluid_strength for run, c in cases.items()})

    monkeypatch.setattr(resolution, "_run", capture)
    _calibration(tmp_path)
    params = rough.calibrated_parameters(tmp_path, "t1")
    scaled = params["hydrophobic"]["solid_fluid_strength"]
    with pytest.raises(Built) as built:
        main(["study", "resolution", "--results", str(tmp_path), "-o", str(tmp_path / "o"),
              "--calibration", "t1", "--spacings", str(DX), str(DX / 2),
              "--solid-fluid-strength", f"{DX / 2}=4.75e-7"])
    strengths = built.value.args[0]
    # dx keeps the calibration's s_sf and its old run name; dx/2 takes the given value
    # (not the scaled one) and a name of its own, so the scaled run is not overwritten
    assert strengths[f"dx{DX:g}"] == pytest.approx(scaled, rel=1e-12)
    assert strengths[f"dx{DX / 2:g}_ssf4.75e-07"] == 4.75e-7
    assert len(strengths) == 2


@pytest.mark.parametrize("values, needle", [
    (["1e-5=4.75e-7"], "dx = 1e-05 m: that dx is not among the spacings 5e-05"),
    ([f"{DX}=-1e-7"], "must be a finite strength >= 0 in N"),
    (["4.75e-7"], "expected DX=S_SF"),
    ([f"{DX}=1e-7", f"{DX}=2e-7"], "given twice at DX = 5e-05 m"),
    (["a=b"], "expected DX=S_SF")])
def test_resolution_study_refuses_a_bad_solid_fluid_strength(values, needle, tmp_path, capsys):
    from pfsph.cli import main
    _calibration(tmp_path)
    assert main(["study", "resolution", "--results", str(tmp_path), "-o", str(tmp_path / "o"),
                 "--calibration", "t1", "--spacings", str(DX),
                 *[a for v in values for a in ("--solid-fluid-strength", v)]]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and needle in err
    assert not (tmp_path / "o").exists()


def test_resolution_rows_record_the_solid_fluid_strength_they_ran_with(tmp_path, monkeypatch):
    from pfsph.studies import resolution
    params = {"lattice_spacing": 5e-5, "fluid_fluid_strength": 5.3e-6,
              "hydrophobic": {"solid_fluid_strength": 1e-7, "theta": 122.7, "verified": True}}
    ran = {}

    def fake_run(name, cases, *args, **kwargs):
        ran.update({run: c.forces.solid_fluid_strength for run, c in cases.items()})
        return {run: {"status": "failed", "wall_time": 0.0} for run in cases}, 0.0

    monkeypatch.setattr(resolution, "_run", fake_run)
    out = resolution.run_resolution(tmp_path / "o", params=params, results_dir=tmp_path,
                                    name="res", progress=False,
                                    solid_fluid_strengths={2.5e-5: 2.1e-7, 5e-5: 1e-7})
    # the defaults (5e-5, 2.5e-5) are matched; a value equal to the scaled one (1e-7 at
    # dx0) is the scaled run: no new name, not marked as given
    assert ran == {"dx5e-05": pytest.approx(1e-7), "dx2.5e-05_ssf2.1e-07": 2.1e-7}
    rows = {r["lattice_spacing"]: r for r in json.loads((tmp_path / "res.json").read_text())["rows"]}
    assert rows[2.5e-5]["solid_fluid_strength"] == 2.1e-7 and rows[2.5e-5]["solid_fluid_strength_given"]
    assert rows[5e-5]["solid_fluid_strength"] == pytest.approx(1e-7)
    assert not rows[5e-5]["solid_fluid_strength_given"]
    assert len(out["rows"]) == 2


def test_resolution_rows_at_another_solid_fluid_strength_are_kept_beside(tmp_path):
    from pfsph.studies import resolution
    params = {"lattice_spacing": 5e-5, "fluid_fluid_strength": 5.3e-6,
              "hydrophobic": {"solid_fluid_strength": 1e-7, "theta": 122.7, "verified": True}}
    # stored before rows carried s_sf: it was the scaled one (5e-8 N at dx/2)
    scaled = {"lattice_spacing": 2.5e-5, "sound_speed": 6.36, "theta_x": 140.0}
    _store(tmp_path, "res", {"parameters": params, "rows": [scaled], "solid_density": "summation"})
    given = [{"lattice_spacing": 2.5e-5, "sound_speed": 6.36, "solid_fluid_strength": 2e-7,
              "solid_fluid_strength_given": True, "theta_x": 120.0}]
    merged = resolution._merge_stored_resolution("res", tmp_path, given, params, "summation")
    assert sorted(r["theta_x"] for r in merged) == [120.0, 140.0]
    # a redo at the scaled value replaces the old row
    redo = [dict(scaled, solid_fluid_strength=5e-8, theta_x=141.0)]
    assert resolution._merge_stored_resolution("res", tmp_path, redo, params, "summation") == redo
    shown = [dict(r, theta_z=r["theta_x"], state="Cassie", status="finished", paper=None,
                  wall_time=1.0) for r in merged]
    text = resolution.format_resolution({"parameters": params, "rows": shown})
    (old,) = [ln for ln in text.splitlines() if "140.00" in ln]
    (new,) = [ln for ln in text.splitlines() if "120.00" in ln]
    assert old.split()[3] == "5e-08" and new.split()[3] == "2e-07*"
    assert "s_sf given" in text


def test_resolution_table_prints_ours_beside_the_paper_and_the_wall_time():
    from pfsph.studies import resolution
    rows = [{"lattice_spacing": 5e-5, "sound_speed": 4.5, "bulk_compression_estimate": 0.26,
             "theta_x": 146.04, "theta_z": 143.31, "state": "Cassie", "status": "finished",
             "wet_fraction": 0.13, "floor_fraction": 0.0,
             "paper": resolution.PAPER_RESOLUTION[5e-5], "wall_time": 420.0},
            {"lattice_spacing": 2.5e-5, "sound_speed": 6.36, "bulk_compression_estimate": 0.63,
             "sound_speed_scaling": "compression",
             "theta_x": None, "theta_z": None, "state": None, "status": "failed",
             "paper": resolution.PAPER_RESOLUTION[2.5e-5], "wall_time": 3000.0}]
    text = resolution.format_resolution({"rows": rows, "study_wall_time_s": 3500.0})
    (coarse,) = [ln for ln in text.splitlines() if ln.strip().startswith("5e-05")]
    px, pz = resolution.PAPER_RESOLUTION[5e-5]
    assert "146.04" in coarse and "143.31" in coarse and f"{px:.2f} / {pz:.2f}" in coarse
    assert "Cassie (0.13, floor 0.00)" in coarse
    (fine,) = [ln for ln in text.splitlines() if ln.strip().startswith("2.5e-05")]
    assert fine.rstrip().endswith("run failed")
    # each row says how its c was chosen; a row without the field takes the study's
    assert fine.split()[2] == "compression" and coarse.split()[2] == "fixed"
    assert resolution.scaling_summary(rows) == "per row"
    assert resolution.scaling_summary(rows[1:]) == "compression"
    assert resolution.scaling_summary(rows[:1]) == "fixed"
    assert text.splitlines()[-1] == "  wall time of the stored runs 3420 s (0.95 h); last call 3500 s"


def test_resolution_sound_speeds_fixed_compression_and_a_control():
    from pfsph.studies.resolution import sound_speeds
    assert sound_speeds((5e-5, 2.5e-5), 5e-5) == {5e-5: 4.5, 2.5e-5: 4.5}
    c = sound_speeds((5e-5, 2.5e-5), 5e-5, "compression")
    assert c[5e-5] == 4.5 and c[2.5e-5] == pytest.approx(4.5 * 2 ** 0.5, rel=1e-12)
    # the control: the fine run's c on the coarse lattice
    assert sound_speeds((5e-5,), 5e-5, "fixed", c[2.5e-5]) == {5e-5: c[2.5e-5]}
    with pytest.raises(ValueError, match="sound_speed"):
        sound_speeds((5e-5,), 5e-5, "fixed", -1.0)
    with pytest.raises(ValueError, match="'fixed' or 'compression'"):
        sound_speeds((5e-5,), 5e-5, "linear")

def test_rough_case_solid_density_option_reaches_the_model():
    assert rough.rough_case("rectangular_fine", 1e-7).model.solid_density == "summation"
    for mode in ("reference", "floored"):
        case = rough.rough_case("rectangular_fine", 1e-7, solid_density=mode)
        assert case.model.solid_density == mode


def _stop_at_run(monkeypatch, value_of):
    """Make the rough studies' runner raise, instead of running, the exception class it
    returns, carrying ({value_of(case) for each case}, the number of cases)."""
    class Built(Exception):
        pass

    def capture(name, cases, *args, **kwargs):
        raise Built({value_of(c) for c in cases.values()}, len(cases))

    monkeypatch.setattr(rough, "_run", capture)
    return Built


def test_table2_max_speed_option_sets_every_case_guard(tmp_path, monkeypatch, capsys):
    from pfsph.cli import main

    # the default guard is the sound speed; the option raises it on every case
    assert rough.rough_case("rectangular_fine", 1e-7).guard.max_speed == pytest.approx(4.5)
    assert rough.rough_case("rectangular_fine", 1e-7, max_speed=9.0).guard.max_speed == 9.0

    Built = _stop_at_run(monkeypatch, lambda c: c.guard.max_speed)
    _calibration(tmp_path)
    with pytest.raises(Built) as built:
        main(["study", "table2", "--results", str(tmp_path), "-o", str(tmp_path / "o"),
              "--calibration", "t1", "--surfaces", "sinusoidal_fine", "--max-speed", "9"])
    assert built.value.args == ({9.0}, 2)
    assert main(["study", "table2", "--results", str(tmp_path), "-o", str(tmp_path / "o"),
                 "--calibration", "t1", "--max-speed", "-1"]) == 2
    assert "--max-speed -1: must be a positive speed" in capsys.readouterr().err


@pytest.mark.parametrize("study", ["table2", "table3", "table4"])
def test_study_solid_density_option_reaches_every_case(study, tmp_path, monkeypatch, capsys):
    from pfsph.cli import main

    Built = _stop_at_run(monkeypatch, lambda c: c.model.solid_density)
    _calibration(tmp_path)
    with pytest.raises(Built) as built:
        main(["study", study, "--results", str(tmp_path), "-o", str(tmp_path / "o"),
              "--calibration", "t1", "--solid-density", "floored"])
    assert built.value.args[0] == {"floored"} and built.value.args[1] > 0
    # made with the summed density: the mismatch is said once, on stderr
    assert "made with solid_density = summation; these cases use floored" in capsys.readouterr().err


@pytest.mark.parametrize("study", ["table2", "table3", "table4", "resolution", "tanner", "cox-voinov"])
def test_studies_without_a_stored_calibration_give_one_line(study, tmp_path, capsys):
    from pfsph.cli import main
    assert main(["study", study, "--results", str(tmp_path), "-o", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "no stored Table I study" in err and "table1_calibrated_sff" in err
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("argv, needle, surface_tension", [
    (["table3", "--radii", "-0.5"], "radius = -0.0005: must be a positive length", True),
    (["table3", "--grades", "fine", "--radii", "0"], "radius = 0.0: must be a positive length", True),
    (["table4", "--radii", "1.8"], "would start in the roughness", True),
    (["resolution", "--spacings", "0"], "spacings: 0.0 is not a positive lattice spacing", True),
    (["resolution", "--spacings=-5e-5"], "spacings: -5e-05 is not a positive", True),
    (["table3"], "no stored surface-tension calibration at s_ff = 5.3e-06 N (", False),
    (["table4"], "no stored surface-tension calibration", False),
])
def test_bad_study_input_is_one_line_before_any_run(argv, needle, surface_tension, tmp_path, capsys):
    from pfsph.cli import main
    _calibration(tmp_path, surface_tension=surface_tension)
    assert main(["study", argv[0], "--results", str(tmp_path), "-o", str(tmp_path / "o"),
                 "--calibration", "t1", *argv[1:]]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and err.startswith("pfsph: error:") and needle in err
    if not surface_tension:      # where it looked, and the command that stores what it needs
        assert f"({tmp_path}/surface_tension_calibration_N.json " in err and "--target" in err
        assert "surface_tension_film_calibration_N.json" in err and "film-tension" in err
    assert not (tmp_path / "o").exists()


def test_unknown_surface_name_lists_the_allowed_ones():
    with pytest.raises(CaseError, match="surface = 'bumpy_fine': allowed rectangular_fine, "):
        rough.rough_case("bumpy_fine", 0.0)


def test_paper_table3_states_follow_spec_s5():
    # SPEC.md S5: Wenzel for R_eq <= 0.64 mm on all grades; Cassie above on the fine
    # one; Cassie for R_eq >= 0.92 mm on all; the paper is silent in between
    state = rough_tables.paper_table3_state
    assert [state(g, 0.64) for g in rough.GRADES] == ["Wenzel"] * 3
    assert [state(g, 0.73) for g in rough.GRADES] == ["Cassie", None, None]
    assert [state(g, 0.83) for g in rough.GRADES] == ["Cassie", None, None]
    assert [state(g, 0.92) for g in rough.GRADES] == ["Cassie"] * 3
    assert state("fine", None) is None


def test_table_headings_name_a_solid_density_other_than_summation():
    params = {"fluid_fluid_strength": 5.3e-6, "surface_tension": 0.075,
              "hydrophobic": {"solid_fluid_strength": 1e-7, "theta": 122.7},
              "hydrophilic": {"solid_fluid_strength": 2e-6, "theta": 84.7}}
    base = {"parameters": params, "rows": [], "lattice_spacing": 5e-5, "study_wall_time_s": 1.0,
            "summary": {"state_matches": 0, "finished": 0, "angles_within_5deg": 0, "angles": 0,
                        "droplets_both_within_5deg": 0, "runs": 0, "above_band": 0,
                        "above_band_wenzel": 0, "below_band": 0, "below_band_cassie": 0,
                        "below_band_mouth_only": 0}}
    for fmt in (rough_tables.format_table2, rough_tables.format_table3, rough_tables.format_table4):
        heading = fmt(base).splitlines()[0]
        assert "solid density" not in heading
        floored = fmt({**base, "solid_density": "floored"}).splitlines()[0]
        assert "solid density: floored (summation, no less than a flat wall's" in floored


def test_table4_summary_compares_only_runs_with_a_paper_row():
    row = {"radius": 0.7e-3, "placement": "contact", "over": "pit", "theta_x": 120.0,
           "theta_z": 121.0, "state": "Wenzel", "wet_fraction": 0.8, "floor_fraction": 0.6,
           "paper_theta_x": 121.7, "paper_theta_z": 122.1, "paper_state": "Wenzel", "wall_time": 10.0}
    extra = {**row, "radius": 1.0e-3, "paper_theta_x": None, "paper_theta_z": None,
             "paper_state": None, "wall_time": 5.0}
    failed = {**extra, "status": "failed", "theta_x": None, "theta_z": None, "state": None}
    rows = [row, extra, failed]
    summary = rough.table4_summary(rows)
    assert summary == {"state_matches": 1, "compared": 1, "runs": 3}
    wrong = rough.table4_summary([{**row, "state": "Cassie"}, failed])
    assert wrong == {"state_matches": 0, "compared": 1, "runs": 2}
    text = rough_tables.format_table4({"rows": rows, "summary": summary, "study_wall_time_s": 7.0})
    assert "states matching the paper: 1 of 1 (2 runs without a paper row)" in text
    assert "wall time of the stored runs 20 s" in text and "last call 7 s" in text
    (line,) = [ln for ln in text.splitlines() if ln.strip().startswith("1.00") and "nan" in ln]
    assert line.rstrip().endswith("-")


def test_table4_runs_only_the_chosen_placements_and_positions(monkeypatch, tmp_path):
    class Built(Exception):
        pass

    def capture(name, cases, *args, **kwargs):
        raise Built(sorted(cases))

    monkeypatch.setattr(rough, "_run", capture)
    params = {"fluid_fluid_strength": 5.3e-6, "surface_tension": 0.075,
              "hydrophobic": {"solid_fluid_strength": 1e-7, "theta": 122.7, "verified": True}}
    with pytest.raises(Built) as built:
        rough.run_table4("unused", radii_mm=(1.4,), placements=("dropped",), positions=("pit",),
                         params=params, results_dir=tmp_path)
    assert built.value.args[0] == ["R1.4mm_dropped_pit"]
    with pytest.raises(Built) as built:
        rough.run_table4("unused", radii_mm=(0.7,), params=params, results_dir=tmp_path)
    assert built.value.args[0] == sorted(f"R0.7mm_{p}_{o}" for p in ("contact", "dropped")
                                         for o in ("pit", "block"))


def test_transition_summary_counts_the_bands_and_the_mouth_only_menisci():
    def row(dp, state, reach=None, floor=None):
        return {"laplace_pressure": dp, "critical_pressure": 250.0, "state": state,
                "wet_reach": reach, "floor_fraction": floor}
    rows = [row(300.0, rough.W, 1.0, 0.6), row(290.0, rough.C, 0.0, 0.0),    # above the band
            row(260.0, rough.CW, 0.5, 0.2),                                   # inside it
            row(200.0, rough.C, 0.0, 0.0), row(210.0, rough.CW, 0.25, 0.0),   # below
            row(190.0, rough.CW, 0.25, 0.1), row(180.0, rough.CW, 0.75, 0.4),
            row(170.0, rough.CW)]                                             # no depth data
    s = rough.transition_summary(rows)
    assert (s["above_band"], s["above_band_wenzel"]) == (2, 1)
    assert (s["below_band"], s["below_band_cassie"], s["below_band_mouth_only"]) == (5, 1, 2)


def test_transition_figure_has_one_panel_per_grade_with_each_droplet_at_its_pressure():
    """Fig. 17-18: the grades share the radii, so each gets its own panel; every droplet
    sits at (R_eq, Delta P) in its grade's panel, filled if Cassie, open if Wenzel."""
    rows = [{"grade": g, "equivalent_radius": r_eq, "laplace_pressure": 2 * 0.0759 / r_eq,
             "critical_pressure": pc, "state": st, "wet_fraction": phi}
            for g, pc in (("fine", 253.9), ("coarse", 225.7))
            for r_eq, st, phi in ((0.46e-3, "Wenzel", 0.84), (1.01e-3, "Cassie", 0.2),
                                  (0.74e-3, "Cassie-Wenzel", 0.3))]
    fig = rough_figures.transition_figure({"rows": rows})
    assert len(fig.axes) == 2
    for ax, (grade, pc) in zip(fig.axes, (("fine", 253.9), ("coarse", 225.7))):
        assert ax.get_title().startswith(grade)
        ours = [ln for ln in ax.get_lines() if ln.get_color() != "grey"]
        paper = [ln for ln in ax.get_lines() if ln.get_color() == "grey"]
        points = [ln for ln in ours if len(ln.get_xdata()) == 1]
        assert sorted((float(ln.get_xdata()[0]), float(ln.get_ydata()[0])) for ln in points) == \
            pytest.approx(sorted((r["equivalent_radius"] * 1e3, r["laplace_pressure"])
                                 for r in rows if r["grade"] == grade))
        by_x = {round(float(ln.get_xdata()[0]), 2): ln for ln in points}
        assert by_x[1.01].get_markerfacecolor() != "none"          # Cassie: filled
        assert by_x[0.46].get_markerfacecolor() == "none"          # Wenzel: open
        assert by_x[0.74].get_marker() == "+"                      # Cassie-Wenzel
        assert [float(y) for ln in ours if len(ln.get_xdata()) != 1
                for y in set(ln.get_ydata())] == [pc]               # the p_c line
        # in grey the paper's droplets (R_eq, Delta P of Table III) and its p_c
        assert sorted((float(ln.get_xdata()[0]), float(ln.get_ydata()[0])) for ln in paper
                      if len(ln.get_xdata()) == 1) == sorted(zip(rough.PAPER_TABLE3["req_mm"],
                                                                 rough.PAPER_TABLE3["delta_p"]))
        assert [float(y) for ln in paper if len(ln.get_xdata()) != 1
                for y in set(ln.get_ydata())] == [rough.PAPER_TABLE3["p_c"][grade]]
        assert [t.get_text() for t in ax.texts] == ["0.84", "0.20", "0.30"]


def _capture_cases(monkeypatch):
    class Built(Exception):
        pass

    def capture(name, cases, *args, **kwargs):
        raise Built(cases)

    monkeypatch.setattr(rough, "_run", capture)
    return Built


def test_table3_pit_depth_makes_the_blocks_taller_and_nothing_else(monkeypatch, tmp_path):
    # --pit-depth 4e-4: the paper's fine blocks (l, d, centres) 8 dx tall instead of 4;
    # the extra solid is exactly the blocks' footprint times 4 more lattice layers
    built = _capture_cases(monkeypatch)
    params = {"fluid_fluid_strength": 5.3e-6, "surface_tension": 0.075,
              "hydrophobic": {"solid_fluid_strength": 1e-7, "theta": 122.7, "verified": True}}
    cases = {}
    for depth in (None, 4e-4):
        with pytest.raises(built) as b:
            rough.run_table3("unused", grades=("fine",), radii_mm=(0.8,), params=params,
                             pit_depth=depth, results_dir=tmp_path)
        (cases[depth],) = b.value.args[0].values()
    paper, deep = cases[None], cases[4e-4]
    body = {d: [b for b in c.bodies if b.kind == "rough_surface"][0] for d, c in cases.items()}
    assert body[None].height == 2e-4 and body[4e-4].height == 4e-4
    assert "_H0.4mm_" in deep.name and "_H" not in paper.name
    # the solid moves 4 dx down under the block tops, which stay at y = 0: a block
    # column holds 4 more particles, a pit column the same 4 dx under a floor 4 dx lower
    cols, floor = {}, {}
    for d, c in cases.items():
        s = build_particles(c).solid_positions
        ij = np.round(s[:, [0, 2]] / DX).astype(int)
        keys, inverse = np.unique(ij, axis=0, return_inverse=True)
        counts = np.bincount(inverse.ravel())
        tops = np.full(len(keys), -np.inf)
        np.maximum.at(tops, inverse.ravel(), s[:, 1])
        cols[d] = dict(zip(map(tuple, keys), zip(counts, tops)))
        floor[d] = tops.min()
    assert cols[None].keys() == cols[4e-4].keys()
    block_tops = [np.isclose(top, 0.0) for n, top in cols[None].values()]
    assert any(block_tops) and not all(block_tops)        # both kinds of column checked
    for key, (n, top) in cols[None].items():
        n_deep, top_deep = cols[4e-4][key]
        if np.isclose(top, 0.0):
            assert n_deep == n + 4 and np.isclose(top_deep, 0.0, atol=1e-12)
        else:
            assert n_deep == n == 5 and np.isclose(top_deep, top - 4 * DX, atol=1e-12)
    assert np.isclose(floor[None], -2e-4, atol=1e-12) and np.isclose(floor[4e-4], -4e-4, atol=1e-12)
    # the same droplet, start and time step
    assert np.array_equal(build_particles(paper).fluid_positions, build_particles(deep).fluid_positions)
    assert paper.time == deep.time


@pytest.mark.parametrize("depth, needle", [
    ("3.3e-4", "pit_depth = 0.00033 m: must be a whole number of lattice spacings (dx = 5e-05 m; 6.6 dx given)"),
    ("0", "pit_depth = 0.0: must be a positive length in m"),
    ("-2e-4", "pit_depth = -0.0002: must be a positive length in m"),
])
def test_table3_refuses_a_pit_depth_off_the_lattice_in_one_line(depth, needle, tmp_path, capsys):
    from pfsph.cli import main
    _calibration(tmp_path)
    assert main(["study", "table3", "--results", str(tmp_path), "-o", str(tmp_path / "o"),
                 "--calibration", "t1", f"--pit-depth={depth}", "--name", "deep"]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and needle in err
    assert not (tmp_path / "o").exists()


def test_table3_rows_of_another_pit_depth_are_refused_not_merged(tmp_path, monkeypatch, capsys):
    # a stored Table III study (rows without pit_depth are the paper's 0.2 mm pits): a
    # call with deeper pits under the same name is refused before any run, and one under
    # its own name stores its depth and the mouth-only rule for 8-layer pits
    from pfsph.cli import main
    _calibration(tmp_path)
    (tmp_path / "table3.json").write_text(json.dumps({"lattice_spacing": DX, "rows": [],
                                                      "parameters": {}}))
    assert main(["study", "table3", "--results", str(tmp_path), "-o", str(tmp_path / "o"),
                 "--calibration", "t1", "--pit-depth", "4e-4"]) == 2
    err = capsys.readouterr().err.strip()
    assert ("table3: the stored Table III rows have pits 0.2 mm deep, this call's are 0.4 mm: "
            "store it under another name (--name)") in err
    assert not (tmp_path / "o").exists()
    stored = json.loads((tmp_path / "table3.json").read_text())
    assert stored["rows"] == []

    def finished(name, cases, *args, **kwargs):      # two droplets that wet 2 of 8 layers
        m = {"theta_x": 130.0, "theta_z": 130.0, "epsilon": 0.5, "wetting_state": rough.CW,
             "wet_fraction": 0.3, "wet_reach": 0.25, "floor_fraction": 0.0,
             "equivalent_radius": 1.0e-3, "height": 1e-3, "time": 0.03,
             "equilibrium_reached": True, "n_stray": 0}
        return {k: {"status": "finished", "measure": m, "wall_time": 1.0} for k in cases}, 2.0

    monkeypatch.setattr(rough, "_run", finished)
    assert main(["study", "table3", "--results", str(tmp_path), "-o", str(tmp_path / "o"),
                 "--calibration", "t1", "--pit-depth", "4e-4", "--name", "deep",
                 "--grades", "fine", "--radii", "1.0"]) == 0
    out = capsys.readouterr().out
    deep = json.loads((tmp_path / "deep.json").read_text())
    assert deep["pit_depth"] == 4e-4
    assert "pits H = 0.4 mm = 8 dx deep (not the paper's 0.2 mm" in out
    # reach 0.25 of 8 layers is 2 layers: below the band (Delta P 150 Pa) but not
    # mouth-only in 8-layer pits
    assert deep["summary"]["below_band"] == 1 and deep["summary"]["below_band_mouth_only"] == 0
    # the paper's depth under that name is refused the other way round
    assert main(["study", "table3", "--results", str(tmp_path), "-o", str(tmp_path / "o2"),
                 "--calibration", "t1", "--name", "deep", "--grades", "fine", "--radii", "1.0"]) == 2
    assert "deep: the stored Table III rows have pits 0.4 mm deep, this call's are 0.2 mm" in (
        capsys.readouterr().err)
    # a default call on the study stored without pit_depth (the paper's pits) merges
    # with it, stores the paper's depth, prints no depth clause and counts the same row
    # (reach 0.25 of 4 layers: the mouth layer) as mouth-only
    assert main(["study", "table3", "--results", str(tmp_path), "-o", str(tmp_path / "o3"),
                 "--calibration", "t1", "--grades", "fine", "--radii", "1.0"]) == 0
    out = capsys.readouterr().out
    paper = json.loads((tmp_path / "table3.json").read_text())
    assert paper["pit_depth"] == 2e-4 and "pits H =" not in out and len(paper["rows"]) == 1
    assert paper["summary"]["below_band_mouth_only"] == 1


def test_table2_over_a_pit_centres_every_droplet_there_and_refuses_to_mix_positions(
        tmp_path, monkeypatch, capsys):
    # the paper does not say where its Table II droplets sat; --over pit centres each
    # one over a pit / trough, runs it under its own run name (a block-centred run in
    # the same -o is not taken for it) and stores the position
    from pfsph.cli import main
    _calibration(tmp_path)
    built = {}

    def finished(name, cases, *args, **kwargs):
        built.update(cases)
        m = {"theta_x": 140.0, "theta_z": 125.0, "epsilon": 15.0, "wetting_state": rough.C,
             "wet_fraction": 0.1, "wet_reach": 0.25, "floor_fraction": 0.0,
             "equivalent_radius": 7.4e-4, "height": 1.2e-3, "time": 0.06,
             "equilibrium_reached": True, "n_stray": 0, "pinned_x": 2, "pinned_z": 0,
             "contact_line_x_minus": -4.25e-4, "contact_line_x_plus": 4.25e-4}
        return {k: {"status": "finished", "measure": m, "wall_time": 1.0} for k in cases}, 2.0

    monkeypatch.setattr(rough, "_run", finished)
    surfaces = ["rectangular_fine", "dual_sinusoidal_coarse"]
    assert main(["study", "table2", "--results", str(tmp_path), "-o", str(tmp_path / "o"),
                 "--calibration", "t1", "--over", "pit", "--surfaces", *surfaces,
                 "--wettability", "hydrophobic", "--name", "t2"]) == 0
    assert "centred over a pit / trough" in capsys.readouterr().out
    assert sorted(built) == sorted(f"hydrophobic_{s}_over_pit" for s in surfaces)
    for key, case in built.items():
        geo = case.bodies[1].rough_surface()
        x, _, z = case.bodies[0].centre
        assert (x, z) == pytest.approx(geo.pit_centre_offset())
        assert geo.surface(x, z) == pytest.approx(-geo.depth)       # the lowest point
    stored = json.loads((tmp_path / "t2.json").read_text())
    assert stored["over"] == "pit" and len(stored["rows"]) == 2
    assert stored["rows"][0]["pinned_x"] == 2 and stored["rows"][0]["contact_line_x_plus"] == 4.25e-4
    # a block-centred call under that name is refused before any run (it would drop
    # the stored pit rows); under its own name it runs and stores "block"
    built.clear()
    argv = ["study", "table2", "--results", str(tmp_path), "-o", str(tmp_path / "o"),
            "--calibration", "t1", "--surfaces", "sinusoidal_fine", "--wettability", "hydrophobic"]
    assert main(argv + ["--name", "t2"]) == 2
    assert ("t2: the stored Table II rows are centred over a pit, this call's over a block: "
            "store it under another name (--name)") in capsys.readouterr().err
    assert not built and len(json.loads((tmp_path / "t2.json").read_text())["rows"]) == 2
    assert main(argv + ["--name", "t2_block"]) == 0
    assert list(built) == ["hydrophobic_sinusoidal_fine"]
    assert built["hydrophobic_sinusoidal_fine"].bodies[0].centre[0] == 0.0
    stored = json.loads((tmp_path / "t2_block.json").read_text())
    assert stored["over"] == "block" and [r["surface"] for r in stored["rows"]] == ["sinusoidal_fine"]


def test_report_draws_theta_x_against_the_bars_x_footprint_when_rows_have_it(tmp_path):
    from pfsph.studies.report import write_report
    params = {"fluid_fluid_strength": 5.3e-6, "surface_tension": 0.075,
              "hydrophobic": {"solid_fluid_strength": 1e-7, "theta": 122.7, "verified": True}}

    def row(surface, theta_x, half_width, pinned):
        r = {"surface": surface, "wettability": "hydrophobic", "roughness_ratio": 0.05,
             "solid_fluid_strength": 1e-7, "paper_theta_x": 150.0, "paper_theta_z": 123.0,
             "paper_state": "Cassie", "status": "finished", "theta_x": theta_x, "theta_z": 123.0,
             "epsilon": 1.0, "state": "Cassie", "wet_fraction": 0.1, "wall_time": 1.0}
        if half_width is not None:
            r.update(contact_line_x_minus=-half_width * 1e-3, contact_line_x_plus=half_width * 1e-3,
                     pinned_x=pinned, pinned_z=0)
        return r

    def store(name, rows, **extra):
        _store(tmp_path, name, {"study": name, "date": "2026-12-23", "git_commit": "abc",
                                "lattice_spacing": DX, "parameters": params, "rows": rows,
                                "summary": rough.table2_summary(rows), **extra})

    # no contact lines stored (rows made before the measurement existed): no section
    store("table2_old", [row("rectangular_fine", 130.0, None, None)])
    text = write_report(tmp_path / "rep" / "REPORT.md", tmp_path).read_text()
    assert "Where the contact line stops on the bars" not in text
    store("table2_block", [row("rectangular_fine", 134.8, 0.44, 2),
                           row("dual_rectangular_fine", 140.0, 0.4, 2)])
    store("table2_pit", [row("rectangular_fine", 122.0, 0.61, 1)], over="pit")
    text = write_report(tmp_path / "rep" / "REPORT.md", tmp_path).read_text()
    assert "from the rows of table2_block, table2_pit" in text
    assert (tmp_path / "rep" / "figures" / "bar_pinning.png").stat().st_size > 10_000
    # each bar row is one marker at its half-width (blocks are left out), filled only
    # where both ends stand at an edge; circles centred over a bar, triangles over a
    # groove; the paper's three grades as lines
    from pfsph.studies import rough_figures
    fig = rough_figures.bar_pinning_figure([json.loads((tmp_path / f"{n}.json").read_text())
                                            for n in ("table2_block", "table2_pit")])
    ax = fig.axes[0]
    marks = [(ln.get_marker(), ln.get_xdata()[0], ln.get_ydata()[0], ln.get_markerfacecolor())
             for ln in ax.lines if ln.get_marker() in ("o", "^")]
    assert [m[:3] for m in marks] == [("o", pytest.approx(0.44), 134.8), ("^", pytest.approx(0.61), 122.0)]
    assert marks[0][3] != "none" and marks[1][3] == "none"
    assert sorted(ln.get_ydata()[0] for ln in ax.lines if ln.get_linestyle() == "--") == [
        rough.PAPER_TABLE2[f"rectangular_{g}"][0][0] for g in ("coarse", "medium", "fine")]
    assert not [ln for ln in fig.axes[1].lines if ln.get_marker() in ("o", "^")]


@pytest.mark.parametrize("study, argv, stored, needle", [
    ("table2", ["--placement", "slow"], {},
     "t: the stored Table II rows were placed 'contact', this call's 'slow'"),
    ("table3", [], {"placement": "slow"},
     "t: the stored Table III rows were placed 'slow', this call's 'contact'"),
    ("table3", [], {"lattice_spacing": 1e-4},
     "t: the stored Table III rows were run at dx = 0.0001 m, this call's at 5e-05 m"),
    ("table4", [], {"hydrophobic_ssf": 9e-7},
     "t: the stored Table IV rows were run with the hydrophobic s_sf = 9e-07 N, this call's with"),
    ("table4", [], {"rows": [{"wettability": "hydrophobic", "surface": "rectangular_fine",
                              "theta_x": 1.0}]},
     "t: the stored Table IV rows are not rows of this table (they have no 'radius')")])
def test_a_study_of_another_experiment_under_the_same_name_is_refused_before_it_runs(
        study, argv, stored, needle, tmp_path, monkeypatch, capsys):
    # storing it would drop the stored rows: the call is refused in one line, nothing
    # runs and the stored file is kept as it was
    from pfsph.cli import main
    _calibration(tmp_path)
    params = rough.calibrated_parameters(tmp_path, source="t1")
    if "hydrophobic_ssf" in stored:
        params["hydrophobic"]["solid_fluid_strength"] = stored.pop("hydrophobic_ssf")
    rows = [{"wettability": "hydrophobic", "surface": "rectangular_fine", "grade": "fine",
             "radius": 8e-4, "placement": "contact", "over": "pit", "theta_x": 1.0}]
    payload = {"lattice_spacing": DX, "parameters": params, "rows": rows, **stored}
    _store(tmp_path, "t", payload)
    ran = []
    monkeypatch.setattr(rough, "_run", lambda name, cases, *a, **k: ran.append(cases))
    assert main(["study", study, "--results", str(tmp_path), "-o", str(tmp_path / "o"),
                 "--calibration", "t1", "--name", "t", *argv]) == 2
    err = capsys.readouterr().err
    assert needle in err and "store it under another name (--name)" in err
    assert len(err.strip().splitlines()) == 1
    assert not ran and not (tmp_path / "o").exists()
    assert json.loads((tmp_path / "t.json").read_text()) == payload


def _sweep_result(case, name="run", status="finished", **measure):
    """A stored sweep result (OUT/results/NAME.json) of ``case`` as a sweep writes it."""
    d = json.loads(json.dumps(case.to_dict(), default=float))
    m = {"theta_x": 140.0, "theta_z": 139.0, "epsilon": 1.0, "wetting_state": "Cassie",
         "height": 1e-3, "time": 0.05, "equilibrium_reached": True, "n_stray": 0, **measure}
    return {"name": name, "status": status, "case": d, "measure": m, "wall_time": 900.0}


def test_imported_runs_match_only_the_same_droplet():
    from pfsph.studies.rough_store import match_imported
    cases = {f"hydrophobic_{s}": rough.rough_case(s, 0.0, placement="slow")
             for s in ("dual_rectangular_fine", "sinusoidal_fine")}
    # another name and speed guard: the same droplet
    other = rough.rough_case("sinusoidal_fine", 0.0, placement="slow", name="x", max_speed=9.0)
    got = match_imported([_sweep_result(other, "s")], cases)
    assert list(got) == ["hydrophobic_sinusoidal_fine"] and got["hydrophobic_sinusoidal_fine"]["name"] == "s"
    # anything else that differs is another experiment
    for changed in (rough.rough_case("sinusoidal_fine", 1e-7, placement="slow"),
                    rough.rough_case("sinusoidal_fine", 0.0, placement="contact"),
                    rough.rough_case("sinusoidal_medium", 0.0, placement="slow"),
                    rough.rough_case("sinusoidal_fine", 0.0, placement="slow", radius=0.7e-3)):
        with pytest.raises(CaseError, match="its case is none of this call's droplets"):
            match_imported([_sweep_result(changed, "bad")], cases)
    with pytest.raises(CaseError, match="status 'failed', not finished"):
        match_imported([_sweep_result(other, "f", status="failed")], cases)
    bare = _sweep_result(other, "m")
    del bare["measure"]["wetting_state"]
    with pytest.raises(CaseError, match="measure_sessile_run"):
        match_imported([bare], cases)
    with pytest.raises(CaseError, match="are the same droplet"):
        match_imported([_sweep_result(other, "a"), _sweep_result(other, "b")], cases)


def test_table2_with_every_droplet_imported_runs_nothing_and_stores_them(tmp_path, monkeypatch):
    def no_runs(*args, **kwargs):
        raise AssertionError("nothing should run")

    monkeypatch.setattr(rough, "_run", no_runs)
    _calibration(tmp_path)
    params = rough.calibrated_parameters(tmp_path, "t1")
    s = params["hydrophobic"]["solid_fluid_strength"]
    case = rough.rough_case("dual_rectangular_fine", s, fluid_fluid_strength=5.3e-6, placement="slow")
    out = rough.run_table2(tmp_path / "o", surfaces=("dual_rectangular_fine",),
                           wettabilities=("hydrophobic",), params=params, results_dir=tmp_path,
                           name="t2", placement="slow", progress=False,
                           imported=[_sweep_result(case, theta_x=141.0, wet_fraction=0.2)])
    (row,) = out["rows"]
    assert row["theta_x"] == 141.0 and row["state"] == "Cassie" and row["wet_fraction"] == 0.2
    assert row["wall_time"] == 900.0 and out["study_wall_time_s"] == 0.0
    assert json.loads((tmp_path / "t2.json").read_text())["rows"][0]["theta_x"] == 141.0
