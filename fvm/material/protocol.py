"""The Material contract: what every constitutive engine implements, as rules for implementers.

Arrays are batched over the ``nz`` zones of the mesh, float64, SI units. Stress is *effective*
stress, tension-positive (Pa); strain rate is the symmetric part of the velocity gradient (1/s,
extension positive), spin its antisymmetric part (1/s). The host adds the pore pressure.

Rules (``fvm.material.conformance`` has one check per rule, run by ``tests/test_material_contract.py``
on every registered engine's cases; an engine deriving from ``conformance.MaterialBase`` gets
rules 3 and 4 from its ``step``):

1. ``initialize(stress, **zone_data)`` takes the initial effective stress ``[nz, 3, 3]``
   (symmetric) and fixes ``nz`` for the life of the material. ``zone_data`` holds per-zone
   arrays ``[nz]``: the host always passes ``depth`` (m below the surface) and ``elevation``
   (m), and the engine's ``zone_data(table, nz)`` (``fvm.material.registry``) adds its own
   keys from the config (``relative_density``, ``void_ratio``). A material ignores keys it does not use and
   raises ``ValueError`` naming a key it needs that is missing or out of range.
2. ``step(strain_rate, dt, spin=None)`` integrates from the committed state over ``dt`` seconds
   and commits the end state: there is no revert (a DEM scene cannot undo a step), and a
   material keeps no state outside what ``state()`` returns.
3. ``dt`` is finite and > 0. ``dt = 0`` is not a step and is rejected like a negative or NaN
   ``dt``: ``ValueError`` naming ``dt``. To read the state without advancing, use ``moduli()``
   or ``state()``.
4. ``strain_rate`` and ``spin`` are ``[nz, 3, 3]``; ``spin = None`` means no rotation. Any other
   shape raises ``ValueError`` naming the argument and the shape.
5. ``step`` returns the end-of-step effective stress ``[nz, 3, 3]`` as a fresh array: the caller
   may keep or change it without touching the material.
6. ``moduli()`` returns fresh ``(bulk, shear)`` arrays ``[nz]`` (Pa, > 0): the current elastic
   moduli (an upper bound where they are not defined), for the host's time step and damping.
   Valid after ``initialize``, ``step`` and ``restore``.
7. ``state()`` returns copies (``dict[str, ndarray]``) of everything a continued run needs;
   ``restore(state)`` continues from it (a state of the same engine with the same ``nz``, else
   ``ValueError``). Restoring is deterministic: the same state gives the same next steps, bit
   for bit; the continuation equals the unbroken run exactly for in-process engines and within
   the reload round-off for DEM scenes (``fvm.app.checkpoint`` reloads on a fixed schedule).
8. ``close()`` releases workers and files; it may be called more than once.
9. Bad inputs raise ``ValueError`` naming the field and the value; a failure of the engine
   itself (a dead worker) raises a ``RuntimeError`` subclass naming the zones concerned.
10. A failure that loses state the engine can rebuild (a worker that died or hung and can be
   restarted) raises :class:`MaterialLost`, after which ``restore(state)`` of any earlier
   ``state()`` continues as rule 7 says (the engine restarts what it lost there). The host may
   then rewind to its last checkpoint (``fvm.app.run``); other failures end the run.

Optional capabilities are separate protocols, tested with ``isinstance``: :class:`Diagnostics`
(per-zone arrays the host records in results.h5), :class:`Microstructure` (more of them, on
request: ``[output] microstructure``), :class:`Snapshots` (files of a zone's inner state at chosen
times: ``[output] snapshots``), :class:`Probe` (a tangent response), :class:`Timing` (where the
wall time goes), :class:`NominalCost` (a deterministic cost per step for the checkpoint schedule)
and :class:`Provenance` (what each zone's initial state came from).
"""
from __future__ import annotations

import math
from typing import Protocol, runtime_checkable

import numpy as np

HOST_ZONE_DATA = ("depth", "elevation")   # rule 1: what the host passes to every initialize


class MaterialLost(RuntimeError):
    """Rule 10: the engine lost state it can rebuild; ``restore`` an earlier ``state()`` to go on."""


@runtime_checkable
class Material(Protocol):
    def initialize(self, stress: np.ndarray, **zone_data) -> None: ...
    def step(self, strain_rate: np.ndarray, dt: float, spin: np.ndarray | None = None) -> np.ndarray: ...
    def moduli(self) -> tuple[np.ndarray, np.ndarray]: ...
    def state(self) -> dict[str, np.ndarray]: ...
    def restore(self, state: dict[str, np.ndarray]) -> None: ...
    def close(self) -> None: ...


@runtime_checkable
class Diagnostics(Protocol):
    def diagnostics(self) -> dict[str, np.ndarray]:
        """Per-zone arrays ``[nz]`` or ``[nz, ...]`` (e.g. a tensor ``[nz, 3, 3]``) of the last step
        (fresh arrays), recorded as ``zones/<name>``; the same names and shapes at every call."""


@runtime_checkable
class Microstructure(Protocol):
    def enable_microstructure(self) -> None:
        """From now on ``diagnostics()`` also holds the engine's microstructure measures (its
        energies counted from this call); it changes nothing else, and ``state()`` carries it."""


@runtime_checkable
class Snapshots(Protocol):
    def snapshot(self, zones, directory, time: float) -> list[dict]:
        """Write the engine's own picture of ``zones`` (None: all) under ``directory`` at ``time`` (s);
        -> one dict per zone: ``zone``, ``time`` and the files written (``vtu``, ... relative to
        ``directory``); the state is left as it was."""


@runtime_checkable
class Probe(Protocol):
    def probe(self, direction: np.ndarray, strain: float = 1e-5, **options) -> np.ndarray:
        """Quasi-static tangent ``[nz, 3, 3]`` (Pa per unit strain) along the strain pattern
        ``direction [3, 3]``; the state is left as it was."""


@runtime_checkable
class Timing(Protocol):
    def timing(self) -> dict:
        """Wall time so far (s): ``step_wall`` spent in ``step`` and ``worker_busy [n_workers]``."""


@runtime_checkable
class NominalCost(Protocol):
    def nominal_step_seconds(self) -> float:
        """A deterministic cost (s) of one ``step`` of all zones, never a timing."""


@runtime_checkable
class Provenance(Protocol):
    def provenance(self) -> list[dict]:
        """Per zone, what its initial state came from (JSON-able; a DEM zone: its packing's key, e,
        coordination): what a figure of the run must name, since a seed does not pin a packing."""


def provenance_of(material) -> list | None:
    """The material's provenance, or None where it has none."""
    return material.provenance() if isinstance(material, Provenance) else None


def diagnostics_of(material) -> dict | None:
    """The material's diagnostics, or None where it has none."""
    return material.diagnostics() if isinstance(material, Diagnostics) else None


def timing_of(material) -> dict | None:
    """The material's timing, or None where it has none."""
    return material.timing() if isinstance(material, Timing) else None


# ---- shared validators (rules 1, 3, 4) ---------------------------------------------------------
def check_stress(stress, where: str = "initialize") -> np.ndarray:
    """``stress`` as a float array ``[nz, 3, 3]``, else ``ValueError`` naming the shape."""
    stress = np.asarray(stress, dtype=float)
    if stress.ndim != 3 or stress.shape[1:] != (3, 3):
        raise ValueError(f"{where}: stress must have shape (nz, 3, 3), got {stress.shape}")
    return stress


def check_strain_rate(strain_rate: np.ndarray, n_zones: int) -> None:
    if np.shape(strain_rate) != (n_zones, 3, 3):
        raise ValueError(f"strain_rate: expected shape ({n_zones}, 3, 3), got {np.shape(strain_rate)}")


def check_spin(spin, n_zones: int) -> None:
    if spin is not None and np.shape(spin) != (n_zones, 3, 3):
        raise ValueError(f"spin: expected shape ({n_zones}, 3, 3) or None, got {np.shape(spin)}")


def check_dt(dt) -> float:
    dt = float(dt)
    if not (dt > 0 and math.isfinite(dt)):
        raise ValueError(f"dt: must be finite and > 0 s, got {dt}")
    return dt


def check_step(strain_rate, dt, spin, n_zones: int) -> tuple[np.ndarray, float, np.ndarray | None]:
    """Rules 3 and 4 at once: (strain_rate, dt, spin) as float arrays and a float."""
    strain_rate = np.asarray(strain_rate, dtype=float)
    check_strain_rate(strain_rate, n_zones)
    check_spin(spin, n_zones)
    return strain_rate, check_dt(dt), None if spin is None else np.asarray(spin, dtype=float)
