"""Where the contact line of a droplet on bars or blocks stands relative to the
edges of the tops (paper §V and §VIII: "pinning effects").

On a rectangular roughness a contact line can rest anywhere on a top, but at a
top's outer edge it can hold any angle between theta_0 and theta_0 + 90 deg (the
Gibbs inequality: the edge turns the wall by 90 deg), so where the spreading
stopped, on which bar and how near its edge, sets the effective angle as much as
the wettability does.  This module finds, in the xy and zy planes through the
droplet's centre, the outermost liquid particle of the layer resting on the tops (or
lower) and the top edge next to it:

* the *contact line* is the outermost particle's position plus dx/2 (the particle stands for
  its lattice cell; the same surface offset as the angle fits);
* the *top segments* along the line are the runs of lattice columns whose top solid
  particle is level with the top of the roughness, each covering
  [first column - dx/2, last column + dx/2];
* ``edge_offset`` is the contact line minus the outer edge (in the direction of the
  side) of the segment the particle stands over (``over_top``), or of the last
  segment it passed when it stands over a depression.  On a top it is at most
  +dx/2 (the particle lies within the top's last cell): between -dx/2 and +dx/2 the
  particle stands over the top's last column, i.e. the line is *at the edge*
  (:meth:`ContactLineEdge.pinned`), below -dx/2 it is inside on the top.  Over a
  depression it is the distance the liquid went past the edge, down into it.
  Only ``over_top`` tells the two cases apart;
* a segment that runs to the end of the solid (along a bar) has no edge there: the
  solid's end is not a roughness edge, so that end of the line gets NaN.

Works from the particles alone (pfsph or LAMMPS output, any extent); NaN where the
plane has no top along it (e.g. the zy plane of a droplet centred over the groove
between two bars: liquid sagging into the groove is no contact line) or no liquid
resting on one.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .wetting import solid_columns

AXES = {"x": 0, "z": 2}


@dataclass
class ContactLineEdge:
    axis: str             # "x" (the xy plane) or "z" (the zy plane)
    side: int             # -1: towards -axis, +1: towards +axis
    position: float       # contact line: outermost resting particle + dx/2 (m)
    top_edge: float       # outer edge of the top it stands over / last passed (m); NaN: none
    edge_offset: float    # position - top_edge, signed outwards (m); NaN without a top
    over_top: bool        # the outermost resting particle stands over a top column

    def pinned(self, lattice_spacing: float) -> bool:
        """The line's outermost particle stands over the last column of a top (module
        doc): its edge offset is at least -dx/2."""
        return bool(self.over_top and self.edge_offset >= -0.5 * lattice_spacing * (1 + 1e-9))


def top_segments(coords: np.ndarray, lattice_spacing: float) -> np.ndarray:
    """(n, 2) [start, end] of the runs of consecutive lattice columns at ``coords``
    (one axis), each widened by dx/2 on both sides (the cells the columns stand for)."""
    dx = lattice_spacing
    c = np.unique(np.round(np.asarray(coords, float) / dx).astype(np.int64))
    if len(c) == 0:
        return np.zeros((0, 2))
    breaks = np.flatnonzero(np.diff(c) > 1)
    first = np.concatenate([[0], breaks + 1])
    last = np.concatenate([breaks, [len(c) - 1]])
    return np.column_stack([c[first] * dx - 0.5 * dx, c[last] * dx + 0.5 * dx])


def contact_line_edges(droplet_positions: np.ndarray, solid_positions: np.ndarray,
                       lattice_spacing: float, *, slab: float | None = None) -> list:
    """The four contact-line ends (x-, x+, z-, z+) of a droplet resting on a roughness
    whose tops are flat (bars, blocks; module doc).  ``slab``: half-width of the
    planes through the centre (default 1.5 dx: the particle rows nearest the
    centre).  The particles that can mark the line are those of the layer resting on
    the tops (over a top column, no more than 1.5 dx above the top solid layer: liquid
    rests about one spacing above it) and those inside the depressions (below the
    top layer + dx/2); the liquid that bulges out over a depression beyond the line
    (theta > 90 deg) lies between the two and does not count."""
    dx = lattice_spacing
    slab = 1.5 * dx if slab is None else slab
    drop = np.asarray(droplet_positions, float)
    solid = np.asarray(solid_positions, float)
    if len(drop) == 0 or len(solid) == 0:
        raise ValueError("contact_line_edges needs droplet and solid particles")
    keys, tops = solid_columns(solid, dx)
    top = float(tops.max())
    extent = (keys.min(axis=0) * dx - 0.5 * dx, keys.max(axis=0) * dx + 0.5 * dx)
    level = keys[tops > top - 0.5 * dx] * dx              # (x, z) of the top columns
    centre = drop.mean(axis=0)
    out = []
    for name, a in AXES.items():
        across = 2 if a == 0 else 0
        j = 0 if a == 0 else 1                            # index in (x, z) column keys
        # the column row nearest the centre line and its top segments
        line = np.round(centre[across] / dx) * dx
        seg = top_segments(level[np.abs(level[:, 1 - j] - line) < 0.5 * dx, j], dx)
        row = drop[np.abs(drop[:, across] - centre[across]) < slab]
        over = ((seg[:, 0][None, :] <= row[:, a][:, None])
                & (row[:, a][:, None] <= seg[:, 1][None, :])).any(axis=1)
        y = row[:, 1] - top
        keep = (over & (y <= 1.5 * dx)) | (y < 0.5 * dx)
        row, over = row[keep], over[keep]
        for side in (-1, 1):
            if len(row) == 0 or len(seg) == 0:
                out.append(ContactLineEdge(name, side, math.nan, math.nan, math.nan, False))
                continue
            i = int(np.argmax(side * row[:, a]))
            p = float(row[i, a])
            position = p + side * 0.5 * dx
            if over[i]:
                s = seg[(seg[:, 0] <= p) & (p <= seg[:, 1])][0]
                edge = float(s[1] if side > 0 else s[0])
                solid_end = extent[1][j] if side > 0 else extent[0][j]
                if abs(edge - solid_end) < 0.25 * dx:         # the end of the solid
                    edge = math.nan
            else:
                # the last top passed on the way out from the centre
                passed = seg[seg[:, 1] < p, 1] if side > 0 else seg[seg[:, 0] > p, 0]
                edge = (float(passed.max() if side > 0 else passed.min()) if len(passed)
                        else math.nan)
            offset = side * (position - edge) if math.isfinite(edge) else math.nan
            out.append(ContactLineEdge(name, side, position, edge, offset, bool(over[i])))
    return out
