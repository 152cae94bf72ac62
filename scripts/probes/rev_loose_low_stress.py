"""Loose packings at low stress (issue 14): prepare one REV at e0 and a K0 goal stress, and print
what the preparation did (trials, settling, the compaction stress) and its outcome.

    OMP_NUM_THREADS=1 .venv/bin/python scripts/probes/rev_loose_low_stress.py --e0 0.85 --sigma-v 4660
        [--k0 0.5] [--rolling scaled|zero|full] [--compact-at-goal] [--steps 200000] [--cache DIR]

Without --compact-at-goal: `rev_yade.dem.packing.prepare` as it is (compaction at max(p, 30 kPa), and at
the goal if the unloaded packing flows). With it: compaction at the goal stress from the start
(P_COMPACT_MIN lowered for this run), with --steps DEM steps per servo stage. Default cache: a
temporary directory, so that the preparation runs.
"""
from __future__ import annotations

import argparse
import json
import tempfile
import time

import numpy as np

import rev_yade.dem.packing as packing
from rev_yade.config import RevConfig


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--e0", type=float, required=True)
    ap.add_argument("--sigma-v", type=float, required=True, help="vertical effective stress, Pa (compression +)")
    ap.add_argument("--k0", type=float, default=0.5)
    ap.add_argument("--rolling", default="scaled", choices=("scaled", "zero", "full"))
    ap.add_argument("--compact-at-goal", action="store_true")
    ap.add_argument("--steps", type=int, default=0, help="DEM steps per servo stage (0: the default budget)")
    ap.add_argument("--n", type=int, default=300)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--cache", default=None)
    a = ap.parse_args(argv)
    if a.compact_at_goal:
        packing.P_COMPACT_MIN = 1.0
    cfg = RevConfig(n_particles=a.n, model=1, scale=100.0, seed=a.seed, compaction_rolling=a.rolling,
                    prep_max_steps=a.steps, cache_dir=a.cache or tempfile.mkdtemp(prefix="rev_loose_"))
    goal = -np.diag([a.k0, a.k0, 1.0]) * a.sigma_v
    t0 = time.time()
    try:
        rev = packing.prepare(cfg, goal, a.e0, a.seed, log=lambda line: print(line, flush=True))
        out = {k: rev.meta[k] for k in ("e", "settle_error", "mu_c", "compaction_stress")} | {"ok": True}
    except (ValueError, RuntimeError) as exc:
        out = {"ok": False, "error": f"{type(exc).__name__}: {exc}"}
    out["seconds"] = time.time() - t0
    print(json.dumps(out))


if __name__ == "__main__":
    main()
