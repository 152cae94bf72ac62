"""How much results move with the CPU's code paths: BLAS kernels and numba's target.

Runs the same computations in child processes that differ only in environment variables which
select other code paths on this machine (as another CPU would):
  OPENBLAS_CORETYPE=Haswell   OpenBLAS's AVX2 kernels instead of the AVX-512 ones it picks here;
  NUMBA_CPU_NAME=generic      numba compiled for a generic x86-64 (no FMA, no AVX), own cache;
and reports the largest difference from the default run:
  - the element-test driver, undrained (Biot) triaxial on P2PSand to 4 % (q, p' curves);
  - the one-zone FVM model of the same test;
  - the P2PSand default column, first 0.3 s of its window (surface acceleration, p').
Prints a table and writes runs/bench/cpu_sensitivity.json (``--out``).

    .venv/bin/python -m studies.cpu_sensitivity [--out runs/bench]
    ... --smoke       # a tiny run (0.2 % strain, 0.02 s of column, no numba-generic variant): the CI's smoke test
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
P0, DR, EPS_END = 100e3, 0.5, 0.04   # the one-zone test of tests/test_fvm_element_equivalence.py
DURATION = 0.3                       # s of the column's window
SMOKE = dict(eps_end=0.002, duration=0.02, variants=("default", "openblas-haswell"))
VARIANTS = {"default": {}, "openblas-haswell": {"OPENBLAS_CORETYPE": "Haswell"},
            "numba-generic": {"NUMBA_CPU_NAME": "generic"}}


def child(npz: str, work: str, eps_end: float = EPS_END, duration: float = DURATION) -> None:
    """One variant (``--child NPZ WORK [EPS_END DURATION]``, run by `run_variant` in its environment): the
    three computations, their curves into NPZ."""
    from fvm.app import run
    from fvm.io import results
    from fvm.lab import element_test as et
    from fvm.lab.zone_test import one_zone_triaxial
    from p2psand import P2PSand

    out = {}
    spec = et.ElementTest(kind="triaxial", drainage="biot", p0=P0, max_strain=eps_end, strain_increment=2e-5,
                          biot_modulus=2e8, zone_data={"relative_density": DR})
    r = et.run(P2PSand(), spec)
    out["driver_q"], out["driver_p"] = r.q, r.p
    _, out["fvm_q"], out["fvm_p"] = one_zone_triaxial(P2PSand(), P0, eps_end, {"relative_density": np.full(1, DR)}, 2e8)
    column = run.run(REPO / "configs/column_default_p2psand.toml", Path(work) / "col",
                     overrides=[f"run.duration={duration}"], figures=False)   # a temporary folder: no figures
    d = results.read(column / "results.h5")
    out["column_surface_acc"], out["column_p"] = d["nodes/acceleration"][:, -1, 2], d["zones/mean_effective_stress"]
    np.savez(npz, **out)


def run_variant(name: str, env: dict, work: Path, eps_end: float = EPS_END, duration: float = DURATION) -> dict:
    path = work / f"{name}.npz"
    (work / name).mkdir()
    full = {**os.environ, **env, "OMP_NUM_THREADS": "1"}
    if "NUMBA_CPU_NAME" in env:
        full["NUMBA_CACHE_DIR"] = str(work / "numba-cache")
    cmd = [sys.executable, "-m", "studies.cpu_sensitivity", "--child", str(path), str(work / name), str(eps_end),
           str(duration)]
    subprocess.run(cmd, cwd=REPO, env=full, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return dict(np.load(path))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=REPO / "runs" / "bench")
    ap.add_argument("--smoke", action="store_true", help="a tiny run (the CI's smoke test)")
    a = ap.parse_args(argv)
    size = dict(eps_end=SMOKE["eps_end"], duration=SMOKE["duration"]) if a.smoke else {}
    variants = {k: v for k, v in VARIANTS.items() if not a.smoke or k in SMOKE["variants"]}
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        runs = {name: run_variant(name, env, work, **size) for name, env in variants.items()}
    base = runs["default"]
    report = {}
    for name, data in runs.items():
        if name == "default":
            continue
        report[name] = {key: float(np.max(np.abs(data[key] - base[key])) / np.max(np.abs(base[key])))
                        for key in base}
    print(f"{'quantity':22s}" + "".join(f"{n:>20s}" for n in report))
    for key in base:
        print(f"{key:22s}" + "".join(f"{report[n][key]:20.2e}" for n in report))
    print("(largest difference from the default run / largest value of the default run)")
    a.out.mkdir(parents=True, exist_ok=True)
    (a.out / "cpu_sensitivity.json").write_text(json.dumps(report, indent=1))


if __name__ == "__main__":
    if sys.argv[1:2] == ["--child"]:
        child(sys.argv[2], sys.argv[3], *map(float, sys.argv[4:6]))
    else:
        main()
