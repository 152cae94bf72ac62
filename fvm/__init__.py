"""Explicit Lagrangian finite-volume host (FLAC3D-like) for multi-scale geomechanics.

Conventions (everywhere inside the code): SI units (Pa, m, s, kg); stress arrays are
tension-positive [.., 3, 3]; strain rate is the symmetric part of the velocity gradient
(extension positive). Compression-positive quantities for people (p', q, axial strain)
come only from :mod:`fvm.material.measures`.

The Python API (README, *Python API*; :mod:`fvm.app.api`): ``fvm.run(config, out, overrides=())``
with a TOML path or a dict of its tables, ``fvm.read(path)`` (results.h5 as a dict of arrays,
docs/results.md) and ``fvm.to_dataframe(results)`` (per-zone histories as a pandas table).
"""
__version__ = "0.1.0"


def run(config, out, overrides=(), base_dir=None, figures=True):
    """Run ``config`` (a TOML path, or a dict of its tables) into the directory ``out`` (returned);
    ``overrides``: ``"table.key=value"`` strings, as ``--set``; ``base_dir``: where a dict's ./ paths
    and ``extends`` start (default the working directory); ``figures=False``: no figures/ (fvm.app.api.run)."""
    from .app import api
    return api.run(config, out, overrides, base_dir, figures)


def read(path) -> dict:
    """results.h5 of a run (the file or its directory) as a dict of arrays (fvm.app.api.read)."""
    from .app import api
    return api.read(path)


def to_dataframe(results: dict):
    """Per-zone histories of ``fvm.read(...)`` as a tidy pandas table (fvm.io.tables.to_dataframe)."""
    from .io import tables
    return tables.to_dataframe(results)
