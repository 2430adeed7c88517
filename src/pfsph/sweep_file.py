"""Sweep descriptions: a base case plus overrides (the sweep file format is described
in :mod:`pfsph.sweep`).  :func:`load_sweep` reads a sweep file, :func:`sweep_from_base`
and :func:`sweep_from_cases` build one in Python; every run's case is validated here,
before anything runs or is written.
"""
from __future__ import annotations

import copy
import itertools
import json
import re
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

from .case import Case, CaseError
from .case_file import _SECTIONS, case_from_dict, load_case


class SweepError(CaseError):
    """Invalid sweep description or output directory; the message is one line."""


@dataclass
class SweepRun:
    name: str
    case: Case
    overrides: dict = field(default_factory=dict)


@dataclass
class Sweep:
    name: str
    runs: list[SweepRun]
    source: str = ""


_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9._+=-]{0,199}\Z")
_EXCLUSIVE = {"time.steps": ("time.end_time",), "time.end_time": ("time.steps",),
              "gravity.vector": ("gravity.magnitude", "gravity.inclination_deg"),
              "gravity.magnitude": ("gravity.vector",),
              "gravity.inclination_deg": ("gravity.vector",)}


def _check_name(name, what="run") -> str:
    if not isinstance(name, str) or not _NAME.match(name):
        raise SweepError(f"{what} name {name!r}: must be 1-200 characters of letters, digits "
                         "and ._+=- (starting with a letter or digit)")
    return name


def _show(value) -> str:
    return json.dumps(value) if isinstance(value, (str, list, dict)) else str(value)


# ------------------------------------------------------------------ building runs
def _apply(data: dict, key: str, value):
    parts = key.split(".")
    if len(parts) < 2 or not all(parts):
        raise ValueError("a key must read 'section.key' (e.g. 'time.steps', 'bodies.0.radius')")
    if parts[0] not in _SECTIONS:
        raise ValueError(f"unknown section {parts[0]!r}; known sections: " + ", ".join(_SECTIONS))
    node = data
    for depth, part in enumerate(parts):
        last = depth == len(parts) - 1
        if isinstance(node, list):
            if not part.isdigit() or int(part) >= len(node):
                raise ValueError(f"{part!r}: not an index of {'.'.join(parts[:depth])} "
                                 f"(0 to {len(node) - 1})")
            part = int(part)
        elif not isinstance(node, dict):
            raise ValueError(f"{'.'.join(parts[:depth])} is not a table")
        if last:
            node[part] = copy.deepcopy(value)
        else:
            if isinstance(node, dict) and part not in node:
                node[part] = {}
            node = node[part]


def _build(run_name: str, raw: dict, overrides: dict, default_name: str) -> Case:
    data = copy.deepcopy(raw)
    for key, value in overrides.items():
        try:
            _apply(data, key, value)
        except ValueError as exc:
            raise SweepError(f"run {run_name!r}: set {key!r} = {_show(value)}: {exc}") from None
        for other in _EXCLUSIVE.get(key, ()):
            section, name = other.split(".")
            if other not in overrides and isinstance(data.get(section), dict):
                data[section].pop(name, None)
    try:
        return case_from_dict(data, default_name)
    except CaseError as exc:
        msg = str(exc)
        paths = {k: re.sub(r"\.(\d+)(?=\.|$)", r"[\1]", k) for k in overrides}
        hits = [k for k, p in paths.items() if p in msg]
        where = f"set {max(hits, key=len)!r}: " if hits else ""
        raise SweepError(f"run {run_name!r}: {where}{msg}") from None


def _label(value) -> str:
    if isinstance(value, list):
        return "x".join(_label(v) for v in value)
    text = json.dumps(value) if isinstance(value, bool) else repr(value) if isinstance(
        value, float) else str(value)
    return re.sub(r"[^A-Za-z0-9._+=-]", "-", text)


def sweep_from_base(name: str, base, runs: dict | None = None, *, common: dict | None = None,
                    grid: dict | None = None, source: str = "") -> Sweep:
    """A sweep from a base case (a case file path, a TOML-layout dict or a Case, whose
    ``to_dict()`` then fixes the derived defaults), ``runs`` {run name: overrides},
    ``common`` overrides of all runs and a ``grid`` {key: [values]} (see module doc)."""
    _check_name(name, "sweep")
    if isinstance(base, Case):
        raw, default_name = base.to_dict(), base.name
    elif isinstance(base, dict):
        raw, default_name = base, "case"
    else:
        path = Path(base)
        try:
            load_case(path)                     # validates; errors name the file
        except CaseError as exc:
            raise SweepError(f"sweep.base: {exc}") from None
        raw, default_name = tomllib.loads(path.read_text()), path.stem
    grid = dict(grid or {})
    for key, values in grid.items():
        if not isinstance(values, list) or not values:
            raise SweepError(f"sweep.grid.{key!r} = {_show(values)}: must be a non-empty list")
    leaves = [k.rsplit(".", 1)[-1] for k in grid]
    labels = [leaf if leaves.count(leaf) == 1 else k.replace(".", "-")
              for leaf, k in zip(leaves, grid)]
    points = [("__".join(f"{lab}_{_label(v)}" for lab, v in zip(labels, combo)),
               dict(zip(grid, combo))) for combo in itertools.product(*grid.values())]
    explicit = dict(runs or {}) if runs or not grid else {"": {}}
    if not explicit:
        raise SweepError("no runs: give [[run]] tables and/or a [sweep.grid]")
    out, seen = [], set()
    for run_name, own in explicit.items():
        for point_name, values in (points or [("", {})]):
            full = "__".join(n for n in (run_name, point_name) if n)
            _check_name(full)
            if full in seen:
                raise SweepError(f"run {full!r}: duplicate run name")
            seen.add(full)
            clash = sorted(set(own) & set(values))
            if clash:
                raise SweepError(f"run {full!r}: {clash[0]!r} is set by both the run and [sweep.grid]")
            overrides = {**(common or {}), **own, **values}
            out.append(SweepRun(full, _build(full, raw, overrides, default_name), overrides))
    return Sweep(name, out, source)


def sweep_from_cases(name: str, cases: dict[str, Case]) -> Sweep:
    """A sweep of ready-made cases {run name: Case} (no overrides)."""
    _check_name(name, "sweep")
    if not cases:
        raise SweepError("no runs")
    return Sweep(name, [SweepRun(_check_name(n), c, {}) for n, c in cases.items()])


def _table(value, where: str, known: tuple | None) -> dict:
    if not isinstance(value, dict):
        raise SweepError(f"{where}: must be a table, got {_show(value)}")
    for key in value:
        if known is not None and key not in known:
            raise SweepError(f"{where}.{key}: unknown key; known keys here: " + ", ".join(known))
    return value


def load_sweep(path) -> Sweep:
    """Read and validate a sweep file; every run's case is built (and checked) here."""
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text())
    except OSError as exc:
        raise SweepError(f"{path}: cannot read ({exc.strerror})") from None
    except tomllib.TOMLDecodeError as exc:
        raise SweepError(f"{path}: not valid TOML ({exc})") from None
    try:
        for key in data:
            if key not in ("sweep", "run"):
                raise SweepError(f"[{key}]: unknown section; known: [sweep], [[run]]")
        sw = _table(data.get("sweep", {}), "sweep", ("name", "base", "set", "grid"))
        if not isinstance(sw.get("base"), str):
            raise SweepError("sweep.base: missing or not a string (the base case file)")
        runs_raw = data.get("run", [])
        if not isinstance(runs_raw, list):
            raise SweepError("run: must be [[run]] tables")
        runs = {}
        for n, entry in enumerate(runs_raw):
            entry = _table(entry, f"run[{n}]", ("name", "set"))
            if "name" not in entry:
                raise SweepError(f"run[{n}].name: missing")
            run_name = _check_name(entry["name"])
            if run_name in runs:
                raise SweepError(f"run {run_name!r}: duplicate run name")
            runs[run_name] = _table(entry.get("set", {}), f"run {run_name!r}: set", None)
        common = _table(sw.get("set", {}), "sweep.set", None)
        grid = _table(sw.get("grid", {}), "sweep.grid", None)
        return sweep_from_base(sw.get("name", path.stem), path.parent / sw["base"], runs,
                               common=common, grid=grid, source=str(path))
    except SweepError as exc:
        raise SweepError(f"{path}: {exc}") from None


# ------------------------------------------------------------------ worker side
