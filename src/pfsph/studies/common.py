"""Shared pieces of the studies: stored results (JSON in the repository's ``results/``
directory, so a long study need not be rerun), the paper's numbers, and fits."""
from __future__ import annotations

import json
import math
import time
from pathlib import Path

import numpy as np

from .. import __version__
from ..case import CaseError
from ..io.atomic import atomic_write_text
from ..run import _jsonable
from ..sweep import git_commit

#: where studies store their results (the repository's results/ directory when run
#: from a checkout; override with the ``results_dir`` argument or --results)
DEFAULT_RESULTS_DIR = Path("results")

#: compression guard of the study cases at the calibrated s_ff: the bulk settles near
#: rho/rho0 - 1 = 0.35 (SPEC.md §4) and lattice starts, landings on block edges and
#: sudden wall attraction pass the default 0.5 for a few steps
STUDY_MAX_COMPRESSION = 1.0
# the resolution study's sound speed at each dx: the paper's fixed c, or c ~ dx^-1/2
SOUND_SPEED_SCALINGS = ("fixed", "compression")

PAPER = {
    "surface_tension": 73.14e-3,                       # N/m at s_ff = 3.5e-6 (S1)
    "table1": {0.0: (122.7, 0.5), 1e-6: (100.9, 0.4), 1.3e-6: (84.7, 0.9),
               1.8e-6: (81.5, 0.4), 2.2e-6: (77.5, 0.5), 2.8e-6: (72.8, 0.8)},
}


def store_result(name: str, payload: dict, results_dir=None) -> Path:
    """Write ``results/<name>.json`` with the commit, pfsph version and date added."""
    directory = Path(results_dir) if results_dir is not None else DEFAULT_RESULTS_DIR
    directory.mkdir(parents=True, exist_ok=True)
    record = {"study": name, "pfsph_version": __version__, "git_commit": git_commit(),
              "date": time.strftime("%Y-%m-%dT%H:%M:%S"), **payload}
    path = directory / f"{name}.json"
    atomic_write_text(path, json.dumps(record, indent=2, default=_jsonable) + "\n")
    return path


def load_result(name: str, results_dir=None) -> dict | None:
    path = (Path(results_dir) if results_dir is not None else DEFAULT_RESULTS_DIR) / f"{name}.json"
    return json.loads(path.read_text()) if path.exists() else None


def last_window(run_dir, window):
    """(case, snapshots) of a run directory: its case and the snapshots of its last
    ``window`` seconds (the window the studies average their measurements over)."""
    from ..case import load_case
    from ..io.vtk import read_snapshot
    from ..run import list_snapshots
    case = load_case(Path(run_dir) / "case.toml")
    snaps = [read_snapshot(p) for p in list_snapshots(run_dir)]
    t_end = snaps[-1].time
    return case, [s for s in snaps if s.time >= t_end - window * (1 + 1e-9)]


def model_record(case) -> dict:
    """The SPH model of a case as the stored studies record it (kernel, density kernel,
    EOS exponent; see :func:`model_label`)."""
    return {"kernel": case.model.kernel,
            "density_kernel": case.model.density_kernel or case.model.kernel,
            "eos_exponent": case.material.eos_exponent}


def new_figure(width=5.0, height=4.0):
    """A matplotlib figure on the Agg canvas (no display, no pyplot state)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    fig = Figure(figsize=(width, height), dpi=110)
    FigureCanvasAgg(fig)
    return fig


def save_figure(fig, png) -> Path:
    fig.tight_layout()
    png = Path(png)
    png.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(png)
    return png


def linear_fit(x, y):
    """Least-squares y = a + b x; returns (a, b, standard error of a, of b)."""
    x, y = np.asarray(x, float), np.asarray(y, float)
    n = len(x)
    design = np.column_stack([np.ones(n), x])
    coef, *_ = np.linalg.lstsq(design, y, rcond=None)
    resid = y - design @ coef
    dof = max(n - 2, 1)
    s2 = float(resid @ resid) / dof
    cov = s2 * np.linalg.inv(design.T @ design)
    return float(coef[0]), float(coef[1]), math.sqrt(cov[0, 0]), math.sqrt(cov[1, 1])


def standard_error(values) -> float:
    """Eq. 21: SE = s / sqrt(n), s the sample standard deviation."""
    v = np.asarray(values, float)
    return float(v.std(ddof=1) / math.sqrt(len(v))) if len(v) > 1 else float("nan")


def solid_density_of(result: dict) -> str:
    """The ``[model] solid_density`` a stored study ran with: recorded at the top level
    (rough studies) or in its ``model`` (Table I studies); "summation" if neither."""
    return result.get("solid_density") or result.get("model", {}).get("solid_density", "summation")


SOLID_DENSITY_LABELS = {"summation": "summation over fluid and solid",
                        "reference": "reference (rho0, P = 0)",
                        "extrapolated": "extrapolated (the fluid's pressure, Adami et al. 2012)",
                        "floored": "floored (summation, no less than a flat wall's at the same depth)"}


def solid_density_label(result: dict) -> str:
    """The solid-density mode of a stored study, for headings."""
    mode = solid_density_of(result)
    return SOLID_DENSITY_LABELS.get(mode, mode)


def model_label(result: dict) -> str:
    """', kernel K (density sum: D), gamma = G' when a study did not use the paper's
    Wendland C2 kernel and gamma = 3; '' otherwise."""
    m = result.get("model", {})
    kernel = m.get("kernel", "wendland_c2")
    density = m.get("density_kernel") or kernel
    gamma = result.get("eos_exponent", m.get("eos_exponent", 3.0))
    if kernel == "wendland_c2" and density == kernel and gamma == 3.0:
        return ""
    return (f", kernel {kernel}" + (f" (density sum: {density})" if density != kernel else "")
            + f", gamma = {gamma:g}")


# ------------------------------------------------ staged studies (trunk, then branches)
def run_meta(run_dir):
    """A run directory's meta.json, or None when missing or half-written."""
    from ..sweep import _read_json
    return _read_json(run_dir / "meta.json")


def run_or_resume(run_dir, threads, progress, case=None):
    """Run ``case`` into ``run_dir`` (None: the directory holds a branch), or resume the
    run there, unless it finished."""
    from ..run import latest_checkpoint, resume_run, run_case
    meta = run_meta(run_dir)
    if meta is not None and meta.get("status") == "finished":
        return
    if case is not None and (meta is None or latest_checkpoint(run_dir) is None):
        result = run_case(case, run_dir, threads=threads, progress=progress, overwrite=True)
    else:
        result = resume_run(run_dir, threads=threads, progress=progress)
    if result.status != "finished":
        raise RuntimeError(f"{run_dir}: run {result.status}: {result.message}")


def ensure_branch(run_dir, make, **expected) -> bool:
    """Make the branch in ``run_dir`` unless a usable one is there (True: made).  One
    killed while being made (no meta.json or no checkpoint) is made again; one made
    from another run or with another protocol is refused."""
    from ..run import latest_checkpoint
    meta = run_meta(run_dir)
    if meta is None or latest_checkpoint(run_dir) is None:
        make()
        return True
    done = meta.get("branched_from") or {}
    for key, value in expected.items():
        have = done.get(key)
        same = (have == value if isinstance(value, (str, bool)) or value is None
                else have is not None and math.isclose(have, value, rel_tol=1e-9))
        if not same:
            raise CaseError(f"{run_dir}: a branch with {key} = {have!r}, not {value!r} (made "
                            "by a call with another case or protocol): use another output directory")
    return False
