"""Cox-Voinov plate withdrawal (pfsph.studies.cox_voinov): the face-angle measurement
on liquid surfaces of known slope, the alpha fit, and the set-up's geometry."""
from __future__ import annotations

import math

import numpy as np
import pytest

from pfsph.geometry import lattice_points
from pfsph.particles import build_particles
from pfsph.studies.cox_voinov import face_angles, fit_cox_voinov, withdrawal_case

DX = 5e-5


def _meniscus(theta_deg, curvature=0.0):
    """Liquid on both sides of a plate at 1.0 <= x <= 1.2 mm; the surface height at
    distance s from a face is y0 + s cot-slope + curvature s^2, i.e. it meets the
    face at theta (through the liquid)."""
    plate = lattice_points((1.0e-3, 0.3e-3, 0.0), (1.2e-3, 3e-3, 5.5e-4), DX)
    grid = lattice_points((0.0, DX, 0.0), (2.2e-3, 3e-3, 5.5e-4), DX)
    face_l, face_r = 1.0e-3 - 0.5 * DX, 1.2e-3 + 0.5 * DX
    s = np.where(grid[:, 0] < 1.1e-3, face_l - grid[:, 0], grid[:, 0] - face_r)
    slope = math.tan(math.radians(theta_deg - 90.0))
    surface = 2e-3 + slope * s + curvature * s ** 2
    liquid = grid[(s > 0) & (grid[:, 1] + 0.5 * DX <= surface)]
    return liquid, plate


@pytest.mark.parametrize("theta", [60.0, 75.0, 90.0, 110.0])
def test_face_angles_recover_a_known_contact_angle(theta):
    liquid, plate = _meniscus(theta, curvature=300.0)
    left, right, h_left, h_right = face_angles(liquid, plate, DX)
    # the staircase of a lattice surface limits the accuracy to about a degree
    assert left == pytest.approx(theta, abs=2.0) and right == pytest.approx(theta, abs=2.0)
    assert h_left == pytest.approx(2e-3, abs=DX) and h_right == pytest.approx(2e-3, abs=DX)


def test_cox_voinov_fit_recovers_alpha():
    ca = np.array([0.001, 0.002, 0.004, 0.008])
    theta0 = 85.0
    d3 = 12.0 * ca ** 0.95
    theta_r = np.degrees(np.cbrt(math.radians(theta0) ** 3 - d3))
    fit = fit_cox_voinov(ca, theta_r, theta0)
    assert fit["alpha"] == pytest.approx(0.95, abs=1e-9)
    assert fit["prefactor"] == pytest.approx(12.0, rel=1e-9)
    with pytest.raises(ValueError, match="at least two"):
        fit_cox_voinov(ca, [theta0 + 1] * 4, theta0)


def test_withdrawal_case_keeps_the_plate_submerged_and_moving():
    for speed in (0.0, 0.06, 0.5):
        case = withdrawal_case(speed, 1e-6)
        ps = build_particles(case)
        plate = ps.solid_positions[:, 1] > DX
        assert np.all(ps.solid_velocities[plate, 1] == speed)
        assert np.all(ps.solid_velocities[~plate] == 0.0)
        travel = speed * case.time.end_time
        # the lower edge stays >= 0.6 mm under the surface; the top inside the box
        assert ps.solid_positions[plate, 1].min() + travel <= 2.5e-3 - 6e-4 + 1e-12
        assert ps.solid_positions[plate, 1].max() + travel < case.domain.upper[1]
        expected = min(max(6e-3, 1.2e-3 / speed), 1.6e-3 / speed) if speed else 6e-3
        assert case.time.end_time == pytest.approx(expected)


def test_two_stage_study_pipeline_on_a_tiny_pool(tmp_path):
    """Stage 1 settles the pool with the plate at rest; each stage-2 run starts from its
    last snapshot with the plate moving at v = Ca sigma / mu."""
    from pfsph.case import load_case
    from pfsph.io.vtk import read_snapshot
    from pfsph.run import list_snapshots
    from pfsph.studies import cox_voinov
    params = {"fluid_fluid_strength": 7e-6, "surface_tension": 0.072, "lattice_spacing": 1e-4,
              "hydrophilic": {"solid_fluid_strength": 2e-6, "theta": 84.7, "verified": False}}
    result = cox_voinov.run_study(
        tmp_path / "cv", params=params, capillary_numbers=(0.0, 0.02), lattice_spacing=1e-4,
        progress=False, results_dir=tmp_path, pool_length=1.2e-3, depth_z=1.2e-3,
        pool_depth=1.5e-3, plate_thickness=4e-4, plate_clearance=4e-4, duration=2e-4,
        settle_duration=3e-4, settle_time=1e-4)
    assert [r["status"] for r in result["rows"]] == ["finished", "finished"]
    speed = 0.02 * 0.072 / 0.001296
    assert result["rows"][1]["speed"] == pytest.approx(speed)
    run2 = tmp_path / "cv" / "stage2" / "runs" / "Ca0.02"
    case2 = load_case(run2 / "case.toml")
    first = read_snapshot(list_snapshots(run2)[0])
    last = read_snapshot(list_snapshots(run2)[-1])
    settled = read_snapshot(list_snapshots(tmp_path / "cv" / "stage1" / "runs" / "Ca0")[-1])
    assert np.array_equal(first.positions, settled.positions)       # starts where stage 1 ended
    plate = (np.asarray(last.fields["kind"]) == 1) & (last.positions[:, 1] > 1e-4)
    lift = last.positions[plate, 1].min() - first.positions[plate, 1].min()
    assert lift == pytest.approx(speed * (last.time - first.time), rel=1e-9)
    assert case2.relaxation.duration == 0.0
    # theta_0: a control run from the same start, plate at rest, as long as the moving run
    control = tmp_path / "cv" / "stage2" / "runs" / "Ca0"
    case0 = load_case(control / "case.toml")
    assert case0.time.end_time == pytest.approx(case2.time.end_time)
    c_first, c_last = (read_snapshot(p) for p in (list_snapshots(control)[0], list_snapshots(control)[-1]))
    assert np.array_equal(c_first.positions, settled.positions)
    plate0 = (np.asarray(c_last.fields["kind"]) == 1) & (c_last.positions[:, 1] > 1e-4)
    assert np.array_equal(c_last.positions[plate0], c_first.positions[plate0])
    assert result["rows"][0]["theta"] == pytest.approx(
        cox_voinov.measure_withdrawal(control)["theta"])
    assert result["settle"]["theta"] == pytest.approx(
        cox_voinov.measure_withdrawal(tmp_path / "cv" / "stage1" / "runs" / "Ca0")["theta"])
    assert (tmp_path / "cox_voinov.json").exists()


def test_withdrawal_case_viscosity_and_travel_checks():
    from pfsph.case import Material
    assert withdrawal_case(0.01, 1e-6).material.viscosity == Material().viscosity
    thick = withdrawal_case(0.01, 1e-6, viscosity=0.1296, duration=0.01)
    assert thick.material.viscosity == 0.1296 and thick.time.end_time == 0.01
    # 0.5 m/s for 10 ms is 5 mm of travel in a 2.5 mm pool
    with pytest.raises(ValueError, match="lower edge"):
        withdrawal_case(0.5, 1e-6, duration=0.01)


def write_stand_in_calibration(directory, name="t1"):
    """A stored Table I study ``name`` and its surface-tension calibration in
    ``directory``, for a study's CLI (``--results DIRECTORY --calibration NAME``)."""
    import json
    rows = [{"solid_fluid_strength": s, "theta": t} for s, t in ((0.0, 130.0), (3e-6, 80.0))]
    (directory / f"{name}.json").write_text(json.dumps(
        {"lattice_spacing": DX, "fluid_fluid_strength": 5.3e-6, "rows": rows}))
    (directory / "surface_tension_calibration_1.json").write_text(json.dumps(
        {"fluid_fluid_strength": 5.3e-6, "sigma": 0.075}))


def _refused_cli_study(tmp_path, capsys, capillary_numbers):
    """Run `pfsph study cox-voinov` for 10 ms runs at these Ca on a stored stand-in
    calibration; return (exit status, stderr)."""
    from pfsph.cli import main
    write_stand_in_calibration(tmp_path)
    status = main(["study", "cox-voinov", "--results", str(tmp_path), "--calibration", "t1",
                   "-o", str(tmp_path / "o"), "--capillary-numbers", *capillary_numbers,
                   "--duration", "0.01"])
    return status, capsys.readouterr().err.strip()


def test_cox_voinov_cli_refuses_a_travel_the_pool_cannot_take(tmp_path, capsys):
    # Ca = 0.032 with water's viscosity: 1.85 m/s, 18 mm in 10 ms
    status, err = _refused_cli_study(tmp_path, capsys, ["0", "0.032"])
    assert status == 2 and "\n" not in err and "lower edge" in err
    assert not (tmp_path / "o").exists()      # refused before the settling run


def test_cox_voinov_cli_refuses_an_immersion_the_pool_cannot_take(tmp_path, capsys):
    # Ca = -0.004 with water's viscosity: 0.23 m/s, 2.3 mm in 10 ms, in a 2.5 mm pool
    status, err = _refused_cli_study(tmp_path, capsys, ["-0.004"])
    assert status == 2 and "\n" not in err and "--pool-depth" in err and "into the pool" in err
    assert not (tmp_path / "o").exists()      # refused before the settling run


def test_format_study_gives_no_error_bar_for_a_two_point_fit():
    from pfsph.studies.cox_voinov import format_study
    rows = [{"capillary_number": c, "speed": c, "theta": t, "theta_std": 1.0, "wall_time": 1.0}
            for c, t in ((0.0, 72.0), (0.008, 67.5), (0.064, 40.0))]
    fit = fit_cox_voinov([0.008, 0.064], [67.5, 40.0], 72.0)
    text = format_study({"wettability": "hydrophilic", "viscosity": 0.0389, "viscosity_factor": 30,
                         "parameters": {"hydrophilic": {"solid_fluid_strength": 2.8e-6}},
                         "rows": rows, "fit": fit, "monotonic": True})
    assert fit["points"] == 2 and "two points, no error bar" in text and "+-" not in text


def test_immersion_case_pushes_the_plate_down_and_keeps_it_off_the_floor():
    from pfsph.studies.cox_voinov import IMMERSION_FLOOR_GAP
    speed = -0.05
    case = withdrawal_case(speed, 1e-6, plate_clearance=1e-3, plate_above_pool=1.5e-3)
    ps = build_particles(case)
    plate = np.all(ps.solid_velocities == [0.0, speed, 0.0], axis=1)
    floor = np.all(ps.solid_velocities == 0.0, axis=1)
    assert plate.any() and np.all(plate | floor) and ps.solid_positions[floor, 1].max() <= 1e-12
    # 1.2 mm at 5 cm/s is 24 ms; the floor gap allows 1 mm - 6 dx = 0.7 mm, 14 ms
    assert case.time.end_time == pytest.approx((1e-3 - IMMERSION_FLOOR_GAP * DX) / -speed)
    travel = -speed * case.time.end_time
    bottom, top = ps.solid_positions[plate, 1].min(), ps.solid_positions[plate, 1].max()
    assert bottom - travel >= IMMERSION_FLOOR_GAP * DX - 1e-12      # still off the floor
    assert top - travel > 2.5e-3 + 2e-4                              # still out of the pool
    assert ps.fluid_positions[:, 1].max() <= 2.5e-3 + 1e-12 and top < case.domain.upper[1]
    with pytest.raises(ValueError, match="plate_clearance"):        # the default 0.3 mm
        withdrawal_case(speed, 1e-6)
    with pytest.raises(ValueError, match="floor"):
        withdrawal_case(speed, 1e-6, plate_clearance=1e-3, duration=0.02)
    with pytest.raises(ValueError, match="plate_above_pool"):
        withdrawal_case(speed, 1e-6, plate_clearance=1e-3, plate_above_pool=5e-4)
    with pytest.raises(ValueError, match="deepen"):
        withdrawal_case(0.0, 1e-6, plate_clearance=2.2e-3)


def test_cox_voinov_fit_of_advancing_runs():
    ca = np.array([-0.002, -0.004, -0.008])
    theta0 = 110.0
    theta_a = np.degrees(np.cbrt(math.radians(theta0) ** 3 + 5.0 * np.abs(ca) ** 0.9))
    fit = fit_cox_voinov(ca, theta_a, theta0)
    assert fit["alpha"] == pytest.approx(0.9, abs=1e-9) and fit["prefactor"] == pytest.approx(5.0)
    with pytest.raises(ValueError, match="apart"):
        fit_cox_voinov([-0.004, 0.004], [115.0, 105.0], theta0)
    with pytest.raises(ValueError, match="at least two"):       # advancing runs below theta_0
        fit_cox_voinov(ca, [theta0 - 1] * 3, theta0)


def test_immersion_study_shares_one_settled_pool(tmp_path):
    """With Ca < 0 every run (settling, control, immersion) has the plate's lower edge
    raised by the immersion travel; the immersed plate moves down at |Ca| sigma / mu."""
    from pfsph.case import load_case
    from pfsph.io.vtk import read_snapshot
    from pfsph.run import list_snapshots
    from pfsph.studies import cox_voinov
    params = {"fluid_fluid_strength": 7e-6, "surface_tension": 0.072, "lattice_spacing": 1e-4,
              "hydrophobic": {"solid_fluid_strength": 0.0, "theta": 120.0, "verified": False}}
    dx, duration = 1e-4, 2e-4
    result = cox_voinov.run_study(
        tmp_path / "cv", params=params, capillary_numbers=(-0.02,), lattice_spacing=dx,
        wettability="hydrophobic", progress=False, results_dir=tmp_path, name="cv_adv",
        pool_length=1.2e-3, depth_z=1.2e-3, pool_depth=1.6e-3, plate_thickness=4e-4,
        duration=duration, settle_duration=3e-4, settle_time=1e-4)
    speed = 0.02 * 0.072 / 0.001296
    travel = speed * duration
    assert [r["capillary_number"] for r in result["rows"]] == [0.0, -0.02]
    assert [r["status"] for r in result["rows"]] == ["finished", "finished"]
    assert result["rows"][1]["speed"] == pytest.approx(-speed)
    assert result["plate_clearance"] == pytest.approx(cox_voinov.IMMERSION_FLOOR_GAP * dx + travel)
    settled = read_snapshot(list_snapshots(tmp_path / "cv" / "stage1" / "runs" / "Ca0")[-1])
    plate0 = (np.asarray(settled.fields["kind"]) == 1) & (settled.positions[:, 1] > dx)
    # the settled pool's plate already has the raised lower edge
    assert settled.positions[plate0, 1].min() == pytest.approx(result["plate_clearance"], abs=dx)
    for k in ("Ca0", "Ca-0.02"):
        run = tmp_path / "cv" / "stage2" / "runs" / k
        first = read_snapshot(list_snapshots(run)[0])
        assert np.array_equal(first.positions, settled.positions)
    adv = tmp_path / "cv" / "stage2" / "runs" / "Ca-0.02"
    first, last = (read_snapshot(p) for p in (list_snapshots(adv)[0], list_snapshots(adv)[-1]))
    def plate_bottom(snap):
        return snap.positions[(np.asarray(snap.fields["kind"]) == 1) & (snap.positions[:, 1] > dx), 1].min()
    drop = plate_bottom(first) - plate_bottom(last)
    assert drop == pytest.approx(speed * (last.time - first.time), rel=1e-9)
    assert plate_bottom(last) >= cox_voinov.IMMERSION_FLOOR_GAP * dx - 1e-9
    assert load_case(adv / "case.toml").time.end_time == pytest.approx(duration)
    assert "fit_advancing" in result and result["fit"] is None
    text = cox_voinov.format_study(result)
    assert "advancing angle" in text and "alpha (advancing) = (not enough runs)" in text
    assert "alpha (receding)" not in text            # no receding run in this study


def test_the_pool_runs_with_the_calibrations_solid_density(tmp_path):
    # a calibration made with the reference solid density: its s_sf gives theta_0 only
    # with that mode, so the plate, the floor and every run of the study take it
    from pfsph.case import load_case
    from pfsph.studies import cox_voinov
    assert withdrawal_case(0.0, 1e-6).model.solid_density == "summation"
    assert withdrawal_case(0.0, 1e-6, solid_density="reference").model.solid_density == "reference"
    params = {"fluid_fluid_strength": 7e-6, "surface_tension": 0.072, "lattice_spacing": 1e-4,
              "solid_density": "reference",
              "hydrophobic": {"solid_fluid_strength": 2e-6, "theta": 121.6, "verified": True}}
    result = cox_voinov.run_study(
        tmp_path / "cv", params=params, capillary_numbers=(0.0, 0.02), wettability="hydrophobic",
        lattice_spacing=1e-4, progress=False, results_dir=tmp_path, pool_length=1.2e-3,
        depth_z=1.2e-3, pool_depth=1.5e-3, plate_thickness=4e-4, plate_clearance=4e-4,
        duration=1e-4, settle_duration=1e-4, settle_time=5e-5)
    runs = [tmp_path / "cv" / "stage1" / "runs" / "Ca0",
            *(tmp_path / "cv" / "stage2" / "runs" / k for k in ("Ca0", "Ca0.02"))]
    assert [load_case(r / "case.toml").model.solid_density for r in runs] == ["reference"] * 3
    assert result["solid_density"] == "reference"
    assert "solid density reference (rho0, P = 0)" in cox_voinov.format_study(result)
