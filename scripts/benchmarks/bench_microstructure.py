"""CPU cost of the REV microstructure output (issue 25), in one process (no pipes): per macro step of
``--nsub`` DEM steps, a REV stepped with its energy budget on (YADE's energy tracking, the input
work sampled every 8 DEM steps) against the same REV off, rounds interleaved; and per output row
the measures (``Rev.microstructure``: one read of every interaction) and a snapshot (scene + VTU).
CPU seconds (``time.process_time``): a loaded machine disturbs them less than wall time.

    OMP_NUM_THREADS=1 .venv/bin/python scripts/benchmarks/bench_microstructure.py [--scene FILE.scene]
        [--nsub 96] [--macro 40] [--repeat 5] [--out runs/bench/microstructure.json]

``--scene``: a cached packing (``$GEOMS_CACHE/<key>.scene``), default the test packing (prepared if
missing). Prints medians and writes JSON.
"""
from __future__ import annotations

import argparse
import json
import os
import tempfile
import time
from pathlib import Path

import numpy as np


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--scene")
    ap.add_argument("--nsub", type=int, default=96)
    ap.add_argument("--macro", type=int, default=40)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--out", default="runs/bench/microstructure.json")
    a = ap.parse_args()
    from rev_yade import snapshot, testing
    from rev_yade.presets import rev_config
    from rev_yade.dem.scene import Rev
    if a.scene:
        data = Path(a.scene).read_bytes()
        meta = json.loads(Path(a.scene).with_suffix(".json").read_text())["config"]
        cfg = rev_config("small", **{k: meta[k] for k in ("n_particles", "model", "scale", "boundary")})
    else:
        rev, _ = testing.packing()
        cfg, data = rev.cfg, rev.to_bytes()
    off, on = Rev.from_bytes(cfg, data), Rev.from_bytes(cfg, data)
    on.track_energy()
    dt = a.nsub * off.meta["dt_crit"]
    grad = np.diag([0.5, 0.5, -1.0]) * 0.5
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for r in range(a.repeat):
            cpu = {}
            for name, rev in (("off", off), ("on", on)) if r % 2 == 0 else (("on", on), ("off", off)):
                t = time.process_time()
                for k in range(a.macro):
                    rev.step(grad * (-1) ** (k // 10), dt)
                cpu[name] = (time.process_time() - t) / a.macro
            t = time.process_time()
            for _ in range(5):
                measures = on.microstructure()
            cpu["microstructure"] = (time.process_time() - t) / 5
            t = time.process_time()
            snapshot.write(on, tmp, 0, float(r))
            cpu["snapshot"] = time.process_time() - t
            rows.append(cpu)
            print(f"round {r}: step off {cpu['off'] * 1e3:.2f} ms, on {cpu['on'] * 1e3:.2f} ms "
                  f"(x{cpu['on'] / cpu['off']:.3f}), microstructure {cpu['microstructure'] * 1e3:.2f} ms, "
                  f"snapshot {cpu['snapshot'] * 1e3:.1f} ms", flush=True)
    med = {k: float(np.median([r[k] for r in rows])) for k in rows[0]}
    med["on_over_off"] = float(np.median([r["on"] / r["off"] for r in rows]))
    out = dict(nsub=a.nsub, macro=a.macro, particles=cfg.n_particles, coordination_mechanical=measures[
        "coordination_mechanical"], load=os.getloadavg(), rounds=rows, median=med)
    Path(a.out).parent.mkdir(parents=True, exist_ok=True)
    Path(a.out).write_text(json.dumps(out, indent=1))
    print(f"median: step off {med['off'] * 1e3:.2f} ms, on {med['on'] * 1e3:.2f} ms CPU a macro step of "
          f"{a.nsub} DEM steps (x{med['on_over_off']:.3f}); microstructure {med['microstructure'] * 1e3:.2f} ms, "
          f"snapshot {med['snapshot'] * 1e3:.1f} ms a zone and row; load {os.getloadavg()[0]:.1f}")


if __name__ == "__main__":
    main()
