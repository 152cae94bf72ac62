"""Liquefaction-resistance curve of P2PSand: CSR against the number of cycles to DA 5 % in undrained
(isochoric) cyclic triaxial at p'0 = 100 kPa, for Dr 0.4 / 0.6 / 0.8, with the CSR for 15 cycles
(log-linear interpolation in N between the two runs that bracket 15) marked.

    OMP_NUM_THREADS=1 .venv/bin/python -m studies.liquefaction_curve [--out runs/liquefaction_curve]
        [--figure docs/figures/liquefaction_curve.png] [--old runs/liquefaction_curve_old/summary.json]
        [--replot] [--csr 0.6 0.5 ...]

Each density is scanned from the highest CSR of the grid down, until two CSRs in a row do not reach
DA 5 % within --max-cycles. Driver settings as the cyclic acceptance (dq = 0.002 p'0, strain step
cap 5e-5). Writes <out>/summary.json ({Dr: {"points": [[CSR, N or null], ...], "CSR_15": ...}}).
Only the public API is used, so it also runs on older checkouts (for --old).
"""
from __future__ import annotations

import argparse
import json
import math
import pathlib

from fvm.lab.element_test import ElementTest, run
from p2psand import P2PSand

GRID = (0.6, 0.5, 0.42, 0.36, 0.31, 0.27, 0.24, 0.21, 0.19, 0.17, 0.155, 0.14, 0.13, 0.12, 0.11, 0.10,
        0.09, 0.08, 0.07)
TARGET_N = 15.0


def cycles_to_da5(Dr, csr, p0, max_cycles):
    """N at DA 5 % (None if not reached within max_cycles)."""
    r = run(P2PSand(), ElementTest(kind="cyclic_triaxial", drainage="isochoric", p0=p0, csr=csr, target_da=0.05,
                                   max_cycles=max_cycles, stress_increment=2e-3, strain_cap=5e-5,
                                   zone_data=dict(relative_density=Dr)))
    return r.events.get("N_DA_0.05")


def csr_at(points, n=TARGET_N):
    """CSR at N = n, interpolated linearly in log N between the bracketing points [(CSR, N)]."""
    pts = sorted((c, v) for c, v in points if v is not None)
    for (c_lo, n_lo), (c_hi, n_hi) in zip(pts, pts[1:]):   # CSR ascending, N descending
        if n_hi <= n <= n_lo and n_lo > n_hi:
            t = (math.log(n) - math.log(n_hi)) / (math.log(n_lo) - math.log(n_hi))
            return c_hi + t * (c_lo - c_hi)
    return None


def scan(Dr, p0, max_cycles, grid=GRID):
    points, misses = [], 0
    for csr in sorted(grid, reverse=True):
        n = cycles_to_da5(Dr, csr, p0, max_cycles)
        points.append([csr, n])
        print(f"Dr {Dr:.2f} CSR {csr:.3f}: N(DA 5 %) = {n}", flush=True)
        misses = misses + 1 if n is None else 0
        if misses == 2:
            break
    return {"points": points, "CSR_15": csr_at(points)}


def figure(summary, out, old=None, p0=100e3):
    from fvm.io.plots import pyplot, save_figure

    plt = pyplot()
    fig, ax = plt.subplots(figsize=(7, 4.8))
    sets = [(summary, "-", "")] + ([(old, "--", "before issue 13, ")] if old else [])
    for data, ls, prefix in sets:
        for i, (dr, res) in enumerate(data.items()):
            pts = [(c, n) for c, n in res["points"] if n is not None]
            if not pts:
                continue
            c, n = zip(*sorted(pts))   # by CSR: N is quantised (DA 5 % is reached at a peak of q)
            c15 = res["CSR_15"]
            label = f"{prefix}Dr {float(dr):.1f}" + (f" (CSR_15 = {c15:.3f})" if c15 else "")
            ax.plot(n, c, ls, marker="o", ms=3, color=f"C{i}", label=label)
            if c15:
                ax.plot([TARGET_N], [c15], marker="*", ms=11, color=f"C{i}", mfc="none" if ls == "--" else f"C{i}")
    ax.axvline(TARGET_N, color="0.5", lw=0.8, ls=":")
    ax.set_xscale("log")
    ax.set(xlabel="cycles to DA 5 %", ylabel="CSR = q_amp / (2 p'0)",
           title=f"P2PSand Toyoura, undrained cyclic triaxial, p'0 = {p0 / 1e3:g} kPa (stars: CSR for 15 cycles)")
    ax.title.set_fontsize(9)
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    out.parent.mkdir(parents=True, exist_ok=True)
    return save_figure(fig, out, plt)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--dr", type=float, nargs="+", default=[0.4, 0.6, 0.8])
    ap.add_argument("--p0", type=float, default=100e3, help="Pa")
    ap.add_argument("--max-cycles", type=float, default=100.0)
    ap.add_argument("--csr", type=float, nargs="+", default=list(GRID), help="the CSR grid (default: %(default)s)")
    ap.add_argument("--out", default="runs/liquefaction_curve")
    ap.add_argument("--figure", default=None, help="PNG path (default: <out>/liquefaction_curve.png)")
    ap.add_argument("--old", default=None, help="summary.json of an earlier run, drawn dashed")
    ap.add_argument("--replot", action="store_true", help="only redraw the figure from <out>/summary.json")
    a = ap.parse_args(argv)
    out = pathlib.Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    if a.replot:
        summary = json.loads((out / "summary.json").read_text())
    else:
        summary = {f"{dr:g}": scan(dr, a.p0, a.max_cycles, a.csr) for dr in a.dr}
        (out / "summary.json").write_text(json.dumps(summary, indent=2))
    for dr, res in summary.items():
        print(f"Dr {dr}: CSR for 15 cycles to DA 5 % = {res['CSR_15']}")
    old = json.loads(pathlib.Path(a.old).read_text()) if a.old else None
    print("wrote", figure(summary, pathlib.Path(a.figure) if a.figure else out / "liquefaction_curve.png", old, a.p0))


if __name__ == "__main__":
    main()
