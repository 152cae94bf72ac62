"""Undrained cyclic triaxial tests on a YADE REV: the two cases of P2PSand's acceptance (issue 3),
p'0 = 60 kPa isotropic, isochoric, q = +- 2 CSR p'0, stopped at double-amplitude eps_a 9 %.

    OMP_NUM_THREADS=1 .venv/bin/python -m studies.rev_cyclic [--n 300 --model 1 --scale 10]
        [--case cyclic_Dr0.66_CSR0.147] [--out runs/rev_cyclic]
    ... --n 7000 --model 2          # the paper's REV (hours per case on one core)
    ... --boundary walls --e-shift 0.07   # walls, the core at e0; the lag servo is on for walls
                                          # (--lag-servo auto; on / off to force it)

Relative density -> e0 with the paper's Toyoura limits e_min 0.6, e_max 1.0 (`--e-min/--e-max`;
the paper's REVs "always show the same initial void ratio as the reference lab experiments"). The macro step
is sized so that the largest strain step the servo may ask for (strain_cap) runs at inertial number
--inertial-number at p'0. Writes per case <out>/<case>.h5 (fvm.element_test columns), the same test on P2PSand at the same Dr
(<out>/<case>_p2psand.h5), both in <out>/<case>.png, and <out>/summary.json (events: cycles to
p' < 5 % p'0 and to DA 1/2/5/9 %, for both engines), after every case.
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import math
import pathlib
import time

from fvm.app.progress import Progress
from fvm.material import measures as ms
from fvm.lab.element_test import ElementTest, run, write_hdf5
from p2psand import P2PSand
from rev_yade import Pool
from rev_yade.config import RevConfig

from .cyclic_acceptance import CASES as CYCLIC   # name -> (Dr, CSR)
from .plot_element import plot

P0 = 60e3


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--n", type=int, default=300)
    ap.add_argument("--model", type=int, default=1)
    ap.add_argument("--scale", type=float, default=10.0)
    ap.add_argument("--e-min", type=float, default=0.6)
    ap.add_argument("--e-max", type=float, default=1.0)
    ap.add_argument("--case", action="append", choices=sorted(CYCLIC), help="default: both")
    ap.add_argument("--csr", type=float, help="override the cases' CSR (the key then names it)")
    ap.add_argument("--inertial-number", type=float, default=1e-3)
    ap.add_argument("--stress-increment", type=float, default=2e-3, help="|dq| per step / p'0")
    ap.add_argument("--strain-cap", type=float, default=5e-5)
    ap.add_argument("--max-cycles", type=float, default=80)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--damping", type=float, default=RevConfig.damping, help="Cundall damping in the REV")
    ap.add_argument("--boundary", default="periodic", choices=("periodic", "walls"))
    ap.add_argument("--compaction-rolling", default="scaled", choices=("scaled", "zero", "full"),
                    help="rolling friction while compacting (RevConfig.compaction_rolling)")
    ap.add_argument("--e-shift", type=float, default=0.0,
                    help="added to e0 (walls: the box's e that puts the interior at the paper's e0)")
    ap.add_argument("--feedforward", type=float, default=ElementTest.feedforward,
                    help="weight of the last step's unexplained response fed forward by the servo")
    ap.add_argument("--lag-servo", choices=("auto", "on", "off"), default="auto",
                    help="the servo fits and inverts a lagged shear response (ElementTest.lag_servo); "
                         "auto: on for walls, whose stress lags its strain, off for periodic REVs")
    ap.add_argument("--out", default="runs/rev_cyclic")
    a = ap.parse_args(argv)
    cfg = RevConfig(n_particles=a.n, model=a.model, scale=a.scale, seed=a.seed, damping=a.damping,
                    boundary=a.boundary, compaction_rolling=a.compaction_rolling)
    rate = a.inertial_number * math.sqrt(P0 / cfg.density) / cfg.d50   # 1/s at strain_cap per step
    out = pathlib.Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    summary_path = out / "summary.json"
    summary = json.loads(summary_path.read_text()) if summary_path.exists() else {}
    for name in a.case or sorted(CYCLIC):
        dr, csr = CYCLIC[name]
        if a.csr:
            csr, name = a.csr, f"{name.split('_CSR')[0]}_CSR{a.csr:g}"
        e0 = float(ms.void_ratio(dr, a.e_min, a.e_max)) + a.e_shift
        spec = ElementTest(kind="cyclic_triaxial", drainage="isochoric", p0=P0, csr=csr, target_da=0.09,
                           max_cycles=a.max_cycles, stress_increment=a.stress_increment,
                           strain_cap=a.strain_cap, dt=a.strain_cap / rate, zone_data=dict(void_ratio=e0),
                           feedforward=a.feedforward,
                           lag_servo=a.lag_servo == "on" or (a.lag_servo == "auto" and a.boundary == "walls"))
        t0 = time.time()
        with Pool(cfg, backend="inline", n_workers=1) as pool:
            r = run(pool, spec, engine="rev_yade",
                    progress=Progress(f"{name} N {a.n} seed {a.seed}", a.max_cycles, unit="cycles", every=60.0))
        summary[name] = dict(n=a.n, model=a.model, scale=a.scale, damping=a.damping, boundary=a.boundary,
                             compaction_rolling=a.compaction_rolling, relative_density=dr, e0=e0, csr=csr,
                             events=r.events, p_min_over_p0=float(r.p.min() / P0), servo_error=r.servo_error,
                             overshoot=r.overshoot,
                             steps=len(r.q) - 1, dt=spec.dt, wall_s=time.time() - t0)
        print(name, json.dumps(summary[name]), flush=True)
        write_hdf5(r, out / f"{name}.h5")
        # P2PSand side by side: the same test at the same Dr (its own Toyoura e limits), seconds
        r_p2p = run(P2PSand(), dataclasses.replace(spec, zone_data=dict(relative_density=dr)), engine="p2psand")
        summary[name]["p2psand_events"] = r_p2p.events
        write_hdf5(r_p2p, out / f"{name}_p2psand.h5")
        plot([out / f"{name}.h5", out / f"{name}_p2psand.h5"], out / f"{name}.png",
             f"Undrained cyclic triaxial, Dr {dr}, CSR {csr}, p'0 60 kPa: REV ({a.n} spheres, model {a.model}, "
             f"e0 {e0:.3f}) and P2PSand")
        summary_path.write_text(json.dumps(summary, indent=2))
    print("wrote", summary_path)


if __name__ == "__main__":
    main()
