"""Measurements on particle data (pfsph or LAMMPS output alike): droplet geometry and
contact angles (:mod:`.droplet`), virial pressure (:mod:`.virial`)."""
from .droplet import (ContactAngle, angle_from_circle, cap_angle, contact_angle,
                      droplet_members, edge_clearance, equivalent_radius, fit_circle,
                      plate_reference_plane, slice_outline, sph_volume)
from .virial import VirialPressure, particle_virial, virial_pressure

__all__ = ["ContactAngle", "angle_from_circle", "cap_angle", "contact_angle", "droplet_members",
           "edge_clearance", "equivalent_radius", "fit_circle", "plate_reference_plane",
           "slice_outline", "sph_volume", "VirialPressure", "particle_virial", "virial_pressure"]
