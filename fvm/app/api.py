"""The Python API (README, *Python API*): ``fvm.run``, ``fvm.read``, ``fvm.to_dataframe``.

``run(config, out, overrides=())`` runs a config given as a TOML file or as a dict of its tables
(the TOML's data: ``{"run": {...}, "mesh": {...}, "layer": [{...}, ...], ...}``), with the same
validation, outputs and checkpoints as ``python -m fvm run`` (the dict's text is kept as the run's
config.toml, so ``python -m fvm resume`` continues it). A dict's ``extends`` and its ``./`` paths
are relative to ``base_dir`` (default: the working directory).
"""
from __future__ import annotations

import copy
from pathlib import Path

from ..io.results import read as read_file
from ..io.tables import to_dataframe
from ..spec import config as cfgmod
from ..spec import sources
from .run import run as run_file

__all__ = ["load", "read", "run", "to_dataframe"]


def load(config, overrides=(), base_dir=None) -> cfgmod.RunConfig:
    """A validated ``RunConfig`` from a TOML path, a dict of tables or a ``RunConfig`` (returned as it is)."""
    if isinstance(config, cfgmod.RunConfig):
        return config
    if isinstance(config, (str, Path)):
        return cfgmod.load(config, base_dir=base_dir, overrides=overrides)
    if not isinstance(config, dict):
        raise cfgmod.ConfigError(f"config: a TOML path, a dict of tables or a RunConfig, got {type(config).__name__}")
    base = Path.cwd() if base_dir is None else Path(base_dir)
    data = copy.deepcopy(config)
    parent = data.pop(sources.EXTENDS, None)
    if parent is not None:
        data = sources.merge(sources.read(base / parent)[0], data)
    for item in overrides:
        sources.set_key(data, *sources.parse_override(item))
    text = "# a dict given to fvm.run" + (f" with --set {' '.join(overrides)}" if overrides else "") + "\n"
    return cfgmod.parse(data, base_dir=base, text=text + sources.dumps(data))


def run(config, out, overrides=(), base_dir=None, figures: bool = True) -> Path:
    """Run ``config`` (a TOML path, or a dict of its tables) into the directory ``out``; returns it.
    ``overrides``: ``"table.key=value"`` strings, as ``--set``; ``figures=False`` skips figures/
    (``python -m fvm plot DIR`` draws them later)."""
    if isinstance(config, (str, Path)) and base_dir is None:
        return run_file(config, out, overrides=overrides, figures=figures)
    return run_file(load(config, overrides, base_dir), out, figures=figures)


def read(path) -> dict:
    """A run's results.h5 (``path``: the file or its run directory) as a dict of numpy arrays keyed by
    dataset path (``"zones/mean_effective_stress"``; docs/results.md), and ``"attrs"`` (the file's
    attributes: ``config``, ``motion``, ``record_time_offset``, ...)."""
    path = Path(path)
    return read_file(path / "results.h5" if path.is_dir() else path)
