"""Export of PF-SPH droplet set-ups to LAMMPS (mainline SPH package styles) and a
small runner for the exported decks.

The LAMMPS deck is a *cost anchor*, not pfsph's model: LAMMPS' ``sph/taitwater/morris``
uses the Lucy kernel and the Tait EOS with gamma = 7, while pfsph defaults to the
Wendland C2 kernel and gamma = 3 (SPEC.md §1).  The PF-SPH pair force itself is the
same (tabulated with ``pair_style table``).

* :mod:`pfsph.lammps.deck` writes the data file, the pair-force table and the input
  script.
* :mod:`pfsph.lammps.runner` finds the ``lmp``/``mpirun`` executables of the PyPI
  ``lammps`` and ``mpich`` wheels and runs a deck, parsing LAMMPS' loop timing.
"""
from pfsph.lammps.deck import (
    PairTableKeywords,
    write_data_file,
    write_input_script,
    write_pair_table,
)
from pfsph.lammps.runner import (
    LammpsInstall,
    LammpsNotAvailable,
    LammpsRun,
    find_lammps,
    run_deck,
)

__all__ = [
    "PairTableKeywords",
    "write_data_file",
    "write_input_script",
    "write_pair_table",
    "LammpsInstall",
    "LammpsNotAvailable",
    "LammpsRun",
    "find_lammps",
    "run_deck",
]
