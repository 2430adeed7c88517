"""Study machinery: fits, inverse calibration, the equilibrium stop rule."""
from __future__ import annotations

import json
import math

import numpy as np
import pytest

from pfsph.case import case_from_dict
from pfsph.run import run_case
from pfsph.studies.cli import invert_angle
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


def _free_droplet(tmp_path, **equilibrium):
    case = case_from_dict({
        "resolution": {"lattice_spacing": 1e-4},
        "gravity": {"magnitude": 0.0},
        "bodies": [{"kind": "fluid_sphere", "centre": [0, 0, 0], "radius": 4e-4}],
        "time": {"time_step": 4e-6, "end_time": 6e-3},
        "relaxation": {"duration": 1e-3, "damping_time": 2e-5},
        "output": {"snapshot_every": 250},
        "equilibrium": equilibrium,
    })
    return run_case(case, tmp_path, progress=False)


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
    assert all(c["rms_speed"] >= 0 for c in meta["equilibrium"]["checks"])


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
