"""Issue-4 report on one REV specimen: Gmax at four pressures, drained triaxial at five rates.

One packing is prepared at p' = 50 kPa (isotropic, e0) and loaded in stages to 100, 200 and
400 kPa by the servo (as in a resonant-column test). At each stage a quasi-static simple-shear probe
gives Gmax (`Rev.probe`: gamma_xz = 1e-5 between two quiet spells of 2000 DEM steps, checked
against 1000), G = d tau / d gamma. From the 400 kPa state,
drained triaxial compression (sigma_3 held, fvm.element_test) at five strain rates spanning
I = 1e-3 .. 1e-1: q-eps_a, eps_v-eps_a and the inertial term's share of q.

    OMP_NUM_THREADS=1 .venv/bin/python scripts/probes/rev_report.py --n 7000 --model 2 --out runs/rev_report_7000
    (small and quick: --n 300 --model 1 --scale 10)

Writes <out>/rev_report.json after every item (a crash loses nothing done), the stage scenes
<out>/stage_<p>kPa.scene and <out>/rev_report.png.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import time
from pathlib import Path

import numpy as np

os.environ["OMP_NUM_THREADS"] = "1"

from fvm.lab import element_test as et  # noqa: E402
from fvm.material import measures  # noqa: E402
from rev_yade import RevConfig  # noqa: E402
from rev_yade.dem.packing import load_or_prepare, prep_budget  # noqa: E402
from rev_yade.dem.scene import Rev  # noqa: E402

PRESSURES = (50e3, 100e3, 200e3, 400e3)
RATES_I = (1e-3, 3e-3, 1e-2, 3e-2, 1e-1)


class OneRev:
    """A single prepared REV behind the Material protocol (moduli fixed at the start, as the pool)."""

    def __init__(self, cfg: RevConfig, data: bytes):
        self.rev = Rev.from_bytes(cfg, data, damping=cfg.damping)
        self._moduli = tuple(np.array([v]) for v in self.rev.affine_moduli())
        self.last: dict = {}

    def initialize(self, stress, **zone_data):
        pass

    def step(self, strain_rate, dt, spin=None):
        grad = strain_rate[0] if spin is None else strain_rate[0] + spin[0]
        self.last = self.rev.step(grad, dt)
        return self.last["stress"][None]

    def moduli(self):
        return self._moduli

    def close(self):
        pass


def gmax(rev: Rev) -> dict:
    """Quasi-static shear modulus (Pa) from a gamma_xz = 1e-5 probe (`Rev.probe`), relaxed 2000 and 1000 steps."""
    shear = np.zeros((3, 3))
    shear[0, 2] = shear[2, 0] = 0.5                 # unit engineering shear strain gamma_xz
    return dict(G=float(rev.probe(shear, 1e-5, 2000)[0, 2]), G_after_1000=float(rev.probe(shear, 1e-5, 1000)[0, 2]))


def triaxial(cfg: RevConfig, data: bytes, inertial_number: float, max_strain: float, p: float = 400e3) -> dict:
    mat = OneRev(cfg, data)
    rate = inertial_number * math.sqrt(p / cfg.density) / cfg.d50
    inc = 5e-4
    spec = et.ElementTest(kind="triaxial", drainage="drained", p0=p, max_strain=max_strain,
                          strain_increment=inc, dt=inc / rate)
    shares, ii = [], []
    step = mat.step

    def observed(*a, **k):
        s = step(*a, **k)
        m = mat.last
        shares.append(float(measures.deviatoric_stress(m["stress_inertial"]) / max(measures.deviatoric_stress(m["stress"]), 1.0)))
        ii.append(float(m["inertial_number"]))
        return s
    mat.step = observed
    r = et.run(mat, spec, engine="rev_yade")
    k = int(np.argmax(r.q))
    return dict(I_nominal=inertial_number, strain_rate=rate, I_mean=float(np.nanmean(ii)), q_peak=float(r.q[k]),
                eps_a_peak=float(r.eps_a[k]), eps_v_end=float(r.eps_v[-1]), q_end=float(r.q[-1]),
                inertial_share_mean=float(np.mean(shares[len(shares) // 2:])), servo_error=r.servo_error,
                eps_a=r.eps_a[::2].tolist(), q=r.q[::2].tolist(), eps_v=r.eps_v[::2].tolist(),
                inertial_share=([float("nan")] + shares)[::2])  # aligned with eps_a


def plot(out: dict, path: Path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(1, 4, figsize=(17, 4))
    g = out["gmax"]
    ax[0].loglog([r["p"] / 1e3 for r in g], [r["G"] / 1e6 for r in g], "o-")
    ax[0].set(xlabel="p' (kPa)", ylabel="Gmax (MPa)", title=f"N={out['n_particles']}, model {out['model']}")
    for row in out["triaxial"]:
        lab = f"I={row['I_nominal']:.0e}"
        ax[1].plot(np.array(row["eps_a"]) * 100, np.array(row["q"]) / 1e3, label=lab)
        ax[2].plot(np.array(row["eps_a"]) * 100, np.array(row["eps_v"]) * 100, label=lab)
        n = min(len(row["eps_a"]), len(row["inertial_share"]))
        ax[3].plot(np.array(row["eps_a"][:n]) * 100, np.array(row["inertial_share"][:n]) * 100, label=lab)
    ax[1].set(xlabel="eps_a (%)", ylabel="q (kPa)", title="drained triaxial, sigma_3 = 400 kPa")
    ax[2].set(xlabel="eps_a (%)", ylabel="eps_v (%, contraction +)")
    ax[3].set(xlabel="eps_a (%)", ylabel="inertial term / q (%)", yscale="symlog")
    ax[1].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=100)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--n", type=int, default=7000)
    ap.add_argument("--model", type=int, default=2)
    ap.add_argument("--scale", type=float, default=10.0)
    ap.add_argument("--e0", type=float, default=0.63)
    ap.add_argument("--max-strain", type=float, default=0.10)
    ap.add_argument("--out", default="runs/rev_report")
    ap.add_argument("--replot", action="store_true", help="only redraw <out>/rev_report.png from its JSON")
    a = ap.parse_args()
    if a.replot:
        return plot(json.loads((Path(a.out) / "rev_report.json").read_text()), Path(a.out) / "rev_report.png")
    cfg = RevConfig(n_particles=a.n, model=a.model, scale=a.scale, boundary="periodic")
    d = Path(a.out)
    d.mkdir(parents=True, exist_ok=True)
    out = dict(n_particles=a.n, model=a.model, scale=cfg.size_factor, d50=cfg.d50, e0=a.e0, gmax=[], triaxial=[])
    t0 = time.time()

    def save(what):
        (d / "rev_report.json").write_text(json.dumps(out, indent=1))
        print(f"{what}   ({time.time() - t0:.0f} s)", flush=True)

    rev, loaded = load_or_prepare(cfg, np.diag([-PRESSURES[0]] * 3), a.e0, 1, log=lambda s: print(s, flush=True))
    out["prep_seconds"] = rev.meta["prep_seconds"]
    save(f"packing {'loaded' if loaded else 'prepared'}: e = {rev.meta['e']:.4f}, mu_c = {rev.meta['mu_c']:.4f}")
    for p in PRESSURES:
        if p != PRESSURES[0]:
            n = rev.servo(np.diag([-p] * 3), cfg.stress_tol / 4, prep_budget(cfg), what=f"loading to {p:.0f} Pa")
        else:
            n = 0
        e = rev.centre_volume()[1] / rev.solid_volume - 1
        data = rev.to_bytes()
        (d / f"stage_{p / 1e3:.0f}kPa.scene").write_bytes(data)
        g = gmax(rev)
        coord = rev.measure()["coordination"]
        out["gmax"].append(dict(p=p, e=e, coordination=coord, servo_steps=n, **g))
        save(f"Gmax  p'={p / 1e3:5.0f} kPa  e={e:.4f}  Z={coord:.2f}  G={g['G'] / 1e6:8.2f} MPa "
             f"(after 1000 relaxation steps {g['G_after_1000'] / 1e6:.2f})")
    for inum in RATES_I:
        row = triaxial(cfg, data, inum, a.max_strain)
        out["triaxial"].append(row)
        save(f"triax I={inum:.0e} (mean {row['I_mean']:.1e}, rate {row['strain_rate']:.3g}/s)  "
             f"q_peak={row['q_peak'] / 1e3:7.1f} kPa at eps_a={row['eps_a_peak']:.3f}  "
             f"eps_v(end)={row['eps_v_end']:+.4f}  inertial share of q={row['inertial_share_mean']:.3%}")
    try:
        plot(out, d / "rev_report.png")
    except Exception as err:  # plotting is optional
        print("no plot:", err)


if __name__ == "__main__":
    main()
