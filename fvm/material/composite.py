"""Zone groups: several materials behind one Material, each for its own zones (a layered column
whose layers need materials that differ in more than their per-zone data, fvm.site.column).

``ZoneGroups([(zones_0, material_0), (zones_1, material_1), ...], nz)``: ``zones_i`` are the
indices (into the mesh's zones) that material i serves; together they hold every zone once. Each
call of the contract is split by zone, handed to each material, and its answers put back in zone
order; a per-zone ``initialize`` key that is NaN in all of a group's zones is not passed to it.
State keys are prefixed ``group<i>.``. The optional capabilities (Diagnostics, Timing,
NominalCost) are those every group has: diagnostics a group lacks are NaN for its zones.
"""
from __future__ import annotations

import numpy as np

from .conformance import MaterialBase
from .protocol import Diagnostics, NominalCost, Timing, check_stress


class ZoneGroups(MaterialBase):
    def __init__(self, groups, n_zones: int):
        self.groups = [(np.asarray(z, int), m) for z, m in groups]
        seen = np.sort(np.concatenate([z for z, _ in self.groups]))
        if not np.array_equal(seen, np.arange(n_zones)):
            raise ValueError(f"ZoneGroups: the groups' zones must hold each of the {n_zones} zones once")
        self.nz = n_zones

    def _gather(self, parts, shape=(), fill=0.0):
        out = np.full((self.nz,) + shape, fill)
        for (zones, _), value in zip(self.groups, parts):
            out[zones] = value
        return out

    def initialize(self, stress, **zone_data):
        stress = check_stress(stress, "ZoneGroups.initialize")
        if len(stress) != self.nz:
            raise ValueError(f"ZoneGroups.initialize: stress holds {len(stress)} zones, the groups {self.nz}")
        for zones, m in self.groups:   # a per-zone key none of a group's zones has (all NaN) is not passed
            part = {k: np.asarray(v)[zones] if np.ndim(v) else v for k, v in zone_data.items()}
            m.initialize(stress[zones], **{k: v for k, v in part.items()
                                           if not (np.ndim(v) and np.all(np.isnan(np.asarray(v, float))))})

    def _step(self, strain_rate, dt, spin):
        return self._gather([m.step(strain_rate[z], dt, None if spin is None else spin[z]) for z, m in self.groups],
                            (3, 3))

    def moduli(self):
        parts = [m.moduli() for _, m in self.groups]
        return self._gather([k for k, _ in parts]), self._gather([g for _, g in parts])

    def state(self):
        return {f"group{i}.{k}": v for i, (_, m) in enumerate(self.groups) for k, v in m.state().items()}

    def restore(self, state):
        for i, (_, m) in enumerate(self.groups):
            prefix = f"group{i}."
            m.restore({k[len(prefix):]: v for k, v in state.items() if k.startswith(prefix)})

    def close(self):
        for _, m in self.groups:
            m.close()

    # optional capabilities: present when every group has them (tested with isinstance by the host)
    def __getattr__(self, name):
        need = {"diagnostics": Diagnostics, "timing": Timing, "nominal_step_seconds": NominalCost}.get(name)
        if need is None or name.startswith("__") or not all(isinstance(m, need) for _, m in self.__dict__.get(
                "groups", [(None, None)])):
            raise AttributeError(name)
        return getattr(self, f"_{name}")

    def _diagnostics(self):
        parts = [m.diagnostics() for _, m in self.groups]
        keys = list(dict.fromkeys(k for p in parts for k in p))
        return {k: self._gather([p.get(k, np.nan) for p in parts], fill=np.nan) for k in keys}

    def _timing(self):
        parts = [m.timing() for _, m in self.groups]
        wall = float(sum(p["step_wall"] for p in parts))
        busy = np.concatenate([np.atleast_1d(p["worker_busy"]) for p in parts])
        out = dict(steps=parts[0].get("steps", 0), step_wall=wall, worker_busy=busy,
                   worker_share=busy / wall if wall else busy * 0)
        if all("zone_busy" in p for p in parts):
            out["zone_busy"] = self._gather([p["zone_busy"] for p in parts])
        return out

    def _nominal_step_seconds(self):
        return float(sum(m.nominal_step_seconds() for _, m in self.groups))
