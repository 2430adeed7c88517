"""``pfsph run CASE --engine lammps``: export, run LAMMPS under MPI, convert its output.

The run directory gets the same layout as a pfsph run (``case.toml``, ``meta.json``,
``particles.pvd``, ``snapshots/step_*.vtu``, ``diagnostics.npz``), so every pfsph
measurement and picture works on it unchanged, plus ``lammps/`` with the deck, the
dumps and LAMMPS' log.  Snapshot fields: position, velocity (solid 0), density (the
summed density of Eq. 13, recovered from LAMMPS' rho and drho: see
:func:`summed_density`), pressure (LAMMPS' Tait EOS, gamma = 7), kind and id.
Diagnostics are taken at the snapshot steps.  There are no checkpoints: a LAMMPS run
that dies is rerun (``--overwrite``).
"""
from __future__ import annotations

import json
import re
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import tomli_w
from scipy.spatial import cKDTree

from .. import __version__
from ..case import Case, CaseError
from ..io.atomic import atomic_save_npz, atomic_write_text
from ..io.vtk import write_pvd, write_snapshot
from ..physics import pressure_from_density
from ..progress import Progress
from .deck import FLUID_TYPE
from .export import export_case
from .runner import find_lammps, run_deck

LAMMPS_EOS_EXPONENT = 7.0
_DUMP_STEP = re.compile(r"dump\.(\d+)\.txt$")
_THERMO_ROW = re.compile(r"^\s*(\d+)\s+(\S+)\s+(\S+)\s+(\S+)\s+(\S+)\s+(\S+)\s+(\S+)\s*$")


@dataclass
class DumpFrame:
    step: int
    ids: np.ndarray          # pfsph particle ids (LAMMPS id - 1)
    types: np.ndarray
    positions: np.ndarray
    velocities: np.ndarray
    rho: np.ndarray          # LAMMPS' rho after the step
    drho: np.ndarray


def read_dump(path) -> DumpFrame:
    """One frame of the deck's ``dump custom`` (columns id type x y z vx vy vz rho drho)."""
    text = Path(path).read_text()
    head, _, body = text.partition("ITEM: ATOMS")
    lines = head.splitlines()
    step = int(lines[lines.index("ITEM: TIMESTEP") + 1])
    columns = body.splitlines()[0].split()
    expect = ["id", "type", "x", "y", "z", "vx", "vy", "vz", "c_particle_props[1]",
              "c_particle_props[2]"]
    if columns != expect:
        raise ValueError(f"{path}: unexpected dump columns {columns}")
    data = np.loadtxt(body.splitlines()[1:], ndmin=2)
    order = np.argsort(data[:, 0], kind="stable")
    data = data[order]
    return DumpFrame(step, data[:, 0].astype(np.int64) - 1, data[:, 1].astype(np.int64),
                     data[:, 2:5].copy(), data[:, 5:8].copy(), data[:, 8].copy(),
                     data[:, 9].copy())


def summed_density(frame: DumpFrame, time_step: float) -> np.ndarray:
    """The summed density (Eq. 13, ``sph/rhosum``) at the frame's positions.

    LAMMPS' ``fix sph`` / ``sph/stationary`` add dt/2 drho to rho after the force
    computation of every step, so a dump after step n > 0 holds
    rho_sum + dt/2 drho; the step-0 frame (written at set-up) holds rho_sum."""
    if frame.step == 0:
        return frame.rho.copy()
    return frame.rho - 0.5 * time_step * frame.drho


def dump_files(deck_dir) -> list[tuple[int, Path]]:
    found = []
    for path in Path(deck_dir, "dumps").glob("dump.*.txt"):
        m = _DUMP_STEP.search(path.name)
        if m:
            found.append((int(m.group(1)), path))
    return sorted(found)


def _diagnostics(case: Case, frame: DumpFrame, rho, step, t, dt) -> dict:
    fluid = frame.types == FLUID_TYPE
    m = case.resolution.particle_mass
    v, x, r = frame.velocities[fluid], frame.positions[fluid], rho[fluid]
    speed = np.sqrt(np.einsum("ij,ij->i", v, v)) if len(v) else np.zeros(0)
    rho0 = case.material.reference_density
    lower, upper = np.asarray(case.domain.lower), np.asarray(case.domain.upper)
    periodic = np.asarray(case.domain.periodic)
    outside = np.any(((x < lower) | (x > upper)) & ~periodic, axis=1)
    isolated = 0
    if len(x) > 1:
        nearest = cKDTree(x).query(x, k=2)[0][:, 1]
        isolated = int(np.count_nonzero(nearest >= case.resolution.support_radius))
    return {
        "step": step, "time": t, "time_step": dt,
        "kinetic_energy": 0.5 * m * float(np.einsum("ij,ij->", v, v)),
        "momentum": m * v.sum(axis=0), "centre_of_mass": x.mean(axis=0),
        "max_speed": float(speed.max()) if len(speed) else 0.0,
        "max_density_error": float(np.abs(r / rho0 - 1).max()) if len(r) else 0.0,
        "max_compression": float((r / rho0 - 1).max()) if len(r) else 0.0,
        "mean_density": float(r.mean()) if len(r) else rho0,
        "n_outside": int(outside.sum()), "n_isolated": isolated,
    }


def convert_output(case: Case, deck_dir, out_dir, time_step: float) -> int:
    """Turn the deck's dumps into pfsph snapshots, ``particles.pvd`` and
    ``diagnostics.npz`` in ``out_dir``; returns the number of frames."""
    from ..run import DIAGNOSTIC_KEYS, snapshot_name
    out = Path(out_dir)
    (out / "snapshots").mkdir(parents=True, exist_ok=True)
    mat = case.material
    rows, entries = [], []
    for step, path in dump_files(deck_dir):
        frame = read_dump(path)
        rho = summed_density(frame, time_step)
        fluid = frame.types == FLUID_TYPE
        velocity = np.where(fluid[:, None], frame.velocities, 0.0)
        pressure = pressure_from_density(rho, mat.reference_density, mat.sound_speed,
                                         LAMMPS_EOS_EXPONENT)
        fields = {"velocity": velocity, "density": rho, "pressure": pressure,
                  "kind": (~fluid).astype(np.uint8), "id": frame.ids}
        t = step * time_step
        name = snapshot_name(step)
        write_snapshot(out / name, frame.positions, fields, t, step)
        entries.append((t, name))
        rows.append(_diagnostics(case, frame, rho, step, t, time_step))
    write_pvd(out / "particles.pvd", entries)
    if rows:
        atomic_save_npz(out / "diagnostics.npz",
                        **{k: np.array([row[k] for row in rows]) for k in DIAGNOSTIC_KEYS})
    return len(rows)


class _ThermoReport:
    """What :class:`pfsph.progress.Progress` shows, from one LAMMPS thermo row."""

    def __init__(self, max_speed, rho_max, rho_min, rho0):
        self.max_speed = max_speed
        self.max_density_error = max(abs(rho_max / rho0 - 1.0), abs(rho_min / rho0 - 1.0))


def run_with_lammps(case: Case, out_dir, *, n_procs: int = 1, progress: bool = True,
                    overwrite: bool = False, timeout_s: float | None = None):
    """Export ``case``, run it in LAMMPS on ``n_procs`` MPI ranks and convert the
    output; returns a :class:`pfsph.run.RunResult`."""
    from ..run import RunResult
    install = find_lammps()           # LammpsNotAvailable: one line, before anything is written
    out = Path(out_dir)
    if out.exists() and any(out.iterdir()) and not overwrite:
        raise CaseError(f"{out}: output directory exists and is not empty (use --overwrite)")
    deck_dir = out / "lammps"
    deck = export_case(case, deck_dir)
    for stale in out.glob("snapshots/step_*.vtu"):
        stale.unlink()
    atomic_write_text(out / "case.toml", tomli_w.dumps(case.to_dict()))
    meta = {"engine": "lammps", "pfsph_version": __version__, "n_procs": int(n_procs),
            "n_fluid": deck.n_fluid, "n_solid": deck.n_solid, "status": "running",
            "model_differences": deck.notes, "started": time.strftime("%Y-%m-%dT%H:%M:%S"),
            "case_source": case.source}
    atomic_write_text(out / "meta.json", json.dumps(meta, indent=2) + "\n")

    bar = Progress(deck.n_steps, enabled=progress)
    rho0 = case.material.reference_density

    def on_line(line):
        m = _THERMO_ROW.match(line)
        if m:
            step = int(m.group(1))
            vals = [float(m.group(k)) for k in range(2, 7)]
            bar.update(step, vals[0], _ThermoReport(vals[2], vals[3], vals[4], rho0))

    t0 = time.perf_counter()
    status, message, lammps_version = "finished", "", ""
    try:
        run = run_deck(deck_dir, deck.input_file, n_procs=n_procs, install=install,
                       log_file="log.lammps", timeout_s=timeout_s, on_line=on_line)
        first = run.stdout.splitlines()[0] if run.stdout else ""
        lammps_version = first.strip()
        loop_time = run.loop_time_s
    except (RuntimeError, TimeoutError) as exc:
        status, message, loop_time = "failed", str(exc), float("nan")
    wall = time.perf_counter() - t0
    bar.close()
    n_frames = convert_output(case, deck_dir, out, deck.time_step)
    last_step = dump_files(deck_dir)[-1][0] if n_frames else 0
    meta.update(status=status, message=message, lammps_version=lammps_version,
                steps=last_step if status != "finished" else deck.n_steps,
                time=(last_step if status != "finished" else deck.n_steps) * deck.time_step,
                wall_time_s=wall, lammps_last_loop_time_s=loop_time, snapshots=n_frames,
                finished=time.strftime("%Y-%m-%dT%H:%M:%S"))
    atomic_write_text(out / "meta.json", json.dumps(meta, indent=2, default=float) + "\n")
    return RunResult(out, status, meta["steps"], meta["time"], wall, message)
