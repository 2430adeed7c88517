"""The time step in a run (Eq. 17): the adaptive dt, landing on the end time, and the
check of a fixed dt against the acceleration limit."""
from __future__ import annotations

import math

import numpy as np
import pytest

from pfsph.case import case_from_dict
from pfsph.run import run_case
from pfsph.simulation import Simulation, SimulationError


def _droplet(time, **extra):
    return case_from_dict({
        "resolution": {"lattice_spacing": 1e-4},
        "bodies": [{"kind": "fluid_sphere", "centre": [0.0, 6e-4, 0.0], "radius": 4e-4},
                   {"kind": "solid_plate", "x_range": [-8e-4, 8e-4], "z_range": [-8e-4, 8e-4],
                    "top": 0.0, "thickness": 4e-4}],
        "relaxation": {"duration": 1.0, "damping_time": 1e-4},
        "time": time, **extra})


def test_adaptive_step_is_safety_times_the_smallest_limit_of_the_state():
    sim = Simulation.from_case(_droplet({"time_step": "auto", "steps": 30, "safety": 0.5}))
    h, c = sim.case.resolution.support_radius, sim.case.material.sound_speed
    mu = sim.case.material.viscosity
    binding = set()
    for _ in range(30):
        # Eq. 17 from the state before the step, computed here from the arrays
        a_max = float(np.sqrt((sim.fluid_acc ** 2).sum(axis=1)).max())
        limits = (0.25 * h / (3 * c), 0.25 * math.sqrt(h / (3 * a_max)),
                  float(sim.fluid_rho.min()) * h**2 / (9 * mu))
        sim.step()
        assert sim.last_dt == pytest.approx(0.5 * min(limits), rel=1e-12)
        binding.add(int(np.argmin(limits)))
    # the lattice start's forces set dt first (Eq. 17b), the sound speed later (17a)
    assert binding == {0, 1}


def test_adaptive_run_lands_on_its_end_time(tmp_path):
    end = 2.5e-5
    result = run_case(_droplet({"time_step": "auto", "end_time": end}), tmp_path / "a",
                      progress=False)
    assert result.status == "finished"
    assert result.time == pytest.approx(end, rel=1e-12)
    with np.load(tmp_path / "a" / "diagnostics.npz") as d:
        assert d["time"][-1] == pytest.approx(end, rel=1e-12)
        assert np.all(np.diff(d["time"]) > 0)


def test_fixed_step_above_the_acceleration_limit_stops_the_run():
    # strong gravity: |a| = 1e6 m/s^2 gives 0.25 sqrt(h / 3|a|) = 2.7e-6 s < dt = 5e-6 s
    sim = Simulation.from_case(_droplet({"time_step": 5e-6, "steps": 3},
                                        gravity={"magnitude": 1e6}))
    with pytest.raises(SimulationError, match="exceeds the acceleration limit of Eq. 17b"):
        sim.step()
