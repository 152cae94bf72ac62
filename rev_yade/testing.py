"""Small REVs shared by the tests and scripts (model 1, a few hundred particles), and the
engine's conformance cases."""
from __future__ import annotations

import dataclasses
import os
import signal

import numpy as np

from .config import RevConfig
from .presets import PRESETS, rev_config

TEST_N = PRESETS["small"]["n_particles"]
TEST_E0 = 0.65
WALL_E0 = 0.80   # 300 spheres between walls: e >= 0.74 even frictionless (wall layers)
ISO = np.diag([-100e3] * 3)          # 100 kPa isotropic, tension-positive
K0 = np.diag([-50e3, -50e3, -100e3])  # sigma'_z = 100 kPa, K0 = 0.5


def test_config(boundary: str = "periodic", **kw) -> RevConfig:
    """The 'small' preset (300 spheres, model 1 x 10) with ``boundary`` and the fields ``kw``."""
    return rev_config("small", **{"boundary": boundary, **kw})


def packing(boundary="periodic", stress=ISO, e0=TEST_E0, **kw):
    """(Rev, loaded?) from the default cache, prepared if missing; kw: RevConfig fields (seed too)."""
    from .dem.packing import load_or_prepare
    cfg = test_config(boundary, **kw)
    return load_or_prepare(cfg, stress, e0, cfg.seed)


def drained_triaxial(boundary: str, e0: float, max_strain: float, increment: float,
                     inertial_number: float = 3e-3, **cfg_fields):
    """Drained triaxial compression from the cached 100 kPa isotropic packing (prepared if missing)
    through fvm.lab.element_test on an inline pool, at inertial number ~ inertial_number.
    cfg_fields: RevConfig fields over the test defaults (e.g. n_particles, seed)."""
    import math

    from fvm.lab import element_test as et

    from .pool import Pool
    cfg = test_config(boundary, **cfg_fields)
    packing(boundary, ISO, e0=e0, **cfg_fields)
    rate = inertial_number * math.sqrt(100e3 / cfg.density) / cfg.d50
    spec = et.ElementTest(kind="triaxial", drainage="drained", p0=100e3, max_strain=max_strain,
                          strain_increment=increment, dt=increment / rate, zone_data={"void_ratio": e0})
    with Pool(cfg, backend="inline", n_workers=1) as pool:
        return et.run(pool, spec, engine="rev_yade")


def with_(cfg: RevConfig, **kw) -> RevConfig:
    return dataclasses.replace(cfg, **kw)


def scenario_rates(nz: int, rate: float = 20.0) -> np.ndarray:
    """Distinct strain rates [nz,3,3] (1/s): triaxial-like plus a little shear, zone-dependent."""
    d = np.zeros((nz, 3, 3))
    for z in range(nz):
        r = rate * (1 + 0.5 * z)
        d[z] = np.diag([0.5 * r, 0.5 * r, -r])
        d[z, 0, 2] = d[z, 2, 0] = 0.1 * r * (-1) ** z
    return d


def run_scenario(pool, nz: int = 3, n_steps: int = 5, rate: float = 20.0, initialize: bool = True):
    """Initialise nz zones on the test packing (unless ``initialize`` is False: done already) and take
    n_steps macro steps -> (stresses, diag)."""
    if initialize:
        pool.initialize(np.stack([ISO] * nz), void_ratio=TEST_E0)
    dt = 8.5 * pool.packing_info[0]["dt_crit"]
    rates = scenario_rates(nz, rate)
    out = np.array([pool.step(rates, dt) for _ in range(n_steps)])
    return out, pool.measures()


def conformance_cases() -> list:
    """The engine's cases of the Material rules (`fvm.material.conformance`), marked ``yade``: 2
    zones of the test REV at 100 kPa isotropic, e0 = TEST_E0, as the pool inline (every rule; rule
    9: the worker's REVs dropped), on one local worker (rules 8 to 10: the worker killed), and as
    the cost model (`rev_yade.cost.RevCost`: every rule but 2, its step holds the initial stress)."""
    from fvm.material.conformance import CHECKS, Case

    from .cost import RevCost
    stress, data = np.stack([ISO] * 2), {"void_ratio": np.full(2, TEST_E0)}
    dem = dict(rate=20.0, dt=lambda m: 8.5 * m.packing_info[0]["dt_crit"], exact_restore=False, marks=("yade",))
    return [Case("rev_yade", lambda: _pool("inline"), stress, data, fail=_drop_revs, probe_options={"relax": 50}, **dem),
            Case("rev_yade.local", lambda: _pool("local"), stress, data, fail=_kill_worker, lost=True,
                 rules=("rule8", "rule9", "rule10"), **dem),
            Case("rev_yade.cost", lambda: RevCost(test_config(), "local", 1, 1), stress, data, dt=lambda m: 1e-5,
                 rules=tuple(n for n in CHECKS if n != "rule2"), marks=("yade",))]


def _pool(backend: str):
    from .pool import Pool
    packing("periodic", ISO)   # the cache holds the packing
    return Pool(test_config(), backend=backend, n_workers=1)


def _drop_revs(pool) -> list:
    """Inline: worker 0 forgets its REVs (its next step fails) -> its zones."""
    pool.workers[0].worker.revs.clear()
    return pool.zones[0].tolist()


def _kill_worker(pool) -> list:
    """Local: worker 0 killed -> its zones."""
    os.kill(pool.worker_pids()[0], signal.SIGKILL)
    return pool.zones[0].tolist()
