"""Loose REVs for the Dr 0.25 column (issue 23, item 4): can a preparation reach e0 0.90 at the
column's K0 states, and does the packing then hold at rest under the column's coupling?

Each job: prepare at zone z's K0 stress (the default column: sigma'_v = 9.32 kPa/m x depth, K0 0.5)
with the rolling friction while compacting ``--rolling`` (RevConfig.compaction_rolling: 'full' is
mu_r 0.38, a number sets it; the paper tunes friction and rolling friction while compacting), then
hold it 0.5 s with its total stresses constant and undrained (Biot 2 GPa, the column at rest, as
tests/test_rev_fidelity.py's held_at_rest). Records e reached (or the preparation's refusal and its
reason) and the largest |p'/p'0 - 1| at rest.

    OMP_NUM_THREADS=1 .venv/bin/python scripts/probes/rev_loose_states.py --e0 0.90 --zones 1 5 10 \
        --rolling full 1.0 2.0 [--seeds 1] [--out runs/loose_states]
"""
from __future__ import annotations

import argparse
import itertools
import pathlib
import time

import numpy as np

from fvm.lab import element_test as et

from studies import rows as rowfile

GAMMA_BUOYANT = (1950.0 - 1000.0) * 9.81


def job(zone, e0, rolling, seed, n):
    from rev_yade import Pool
    from rev_yade.config import RevConfig
    from rev_yade.dem.packing import load_or_prepare
    t0 = time.time()
    sigma_v = GAMMA_BUOYANT * (10.5 - zone)
    cfg = RevConfig(n_particles=n, model=1, scale=100.0, seed=seed, compaction_rolling=rolling)
    row = dict(zone=zone, e0=e0, rolling=cfg.compaction_rolling, seed=seed, n=n, sigma_v=sigma_v)
    try:
        rev, _ = load_or_prepare(cfg, np.diag([-0.5 * sigma_v, -0.5 * sigma_v, -sigma_v]), e0, seed)
    except (ValueError, RuntimeError) as exc:
        return dict(row, refused=str(exc)[:400], wall_s=time.time() - t0)
    row.update(packing=rev.meta["identity"], trials=rev.meta["trials"], settle_error=rev.meta["settle_error"])
    spec = et.ElementTest(kind="creep", drainage="biot", biot_modulus=2e9, p0=sigma_v * 2 / 3, K0=0.5, dt=4.5e-4,
                          max_steps=1111, strain_cap=1e-6, zone_data={"void_ratio": e0})
    with Pool(cfg, backend="inline", n_workers=1) as pool:
        r = et.run(pool, spec, engine="rev_yade")
    return dict(row, rest_drift=float(np.abs(r.p / r.p[0] - 1).max()), wall_s=time.time() - t0)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--e0", type=float, nargs="+", default=[0.90])
    ap.add_argument("--zones", type=int, nargs="+", default=[1, 5, 10])
    ap.add_argument("--rolling", nargs="+", default=["full", "1.0"])
    ap.add_argument("--seeds", type=int, nargs="+", default=[1])
    ap.add_argument("--n", type=int, default=300)
    ap.add_argument("--out", default="runs/loose_states")
    a = ap.parse_args(argv)
    path = pathlib.Path(a.out) / "rows.jsonl"
    rows = rowfile.read(path)
    done = {(r["zone"], r["e0"], r["rolling"], r["seed"], r["n"]) for r in rows}
    from rev_yade.config import RevConfig
    for z, e0, rolling, seed in itertools.product(a.zones, a.e0, a.rolling, a.seeds):
        if (z, e0, RevConfig(compaction_rolling=rolling).compaction_rolling, seed, a.n) in done:
            continue
        row = job(z, e0, rolling, seed, a.n)
        rowfile.append(path, row)
        what = row.get("refused") or (f"e {row['packing']['e']:.4f}, at rest drift {row['rest_drift']:.2%}")
        print(f"zone {z} e0 {e0} rolling {rolling} seed {seed}: {what}; {row['wall_s']:.0f} s", flush=True)


if __name__ == "__main__":
    main()
