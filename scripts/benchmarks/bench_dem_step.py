"""Where a DEM step of a REV goes, per engine and per functor, and particle-steps per CPU second
of today's engine settings against another tree's (issue 24). Prints tables, writes JSON.

Cases (packings from the cache, prepared if missing; model 1 x 10, 100 kPa isotropic):
``p300``, ``p3000`` (periodic, e0 0.65), ``p7000`` (the cached 875-sphere packing tiled 2 x 2 x 2
in a periodic cell twice its size and relaxed: the same recipe and contact statistics without a
7000-sphere preparation; cached under the 7000-sphere packing's key, its JSON naming the tiling),
``w300``, ``w1000`` (walls, e0 0.80).
States: ``rest`` (the cost bench's column-like isochoric gradient, 0.1 /s, new every 49 DEM steps)
and ``liquefying`` (stand-in for a liquefied REV: the box expanded until p' < 2 % of p0, then
isochoric extension at 1e-6 per DEM step, reversed every 1000 steps: few contacts, grains moving).

    OMP_NUM_THREADS=1 .venv/bin/python scripts/benchmarks/bench_dem_step.py --profile [--cases p300,p3000]
    ... --callgrind [--cases ...] [--states rest]  # instructions per particle-step, per engine and functor
    ... --throughput --ref TREE [--rounds 5]       # particle-steps per CPU second, this tree vs TREE
    ... --ab sorted|hugepages [--rounds 8]         # two loads of one packing in one process, alternating
    ... --scaled-law THROUGHPUT_JSON OUT           # the cost law with the measured gain (GEOMS_COST_LAW)

``--profile``: YADE's engine timing (``O.timingEnabled``; NewtonIntegrator's own checkpoints),
CPU seconds per DEM step, interactions visited and real, collider runs, coordination, p'.
``--callgrind``: the same steps under ``valgrind --tool=callgrind`` (instructions counted only
inside ``O.step()``, so loading and warm-up steps are left out): instructions per particle-step,
inclusive, of each engine and functor: deterministic, whatever else the machine runs.
``--throughput``: one process per run (load, warm-up, timed steps), this tree and TREE (``git
archive`` of another commit; its rev_yade loads the packing with its own engine settings)
alternating, ratios per round, medians. This tree's runs are on its workers' allocator (jemalloc),
TREE's on glibc's unless ``--ref-env LD_PRELOAD=...``. TREE's workers run from TREE (``python -m`` and ``-c``
put the working directory first on sys.path).
"""
from __future__ import annotations

import argparse
import json
import math
import os
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

os.environ["OMP_NUM_THREADS"] = "1"

HERE = Path(__file__).resolve()
CASES = {   # name: (N, boundary, e0, tiles of a smaller packing or None)
    "p300": (300, "periodic", 0.65, None), "p3000": (3000, "periodic", 0.65, None),
    "p7000": (875, "periodic", 0.65, 2), "w300": (300, "walls", 0.80, None), "w1000": (1000, "walls", 0.80, None),
}
STEPS_PER_GRADIENT = 49     # the default column's DEM steps per macro step
PARTICLE_STEPS = 6e5        # timed per run (at least 200 DEM steps)
# the inclusive instruction counts reported by --callgrind: label -> symbol (demangled, prefix)
SYMBOLS = {
    "ForceResetter": "yade::ForceResetter::action()",
    "InsertionSortCollider": "yade::InsertionSortCollider::action()",
    "InteractionLoop": "yade::InteractionLoop::action()",
    "  Ig2_Sphere_Sphere_ScGeom6D": "yade::Ig2_Sphere_Sphere_ScGeom6D::go(",
    "  Ig2_Box_Sphere_ScGeom6D": "yade::Ig2_Box_Sphere_ScGeom6D::go(",
    "  Ip2_CohFrictMat_CohFrictMat_CohFrictPhys": "yade::Ip2_CohFrictMat_CohFrictMat_CohFrictPhys::go(",
    "  Law2_ScGeom6D_CohFrictPhys_CohesionMoment": "yade::Law2_ScGeom6D_CohFrictPhys_CohesionMoment::go(",
    "    ForceContainer::addForce/addTorque": "yade::ForceContainer::add",
    "NewtonIntegrator": "yade::NewtonIntegrator::action()",
    "O.step() (all)": "yade::pyOmega::step()",
}


# ------------------------------------------------------------------ packings (this tree)
def packing_bytes(case: str) -> tuple[bytes, dict]:
    """(scene bytes, RevConfig fields) of a case's packing: loaded from the cache, prepared if
    missing. A tiled case's scene is cached under the key of the tiled size's packing (so that a
    pool asking for that packing, bench_rev.py --n 7000, loads it), its JSON naming the tiling."""
    from rev_yade import testing
    from rev_yade.dem.packing import check_goal, load_or_prepare, publish
    n, boundary, e0, tiles = CASES[case]
    big = testing.test_config(boundary, n_particles=n * (tiles or 1) ** 3)
    goal = check_goal(big, testing.ISO)
    scene = big.cache_path() / f"{big.packing_key(goal, e0, 1)}.scene"
    if tiles and not scene.exists():
        small = testing.test_config(boundary, n_particles=n)
        rev, _ = load_or_prepare(small, testing.ISO, e0, 1)
        data = tile(rev, tiles)
        meta = dict(rev.meta, n=big.n_particles, tiled_from=small.packing_key(goal, e0, 1), tiles=tiles)
        publish(big.cache_path(), scene.stem, data, json.dumps(dict(config=big.to_dict(), meta=meta), indent=1))
    if not scene.exists():
        load_or_prepare(big, testing.ISO, e0, 1)
    return scene.read_bytes(), big.to_dict()   # as stored: a tree loads them its own way


def tile(rev, k: int, relax: int = 3000, order=None) -> bytes:
    """A periodic REV tiled k x k x k into a cell k times its size: spheres at the same positions
    in every copy (their contacts rebuilt by the collider, shear histories lost), relaxed for
    ``relax`` DEM steps at rest -> scene bytes (its meta as the packing's, n updated). ``order``:
    the spheres' indices in the order they get their new ids (default: as stored)."""
    from rev_yade.dem.common import engines, materials, matrix3 as _m3, to_numpy3 as _np3, yade as _y
    y = _y()
    O = y.O
    rev.activate()
    h = _np3(O.cell.hSize)
    x, r, meta, dt = rev.positions(h), rev.radius, dict(rev.meta), O.dt
    if order is not None:
        x, r = x[order], r[order]
    shift = np.array([(i, j, m) for i in range(k) for j in range(k) for m in range(k)], float) @ h.T
    x = (x[None] + shift[:, None]).reshape(-1, 3)
    sid = O.addScene()
    O.switchToScene(sid)
    O.periodic = True
    O.cell.hSize = _m3(k * h)
    grain, _ = materials(rev.cfg)
    O.materials.append(grain)
    for p, rad in zip(x, np.tile(r, k ** 3)):
        O.bodies.append(y.utils.sphere(y.Vector3(*p), float(rad), material=grain))
    O.engines = engines(rev.cfg)
    O.dt = dt
    for _ in range(relax):
        O.step()
    meta["n"] = len(x)
    O.tags["rev_meta"] = json.dumps(meta)
    return bytes(O.sceneToString())


# ------------------------------------------------------------------ one run (either tree)
def gradient(t: float) -> np.ndarray:
    """bench_rev_cost.gradient: vertical 0.1 /s sin(2 pi t / 0.1 s), isochoric."""
    s = 0.1 * math.sin(2 * math.pi * t / 0.1)
    return np.diag([-0.5 * s, -0.5 * s, s])


def liquefy(rev, p0: float, advance) -> None:
    """Expand the box isotropically (1e-6 per DEM step; ``advance(n)`` steps) until p' < 2 % of p0."""
    O = rev_y().O
    rate = 1e-6 / O.dt
    rev.set_velocity_gradient(rate * np.eye(3))
    for _ in range(200):
        advance(20)
        if -np.trace(rev.servo_stress()) / 3 < 0.02 * p0:
            break
    rev.set_velocity_gradient(np.zeros((3, 3)))


def rev_y():
    from rev_yade.dem import yadeenv
    return yadeenv.load()


def drive(rev, state: str, k: int, n: int) -> None:
    """Steps k .. k+n-1 of a state's loading (one velocity gradient per STEPS_PER_GRADIENT steps)."""
    O = rev_y().O
    for j in range(k, k + n, STEPS_PER_GRADIENT):
        if state == "rest":
            rev.set_velocity_gradient(gradient(j * O.dt))
        else:   # isochoric extension, 1e-6 per step, reversed every 1000 steps
            s = (1e-6 / O.dt) * (1 if (j // 1000) % 2 == 0 else -1)
            rev.set_velocity_gradient(np.diag([-0.5 * s, -0.5 * s, s]))
        rev.run_steps(min(STEPS_PER_GRADIENT, k + n - j))


def child(job: str) -> None:
    """One run: load the packing with this process's rev_yade, bring it to the state, warm up,
    time the steps (CPU), print one JSON line. Under valgrind only the timed steps' O.step() calls
    count (warm-up through O.run)."""
    import pickle
    with open(job, "rb") as f:
        j = pickle.load(f)
    from rev_yade.config import RevConfig
    from rev_yade.dem.scene import Rev
    y = rev_y()
    O = y.O
    cfg = RevConfig(**{k: v for k, v in j["config"].items() if k in RevConfig.__dataclass_fields__})
    rev = Rev.from_bytes(cfg, j["blob"], damping=cfg.damping)
    for v in j.get("variants", ()):
        apply_variant(O, v)
    n = len(rev.sphere_ids)
    p0 = -np.trace(rev.measure()["stress"]) / 3
    # under callgrind, steps outside the timed ones go through O.run (not counted)
    advance = (lambda k: O.run(k, True)) if j["callgrind"] else rev.run_steps
    if j["state"] == "liquefying":
        liquefy(rev, p0, advance)
    steps = max(200, int(j["particle_steps"] / n))
    if j["callgrind"]:
        rev.set_velocity_gradient(gradient(0.0))
        advance(j["warm"])
    else:
        drive(rev, j["state"], 0, j["warm"])
    col = next(e for e in O.engines if "Collider" in type(e).__name__)
    O.timingEnabled = bool(j["timing"])
    for e in O.engines:
        e.execTime = 0
        if e.timingDeltas:
            e.timingDeltas.reset()
    runs, visited = col.numAction, []
    c, t = time.process_time(), time.perf_counter()
    for k in range(j["warm"], j["warm"] + steps, 10 * STEPS_PER_GRADIENT):
        drive(rev, j["state"], k, min(10 * STEPS_PER_GRADIENT, j["warm"] + steps - k))
        visited.append(len(O.interactions))
    cpu, wall = time.process_time() - c, time.perf_counter() - t
    m = rev.measure()
    eng = {type(e).__name__: e.execTime for e in O.engines}
    deltas = {}
    for e in O.engines:
        if e.timingDeltas and e.timingDeltas.data:
            deltas[type(e).__name__] = {d[0]: d[1] for d in e.timingDeltas.data}
    print(json.dumps(dict(n=n, steps=steps, cpu_s=cpu, wall_s=wall, particle_steps_per_cpu_s=n * steps / cpu,
                          engine_ns=eng, deltas_ns=deltas, collider_runs=col.numAction - runs,
                          interactions=float(np.mean(visited)), real=int(O.interactions.countReal()),
                          coordination=float(m["coordination"]), p_Pa=float(-np.trace(m["stress"]) / 3),
                          p0_Pa=float(p0), load=os.getloadavg())), flush=True)


def apply_variant(O, v: str) -> None:
    """One engine setting over the loaded scene's (--variant): ``verlet=X`` (collider verletDist),
    ``interv=K`` (targetInterv), ``nowarn`` (NewtonIntegrator.warnNoForceReset off), ``noboxes``
    (periodic: the box functors dropped), ``sorted`` (a scene round trip with serializeSorted: the
    interactions in the order of their ids), ``reload`` (the same round trip, order kept)."""
    name, _, val = v.partition("=")
    col = next(e for e in O.engines if "Collider" in type(e).__name__)
    if name == "verlet":
        col.verletDist = float(val)
    elif name == "interv":
        col.targetInterv = int(val)
    elif name == "nowarn":
        next(e for e in O.engines if type(e).__name__ == "NewtonIntegrator").warnNoForceReset = False
    elif name == "noboxes":
        il = next(e for e in O.engines if type(e).__name__ == "InteractionLoop")
        col.boundDispatcher.functors = [f for f in col.boundDispatcher.functors if "Box" not in type(f).__name__]
        il.geomDispatcher.functors = [f for f in il.geomDispatcher.functors if "Box" not in type(f).__name__]
    elif name in ("sorted", "reload"):   # a scene round trip, with or without ordering by ids
        O.interactions.serializeSorted = name == "sorted"
        O.stringToScene(O.sceneToString())
    else:
        raise ValueError(f"unknown variant {v!r}")


def run_child(job: dict, tree: str | None = None, valgrind: str | None = None) -> dict:
    """Run `child` in a fresh process (TREE's rev_yade if given), under callgrind if ``valgrind``
    (its output file). This tree's runs get the allocator its local workers get
    (`yadeenv.malloc_preload`), TREE's none; ``job["env"]`` (NAME=VALUE strings) on top."""
    import pickle

    from rev_yade.dem import yadeenv
    with tempfile.TemporaryDirectory() as d:
        f = Path(d) / "job.pkl"
        f.write_bytes(pickle.dumps(job))
        cmd = [sys.executable, str(HERE), "--child", str(f)]
        if valgrind:
            cmd = ["valgrind", "--tool=callgrind", f"--callgrind-out-file={valgrind}",
                   "--toggle-collect=yade::pyOmega::step()"] + cmd
        own = {"PYTHONPATH": tree} if tree else yadeenv.malloc_preload()   # this tree: its workers' allocator
        env = dict(os.environ, OMP_NUM_THREADS="1", **own, **dict(kv.split("=", 1) for kv in job.get("env", ())))
        out = subprocess.run(cmd, capture_output=True, text=True, env=env, cwd=tree or os.getcwd())
        lines = [x for x in out.stdout.splitlines() if x.startswith("{")]
        if out.returncode or not lines:
            raise RuntimeError(f"child failed ({out.returncode}): {out.stderr[-2000:]}")
        return json.loads(lines[-1])


def job(case: str, state: str, **kw) -> dict:
    blob, config = packing_bytes(case)
    return dict(dict(case=case, state=state, blob=blob, config=config, warm=500, timing=False, callgrind=False,
                     particle_steps=PARTICLE_STEPS), **kw)


# ------------------------------------------------------------------ modes
def engine_table(r: dict) -> list[tuple[str, float]]:
    """(engine or sub-part, share of the summed engine time) of one --profile run."""
    total = sum(r["engine_ns"].values()) or 1
    rows = []
    for name, ns in r["engine_ns"].items():
        rows.append((name, ns / total))
        for part, dns in r["deltas_ns"].get(name, {}).items():
            rows.append((f"  {part}", dns / total))
    # wall time of the timed steps outside the engines: the Python loop of O.step(), the scene's
    # own bookkeeping, and (rest) the velocity gradients set every 49 steps
    rows.append(("outside the engines (wall)", r["wall_s"] * 1e9 / total - 1))
    return rows


def profile(cases, states, tree=None, variants=()) -> list[dict]:
    out = []
    for case in cases:
        for state in states:
            r = run_child(job(case, state, timing=True, variants=variants), tree)
            r.update(case=case, state=state)
            out.append(r)
            us = r["cpu_s"] / r["steps"] * 1e6
            print(f"\n{case} {state}: N {r['n']}, {us:.0f} us CPU per DEM step, "
                  f"{r['particle_steps_per_cpu_s']:.3g} particle-steps per CPU s; interactions {r['interactions']:.0f} "
                  f"({r['real']} real), z {r['coordination']:.2f}, p' {r['p_Pa'] / 1e3:.2f} kPa (p0 "
                  f"{r['p0_Pa'] / 1e3:.1f}), collider runs {r['collider_runs']} in {r['steps']} steps; "
                  f"load {r['load'][0]:.1f}", flush=True)
            for name, share in engine_table(r):
                print(f"    {name:32s} {share:6.1%}  {share * us * 1e3 / r['n']:7.0f} ns per particle-step")
    return out


def callgrind(cases, states, tree=None, variants=(), steps=40) -> list[dict]:
    """Instructions per particle-step (inclusive) per engine and functor, from callgrind."""
    out = []
    for case in cases:
        for state in states:
            with tempfile.TemporaryDirectory() as d:
                f = str(Path(d) / "cg.out")
                j = job(case, state, callgrind=True, warm=50, variants=variants)
                n = j["config"]["n_particles"]
                j["particle_steps"] = steps * n
                r = run_child(j, tree, valgrind=f)
                text = subprocess.run(["callgrind_annotate", "--inclusive=yes", "--threshold=100", f],
                                      capture_output=True, text=True).stdout
            ir = {}
            for line in text.splitlines():
                m = re.match(r"\s*([\d,]+)\s+\([\s\d.]+%\)\s+\S*?:(.*)", line)
                if not m:
                    continue
                count, sym = int(m.group(1).replace(",", "")), m.group(2)
                for label, prefix in SYMBOLS.items():
                    if sym.startswith(prefix) and "thunk" not in sym:
                        ir[label] = ir.get(label, 0) + count
            ps = r["n"] * r["steps"]
            r.update(case=case, state=state, instructions_per_particle_step={k: v / ps for k, v in ir.items()})
            out.append(r)
            print(f"\n{case} {state}: N {r['n']}, {r['steps']} DEM steps, interactions {r['interactions']:.0f} "
                  f"({r['real']} real), z {r['coordination']:.2f}; instructions per particle-step:", flush=True)
            for label in SYMBOLS:
                if label in ir:
                    print(f"    {label:44s} {ir[label] / ps:8.0f}")
    return out


def throughput(cases, states, ref: str, rounds: int, variants=(), ref_variants=(), out=None, save=None,
               env=(), ref_env=()) -> list[dict]:
    """Particle-steps per CPU second, this tree and REF alternating (one process each), paired;
    ``variants`` / ``ref_variants`` (apply_variant) over this tree's / REF's loaded scene. ``out``:
    a list the rows are appended to as they come (main writes it after each)."""
    out = [] if out is None else out
    for case in cases:
        for state in states:
            j = job(case, state)
            runs = {"new": [], "ref": []}
            for k in range(rounds):
                for name, tree in (("ref", ref), ("new", None)) if k % 2 else (("new", None), ("ref", ref)):
                    runs[name].append(run_child(dict(j, variants=ref_variants if tree else variants,
                                                     env=ref_env if tree else env), tree))
                rate = {x: runs[x][-1]["particle_steps_per_cpu_s"] for x in runs}
                print(f"{case} {state} round {k}: new {rate['new']:.4g}, ref {rate['ref']:.4g} -> "
                      f"x{rate['new'] / rate['ref']:.3f}; load {os.getloadavg()[0]:.1f}", flush=True)
            new = np.array([x["particle_steps_per_cpu_s"] for x in runs["new"]])
            old = np.array([x["particle_steps_per_cpu_s"] for x in runs["ref"]])
            out.append(dict(case=case, state=state, n=runs["new"][0]["n"], new_median=float(np.median(new)),
                            ref_median=float(np.median(old)), ratio_median=float(np.median(new / old)),
                            ratios=(new / old).tolist(), runs=runs))
            print(f"{case} {state}: new {np.median(new):.4g}, ref {np.median(old):.4g} particle-steps per CPU s; "
                  f"ratio x{np.median(new / old):.3f} (rounds {np.round(new / old, 3).tolist()})", flush=True)
            if save:
                save()
    return out


def load_unsorted(cfg, data: bytes):
    """A `Rev` loaded as before issue 24: the interactions in the order the bytes hold them."""
    from rev_yade.dem.common import to_numpy3 as _np3
    from rev_yade.dem.scene import Rev
    O = rev_y().O
    rev = Rev._fresh(cfg)
    O.stringToScene(bytes(data))
    rev.meta = json.loads(O.tags["rev_meta"])
    rev._grad = _np3(O.cell.velGrad) if O.periodic else None
    rev._cache_bodies()
    rev.newton.damping = cfg.damping
    return rev


def ab_child(job: str) -> None:
    """--ab in one process: scene A and scene B from the same bytes, stepped alternately (rest
    state), particle-steps per CPU second of each, ratio B/A per round. ``sorted``: A as the bytes
    hold the interactions, B as `Rev.load_bytes` orders them. ``hugepages`` (this process started
    with GLIBC_TUNABLES=glibc.malloc.hugetlb=1): A on transparent huge pages, B loaded after THP
    is disabled for the process (prctl PR_SET_THP_DISABLE), on 4 kB pages."""
    import ctypes
    import pickle
    with open(job, "rb") as f:
        j = pickle.load(f)
    from rev_yade.config import RevConfig
    from rev_yade.dem.scene import Rev
    cfg = RevConfig(**j["config"])

    def huge_kb():
        return int(next(x for x in open("/proc/self/smaps_rollup") if x.startswith("AnonHugePages")).split()[1])
    if j["what"] == "sorted":
        a, b = load_unsorted(cfg, j["blob"]), Rev.from_bytes(cfg, j["blob"], damping=cfg.damping)
    else:
        a = load_unsorted(cfg, j["blob"])
        h = huge_kb()
        if ctypes.CDLL(None).prctl(41, 1, 0, 0, 0) != 0:
            raise OSError("prctl(PR_SET_THP_DISABLE) failed")
        b = load_unsorted(cfg, j["blob"])
        j["huge_kB"] = [h, huge_kb()]
    n = len(a.sphere_ids)
    steps = max(200, int(j["particle_steps"] / n))
    for r in (a, b):
        r.activate()
        drive(r, "rest", 0, j["warm"])
    rates = {"A": [], "B": []}
    for k in range(j["rounds"]):
        for name, r in (("A", a), ("B", b)) if k % 2 == 0 else (("B", b), ("A", a)):
            r.activate()
            c = time.process_time()
            drive(r, "rest", j["warm"] + k * steps, steps)
            rates[name].append(n * steps / (time.process_time() - c))
    ratio = np.array(rates["B"]) / np.array(rates["A"])
    print(json.dumps(dict(n=n, steps=steps, A=rates["A"], B=rates["B"], ratios=ratio.tolist(),
                          ratio_median=float(np.median(ratio)), huge_kB=j.get("huge_kB"), load=os.getloadavg())))


def ab(cases, what: str, rounds: int) -> list[dict]:
    import pickle
    out = []
    for case in cases:
        j = job(case, "rest", what=what, rounds=rounds, warm=300)
        env = dict(os.environ, OMP_NUM_THREADS="1")
        if what == "hugepages":
            env["GLIBC_TUNABLES"] = "glibc.malloc.hugetlb=1"
        with tempfile.TemporaryDirectory() as d:
            f = Path(d) / "job.pkl"
            f.write_bytes(pickle.dumps(j))
            res = subprocess.run([sys.executable, str(HERE), "--ab-child", str(f)], capture_output=True, text=True,
                                 env=env, check=True)
        r = json.loads([x for x in res.stdout.splitlines() if x.startswith("{")][-1])
        r.update(case=case, what=what)
        out.append(r)
        print(f"{case} --ab {what}: B/A x{r['ratio_median']:.3f} (rounds {np.round(r['ratios'], 2).tolist()}; "
              f"A {np.median(r['A']):.3g}, B {np.median(r['B']):.3g} particle-steps per CPU s); huge pages "
              f"{r['huge_kB']} kB; load {r['load'][0]:.1f}", flush=True)
    return out


def scaled_law(throughput_json: str, out: str) -> dict:
    """The cost law `rev_yade.cost.LAW` with its DEM step scaled by the gain measured by
    --throughput (rest state): g(N) = new / ref particle-steps per CPU second, fitted as g0 N^beta
    over the cases, t_step -> t_step / g(N) (a / g0, b - beta); written as a cost-law JSON for
    ``GEOMS_COST_LAW`` (`rev_yade.cost.law_from_bench`). Not a refit (bench_rev_cost.py)."""
    from rev_yade.cost import LAW
    rows = [r for r in json.loads(Path(throughput_json).read_text())["throughput"] if r["state"] == "rest"]
    A = np.array([[1.0, math.log(r["n"])] for r in rows])
    (lg0, beta), *_ = np.linalg.lstsq(A, np.log([r["ratio_median"] for r in rows]), rcond=None)
    law = dict(LAW, a=LAW["a"] / math.exp(lg0), b=LAW["b"] - beta)
    bench = {"fit": {"a_s": law["a"], "b": law["b"], "c": law["c"], "s": law["s"], "w_walls": law["w_walls"],
                     "f_s": law["f"], "g": law["g"], "w_fixed_walls": law["wf_walls"], "k_s": law["k"], "m": law["m"],
                     "z0": law["z0"], "z1": law["z1"], "kK": law["kK"], "kG": law["kG"],
                     "scene_bytes_per_sphere": law["scene_bytes_per_sphere"]},
             "prep": {"a_s": law["prep_a"], "b": law["prep_b"], "c": law["prep_c"]},
             "pool_overhead": {"o0_s": law["o0"], "o1_s": law["o1"], "start_s": law["start"],
                               "concurrency": law["concurrency"]},
             "shaking": {"factor": law["shaking"]},
             "scaled": dict(source=throughput_json, g0=math.exp(lg0), beta=beta,
                            gains={str(r["n"]): r["ratio_median"] for r in rows})}
    Path(out).write_text(json.dumps(bench, indent=1))
    print(f"gain g(N) = {math.exp(lg0):.3f} N^{beta:.3f} over {[(r['n'], round(r['ratio_median'], 3)) for r in rows]}; "
          f"law a {LAW['a']:.4g} -> {law['a']:.4g}, b {LAW['b']:.3f} -> {law['b']:.3f}; written {out}")
    return bench


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--profile", action="store_true")
    ap.add_argument("--callgrind", action="store_true")
    ap.add_argument("--throughput", action="store_true")
    ap.add_argument("--cases", default="p300,p3000,p7000,w300,w1000")
    ap.add_argument("--states", default="rest,liquefying")
    ap.add_argument("--ref", metavar="TREE", help="another tree (git archive of a commit): --throughput's baseline, "
                    "or the tree --profile / --callgrind run")
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--variant", action="append", default=[], help="engine setting over the loaded scene's "
                    "(apply_variant), repeatable")
    ap.add_argument("--ref-variant", action="append", default=[], help="--throughput: the same over TREE's scene")
    ap.add_argument("--env", action="append", default=[], metavar="NAME=VALUE", help="--throughput: an "
                    "environment variable of this tree's runs (e.g. LD_PRELOAD=...), repeatable")
    ap.add_argument("--ref-env", action="append", default=[], metavar="NAME=VALUE", help="the same for TREE's runs")
    ap.add_argument("--out", default="runs/bench/dem_step.json")
    ap.add_argument("--ab", choices=("sorted", "hugepages"), help="two scenes from the same bytes in one "
                    "process, stepped alternately (ab_child)")
    ap.add_argument("--scaled-law", nargs=2, metavar=("THROUGHPUT_JSON", "OUT"),
                    help="write the cost law scaled by a --throughput run's gains (for GEOMS_COST_LAW)")
    ap.add_argument("--child", help=argparse.SUPPRESS)
    ap.add_argument("--ab-child", help=argparse.SUPPRESS)
    a = ap.parse_args()
    if a.child:
        return child(a.child)
    if a.ab_child:
        return ab_child(a.ab_child)
    if a.scaled_law:
        return scaled_law(*a.scaled_law)
    cases, states = a.cases.split(","), a.states.split(",")
    res = dict(command=" ".join(sys.argv), date=time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
               load_start=os.getloadavg())
    if a.profile:
        res["profile"] = profile(cases, states, None if a.throughput else a.ref, a.variant)
    if a.callgrind:
        res["callgrind"] = callgrind(cases, states, None if a.throughput else a.ref, a.variant)
    if a.throughput:
        if not a.ref:
            ap.error("--throughput needs --ref TREE")
        res["throughput"] = []
        throughput(cases, states, a.ref, a.rounds, a.variant, a.ref_variant, res["throughput"],
                   lambda: Path(a.out).parent.mkdir(parents=True, exist_ok=True) or Path(a.out).write_text(json.dumps(res)),
                   a.env, a.ref_env)
    if a.ab:
        res["ab"] = ab(cases, a.ab, a.rounds)
    res["load_end"] = os.getloadavg()
    Path(a.out).parent.mkdir(parents=True, exist_ok=True)
    Path(a.out).write_text(json.dumps(res, indent=1))
    print("written", a.out)


if __name__ == "__main__":
    main()
