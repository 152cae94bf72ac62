"""Candidate REVs driven along the strain histories of a DEM column run (issue 23, item 3): does a
larger REV, or another size scale or recipe, hold p' where the column's own 300-sphere REV lost it?

Each job: a packing at the zone's initial stress and e0 (from the run's results.h5 and config), then
the zone's recorded strain rate between result rows held for the row's macro steps (as the run did;
`bench_rev_cost.zone_rates`/`step_along`), recording p' and q per row. Compared with the column's own
p'(t) for that zone.

    OMP_NUM_THREADS=1 .venv/bin/python scripts/probes/rev_replay_column.py runs/column/rev_yade \
        --n 300 1000 --scale 100 --recipe k0 [--zones 0 4 9] [--seeds 1] [--out runs/replay]
    ... --report runs/replay     # table and figure (runs/replay/replay.png)
"""
from __future__ import annotations

import argparse
import itertools
import pathlib
import sys
import time

import numpy as np

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1] / "benchmarks"))
from bench_rev_cost import zone_rates  # noqa: E402
from studies import rows as rowfile  # noqa: E402

from fvm.material import measures as ms  # noqa: E402


def column_history(run_dir: pathlib.Path) -> dict:
    import h5py
    with h5py.File(run_dir / "results.h5", "r") as f:
        return dict(time=f["time"][:], strain=f["zones/strain"][:], stress=f["zones/effective_stress"][:],
                    every=int(f.attrs["record_every_steps"]), config=f.attrs["config"])


def job(run_dir, zone, n, scale, recipe, seed, boundary):
    from fvm.spec import config as cfgmod
    from rev_yade.config import RevConfig
    from rev_yade.engine import initial_void_ratio
    from rev_yade.dem.packing import load_or_prepare
    t0 = time.time()
    h = column_history(pathlib.Path(run_dir))
    table = cfgmod.parse(__import__("tomllib").loads(h["config"]), text=h["config"]).material
    e0 = initial_void_ratio(table)
    cfg = RevConfig(n_particles=n, model=int(table.get("model", 1)), scale=scale, seed=seed, compaction=recipe,
                    boundary=boundary, damping=float(table.get("damping", 0.6)))
    goal = h["stress"][0, zone]
    rev, _ = load_or_prepare(cfg, 0.5 * (goal + goal.T), e0, seed)
    dt = (h["time"][1] - h["time"][0]) / h["every"]
    p, q = [ms.mean_stress(rev.measure()["stress"])], [ms.triaxial_deviator(rev.measure()["stress"])]
    for D in zone_rates(h["time"], h["strain"], zone):
        for _ in range(h["every"]):
            m = rev.step(D, dt)
        p.append(float(ms.mean_stress(m["stress"])))
        q.append(float(ms.triaxial_deviator(m["stress"])))
    column_p = ms.mean_stress(h["stress"][:, zone])
    p = np.array(p)
    return dict(run=str(run_dir), zone=zone, n=n, scale=scale, recipe=recipe, seed=seed, boundary=boundary, e0=e0,
                packing=rev.meta["identity"], time=h["time"].tolist(), p=p.tolist(), q=q,
                column_p=column_p.tolist(), p_min=float(p.min() / p[0]), p_end=float(p[-1] / p[0]),
                column_p_min=float(column_p.min() / column_p[0]), column_p_end=float(column_p[-1] / column_p[0]),
                wall_s=time.time() - t0)


def report(rows, out: pathlib.Path) -> str:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    zones = sorted({r["zone"] for r in rows})
    fig, axes = plt.subplots(1, len(zones), figsize=(5 * len(zones), 4), squeeze=False)
    lines = ["| zone | REV (N, scale, recipe, seed; packing e / z) | p'/p'0 min / end | the column's own REV: min / end |",
             "|---|---|---|---|"]
    for ax, z in zip(axes[0], zones):
        first = True
        for r in sorted((r for r in rows if r["zone"] == z), key=lambda r: (r["n"], r["scale"], r["recipe"], r["seed"])):
            t = np.array(r["time"])
            if first:
                ax.plot(t, np.array(r["column_p"]) / 1e3, "k", lw=2, label="column run (its own REV, coupled)")
                first = False
            ax.plot(t, np.array(r["p"]) / 1e3, lw=1, label=f"N {r['n']} x{r['scale']:g} {r['recipe']} s{r['seed']}")
            pk = r["packing"]
            lines.append(f"| {z} | {r['n']}, {r['scale']:g}, {r['recipe']}, {r['seed']}; {pk['e']:.4f} / "
                         f"{pk['coordination']:.2f} | {r['p_min']:.3f} / {r['p_end']:.3f} | "
                         f"{r['column_p_min']:.3f} / {r['column_p_end']:.3f} |")
        ax.set(title=f"zone {z}", xlabel="time in the window (s)", ylabel="p' (kPa)")
        ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out / "replay.png", dpi=120)
    return "\n".join(lines)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("run", nargs="?", help="a DEM column's run directory (results.h5)")
    ap.add_argument("--zones", type=int, nargs="+", default=[0, 4, 9])
    ap.add_argument("--n", type=int, nargs="+", default=[300])
    ap.add_argument("--scale", type=float, nargs="+", default=[100.0])
    ap.add_argument("--recipe", nargs="+", default=["k0"], choices=("k0", "isotropic"))
    ap.add_argument("--boundary", default="periodic", choices=("periodic", "walls"))
    ap.add_argument("--seeds", type=int, nargs="+", default=[1])
    ap.add_argument("--out", default="runs/replay")
    ap.add_argument("--report", action="store_true")
    a = ap.parse_args(argv)
    out = pathlib.Path(a.out)
    path = out / "rows.jsonl"
    rows = rowfile.read(path)
    if a.report:
        print(report(rows, out))
        return
    done = {(r["run"], r["zone"], r["n"], r["scale"], r["recipe"], r["seed"], r["boundary"]) for r in rows}
    for z, n, s, rc, seed in itertools.product(a.zones, a.n, a.scale, a.recipe, a.seeds):
        if (a.run, z, n, s, rc, seed, a.boundary) in done:
            continue
        row = job(a.run, z, n, s, rc, seed, a.boundary)
        rowfile.append(path, row)
        print(f"zone {z} N {n} x{s:g} {rc} seed {seed}: p'/p'0 min {row['p_min']:.3f}, end {row['p_end']:.3f} "
              f"(column {row['column_p_min']:.3f} / {row['column_p_end']:.3f}); {row['wall_s']:.0f} s", flush=True)


if __name__ == "__main__":
    main()
