"""Where a liquefying REV's DEM step goes (issue 16, docs/cluster.md).

The zones of the dem3 estimate check (`runs/est_check/dem3/results.h5`, written by
`bench_estimate.py`; the default DEM column's top three packings) replayed along their recorded
strain histories in eight chunks, with YADE's engine timing on. Per chunk: CPU per DEM step,
coordination, p', collider runs, real / all interactions, and each engine's share.

    OMP_NUM_THREADS=1 .venv/bin/python scripts/probes/rev_replay_timing.py [ZONE ...]   (default 2, the top)
"""
from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import h5py
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
import bench_rev_cost as brc  # noqa: E402

from rev_yade.config import RevConfig  # noqa: E402
from rev_yade.dem.common import yade as _y  # noqa: E402

FIRST_COLUMN_ZONE = 7   # dem3's zone 0 is the default column's zone 7 (same depth and packing)


def replay(zone: int, results: Path, chunks: int = 8) -> None:
    with h5py.File(results, "r") as f:
        t, strain, every = f["time"][:], f["zones/strain"][:], int(f.attrs["record_every_steps"])
        p_run = f["zones/mean_effective_stress"][:]
    entries = brc.cache_entries(RevConfig().cache_path())
    key = brc.default_column_keys()[FIRST_COLUMN_ZONE + zone]
    rev = brc.load(next(e for e in entries if e["key"] == key))
    O = _y().O
    O.timingEnabled = True
    collider = next(e for e in O.engines if "Collider" in type(e).__name__)
    dt = (t[1] - t[0]) / every
    rates = brc.zone_rates(t, strain, zone)
    for rows in np.array_split(np.arange(len(t) - 1), chunks):
        for engine in O.engines:
            engine.execTime = 0
        cpu, runs = time.process_time(), collider.numAction
        n_dem = brc.step_along(rev, rates[rows], every, dt)
        cpu = time.process_time() - cpu
        total = sum(e.execTime for e in O.engines) or 1
        shares = ", ".join(f"{type(e).__name__} {e.execTime / total:.2f}" for e in O.engines if e.execTime > 0.01 * total)
        m = rev.measure()
        print(f"zone {zone}, t {t[rows[0]]:.2f}-{t[rows[-1] + 1]:.2f} s: {cpu / n_dem * 1e3:.4f} ms CPU per DEM step, "
              f"z {m['coordination']:.2f}, p' {-np.trace(m['stress']) / 3:.0f} Pa (run {p_run[rows[-1] + 1, zone]:.0f}), "
              f"collider runs {collider.numAction - runs}, interactions real {O.interactions.countReal()} "
              f"of {len(O.interactions)}; {shares}; load {os.getloadavg()[0]:.2f}", flush=True)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("zones", type=int, nargs="*", default=[2])
    ap.add_argument("--results", default="runs/est_check/dem3/results.h5")
    a = ap.parse_args(argv)
    for z in a.zones:
        replay(z, Path(a.results))


if __name__ == "__main__":
    main()
