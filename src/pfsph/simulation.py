"""The PF-SPH solver: state, neighbour lists, right-hand side and time stepping.

A :class:`Simulation` owns the particle arrays (fluid sorted by cell), advances them
with the modified velocity Verlet scheme of Eq. 16 and guards against blow-up.  It
knows nothing about files; :mod:`pfsph.run` drives it and writes output.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from . import integrator, neighbours, physics, solid_floor, staleness
from .case import Case, CaseError
from .forces import PairTable
from .kernels import kernel_id
from .particles import ParticleSet, build_particles

# cells of half the list cutoff: each query scans 5 x 5 x 5 half-size cells, 42 % less
# volume than 3 x 3 x 3 full cells (measured: 17k-droplet ff list 14 -> 8 ms)
CELLS_PER_CUTOFF = 2
# suspects (particles moved more than skin/2 since the last build) above which the lists
# are rebuilt without testing them one by one: MAX_SUSPECTS or SUSPECT_FRACTION of the
# fluid, whichever is larger
MAX_SUSPECTS = 64
SUSPECT_FRACTION = 0.01
# per-row cost of a pass in units of one pair, for balancing the chunks
ROW_WORK = 4

FLUID_ARRAYS = ("fluid_pos", "fluid_vel", "fluid_vel_extrapolated", "fluid_acc", "fluid_rho",
                "fluid_pres", "fluid_q", "fluid_inv_rho", "fluid_id")
SOLID_ARRAYS = ("solid_pos", "solid_vel", "solid_rho", "solid_pres", "solid_q", "solid_inv_rho",
                "solid_id", "solid_part")


def pair_table_arrays(case: Case):
    """(2, N, 4) lookup rows and (2,) constants for ``physics.fluid_acceleration``:
    the LAMMPS-style tabulated F of ``[model] pair_force = "table"`` (fluid-fluid,
    solid-fluid), or (2, 0, 4) for the analytic F."""
    model, frc = case.model, case.forces
    if model.pair_force != "table":
        return np.zeros((2, 0, 4)), np.zeros(2)
    h = case.resolution.support_radius
    inner = model.table_inner_radius or h / model.table_points
    ff = PairTable(h, frc.fluid_fluid_strength, frc.fluid_fluid_ratio, model.table_points, inner)
    sf = PairTable(h, frc.solid_fluid_strength, frc.solid_fluid_ratio, model.table_points, inner)
    return np.ascontiguousarray(np.stack([ff.rows, sf.rows])), np.array([ff.inner_sq, ff.inv_delta])


class SimulationError(RuntimeError):
    """The run cannot go on (blow-up, time-step violation, particle left the box)."""

    def __init__(self, message, step=None, particle=None):
        super().__init__(message)
        self.step, self.particle = step, particle


@dataclass
class StepReport:
    """Per-step extremes used for progress and the blow-up guard."""

    max_speed: float
    max_acceleration: float
    max_density_error: float     # max |rho/rho0 - 1| (surface particles: rho < rho0)
    max_compression: float       # max rho/rho0 - 1 (what the guard checks)
    n_outside: int
    fastest_accelerating: int = -1   # particle id with the largest |a|


@njit(cache=True)
def _extremes(vel, acc, rho, rho0, pos, lower, upper, periodic):
    """max |v|^2, max |a|^2, max |rho/rho0 - 1|, max compression rho/rho0 - 1 (with
    argmax), particles outside the box on non-periodic axes, and the first non-finite
    particle (-1 if none)."""
    vmax = amax = dmax = 0.0
    cmax = -1.0
    iv = ia = ic = 0
    outside = 0
    bad = -1
    for i in range(vel.shape[0]):
        v2 = vel[i, 0] ** 2 + vel[i, 1] ** 2 + vel[i, 2] ** 2
        a2 = acc[i, 0] ** 2 + acc[i, 1] ** 2 + acc[i, 2] ** 2
        ce = rho[i] / rho0 - 1.0
        de = abs(ce)
        if not (np.isfinite(v2) and np.isfinite(a2) and np.isfinite(de)):
            if bad < 0:
                bad = i
            continue
        if v2 > vmax:
            vmax, iv = v2, i
        if a2 > amax:
            amax, ia = a2, i
        if de > dmax:
            dmax = de
        if ce > cmax:
            cmax, ic = ce, i
        for a in range(3):
            if not periodic[a] and (pos[i, a] < lower[a] or pos[i, a] > upper[a]):
                outside += 1
                break
    return vmax, iv, amax, ia, dmax, cmax, ic, outside, bad


@njit(cache=True)
def _count_isolated(pos, ff_start, ff_count, ff_nb, h, length, periodic):
    """Fluid particles with no fluid neighbour within the support radius (half list:
    a close pair marks both of its particles)."""
    h2 = h * h
    has_neighbour = np.zeros(pos.shape[0], dtype=np.bool_)
    for i in range(pos.shape[0]):
        for k in range(ff_start[i], ff_start[i] + ff_count[i]):
            j = ff_nb[k]
            dx = neighbours.minimum_image(pos[i, 0] - pos[j, 0], length[0], periodic[0])
            dy = neighbours.minimum_image(pos[i, 1] - pos[j, 1], length[1], periodic[1])
            dz = neighbours.minimum_image(pos[i, 2] - pos[j, 2], length[2], periodic[2])
            if dx * dx + dy * dy + dz * dz < h2:
                has_neighbour[i] = True
                has_neighbour[j] = True
    return int(pos.shape[0] - has_neighbour.sum())


def _near_list(nl, old):
    """A list with the rows of ``nl`` for the pairs within the support radius (its
    index buffer reused from ``old`` when large enough)."""
    index = old.index if old is not None and old.index.size >= nl.index.size else np.empty_like(nl.index)
    return neighbours.NeighbourList(nl.start, np.zeros_like(nl.count), index, nl.capacity)


class Simulation:
    """PF-SPH system of one case.  Build with :meth:`from_case` or :meth:`from_state`.

    ``ff`` is a half list (each fluid pair once); ``fs`` lists the solid neighbours of
    every fluid particle; ``sf`` the fluid neighbours of the ``active_solid`` particles."""

    def __init__(self, case: Case, particles: ParticleSet, *, _compute_initial=True):
        self.case = case
        res, mat, frc = case.resolution, case.material, case.forces
        self.h = res.support_radius
        self.mass = res.particle_mass
        self.kernel = kernel_id(case.model.kernel)
        self.density_kernel = kernel_id(case.model.density_kernel or case.model.kernel)
        self.solid_mode = physics.SOLID_DENSITY_MODES[case.model.solid_density]
        self.skin = case.model.neighbour_skin * self.h
        self.gravity = np.asarray(case.gravity, dtype=np.float64)
        self.gravity_above = case.gravity_above
        self.rho0, self.c, self.gamma, self.mu = (mat.reference_density, mat.sound_speed,
                                                  mat.eos_exponent, mat.viscosity)
        self.ff_force = (frc.fluid_fluid_strength, frc.fluid_fluid_ratio)
        self.sf_force = (frc.solid_fluid_strength, frc.solid_fluid_ratio)
        self.pair_tables, self.table_consts = pair_table_arrays(case)
        dom = case.domain
        self.lower = np.asarray(dom.lower, dtype=np.float64)
        self.upper = np.asarray(dom.upper, dtype=np.float64)
        self.periodic = np.asarray(dom.periodic, dtype=np.bool_)
        self.grid = neighbours.make_grid(self.lower, self.upper, self.h + self.skin, self.periodic,
                                         cells_per_cutoff=CELLS_PER_CUTOFF)
        self.length = self.grid.box_length
        self.inv_length = neighbours.inverse_lengths(self.grid)

        nf, ns = particles.n_fluid, particles.n_solid
        self.fluid_pos = np.ascontiguousarray(particles.fluid_positions, dtype=np.float64).copy()
        self.fluid_vel = np.ascontiguousarray(particles.fluid_velocities, dtype=np.float64).copy()
        self.fluid_vel_extrapolated = self.fluid_vel.copy()
        self.fluid_acc = np.zeros((nf, 3))
        self.fluid_rho = np.full(nf, self.rho0)
        self.fluid_pres = np.zeros(nf)
        self.fluid_q = np.zeros(nf)
        self.fluid_inv_rho = np.full(nf, 1.0 / self.rho0)
        self.fluid_id = np.arange(nf, dtype=np.int64)
        self.step_count = 0
        self.time = 0.0
        self.last_dt = 0.0
        self.n_rebuilds = 0
        self._disp2 = np.zeros(nf)
        self._density_buffer = np.zeros((physics.N_CHUNKS, nf))
        self._force_buffer = np.zeros((physics.N_CHUNKS, nf, 3))

        # solid: sorted by cell once, the constant solid-solid density part computed once
        spos = np.ascontiguousarray(particles.solid_positions, dtype=np.float64)
        order, self.solid_start = neighbours.sort_by_cell(spos, self.grid)
        self.solid_pos = spos[order].copy()
        self.solid_vel = np.ascontiguousarray(particles.solid_velocities, dtype=np.float64)[order].copy()
        self.solid_id = (nf + order).astype(np.int64)
        # moving solid bodies: positions advance every step, re-sorted at every rebuild
        self.moving_solid = bool(ns and np.any(self.solid_vel))
        self.solid_speed = float(np.sqrt((self.solid_vel ** 2).sum(axis=1).max())) if ns else 0.0
        self._solid_shift = 0.0
        if ns and self.solid_mode in physics.SUMMED_MODES:
            ss = neighbours.verlet_list(self.solid_pos, self.solid_start, self.solid_pos,
                                        self.solid_start, self.grid, self.h, same_set=True)
            self.solid_part = physics.solid_self_density(self.solid_pos, ss.start, ss.count,
                                                         ss.index, self.mass,
                                                         self.h, self.density_kernel, self.length,
                                                         self.inv_length)
            if self.solid_mode == physics.FLOORED and _compute_initial:
                # (from_state restores the checkpoint's solid_part: nothing to floor,
                # and a wall that has moved is no longer on the static one's lattice)
                bodies = np.unique(self.solid_vel, axis=0, return_inverse=True)[1].ravel()
                self.solid_part = solid_floor.floored_solid_part(
                    self.solid_part, self.solid_pos, res.lattice_spacing, self.h,
                    self.density_kernel, self.mass, groups=bodies,
                    periodic_lengths=[float(self.length[a]) if self.periodic[a] else None
                                      for a in range(3)])
        else:
            self.solid_part = np.full(ns, self.rho0)
        self.solid_rho = self.solid_part.copy()
        self.solid_pres = np.zeros(ns)
        self.solid_q = np.zeros(ns)
        self.solid_inv_rho = 1.0 / self.solid_rho
        self.rebuild()
        if _compute_initial:
            self.compute_rhs(self.fluid_vel)
            self.report = self._check(0.0)

    # ------------------------------------------------------------------ construction
    @classmethod
    def from_case(cls, case: Case) -> "Simulation":
        return cls(case, build_particles(case))

    @property
    def n_fluid(self) -> int:
        return self.fluid_pos.shape[0]

    @property
    def n_solid(self) -> int:
        return self.solid_pos.shape[0]

    # ------------------------------------------------------------------ neighbours
    def rebuild(self):
        """Sort the fluid by cell and rebuild all Verlet lists (fluid-fluid,
        fluid-solid, solid-fluid) with cutoff h + skin."""
        order, self.fluid_start = neighbours.sort_by_cell(self.fluid_pos, self.grid)
        old = getattr(self, "_lists", {})
        # the last build's row lengths, in the new order: the scan's work estimate
        expected = old["ff"].count[order] if "ff" in old else None
        for name in FLUID_ARRAYS:
            setattr(self, name, np.take(getattr(self, name), order, axis=0))
        if self.moving_solid:
            order, self.solid_start = neighbours.sort_by_cell(self.solid_pos, self.grid)
            for name in SOLID_ARRAYS:
                setattr(self, name, np.take(getattr(self, name), order, axis=0))
            self._solid_shift = 0.0
        cutoff = self.h + self.skin
        cap = getattr(self, "_capacity", {})
        fpos, fstart, spos, sstart = self.fluid_pos, self.fluid_start, self.solid_pos, self.solid_start
        self.ff = neighbours.verlet_list(fpos, fstart, fpos, fstart, self.grid, cutoff,
                                         same_set=True, half=True, capacity=cap.get("ff"),
                                         reuse=old.get("ff"), expected=expected)
        self.fs = neighbours.verlet_list(fpos, fstart, spos, sstart, self.grid, cutoff,
                                         capacity=cap.get("fs"), reuse=old.get("fs"))
        # the solid-fluid list is the reverse of the fluid-solid one (same pairs)
        self.active_solid, self.sf = neighbours.transpose(self.fs, self.n_solid)
        self._lists = {"ff": self.ff, "fs": self.fs}
        # the interacting pairs (0 < r < h) of both lists, refilled by every density pass
        self._near_ff = _near_list(self.ff, getattr(self, "_near_ff", None))
        self._near_fs = _near_list(self.fs, getattr(self, "_near_fs", None))
        self._capacity = {"ff": self.ff.capacity, "fs": self.fs.capacity}
        # chunks of equal pair work for the density and force passes (physics.N_CHUNKS)
        self.chunk_start = physics.balanced_chunks(self.ff.count + self.fs.count + ROW_WORK)
        self.solid_rho[:] = self.solid_part
        if self.solid_mode == physics.EXTRAPOLATED:     # solids that lost their fluid
            self.solid_pres[:] = 0.0
            self.solid_q[:] = 0.0
            self.solid_inv_rho[:] = 1.0 / self.rho0
        self.ref_pos = self.fluid_pos.copy()
        self.n_rebuilds += 1

    @property
    def chunk_start(self) -> np.ndarray:
        """The N_CHUNKS + 1 offsets of the density and force passes' chunks
        (:data:`pfsph.physics.N_CHUNKS`); setting them also sets how far each chunk's
        buffer rows reach (:func:`pfsph.physics.chunk_reach`); read-only, so that the
        two cannot go out of step."""
        view = self._chunk_start.view()
        view.flags.writeable = False
        return view

    @chunk_start.setter
    def chunk_start(self, bounds):
        self._chunk_start = np.array(bounds, dtype=np.int64)
        # with no periodic axis the scan lists each row in ascending order
        self._chunk_reach = physics.chunk_reach(self._chunk_start, self.ff.start, self.ff.count,
                                                self.ff.index, not np.any(self.periodic))

    def _lists_stale(self) -> bool:
        """Called when the two largest displacements since the last build add up to
        more than the skin (then a pair may have come within h unlisted): True if
        one has (exact test, :func:`pfsph.staleness.missed_pair`), or if too many
        particles moved more than skin/2 for the test to be cheaper than a rebuild.
        With moving solids, always True.  The few fast particles a splash or the
        lattice start throws off would otherwise trigger a rebuild every few steps
        though they meet nothing."""
        if self.moving_solid:
            return True
        half_skin = 0.5 * self.skin
        suspect_mask = self._disp2 > half_skin * half_skin
        suspects = np.flatnonzero(suspect_mask)
        if suspects.size > max(MAX_SUSPECTS, int(SUSPECT_FRACTION * self.n_fluid)):
            return True
        check_solid = self._disp2[suspects] > self.skin * self.skin
        cutoff = self.h + self.skin
        g = self.grid
        return staleness.missed_pair(suspects, suspect_mask, self.fluid_pos, self.ref_pos,
                                      self.fluid_start, self.solid_pos, self.solid_start,
                                      check_solid, g.lower, g.cell_size, g.dims, g.periodic,
                                      self.length, self.inv_length, self.h, half_skin,
                                      cutoff * cutoff * (1.0 - 1e-9))

    # ------------------------------------------------------------------ physics
    def compute_rhs(self, velocity_for_viscosity):
        """Density (Eq. 13), pressure (Eq. 14-15) and acceleration (Eq. 9) at the
        current positions; viscosity uses ``velocity_for_viscosity`` (Eq. 16 step 4)."""
        ff, fs, sf = self.ff, self.fs, self.sf
        near_ff, near_fs = self._near_ff, self._near_fs
        physics.fluid_density(self.fluid_pos, self.solid_pos, ff.start, ff.count, ff.index,
                              fs.start, fs.count, fs.index, self.mass, self.h, self.density_kernel,
                              self.length, self.inv_length, self._chunk_start, self._chunk_reach,
                              self._density_buffer,
                              self.fluid_rho,
                              near_ff.count, near_ff.index, near_fs.count, near_fs.index)
        physics.pressure_terms(self.fluid_rho, self.rho0, self.c, self.gamma,
                               self.fluid_pres, self.fluid_q, self.fluid_inv_rho)
        if self.n_solid and self.solid_mode in physics.SUMMED_MODES:
            physics.solid_density(self.solid_pos, self.fluid_pos, self.active_solid, sf.start,
                                  sf.count, sf.index, self.solid_part, self.mass, self.h,
                                  self.density_kernel,
                                  self.length, self.inv_length, self.solid_rho)
            physics.pressure_terms(self.solid_rho, self.rho0, self.c, self.gamma,
                                   self.solid_pres, self.solid_q, self.solid_inv_rho)
        elif self.n_solid and self.solid_mode == physics.EXTRAPOLATED:
            physics.solid_extrapolated_pressure(
                self.solid_pos, self.fluid_pos, self.fluid_rho, self.fluid_pres, self.active_solid,
                sf.start, sf.count, sf.index, self.h, self.density_kernel, self.gravity, self.rho0,
                self.c, self.gamma, self.length, self.inv_length, self.solid_rho, self.solid_pres,
                self.solid_q, self.solid_inv_rho)
        physics.fluid_acceleration(
            self.fluid_pos, velocity_for_viscosity, self.fluid_inv_rho, self.fluid_q, self.solid_pos,
            self.solid_vel, self.solid_inv_rho, self.solid_q, near_ff.start, near_ff.count,
            near_ff.index, near_fs.start, near_fs.count, near_fs.index,
            self.mass, self.h, self.kernel, self.mu, *self.ff_force, *self.sf_force,
            self.pair_tables, self.table_consts, self.gravity, self.length, self.inv_length, self._chunk_start,
            self._chunk_reach, self._force_buffer, self.fluid_acc)
        if self.gravity_above is not None:           # [gravity] above: none at or below it
            self.fluid_acc[self.fluid_pos[:, 1] <= self.gravity_above] -= self.gravity
        relax = self.case.relaxation
        if self.time < relax.duration:
            integrator.damp(self.fluid_acc, velocity_for_viscosity, 1.0 / relax.tau(self.time))

    def time_step_limits(self) -> dict:
        """The three limits of Eq. 17 (s) for the current state."""
        return integrator.time_step_limits(self.h, self.c, self.mu, self.report.max_acceleration,
                                           float(self.fluid_rho.min()) if self.n_fluid else self.rho0)

    def next_time_step(self) -> float:
        """Fixed dt (checked against Eq. 17b) or the adaptive dt = safety x min(Eq. 17)."""
        tc = self.case.time
        limits = self.time_step_limits()
        if tc.time_step is None:
            return tc.safety * min(limits.values())
        if tc.time_step > limits["acceleration"]:
            raise SimulationError(
                f"step {self.step_count}: time.time_step = {tc.time_step:g} s exceeds the "
                f"acceleration limit of Eq. 17b, {limits['acceleration']:.4g} s "
                f"(|a| = {self.report.max_acceleration:.4g} m/s^2 at fluid particle "
                f"{self.report.fastest_accelerating}); use a smaller step or time_step = 'auto'",
                step=self.step_count, particle=self.report.fastest_accelerating)
        return tc.time_step

    def step(self, max_time_step: float | None = None) -> StepReport:
        """Advance one modified velocity Verlet step (Eq. 16); an adaptive step is
        shortened to ``max_time_step`` (to land on an end time)."""
        dt = self.next_time_step()
        if max_time_step is not None and self.case.time.time_step is None:
            dt = min(dt, max_time_step)
        closing = integrator.kick_drift(self.fluid_pos, self.fluid_vel, self.fluid_acc, dt,
                                      self.ref_pos, self.lower, self.length, self.inv_length,
                                      self.fluid_vel_extrapolated, self._disp2)
        if self.moving_solid:
            self._move_solid(dt)
            closing += self._solid_shift
        if closing > self.skin and self._lists_stale():
            self.rebuild()
        self.compute_rhs(self.fluid_vel_extrapolated)
        integrator.final_kick(self.fluid_vel, self.fluid_acc, dt)
        self.step_count += 1
        self.time += dt
        self.last_dt = dt
        self.report = self._check(dt)
        return self.report

    def _move_solid(self, dt):
        """Rigid translation of the moving solid bodies (wrapped on periodic axes); a
        solid particle leaving the domain box stops the run."""
        pos = self.solid_pos
        pos += dt * self.solid_vel
        for a in range(3):
            if self.periodic[a]:
                pos[:, a] -= self.length[a] * np.floor((pos[:, a] - self.lower[a]) / self.length[a])
            elif pos[:, a].min() < self.lower[a] or pos[:, a].max() > self.upper[a]:
                k = int(np.flatnonzero((pos[:, a] < self.lower[a]) | (pos[:, a] > self.upper[a]))[0])
                raise SimulationError(
                    f"step {self.step_count} (t = {self.time:.6g} s): moving solid particle "
                    f"{int(self.solid_id[k])} left the domain box on axis {'xyz'[a]}; enlarge "
                    "[domain] or shorten the run", self.step_count, int(self.solid_id[k]))
        self._solid_shift += self.solid_speed * dt

    def _check(self, dt) -> StepReport:
        vmax2, iv, amax2, ia, dmax, cmax, ic, outside, bad = _extremes(
            self.fluid_vel, self.fluid_acc, self.fluid_rho, self.rho0, self.fluid_pos,
            self.lower, self.upper, self.periodic)
        g = self.case.guard
        where = f"step {self.step_count} (t = {self.time:.6g} s)"
        if bad >= 0:
            pid = int(self.fluid_id[bad])
            raise SimulationError(f"{where}: non-finite velocity, acceleration or density at "
                                  f"fluid particle {pid}", self.step_count, pid)
        vmax = math.sqrt(vmax2)
        if vmax > g.max_speed:
            pid = int(self.fluid_id[iv])
            raise SimulationError(f"{where}: fluid particle {pid} moves at {vmax:.4g} m/s, above "
                                  f"guard.max_speed = {g.max_speed:g} m/s", self.step_count, pid)
        if cmax > g.max_compression:
            pid = int(self.fluid_id[ic])
            raise SimulationError(f"{where}: fluid particle {pid} is compressed to rho/rho0 - 1 = "
                                  f"{cmax:.4g}, above guard.max_compression = "
                                  f"{g.max_compression:g}", self.step_count, pid)
        if outside and g.on_leave == "stop":
            raise SimulationError(f"{where}: {outside} fluid particle(s) left the domain box",
                                  self.step_count)
        return StepReport(vmax, math.sqrt(amax2), dmax, cmax, outside, int(self.fluid_id[ia])
                          if self.n_fluid else -1)

    # ------------------------------------------------------------------ diagnostics
    def diagnostics(self) -> dict:
        """Global quantities: energies, momentum, centre of mass, density statistics."""
        m = self.mass
        v = self.fluid_vel
        n_isolated = _count_isolated(self.fluid_pos, self.ff.start, self.ff.count, self.ff.index,
                                     self.h, self.length,
                                     self.periodic)
        return {
            "step": self.step_count,
            "time": self.time,
            "time_step": self.last_dt,
            "kinetic_energy": 0.5 * m * float(np.einsum("ij,ij->", v, v)),
            "momentum": m * v.sum(axis=0),
            "centre_of_mass": self.fluid_pos.mean(axis=0),
            "max_speed": self.report.max_speed,
            "max_density_error": self.report.max_density_error,
            "max_compression": self.report.max_compression,
            "mean_density": float(self.fluid_rho.mean()),
            "n_outside": self.report.n_outside,
            "n_isolated": n_isolated,
        }

    # ------------------------------------------------------------------ state I/O
    def state_arrays(self) -> dict:
        """Everything needed to continue bitwise identically (see :meth:`from_state`)."""
        d = {name: getattr(self, name) for name in FLUID_ARRAYS + SOLID_ARRAYS}
        d.update(step_count=np.int64(self.step_count), time=np.float64(self.time),
                 last_dt=np.float64(self.last_dt), n_rebuilds=np.int64(self.n_rebuilds))
        return d

    @classmethod
    def from_state(cls, case: Case, state: dict) -> "Simulation":
        """Rebuild a simulation from :meth:`state_arrays` taken right after a rebuild
        (as checkpoints are): the re-sort is then the identity and the lists identical."""
        nf = state["fluid_pos"].shape[0]
        if "solid_vel" not in state:        # checkpoints of pfsph before moving solids
            state = dict(state, solid_vel=np.zeros_like(state["solid_pos"]))
        particles = ParticleSet(state["fluid_pos"], state["fluid_vel"],
                                state["solid_pos"], state["solid_vel"])
        sim = cls.__new__(cls)
        Simulation.__init__(sim, case, particles, _compute_initial=False)
        if nf and not np.array_equal(sim.fluid_pos, state["fluid_pos"]):
            raise CaseError("checkpoint: its fluid order is not the cell order of this pfsph "
                            "version (written by an older one?); rerun the case instead of "
                            "resuming it")
        for name in FLUID_ARRAYS + SOLID_ARRAYS:
            setattr(sim, name, np.ascontiguousarray(state[name]).copy())
        sim.step_count = int(state["step_count"])
        sim.time = float(state["time"])
        sim.last_dt = float(state["last_dt"])
        sim.n_rebuilds = int(state["n_rebuilds"])
        sim.rebuild()                  # identity permutation: arrays are cell-sorted already
        sim.n_rebuilds = int(state["n_rebuilds"])
        sim.report = sim._check(sim.last_dt)
        return sim
