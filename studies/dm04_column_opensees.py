"""The project's DM04 column against OpenSees (issue 23, item 6): a column-level peer of the host.

The same column in both codes (ten 1 m zones, saturated, undrained with M = 2 GPa, K0 = 0.5, constant
lateral total stress, rigid base shaken vertically by the paper's record, 2 % Rayleigh at 5 Hz):
the host with its ``dm04`` engine, OpenSees with ``ManzariDafalias`` in ``SSPbrick`` elements and an
undrained pore fluid (peers/opensees_dm04_column.py). Cases:

- ``floor``: the elastic floor, DM04's small-strain moduli at p'0 held constant (e 0.76), strongest 0.5 s;
- ``dense`` / ``loose``: DM04 at e 0.76 / 0.90 (Dr 0.60 / 0.25), strongest 0.5 s (the default column's window);
- ``loose10``: DM04 at e 0.90 over the first 10 s of the full record (the P2PSand Dr 0.25 column's run,
  configs/column_p2psand_dr25.toml --set run.duration=10), with that P2PSand run for its strain profile.

Every case runs OpenSees at dt and dt/2 and the host at its dt and dt/2 (time_step_safety 0.45): each
code's own time-step sensitivity is the floor under which their difference means nothing. Writes
``OUT/dm04_column_opensees.json`` (the numbers), the figures, and the histories (``OUT/cache/*.npz``, reused
unless ``--fresh``).

    PYTHONPATH=. OMP_NUM_THREADS=1 .venv/bin/python -m studies.dm04_column_opensees --out docs/figures
"""
from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

import numpy as np

from fvm.spec import config as cfgmod
from fvm.core.damping import RayleighDamping
from fvm.spec.data import root
from fvm.io.plots import pyplot
from fvm.material.elastic import LinearElastic
from fvm.site.column import prepare_motion
from peers import opensees_dm04_column as oc

REPO = Path(__file__).resolve().parents[1]
RECORD = str(root() / "ground_motions" / "RSN765_LOMAP_G01090.AT2")
RAYLEIGH = RayleighDamping(0.02, 5.0)
DT = 1e-3   # OpenSees Newmark step (s); dt/2 is run too
CASES = {   # name: (void ratio, elastic floor, strongest window (s) or None for the full record, duration)
    "floor": (0.76, True, 0.5, None),
    "dense": (0.76, False, 0.5, None),
    "loose": (0.90, False, 0.5, None),
    "loose10": (0.90, False, None, 10.0),
}
P2PSAND_DR25 = REPO / "configs" / "column_p2psand_dr25.toml"
FIELDS = ("time", "strain", "stress", "pore_pressure")


def column(void, elastic):
    return oc.Column(void_ratio=void, elastic=elastic, a0=RAYLEIGH.mass_coefficient, a1=RAYLEIGH.stiffness_coefficient)


def run_case(name, cache: Path, fresh: bool, duration=None) -> dict:
    """{"host", "host_half", "peer", "peer_half"[, "p2psand"]}: ColumnResults (cached as npz); ``duration``
    (s) in place of the case's own."""
    void, elastic, strongest, own = CASES[name]
    duration = own if duration is None else duration
    c = column(void, elastic)
    engine = "elastic" if elastic else "dm04"
    material = (lambda: LinearElastic(*c.elastic_moduli())) if elastic else (lambda: None)
    text = oc.host_config(c, RECORD, strongest=strongest, engine=engine, duration=duration)
    cfg = oc.parse_config(text)
    motion = prepare_motion(cfg)
    until = motion.duration if duration is None else min(duration, motion.duration)
    jobs = {
        "host": lambda: oc.host_column(cfg, material()),
        "host_half": lambda: oc.host_column(oc.parse_config(oc.host_config(
            c, RECORD, strongest=strongest, engine=engine, duration=duration, safety=0.45)), material()),
        "peer": lambda: oc.vertical_shaking(c, motion.time, motion.acc, DT, until, every=1),
        "peer_half": lambda: oc.vertical_shaking(c, motion.time, motion.acc, DT / 2, until, every=2),
    }
    if name == "loose10":   # the P2PSand column of the issue; both hosts also without their hourglass stresses
        p2p = cfgmod.load(P2PSAND_DR25, overrides=["run.duration=10"])
        jobs["p2psand"] = lambda: oc.host_column(p2p)
        jobs["p2psand_half"] = lambda: oc.host_column(cfgmod.load(
            P2PSAND_DR25, overrides=["run.duration=10", "run.time_step_safety=0.45"]))
        jobs["p2psand_no_hourglass"] = lambda: oc.host_column(p2p, hourglass=False)
        jobs["host_no_hourglass"] = lambda: oc.host_column(cfg, hourglass=False)
    out = {}
    for key, job in jobs.items():
        path = cache / f"{name}_{key}.npz"
        if path.is_file() and not fresh:
            d = np.load(path)
            out[key] = oc.ColumnResult(*(d[f] for f in FIELDS), d["depth"], float(d["wall"]),
                                       hourglass_stress=d["hourglass_stress"] if "hourglass_stress" in d else None)
        else:
            r = job()
            extra = {} if r.hourglass_stress is None else {"hourglass_stress": r.hourglass_stress}
            np.savez_compressed(path, depth=r.depth, wall=r.wall, **extra, **{f: getattr(r, f) for f in FIELDS})
            out[key] = r
        print(f"{name} {key}: {out[key].wall:.1f} s", file=sys.stderr, flush=True)
    return out


def numbers(runs: dict) -> dict:
    """Host against OpenSees (dt), and each code against itself at dt/2, per picked zone; profiles."""
    def rounded(d):
        return {z: {k: (round(v, 4) if isinstance(v, float) else [round(x, 5) for x in v]) for k, v in m.items()}
                for z, m in d.items()}
    out = {"host_vs_opensees": rounded(oc.compare(runs["host"], runs["peer"])),
           "opensees_dt_vs_half": rounded(oc.compare(runs["peer_half"], runs["peer"])),
           "host_dt_vs_half": rounded(oc.compare(runs["host_half"], runs["host"])),
           "opensees_half_vs_host_half": rounded(oc.compare(runs["host_half"], runs["peer_half"])),
           "wall_s": {k: round(r.wall, 1) for k, r in runs.items()}}
    out["profile"] = {k: profile(r) for k, r in runs.items()}
    return out


def profile(r) -> dict:
    """Per zone (bottom first): depth, max |eps_a|, max gamma, min p'/p'0 and (host) the largest
    hourglass stress over p'0."""
    p0 = r.mean_stress[0]
    out = {"depth": [round(d, 2) for d in r.depth],
           "eps_a_max": [round(float(v), 5) for v in np.abs(oc.axial_strain(r)).max(0)],
           "gamma_max": [round(float(v), 5) for v in oc.shear_strain(r).max(0)],
           "p_min_ratio": [round(float(v), 4) for v in (r.mean_stress / p0).min(0)]}
    if r.hourglass_stress is not None:
        out["hourglass_over_p0"] = [round(float(v), 3) for v in r.hourglass_stress.max(0) / p0]
    return out


def plot_histories(name, runs: dict, out: Path):
    plt = pyplot()
    fig, axes = plt.subplots(3, 3, figsize=(13, 8.5), sharex=True)
    styles = {"host": ("C0", "-", "host (explicit FV, dm04)"), "peer": ("C1", "--", f"OpenSees dt {DT:g} s"),
              "peer_half": ("C3", ":", f"OpenSees dt {DT / 2:g} s")}
    for key, (color, ls, label) in styles.items():
        r = runs[key]
        fields = (100 * oc.axial_strain(r), r.mean_stress / r.mean_stress[0], r.pore_pressure / 1e3)
        for col, (zone, z) in enumerate(oc.PICKS.items()):
            for row, f in enumerate(fields):
                axes[row, col].plot(r.time, f[:, z], ls, color=color, lw=0.9, label=label if row == col == 0 else None)
            axes[0, col].set_title(f"{zone} zone (depth {r.depth[z]:.1f} m)")
    for ax, label in zip(axes[:, 0], ("eps_a (%)", "p'/p'0", "excess pore pressure (kPa)")):
        ax.set_ylabel(label)
    for ax in axes[-1]:
        ax.set_xlabel("time (s)")
    axes[0, 0].legend(fontsize=7)
    fig.suptitle(f"DM04 column, host against OpenSees: {name}")
    fig.tight_layout()
    fig.savefig(out / f"dm04_column_opensees_{name}.png", dpi=110)
    plt.close(fig)


def plot_profiles(result: dict, out: Path):
    plt = pyplot()
    prof = result["loose10"]["profile"]
    fig, axes = plt.subplots(1, 3, figsize=(12, 5), sharey=True)
    styles = {"p2psand": ("k", "s-", "host, P2PSand (Dr 0.25)"),
              "p2psand_no_hourglass": ("0.6", "s:", "host, P2PSand, no hourglass stresses"),
              "host": ("C0", "o-", "host, DM04 (e 0.90)"),
              "host_no_hourglass": ("C0", "o:", "host, DM04, no hourglass stresses"),
              "peer": ("C1", "^--", "OpenSees, DM04 (e 0.90)")}
    for key, (color, mk, label) in styles.items():
        if key not in prof:
            continue
        p = prof[key]
        depth = np.array(p["depth"])
        axes[0].plot(100 * np.array(p["eps_a_max"]), depth, mk, color=color, label=label)
        axes[1].plot(100 * np.array(p["gamma_max"]), depth, mk, color=color)
        axes[2].plot(p["p_min_ratio"], depth, mk, color=color)
    axes[0].set_xlabel("max |eps_a| (%)")
    axes[1].set_xlabel("max gamma (%)")
    axes[2].set_xlabel("min p'/p'0")
    axes[0].set_ylabel("depth (m)")
    axes[0].invert_yaxis()
    axes[0].legend(fontsize=8)
    fig.suptitle("Loose column, first 10 s of the record (0.8 g, vertical): strain profiles")
    fig.tight_layout()
    fig.savefig(out / "dm04_column_opensees_profiles.png", dpi=110)
    plt.close(fig)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=REPO / "runs" / "column_peer")
    ap.add_argument("--cases", nargs="+", default=list(CASES), choices=list(CASES))
    ap.add_argument("--fresh", action="store_true", help="re-run the cached histories")
    ap.add_argument("--duration", type=float, help="s of shaking in place of each case's (e.g. 0.05 with --cases floor: "
                                                   "the CI's smoke test)")
    args = ap.parse_args(argv)
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    cache = args.out / "cache"
    cache.mkdir(parents=True, exist_ok=True)
    path = args.out / "dm04_column_opensees.json"
    result = json.loads(path.read_text()) if path.is_file() else {}
    for name in args.cases:
        runs = run_case(name, cache, args.fresh, args.duration)
        result[name] = numbers(runs)
        plot_histories(name, runs, args.out)
        path.write_text(json.dumps(result, indent=1))
    if "loose10" in result:
        plot_profiles(result, args.out)
    print(json.dumps({k: v["host_vs_opensees"] for k, v in result.items()}, indent=1))


if __name__ == "__main__":
    main()
