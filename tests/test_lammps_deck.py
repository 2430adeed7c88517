"""LAMMPS export: pair-force table, data file, input deck and a tiny real LAMMPS run.

LAMMPS (PyPI ``lammps`` + ``mpich``) is a test dependency (``pfsph[test]``); nothing
here is skipped.  The real runs are ~1200 atoms for 20 steps (well under a second of
loop time each).
"""
from __future__ import annotations

import io
import re

import numpy as np
import pytest
from scipy.integrate import quad

from pfsph.forces import pair_force_curve
from pfsph.lammps import (
    LammpsNotAvailable,
    PairTableKeywords,
    find_lammps,
    run_deck,
    write_data_file,
    write_input_script,
    write_pair_table,
)
from pfsph.forces import pair_energy_curve

# Paper values (SPEC.md §1)
SPACING = 5e-5
SUPPORT_RADIUS = 1.71e-4
PARTICLE_MASS = 1.25e-10
REFERENCE_DENSITY = 1000.0
SOUND_SPEED = 4.5
VISCOSITY = 0.001296
FLUID_FLUID_STRENGTH, FLUID_FLUID_RATIO = 3.5e-6, 8.0
SOLID_FLUID_STRENGTH, SOLID_FLUID_RATIO = 1.3e-6, 24.0


# --------------------------------------------------------------------------- parsing


def read_table_sections(path) -> dict:
    """Parse a pair_style table file into {keyword: (header tokens, array (n, 4))}."""
    lines = path.read_text().splitlines()
    sections = {}
    i = 0
    while i < len(lines):
        line = lines[i].strip()
        if not line or line.startswith("#"):
            i += 1
            continue
        keyword = line
        header = lines[i + 1].split()
        n = int(header[header.index("N") + 1])
        block = "\n".join(lines[i + 3:i + 3 + n])
        sections[keyword] = (header, np.loadtxt(io.StringIO(block)).reshape(n, 4))
        i += 3 + n
    return sections


def read_data_sections(path) -> tuple[list[str], dict]:
    """Parse a LAMMPS data file into (header lines, {section name: array})."""
    lines = path.read_text().splitlines()
    names = ("Masses", "Atoms", "Velocities")
    starts = [i for i, line in enumerate(lines) if line.split("#")[0].strip() in names]
    header = lines[1:starts[0]]
    sections = {}
    for k, start in enumerate(starts):
        stop = starts[k + 1] if k + 1 < len(starts) else len(lines)
        body = "\n".join(line for line in lines[start + 1:stop] if line.strip())
        sections[lines[start].split("#")[0].strip()] = np.loadtxt(io.StringIO(body), ndmin=2)
    return header, sections


def lattice_block(counts, spacing, origin) -> np.ndarray:
    """Cubic-lattice points: counts = (nx, ny, nz), first point at origin."""
    axes = [origin[a] + spacing * np.arange(counts[a]) for a in range(3)]
    grid = np.meshgrid(*axes, indexing="ij")
    return np.column_stack([g.ravel() for g in grid])


# --------------------------------------------------------------------------- (a) table


@pytest.fixture(scope="module")
def table(tmp_path_factory):
    path = tmp_path_factory.mktemp("table") / "pf.table"
    keywords = write_pair_table(path, SUPPORT_RADIUS, FLUID_FLUID_STRENGTH,
                                FLUID_FLUID_RATIO, SOLID_FLUID_STRENGTH,
                                SOLID_FLUID_RATIO, n_points=2000)
    return path, keywords, read_table_sections(path)


def test_table_keywords_and_headers(table):
    path, keywords, sections = table
    assert keywords == PairTableKeywords("FF", "SF")
    assert set(sections) == {"FF", "SF"}
    for header, data in sections.values():
        assert header[0] == "N" and int(header[1]) == 2000 and header[2] == "RSQ"
        r_lo, r_hi = float(header[3]), float(header[4])
        assert r_lo == pytest.approx(SUPPORT_RADIUS / 2000, rel=1e-15)  # anchor default
        assert r_hi == SUPPORT_RADIUS
        np.testing.assert_array_equal(data[:, 0], np.arange(1, 2001))
        # the RSQ keyword: nodes evenly spaced in r^2 from rlo^2 to rhi^2
        np.testing.assert_allclose(data[:, 1] ** 2, np.linspace(r_lo**2, r_hi**2, 2000),
                                   rtol=1e-13, atol=0.0)


@pytest.mark.parametrize("keyword, strength, ratio", [
    ("FF", FLUID_FLUID_STRENGTH, FLUID_FLUID_RATIO),
    ("SF", SOLID_FLUID_STRENGTH, SOLID_FLUID_RATIO),
])
def test_table_force_and_energy(table, keyword, strength, ratio):
    _, _, sections = table
    r, energy, force = sections[keyword][1][:, 1:].T
    h = SUPPORT_RADIUS

    # F column is the package's pair force at the listed r (17-digit round trip)
    np.testing.assert_array_equal(force, pair_force_curve(r, h, strength, ratio))
    assert force[-1] == 0.0

    # E(h) = 0 and -dE/dr = F: secant slopes of E between neighbouring nodes against F
    # at the segment midpoint (the table is evenly spaced in r^2, so the segments are
    # short, 4e-4 h, except near r = 0); checked where r > h/10.
    assert energy[-1] == 0.0
    secant = -(energy[1:] - energy[:-1]) / (r[1:] - r[:-1])
    mid = 0.5 * (r[1:] + r[:-1])
    far = mid > 0.1 * h
    np.testing.assert_allclose(secant[far], pair_force_curve(mid[far], h, strength, ratio),
                               rtol=0.0, atol=1e-5 * np.max(np.abs(force)))

    # E is the integral of F from r to h: independent quadrature at a few radii
    # (breakpoints h/4, h/2 passed to quad), tolerance 1e-10 max|E|.
    for radius in np.linspace(r[0], h, 9):
        reference, _ = quad(lambda x: pair_force_curve(x, h, strength, ratio), radius, h,
                            points=[h / 4, h / 2], epsabs=0.0, epsrel=1e-13, limit=200)
        assert pair_energy_curve(radius, h, strength, ratio) == pytest.approx(
            reference, rel=0.0, abs=1e-10 * np.max(np.abs(energy)))

    # LAMMPS' own secant check (pair_table.cpp) may flag only inflection points of E,
    # i.e. the extremum of F; the force minimum is the only one inside the table.
    f_left = -(energy[1:-1] - energy[:-2]) / (r[1:-1] - r[:-2])
    f_right = -(energy[2:] - energy[1:-1]) / (r[2:] - r[1:-1])
    inner = force[1:-1]
    flagged = np.flatnonzero(((inner < f_left) & (inner < f_right))
                             | ((inner > f_left) & (inner > f_right))) + 1
    assert len(flagged) <= 1
    if len(flagged):
        assert abs(flagged[0] - np.argmin(force)) <= 1


def test_table_rejects_bad_inner_radius(tmp_path):
    with pytest.raises(ValueError):
        write_pair_table(tmp_path / "t", SUPPORT_RADIUS, 1e-6, 8, 0, 24,
                         inner_radius=SUPPORT_RADIUS)


# --------------------------------------------------------------------------- (b) data file


def test_data_file_round_trip(tmp_path):
    rng = np.random.default_rng(7)
    fluid = rng.uniform(0.0, 1e-3, size=(37, 3))
    solid = rng.uniform(-2e-4, 0.0, size=(23, 3))
    fluid_density = rng.uniform(990.0, 1010.0, size=37)
    velocities = rng.normal(0.0, 1e-3, size=(37, 3))
    lo, hi = (-3e-4, -3e-4, -3e-4), (1.1e-3, 1.1e-3, 1.1e-3)
    path = write_data_file(tmp_path / "data.sph", fluid, solid, PARTICLE_MASS,
                           fluid_density, 1000.0, lo, hi, fluid_velocities=velocities)

    header, sections = read_data_sections(path)
    header_text = "\n".join(header)
    assert "60 atoms" in header_text and "2 atom types" in header_text
    box = [line.split() for line in header if line.strip().endswith(("xhi", "yhi", "zhi"))]
    np.testing.assert_array_equal([[float(b[0]), float(b[1])] for b in box],
                                  np.column_stack([lo, hi]))

    np.testing.assert_array_equal(sections["Masses"], [[1, PARTICLE_MASS], [2, PARTICLE_MASS]])

    atoms = sections["Atoms"]  # atom-ID atom-type rho esph cv x y z
    assert atoms.shape == (60, 8)
    np.testing.assert_array_equal(atoms[:, 0], np.arange(1, 61))
    np.testing.assert_array_equal(atoms[:, 1], [1] * 37 + [2] * 23)
    np.testing.assert_array_equal(atoms[:, 2], np.concatenate([fluid_density, [1000.0] * 23]))
    np.testing.assert_array_equal(atoms[:, 3], 0.0)
    np.testing.assert_array_equal(atoms[:, 4], 1.0)
    np.testing.assert_array_equal(atoms[:, 5:8], np.concatenate([fluid, solid]))  # exact

    vel = sections["Velocities"]
    np.testing.assert_array_equal(vel[:, 0], np.arange(1, 61))
    np.testing.assert_array_equal(vel[:37, 1:], velocities)
    np.testing.assert_array_equal(vel[37:, 1:], 0.0)


def test_data_file_rejects_atoms_outside_box(tmp_path):
    with pytest.raises(ValueError, match="outside the box"):
        write_data_file(tmp_path / "d", [[0.0, 0.0, 2.0]], np.zeros((0, 3)), 1.0, 1.0, 1.0,
                        (-1, -1, -1), (1, 1, 1))


# --------------------------------------------------------------------------- (c) real run


@pytest.fixture(scope="module")
def droplet_deck(tmp_path_factory):
    """~300 fluid particles on the paper lattice above a 4-layer (> h) plate."""
    deck = tmp_path_factory.mktemp("deck")
    fluid = lattice_block((7, 6, 7), SPACING, (0.0, SPACING, 0.0))          # 294
    margin = 4  # plate reaches > h beyond the block on every side
    solid = lattice_block((7 + 2 * margin, 4, 7 + 2 * margin), SPACING,
                          (-margin * SPACING, -3 * SPACING, -margin * SPACING))  # 900
    lo = np.minimum(fluid.min(axis=0), solid.min(axis=0)) - 2 * SPACING
    hi = np.maximum(fluid.max(axis=0), solid.max(axis=0)) + 2 * SPACING
    write_data_file(deck / "data.sph", fluid, solid, PARTICLE_MASS, REFERENCE_DENSITY,
                    REFERENCE_DENSITY, lo, hi)
    keywords = write_pair_table(deck / "pf.table", SUPPORT_RADIUS, FLUID_FLUID_STRENGTH,
                                FLUID_FLUID_RATIO, SOLID_FLUID_STRENGTH, SOLID_FLUID_RATIO,
                                n_points=2000)
    write_input_script(deck / "in.droplet", data_file="data.sph", table_file="pf.table",
                       n_table_points=2000, support_radius=SUPPORT_RADIUS,
                       reference_density=REFERENCE_DENSITY, sound_speed=SOUND_SPEED,
                       viscosity=VISCOSITY, gravity_vector=(0.0, -9.81, 0.0),
                       time_step=1e-6, neighbor_skin=1e-5, neighbor_every=1,
                       thermo_every=10, dump_every=20, dump_file="dump.lammpstrj",
                       table_keywords=keywords)
    return deck, len(fluid) + len(solid)


def test_input_script_commands(droplet_deck):
    deck, _ = droplet_deck
    text = (deck / "in.droplet").read_text()
    lines = [line.split("#")[0].split() for line in text.splitlines()]
    commands = [l for l in lines if l]
    assert ["units", "si"] in commands and ["atom_style", "sph"] in commands
    assert ["boundary", "m", "m", "m"] in commands
    assert ["pair_style", "hybrid/overlay", "sph/rhosum", "1", "sph/taitwater/morris",
            "table", "linear", "2000"] in commands
    assert ["pair_coeff", "1", "1", "table", "pf.table", "FF"] in commands
    assert ["pair_coeff", "1", "2", "table", "pf.table", "SF"] in commands
    morris = [c for c in commands if c[:1] == ["pair_coeff"] and c[3] == "sph/taitwater/morris"]
    assert sorted(tuple(c[1:3]) for c in morris) == [("1", "1"), ("1", "2"), ("2", "2")]
    for c in morris:  # rho0 c0 mu h
        assert [float(v) for v in c[4:]] == [REFERENCE_DENSITY, SOUND_SPEED, VISCOSITY,
                                             SUPPORT_RADIUS]
    gravity = [c for c in commands if "gravity" in c][0]
    assert gravity[:4] == ["fix", "gravity_fluid", "fluid", "gravity"]
    assert float(gravity[4]) == 9.81
    assert gravity[5] == "vector" and [float(v) for v in gravity[6:]] == [0.0, -1.0, 0.0]
    assert commands[-1] == ["run", "${nsteps}"]
    assert "gamma = 7" in text and "Lucy" in text

    periodic = write_input_script(
        deck / "in.periodic", data_file="d", table_file="t", n_table_points=10,
        support_radius=SUPPORT_RADIUS, reference_density=1000, sound_speed=4.5,
        viscosity=1e-3, gravity_vector=(0, 0, 0), time_step=1e-6, neighbor_skin=1e-5,
        periodic=(True, False, True)).read_text()
    assert "boundary        p m p" in periodic
    assert not any(line.startswith("fix") and "gravity" in line
                   for line in periodic.splitlines())  # zero gravity: no fix


@pytest.fixture(scope="module")
def lammps_install():
    return find_lammps()


@pytest.mark.parametrize("n_procs", [1, 2])
def test_tiny_lammps_run(droplet_deck, lammps_install, n_procs):
    deck, n_atoms = droplet_deck
    run = run_deck(deck, "in.droplet", n_procs=n_procs, variables={"nsteps": 20},
                   timeout_s=120, install=lammps_install)
    assert run.n_steps == 20
    assert run.n_procs == n_procs
    assert run.n_atoms == n_atoms == 1194
    assert run.loop_time_s > 0.0
    assert run.seconds_per_step == pytest.approx(run.loop_time_s / 20)
    assert "ERROR" not in run.stdout
    # LAMMPS' table check flags at most the inflection point (force minimum)
    flagged = re.findall(r"(\d+) of 2000 force values in table (\w+) are inconsistent",
                         run.stdout)
    assert all(count == "1" for count, _ in flagged), flagged

    # the dump has every atom with a summed density
    text = (deck / "dump.lammpstrj").read_text().split("ITEM: ATOMS")[-1]
    columns = text.splitlines()[0].split()
    assert columns == ["id", "type", "x", "y", "z", "vx", "vy", "vz", "c_particle_props[1]",
                       "c_particle_props[2]"]
    frame = np.loadtxt(io.StringIO("\n".join(text.splitlines()[1:])))
    assert frame.shape == (n_atoms, 10)
    assert np.all(frame[:, 8] > 0.0)


def test_run_deck_reports_lammps_error(tmp_path, lammps_install):
    (tmp_path / "in.bad").write_text("units si\natom_style sph\nnot_a_command 1\n")
    with pytest.raises(RuntimeError, match="ERROR"):
        run_deck(tmp_path, "in.bad", install=lammps_install, timeout_s=60)


# --------------------------------------------------------------------------- (d) missing


def test_find_lammps_missing(tmp_path):
    with pytest.raises(LammpsNotAvailable) as info:
        find_lammps(prefix=tmp_path)
    message = str(info.value)
    assert "\n" not in message
    assert 'pip install "pfsph[lammps]"' in message


def test_find_lammps_broken(tmp_path):
    (tmp_path / "bin").mkdir()
    fake = tmp_path / "bin" / "lmp"
    fake.write_text("#!/bin/sh\necho 'error while loading shared libraries: libmpi.so.12' >&2\n"
                    "exit 127\n")
    fake.chmod(0o755)
    with pytest.raises(LammpsNotAvailable, match="libmpi.so.12") as info:
        find_lammps(prefix=tmp_path)
    assert "\n" not in str(info.value)
