"""Cost law of the rev_yade engine: what a run of DEM REVs costs on K cores, without doing it
(``python -m fvm estimate CONFIG --cores K``, through the engine's ``cost_model``; issue 16 item 3).

One REV's macro step (``Rev.step``: a new velocity gradient, n_sub DEM steps, ``Rev.measure``),
in CPU seconds of one core::

    t_macro = n_sub t_step S + t_fixed         (S: `LAW` ``shaking``, 1 for quiet REVs)
    t_step  = a N^b (z/4)^c (sf/10)^s w_walls   (z: mechanical coordination of the packing;
                                                 sf: diameters over the curve's, 1 for model 2)
    t_fixed = f N^g wf_walls
    n_sub   = ceil(dt_macro / dt_crit)          (Rev.step's rule)

S: REVs of a shaken column flow and liquefy, and a DEM step then costs more than a quiet one
(the collider works harder): measured by replaying a default-column run's zone strains on its
packings (``bench_rev_cost.py --replay``). A worker steps its REVs one after the other; the host
waits for the slowest worker, then pays the pool's overhead (IPC, pickles: o0 + o1 x REVs per
worker). Zones are dealt as the pool deals them (``pool.deal``, by decreasing stress); more busy
workers than cores share them; ``concurrency`` scales the busy time of two or more concurrent
workers (CPU seconds: 1.05 measured here, where the two vCPUs share a machine; 1 on dedicated cores).
Checkpoint (save + reload + moduli) per REV: k N^m. Preparation
of a packing not in the cache: t_prep = a N^b (p / 50 kPa)^c, fitted to the cache's own records
(``prep_seconds``, written by the runs that prepared them), a scatter of x2.5 (rms in log).

Where a zone's packing is cached, its dt_crit, coordination and affine moduli are read from it
(YADE loads the scene in this process: the host's macro dt is then exactly the run's); with
``$GEOMS_COST_SAMPLE=1`` its t_step is also timed here (1.5e5 particle-steps of CPU time) instead
of the law's (off by default: on a shared machine one such timing swings by x2). Where it is
not, dt_crit = dt_safety r_min sqrt(rho / young) (YADE's PWaveTimeStep with the
size curve's smallest radius: the cached packings' values are within 0.7 % of it), z = z0 + z1
log10(p / 50 kPa) and the moduli K = kK e_mod z, G = kG e_mod z (fits over the cached packings).

The constants are `LAW`, fitted by ``scripts/benchmarks/bench_rev_cost.py`` on this machine (2
shared vCPUs; CPU seconds, so that other jobs' load does not enter; the load averages are in the
JSON): wall time equals them on dedicated cores. Another machine has other constants: run the
bench there and pass its JSON as ``$GEOMS_COST_LAW``.
"""
from __future__ import annotations

import json
import math
import os
import time
from pathlib import Path

import numpy as np

from fvm.material import MaterialBase

from .config import RevConfig, young_from_emod
from .pool import NOMINAL_RATE, zone_plan

# fitted by scripts/benchmarks/bench_rev_cost.py (runs/bench/rev_cost.json; docs/cluster.md) on a
# quiet machine (load 0-1.2) with the code after issue 16 item 6 (updateRotations off); then t_step
# divided by issue 24's measured gain (interactions in id order, workers on jemalloc), g(N) = 0.760
# N^0.055 (1.03 x at 300, 1.23 x at 3000, 1.20 x at 7000, paired against that code on one quiet
# machine: bench_dem_step.py --scaled-law; docs/rev_yade_results.md "DEM step cost"): a 6.274e-08
# -> 8.258e-08, b 1.320 -> 1.265. Not a refit: bench_rev_cost.py was not run again.
LAW = dict(
    a=8.258e-08, b=1.265, c=0.6207, s=-0.01667, w_walls=1.294,   # t_step (CPU s)
    f=1.817e-06, g=0.9844, wf_walls=12.18,                       # t_fixed (CPU s)
    k=4.407e-05, m=1.118,                                        # checkpoint per REV (CPU s)
    z0=3.057, z1=1.044,                                          # coordination law
    kK=0.05413, kG=0.06495,                                      # affine moduli law
    prep_a=0.006647, prep_b=1.382, prep_c=-0.5453,               # preparation (s)
    o0=4.679e-4, o1=1.694e-05,                                   # pool overhead per macro step (s)
    start=2.011,                                                 # a worker's start, YADE imported (s)
    concurrency=1.148,                                           # busy factor of 2+ concurrent workers (here)
    shaking=1.016,                                               # DEM-step factor of shaken REVs (replay)
    scene_bytes_per_sphere=1360.0,
)
P_REF = 50e3
# memory (docs/cluster.md, measured): a worker process with YADE imported, and one REV on top
WORKER_BASE_MB = 317.0
REV_MB = (2.2, 0.0094)        # MB = 2.2 + 0.0094 N (300: 5 MB, 3000: 28 MB, 7000: 68 MB measured)
HOST_BASE_MB = 210.0          # the host of the 3-zone 300-sphere column (measured)

def law_from_bench(path) -> dict:
    """`LAW`'s constants from a ``bench_rev_cost.py`` JSON."""
    d = json.loads(Path(path).read_text())
    f, p, o = d["fit"], d["prep"], d["pool_overhead"]
    return dict(a=f["a_s"], b=f["b"], c=f["c"], s=f["s"], w_walls=f["w_walls"], f=f["f_s"], g=f["g"],
                wf_walls=f["w_fixed_walls"], k=f["k_s"], m=f["m"], z0=f["z0"], z1=f["z1"], kK=f["kK"],
                kG=f["kG"], prep_a=p["a_s"], prep_b=p["b"], prep_c=p["c"], o0=o["o0_s"], o1=o["o1_s"],
                start=o["start_s"], concurrency=o.get("concurrency", 1.0), shaking=d.get("shaking", {}).get("factor", 1.0),
                scene_bytes_per_sphere=f["scene_bytes_per_sphere"])


def current_law() -> dict:
    path = os.environ.get("GEOMS_COST_LAW")
    return law_from_bench(path) if path else dict(LAW)


# ---------------------------------------------------------------------- the law, per REV
def step_seconds(n: int, z: float, boundary: str, size_factor: float = 10.0, law=LAW) -> float:
    """Seconds of one DEM step of an N-sphere REV of coordination z (size_factor: diameters over
    the size curve's, `RevConfig.size_factor`)."""
    w = law["w_walls"] if boundary == "walls" else 1.0
    return law["a"] * n ** law["b"] * (max(z, 0.5) / 4) ** law["c"] * (size_factor / 10) ** law["s"] * w


def fixed_seconds(n: int, boundary: str, law=LAW) -> float:
    """Seconds per macro step besides the DEM steps (new velocity gradient, homogenisation)."""
    w = law["wf_walls"] if boundary == "walls" else 1.0
    return law["f"] * n ** law["g"] * w


def macro_seconds(n_sub: int, n: int, z: float, boundary: str, size_factor: float = 10.0, law=LAW) -> float:
    return n_sub * step_seconds(n, z, boundary, size_factor, law) + fixed_seconds(n, boundary, law)


def checkpoint_seconds(n: int, law=LAW) -> float:
    """One REV's share of a checkpoint: scene to bytes, reloaded, affine moduli (s)."""
    return law["k"] * n ** law["m"]


def prep_seconds(n: int, p: float, law=LAW) -> float:
    """Preparation of one packing at mean stress p (Pa) (s; a scatter of x2-3)."""
    return law["prep_a"] * n ** law["prep_b"] * (p / P_REF) ** law["prep_c"]


def dt_crit_law(cfg: RevConfig) -> float:
    """dt_crit without a packing: dt_safety x r_min sqrt(density / young), r_min the curve's."""
    d, _ = cfg.psd()
    return cfg.dt_safety * 0.5 * float(d.min()) * math.sqrt(cfg.density / young_from_emod(cfg.e_mod))


def coordination_law(p: float, law=LAW) -> float:
    return max(1.0, law["z0"] + law["z1"] * math.log10(max(p, 1.0) / P_REF))


def rev_memory_mb(n: int) -> float:
    return REV_MB[0] + REV_MB[1] * n


def n_sub_of(dt: float, dt_crit: float) -> int:
    """Rev.step's number of DEM steps per macro step."""
    return max(1, math.ceil(dt / dt_crit - 1e-9))


SAMPLE_PARTICLE_STEPS = 1.5e5   # particle-steps timed per cached packing (at least 100 DEM steps)


def sample_step_seconds(rev, boundary: str, law=LAW) -> float:
    """CPU seconds per DEM step of a loaded REV, timed here: macro steps of 50 DEM steps under the
    bench's isochoric gradient (0.1 /s, period 0.1 s), the law's fixed part taken off."""
    n = len(rev.sphere_ids)
    macro = max(2, math.ceil(max(100, SAMPLE_PARTICLE_STEPS / n) / 50))
    dt = 50 * rev.meta["dt_crit"]
    rev.step(np.zeros((3, 3)), dt)   # warm
    c = time.process_time()
    for k in range(macro):
        r = 0.1 * math.sin(2 * math.pi * (k + 1.5) * dt / 0.1)
        rev.step(np.diag([-0.5 * r, -0.5 * r, r]), dt)
    cpu = time.process_time() - c
    return max(1e-9, (cpu / macro - fixed_seconds(n, boundary, law)) / 50)


def workers_for(backend: str, workers, cores: int) -> int:
    """How many workers a run on ``cores`` cores has: MPI, one rank per core and rank 0 hosts
    (cores - 1); local, ``[material] workers`` or one per core (the pool's default)."""
    if isinstance(cores, bool) or not isinstance(cores, int) or cores < 1:
        raise ValueError(f"cores = {cores!r}: must be a whole number >= 1")
    if backend == "mpi":
        if cores < 2:
            raise ValueError(f"cores = {cores}: backend 'mpi' needs >= 2 (rank 0 hosts, the others serve the REVs)")
        return cores - 1
    return int(workers) if workers else cores


class RevCost(MaterialBase):
    """The rev_yade engine's `fvm.material.registry.CostModel`: a stand-in for its `Pool` in the
    host's start-up, then the prediction. It checks its inputs as the pool does (the Material rules
    but 2: ``step`` holds the initial stress, it does not integrate)."""

    def __init__(self, cfg: RevConfig, backend: str, workers, cores: int, law: dict | None = None,
                 sample: bool | None = None):
        self.cfg, self.backend, self.cores = cfg, backend, cores
        # time the cached packings here ($GEOMS_COST_SAMPLE=1; default the law only: timings here
        # swing by 2x with the other jobs on the machine, the law's are medians)
        self.sample = os.environ.get("GEOMS_COST_SAMPLE", "0") == "1" if sample is None else sample
        self.n_workers = workers_for(backend, workers, cores)
        self.law = current_law() if law is None else law
        self.nz = 0
        self._n_sub = None

    # ------------------------------------------------ the Material's start-up, without its work
    def initialize(self, stress, void_ratio=None, relative_density=None, seed=None, **zone_data):
        from .dem.packing import find
        plan = zone_plan(self.cfg, stress, void_ratio, relative_density, seed, self.n_workers, "RevCost.initialize")
        e0, seeds, nz = plan.e0, plan.seeds, len(plan.stress)
        self.nz, self._stress, self.zones = nz, plan.stress.copy(), plan.zones
        self.rows = []
        for z, goal in enumerate(plan.goals):
            p = float(-np.trace(goal) / 3)
            key = self.cfg.packing_key(goal, float(e0[z]), int(seeds[z]))
            found = find(self.cfg, key)
            row = dict(zone=z, p_Pa=p, e0=float(e0[z]), key=key, cached=found is not None)
            if found is not None:
                row.update(self._from_scene(found[0]))
            else:
                zc = coordination_law(p, self.law)
                row.update(dt_crit=dt_crit_law(self.cfg), coordination=zc, K=self.law["kK"] * self.cfg.e_mod * zc,
                           G=self.law["kG"] * self.cfg.e_mod * zc, source="law",
                           prep_s=prep_seconds(self.cfg.n_particles, p, self.law))
            self.rows.append(row)

    def _from_scene(self, data: bytes) -> dict:
        """dt_crit, coordination and affine moduli of a cached packing (YADE loads its bytes here),
        as the worker's `Rev` has them after its load; with ``sample``, its CPU seconds per DEM step
        timed here (`sample_step_seconds`) replace the law's."""
        from .dem.scene import Rev
        rev = Rev.from_bytes(self.cfg, data, damping=self.cfg.damping)
        k, g = rev.moduli()   # what the pool reports (walls: boosted)
        out = dict(dt_crit=float(rev.meta["dt_crit"]), coordination=float(rev.measure()["coordination"]),
                   K=float(k), G=float(g), source="cached packing", prep_s=0.0)
        if self.sample:
            out["step_s"] = sample_step_seconds(rev, self.cfg.boundary, self.law)
            out["source"] = "cached, timed"
        return out

    def moduli(self):
        return (np.array([r["K"] for r in self.rows]), np.array([r["G"] for r in self.rows]))

    def _step(self, strain_rate, dt, spin):
        self._n_sub = np.array([n_sub_of(dt, r["dt_crit"]) for r in self.rows])
        return self._stress.copy()

    def nominal_step_seconds(self) -> float:
        """As `Pool.nominal_step_seconds` (n_sub of the last step; none before one)."""
        n_sub = np.zeros(self.nz) if self._n_sub is None else self._n_sub
        return float(np.sum(n_sub) * self.cfg.n_particles / (NOMINAL_RATE * self.n_workers))

    def state(self):
        return {"stress": self._stress.copy()}

    def restore(self, state):
        stress = np.array(state["stress"], float)
        if stress.shape != (self.nz, 3, 3):
            raise ValueError(f"RevCost.restore: state stress has shape {stress.shape}, the model ({self.nz}, 3, 3)")
        self._stress = stress

    def close(self):
        pass

    # ------------------------------------------------ the prediction
    def predict(self, dt: float) -> dict:
        """The engine's side of the estimate at macro step ``dt`` (see `fvm.material.registry.CostModel`).
        ``seconds_per_step`` is the shaken column's (DEM steps x `LAW` ``shaking``: REVs that flow
        and liquefy cost more per step than quiet ones), ``seconds_per_step_quiet`` the quiet
        REVs' (equilibrium, a column at rest)."""
        law, n, sf = self.law, self.cfg.n_particles, self.cfg.size_factor
        for r in self.rows:
            r["n_sub"] = n_sub_of(dt, r["dt_crit"])
            t_step = r.get("step_s") or step_seconds(n, r["coordination"], self.cfg.boundary, sf, law)
            dem = r["n_sub"] * t_step
            fixed = fixed_seconds(n, self.cfg.boundary, law)
            r["quiet_s"], r["macro_s"] = dem + fixed, law["shaking"] * dem + fixed
        held = [w for w in range(self.n_workers) if len(self.zones[w])]
        active = len(held)
        slow = law["concurrency"] if min(active, self.cores) >= 2 else 1.0
        share = max(1.0, active / self.cores)   # more busy workers than cores: they share them
        most = max(len(self.zones[w]) for w in held)

        def wall(key):   # the slowest worker (or the cores' total when oversubscribed), then the pool's overhead
            per_worker = [sum(self.rows[z][key] for z in self.zones[w]) * slow for w in held]
            step = max(max(per_worker), sum(per_worker) / self.cores) if share > 1 else max(per_worker)
            return step + law["o0"] + law["o1"] * most

        def cpu(key):    # every process's CPU seconds (concurrent workers slow each other down here too)
            return sum(r[key] for r in self.rows) * slow + active * law["o0"] + law["o1"] * self.nz
        step, quiet = wall("macro_s"), wall("quiet_s")
        prep = [sum(self.rows[z]["prep_s"] for z in self.zones[w]) for w in held]
        load = [sum(checkpoint_seconds(n, law) for z in self.zones[w] if self.rows[z]["cached"]) for w in held]
        ck = max(sum(checkpoint_seconds(n, law) for z in self.zones[w]) for w in held) * slow * share
        scene_mb = law["scene_bytes_per_sphere"] * n / 1e6
        notes = [f"{self.n_workers} workers ({self.backend}) on {self.cores} cores, "
                 f"{active} holding zones, at most {most} REVs each"]
        if active < self.n_workers:
            notes.append(f"{self.n_workers - active} workers have no zone (more workers than zones)")
        if self.cores > active + 1:
            notes.append("cores beyond one per REV and the host are idle (one thread per REV; OpenMP not modelled)")
        timed = sum("step_s" in r for r in self.rows)
        if timed:
            notes.append(f"DEM step cost of {timed} cached packings timed in this process (CPU s); "
                         f"x {law['shaking']:.2f} while shaking")
        missing = sum(not r["cached"] for r in self.rows)
        if missing:
            notes.append(f"{missing} of {self.nz} packings not cached: dt_crit, coordination and moduli from the law, "
                         "preparation from its fit (scatter x2-3)")
        cpu = dict(per_step=cpu("macro_s"), per_step_quiet=cpu("quiet_s"),
                   checkpoint=sum(checkpoint_seconds(n, law) for _ in self.rows),
                   start=active * law["start"] + sum(load), preparation=sum(prep))
        return dict(workers=self.n_workers, active_workers=active, revs_per_worker_max=most, cpu=cpu,
                    start_s=law["start"] + max(load) * share,
                    preparation_s=max(prep) * share, seconds_per_step=step, seconds_per_step_quiet=quiet,
                    checkpoint_s=ck, shaking_factor=law["shaking"],
                    dem_steps_per_step=int(sum(r["n_sub"] for r in self.rows)),
                    memory_mb={"worker": WORKER_BASE_MB + most * rev_memory_mb(n),
                               "host": 2 * scene_mb * self.nz,
                               "host_base": HOST_BASE_MB},
                    zones=[{k: r[k] for k in ("zone", "p_Pa", "cached", "source", "dt_crit", "n_sub", "coordination",
                                               "quiet_s", "macro_s", "prep_s")} for r in self.rows],
                    notes=notes)
