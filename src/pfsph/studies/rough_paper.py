"""The paper's rough-surface results (Shigorina, Kordilla & Tartakovsky 2017, Tables
II-IV; SPEC.md S3, S5, S6): the validation targets of :mod:`pfsph.studies.rough`."""
from __future__ import annotations

from ..rough import PAPER_SURFACES

#: H of the paper's rectangular and dual-rectangular surfaces (SPEC S3), m
PAPER_PIT_DEPTH = PAPER_SURFACES["dual_rectangular_fine"]["height"]
C, W, CW = "Cassie", "Wenzel", "Cassie-Wenzel"

#: Table II: (theta_x, theta_z, state) hydrophobic, then hydrophilic.  States from the
#: text of §V-VI; "droplets on the coarse sinusoidal and dual-sinusoidal surfaces are
#: ... Wenzel" is read as: every dual-sinusoidal surface is Wenzel.
PAPER_TABLE2 = {
    "rectangular_fine": ((152.9, 123.3, C), (103.7, 80.9, W)),
    "rectangular_medium": ((142.7, 124.6, C), (129.2, 81.1, W)),
    "rectangular_coarse": ((130.3, 125.5, C), (122.2, 84.7, W)),
    "dual_rectangular_fine": ((151.5, 150.6, C), (98.1, 95.7, W)),
    "dual_rectangular_medium": ((135.5, 136.6, W), (94.5, 94.5, W)),
    "dual_rectangular_coarse": ((125.9, 128.1, W), (96.5, 100.6, W)),
    "sinusoidal_fine": ((144.6, 106.7, C), (99.8, 74.6, W)),
    "sinusoidal_medium": ((128.3, 110.5, CW), (117.6, 72.9, W)),
    "sinusoidal_coarse": ((145.3, 118.4, W), (123.2, 79.7, W)),
    "dual_sinusoidal_fine": ((111.8, 110.5, W), (105.4, 103.0, W)),
    "dual_sinusoidal_medium": ((121.2, 122.9, W), (113.7, 114.5, W)),
    "dual_sinusoidal_coarse": ((135.7, 135.7, W), (95.7, 96.5, W)),
}
#: Table III: R0 (mm) -> R_eq (mm), Delta P (Pa); theta_x, theta_z per grade
PAPER_TABLE3 = {
    "radii_mm": (0.5, 0.6, 0.7, 0.8, 0.9, 1.0, 1.1, 1.2, 1.4, 1.6),
    "req_mm": (0.44, 0.54, 0.64, 0.73, 0.83, 0.92, 1.02, 1.11, 1.3, 1.5),
    "delta_p": (330.68, 269.33, 227.34, 199.32, 175.3, 158.15, 142.65, 131.08, 111.92, 97.00),
    "p_c": {"fine": 235.81, "medium": 193.49, "coarse": 209.61},
    "theta_x": {"fine": (122.8, 135.7, 123.7, 151.5, 133.6, 139.3, 142.1, 129.8, 136.2, 126.1),
                "medium": (123.4, 135.2, 142.7, 135.5, 139.5, 129.5, 129.1, 137.4, 135.6, 132.8),
                "coarse": (120.6, 125.6, 136.6, 125.9, 130.8, 140.7, 146.4, 135.2, 128.9, 135.8)},
    "theta_z": {"fine": (124.1, 137.9, 122.7, 150.6, 135.2, 140.7, 143.4, 136.8, 136.7, 126.2),
                "medium": (124.1, 124.3, 138.4, 136.6, 131.7, 129.4, 131.2, 126.6, 137.7, 137.2),
                "coarse": (135.3, 125.0, 139.0, 128.1, 133.5, 126.7, 141.1, 130.4, 141.7, 126.6)},
}
#: Table IV: (R0 mm, placement, over) -> (theta_x, theta_z, state); R_eq 0.64 / 1.3 mm
#: are the Table III droplets of R0 = 0.7 / 1.4 mm
PAPER_TABLE4 = {
    (0.7, "contact", "pit"): (121.7, 122.1, W), (0.7, "contact", "block"): (138.4, 137.9, W),
    (0.7, "dropped", "pit"): (118.7, 119.1, W), (0.7, "dropped", "block"): (113.3, 113.5, W),
    (1.4, "contact", "pit"): (137.9, 138.2, C), (1.4, "contact", "block"): (129.5, 130.4, C),
    (1.4, "dropped", "pit"): (118.8, 118.4, W), (1.4, "dropped", "block"): (113.3, 113.8, W),
}
