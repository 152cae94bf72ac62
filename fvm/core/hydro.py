"""Undrained pore pressure per zone (no Darcy flow yet): dp = -M alpha d(eps_v).

Pore pressure ``p`` in Pa, positive in compression (water pressure); volumetric strain
tension-positive; total stress = effective stress - alpha p I.
"""
from __future__ import annotations

import numpy as np

WATER_DENSITY = 1000.0   # kg/m3


class Undrained:
    """Biot modulus M (Pa) and Biot coefficient alpha (-) per zone; M = 0 marks dry zones. The host
    updates ``pore_pressure`` in :func:`fvm.core.kernels.total_stress`; ``active = False`` holds it
    (a :class:`fvm.core.protocol.PorePressure`)."""

    def __init__(self, biot_modulus, biot_coefficient=1.0):
        self.biot_modulus = np.atleast_1d(np.asarray(biot_modulus, float))
        self.biot_coefficient = np.atleast_1d(np.asarray(biot_coefficient, float))
        if np.any(self.biot_modulus < 0):
            raise ValueError(f"water: biot_modulus must be >= 0 Pa, got {self.biot_modulus.min()}")
        if np.any((self.biot_coefficient < 0) | (self.biot_coefficient > 1)):
            raise ValueError(f"water: biot_coefficient must be in [0, 1], got {self.biot_coefficient}")
        self.pore_pressure = np.zeros(0)
        self.active = True

    def initialize(self, pore_pressure: np.ndarray):
        n = len(pore_pressure)
        self.pore_pressure = np.array(pore_pressure, float)
        self.biot_modulus = np.broadcast_to(self.biot_modulus, (n,)).copy()
        self.biot_coefficient = np.broadcast_to(self.biot_coefficient, (n,)).copy()

    def update(self, dt: float, gravity, strain_rate) -> bool:
        """Nothing beyond the host's undrained increment: False."""
        return False

    def extra_p_modulus(self) -> np.ndarray:
        """alpha^2 M (Pa), added to K + 4G/3 for the P-wave speed and the time step."""
        return self.biot_coefficient ** 2 * self.biot_modulus


def vertical_stress(elevation, surface, layers, gravity=9.81):
    """Total vertical stress (Pa, compression positive) g * integral of density from ``elevation``
    up to ``surface`` (m). ``layers``: a density (kg/m3) or [(z_bottom, density), ...], each layer
    reaching up to the next one's bottom (the top one to the surface)."""
    z = np.asarray(elevation, float)
    if np.isscalar(layers):
        return gravity * float(layers) * np.maximum(surface - z, 0.0)
    bottoms = np.array([b for b, _ in layers], float)
    rho = np.array([r for _, r in layers], float)
    order = np.argsort(bottoms)
    bottoms, rho = bottoms[order], rho[order]
    tops = np.append(bottoms[1:], surface)
    thickness = np.clip(tops[None, :] - np.maximum(z[..., None], bottoms[None, :]), 0.0, None)
    return gravity * (thickness * rho).sum(-1)


def geostatic(elevation, surface, layers, k0, gravity=9.81, water_table=None, water_density=WATER_DENSITY,
              biot_coefficient=1.0):
    """Geostatic effective stress [nz,3,3] (tension-positive) and pore pressure [nz] (Pa).

    sigma'_v = sigma_v - alpha p, sigma'_h = k0 sigma'_v, pore pressure hydrostatic below
    ``water_table`` (m; None = dry). Densities are saturated below the water table.
    """
    z = np.asarray(elevation, float)
    sigma_v = vertical_stress(z, surface, layers, gravity)
    p = np.zeros_like(z) if water_table is None else water_density * gravity * np.maximum(water_table - z, 0.0)
    sv_eff = sigma_v - biot_coefficient * p
    if np.any(sv_eff < 0):
        raise ValueError("geostatic: negative vertical effective stress (soil density below water density?)")
    stress = np.zeros(z.shape + (3, 3))
    stress[..., 0, 0] = stress[..., 1, 1] = -k0 * sv_eff
    stress[..., 2, 2] = -sv_eff
    return stress, p
