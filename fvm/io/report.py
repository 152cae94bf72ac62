"""Side-by-side figures and an HTML summary of several runs of the same column (one per engine).

For a vertical (P-wave) motion the zone paths are q - eps_a and q - p' (q signed, compression
positive, axis z); for a horizontal one tau_xz - gamma_xz and tau_xz - p' (fvm.io.plots.zone_paths).
All reports are compression-positive through :mod:`fvm.material.measures`. ``redraw`` is
``fvm plot`` on a run's or a compare's directory.
"""
from __future__ import annotations

import html
import json
import os
from pathlib import Path

import numpy as np

from ..site.motion import G_STANDARD
from .plots import (plot_inertial_number, plot_p_effective, plot_run, plot_spectra, plot_stress_paths, pyplot,
                    provenance, record_time, run_label, save_figure, time_offset, zone_depths, zone_paths)
from .results import read, shaking_direction


def load_run(run_dir) -> dict:
    d = read(Path(run_dir) / "results.h5")
    d["name"] = Path(run_dir).name
    d["direction"] = shaking_direction(d)
    d["label"] = run_label(d)
    timing = Path(run_dir) / "timing.json"
    d["timing"] = json.loads(timing.read_text()) if timing.is_file() else {}
    return d


def zone_picks(n_zones: int) -> dict:
    return {"bottom": 0, "middle": n_zones // 2, "top": n_zones - 1}


RU_UNDER_P_WAVE = (
    "r_u = (u - u0) / sigma'_v0 above 1 under a vertical P-wave does not by itself mean liquefaction: the "
    "undrained pore water (Biot modulus M, far stiffer than the skeleton) carries most of each pulse of total "
    "vertical stress the wave brings, so u swings by more than sigma'_v0 where sigma'_v0 is small (near the "
    "surface), and below u0 in extension, whatever the skeleton does. The effective stress tells: read p' (the "
    "p'(t) figure, and the zones whose final p' is below 5 % of the initial) rather than r_u.")


def config_of(d) -> dict:
    import tomllib
    try:
        return tomllib.loads(d["attrs"]["config"])
    except (KeyError, tomllib.TOMLDecodeError):
        return {}


def flat(table: dict, prefix: str = "") -> dict:
    """A config as {"table.key": value}; a [[layer]] item as layer[1].key (counted from the top)."""
    out = {}
    for k, v in table.items():
        name = f"{prefix}{k}"
        if isinstance(v, dict):
            out.update(flat(v, name + "."))
        elif isinstance(v, list) and v and all(isinstance(x, dict) for x in v):
            for i, item in enumerate(v):
                out.update(flat(item, f"{name}[{i + 1}]."))
        else:
            out[name] = v
    return out


def config_differences(runs) -> list[tuple[str, list]]:
    """(key, [value of each run, or None]) of the keys whose values differ between the runs' configs."""
    flats = [flat(config_of(d)) for d in runs]
    keys = sorted(set().union(*flats), key=lambda k: (k.split(".")[0], k))
    return [(k, [f.get(k) for f in flats]) for k in keys if len({json.dumps(f.get(k)) for f in flats}) > 1]


def caveats(d) -> list[str]:
    """The engine's caveats (fvm.material.registry.caveats_of) for each distinct material table of the run."""
    from ..material.registry import available_engines, caveats_of
    c = config_of(d)
    engine = c.get("run", {}).get("engine", "elastic")
    base = c.get("material", {})
    tables = [base] if "layer" not in c else [{**base, **la.get("material", {})} for la in c["layer"]]
    try:
        found = available_engines()[engine]
        return list(dict.fromkeys(x for t in tables for x in caveats_of(found, t)))
    except Exception as exc:   # an engine not installed here, or a table it no longer reads
        return [f"({engine}: no caveats: {exc})"]


def summary(run_dirs, out_dir) -> Path:
    """Figures comparing the runs (PNG and PDF), and ``summary.html``: the runs' key numbers, the
    differences of their configs, each engine's caveats, what r_u means under a P-wave, the figures."""
    plt = pyplot()
    runs = [load_run(r) for r in run_dirs]
    labels = [d["label"] for d in runs]
    for d in runs:   # labels that two runs share get the run's name
        if labels.count(d["label"]) > 1:
            d["label"] = f"{d['label']} ({d['name']})"
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    figs = [plot_stress_paths(runs, out / "stress_paths.png", plt)]

    fig, axes = plt.subplots(4, 1, figsize=(9, 9), sharex=True)
    for d in runs:
        z = d["mesh/nodes"][d["nodes/ids"], 2]
        surface = d["mesh/nodes"][:, 2].max()
        node_picks = {"surface": len(z) - 1, "middle": len(z) // 2, "base": 0}
        if "input/acceleration" in d:
            axes[3].plot(d["input/time"] + time_offset(d), d["input/acceleration"] / G_STANDARD, lw=0.6,
                         label=d["label"])
        axes[3].set_ylabel("applied\na / g")
        for ax, (label, i) in zip(axes, node_picks.items()):
            ax.plot(record_time(d), d["nodes/acceleration"][:, i, d["direction"]] / G_STANDARD, lw=0.6,
                    label=d["label"])
            ax.set_ylabel(f"{label}, {surface - z[i]:.1f} m\na / g")
    axes[0].legend(fontsize=7)
    axes[-1].set_xlabel("record time (s)")
    fig.suptitle(f"acceleration along {'xyz'[runs[0]['direction']]}")
    figs.append(save_figure(fig, out / "accelerations.png", plt))

    fig, axes = plt.subplots(1, 3, figsize=(12, 5), sharey=True)
    rows = []
    for d in runs:
        depth = zone_depths(d)
        path = zone_paths(d)
        p = path["p"]
        axes[0].plot(p[0], depth, "k:", lw=0.8)
        axes[0].plot(p[-1], depth, "o-", label=d["label"])
        axes[1].plot(np.abs(path["x"]).max(0), depth, "o-", label=d["label"])
        u = d["zones/pore_pressure"]
        sv = -d["zones/effective_stress"][0, :, 2, 2]
        ru = (u - u[0]) / sv
        axes[2].plot(ru.max(0), depth, "o-", label=d["label"])
        acc = np.abs(d["nodes/acceleration"][:, :, d["direction"]]).max(0) / G_STANDARD
        rows.append({"run": d["name"], "label": d["label"], "record": str(d["attrs"].get("motion", "")),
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
    figs.append(plot_p_effective(runs, out / "p_effective.png", plt))
    figs.append(plot_spectra(runs, out / "spectra.png", plt))
    if any("zones/inertial_number" in d for d in runs):
        figs.append(plot_inertial_number(runs, out / "inertial_number.png", plt))

    esc = html.escape
    table = "".join("<tr>" + "".join(f"<td>{esc(str(v))}</td>" for v in r.values()) + "</tr>" for r in rows)
    head = "".join(f"<th>{esc(k)}</th>" for k in rows[0])
    diffs = config_differences(runs)
    diff_rows = "".join(f"<tr><td><code>{esc(k)}</code></td>" + "".join(
        f"<td>{'&mdash;' if v is None else esc(json.dumps(v))}</td>" for v in vals) + "</tr>" for k, vals in diffs)
    diff_html = ("<table border=1 cellspacing=0 cellpadding=4><tr><th>key</th>"
                 + "".join(f"<th>{esc(d['label'])}</th>" for d in runs) + f"</tr>{diff_rows}</table>"
                 if diffs else "<p>The configs are the same.</p>")
    notes = "".join(f"<li><b>{esc(d['label'])}</b>: {esc(c)}</li>" for d in runs for c in caveats(d))
    if any(d["direction"] == 2 for d in runs) and any(float(r["max r_u"]) > 1 for r in rows):
        notes += f"<li>{esc(RU_UNDER_P_WAVE)}</li>"
    images = "".join(f'<p><img src="{f.name}" style="max-width:100%"><br><a href="{f.with_suffix(".pdf").name}">'
                     f"{f.with_suffix('.pdf').name}</a></p>" for f in figs)
    networks = [(d["label"], Path(r) / "figures" / "force_networks.png") for d, r in zip(runs, run_dirs)]
    images += "".join(f'<h2>REV force networks: {esc(name)}</h2><p><a href="{esc(rel)}">'
                      f'<img src="{esc(rel)}" style="max-width:100%"></a></p>'
                      for name, f in networks if f.is_file() for rel in [os.path.relpath(f, out)])
    origins = "".join(provenance_table(d) for d in runs)
    page = out / "summary.html"
    page.write_text(f"<html><head><meta charset='utf-8'><title>column comparison</title></head><body>"
                    f"<h1>Seismic column: {' vs '.join(esc(d['label']) for d in runs)}</h1>"
                    f"<table border=1 cellspacing=0 cellpadding=4><tr>{head}</tr>{table}</table>"
                    f"<h2>What differs between the configs</h2>{diff_html}"
                    f"<h2>Caveats</h2><ul>{notes}</ul>{origins}<h2>Figures</h2>{images}</body></html>")
    (out / "summary.json").write_text(json.dumps(rows, indent=2))
    return page


def provenance_table(d) -> str:
    """An HTML table of what each zone's initial state came from (results.h5 attribute ``provenance``:
    a DEM zone's packing, key, e and coordination, since a seed does not pin a packing), or ''."""
    rows = provenance(d)
    if not rows:
        return ""
    depth = zone_depths(d)
    cols = [("zone", "zone"), ("key", "packing key"), ("e", "e"), ("coordination", "coordination (geometric)"),
            ("mechanical_coordination", "coordination (mechanical)"), ("mu_c", "mu_c"), ("prepared_by", "prepared by")]
    fmt = lambda v: f"{v:.4f}" if isinstance(v, float) else str(v)  # noqa: E731
    body = "".join("<tr>" + f"<td>{depth[r['zone']]:.2f}</td>" + "".join(
        f"<td>{html.escape(fmt(r.get(k, '')))}</td>" for k, _ in cols) + "</tr>" for r in rows)
    return (f"<h2>Initial states: {html.escape(d['label'])}</h2><table border=1 cellspacing=0 cellpadding=4>"
            "<tr><th>depth (m)</th>" + "".join(f"<th>{t}</th>" for _, t in cols) + f"</tr>{body}</table>")


def redraw(directory) -> list[Path]:
    """``fvm plot DIR``: the figures of a run directory (DIR/results.h5), or of a ``compare``
    directory (each sub-directory's run, then the comparison and summary.html)."""
    directory = Path(directory)
    if (directory / "results.h5").is_file():
        return plot_run(directory / "results.h5", directory / "figures")
    runs = sorted(p.parent for p in directory.glob("*/results.h5"))
    if not runs:
        raise FileNotFoundError(f"{directory}: no results.h5 here or in its sub-directories (give a run's directory "
                                "or a compare's)")
    files = [f for r in runs for f in plot_run(r / "results.h5", r / "figures")]
    order = _compare_order(directory, runs)
    summary(order, directory)
    return files + sorted(directory.glob("*.png")) + [directory / "summary.html"]


def _compare_order(directory, runs):
    """The runs in the order of the earlier summary.json (the compare's config order), else by name."""
    done = directory / "summary.json"
    if done.is_file():
        names = [r["run"] for r in json.loads(done.read_text())]
        if sorted(names) == sorted(r.name for r in runs):
            return [directory / n for n in names]
    return runs


def describe_timing(t: dict) -> str:
    """A `wall_breakdown` (timing.json) in words: '237.4 s (material 236.6 s, workers busy 98%/90%)'."""
    if "shaking_s" not in t:
        return ""
    text = f"{t['shaking_s']:.1f} s"
    if "material_s" in t:
        busy = "/".join(f"{x:.0%}" for x in t["worker_share"])
        text += f" (material {t['material_s']:.1f} s, workers busy {busy})"
    return text
