"""Damping for the explicit scheme: local (Cundall) for static equilibrium, Rayleigh for dynamics
(each a :class:`fvm.core.protocol.Damping`: ``coefficients()``)."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass
class LocalDamping:
    """Force opposing the velocity with magnitude ``coefficient`` * |unbalanced force|, per DOF
    (applied in :func:`fvm.core.kernels.advance`)."""
    coefficient: float = 0.8

    def __post_init__(self):
        if not 0.0 <= self.coefficient < 1.0:
            raise ValueError(f"damping: local coefficient must be in [0, 1), got {self.coefficient}")

    def coefficients(self) -> tuple[float, float, float]:
        """(local coefficient, a0 = 0, a1 = 0)."""
        return self.coefficient, 0.0, 0.0


@dataclass
class RayleighDamping:
    """Rayleigh damping C = a0 M + a1 K with critical-damping ratio ``ratio`` (-) at ``frequency``
    (Hz), the minimum of the damping curve: a0 = ratio * omega, a1 = ratio / omega.

    The mass term acts on nodes; the stiffness term is a viscous stress a1 (K tr(D) I + 2 G dev D)
    added to the zone stress; the host shortens the time step to keep it stable.
    """
    ratio: float
    frequency: float

    def __post_init__(self):
        if not 0.0 <= self.ratio < 1.0:
            raise ValueError(f"damping: Rayleigh ratio must be in [0, 1), got {self.ratio}")
        if not self.frequency > 0:
            raise ValueError(f"damping: Rayleigh frequency must be > 0 Hz, got {self.frequency}")

    @property
    def mass_coefficient(self) -> float:
        return self.ratio * 2 * np.pi * self.frequency

    @property
    def stiffness_coefficient(self) -> float:
        return self.ratio / (2 * np.pi * self.frequency)

    def coefficients(self) -> tuple[float, float, float]:
        """(local = 0, mass-proportional a0 in 1/s, stiffness-proportional a1 in s)."""
        return 0.0, self.mass_coefficient, self.stiffness_coefficient
