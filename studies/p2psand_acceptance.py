"""Issue-3/13 acceptance runs of P2PSand through fvm.lab.element_test: curves (HDF5) and figures (PNG).
The cyclic cases are those of studies/cyclic_acceptance.py (to DA 18.5 % or 120 cycles, p'/p'0 at
the end of the first 10 cycles, N at p' < 5 % p'0, DA 1/2/5/9 %, SA 9 %).

    OMP_NUM_THREADS=1 .venv/bin/python -m studies.p2psand_acceptance [--out runs] [--skip-cyclic] [--smoke]

Writes runs/element/p2psand/*.h5, runs/figures/p2psand/*.png and prints a JSON summary
(runs/figures/p2psand/summary.json).
"""
from __future__ import annotations

import argparse
import json
import pathlib

import numpy as np

from fvm.material import measures as ms
from fvm.lab.element_test import ElementTest, run, write_hdf5
from p2psand import TOYOURA, P2PSand

from .cyclic_acceptance import CASES as CYCLIC, INCREMENTS, spec, summarise
from .plot_element import plot

MONOTONIC = {
    "drained_dense_e0.668_400kPa": dict(p0=400e3, Dr=float(ms.relative_density(0.668)), drainage="drained", max_strain=0.4),
    "drained_loose_e0.95_400kPa": dict(p0=400e3, Dr=float(ms.relative_density(0.95)), drainage="drained", max_strain=0.4),
    "drained_Dr0.5_100kPa": dict(p0=100e3, Dr=0.5, drainage="drained", max_strain=0.4),
    "undrained_Dr0.3_100kPa": dict(p0=100e3, Dr=0.3, drainage="isochoric", max_strain=0.4),
    "undrained_Dr0.5_100kPa": dict(p0=100e3, Dr=0.5, drainage="isochoric", max_strain=0.4),
    "drained_ext_Dr0.3_100kPa": dict(p0=100e3, Dr=0.3, drainage="drained", max_strain=0.4, direction=-1),
}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--out", default="runs")
    ap.add_argument("--skip-cyclic", action="store_true")
    ap.add_argument("--smoke", action="store_true", help="monotonic paths to 1 %%, the cyclic cases at dq 0.002 p'0 "
                                                         "to half a cycle (the CI's smoke test)")
    a = ap.parse_args(argv)
    data = pathlib.Path(a.out) / "element" / "p2psand"
    figs = pathlib.Path(a.out) / "figures" / "p2psand"
    data.mkdir(parents=True, exist_ok=True)
    figs.mkdir(parents=True, exist_ok=True)
    M = TOYOURA.M_comp
    summary = {"M_comp": M, "c_M_comp": TOYOURA.c * M}
    for name, c in MONOTONIC.items():
        m = P2PSand()
        r = run(m, ElementTest(p0=c["p0"], drainage=c["drainage"], max_strain=0.01 if a.smoke else c["max_strain"],
                               direction=c.get("direction", 1), strain_increment=1e-4,
                               zone_data=dict(relative_density=c["Dr"])))
        eta = np.abs(r.q) / r.p
        Dr_end = float(m.relative_density()[0])
        summary[name] = dict(Dr0=c["Dr"], peak_eta=float(eta.max()), eps_a_peak=float(r.eps_a[eta.argmax()]),
                             end_eta=float(eta[-1]), end_eta_over_M=float(eta[-1] / M), end_eps_v=float(r.eps_v[-1]),
                             end_p=float(r.p[-1]), Dr_end=Dr_end,
                             Dr_minus_Drc=Dr_end - float(TOYOURA.critical_relative_density(r.p[-1])),
                             servo_error=r.servo_error)
        write_hdf5(r, data / f"{name}.h5")
        print(name, json.dumps(summary[name]), flush=True)
    plot([data / f"{n}.h5" for n in MONOTONIC if n.startswith("drained") and "ext" not in n],
         figs / "drained_compression.png", "P2PSand Toyoura, drained triaxial compression")
    plot([data / f"{n}.h5" for n in MONOTONIC if n.startswith("undrained") or "ext" in n],
         figs / "undrained_and_extension.png", "P2PSand Toyoura, undrained compression / drained extension")
    if not a.skip_cyclic:
        for name, (Dr, csr) in CYCLIC.items():
            for inc in INCREMENTS[:1] if a.smoke else INCREMENTS:
                r = run(P2PSand(), spec(Dr, csr, inc, **({"max_cycles": 0.5} if a.smoke else {})))
                key = f"{name}_dq{inc:g}"
                summary[key] = summarise(r)
                print(key, json.dumps(summary[key]), flush=True)
                if inc == INCREMENTS[0]:
                    write_hdf5(r, data / f"{name}.h5")
                    plot([data / f"{name}.h5"], figs / f"{name}.png",
                         f"P2PSand undrained cyclic triaxial, Dr={Dr}, CSR={csr}, p'0=60 kPa")
    (figs / "summary.json").write_text(json.dumps(summary, indent=2))
    print("wrote", figs / "summary.json")


if __name__ == "__main__":
    main()
