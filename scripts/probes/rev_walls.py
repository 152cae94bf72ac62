"""Walls vs periodic REVs (issue 14, item 5): the void ratio of the whole box and of its interior.

A REV between rigid walls (the paper's boundary) is looser next to its walls, so its box void ratio
is not the void ratio of its core. For each N and seed this prepares, at p 60 kPa isotropic (the
cyclic tests' state), a periodic and a wall-bounded REV at the box e0 of Dr 0.59 (0.764, e limits
0.6 / 1.0), and measures e inside the box shrunk by a margin of 0 to 3 d50 on every side
(rev_yade.dem.structure, 1e6 sample points), and in the shells between those margins. Then the box e
that puts a walls REV's interior (margin 2 d50) at e0, e0 + (e_box - e_interior), prepared and
measured again.

    OMP_NUM_THREADS=1 .venv/bin/python scripts/probes/rev_walls.py --n 300 1000 --seeds 1 2 3 \\
        --out runs/rev_walls
Writes <out>/walls.json after every REV (a rerun skips what is there).
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from fvm.material import measures as ms
from rev_yade.config import RevConfig
from rev_yade.dem.packing import load_or_prepare
from rev_yade.dem.structure import interior_void_ratio

E0 = float(ms.void_ratio(0.59, 0.6, 1.0))
STRESS = -60e3 * np.eye(3)
MARGINS_D50 = (0.0, 0.5, 1.0, 1.5, 2.0, 3.0)
CORE = 2.0          # the margin (d50) taken as the interior


def measure(n, seed, boundary, e0):
    cfg = RevConfig(n_particles=n, model=1, scale=10.0, seed=seed, boundary=boundary)
    rev, _ = load_or_prepare(cfg, STRESS, e0, seed)
    rev.activate()
    _, vol, h = rev.centre_volume()
    e_box = vol / rev.solid_volume - 1.0
    side_d50 = float(np.diag(h).min() / cfg.d50)
    margins = [m for m in MARGINS_D50 if side_d50 - 2 * m > 2]     # keep a core of 2 d50 at least
    inner = [interior_void_ratio(rev, m * cfg.d50, points_per_axis=100) for m in margins]
    # the shell between two margins: its solid volume is the difference of the two boxes'
    vols = [(side_d50 - 2 * m) ** 3 for m in margins]
    solid = [v / (1 + e) for v, e in zip(vols, inner)]
    shells = {f"{m0:g}-{m1:g}": (v0 - v1) / (s0 - s1) - 1
              for m0, m1, v0, v1, s0, s1 in zip(margins, margins[1:], vols, vols[1:], solid, solid[1:])}
    return {"n": n, "seed": seed, "boundary": boundary, "e0": e0, "e_box": e_box, "side_d50": side_d50,
            "e_interior_by_margin_d50": dict(zip((f"{m:g}" for m in margins), inner)),
            "e_shell_by_margins_d50": shells}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--n", type=int, nargs="+", default=[300])
    ap.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3])
    ap.add_argument("--out", default="runs/rev_walls")
    a = ap.parse_args(argv)
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    path = out / "walls.json"
    rows = json.loads(path.read_text()) if path.exists() else []
    done = {(r["n"], r["seed"], r["boundary"], round(r["e0"], 4)) for r in rows}

    def run(n, seed, boundary, e0):
        if (n, seed, boundary, round(e0, 4)) in done:
            return next(r for r in rows if (r["n"], r["seed"], r["boundary"], round(r["e0"], 4))
                        == (n, seed, boundary, round(e0, 4)))
        r = measure(n, seed, boundary, e0)
        rows.append(r)
        path.write_text(json.dumps(rows, indent=1))
        print(json.dumps(r), flush=True)
        return r

    for n in a.n:
        shifts = []
        for seed in a.seeds:
            run(n, seed, "periodic", E0)
            w = run(n, seed, "walls", E0)
            shifts.append(w["e_box"] - w["e_interior_by_margin_d50"][f"{CORE:g}"])
        e_walls = E0 + float(np.mean(shifts))
        for seed in a.seeds:
            run(n, seed, "walls", e_walls)
    print("wrote", path)


if __name__ == "__main__":
    main()
