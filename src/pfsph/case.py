"""Case description: a TOML file, validated on load into small dataclasses.

Every parameter of SPEC.md §1 has the paper's default.  The resolution is set by the
lattice spacing dx; the support radius (3.42 dx) and the particle mass (rho0 dx^3)
follow from it unless given.  Pair-force strengths default to the paper's values at
dx = 5e-5 m scaled linearly with dx (sigma ~ s n^2 h^5 ~ s / dx at fixed h/dx, SPEC
§1); at any other resolution they must be calibrated.

Bad input raises :class:`CaseError` with one line naming the field, the value and
what is allowed.  This module holds the dataclasses; reading and checking a file is in
:mod:`pfsph.case_file` (``load_case`` and ``case_from_dict`` are importable from both).
"""
from __future__ import annotations

from dataclasses import asdict, dataclass, field

import numpy as np

REFERENCE_LATTICE_SPACING = 5e-5       # m, the paper's dx
REFERENCE_FF_STRENGTH = 3.5e-6         # N, s_ff at dx = 5e-5
SUPPORT_RADIUS_FACTOR = 3.42           # h / dx (1.71e-4 / 5e-5)


class CaseError(ValueError):
    """Invalid case description; the message is one line for the user."""


@dataclass
class Resolution:
    lattice_spacing: float
    support_radius: float
    particle_mass: float


@dataclass
class Material:
    reference_density: float = 1000.0
    viscosity: float = 0.001296
    sound_speed: float = 4.5
    eos_exponent: float = 3.0


@dataclass
class PairForces:
    fluid_fluid_strength: float
    fluid_fluid_ratio: float = 8.0
    solid_fluid_strength: float = 0.0
    solid_fluid_ratio: float = 24.0


@dataclass
class Model:
    kernel: str = "wendland_c2"          # pressure and viscosity terms of Eq. 9
    solid_density: str = "summation"
    neighbour_skin: float = 0.1      # fraction of the support radius
    density_kernel: str = ""         # density sum of Eq. 13; "" = the same as ``kernel``
    pair_force: str = "analytic"     # Eq. 11-12 exactly, or "table": as LAMMPS' table
    table_points: int = 2000         # pair_force = "table": N of ``pair_style table linear N``
    table_inner_radius: float = 0.0  # m; pair_force = "table": innermost tabulated r (0: h / N)


@dataclass
class Body:
    kind: str
    centre: tuple | None = None
    radius: float | None = None
    lower: tuple | None = None
    upper: tuple | None = None
    velocity: tuple = (0.0, 0.0, 0.0)
    x_range: tuple | None = None
    z_range: tuple | None = None
    top: float | None = None
    thickness: float | None = None
    # rough_surface (pfsph.rough): pattern, H or A, l, d, T, (x, z) of a block / crest
    pattern: str | None = None
    height: float | None = None
    width: float | None = None
    gap: float | None = None
    period: float | None = None
    block_centre: tuple | None = None

    def rough_surface(self):
        """The :class:`pfsph.rough.RoughSurface` of a ``rough_surface`` body."""
        from .rough import RoughSurface
        return RoughSurface(self.pattern, self.height, self.width, self.gap, self.period,
                            tuple(self.block_centre), self.top)

    @property
    def is_fluid(self) -> bool:
        return self.kind.startswith("fluid")


@dataclass
class Domain:
    lower: tuple
    upper: tuple
    periodic_x: bool = False
    periodic_z: bool = False
    periodic_y: bool = False      # vertical: only for bulk-liquid boxes

    @property
    def periodic(self) -> tuple:
        return (self.periodic_x, self.periodic_y, self.periodic_z)


@dataclass
class TimeControl:
    time_step: float | None        # None: adaptive (Eq. 17)
    n_steps: int                   # steps to run (an estimate when end_time decides)
    end_time: float | None = None
    safety: float = 1.0


@dataclass
class Output:
    snapshot_every: int
    checkpoint_every: int
    diagnostics_every: int = 10
    keep_checkpoints: int = 2


@dataclass
class Guard:
    max_compression: float = 0.5     # largest allowed rho/rho0 - 1 (blow-up guard)
    max_speed: float | None = None   # default: the speed of sound
    on_leave: str = "warn"           # particle leaves the domain box: "warn" or "stop"


@dataclass
class Relaxation:
    """Damped start: for ``duration`` seconds every fluid acceleration gets an extra
    -v / tau (a numerical device to let the lattice start settle, not part of the
    paper's model).  tau grows geometrically from ``damping_time`` to
    ``final_damping_time`` (default: the same) over the duration: a short tau first
    removes the lattice start's compression wave, a tau near the capillary time then
    lets the shape relax without ringing.  With ``ramp_time`` (0: the whole duration)
    tau grows over the first ``ramp_time`` seconds and then stays at
    ``final_damping_time`` to the end of the duration.  duration = 0 switches it off."""

    duration: float = 0.0
    damping_time: float = 1e-4
    final_damping_time: float = 0.0     # 0: = damping_time
    ramp_time: float = 0.0              # 0: = duration

    def tau(self, t: float) -> float:
        """The damping time at time t < duration (s)."""
        final = self.final_damping_time or self.damping_time
        ramp = self.ramp_time or self.duration
        if final == self.damping_time or ramp <= 0:
            return self.damping_time
        return self.damping_time * (final / self.damping_time) ** min(t / ramp, 1.0)


@dataclass
class Equilibrium:
    """Stop when the droplet is static (checked every ``check_every`` seconds of
    simulated time, 0 = never): the rms fluid speed sqrt(2 KE / (N m)) is below
    ``max_rms_speed`` and, when there is a solid, the contact angle (Eq. 20) changed by
    less than ``max_angle_drift`` degrees since the previous check; not before
    ``min_time``.  The run otherwise ends at its end time or step count."""

    check_every: float = 0.0
    max_rms_speed: float = 2e-3
    max_angle_drift: float = 0.5
    min_time: float = 0.0


@dataclass
class Case:
    name: str
    resolution: Resolution
    material: Material
    forces: PairForces
    model: Model
    gravity: tuple
    domain: Domain
    bodies: list[Body]
    time: TimeControl
    output: Output
    guard: Guard
    relaxation: Relaxation = field(default_factory=Relaxation)
    seed: int = 0
    equilibrium: Equilibrium = field(default_factory=Equilibrium)
    #: ``[initial] snapshot``: start from the particles of a snapshot (.vtu) instead of
    #: the bodies' lattice (the bodies still define the domain); an absolute path
    initial_snapshot: str | None = None
    #: ``[gravity] above``: the body force acts on the fluid above this y only (m), so
    #: that it presses on what lies below as a piston would; None: on all of it
    gravity_above: float | None = None
    source: str = field(default="", compare=False)

    def to_dict(self) -> dict:
        """Fully resolved case (all defaults filled in) as TOML-ready data."""
        d = asdict(self)
        d.pop("source")
        snap = d.pop("initial_snapshot")
        if snap is not None:
            d["initial"] = {"snapshot": snap}
        # the TOML layout case_from_dict reads: [case] name/seed, [gravity] vector
        d["case"] = {"name": d.pop("name"), "seed": d.pop("seed")}
        d["gravity"] = {"vector": d["gravity"]}
        above = d.pop("gravity_above")
        if above is not None:
            d["gravity"]["above"] = above
        d["bodies"] = [{k: v for k, v in b.items()
                        if v is not None and (k != "velocity" or b["kind"].startswith("fluid")
                                              or any(b["velocity"]))}
                       for b in d["bodies"]]
        for sec in ("time", "guard"):
            d[sec] = {k: v for k, v in d[sec].items() if v is not None}
        if self.time.time_step is None:
            d["time"]["time_step"] = "auto"
        n_steps = d["time"].pop("n_steps")
        if self.time.end_time is None:
            d["time"]["steps"] = n_steps
        return _tuples_to_lists(d)


def _tuples_to_lists(obj):
    if isinstance(obj, dict):
        return {k: _tuples_to_lists(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_tuples_to_lists(v) for v in obj]
    return obj


def body_bounds(b: Body):
    """Closed bounding box (lower, upper) of a body."""
    if b.kind == "fluid_sphere":
        c = np.asarray(b.centre)
        return c - b.radius, c + b.radius
    if b.kind in ("fluid_box", "solid_box"):
        return np.asarray(b.lower), np.asarray(b.upper)
    depth = b.rough_surface().depth if b.kind == "rough_surface" else 0.0
    return (np.array([b.x_range[0], b.top - depth - b.thickness, b.z_range[0]]),
            np.array([b.x_range[1], b.top, b.z_range[1]]))


# reading and validating case files lives in case_file.py; imported here so that
# ``pfsph.case.load_case`` / ``case_from_dict`` stay the public entry points
from .case_file import case_from_dict, load_case  # noqa: E402,F401
