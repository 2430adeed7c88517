"""Measurements on particle data (pfsph or LAMMPS output alike): droplet geometry and
contact angles (:mod:`.droplet`), virial pressure of a droplet or of a
slab of liquid (:mod:`.virial`)."""
from .droplet import (ContactAngle, angle_from_circle, cap_angle, contact_angle,
                      droplet_members, edge_clearance, equivalent_radius, fit_circle,
                      plate_reference_plane, slice_outline, sph_volume)
from .virial import (SlabPressure, VirialPressure, interior_pressure, kirkwood_buff_tension,
                     particle_virial, particle_virial_tensor, slab_pressure, virial_pressure)

__all__ = ["ContactAngle", "angle_from_circle", "cap_angle", "contact_angle", "droplet_members",
           "edge_clearance", "equivalent_radius", "fit_circle", "plate_reference_plane",
           "slice_outline", "sph_volume", "SlabPressure", "VirialPressure", "particle_virial",
           "slab_pressure", "virial_pressure", "interior_pressure", "kirkwood_buff_tension",
           "particle_virial_tensor"]
