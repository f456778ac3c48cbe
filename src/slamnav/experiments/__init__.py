"""Many runs (layer 5): seeds x parameters on a local pool or a Dask cluster.

- :mod:`.sweep` plans a sweep (validating every combination first), runs it resumably
  and rebuilds ``runs.csv`` from the per-run files.
- :mod:`.engines` the serial, local-pool and Dask engines behind one interface.
- :mod:`.runners` one pure function per run kind (``slam``, ``navigate``, ``mission``).
- :mod:`.consistency` average NEES/NIS over runs against the chi-square band.
- :mod:`.summary` tables grouped by each swept parameter.

Nothing is imported here, so ``import slamnav.experiments`` stays cheap.
"""
