"""Figures of a column run from results.h5 (compression-positive quantities, via fvm.material.measures).

Each figure is written as PNG (110 dpi) and PDF (vector, for publishing) side by side. Times are
the record's own (results.h5 ``record_time_offset`` + the run's time), depths in metres below the
surface (of zone centres; recorded nodes at their elevation). Per run (``plot_run``):
acceleration_histories, profiles, pore_pressure_ratio, ru_profiles (with water), and
stress_paths (q - eps_a and q - p' at every depth for a vertical motion; tau_xz - gamma_xz and
tau_xz - p' for a horizontal one), p_effective (p'(t) per depth), spectra (5 %-damped PSA at the
surface and the base, the surface/base transfer function) and inertial_number (DEM REVs: masked
where p' < ``P_FLOOR`` x the zone's initial p').
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from ..material import measures as ms
from ..site.motion import G_STANDARD
from ..site.spectra import fourier_amplitude, konno_ohmachi, next_pow2, response_spectrum, transfer_function
from .paraview import read_snapshot_index
from .results import read, shaking_direction

MAX_DEPTHS = 12     # stress-path and p'(t) panels: every depth up to this many, else this many evenly spaced
P_FLOOR = 0.05      # the inertial number is masked where p' < P_FLOOR p'_0 (the zone's initial p'): I = |D| d50
#                     sqrt(rho_s / p') grows without bound as p' -> 0, where a liquefied REV has no contact
#                     network to be quasi-static about (the same 5 % the summary counts zones with final p' below)
PERIODS = np.geomspace(0.02, 2.0, 60)   # s, response spectra
DAMPING = 0.05                          # of the response spectra
TF_FLOOR = 0.02   # the transfer function is not drawn where the base's smoothed Fourier amplitude is below this x its peak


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
        axes[0].plot(d["input/time"] + time_offset(d), a_in, lw=0.7, color="k")
        axes[0].text(0.99, 0.9, f"applied at the base, peak {np.abs(a_in).max():.3f} g",
                     transform=axes[0].transAxes, ha="right", va="top", fontsize=8)
    axes[0].set_ylabel("input\na / g")
    for ax, (label, i) in zip(axes[1:], reversed(list(picks.items()))):
        a = acc[:, i, direction] / G_STANDARD
        ax.plot(record_time(d), a, lw=0.7)
        ax.set_ylabel(f"{label}\na / g")
        ax.text(0.99, 0.9, f"depth {surface - z_nodes[i]:.1f} m, peak {np.abs(a).max():.3f} g",
                transform=ax.transAxes, ha="right", va="top", fontsize=8)
    axes[-1].set_xlabel("record time (s)")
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
            ax.plot(record_time(d), ru[:, k], label=f"{label} zone ({surface - z_zones[k]:.1f} m)")
        ax.set_xlabel("record time (s)")
        ax.set_ylabel("excess pore pressure ratio r_u")
        ax.legend()
        files.append(save_figure(fig, out / "pore_pressure_ratio.png", plt))
    if "zones/excess_pore_pressure_ratio" in d and np.any(np.isfinite(d["zones/excess_pore_pressure_ratio"])):
        files.append(plot_ru_profiles(d, out / "ru_profiles.png", plt))
    runs = [dict(d, direction=direction, label=run_label(d))]
    files.append(plot_stress_paths(runs, out / "stress_paths.png", plt))
    files.append(plot_p_effective(runs, out / "p_effective.png", plt))
    files.append(plot_spectra(runs, out / "spectra.png", plt))
    if "zones/inertial_number" in d:
        files.append(plot_inertial_number(runs, out / "inertial_number.png", plt))
    snapshots = Path(results_path).parent / "snapshots"
    if read_snapshot_index(snapshots):
        files.append(plot_force_networks(snapshots, out / "force_networks.png", depth=surface - z_zones))
    return files


# ----------------------------------------------------------------- shared by plot_run and the comparison
def time_offset(d) -> float:
    """The record's time (s) at the run's t = 0 (results.h5 attribute, 0 for older files)."""
    return float(d.get("attrs", {}).get("record_time_offset", 0.0))


def record_time(d) -> np.ndarray:
    return d["time"] + time_offset(d)


def zone_depths(d) -> np.ndarray:
    return d["mesh/nodes"][:, 2].max() - d["mesh/zone_centroids"][:, 2]


def depth_picks(d) -> list[int]:
    """Zones to draw, top down: every zone of a column up to MAX_DEPTHS, else MAX_DEPTHS evenly spaced."""
    order = np.argsort(zone_depths(d), kind="stable")
    if len(order) <= MAX_DEPTHS:
        return order.tolist()
    return order[np.unique(np.linspace(0, len(order) - 1, MAX_DEPTHS).round().astype(int))].tolist()


def zone_paths(d) -> dict:
    """The zones' stress paths, compression-positive: q - eps_a and q - p' (a vertical motion: q signed,
    axis z), or tau_xz - gamma_xz and tau_xz - p' (horizontal: stress and strain with the tensor's sign)."""
    s, e = d["zones/effective_stress"], d["zones/strain"]
    if d["direction"] == 2:
        return {"x": 100 * ms.axial_strain(e), "x_label": "eps_a (%)", "y": ms.triaxial_deviator(s) / 1e3,
                "y_label": "q (kPa)", "p": ms.mean_stress(s) / 1e3}
    return {"x": 100 * ms.shear_strain(e, 0, 2), "x_label": "gamma_xz (%)", "y": s[..., 0, 2] / 1e3,
            "y_label": "tau_xz (kPa)", "p": ms.mean_stress(s) / 1e3}


def run_label(d) -> str:
    """A legend label from the run's engine and its [material]: e.g. 'P2PSand' or 'DEM REVs (300 spheres)'."""
    import json
    import tomllib
    engine = json.loads(d.get("attrs", {}).get("software", "{}")).get("engine", "")
    try:
        material = tomllib.loads(d["attrs"]["config"]).get("material", {})
    except (KeyError, tomllib.TOMLDecodeError):
        material = {}
    if engine == "rev_yade":
        return f"DEM REVs ({material.get('n_particles', 'preset')} spheres)"
    return {"p2psand": "P2PSand", "dm04": "DM04", "elastic": "elastic"}.get(engine, engine or d.get("name", "run"))


def layer_of_depth(d, depth) -> str:
    """The [[layer]] name at ``depth`` (m), or '' for a uniform column."""
    import json
    for la in json.loads(d.get("attrs", {}).get("layers", "[]") or "[]"):
        if la["top"] <= depth < la["bottom"]:
            return f", {la['name']}"
    return ""


def provenance(d) -> list[dict]:
    """The run's results.h5 attribute ``provenance``: per zone, what its initial state came from (a DEM
    zone's packing: key, e, coordination, ...); [] where the engine records none."""
    import json
    return json.loads(d.get("attrs", {}).get("provenance", "[]") or "[]")


def packing_notes(runs) -> dict:
    """What each zone's initial state came from in the runs that record it (:func:`provenance`):
    {zone: 'packing 3fa2c1 e 0.7646 z 4.05; ...'}."""
    notes: dict[int, list[str]] = {}
    for d in runs:
        for r in provenance(d):
            notes.setdefault(r["zone"], []).append(
                f"packing {r['key'][:6]} e {r['e']:.4f} z {r['mechanical_coordination']:.2f}")
    return {k: "; ".join(v) for k, v in notes.items()}


def _grid(plt, n, cols, width=3.2, height=2.3):
    rows = int(np.ceil(n / cols))
    fig, axes = plt.subplots(rows, cols, figsize=(width * cols, height * rows + 0.6), squeeze=False)
    for ax in axes.ravel()[n:]:
        ax.set_visible(False)
    return fig, axes


def plot_stress_paths(runs, path, plt):
    """Per depth (rows, top down): the stress-strain path and the stress path, every run overlaid."""
    d0 = runs[0]
    picks, depth = depth_picks(d0), zone_depths(d0)
    fig, axes = plt.subplots(len(picks), 2, figsize=(8.5, 1.9 * len(picks) + 0.8), squeeze=False)
    for d in runs:
        zp = zone_paths(d)
        for row, k in enumerate(picks):
            axes[row, 0].plot(zp["x"][:, k], zp["y"][:, k], lw=0.7, label=d["label"])
            axes[row, 1].plot(zp["p"][:, k], zp["y"][:, k], lw=0.7, label=d["label"])
            axes[row, 0].set_ylabel(f"{depth[k]:.2f} m{layer_of_depth(d0, depth[k])}\n{zp['y_label']}", fontsize=8)
    notes = packing_notes(runs)
    for row, k in enumerate(picks):
        if k in notes:
            axes[row, 1].set_title(notes[k], fontsize=6, loc="right")
    zp = zone_paths(d0)
    axes[-1, 0].set_xlabel(zp["x_label"])
    axes[-1, 1].set_xlabel("p' (kPa)")
    axes[0, 0].set_title("stress-strain", fontsize=9)
    axes[0, 1].set_title("stress path", fontsize=9)
    axes[0, 1].legend(fontsize=7)
    for ax in axes.ravel():
        ax.tick_params(labelsize=7)
    fig.suptitle("zone stress paths by depth below the surface (zone centres)" +
                 ("" if len(picks) == len(depth) else f", {len(picks)} of {len(depth)} zones"), fontsize=10)
    return save_figure(fig, path, plt)


def plot_p_effective(runs, path, plt):
    """p'(t) at every depth (one panel per depth, runs overlaid), in record time."""
    d0 = runs[0]
    picks, depth = depth_picks(d0), zone_depths(d0)
    fig, axes = _grid(plt, len(picks), 2 if len(picks) > 1 else 1, width=4.2, height=1.6)
    flat = axes.ravel()
    notes = packing_notes(runs)
    for d in runs:
        p = d["zones/mean_effective_stress"] / 1e3
        for ax, k in zip(flat, picks):
            ax.plot(record_time(d), p[:, k], lw=0.7, label=d["label"])
    for ax, k in zip(flat, picks):
        title = f"{depth[k]:.2f} m{layer_of_depth(d0, depth[k])}"
        ax.set_title(title + f"\n{notes[k]}" if k in notes else title, fontsize=6 if k in notes else 8)
    for ax in flat[:len(picks)]:
        ax.set_ylabel("p' (kPa)", fontsize=8)
        ax.tick_params(labelsize=7)
        ax.set_ylim(bottom=0)
    for ax in axes[-1]:
        ax.set_xlabel("record time (s)", fontsize=8)
    flat[0].legend(fontsize=7)
    fig.suptitle("mean effective stress p' by depth", fontsize=10)
    return save_figure(fig, path, plt)


def uniform(t, a):
    """(dt, a on a uniform grid): the rows' times are uniform but where a DEM engine's dt changed."""
    dt = float(np.median(np.diff(t)))
    grid = t[0] + dt * np.arange(int(round((t[-1] - t[0]) / dt)) + 1)
    return dt, np.interp(grid, t, a)


def surface_and_base(d):
    """(dt, surface acceleration, base acceleration) along the shaking direction (m/s2), uniform in time."""
    a = d["nodes/acceleration"][:, :, d["direction"]]
    dt, top = uniform(d["time"], a[:, -1])
    return dt, top, uniform(d["time"], a[:, 0])[1]


def plot_spectra(runs, path, plt):
    """5 %-damped pseudo-spectral acceleration at the surface and the base, and the surface/base
    transfer function (Konno-Ohmachi b = 40 smoothed Fourier amplitudes) of every run."""
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(11, 4.2))
    note = ""
    for i, d in enumerate(runs):
        if len(d["time"]) < 8:
            continue
        dt, top, base = surface_and_base(d)
        color = f"C{i}"
        a1.loglog(PERIODS, response_spectrum(top, dt, PERIODS, DAMPING) / G_STANDARD, color=color,
                  label=f"{d['label']}: surface")
        a1.loglog(PERIODS, response_spectrum(base, dt, PERIODS, DAMPING) / G_STANDARD, color=color, ls="--",
                  label=f"{d['label']}: base")
        length = len(top) * dt   # below 2 / length the record holds less than two cycles: not drawn
        n_fft = 4 * next_pow2(len(top))
        f, ratio = transfer_function(top, base, dt, freqs=np.geomspace(max(0.5, 2 / length), min(50.0, 0.4 / dt), 200),
                                     n_fft=n_fft)
        fa, amp = fourier_amplitude(base, dt, n_fft)
        weak = konno_ohmachi(fa, amp, f) < TF_FLOOR * amp.max()   # the base hardly moves there: a ratio of noise
        a2.semilogx(f, np.where(weak, np.nan, ratio), color=color, label=d["label"])
        note = (f"from {length:.2f} s of record: resolution {1 / length:.2g} Hz, drawn from {2 / length:.2g} Hz\n"
                f"and where the base's amplitude is above {TF_FLOOR:.0%} of its peak")
    a1.set_xlabel("period (s)")
    a1.set_ylabel(f"PSA, {DAMPING:.0%} damped (g)")
    a1.legend(fontsize=7)
    a2.set_xlabel("frequency (Hz)")
    a2.set_ylabel("surface / base Fourier amplitude")
    a2.axhline(1.0, color="k", lw=0.5)
    a2.set_title(note, fontsize=8)
    a2.legend(fontsize=7)
    fig.suptitle("response spectra at the surface and the base; surface/base transfer function", fontsize=10)
    return save_figure(fig, path, plt)


def plot_inertial_number(runs, path, plt):
    """The DEM REVs' inertial number by depth, masked where p' < P_FLOOR p'_0."""
    d0 = next(d for d in runs if "zones/inertial_number" in d)
    picks, depth = depth_picks(d0), zone_depths(d0)
    fig, axes = _grid(plt, len(picks), 2 if len(picks) > 1 else 1, width=4.2, height=1.6)
    flat = axes.ravel()
    for d in runs:
        if "zones/inertial_number" not in d:
            continue
        p = d["zones/mean_effective_stress"]
        masked = np.where(p >= P_FLOOR * p[:1], d["zones/inertial_number"], np.nan)
        for ax, k in zip(flat, picks):
            ax.semilogy(record_time(d), masked[:, k], lw=0.7, label=d["label"])
            ax.set_title(f"{depth[k]:.2f} m{layer_of_depth(d0, depth[k])}", fontsize=8)
    for ax in flat[:len(picks)]:
        ax.axhline(1e-3, color="k", ls="--", lw=0.6)
        ax.set_ylabel("I", fontsize=8)
        ax.tick_params(labelsize=7)
    for ax in axes[-1]:
        ax.set_xlabel("record time (s)", fontsize=8)
    flat[0].legend(fontsize=7)
    fig.suptitle(f"inertial number by depth (dashed: quasi-static limit 1e-3; not drawn where p' < {P_FLOOR:.0%} "
                 "of the zone's initial p')", fontsize=9)
    return save_figure(fig, path, plt)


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
    Darcy flux q_z over depth and time (record time)."""
    t = record_time(d)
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
        ax.set_xlabel("record time (s)")
        ax.set_ylabel("depth (m)")
        ax.invert_yaxis()
    return save_figure(fig, path, plt)


def save_figure(fig, path, plt):
    """Write ``fig`` to ``path`` (PNG, 110 dpi) and beside it as PDF (vector), close it, return the PNG's path.
    The layout is tight, below a suptitle where there is one (0.5 inch kept for it)."""
    title, height = getattr(fig, "_suptitle", None), fig.get_figheight()
    if title is not None:
        title.set_y(1 - 0.08 / height)
        title.set_verticalalignment("top")
    fig.tight_layout(rect=(0, 0, 1, 1 - 0.4 / height) if title is not None else None)
    fig.savefig(path, dpi=110)
    fig.savefig(Path(path).with_suffix(".pdf"))
    plt.close(fig)
    return path
