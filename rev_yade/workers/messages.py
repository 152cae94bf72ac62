"""What the pool and its workers say to each other: one dataclass per request, one reply type.

The first message a worker gets is :class:`Configure`; every later request gets one
:class:`Reply`. Messages travel as pickles (pipes, MPI) or as objects (inline). Zones are the
host's zone indices; arrays are float64, stress tension-positive (Pa), rates 1/s.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

# The per-zone arrays of a Step reply (DIAG_KEYS) and of a Microstructure reply (MICRO_KEYS: Rev.microstructure,
# docs/microstructure.md).
DIAG_KEYS = ("stress", "stress_contact", "stress_boundary", "stress_inertial", "porosity",
             "coordination", "kinetic_energy", "inertial_number", "n_sub", "volume", "time")
MICRO_KEYS = ("coordination_mechanical", "rattler_fraction", "fabric", "fabric_anisotropy", "fabric_weighted",
              "fabric_weighted_anisotropy", "sliding_fraction", "rolling_fraction", "normal_force_mean",
              "normal_force_p90", "energy_elastic", "work_input", "dissipation_friction", "dissipation_rolling",
              "dissipation_damping")


@dataclass(frozen=True)
class Configure:
    """The REV configuration (``RevConfig.to_dict()``); no reply."""
    config: dict


@dataclass(frozen=True)
class ZoneStart:
    zone: int
    stress: np.ndarray     # [3, 3] goal stress of the packing (Pa)
    void_ratio: float
    seed: int


@dataclass(frozen=True)
class Initialize:
    """Prepare or load each zone's packing -> dict(meta list, K, G [k], measures [k, ...])."""
    zones: list[ZoneStart]


@dataclass(frozen=True)
class ZoneRequest:
    """A request about the REVs of ``zones`` (in the order of the reply's rows)."""
    zones: list[int]


@dataclass(frozen=True)
class Step(ZoneRequest):
    """Advance each REV by ``dt`` (s) under its velocity gradient [k, 3, 3] (1/s) -> dict(measures
    [k, ...], seconds [k] of wall time per REV)."""
    velocity_gradient: np.ndarray
    dt: float


@dataclass(frozen=True)
class Probe(ZoneRequest):
    """Tangent responses [k, 3, 3] (Pa per unit strain) along ``direction`` [3, 3], see
    ``Rev.probe``; the REVs are left as they were."""
    direction: np.ndarray
    strain: float
    relax: int
    one_sided: bool


@dataclass(frozen=True)
class Microstructure(ZoneRequest):
    """The REVs' contact-network measures and energy budget (``Rev.microstructure``) -> dict of
    arrays [k, ...]; with ``start`` each REV's energy budget is (re)started first (``Rev.track_energy``)."""
    start: bool = False


@dataclass(frozen=True)
class Snapshot(ZoneRequest):
    """Write each REV's scene and VTU under ``directory`` at ``time`` (s) -> list of dicts
    (``rev_yade.snapshot.write``)."""
    directory: str = "."
    time: float = 0.0


@dataclass(frozen=True)
class SaveState(ZoneRequest):
    """-> list of scene bytes, one per zone."""


@dataclass(frozen=True)
class RestoreState(ZoneRequest):
    """Load scene bytes into the zones' REVs -> dict(K, G [k], tracked [k]: energy budget on)."""
    blobs: list[bytes]


@dataclass(frozen=True)
class Close:
    """Last request: -> True, then the worker stops serving."""


@dataclass(frozen=True)
class Reply:
    ok: bool
    value: object = None
    error: str = ""          # the worker's traceback when not ok
