"""Seismic-column speed: wall time of the P2PSand column over the full record (target <= 12 s),
the same column with Darcy flow at k = 2e-4 m/s against it in the same run (target <= 1.3 x the
undrained shaking wall time; each run twice, alternating, the faster kept), and DEM-column
throughput (REV particle-steps/s summed over workers) against raw YADE stepping of the same
packings (target ratio >= 0.95).

    python scripts/benchmarks/bench_column.py [--skip-dem] [--skip-flow] [--out runs/bench/column.json]
"""
import argparse
import json
import os
import time
from pathlib import Path


from fvm.app import run


from fvm.spec import config
from fvm.site.column import attach_base_motion, build_model, prepare_motion

REPO = Path(__file__).resolve().parents[2]


FLOW = ('water.drainage="flow"', "water.permeability=2e-4", 'water.drained=["zmax"]')   # Toyoura-like k


def p2psand_column(config_path, overrides=()):
    """Build, equilibrate and shake in-process; returns wall-time breakdown (s)."""
    t0 = time.perf_counter()
    c = config.load(config_path, overrides=overrides)
    motion = prepare_motion(c)
    model = build_model(c)
    t1 = time.perf_counter()
    model.solve_equilibrium(c.equilibrium.ratio, c.equilibrium.max_steps)
    attach_base_motion(model, motion, c)
    t2 = time.perf_counter()
    model.run(motion.duration, dt_refresh=run.DT_REFRESH_STEPS)   # the CLI's run loop, without output
    n = model.n_steps
    t3 = time.perf_counter()
    out = {"build_s": t1 - t0, "equilibrium_s": t2 - t1, "shaking_s": t3 - t2, "total_s": t3 - t0,
           "steps": n, "dt_s": model.dt, "record_duration_s": motion.duration,
           "steps_per_s": n / (t3 - t2)}
    if getattr(model.hydro, "scheme", None) is not None:   # a Flow
        out["fluid_scheme"] = model.hydro.scheme
        out["dt_over_diffusion_limit"] = model.dt / model.hydro.diffusion_limit()
    return out


def flow_against_undrained(config_path):
    """The column undrained and with flow (FLOW), alternating twice; the faster of each kept."""
    runs = {"undrained": [], "flow": []}
    for _ in range(2):
        runs["undrained"].append(p2psand_column(config_path))
        runs["flow"].append(p2psand_column(config_path, FLOW))
    best = {k: min(v, key=lambda r: r["shaking_s"]) for k, v in runs.items()}
    return {"overrides": list(FLOW), "undrained": best["undrained"], "flow": best["flow"],
            "shaking_ratio_flow_over_undrained": best["flow"]["shaking_s"] / best["undrained"]["shaking_s"],
            "all_shaking_s": {k: [r["shaking_s"] for r in v] for k, v in runs.items()}, "target_ratio": 1.3}


def main():
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--config", default=str(REPO / "configs" / "column_p2psand_dr60.toml"))
    ap.add_argument("--skip-dem", action="store_true")
    ap.add_argument("--skip-flow", action="store_true")
    ap.add_argument("--out", default="runs/bench/column.json")
    args = ap.parse_args()
    report = {"load_average_1min_start": os.getloadavg()[0]}
    report["p2psand_full_record"] = p2psand_column(args.config)
    report["p2psand_target_s"] = 12.0
    if not args.skip_flow:
        report["p2psand_flow"] = flow_against_undrained(args.config)
    if not args.skip_dem:
        from bench_rev import dem_column_throughput   # this folder (YADE only when asked)
        report["dem_column"] = dem_column_throughput()
    report["load_average_1min_end"] = os.getloadavg()[0]
    print(json.dumps(report, indent=2))
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(report, indent=2))


if __name__ == "__main__":
    main()
