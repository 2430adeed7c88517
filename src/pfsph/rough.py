"""Rough solid surfaces (paper §V, Fig. 7, Eq. 25-26) on the simple cubic lattice.

Four patterns, all with the *top of the roughness* at y = ``top`` (the highest solid
layer; the nominal smooth surface of the measurements lies dx/2 above it, as for a
flat plate):

* ``rectangular``: bars along z, width l (``width``) in x, gaps d (``gap``), height H
  (``height``); period l + d in x.
* ``dual_rectangular``: square blocks l x l, gaps d in x and in z, height H.
* ``sinusoidal``: S(x) = A/2 cos(2 pi x / T) (Eq. 25), amplitude A (``height``),
  period T (``period``); crests along z.
* ``dual_sinusoidal``: S(x, z) = A/2 cos(2 pi x / T) + A/2 cos(2 pi z / T) (Eq. 26).

The paper adds 0.15 mm to S; here the surface is shifted so that its maximum is
``top`` (the shape is the same).  ``centre`` (x, z) is where a block (bar) is centred
or where the sinusoid has a crest; a pit lies half a period away.  The solid fills
y <= S(x, z) on the lattice down to ``thickness`` below the lowest point of S.

A particle at centre x stands for the lattice cell [x - dx/2, x + dx/2]; a block of
width l holds the particles whose centres lie in the half-open interval
[c - l/2, c + l/2), so a block l wide holds l/dx particle columns when l is a
multiple of dx (rounding-safe: edges get a nudge of 1e-6 l).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .geometry import lattice_points

PATTERNS = ("rectangular", "dual_rectangular", "sinusoidal", "dual_sinusoidal")
_NUDGE = 1e-6


@dataclass(frozen=True)
class RoughSurface:
    """Geometry of a rough surface (SI units)."""

    pattern: str
    height: float                 # H (rectangular) or A (sinusoidal), m
    width: float | None = None    # l: bar / block width (rectangular kinds), m
    gap: float | None = None      # d: distance between bars / blocks, m
    period: float | None = None   # T (sinusoidal kinds), m
    centre: tuple = (0.0, 0.0)    # (x, z) of a block centre or a crest, m
    top: float = 0.0              # y of the highest solid layer, m

    def __post_init__(self):
        if self.pattern not in PATTERNS:
            raise ValueError(f"pattern = {self.pattern!r}: allowed {', '.join(PATTERNS)}")
        if not self.height > 0:
            raise ValueError(f"height = {self.height!r}: must be > 0 m")
        if self.is_rectangular:
            for key in ("width", "gap"):
                v = getattr(self, key)
                if v is None or not v > 0:
                    raise ValueError(f"{key} = {v!r}: a {self.pattern} surface needs {key} > 0 m")
        elif self.period is None or not self.period > 0:
            raise ValueError(f"period = {self.period!r}: a {self.pattern} surface needs period > 0 m")

    @property
    def is_rectangular(self) -> bool:
        return self.pattern in ("rectangular", "dual_rectangular")

    @property
    def spatial_period(self) -> float:
        return self.width + self.gap if self.is_rectangular else self.period

    @property
    def depth(self) -> float:
        """Distance from the top of the roughness to its lowest point (m)."""
        return 2.0 * self.height if self.pattern == "dual_sinusoidal" else self.height

    def surface(self, x, z) -> np.ndarray:
        """S(x, z): y of the solid surface at horizontal position (x, z)."""
        x = np.asarray(x, float) - self.centre[0]
        z = np.asarray(z, float) - self.centre[1]
        if self.is_rectangular:
            p = self.spatial_period
            # lattice-nudged half-open intervals [c - l/2, c + l/2)
            eps = _NUDGE * self.width
            in_x = np.mod(x + 0.5 * self.width + eps, p) < self.width
            high = in_x
            if self.pattern == "dual_rectangular":
                high = in_x & (np.mod(z + 0.5 * self.width + eps, p) < self.width)
            return np.where(high, self.top, self.top - self.height)
        k = 2.0 * math.pi / self.period
        s = 0.5 * self.height * np.cos(k * x)
        if self.pattern == "dual_sinusoidal":
            s = s + 0.5 * self.height * np.cos(k * z)
        return self.top - 0.5 * self.depth + s      # maximum: top; minimum: top - depth

    def area_ratio(self) -> float:
        """Wenzel's roughness r: true solid area over projected area, of the
        continuous surface (bars: 1 + 2H/(l+d); blocks: 1 + 4lH/(l+d)^2; sinusoids:
        the mean of sqrt(1 + |grad S|^2) over a period by the midpoint rule, which for
        a smooth periodic integrand is exact to rounding with 256 points per axis)."""
        p = self.spatial_period
        if self.pattern == "rectangular":
            return 1.0 + 2.0 * self.height / p
        if self.pattern == "dual_rectangular":
            return 1.0 + 4.0 * self.width * self.height / p ** 2
        u = (np.arange(256) + 0.5) * (2.0 * math.pi / 256)
        slope = math.pi * self.height / self.period * np.sin(u)      # dS/dx of Eq. 25
        if self.pattern == "sinusoidal":
            return float(np.mean(np.sqrt(1.0 + slope ** 2)))
        return float(np.mean(np.sqrt(1.0 + slope[:, None] ** 2 + slope[None, :] ** 2)))

    def top_fraction(self) -> float:
        """phi_s: the fraction of the projected area that is flat top (l/(l+d) for
        bars, l^2/(l+d)^2 for blocks, 0 for sinusoids)."""
        if self.pattern == "rectangular":
            return self.width / self.spatial_period
        if self.pattern == "dual_rectangular":
            return self.wetted_fraction()
        return 0.0

    def pit_centre_offset(self) -> tuple:
        """(x, z) offset from ``centre`` to the centre of a pit (the middle between
        blocks, or a trough); for bars and sinusoids only x changes."""
        half = 0.5 * self.spatial_period
        if self.pattern in ("dual_rectangular", "dual_sinusoidal"):
            return (half, half)
        return (half, 0.0)

    def roughness_ratio(self, droplet_radius: float) -> float:
        """lambda of Eq. 27 (l d / R0^2) or Eq. 28 (A T / R0^2)."""
        if self.is_rectangular:
            return self.width * self.gap / droplet_radius ** 2
        return self.height * self.period / droplet_radius ** 2

    def wetted_fraction(self) -> float:
        """f = l^2 / (l + d)^2 of Eq. 30 (dual-rectangular surfaces)."""
        if self.pattern != "dual_rectangular":
            raise ValueError("the wetted projection fraction f of Eq. 30 is defined for "
                             "dual-rectangular surfaces")
        return self.width ** 2 / (self.width + self.gap) ** 2


def rough_surface_points(surface: RoughSurface, x_range, z_range, thickness, dx) -> np.ndarray:
    """Lattice points with x in x_range, z in z_range and
    lowest(S) - thickness <= y <= S(x, z), shape (n, 3)."""
    bottom = surface.top - surface.depth - thickness
    pts = lattice_points((x_range[0], bottom, z_range[0]), (x_range[1], surface.top, z_range[1]), dx)
    s = surface.surface(pts[:, 0], pts[:, 2])
    return pts[pts[:, 1] <= s + 1e-9 * dx]


def inside_solid(surface: RoughSurface, points, x_range, z_range, thickness) -> np.ndarray:
    """Mask of points inside the solid region of the surface (for overlap checks)."""
    p = np.asarray(points, float)
    bottom = surface.top - surface.depth - thickness
    inside = ((p[:, 0] >= x_range[0]) & (p[:, 0] <= x_range[1]) &
              (p[:, 2] >= z_range[0]) & (p[:, 2] <= z_range[1]) & (p[:, 1] >= bottom))
    return inside & (p[:, 1] <= surface.surface(p[:, 0], p[:, 2]))


# ------------------------------------------------------------------- capillary numbers
def critical_pressure(surface_tension, contact_angle_deg, width, gap) -> float:
    """Critical capillary pressure of a dual-rectangular surface, Eq. 30:
    p_c = -sigma f cos(theta_0) / ((1 - f) L), f = l^2/(l+d)^2, L = l/4 (Pa)."""
    f = width ** 2 / (width + gap) ** 2
    return -surface_tension * f * math.cos(math.radians(contact_angle_deg)) / ((1 - f) * width / 4)


def hemiwicking_angle(surface: RoughSurface) -> float:
    """Critical angle (deg) below which a continuum liquid wicks into the texture
    ahead of a droplet (hemiwicking): cos theta_c = (1 - phi_s) / (r - phi_s), Bico,
    Tordeux & Quere, Europhys. Lett. 55, 214 (2001), with r = ``area_ratio`` and
    phi_s = ``top_fraction``.  Not in the paper; a check on sub-kernel roughness
    (see ``examples/groove_filament.toml``)."""
    phi = surface.top_fraction()
    return math.degrees(math.acos((1.0 - phi) / (surface.area_ratio() - phi)))


def laplace_pressure(surface_tension, equivalent_radius) -> float:
    """Delta P = 2 sigma / R_eq, Eq. 31 (Pa)."""
    return 2.0 * surface_tension / equivalent_radius


# the paper's surfaces (SPEC.md S3): name -> parameters in m
PAPER_SURFACES = {
    f"{kind}_{grade}": dict(pattern=kind, height=2e-4, **geo)
    for kind in ("rectangular", "dual_rectangular")
    for grade, geo in (("fine", dict(width=1.5e-4, gap=2e-4)),
                       ("medium", dict(width=2e-4, gap=2.5e-4)),
                       ("coarse", dict(width=2.5e-4, gap=2.5e-4)))
}
PAPER_SURFACES.update({
    f"{kind}_{grade}": dict(pattern=kind, height=2e-4, period=t)
    for kind in ("sinusoidal", "dual_sinusoidal")
    for grade, t in (("fine", 2e-4), ("medium", 2.5e-4), ("coarse", 3e-4))
})
