"""Undrained cyclic triaxial acceptance cases of P2PSand (issue 13): p'0 = 60 kPa, isochoric,
Dr 0.66 / CSR 0.147 and Dr 0.59 / CSR 0.163, each at dq = 0.002 p'0 and halved (0.001 p'0).

    OMP_NUM_THREADS=1 .venv/bin/python -m studies.cyclic_acceptance [--out runs/cyclic]
        [--old runs/cyclic_old] [--figures docs/figures] [--quick] [--smoke]

Per run: p'/p'0 at the end of each of the first 10 cycles (q back to 0), N at p' < 5 % p'0, at
DA 1 / 2 / 5 / 9 % and at SA 9 % (single amplitude, either side), min p'/p'0. Runs continue to
DA 18.5 % (so SA 9 % is reached) or 120 cycles. Writes <out>/<case>_dq<inc>.h5, <out>/summary.json
and, per case, a q-eps_a / q-p' figure (with the runs in --old as a first row, for comparison).
Only the public API is used (P2PSand, fvm.lab.element_test), so it also runs on older checkouts.
"""
from __future__ import annotations

import argparse
import json
import pathlib

import numpy as np

from fvm.lab.element_test import ElementTest, read_columns, run, write_hdf5
from p2psand import P2PSand


CASES = {"cyclic_Dr0.66_CSR0.147": (0.66, 0.147), "cyclic_Dr0.59_CSR0.163": (0.59, 0.163)}   # name -> (Dr, CSR)
P0 = 60e3
INCREMENTS = (2e-3, 1e-3)
STRAIN_CAP = 5e-5      # the driver's largest strain step in the soft liquefied phase (as p2psand_acceptance.py)
TARGET_DA = 0.185      # past SA 9 % even for symmetric loops
MAX_CYCLES = 120.0
EVENTS = ("N_liquefaction", "N_DA_0.01", "N_DA_0.02", "N_DA_0.05", "N_DA_0.09", "N_SA_0.09")


def spec(Dr, csr, inc, p0=P0, target_da=TARGET_DA, max_cycles=MAX_CYCLES):
    """The ElementTest of one cyclic case (stress-controlled q = +-2 CSR p0, isochoric)."""
    return ElementTest(kind="cyclic_triaxial", drainage="isochoric", p0=p0, csr=csr, target_da=target_da,
                       max_cycles=max_cycles, stress_increment=inc, strain_cap=STRAIN_CAP,
                       zone_data=dict(relative_density=Dr))


def cycle_end_ratios(cycle, p, p0, n=10):
    """p'/p'0 at the end of cycles 1..n (q = 0 after the extension half), None past the run."""
    return [float(np.interp(k, cycle, p) / p0) if cycle[-1] >= k else None for k in range(1, n + 1)]


def summarise(r, p0=P0):
    return dict(events={k: r.events.get(k) for k in EVENTS}, p_end_of_cycle=cycle_end_ratios(r.cycle, r.p, p0),
                p_min_over_p0=float(r.p.min() / p0), cycles_run=float(r.cycle[-1]),
                servo_error=float(r.servo_error), steps=len(r.q) - 1)


def figure(case, title, runs, out):
    """q-eps_a and q-p' of each labelled run in ``runs`` [(label, h5 path)], one row per run."""
    from fvm.io.plots import pyplot, save_figure

    plt = pyplot()
    fig, ax = plt.subplots(len(runs), 2, figsize=(11, 3.6 * len(runs)), squeeze=False)
    for row, (label, path) in enumerate(runs):
        c, meta = read_columns(path)
        ev = json.loads(meta.get("events", "{}"))
        ax[row, 0].plot(100 * c["eps_a"], c["q"] / 1e3, lw=0.5)
        ax[row, 1].plot(c["p"] / 1e3, c["q"] / 1e3, lw=0.5)
        n9 = ev.get("N_DA_0.09")
        ax[row, 0].set_title(f"{label}: N(p'<5%) {ev.get('N_liquefaction', float('nan')):.2f}, "
                             f"N(DA 9%) {n9 if n9 is None else round(n9, 2)}", fontsize=9)
        ax[row, 0].set(xlabel="axial strain eps_a (%, compression +)", ylabel="q (kPa)")
        ax[row, 1].set(xlabel="p' (kPa)", ylabel="q (kPa)", xlim=(0, 1.05 * P0 / 1e3))
        for a in ax[row]:
            a.grid(alpha=0.3)
    fig.suptitle(title)
    out.parent.mkdir(parents=True, exist_ok=True)
    return save_figure(fig, out, plt)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", default="runs/cyclic")
    ap.add_argument("--old", default=None, help="directory of an earlier run of this script (first figure row)")
    ap.add_argument("--figures", default=None, help="directory for the figures (default: --out)")
    ap.add_argument("--quick", action="store_true", help="dq 0.002 p'0 only")
    ap.add_argument("--smoke", action="store_true", help="dq 0.002 p'0 only, to one cycle (the CI's smoke test)")
    a = ap.parse_args(argv)
    out = pathlib.Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    figs = pathlib.Path(a.figures) if a.figures else out
    summary = {}
    for name, (Dr, csr) in CASES.items():
        for inc in INCREMENTS[:1] if a.quick or a.smoke else INCREMENTS:
            r = run(P2PSand(), spec(Dr, csr, inc, max_cycles=1.0 if a.smoke else MAX_CYCLES))
            key = f"{name}_dq{inc:g}"
            summary[key] = summarise(r)
            write_hdf5(r, out / f"{key}.h5")
            print(key, json.dumps(summary[key]), flush=True)
        runs = [("new", out / f"{name}_dq{INCREMENTS[0]:g}.h5")]
        if a.old:
            runs.insert(0, ("old", pathlib.Path(a.old) / f"{name}_dq{INCREMENTS[0]:g}.h5"))
        print("wrote", figure(name, f"P2PSand undrained cyclic triaxial, Dr={Dr}, CSR={csr}, p'0=60 kPa, "
                                    f"dq=0.002 p'0", runs, figs / f"{name}.png"))
    (out / "summary.json").write_text(json.dumps(summary, indent=2))
    print("wrote", out / "summary.json")


if __name__ == "__main__":
    main()
