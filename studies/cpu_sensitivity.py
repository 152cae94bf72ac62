"""How much results move with the CPU's code paths: BLAS kernels and numba's target.

Runs the same computations in child processes that differ only in environment variables which
select other code paths on this machine (as another CPU would):
  OPENBLAS_CORETYPE=Haswell   OpenBLAS's AVX2 kernels instead of the AVX-512 ones it picks here;
  NUMBA_CPU_NAME=generic      numba compiled for a generic x86-64 (no FMA, no AVX), own cache;
and reports the largest difference from the default run:
  - the element-test driver, undrained (Biot) triaxial on P2PSand to 4 % (q, p' curves);
  - the one-zone FVM model of the same test;
  - the P2PSand default column, first 0.3 s of its window (surface acceleration, p').
Prints a table and writes runs/bench/cpu_sensitivity.json.

    .venv/bin/python scripts/studies/cpu_sensitivity.py
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[2]
P0, DR, EPS_END = 100e3, 0.5, 0.04   # the one-zone test of tests/test_fvm_element_equivalence.py
VARIANTS = {"default": {}, "openblas-haswell": {"OPENBLAS_CORETYPE": "Haswell"},
            "numba-generic": {"NUMBA_CPU_NAME": "generic"}}


def child(npz: str, work: str) -> None:
    """One variant (``--child NPZ WORK``, run by `run_variant` in its environment): the three
    computations, their curves into NPZ."""
    from fvm.app import run
    from fvm.io import results
    from fvm.lab import element_test as et
    from fvm.lab.zone_test import one_zone_triaxial
    from p2psand import P2PSand

    out = {}
    spec = et.ElementTest(kind="triaxial", drainage="biot", p0=P0, max_strain=EPS_END, strain_increment=2e-5,
                          biot_modulus=2e8, zone_data={"relative_density": DR})
    r = et.run(P2PSand(), spec)
    out["driver_q"], out["driver_p"] = r.q, r.p
    _, out["fvm_q"], out["fvm_p"] = one_zone_triaxial(P2PSand(), P0, EPS_END, {"relative_density": np.full(1, DR)}, 2e8)
    column = run.run(REPO / "configs/column_default_p2psand.toml", Path(work) / "col", overrides=["run.duration=0.3"])
    d = results.read(column / "results.h5")
    out["column_surface_acc"], out["column_p"] = d["nodes/acceleration"][:, -1, 2], d["zones/mean_effective_stress"]
    np.savez(npz, **out)


def run_variant(name: str, env: dict, work: Path) -> dict:
    path = work / f"{name}.npz"
    (work / name).mkdir()
    full = {**os.environ, **env, "OMP_NUM_THREADS": "1"}
    if "NUMBA_CPU_NAME" in env:
        full["NUMBA_CACHE_DIR"] = str(work / "numba-cache")
    subprocess.run([sys.executable, __file__, "--child", str(path), str(work / name)], cwd=REPO, env=full, check=True,
                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return dict(np.load(path))


def main():
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        runs = {name: run_variant(name, env, work) for name, env in VARIANTS.items()}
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
    out = REPO / "runs" / "bench"
    out.mkdir(parents=True, exist_ok=True)
    (out / "cpu_sensitivity.json").write_text(json.dumps(report, indent=1))


if __name__ == "__main__":
    if sys.argv[1:2] == ["--child"]:
        child(*sys.argv[2:4])
    else:
        main()
