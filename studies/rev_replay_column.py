"""Candidate REVs driven along the strain histories of a DEM column run (issue 23, item 3): does a
larger REV, or another size scale or recipe, hold p' where the column's own 300-sphere REV lost it?

Each job: a packing of the run's REV config with the candidate's N, scale, recipe, seed and boundary
over it, prepared for the goal stress and e0 of the column's own packing of that zone (so the
column's own REV, N and all unchanged, is that very packing: the control), then the zone's recorded
strain rate between result rows held for the row's macro steps, recording p' and q per row. Compared
with the column's own p'(t) for that zone. Decoupled: the replayed REV's stress does not act back on
the column, so where it differs from the column's, the difference is the REV's.

    OMP_NUM_THREADS=1 .venv/bin/python -m studies.rev_replay_column runs/column/rev_yade \
        --n 300 1000 --scale 100 --recipe k0 [--zones 0 4 9] [--seeds 1] [--out runs/replay]
    ... --out runs/replay --report     # table and figure (runs/replay/replay.png)
"""
from __future__ import annotations

import argparse
import functools
import itertools
import json
import pathlib
import time
import tomllib

import numpy as np

from fvm.io import results
from fvm.io.plots import provenance
from fvm.material import measures as ms

from . import rows as rowfile


@functools.lru_cache(maxsize=None)
def history(run: str) -> dict:
    """A DEM column run's results.h5 (`fvm.io.results.read`), read once per process."""
    return results.read(pathlib.Path(run) / "results.h5")


def column_q(run: str, zone: int) -> np.ndarray:
    """The column zone's signed deviator q(t) (Pa, compression positive)."""
    return ms.triaxial_deviator(history(run)["zones/effective_stress"][:, zone])


def zone_rates(t: np.ndarray, strain: np.ndarray, zone: int) -> np.ndarray:
    """The zone's symmetric strain rate [rows - 1, 3, 3] (1/s) between result rows (time t [rows] s,
    zone strains [rows, nz, 3, 3])."""
    D = (strain[1:, zone] - strain[:-1, zone]) / np.diff(t)[:, None, None]
    return 0.5 * (D + D.transpose(0, 2, 1))


def column_goal(cfg, key: str):
    """The goal stress [3, 3] (Pa) the column's own packing ``key`` was prepared for (its .json, in the
    cache or data/packings), so every candidate starts where the column's REV did; None if not found."""
    for where in (cfg.cache_path(), cfg.library_path()):
        f = where / f"{key}.json"
        if f.is_file():
            return np.array(json.loads(f.read_text())["meta"]["goal"])
    return None


def job(run, zone, n, scale, recipe, seed, boundary, model=1):
    import dataclasses

    from fvm.spec import config as cfgmod
    from rev_yade.engine import RevEngine, initial_void_ratio
    from rev_yade.dem.packing import load_or_prepare
    t0 = time.time()
    h = history(run)
    text = h["attrs"]["config"]
    table = cfgmod.parse(tomllib.loads(text), text=text).material
    e0 = initial_void_ratio(table)
    # the run's own REV config (compaction floor, damping, ...) with the candidate's size and recipe over it
    cfg = dataclasses.replace(RevEngine._rev_config(table), n_particles=n, model=model, scale=scale, seed=seed,
                              compaction=recipe, boundary=boundary)
    stress, every = h["zones/effective_stress"], int(h["attrs"]["record_every_steps"])
    goal = column_goal(cfg, provenance(h)[zone]["key"])
    if goal is None:
        goal = 0.5 * (stress[0, zone] + stress[0, zone].T)
    rev, _ = load_or_prepare(cfg, goal, e0, seed)
    p, q = [ms.mean_stress(rev.measure()["stress"])], [ms.triaxial_deviator(rev.measure()["stress"])]
    # each row's own macro step (the host's dt varies), so the replayed strain increments are the recorded ones
    for D, dt in zip(zone_rates(h["time"], h["zones/strain"], zone), np.diff(h["time"]) / every):
        for _ in range(every):
            m = rev.step(D, dt)
        p.append(float(ms.mean_stress(m["stress"])))
        q.append(float(ms.triaxial_deviator(m["stress"])))
    return dict(run=str(run), zone=zone, n=n, model=model, scale=scale, recipe=recipe, seed=seed, boundary=boundary,
                e0=e0, packing=rev.meta["identity"], time=h["time"].tolist(), p=p, q=q,
                column_p=ms.mean_stress(stress[:, zone]).tolist(), wall_s=time.time() - t0)


EARLY = 0.25     # s: the default window's opening (its taper and first half-cycles), before its strongest pulse


def marks(t, p, q) -> str:
    """p'/p'0 at the first q <= 0 (the first unloading from K0), at its minimum over t < EARLY, when p'
    first falls below 0.1 p'0, and at the end."""
    t, r, q = np.asarray(t), np.asarray(p) / p[0], np.asarray(q)
    i, j = np.nonzero(q <= 0)[0], np.nonzero(r < 0.1)[0]
    return (f"{r[i[0]]:.2f}" if len(i) else "-") + f" / {_ratio(r[t < EARLY].min())} / " + \
        (f"{t[j[0]]:.3f} s" if len(j) else "never") + f" / {_ratio(r[-1])}"


def _ratio(x) -> str:
    return f"{round(float(x), 3) + 0.0:.3f}"      # + 0.0: no '-0.000' for a p' of -1e-18


def size(row) -> str:
    """The grains: 'x S' for model 1 (Toyoura's curve times S), 'model 2' (the curve as is)."""
    return "model 2" if row.get("model", 1) == 2 else f"x{row['scale']:g}"


def key(row) -> tuple:
    return row["run"], row["zone"], row["n"], row.get("model", 1), row["scale"], row["recipe"], row["seed"], row["boundary"]


def report(rows, out: pathlib.Path) -> str:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    zones = sorted({r["zone"] for r in rows})
    fig, axes = plt.subplots(1, len(zones), figsize=(5 * len(zones), 4), squeeze=False)
    lines = ["| zone | REV (N, size, recipe, seed; packing key, e, z mech.) | replayed: p'/p'0 at the first q = 0 / "
             f"min for t < {EARLY:g} s / p' < 0.1 p'0 first / p'/p'0 at the end | the column's zone, coupled: the same |",
             "|---|---|---|---|"]
    for ax, z in zip(axes[0], zones):
        first = True
        for r in sorted((r for r in rows if r["zone"] == z), key=lambda r: (r["n"], size(r), r["recipe"], r["seed"])):
            t = np.array(r["time"])
            column = marks(t, r["column_p"], column_q(r["run"], z))
            if first:
                ax.plot(t, np.array(r["column_p"]) / 1e3, "k", lw=2, label="the column's zone (its own REV, coupled)")
                first = False
            ax.plot(t, np.array(r["p"]) / 1e3, lw=1, label=f"N {r['n']} {size(r)} {r['recipe']} s{r['seed']}")
            pk = r["packing"]
            lines.append(f"| {z} | {r['n']}, {size(r)}, {r['recipe']}, {r['seed']}; {pk['key'][:8]}, {pk['e']:.4f}, "
                         f"{pk['mechanical_coordination']:.2f} | {marks(t, r['p'], r['q'])} | {column} |")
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
    ap.add_argument("--model", type=int, default=1, choices=(1, 2), help="2: Toyoura's curve as is (--scale unused)")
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
    done = {key(r) for r in rows}
    todo = [(a.run, z, n, s, rc, seed, a.boundary, a.model)
            for z, n, s, rc, seed in itertools.product(a.zones, a.n, a.scale, a.recipe, a.seeds)
            if (a.run, z, n, a.model, s, rc, seed, a.boundary) not in done]
    rowfile.run(path, job, todo, say=lambda r: (
        f"zone {r['zone']} N {r['n']} {size(r)} {r['recipe']} seed {r['seed']}: replayed "
        f"{marks(r['time'], r['p'], r['q'])}, "
        f"the column {marks(r['time'], r['column_p'], column_q(a.run, r['zone']))} (p'/p'0 at the first q = 0 / "
        f"min for t < {EARLY:g} s / p' < 0.1 p'0 first / end); {r['wall_s']:.0f} s"))


if __name__ == "__main__":
    main()
