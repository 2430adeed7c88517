"""Sweeps: a study of many pfsph runs (a base case plus overrides) run through Dask.

Sweep file (TOML; paths relative to it)::

    [sweep]
    name = "plate_strength"
    base = "sessile_droplet.toml"          # a case file
    [sweep.set]                            # optional: overrides of every run
    "time.steps" = 200
    [sweep.grid]                           # optional: Cartesian product of values
    "gravity.magnitude" = [0.0, 9.81]
    [[run]]                                # optional (needs a grid otherwise)
    name = "ssf_0"
    set = { "forces.solid_fluid_strength" = 0.0 }

Dotted keys address the TOML layout of a case (``Case.to_dict()``), with list indices
(``"bodies.0.radius"``).  They are applied to the base file *as written*, so derived
defaults follow (a new ``resolution.lattice_spacing`` also moves the default support
radius, mass and pair-force strengths); setting one of two exclusive keys drops the
other (``time.steps`` / ``time.end_time``; ``gravity.vector`` / ``gravity.magnitude``,
``gravity.inclination_deg``).  Precedence: base < ``[sweep.set]`` < a run's ``set`` <
grid values (a key in both a run's set and the grid is an error).  Grid points are
named ``KEY_VALUE__KEY_VALUE`` (last part of each key, the whole key where those
clash); with ``[[run]]`` tables too, every run is crossed with every point
(``RUN__POINT``).  Every run's case is validated before anything runs or is written.

Output directory (a file system shared by the client and all workers)::

    OUT/sweep.json            the sweep: names, overrides and resolved cases
    OUT/runs/<name>/          the pfsph output of each run (see pfsph.run)
    OUT/results/<name>.json   written atomically by the worker when the run ends

A result holds name, sweep, overrides, status ("finished"/"failed"), message, steps,
time (simulated), wall_time (of the whole run: the segments that led to the checkpoint a
resumed run started from plus the last one; the last segment's alone when the checkpoint
predates that record), segment_wall_time (the last segment), resumed_from,
threads, worker (host), pfsph_version, git_commit (of the package checkout, or null),
measure (``measure(run_dir)``, default :func:`final_diagnostics`), case, finished_at.

Resume rules, per run, when the sweep is started again on the same OUT:

* a result file whose stored case equals the run's resolved case: skipped (a failed
  one is redone only with ``retry_failed`` / ``--retry-failed``);
* no result, but ``runs/<name>`` holds the same case: the run is continued from its
  latest checkpoint (``resume_run``), or, when its meta.json already says finished or
  failed, only its result file is written;
* nothing there: a fresh run;
* a result or run directory made with a *different* case is an error (nothing is
  run or written) unless ``restart_changed`` / ``--restart-changed``: then it is
  redone from scratch.  Overrides, measure, pfsph version and commit do not count.

A failed run (guard violation, exception, lost worker, failing measure) gets a result
with status "failed" and its message; the other runs go on (a guard failure recurs on
``--retry-failed``; that option is for lost workers and failing measures).

Python: ``run_sweep(load_sweep("s.toml"), "OUT", n_workers=2)`` (or
:func:`sweep_from_base`, :func:`sweep_from_cases`).  Command line: ``pfsph sweep
S.toml -o OUT [--scheduler ADDRESS] [--workers N] [--threads-per-worker T] [--quiet]
[--restart-changed] [--retry-failed] [--measure MODULE:FUNCTION]``; exit status 0 when
every run finished, 1 when one failed, 2 for a bad sweep file or option.
"""
from __future__ import annotations

import argparse
import functools
import importlib
import json
import logging
import math
import os
import socket
import subprocess
import sys
import time
import uuid
from pathlib import Path

import numpy as np

from . import __version__
from .case import CaseError
from .case_file import case_from_dict, load_case
from .io.atomic import atomic_write_text
from .progress import _clock
from .sweep_file import Sweep, SweepError, SweepRun, load_sweep, sweep_from_base, sweep_from_cases


def _jsonify(obj):
    return json.loads(json.dumps(obj, default=lambda v: v.tolist() if isinstance(
        v, (np.ndarray, np.generic)) else str(v)))


def _read_json(path: Path):
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError):
        return None


def final_diagnostics(run_dir) -> dict:
    """The default measure: the last diagnostics row of a run."""
    from .run import load_diagnostics
    d = load_diagnostics(run_dir)
    return {k: _jsonify(d[k][-1]) for k in ("step", "time", "kinetic_energy", "centre_of_mass",
                                            "mean_density", "max_speed", "n_outside") if k in d}


@functools.lru_cache(maxsize=None)
def git_commit() -> str | None:
    """HEAD of the git checkout this pfsph is imported from (None if not in one)."""
    here = Path(__file__).resolve()
    try:
        tracked = subprocess.run(["git", "ls-files", "--error-unmatch", "__init__.py"],
                                 cwd=here.parent, capture_output=True, timeout=10)
        head = subprocess.run(["git", "rev-parse", "HEAD"], cwd=here.parent,
                              capture_output=True, text=True, timeout=10)
    except (OSError, subprocess.SubprocessError):
        return None
    ok = tracked.returncode == 0 and head.returncode == 0
    return (head.stdout.strip() or None) if ok else None


def _run_dir_case(run_dir: Path):
    if not (run_dir / "case.toml").exists():
        return None
    try:
        return _jsonify(load_case(run_dir / "case.toml").to_dict())
    except CaseError:
        return "unreadable"


def _run_task(spec: dict) -> dict:
    """One run on a worker: fresh, resumed or completed from meta.json; writes its result."""
    import numba

    from .run import latest_checkpoint, resume_run, run_case
    run_dir = Path(spec["run_dir"])
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    threads = spec["threads"] or max(1, min(numba.config.NUMBA_NUM_THREADS,
                                            cores // spec["per_host"]))
    status, message, steps, sim_time, measured, resumed = "failed", "", 0, 0.0, None, None
    wall = segment = 0.0
    try:
        same = _run_dir_case(run_dir) == spec["case"]
        meta = (_read_json(run_dir / "meta.json") or {}) if same else {}
        if meta.get("status") in ("finished", "failed") and "steps" in meta:
            status, message, steps = meta["status"], meta.get("message", ""), meta["steps"]
            sim_time, segment = meta["time"], meta["wall_time_s"]
            wall = meta.get("run_wall_time_s") or segment
            resumed = meta.get("resumed_from")
        else:
            if same and latest_checkpoint(run_dir) is not None:
                r = resume_run(run_dir, threads=threads, progress=spec["progress_every"])
                resumed = (_read_json(run_dir / "meta.json") or {}).get("resumed_from")
            else:
                case = case_from_dict(spec["case"], spec["case"]["case"]["name"])
                r = run_case(case, run_dir, threads=threads, progress=spec["progress_every"],
                             overwrite=True)
            status, message, steps, sim_time, segment = (r.status, r.message, r.steps, r.time,
                                                         r.wall_time)
            wall = r.run_wall_time if r.run_wall_time is not None else segment
        if status == "finished":
            try:
                measured = _jsonify((spec["measure"] or final_diagnostics)(run_dir))
            except Exception as exc:        # noqa: BLE001 - recorded, the sweep goes on
                status, message = "failed", f"measure failed: {type(exc).__name__}: {exc}"
    except Exception as exc:                # noqa: BLE001
        status, message = "failed", f"{type(exc).__name__}: {exc}" if not isinstance(
            exc, CaseError) else str(exc)
    return _write_result(spec, status=status, message=message, steps=steps, time=sim_time,
                         wall_time=wall, segment_wall_time=segment, resumed_from=resumed,
                         threads=threads, measure=measured)


def _write_result(spec: dict, **fields) -> dict:
    result = dict(name=spec["name"], sweep=spec["sweep"], overrides=spec["overrides"],
                  **{**dict(status="failed", message="", steps=0, time=0.0, wall_time=0.0,
                            resumed_from=None, threads=None, measure=None), **fields},
                  worker=socket.gethostname(), pfsph_version=__version__, git_commit=git_commit(),
                  case=spec["case"], finished_at=time.strftime("%Y-%m-%dT%H:%M:%S"))
    result["message"] = " ".join(str(result["message"]).split())
    atomic_write_text(spec["result"], json.dumps(_jsonify(result), indent=2) + "\n")
    return result


# ------------------------------------------------------------------ client side
def _connect(scheduler, n_workers: int):
    from distributed import Client, LocalCluster
    if isinstance(scheduler, Client):
        return scheduler, None, False
    try:
        if scheduler is None:
            cluster = LocalCluster(n_workers=n_workers, threads_per_worker=1, processes=True,
                                   dashboard_address=None, silence_logs=logging.ERROR)
            return Client(cluster), cluster, True
        return Client(scheduler, timeout="20s"), None, True
    except (OSError, ValueError) as exc:
        raise SweepError(f"cannot reach the Dask scheduler {scheduler or '(local)'}: {exc}") from None


def run_sweep(sweep: Sweep, out_dir, *, scheduler=None, n_workers: int = 1,
              threads_per_worker: int | None = None, progress: bool = True, measure=None,
              restart_changed: bool = False, retry_failed: bool = False,
              progress_every: float = 60.0) -> dict[str, dict]:
    """Run every run of ``sweep`` as one Dask task; return {run name: result dict}.

    ``scheduler``: None starts a local cluster of ``n_workers`` processes (one task at a
    time each); a string is the address of a running scheduler (dask-jobqueue,
    Kubernetes, ...; ``n_workers`` is then ignored); a ``distributed.Client`` is used as
    is.  ``threads_per_worker``: Numba threads of each run (None: the worker machine's
    cores / its number of workers).  ``measure(run_dir) -> dict`` (picklable; default
    :func:`final_diagnostics`) is stored in the result of finished runs.  Resume rules
    and the layout of ``out_dir``: see the module docstring.  Returned dicts equal the
    result files plus ``skipped`` (True for stored results that were not redone).
    ``progress``: a line on stderr as each run ends and, every ``progress_every``
    seconds (0: never), one from each running run with its name, simulated time and
    ETA (printed by the worker: on the client's stderr for a local cluster, in the
    worker's log for a remote scheduler).
    """
    if n_workers < 1 or (threads_per_worker is not None and threads_per_worker < 1):
        raise SweepError("workers and threads per worker must be >= 1")
    if not (isinstance(progress_every, (int, float)) and math.isfinite(progress_every)
            and progress_every >= 0):
        raise SweepError(f"progress every {progress_every!r} s: must be a number of seconds >= 0")
    if len({r.name for r in sweep.runs}) != len(sweep.runs):
        raise SweepError("duplicate run names")
    out = Path(out_dir).absolute()
    stored, todo, changed = {}, [], []
    for run in sweep.runs:
        cd = _jsonify(run.case.to_dict())
        old = _read_json(out / "results" / f"{run.name}.json")
        if old is not None and old.get("case") == cd:
            if old.get("status") == "finished" or not retry_failed:
                stored[run.name] = {**old, "skipped": True}
                continue
        elif old is not None or _run_dir_case(out / "runs" / run.name) not in (None, cd):
            changed.append(run.name)
        todo.append((run, cd))
    if changed and not restart_changed:
        raise SweepError(f"{out}: stored output of run(s) {', '.join(changed)} was made with a "
                         "different case; use --restart-changed to redo them, or another -o")
    say = (lambda text: print(text, file=sys.stderr, flush=True)) if progress else (lambda _: 0)
    total, t0, done, failed = len(sweep.runs), time.perf_counter(), 0, 0
    say(f"sweep {sweep.name}: {total} runs, {len(stored)} already done, {len(todo)} to run")
    computed = {}
    client = cluster = None
    owned = False
    try:
        if todo:
            client, cluster, owned = _connect(scheduler, n_workers)
        (out / "results").mkdir(parents=True, exist_ok=True)
        atomic_write_text(out / "sweep.json", json.dumps(_jsonify(dict(
            name=sweep.name, source=sweep.source, pfsph_version=__version__,
            git_commit=git_commit(), runs=[dict(name=r.name, overrides=r.overrides,
                                                case=r.case.to_dict()) for r in sweep.runs])),
            indent=2) + "\n")
        if not todo:
            return {r.name: stored[r.name] for r in sweep.runs}
        from distributed import as_completed
        hosts = [w.get("host") for w in client.scheduler_info().get("workers", {}).values()]
        per_host = max([hosts.count(h) for h in hosts] or [1])
        futures = {}
        for run, cd in todo:
            if run.name in changed:
                (out / "results" / f"{run.name}.json").unlink(missing_ok=True)
            spec = dict(name=run.name, sweep=sweep.name, overrides=_jsonify(run.overrides),
                        case=cd, run_dir=str(out / "runs" / run.name), measure=measure,
                        result=str(out / "results" / f"{run.name}.json"),
                        threads=threads_per_worker, per_host=per_host,
                        progress_every=float(progress_every) if progress else 0.0)
            key = f"pfsph-{sweep.name}-{run.name}-{uuid.uuid4().hex[:8]}"
            futures[client.submit(_run_task, spec, key=key, pure=False)] = spec
        for fut in as_completed(futures):
            spec = futures[fut]
            try:
                res = fut.result()
            except Exception as exc:        # noqa: BLE001 - e.g. a lost worker
                res = _write_result(spec, status="failed",
                                    message=f"{type(exc).__name__}: {exc}")
            computed[spec["name"]] = {**res, "skipped": False}
            done, failed = done + 1, failed + (res["status"] != "finished")
            elapsed = time.perf_counter() - t0
            eta = elapsed / done * (len(todo) - done)
            say(f"sweep {sweep.name}: {len(stored) + done}/{total} done "
                f"({len(stored)} skipped, {failed} failed)  elapsed {_clock(elapsed)}  "
                f"ETA {_clock(eta)}  | {spec['name']}: {res['status']}, {res['steps']} steps, "
                f"{res['wall_time']:.1f} s")
    finally:
        _disconnect(client, cluster, owned)
    return {r.name: stored.get(r.name) or computed[r.name] for r in sweep.runs}


def _quiet_dask_logs() -> int:
    """Raise the level of Dask's logger to CRITICAL; return the old level."""
    logger = logging.getLogger("distributed")
    old = logger.level
    logger.setLevel(logging.CRITICAL)
    return old


def _disconnect(client, cluster, owned: bool) -> None:
    """Close the client (if this sweep opened it) and the local cluster (if any).

    A local cluster's workers and scheduler are first made quiet: as they shut down, a
    heartbeat caught on a closing connection is logged with a traceback
    (``CommClosedError``), which is noise once every result is in.  A remote
    scheduler's workers keep their logging.
    """
    old = None
    if cluster is not None:
        try:
            client.run(_quiet_dask_logs)
        except Exception:                   # noqa: BLE001 - workers already gone
            pass
        old = _quiet_dask_logs()
    try:
        if client is not None and owned:
            client.close()
        if cluster is not None:
            cluster.close()
    finally:
        if old is not None:
            logging.getLogger("distributed").setLevel(old)


# ------------------------------------------------------------------ command line
def add_cli(subparsers) -> None:
    """Add the ``sweep`` sub-command to an argparse ``subparsers`` object."""
    p = subparsers.add_parser("sweep", help="run a study (a list of runs) through Dask",
                              description="Run the runs of a sweep file through Dask; rerun "
                              "to resume (finished runs are skipped).")
    p.add_argument("sweep", help="sweep file (TOML)")
    p.add_argument("-o", "--out", required=True, help="output directory (shared by all workers)")
    p.add_argument("--scheduler", default=None,
                   help="address of a running Dask scheduler (default: a local cluster)")
    p.add_argument("--workers", type=int, default=1, help="local worker processes (default 1; not with --scheduler)")
    p.add_argument("--threads-per-worker", type=int, default=None,
                   help="Numba threads per run (default: cores / workers of the machine)")
    p.add_argument("--measure", default=None, metavar="MODULE:FUNCTION",
                   help="importable measure(run_dir) -> dict stored in each result")
    p.add_argument("--restart-changed", action="store_true",
                   help="redo runs whose stored output was made with a different case")
    p.add_argument("--retry-failed", action="store_true", help="redo runs stored as failed")
    p.add_argument("--quiet", action="store_true", help="no progress lines")
    p.add_argument("--progress-every", type=float, default=60.0, metavar="S",
                   help="a progress line from each running run every S seconds (default 60; "
                        "0: only as runs end)")


def format_table(results: dict[str, dict]) -> str:
    width = max([len(n) for n in results] + [3])
    lines = [f"{'run':<{width}}  status    steps   wall [s]  note"]
    for name, r in results.items():
        note = "stored" if r.get("skipped") else (
            f"resumed from step {r['resumed_from']}" if r.get("resumed_from") else "")
        lines.append(f"{name:<{width}}  {r['status']:<8}  {r['steps']:>5}  {r['wall_time']:>9.1f}"
                     f"  {note}".rstrip())
    return "\n".join(lines)


def cli_main(args) -> int:
    """Run ``pfsph sweep``; exit status 0 (all finished), 1 (a run failed), 2 (bad input)."""
    try:
        measure = None
        if args.measure:
            module, _, func = args.measure.partition(":")
            try:
                measure = getattr(importlib.import_module(module), func)
            except (ImportError, AttributeError, ValueError) as exc:
                raise SweepError(f"--measure {args.measure}: cannot import ({exc})") from None
        sweep = load_sweep(args.sweep)
        results = run_sweep(sweep, args.out, scheduler=args.scheduler, n_workers=args.workers,
                            threads_per_worker=args.threads_per_worker, progress=not args.quiet,
                            measure=measure, restart_changed=args.restart_changed,
                            retry_failed=args.retry_failed, progress_every=args.progress_every)
    except CaseError as exc:
        print(f"pfsph: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("pfsph: sweep interrupted; run the same command again to resume", file=sys.stderr)
        return 130
    print(format_table(results))
    failed = [r for r in results.values() if r["status"] != "finished"]
    for r in failed:
        print(f"pfsph: run {r['name']!r} failed: {r['message']}", file=sys.stderr)
    return 1 if failed else 0


def _main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="pfsph")
    add_cli(parser.add_subparsers(dest="command", required=True))
    return cli_main(parser.parse_args(["sweep", *(sys.argv[1:] if argv is None else argv)]))


__all__ = ["Sweep", "SweepRun", "SweepError", "load_sweep", "sweep_from_base", "sweep_from_cases",
           "run_sweep", "final_diagnostics", "add_cli", "cli_main"]

if __name__ == "__main__":
    from pfsph.sweep import _main as _entry     # the importable module, not __main__ (pickling)
    sys.exit(_entry())
