"""The study code behind the documented results: one module a study, each with its command line,

    OMP_NUM_THREADS=1 .venv/bin/python -m studies.<name> ...      (from the repository root, or installed)

and a smoke run in CI (tests/test_studies_smoke.py). It uses fvm, p2psand, rev_yade and peers, and
nothing of theirs imports it (tests/test_layers.py).

- Element tests of P2PSand: ``cyclic_acceptance``, ``p2psand_acceptance``, ``liquefaction_curve``,
  ``plot_element`` (the curves' figures) (docs/notes/p2psand_measured.md).
- Peers: ``opensees_reference`` (DM04 element paths, docs/opensees-peer.md), ``dm04_column_opensees``
  (the DM04 column, docs/column-peer.md).
- Pore-water flow: ``flow_verification``, ``flow_coupled_stability``, ``flow_column_study`` (docs/flow.md);
  ``compare_runs`` (runs side by side).
- Columns and reproducibility: ``record_comparison`` (docs/records.md), ``reload_sensitivity``,
  ``cpu_sensitivity`` (docs/reproducibility.md).
- The DEM REV: ``rev_cyclic`` (undrained cyclic triaxial), ``rev_engine_check`` (a DEM-step change against
  another tree), ``packing_fingerprint`` (data/reference/packing_fingerprint.json), ``mpi_check`` (the MPI
  backend's scenario, tests/test_rev_pool.py); the DEM column against the paper (docs/column_vs_paper.md):
  ``rev_column_states``, ``rev_critical_state``, ``dem_column_variants``, ``rev_first_unloading``,
  ``dem_hourglass_moduli``.
- ``rows``: the resumable result files of the studies that run job queues; ``options``: the command-line
  options of those that run whole configs.

One-off investigations of earlier issues, whose results are written in the docs, are in scripts/probes/.
"""
