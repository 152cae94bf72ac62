"""The host's plug points besides the material (fvm.material.protocol): pore pressure, damping and
boundary conditions. SI units; stress tension-positive, pore pressure compression-positive (Pa).

Pore pressure (:class:`PorePressure`; ``Model(hydro=...)``, None: dry):

1. ``pore_pressure``, ``biot_modulus`` M (Pa; 0 marks a dry zone) and ``biot_coefficient`` alpha
   (-) are [nz] arrays after ``initialize(pore_pressure)``.
2. ``update(dt, gravity, strain_rate)`` advances ``pore_pressure`` in place over the step ``dt`` (s)
   by what the model adds to the host's undrained increment dp = -M alpha tr(D) dt (e.g. Darcy
   flow); it returns True when it did that increment too (the host then skips it).
3. ``active = False`` holds the pressure (the host's static equilibrium): the host calls neither
   ``update`` nor its undrained increment.
4. ``extra_p_modulus()``: alpha^2 M [nz] (Pa), added to K + 4G/3 for the time step.

Damping (:class:`Damping`; ``Model(damping=...)``, None: none): ``coefficients()`` gives (local
coefficient (-), mass-proportional a0 (1/s), stiffness-proportional a1 (s)); the host applies them
(fvm.core.kernels.advance, total_stress) and shortens dt where a1 > 0.

Boundary conditions (:class:`Condition`; ``Model.add``): ``apply(model)`` registers the condition
once, through the model's boundary methods only (``fix``, ``release``, ``tie_nodes``,
``add_dashpot``, ``add_force``, ``add_history``). A condition with a time history is also a
:class:`ForceHistory` (its forces added at the start of every step) or a :class:`VelocityHistory`
(its velocities imposed after every velocity update).
"""
from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np


@runtime_checkable
class PorePressure(Protocol):
    pore_pressure: np.ndarray
    biot_modulus: np.ndarray
    biot_coefficient: np.ndarray
    active: bool

    def initialize(self, pore_pressure: np.ndarray) -> None: ...

    def update(self, dt: float, gravity: np.ndarray, strain_rate: np.ndarray) -> bool: ...

    def extra_p_modulus(self) -> np.ndarray: ...


@runtime_checkable
class Damping(Protocol):
    def coefficients(self) -> tuple[float, float, float]: ...


@runtime_checkable
class Condition(Protocol):
    def apply(self, model) -> None: ...


@runtime_checkable
class ForceHistory(Protocol):
    def add_force(self, external: np.ndarray, time: float) -> None:
        """Add this step's forces (N) to ``external`` [nn,3] at ``time`` (s), the step's start."""


@runtime_checkable
class VelocityHistory(Protocol):
    def impose(self, v_new: np.ndarray, v_old: np.ndarray, time: float, dt: float) -> None:
        """Set v(t + dt/2) (m/s) of its nodes in ``v_new`` [nn,3]; ``v_old`` is v(t - dt/2), ``time`` t (s)."""


NO_DAMPING = (0.0, 0.0, 0.0)


def damping_coefficients(damping: Damping | None) -> tuple[float, float, float]:
    """(local, a0 in 1/s, a1 in s) of ``damping``; zeros without one."""
    return NO_DAMPING if damping is None else damping.coefficients()
