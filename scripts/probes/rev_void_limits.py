"""The REVs' own void-ratio limits (e_min: frictionless compaction; e_max: compaction at the highest
preparation friction, mu_c = 1), per mean stress and seed, for the ``e_min`` / ``e_max`` keys of a
rev_yade config (relative density -> void ratio).

    python scripts/probes/rev_void_limits.py [--n 300 --model 1 --scale 100] [--p 30e3 60e3] [--seeds 1 2 3]
                                      [--out runs/void_limits.json]
"""
import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

from rev_yade.config import RevConfig
from rev_yade.dem.packing import void_ratio_limits


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=300)
    ap.add_argument("--model", type=int, default=1)
    ap.add_argument("--scale", type=float, default=100.0)
    ap.add_argument("--p", type=float, nargs="+", default=[30e3, 60e3], help="mean stress (Pa)")
    ap.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3])
    ap.add_argument("--out", default="runs/void_limits.json")
    a = ap.parse_args(argv)
    cfg = RevConfig(n_particles=a.n, model=a.model, scale=a.scale)
    rows = []
    for p in a.p:
        t0 = time.time()
        lim = void_ratio_limits(cfg, p, a.seeds)
        rows.append(dict(p=p, **lim, seconds=time.time() - t0))
        print(f"p' {p / 1e3:6.1f} kPa: e_min {np.mean(lim['e_min']):.4f} (seeds {np.round(lim['e_min'], 4).tolist()}), "
              f"e_max {np.mean(lim['e_max']):.4f} (seeds {np.round(lim['e_max'], 4).tolist()}), "
              f"{rows[-1]['seconds']:.0f} s", flush=True)
        Path(a.out).parent.mkdir(parents=True, exist_ok=True)
        Path(a.out).write_text(json.dumps(dict(config=cfg.to_dict(), seeds=a.seeds, rows=rows), indent=1))
    print(f"wrote {a.out}", file=sys.stderr)


if __name__ == "__main__":
    main()
