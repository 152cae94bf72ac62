"""The DEM engine's ``moduli()`` (affine, Voigt: upper bounds kept for the time step) against its REVs'
measured tangents, on the default DEM column at its geostatic state: what the host's hourglass control,
which takes its stiffness from ``moduli()``, gives the DEM zones' sub-zone modes (docs/column-peer.md).

The column of configs/column_default_dem.toml (300-sphere REVs, one per zone), equilibrium as
tests/test_column_engines.py (unbalanced-force ratio 1e-2, at most 400 steps), one worker; then
``Pool.probe`` (central, +-1e-5, relaxed) along an isotropic (K = tr(dsigma) / 9), a simple-shear xz
(G = dsigma_xz / 2) and an oedometric zz (M = dsigma_zz) strain. Writes ``OUT/dem_hourglass_moduli.json``.

    PYTHONPATH=. OMP_NUM_THREADS=1 .venv/bin/python -m studies.dem_hourglass_moduli --out runs/dem_moduli
        [--set KEY=VALUE ...] [--relax 2000]
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from fvm.spec import config as cfgmod
from fvm.site.column import build_model

REPO = Path(__file__).resolve().parents[1]
CONFIG = REPO / "configs" / "column_default_dem.toml"
OVERRIDES = ["equilibrium.ratio=1e-2", "equilibrium.max_steps=400", "material.workers=1"]
DIRECTIONS = {"isotropic": np.eye(3), "shear_xz": np.array([[0.0, 0, 1], [0, 0, 0], [1, 0, 0]]),
              "oedometric_zz": np.diag([0.0, 0.0, 1.0])}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=REPO / "runs" / "dem_moduli")
    ap.add_argument("--set", nargs="*", default=[], help="config overrides after the study's own (KEY=VALUE)")
    ap.add_argument("--relax", type=int, default=2000, help="DEM steps of each quiet spell of the probes")
    args = ap.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    cfg = cfgmod.load(CONFIG, overrides=OVERRIDES + args.set)
    model = build_model(cfg)
    try:
        model.solve_equilibrium(cfg.equilibrium.ratio, cfg.equilibrium.max_steps)
        bulk, shear = model.material.moduli()
        t = {k: model.material.probe(d, relax=args.relax) for k, d in DIRECTIONS.items()}
    finally:
        model.material.close()
    measured = {"K": np.trace(t["isotropic"], axis1=1, axis2=2) / 9, "G": t["shear_xz"][:, 0, 2] / 2,
                "M": t["oedometric_zz"][:, 2, 2]}
    affine = {"K": bulk, "G": shear, "M": bulk + 4 * shear / 3}
    p = -np.trace(model.effective_stress, axis1=1, axis2=2) / 3

    def mpa(a):
        return [round(float(v) / 1e6, 2) for v in a]
    result = {"p_kpa": [round(float(v) / 1e3, 2) for v in p],
              **{f"{k}_affine_mpa": mpa(affine[k]) for k in affine},
              **{f"{k}_probe_mpa": mpa(measured[k]) for k in measured},
              **{f"{k}_affine_over_probe": [round(float(v), 2) for v in affine[k] / measured[k]] for k in affine}}
    (args.out / "dem_hourglass_moduli.json").write_text(json.dumps(result, indent=1))
    print(json.dumps(result, indent=1))


if __name__ == "__main__":
    main()
