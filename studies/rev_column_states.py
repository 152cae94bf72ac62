"""Undrained (isochoric) triaxial compression and extension of REVs from the default column's own K0
states (issue 23, item 1): zones 1, 5 and 10 of configs/column_default_dem.toml (sigma'_v 88.5, 51.3
and 4.66 kPa, K0 0.5), to |eps_a| 5 % at inertial number ~1e-3, per N, size, recipe, boundary, seed.

Each row: the packing's identity and fabric (rev_yade.dem.structure.fabric), and per direction p'/p'0 at
its minimum, at |eps_a| 1 % and 5 %, the stress ratio q/p' at phase transformation (the p' minimum,
if p' rises after it), and the response: 'dilative' (p' never below 0.9 p'0 and above p'0 at 5 %),
'flow' (p' below 0.1 p'0 at some point), else 'contractive-dilative'.

    OMP_NUM_THREADS=1 .venv/bin/python -m studies.rev_column_states --n 300 1000 --seeds 1 2 3 \
        [--zones 1 5 10] [--scale 100] [--model 1] [--recipe k0 isotropic] [--boundary periodic] \
        [--e0 0.76] [--compaction-floor 0] [--compaction-rolling scaled full] [--jobs 2] [--out runs/column_states]
    ... --report          # the markdown table of what runs/column_states holds
"""
from __future__ import annotations

import argparse
import itertools
import json
import math
import pathlib
import time

import numpy as np

from fvm.lab import element_test as et
from rev_yade.config import COMPACTION_FLOOR

from . import rows as rowfile

GAMMA_BUOYANT = (1950.0 - 1000.0) * 9.81      # N/m3: the default column's effective unit weight
ZONE_DEPTH = {z: 10.5 - z for z in range(1, 11)}   # zone 1 at the base (centre 9.5 m deep)
DIRECTIONS = {"compression": 1, "extension": -1}


def first_at(eps, values, level):
    k = np.nonzero(np.abs(eps) >= level - 1e-12)[0]
    return float(values[k[0]]) if len(k) else None


def summarise(r, p0: float) -> dict:
    p, q, ea = np.asarray(r.p), np.asarray(r.q), np.asarray(r.eps_a)
    k = int(np.argmin(p))
    rises = k < len(p) - 1 and p[-1] > p[k] * 1.05
    pt = float(q[k] / p[k]) if rises and p[k] > 0 else None
    kind = ("dilative" if p.min() >= 0.9 * p0 and p[-1] > p0 else "flow" if p.min() < 0.1 * p0
            else "contractive-dilative")
    return dict(p_min=float(p.min() / p0), p_at_1pct=_ratio(first_at(ea, p, 0.01), p0),
                p_at_5pct=_ratio(first_at(ea, p, 0.05), p0), eta_pt=pt, eps_a_pt=float(ea[k]) if rises else None,
                response=kind, q_end=float(q[-1]), servo_error=float(r.servo_error))


def _ratio(v, p0):
    return None if v is None else v / p0


def job(n, model, scale, recipe, boundary, seed, zone, e0, inertial, damping, preshear=0, floor=COMPACTION_FLOOR,
        rolling="scaled", max_strain=0.05):
    from rev_yade import Pool
    from rev_yade.config import RevConfig
    from rev_yade.dem.packing import load_or_prepare
    from rev_yade.dem.structure import fabric
    t0 = time.time()
    cfg = RevConfig(n_particles=n, model=model, scale=scale, seed=seed, compaction=recipe, boundary=boundary,
                    damping=damping, preshear=preshear, compaction_floor=floor, compaction_rolling=rolling)
    sigma_v = GAMMA_BUOYANT * ZONE_DEPTH[zone]
    p0 = sigma_v * 2 / 3
    goal = np.diag([-0.5 * sigma_v, -0.5 * sigma_v, -sigma_v])
    rev, _ = load_or_prepare(cfg, goal, e0, seed)
    row = dict(n=n, model=model, scale=scale, recipe=recipe, boundary=boundary, seed=seed, zone=zone, e0=e0,
               sigma_v=sigma_v, inertial_number=inertial, damping=damping, preshear=preshear, compaction_floor=floor,
               compaction_rolling=cfg.compaction_rolling,
               packing=rev.meta["identity"],
               fabric=fabric(rev))
    rate = inertial * math.sqrt(p0 / cfg.density) / cfg.d50
    increment = 2.5e-5
    for name, sign in DIRECTIONS.items():
        spec = et.ElementTest(kind="triaxial", drainage="isochoric", p0=p0, K0=0.5, direction=sign, max_strain=max_strain,
                              strain_increment=increment, dt=increment / rate, zone_data={"void_ratio": e0})
        with Pool(cfg, backend="inline", n_workers=1) as pool:
            r = et.run(pool, spec, engine="rev_yade")
        row[name] = summarise(r, p0)
    if max_strain != 0.05:
        row["max_strain"] = max_strain
    row["wall_s"] = time.time() - t0
    return row


def packing_fabric(row) -> dict:
    """The fabric of a row's packing, loaded from the cache by its key."""
    from rev_yade.config import RevConfig
    from rev_yade.dem.packing import find
    from rev_yade.dem.scene import Rev
    from rev_yade.dem.structure import fabric
    cfg = RevConfig(n_particles=row["n"], model=row["model"], scale=row["scale"], seed=row["seed"],
                    compaction=row["recipe"], boundary=row["boundary"], damping=row["damping"],
                    preshear=row.get("preshear", 0), compaction_floor=row.get("compaction_floor", COMPACTION_FLOOR),
                    compaction_rolling=row.get("compaction_rolling", "scaled"))
    return fabric(Rev.from_bytes(cfg, find(cfg, row["packing"]["key"])[0]))


def key(row) -> tuple:
    return (*(row.get(k, 0) for k in ("n", "model", "scale", "recipe", "boundary", "seed", "zone", "e0",
                                      "inertial_number", "damping", "preshear")),
            row.get("compaction_floor", COMPACTION_FLOOR), row.get("compaction_rolling", "scaled"))


def prep_note(row) -> str:
    """How the row's packings were compacted where not as the engine's default: another floor, other rolling."""
    floor, rolling = row.get("compaction_floor", COMPACTION_FLOOR), row.get("compaction_rolling", "scaled")
    return ("" if floor == COMPACTION_FLOOR else f", floor {floor / 1e3:g} kPa") + \
        ("" if rolling == "scaled" else f", rolling {rolling} while compacting")


def fmt(v, spec=".3f"):
    return "-" if v is None else format(v, spec)


def report(rows) -> str:
    lines = ["| zone (sigma'_v) | N, model x scale, recipe, boundary, seed | packing e / z (mech.) / anisotropy | "
             "compression: min / 1 % / 5 %, eta_PT, response | extension: min / 1 % / 5 %, eta_PT, response |",
             "|---|---|---|---|---|"]
    for r in sorted(rows, key=lambda r: (r["e0"], -r["zone"], r["n"], r["scale"], r["recipe"], r["boundary"], r["seed"])):
        cells = []
        for d in DIRECTIONS:
            s = r[d]
            cells.append(f"{fmt(s['p_min'])} / {fmt(s['p_at_1pct'])} / {fmt(s['p_at_5pct'])}, "
                         f"{fmt(s['eta_pt'], '.2f')}, {s['response']}")
        pk, fb = r["packing"], r["fabric"]
        lines.append(f"| {r['zone']} ({r['sigma_v'] / 1e3:.3g} kPa), e0 {r['e0']} | {r['n']}, "
                     f"{r['model']} x {r['scale']:g}, "
                     f"{r['recipe']}{' + %d pre-shear' % r['preshear'] if r.get('preshear') else ''}"
                     f"{prep_note(r)}, {r['boundary']}, "
                     f"{r['seed']} | {pk['e']:.4f} / {pk['mechanical_coordination']:.2f}"
                     f" / {fb.get('anisotropy', float('nan')):.3f} | {cells[0]} | {cells[1]} |")
    return "\n".join(lines)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--n", type=int, nargs="+", default=[300])
    ap.add_argument("--model", type=int, default=1)
    ap.add_argument("--scale", type=float, nargs="+", default=[100.0])
    ap.add_argument("--recipe", nargs="+", default=["k0"], choices=("k0", "isotropic"))
    ap.add_argument("--boundary", nargs="+", default=["periodic"], choices=("periodic", "walls"))
    ap.add_argument("--seeds", type=int, nargs="+", default=[1])
    ap.add_argument("--zones", type=int, nargs="+", default=[1, 5, 10])
    ap.add_argument("--e0", type=float, nargs="+", default=[0.76])
    ap.add_argument("--inertial-number", type=float, default=1e-3)
    ap.add_argument("--damping", type=float, default=0.6)
    ap.add_argument("--preshear", type=int, nargs="+", default=[0], help="RevConfig.preshear cycles")
    ap.add_argument("--compaction-floor", type=float, default=COMPACTION_FLOOR / 1e3,
                    help="kPa: RevConfig.compaction_floor (0: each packing compacted at its own stress, "
                         "as the default column)")
    ap.add_argument("--compaction-rolling", nargs="+", default=["scaled"],
                    help="RevConfig.compaction_rolling: scaled (mu_r mu_c / mu), zero, full (mu_r) or a number")
    ap.add_argument("--max-strain", type=float, default=0.05, help="|eps_a| to stop at (a smaller one: a quick "
                                                                   "look; its rows are not those of 5 %%)")
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument("--out", default="runs/column_states")
    ap.add_argument("--report", action="store_true")
    ap.add_argument("--refabric", action="store_true", help="recompute every row's fabric from its cached packing")
    a = ap.parse_args(argv)
    path = pathlib.Path(a.out) / "rows.jsonl"
    rows = rowfile.read(path)
    if a.report:
        print(report(rows))
        return
    if a.refabric:
        path.write_text("".join(json.dumps(dict(r, fabric=packing_fabric(r))) + "\n" for r in rows))
        return
    done = {key(r) for r in rows if r.get("max_strain", 0.05) == a.max_strain}
    todo = [c for c in itertools.product(a.n, [a.model], a.scale, a.recipe, a.boundary, a.seeds, a.zones, a.e0,
                                         [a.inertial_number], [a.damping], a.preshear,
                                         [a.compaction_floor * 1e3], a.compaction_rolling) if c not in done]
    todo = [(*c, a.max_strain) for c in todo]
    print(f"{len(todo)} jobs ({len(done)} done)", flush=True)
    rowfile.run(path, job, todo, a.jobs, lambda row: (
        f"N {row['n']} x{row['scale']:g} {row['recipe']} {row['boundary']} seed {row['seed']} zone {row['zone']} "
        f"e0 {row['e0']}: compression p' min {row['compression']['p_min']:.3f} ({row['compression']['response']}), "
        f"extension p' min {row['extension']['p_min']:.3f} ({row['extension']['response']}); {row['wall_s']:.0f} s"))


if __name__ == "__main__":
    main()
