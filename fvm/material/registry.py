"""Constitutive engines by name: built-in elasticity plus plug-ins found through the entry-point
group ``geomultiscale.materials`` (so fvm never imports P2PSand or YADE itself).

An engine turns the config's ``[material]`` table into a :class:`~fvm.material.protocol.Material`
(:class:`Engine`); a plug-in names its class in ``pyproject.toml``::

    [project.entry-points."geomultiscale.materials"]
    p2psand = "p2psand.engine:P2PSandEngine"
"""
from __future__ import annotations

from importlib.metadata import entry_points
from typing import Protocol

import numpy as np

from .elastic import ElasticEngine
from .protocol import Material

GROUP = "geomultiscale.materials"


class Engine(Protocol):
    def validate(self, table: dict) -> None:
        """Raise ``ConfigError`` (fvm.material.schema) naming the first bad key of ``table``."""

    def build(self, table: dict, n_zones: int) -> Material:
        """A material for ``n_zones`` zones from a validated table (not yet initialized)."""

    def zone_data(self, table: dict, n_zones: int) -> dict[str, np.ndarray]:
        """Per-zone data from the table for ``Material.initialize`` (protocol rule 1), e.g. the
        initial ``relative_density`` [n_zones]."""

    def conformance_cases(self) -> list:
        """Small cases of the engine's material (`fvm.material.conformance.Case`), on which
        ``tests/test_material_contract.py`` runs every rule's check (a plug-in's own tests:
        ``conformance.check_engine``)."""


class WorkerEntry(Protocol):
    """Optional: an engine whose workers may be started by the same command as the host (e.g.
    every rank of ``mpiexec -n N python -m fvm run``)."""

    def serve_worker(self, table: dict) -> bool:
        """If this process is one of the engine's workers under ``table``, serve the host until it
        closes and return True; else return False at once."""


class CostModel(Protocol):
    """What an engine predicts of a run without doing its work (``python -m fvm estimate``).

    It stands in for the engine's material in the host's start-up (``fvm.site.column.build_model``
    with ``material=``): ``initialize`` takes what the material's would (rule 1) without preparing
    anything, ``moduli`` returns what the material's ``moduli()`` will return after its
    ``initialize`` (so the host computes the run's own macro dt), ``nominal_step_seconds`` what
    the material's ``NominalCost`` will give (the checkpoint schedule), and ``step`` holds the
    initial stress (the host's own cost can be timed). Then ``predict`` gives the engine's side:
    a dict with ``workers``, ``active_workers``, ``revs_per_worker_max``, ``start_s`` (workers
    started, packings loaded), ``preparation_s`` (missing packings prepared), ``seconds_per_step``
    (one macro step of every zone while shaking, wall time), ``seconds_per_step_quiet`` (at rest:
    the equilibrium), ``shaking_factor``, ``checkpoint_s`` (one checkpoint with reload),
    ``cpu`` (CPU seconds of all processes: ``per_step``, ``per_step_quiet``, ``checkpoint``,
    ``start``, ``preparation``), ``dem_steps_per_step``, ``memory_mb`` (``{"worker": MB per
    worker process, "host": MB the host holds for the engine, "host_base": the host's own}``),
    ``zones`` (per-zone rows) and ``notes`` (strings: what is measured, what is a law)."""

    def initialize(self, stress: np.ndarray, **zone_data) -> None: ...

    def step(self, strain_rate: np.ndarray, dt: float, spin: np.ndarray | None = None) -> np.ndarray: ...

    def moduli(self) -> tuple[np.ndarray, np.ndarray]: ...

    def nominal_step_seconds(self) -> float: ...

    def predict(self, dt: float) -> dict: ...


class CostEstimate(Protocol):
    """Optional: an engine with a cost law (``python -m fvm estimate CONFIG --cores K``)."""

    def cost_model(self, table: dict, n_zones: int, cores: int) -> CostModel:
        """The run's cost on ``cores`` cores (raise ``ConfigError`` naming a key that cannot be
        served on them, ValueError naming ``cores``)."""


def cost_model_of(engine, table: dict, n_zones: int, cores: int) -> CostModel | None:
    """``engine.cost_model(table, n_zones, cores)`` where the engine has one (`CostEstimate`), else None."""
    make = getattr(engine, "cost_model", None)
    return None if make is None else make(table, n_zones, cores)


def serve_worker(engine, table: dict) -> bool:
    """``engine.serve_worker(table)`` where the engine has it (`WorkerEntry`), else False."""
    serve = getattr(engine, "serve_worker", None)
    return bool(serve is not None and serve(table))


def conformance_cases_of(engine) -> list:
    """The engine's conformance cases (its ``conformance_cases()``; none where it has none)."""
    make = getattr(engine, "conformance_cases", None)
    return [] if make is None else list(make())


def reference_of(engine) -> list[dict]:
    """The engine's [material] keys for docs/config.md (its optional ``reference()``): dicts with
    ``key``, ``kind``, ``unit``, ``default``, ``range``, ``doc`` and ``per_zone`` (one material for
    layers that differ in it: one of the engine's ``zone_keys``)."""
    make = getattr(engine, "reference", None)
    rows = [] if make is None else list(make())
    zone = set(zone_keys_of(engine))
    return [{"unit": "", "default": "", "range": "", "kind": "", **r, "per_zone": r["key"] in zone} for r in rows]


def caveats_of(engine, table: dict) -> list[str]:
    """What a reader of an engine's results should know of this [material] table (the engine's
    optional ``caveats(table)``: e.g. the DEM REVs' size against the paper's), for summary.html."""
    make = getattr(engine, "caveats", None)
    return [] if make is None else list(make(table))


def zone_keys_of(engine) -> tuple:
    """The [material] keys an engine takes per zone through ``zone_data`` (its optional
    ``zone_keys``; e.g. ``relative_density``): layers that differ only in them share one material."""
    return tuple(getattr(engine, "zone_keys", ()))


def available_engines() -> dict[str, Engine]:
    engines = {"elastic": ElasticEngine()}
    for ep in entry_points(group=GROUP):
        engines.setdefault(ep.name, _Lazy(ep))
    return engines


class _Lazy:
    """Loads a plug-in engine only when it is used."""

    def __init__(self, ep):
        self.ep, self._engine = ep, None

    def _load(self) -> Engine:
        if self._engine is None:
            self._engine = self.ep.load()()
        return self._engine

    def validate(self, table):
        return self._load().validate(table)

    def build(self, table, n_zones):
        return self._load().build(table, n_zones)

    def zone_data(self, table, n_zones):
        return self._load().zone_data(table, n_zones)

    def serve_worker(self, table):
        return serve_worker(self._load(), table)

    def conformance_cases(self):
        return conformance_cases_of(self._load())

    @property
    def zone_keys(self):
        return zone_keys_of(self._load())

    def caveats(self, table):
        return caveats_of(self._load(), table)

    def reference(self):
        return [{k: v for k, v in r.items() if k != "per_zone"} for r in reference_of(self._load())]

    @property
    def cost_model(self):   # present only where the plug-in has one (cost_model_of tests for it)
        make = getattr(self._load(), "cost_model", None)
        if make is None:
            raise AttributeError("cost_model")
        return make
