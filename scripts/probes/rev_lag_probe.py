"""How a REV's stress answers one macro step of deviatoric strain, and how much of it relaxes in
the next step at zero strain rate (issue 14: the wall REV's lag that made the cyclic servo ring).

    OMP_NUM_THREADS=1 .venv/bin/python scripts/probes/rev_lag_probe.py --boundary walls [--n 300]

REV at p' 60 kPa isotropic, e0 0.764 (Dr 0.59), model 1 x 10, the cyclic tests' macro step
(strain cap 5e-5 at inertial number 1e-3). Per strain step x (isochoric, eps = x diag(1/2, 1/2, -1)):
dq / x in the step and after one more step at rest (MPa), beside 3 G of the REV's ``moduli()``.
"""
from __future__ import annotations

import argparse
import math

import numpy as np

from fvm.material import measures as ms
from rev_yade import Pool
from rev_yade.config import RevConfig

P0, E0 = 60e3, 0.764


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--boundary", default="walls", choices=("periodic", "walls"))
    ap.add_argument("--n", type=int, default=300)
    ap.add_argument("--seed", type=int, default=1)
    a = ap.parse_args(argv)
    cfg = RevConfig(n_particles=a.n, model=1, scale=10.0, seed=a.seed, boundary=a.boundary)
    dt = 5e-5 / (1e-3 * math.sqrt(P0 / cfg.density) / cfg.d50)
    rest = np.zeros((1, 3, 3))
    with Pool(cfg, backend="inline", n_workers=1) as pool:
        pool.initialize(-P0 * np.eye(3)[None], void_ratio=np.array([E0]))
        g = float(pool.moduli()[1][0])
        q = lambda s: float(ms.triaxial_deviator(s)[0])   # noqa: E731
        q0 = q(pool.step(rest, dt))
        print(f"{a.boundary}, N {a.n}: 3 G of moduli() {3 * g / 1e6:.1f} MPa")
        for x in (1e-6, 4e-6, 2e-5, 4e-5):
            rate = np.diag([0.5, 0.5, -1.0])[None] * x / dt
            q1 = q(pool.step(rate, dt))
            q2 = q(pool.step(rest, dt))
            print(f"  x {x:.0e}: dq/x in the step {(q1 - q0) / x / 1e6:.1f} MPa, after a step at rest "
                  f"{(q2 - q0) / x / 1e6:.1f} MPa")
            pool.step(-rate, dt)
            q0 = q(pool.step(rest, dt))


if __name__ == "__main__":
    main()
