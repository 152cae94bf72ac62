"""Plot element-test curves (q-eps_a, eps_v-eps_a or, cyclic, eps_a-N, q-p') from CSV/HDF5 files of
fvm.element_test.

    .venv/bin/python scripts/plot_element.py runs/element/a.h5 [b.csv ...] --out fig.png [--title T]

Several files are overlaid (one legend entry per file: engine and file name). Units: kPa and %.
"""
from __future__ import annotations

import argparse
import pathlib

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from fvm.element_test import read_columns  # noqa: E402


def plot(paths, out, title=""):
    fig, ax = plt.subplots(1, 3, figsize=(13, 4))
    for path in paths:
        cols, meta = read_columns(path)
        label = f"{meta.get('engine', '')} {pathlib.Path(path).stem}".strip()
        ea, ev, q, p = 100 * cols["eps_a"], 100 * cols["eps_v"], cols["q"] / 1e3, cols["p"] / 1e3
        cyclic = cols["cycle"].max() > 0
        ax[0].plot(ea, q, lw=0.8, label=label)
        if cyclic:   # eps_a against the number of cycles, the usual view of a cyclic test
            ax[1].plot(cols["cycle"], ea, lw=0.8)
        else:
            ax[1].plot(ea, ev, lw=0.8)
        ax[2].plot(p, q, lw=0.8)
    ax[0].set(xlabel="axial strain eps_a (%)", ylabel="q (kPa)")
    if cyclic:
        ax[1].set(xlabel="cycles N", ylabel="axial strain eps_a (%)")
    else:
        ax[1].set(xlabel="axial strain eps_a (%)", ylabel="volumetric strain eps_v (%, contraction +)")
    ax[2].set(xlabel="p' (kPa)", ylabel="q (kPa)")
    for a in ax:
        a.grid(alpha=0.3)
    ax[0].legend(fontsize=7)
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    out = pathlib.Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=130)
    plt.close(fig)
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("files", nargs="+")
    ap.add_argument("--out", required=True)
    ap.add_argument("--title", default="")
    a = ap.parse_args(argv)
    print("wrote", plot(a.files, a.out, a.title))


if __name__ == "__main__":
    main()
