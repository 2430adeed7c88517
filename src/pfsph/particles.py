"""Case description -> particles: the initial fluid and solid particle sets."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from . import geometry
from .case import Case, CaseError, body_bounds
from .rough import inside_solid, rough_surface_points


@dataclass
class ParticleSet:
    """Initial particles.  Fluid ids are 0..nf-1, solid ids nf..nf+ns-1."""

    fluid_positions: np.ndarray    # (nf, 3) m
    fluid_velocities: np.ndarray   # (nf, 3) m/s
    solid_positions: np.ndarray    # (ns, 3) m
    solid_velocities: np.ndarray | None = None   # (ns, 3) m/s, rigid translation; None: 0

    def __post_init__(self):
        if self.solid_velocities is None:
            self.solid_velocities = np.zeros_like(self.solid_positions)

    @property
    def n_fluid(self) -> int:
        return self.fluid_positions.shape[0]

    @property
    def n_solid(self) -> int:
        return self.solid_positions.shape[0]


def _body_points(body, dx):
    if body.kind == "fluid_sphere":
        return geometry.fluid_sphere(body.centre, body.radius, dx)
    if body.kind in ("fluid_box", "solid_box"):
        return geometry.lattice_points(body.lower, body.upper, dx)
    if body.kind == "rough_surface":
        return rough_surface_points(body.rough_surface(), body.x_range, body.z_range,
                                    body.thickness, dx)
    return geometry.solid_plate(body.x_range, body.z_range, body.top, body.thickness, dx)


def _kdtree(points, dom):
    """k-d tree of ``points`` honouring the periodic axes; returns (tree, query points)."""
    periodic = np.asarray(dom.periodic)
    if not periodic.any():
        return cKDTree(points), points
    length = np.asarray(dom.upper) - np.asarray(dom.lower)
    rel = points - np.asarray(dom.lower)
    wrapped = np.where(periodic, np.mod(rel, length), rel)
    # bodies lie inside the domain box, so rel >= 0 on non-periodic axes; a box ten
    # domain lengths wide never wraps them
    boxsize = np.where(periodic, length, 10.0 * length)
    return cKDTree(wrapped, boxsize=boxsize), wrapped


def snapshot_particles(case: Case) -> ParticleSet:
    """The fluid (positions, velocities) and solid particles of ``case.initial_snapshot``;
    they must lie inside the case's domain box on its non-periodic axes.  A solid
    particle moves with the velocity of the case's solid body whose bounding box holds
    it (at rest if none): a case can set a plate in motion after a settling run."""
    from .io.vtk import read_snapshot
    snap = read_snapshot(case.initial_snapshot)
    kind = snap.fields.get("kind")
    vel = snap.fields.get("velocity")
    if kind is None or vel is None:
        raise CaseError(f"initial.snapshot = {case.initial_snapshot!r}: needs the fields "
                        "'kind' and 'velocity' (a pfsph snapshot)")
    kind = np.asarray(kind)
    fluid = kind == 0
    if not fluid.any():
        raise CaseError(f"initial.snapshot = {case.initial_snapshot!r}: holds no fluid particle")
    pos = snap.positions
    dom = case.domain
    lo, hi = np.asarray(dom.lower), np.asarray(dom.upper)
    out = ~np.asarray(dom.periodic) & ((pos < lo) | (pos > hi))
    if out.any():
        k = int(np.flatnonzero(out.any(axis=1))[0])
        raise CaseError(f"initial.snapshot: particle {k} at {pos[k].round(9).tolist()} m lies "
                        f"outside the domain box {list(lo)} - {list(hi)}; widen [domain]")
    solid_pos = np.ascontiguousarray(pos[~fluid])
    solid_vel = np.zeros_like(solid_pos)
    owner = np.full(len(solid_pos), -1)
    tol = 0.5 * case.resolution.lattice_spacing
    for n, body in enumerate(case.bodies):
        if body.is_fluid or not any(body.velocity):
            continue
        lo, hi = body_bounds(body)
        inside = np.all((solid_pos >= lo - tol) & (solid_pos <= hi + tol), axis=1)
        clash = inside & (owner >= 0)
        if clash.any():
            raise CaseError(f"bodies[{n}]: its box overlaps that of moving body bodies[{owner[clash][0]}]"
                            " around the snapshot's solid particles; the velocity is ambiguous")
        owner[inside] = n
        solid_vel[inside] = body.velocity
    if np.any(solid_vel):
        _check_moving_solids(solid_pos, solid_vel, case.resolution.support_radius, case.domain)
    return ParticleSet(np.ascontiguousarray(pos[fluid]), np.ascontiguousarray(vel[fluid], float),
                       solid_pos, solid_vel)


def build_particles(case: Case) -> ParticleSet:
    """Place every body on the lattice (or take the particles of ``[initial] snapshot``);
    reject overlapping bodies with a clear error."""
    if case.initial_snapshot is not None:
        return snapshot_particles(case)
    dx = case.resolution.lattice_spacing
    dom = case.domain
    periodic = dom.periodic
    fluid, vel, solid, solid_vel = [], [], [], []
    for n, body in enumerate(case.bodies):
        pts = geometry.wrap_periodic(_body_points(body, dx), dom.lower, dom.upper, periodic, dx)
        if len(pts) == 0:
            raise CaseError(f"bodies[{n}] ({body.kind}): holds no lattice point at "
                            f"lattice_spacing = {dx:g}; make it larger")
        if body.is_fluid:
            fluid.append(pts)
            vel.append(np.broadcast_to(np.asarray(body.velocity, float), pts.shape))
        else:
            solid.append(pts)
            solid_vel.append(np.broadcast_to(np.asarray(body.velocity, float), pts.shape))
    fluid_pos = np.concatenate(fluid)
    fluid_vel = np.ascontiguousarray(np.concatenate(vel))
    solid_pos = np.concatenate(solid) if solid else np.zeros((0, 3))
    solid_v = np.ascontiguousarray(np.concatenate(solid_vel)) if solid else np.zeros((0, 3))
    tol = 0.5 * dx
    ftree, fq = _kdtree(fluid_pos, dom)
    dup = ftree.query_pairs(tol, output_type="ndarray")
    if len(dup):
        p = fluid_pos[dup[0, 0]]
        raise CaseError(f"bodies: fluid bodies overlap (two fluid particles at {p.round(9).tolist()} m)")
    if len(solid_pos):
        stree, _ = _kdtree(solid_pos, dom)
        d, _ = stree.query(fq, k=1)
        inside = d < tol
        for body in case.bodies:
            if body.kind == "rough_surface":
                inside |= inside_solid(body.rough_surface(), fluid_pos, body.x_range,
                                       body.z_range, body.thickness)
            elif not body.is_fluid:
                lo, hi = body_bounds(body)
                inside |= np.all((fluid_pos >= lo - tol) & (fluid_pos <= hi + tol), axis=1)
        if inside.any():
            k = int(np.flatnonzero(inside)[0])
            raise CaseError(f"bodies: the fluid overlaps the solid ({int(inside.sum())} fluid particles "
                            f"inside or on a solid body, e.g. at {fluid_pos[k].round(9).tolist()} m); "
                            "move the fluid body away from the solid")
    if len(solid_pos) and np.any(solid_v):
        _check_moving_solids(solid_pos, solid_v, case.resolution.support_radius, dom)
    return ParticleSet(np.ascontiguousarray(fluid_pos), fluid_vel, np.ascontiguousarray(solid_pos),
                       solid_v)


def _check_moving_solids(solid_pos, solid_vel, support_radius, dom):
    """Solid bodies translate rigidly; their constant solid-solid density part (see
    :mod:`pfsph.physics`) stays exact only if bodies with different velocities never
    interact: they must start more than a support radius apart (and the case must not
    drive them together)."""
    tree, _ = _kdtree(solid_pos, dom)
    pairs = tree.query_pairs(support_radius, output_type="ndarray")
    if len(pairs):
        differ = np.any(solid_vel[pairs[:, 0]] != solid_vel[pairs[:, 1]], axis=1)
        if differ.any():
            a, b = pairs[np.flatnonzero(differ)[0]]
            raise CaseError(f"bodies: solid bodies with different velocities lie within the "
                            f"support radius {support_radius:g} m of each other (e.g. at "
                            f"{solid_pos[a].round(9).tolist()} and {solid_pos[b].round(9).tolist()} m); "
                            "keep a moving solid more than h away from other solids")
