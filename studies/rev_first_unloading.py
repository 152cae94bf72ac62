"""The first unloading from K0, alone (issue 23; docs/column_vs_paper.md, sections 3 and 6): one REV of
the default DEM column, loaded from its packing, strained isochorically towards extension (D = rate
diag(-1/2, -1/2, 1), tension-positive, at inertial number ~1e-3) until q = sigma'_v - sigma'_h
(compression-positive) reaches 0, as the column's zones do in the record's opening ramp. Reports
p'/p'0 at q = 0, the strain it took, and what the contact network lost on the way: the share of the
initial force-carrying sphere-sphere contacts that no longer carry force, the mechanical coordination
before and after, and the sliding / rolling-limit shares at q = 0.

    OMP_NUM_THREADS=1 .venv/bin/python -m studies.rev_first_unloading \
        --packings d95483e52e8250d7bfb3:9 59134e46f807c327ca41:5 5f085b0ecfe02b280067:0 [--e0 0.76]

Each packing as KEY:ZONE (the zone's K0 stress is the packing's own); the shipped ones are in
data/packings (INDEX.md). ``--e0`` and ``--seed`` only rebuild the config the key was made with.
"""
from __future__ import annotations

import argparse
import json
import math

import numpy as np

from fvm.material import measures as ms


def unload(key: str, zone: int, e0: float, seed: int, inertial: float, max_strain: float, cache=None) -> dict:
    from rev_yade.config import RevConfig
    from rev_yade.dem.packing import find
    from rev_yade.dem.scene import Rev
    from rev_yade.dem.structure import contact_table, network_measures
    cfg = RevConfig(n_particles=300, model=1, scale=100.0, seed=seed, cache_dir=cache)
    found = find(cfg, key)
    if found is None:
        raise SystemExit(f"packing {key}: not in the cache nor in data/packings")
    rev = Rev.from_bytes(cfg, found[0], damping=cfg.damping)

    def carrying(table):
        fn = np.linalg.norm(table["fn"], axis=1)
        sphere = np.isin(table["id1"], rev.sphere_ids) & np.isin(table["id2"], rev.sphere_ids)
        keep = sphere & (fn > 0)
        return set(zip(table["id1"][keep].tolist(), table["id2"][keep].tolist()))

    t0 = contact_table(rev)
    before, net0 = carrying(t0), network_measures(t0, rev.sphere_ids)
    s0 = rev.measure()["stress"]
    p0 = float(ms.mean_stress(s0))
    rate = inertial * math.sqrt(p0 / cfg.density) / cfg.d50
    grad = rate * np.diag([-0.5, -0.5, 1.0])
    dt = 20 * rev.meta["dt_crit"]
    eps, rows = 0.0, []
    q = float(ms.triaxial_deviator(s0))
    while q > 0 and eps < max_strain:
        s = rev.step(grad, dt)["stress"]
        eps += rate * dt
        q = float(ms.triaxial_deviator(s))
        rows.append((eps, float(ms.mean_stress(s)) / p0, q / p0))
    t1 = contact_table(rev)
    after, net1 = carrying(t1), network_measures(t1, rev.sphere_ids)
    return dict(key=key, zone=zone, p0=p0, q0_over_p0=float(ms.triaxial_deviator(s0)) / p0,
                eps_a_to_q0=-eps, p_over_p0_at_q0=rows[-1][1] if rows else 1.0, reached=q <= 0,
                contacts_lost=len(before - after) / max(len(before), 1), contacts_before=len(before),
                contacts_after=len(after), z_mech_before=net0["coordination_mechanical"],
                z_mech_after=net1["coordination_mechanical"], sliding_after=net1["sliding_fraction"],
                rolling_after=net1["rolling_fraction"], path=rows[:: max(1, len(rows) // 20)])


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--packings", nargs="+", required=True, help="KEY:ZONE")
    ap.add_argument("--e0", type=float, default=0.76)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--inertial", type=float, default=1e-3)
    ap.add_argument("--max-strain", type=float, default=0.01)
    ap.add_argument("--cache", default=None, help="the packing cache (default: $GEOMS_CACHE or the user's)")
    ap.add_argument("--out", default=None, help="a JSON file for the rows")
    a = ap.parse_args(argv)
    rows = []
    print("| zone | packing | p'0 (kPa) | eps_a to q = 0 (%) | p'/p'0 at q = 0 | force-carrying contacts lost | "
          "z mech. before / after | sliding / rolling-limit share at q = 0 |")
    print("|---|---|---|---|---|---|---|---|")
    for item in a.packings:
        key, zone = item.split(":")
        r = unload(key, int(zone), a.e0, a.seed, a.inertial, a.max_strain, a.cache)
        rows.append(r)
        print(f"| {r['zone']} | {key[:8]} | {r['p0'] / 1e3:.2f} | {100 * r['eps_a_to_q0']:+.3f} | "
              f"{r['p_over_p0_at_q0']:.2f}{'' if r['reached'] else ' (q > 0 at the strain cap)'} | "
              f"{r['contacts_lost']:.0%} of {r['contacts_before']} | {r['z_mech_before']:.2f} / {r['z_mech_after']:.2f} | "
              f"{r['sliding_after']:.2f} / {r['rolling_after']:.2f} |", flush=True)
    if a.out:
        with open(a.out, "w") as f:
            json.dump(rows, f, indent=1)


if __name__ == "__main__":
    main()
