"""The default DEM column (configs/column_default_dem.toml: 10 x 300 spheres, model 1 x 100, Gilroy #1
at 0.8 g, the strongest 0.5 s) with one REV choice changed at a time (issue 23: which REV the column
can trust), and the paper's statements checked on each: does p' rise first at every level, how
many zones reach p' ~ 0, the peak accelerations, the top zone's strain. Each run names its packings.

    OMP_NUM_THREADS=1 .venv/bin/python -m studies.dem_column_variants --out runs/column_variants \
        --variants default walls preshear2 n1000          # --report for the table

A variant whose run directory holds results.h5 is not re-run. p' ~ 0: below 5 % of p'0. "First
move": the sign of p' - p'0 when |p'/p'0 - 1| first exceeds 5 %. Compression-positive in the table
(eps_a and q too; loading 'ext': eps_a decreasing over the last three rows).
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
from fvm.app.api import read, run  # noqa: E402
from fvm.io.plots import provenance, zone_depths  # noqa: E402
from fvm.material import measures as ms  # noqa: E402
from fvm.site.motion import G_STANDARD  # noqa: E402

CONFIG = REPO / "configs" / "column_default_dem.toml"
VARIANTS = {
    "default": [],
    "walls": ["material.boundary=walls"],                     # the paper's six rigid walls
    "preshear2": ["material.preshear=2"],                     # two drained unload-reload cycles after consolidation
    "isotropic": ["material.compaction=isotropic"],           # compacted isotropically, then consolidated to K0
    "e072": ["material.relative_density=0.70"],               # e0 0.72: the REV's CSL lies ~0.05 below Toyoura's
    "n1000": ["material.n_particles=1000"],
    "scale10": ["material.scale=10"],
    "floor0": ["material.compaction_floor=0"],                # every zone compacted at its own stress (not 30 kPa)
}
P_ZERO, MOVE = 0.05, 0.05


def metrics(d) -> dict:
    p = d["zones/mean_effective_stress"]            # compression-positive (Pa)
    ratio = p / p[0]
    depth = zone_depths(d)
    order = np.argsort(-depth)                       # bottom to top
    first = []
    for k in order:
        moved = np.nonzero(np.abs(ratio[:, k] - 1) > MOVE)[0]
        first.append("-" if not len(moved) else "up" if ratio[moved[0], k] > 1 else "down")
    acc = np.abs(d["nodes/acceleration"][..., 2]).max(0) / G_STANDARD
    ea = 100 * np.abs(ms.axial_strain(d["zones/strain"])).max(0)
    top = int(np.argmin(depth))
    q = ms.triaxial_deviator(d["zones/effective_stress"])
    eps = ms.axial_strain(d["zones/strain"])
    collapse = []
    for k in order:   # where p' first falls below 0.1 p'0: time, eps_a, its direction, q / p'0
        i = np.nonzero(ratio[:, k] < 0.1)[0]
        if not len(i):
            collapse.append("-")
            continue
        i = int(i[0])
        way = "ext" if eps[i, k] < eps[max(i - 3, 0), k] else "comp"
        collapse.append(f"{d['time'][i]:.3f} s {100 * eps[i, k]:+.3f} % {way} q/p'0 {q[i, k] / p[0, k]:+.2f}")
    unload = []   # the first unloading from K0 (q0 = 0.75 p'0) to q = 0: p'/p'0 and the eps_a it took
    for k in order:
        i = np.nonzero(q[:, k] <= 0.0)[0]
        unload.append("-" if not len(i) else f"{ratio[i[0], k]:.2f} ({100 * (eps[i[0], k] - eps[0, k]):+.3f} %)")
    origin = provenance(d)
    return {"first move of p' (bottom to top)": " ".join(first),
            "zones with p' ~ 0 at some time / at the end": f"{int((ratio <= P_ZERO).any(0).sum())} / "
                                                           f"{int((ratio[-1] <= P_ZERO).sum())}",
            "p' < 0.1 p'0 first (bottom to top: t, eps_a, loading, q/p'0)": collapse,
            "p'/p'0 at the first q = 0 (eps_a from the start), bottom to top": unload,
            "max p'/p'0 (bottom to top)": np.round(ratio.max(0)[order], 2).tolist(),
            "final p'/p'0 (bottom to top)": np.round(ratio[-1][order], 3).tolist(),
            "peak |a_z| (g), recorded nodes bottom to top": np.round(acc, 3).tolist(),
            "max |eps_a| (%) (bottom to top)": np.round(ea[order], 2).tolist(),
            "top zone max |eps_a| (%)": round(float(ea[top]), 2),
            "packings (zone: key, e, z mechanical)": [f"{r['zone']}: {r['key'][:8]} {r['e']:.4f} "
                                                      f"{r['mechanical_coordination']:.2f}" for r in origin]}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", type=Path, default=Path("runs/column_variants"))
    ap.add_argument("--variants", nargs="+", default=["default", "walls"], choices=tuple(VARIANTS))
    ap.add_argument("--set", action="append", default=[], help="extra overrides for every variant")
    ap.add_argument("--tag", default="", help="suffix of the run directories (e.g. another seed: --set material.seed=2 "
                                              "--tag _seed2)")
    ap.add_argument("--report", action="store_true")
    a = ap.parse_args(argv)
    rows = {}
    for name in a.variants:
        where = a.out / (name + a.tag)
        if not a.report and not (where / "results.h5").is_file():
            print(f"[variants] {name}: {' '.join(VARIANTS[name] + a.set) or '(as configured)'}", flush=True)
            run(CONFIG, where, overrides=VARIANTS[name] + a.set, figures=False)
        if (where / "results.h5").is_file():
            rows[name] = metrics(read(where))
            (where / "metrics.json").write_text(json.dumps(rows[name], indent=1))
    for name, r in rows.items():
        print(f"\n## {name}{a.tag}: {' '.join(VARIANTS[name] + a.set) or 'configs/column_default_dem.toml'}")
        for k, v in r.items():
            print(f"- {k}: {v}")


if __name__ == "__main__":
    main()
