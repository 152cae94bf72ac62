"""Step-to-step jitter of q in cyclic element tests (issue 14): RMS and largest second difference
of q over the first 5 cycles, over the amplitude 2 CSR p'0. A clean triangle wave gives ~0 away from
its reversals; the old one-step secant servo gave 0.12-0.13 on periodic 300-sphere REVs.

    .venv/bin/python scripts/probes/servo_jitter.py RUN.h5 [...] [--csr 0.163 --p0 60e3]
"""
from __future__ import annotations

import argparse

import numpy as np

from fvm.lab.element_test import read_columns


def jitter(path, csr: float, p0: float, cycles: float = 5.0) -> tuple[float, float]:
    c, _ = read_columns(path)
    d2 = np.diff(c["q"][c["cycle"] < cycles], 2) / (2 * csr * p0)
    return float(np.sqrt(np.mean(d2 ** 2))), float(np.abs(d2).max())


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("runs", nargs="+")
    ap.add_argument("--csr", type=float, default=0.163)
    ap.add_argument("--p0", type=float, default=60e3)
    a = ap.parse_args(argv)
    for path in a.runs:
        rms, top = jitter(path, a.csr, a.p0)
        print(f"{path}: rms {rms:.4f}, largest {top:.3f} (second difference of q / amplitude, first 5 cycles)")


if __name__ == "__main__":
    main()
