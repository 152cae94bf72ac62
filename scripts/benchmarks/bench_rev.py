"""Benchmark the YADE REV engine: raw YADE stepping vs the pool (IPC + homogenisation), and
2 workers vs 1. Particle-steps/s = particles x DEM steps / wall time. Prints and writes JSON.

    OMP_NUM_THREADS=1 .venv/bin/python scripts/benchmarks/bench_rev.py [--nsub 49,50] [--macro 100] [--repeat 5] [--ref TREE]
    OMP_NUM_THREADS=1 .venv/bin/python scripts/benchmarks/bench_rev.py --dem SCENE [--threads 1,2] [--verlet -0.5,-0.1]
    OMP_NUM_THREADS=1 .venv/bin/python scripts/benchmarks/bench_rev.py --column   # dem_column_throughput() only

`dem_column_throughput()` (also used by scripts/benchmarks/bench_column.py): REV particle-steps/s summed over
the workers while the FVM host steps a small DEM column, vs raw YADE stepping the same packings
(a) one after the other in one process and (b) split over as many concurrent processes as workers
(`raw_parallel`, the like-for-like baseline on the same cores).

Default mode (`overhead`): raw YADE in a subprocess vs a local pool of 1 worker, 2 raw processes
vs 2 workers, at each n_sub, rounds interleaved (the raw processes on the workers' allocator,
`yadeenv.malloc_preload`), medians of per-round ratios; wall clock and per
CPU second (workers + host), so that a loaded machine still gives the work ratio. `--ref TREE`
adds a 1-worker pool whose workers run TREE's rev_yade (e.g. `git archive` of an earlier commit):
a change's own gain, in the same run. `--dem SCENE` (issue 16 item 6): raw DEM steps/s of one
cached scene per variant THREADS:VERLET:ROT (OpenMP threads, collider verletDist, Ig2
updateRotations), one process per run, with engine time shares and interaction counts.

The machine may be shared: the figures include other users' load (quote the load average).
"""
from __future__ import annotations

import argparse
import json
import os
import time
import tomllib
from pathlib import Path

import numpy as np

os.environ["OMP_NUM_THREADS"] = "1"

from rev_yade import Pool, testing  # noqa: E402
from rev_yade.dem.packing import load_or_prepare  # noqa: E402
from rev_yade.dem import yadeenv  # noqa: E402


def cpu_seconds(pid: int) -> float:
    """User + system CPU time of a process (s, /proc, clock-tick resolution)."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def engine(cfg, n_workers, nz, n_macro, nsub, grad, cpu=None):
    """Pool particle-steps/s over ``n_macro`` macro steps (wall clock). ``cpu`` (a list): append
    the rate per CPU second, the workers' and the host's CPU time summed (what the coupling costs
    in work, whatever the other processes on the machine do to the wall clock)."""
    with Pool(cfg, backend="local", n_workers=n_workers) as pool:
        pool.initialize(np.stack([testing.ISO] * nz), void_ratio=testing.TEST_E0)
        dt = nsub * pool.packing_info[0]["dt_crit"]
        rates = np.broadcast_to(grad, (nz, 3, 3)).copy()
        pool.step(rates, dt)
        pids = pool.group.pids()
        c0 = sum(cpu_seconds(p) for p in pids) + time.process_time()
        t = time.perf_counter()
        for _ in range(n_macro):
            pool.step(rates, dt)
        wall = time.perf_counter() - t
        c1 = sum(cpu_seconds(p) for p in pids) + time.process_time()
        nsub_used = int(pool.diagnostics()["n_sub"][0])
    work = cfg.n_particles * nz * nsub_used * n_macro
    if cpu is not None:
        cpu.append(work / (c1 - c0))
    return work / wall


COLUMN_NSUB = 49   # DEM steps per macro step of the default DEM column (docs/rev_yade_results.md, "DEM time step")
DEFAULT_DEM = tomllib.loads((Path(__file__).parents[2] / "configs/column_default_dem.toml").read_text())["material"]
COLUMN_TOML = """
[run]
engine = "rev_yade"
duration = 0.01
[mesh]
zones = {zones}
[soil]
density = 1950.0
k0 = 0.5
[material]
{material}
[water]
table = {zones}.0
biot_modulus = 2e9
[boundary]
lateral = "pressure"
"""


def dem_column_throughput(zones: int = 10, workers: int = 2, n: int = 300, scale: float = 100.0,
                          macro: int = 40) -> dict:
    """Host-driven DEM column (zones x 1 m, saturated, K0 0.5, at rest under gravity): REV
    particle-steps/s summed over workers over `macro` host steps, vs raw YADE (`O.step` loop) on
    the same packings (scene bytes from the pool) in one process and in `workers` concurrent ones.
    Packings come from the cache."""
    import tempfile

    from fvm.spec import config as fcfg
    from fvm.site.column import build_model

    with tempfile.TemporaryDirectory() as d:
        f = Path(d) / "col.toml"
        # the default DEM column's REVs (its [material] table), resized as asked
        material = {**DEFAULT_DEM, "n_particles": n, "scale": scale, "workers": workers}
        f.write_text(COLUMN_TOML.format(zones=zones, material="\n".join(f"{k} = {v!r}" for k, v in material.items())))
        c = fcfg.load(str(f))
        m = build_model(c)
    pool = m.material
    try:
        m.run(np.inf, steps=1)   # warm
        wall = m.run(np.inf, steps=macro)
        nsub = np.asarray(pool.diagnostics()["n_sub"], int)
        st = pool.state()
        cfg = pool.cfg
        shares = [z.tolist() for z in pool.zones]
        timing = pool.timing()
    finally:
        m.material.close()
    host = float(n * nsub.sum() * macro / wall)
    off = st["rev_offsets"]
    blobs = [st["rev_bytes"][off[z]:off[z + 1]].tobytes() for z in range(zones)]
    steps = [int(k) * macro for k in nsub]
    parallel = raw_parallel(cfg, [[blobs[z] for z in sh] for sh in shares], [[steps[z] for z in sh] for sh in shares])
    raw = raw_parallel(cfg, [blobs], [steps])   # all packings one after the other in one process
    return dict(zones=zones, workers=workers, n_particles=n, scale=scale, macro_steps=macro,
                macro_dt=float(m.dt), n_sub=nsub.tolist(), host_wall_s=wall,
                rev_particle_steps_per_s=host, raw_particle_steps_per_s=raw, ratio=host / raw,
                ratio_per_worker=host / raw / workers, raw_parallel_particle_steps_per_s=parallel,
                ratio_to_raw_parallel=host / parallel, worker_share=timing["worker_share"].tolist(),
                loadavg=os.getloadavg(),
                note="ratio: summed over workers vs raw YADE in one process (ideal = workers); "
                     "ratio_to_raw_parallel: vs raw YADE in `workers` concurrent processes, the same "
                     "packings split as the pool splits them (ideal = 1, target >= 0.95)")


def raw_child(job: str) -> None:
    """One process of `raw_parallel` (``--raw-child JOB``): load the job's scenes, wait for the
    common start time, step each scene its number of steps; print the particle-steps/s."""
    import pickle

    from rev_yade.dem.scene import Rev
    with open(job, "rb") as f:
        cfg, blobs, steps, start, warm, grad = pickle.load(f)
    revs = [Rev.from_bytes(cfg, b) for b in blobs]
    for r in revs:
        r.activate()
        if grad is not None:
            r.set_velocity_gradient(grad)
        r.run_steps(warm)
    while time.time() < start:
        time.sleep(0.001)
    t, c = time.perf_counter(), time.process_time()
    for r, k in zip(revs, steps):
        r.activate()
        r.run_steps(k)
    wall, cpu = time.perf_counter() - t, time.process_time() - c
    print(cfg.n_particles * sum(steps) / wall, cfg.n_particles * sum(steps), cpu)


def raw_parallel(cfg, blobs_per_process, steps_per_process, warm=5, grad=None, delay=None, cpu=None) -> float:
    """Raw YADE in len(blobs_per_process) concurrent processes (common start time), each stepping
    its scenes one after the other (``warm`` untimed steps first, under velocity gradient ``grad``
    if given): summed particle-steps/s (one process: the plain raw rate). ``delay`` (s, default 8,
    4 for a single small scene per process): the common start, after every child has imported
    YADE and loaded its scenes."""
    import pickle
    import subprocess
    import sys
    import tempfile

    small = all(len(b) == 1 and len(b[0]) < 2_000_000 for b in blobs_per_process)
    start = time.time() + (delay or (4.0 if small else 8.0))
    with tempfile.TemporaryDirectory() as d:
        procs = []
        for k, (blobs, steps) in enumerate(zip(blobs_per_process, steps_per_process)):
            f = Path(d) / f"job{k}.pkl"
            f.write_bytes(pickle.dumps((cfg, blobs, steps, start, warm, grad)))
            procs.append(subprocess.Popen([sys.executable, __file__, "--raw-child", str(f)], stdout=subprocess.PIPE,
                                          stderr=subprocess.DEVNULL, text=True,
                                          env=dict(os.environ, OMP_NUM_THREADS="1", **yadeenv.malloc_preload())))
        lines = [p.communicate()[0].strip().splitlines()[-1].split() for p in procs]
    if cpu is not None:    # particle-steps per CPU second: all processes' work over all their CPU time
        cpu.append(float(sum(float(x[1]) for x in lines) / sum(float(x[2]) for x in lines)))
    return float(sum(float(x[0]) for x in lines))


def dem_child(job: str) -> None:
    """One timed run of `dem_profile` (``--dem-child JOB``), in its own process so that the
    OpenMP thread count (REV_YADE_OMP_THREADS, read at YADE's import) can differ: load the scene,
    apply the variant, a triaxial-like velocity gradient of ``rate`` (1/s) reversed half-way
    (cyclic), ``steps`` timed DEM steps after 30 untimed ones; print a JSON line."""
    import pickle

    from rev_yade.dem.scene import Rev
    with open(job, "rb") as f:
        cfg, blob, steps, rate, verlet, rotations = pickle.load(f)
    y = yadeenv.load()
    O = y.O
    rev = Rev.from_bytes(cfg, blob, damping=cfg.damping)
    col = [e for e in O.engines if type(e).__name__ == "InsertionSortCollider"][0]
    col.verletDist = verlet
    il = [e for e in O.engines if type(e).__name__ == "InteractionLoop"][0]
    for fun in il.geomDispatcher.functors:   # True: YADE's default, the REV's setting before issue 16
        if hasattr(fun, "updateRotations"):
            fun.updateRotations = bool(rotations)
    g = rate * np.diag([0.5, 0.5, -1.0])
    rev.set_velocity_gradient(g)
    rev.run_steps(30)
    O.timingEnabled = True
    for e in O.engines:
        e.execTime = 0
    n0, load0 = col.numAction, os.getloadavg()
    t, c = time.perf_counter(), time.process_time()
    rev.run_steps(steps // 2)
    rev.set_velocity_gradient(-g)
    rev.run_steps(steps - steps // 2)
    wall, cpu = time.perf_counter() - t, time.process_time() - c
    tot = sum(e.execTime for e in O.engines) or 1
    print(json.dumps(dict(threads=int(O.numThreads), verlet=verlet, update_rotations=bool(rotations), steps=steps,
                          wall=wall, cpu=cpu,
                          steps_per_s=steps / wall, collider_runs=int(col.numAction - n0),
                          interactions=len(O.interactions), real=int(O.interactions.countReal()),
                          engine_share={type(e).__name__: e.execTime / tot for e in O.engines},
                          load=[load0, os.getloadavg()])))


def dem_profile(scene: str, variants: list[tuple], steps: int, repeat: int, rate: float) -> dict:
    """Raw DEM steps/s of one cached scene (``<key>.scene`` with its ``.json``) per variant
    (OpenMP threads, collider verletDist, Ig2 updateRotations), variants interleaved round by
    round, one process per run (one at a time); ratios to the first variant per round, medians."""
    import pickle
    import subprocess
    import sys
    import tempfile

    from rev_yade.config import RevConfig
    meta = json.loads(Path(scene).with_suffix(".json").read_text())
    cfg = RevConfig(**meta["config"])
    blob = Path(scene).read_bytes()
    runs = {v: [] for v in variants}
    with tempfile.TemporaryDirectory() as d:
        for r in range(repeat):
            for v in variants:
                threads, verlet, rotations = v
                job = Path(d) / "job.pkl"
                job.write_bytes(pickle.dumps((cfg, blob, steps, rate, verlet, rotations)))
                env = dict(os.environ, REV_YADE_OMP_THREADS=str(threads), OMP_NUM_THREADS=str(threads))
                out = subprocess.run([sys.executable, __file__, "--dem-child", str(job)], capture_output=True,
                                     text=True, env=env, check=True).stdout.strip().splitlines()[-1]
                runs[v].append(json.loads(out))
                x = runs[v][-1]
                print(f"round {r} threads {threads} verlet {verlet} updateRotations {rotations}: "
                      f"{x['steps_per_s']:.1f} steps/s "
                      f"(cpu {x['cpu'] / steps * 1e3:.2f} ms/step), collider runs {x['collider_runs']}, "
                      f"interactions {x['interactions']} ({x['real']} real); load {x['load'][0][0]:.2f}", flush=True)
    base = np.array([x["steps_per_s"] for x in runs[variants[0]]])
    summary = []
    for v in variants:
        sp = np.array([x["steps_per_s"] for x in runs[v]])
        summary.append(dict(threads=v[0], verlet=v[1], update_rotations=v[2], steps_per_s_median=float(np.median(sp)),
                            ratio_to_first_median=float(np.median(sp / base)),
                            cpu_ms_per_step_median=float(np.median([x["cpu"] / x["steps"] * 1e3 for x in runs[v]])),
                            runs=runs[v]))
    return dict(scene=str(scene), n_particles=cfg.n_particles, model=cfg.model, dt=meta["meta"]["dt_crit"],
                rate=rate, steps=steps, repeat=repeat, variants=summary, loadavg_end=os.getloadavg(),
                note="wall clock on a shared 2-core machine; ratios per round to the first variant, medians")


def scene_blob(cfg) -> bytes:
    """The bench packing (the tests' 100 kPa isotropic one, cached) as scene bytes."""
    rev, _ = load_or_prepare(cfg, testing.ISO, testing.TEST_E0, 1)
    return rev.to_bytes()


def pool_rate(cfg, n_workers, n_macro, nsub, grad, pythonpath=None, cpu=None) -> float:
    """`engine()` with the workers' code from ``pythonpath`` (None: this tree): the worker does the
    DEM steps and the homogenisation, so another tree's workers time another version of both."""
    saved, cwd = os.environ.get("PYTHONPATH"), os.getcwd()
    if pythonpath:   # `python -m rev_yade.workers` puts its working directory first on sys.path
        os.environ["PYTHONPATH"] = pythonpath
        os.chdir(pythonpath)
    try:
        return engine(cfg, n_workers, n_workers, n_macro, nsub, grad, cpu)
    finally:
        os.chdir(cwd)
        if saved is None:
            os.environ.pop("PYTHONPATH", None)
        else:
            os.environ["PYTHONPATH"] = saved


def overhead(a) -> dict:
    """Raw YADE vs the pool at each n_sub, and 1 vs 2 workers, interleaved, `a.repeat` rounds.

    raw1: one subprocess stepping the packing n_sub x macro steps (a Python loop of O.step, as a
    worker does), raw2: two such processes at once; pool1/pool2: a local pool of 1/2 workers, one
    REV each, `macro` macro steps (after one untimed). Ratios per round, then medians."""
    cfg = testing.test_config(a.boundary, n_particles=a.n)
    grad = 20.0 * np.diag([0.5, 0.5, -1.0])
    blob = scene_blob(cfg)
    kinds = ["raw1", "pool1", "raw2", "pool2"] + (["pool1_ref"] if a.ref else [])
    res = {}
    for nsub in a.nsub:
        res[nsub] = {k: [] for k in kinds + ["load"] + [k + "_cpu" for k in kinds]}
    for r in range(a.repeat):
        for nsub in a.nsub:
            steps = nsub * a.macro
            row = res[nsub]
            row["load"].append(os.getloadavg())
            row["raw1"].append(raw_parallel(cfg, [[blob]], [[steps]], warm=20, grad=grad, cpu=row["raw1_cpu"]))
            row["pool1"].append(pool_rate(cfg, 1, a.macro, nsub, grad, cpu=row["pool1_cpu"]))
            if a.ref:
                row["pool1_ref"].append(pool_rate(cfg, 1, a.macro, nsub, grad, a.ref, cpu=row["pool1_ref_cpu"]))
            row["raw2"].append(raw_parallel(cfg, [[blob], [blob]], [[steps], [steps]], warm=20, grad=grad,
                                            cpu=row["raw2_cpu"]))
            row["pool2"].append(pool_rate(cfg, 2, a.macro, nsub, grad, cpu=row["pool2_cpu"]))
            print(f"round {r} n_sub {nsub}: " + ", ".join(f"{k} {row[k][-1]:.3g}" for k in kinds)
                  + f"; load {row['load'][-1][0]:.2f}", flush=True)
    out = dict(n_particles=a.n, boundary=a.boundary, macro_steps=a.macro, repeat=a.repeat, cores=os.cpu_count(),
               ref_tree=a.ref, note="particle-steps/s, wall clock on a shared machine; *_cpu: per CPU second "
               "(pool: workers + host); ratios per round, medians over rounds; raw = a Python loop of O.step "
               "in a subprocess", by_nsub={})
    for nsub, row in res.items():
        arr = {k: np.array(row[k]) for k in kinds + [k + "_cpu" for k in kinds]}
        d = {f"{k}_median": float(np.median(v)) for k, v in arr.items()}
        d["cpu_ratio_pool1_to_raw1"] = float(np.median(arr["pool1_cpu"] / arr["raw1_cpu"]))
        d["cpu_ratio_pool2_to_raw2"] = float(np.median(arr["pool2_cpu"] / arr["raw2_cpu"]))
        if a.ref:
            d["cpu_ratio_pool1_to_pool1_ref"] = float(np.median(arr["pool1_cpu"] / arr["pool1_ref_cpu"]))
        d["ratio_pool1_to_raw1"] = float(np.median(arr["pool1"] / arr["raw1"]))
        d["ratio_pool2_to_raw2"] = float(np.median(arr["pool2"] / arr["raw2"]))
        d["speedup_pool_2_workers"] = float(np.median(arr["pool2"] / arr["pool1"]))
        d["speedup_raw_2_processes"] = float(np.median(arr["raw2"] / arr["raw1"]))
        if a.ref:
            d["ratio_pool1_to_pool1_ref"] = float(np.median(arr["pool1"] / arr["pool1_ref"]))
            d["ratio_pool1_ref_to_raw1"] = float(np.median(arr["pool1_ref"] / arr["raw1"]))
        d["rounds"] = {k: [float(x) for x in v] for k, v in arr.items()}
        d["loadavg"] = row["load"]
        out["by_nsub"][str(nsub)] = d
    out["loadavg_end"] = os.getloadavg()
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--n", type=int, default=testing.TEST_N, help="particles per REV")
    ap.add_argument("--nsub", default=f"{COLUMN_NSUB},50",
                    help=f"DEM steps per macro step, comma-separated (default: the default column's {COLUMN_NSUB}, and 50)")
    ap.add_argument("--macro", type=int, default=100, help="timed macro steps")
    ap.add_argument("--boundary", default="periodic")
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--ref", metavar="TREE", help="also time a 1-worker pool whose workers run TREE's rev_yade "
                    "(e.g. an export of an earlier commit): the change's own ratio, in the same run")
    ap.add_argument("--out", default="runs/bench/rev.json")
    ap.add_argument("--column", action="store_true", help="only dem_column_throughput()")
    ap.add_argument("--zones", type=int, default=10, help="--column: zones (10: the default column's packings)")
    ap.add_argument("--dem", metavar="SCENE", help="raw DEM profile of a cached scene (issue 16 item 6)")
    ap.add_argument("--threads", default="1", help="--dem: OpenMP threads, comma-separated")
    ap.add_argument("--verlet", default="-0.5", help="--dem: collider verletDist values, comma-separated")
    ap.add_argument("--variants", help="--dem: explicit variants THREADS:VERLET:ROT;... (ROT 1: updateRotations "
                    "on, YADE's default and the REV's before issue 16; 0: off); default: today's (1:-0.5:1), then "
                    "every --threads x --verlet with ROT 0")
    ap.add_argument("--steps", type=int, default=400, help="--dem: timed DEM steps per run")
    ap.add_argument("--rate", type=float, default=1.0, help="--dem: strain-rate amplitude (1/s), reversed half-way")
    ap.add_argument("--raw-child", metavar="JOB", help=argparse.SUPPRESS)   # one process of raw_parallel
    ap.add_argument("--dem-child", metavar="JOB", help=argparse.SUPPRESS)   # one run of dem_profile
    a = ap.parse_args()
    if a.raw_child:
        return raw_child(a.raw_child)
    if a.dem_child:
        return dem_child(a.dem_child)
    if a.dem:
        if a.variants:
            variants = [(int(t), float(v), int(r)) for t, v, r in (x.split(":") for x in a.variants.split(";"))]
        else:
            variants = [(1, -0.5, 1)] + [(int(t), float(v), 0) for t in a.threads.split(",") for v in a.verlet.split(",")]
        res = dem_profile(a.dem, variants, a.steps, a.repeat, a.rate)
        for v in res["variants"]:
            print(f"threads {v['threads']} verlet {v['verlet']} updateRotations {v['update_rotations']}: "
                  f"{v['steps_per_s_median']:.1f} steps/s, "
                  f"x{v['ratio_to_first_median']:.3f} of the first")
        out = Path(a.out if a.out != "runs/bench/rev.json" else "runs/bench/rev_dem.json")
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(json.dumps(res, indent=1))
        return
    if a.column:
        res = dem_column_throughput(zones=a.zones, macro=a.macro)
        for k, v in res.items():
            print(f"{k:30s} {v:.4g}" if isinstance(v, float) else f"{k:30s} {v}")
        out = Path(a.out if a.out != "runs/bench/rev.json" else "runs/bench/rev_column.json")
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(json.dumps(res, indent=1))
        return
    a.nsub = [int(x) for x in a.nsub.split(",")]
    res = overhead(a)
    for nsub, d in res["by_nsub"].items():
        print(f"n_sub {nsub}: " + ", ".join(f"{k} {v:.4g}" for k, v in d.items() if isinstance(v, float)))
    Path(a.out).parent.mkdir(parents=True, exist_ok=True)
    Path(a.out).write_text(json.dumps(res, indent=1))


if __name__ == "__main__":
    main()
