"""Input/output helpers: crash-safe (atomic) file writing and VTK particle snapshots.

* :mod:`pfsph.io.atomic` -- write files through a temporary file + ``os.replace`` so that
  a reader (or a restarted run) never sees a half-written file.
* :mod:`pfsph.io.vtk` -- VTK XML UnstructuredGrid (``.vtu``) particle snapshots and
  ParaView ``.pvd`` time-series collections.
"""
