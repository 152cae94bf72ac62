"""Side-by-side figures and an HTML summary of several runs of the same column (one per engine).

For a vertical (P-wave) motion the zone paths are q - eps_a and q - p' (q signed, compression
positive, axis z); for a horizontal one tau_xz - gamma_xz and tau_xz - p'. All reports are
compression-positive through :mod:`fvm.material.measures`.
"""
from __future__ import annotations

import html
import json
import os
from pathlib import Path

import numpy as np

from ..material import measures as ms
from ..site.motion import G_STANDARD
from .plots import pyplot, save_figure
from .results import read, shaking_direction


def load_run(run_dir) -> dict:
    d = read(Path(run_dir) / "results.h5")
    d["name"] = Path(run_dir).name
    d["direction"] = shaking_direction(d)
    timing = Path(run_dir) / "timing.json"
    d["timing"] = json.loads(timing.read_text()) if timing.is_file() else {}
    return d


def zone_picks(n_zones: int) -> dict:
    return {"bottom": 0, "middle": n_zones // 2, "top": n_zones - 1}


def zone_paths(d) -> dict:
    s, e = d["zones/effective_stress"], d["zones/strain"]
    if d["direction"] == 2:
        return {"x": 100 * ms.axial_strain(e), "x_label": "eps_a (%)", "y": ms.triaxial_deviator(s) / 1e3,
                "y_label": "q (kPa)", "p": ms.mean_stress(s) / 1e3}
    # shear: stress and strain with the tensor's sign, so that tau = G gamma
    return {"x": 100 * ms.shear_strain(e, 0, 2), "x_label": "gamma_xz (%)", "y": s[..., 0, 2] / 1e3,
            "y_label": "tau_xz (kPa)", "p": ms.mean_stress(s) / 1e3}


def summary(run_dirs, out_dir) -> Path:
    """Figures comparing the runs, and ``summary.html`` listing them with key numbers."""
    plt = pyplot()
    runs = [load_run(r) for r in run_dirs]
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    nz = runs[0]["zones/effective_stress"].shape[1]
    picks = zone_picks(nz)
    figs = []

    fig, axes = plt.subplots(2, 3, figsize=(13, 7))
    for d in runs:
        path = zone_paths(d)
        for col, (label, k) in enumerate(picks.items()):
            axes[0, col].plot(path["x"][:, k], path["y"][:, k], lw=0.8, label=d["name"])
            axes[1, col].plot(path["p"][:, k], path["y"][:, k], lw=0.8, label=d["name"])
            axes[0, col].set_title(f"{label} zone")
            axes[0, col].set_xlabel(path["x_label"])
            axes[1, col].set_xlabel("p' (kPa)")
            axes[0, col].set_ylabel(path["y_label"])
            axes[1, col].set_ylabel(path["y_label"])
    axes[0, 0].legend(fontsize=7)
    figs.append(save_figure(fig, out / "stress_paths.png", plt))

    fig, axes = plt.subplots(4, 1, figsize=(9, 9), sharex=True)
    for d in runs:
        z = d["mesh/nodes"][d["nodes/ids"], 2]
        node_picks = {"top": len(z) - 1, "middle": len(z) // 2, "bottom": 0}
        if "input/acceleration" in d:
            axes[3].plot(d["input/time"], d["input/acceleration"] / G_STANDARD, lw=0.6, label=d["name"])
        axes[3].set_ylabel("applied\na / g")
        for ax, (label, i) in zip(axes, node_picks.items()):
            ax.plot(d["time"], d["nodes/acceleration"][:, i, d["direction"]] / G_STANDARD, lw=0.6, label=d["name"])
            ax.set_ylabel(f"{label}\na / g")
    axes[0].legend(fontsize=7)
    axes[-1].set_xlabel("time (s)")
    figs.append(save_figure(fig, out / "accelerations.png", plt))

    fig, axes = plt.subplots(1, 3, figsize=(12, 5), sharey=True)
    rows = []
    for d in runs:
        surface = d["mesh/nodes"][:, 2].max()
        depth = surface - d["mesh/zone_centroids"][:, 2]
        path = zone_paths(d)
        p = path["p"]
        axes[0].plot(p[0], depth, "k:", lw=0.8)
        axes[0].plot(p[-1], depth, "o-", label=d["name"])
        axes[1].plot(np.abs(path["x"]).max(0), depth, "o-", label=d["name"])
        u = d["zones/pore_pressure"]
        sv = -d["zones/effective_stress"][0, :, 2, 2]
        ru = (u - u[0]) / sv
        axes[2].plot(ru.max(0), depth, "o-", label=d["name"])
        acc = np.abs(d["nodes/acceleration"][:, :, d["direction"]]).max(0) / G_STANDARD
        rows.append({"run": d["name"], "record": str(d["attrs"].get("motion", "")),
                     "peak acceleration bottom/middle/top (g)":
                     "/".join(f"{acc[i]:.3f}" for i in (0, len(acc) // 2, len(acc) - 1)),
                     "zones with final p' < 5 % of initial": int(np.sum(p[-1] < 0.05 * p[0])),
                     f"max |{path['x_label']}| top zone": f"{np.abs(path['x'][:, -1]).max():.3f}",
                     "max r_u": f"{ru.max():.2f}",
                     "engine": json.loads(d["attrs"].get("software", "{}")).get("engine", ""),
                     "shaking wall": describe_timing(d["timing"])})
    axes[0].set_xlabel("p' (kPa): initial dotted, final")
    axes[1].set_xlabel(f"max |{zone_paths(runs[0])['x_label']}|")
    axes[2].set_xlabel("max excess pore pressure ratio r_u")
    axes[0].set_ylabel("depth (m)")
    axes[0].invert_yaxis()
    axes[0].legend(fontsize=7)
    figs.append(save_figure(fig, out / "profiles.png", plt))

    if any("zones/inertial_number" in d for d in runs):
        fig, ax = plt.subplots(figsize=(9, 4))
        for d in runs:
            if "zones/inertial_number" in d:
                for label in ("bottom", "top"):
                    ax.semilogy(d["time"], d["zones/inertial_number"][:, picks[label]], lw=0.7,
                                label=f"{d['name']} {label}")
        ax.axhline(1e-3, color="k", ls="--", lw=0.8, label="quasi-static limit I = 1e-3")
        ax.set_xlabel("time (s)")
        ax.set_ylabel("inertial number I")
        ax.legend(fontsize=7)
        figs.append(save_figure(fig, out / "inertial_number.png", plt))

    table = "".join("<tr>" + "".join(f"<td>{html.escape(str(v))}</td>" for v in r.values()) + "</tr>" for r in rows)
    head = "".join(f"<th>{html.escape(k)}</th>" for k in rows[0])
    images = "".join(f'<p><img src="{f.name}" style="max-width:100%"></p>' for f in figs)
    networks = [(d["name"], Path(r) / "figures" / "force_networks.png") for d, r in zip(runs, run_dirs)]
    images += "".join(f'<h2>REV force networks: {html.escape(name)}</h2><p><a href="{html.escape(rel)}">'
                      f'<img src="{html.escape(rel)}" style="max-width:100%"></a></p>'
                      for name, f in networks if f.is_file() for rel in [os.path.relpath(f, out)])
    page = out / "summary.html"
    page.write_text(f"<html><head><meta charset='utf-8'><title>column comparison</title></head><body>"
                    f"<h1>Seismic column: {' vs '.join(html.escape(d['name']) for d in runs)}</h1>"
                    f"<table border=1 cellspacing=0 cellpadding=4><tr>{head}</tr>{table}</table>{images}</body></html>")
    (out / "summary.json").write_text(json.dumps(rows, indent=2))
    return page


def describe_timing(t: dict) -> str:
    """A `wall_breakdown` (timing.json) in words: '237.4 s (material 236.6 s, workers busy 98%/90%)'."""
    if "shaking_s" not in t:
        return ""
    text = f"{t['shaking_s']:.1f} s"
    if "material_s" in t:
        busy = "/".join(f"{x:.0%}" for x in t["worker_share"])
        text += f" (material {t['material_s']:.1f} s, workers busy {busy})"
    return text
