"""pfsph: pairwise-force SPH for droplets on smooth and rough surfaces.

Implements the model of Shigorina, Kordilla & Tartakovsky, Phys. Rev. E 96, 033115
(2017); equation numbers in docstrings are the paper's.
"""
__version__ = "0.1.0"
