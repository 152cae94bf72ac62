"""OpenSees ManzariDafalias (DM04) reference curves for issue 6, and OpenSees material-point speed.

Runs the peer harness (peers/opensees_dm04.py) on every issue-6 path, writes
runs/opensees/<path>.csv (SI, compression-positive) and runs/opensees/opensees_dm04.png; with
--compare also runs the project's DM04 through fvm.lab.element_test, overlays it and prints the
acceptance metrics. Prints OpenSees throughput and writes it to runs/bench/opensees.json (--out).

    OMP_NUM_THREADS=1 .venv/bin/python -m studies.opensees_reference [--compare] [--no-figure] [--smoke]
"""
from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from peers import opensees_dm04 as od

REPO = Path(__file__).resolve().parents[1]


def project():
    try:
        from p2psand import DM04, TOYOURA_DM04
        from fvm.lab import element_test as et
    except ImportError:
        return None
    return DM04, TOYOURA_DM04, et


def write_csv(path: Path, r: od.PeerResult, params: dict):
    cols = {"eps_a": r.eps_a, "eps_v": r.eps_v, "q": r.q, "p": r.p, "e": r.e}
    if r.cycles is not None:
        cols["cycle"] = r.cycles
    head = dict(engine="OpenSees ManzariDafalias", path=r.path, e0=r.e0, p0=r.p0, n_liq=r.n_liq,
                n_da=r.n_da, ok=r.ok, message=r.message, params=params, units="Pa, compression +")
    with open(path, "w") as fh:
        fh.write("# " + json.dumps(head) + "\n" + ",".join(cols) + "\n")
        np.savetxt(fh, np.column_stack(list(cols.values())), delimiter=",", fmt="%.10g")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--outdir", default=str(REPO / "runs" / "opensees"))
    ap.add_argument("--out", default=str(REPO / "runs" / "bench" / "opensees.json"))
    ap.add_argument("--compare", action="store_true", help="also run the project's DM04 and compare")
    ap.add_argument("--no-figure", action="store_true")
    ap.add_argument("--cyclic-e0", type=float, default=od.CYCLIC_E0)
    ap.add_argument("--figures", default=str(REPO / "runs" / "figures"), help="folder of the --compare cyclic figure")
    ap.add_argument("--smoke", action="store_true", help="one monotonic case to 2 %%, one cyclic CSR (0.25) to one cycle "
                                                         "(the CI's smoke test)")
    a = ap.parse_args(argv)
    monotonic, csrs = (od.MONOTONIC_CASES[:1], od.CYCLIC_CSR[-1:]) if a.smoke else (od.MONOTONIC_CASES, od.CYCLIC_CSR)
    strain = dict(eps_a_max=0.02) if a.smoke else {}
    cycles = dict(n_max=1.0) if a.smoke else {}
    outdir = Path(a.outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    prj = project()
    params = od.params_from(prj[1]) if prj else dict(od.TOYOURA_DM04_PEER)
    print(f"DM04 constants ({'project TOYOURA_DM04' if prj else 'harness default'}): {params}")
    compare = a.compare and prj is not None
    if a.compare and prj is None:
        print("--compare: p2psand.DM04 not importable, OpenSees only")

    runs, mine = {}, {}
    for e0, p0 in monotonic:
        for kind, fn in (("drained", od.drained_triaxial), ("undrained", od.undrained_triaxial)):
            key = f"{kind}_e{e0:.3f}_p{p0 / 1e3:.0f}kPa"
            runs[key] = r = fn(e0, p0, d_eps=1e-4, params=params, **strain)
            write_csv(outdir / f"{key}.csv", r, params)
            i = int(np.argmax(r.q))
            print(f"{key:28s} ok={r.ok} peak q {r.q[i] / 1e3:8.1f} kPa at eps_a {r.eps_a[i]:.4f}; at 15 %: "
                  f"q {r.q[-1] / 1e3:8.1f} kPa, p' {r.p[-1] / 1e3:8.1f} kPa, q/p' {r.q[-1] / r.p[-1]:.4f}, "
                  f"eps_v {r.eps_v[-1]:+.4f}, min p' {r.p.min() / 1e3:.1f} kPa  ({r.wall:.2f} s)")
            if compare:
                DM04, P, et = prj
                spec = et.ElementTest(kind="triaxial", drainage="drained" if kind == "drained" else "isochoric",
                                      p0=p0, max_strain=strain.get("eps_a_max", 0.15), strain_increment=1e-4,
                                      zone_data={"void_ratio": e0})
                m = mine[key] = et.run(DM04(P), spec)
                y2 = ("eps_v", m.eps_v, r.eps_v) if kind == "drained" else ("p'", m.p, r.p)
                print(f"{'':28s} project DM04: nRMS q {od.normalised_rms(r.eps_a, r.q, m.eps_a, m.q):.4f}, "
                      f"{y2[0]} {od.normalised_rms(r.eps_a, y2[2], m.eps_a, y2[1]):.4f}, servo {m.servo_error:.2g}")
    for csr in csrs:
        key = f"cyclic_e{a.cyclic_e0:.3f}_p100kPa_csr{csr:.2f}"
        runs[key] = r = od.cyclic_undrained(a.cyclic_e0, 100e3, csr, params=params, **cycles)
        write_csv(outdir / f"{key}.csv", r, params)
        print(f"{key:28s} ok={r.ok} N(p' <= 5 % p'0) = {r.n_liq}, N(DA 5 %) = {r.n_da}, steps {r.n_steps} "
              f"({r.wall:.2f} s) {r.message}")
        d = od.cyclic_undrained(a.cyclic_e0, 100e3, csr, params=params, unit=1.0, **cycles)
        write_csv(outdir / f"{key}_pa_units.csv", d, params)
        print(f"{'':28s} OpenSees run in Pa (low-p dilatancy damping off): N(p' <= 5 %) = {d.n_liq}, "
              f"N(DA 5 %) = {d.n_da}")
        if compare:
            DM04, P, et = prj
            spec = et.ElementTest(kind="cyclic_triaxial", drainage="isochoric", p0=100e3, csr=csr, target_da=0.10,
                                  max_cycles=cycles.get("n_max", 40), strain_cap=od.PROJECT_CYCLIC_STRAIN_CAP,
                                  zone_data={"void_ratio": a.cyclic_e0})
            m = mine[key] = et.run(DM04(P), spec)
            nl, nd = od.liquefaction_cycles(m.q, m.p, m.eps_a, 100e3, 2 * csr * 100e3)
            print(f"{'':28s} project DM04: N(p' <= 5 %) = {nl}, N(DA 5 %) = {nd}")
            runs[key + "_pa_units"] = d

    bench = od.throughput(params=params, repeats=1 if a.smoke else 3)
    bench.update(time=time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()), openseespy=_version())
    print(f"OpenSees throughput ({bench['path']}): {bench['updates_per_s']:.0f} material updates/s, "
          f"{bench['steps_per_s']:.0f} steps/s")
    out = Path(a.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(bench, indent=2))
    if not a.no_figure:
        figure({k: v for k, v in runs.items() if not k.endswith("_pa_units")}, mine, outdir / "opensees_dm04.png")
        if compare:
            cyclic_figure(runs, mine, Path(a.figures) / "dm04_vs_opensees_cyclic.png")


def _version():
    try:
        from importlib.metadata import version
        return version("openseespy")
    except Exception:
        return "unknown"


def _n(cycles) -> str:
    """A number of cycles for a label: two decimals, '-' where the run did not get there."""
    return "-" if cycles is None else f"{cycles:.2f}"


def cyclic_figure(runs, mine, path):
    """q-p' loops and eps_a-N of the undrained cyclic paths: OpenSees (kPa, as shipped), OpenSees in Pa
    units (diagnostic), project DM04."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    keys = [k for k in runs if k.startswith("cyclic") and not k.endswith("_pa_units")]
    fig, ax = plt.subplots(2, len(keys), figsize=(5 * len(keys), 8.5), squeeze=False)
    for j, key in enumerate(keys):
        r, m = runs[key], mine.get(key)
        q_amp = r.meta["q_amp"]
        ax[0, j].plot(r.p / 1e3, r.q / 1e3, lw=0.6, color="C0",
                      label=f"OpenSees (kPa) N_liq {_n(r.n_liq)}, N_DA5 {_n(r.n_da)}")
        ax[1, j].plot(r.cycles, r.eps_a * 100, lw=0.6, color="C0", label="OpenSees (kPa)")
        d = runs.get(key + "_pa_units")
        if d is not None:
            ax[1, j].plot(d.cycles, d.eps_a * 100, lw=0.6, color="C2", label=f"OpenSees in Pa units, N_DA5 {_n(d.n_da)}")
        if m is not None:
            nl, nd = od.liquefaction_cycles(m.q, m.p, m.eps_a, 100e3, q_amp)
            ax[0, j].plot(m.p / 1e3, m.q / 1e3, "--", lw=0.6, color="C3",
                          label=f"project DM04 N_liq {_n(nl)}, N_DA5 {_n(nd)}")
            ax[1, j].plot(od.cycle_count(m.q, q_amp), m.eps_a * 100, "--", lw=0.6, color="C3", label="project DM04")
        ax[0, j].set(title=key, xlabel="p' (kPa)", ylabel="q (kPa)")
        ax[1, j].set(xlabel="N (cycles)", ylabel="eps_a (%)")
        ax[0, j].legend(fontsize=7)
        ax[1, j].legend(fontsize=7)
    fig.suptitle("DM04 undrained cyclic triaxial, e0 0.833, p'0 100 kPa: OpenSees ManzariDafalias vs project")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    print(f"figure: {path}")


def figure(runs, mine, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(2, 3, figsize=(15, 9))
    for key, r in runs.items():
        m = mine.get(key)
        if key.startswith("drained"):
            l, = ax[0, 0].plot(r.eps_a * 100, r.q / 1e3, label=key[8:])
            ax[0, 1].plot(r.eps_a * 100, r.eps_v * 100, color=l.get_color())
            if m is not None:
                ax[0, 0].plot(m.eps_a * 100, m.q / 1e3, "--", color=l.get_color())
                ax[0, 1].plot(m.eps_a * 100, m.eps_v * 100, "--", color=l.get_color())
        elif key.startswith("undrained"):
            l, = ax[0, 2].plot(r.p / 1e3, r.q / 1e3, label=key[10:])
            if m is not None:
                ax[0, 2].plot(m.p / 1e3, m.q / 1e3, "--", color=l.get_color())
        else:
            j = {"0.15": 0, "0.20": 1, "0.25": 2}[key[-4:]]
            ax[1, j].plot(r.p / 1e3, r.q / 1e3, lw=0.7, label=f"OpenSees N_liq={r.n_liq:.2f}" if r.n_liq else "OpenSees")
            if m is not None:
                ax[1, j].plot(m.p / 1e3, m.q / 1e3, "--", lw=0.7, label="project DM04")
            ax[1, j].set(title=key, xlabel="p' (kPa)", ylabel="q (kPa)")
            ax[1, j].legend(fontsize=8)
    ax[0, 0].set(xlabel="eps_a (%)", ylabel="q (kPa)", title="drained (solid OpenSees, dashed project)")
    ax[0, 1].set(xlabel="eps_a (%)", ylabel="eps_v (%) contraction +", title="drained")
    ax[0, 2].set(xlabel="p' (kPa)", ylabel="q (kPa)", title="undrained")
    ax[0, 0].legend(fontsize=8)
    ax[0, 2].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    print(f"figure: {path}")


if __name__ == "__main__":
    main()
