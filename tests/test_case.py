"""Case validation (pfsph.case): one-line CaseErrors for bad input, derived defaults,
and the to_dict -> TOML -> case_from_dict round trip."""
from __future__ import annotations

import copy
import math
import tomllib

import pytest
import tomli_w

from pfsph.case import CaseError, case_from_dict, load_case
from pfsph.integrator import sound_speed_limit
from pfsph.particles import build_particles
from case_edits import set_body, set_section

DX = 1e-4
H = 3.42 * DX                       # default support radius at DX
DT_LIMIT = 0.25 * H / (3 * 4.5)     # Eq. 17a with the default sound speed (6.333e-6 s)


def tiny() -> dict:
    """A small valid case: droplet of radius 4e-4 m resting above a plate."""
    return {
        "case": {"name": "tiny"},
        "resolution": {"lattice_spacing": DX},
        "bodies": [
            {"kind": "fluid_sphere", "centre": [0.0, 6e-4, 0.0], "radius": 4e-4},
            {"kind": "solid_plate", "x_range": [-8e-4, 8e-4], "z_range": [-8e-4, 8e-4],
             "top": 0.0, "thickness": 4e-4},
        ],
        "time": {"time_step": 2e-6, "steps": 60},
    }


def modified(change) -> dict:
    d = tiny()
    change(d)
    return d




def _pop(section, key):
    def change(d):
        d[section].pop(key)
    return change


def test_tiny_case_is_valid_and_builds():
    case = case_from_dict(tiny())
    p = build_particles(case)
    assert p.n_fluid > 100 and p.n_solid > 100


# (id, change, stage, substrings the one-line message must contain)
#   stage "case": case_from_dict raises; "particles": build_particles raises
BAD = [
    ("support_radius_below_dx", set_section("resolution", support_radius=5e-5), "case",
     ["resolution.support_radius", "5e-05", "larger than", "lattice_spacing"]),
    ("support_radius_equal_dx", set_section("resolution", support_radius=DX), "case",
     ["resolution.support_radius", "0.0001", "larger than"]),
    ("droplet_in_plate", set_body(0, centre=[0.0, 2e-4, 0.0]), "particles",
     ["bodies", "overlaps the solid", "move the fluid body"]),
    ("droplet_below_plate_top", set_body(0, centre=[0.0, -2e-4, 0.0]), "particles",
     ["bodies", "overlaps the solid"]),
    ("negative_viscosity", set_section("material", viscosity=-1e-3), "case",
     ["material.viscosity", "-0.001", ">= 0"]),
    ("time_step_above_eq17a", set_section("time", time_step=7e-6), "case",
     ["time.time_step", "7e-06", "Eq. 17a", f"{DT_LIMIT:.4g}"]),
    ("time_step_far_above_eq17a", set_section("time", time_step=1e-3), "case",
     ["time.time_step", "0.001", "Eq. 17a"]),
    ("unknown_key_in_section", set_section("time", stepz=3), "case",
     ["time.stepz", "unknown key", "steps", "end_time"]),
    ("unknown_key_in_body", set_body(0, colour="blue"), "case",
     ["bodies[0].colour", "unknown key", "radius"]),
    ("unknown_section", set_section("solver", threads=2), "case",
     ["[solver]", "unknown section", "resolution", "material"]),
    ("string_for_number", set_section("resolution", lattice_spacing="1e-4"), "case",
     ["resolution.lattice_spacing", "'1e-4'", "must be a number"]),
    ("string_for_number_material", set_section("material", sound_speed="fast"), "case",
     ["material.sound_speed", "'fast'", "must be a number"]),
    ("string_for_time_step", set_section("time", time_step="small"), "case",
     ["time.time_step", "'small'", "number", "'auto'"]),
    ("bool_for_number", set_section("material", viscosity=True), "case",
     ["material.viscosity", "True", "must be a number"]),
    ("float_for_steps", set_section("time", steps=60.5), "case",
     ["time.steps", "60.5", "whole number"]),
    ("plate_thinner_than_h", set_body(1, thickness=2e-4), "case",
     ["bodies[1].thickness", "0.0002", "support_radius", f"{H:g}"]),
    ("neither_steps_nor_end_time", _pop("time", "steps"), "case",
     ["time", "steps", "end_time", "exactly one"]),
    ("both_steps_and_end_time", set_section("time", end_time=1e-3), "case",
     ["time.steps = 60", "time.end_time = 0.001", "exactly one"]),
    ("unknown_kernel", set_section("model", kernel="cubic_spline"), "case",
     ["model.kernel", "'cubic_spline'", "'wendland_c2'", "'lucy'"]),
    ("table_inner_radius_at_h", set_section("model", pair_force="table", table_inner_radius=H * (1 - 1e-7)),
     "case", ["model.table_inner_radius", "support_radius", "1 - 1e-6"]),
    ("unknown_solid_density", set_section("model", solid_density="mirror"), "case",
     ["model.solid_density", "'mirror'", "'summation'", "'reference'", "'extrapolated'", "'floored'"]),
    ("body_outside_domain",
     set_section("domain", lower=[-1e-3, -1e-3, -1e-3], upper=[1e-3, 8e-4, 1e-3]), "case",
     ["bodies[0]", "domain box", "axis y", "0.001", "0.0008"]),
    ("ramp_longer_than_relaxation",
     set_section("relaxation", duration=1e-3, damping_time=1e-5, final_damping_time=1e-3,
                 ramp_time=2e-3), "case",
     ["relaxation.ramp_time", "0.002", "must not exceed", "relaxation.duration = 0.001"]),
    ("gravity_above_not_a_number", set_section("gravity", above="top"), "case",
     ["gravity.above", "'top'", "must be a number"]),
    ("gravity_above_with_extrapolated_walls",
     lambda d: d.update(gravity={"above": 1e-4}, model={"solid_density": "extrapolated"}), "case",
     ["gravity.above = 0.0001", "'extrapolated'", "body force on all"]),
    ("periodic_without_bounds", set_section("domain", periodic_x=True), "case",
     ["domain.periodic_x", "domain.lower", "domain.upper"]),
    ("periodic_with_lower_only",
     set_section("domain", periodic_z=True, lower=[-2e-3, -2e-3, -2e-3]), "case",
     ["domain.periodic_z", "domain.upper"]),
]


@pytest.mark.parametrize("change, stage, needles", [b[1:] for b in BAD], ids=[b[0] for b in BAD])
def test_bad_input_gives_one_line_case_error(change, stage, needles):
    data = modified(change)
    with pytest.raises(CaseError) as info:
        case = case_from_dict(data)
        assert stage == "particles", "case_from_dict accepted the bad case"
        build_particles(case)
    message = str(info.value)
    assert "\n" not in message and message.strip() == message
    for needle in needles:
        assert needle in message, f"{needle!r} missing from {message!r}"


def test_case_error_is_a_value_error_and_load_case_reports_the_field(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text(tomli_w.dumps(modified(set_section("material", viscosity=-2.0))))
    with pytest.raises(ValueError, match=r"^material\.viscosity = -2(\.0)?: must be >= 0$"):
        load_case(path)
    path.write_text("[time\nsteps = 3\n")
    with pytest.raises(CaseError, match="not valid TOML") as info:
        load_case(path)
    assert "\n" not in str(info.value) and "bad.toml" in str(info.value)


def test_time_step_at_the_eq17a_limit_is_accepted_just_above_rejected():
    assert sound_speed_limit(H, 4.5) == pytest.approx(DT_LIMIT, rel=1e-12)
    ok = case_from_dict(modified(set_section("time", time_step=0.999 * DT_LIMIT)))
    assert ok.time.time_step == pytest.approx(0.999 * DT_LIMIT)
    with pytest.raises(CaseError, match="Eq. 17a"):
        case_from_dict(modified(set_section("time", time_step=1.001 * DT_LIMIT)))
    # the limit follows h and c: a larger h allows the larger step
    big_h = case_from_dict(modified(lambda d: (d["resolution"].update(support_radius=4e-4),
                                               d["bodies"][1].update(thickness=4e-4),
                                               d["time"].update(time_step=7e-6))))
    assert big_h.time.time_step == 7e-6


# ------------------------------------------------------------------ defaults
@pytest.mark.parametrize("dx", [5e-5, 1e-4, 2e-4])
def test_support_radius_and_mass_follow_lattice_spacing(dx):
    d = tiny()
    d["resolution"] = {"lattice_spacing": dx}
    d["bodies"] = [{"kind": "fluid_sphere", "centre": [0, 0, 0], "radius": 5e-4}]
    d["time"] = {"time_step": "auto", "steps": 5}
    case = case_from_dict(d)
    assert case.resolution.lattice_spacing == dx
    assert case.resolution.support_radius == pytest.approx(3.42 * dx, rel=1e-12)
    assert case.resolution.particle_mass == pytest.approx(1000.0 * dx**3, rel=1e-12)
    assert case.forces.fluid_fluid_strength == pytest.approx(3.5e-6 * dx / 5e-5, rel=1e-12)


def test_mass_default_uses_reference_density():
    case = case_from_dict(modified(set_section("material", reference_density=998.0)))
    assert case.resolution.particle_mass == pytest.approx(998.0 * DX**3, rel=1e-12)


def test_resolution_and_strength_defaults_are_overridable():
    d = modified(lambda d: (d["resolution"].update(support_radius=4.2e-4, particle_mass=2.5e-9),
                            d.update(forces={"fluid_fluid_strength": 1.25e-6}),
                            d["bodies"][1].update(thickness=4.2e-4)))
    case = case_from_dict(d)
    assert case.resolution.support_radius == 4.2e-4
    assert case.resolution.particle_mass == 2.5e-9
    assert case.forces.fluid_fluid_strength == 1.25e-6
    # the other pair-force parameters keep the paper's values
    assert case.forces.fluid_fluid_ratio == 8.0
    assert case.forces.solid_fluid_ratio == 24.0


@pytest.mark.parametrize("inclination", [0.0, 30.0, 60.0, -45.0, 90.0])
def test_gravity_from_inclination(inclination):
    case = case_from_dict(modified(set_section("gravity", inclination_deg=inclination)))
    a = math.radians(inclination)
    expected = (9.81 * math.sin(a), -9.81 * math.cos(a), 0.0)
    assert case.gravity == pytest.approx(expected, abs=1e-12)
    assert math.hypot(*case.gravity) == pytest.approx(9.81)


def test_gravity_default_magnitude_vector_and_conflict():
    assert case_from_dict(tiny()).gravity == pytest.approx((0.0, -9.81, 0.0))
    g = case_from_dict(modified(set_section("gravity", magnitude=2.0, inclination_deg=30.0))).gravity
    assert g == pytest.approx((1.0, -math.sqrt(3.0), 0.0))
    assert case_from_dict(modified(set_section("gravity", vector=[1, 2, 3]))).gravity == (1.0, 2.0, 3.0)
    with pytest.raises(CaseError, match="gravity") as info:
        case_from_dict(modified(set_section("gravity", vector=[0, -1, 0], inclination_deg=10.0)))
    assert "\n" not in str(info.value)
    with pytest.raises(CaseError, match=r"gravity\.inclination_deg = 120"):
        case_from_dict(modified(set_section("gravity", inclination_deg=120.0)))


def test_relaxation_tau_ramps_geometrically_then_holds():
    from pfsph.case import Relaxation
    whole = Relaxation(duration=1e-3, damping_time=1e-5, final_damping_time=1e-3)
    assert whole.tau(0.0) == pytest.approx(1e-5) and whole.tau(1e-3) == pytest.approx(1e-3)
    assert whole.tau(5e-4) == pytest.approx(1e-4)          # the geometric mean halfway
    held = Relaxation(duration=1e-3, damping_time=1e-5, final_damping_time=1e-3, ramp_time=4e-4)
    assert held.tau(2e-4) == pytest.approx(1e-4)
    assert held.tau(4e-4) == pytest.approx(1e-3) == held.tau(9e-4)
    assert Relaxation(duration=1e-3, damping_time=2e-5).tau(7e-4) == 2e-5


# ------------------------------------------------------------------ round trip
def _round_trip_cases():
    yield "tiny", tiny()
    yield "adaptive_end_time", modified(lambda d: d.update(
        time={"time_step": "auto", "end_time": 1e-4, "safety": 0.5},
        gravity={"magnitude": 9.81, "inclination_deg": 25.0},
        relaxation={"duration": 1e-3, "damping_time": 2e-5, "final_damping_time": 8e-4,
                    "ramp_time": 4e-4},
        guard={"max_compression": 0.2, "on_leave": "stop"},
        output={"snapshot_every": 7, "checkpoint_every": 11, "keep_checkpoints": 3},
        model={"kernel": "lucy", "solid_density": "reference", "neighbour_skin": 0.2},
        forces={"solid_fluid_strength": 1e-6}))
    yield "fixed_step_end_time", modified(lambda d: d.update(time={"time_step": 3e-6,
                                                                   "end_time": 1e-4}))
    yield "periodic_box", {
        "case": {"name": "film", "seed": 7},
        "resolution": {"lattice_spacing": DX, "support_radius": 3.5e-4},
        "material": {"viscosity": 0.002, "sound_speed": 5.0},
        "domain": {"lower": [0.0, -1e-3, 0.0], "upper": [1e-3, 2e-3, 1e-3],
                   "periodic_x": True, "periodic_z": True},
        "bodies": [
            {"kind": "fluid_box", "lower": [0.0, 0.0, 0.0], "upper": [1e-3, 5e-4, 1e-3],
             "velocity": [0.01, 0.0, 0.0]},
            {"kind": "solid_plate", "x_range": [0.0, 1e-3], "z_range": [0.0, 1e-3],
             "top": -1e-4, "thickness": 4e-4},
        ],
        "gravity": {"vector": [0.0, 0.0, 0.0]},
        "time": {"steps": 3},
    }
    yield "pressed_from_above", modified(lambda d: d.update(
        gravity={"vector": [0.0, -200.0, 0.0], "above": 5e-4}))


@pytest.mark.parametrize("data", [c[1] for c in _round_trip_cases()],
                         ids=[c[0] for c in _round_trip_cases()])
def test_to_dict_toml_round_trip(data):
    case = case_from_dict(copy.deepcopy(data))
    resolved = case.to_dict()
    text = tomli_w.dumps(resolved)
    again = case_from_dict(tomllib.loads(text))
    assert again.to_dict() == resolved
    assert again == case
    # and the resolved form is a fixed point: a third pass changes nothing
    assert tomli_w.dumps(again.to_dict()) == text


def test_round_trip_through_load_case_file(tmp_path):
    case = case_from_dict(tiny())
    path = tmp_path / "resolved.toml"
    path.write_text(tomli_w.dumps(case.to_dict()))
    loaded = load_case(path)
    assert loaded.to_dict() == case.to_dict()
    assert loaded.name == "tiny"          # the [case] name, not the file stem
    assert loaded.source == str(path)


def test_initial_snapshot_starts_from_its_particles(tmp_path):
    """[initial] snapshot: particles (and fluid velocities) come from the snapshot, the
    changed parameters from the case; relative paths follow the case file; the stored
    case.toml reloads; bad paths and particles outside the domain are one-line errors."""
    import numpy as np
    from pfsph.io.vtk import read_snapshot
    from pfsph.run import list_snapshots, run_case
    d = tiny()
    d["time"] = {"time_step": 2e-6, "steps": 20}
    d["output"] = {"snapshot_every": 10}
    run_case(case_from_dict(d), tmp_path / "a", progress=False)
    last = list_snapshots(tmp_path / "a")[-1]
    snap = read_snapshot(last)
    e = copy.deepcopy(d)
    e["forces"] = {"solid_fluid_strength": 2e-6}
    e["initial"] = {"snapshot": str(last.relative_to(tmp_path))}
    case_file = tmp_path / "b.toml"
    case_file.write_text(tomli_w.dumps(e))
    case = load_case(case_file)
    assert case.initial_snapshot == str(last.resolve())
    ps = build_particles(case)
    kind = np.asarray(snap.fields["kind"])
    assert np.array_equal(ps.fluid_positions, snap.positions[kind == 0])
    assert np.array_equal(ps.fluid_velocities, snap.fields["velocity"][kind == 0])
    assert np.array_equal(ps.solid_positions, snap.positions[kind == 1])
    assert np.abs(ps.fluid_velocities).max() > 0          # a moving state, not the lattice
    assert case_from_dict(tomllib.loads(tomli_w.dumps(case.to_dict()))) == case
    e["initial"] = {"snapshot": "nowhere.vtu"}
    with pytest.raises(CaseError, match=r"initial.snapshot = 'nowhere.vtu'"):
        case_from_dict(e, base_dir=tmp_path)
    e["initial"] = {"snapshot": str(last)}
    e["domain"] = {"lower": [-1e-3, -1e-3, -1e-3], "upper": [1e-3, 8e-4, 1e-3]}
    e["bodies"][0].update(centre=[0.0, 6e-4, 0.0], radius=1e-4)   # fits; the snapshot does not
    with pytest.raises(CaseError, match="outside the domain box"):
        build_particles(case_from_dict(e))


def test_every_example_case_file_is_valid():
    from pathlib import Path
    root = Path(__file__).resolve().parents[1] / "examples"
    cases = [p for p in sorted(root.glob("*.toml")) if not p.name.startswith("sweep")]
    assert len(cases) >= 3
    for path in cases:
        case = load_case(path)
        ps = build_particles(case)
        assert ps.n_fluid > 0 and ps.n_solid > 0, path.name
