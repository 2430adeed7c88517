"""Command line: ``pfsph run | resume | branch | info | show | measure | bench | export | parity |
sweep | calibrate | study | report``."""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from . import __version__


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="pfsph", description="Pairwise-force SPH droplets "
                                "(Shigorina, Kordilla & Tartakovsky, PRE 96, 033115, 2017)")
    p.add_argument("--version", action="version", version=f"pfsph {__version__}")
    sub = p.add_subparsers(dest="command", required=True)

    r = sub.add_parser("run", help="run a case file")
    r.add_argument("case", help="case file (TOML)")
    r.add_argument("-o", "--out", required=True, help="output directory")
    r.add_argument("--threads", type=int, default=None, help="Numba threads (default: all cores)")
    r.add_argument("--overwrite", action="store_true", help="replace an existing output directory")
    r.add_argument("--quiet", action="store_true", help="no progress line")
    r.add_argument("--engine", choices=("pfsph", "lammps"), default="pfsph",
                   help="pfsph (default) or LAMMPS through mpirun (see 'pfsph export lammps')")
    r.add_argument("--np", type=int, default=1, dest="n_procs",
                   help="MPI ranks for --engine lammps (default 1)")

    s = sub.add_parser("resume", help="continue a run from its latest checkpoint")
    s.add_argument("out", help="output directory of the run")
    s.add_argument("--threads", type=int, default=None,
                   help="Numba threads (default: as the run; needed for a bitwise identical result)")
    s.add_argument("--quiet", action="store_true")

    br = sub.add_parser("branch", help="continue a run from one of its checkpoints in a new "
                        "directory, with the flow changed there (stopped, its mean removed, "
                        "or damped) or the wettability switched")
    br.add_argument("run", help="output directory of the run to branch")
    br.add_argument("-o", "--out", required=True, help="output directory of the branch")
    br.add_argument("--step", type=int, default=None,
                    help="step of the checkpoint to branch at (default: the latest)")
    br.add_argument("--end-time", type=float, default=None, help="new end time (s)")
    change = br.add_mutually_exclusive_group()
    change.add_argument("--zero-velocity", dest="velocity", action="store_const", const="zero",
                        help="set every fluid velocity to 0 (the flow stopped)")
    change.add_argument("--remove-mean-velocity", dest="velocity", action="store_const",
                        const="remove-mean",
                        help="subtract the fluid's mean velocity (the fall stopped; the flow "
                        "relative to it kept)")
    change.add_argument("--zero-velocity-below", type=float, default=None, metavar="HEIGHT",
                        help="set to 0 the velocities of the fluid less than HEIGHT (m) above "
                        "the highest solid particle")
    br.add_argument("--damping-time", type=float, default=None, metavar="TAU",
                    help="damp every fluid velocity by -v/TAU (s) from the branch point on")
    br.add_argument("--solid-fluid-strength", type=float, default=None, metavar="S_SF",
                    help="a new solid-fluid strength s_sf (N, Eq. 11) from the branch point on: "
                    "the wettability switched (e.g. a spread droplet made to recede, to "
                    "measure the receding angle)")
    br.add_argument("--gravity", type=float, nargs=3, default=None, metavar=("GX", "GY", "GZ"),
                    help="a new body force (m/s^2) from the branch point on (e.g. the pressure "
                    "on a liquid layer lowered)")
    br.add_argument("--run-to-end", action="store_true",
                    help="no equilibrium stop: run to the end time even once static")
    br.add_argument("--snapshot-every", type=int, default=None, metavar="STEPS",
                    help="new snapshot interval (default: the run's)")
    br.add_argument("--checkpoint-every", type=int, default=None, metavar="STEPS",
                    help="new checkpoint interval (default: the run's)")
    br.add_argument("--threads", type=int, default=None,
                    help="Numba threads (default: as the run; needed for a bitwise identical result)")
    br.add_argument("--overwrite", action="store_true", help="replace an existing branch directory")
    br.add_argument("--no-run", action="store_true",
                    help="only write the branch (continue it with 'pfsph resume')")
    br.add_argument("--quiet", action="store_true", help="no progress line")

    i = sub.add_parser("info", help="particle counts, neighbours, time-step limits, cost estimate")
    i.add_argument("case")
    i.add_argument("--threads", type=int, default=None)

    w = sub.add_parser("show", help="PNG of a snapshot (or of a case file's geometry): "
                       "side view and cross-section")
    w.add_argument("out", help="output directory of a run, or a case file (.toml): its "
                   "initial particles")
    w.add_argument("--step", type=int, default=None, help="snapshot step (default: last)")
    w.add_argument("--png", default=None, help="PNG path (default: OUT/show_step_N.png)")

    m = sub.add_parser("measure", help="droplet measurements of a snapshot (contact angle, "
                       "volume, virial pressure)")
    m.add_argument("out", help="output directory of a run (pfsph or --engine lammps)")
    m.add_argument("--step", type=int, default=None, help="snapshot step (default: last)")
    m.add_argument("--json", default=None, help="also write the numbers to this JSON file")
    m.add_argument("--history", action="store_true",
                   help="measure every snapshot (see --every) and print one line each: "
                        "angles, height, R_eq, centre height, rms speed, wetting state")
    m.add_argument("--every", type=int, default=1,
                   help="with --history: every N-th snapshot (the last always included)")
    m.add_argument("--csv", default=None, help="with --history: also write the table as CSV")
    m.add_argument("--pressure", action="store_true",
                   help="on a rough surface: also the liquid's virial pressure h .. 2h above "
                        "the roughness tops, over the contact area and by ring (Pa; about 0.6 s "
                        "more a snapshot at 2e5 particles)")
    m.add_argument("--png", default=None,
                   help="with --history: also draw angles, wet fractions by ring and (with "
                        "--pressure) slab pressures against time to this PNG")
    m.add_argument("--critical-pressure", type=float, default=None, metavar="PA",
                   help="with --png: draw Eq. 30's p_c (Pa) on the pressure panel")
    m.add_argument("--pressure-offset", type=float, default=0.0, metavar="PA",
                   help="with --critical-pressure: draw p_c shifted by this (Pa), e.g. the "
                        "intercept of the free-droplet virial fit (pfsph calibrate "
                        "surface-tension)")

    e = sub.add_parser("export", help="write a case as a deck for another engine")
    e.add_argument("engine", choices=("lammps",), help="target engine")
    e.add_argument("case", help="case file (TOML)")
    e.add_argument("-o", "--out", required=True, help="deck directory")

    q = sub.add_parser("parity", help="pfsph's LAMMPS-compatible mode against LAMMPS, "
                       "particle by particle")
    q.add_argument("--steps", type=int, default=200)
    q.add_argument("--np", type=int, default=1, dest="n_procs", help="LAMMPS MPI ranks")
    q.add_argument("--radius", type=float, default=0.3e-3, help="droplet radius (m)")

    from .sweep import add_cli as add_sweep
    add_sweep(sub)
    from .studies.cli import add_cli as add_studies
    add_studies(sub)

    b = sub.add_parser("bench", help="pfsph against LAMMPS on the reference sessile droplet")
    b.add_argument("--steps", type=int, default=200,
                   help="steps of each engine (LAMMPS stops near step 250 on this start)")
    b.add_argument("--scaling-steps", type=int, default=40)
    b.add_argument("--threads", type=int, default=2)
    b.add_argument("--np", type=int, default=2, dest="n_procs", help="LAMMPS MPI ranks")
    b.add_argument("--repeats", type=int, default=3,
                   help="alternating timings of each engine; medians are compared")
    b.add_argument("--no-lammps", action="store_true")
    b.add_argument("--no-scaling", action="store_true")
    b.add_argument("--json", default=None, help="also write the numbers to this JSON file")
    return p


def _error(message: str, status: int = 2) -> int:
    print(f"pfsph: error: {message}", file=sys.stderr)
    return status


def _measure(args) -> int:
    """``pfsph measure``: one snapshot, or with ``--history`` every (N-th) one."""
    import json
    from .io.atomic import atomic_write_text
    from .measure import snapshot as ms
    if not args.history and (args.csv or args.png or args.every != 1):
        return _error("--csv, --png and --every go with --history", 2)
    if args.png is None and (args.critical_pressure is not None or args.pressure_offset):
        return _error("--critical-pressure and --pressure-offset go with --png", 2)
    if args.critical_pressure is not None and not args.pressure:
        return _error("--critical-pressure is drawn on the pressure panel: add --pressure", 2)
    if args.pressure_offset and args.critical_pressure is None:
        return _error("--pressure-offset shifts the p_c line: add --critical-pressure", 2)
    if args.history and args.step is not None:
        return _error("--step and --history exclude each other", 2)
    if args.every < 1:
        return _error(f"--every {args.every}: must be a positive whole number", 2)
    from .case import load_case
    case_path = Path(args.out) / "case.toml"
    case = load_case(case_path) if case_path.exists() else None
    if args.pressure and case is not None and not any(b.kind == "rough_surface"
                                                      for b in case.bodies):
        return _error(f"{args.out}: --pressure measures over the tops of a rough surface; "
                      f"this case has none", 2)
    try:
        result = (ms.measure_history(args.out, args.every, pressure=args.pressure)
                  if args.history else ms.measure_snapshot(args.out, args.step,
                                                           pressure=args.pressure))
    except ValueError as exc:
        return _error(f"{args.out}: {exc}", 1)
    print(ms.format_history(result) if args.history else ms.format_measurement(result))
    if args.csv:
        atomic_write_text(args.csv, ms.history_csv(result))
    if args.png:
        from .history_plot import plot_history
        plot_history(result, args.png, title=f"{case.name} ({Path(args.out).name})",
                     critical=args.critical_pressure,
                     pressure_offset=args.pressure_offset)
    if args.json:
        atomic_write_text(args.json, json.dumps(result, indent=2) + "\n")
    return 0


def main(argv=None) -> int:
    args = _parser().parse_args(argv)
    from .case import CaseError
    from .lammps.runner import LammpsNotAvailable
    from .simulation import SimulationError
    try:
        return _dispatch(args)
    except CaseError as exc:
        return _error(str(exc))
    except SimulationError as exc:   # e.g. the initial state or `info`'s timing steps fail the guard
        return _error(str(exc), 1)
    except LammpsNotAvailable as exc:
        return _error(str(exc), 3)
    except (RuntimeError, TimeoutError) as exc:   # a LAMMPS run or a study run failed
        return _error(" ".join(str(exc).split()), 1)
    except BrokenPipeError:          # output piped into e.g. `head`, which has exited
        import os
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())   # no flush error at exit
        return 1


def _dispatch(args) -> int:
    from .case import load_case
    if args.command == "run":
        case = load_case(args.case)
        if args.engine == "lammps":
            from .lammps.engine import run_with_lammps
            if args.n_procs < 1:
                return _error(f"--np {args.n_procs}: must be at least 1")
            result = run_with_lammps(case, args.out, n_procs=args.n_procs,
                                     progress=not args.quiet, overwrite=args.overwrite)
            return _report(result)
        from .run import run_case
        result = run_case(case, args.out, threads=args.threads, progress=not args.quiet,
                          overwrite=args.overwrite)
        return _report(result)
    if args.command == "measure":
        return _measure(args)
    if args.command == "export":
        from .lammps.export import export_case
        deck = export_case(load_case(args.case), args.out)
        for note in deck.notes:
            print(f"note: LAMMPS' model differs: {note}", file=sys.stderr)
        print(f"{deck.directory}/{deck.input_file}: {deck.n_fluid} fluid + {deck.n_solid} solid "
              f"particles, {deck.n_steps} steps; run with: cd {deck.directory} && "
              f"mpirun -np N lmp -in {deck.input_file}")
        return 0
    if args.command == "parity":
        if args.n_procs < 1 or args.steps < 1:
            return _error(f"--np {args.n_procs} --steps {args.steps}: both must be at least 1")
        from .lammps.parity import format_parity, parity_case, run_parity
        print(format_parity(run_parity(parity_case(radius=args.radius, steps=args.steps),
                                       n_procs=args.n_procs)))
        return 0
    if args.command == "resume":
        from .run import resume_run
        return _report(resume_run(args.out, threads=args.threads, progress=not args.quiet))
    if args.command == "branch":
        from .branch import branch_run
        from .run import resume_run
        velocity = "zero-below" if args.zero_velocity_below is not None else args.velocity
        done = branch_run(args.run, args.out, step=args.step, end_time=args.end_time,
                          velocity=velocity, below=args.zero_velocity_below,
                          damping_time=args.damping_time, snapshot_every=args.snapshot_every,
                          checkpoint_every=args.checkpoint_every, run_to_end=args.run_to_end,
                          solid_fluid_strength=args.solid_fluid_strength,
                          gravity=args.gravity, overwrite=args.overwrite)
        changes = [f"velocity {velocity}" + (f" below {args.zero_velocity_below:g} m "
                   f"({done['fluid_changed']} fluid particles)" if velocity == "zero-below" else "")
                   ] if velocity else []
        if args.damping_time is not None:
            changes.append(f"damping time {args.damping_time:g} s")
        if args.solid_fluid_strength is not None:
            changes.append(f"s_sf {done['trunk_solid_fluid_strength']:g} -> "
                           f"{done['solid_fluid_strength']:g} N")
        if args.gravity is not None:
            changes.append("gravity {} -> {} m/s^2".format(
                *(" ".join(f"{g:g}" for g in done[k]) for k in ("trunk_gravity", "gravity"))))
        print(f"{args.out}: branched from {args.run} at step {done['step']} "
              f"(t = {done['time'] * 1e3:.4g} ms), {', '.join(changes) or 'unchanged'}, "
              f"to t = {done['end_time'] * 1e3:.4g} ms")
        if args.no_run:
            return 0
        return _report(resume_run(args.out, threads=args.threads, progress=not args.quiet))
    if args.command == "info":
        from .info import case_info, format_info
        from .run import _set_threads
        _set_threads(args.threads)
        print(format_info(case_info(load_case(args.case))))
        return 0
    if args.command == "show" and str(args.out).endswith(".toml"):
        from .show import render_case_png
        png = Path(args.png) if args.png else Path(args.out).with_suffix(".png")
        render_case_png(args.out, png)
        print(png)
        return 0
    if args.command == "show":
        from .run import load_snapshot
        from .show import render_snapshot_png
        snap, path = load_snapshot(args.out, args.step)
        png = Path(args.png) if args.png else Path(args.out) / f"show_step_{snap.step}.png"
        render_snapshot_png(path, png)
        print(png)
        return 0
    if args.command == "bench":
        return _bench(args)
    if args.command == "sweep":
        from .sweep import cli_main
        return cli_main(args)
    if args.command in ("calibrate", "study", "report"):
        from .studies.cli import main as studies_main
        return studies_main(args)
    raise AssertionError(args.command)


def _whole_run(result) -> str:
    """For a resumed run: the wall time of the whole run, when its checkpoint stored it."""
    total = result.run_wall_time
    if total is None or total - result.wall_time < 0.05:
        return ""
    return f" ({total:.1f} s for the whole run)"


def _report(result) -> int:
    if result.status == "finished":
        print(f"finished: {result.steps} steps, t = {result.time * 1e3:.4g} ms, "
              f"{result.wall_time:.1f} s wall{_whole_run(result)}; output in {result.out_dir}")
        return 0
    print(f"pfsph: run {result.status}: {result.message}", file=sys.stderr)
    if (result.out_dir / "checkpoints").is_dir():
        print(f"last good checkpoint kept in {result.out_dir / 'checkpoints'}", file=sys.stderr)
    return 1


def _bench(args) -> int:
    import json

    from .bench import run_benchmark
    from .lammps.runner import LammpsNotAvailable
    for flag, value in (("--steps", args.steps), ("--scaling-steps", args.scaling_steps),
                        ("--threads", args.threads), ("--np", args.n_procs),
                        ("--repeats", args.repeats)):
        if value < 1:
            return _error(f"{flag} {value}: must be at least 1")
    try:
        out = run_benchmark(steps=args.steps, scaling_steps=args.scaling_steps,
                            threads=args.threads, n_procs=args.n_procs,
                            with_lammps=not args.no_lammps, scaling=not args.no_scaling,
                            repeats=args.repeats)
    except LammpsNotAvailable as exc:
        return _error(str(exc), 3)
    except (RuntimeError, TimeoutError) as exc:   # a LAMMPS run or a study run failed
        return _error(" ".join(str(exc).split()), 1)
    if args.json:
        from .io.atomic import atomic_write_text
        atomic_write_text(args.json, json.dumps(out, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
