"""Record-to-record comparison: one config run with the paper's record (Loma Prieta 1989, Gilroy
Array #1, component 90) and with Gilroy - Gavilan College (component 67), everything else equal.

For each run: peak acceleration per depth, peak excess pore-pressure ratio r_u per depth, zones
ending at p' < 5 % of the initial, top-zone peak strains. Writes <out>/records.json, a profile
figure <out>/records.png and a Markdown table on stdout.

    .venv/bin/python -m studies.record_comparison configs/column_p2psand_dr60.toml --out runs/records_dr60
        [--set KEY=VALUE ...] [--no-figures]
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from fvm.material import measures as ms
from fvm.io import results
from fvm.site.motion import G_STANDARD
from fvm.io.plots import pyplot, save_figure
from fvm.app.run import run

from .options import add_run_options, run_options

RECORDS = {"Gilroy Array #1 (90)": "ground_motions/RSN765_LOMAP_G01090.AT2",
           "Gilroy - Gavilan College (67)": "ground_motions/RSN763_LOMAP_GIL067.AT2"}


def figures_of(run_dir: Path) -> dict:
    d = results.read(run_dir / "results.h5")
    s, e, u = d["zones/effective_stress"], d["zones/strain"], d["zones/pore_pressure"]
    p = ms.mean_stress(s)
    sv0 = -s[0, :, 2, 2]
    surface = d["mesh/nodes"][:, 2].max()
    axis = results.shaking_direction(d)
    return {"node_depth": (surface - d["mesh/nodes"][d["nodes/ids"], 2]).tolist(),
            "zone_depth": (surface - d["mesh/zone_centroids"][:, 2]).tolist(),
            "peak_acceleration_g": (np.abs(d["nodes/acceleration"][:, :, axis]).max(0) / G_STANDARD).tolist(),
            "peak_ru": ((u - u[0]) / sv0).max(0).tolist(),
            "zones_liquefied": int(np.sum(p[-1] < 0.05 * p[0])),
            "top_zone_max_strain": float(np.abs(ms.axial_strain(e[:, -1]) if axis == 2 else
                                                ms.shear_strain(e[:, -1], 0 if axis == 0 else 1, 2)).max()),
            "strain_kind": "eps_a" if axis == 2 else "gamma",
            "record": str(d["attrs"].get("motion", ""))}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("config")
    add_run_options(ap)
    ap.add_argument("--out", required=True)
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    text = Path(args.config).read_text()
    paper = RECORDS["Gilroy Array #1 (90)"]
    if paper not in text:
        raise SystemExit(f"{args.config}: does not name {paper}")
    figures = {}
    for label, record in RECORDS.items():
        cfg = out / f"{Path(record).stem}.toml"
        cfg.write_text(text.replace(paper, record))
        figures[label] = figures_of(run(cfg, out / Path(record).stem, **run_options(args)))
    (out / "records.json").write_text(json.dumps(figures, indent=1))
    plt = pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(9, 5), sharey=True)
    for label, f in figures.items():
        axes[0].plot(f["peak_acceleration_g"], f["node_depth"], "o-", label=label)
        axes[1].plot(f["peak_ru"], f["zone_depth"], "o-", label=label)
    axes[0].set_xlabel("peak acceleration (g)")
    axes[1].set_xlabel("peak excess pore-pressure ratio r_u")
    axes[0].set_ylabel("depth (m)")
    axes[0].invert_yaxis()
    axes[0].legend(fontsize=8)
    fig.suptitle(Path(args.config).name)
    save_figure(fig, out / "records.png", plt)
    kind = next(iter(figures.values()))["strain_kind"]
    print("| record | peak acc. base / middle / surface (g) | zones at p' < 5 % | peak r_u (depth) |"
          f" top zone max {kind} (%) |")
    print("|---|---|---|---|---|")
    for label, f in figures.items():
        a, ru = f["peak_acceleration_g"], np.array(f["peak_ru"])
        k = int(np.argmax(ru))
        print(f"| {label} | {a[0]:.3f} / {a[len(a) // 2]:.3f} / {a[-1]:.3f} | {f['zones_liquefied']} | "
              f"{ru[k]:.2f} ({f['zone_depth'][k]:.1f} m) | {100 * f['top_zone_max_strain']:.3f} |")


if __name__ == "__main__":
    main()
