"""Isotropic linear (hypo)elasticity: the verification engine ``elastic`` (built in)."""
from __future__ import annotations

import numba as nb
import numpy as np

from .conformance import Case, MaterialBase
from .measures import isotropic
from .protocol import check_stress
from .schema import ConfigError, Table


class LinearElastic(MaterialBase):
    """Bulk modulus K and shear modulus G in Pa, scalars or per-zone arrays.

    The stress rate is objective (Jaumann) when a spin is given.
    """

    def __init__(self, bulk_modulus, shear_modulus):
        self.bulk_modulus = np.asarray(bulk_modulus, dtype=float)
        self.shear_modulus = np.asarray(shear_modulus, dtype=float)
        if np.any(self.bulk_modulus <= 0) or np.any(self.shear_modulus <= 0):
            raise ValueError(
                f"LinearElastic: bulk_modulus and shear_modulus must be > 0 Pa, "
                f"got {self.bulk_modulus.min()} and {self.shear_modulus.min()}")
        self.stress = np.zeros((0, 3, 3))

    @classmethod
    def from_young(cls, young, poisson):
        young, poisson = np.asarray(young, float), np.asarray(poisson, float)
        if np.any(poisson <= -1) or np.any(poisson >= 0.5):
            raise ValueError(f"LinearElastic: poisson must be in (-1, 0.5), got {poisson}")
        return cls(young / (3 * (1 - 2 * poisson)), young / (2 * (1 + poisson)))

    def initialize(self, stress: np.ndarray, **zone_data) -> None:
        self.stress = np.array(check_stress(stress, "LinearElastic.initialize"), copy=True)
        nz = len(self.stress)
        self._K = np.broadcast_to(self.bulk_modulus, (nz,)).astype(float)
        self._G = np.broadcast_to(self.shear_modulus, (nz,)).astype(float)

    @property
    def nz(self) -> int:
        return len(self.stress)

    def _step(self, strain_rate, dt, spin):
        elastic_update(self.stress, strain_rate, np.zeros_like(strain_rate) if spin is None else spin,
                       self._K, self._G, dt)
        return self.stress.copy()

    def moduli(self):
        return self._K.copy(), self._G.copy()

    def state(self):
        return {"stress": self.stress.copy()}

    def restore(self, state):
        stress = np.array(state["stress"], dtype=float, copy=True)
        if stress.shape != self.stress.shape:
            raise ValueError(f"LinearElastic.restore: state stress has shape {stress.shape}, "
                             f"the material {self.stress.shape}")
        self.stress = stress

    def close(self):
        pass


@nb.njit(cache=True, fastmath=True, error_model="numpy")
def elastic_update(stress, D, W, bulk, shear, dt):
    """In place: stress += dt (W s - s W) + dt (K tr(D) I + 2 G dev D) (Jaumann, Pa)."""
    nz = stress.shape[0]
    s = np.empty((3, 3))
    for z in range(nz):
        for i in range(3):
            for j in range(3):
                s[i, j] = stress[z, i, j]
        tr = D[z, 0, 0] + D[z, 1, 1] + D[z, 2, 2]
        lam = (bulk[z] - 2.0 * shear[z] / 3.0) * tr
        for i in range(3):
            for j in range(3):
                rot = 0.0
                for k in range(3):
                    rot += W[z, i, k] * s[k, j] - s[i, k] * W[z, k, j]
                inc = 2.0 * shear[z] * D[z, i, j] + (lam if i == j else 0.0)
                stress[z, i, j] = s[i, j] + dt * (rot + inc)


class ElasticEngine:
    """[material] shear_modulus (Pa) and poisson (-), or shear_modulus and bulk_modulus (Pa)."""

    def validate(self, table):
        t = Table(table, "material")
        t.get("shear_modulus", float, check=lambda v: v > 0, why="must be > 0 Pa")
        if "bulk_modulus" in table:
            t.get("bulk_modulus", float, check=lambda v: v > 0, why="must be > 0 Pa")
        else:
            t.get("poisson", float, 0.3, lambda v: -1 < v < 0.5, "must be in (-1, 0.5)")
        t.finish()
        if "bulk_modulus" in table and "poisson" in table:
            raise ConfigError("[material] give poisson or bulk_modulus, not both")

    def build(self, table, n_zones):
        G = float(table["shear_modulus"])
        if "bulk_modulus" in table:
            return LinearElastic(float(table["bulk_modulus"]), G)
        nu = float(table.get("poisson", 0.3))
        return LinearElastic(2 * G * (1 + nu) / (3 * (1 - 2 * nu)), G)

    def zone_data(self, table, n_zones) -> dict:
        return {}

    def conformance_cases(self) -> list[Case]:
        """Two zones at 100 kPa isotropic, E = 50 MPa, nu = 0.3 (fvm.material.conformance)."""
        return [Case("elastic", lambda: LinearElastic.from_young(50e6, 0.3), isotropic(100e3, 2))]

    def reference(self) -> list[dict]:
        """The [material] keys (docs/config.md)."""
        return [dict(key="shear_modulus", kind="number", unit="Pa", default="required", range="> 0",
                     doc="shear modulus G"),
                dict(key="poisson", kind="number", default="0.3", range="(-1, 0.5)", doc="Poisson's ratio (gives K); "
                     "excludes bulk_modulus"),
                dict(key="bulk_modulus", kind="number", unit="Pa", default="from poisson", range="> 0",
                     doc="bulk modulus K; excludes poisson")]

    def caveats(self, table) -> list[str]:
        return ["linear elasticity (verification engine): no plasticity, no pore-pressure build-up but the "
                "undrained elastic response"]
