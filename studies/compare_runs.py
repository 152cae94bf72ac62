"""Two or more runs' results.h5 side by side, the paper's way (issue 17: the DEM column with and
without flow): zones at p' ~ 0, final p'/p'0, peak r_u per zone, top-zone peak |eps_zz| and shear strain, peak
surface acceleration, surface settlement at the end.

    .venv/bin/python -m studies.compare_runs runs/dem_flow/undrained runs/dem_flow/k2e-4

p' ~ 0: p' <= 5 % of its initial value at some output time. Compression-positive in the table.
"""
from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from fvm.io.report import load_run


def summary(out: Path) -> dict:
    d = load_run(out)
    p = d["zones/mean_effective_stress"]                            # p', compression positive (Pa)
    ru = d["zones/excess_pore_pressure_ratio"]
    strain = d["zones/strain"]
    z = d["mesh/zone_centroids"][:, 2]
    acc, disp = d["nodes/acceleration"], d["nodes/displacement"]
    top = int(np.argmax(z))
    gamma = np.sqrt(strain[:, top, 0, 2] ** 2 + strain[:, top, 1, 2] ** 2) * 2   # engineering shear strain
    return {"zones at p' ~ 0 (at some time / at the end)": f"{int(np.sum((p <= 0.05 * p[0]).any(axis=0)))} / "
                                                         f"{int(np.sum(p[-1] <= 0.05 * p[0]))}",
            "final p'/p'0, bottom to top": np.round(p[-1] / p[0], 2).tolist(),
            "peak r_u, bottom to top": np.round(ru.max(axis=0), 2).tolist(),
            "top zone peak |eps_zz| (%)": round(100 * float(np.abs(strain[:, top, 2, 2]).max()), 3),
            "top zone peak shear strain (%)": round(100 * float(gamma.max()), 3),
            "peak surface acceleration (m/s2)": round(float(np.abs(acc[:, -1]).max()), 2),
            "surface settlement at the end (mm)": round(-1e3 * float(disp[-1, -1, 2] - disp[-1, 0, 2]), 2)}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("runs", nargs="+", type=Path)
    a = ap.parse_args(argv)
    rows = {str(r): summary(r) for r in a.runs}
    keys = list(next(iter(rows.values())))
    print("| run | " + " | ".join(keys) + " |")
    print("|---" * (len(keys) + 1) + "|")
    for name, s in rows.items():
        print(f"| {name} | " + " | ".join(str(s[k]) for k in keys) + " |")


if __name__ == "__main__":
    main()
