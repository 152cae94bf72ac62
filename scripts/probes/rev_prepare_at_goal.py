"""A default-column zone's packing compacted at its own K0 stress (rev_yade.dem.packing.prepare's fallback
path, taken directly, instead of compaction at P_COMPACT_MIN = 30 kPa and unloading), written into the
cache DIR under its key + "_atgoal" (docs/column_vs_paper.md, section 3). Run with GEOMS_DATA pointing
to a folder without packings/ so that no shipped packing stands in:

    GEOMS_DATA=/tmp/nodata OMP_NUM_THREADS=1 .venv/bin/python scripts/probes/rev_prepare_at_goal.py ZONE E0 DIR

then python -m studies.rev_first_unloading --cache DIR --packings KEY_atgoal:ZONE.
"""
import sys
import time

import numpy as np

from rev_yade.dem import packing
from rev_yade.config import RevConfig

zone, e0 = int(sys.argv[1]), float(sys.argv[2])
sv = (1950.0 - 1000.0) * 9.81 * (10.5 - (zone + 1))
cfg = RevConfig(n_particles=300, model=1, scale=100.0, seed=1, cache_dir=sys.argv[3])
goal = packing.check_goal(cfg, np.diag([-0.5 * sv, -0.5 * sv, -sv]))
p = -np.trace(goal) / 3
budget = int(packing.prep_budget(cfg) * np.sqrt(packing.P_COMPACT_MIN / p) * float(sys.argv[4] if len(sys.argv) > 4 else 1))
rev = packing._prepare(cfg, goal, e0, 1, goal, budget, min(cfg.mu, packing.MU_C_MAX), time.time(),
                       lambda m: print(m, flush=True))
key = cfg.packing_key(goal, e0, 1) + "_atgoal"
ident = packing.identity(rev, key)
packing.publish(cfg.cache_path(), key, rev.to_bytes(), "{}")
print("KEY", key, packing.describe(ident), rev.meta["compaction_stress"], flush=True)
