"""Plot element-test curves (q-eps_a, eps_v-eps_a or, cyclic, eps_a-N, q-p') from CSV/HDF5 files of
fvm.element_test.

    .venv/bin/python -m studies.plot_element runs/element/a.h5 [b.csv ...] --out fig.png [--title T]
        [--old runs_old/element/a.h5 ...] [--max-strain 0.05]

Several files are overlaid (one legend entry per file: engine and file name); ``--old`` files (same
order) are drawn dashed in the colour of their counterpart. Units: kPa and %.
"""
from __future__ import annotations

import argparse
import pathlib

from fvm.io.plots import pyplot
from fvm.lab.element_test import read_columns


def plot(paths, out, title="", old=(), max_strain=None):
    """Overlay the element tests in ``paths``; ``old`` (same order, optional) are drawn dashed in the
    colour of their counterpart, e.g. the same tests from an earlier version of an engine.
    max_strain: draw only |eps_a| <= max_strain (-), e.g. the start of a test."""
    plt = pyplot()
    fig, ax = plt.subplots(1, 3, figsize=(13, 4))
    runs = [(path, f"C{i}", "-", "") for i, path in enumerate(paths)]
    runs += [(path, f"C{i}", "--", "old ") for i, path in enumerate(old)]
    for path, colour, ls, prefix in runs:
        cols, meta = read_columns(path)
        label = f"{prefix}{meta.get('engine', '')} {pathlib.Path(path).stem}".strip()
        keep = slice(None) if max_strain is None else abs(cols["eps_a"]) <= max_strain
        cols = {k: v[keep] for k, v in cols.items()}
        ea, ev, q, p = 100 * cols["eps_a"], 100 * cols["eps_v"], cols["q"] / 1e3, cols["p"] / 1e3
        cyclic = cols["cycle"].max() > 0
        kw = dict(lw=0.8, color=colour, ls=ls)
        ax[0].plot(ea, q, label=label, **kw)
        if cyclic:   # eps_a against the number of cycles, the usual view of a cyclic test
            ax[1].plot(cols["cycle"], ea, **kw)
        else:
            ax[1].plot(ea, ev, **kw)
        ax[2].plot(p, q, **kw)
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
    ap.add_argument("--old", nargs="*", default=(), help="earlier versions of the files, drawn dashed")
    ap.add_argument("--max-strain", type=float, default=None, help="draw only |eps_a| <= this (-)")
    a = ap.parse_args(argv)
    print("wrote", plot(a.files, a.out, a.title, a.old, a.max_strain))


if __name__ == "__main__":
    main()
