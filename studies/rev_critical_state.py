"""The REVs' own critical state line against Toyoura's (issue 23, item 2): drained triaxial compression
from isotropic p'0 (30, 100, 400 kPa) to large strain, from a dense and a loose packing, so that the
critical void ratio is approached from both sides; e(p') and M = q/p' over eps_a 25-40 %.

Toyoura's critical state line, for comparison: e_cs = 0.934 - 0.019 (p'/p_a)^0.7 (Li & Wang 1998, J.
Geotech. Geoenviron. Eng. 124(12), fitted to Verdugo & Ishihara 1996; the constants of
Dafalias & Manzari 2004, Table 1, and of this project's TOYOURA_DM04), M_c 1.25.

    OMP_NUM_THREADS=1 .venv/bin/python -m studies.rev_critical_state --n 300 --p 30 100 400 \
        --e0 0.65 0.80 [--seeds 1] [--scale 100] [--jobs 2] [--out runs/critical_state]
    ... --report
"""
from __future__ import annotations

import argparse
import itertools
import math
import pathlib
import time

import numpy as np

from fvm.lab import element_test as et

from . import rows as rowfile

CS_FROM, CS_TO = 0.25, 0.40      # eps_a window of the critical state


def toyoura_e_cs(p: float) -> float:
    """Toyoura's critical void ratio at p' (Pa): Li & Wang (1998)."""
    return 0.934 - 0.019 * (p / 101.325e3) ** 0.7


def job(n, scale, seed, p0, e0, max_strain, increment, inertial, recipe, window=(CS_FROM, CS_TO)):
    from rev_yade import Pool
    from rev_yade.config import RevConfig
    t0 = time.time()
    cfg = RevConfig(n_particles=n, model=1, scale=scale, seed=seed, compaction=recipe)
    rate = inertial * math.sqrt(p0 / cfg.density) / cfg.d50
    spec = et.ElementTest(kind="triaxial", drainage="drained", p0=p0, max_strain=max_strain,
                          strain_increment=increment, dt=increment / rate, zone_data={"void_ratio": e0})
    with Pool(cfg, backend="inline", n_workers=1) as pool:
        r = et.run(pool, spec, engine="rev_yade")
        ident = pool.packing_info[0]["identity"]
        porosity_end = float(pool.measures()["porosity"][0])
    e_start = ident["e"]
    e = (1 + e_start) * np.exp(-np.asarray(r.eps_v)) - 1      # eps_v: sum of rate increments (logarithmic)
    cs = (r.eps_a >= window[0]) & (r.eps_a <= window[1])
    dil = float(np.polyfit(r.eps_a[cs], r.eps_v[cs], 1)[0])
    return dict(n=n, scale=scale, seed=seed, p0=p0, e0=e0, recipe=recipe, inertial_number=inertial, packing=ident,
                e_cs=float(e[cs].mean()), p_cs=float(np.mean(r.p[cs])), q_cs=float(np.mean(r.q[cs])),
                M=float(np.mean(r.q[cs] / r.p[cs])), dilatancy_end=dil, q_peak=float(r.q.max()),
                e_end_from_strain=float(e[-1]), e_end_measured=porosity_end / (1 - porosity_end),
                servo_error=float(r.servo_error), wall_s=time.time() - t0,
                curve=dict(eps_a=r.eps_a[::10].tolist(), q=r.q[::10].tolist(), p=r.p[::10].tolist(),
                           e=e[::10].tolist()))


def report(rows) -> str:
    out = ["| N, scale, seed | p'0 (kPa) | e0 (packing e) | e_cs (REV) | p'_cs (kPa) | Toyoura e_cs at p'_cs | "
           "e_cs - Toyoura | M | d eps_v / d eps_a at the end | q_peak / q_cs |",
           "|---|---|---|---|---|---|---|---|---|---|"]
    for r in sorted(rows, key=lambda r: (r["n"], r["scale"], r["p0"], r["e0"], r["seed"])):
        ty = toyoura_e_cs(r["p_cs"])
        out.append(f"| {r['n']}, {r['scale']:g}, {r['seed']} | {r['p0'] / 1e3:g} | {r['e0']} ({r['packing']['e']:.4f}) | "
                   f"{r['e_cs']:.4f} | {r['p_cs'] / 1e3:.1f} | {ty:.4f} | {r['e_cs'] - ty:+.4f} | {r['M']:.3f} | "
                   f"{r['dilatancy_end']:+.3f} | {r['q_peak'] / r['q_cs']:.2f} |")
    return "\n".join(out)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--n", type=int, nargs="+", default=[300])
    ap.add_argument("--scale", type=float, default=100.0)
    ap.add_argument("--seeds", type=int, nargs="+", default=[1])
    ap.add_argument("--p", type=float, nargs="+", default=[30.0, 100.0, 400.0], help="kPa")
    ap.add_argument("--e0", type=float, nargs="+", default=[0.65, 0.80])
    ap.add_argument("--max-strain", type=float, default=0.40)
    ap.add_argument("--increment", type=float, default=4e-4)
    ap.add_argument("--inertial-number", type=float, default=3e-3)
    ap.add_argument("--recipe", default="isotropic", choices=("isotropic", "k0"))
    ap.add_argument("--cs-window", type=float, nargs=2, default=[CS_FROM, CS_TO], metavar=("FROM", "TO"),
                    help="the eps_a window of the critical state (default: %(default)s)")
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument("--out", default="runs/critical_state")
    ap.add_argument("--report", action="store_true")
    a = ap.parse_args(argv)
    path = pathlib.Path(a.out) / "rows.jsonl"
    rows = rowfile.read(path)
    if a.report:
        print(report(rows))
        return
    done = {(r["n"], r["scale"], r["seed"], r["p0"], r["e0"]) for r in rows}
    todo = [(n, a.scale, s, p * 1e3, e0, a.max_strain, a.increment, a.inertial_number, a.recipe, tuple(a.cs_window))
            for n, p, e0, s in itertools.product(a.n, a.p, a.e0, a.seeds) if (n, a.scale, s, p * 1e3, e0) not in done]
    print(f"{len(todo)} jobs", flush=True)
    rowfile.run(path, job, todo, a.jobs, lambda row: (
        f"N {row['n']} seed {row['seed']} p0 {row['p0'] / 1e3:g} kPa e0 {row['e0']}: e_cs {row['e_cs']:.4f} at "
        f"p' {row['p_cs'] / 1e3:.1f} kPa (Toyoura {toyoura_e_cs(row['p_cs']):.4f}), M {row['M']:.3f}, "
        f"end dilatancy {row['dilatancy_end']:+.3f}; {row['wall_s']:.0f} s"))


if __name__ == "__main__":
    main()
