"""Tests of pfsph.io (atomic writing, VTK snapshots, PVD collections) and pfsph.show."""
from __future__ import annotations

import os
import xml.etree.ElementTree as ElementTree

import matplotlib.image
import numpy as np
import pytest

from pfsph.io.atomic import atomic_open, atomic_save_npz, atomic_write_bytes, atomic_write_text
from pfsph.io.vtk import read_snapshot, write_pvd, write_snapshot
from pfsph.show import render_snapshot_png

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def _random_fields(rng: np.random.Generator, count: int) -> dict[str, np.ndarray]:
    """One field of every supported dtype, scalar and vector shapes."""
    return {
        "velocity": rng.normal(size=(count, 3)),
        "density": rng.uniform(990.0, 1010.0, count),
        "pressure_f32": rng.normal(size=count).astype(np.float32),
        "normal_f32": rng.normal(size=(count, 3)).astype(np.float32),
        "neighbours": rng.integers(-2**31, 2**31 - 1, count, dtype=np.int32),
        "id": rng.integers(-2**62, 2**62, count, dtype=np.int64),
        "cell_index": rng.integers(0, 2**40, (count, 3), dtype=np.int64),
        "kind": rng.integers(0, 256, count, dtype=np.uint8),
    }


def _leftover_temporary_files(directory) -> list[str]:
    return [name for name in os.listdir(directory) if name.endswith(".tmp")]


# ----------------------------------------------------------------------------- snapshots


def test_snapshot_round_trip_is_bitwise(tmp_path):
    rng = np.random.default_rng(12345)
    count = 257
    positions = rng.uniform(-1.0e-3, 1.0e-3, (count, 3))
    fields = _random_fields(rng, count)
    fields["density"][0] = np.nan  # NaN payloads must survive too
    time, step = 1.2345678901234567e-3, 987654321012
    path = tmp_path / "snapshot_000001.vtu"

    write_snapshot(path, positions, fields, time, step)
    snapshot = read_snapshot(path)

    assert snapshot.positions.dtype == np.float64
    assert snapshot.positions.tobytes() == positions.tobytes()
    assert list(snapshot.fields) == list(fields)
    for name, values in fields.items():
        read_values = snapshot.fields[name]
        assert read_values.dtype == values.dtype, name
        assert read_values.shape == values.shape, name
        assert read_values.tobytes() == values.tobytes(), name
    assert snapshot.time == time
    assert snapshot.step == step

    root = ElementTree.parse(path).getroot()
    assert root.get("type") == "UnstructuredGrid"
    assert root.get("byte_order") == "LittleEndian"
    assert root.get("header_type") == "UInt64"
    piece = root.find("UnstructuredGrid/Piece")
    assert int(piece.get("NumberOfPoints")) == count
    assert int(piece.get("NumberOfCells")) == count
    field_names = {array.get("Name") for array in root.findall("UnstructuredGrid/FieldData/DataArray")}
    assert field_names == {"TimeValue", "Step"}
    velocity_array = piece.find("PointData/DataArray[@Name='velocity']")
    assert velocity_array.get("NumberOfComponents") == "3"
    assert velocity_array.get("type") == "Float64"
    assert piece.find("PointData/DataArray[@Name='kind']").get("type") == "UInt8"
    assert not _leftover_temporary_files(tmp_path)


def test_snapshot_cells_are_vertices(tmp_path):
    import base64

    count = 5
    path = tmp_path / "cells.vtu"
    write_snapshot(path, np.zeros((count, 3)), {}, 0.0, 0)
    root = ElementTree.parse(path).getroot()
    cells = {array.get("Name"): array for array in root.findall("UnstructuredGrid/Piece/Cells/DataArray")}
    dtypes = {"connectivity": "<i8", "offsets": "<i8", "types": "u1"}
    decoded = {}
    for name, dtype in dtypes.items():
        raw = base64.b64decode(cells[name].text.strip())
        byte_count = int(np.frombuffer(raw[:8], "<u8")[0])
        assert byte_count == len(raw) - 8
        decoded[name] = np.frombuffer(raw[8:], dtype)
    np.testing.assert_array_equal(decoded["connectivity"], np.arange(count))
    np.testing.assert_array_equal(decoded["offsets"], np.arange(1, count + 1))
    np.testing.assert_array_equal(decoded["types"], np.ones(count))


@pytest.mark.parametrize(
    "bad_values",
    [np.zeros(4), np.zeros((5, 2)), np.zeros((5, 3, 1)), np.zeros(5, dtype=np.complex128)],
)
def test_bad_field_raises_value_error_naming_field(tmp_path, bad_values):
    path = tmp_path / "bad.vtu"
    with pytest.raises(ValueError, match="pressure"):
        write_snapshot(path, np.zeros((5, 3)), {"pressure": bad_values}, 0.0, 0)
    assert not path.exists()
    assert not _leftover_temporary_files(tmp_path)


def test_bad_positions_shape_raises(tmp_path):
    with pytest.raises(ValueError, match="positions"):
        write_snapshot(tmp_path / "bad.vtu", np.zeros((5, 2)), {}, 0.0, 0)


# ----------------------------------------------------------------------------- atomicity


def test_failed_write_leaves_target_unchanged(tmp_path):
    target = tmp_path / "state.bin"
    original = b"complete old content"
    atomic_write_bytes(target, original)

    class WriterCrash(RuntimeError):
        pass

    with pytest.raises(WriterCrash):
        with atomic_open(target, "wb") as handle:
            handle.write(b"half of the new cont")
            handle.flush()
            raise WriterCrash("simulated crash mid-write")

    assert target.read_bytes() == original
    assert not _leftover_temporary_files(tmp_path)
    assert sorted(os.listdir(tmp_path)) == ["state.bin"]


def test_failed_snapshot_write_keeps_previous_snapshot(tmp_path, monkeypatch):
    path = tmp_path / "snap.vtu"
    write_snapshot(path, np.ones((3, 3)), {"density": np.full(3, 1000.0)}, 1.0, 1)
    before = path.read_bytes()

    def failing_replace(source, destination):
        raise OSError("disk full (simulated)")

    monkeypatch.setattr(os, "replace", failing_replace)
    with pytest.raises(OSError, match="simulated"):
        write_snapshot(path, np.zeros((4, 3)), {}, 2.0, 2)
    monkeypatch.undo()

    assert path.read_bytes() == before
    assert not _leftover_temporary_files(tmp_path)


def test_atomic_text_and_npz(tmp_path):
    text_path = tmp_path / "notes.txt"
    atomic_write_text(text_path, "ρ = 1000 kg/m³\n")
    assert text_path.read_text(encoding="utf-8") == "ρ = 1000 kg/m³\n"

    npz_path = tmp_path / "checkpoint.npz"
    positions = np.arange(12.0).reshape(4, 3)
    atomic_save_npz(npz_path, positions=positions, step=np.int64(7))
    assert sorted(os.listdir(tmp_path)) == ["checkpoint.npz", "notes.txt"]
    with np.load(npz_path) as archive:
        np.testing.assert_array_equal(archive["positions"], positions)
        assert int(archive["step"]) == 7
    with pytest.raises(ValueError, match=".npz"):
        atomic_save_npz(tmp_path / "checkpoint", positions=positions)


# ----------------------------------------------------------------------------- pvd


def test_pvd_lists_entries_in_order(tmp_path):
    entries = [(0.0, "snapshots/s_000000.vtu"), (2.5e-4, "snapshots/s_000100.vtu"),
               (1.0 / 3.0, "snapshots/s_000200.vtu")]
    path = tmp_path / "droplet.pvd"
    write_pvd(path, entries)

    root = ElementTree.parse(path).getroot()
    assert root.get("type") == "Collection"
    data_sets = root.findall("Collection/DataSet")
    assert [(float(d.get("timestep")), d.get("file")) for d in data_sets] == entries
    assert not _leftover_temporary_files(tmp_path)


# ----------------------------------------------------------------------------- rendering


def _droplet_on_plate(spacing: float = 1.0e-4, radius: float = 1.0e-3):
    """Hemispherical-ish droplet resting on a 3-layer solid plate, lattice spacing ``spacing``."""
    cells_per_radius = int(round(radius / spacing))
    axis = spacing * np.arange(-2 * cells_per_radius, 2 * cells_per_radius + 1)
    plate_x, plate_y, plate_z = np.meshgrid(axis, -spacing * np.arange(1, 4), axis, indexing="ij")
    plate = np.column_stack([plate_x.ravel(), plate_y.ravel(), plate_z.ravel()])
    cube = spacing * np.arange(-cells_per_radius, cells_per_radius + 1)
    drop_x, drop_y, drop_z = np.meshgrid(cube, cube + radius, cube, indexing="ij")
    drop = np.column_stack([drop_x.ravel(), drop_y.ravel(), drop_z.ravel()])
    drop = drop[np.linalg.norm(drop - [0.0, 0.6 * radius, 0.0], axis=1) < radius]
    drop = drop[drop[:, 1] >= 0.0]
    positions = np.vstack([drop, plate])
    kind = np.concatenate([np.zeros(len(drop), np.uint8), np.ones(len(plate), np.uint8)])
    rng = np.random.default_rng(3)
    velocity = np.zeros_like(positions)
    velocity[kind == 0] = rng.normal(0.0, 0.01, (len(drop), 3))
    density = np.where(kind == 0, 1000.0 - 50.0 * positions[:, 1] / radius, 1000.0)
    fields = {"velocity": velocity, "density": density, "pressure": density - 1000.0,
              "kind": kind, "id": np.arange(len(positions), dtype=np.int64)}
    return positions, fields


def test_render_snapshot_png(tmp_path):
    positions, fields = _droplet_on_plate()
    snapshot_path = tmp_path / "drop.vtu"
    write_snapshot(snapshot_path, positions, fields, 1.5e-3, 150)
    png_path = tmp_path / "drop.png"

    info = render_snapshot_png(snapshot_path, png_path, title="synthetic droplet")

    assert png_path.read_bytes()[:8] == PNG_MAGIC
    image = matplotlib.image.imread(png_path)
    assert image.ndim == 3 and image.shape[0] > 100 and image.shape[1] > 100
    assert np.ptp(image[..., :3]) > 0.5  # not a blank canvas
    assert len(np.unique(image[..., :3].reshape(-1, 3), axis=0)) > 50  # colour maps used

    fluid_count = int(np.count_nonzero(fields["kind"] == 0))
    assert info["n_particles"] == len(positions)
    assert info["n_fluid"] == fluid_count
    assert info["n_solid"] == len(positions) - fluid_count
    assert 0 < info["n_section"] < info["n_particles"]
    assert 0 < info["n_section_fluid"] < fluid_count
    assert info["slab_width"] == pytest.approx(1.0e-4, rel=1e-6)  # lattice spacing
    assert abs(info["z_c"]) < 1.0e-9  # droplet symmetric about z = 0
    assert not _leftover_temporary_files(tmp_path)


def test_render_with_explicit_slab_width_selects_more(tmp_path):
    positions, fields = _droplet_on_plate(spacing=2.0e-4)
    snapshot_path = tmp_path / "drop.vtu"
    write_snapshot(snapshot_path, positions, fields, 0.0, 0)
    thin = render_snapshot_png(snapshot_path, tmp_path / "thin.png")
    thick = render_snapshot_png(snapshot_path, tmp_path / "thick.png", slab_width=1.0e-3)
    assert thick["slab_width"] == 1.0e-3
    assert thin["n_section"] < thick["n_section"] < thick["n_particles"]
    with pytest.raises(ValueError, match="slab_width"):
        render_snapshot_png(snapshot_path, tmp_path / "bad.png", slab_width=-1.0)
