"""Config adapter: the ``p2psand`` and ``dm04`` engines of ``fvm`` runs (entry points in pyproject).

``[material]`` keys: ``relative_density`` (0..1, P2PSand) or ``void_ratio`` (DM04 or P2PSand),
``substep_strain`` (-), and a ``[material.parameters]`` table overriding model constants by
field name (e.g. ``h0 = 1.1``; SI units, p_atm in Pa).
"""
from __future__ import annotations

import dataclasses

import numpy as np

from fvm.material.conformance import Case
from fvm.material.measures import isotropic
from fvm.material.schema import ConfigError, Table, density_zone_data, validate_density

from .model import DM04, SUBSTEP_STRAIN, P2PSand
from .params import TOYOURA, TOYOURA_DM04


class _Engine:
    model_class = P2PSand
    defaults = TOYOURA
    density_keys = ("relative_density", "void_ratio")
    case_density = ("relative_density", 0.6)   # the conformance case's initial density

    @property
    def zone_keys(self):   # per zone through zone_data: layers may differ in them and share one material
        return self.density_keys

    def validate(self, table):
        t = Table(table, "material")
        validate_density(t, self.density_keys)
        t.get("substep_strain", float, SUBSTEP_STRAIN, lambda v: v > 0, "must be > 0")
        overrides = t.get("parameters", dict, {})
        names = {f.name for f in dataclasses.fields(self.defaults)}
        for key, value in overrides.items():
            if key not in names:
                raise ConfigError(f"[material.parameters] unknown parameter {key!r} (known: {', '.join(sorted(names))})")
        t.finish()
        try:
            self.defaults.replace(**overrides)
        except ValueError as exc:
            raise ConfigError(f"[material.parameters] {exc}") from None

    def build(self, table, n_zones):
        params = self.defaults.replace(**table.get("parameters", {}))
        return self.model_class(params, substep_strain=table.get("substep_strain", SUBSTEP_STRAIN))

    def zone_data(self, table, n_zones):
        return density_zone_data(table, n_zones, self.density_keys)

    def conformance_cases(self):
        """Two zones at 100 kPa isotropic, Toyoura constants (fvm.material.conformance)."""
        key, value = self.case_density
        return [Case(self.model_class.__name__.lower(), self.model_class, isotropic(100e3, 2),
                     {key: np.full(2, value)})]

    def reference(self):
        """The [material] keys (docs/config.md); ``parameters.<name>`` for every model constant."""
        rows = [dict(key=k, kind="number", default="one of them required", range=r, doc=d) for k, r, d in (
            ("relative_density", "[0, 1]", "initial relative density Dr (P2PSand; e from the model's e_min, e_max)"),
            ("void_ratio", "> 0", "initial void ratio e0; excludes relative_density")) if k in self.density_keys]
        rows.append(dict(key="substep_strain", kind="number", default=f"{SUBSTEP_STRAIN:g}", range="> 0",
                         doc="largest strain increment norm of one kernel sub-step"))
        rows += [dict(key=f"parameters.{f.name}", kind="number", unit="Pa" if f.name.startswith("p_") else "",
                      default=repr(getattr(self.defaults, f.name)), range="checked by the model",
                      doc=f"model constant (Toyoura default; {self.model_class.__name__}, docs/p2psand.md)")
                 for f in dataclasses.fields(self.defaults)]
        return rows

    def caveats(self, table):
        """For summary.html: which constants, and where the choices the paper leaves open are written."""
        changed = sorted(table.get("parameters", {}))
        return [f"{self.model_class.__name__} with the Toyoura constants (the paper's Table 1)"
                + (f", {', '.join(changed)} changed" if changed else "")
                + "; the choices where the paper is silent are in docs/p2psand.md"]


class P2PSandEngine(_Engine):
    pass


class DM04Engine(_Engine):
    model_class = DM04
    defaults = TOYOURA_DM04
    density_keys = ("void_ratio",)
    case_density = ("void_ratio", 0.8)
