"""The DEM's intrinsic sensitivity: a run against the same run with one reload of its REVs inserted.

A scheduled checkpoint reloads every REV from the bytes it wrote (fvm.app.checkpoint); the reloaded
scene differs from the live one by round-off (the collider is rebuilt), and the DEM amplifies that.
This runs a config twice from the same packings: without any checkpoint during the shaking, and
with exactly one, at ``--at`` seconds; and reports how far the two drift apart: surface
acceleration (NRMSE, largest difference over the peak), p' per zone (largest difference over the
initial p'), final p'. Writes <out>/reload_sensitivity.json.

    .venv/bin/python -m studies.reload_sensitivity configs/column_default_dem.toml --at 0.2 --out runs/reload
        [--set KEY=VALUE ...] [--no-figures]
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from fvm.app import checkpoint
from fvm.io import results
from fvm.app.run import run

from .options import add_run_options, run_options


def one_checkpoint_at(at: float):
    """Make the run's schedule fire once, at ``at`` s (a study hook: the configs' schedule is regular)."""
    original = checkpoint.Schedule.advance

    def advance(self, time):
        original(self, time)
        self.next_time = float("inf")
    checkpoint.Schedule.advance = advance
    return f"checkpoint_every = {at}"


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("config")
    add_run_options(ap)
    ap.add_argument("--at", type=float, default=0.2, help="time of the one reload (s)")
    ap.add_argument("--out", required=True)
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    text = Path(args.config).read_text()
    config_dir = Path(args.config).resolve().parent
    cfgs = {}
    for name, line in (("no_reload", "checkpoint_every = 1000.0"), ("one_reload", one_checkpoint_at(args.at))):
        cfgs[name] = config_dir / f".{name}_{Path(args.config).name}"
        cfgs[name].write_text(text.replace("[run]", f"[run]\n{line}", 1))
    try:
        a = results.read(run(cfgs["no_reload"], out / "no_reload", **run_options(args)) / "results.h5")
        b = results.read(run(cfgs["one_reload"], out / "one_reload", **run_options(args)) / "results.h5")
    finally:
        for cfg in cfgs.values():
            cfg.unlink()
    axis = results.shaking_direction(a)
    acc_a, acc_b = a["nodes/acceleration"][:, -1, axis], b["nodes/acceleration"][:, -1, axis]
    p_a, p_b = a["zones/mean_effective_stress"], b["zones/mean_effective_stress"]
    after = a["time"] >= args.at
    report = {"config": args.config, "reload_at_s": args.at,
              "surface_acceleration_nrmse": float(np.sqrt(np.mean((acc_b - acc_a) ** 2)) / np.ptp(acc_a)),
              "surface_acceleration_max_diff_over_peak": float(np.abs(acc_b - acc_a).max() / np.abs(acc_a).max()),
              "p_max_diff_over_p0_per_zone": (np.abs(p_b - p_a).max(0) / p_a[0]).tolist(),
              "final_p_kPa_no_reload": (p_a[-1] / 1e3).tolist(), "final_p_kPa_one_reload": (p_b[-1] / 1e3).tolist(),
              "identical_before_reload": bool(np.array_equal(p_a[~after], p_b[~after]))}
    (out / "reload_sensitivity.json").write_text(json.dumps(report, indent=1))
    for key, value in report.items():
        print(f"{key}: {np.round(value, 4).tolist() if isinstance(value, list) else value}")


if __name__ == "__main__":
    main()
