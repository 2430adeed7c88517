"""Branch a run: continue a stored run from one of its checkpoints in a new output
directory, with the flow changed there.

This is the restart-and-modify of a LAMMPS study (``read_restart``, then ``velocity
... set`` or a ``fix viscous``) for controlled "what if" tests: does the liquid that
has entered a pit go on to the floor when the flow that brought it is stopped?  It is
not part of the paper's model.

The branch starts from the checkpoint's state (positions, densities, time, step
count, the diagnostics and equilibrium checks up to it); the trunk is not touched.
Changes, applied at the checkpoint's time:

* ``end_time``: a new end (s), after the checkpoint's time;
* ``velocity``: ``"zero"`` sets every fluid velocity to 0 (the flow stopped);
  ``"remove-mean"`` subtracts the fluid's mean velocity (the droplet's fall stopped,
  its internal flow kept); ``"zero-below"`` sets to 0 the velocities of the fluid
  particles less than ``below`` metres above the highest solid particle (the flow in
  and over the depressions stopped);
* ``damping_time``: the relaxation damping -v / tau (:class:`pfsph.case.Relaxation`)
  with a constant tau from the checkpoint to the new end time.  The equilibrium rule
  never stops a run during damping, so a damped branch runs to its end time;
* ``solid_fluid_strength``: a new s_sf (N) of Eq. 11 from the checkpoint on (the
  wettability switched, as electrowetting or a coating would): a droplet spread at a
  larger s_sf then recedes and stops at an angle no smaller than the receding angle
  at the new s_sf (one raised to a larger s_sf advances and stops at no more than the
  advancing angle), which bounds the contact-angle hysteresis of the model
  (:mod:`pfsph.studies.hysteresis`).  The equilibrium rule starts afresh at the
  switch: no checks inherited, ``min_time`` = the switch + the trunk's ``min_time``;
* ``gravity``: a new body force (m/s^2, a 3-vector) from the checkpoint on, e.g. the
  pressure on a liquid layer lowered (:mod:`pfsph.studies.intrusion`); the
  equilibrium rule starts afresh, as for a new s_sf;
* ``run_to_end``: switch the equilibrium stop off (``[equilibrium] check_every = 0``),
  e.g. to check that a state the rule calls static stays so once the damping ends;
* ``snapshot_every`` / ``checkpoint_every``: new output intervals (steps), e.g. to
  sample a window of the trunk more densely, or to have a checkpoint to branch at;
  ``keep_checkpoints``: how many of the branch's latest checkpoints are kept.

With no change of the flow and the trunk's checkpoint interval the branch continues
bitwise as the trunk did (the checkpoint is restored as ``pfsph resume`` restores
it; an extra checkpoint rebuilds the neighbour lists, after which the two agree to
round-off only).  With a change, the accelerations (viscous term, damping, solid-fluid force) are
recomputed from the changed state before the first step (densities and
pressures depend on the positions only), the branch's first snapshot, at the
checkpoint's step, shows the changed state, and its diagnostics get a row for it.
The branch's ``run_wall_time_s`` includes the trunk's time up to the checkpoint;
``wall_time_s`` is the branch's own.
"""
from __future__ import annotations

import json
import math
from dataclasses import replace
from pathlib import Path

import numpy as np

from .case import CaseError, Relaxation, case_from_dict, load_case
from .simulation import Simulation

VELOCITY_CHANGES = ("zero", "remove-mean", "zero-below")


def _checkpoint(run_dir: Path, step: int | None) -> Path:
    from .run import latest_checkpoint
    latest = latest_checkpoint(run_dir)
    if latest is None:
        raise CaseError(f"{run_dir}: no checkpoint to branch from")
    if step is None:
        return latest
    path = run_dir / "checkpoints" / f"checkpoint_{step:08d}.npz"
    if not path.exists():
        steps = ", ".join(str(int(p.stem.split("_")[1]))
                          for p in sorted(run_dir.glob("checkpoints/checkpoint_*.npz")))
        raise CaseError(f"{run_dir}: no checkpoint at step {step} (there are: {steps})")
    return path


def _change_velocity(state: dict, velocity: str, below: float | None) -> int:
    """Apply the velocity change to the checkpoint's arrays; the number of fluid
    particles whose velocity changed."""
    v = state["fluid_vel"]
    if velocity == "zero":
        changed = np.ones(len(v), bool)
        v[:] = 0.0
    elif velocity == "remove-mean":
        changed = np.ones(len(v), bool)
        if len(v):
            v -= v.mean(axis=0)
    else:
        if not len(state["solid_pos"]):
            raise CaseError("velocity = 'zero-below': the run has no solid to measure the "
                            "height from")
        top = float(state["solid_pos"][:, 1].max())
        changed = state["fluid_pos"][:, 1] < top + below
        v[changed] = 0.0
    return int(changed.sum())


def branch_run(run_dir, new_dir, *, step: int | None = None, end_time: float | None = None,
               velocity: str | None = None, below: float | None = None,
               damping_time: float | None = None, snapshot_every: int | None = None,
               checkpoint_every: int | None = None, keep_checkpoints: int | None = None,
               solid_fluid_strength: float | None = None, gravity=None,
               run_to_end: bool = False, overwrite: bool = False) -> dict:
    """Write ``new_dir``: the run in ``run_dir`` branched at checkpoint ``step`` (default:
    its latest) with the changes of the module doc.  Continue it with
    :func:`pfsph.run.resume_run`.  Returns what was done (also stored in meta.json
    under ``branched_from``)."""
    from .run import _Writer, clear_outputs   # the branch's directory is a run's

    run_dir, new = Path(run_dir), Path(new_dir)
    if not (run_dir / "case.toml").exists():
        raise CaseError(f"{run_dir}: not a pfsph output directory (no case.toml)")
    if new.resolve() == run_dir.resolve():
        raise CaseError(f"{new}: the branch needs its own directory, not the run's")
    if new.exists() and any(new.iterdir()) and not overwrite:
        raise CaseError(f"{new}: output directory exists and is not empty (use --overwrite)")
    if velocity is not None and velocity not in VELOCITY_CHANGES:
        raise CaseError(f"velocity = {velocity!r}: must be one of {', '.join(VELOCITY_CHANGES)}")
    if (velocity == "zero-below") != (below is not None):
        raise CaseError("velocity = 'zero-below' (--zero-velocity-below HEIGHT) needs a "
                        "height 'below', and 'below' is allowed only with it")
    if below is not None and not below > 0:
        raise CaseError(f"--zero-velocity-below {below:g}: the height (m) must be > 0")
    if damping_time is not None and not damping_time > 0:
        raise CaseError(f"--damping-time {damping_time:g}: must be > 0 (s)")
    if solid_fluid_strength is not None and not (math.isfinite(solid_fluid_strength)
                                                 and solid_fluid_strength >= 0):
        raise CaseError(f"--solid-fluid-strength {solid_fluid_strength:g}: must be a finite "
                        "s_sf >= 0 (N)")
    if gravity is not None:
        gravity = tuple(float(g) for g in gravity)
        if len(gravity) != 3 or not all(math.isfinite(g) for g in gravity):
            raise CaseError(f"--gravity {' '.join(f'{g:g}' for g in gravity)}: needs three "
                            "finite components (m/s^2)")
    case = load_case(run_dir / "case.toml")
    ckpt = _checkpoint(run_dir, step)
    with np.load(ckpt) as data:
        state = {k: np.copy(data[k]) for k in data.files}
    forces = case.forces
    if solid_fluid_strength is not None:
        if not len(state["solid_pos"]):
            raise CaseError("--solid-fluid-strength: the run has no solid particles")
        forces = replace(forces, solid_fluid_strength=float(solid_fluid_strength))
    t0 = float(state["time"])
    tc = case.time
    if end_time is not None:
        if not end_time > t0:
            raise CaseError(f"end time = {end_time:g} s: must be after the checkpoint's "
                            f"time, {t0:g} s (step {int(state['step_count'])})")
        # the step count follows from end_time when the case is read back (below)
        tc = replace(tc, end_time=end_time)
    final = tc.end_time if tc.end_time is not None else tc.n_steps * tc.time_step
    relaxation = case.relaxation
    if damping_time is not None:
        relaxation = Relaxation(duration=final, damping_time=damping_time,
                                final_damping_time=damping_time)
    output = case.output
    for key, every in (("snapshot_every", snapshot_every), ("checkpoint_every", checkpoint_every),
                       ("keep_checkpoints", keep_checkpoints)):
        if every is not None:
            if not every >= 1:
                raise CaseError(f"--{key.replace('_', '-')} {every}: must be at least 1")
            output = replace(output, **{key: int(every)})
    equilibrium = replace(case.equilibrium, check_every=0.0) if run_to_end else case.equilibrium
    new_gravity = tuple(case.gravity) if gravity is None else gravity
    switched = ((solid_fluid_strength is not None
                 and forces.solid_fluid_strength != case.forces.solid_fluid_strength)
                or new_gravity != tuple(case.gravity))
    if switched:
        # a new wettability or body force: the droplet settles again from the switch, so the
        # equilibrium rule starts afresh there, with the trunk's settling allowance
        equilibrium = replace(equilibrium, min_time=t0 + case.equilibrium.min_time)
    # the case as `pfsph resume` will read it back from the branch's case.toml
    branch = case_from_dict(replace(case, time=tc, relaxation=relaxation, output=output,
                                    equilibrium=equilibrium, forces=forces,
                                    gravity=new_gravity).to_dict(), case.name)
    changed = 0 if velocity is None else _change_velocity(state, velocity, below)
    sim = Simulation.from_state(branch, state)
    if velocity is not None or damping_time is not None:
        sim.compute_rhs(sim.fluid_vel)     # accelerations of the changed state
        sim.report = sim._check(sim.last_dt)
    elif switched:
        # the viscous term from the velocities the trunk's step used for it, so that
        # only the solid-fluid force differs from the checkpoint's accelerations (and,
        # during a damped start, the damping's tau, here taken at the checkpoint's time)
        sim.compute_rhs(sim.fluid_vel_extrapolated)
        sim.report = sim._check(sim.last_dt)
    done = {"run": str(run_dir.resolve()), "step": int(state["step_count"]), "time": t0,
            "velocity": velocity, "below": below, "fluid_changed": changed,
            "damping_time": damping_time, "end_time": final, "run_to_end": run_to_end,
            "solid_fluid_strength": forces.solid_fluid_strength,
            "trunk_solid_fluid_strength": case.forces.solid_fluid_strength,
            "gravity": list(new_gravity), "trunk_gravity": list(case.gravity)}
    clear_outputs(new)
    meta = json.loads((run_dir / "meta.json").read_text()) if (run_dir / "meta.json").exists() else {}
    checks = meta.get("equilibrium")
    if checks:                      # the checks up to the branch point; later ones are redone
        checks = {"reached": False, "checks": [c for c in checks.get("checks", [])
                                               if c["step"] <= done["step"] and not switched]}
    writer = _Writer(new, branch)
    writer.prepare()
    writer.meta(**{k: meta[k] for k in ("pfsph_version", "numba_version", "numpy_version",
                                         "threads", "n_fluid", "n_solid", "case_source")
                   if k in meta},
                status="branched", branched_from=done, equilibrium=checks)
    writer.restore(state)
    writer.snapshots = []           # the trunk's snapshots are not in this directory
    if velocity is not None or damping_time is not None or switched:
        writer.rows = [r for r in writer.rows if r["step"] < done["step"]]
        writer.record(sim)          # the changed state
    writer.snapshot(sim)            # the branch's first snapshot: the (changed) state
    writer.checkpoint(sim)
    return done
