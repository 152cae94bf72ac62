"""Figures of a column run from results.h5 (compression-positive quantities, via fvm.material.measures)."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from ..site.motion import G_STANDARD
from .paraview import read_snapshot_index
from .results import read, shaking_direction


def pyplot():
    """matplotlib.pyplot on the Agg backend (no display needed)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def plot_run(results_path, out_dir, direction: int | None = None) -> list[Path]:
    plt = pyplot()
    d = read(results_path)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    t = d["time"]
    acc = d["nodes/acceleration"]
    if direction is None:
        direction = shaking_direction(d)
    z_nodes = d["mesh/nodes"][d["nodes/ids"], 2]
    z_zones = d["mesh/zone_centroids"][:, 2]
    surface = d["mesh/nodes"][:, 2].max()
    picks = {"bottom": 0, "middle": len(z_nodes) // 2, "top": len(z_nodes) - 1}
    files = []

    fig, axes = plt.subplots(4, 1, figsize=(8, 9), sharex=True)
    if "input/acceleration" in d:   # the motion as applied (window, ramps, baseline, scaling)
        a_in = d["input/acceleration"] / G_STANDARD
        axes[0].plot(d["input/time"], a_in, lw=0.7, color="k")
        axes[0].text(0.99, 0.9, f"applied at the base, peak {np.abs(a_in).max():.3f} g",
                     transform=axes[0].transAxes, ha="right", va="top", fontsize=8)
    axes[0].set_ylabel("input\na / g")
    for ax, (label, i) in zip(axes[1:], reversed(list(picks.items()))):
        a = acc[:, i, direction] / G_STANDARD
        ax.plot(t, a, lw=0.7)
        ax.set_ylabel(f"{label}\na / g")
        ax.text(0.99, 0.9, f"depth {surface - z_nodes[i]:.1f} m, peak {np.abs(a).max():.3f} g",
                transform=ax.transAxes, ha="right", va="top", fontsize=8)
    axes[-1].set_xlabel("time (s)")
    fig.suptitle(f"acceleration along {'xyz'[direction]}")
    files.append(save_figure(fig, out / "acceleration_histories.png", plt))

    strain = d["zones/strain"]
    gamma = np.abs(2 * strain[:, :, min(direction, 1), 2]) if direction != 2 else np.abs(strain[:, :, 2, 2])
    p = d["zones/mean_effective_stress"]
    fig, axes = plt.subplots(1, 3, figsize=(11, 5), sharey=True)
    axes[0].plot(np.abs(acc[:, :, direction]).max(0) / G_STANDARD, surface - z_nodes, "o-")
    axes[0].set_xlabel("peak acceleration (g)")
    axes[0].set_ylabel("depth (m)")
    axes[1].plot(100 * gamma.max(0), surface - z_zones, "o-")
    axes[1].set_xlabel(("max shear strain" if direction != 2 else "max |axial strain|") + " (%)")
    axes[2].plot(p[0] / 1e3, surface - z_zones, "o-", label="initial")
    axes[2].plot(p[-1] / 1e3, surface - z_zones, "s-", label="final")
    axes[2].set_xlabel("p' (kPa)")
    axes[2].legend()
    axes[0].invert_yaxis()
    files.append(save_figure(fig, out / "profiles.png", plt))

    u = d["zones/pore_pressure"]
    if np.any(u):
        sv = -d["zones/effective_stress"][0, :, 2, 2]  # initial sigma'_v
        ru = (u - u[0]) / sv
        fig, ax = plt.subplots(figsize=(8, 4))
        for label, i in picks.items():
            k = min(i, len(z_zones) - 1)
            ax.plot(t, ru[:, k], label=f"{label} zone ({surface - z_zones[k]:.1f} m)")
        ax.set_xlabel("time (s)")
        ax.set_ylabel("excess pore pressure ratio r_u")
        ax.legend()
        files.append(save_figure(fig, out / "pore_pressure_ratio.png", plt))
    if "zones/excess_pore_pressure_ratio" in d and np.any(np.isfinite(d["zones/excess_pore_pressure_ratio"])):
        files.append(plot_ru_profiles(d, out / "ru_profiles.png", plt))
    snapshots = Path(results_path).parent / "snapshots"
    if read_snapshot_index(snapshots):
        files.append(plot_force_networks(snapshots, out / "force_networks.png", depth=surface - z_zones))
    return files


def plot_force_networks(snapshot_dir, path, depth=None, plane: int = 0):
    """The paper's Fig. 23: the contact-force network of the bottom, middle and top snapshotted
    zones at their first (before) and last (after) snapshot, the contacts (lines between centres,
    partners across a periodic face drawn at their image) projected onto the vertical plane of axes
    ``plane`` (0: x) and z, line width proportional to the normal force (the same scale in a zone's
    two panels: 3 pt at that zone's largest force before). ``depth`` [nz] (m) labels the zones."""
    import matplotlib.collections
    import meshio

    plt = pyplot()
    entries = read_snapshot_index(snapshot_dir)
    zones = sorted({e["zone"] for e in entries})
    nz = len(depth) if depth is not None else max(zones) + 1
    wanted = {"bottom": 0, "middle": nz // 2, "top": nz - 1}
    picks = {label: min(zones, key=lambda z: abs(z - k)) for label, k in wanted.items()}
    fig, axes = plt.subplots(2, 3, figsize=(12, 8.4), squeeze=False)
    for col, (label, zone) in enumerate(picks.items()):
        mine = sorted((e for e in entries if e["zone"] == zone and "vtu" in e), key=lambda e: e["time"])
        scale = frame = None
        for row, e in enumerate((mine[0], mine[-1])):
            mesh = meshio.read(Path(snapshot_dir) / e["vtu"])
            lines = mesh.cells_dict["line"]
            fn = np.concatenate([b for b, c in zip(mesh.cell_data["normal_force"], mesh.cells) if c.type == "line"])
            scale = scale or (fn.max() if len(fn) and fn.max() > 0 else 1.0)
            ends = mesh.points[lines][:, :, [plane, 2]]
            ax = axes[row, col]
            ax.add_collection(matplotlib.collections.LineCollection(ends, linewidths=3.0 * fn / scale, colors="k"))
            frame = frame or (mesh.points[:, plane].min(), mesh.points[:, plane].max(), mesh.points[:, 2].min(),
                              mesh.points[:, 2].max())   # the REV's extent before: both panels of a zone alike
            ax.set_xlim(frame[:2])
            ax.set_ylim(frame[2:])
            ax.set_aspect("equal")
            where = f", depth {depth[zone]:.1f} m" if depth is not None else ""
            ax.set_title(f"{label} zone {zone}{where}\n{'before' if row == 0 else 'after'}: t = {e['time']:.3f} s, "
                         f"{len(fn)} contacts, mean F_n {fn.mean() if len(fn) else 0:.3g} N", fontsize=8)
            ax.set_xlabel(f"{'xyz'[plane]} (m)")
            ax.set_ylabel("z (m)")
    fig.suptitle("REV contact-force networks (line width ~ normal force, per zone)")
    return save_figure(fig, path, plt)


def depth_levels(depth, values):
    """Distinct depths (m, ascending) and the mean of ``values`` [n, nz] over the zones at each."""
    levels, index = np.unique(np.round(depth, 6), return_inverse=True)
    weights = np.zeros((len(depth), len(levels)))
    weights[np.arange(len(depth)), index.ravel()] = 1.0
    finite = np.where(np.isfinite(values), values, 0.0)
    return levels, (finite @ weights) / weights.sum(0)


def plot_ru_profiles(d, path, plt):
    """r_u against depth at six times and its peak per depth; r_u and (with flow) the vertical
    Darcy flux q_z over depth and time."""
    t = d["time"]
    depth = d["mesh/nodes"][:, 2].max() - d["mesh/zone_centroids"][:, 2]
    levels, ru = depth_levels(depth, d["zones/excess_pore_pressure_ratio"])
    flux = "zones/darcy_flux" in d
    fig, axes = plt.subplots(1, 3 if flux else 2, figsize=(14 if flux else 10, 5))
    for i in np.unique(np.linspace(0, len(t) - 1, 6).astype(int)):
        axes[0].plot(ru[i], levels, "o-", ms=3, label=f"t = {t[i]:.2f} s")
    axes[0].plot(ru.max(0), levels, "k--", label="peak")
    axes[0].set_xlabel("excess pore pressure ratio r_u")
    axes[0].set_ylabel("depth (m)")
    axes[0].invert_yaxis()
    axes[0].legend(fontsize=7)
    edges = np.r_[levels[0] - 0.5 * np.diff(levels[:2]).sum(), 0.5 * (levels[1:] + levels[:-1]),
                  levels[-1] + 0.5 * np.diff(levels[-2:]).sum()] if len(levels) > 1 else np.r_[levels - 0.5, levels + 0.5]
    maps = [(ru, "r_u", "viridis")]
    if flux:
        maps.append((depth_levels(depth, d["zones/darcy_flux"][..., 2])[1], "vertical Darcy flux q_z (m/s, up +)",
                     "coolwarm"))
    for ax, (values, label, cmap) in zip(axes[1:], maps):
        lim = np.abs(values).max() or 1.0
        image = ax.pcolormesh(t, edges, values.T[:, :-1] if len(t) > 1 else values.T, shading="flat", cmap=cmap,
                              vmin=-lim if cmap == "coolwarm" else None, vmax=lim if cmap == "coolwarm" else None)
        fig.colorbar(image, ax=ax, label=label)
        ax.set_xlabel("time (s)")
        ax.set_ylabel("depth (m)")
        ax.invert_yaxis()
    return save_figure(fig, path, plt)


def save_figure(fig, path, plt):
    """Write ``fig`` to ``path`` (PNG, 110 dpi), close it, return the path."""
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
