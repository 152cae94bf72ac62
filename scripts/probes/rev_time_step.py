"""The DEM time step: YADE's GlobalStiffnessTimeStepper against today's 0.5 x PWaveTimeStep (issue 14).

For cached REVs: the stiffness-based step sqrt(m/k) (translational and rotational contact
stiffness per body, GlobalStiffnessTimeStepper with safety 1) against dt_crit = 0.5 x PWaveTimeStep.
Then the same undrained cyclic test (rev_cyclic's Dr 0.59 / CSR 0.163 case, a few cycles) run at
dt_crit and at each --factor x dt_crit from the same packing: stress histories compared (largest
|dq| / q amplitude and |dp'| / p'0 before liquefaction) and the kinetic energy per unit volume.
Writes <out>/time_step.json.

    OMP_NUM_THREADS=1 .venv/bin/python scripts/probes/rev_time_step.py --factor 1.5 2 2.5 --cycles 6 --out runs/time_step
"""
from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

import numpy as np

from fvm.material import measures as ms
from fvm.lab.element_test import ElementTest, run
from rev_yade import Pool
from rev_yade.dem import yadeenv
from rev_yade.config import RevConfig

P0 = 60e3


def stiffness_dt(pool) -> list[float]:
    """GlobalStiffnessTimeStepper's step (safety 1) of every REV of an inline pool (left unchanged)."""
    y = yadeenv.load()
    out = []
    for rev in pool.workers[0].worker.revs.values():
        rev.activate()
        data = rev.to_bytes()
        g = y.w.GlobalStiffnessTimeStepper(timestepSafetyCoefficient=1.0, timeStepUpdateInterval=1,
                                           defaultDt=rev.meta["dt_crit"])
        y.O.engines = y.O.engines + [g]
        y.O.step()
        out.append(float(y.O.dt))
        rev.load_bytes(data)
    return out


def cyclic(cfg, e0, factor, cycles):
    rate = 1e-3 * math.sqrt(P0 / cfg.density) / cfg.d50
    spec = ElementTest(kind="cyclic_triaxial", drainage="isochoric", p0=P0, csr=0.163, target_da=0.09,
                       max_cycles=cycles, strain_cap=5e-5, dt=5e-5 / rate, zone_data=dict(void_ratio=e0))
    with Pool(cfg, backend="inline", n_workers=1) as pool:
        initialize = pool.initialize
        dts = []

        def initialize_scaled(stress, **zone_data):   # the driver initializes the pool itself
            initialize(stress, **zone_data)
            revs = list(pool.workers[0].worker.revs.values())
            dts[:] = [(rev.meta["dt_crit"], dt) for rev, dt in zip(revs, stiffness_dt(pool))]
            for rev in revs:
                rev.meta["dt_crit"] *= factor
        pool.initialize = initialize_scaled
        kinetic = []
        step = pool.step

        def stepping(d, dt, spin=None):
            out = step(d, dt, spin)
            kinetic.append(float(pool.diagnostics()["kinetic_energy"][0]))
            return out
        pool.step = stepping
        r = run(pool, spec, engine="rev_yade")
        return r, dts, np.array(kinetic)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--n", type=int, default=300)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--factor", type=float, nargs="+", default=[1.5, 2.0, 2.5])
    ap.add_argument("--cycles", type=float, default=6.0)
    ap.add_argument("--out", default="runs/time_step")
    a = ap.parse_args(argv)
    cfg = RevConfig(n_particles=a.n, model=1, scale=10.0, seed=a.seed)
    e0 = float(ms.void_ratio(0.59, 0.6, 1.0))
    amp = 2 * 0.163 * P0
    base, dts, ke0 = cyclic(cfg, e0, 1.0, a.cycles)
    report = {"n": a.n, "seed": a.seed, "cycles": a.cycles, "dt_crit_s": dts[0][0],
              "stiffness_dt_over_dt_crit": dts[0][1] / dts[0][0], "p_end_over_p0": float(base.p[-1] / P0),
              "kinetic_energy_median_J": float(np.median(ke0)), "runs": {}}
    for factor in a.factor:
        fast, _, ke = cyclic(cfg, e0, factor, a.cycles)
        n = min(len(base.q), len(fast.q))
        report["runs"][f"{factor:g}"] = {
            "max_dq_over_amp": float(np.abs(fast.q[:n] - base.q[:n]).max() / amp),
            "max_dp_over_p0": float(np.abs(fast.p[:n] - base.p[:n]).max() / P0),
            "p_end_over_p0": float(fast.p[n - 1] / P0), "eps_a_range": float(np.ptp(fast.eps_a)),
            "kinetic_energy_median_J": float(np.median(ke)), "events": fast.events}
        print(factor, json.dumps(report["runs"][f"{factor:g}"]), flush=True)
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "time_step.json").write_text(json.dumps(report, indent=1))
    print(json.dumps(report, indent=1))


if __name__ == "__main__":
    main()
