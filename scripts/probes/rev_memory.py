"""Resident memory of one REV worker: YADE loaded, then one cached packing loaded and stepped.

    OMP_NUM_THREADS=1 .venv/bin/python scripts/probes/rev_memory.py KEY [KEY ...] [--steps 200]

KEY: a packing of the cache ($GEOMS_CACHE or ~/.cache/geomultiscale/packings; <KEY>.scene and
<KEY>.json). Each packing is measured in a fresh process (as a worker holds it): VmRSS after
importing YADE, after loading the scene, and the peak (VmHWM) after --steps DEM steps under a
small shear rate. Prints one line per packing (MB = 2**20 bytes).
"""
from __future__ import annotations

import argparse
import json
import subprocess
import sys

import numpy as np


def rss_mb() -> dict:
    with open("/proc/self/status") as f:
        fields = dict(line.split(":", 1) for line in f)
    return {k: int(fields[k].split()[0]) / 1024 for k in ("VmRSS", "VmHWM")}


def measure(key: str, steps: int) -> dict:
    from rev_yade.dem import yadeenv
    from rev_yade.config import RevConfig
    from rev_yade.dem.scene import Rev
    base = rss_mb()["VmRSS"]
    yadeenv.load()
    with_yade = rss_mb()["VmRSS"]
    cfg0 = RevConfig()
    meta = json.loads((cfg0.cache_path() / f"{key}.json").read_text())
    cfg = RevConfig(**{**meta["config"], "cache_dir": None})
    rev = Rev.from_bytes(cfg, (cfg.cache_path() / f"{key}.scene").read_bytes(), damping=cfg.damping)
    loaded = rss_mb()["VmRSS"]
    grad = np.zeros((3, 3))
    grad[0, 2] = 1.0                                    # 1/s shear
    rev.step(grad, steps * rev.meta["dt_crit"])
    after = rss_mb()
    return dict(key=key, n=cfg.n_particles, model=cfg.model, python_mb=base, yade_mb=with_yade, loaded_mb=loaded,
                stepped_mb=after["VmRSS"], peak_mb=after["VmHWM"], rev_mb=after["VmHWM"] - with_yade)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("keys", nargs="+")
    p.add_argument("--steps", type=int, default=200)
    p.add_argument("--one", action="store_true", help=argparse.SUPPRESS)   # the measuring child
    a = p.parse_args()
    if a.one:
        print(json.dumps(measure(a.keys[0], a.steps)))
        return
    for key in a.keys:
        out = subprocess.run([sys.executable, __file__, key, "--steps", str(a.steps), "--one"], check=True,
                             capture_output=True, text=True).stdout.strip().splitlines()[-1]
        r = json.loads(out)
        print(f"{r['key']}: N {r['n']} model {r['model']}: python {r['python_mb']:.0f} MB, +YADE {r['yade_mb']:.0f}, "
              f"+scene {r['loaded_mb']:.0f}, after {a.steps} steps {r['stepped_mb']:.0f} (peak {r['peak_mb']:.0f}); "
              f"the REV itself {r['rev_mb']:.0f} MB")


if __name__ == "__main__":
    main()
