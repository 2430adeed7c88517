"""Run driver: case -> simulation -> snapshots, diagnostics, checkpoints.

Output directory layout::

    OUT/case.toml            the fully resolved case (every default filled in)
    OUT/meta.json            pfsph and Numba versions, threads, status, timings
    OUT/particles.pvd        ParaView time series of the snapshots
    OUT/snapshots/step_XXXXXXXX.vtu
    OUT/diagnostics.npz      time series of global quantities (see Simulation.diagnostics)
    OUT/checkpoints/checkpoint_XXXXXXXX.npz

Every file is written atomically (temporary file + rename), so a killed run never
leaves a truncated file.  At each checkpoint the neighbour lists are rebuilt before
the state is saved; a resumed run rebuilds them from the same state and therefore
continues bitwise identically (for the same number of threads).
"""
from __future__ import annotations

import json
import math
import os
import signal
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numba
import numpy as np
import tomli_w

from . import __version__
from .case import Case, CaseError, load_case
from .info import cohesion_estimate, sound_speed_for_compression
from .io.atomic import atomic_save_npz, atomic_write_text
from .io.vtk import read_snapshot, write_pvd, write_snapshot
from .progress import Progress
from .simulation import Simulation, SimulationError

DIAGNOSTIC_KEYS = ("step", "time", "time_step", "kinetic_energy", "momentum", "centre_of_mass",
                   "max_speed", "max_density_error", "max_compression", "mean_density",
                   "n_outside", "n_isolated")


@dataclass
class RunResult:
    out_dir: Path
    status: str            # "finished" or "failed"
    steps: int
    time: float
    wall_time: float       # s, this call (the segment since the checkpoint it resumed from)
    message: str = ""
    run_wall_time: float | None = None   # s, the whole run: see _Writer.run_wall_time


# ------------------------------------------------------------------ output pieces
def snapshot_fields(sim: Simulation):
    """Positions and fields of all particles, ordered by particle id."""
    fo = np.argsort(sim.fluid_id, kind="stable")
    so = np.argsort(sim.solid_id, kind="stable")
    ns = sim.n_solid
    positions = np.concatenate([sim.fluid_pos[fo], sim.solid_pos[so]])
    fields = {
        "velocity": np.concatenate([sim.fluid_vel[fo], sim.solid_vel[so]]),
        "density": np.concatenate([sim.fluid_rho[fo], sim.solid_rho[so]]),
        "pressure": np.concatenate([sim.fluid_pres[fo], sim.solid_pres[so]]),
        "kind": np.concatenate([np.zeros(sim.n_fluid, np.uint8), np.ones(ns, np.uint8)]),
        "id": np.concatenate([sim.fluid_id[fo], sim.solid_id[so]]),
    }
    return positions, fields


def snapshot_name(step: int) -> str:
    return f"snapshots/step_{step:08d}.vtu"


def list_snapshots(out_dir) -> list[Path]:
    return sorted(Path(out_dir, "snapshots").glob("step_*.vtu"))


def load_diagnostics(out_dir) -> dict:
    with np.load(Path(out_dir, "diagnostics.npz")) as data:
        return {k: data[k] for k in data.files}


class _Writer:
    """Owns the output directory of one run."""

    def __init__(self, out_dir: Path, case: Case):
        self.out = out_dir
        self.case = case
        self.rows: list[dict] = []
        self.snapshots: list[tuple[float, str]] = []
        # wall time of the run before this segment: 0 for a fresh run, the value stored
        # in the checkpoint a resumed run starts from (None: a checkpoint of a pfsph
        # that did not store it)
        self.wall_before: float | None = 0.0
        self.segment_start = time.perf_counter()

    def run_wall_time(self) -> float | None:
        """Wall time of the whole run so far (s): the segments that led to the
        checkpoint this one resumed from, plus this segment.  The time a stopped segment
        ran past its last checkpoint is lost work and not counted."""
        if self.wall_before is None:
            return None
        return self.wall_before + (time.perf_counter() - self.segment_start)

    def prepare(self):
        (self.out / "snapshots").mkdir(parents=True, exist_ok=True)
        (self.out / "checkpoints").mkdir(exist_ok=True)
        atomic_write_text(self.out / "case.toml", tomli_w.dumps(self.case.to_dict()))

    def restore(self, state: dict):
        """Diagnostics, snapshot list and wall time up to the checkpoint ``state``."""
        self.rows = json.loads(str(state["diagnostics_json"]))
        self.snapshots = [tuple(s) for s in json.loads(str(state["snapshots_json"]))]
        before = float(state["run_wall_time_s"]) if "run_wall_time_s" in state else np.nan
        self.wall_before = None if np.isnan(before) else before

    def meta(self, **fields):
        path = self.out / "meta.json"
        meta = json.loads(path.read_text()) if path.exists() else {}
        meta.update(fields)
        atomic_write_text(path, json.dumps(meta, indent=2, default=float) + "\n")

    def record(self, sim: Simulation):
        self.rows.append(sim.diagnostics())

    def write_diagnostics(self):
        arrays = {k: np.array([row[k] for row in self.rows]) for k in DIAGNOSTIC_KEYS}
        atomic_save_npz(self.out / "diagnostics.npz", **arrays)

    def snapshot(self, sim: Simulation):
        if self.snapshots and self.snapshots[-1][1] == snapshot_name(sim.step_count):
            return
        positions, fields = snapshot_fields(sim)
        name = snapshot_name(sim.step_count)
        write_snapshot(self.out / name, positions, fields, sim.time, sim.step_count)
        self.snapshots.append((sim.time, name))
        write_pvd(self.out / "particles.pvd", self.snapshots)

    def checkpoint(self, sim: Simulation):
        sim.rebuild()   # the resumed run rebuilds from this very state: identical lists
        state = sim.state_arrays()
        state["diagnostics_json"] = np.array(json.dumps(self.rows, default=_jsonable))
        state["snapshots_json"] = np.array(json.dumps(self.snapshots))
        total = 0.0 if sim.step_count == 0 else self.run_wall_time()  # no stepping yet
        state["run_wall_time_s"] = np.array(np.nan if total is None else total)
        path = self.out / "checkpoints" / f"checkpoint_{sim.step_count:08d}.npz"
        atomic_save_npz(path, **state)
        for old in sorted(self.out.glob("checkpoints/checkpoint_*.npz"))[:-self.case.output.keep_checkpoints]:
            old.unlink()
        self.write_diagnostics()


def _jsonable(value):
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    raise TypeError(type(value))


def clear_outputs(out: Path):
    """Create ``out`` and remove what an earlier run left in it (checkpoints, snapshots,
    meta.json, diagnostics, particles.pvd)."""
    out.mkdir(parents=True, exist_ok=True)
    for stale in (list(out.glob("checkpoints/*.npz")) + list_snapshots(out)
                  + [out / f for f in ("meta.json", "diagnostics.npz", "particles.pvd")]):
        stale.unlink(missing_ok=True)


def latest_checkpoint(out_dir) -> Path | None:
    found = sorted(Path(out_dir, "checkpoints").glob("checkpoint_*.npz"))
    return found[-1] if found else None


# ------------------------------------------------------------------ public API
# the largest particle compression exceeds the bulk estimate of info.cohesion_estimate by
# up to ~1.7x (interior of the droplet, lattice-start transient; 0.44 against 0.26 on the
# paper's droplet), so a bulk estimate above 0.6 guard.max_compression will likely trip it
COHESION_WARNING_FRACTION = 0.6


def warn_cohesion(case: Case) -> bool:
    """Warn on stderr when the pair forces alone compress the bulk liquid so far that the
    compression guard will likely stop the run (:func:`pfsph.info.cohesion_estimate`)."""
    est = cohesion_estimate(case)
    limit = case.guard.max_compression
    if est["bulk_compression"] <= COHESION_WARNING_FRACTION * limit:
        return False
    target = 0.5 * COHESION_WARNING_FRACTION * limit
    c_needed = sound_speed_for_compression(case, target)
    print(f"pfsph: warning: case {case.name}: the fluid-fluid pair forces (cohesive pressure "
          f"{est['cohesive_pressure']:.4g} Pa) compress the bulk liquid to rho/rho0 - 1 = "
          f"{est['bulk_compression']:.3g} at sound_speed = {case.material.sound_speed:g} m/s; "
          f"the run will likely stop on guard.max_compression = {limit:g}.  A sound speed of "
          f"{c_needed:.3g} m/s (bulk rho/rho0 - 1 = {target:.3g}) or a smaller "
          "fluid_fluid_strength avoids that "
          "(s_ff ~ dx keeps sigma, c ~ dx^-1/2 keeps the compression)", file=sys.stderr)
    return True


def run_case(case: Case | str | os.PathLike, out_dir, *, threads: int | None = None,
             progress: bool | float = True, overwrite: bool = False) -> RunResult:
    """Run a case (a :class:`Case` or a TOML path) and write its output to ``out_dir``.

    The case is validated and its particles built before anything is written.
    ``progress``: True, a live line on stderr (every 10 s in a log); False, none; a
    number of seconds, a line that often, starting with the name of ``out_dir`` (the
    runs of a sweep, :mod:`pfsph.sweep`, whose directories have the runs' names).
    """
    if not isinstance(case, Case):
        case = load_case(case)
    out = Path(out_dir)
    if out.exists() and any(out.iterdir()) and not overwrite:
        raise CaseError(f"{out}: output directory exists and is not empty "
                        "(use 'pfsph resume' to continue it, or --overwrite)")
    _set_threads(threads)
    sim = Simulation.from_case(case)          # CaseError here leaves nothing behind
    warn_cohesion(case)
    clear_outputs(out)
    writer = _Writer(out, case)
    writer.prepare()
    writer.meta(pfsph_version=__version__, numba_version=numba.__version__,
                numpy_version=np.__version__, threads=numba.get_num_threads(),
                n_fluid=sim.n_fluid, n_solid=sim.n_solid, status="running",
                started=time.strftime("%Y-%m-%dT%H:%M:%S"), case_source=case.source)
    writer.record(sim)
    writer.snapshot(sim)
    writer.checkpoint(sim)
    return _loop(sim, writer, progress)


def resume_run(out_dir, *, threads: int | None = None,
               progress: bool | float = True) -> RunResult:
    """Continue the run in ``out_dir`` from its latest checkpoint (``progress``: as
    :func:`run_case`'s)."""
    out = Path(out_dir)
    if not (out / "case.toml").exists():
        raise CaseError(f"{out}: not a pfsph output directory (no case.toml)")
    case = load_case(out / "case.toml")
    ckpt = latest_checkpoint(out)
    if ckpt is None:
        raise CaseError(f"{out}: no checkpoint to resume from")
    meta = json.loads((out / "meta.json").read_text())
    if threads is None:
        threads = meta.get("threads")
    _set_threads(threads)
    with np.load(ckpt) as data:
        state = {k: data[k] for k in data.files}
    sim = Simulation.from_state(case, state)
    writer = _Writer(out, case)
    writer.restore(state)
    for snap in list_snapshots(out):            # written after the checkpoint: redo them
        if int(snap.stem.split("_")[1]) > sim.step_count:
            snap.unlink()
    writer.meta(status="running", resumed_from=int(sim.step_count),
                threads=numba.get_num_threads())
    return _loop(sim, writer, progress, resumed=True)


def _set_threads(threads):
    if threads is not None:
        if not 1 <= int(threads) <= numba.config.NUMBA_NUM_THREADS:
            raise CaseError(f"--threads {threads}: must be between 1 and "
                            f"{numba.config.NUMBA_NUM_THREADS}")
        numba.set_num_threads(int(threads))


def _done(sim: Simulation, case: Case) -> bool:
    tc = case.time
    if tc.end_time is not None and tc.time_step is None:
        return sim.time >= tc.end_time * (1 - 1e-12)
    return sim.step_count >= tc.n_steps


def _progress_bar(case: Case, sim: Simulation, progress: bool | float, label: str) -> Progress:
    """The :class:`Progress` of ``run_case``'s ``progress`` argument."""
    adaptive_end = case.time.end_time if case.time.time_step is None else None
    every = {} if isinstance(progress, bool) or not progress else dict(
        log_interval=float(progress), label=label, lines=True)
    return Progress(case.time.n_steps, enabled=bool(progress), start_step=sim.step_count,
                    end_time=adaptive_end, start_time=sim.time, **every)


def _loop(sim: Simulation, writer: _Writer, progress: bool | float,
          resumed: bool = False) -> RunResult:
    case = writer.case
    oc = case.output
    kill_at = int(os.environ.get("PFSPH_DEBUG_KILL_AT_STEP", "-1"))   # for the resume tests
    bar = _progress_bar(case, sim, progress, Path(writer.out).name)
    t0 = writer.segment_start = time.perf_counter()
    status, message = "finished", ""
    watch = _EquilibriumWatch(case, writer)
    if resumed:
        watch.restore(sim)
    try:
        while not _done(sim, case) and not watch.reached:
            remaining = None
            if case.time.end_time is not None and case.time.time_step is None:
                remaining = case.time.end_time - sim.time
            report = sim.step(max_time_step=remaining)
            n = sim.step_count
            if n == kill_at:
                os.kill(os.getpid(), signal.SIGKILL)
            finished = _done(sim, case) or watch.check(sim)
            if n % oc.diagnostics_every == 0 or finished:
                writer.record(sim)
            if n % oc.snapshot_every == 0 or finished:
                writer.snapshot(sim)
            if n % oc.checkpoint_every == 0 and not finished:
                writer.checkpoint(sim)
            bar.update(n, sim.time, report)
    except SimulationError as exc:
        status, message = "failed", str(exc)
    except KeyboardInterrupt:
        status, message = "interrupted", f"interrupted at step {sim.step_count}"
    wall = time.perf_counter() - t0
    total = None if writer.wall_before is None else writer.wall_before + wall
    bar.close()
    writer.write_diagnostics()
    writer.meta(status=status, message=message, steps=int(sim.step_count), time=float(sim.time),
                wall_time_s=wall, run_wall_time_s=total, n_rebuilds=int(sim.n_rebuilds),
                finished=time.strftime("%Y-%m-%dT%H:%M:%S"))
    return RunResult(writer.out, status, sim.step_count, sim.time, wall, message, total)


class _EquilibriumWatch:
    """The ``[equilibrium]`` stop rule (see :class:`pfsph.case.Equilibrium`); its
    checks are recorded in meta.json under ``equilibrium``."""

    def __init__(self, case: Case, writer: "_Writer"):
        self.rule = case.equilibrium
        self.case = case
        self.writer = writer
        self.checks = []
        self.next_time = self.rule.check_every
        self.reached = False

    def restore(self, sim: Simulation):
        """On resume: the checks made up to the checkpoint (later ones are redone)."""
        path = self.writer.out / "meta.json"
        previous = json.loads(path.read_text()).get("equilibrium") if path.exists() else None
        if previous:
            self.checks = [c for c in previous["checks"] if c["step"] <= sim.step_count]
        if self.checks:
            self.next_time = self.checks[-1]["time"] + self.rule.check_every

    def check(self, sim: Simulation) -> bool:
        rule = self.rule
        if rule.check_every <= 0 or sim.time < self.next_time * (1 - 1e-9):
            return False
        self.next_time = sim.time + rule.check_every
        v = sim.fluid_vel
        rms = math.sqrt(float(np.einsum("ij,ij->", v, v)) / max(sim.n_fluid, 1))
        entry = {"time": sim.time, "step": sim.step_count, "rms_speed": rms}
        ok = rms < rule.max_rms_speed
        if sim.n_solid:
            from .measure.droplet import sessile_angle
            res = self.case.resolution
            try:
                angle = sessile_angle(sim.fluid_pos, sim.solid_pos, res.support_radius,
                                      res.lattice_spacing)
                entry.update(theta_x=angle.theta_x, theta_z=angle.theta_z, theta=angle.theta)
                if self.checks and "theta" in self.checks[-1]:
                    entry["angle_drift"] = abs(angle.theta - self.checks[-1]["theta"])
                    ok = ok and entry["angle_drift"] < rule.max_angle_drift
                else:
                    ok = False
            except ValueError as exc:          # e.g. no droplet on the plate yet
                entry["note"] = str(exc)
                ok = False
        # never during the damped start, where damping holds the speed down
        ok = ok and sim.time >= max(rule.min_time, self.case.relaxation.duration)
        self.checks.append(entry)
        self.reached = ok
        self.writer.meta(equilibrium={"reached": ok, "checks": self.checks,
                                      **({"time": sim.time, "steps": sim.step_count} if ok else {})})
        return ok


def load_snapshot(out_dir, step: int | None = None):
    """The snapshot of ``step`` (default: the last one) of a run directory."""
    snaps = list_snapshots(out_dir)
    if not snaps:
        raise CaseError(f"{out_dir}: no snapshots")
    if step is None:
        return read_snapshot(snaps[-1]), snaps[-1]
    path = Path(out_dir) / snapshot_name(step)
    if not path.exists():
        have = ", ".join(s.stem.split("_")[1].lstrip("0") or "0" for s in snaps[:8])
        raise CaseError(f"--step {step}: no snapshot at that step (have: {have}"
                        f"{', ...' if len(snaps) > 8 else ''})")
    return read_snapshot(path), path


__all__ = ["run_case", "resume_run", "load_snapshot", "load_diagnostics", "RunResult"]
