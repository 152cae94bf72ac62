"""Verification figures of the Darcy flow (issue 17, docs/flow.md).

- docs/figures/flow_terzaghi.png: degree of consolidation against T_v, the host on 10 and 40
  zones (from the pore pressure and the settlement) and OpenSees quadUP on 20 elements, against
  Terzaghi's series; the errors at T_v = 0.05, 0.2, 0.5, 1 printed;
- docs/figures/flow_opensees_peer.png: the saturated elastic column shaken vertically by the
  paper's record (strongest 5 s, 0.8 g) at k = 1e-4 and 1e-2 m/s, host against OpenSees u-p:
  surface acceleration and mid-depth excess pore pressure, NRMSE printed;
- docs/figures/flow_mandel.png: Mandel's problem (quarter strip, 20 x 5 zones), pore-pressure
  profiles and the core's pressure against T against the analytic solution, errors printed.

    OMP_NUM_THREADS=1 .venv/bin/python -m studies.flow_verification [--out docs/figures] [--only mandel] [--smoke]
"""
from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from fvm.spec.data import root
from fvm.io.plots import pyplot, save_figure
from fvm.lab.consolidation import consolidate
from fvm.lab.mandel import mandel
from peers import opensees_up as up

REPO = Path(__file__).resolve().parents[1]
TARGETS = np.array([0.05, 0.2, 0.5, 1.0])


def terzaghi(tv, terms=400):
    m = (2 * np.arange(terms) + 1) * np.pi / 2
    return 1 - np.sum(2 / m ** 2 * np.exp(-np.outer(np.atleast_1d(tv), m ** 2)), axis=1)


def terzaghi_figure(out: Path, plt, zones=(10, 40), until=1.2, targets=TARGETS):
    fig, ax = plt.subplots(figsize=(7, 4.5))
    tv = np.logspace(-3, 0.3, 300)
    ax.semilogx(tv, terzaghi(tv), "k-", lw=2, label="Terzaghi series")
    for n, style in zip(zones, ("C0--", "C1-.")):
        run = consolidate(n, until=until)
        ax.semilogx(run["time_factor"][1:], run["u_pressure"][1:], style, label=f"host, {n} zones (pore pressure)")
        for key in ("u_pressure", "u_settlement"):
            u = np.interp(targets, run["time_factor"], run[key])
            err = 100 * (u / terzaghi(targets) - 1)
            print(f"host {n} zones, {key}: " + ", ".join(f"T_v {t:g}: {e:+.2f} %" for t, e in zip(targets, err))
                  + f"  ({run['steps']} steps, dt / diffusion limit {run['ratio']:.3g})")
    c = up.UpColumn(n_zones=20, permeability=1e-4)
    u = up.consolidation(c, 100e3, targets)
    print("OpenSees quadUP 20 elements (settlement): " + ", ".join(
        f"T_v {t:g}: {e:+.2f} %" for t, e in zip(targets, 100 * (u / terzaghi(targets) - 1))))
    ax.semilogx(targets, u, "s", mfc="none", color="C2", label="OpenSees quadUP, 20 elements")
    ax.set_xlabel("time factor T_v = c_v t / H^2")
    ax.set_ylabel("degree of consolidation U")
    ax.set_xlim(1e-3, 2)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return save_figure(fig, out / "flow_terzaghi.png", plt)


def peer_figure(out: Path, plt):
    record = str(root() / "ground_motions" / "RSN765_LOMAP_G01090.AT2")
    fig, axes = plt.subplots(2, 2, figsize=(12, 7), sharex=True)
    for col, k in enumerate((1e-4, 1e-2)):
        grid, both, host, peer = up.side_by_side(k, record, 0.8, 5.0, 0.02, 5.0)
        pairs = [(*both["acceleration"], "surface acceleration (m/s2)"),
                 (both["pore_pressure"][0] / 1e3, both["pore_pressure"][1] / 1e3, "excess pore pressure at 5 m (kPa)")]
        for row, (h, o, label) in enumerate(pairs):
            ax = axes[row, col]
            ax.plot(grid, o, "k-", lw=1.2, label="OpenSees quadUP")
            ax.plot(grid, h, "C3--", lw=0.9, label="host (flow)")
            e = up.nrmse(o, h)
            ax.set_title(f"k = {k:g} m/s: NRMSE {100 * e:.2f} %, peaks {np.abs(o).max():.3g} / {np.abs(h).max():.3g}",
                         fontsize=9)
            ax.set_ylabel(label)
            print(f"k = {k:g} m/s, {label}: NRMSE {100 * e:.2f} %, peak OpenSees {np.abs(o).max():.4g}, "
                  f"host {np.abs(h).max():.4g}  (host {host.wall:.1f} s, OpenSees {peer.wall:.1f} s wall)")
        axes[0, col].legend(fontsize=8)
        axes[1, col].set_xlabel("time (s)")
    return save_figure(fig, out / "flow_opensees_peer.png", plt)


def mandel_figure(out: Path, plt):
    profiles = (0.01, 0.05, 0.1, 0.5, 1.0)
    tv = np.array(sorted(set(profiles) | {0.002, 0.005, 0.02, 0.2, 0.3, 0.7, 1.5}))
    run = mandel(times=tv)
    s, x = run["solution"], run["x"]
    err = np.abs(run["pore_pressure"] - run["exact_pore_pressure"]).max(axis=1) / s.p0
    strain_err = run["platen_strain"] / run["exact_platen_strain"] - 1
    for t, e, es in zip(run["time_factor"], err, strain_err):
        print(f"Mandel T {t:.3g}: max |p - exact| / p0 {100 * e:.2f} %, platen strain {100 * es:+.2f} %")
    print(f"Mandel undrained: p / p0 {run['p_undrained'].min() / s.p0:.6f}-{run['p_undrained'].max() / s.p0:.6f}, "
          f"nu {s.nu:.3f}, nu_u {s.nu_u:.3f}, B {s.skempton:.3f}, dt / diffusion limit {run['ratio']:.3g}")
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(12, 4.5))
    xs = np.linspace(0, s.a, 200)
    order = np.argsort(x)
    for k, t in enumerate(profiles):
        i = int(np.argmin(np.abs(run["time_factor"] - t)))
        line, = ax.plot(xs, s.pore_pressure(xs, [run["time_factor"][i] * s.a ** 2 / s.c])[0] / s.p0, "-", lw=1.2,
                        label=f"T = {t:g}")
        ax.plot(x[order][::5], run["pore_pressure"][i, order][::5] / s.p0, "o", mfc="none", color=line.get_color())
    ax.set_xlabel("x / a (0: the core, 1: the drained side)")
    ax.set_ylabel("p / p0 (p0: undrained)")
    ax.set_title("profiles: lines analytic, circles host", fontsize=9)
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    tt = np.logspace(-3, 0.3, 300)
    core = np.argmin(x)
    bx.semilogx(tt, s.pore_pressure([x[core]], tt * s.a ** 2 / s.c)[:, 0] / s.p0, "k-", label="analytic")
    bx.semilogx(run["time_factor"], run["pore_pressure"][:, core] / s.p0, "C3o", mfc="none", label="host")
    bx.axhline(1.0, color="0.6", lw=0.8)
    bx.set_xlabel("T = c t / a^2")
    bx.set_ylabel("core pore pressure / p0")
    bx.set_title("the Mandel-Cryer rise above the undrained pressure", fontsize=9)
    bx.legend(fontsize=8)
    bx.grid(alpha=0.3)
    return save_figure(fig, out / "flow_mandel.png", plt)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(REPO / "docs" / "figures"))
    ap.add_argument("--only", choices=("terzaghi", "peer", "mandel"), help="one figure only")
    ap.add_argument("--smoke", action="store_true", help="the Terzaghi figure alone, 10 zones to T_v 0.25 (the CI's "
                                                         "smoke test)")
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    plt = pyplot()
    if args.smoke:
        print(terzaghi_figure(out, plt, zones=(10,), until=0.25, targets=TARGETS[:2]))
        return
    figures = dict(terzaghi=terzaghi_figure, peer=peer_figure, mandel=mandel_figure)
    for name, figure in figures.items():
        if args.only in (None, name):
            print(figure(out, plt))


if __name__ == "__main__":
    main()
