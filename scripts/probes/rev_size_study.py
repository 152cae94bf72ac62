"""REV size study at the paper's void ratios (issue 14): a queue of jobs, each writing its result to
<out>/jobs/<job>.json when it finishes; a rerun skips finished jobs, so a killed study resumes.

Jobs per (N, seed), periodic REVs of size model 1 (Dr -> e0 on e_min 0.6 / e_max 1.0, the paper's):
  gmax      small-strain shear modulus at 50 kPa isotropic, Dr 0.59 (e0 0.764), x10 grains;
  qcs       drained triaxial compression at 100 kPa to 40 %, Dr 0.59: q_cs = mean q over 20-40 %;
  cyc66 / cyc59   the two undrained cyclic cases (Dr 0.66 / CSR 0.147, Dr 0.59 / CSR 0.163,
            p'0 60 kPa), capped at --max-cycles (studies/rev_cyclic.py), x10 grains;
  rest_z{1,5,10}_{iso,lat}   the K0 state of the default column's zones 1, 5, 10 (sigma'_v 88.5,
            51.3, 4.66 kPa, K0 0.5, Dr 0.60) held 0.5 s at the column's macro step with the column's
            REVs (x100 grains): 'iso' at zero strain rate, 'lat' at constant mean lateral total stress
            and zero vertical strain with the column's Biot modulus 2 GPa, 'creep' at constant
            vertical and mean lateral total stress with that Biot modulus (a zone of the column at
            rest: its weight and its neighbours hold its total stresses).

    OMP_NUM_THREADS=1 nohup .venv/bin/python scripts/probes/rev_size_study.py --n 300 1000 --seeds 1 2 3 \\
        --out runs/rev_size --stream 0 --streams 2 > runs/rev_size/stream0.log 2>&1 &
    .venv/bin/python scripts/probes/rev_size_study.py --out runs/rev_size --report    # the tables
"""
from __future__ import annotations

import argparse
import json
import time
import traceback
from pathlib import Path

import numpy as np

from fvm.lab import element_test as et
from fvm.material import measures as ms
from rev_yade import Pool, testing
from rev_yade.config import RevConfig

E_LIMITS = (0.6, 1.0)
ZONES = {1: 9.5, 5: 5.5, 10: 0.5}        # default column: zone -> depth of its centre (m)
BUOYANT_WEIGHT = (1950.0 - 1000.0) * 9.81  # N/m3 below the water table at the surface
COLUMN_DT = 4.5e-4                       # s, the default DEM column's macro step (0.9 x tet height / V_P)
REST_STRAIN_CAP = 1e-6                   # largest strain step of the at-rest servo (the DEM's noise
                                         # otherwise teaches the secant servo a near-zero shear modulus)
KINDS = ("gmax", "qcs", "rest_z10_iso", "rest_z10_lat", "rest_z5_iso", "rest_z5_lat", "rest_z1_iso",
         "rest_z1_lat", "rest_z10_creep", "rest_z5_creep", "rest_z1_creep", "cyc59", "cyc66")


def e0(dr: float) -> float:
    return float(ms.void_ratio(dr, *E_LIMITS))


def job_gmax(n, seed, args):
    cfg = RevConfig(n_particles=n, model=args.model, scale=10.0, seed=seed)
    shear = np.zeros((3, 3))
    shear[0, 2] = shear[2, 0] = 1.0
    with Pool(cfg, backend="inline", n_workers=1) as pool:
        pool.initialize(-50e3 * np.eye(3)[None], void_ratio=e0(0.59))
        c = pool.probe(shear, strain=1e-6)[0]
        return {"G_MPa": float(c[0, 2] / 2 / 1e6), "e0": e0(0.59), "p_kPa": 50.0}


def job_qcs(n, seed, args):
    r = testing.drained_triaxial("periodic", e0(0.59), max_strain=0.40, increment=4e-4, n_particles=n, seed=seed)
    late = r.eps_a > 0.2
    return {"q_cs_kPa": float(np.mean(r.q[late]) / 1e3), "q_peak_kPa": float(r.q.max() / 1e3),
            "p_cs_kPa": float(np.mean(r.p[late]) / 1e3), "eps_v_end": float(r.eps_v[-1]), "e0": e0(0.59)}


def job_cyclic(n, seed, args, case):
    from studies import rev_cyclic
    out = Path(args.out) / "cyclic" / f"N{n}{tag(args)}_s{seed}"
    rev_cyclic.main(["--n", str(n), "--seed", str(seed), "--case", case, "--max-cycles", str(args.max_cycles),
                     "--model", str(args.model), "--damping", str(args.damping), "--boundary", args.boundary,
                     "--e-shift", str(args.e_shift), "--compaction-rolling", args.compaction_rolling,
                     "--out", str(out)])
    s = json.loads((out / "summary.json").read_text())[case]
    from fvm.lab.element_test import read_columns
    cols, _ = read_columns(out / f"{case}.h5")
    ends = [float(cols["p"][np.searchsorted(cols["cycle"], k)] / 60e3) for k in range(1, 11)
            if k <= cols["cycle"][-1]]
    return {**{k: s[k] for k in ("events", "p_min_over_p0", "servo_error", "overshoot", "e0", "csr", "wall_s")},
            "p_over_p0_end_of_cycles_1_10": ends, "cycles_run": float(cols["cycle"][-1])}


def job_rest(n, seed, args, zone, coupling):
    cfg = RevConfig(n_particles=n, model=1, scale=100.0, seed=seed, compaction=args.compaction)
    sv = BUOYANT_WEIGHT * ZONES[zone]
    spec = et.ElementTest(kind="creep" if coupling == "creep" else "hold",
                          drainage="isochoric" if coupling == "iso" else "biot", biot_modulus=2e9,
                          p0=sv * (1 + 2 * 0.5) / 3, K0=0.5, dt=COLUMN_DT, max_steps=int(round(0.5 / COLUMN_DT)),
                          strain_cap=REST_STRAIN_CAP,
                          zone_data={"void_ratio": e0(0.60)})
    with Pool(cfg, backend="inline", n_workers=1) as pool:
        r = et.run(pool, spec, engine="rev_yade")
    p = r.p
    return {"sigma_v_kPa": sv / 1e3, "p0_kPa": float(p[0] / 1e3), "p_end_kPa": float(p[-1] / 1e3),
            "p_drift": float(p[-1] / p[0] - 1), "p_max_abs_change": float(np.abs(p / p[0] - 1).max()),
            "q_end_kPa": float(r.q[-1] / 1e3), "eps_v_end": float(r.eps_v[-1]), "e0": e0(0.60)}


def tag(args) -> str:
    """Job-name suffix of a variant (damping, boundary) of the default REV; '' for the default."""
    return ((f"_m{args.model}" if args.model != 1 else "")
            + (f"_d{args.damping:g}" if args.damping != RevConfig.damping else "")
            + (f"_{args.boundary}" if args.boundary != "periodic" else "")
            + (f"_de{args.e_shift:g}" if args.e_shift else "")
            + (f"_r{args.compaction_rolling}" if args.compaction_rolling != "scaled" else ""))


def run_job(name, n, seed, args):
    if name == "gmax":
        return job_gmax(n, seed, args)
    if name == "qcs":
        return job_qcs(n, seed, args)
    if name.startswith("cyc"):
        return job_cyclic(n, seed, args, {"cyc66": "cyclic_Dr0.66_CSR0.147", "cyc59": "cyclic_Dr0.59_CSR0.163"}[name])
    _, z, coupling = name.split("_")
    return job_rest(n, seed, args, int(z[1:]), coupling)


def jobs(args):
    todo = [(kind, n, s) for n in args.n for kind in args.kinds for s in args.seeds]
    return todo[args.stream::args.streams]


def _spread(values) -> str:
    v = np.asarray(values, float)
    if len(v) == 0:
        return "-"
    text = ", ".join(f"{x:.3g}" for x in v)
    if len(v) > 1:
        text += f" (mean {v.mean():.3g}, {np.abs(v / v.mean() - 1).max():+.0%} at most)"
    return text


def _cyclic(rows, cap) -> str:
    """Cycles to p' < 5 % p'0 per seed ('>N' if not reached in the N cycles the job ran, ``cap`` for
    jobs that do not record it; with p' min / p'0) and their spread when all reached."""
    counts = [r["events"].get("N_liquefaction") for r in rows]
    shown = ", ".join(f"{c:.2f}" if c is not None else
                      f">{round(r.get('cycles_run', cap)):g} (p' min {r['p_min_over_p0']:.2f})"
                      for c, r in zip(counts, rows))
    if len(counts) > 1 and all(c is not None for c in counts):
        v = np.array(counts)
        shown += f" (mean {v.mean():.3g}, {np.abs(v / v.mean() - 1).max():+.0%} at most)"
    return shown


def report(out: Path, max_cycles: float = 40):
    """Every job as JSON, then one markdown row per (job, N): values per seed, mean, largest deviation."""
    results = {}
    for f in sorted((out / "jobs").glob("*.json")):
        d = json.loads(f.read_text())
        results.setdefault(d["job"], {}).setdefault(d["n"], {})[d["seed"]] = d
    print("| job | N | seeds | result per seed |\n|---|---|---|---|")
    for kind, by_n in sorted(results.items()):
        for n, by_seed in sorted(by_n.items()):
            ok = [v["result"] for _, v in sorted(by_seed.items()) if "result" in v]
            failed = [s for s, v in sorted(by_seed.items()) if "result" not in v]
            if kind.startswith("gmax"):
                text = "Gmax (MPa) " + _spread([r["G_MPa"] for r in ok])
            elif kind.startswith("qcs"):
                text = "q_cs (kPa) " + _spread([r["q_cs_kPa"] for r in ok])
            elif kind.startswith("cyc"):
                text = "cycles to p' < 5 %: " + _cyclic(ok, max_cycles)
            else:
                text = "largest abs(p'/p'0 - 1) " + _spread([r["p_max_abs_change"] for r in ok])
            seeds = ", ".join(str(s) for s in sorted(by_seed))
            print(f"| {kind} | {n} | {seeds} | {text}{f'; failed: seeds {failed}' if failed else ''} |")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--n", type=int, nargs="+", default=[300])
    ap.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3])
    ap.add_argument("--kinds", nargs="+", default=list(KINDS), choices=KINDS)
    ap.add_argument("--max-cycles", type=float, default=40)
    ap.add_argument("--compaction", default="isotropic", choices=("isotropic", "k0"),
                    help="packing recipe of the at-rest jobs (rev_yade.dem.packing.compact)")
    ap.add_argument("--model", type=int, default=1, choices=(1, 2),
                    help="REV size model of the gmax and cyclic jobs: 1 = Toyoura x 10, 2 = Toyoura as is "
                         "(the paper's 7000-sphere REV; its jobs are named _m2)")
    ap.add_argument("--damping", type=float, default=RevConfig.damping,
                    help="Cundall damping of the cyclic jobs' REVs (a variant: its jobs are named _d<value>)")
    ap.add_argument("--boundary", default="periodic", choices=("periodic", "walls"),
                    help="boundary of the cyclic jobs' REVs (a variant: its jobs are named _walls)")
    ap.add_argument("--e-shift", type=float, default=0.0,
                    help="added to the cyclic jobs' e0 (a variant: its jobs are named _de<value>)")
    ap.add_argument("--compaction-rolling", default="scaled", choices=("scaled", "zero", "full"),
                    help="rolling friction while compacting the cyclic jobs' REVs (jobs named _r<value>)")
    ap.add_argument("--stream", type=int, default=0)
    ap.add_argument("--streams", type=int, default=1)
    ap.add_argument("--out", default="runs/rev_size")
    ap.add_argument("--report", action="store_true")
    args = ap.parse_args(argv)
    out = Path(args.out)
    if args.report:
        return report(out, args.max_cycles)
    (out / "jobs").mkdir(parents=True, exist_ok=True)
    todo = jobs(args)
    for i, (kind, n, seed) in enumerate(todo):
        path = out / "jobs" / f"{kind}{tag(args)}_N{n}_s{seed}.json"
        if path.exists():
            continue
        t0 = time.time()
        print(f"[{i + 1}/{len(todo)}] {kind} N {n} seed {seed} ...", flush=True)
        record = {"job": kind + tag(args), "n": n, "seed": seed, "damping": args.damping, "boundary": args.boundary}
        try:
            record["result"] = run_job(kind, n, seed, args)
        except Exception as exc:   # a packing that cannot be prepared is a result too
            record["error"] = f"{type(exc).__name__}: {exc}"
            traceback.print_exc()
        record["wall_s"] = time.time() - t0
        path.write_text(json.dumps(record, indent=1))
        print(f"    {json.dumps(record)[:400]}", flush=True)


if __name__ == "__main__":
    main()
