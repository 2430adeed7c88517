"""Case files: reading a TOML case and validating it into :class:`pfsph.case.Case`.

Each ``[section]`` is read through one :class:`_Section`, which checks types, ranges and
unknown keys; bad input raises :class:`pfsph.case.CaseError` with one line naming the
field, the value and what is allowed.  Defaults are the paper's (SPEC.md §1).
"""
from __future__ import annotations

import math
import tomllib
from pathlib import Path

import numpy as np

from .case import (REFERENCE_FF_STRENGTH, REFERENCE_LATTICE_SPACING, SUPPORT_RADIUS_FACTOR, Body,
                   Case, CaseError, Domain, Equilibrium, Guard, Material, Model, Output,
                   PairForces, Relaxation, Resolution, TimeControl, body_bounds)
from .kernels import KERNEL_IDS
from .physics import SOLID_DENSITY_MODES


class _Section:
    """Reads one TOML table, checks types and unknown keys, builds one-line errors."""

    def __init__(self, data, path: str):
        if not isinstance(data, dict):
            raise CaseError(f"[{path}] must be a table, got {_show(data)}")
        self.data, self.path, self.used = data, path, set()

    def _where(self, key):
        return f"{self.path}.{key}" if self.path else key

    def has(self, key):
        return key in self.data

    def get(self, key, kind, default=None, *, check=None, allowed=None):
        self.used.add(key)
        if key not in self.data:
            return default
        value = self.data[key]
        where = self._where(key)
        if kind is float:
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise CaseError(f"{where} = {_show(value)}: must be a number")
            value = float(value)
            if not math.isfinite(value):
                raise CaseError(f"{where} = {value}: must be finite")
        elif kind is int:
            if isinstance(value, bool) or not isinstance(value, int):
                raise CaseError(f"{where} = {_show(value)}: must be a whole number")
        elif kind is bool:
            if not isinstance(value, bool):
                raise CaseError(f"{where} = {_show(value)}: must be true or false")
        elif kind is str:
            if not isinstance(value, str):
                raise CaseError(f"{where} = {_show(value)}: must be a string")
            if allowed is not None and value not in allowed:
                raise CaseError(f"{where} = {value!r}: allowed values are "
                                + ", ".join(repr(a) for a in allowed))
        elif isinstance(kind, tuple) and kind[0] == "vector":
            n = kind[1]
            if (not isinstance(value, list) or len(value) != n
                    or any(isinstance(v, bool) or not isinstance(v, (int, float)) for v in value)):
                raise CaseError(f"{where} = {_show(value)}: must be a list of {n} numbers")
            value = tuple(float(v) for v in value)
            if not all(math.isfinite(v) for v in value):
                raise CaseError(f"{where} = {_show(value)}: must be finite")
        if check is not None:
            ok, what = check
            if not ok(value):
                raise CaseError(f"{where} = {_show(value)}: {what}")
        return value

    def finish(self):
        unknown = sorted(set(self.data) - self.used)
        if unknown:
            raise CaseError(f"{self._where(unknown[0])}: unknown key; known keys here: "
                            + ", ".join(sorted(self.used)))


def _show(value):
    return repr(value) if isinstance(value, str) else str(value).replace("(", "[").replace(")", "]")


POSITIVE = (lambda v: v > 0, "must be > 0")
NON_NEGATIVE = (lambda v: v >= 0, "must be >= 0")
VEC3 = ("vector", 3)
VEC2 = ("vector", 2)
_SECTIONS = ("case", "resolution", "material", "forces", "model", "gravity", "domain",
             "equilibrium", "initial",
             "bodies", "time", "output", "guard", "relaxation")


def load_case(path) -> Case:
    """Read and validate a TOML case file."""
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as exc:
        raise CaseError(f"{path}: cannot read ({exc.strerror})") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise CaseError(f"{path}: not valid TOML ({exc})") from None
    case = case_from_dict(data, default_name=path.stem, base_dir=path.parent)
    case.source = str(path)
    return case


def case_from_dict(data: dict, default_name: str = "case", base_dir=None) -> Case:
    """Validate a case given as nested dicts (the TOML structure).  A relative
    ``[initial] snapshot`` path is taken relative to ``base_dir`` (the case file's
    folder; default: the working directory) and stored absolute."""
    top = _Section(data, "")
    for key in data:
        if key not in _SECTIONS:
            raise CaseError(f"[{key}]: unknown section; known sections: " + ", ".join(_SECTIONS))
    meta = _Section(data.get("case", {}), "case")
    name = meta.get("name", str, default_name)
    seed = meta.get("seed", int, 0, check=NON_NEGATIVE)
    meta.finish()

    mat_s = _Section(data.get("material", {}), "material")
    material = Material(
        reference_density=mat_s.get("reference_density", float, 1000.0, check=POSITIVE),
        viscosity=mat_s.get("viscosity", float, 0.001296, check=NON_NEGATIVE),
        sound_speed=mat_s.get("sound_speed", float, 4.5, check=POSITIVE),
        eos_exponent=mat_s.get("eos_exponent", float, 3.0, check=(lambda v: v >= 1, "must be >= 1")),
    )
    mat_s.finish()

    res_s = _Section(data.get("resolution", {}), "resolution")
    dx = res_s.get("lattice_spacing", float, REFERENCE_LATTICE_SPACING, check=POSITIVE)
    h = res_s.get("support_radius", float, SUPPORT_RADIUS_FACTOR * dx, check=POSITIVE)
    if h <= dx:
        raise CaseError(f"resolution.support_radius = {h:g}: must be larger than "
                        f"lattice_spacing = {dx:g} (paper: 3.42 x lattice_spacing)")
    mass = res_s.get("particle_mass", float, material.reference_density * dx**3, check=POSITIVE)
    res_s.finish()
    resolution = Resolution(dx, h, mass)

    scale = dx / REFERENCE_LATTICE_SPACING
    f_s = _Section(data.get("forces", {}), "forces")
    forces = PairForces(
        fluid_fluid_strength=f_s.get("fluid_fluid_strength", float, REFERENCE_FF_STRENGTH * scale,
                                     check=NON_NEGATIVE),
        fluid_fluid_ratio=f_s.get("fluid_fluid_ratio", float, 8.0, check=POSITIVE),
        solid_fluid_strength=f_s.get("solid_fluid_strength", float, 0.0, check=NON_NEGATIVE),
        solid_fluid_ratio=f_s.get("solid_fluid_ratio", float, 24.0, check=POSITIVE),
    )
    f_s.finish()

    m_s = _Section(data.get("model", {}), "model")
    model = Model(
        kernel=m_s.get("kernel", str, "wendland_c2", allowed=tuple(KERNEL_IDS)),
        solid_density=m_s.get("solid_density", str, "summation", allowed=tuple(SOLID_DENSITY_MODES)),
        neighbour_skin=m_s.get("neighbour_skin", float, 0.1,
                               check=(lambda v: 0 < v <= 1, "must be in (0, 1] (fraction of support_radius)")),
    )
    model.density_kernel = m_s.get("density_kernel", str, model.kernel, allowed=tuple(KERNEL_IDS))
    model.pair_force = m_s.get("pair_force", str, "analytic", allowed=("analytic", "table"))
    model.table_points = m_s.get("table_points", int, 2000,
                                 check=(lambda v: v >= 2, "must be at least 2"))
    model.table_inner_radius = m_s.get(
        "table_inner_radius", float, h / model.table_points,
        check=(lambda v: 0 < v < h * (1.0 - 1e-6),
               f"must lie in (0, support_radius = {h:g}) m, below (1 - 1e-6) x support_radius"))
    m_s.finish()

    gravity, gravity_above = _parse_gravity(_Section(data.get("gravity", {}), "gravity"))
    bodies = _parse_bodies(data.get("bodies", []), h)
    domain = _parse_domain(_Section(data.get("domain", {}), "domain"), bodies, h,
                           resolution.lattice_spacing)
    time = _parse_time(_Section(data.get("time", {}), "time"), resolution, material)
    out_s = _Section(data.get("output", {}), "output")
    output = Output(
        snapshot_every=out_s.get("snapshot_every", int, max(1, time.n_steps // 20), check=POSITIVE),
        checkpoint_every=out_s.get("checkpoint_every", int, max(1, min(time.n_steps, 1000)),
                                   check=POSITIVE),
        diagnostics_every=out_s.get("diagnostics_every", int, 10, check=POSITIVE),
        keep_checkpoints=out_s.get("keep_checkpoints", int, 2, check=POSITIVE),
    )
    out_s.finish()
    g_s = _Section(data.get("guard", {}), "guard")
    guard = Guard(
        max_compression=g_s.get("max_compression", float, 0.5, check=POSITIVE),
        max_speed=g_s.get("max_speed", float, material.sound_speed, check=POSITIVE),
        on_leave=g_s.get("on_leave", str, "warn", allowed=("warn", "stop")),
    )
    g_s.finish()
    r_s = _Section(data.get("relaxation", {}), "relaxation")
    relaxation = Relaxation(
        duration=r_s.get("duration", float, 0.0, check=NON_NEGATIVE),
        damping_time=r_s.get("damping_time", float, 1e-4, check=POSITIVE),
    )
    relaxation.final_damping_time = r_s.get("final_damping_time", float, relaxation.damping_time,
                                            check=POSITIVE)
    relaxation.ramp_time = r_s.get("ramp_time", float, 0.0, check=NON_NEGATIVE)
    if relaxation.ramp_time > relaxation.duration:
        raise CaseError(f"relaxation.ramp_time = {relaxation.ramp_time:g}: must not exceed "
                        f"relaxation.duration = {relaxation.duration:g} s")
    r_s.finish()
    e_s = _Section(data.get("equilibrium", {}), "equilibrium")
    equilibrium = Equilibrium(
        check_every=e_s.get("check_every", float, 0.0, check=NON_NEGATIVE),
        max_rms_speed=e_s.get("max_rms_speed", float, 2e-3, check=POSITIVE),
        max_angle_drift=e_s.get("max_angle_drift", float, 0.5, check=POSITIVE),
        min_time=e_s.get("min_time", float, 0.0, check=NON_NEGATIVE),
    )
    e_s.finish()
    i_s = _Section(data.get("initial", {}), "initial")
    snapshot = i_s.get("snapshot", str, None)
    i_s.finish()
    if snapshot is not None:
        snap_path = Path(snapshot)
        if not snap_path.is_absolute():
            snap_path = Path(base_dir or ".") / snap_path
        snap_path = snap_path.resolve()
        if not snap_path.is_file() or snap_path.suffix != ".vtu":
            raise CaseError(f"initial.snapshot = {snapshot!r}: no such snapshot file (.vtu)")
        snapshot = str(snap_path)
    top.used.update(data.keys())
    if gravity_above is not None and model.solid_density == "extrapolated":
        raise CaseError(f"gravity.above = {gravity_above:g}: not with model.solid_density = "
                        "'extrapolated', whose wall pressure assumes the body force on all "
                        "of the fluid")
    return Case(name, resolution, material, forces, model, gravity, domain, bodies, time,
                output, guard, relaxation, seed, equilibrium, snapshot, gravity_above)


def _parse_gravity(s: _Section) -> tuple[tuple, float | None]:
    """(g, above): the body force (m/s^2) and the y above which it acts (m; None: on
    all of the fluid)."""
    above = s.get("above", float, None)
    if s.has("vector") and (s.has("magnitude") or s.has("inclination_deg")):
        raise CaseError("gravity: give either vector or magnitude/inclination_deg, not both")
    if s.has("vector"):
        g = s.get("vector", VEC3)
    else:
        magnitude = s.get("magnitude", float, 9.81, check=NON_NEGATIVE)
        incl = s.get("inclination_deg", float, 0.0,
                     check=(lambda v: -90 <= v <= 90, "must be between -90 and 90 degrees"))
        a = math.radians(incl)
        # plate tilted by the inclination about z: the droplet runs down along +x
        g = (magnitude * math.sin(a), -magnitude * math.cos(a), 0.0)
    s.finish()
    return g, above


BODY_KINDS = ("fluid_sphere", "fluid_box", "solid_plate", "solid_box", "rough_surface")


def _parse_bodies(raw, h) -> list[Body]:
    if not isinstance(raw, list) or not raw:
        raise CaseError("bodies: at least one [[bodies]] table is required "
                        "(kind = 'fluid_sphere', 'fluid_box', 'solid_plate' or 'rough_surface')")
    bodies = []
    for n, entry in enumerate(raw):
        s = _Section(entry, f"bodies[{n}]")
        kind = s.get("kind", str, None, allowed=BODY_KINDS)
        if kind is None:
            raise CaseError(f"bodies[{n}].kind: missing; allowed: "
                            + ", ".join(repr(k) for k in BODY_KINDS))
        b = Body(kind)
        if kind == "fluid_sphere":
            b.centre = _required(s, "centre", VEC3)
            b.radius = _required(s, "radius", float, POSITIVE)
        elif kind in ("fluid_box", "solid_box"):
            b.lower = _required(s, "lower", VEC3)
            b.upper = _required(s, "upper", VEC3)
            if any(u <= lo for lo, u in zip(b.lower, b.upper)):
                raise CaseError(f"bodies[{n}].upper = {_show(b.upper)}: must exceed lower = "
                                f"{_show(b.lower)} on every axis")
            thin = min(u - lo for lo, u in zip(b.lower, b.upper))
            if kind == "solid_box" and thin < h * (1 - 1e-9):
                raise CaseError(f"bodies[{n}]: a solid_box {thin:g} m thin is thinner than "
                                f"support_radius = {h:g}; wall particles must fill the kernel support")
        else:
            b.x_range = _required(s, "x_range", VEC2)
            b.z_range = _required(s, "z_range", VEC2)
            b.top = _required(s, "top", float)
            b.thickness = _required(s, "thickness", float, POSITIVE)
            if b.thickness < h * (1 - 1e-9):
                raise CaseError(f"bodies[{n}].thickness = {b.thickness:g}: must be >= support_radius "
                                f"= {h:g} so that wall particles fill the kernel support"
                                + (" (rough_surface: thickness below the lowest point)"
                                   if kind == "rough_surface" else ""))
            if kind == "rough_surface":
                _parse_rough(s, b, n)
            for key, rng in (("x_range", b.x_range), ("z_range", b.z_range)):
                if rng[1] <= rng[0]:
                    raise CaseError(f"bodies[{n}].{key} = {_show(rng)}: must be [min, max] with max > min")
        # fluid: initial velocity; solid: a rigid translation at constant velocity
        b.velocity = s.get("velocity", VEC3, (0.0, 0.0, 0.0))
        s.finish()
        bodies.append(b)
    if not any(b.is_fluid for b in bodies):
        raise CaseError("bodies: no fluid body (kind = 'fluid_sphere' or 'fluid_box')")
    return bodies


def _parse_rough(s: _Section, b: Body, n: int) -> None:
    from .rough import PATTERNS
    b.pattern = s.get("pattern", str, None, allowed=PATTERNS)
    if b.pattern is None:
        raise CaseError(f"bodies[{n}].pattern: missing; allowed: "
                        + ", ".join(repr(p) for p in PATTERNS))
    b.height = _required(s, "height", float, POSITIVE)
    if b.pattern.endswith("rectangular"):
        b.width = _required(s, "width", float, POSITIVE)
        b.gap = _required(s, "gap", float, POSITIVE)
    else:
        b.period = _required(s, "period", float, POSITIVE)
    b.block_centre = s.get("block_centre", VEC2, (0.0, 0.0))


def _required(s: _Section, key, kind, check=None):
    value = s.get(key, kind, None, check=check)
    if value is None:
        raise CaseError(f"{s._where(key)}: missing")
    return value


def _parse_domain(s: _Section, bodies, h, dx) -> Domain:
    lows, highs = zip(*(body_bounds(b) for b in bodies))
    lo_b, hi_b = np.min(lows, axis=0), np.max(highs, axis=0)
    periodic_x = s.get("periodic_x", bool, False)
    periodic_z = s.get("periodic_z", bool, False)
    periodic_y = s.get("periodic_y", bool, False)
    margin = 4.0 * h
    lower = s.get("lower", VEC3, tuple(lo_b - margin))
    upper = s.get("upper", VEC3, tuple(hi_b + margin))
    s.finish()
    for a in range(3):
        if upper[a] <= lower[a]:
            raise CaseError(f"domain.upper = {_show(upper)}: must exceed domain.lower on every axis")
    flags = (periodic_x, periodic_y, periodic_z)
    if any(flags) and not (s.has("lower") and s.has("upper")):
        axis = "xyz"[flags.index(True)]
        raise CaseError(f"domain.periodic_{axis} = true: a periodic axis needs explicit "
                        "domain.lower and domain.upper")
    for n, b in enumerate(bodies):        # a rough texture must tile a periodic box
        if b.kind != "rough_surface":
            continue
        period = b.rough_surface().spatial_period
        axes = (0, 2) if b.pattern.startswith("dual") else (0,)
        for a in (0, 2):
            if not flags[a]:
                continue
            length, name = upper[a] - lower[a], "xyz"[a]
            rng = b.x_range if a == 0 else b.z_range
            if rng[0] > lower[a] + 1e-6 * dx or rng[1] < upper[a] - dx * (1 + 1e-6):
                raise CaseError(
                    f"bodies[{n}].{name}_range = {_show(rng)}: a rough_surface in a box periodic "
                    f"on {name} must span it ([{lower[a]:g}, {upper[a]:g}] less one lattice "
                    "spacing at the top end); a shorter one leaves a bare strip at the wrap")
            if a in axes and (abs(length / period - round(length / period)) > 1e-6
                              or round(length / period) < 1):
                raise CaseError(
                    f"domain.periodic_{name} = true: the box is {length:g} m long on "
                    f"{name}, not a whole number of bodies[{n}]'s surface period "
                    f"{period:g} m; the texture would have a seam")
    for n, (lo, hi) in enumerate(zip(lows, highs)):
        for a in range(3):
            periodic = flags[a]
            if not periodic and (lo[a] < lower[a] or hi[a] > upper[a]):
                raise CaseError(f"bodies[{n}]: extends beyond the domain box on axis {'xyz'[a]} "
                                f"([{lo[a]:g}, {hi[a]:g}] not inside [{lower[a]:g}, {upper[a]:g}])")
    return Domain(lower, upper, periodic_x, periodic_z, periodic_y)


def _parse_time(s: _Section, res: Resolution, mat: Material) -> TimeControl:
    from .integrator import sound_speed_limit, viscous_limit

    raw = s.data.get("time_step", "auto")
    s.used.add("time_step")
    if raw == "auto":
        dt = None
    elif isinstance(raw, bool) or not isinstance(raw, (int, float)):
        raise CaseError(f"time.time_step = {_show(raw)}: must be a number (s) or 'auto'")
    else:
        dt = float(raw)
        if not dt > 0:
            raise CaseError(f"time.time_step = {dt:g}: must be > 0")
        lim_c = sound_speed_limit(res.support_radius, mat.sound_speed)
        lim_v = viscous_limit(res.support_radius, mat.viscosity, 0.5 * mat.reference_density)
        if dt > lim_c:
            raise CaseError(f"time.time_step = {dt:g}: above the sound-speed limit of Eq. 17a, "
                            f"0.25 h/(3c) = {lim_c:.4g} s")
        if dt > lim_v:
            raise CaseError(f"time.time_step = {dt:g}: above the viscous limit of Eq. 17c, "
                            f"rho h^2/(9 mu) = {lim_v:.4g} s (at rho = rho0/2)")
    safety = s.get("safety", float, 1.0, check=(lambda v: 0 < v <= 1, "must be in (0, 1]"))
    if s.has("steps") and s.has("end_time"):
        raise CaseError(f"time.steps = {_show(s.data['steps'])} and time.end_time = "
                        f"{_show(s.data['end_time'])}: give exactly one of steps or end_time")
    if not s.has("steps") and not s.has("end_time"):
        raise CaseError("time: give exactly one of steps or end_time")
    steps = s.get("steps", int, None, check=POSITIVE)
    end_time = s.get("end_time", float, None, check=POSITIVE)
    s.finish()
    if steps is None:
        # with an adaptive step this is an estimate (at the sound-speed limit)
        step_guess = dt if dt is not None else sound_speed_limit(res.support_radius, mat.sound_speed)
        steps = max(1, int(math.ceil(end_time / step_guess - 1e-9)))
    return TimeControl(dt, steps, end_time, safety)
