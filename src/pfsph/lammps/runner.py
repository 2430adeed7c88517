"""Find and run LAMMPS (PyPI ``lammps`` + ``mpich`` wheels) for exported decks.

The wheels install ``lmp`` and ``mpirun`` into ``<prefix>/bin`` next to the Python
executable; the LAMMPS binary needs mpich's ``libmpi.so.12`` from ``<prefix>/lib`` on
``LD_LIBRARY_PATH``.  :func:`find_lammps` locates both and builds that environment;
:func:`run_deck` runs an input script and parses LAMMPS' loop timing line

    Loop time of X on P procs for S steps with A atoms
"""
from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import threading
from dataclasses import dataclass, field
from pathlib import Path

INSTALL_HINT = 'pip install "pfsph[lammps]" (PyPI packages lammps and mpich)'

_LOOP_LINE = re.compile(
    r"Loop time of\s+(?P<time>\S+)\s+on\s+(?P<procs>\d+)\s+procs?\s+for\s+"
    r"(?P<steps>\d+)\s+steps\s+with\s+(?P<atoms>\d+)\s+atoms")


class LammpsNotAvailable(RuntimeError):
    """LAMMPS (or its MPI launcher) is missing or broken; install it with
    ``pip install "pfsph[lammps]"``."""

    def __init__(self, reason: str):
        reason = " ".join(str(reason).split())  # one line
        super().__init__(f"LAMMPS not available: {reason}; install with {INSTALL_HINT}")
        self.reason = reason


@dataclass(frozen=True)
class LammpsInstall:
    """A usable LAMMPS installation.

    lmp: the LAMMPS executable; mpirun: the MPI launcher (None when not found, then
    only single-process runs work); env: the environment to run them in (the current
    one with the install's ``lib`` directories prepended to ``LD_LIBRARY_PATH``).
    """

    lmp: Path
    mpirun: Path | None
    env: dict = field(repr=False, compare=False)


@dataclass(frozen=True)
class LammpsRun:
    """Result of :func:`run_deck` (from the last ``Loop time of ...`` line)."""

    loop_time_s: float
    n_steps: int
    n_procs: int
    n_atoms: int
    seconds_per_step: float
    stdout: str = field(repr=False)


def _candidate_dirs(prefix) -> list[Path]:
    if prefix is not None:
        base = Path(prefix)
        return [base / "bin", base]
    dirs = [Path(sys.executable).parent, Path(sys.prefix) / "bin"]
    dirs += [Path(p) for p in os.environ.get("PATH", "").split(os.pathsep) if p]
    unique: list[Path] = []
    for d in dirs:
        if d not in unique:
            unique.append(d)
    return unique


def _find_executable(name: str, dirs: list[Path]) -> Path | None:
    for d in dirs:
        candidate = d / name
        if candidate.is_file() and os.access(candidate, os.X_OK):
            return candidate
    return None


def _last_line(text: str) -> str:
    lines = [line.strip() for line in text.splitlines() if line.strip()]
    return lines[-1] if lines else "no output"


def find_lammps(prefix=None, check_timeout_s: float = 60.0) -> LammpsInstall:
    """Locate ``lmp`` and ``mpirun`` and check that LAMMPS starts.

    Search order: with ``prefix`` given, only ``prefix/bin`` and ``prefix``; otherwise
    the directory of ``sys.executable``, ``sys.prefix/bin``, then ``PATH``.  The
    environment gets ``<install>/lib`` (and ``sys.prefix/lib`` when searching the
    default places) prepended to ``LD_LIBRARY_PATH``, where mpich's wheel keeps
    ``libmpi.so.12``.

    Raises :class:`LammpsNotAvailable` (one-line reason) if ``lmp`` is missing, if
    ``lmp -h`` fails to start or exits non-zero, or if the build lacks the SPH package.
    """
    dirs = _candidate_dirs(prefix)
    lmp = _find_executable("lmp", dirs)
    if lmp is None:
        where = ", ".join(str(d) for d in dirs[:3]) + (" and PATH" if prefix is None else "")
        raise LammpsNotAvailable(f"no 'lmp' executable in {where}")
    mpirun = _find_executable("mpirun", [lmp.parent] + dirs)

    lib_dirs = [lmp.parent.parent / "lib"]
    if prefix is None:
        lib_dirs.append(Path(sys.prefix) / "lib")
    env = dict(os.environ)
    existing = [p for p in env.get("LD_LIBRARY_PATH", "").split(os.pathsep) if p]
    new_dirs = []
    for d in lib_dirs:
        if d.is_dir() and str(d) not in new_dirs:
            new_dirs.append(str(d))
    env["LD_LIBRARY_PATH"] = os.pathsep.join(new_dirs + [p for p in existing
                                                         if p not in new_dirs])

    try:
        check = subprocess.run([str(lmp), "-h"], env=env, capture_output=True, text=True,
                               timeout=check_timeout_s, stdin=subprocess.DEVNULL)
    except (OSError, subprocess.TimeoutExpired) as error:
        raise LammpsNotAvailable(f"'{lmp} -h' failed to start: {error}") from error
    if check.returncode != 0:
        raise LammpsNotAvailable(f"'{lmp} -h' exited with status {check.returncode}: "
                                 f"{_last_line(check.stderr or check.stdout)}")
    if "sph/taitwater/morris" not in check.stdout:
        raise LammpsNotAvailable(f"LAMMPS at {lmp} was built without the SPH package")
    return LammpsInstall(lmp=lmp, mpirun=mpirun, env=env)


def _kill_group(process: subprocess.Popen, fired: list) -> None:
    fired.append(True)
    try:
        os.killpg(process.pid, signal.SIGKILL)
    except (ProcessLookupError, PermissionError):
        pass


def run_deck(deck_dir, input_file, n_procs: int = 1, variables: dict | None = None,
             timeout_s: float | None = None, log_file=None, *,
             install: LammpsInstall | None = None, stream: bool = False,
             on_line=None) -> LammpsRun:
    """Run a LAMMPS input script and return its loop timing.

    Runs ``mpirun -np N lmp -in INPUT -var k v ... -log none -nocite`` (``lmp`` alone
    for ``n_procs == 1``; ``-log log_file`` when given) with the working directory
    ``deck_dir`` and the environment of :func:`find_lammps` (or of ``install``).
    Output (stdout and stderr together) is captured, not shown, unless ``stream``;
    ``on_line(line)`` is called with every line as it arrives (progress display).

    Raises :class:`LammpsNotAvailable` when LAMMPS (or, for ``n_procs > 1``, mpirun) is
    missing, ``TimeoutError`` after ``timeout_s`` seconds (the whole process group is
    killed), and ``RuntimeError`` carrying the last LAMMPS ``ERROR`` line on a
    non-zero exit or when no ``Loop time`` line was printed.
    """
    n_procs = int(n_procs)
    if n_procs < 1:
        raise ValueError("n_procs must be at least 1")
    install = find_lammps() if install is None else install
    command = [str(install.lmp), "-in", os.fspath(input_file)]
    for key, value in (variables or {}).items():
        command += ["-var", str(key), str(value)]
    command += ["-log", "none" if log_file is None else os.fspath(log_file), "-nocite"]
    if n_procs > 1:
        if install.mpirun is None:
            raise LammpsNotAvailable(f"no 'mpirun' next to {install.lmp} for {n_procs} procs")
        command = [str(install.mpirun), "-np", str(n_procs)] + command

    process = subprocess.Popen(command, cwd=os.fspath(deck_dir), env=install.env,
                               stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                               stderr=subprocess.STDOUT, text=True,
                               start_new_session=True)
    fired: list = []
    timer = None
    if timeout_s is not None:
        timer = threading.Timer(float(timeout_s), _kill_group, args=(process, fired))
        timer.daemon = True
        timer.start()
    lines = []
    try:
        assert process.stdout is not None
        for line in process.stdout:
            lines.append(line)
            if stream:
                sys.stdout.write(line)
            if on_line is not None:
                on_line(line)
        returncode = process.wait()
    except BaseException:
        _kill_group(process, [])
        process.wait()
        raise
    finally:
        if timer is not None:
            timer.cancel()
    output = "".join(lines)

    if fired:
        raise TimeoutError(f"LAMMPS run of {input_file} in {deck_dir} exceeded "
                           f"{timeout_s} s and was killed")
    if returncode != 0:
        errors = [line.strip() for line in lines if "ERROR" in line]
        detail = errors[-1] if errors else _last_line(output)
        raise RuntimeError(f"LAMMPS exited with status {returncode}: {detail}")

    matches = list(_LOOP_LINE.finditer(output))
    if not matches:
        raise RuntimeError(f"no 'Loop time of ...' line in LAMMPS output: {_last_line(output)}")
    last = matches[-1]
    loop_time = float(last.group("time"))
    steps = int(last.group("steps"))
    return LammpsRun(loop_time_s=loop_time, n_steps=steps,
                     n_procs=int(last.group("procs")), n_atoms=int(last.group("atoms")),
                     seconds_per_step=loop_time / steps if steps > 0 else float("nan"),
                     stdout=output)
