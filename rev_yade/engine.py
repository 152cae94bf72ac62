"""Config adapter: the ``rev_yade`` engine of ``fvm`` runs (entry point in pyproject).

``[material]`` keys: ``relative_density`` or ``void_ratio`` (each REV is prepared at its own
zone's initial stress and this density), ``e_min`` / ``e_max`` (the void-ratio limits that turn
``relative_density`` into e = e_max - Dr (e_max - e_min); default Toyoura's 0.6 / 1.0, see
docs/rev_yade.md for the REVs' own limits), ``workers`` (default: one per core), ``backend``
('local' or 'mpi'), ``timeout`` (s, per macro step), and any :class:`rev_yade.RevConfig` field
(``n_particles``, ``model``, ``scale``, ``damping``, ``boundary``, ``seed``, ...).
"""
from __future__ import annotations

import dataclasses

from fvm.engines import WithDensity, validate_density
from fvm.measures import void_ratio

from .config import RevConfig

POOL_KEYS = {"workers": int, "backend": str, "timeout": float}
DENSITY_KEYS = ("relative_density", "void_ratio")
LIMIT_KEYS = {"e_min": 0.6, "e_max": 1.0}   # Toyoura (design.md), used with relative_density


class RevEngine:
    def validate(self, table):
        from fvm.config import ConfigError, _Table

        t = _Table(table, "material")
        validate_density(t, DENSITY_KEYS)
        t.get("workers", int, 0, lambda v: v >= 1, "must be >= 1")
        t.choice("backend", ("local", "mpi"), "local")
        t.get("timeout", float, 600.0, lambda v: v > 0, "must be > 0 s")
        e_min = t.get("e_min", float, LIMIT_KEYS["e_min"], lambda v: v > 0, "must be > 0")
        t.get("e_max", float, LIMIT_KEYS["e_max"], lambda v: v > e_min, f"must be > e_min = {e_min}")
        if "void_ratio" in table and set(LIMIT_KEYS) & set(table):
            raise ConfigError("[material] e_min / e_max apply to relative_density only, not to void_ratio")
        fields = {f.name: f for f in dataclasses.fields(RevConfig)}
        for key in set(table) - set(DENSITY_KEYS) - set(POOL_KEYS) - set(LIMIT_KEYS):
            if key not in fields:
                raise ConfigError(f"[material] unknown key {key!r} for rev_yade "
                                  f"(known: {', '.join(sorted(set(fields) | set(POOL_KEYS) | set(DENSITY_KEYS) | set(LIMIT_KEYS)))})")
            t.used.add(key)
        t.finish()
        try:
            self._rev_config(table)
        except (TypeError, ValueError) as exc:
            raise ConfigError(f"[material] {exc}") from None

    @staticmethod
    def _rev_config(table):
        defaults = {"n_particles": 300, "model": 1}
        fields = {f.name for f in dataclasses.fields(RevConfig)}
        return RevConfig(**{**defaults, **{k: v for k, v in table.items() if k in fields}})

    def build(self, table, n_zones):
        from .pool import Pool

        pool = Pool(self._rev_config(table), n_workers=table.get("workers"), backend=table.get("backend", "local"),
                    timeout=table.get("timeout", 600.0))
        return _ConfiguredPool(pool, {"void_ratio": initial_void_ratio(table)}, ("void_ratio",))


def initial_void_ratio(table) -> float:
    """The REVs' void ratio from a [material] table: void_ratio, or e_max - Dr (e_max - e_min)."""
    if "void_ratio" in table:
        return float(table["void_ratio"])
    lim = {k: float(table.get(k, v)) for k, v in LIMIT_KEYS.items()}
    return float(void_ratio(float(table["relative_density"]), **lim))


class _ConfiguredPool(WithDensity):
    """The pool with its density from the config; diagnostics reduced to per-zone scalars."""

    def diagnostics(self):
        d = self.model.diagnostics()
        return {k: d[k] for k in ("inertial_number", "porosity", "coordination", "kinetic_energy", "n_sub") if k in d}

    def __getattr__(self, name):
        return getattr(self.model, name)
