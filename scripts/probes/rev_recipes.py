"""Preparation recipes at fixed e0 (issue 14, item 3): the contact network that each rolling-friction
setting during compaction leaves, at the cyclic tests' state (Dr 0.59, e0 0.764 on e limits
0.6 / 1.0, p 60 kPa isotropic, model 1 x 10, periodic): mechanical coordination (rattlers
excluded), rattler fraction, mobilised friction mean |F_s| / (mu F_n), and the tuned compaction
friction mu_c. The same packings (same cache keys) serve the cyclic jobs:

    OMP_NUM_THREADS=1 .venv/bin/python scripts/probes/rev_recipes.py --n 300 --seeds 1 2 3
    .venv/bin/python scripts/probes/rev_size_study.py --n 300 --kinds cyc59 --compaction-rolling zero
    OMP_NUM_THREADS=1 .venv/bin/python scripts/probes/rev_recipes.py --n 1000 3000 --rolling scaled
Writes <out>/recipes.json after every packing (a rerun skips what is there).
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from fvm.material import measures as ms
from rev_yade.config import RevConfig
from rev_yade.dem.packing import load_or_prepare
from rev_yade.dem.structure import contact_structure

E0 = float(ms.void_ratio(0.59, 0.6, 1.0))
STRESS = -60e3 * np.eye(3)
ROLLING = ("scaled", "zero", "full")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--n", type=int, nargs="+", default=[300])
    ap.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3])
    ap.add_argument("--rolling", nargs="+", choices=ROLLING, default=list(ROLLING),
                    help="recipes to measure (default all; 'scaled' alone reads the size study's packings)")
    ap.add_argument("--out", default="runs/rev_recipes")
    a = ap.parse_args(argv)
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    path = out / "recipes.json"
    rows = json.loads(path.read_text()) if path.exists() else []
    done = {(r["n"], r["seed"], r["compaction_rolling"]) for r in rows}
    for n in a.n:
        for rolling in a.rolling:
            for seed in a.seeds:
                if (n, seed, rolling) in done:
                    continue
                cfg = RevConfig(n_particles=n, model=1, scale=10.0, seed=seed, compaction_rolling=rolling)
                try:
                    rev, _ = load_or_prepare(cfg, STRESS, E0, seed)
                    row = {**contact_structure(rev), "e": rev.meta["e"], "mu_c": rev.meta["mu_c"]}
                except Exception as exc:      # a recipe that cannot reach e0 is a result too
                    row = {"error": f"{type(exc).__name__}: {exc}"}
                rows.append({"n": n, "seed": seed, "compaction_rolling": rolling, **row})
                path.write_text(json.dumps(rows, indent=1))
                print(json.dumps(rows[-1]), flush=True)
    print("wrote", path)


if __name__ == "__main__":
    main()
