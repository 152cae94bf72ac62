"""Does a spatial order of the sphere ids make a large REV's DEM step cheaper (issue 24)? Two
scenes rebuilt from the same positions of a bench case's packing by `bench_dem_step.tile` (contacts
rebuilt by the collider, shear histories lost, 3000 steps at rest): the spheres in the stored order,
and sorted along a Morton curve of their cell coordinates. Then particle-steps per CPU second of each, one
process per run, alternating (`bench_dem_step.run_child`).

    OMP_NUM_THREADS=1 .venv/bin/python scripts/probes/rev_sphere_order.py p3000 build
    OMP_NUM_THREADS=1 .venv/bin/python scripts/probes/rev_sphere_order.py p3000 rest 4 [NAME=VALUE ...]

(the second form: STATE ROUNDS, then environment variables of every run, e.g. LD_PRELOAD=...;
GEOMS_CACHE must hold bench_dem_step's packings). Scenes are kept in runs/sphere_order/.
"""
from __future__ import annotations

import pickle
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
sys.path[:0] = [str(ROOT), str(ROOT / "scripts" / "benchmarks")]
import bench_dem_step as bench  # noqa: E402

OUT = ROOT / "runs" / "sphere_order"


def morton_order(x: np.ndarray, h: np.ndarray, bits: int = 10) -> np.ndarray:
    """Indices of positions ``x`` (m) sorted along a Morton curve of their cell coordinates (cell ``h``)."""
    q = np.minimum((np.linalg.solve(h, x.T).T % 1.0 * (1 << bits)).astype(np.int64), (1 << bits) - 1)
    code = np.zeros(len(x), np.int64)
    for bit in range(bits):
        for d in range(3):
            code |= ((q[:, d] >> bit) & 1) << (3 * bit + d)
    return np.argsort(code, kind="stable")


def build(case: str, order: str) -> tuple[bytes, dict]:
    """(scene bytes, RevConfig fields) of a case's packing rebuilt by `bench_dem_step.tile`
    (k = 1), its spheres in the stored order or along a Morton curve."""
    from rev_yade.config import RevConfig
    from rev_yade.dem.common import to_numpy3, yade
    from rev_yade.dem.scene import Rev
    blob, config = bench.packing_bytes(case)
    cfg = RevConfig(**{k: v for k, v in config.items() if k in RevConfig.__dataclass_fields__})
    rev = Rev.from_bytes(cfg, blob, damping=cfg.damping)
    rev.activate()
    h = to_numpy3(yade().O.cell.hSize)
    return bench.tile(rev, 1, order=morton_order(rev.positions(h), h) if order == "morton" else None), config


def main(argv: list[str]) -> None:
    case, what = argv[:2]
    OUT.mkdir(parents=True, exist_ok=True)
    if what == "build":
        for order in ("stored", "morton"):
            (OUT / f"{case}_{order}.pkl").write_bytes(pickle.dumps(build(case, order)))
        return
    rounds, env = int(argv[2]), argv[3:]
    rates = {"stored": [], "morton": []}
    for k in range(rounds):
        for order in ("stored", "morton") if k % 2 == 0 else ("morton", "stored"):
            blob, config = pickle.loads((OUT / f"{case}_{order}.pkl").read_bytes())
            job = dict(case=case, state=what, blob=blob, config=config, warm=500, timing=False, callgrind=False,
                       particle_steps=2 * bench.PARTICLE_STEPS, env=env)
            rates[order].append(bench.run_child(job)["particle_steps_per_cpu_s"])
        print(f"round {k}: stored {rates['stored'][-1]:.4g}, morton {rates['morton'][-1]:.4g} particle-steps per CPU s",
              flush=True)
    ratio = np.array(rates["morton"]) / np.array(rates["stored"])
    print(f"{case} {what}: morton / stored, median {np.median(ratio):.3f} (rounds {ratio.round(3).tolist()})")


if __name__ == "__main__":
    main(sys.argv[1:])
