"""Droplet geometry from particle positions: which particles form the droplet, its
centre, volume and equilibrium radius, its interface in a plane through the centre,
circle fits and contact angles (paper §III, Eq. 20), and a spherical-cap cross-check.

Conventions (SPEC.md §2): y is vertical; the contact angle is measured in the xy and
the zy planes through the droplet centre, relative to a horizontal reference plane
y = ``plane``.  Particle positions are particle *centres*: the liquid surface lies
about half a lattice spacing outside the outermost centres and the solid surface half
a spacing above the top solid layer.  ``surface_offset`` (default dx/2) is added to
fitted radii and heights, and the reference plane of a flat plate is its top layer
plus the same offset (:func:`plate_reference_plane`); pass 0 for exact point sets.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree


def droplet_members(positions: np.ndarray, link_length: float) -> np.ndarray:
    """Boolean mask of the largest cluster of particles linked by distances below
    ``link_length`` (use the support radius): the droplet without stray particles."""
    n = positions.shape[0]
    if n == 0:
        return np.zeros(0, dtype=bool)
    pairs = cKDTree(positions).query_pairs(link_length, output_type="ndarray")
    graph = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(n, n))
    _, labels = connected_components(graph, directed=False)
    return labels == np.bincount(labels).argmax()


def sph_volume(density: np.ndarray, particle_mass: float) -> float:
    """Droplet volume sum_i m / rho_i (m^3)."""
    return float(np.sum(particle_mass / density))


def equivalent_radius(volume: float) -> float:
    """Radius of the sphere of that volume (m): R_eq of a free droplet."""
    return (3.0 * volume / (4.0 * math.pi)) ** (1.0 / 3.0)


def plate_reference_plane(solid_positions: np.ndarray, surface_offset: float) -> float:
    """y of a flat plate's surface: its top particle layer plus ``surface_offset``."""
    return float(solid_positions[:, 1].max()) + surface_offset


def edge_clearance(droplet_positions: np.ndarray, solid_positions: np.ndarray,
                   periodic_x: bool = False, periodic_z: bool = False) -> float:
    """Horizontal distance (m) from the droplet's particle nearest a side edge of
    the solid (its extent in x and z, periodic axes left out) to that edge; inf
    when both axes are periodic.  A clearance below the support radius means the
    liquid reached the end of the plate (e.g. running along grooves), so the
    contact line, and with it the angle, is set by the plate's size, not by the
    wetting."""
    axes = [a for a, periodic in ((0, periodic_x), (2, periodic_z)) if not periodic]
    if not axes or len(droplet_positions) == 0 or len(solid_positions) == 0:
        return math.inf
    drop = np.asarray(droplet_positions, float)[:, axes]
    solid = np.asarray(solid_positions, float)[:, axes]
    gap = np.minimum(drop - solid.min(axis=0), solid.max(axis=0) - drop)
    return float(gap.min())


# --------------------------------------------------------------------------- interface
def slice_outline(points_2d: np.ndarray, bin_width: float) -> np.ndarray:
    """Indices of the free-surface points of a droplet cross-section (horizontal,
    vertical coordinates): the topmost point of every vertical strip and the leftmost
    and rightmost points of every horizontal strip, strips ``bin_width`` wide.  For a
    convex cross-section these all lie on its outline; the bottom (the contact disc
    on a wall) is never selected, overhangs (angles above 90 degrees) are."""
    if len(points_2d) == 0:
        return np.zeros(0, dtype=np.int64)
    u, y = points_2d[:, 0], points_2d[:, 1]
    picks = []
    for key, value, sign in ((u, y, 1.0), (y, u, 1.0), (y, u, -1.0)):
        strip = np.floor((key - key.min()) / bin_width).astype(np.int64)
        order = np.lexsort((-sign * value, strip))   # by strip, extreme first
        first = np.ones(len(order), dtype=bool)
        first[1:] = strip[order][1:] != strip[order][:-1]
        picks.append(order[first])
    return np.unique(np.concatenate(picks))


def fit_circle(points_2d: np.ndarray):
    """Least-squares circle through 2-D points: algebraic (Kasa) start, then
    Gauss-Newton on the geometric distances.  Returns (xc, yc, R, rms residual)."""
    x, y = points_2d[:, 0], points_2d[:, 1]
    if len(x) < 3:
        raise ValueError("a circle fit needs at least 3 points")
    a = np.column_stack([x, y, np.ones_like(x)])
    b = x * x + y * y
    sol, *_ = np.linalg.lstsq(a, b, rcond=None)
    xc, yc = 0.5 * sol[0], 0.5 * sol[1]
    r = math.sqrt(max(sol[2] + xc * xc + yc * yc, 0.0))
    for _ in range(50):
        dx, dy = x - xc, y - yc
        dist = np.hypot(dx, dy)
        dist[dist == 0] = 1e-300
        res = dist - r
        jac = np.column_stack([-dx / dist, -dy / dist, -np.ones_like(dist)])
        step, *_ = np.linalg.lstsq(jac, -res, rcond=None)
        xc, yc, r = xc + step[0], yc + step[1], r + step[2]
        if np.max(np.abs(step)) < 1e-14 * max(r, 1e-300):
            break
    res = np.hypot(x - xc, y - yc) - r
    return float(xc), float(yc), float(r), float(np.sqrt(np.mean(res * res)))


def angle_from_circle(centre_height: float, radius: float) -> float:
    """Eq. 20: theta = 90 deg + arcsin(l / R), l the height of the circle centre above
    the reference plane (negative below it), in degrees."""
    s = max(-1.0, min(1.0, centre_height / radius))
    return 90.0 + math.degrees(math.asin(s))


def cap_angle(height: float, contact_radius: float) -> float:
    """Contact angle of a spherical cap of height H and contact radius a:
    theta = 2 atan(H / a), in degrees."""
    return math.degrees(2.0 * math.atan2(height, contact_radius))


@dataclass
class PlaneFit:
    """Circle fit of the droplet outline in one vertical plane."""

    plane: str                 # "xy" (the x angle) or "zy" (the z angle)
    angle: float               # contact angle (degrees), Eq. 20
    radius: float              # fitted circle radius + surface offset (m)
    centre_height: float       # l: circle centre above the reference plane (m)
    contact_radius: float      # half-chord of the circle at the reference plane (m)
    rms_residual: float        # of the fit (m)
    n_points: int              # interface points used
    points: np.ndarray         # (n, 2) the interface points (horizontal, vertical)
    centre: tuple              # circle centre (horizontal, vertical) in the plane


@dataclass
class ContactAngle:
    """Contact angles of a sessile droplet (Eq. 20, 22)."""

    theta_x: float
    theta_z: float
    fits: tuple                # (PlaneFit xy, PlaneFit zy)
    height: float              # droplet height above the reference plane (m)
    footprint_radius: float    # contact radius from the particles touching the plane (m)
    cap_angle: float           # 2 atan(height / footprint radius) (degrees)
    centre: np.ndarray         # droplet centre of mass (m)
    plane: float               # reference plane y (m)

    @property
    def theta(self) -> float:
        """theta_0: the mean of the x and z angles."""
        return 0.5 * (self.theta_x + self.theta_z)

    @property
    def asymmetry(self) -> float:
        """epsilon = |theta_x - theta_z| (Eq. 22)."""
        return abs(self.theta_x - self.theta_z)


def _plane_fit(pos, centre, plane, along, slab, surface_offset, exclusion, bin_width, name):
    across = 2 if along == 0 else 0
    inside = np.abs(pos[:, across] - centre[across]) < slab
    # rotate each slab point about the vertical axis through the centre into the
    # plane (horizontal coordinate = signed distance from the axis): points of an
    # axisymmetric surface then lie exactly on its cross-section, whatever the slab
    # width (no slab-thickness bias of the fitted radius)
    sel = pos[inside]
    du, dw = sel[:, along] - centre[along], sel[:, across] - centre[across]
    pts = np.column_stack([centre[along] + np.where(du < 0, -1.0, 1.0) * np.hypot(du, dw),
                           sel[:, 1]])
    if len(pts) < 10:
        raise ValueError(f"only {len(pts)} particles in the {name} slab; widen it")
    edge = pts[slice_outline(pts, bin_width)]
    edge = edge[edge[:, 1] > plane + exclusion]
    xc, yc, r, rms = fit_circle(edge)
    r_surface = r + surface_offset
    l = yc - plane
    half_chord = math.sqrt(max(r_surface * r_surface - l * l, 0.0))
    return PlaneFit(name, angle_from_circle(l, r_surface), r_surface, l, half_chord, rms,
                    len(edge), edge, (xc, yc))


def contact_angle(fluid_positions: np.ndarray, plane: float, *, lattice_spacing: float,
                  surface_offset: float | None = None, slab: float | None = None,
                  wall_exclusion: float | None = None) -> ContactAngle:
    """Contact angles theta_x, theta_z of the droplet formed by ``fluid_positions``
    (pass the droplet's own particles, see :func:`droplet_members`) on the reference
    plane y = ``plane``.

    In each vertical plane through the centre of mass (a slab of half-width ``slab``,
    default one lattice spacing, rotated into the plane about the vertical axis
    through the centre), the outline (:func:`slice_outline`, strips one spacing
    wide) above ``plane + wall_exclusion`` (default: the smaller of 2 dx and a third
    of the droplet height; the outline next to the wall is not part of the free
    surface) is fitted with a circle; Eq. 20 gives the angle.  The footprint radius (mean of the
    largest horizontal distances from the centre, in x and z, of particles within one
    spacing of the plane) and the height give the spherical-cap cross-check."""
    dx = lattice_spacing
    offset = 0.5 * dx if surface_offset is None else surface_offset
    slab = dx if slab is None else slab
    pos = np.asarray(fluid_positions, dtype=np.float64)
    centre = pos.mean(axis=0)
    height = float(pos[:, 1].max()) + offset - plane
    exclusion = min(2.0 * dx, height / 3.0) if wall_exclusion is None else wall_exclusion
    fx = _plane_fit(pos, centre, plane, 0, slab, offset, exclusion, dx, "xy")
    fz = _plane_fit(pos, centre, plane, 2, slab, offset, exclusion, dx, "zy")
    base = pos[pos[:, 1] < pos[:, 1].min() + dx]
    ext = [np.abs(base[:, a] - centre[a]).max() for a in (0, 2)] if len(base) else [0.0, 0.0]
    footprint = float(np.mean(ext)) + offset
    return ContactAngle(fx.angle, fz.angle, (fx, fz), height, footprint,
                        cap_angle(height, footprint), centre, plane)


def sessile_angle(fluid_positions, solid_positions, support_radius, lattice_spacing,
                  surface_offset=None) -> ContactAngle:
    """Contact angle of the droplet (the largest fluid cluster) on the solid below
    it, with the reference plane at the top of the solid plus the surface offset
    (the nominal surface: a flat plate's surface, or the top of a roughness)."""
    offset = 0.5 * lattice_spacing if surface_offset is None else surface_offset
    members = droplet_members(fluid_positions, support_radius)
    plane = plate_reference_plane(solid_positions, offset)
    return contact_angle(fluid_positions[members], plane, lattice_spacing=lattice_spacing,
                         surface_offset=offset)


def inside_solid_lattice(solid_positions, points, lattice_spacing, margin=0.25) -> np.ndarray:
    """Mask of ``points`` inside the solid: the box point +- margin x dx lies in lattice
    cells whose 8 corners all hold solid particles.  The solid particles are taken to
    sit on one lattice (as the builders place them, anchored at the first one); moving
    or misaligned ones only leave cells incomplete, so they never make a point count.
    Liquid kept out by the wall sits about one spacing outside the outer solid layer:
    a fluid particle counted here went into the wall."""
    s = np.asarray(solid_positions, dtype=np.float64)
    p = np.asarray(points, dtype=np.float64)
    out = np.zeros(len(p), dtype=bool)
    if len(s) == 0 or len(p) == 0:
        return out
    if not 0.0 <= margin < 0.5:
        raise ValueError(f"margin = {margin!r}: must be in [0, 0.5) lattice spacings")
    origin = s[0]
    sites = np.rint((s - origin) / lattice_spacing).astype(np.int64)
    lo = sites.min(axis=0)
    shape = sites.max(axis=0) - lo + 1
    solid = np.zeros(tuple(shape), dtype=bool)
    solid[tuple((sites - lo).T)] = True
    u = (p - origin) / lattice_spacing - lo
    first = np.floor(u - margin).astype(np.int64)
    last = np.floor(u + margin).astype(np.int64) + 1          # at most first + 2
    cand = np.flatnonzero(np.all(first >= 0, axis=1) & np.all(last < shape, axis=1))
    ok = np.ones(len(cand), dtype=bool)
    f, l = first[cand], last[cand]
    for offset in np.ndindex(3, 3, 3):
        corner = f + np.asarray(offset)
        used = np.all(corner <= l, axis=1)
        c = np.minimum(corner, shape - 1)
        ok &= ~used | solid[c[:, 0], c[:, 1], c[:, 2]]
    out[cand] = ok
    return out

