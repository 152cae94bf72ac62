"""Config schema helpers (public): a TOML table read key by key, with errors naming key and value.

``Table(data, "material").get("void_ratio", float, 0.7, *positive)`` returns the value or the
default and raises ``ConfigError: [material] void_ratio = -1.0: must be > 0``; ``finish()``
rejects keys nobody read. Engines (``fvm.material.registry``) validate their ``[material]``
table with it; ``fvm.spec.config`` reads every other table (the site's plausible ranges:
``fvm.spec.ranges``).
"""
from __future__ import annotations

import numpy as np


class ConfigError(ValueError):
    pass


MISSING = object()   # a required key: ``get`` raises when it is absent


class Table:
    def __init__(self, data: dict, name: str):
        if not isinstance(data, dict):
            raise ConfigError(f"[{name}] must be a table, got {data!r}")
        self.data, self.name, self.used = data, name, set()

    def get(self, key, kind, default=MISSING, check=None, why="", need=""):
        """``need``: what a missing required key is, and why it is needed (its unit first), e.g.
        ``kg/m3; needed with base = "compliant"``."""
        self.used.add(key)
        if key not in self.data:
            if default is MISSING:
                raise ConfigError(f"[{self.name}] {key} is missing" + (f" ({need})" if need else ""))
            return default
        value = self.data[key]
        if kind is float and isinstance(value, int) and not isinstance(value, bool):
            value = float(value)
        if kind is not None and not isinstance(value, kind) or isinstance(value, bool) and kind is not bool:
            raise ConfigError(f"[{self.name}] {key} = {value!r}: must be {_kind_name(kind)}")
        if check is not None and not check(value):
            raise ConfigError(f"[{self.name}] {key} = {value!r}: {why}")
        return value

    def choice(self, key, options, default=MISSING, need=""):
        return self.get(key, str, default, lambda v: v in options, f"must be one of {', '.join(options)}", need)

    def sub(self, key) -> "Table":
        self.used.add(key)
        name = key if self.name == "config" else f"{self.name}.{key}"
        return Table(self.data.get(key, {}), name)

    def allow(self, *keys) -> None:
        """Mark ``keys`` as known (checked elsewhere)."""
        self.used.update(keys)

    def finish(self):
        unknown = sorted(set(self.data) - self.used)
        if unknown:
            raise ConfigError(f"[{self.name}] unknown key {unknown[0]!r} (known: {', '.join(sorted(self.used))})")


def _kind_name(kind):
    return {float: "a number", int: "an integer", str: "a string", bool: "true or false",
            list: "a list", dict: "a table"}.get(kind, str(kind))


# checks: pass as ``*positive`` after the default
positive = (lambda v: v > 0, "must be > 0")
non_negative = (lambda v: v >= 0, "must be >= 0")
fraction = (lambda v: 0 <= v <= 1, "must be in [0, 1]")


def plausible(low, high, unit):
    """A check for a physical input: inside [low, high] (in ``unit``), else an error saying so."""
    return (lambda v: low <= v <= high, f"outside the plausible range [{low:g}, {high:g}] {unit}")


def validate_density(t: Table, keys=("relative_density", "void_ratio")) -> None:
    """Exactly one of ``keys`` in the [material] table ``t``, in range."""
    given = [k for k in keys if k in t.data]
    if len(given) != 1:
        raise ConfigError(f"[material] give exactly one of {', '.join(keys)} (got {given or 'none'})")
    if "relative_density" in t.data:
        t.get("relative_density", float, check=lambda v: 0.0 <= v <= 1.0, why="must be in [0, 1]")
    if "void_ratio" in t.data:
        t.get("void_ratio", float, check=lambda v: v > 0, why="must be > 0")


def density_zone_data(table: dict, n_zones: int, keys=("relative_density", "void_ratio")) -> dict:
    """The initial density of a validated [material] table as zone data (rule 1 of
    ``fvm.material.protocol``): ``{key: array [n_zones]}`` for the one of ``keys`` it gives."""
    return {k: np.full(n_zones, float(table[k])) for k in keys if k in table}
