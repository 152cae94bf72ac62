"""The REVs' contact law against the paper's calibration test (issue 23, item 2): drained triaxial
compression at sigma_3 = 400 kPa from the two porosities of the paper's Fig. 12, n 0.388 and 0.41
(e0 0.634 and 0.695), to eps_a 20 %, next to two published Toyoura calibrations run on the same
driver: DM04 (Dafalias & Manzari 2004, Table 1: fitted to Verdugo & Ishihara 1996) and P2PSand
(Cheng & Detournay 2021, Itasca's Toyoura set). The paper's laboratory curves are not in the repo;
the two models stand in for Toyoura's drained response at these states.

Per curve: the peak stress ratio q/p' and friction angle, eps_a at the peak, the secant Young's modulus
at half the peak deviator (E50), eps_v at the peak and at 20 % (compression positive), and the largest
dilatancy rate -d eps_v / d eps_a.

    OMP_NUM_THREADS=1 .venv/bin/python -m studies.rev_calibration [--n 300] [--seeds 1 2 3] \
        [--scale 100] [--out runs/calibration]
    ... --report          # the table and runs/calibration/calibration.png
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

SIGMA_3 = 400e3                         # Pa
POROSITIES = (0.388, 0.41)              # the paper's Fig. 12
MAX_STRAIN = 0.20


def summarise(r) -> dict:
    """The curve's figures (compression-positive reports of ElementResult)."""
    eta = r.q / np.maximum(r.p, 1.0)
    k = int(np.argmax(eta))
    half = np.nonzero(r.q >= 0.5 * r.q.max())[0][0]
    rate = -np.gradient(r.eps_v, r.eps_a)
    step = max(1, len(r.eps_a) // 200)          # the curve, thinned to ~200 points
    return dict(eta_peak=float(eta[k]), phi_peak=math.degrees(math.asin(3 * eta[k] / (6 + eta[k]))),
                eps_a_peak=float(r.eps_a[k]), q_peak=float(r.q.max()),
                E50=float(r.q[half] / max(r.eps_a[half], 1e-12)), eps_v_peak=float(r.eps_v[k]),
                eps_v_end=float(r.eps_v[-1]), dilatancy_max=float(rate[len(rate) // 50:].max()),
                eta_end=float(eta[-1]), servo_error=float(r.servo_error),
                curve=dict(eps_a=r.eps_a[::step].tolist(), q=r.q[::step].tolist(), eps_v=r.eps_v[::step].tolist()))


def spec(e0: float, increment: float, max_strain: float, dt: float = 1.0) -> et.ElementTest:
    """dt (s per step) matters to the REVs only: the models are rate-independent."""
    return et.ElementTest(kind="triaxial", drainage="drained", p0=SIGMA_3, max_strain=max_strain,
                          strain_increment=increment, dt=dt, zone_data={"void_ratio": e0})


def rev_job(n, scale, seed, e0, increment, max_strain, inertial):
    from rev_yade import Pool
    from rev_yade.config import RevConfig
    t0 = time.time()
    cfg = RevConfig(n_particles=n, model=1, scale=scale, seed=seed)
    rate = inertial * math.sqrt(SIGMA_3 / cfg.density) / cfg.d50
    with Pool(cfg, backend="inline", n_workers=1) as pool:
        r = et.run(pool, spec(e0, increment, max_strain, increment / rate), engine="rev_yade")
        ident = pool.packing_info[0]["identity"]
    return dict(model=f"REV N {n} x {scale:g}", n=n, scale=scale, seed=seed, e0=e0, packing=ident,
                inertial_number=inertial, wall_s=time.time() - t0, **summarise(r))


def peer_job(name, e0, increment, max_strain):
    from p2psand import DM04, TOYOURA_DM04, P2PSand
    material = DM04(TOYOURA_DM04) if name == "DM04" else P2PSand()
    return dict(model=name, e0=e0, **summarise(et.run(material, spec(e0, increment, max_strain))))


def key(row) -> tuple:
    return row["model"], row.get("seed", 0), row["e0"]


def report(rows, out: pathlib.Path) -> str:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    lines = ["| e0 (n) | model, seed (packing e) | q/p' peak (phi') | eps_a at peak (%) | E50 (MPa) | "
             "eps_v at peak / at the end (%) | max -d eps_v/d eps_a | q/p' at the end |",
             "|---|---|---|---|---|---|---|---|"]
    e0s = sorted({r["e0"] for r in rows})
    fig, axes = plt.subplots(2, len(e0s), figsize=(5 * len(e0s), 7), sharex=True, squeeze=False)
    for j, e0 in enumerate(e0s):
        for r in sorted((r for r in rows if r["e0"] == e0), key=lambda r: (r["model"], r.get("seed", 0))):
            who = r["model"] + (f", {r['seed']} ({r['packing']['e']:.4f})" if "packing" in r else "")
            lines.append(f"| {e0} ({e0 / (1 + e0):.3f}) | {who} | {r['eta_peak']:.3f} ({r['phi_peak']:.1f}) | "
                         f"{100 * r['eps_a_peak']:.2f} | {r['E50'] / 1e6:.0f} | {100 * r['eps_v_peak']:+.2f} / "
                         f"{100 * r['eps_v_end']:+.2f} | {r['dilatancy_max']:.2f} | {r['eta_end']:.3f} |")
            c = r["curve"]
            style = dict(lw=2) if "packing" not in r else dict(lw=1, alpha=0.8)
            label = r["model"] + (f" s{r['seed']}" if "packing" in r else "")
            axes[0, j].plot(100 * np.array(c["eps_a"]), np.array(c["q"]) / 1e3, label=label, **style)
            axes[1, j].plot(100 * np.array(c["eps_a"]), 100 * np.array(c["eps_v"]), **style)
        axes[0, j].set(title=f"drained, sigma_3 400 kPa, e0 {e0} (n {e0 / (1 + e0):.3f})", ylabel="q (kPa)")
        axes[1, j].set(xlabel="eps_a (%)", ylabel="eps_v (%), contraction +")
        axes[0, j].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out / "calibration.png", dpi=120)
    return "\n".join(lines)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--n", type=int, nargs="+", default=[300])
    ap.add_argument("--scale", type=float, default=100.0)
    ap.add_argument("--seeds", type=int, nargs="+", default=[1])
    ap.add_argument("--increment", type=float, default=2e-4, help="eps_a per step")
    ap.add_argument("--inertial-number", type=float, default=1e-3)
    ap.add_argument("--max-strain", type=float, default=MAX_STRAIN, help="a smaller one: a quick look")
    ap.add_argument("--porosity", type=float, nargs="+", default=list(POROSITIES))
    ap.add_argument("--out", default="runs/calibration")
    ap.add_argument("--report", action="store_true")
    a = ap.parse_args(argv)
    out = pathlib.Path(a.out)
    path = out / "rows.jsonl"
    rows = rowfile.read(path)
    if a.report:
        print(report(rows, out))
        return
    done = {key(r) for r in rows}
    e0s = [round(n / (1 - n), 4) for n in a.porosity]
    rowfile.run(path, peer_job, [(name, e0, a.increment, a.max_strain) for e0 in e0s for name in ("DM04", "P2PSand")
                                 if (name, 0, e0) not in done])
    rowfile.run(path, rev_job, [(n, a.scale, seed, e0, a.increment, a.max_strain, a.inertial_number)
                                for n, seed, e0 in itertools.product(a.n, a.seeds, e0s)
                                if (f"REV N {n} x {a.scale:g}", seed, e0) not in done],
                say=lambda r: f"{r['model']} seed {r['seed']} e0 {r['e0']}: q/p' peak {r['eta_peak']:.3f} at "
                              f"{100 * r['eps_a_peak']:.1f} %, eps_v end {100 * r['eps_v_end']:+.2f} %; {r['wall_s']:.0f} s")


if __name__ == "__main__":
    main()
