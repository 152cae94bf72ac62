"""The fast suite's cyclic liquefaction check over seeds and CSRs (issue 22): which loading does every
packing the preparation makes pass? Each job: a fresh packing (its own empty cache), then the test's
own undrained cyclic triaxial (tests/test_rev_fidelity.py: N 300, model 1 x 10, Dr 0.59 / e0 0.764,
p'0 60 kPa, I ~ 3e-3, stopped at DA 5 % or --max-cycles). Writes one JSON row per (seed, CSR) with
the packing's identity (key, e, coordination) and the cycles to p' < 0.5 p'0 and < 0.05 p'0.

    OMP_NUM_THREADS=1 .venv/bin/python scripts/probes/rev_seed_scan.py --seeds 1 2 3 4 5 6 \
        --csr 0.2 0.25 0.3 [--jobs 2] [--out runs/rev_seed_scan]
"""
from __future__ import annotations

import argparse
import math
import pathlib
import tempfile
import time

import numpy as np

from fvm.lab import element_test as et

from fvm.material import measures as ms

from studies import rows as rowfile

P0 = 60e3
E0 = float(ms.void_ratio(0.59, 0.6, 1.0))


def cyclic_spec(csr: float, max_cycles: float, cfg) -> et.ElementTest:
    """The fast suite's test: the largest strain step at I ~ 3e-3, stopped at DA 5 %."""
    rate = 3e-3 * math.sqrt(P0 / cfg.density) / cfg.d50
    return et.ElementTest(kind="cyclic_triaxial", drainage="isochoric", p0=P0, csr=csr, target_da=0.05,
                          max_cycles=max_cycles, strain_cap=5e-5, dt=5e-5 / rate, zone_data={"void_ratio": E0})


def first_cycle(r, below: float) -> float | None:
    """Cycles to the first p' < below p'0, or None."""
    hit = np.nonzero(np.asarray(r.p) < below * P0)[0]
    return float(np.asarray(r.cycle)[hit[0]]) if len(hit) else None


def job(seed: int, csr: float, max_cycles: float, n: int) -> dict:
    from rev_yade import Pool
    from rev_yade.config import RevConfig
    t0 = time.time()
    with tempfile.TemporaryDirectory() as cache:
        cfg = RevConfig(n_particles=n, model=1, scale=10.0, seed=seed, cache_dir=cache)
        with Pool(cfg, backend="inline", n_workers=1) as pool:
            r = et.run(pool, cyclic_spec(csr, max_cycles, cfg), engine="rev_yade")
            ident = pool.packing_info[0]["identity"]
    return dict(seed=seed, csr=csr, n=n, max_cycles=max_cycles, packing=ident,
                cycles_to_half=first_cycle(r, 0.5), cycles_to_5pct=first_cycle(r, 0.05),
                p_min_over_p0=float(np.min(r.p) / P0), cycles_run=float(r.cycle[-1]),
                overshoot=float(r.overshoot), wall_s=time.time() - t0)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3])
    ap.add_argument("--csr", type=float, nargs="+", default=[0.2])
    ap.add_argument("--n", type=int, default=300)
    ap.add_argument("--max-cycles", type=float, default=15.0)
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument("--out", default="runs/rev_seed_scan")
    a = ap.parse_args(argv)
    path = pathlib.Path(a.out) / "rows.jsonl"
    done = {(r["seed"], r["csr"], r["n"]) for r in rowfile.read(path)}
    todo = [(s, c, a.max_cycles, a.n) for c in a.csr for s in a.seeds if (s, c, a.n) not in done]
    rowfile.run(path, job, todo, a.jobs, lambda row: (
        f"seed {row['seed']} CSR {row['csr']}: p' < 0.5 p'0 at {row['cycles_to_half']} cycles, "
        f"< 5 % at {row['cycles_to_5pct']}, p' min {row['p_min_over_p0']:.3f} p'0 "
        f"(e {row['packing']['e']:.4f}, z {row['packing']['coordination']:.2f}, {row['wall_s']:.0f} s)"))
    print("wrote", path)


if __name__ == "__main__":
    main()
