"""Physics check of a change to the REV's DEM step (issue 24): the undrained cyclic test of
`rev_cyclic.py` (Dr 0.59, CSR 0.163, 300 spheres, model 1 x 10) run by this tree and by TREE (a
``git archive`` of another commit), each in its own process from its own directory.

    OMP_NUM_THREADS=1 .venv/bin/python -m studies.rev_engine_check --ref TREE --cycles 3 --out runs/engine_check
    ... --ref TREE --cycles 6 --seeds 1 2 3          # for a change that is not exact
    ... --ref TREE --env NAME=VALUE                   # an environment variable of this tree's run only

Per seed: whether every dataset of the two .h5 files is equal bit for bit, and the largest
|p' difference| / p'0 and |q difference| / (2 CSR p'0) over the common steps (the time-step
study's measure, scripts/probes/rev_time_step.py: 1 % of p'0 over 6 cycles). This tree's run is
on its workers' allocator (`yadeenv.malloc_preload`: jemalloc), TREE's on glibc's. Writes
<out>/check.json.
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path

import h5py
import numpy as np

from rev_yade.dem import yadeenv

ROOT = Path(__file__).resolve().parents[1]
CASE, CSR, P0 = "cyclic_Dr0.59_CSR0.163", 0.163, 60e3


def rev_cyclic(tree: Path) -> list[str]:
    """The command of ``tree``'s cyclic study: the package's module, or the script of a tree from before
    the package (scripts/studies/rev_cyclic.py)."""
    if (tree / "studies" / "rev_cyclic.py").is_file():
        return [sys.executable, "-m", "studies.rev_cyclic"]
    return [sys.executable, str(tree / "scripts/studies/rev_cyclic.py")]


def run(tree: Path, out: Path, seed: int, cycles: float, env: dict) -> Path:
    """rev_cyclic of ``tree`` for one seed, in environment ``env`` -> its .h5."""
    env = dict(env, OMP_NUM_THREADS="1", PYTHONPATH=str(tree))
    cmd = rev_cyclic(tree) + ["--case", CASE, "--seed", str(seed), "--max-cycles", str(cycles), "--out", str(out.resolve())]
    subprocess.run(cmd, check=True, cwd=tree, env=env, stdout=subprocess.DEVNULL)
    return out / f"{CASE}.h5"


def datasets(path: Path) -> dict:
    out = {}
    with h5py.File(path, "r") as f:
        f.visititems(lambda k, v: out.__setitem__(k, v[()]) if isinstance(v, h5py.Dataset) else None)
    return out


def compare(a: Path, b: Path) -> dict:
    da, db = datasets(a), datasets(b)
    differ = [k for k in sorted(set(da) | set(db)) if k not in da or k not in db
              or np.shape(da[k]) != np.shape(db[k]) or not np.array_equal(da[k], db[k], equal_nan=True)]
    p, q = ("p", "q")
    n = min(len(da[p]), len(db[p]))
    return dict(bit_identical=not differ, datasets=len(da), differing=differ,
                max_dp_over_p0=float(np.abs(da[p][:n] - db[p][:n]).max() / P0),
                max_dq_over_amp=float(np.abs(da[q][:n] - db[q][:n]).max() / (2 * CSR * P0)),
                steps=[len(da[p]), len(db[p])], p_end_over_p0=[float(da[p][-1] / P0), float(db[p][-1] / P0)])


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--ref", required=True, type=Path, help="the other tree")
    ap.add_argument("--cycles", type=float, default=3.0)
    ap.add_argument("--seeds", type=int, nargs="+", default=[1])
    ap.add_argument("--out", type=Path, default=Path("runs/engine_check"))
    ap.add_argument("--env", action="append", default=[], metavar="NAME=VALUE",
                    help="an environment variable of this tree's run only (e.g. LD_PRELOAD=...), repeatable")
    a = ap.parse_args(argv)
    report = {"ref": str(a.ref), "cycles": a.cycles, "env": a.env, "command": " ".join(sys.argv), "seeds": {}}
    for seed in a.seeds:
        new = run(ROOT, a.out / f"new_s{seed}", seed, a.cycles,
                  dict(os.environ, **yadeenv.malloc_preload(), **dict(kv.split("=", 1) for kv in a.env)))
        ref = run(a.ref.resolve(), a.out / f"ref_s{seed}", seed, a.cycles, dict(os.environ))
        report["seeds"][seed] = r = compare(new, ref)
        print(f"seed {seed}: bit-identical {r['bit_identical']} ({r['datasets']} datasets; differing: "
              f"{r['differing'][:6]}), max |dp'|/p'0 {r['max_dp_over_p0']:.2e}, max |dq|/amp {r['max_dq_over_amp']:.2e}, "
              f"steps {r['steps']}", flush=True)
    a.out.mkdir(parents=True, exist_ok=True)
    (a.out / "check.json").write_text(json.dumps(report, indent=1))


if __name__ == "__main__":
    main()
