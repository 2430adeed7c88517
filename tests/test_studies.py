"""Study machinery: fits, inverse calibration, the equilibrium stop rule."""
from __future__ import annotations

import json
import math

import numpy as np
import pytest

from pfsph.case import case_from_dict
from pfsph.run import run_case
from pfsph.studies.calibrate_cli import invert_angle
from pfsph.studies.common import linear_fit, standard_error
from pfsph.studies.surface_tension import fit_surface_tension


def test_young_laplace_fit_recovers_sigma():
    sigma = 0.07314
    rng = np.random.default_rng(5)
    radii = np.linspace(0.45e-3, 0.95e-3, 6)
    pts = [{"equivalent_radius": r, "pressure": 2 * sigma / r + 3.0 + rng.normal(0, 1.0)}
           for r in radii]
    fit = fit_surface_tension(pts)
    # noise of 1 Pa on ~150-320 Pa: sigma within a few standard errors, SE sensible
    assert abs(fit["sigma"] - sigma) < 4 * fit["sigma_se"]
    assert 1e-5 < fit["sigma_se"] < 2e-3
    exact = fit_surface_tension([{"equivalent_radius": r, "pressure": 2 * sigma / r}
                                 for r in radii])
    assert exact["sigma"] == pytest.approx(sigma, rel=1e-12)
    assert abs(exact["intercept"]) < 1e-9


def test_linear_fit_and_standard_error():
    a, b, se_a, se_b = linear_fit([0, 1, 2, 3], [1, 3, 5, 7])
    assert (a, b) == pytest.approx((1.0, 2.0))
    assert se_a < 1e-12 and se_b < 1e-12
    # Eq. 21: s / sqrt(n)
    v = [120.0, 122.0, 124.0, 121.0, 123.0]
    assert standard_error(v) == pytest.approx(np.std(v, ddof=1) / math.sqrt(5))


def test_invert_angle_interpolates_and_refuses_extrapolation():
    rows = [{"solid_fluid_strength": s, "theta": t}
            for s, t in [(0.0, 122.7), (1e-6, 100.9), (1.3e-6, 84.7), (2.8e-6, 72.8)]]
    assert invert_angle(rows, 100.9) == pytest.approx(1e-6)
    assert invert_angle(rows, 92.8) == pytest.approx(1.15e-6)
    with pytest.raises(ValueError, match="outside the measured range"):
        invert_angle(rows, 60.0)
    # angles not monotonic in s_sf (the damped advance scatters): interpolate between
    # neighbouring strengths that bracket the target, not across the curve
    noisy = [{"solid_fluid_strength": s, "theta": t}
             for s, t in [(1.0e-6, 124.0), (1.076e-6, 123.84), (1.12e-6, 118.83), (1.2e-6, 120.6)]]
    assert invert_angle(noisy, 122.7) == pytest.approx(
        1.076e-6 + (123.84 - 122.7) / (123.84 - 118.83) * 0.044e-6)
    # 120 deg is bracketed by (1.076, 1.12) and by (1.12, 1.2) e-6 N: the pair closer
    # together in s_sf (0.044e-6 against 0.08e-6 N) is taken
    assert invert_angle(noisy, 120.0) == pytest.approx(
        1.076e-6 + (123.84 - 120.0) / (123.84 - 118.83) * 0.044e-6)


def _free_droplet(tmp_path, overwrite=False, **equilibrium):
    case = case_from_dict({
        "resolution": {"lattice_spacing": 1e-4},
        "gravity": {"magnitude": 0.0},
        "bodies": [{"kind": "fluid_sphere", "centre": [0, 0, 0], "radius": 4e-4}],
        "time": {"time_step": 4e-6, "end_time": 6e-3},
        "relaxation": {"duration": 1e-3, "damping_time": 2e-5},
        "output": {"snapshot_every": 250},
        "equilibrium": equilibrium,
    })
    return run_case(case, tmp_path, progress=False, overwrite=overwrite)


def test_equilibrium_rule_stops_a_static_droplet(tmp_path):
    # a damped free droplet is static after the damping: a loose rule stops it at
    # the first check after min_time, a rule nobody can meet lets it run to the end
    stopped = _free_droplet(tmp_path / "a", check_every=5e-4, max_rms_speed=0.5, min_time=2e-3)
    meta = json.loads((tmp_path / "a" / "meta.json").read_text())
    assert stopped.status == "finished"
    assert meta["equilibrium"]["reached"] is True
    assert meta["equilibrium"]["time"] == pytest.approx(2e-3, abs=5e-4)
    assert stopped.time < 3e-3
    full = _free_droplet(tmp_path / "b", check_every=5e-4, max_rms_speed=1e-12)
    meta = json.loads((tmp_path / "b" / "meta.json").read_text())
    assert meta["equilibrium"]["reached"] is False
    assert full.time == pytest.approx(6e-3)
    assert len(meta["equilibrium"]["checks"]) == 11      # at 0.5, 1.0, ... 5.5 ms


def test_relaxation_damping_ramp():
    case = case_from_dict({
        "bodies": [{"kind": "fluid_sphere", "centre": [0, 0, 0], "radius": 4e-4}],
        "resolution": {"lattice_spacing": 1e-4},
        "time": {"time_step": 4e-6, "steps": 1},
        "relaxation": {"duration": 4e-3, "damping_time": 1e-5, "final_damping_time": 1e-3}})
    r = case.relaxation
    assert r.tau(0.0) == pytest.approx(1e-5)
    assert r.tau(2e-3) == pytest.approx(1e-4)          # geometric: halfway = sqrt(1e-5 1e-3)
    assert r.tau(4e-3) == pytest.approx(1e-3)
    plain = case_from_dict({**case.to_dict(), "relaxation": {"duration": 1e-3}})
    assert plain.relaxation.tau(5e-4) == plain.relaxation.damping_time == 1e-4


@pytest.fixture(scope="module")
def small_sessile(tmp_path_factory):
    """R0 = 0.3 mm droplets (925 particles) at the paper's resolution and parameters,
    released 2 dx above a smooth plate, 9 ms (4 ms after contact; the angle settles
    within ~2 ms at this size)."""
    from pfsph.measure.snapshot import measure_snapshot
    from pfsph.studies.table1 import sessile_case
    out = {}
    for ssf in (0.0, 1.3e-6, 2.8e-6):
        case = sessile_case(ssf, 2, radius=0.3e-3, end_time=0.009, min_time=0.009,
                            plate_half_width=0.8e-3)
        d = tmp_path_factory.mktemp(f"ssf{ssf:g}")
        assert run_case(case, d, progress=False).status == "finished"
        out[ssf] = measure_snapshot(d)
    return out


def test_small_sessile_droplet_partial_wetting_band(small_sessile):
    # stated band for pfsph at the paper's parameters (dx = 5e-5 m, s_ff = 3.5e-6 N,
    # summed solid density): s_sf = 0 gives partial wetting, 95-125 deg (measured
    # 107.8 deg at 12 ms); neither hovering (180) nor spreading flat
    m = small_sessile[0.0]
    assert 95.0 < m["theta"] < 125.0
    assert m["epsilon"] < 5.0
    assert m["n_stray"] == 0
    # the spherical-cap cross-check agrees with the circle fits
    assert abs(m["cap_angle"] - m["theta"]) < 6.0


def test_solid_fluid_attraction_wets_more(small_sessile):
    # s_sf = 2.8e-6 N (the paper's most hydrophilic plate) spreads the droplet much
    # further: pfsph measured 19.6 deg (paper, R0 = 0.8 mm: 72.8 deg; see the
    # Table I study for why pfsph wets more)
    assert small_sessile[2.8e-6]["theta"] < small_sessile[0.0]["theta"] - 40.0
    assert small_sessile[2.8e-6]["footprint_radius"] > small_sessile[0.0]["footprint_radius"]
    # and in between, in Table I's order: theta falls and the footprint grows with s_sf
    thetas = [small_sessile[s]["theta"] for s in (0.0, 1.3e-6, 2.8e-6)]
    feet = [small_sessile[s]["footprint_radius"] for s in (0.0, 1.3e-6, 2.8e-6)]
    assert thetas[0] > thetas[1] > thetas[2] and feet[0] < feet[1] < feet[2], (thetas, feet)


def test_report_shows_stored_studies_beside_the_paper(tmp_path):
    from pfsph.studies.common import store_result
    from pfsph.studies.report import write_report
    points = [{"radius": r, "equivalent_radius": r * 0.95, "pressure": 2 * 0.05 / (r * 0.95),
               "pressure_std": 1.0, "mean_density": 1170.0} for r in (5e-4, 7e-4, 1e-3)]
    fit = fit_surface_tension(points)
    store_result("surface_tension", {"lattice_spacing": 5e-5, "fluid_fluid_strength": 3.5e-6,
                                     "points": points, **fit, "paper_sigma": 0.07314,
                                     "study_wall_time_s": 1.0}, tmp_path / "results")
    path = write_report(tmp_path / "report" / "REPORT.md", tmp_path / "results")
    text = path.read_text()
    assert "σ = 50.00" in text and "paper 73.14 mN/m" in text and "-31.6 %" in text
    assert (tmp_path / "report" / "figures" / "surface_tension.png").stat().st_size > 1000

    # a film study (pfsph calibrate film-tension) gets its own section, its sigma the
    # mean of its films' and their spread
    films = [{"cells": c, "layers": n, "n_fluid": c * c * n, "thickness": 1e-3,
              "middle_density": 1190.0, "middle_normal_pressure": 0.5, "sigma": sig,
              "sigma_se": 1e-5, "sigma_kirkwood_buff": kb, "sigma_kirkwood_buff_se": 1e-4}
             for c, n, sig, kb in ((16, 20, 0.0630, 0.0652), (24, 30, 0.0634, 0.0668))]
    store_result("surface_tension_film", {"lattice_spacing": 5e-5, "fluid_fluid_strength": 3.5e-6,
                                          "films": films, "sigma": 0.0632, "sigma_spread": 2.8e-4,
                                          "sigma_kirkwood_buff": 0.066, "sigma_kirkwood_buff_spread": 1.1e-3,
                                          "paper_sigma": 0.07314, "run_wall_time_s": 10.0},
                 tmp_path / "results")
    text = write_report(tmp_path / "report" / "REPORT.md", tmp_path / "results").read_text()
    assert "Surface tension of planar films" in text and "sigma (energy route) = 63.20 mN/m" in text


def test_calibrate_contact_angle_needs_a_stored_study(tmp_path, capsys):
    from pfsph import cli
    status = cli.main(["calibrate", "contact-angle", "--target", "100", "--results",
                       str(tmp_path / "none")])
    assert status == 2
    assert "pfsph study table1" in capsys.readouterr().err


def test_rerun_over_an_old_run_starts_fresh_equilibrium_checks(tmp_path):
    # an overwritten output directory must not inherit the old run's checks (the first
    # check of the new run would otherwise be skipped or compared with the old angle)
    _free_droplet(tmp_path, check_every=5e-4, max_rms_speed=1e-12)
    again = _free_droplet(tmp_path, overwrite=True, check_every=5e-4, max_rms_speed=0.5,
                          min_time=2e-3)
    meta = json.loads((tmp_path / "meta.json").read_text())
    assert meta["equilibrium"]["reached"] is True
    assert [c["step"] for c in meta["equilibrium"]["checks"]][:2] == [125, 250]
    assert again.time < 3e-3


def test_table1_text_and_report_handle_strengths_the_paper_lacks(tmp_path):
    from pfsph.studies.common import store_result
    from pfsph.studies.report import write_report
    from pfsph.studies.table1 import format_study
    rows = [{"solid_fluid_strength": s, "theta": t, "theta_se": float("nan"), "epsilon": 0.5,
             "thetas": [t], "n_runs": 1, "n_failed": 0, "equilibrium_reached": [True],
             "simulated_times": [0.03], "cap_angles": [t], "paper_theta": p, "paper_epsilon": e,
             "wall_times": [300.0]}
            for s, t, p, e in ((2.8e-6, 85.7, 72.8, 0.8), (3.2e-6, 77.8, None, None),
                               (2.849e-6, 84.1, None, None))]
    result = {"lattice_spacing": 5e-5, "fluid_fluid_strength": 5.338e-6, "gaps_in_spacings": [2],
              "rows": rows, "study_wall_time_s": 600.0}
    text = format_study(result)
    assert "s_ff = 5.338e-06 N" in text and "+12.9" in text and "77.80" in text
    # a calibrated strength is printed to four digits, not rounded to the paper's two
    assert "2.849e-06" in text
    store_result("table1_calibrated_sff", result, tmp_path / "results")
    report = write_report(tmp_path / "report" / "REPORT.md", tmp_path / "results").read_text()
    assert "| 3.2e-06 | 77.8 |" in report and "s_ff = 5.338e-06 N" in report
    # a Table I study under another name, in the other solid density mode, gets its
    # own section, labelled with the mode
    store_result("table1_solid_reference", dict(result, model={"solid_density": "reference"}),
                 tmp_path / "results")
    assert "solid density reference" in format_study(dict(result, model={"solid_density": "reference"}))
    report = write_report(tmp_path / "report" / "REPORT.md", tmp_path / "results").read_text()
    assert "`table1_solid_reference`" in report and report.count("| 3.2e-06 | 77.8 |") == 2
    assert report.count("solid density reference (rho0, P = 0)") == 1
    # one brought in damped says so, in the text and in the report
    assert "release" in format_study(result)
    slow = dict(result, placement="slow")
    assert "brought in damped (slow) from gaps [2] dx" in format_study(slow)
    # an iterated calibration lists its steps and the one the rough studies take
    store_result("contact_angle_84.7deg_t1", dict(result, rows=rows[:1], calibration_history=[
        [2.8e-6, 87.5], [2.9e-6, 84.1], [2.95e-6, 85.7]]), tmp_path / "results")
    report = write_report(tmp_path / "report" / "REPORT.md", tmp_path / "results").read_text()
    assert ("Calibration steps (s_sf → θ0): 2.8e-06 N → 87.50°, 2.9e-06 N → 84.10°, "
            "2.95e-06 N → 85.70°; the rough studies take 2.9e-06 N (84.10°)") in report
    store_result("table1_slow", slow, tmp_path / "results")
    report = write_report(tmp_path / "report" / "REPORT.md", tmp_path / "results").read_text()
    assert report.count("brought in damped (`--placement slow`) from gaps [2] × dx") == 1


def test_model_options_reach_the_study_cases():
    # --kernel / --density-kernel / --eos-exponent of `calibrate surface-tension` and
    # `study table1` become the cases' [model] and [material] entries (LAMMPS' model)
    import argparse
    from pfsph.studies import cli as scli
    from pfsph.studies.surface_tension import free_droplet_case
    from pfsph.studies.common import model_label
    from pfsph.studies.table1 import sessile_case
    parser = argparse.ArgumentParser()
    scli.add_cli(parser.add_subparsers(dest="command"))
    for argv in (["calibrate", "surface-tension"], ["study", "table1"]):
        args = parser.parse_args(argv + ["--kernel", "lucy", "--density-kernel", "quartic",
                                         "--eos-exponent", "7"])
        kw = scli._model_kwargs(args)
        assert kw == {"kernel": "lucy", "density_kernel": "quartic",
                      "material": {"eos_exponent": 7.0}}
        assert scli._model_kwargs(parser.parse_args(argv)) == {}
    for case in (free_droplet_case(5e-4, **kw), sessile_case(0.0, 2, **kw)):
        assert case.model.kernel == "lucy" and case.model.density_kernel == "quartic"
        assert case.material.eos_exponent == 7.0
        assert case.material.sound_speed == 4.5          # the rest stays the paper's
    assert model_label({"model": {"kernel": "lucy", "density_kernel": "quartic"},
                        "eos_exponent": 7.0}) == ", kernel lucy (density sum: quartic), gamma = 7"
    assert model_label({"model": {"kernel": "wendland_c2"}, "eos_exponent": 3.0}) == ""


def _table1_part(tmp_path, name, rows, gaps, **setting):
    study = {"lattice_spacing": 5e-5, "fluid_fluid_strength": 5.338e-6, "placement": "slow",
             "eos_exponent": 3.0, "model": {"kernel": "wendland_c2", "density_kernel": "wendland_c2"},
             "gaps_in_spacings": gaps, "rows": rows, "study_wall_time_s": 1.0}
    study.update(setting)
    (tmp_path / f"{name}.json").write_text(json.dumps(study))


def _t1_row(s, thetas, gaps=None, eps=1.0):
    row = {"solid_fluid_strength": s, "theta": sum(thetas) / len(thetas), "theta_se": 0.0,
           "epsilon": eps, "thetas": thetas, "n_runs": len(thetas), "n_failed": 0,
           "equilibrium_reached": [True] * len(thetas), "simulated_times": [0.05] * len(thetas),
           "cap_angles": thetas, "paper_theta": None, "paper_epsilon": None,
           "wall_times": [100.0] * len(thetas)}
    if gaps is not None:
        row["gaps"] = gaps
    return row


def test_table1_merge_pools_the_release_heights_of_several_calls(tmp_path, capsys):
    from pfsph.cli import main
    from pfsph.studies import table1
    from pfsph.studies.common import standard_error
    # the 2 dx run in one call (a row stored before rows had "gaps"), the other four
    # heights of the same s_sf (given to 1e-5 relative less precisely) in another
    _table1_part(tmp_path, "a", [_t1_row(1.0762739e-6, [123.8], eps=0.5),
                                 _t1_row(2e-6, [100.0], eps=0.7)], [2])
    _table1_part(tmp_path, "b", [_t1_row(1.0763e-6, [124.2, 119.9, 119.3, 118.0], gaps=[1, 3, 4, 5],
                                         eps=1.0)], [1, 3, 4, 5])
    out = table1.merge_studies(["a", "b"], name="five", results_dir=tmp_path)
    row = out["rows"][0]
    assert row["gaps"] == [1, 2, 3, 4, 5] and row["thetas"] == [124.2, 123.8, 119.9, 119.3, 118.0]
    assert row["theta"] == pytest.approx(121.04)
    assert row["theta_se"] == pytest.approx(standard_error(row["thetas"]))
    assert row["epsilon"] == pytest.approx((0.5 + 4 * 1.0) / 5)
    assert row["sources"] == ["b", "a", "b", "b", "b"] and row["n_runs"] == 5
    assert row["solid_fluid_strength"] == 1.0762739e-6            # the first study's value
    assert [r["solid_fluid_strength"] for r in out["rows"]] == [1.0762739e-6, 2e-6]
    stored = json.loads((tmp_path / "five.json").read_text())
    assert stored["merged_from"] == ["a", "b"] and stored["gaps_in_spacings"] == [1, 2, 3, 4, 5]
    assert stored["placement"] == "slow"
    # only some strengths
    only = table1.merge_studies(["a", "b"], name="five2", results_dir=tmp_path, strengths=[2e-6])
    assert [r["solid_fluid_strength"] for r in only["rows"]] == [2e-6]
    # one run per gap; one setting; a row with failed runs and no gap record
    _table1_part(tmp_path, "c", [_t1_row(1.0763e-6, [120.0], gaps=[3])], [3])
    with pytest.raises(ValueError, match="gap 3 dx: in both"):
        table1.merge_studies(["a", "b", "c"], name="x", results_dir=tmp_path)
    _table1_part(tmp_path, "d", [_t1_row(1.0763e-6, [120.0], gaps=[6])], [6], placement="contact")
    with pytest.raises(ValueError, match="another setting"):
        table1.merge_studies(["a", "d"], name="x", results_dir=tmp_path)
    failed = _t1_row(3e-6, [90.0])
    failed["n_failed"] = 1
    _table1_part(tmp_path, "e", [failed], [1, 2])
    with pytest.raises(ValueError, match="no record"):
        table1.merge_studies(["e"], name="x", results_dir=tmp_path)
    # from the command line: its own name, a one-line error otherwise
    assert main(["study", "table1", "--merge", "a", "b", "--name", "five3", "--results",
                 str(tmp_path)]) == 0
    assert "121.04" in capsys.readouterr().out
    assert main(["study", "table1", "--merge", "a", "b", "--results", str(tmp_path)]) == 2
    assert main(["study", "table1", "--merge", "a", "b", "--name", "z", "--gaps", "2",
                 "--results", str(tmp_path)]) == 2
    assert main(["study", "table1", "--merge", "a", "missing", "--name", "y", "--results",
                 str(tmp_path)]) == 2
    assert "missing.json" in capsys.readouterr().err
