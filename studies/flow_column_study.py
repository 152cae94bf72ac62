"""The paper's P2PSand columns with pore-water flow (issue 17 study).

Dr 60 % and 25 % (configs/column_p2psand_dr{60,25}.toml: full record, vertical, 0.8 g), each
undrained and with flow at a sand permeability (Toyoura, k = 2e-4 m/s) and a gravel one (1e-2 m/s),
drained surface; after the record, ``--reconsolidation`` s (default 60) at rest with the base held.
Per case: zones that reached p' <= 5 % of p'0 (and p' < 1 kPa), peak r_u per depth, the top zone's
peak strains, the surface settlement (relative to the base) at the end of shaking and after the
re-consolidation. Runs one case at a time, in-process (no results files).

    PYTHONPATH=. OMP_NUM_THREADS=1 .venv/bin/python -m studies.flow_column_study \
        [--out runs/flow_study] [--reconsolidation 60] [--set run.duration=2 ...]
writes <out>/flow_column_study.json and <out>/flow_column_study.png.
"""
from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from fvm.app import run

from fvm.spec import config
from fvm.io.plots import pyplot, save_figure
from fvm.material.measures import mean_stress
from fvm.site.column import attach_base_motion, build_model, prepare_motion

REPO = Path(__file__).resolve().parents[1]
CASES = [("undrained", None), ("sand k 2e-4", 2e-4), ("gravel k 1e-2", 1e-2)]


def overrides(k):
    return () if k is None else ('water.drainage="flow"', f"water.permeability={k}", 'water.drained=["zmax"]')


def run_case(path: Path, k, reconsolidation: float, every: int = 20, extra=()) -> dict:
    c = config.load(path, overrides=[*overrides(k), *extra])
    motion = prepare_motion(c)
    model = build_model(c)
    start = time.perf_counter()
    model.solve_equilibrium(c.equilibrium.ratio, c.equilibrium.max_steps)
    attach_base_motion(model, motion, c)
    mesh = model.mesh
    top, base = int(mesh.node_sets["zmax"][0]), int(mesh.node_sets["zmin"][0])
    p_eff0 = mean_stress(model.effective_stress).copy()
    sv0 = -model.effective_stress[:, 2, 2].copy()
    u0 = model.pore_pressure().copy()
    track = {"p_min": p_eff0.copy(), "ru_max": np.zeros(mesh.n_zones), "top_strain_max": 0.0,
             "top_axial_max": 0.0, "t": [], "settlement": [], "ru_mid": []}
    top_zone = int(np.argmax(mesh.zone_centroids()[:, 2]))
    mid_zone = int(np.argsort(mesh.zone_centroids()[:, 2])[mesh.n_zones // 2])

    def observe(m):
        if m.n_steps % every:
            return
        p = mean_stress(m.effective_stress)
        np.minimum(track["p_min"], p, out=track["p_min"])
        ru = (m.pore_pressure() - u0) / sv0
        np.maximum(track["ru_max"], ru, out=track["ru_max"])
        e = m.strain[top_zone]
        track["top_axial_max"] = max(track["top_axial_max"], abs(e[2, 2]))
        track["top_strain_max"] = max(track["top_strain_max"], float(np.abs(e).max()))
        if m.n_steps % (10 * every) == 0:
            track["t"].append(m.time)
            track["settlement"].append(float(-(m.u[top, 2] - m.u[base, 2])))
            track["ru_mid"].append(float(ru[mid_zone]))

    shaking = motion.duration if c.duration is None else min(c.duration, motion.duration)   # [run] duration caps it
    model.run(shaking, observe, dt_refresh=run.DT_REFRESH_STEPS)
    shaking_end = float(-(model.u[top, 2] - model.u[base, 2]))
    ru_end = ((model.pore_pressure() - u0) / sv0).tolist()
    if reconsolidation > 0:
        model.run(shaking + reconsolidation, observe, dt_refresh=run.DT_REFRESH_STEPS)
    final = float(-(model.u[top, 2] - model.u[base, 2]))
    depth = float(mesh.nodes[:, 2].max()) - mesh.zone_centroids()[:, 2]
    order = np.argsort(depth)
    return {"config": path.name, "permeability": k, "depth_m": depth[order].tolist(),
            "zones_p_below_5pct": int(np.sum(track["p_min"] <= 0.05 * p_eff0)),
            "zones_p_below_1kPa": int(np.sum(track["p_min"] < 1e3)),
            "p_min_over_p0": (track["p_min"] / p_eff0)[order].tolist(),
            "peak_ru": track["ru_max"][order].tolist(), "ru_end_of_shaking": np.array(ru_end)[order].tolist(),
            "top_zone_peak_abs_strain": track["top_strain_max"], "top_zone_peak_axial_strain": track["top_axial_max"],
            "settlement_end_of_shaking_m": shaking_end, "settlement_after_reconsolidation_m": final,
            "reconsolidation_s": reconsolidation, "steps": model.n_steps,
            "dt_over_diffusion_limit": model.dt / model.hydro.diffusion_limit() if k else 0.0,
            "scheme": getattr(model.hydro, "scheme", "undrained"),
            "wall_s": time.perf_counter() - start,
            "history": {"t": track["t"], "settlement": track["settlement"], "ru_mid": track["ru_mid"]}}


def figure(results, out: Path):
    plt = pyplot()
    fig, axes = plt.subplots(1, 3, figsize=(15, 5))
    colours = {name: f"C{i}" for i, (name, _) in enumerate(CASES)}
    for r in results:
        style, colour = ("-" if "60" in r["config"] else "--"), colours[r["case"]]
        label = f"{r['config'].replace('column_p2psand_', '').replace('.toml', '')}, {r['case']}"
        axes[0].plot(r["peak_ru"], r["depth_m"], style, marker="o", ms=3, color=colour, label=label)
        h = r["history"]
        axes[1].plot(h["t"], 1e3 * np.array(h["settlement"]), style, color=colour, label=label)
        axes[2].plot(h["t"], h["ru_mid"], style, color=colour, label=label)
    axes[0].invert_yaxis()
    axes[0].set_xlabel("peak r_u")
    axes[0].set_ylabel("depth (m)")
    axes[1].set_xlabel("time (s)")
    axes[1].set_ylabel("surface settlement relative to the base (mm)")
    axes[2].set_xlabel("time (s)")
    axes[2].set_ylabel("r_u at mid-depth")
    axes[0].legend(fontsize=7)
    return save_figure(fig, out / "flow_column_study.png", plt)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="runs/flow_study")
    ap.add_argument("--reconsolidation", type=float, default=60.0)
    ap.add_argument("--configs", nargs="*", default=["column_p2psand_dr60.toml", "column_p2psand_dr25.toml"])
    ap.add_argument("--set", nargs="*", default=[], help="config overrides for every case (KEY=VALUE)")
    ap.add_argument("--replot", help="redraw the figure from a flow_column_study.json, run nothing")
    ap.add_argument("--cases", nargs="*", default=[name for name, _ in CASES], help="among: " + ", ".join(
        name for name, _ in CASES))
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    if args.replot:
        print(figure(json.loads(Path(args.replot).read_text()), out))
        return
    results = []
    for name in args.configs:
        for case, k in [(n, k) for n, k in CASES if n in args.cases]:
            r = run_case(REPO / "configs" / name, k, args.reconsolidation, extra=args.set)
            r["case"] = case
            results.append(r)
            print(f"{name} {case}: zones p' <= 5 % p'0: {r['zones_p_below_5pct']}, p' < 1 kPa: "
                  f"{r['zones_p_below_1kPa']}; peak r_u {max(r['peak_ru']):.3f} (top {r['peak_ru'][0]:.3f}); "
                  f"top-zone peak |strain| {100 * r['top_zone_peak_abs_strain']:.3f} %; settlement "
                  f"{1e3 * r['settlement_end_of_shaking_m']:.2f} mm at the end of shaking, "
                  f"{1e3 * r['settlement_after_reconsolidation_m']:.2f} mm after {args.reconsolidation:g} s; "
                  f"{r['steps']} steps, {r['scheme']} (dt / diffusion limit {r['dt_over_diffusion_limit']:.3g}), "
                  f"{r['wall_s']:.1f} s wall", flush=True)
            (out / "flow_column_study.json").write_text(json.dumps(results, indent=1))
    print(figure(results, out))


if __name__ == "__main__":
    main()
