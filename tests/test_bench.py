"""``pfsph bench``: the reference case, the consistency of what it reports, bad options."""
from __future__ import annotations

import json
import math
import statistics

import pytest

from pfsph.bench import reference_case, run_benchmark
from pfsph.cli import main
from pfsph.particles import build_particles


def test_reference_case_is_the_anchor_droplet():
    # R0 = 0.8 mm on the 5e-5 m lattice above a 4 x 4 x 0.2 mm plate (SPEC.md, anchor)
    case = reference_case()
    p = build_particles(case)
    dx = case.resolution.lattice_spacing
    assert p.n_fluid == pytest.approx(4 / 3 * math.pi * (0.8e-3 / dx) ** 3, rel=0.01)
    assert p.n_solid == (round(4e-3 / dx) + 1) ** 2 * round(2e-4 / dx + 1)
    assert p.fluid_positions[:, 1].min() > 0.0       # released above the plate top
    # the model LAMMPS runs: both engines follow the same trajectory
    m = case.model
    assert (m.kernel, m.density_kernel, m.pair_force, case.material.eos_exponent) == (
        "lucy", "quartic", "table", 7.0)


def test_benchmark_reports_what_it_timed(tmp_path, capsys):
    path = tmp_path / "bench.json"
    assert main(["bench", "--steps", "3", "--repeats", "2", "--no-scaling", "--json",
                 str(path)]) == 0
    out = json.loads(path.read_text())
    printed = capsys.readouterr().out.strip().splitlines()
    assert len(out["pfsph_s_per_step_all"]) == len(out["lammps_s_per_step_all"]) == 2
    assert out["ratio"] == pytest.approx(out["lammps_s_per_step"] / out["pfsph_s_per_step"])
    assert out["pfsph_s_per_step"] == statistics.median(out["pfsph_s_per_step_all"])
    assert out["lammps_s_per_step"] == statistics.median(out["lammps_s_per_step_all"])
    p = build_particles(reference_case())
    assert (out["n_fluid"], out["n_solid"]) == (p.n_fluid, p.n_solid)
    assert printed[-1] == f"pfsph / LAMMPS speed ratio: {out['ratio']:.2f}"


@pytest.mark.parametrize("flag", ["--steps", "--repeats", "--np", "--threads", "--scaling-steps"])
def test_bad_bench_options_give_one_line(flag, capsys):
    assert main(["bench", flag, "0", "--no-lammps"]) == 2
    err = capsys.readouterr().err.strip()
    assert err == f"pfsph: error: {flag} 0: must be at least 1"


def test_run_benchmark_rejects_zero_repeats():
    with pytest.raises(ValueError, match="at least 1"):
        run_benchmark(repeats=0, with_lammps=False, scaling=False)
