"""`Pool`: the REV engine behind the `fvm.material.Material` contract (one REV per zone).

Zones are dealt to the workers like cards, snake-wise (0, 1, ..., N-1, N-1, ..., 0, ...) in order
of decreasing initial mean stress: a REV's cost per DEM step grows with its contact count, i.e.
with its stress, and this evens the workers' loads where contiguous blocks would give one worker
all the deep zones of a column; `timing()` tells how busy each worker was. The workers and how
requests reach them are `rev_yade.workers` (backends 'local', 'mpi', 'inline').
"""
from __future__ import annotations

import time
from typing import NamedTuple

import numpy as np

from fvm.material import MaterialBase, check_stress
from fvm.material.measures import initial_void_ratios

from .config import RevConfig
from .workers.group import WorkerError, WorkerGroup, WorkerLost
from .workers.messages import (DIAG_KEYS, MICRO_KEYS, Close, Initialize, Microstructure, Probe, RestoreState, SaveState,
                               Snapshot, Step, ZoneStart)

__all__ = ["Pool", "WorkerError", "WorkerLost", "deal"]

NOMINAL_RATE = 1.0e6   # particle-steps/s of one single-thread worker (docs/rev_yade.md: 0.75-1.7e6 here)
DEFAULT_TIMEOUT = 600.0   # s a worker may take to answer a request before it is declared hung
CLOSE_TIMEOUT = 5.0       # s the workers get to answer Close and exit
RECORDED = ("inertial_number", "porosity", "coordination", "kinetic_energy", "n_sub")   # diagnostics()


class ZonePlan(NamedTuple):
    """What ``initialize`` settles before any worker works: the zones' stress [nz,3,3], packing goals,
    e0 and seeds [nz], and each worker's zones (`deal`)."""
    stress: np.ndarray
    goals: list
    e0: np.ndarray
    seeds: np.ndarray
    zones: list


def zone_plan(cfg: RevConfig, stress, void_ratio, relative_density, seed, n_workers: int, who: str) -> ZonePlan:
    """The pool's checks of its initial state and its deal of the zones (ValueError naming ``who``)."""
    from .dem.packing import check_goal

    stress = check_stress(stress, who)
    nz = len(stress)
    e0 = initial_void_ratios(nz, relative_density, void_ratio, who=who)
    goals = []
    for z in range(nz):
        try:
            goals.append(check_goal(cfg, stress[z]))
        except ValueError as err:
            raise ValueError(f"{who}: zone {z}: {err}") from None
    seeds = np.broadcast_to(np.asarray(cfg.seed if seed is None else seed, int), (nz,))
    return ZonePlan(stress, goals, e0, seeds, deal(-np.trace(stress, axis1=1, axis2=2), n_workers))


def deal(cost: np.ndarray, n_workers: int) -> list[np.ndarray]:
    """Zone indices per worker: zones by decreasing cost, dealt 0..N-1 then N-1..0 and so on."""
    order = np.argsort(-np.asarray(cost, float), kind="stable")
    i = np.arange(len(order))
    pos, lap = i % n_workers, i // n_workers
    worker = np.where(lap % 2 == 0, pos, n_workers - 1 - pos)
    return [np.sort(order[worker == w]) for w in range(n_workers)]


class Pool(MaterialBase):
    """DEM REV per zone (Material protocol). Stress tension-positive (Pa), strain rate 1/s.

    Pool(config=None, n_workers=None, backend='local', timeout=DEFAULT_TIMEOUT, launcher=None, **config_fields)
    n_workers defaults to the number of cores (local, inline) or MPI size - 1 (mpi); ``timeout``
    (s, None: none) bounds each request but the packings' preparation; ``launcher`` (local): "python",
    "yade" or a yade executable's path starts each worker (None: $REV_YADE_LAUNCHER, else "python").
    """

    def __init__(self, config: RevConfig | None = None, n_workers: int | None = None, backend: str = "local",
                 timeout: float | None = DEFAULT_TIMEOUT, launcher: str | None = None, **config_fields):
        if config is None:
            config = RevConfig(**config_fields)
        elif config_fields:
            raise ValueError(f"Pool: give either config or config fields, not both ({sorted(config_fields)})")
        if timeout is not None and not timeout > 0:
            raise ValueError(f"Pool: timeout must be > 0 s or None, got {timeout}")
        self.cfg, self.backend, self.timeout, self.launcher = config, backend, timeout, launcher
        self.group = WorkerGroup(backend, config, n_workers, launcher)
        self.n_workers = len(self.group)
        self.zones: list[np.ndarray] = [np.zeros(0, int)] * self.n_workers
        self.nz = 0
        self._diag: dict = {}
        self._micro = False   # diagnostics() with the microstructure (enable_microstructure, or restored so)

    @property
    def workers(self) -> list:
        """The workers' transports (inline: ``workers[w].worker`` holds its REVs, for studies)."""
        return self.group.transports

    def _call(self, make, timeout="default") -> list:
        """``make(w)`` -> the message for worker w, sent to every worker holding zones (every
        worker before ``initialize``); the replies' values in worker order."""
        busy = [w for w in range(self.n_workers) if len(self.zones[w]) or not self.nz]
        messages = [make(w) if w in busy else None for w in range(self.n_workers)]
        return self.group.call(messages, self.zones, self.timeout if timeout == "default" else timeout)

    def _gather(self, replies, keys=DIAG_KEYS):
        """Per-zone arrays from the workers' replies (each worker's rows go to its zones)."""
        out = {}
        for k in keys:
            parts = [(self.zones[i], r[k]) for i, r in enumerate(replies) if r is not None and k in r]
            if not parts:
                continue
            shape = (self.nz,) + np.shape(parts[0][1])[1:]
            a = np.empty(shape, np.asarray(parts[0][1]).dtype)
            for z, v in parts:
                a[z] = v
            out[k] = a
        return out

    # ------------------------------------------------------------ Material protocol
    def initialize(self, stress: np.ndarray, void_ratio=None, relative_density=None, seed=None, **zone_data):
        """Prepare (or load from the cache) each zone's packing at its stress [nz,3,3] (Pa,
        tension-positive) and one of void_ratio or relative_density (scalar or [nz]; Dr on e_min 0.6,
        e_max 1.0). Other zone data are ignored."""
        plan = zone_plan(self.cfg, stress, void_ratio, relative_density, seed, self.n_workers, "Pool.initialize")
        stress, e0, seeds, nz = plan.stress, plan.e0, plan.seeds, len(plan.stress)
        self.nz, self._micro = nz, False
        self.zones = plan.zones
        self._zone_seconds = np.zeros(nz)
        self._step_calls, self._step_wall = 0, 0.0
        replies = self._call(lambda w: Initialize([ZoneStart(int(z), stress[z], float(e0[z]), int(seeds[z]))
                                                   for z in self.zones[w]]), timeout=None)
        g = self._gather(replies, DIAG_KEYS + ("K", "G"))
        self._K, self._G = g.pop("K"), g.pop("G")
        self._diag = g
        self.packing_info = sorted((m for r in replies if r for m in r["meta"]), key=lambda m: m["zone"])
        self._stress = g["stress"].copy()

    def provenance(self) -> list[dict]:
        """Each zone's packing (rev_yade.dem.packing.identity): key, e, stress reached, coordination, mu_c."""
        return [dict(zone=int(m["zone"]), **m["identity"]) for m in self.packing_info]

    def _step(self, strain_rate: np.ndarray, dt: float, spin: np.ndarray | None) -> np.ndarray:
        """Advance every REV by dt (s) under velocity gradient strain_rate + spin; return the
        homogenised effective stress [nz,3,3] (Pa, tension-positive)."""
        grad = strain_rate if spin is None else strain_rate + spin
        t = time.perf_counter()
        replies = self._call(lambda w: Step(self.zones[w].tolist(), grad[self.zones[w]], dt))
        self._diag = self._gather(replies, DIAG_KEYS + ("seconds",))
        self._step_wall += time.perf_counter() - t
        self._step_calls += 1
        self._zone_seconds += self._diag.pop("seconds")
        self._stress = self._diag["stress"].copy()
        return self._stress.copy()

    def moduli(self) -> tuple[np.ndarray, np.ndarray]:
        """Affine (Voigt) bulk and shear moduli [nz] (Pa) of each packing: upper bounds."""
        return self._K.copy(), self._G.copy()

    def state(self) -> dict:
        blobs = self._call(lambda w: SaveState(self.zones[w].tolist()))
        per_zone = [None] * self.nz
        for w, bl in enumerate(blobs):
            for z, b in zip(self.zones[w], bl or []):
                per_zone[z] = np.frombuffer(b, np.uint8)
        offsets = np.cumsum([0] + [len(b) for b in per_zone])
        return dict(rev_bytes=np.concatenate(per_zone), rev_offsets=offsets, stress=self._stress.copy())

    def restore(self, state: dict) -> None:
        """Load every REV from ``state``; after a `WorkerLost` (a dead or hung local worker) a new
        group of workers is started first and every REV is rebuilt from its bytes (rule 10)."""
        data, off = np.asarray(state["rev_bytes"], np.uint8), np.asarray(state["rev_offsets"], int)
        if len(off) != self.nz + 1:
            raise ValueError(f"Pool.restore: state holds {len(off) - 1} zones, pool has {self.nz}")
        if data.ndim != 1 or off[0] != 0 or off[-1] != len(data) or np.any(np.diff(off) <= 0) \
                or np.shape(state["stress"]) != (self.nz, 3, 3):
            raise ValueError(f"Pool.restore: state of {self.nz} zones malformed: rev_offsets must rise from 0 to "
                             f"len(rev_bytes) = {data.size}, stress be [{self.nz}, 3, 3] (got {np.shape(state['stress'])})")
        if self.group.lost and self.group.restartable:
            self.group = WorkerGroup(self.backend, self.cfg, self.n_workers, self.launcher)
        g = self._gather(self._call(lambda w: RestoreState(
            self.zones[w].tolist(), [data[off[z]:off[z + 1]].tobytes() for z in self.zones[w]])), ("K", "G", "tracked"))
        self._K, self._G = g["K"], g["G"]
        self._micro = bool(np.any(g["tracked"]))
        self._stress = np.array(state["stress"], float)

    def close(self) -> None:
        if self.group.closed:
            return
        self.group.closed = True
        nz, self.nz = self.nz, 0          # Close goes to every worker
        try:
            self._call(lambda w: Close(), timeout=CLOSE_TIMEOUT)
        except WorkerError:
            pass
        finally:
            self.nz = nz
            self.group.join(CLOSE_TIMEOUT)

    # ------------------------------------------------------------ capabilities
    def diagnostics(self) -> dict:
        """Per-zone arrays of the last step recorded in results.h5 (``RECORDED``): inertial number,
        porosity, coordination (geometric: 2 C / N over every sphere-sphere contact, rattlers
        included), kinetic_energy (J), n_sub (DEM steps); after `enable_microstructure` also the
        workers' ``MICRO_KEYS`` of the current state ([nz], fabrics [nz,3,3]; docs/microstructure.md)."""
        out = {k: self._diag[k].copy() for k in RECORDED if k in self._diag}
        if self._micro:
            out.update(self._gather(self._call(lambda w: Microstructure(self.zones[w].tolist())), MICRO_KEYS))
        return out

    def enable_microstructure(self) -> None:
        """Start every REV's energy budget now (YADE's energy tracking, input work 0: the physics is
        unchanged bit for bit) and add the microstructure to `diagnostics`; carried by `state`."""
        self._call(lambda w: Microstructure(self.zones[w].tolist(), start=True))
        self._micro = True

    def snapshot(self, zones, directory, time: float) -> list[dict]:
        """Write the scene and the VTU of the REVs of ``zones`` (all: None) under ``directory`` at
        ``time`` (s) (`rev_yade.snapshot`) -> one dict per zone (paths relative to ``directory``)."""
        want = set(range(self.nz) if zones is None else (int(z) for z in zones))
        bad = sorted(z for z in want if not 0 <= z < self.nz)
        if bad:
            raise ValueError(f"Pool.snapshot: zones {bad} out of range [0, {self.nz})")
        subsets = [[int(z) for z in self.zones[w] if z in want] for w in range(self.n_workers)]
        messages = [Snapshot(sub, str(directory), float(time)) if sub else None for sub in subsets]
        replies = self.group.call(messages, self.zones, self.timeout)
        return sorted((e for r in replies if r for e in r), key=lambda e: e["zone"])

    def measures(self) -> dict:
        """Every per-zone array of the last step: stress terms [nz,3,3] (contact, boundary,
        inertial; Pa), porosity, coordination, kinetic_energy (J), inertial_number, n_sub (DEM
        steps), volume (m3), time (s)."""
        return {k: v.copy() for k, v in self._diag.items()}

    def probe(self, direction: np.ndarray, strain: float = 1e-5, relax: int = 2000, one_sided: bool = False) -> np.ndarray:
        """Quasi-static small-strain tangent of every REV [nz,3,3] (Pa per unit strain) for the
        strain pattern ``direction`` [3,3] (central or one-sided, see `Rev.probe`); the REVs are left as
        they were."""
        direction = np.asarray(direction, float)
        replies = self._call(lambda w: Probe(self.zones[w].tolist(), direction, float(strain), int(relax),
                                             bool(one_sided)))
        out = np.empty((self.nz, 3, 3))
        for w, r in enumerate(replies):
            if r is not None and len(self.zones[w]):
                out[self.zones[w]] = r
        return out

    def timing(self) -> dict:
        """Wall-clock accounting of the steps so far (s): ``step_wall`` in `step` calls (host side,
        IPC included), ``zone_busy`` [nz] stepping and homogenising each REV, ``worker_busy``
        [n_workers]; ``worker_share`` = worker_busy / step_wall (1 = never idle)."""
        busy = np.array([self._zone_seconds[z].sum() for z in self.zones])
        return dict(steps=self._step_calls, step_wall=self._step_wall, zone_busy=self._zone_seconds.copy(),
                    worker_busy=busy, worker_share=busy / self._step_wall if self._step_wall else busy * 0)

    def nominal_step_seconds(self) -> float:
        """A deterministic cost of one macro step (s): DEM steps x particles over a nominal
        NOMINAL_RATE particle-steps/s per worker, loads assumed even (fvm.app.checkpoint's schedule)."""
        n_sub = np.asarray(self._diag.get("n_sub", np.zeros(self.nz)), float)
        return float(np.sum(n_sub) * self.cfg.n_particles / (NOMINAL_RATE * self.n_workers))

    def worker_pids(self) -> list[int]:
        return self.group.pids()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def __del__(self):
        try:
            self.close()
        except Exception:
            pass
