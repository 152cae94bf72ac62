"""Cost law of one REV per macro step, measured on cached packings, fitted, printed and written to
JSON (issue 14's benchmark, issue 16 item 3; `rev_yade.cost.LAW` holds the fit, docs/cluster.md).

What a macro step of one REV costs in a worker (`Rev.step`: a new velocity gradient, n_sub DEM
steps, `Rev.measure()`), for cached packings of several N (300, 1000, 3000, 7000), stresses (the
default column's ten K0 states, 3-100 kPa), size models and boundaries (periodic, walls). Each
packing is stepped under an isochoric velocity gradient that changes every macro step (`gradient`:
the column's zones are undrained) at two n_sub, in three interleaved rounds; per packing the
medians give

    t_macro = n_sub t_step + t_fixed

(t_fixed: the collider pass a new velocity gradient costs, and the homogenisation). Times are CPU
seconds of this process (`time.process_time`; the wall seconds are kept beside them): on a
shared machine the other jobs take wall time, much less CPU time. The law fitted over all rows
(least squares in logs; the paper's model-2 REV weighs as PAPER_WEIGHT rows):

    t_step  = a N^b (z/4)^c (sf/10)^s w   (z: mechanical coordination; sf: diameters over the curve's;
    t_fixed = f N^g wf                     w, wf: the walls' factors, 1 periodic)

Also per packing: a checkpoint's cost (`to_bytes`, `load_bytes`, `affine_moduli`) and the affine
moduli as loaded; once, the pool (`pool_overhead`: overhead per macro step, a worker's start, the
CPU-time factor of two concurrent workers, from /proc). Preparation: `prep_seconds` of the cached
packings' metadata (each written by the run that prepared it: other sessions' runs, at their
loads), fitted as t_prep = a N^b (p / 50 kPa)^c over the default recipe's periodic packings.
``--replay RESULTS_H5``: the shaking factor S (the default column's REVs along the zone strains of
a real run of it, over the law); ``--pool-only``, ``--refit``: parts again into ``--out``.

    OMP_NUM_THREADS=1 .venv/bin/python scripts/benchmarks/bench_rev_cost.py [--quick] [--out runs/bench/rev_cost.json]
    OMP_NUM_THREADS=1 .venv/bin/python scripts/benchmarks/bench_rev_cost.py --replay runs/est_check/default/results.h5
"""
from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path

import numpy as np

os.environ["OMP_NUM_THREADS"] = "1"

from rev_yade.config import RevConfig  # noqa: E402

FIELDS = {f for f in RevConfig.__dataclass_fields__}
P_REF = 50e3
PAPER_WEIGHT = 10.0


def cache_entries(cache: Path) -> list[dict]:
    """Every cached packing: its config, meta, mean stress and file."""
    out = []
    for j in sorted(cache.glob("*.json")):
        d = json.loads(j.read_text())
        c, m = d["config"], d["meta"]
        goal = np.array(m["goal"], float)
        out.append(dict(key=j.stem, scene=j.with_suffix(".scene"), config=c, meta=m,
                        p=float(-np.trace(goal) / 3), n=int(c["n_particles"]), model=int(c["model"]),
                        scale=float(c["scale"]), boundary=c["boundary"],
                        current=c.get("compaction") is not None and c.get("dt_safety") == 1.0))
    return out


def select(entries: list[dict], quick: bool) -> list[dict]:
    """The packings to step: the default column's ten (300 spheres, x100), and at each N a few
    stresses, both boundaries where cached."""
    def pick(n, model, scale, boundary, k, current=True, p=None):
        rows = [e for e in entries if e["n"] == n and e["model"] == model and e["boundary"] == boundary
                and (model == 2 or e["scale"] == scale) and (e["current"] or not current) and e["scene"].exists()]
        if p is not None:
            rows = [e for e in rows if abs(e["p"] / p - 1) < 0.02]
        # spread over the stresses cached: sort by p, take k evenly
        rows.sort(key=lambda e: (e["p"], e["key"]))
        if len(rows) > k:
            rows = [rows[i] for i in np.linspace(0, len(rows) - 1, k).round().astype(int)]
        return rows
    k = 2 if quick else 10
    sel = pick(300, 1, 100.0, "periodic", k)
    sel += pick(300, 1, 10.0, "periodic", 2, p=60e3) + pick(300, 1, 10.0, "walls", 2, p=60e3)
    sel += pick(300, 1, 10.0, "walls", 1, p=100e3) + pick(300, 1, 10.0, "periodic", 1, p=100e3)
    sel += pick(1000, 1, 100.0, "periodic", 1 if quick else 2)
    sel += pick(1000, 1, 10.0, "periodic", 2, p=60e3) + pick(1000, 1, 10.0, "walls", 2, p=60e3)
    sel += pick(3000, 1, 10.0, "periodic", 1 if quick else 2)
    sel += pick(3000, 1, 100.0, "periodic", 0 if quick else 3, current=False)
    if not quick:
        sel += pick(7000, 2, 10.0, "periodic", 1)
    seen, out = set(), []
    for e in sel:
        if e["key"] not in seen:
            seen.add(e["key"])
            out.append(e)
    return out


def load(entry: dict):
    from rev_yade.dem.scene import Rev
    cfg = RevConfig(**{k: v for k, v in entry["config"].items() if k in FIELDS})
    return Rev.from_bytes(cfg, entry["scene"].read_bytes(), damping=cfg.damping)


RATE, PERIOD = 0.1, 0.1   # 1/s and s: the default column's zones had rms vertical strain rates 0.03-0.23 /s


def gradient(t: float) -> np.ndarray:
    """A column-like velocity gradient (1/s) at time t (s), new every macro step: isochoric (the
    column's zones are undrained), vertical RATE sin(2 pi t / PERIOD), half of it out laterally."""
    s = RATE * np.sin(2 * np.pi * t / PERIOD)
    return np.diag([-0.5 * s, -0.5 * s, s])


def time_macro(rev, n_sub: int, n_macro: int) -> tuple[float, float]:
    """(wall, CPU) seconds per macro step of `Rev.step` at n_sub DEM steps."""
    dt_macro = n_sub * rev.meta["dt_crit"]
    rev.step(gradient(0.0), dt_macro)  # warm: O.dt set
    t, c = time.perf_counter(), time.process_time()
    for k in range(n_macro):
        out = rev.step(gradient((k + 1.5) * dt_macro), dt_macro)
    wall, cpu = time.perf_counter() - t, time.process_time() - c
    assert out["n_sub"] == n_sub, (out["n_sub"], n_sub)
    return wall / n_macro, cpu / n_macro


def cpu_time(f):
    c = time.process_time()
    out = f()
    return out, time.process_time() - c


def measure(entry: dict, budget: float, nsubs=(10, 100)) -> dict:
    """One packing: t_step, t_fixed (two n_sub), coordination, checkpoint costs. The law is fitted
    on CPU seconds of this process (a shared machine's other jobs take wall time from it, not CPU
    time); the wall seconds are kept beside them."""
    rev = load(entry)
    n = entry["n"]
    meas, t_measure = cpu_time(rev.measure)
    z = float(meas["coordination"])
    (K, G), t_moduli = cpu_time(rev.affine_moduli)   # as loaded (what the host's dt sees)
    per_step_guess = 1.2e-6 * n
    rounds = {ns: [] for ns in nsubs}
    for _ in range(3):   # interleaved rounds, the median of each: the machine's load drifts
        for ns in nsubs:
            n_macro = max(3, int(budget / 3 / (ns * per_step_guess)))
            rounds[ns].append(time_macro(rev, ns, n_macro))
    wall = [float(np.median([w for w, _ in rounds[ns]])) for ns in nsubs]
    cpu = [float(np.median([c for _, c in rounds[ns]])) for ns in nsubs]
    (n1, n2) = nsubs
    t_step, w_step = (cpu[1] - cpu[0]) / (n2 - n1), (wall[1] - wall[0]) / (n2 - n1)
    t_fixed, w_fixed = cpu[0] - n1 * t_step, wall[0] - n1 * w_step
    data, t_save = cpu_time(rev.to_bytes)
    _, t_load = cpu_time(lambda: rev.load_bytes(data))
    m = rev.meta
    return dict(key=entry["key"], n=n, model=entry["model"], scale=entry["scale"], boundary=entry["boundary"],
                p_Pa=entry["p"], e=float(m["e"]), coordination=z, dt_crit_s=float(m["dt_crit"]),
                nsub=list(nsubs), cpu_seconds_per_macro=cpu, wall_seconds_per_macro=wall,
                rounds={str(k): v for k, v in rounds.items()}, seconds_per_step=t_step, seconds_fixed=t_fixed,
                wall_seconds_per_step=w_step, wall_seconds_fixed=w_fixed, wall_over_cpu=w_step / t_step,
                particle_steps_per_s=n / t_step, seconds_measure=t_measure,
                seconds_save=t_save, seconds_load=t_load, seconds_moduli=t_moduli, scene_bytes=len(data),
                K_Pa=float(K), G_Pa=float(G), e_mod_Pa=float(entry["config"]["e_mod"]),
                prep_seconds=float(m.get("prep_seconds", np.nan)), load_average=os.getloadavg())


def size_factor(r) -> float:
    """Diameters over the Toyoura curve's: model 1's scale, 1 for model 2."""
    return r["scale"] if r["model"] == 1 else 1.0


def lsq(A, y):
    coef, *_ = np.linalg.lstsq(A, y, rcond=None)
    err = np.exp(A @ coef - y) - 1
    return coef, err


def fit_step(rows: list[dict]) -> dict:
    """log t_step = log a + b log N + c log(z/4) + s log(size factor / 10) + log(w) [walls];
    log t_fixed = log f + g log N + log(wf) [walls]."""
    A = np.array([[1.0, np.log(r["n"]), np.log(r["coordination"] / 4), r["boundary"] == "walls",
                   np.log(size_factor(r) / 10)] for r in rows])
    y = np.log([r["seconds_per_step"] for r in rows])
    # the paper's REV (model 2, the only one of its family here) weighs as PAPER_WEIGHT rows: the
    # estimate's main use is the paper's column
    wt = np.sqrt([PAPER_WEIGHT if r["model"] == 2 else 1.0 for r in rows])
    coef, _ = lsq(A * wt[:, None], y * wt)
    err = np.exp(A @ coef - y) - 1
    fixed = [r for r in rows if r["seconds_fixed"] > 0]
    B = np.array([[1.0, np.log(r["n"]), r["boundary"] == "walls"] for r in fixed])
    cf, errf = lsq(B, np.log([r["seconds_fixed"] for r in fixed]))
    C = np.array([[1.0, np.log(r["n"])] for r in rows])
    ck, errk = lsq(C, np.log([r["seconds_save"] + r["seconds_load"] + r["seconds_moduli"] for r in rows]))
    # coordination against stress for packings not yet prepared: z = z0 + z1 log10(p / 50 kPa)
    Z = np.array([[1.0, np.log10(r["p_Pa"] / P_REF)] for r in rows])
    cz, *_ = np.linalg.lstsq(Z, [r["coordination"] for r in rows], rcond=None)
    zres = Z @ cz - np.array([r["coordination"] for r in rows])
    # affine moduli over e_mod against z (for packings not yet prepared)
    kz = [np.median([r["K_Pa"] / r["e_mod_Pa"] / r["coordination"] for r in rows]),
          np.median([r["G_Pa"] / r["e_mod_Pa"] / r["coordination"] for r in rows])]
    cw, errw = lsq(A, np.log([r["wall_seconds_per_step"] for r in rows]))
    return {"law": "t_macro = n_sub t_step + t_fixed; t_step = a N^b (z/4)^c (sf/10)^s w^[walls]; "
                   "t_fixed = f N^g wf^[walls]",
            "basis": "CPU seconds of the stepping process (time.process_time)",
            "wall_fit": {"a_s": float(np.exp(cw[0])), "b": float(cw[1]), "c": float(cw[2]), "w_walls": float(np.exp(cw[3])),
                         "s": float(cw[4]),
                         "rel_error_rms": float(np.sqrt(np.mean(errw ** 2))),
                         "wall_over_cpu_median": float(np.median([r["wall_over_cpu"] for r in rows]))},
            "a_s": float(np.exp(coef[0])), "b": float(coef[1]), "c": float(coef[2]), "w_walls": float(np.exp(coef[3])),
            "s": float(coef[4]),
            "step_rel_error_max": float(np.abs(err).max()),
            "step_rel_error_model2": [float(e) for e, r in zip(err, rows) if r["model"] == 2],
            "paper_weight": PAPER_WEIGHT, "step_rel_error_rms": float(np.sqrt(np.mean(err ** 2))),
            "f_s": float(np.exp(cf[0])), "g": float(cf[1]), "w_fixed_walls": float(np.exp(cf[2])),
            "fixed_rel_error_rms": float(np.sqrt(np.mean(errf ** 2))), "fixed_rel_error_max": float(np.abs(errf).max()),
            "checkpoint_law": "t_save + t_load + t_moduli = k N^m per REV",
            "k_s": float(np.exp(ck[0])), "m": float(ck[1]), "checkpoint_rel_error_max": float(np.abs(errk).max()),
            "scene_bytes_per_sphere": float(np.median([r["scene_bytes"] / r["n"] for r in rows])),
            "coordination_law": "z = z0 + z1 log10(p / 50 kPa)", "z0": float(cz[0]), "z1": float(cz[1]),
            "coordination_abs_error_max": float(np.abs(zres).max()),
            "moduli_law": "K = kK e_mod z, G = kG e_mod z (affine, median)", "kK": float(kz[0]), "kG": float(kz[1]),
            "rows": len(rows)}


def fit_prep(entries: list[dict]) -> dict:
    """Preparation seconds from the cached packings' metadata (current recipe, periodic)."""
    rows = [e for e in entries if e["current"] and e["boundary"] == "periodic" and e["meta"].get("prep_seconds")
            and e["config"].get("compaction_rolling") == "scaled"]   # the default recipe
    A = np.array([[1.0, np.log(e["n"]), np.log(e["p"] / P_REF)] for e in rows])
    y = np.log([e["meta"]["prep_seconds"] for e in rows])
    coef, err = lsq(A, y)
    by_n = {}
    for e in rows:
        by_n.setdefault(e["n"], []).append(e["meta"]["prep_seconds"])
    return {"law": "t_prep = a N^b (p / 50 kPa)^c", "a_s": float(np.exp(coef[0])), "b": float(coef[1]),
            "c": float(coef[2]), "packings": len(rows),
            "ratio_measured_to_fit": [float(1 / (1 + err).max()), float(1 / (1 + err).min())],
            "rms_log_error": float(np.sqrt(np.mean(np.log1p(err) ** 2))),
            "by_n": {str(n): dict(count=len(v), median_s=float(np.median(v)), min_s=float(min(v)), max_s=float(max(v)))
                     for n, v in sorted(by_n.items())},
            "source": "prep_seconds in the cache's JSON (runs of other sessions, loads 1-4, not controlled)"}


def pool_overhead(entries: list[dict], macro: int) -> dict:
    """Local pools on the default column's cached 300-sphere REVs: (1) 1 worker holding 1, then 3
    REVs at n_sub 10: wall per macro step minus the worker's busy time = IPC, pickles, gather (s),
    and the time to start (worker process, YADE imported, REVs loaded); (2) the same 2 REVs at
    n_sub 49 in 1 worker, then in 2 workers at once: the workers' CPU seconds (from /proc) per
    REV-step of two concurrent workers over one worker's (`concurrency`, 1 = the two cores are
    independent), three interleaved repeats, the median."""
    from rev_yade import Pool

    def cached(e):   # the default column's packings (e0 0.76, the config's seed): Pool.initialize finds them
        cfg = RevConfig(**{f: v for f, v in e["config"].items() if f in FIELDS})
        return cfg.packing_key(np.array(e["meta"]["goal"]), 0.76, cfg.seed) == e["key"]
    col = [e for e in entries if e["n"] == 300 and e["scale"] == 100.0 and e["current"] and e["boundary"] == "periodic"
           and cached(e)]
    col.sort(key=lambda e: -e["p"])

    def run(chosen, workers, n_sub, steps):
        cfg = RevConfig(**{f: v for f, v in chosen[0]["config"].items() if f in FIELDS})
        stress = np.array([e["meta"]["goal"] for e in chosen])
        t = time.perf_counter()
        with Pool(cfg, n_workers=workers, backend="local") as pool:
            pool.initialize(stress, void_ratio=0.76)   # the goal is in the key: loaded from the cache
            start = time.perf_counter() - t            # workers started, YADE imported, REVs loaded
            assert all(m["loaded"] for m in pool.packing_info), "pool overhead: packing not cached"
            dt = n_sub * max(m["dt_crit"] for m in pool.packing_info)
            k = len(chosen)
            for j in range(3):
                pool.step(np.stack([gradient(j * dt)] * k), dt)
            t0, c0 = pool.timing(), [proc_cpu(p) for p in pool.worker_pids()]
            t = time.perf_counter()
            for j in range(steps):
                pool.step(np.stack([gradient(j * dt)] * k), dt)
            wall = time.perf_counter() - t
            busy = pool.timing()["worker_busy"] - t0["worker_busy"]
            cpu = np.array([proc_cpu(p) for p in pool.worker_pids()]) - np.array(c0)
        return dict(revs=k, workers=workers, n_sub=n_sub, start_seconds=start, seconds_per_macro=wall / steps,
                    busy_per_macro=(busy / steps).tolist(), cpu_per_macro=(cpu / steps).tolist(),
                    overhead_per_macro=(wall - busy.max()) / steps,
                    load_average=os.getloadavg())
    out = {"1": run(col[:1], 1, 10, macro), "3": run(col[:3], 1, 10, macro)}
    o1, o3 = out["1"]["overhead_per_macro"], out["3"]["overhead_per_macro"]
    out["law"] = "overhead per macro step = o0 + o1 x REVs per worker"
    out["o1_s"] = max(0.0, (o3 - o1) / 2)
    out["o0_s"] = max(0.0, o1 - out["o1_s"])
    out["start_s"] = out["1"]["start_seconds"]   # a worker's start with one 300-sphere REV loaded
    pair, ratios = [col[0], col[3]], []
    for _ in range(3):   # interleaved repeats, the median ratio: the figure swings with the other jobs
        one, two = run(pair, 1, 49, 2 * macro), run(pair, 2, 49, 2 * macro)
        ratios.append(float(sum(two["cpu_per_macro"]) / sum(one["cpu_per_macro"])))   # CPU, not wall
        out.setdefault("pairs", []).append({"1_worker": one, "2_workers": two, "ratio": ratios[-1]})
    out["concurrency"] = float(np.median(ratios))
    return out


def zone_rates(t: np.ndarray, strain: np.ndarray, zone: int) -> np.ndarray:
    """The zone's symmetric strain rate [rows - 1, 3, 3] (1/s) between result rows (time t [rows] s,
    zone strains [rows, nz, 3, 3])."""
    D = (strain[1:, zone] - strain[:-1, zone]) / np.diff(t)[:, None, None]
    return 0.5 * (D + D.transpose(0, 2, 1))


def step_along(rev, rates: np.ndarray, every: int, dt: float) -> int:
    """Step ``rev`` along ``rates`` [rows, 3, 3], each held for ``every`` macro steps of ``dt`` (s), as
    the run did between its result rows; -> the DEM steps taken."""
    n_dem = 0
    for D in rates:
        for _ in range(every):
            n_dem += rev.step(D, dt)["n_sub"]
    return n_dem


def replay(entries: list[dict], results: Path, zones=(0, 4, 9)) -> dict:
    """The default column's REVs under the strain history their zones had in a real run of it
    (``results``: its results.h5; the zone strain rate between two rows held for the row's macro
    steps): CPU seconds per DEM step while the column shakes (and liquefies), over the same
    packing's quiet figure (`measure`'s gentle gradient) = the shaking factor."""
    import h5py
    with h5py.File(results, "r") as f:
        t, strain = f["time"][:], f["zones/strain"][:]
        every = int(f.attrs["record_every_steps"])
    keys = default_column_keys()
    col = [next(e for e in entries if e["key"] == k) for k in keys]   # zone 0 (bottom) first
    out = []
    for z in zones:
        e = col[z]
        rev = load(e)
        dt = (t[1] - t[0]) / every
        quiet = measure(e, 1.0)
        c0, w0 = time.process_time(), time.perf_counter()
        n_dem = step_along(rev, zone_rates(t, strain, z), every, dt)
        cpu, wall = time.process_time() - c0, time.perf_counter() - w0
        macro = every * (len(t) - 1)
        step = (cpu - macro * quiet["seconds_fixed"]) / n_dem
        out.append(dict(zone=z, p_Pa=e["p"], macro_steps=macro, dem_steps=n_dem, cpu_s=cpu, wall_s=wall,
                        seconds_per_step=step, quiet_seconds_per_step=quiet["seconds_per_step"],
                        factor=step / quiet["seconds_per_step"], z_start=quiet["coordination"],
                        z_end=float(rev.measure()["coordination"]), load_average=os.getloadavg()))
        print(f"replay zone {z}: {n_dem} DEM steps, {step * 1e3:.4f} ms CPU/step against "
              f"{quiet['seconds_per_step'] * 1e3:.4f} quiet: x {out[-1]['factor']:.2f} "
              f"(z {quiet['coordination']:.2f} -> {out[-1]['z_end']:.2f}); "
              f"load {out[-1]['load_average'][0]:.2f}", flush=True)
    return dict(results=str(results), rows=out, factor_vs_quiet=float(np.mean([r["factor"] for r in out])))


def shaking_factor(shaking: dict, fit: dict) -> dict:
    """S = the replayed CPU seconds per DEM step over the law's quiet figure for the same packings
    (the law is what the estimate uses; a single quiet timing swings by x2 here)."""
    law = [fit["a_s"] * 300 ** fit["b"] * (r["z_start"] / 4) ** fit["c"] * (100 / 10) ** fit["s"] for r in shaking["rows"]]
    for r, q in zip(shaking["rows"], law):
        r["law_seconds_per_step"], r["factor_vs_law"] = q, r["seconds_per_step"] / q
    shaking["factor"] = float(sum(r["seconds_per_step"] for r in shaking["rows"]) / sum(law))
    return shaking


def default_column_keys() -> list[str]:
    """The cache keys of the default DEM column's ten packings, zone 0 (bottom) first."""
    from fvm.spec import config
    from fvm.core.hydro import geostatic
    from fvm.site.column import build_mesh
    from rev_yade.engine import RevEngine, initial_void_ratio
    from rev_yade.dem.packing import check_goal
    c = config.load(Path(__file__).resolve().parents[2] / "configs/column_default_dem.toml")
    mesh = build_mesh(c)
    z = mesh.zone_centroids()[:, 2]
    stress, _ = geostatic(z, mesh.nodes[:, 2].max(), c.soil.density, c.soil.k0, water_table=c.water.table,
                          water_density=c.water.density, biot_coefficient=c.water.biot_coefficient)
    cfg, e0 = RevEngine._rev_config(c.material), initial_void_ratio(c.material)
    return [cfg.packing_key(check_goal(cfg, s), e0, cfg.seed) for s in stress]


def proc_cpu(pid: int) -> float:
    """CPU seconds (user + system) of a process so far, from /proc."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def pool_only(path: Path, macro: int) -> None:
    """Measure the pool's part again into an existing JSON."""
    d = json.loads(path.read_text())
    d["pool_overhead"] = ov = pool_overhead(cache_entries(RevConfig().cache_path()), macro)
    print(json.dumps({k: v for k, v in ov.items() if not isinstance(v, (dict, list))}),
          [p["ratio"] for p in ov["pairs"]], os.getloadavg())
    path.write_text(json.dumps(d, indent=1))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="fewer packings, no 7000 (a smoke run)")
    ap.add_argument("--budget", type=float, default=2.0, help="seconds per n_sub measurement (default 2, in 3 rounds)")
    ap.add_argument("--cache", default=None, help="packing cache (default $GEOMS_CACHE or ~/.cache/geomultiscale/packings)")
    ap.add_argument("--pool-only", action="store_true", help="measure the pool's part again into --out")
    ap.add_argument("--refit", action="store_true", help="fit again the rows of --out (no measurement)")
    ap.add_argument("--replay", metavar="RESULTS_H5",
                    help="only the shaking factor: replay the zone strains of a default-column run into --out")
    ap.add_argument("--out", default="runs/bench/rev_cost.json")
    a = ap.parse_args(argv)
    if a.pool_only:
        return pool_only(Path(a.out), 200)
    if a.replay:
        d = json.loads(Path(a.out).read_text())
        d["shaking"] = shaking_factor(replay(cache_entries(RevConfig().cache_path()), Path(a.replay)), d["fit"])
        Path(a.out).write_text(json.dumps(d, indent=1))
        print(f"shaking factor {d['shaking']['factor']:.3f} over the law ({d['shaking']['factor_vs_quiet']:.3f} over "
              f"the same packings' quiet timings)")
        return
    if a.refit:   # the fits again over the rows of --out (e.g. after a change of the law's form)
        d = json.loads(Path(a.out).read_text())
        d["fit"], d["prep"] = fit_step(d["rows"]), fit_prep(cache_entries(RevConfig().cache_path()))
        if "shaking" in d:
            d["shaking"] = shaking_factor(d["shaking"], d["fit"])
        Path(a.out).write_text(json.dumps(d, indent=1))
        print(json.dumps({"fit": d["fit"], "prep": d["prep"]}, indent=1))
        return
    cache = Path(a.cache) if a.cache else RevConfig().cache_path()
    entries = cache_entries(cache)
    load0 = os.getloadavg()
    started = time.time()
    rows = []
    for e in select(entries, a.quick):
        r = measure(e, a.budget)
        rows.append(r)
        print(f"N {r['n']:5d} m{r['model']} x{r['scale']:g} {r['boundary']:8s} p {r['p_Pa'] / 1e3:6.1f} kPa "
              f"z {r['coordination']:.2f}: t_step {r['seconds_per_step'] * 1e3:.3f} ms "
              f"({r['particle_steps_per_s']:.3g} particle-steps/s; wall/CPU {r['wall_over_cpu']:.2f}), "
              f"t_fixed {r['seconds_fixed'] * 1e3:.2f} ms, "
              f"checkpoint {1e3 * (r['seconds_save'] + r['seconds_load'] + r['seconds_moduli']):.0f} ms, "
              f"load {r['load_average'][0]:.2f}", flush=True)
    overhead = pool_overhead(entries, 60 if a.quick else 200)
    print(f"pool overhead per macro step: o0 {overhead['o0_s'] * 1e3:.2f} ms + o1 {overhead['o1_s'] * 1e3:.2f} ms "
          f"per REV (1 REV: {overhead['1']['overhead_per_macro'] * 1e3:.2f} ms, "
          f"3 REVs: {overhead['3']['overhead_per_macro'] * 1e3:.2f} ms); start {overhead['start_s']:.2f} s; "
          f"2 concurrent workers: busy x {overhead['concurrency']:.3f}", flush=True)
    law = fit_step(rows)
    prep = fit_prep(entries)
    print(f"fit (CPU s): t_step = {law['a_s']:.3g} s N^{law['b']:.3f} (z/4)^{law['c']:.2f} (sf/10)^{law['s']:.2f} "
          f"x {law['w_walls']:.2f} (walls); "
          f"largest error {law['step_rel_error_max']:.1%}, rms {law['step_rel_error_rms']:.1%} ({law['rows']} packings)")
    wf = law["wall_fit"]
    print(f"     wall: t_step = {wf['a_s']:.3g} s N^{wf['b']:.3f} (z/4)^{wf['c']:.2f}, rms {wf['rel_error_rms']:.1%}, "
          f"wall/CPU median {wf['wall_over_cpu_median']:.2f}")
    print(f"     t_fixed = {law['f_s']:.3g} s N^{law['g']:.3f} x {law['w_fixed_walls']:.1f} (walls) "
          f"(largest error {law['fixed_rel_error_max']:.0%}, rms {law['fixed_rel_error_rms']:.0%}); "
          f"checkpoint per REV {law['k_s']:.3g} s N^{law['m']:.3f}")
    print(f"     z = {law['z0']:.2f} + {law['z1']:.2f} log10(p/50 kPa); "
          f"K = {law['kK']:.4f} e_mod z, G = {law['kG']:.4f} e_mod z")
    print(f"prep: t_prep = {prep['a_s']:.3g} s N^{prep['b']:.3f} (p/50 kPa)^{prep['c']:.2f} over {prep['packings']} "
          f"packings, measured/fit {prep['ratio_measured_to_fit'][0]:.2f}-{prep['ratio_measured_to_fit'][1]:.2f}")
    load1 = os.getloadavg()
    print(f"load average: start {load0}, end {load1}; {time.time() - started:.0f} s")
    out = Path(a.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps({"rows": rows, "fit": law, "prep": prep, "pool_overhead": overhead,
                               "load_average": {"start": load0, "end": load1},
                               "command": "scripts/benchmarks/bench_rev_cost.py" + (" --quick" if a.quick else ""),
                               "date": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())}, indent=1))
    print(f"written {out}")


if __name__ == "__main__":
    main()
