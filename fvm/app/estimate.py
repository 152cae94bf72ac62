"""``python -m fvm estimate CONFIG --cores K``: a run's predicted wall time, memory and DEM step
count on K cores, without doing its work.

The host does its own start-up as ``fvm run`` does (config, record, mesh, geostatic state, the
macro dt from the material's moduli, the checkpoint schedule), with the engine's ``CostModel``
(fvm.material.registry) standing in for its material where the engine has one (the DEM engine:
its cost law lives with it, e.g. ``rev_yade.cost``); the host's own step and a results row are
timed here. Engines without a cost model (elastic, P2PSand: in-process) are built and brought to
equilibrium for real, and their step (host and material together) is timed; the cores do not
change their time (one process).
"""
from __future__ import annotations

import resource
import tempfile
import time
from pathlib import Path

import numpy as np

from ..io.results import ResultsWriter
from ..material.protocol import diagnostics_of
from ..material.registry import available_engines, cost_model_of
from ..material.schema import ConfigError
from ..site.column import build_mesh, build_model, history_nodes, material_groups, prepare_motion
from ..spec import config as cfgmod
from . import checkpoint

# Model.solve_equilibrium checks every 10 steps; materials that start at their zones' geostatic
# stress (the DEM REVs are prepared at it) pass the first check: the DEM column runs here took 10
EQUILIBRIUM_STEPS_AT_REST = 10
HOST_STEPS = 30   # host steps timed (the material held, or the in-process material itself)
ROWS_TIMED = 20


def check_cores(cores) -> int:
    if isinstance(cores, bool) or not isinstance(cores, int) or cores < 1:
        raise ValueError(f"--cores = {cores!r}: must be a whole number >= 1")
    return cores


def run_duration(c, motion) -> float:
    """The shaking's end time, as ``fvm run`` takes it."""
    duration = c.duration if c.duration is not None else motion.duration
    if c.duration is not None and motion is not None:
        duration = min(c.duration, motion.duration)
    return duration


def scheduled_checkpoints(every: float, record_every: int, dt: float, n_steps: int) -> int:
    """Checkpoints with reload during shaking: at the first row at or after each multiple of every."""
    sched = checkpoint.Schedule(record_every, every, every)
    count = 0
    for k in range(record_every, n_steps + 1, record_every):
        if sched.due(k * dt):
            sched.advance(k * dt)
            count += 1
    return count


def estimate(config_path, cores: int, overrides=()) -> dict:
    """The prediction as a dict (what `format_estimate` prints)."""
    cores = check_cores(cores)
    c = cfgmod.load(config_path, overrides=overrides)
    motion = prepare_motion(c)
    duration = run_duration(c, motion)
    engine = available_engines()[c.engine]
    n_zones = build_mesh(c).n_zones
    groups, _ = material_groups(c, n_zones)
    cost = cost_model_of(engine, groups[0][1], n_zones, cores)
    if cost is not None and len(groups) > 1:
        cost.close()
        raise ConfigError(f"estimate: the layers need {len(groups)} materials (their [layer.material] tables differ in "
                          "more than the per-zone keys); the cost law predicts one REV pool: estimate each as its own "
                          "column (or make the layers differ only in relative_density / void_ratio)")
    t = time.perf_counter()
    model = build_model(c, material=cost)   # the host's start-up; dt from the (stand-in's) moduli
    build_s = time.perf_counter() - t
    dt = model.dt
    if cost is None:
        t = time.perf_counter()
        eq_steps = model.solve_equilibrium(c.equilibrium.ratio, c.equilibrium.max_steps)
        eq_measured = time.perf_counter() - t
        eq_how = "run here"
    else:
        eq_steps, eq_how = EQUILIBRIUM_STEPS_AT_REST, "assumed: the first check (REVs start at their geostatic stress)"
    model.run(np.inf, steps=1)   # warm (compilation)
    host_step = model.run(np.inf, steps=HOST_STEPS) / HOST_STEPS
    n_macro = int(np.ceil(duration / dt))   # shaking starts at t = 0 (equilibrium keeps the time)
    every = c.checkpoint_every or checkpoint.derive_every(model, c.checkpoint_minutes, c.output_interval)
    record_every = max(1, int(round(c.output_interval / dt)))
    rows = n_macro // record_every + 1
    n_ck = scheduled_checkpoints(every, record_every, dt, n_macro)
    row_s = _row_seconds(model, c)
    out = dict(config=str(config_path), engine=c.engine, cores=cores, dt=dt, duration=duration,
               macro_steps=n_macro, equilibrium_steps=int(eq_steps), equilibrium_how=eq_how,
               checkpoint_every=every, checkpoints=n_ck, record_every=record_every, rows=rows,
               host_seconds_per_step=host_step, row_seconds=row_s)
    if cost is None:
        per_step = host_step
        phases = dict(start_s=build_s, preparation_s=0.0, equilibrium_s=eq_measured,
                      shaking_s=n_macro * per_step + rows * row_s)
        rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
        out["shaking_cpu_s"] = phases["shaking_s"]
        out["cpu_s"] = phases["equilibrium_s"] + phases["shaking_s"]
        out.update(seconds_per_step=per_step, dem_steps=0, workers=0, memory_mb=dict(host=rss, total=rss),
                   notes=[f"{c.engine}: in-process, one core whatever --cores (step timed here: host and material)"])
    else:
        p = cost.predict(dt)
        per_step = p["seconds_per_step"] + host_step
        quiet = p["seconds_per_step_quiet"] + host_step
        phases = dict(start_s=p["start_s"], preparation_s=p["preparation_s"],
                      equilibrium_s=eq_steps * quiet,
                      shaking_s=n_macro * per_step + rows * row_s + n_ck * p["checkpoint_s"],
                      shaking_at_rest_s=n_macro * quiet + rows * row_s + n_ck * p["checkpoint_s"])
        phases["checkpoints_s"] = (n_ck + 2) * p["checkpoint_s"]   # start (reloaded), scheduled, final
        phases["start_s"] += p["checkpoint_s"]                       # the start checkpoint, before shaking
        cpu = p["cpu"]   # core-seconds of every process: what a batch system bills
        out["shaking_cpu_s"] = n_macro * (cpu["per_step"] + host_step) + n_ck * cpu["checkpoint"] + rows * row_s
        out["cpu_s"] = (cpu["start"] + cpu["preparation"] + eq_steps * (cpu["per_step_quiet"] + host_step)
                        + 2 * cpu["checkpoint"] + out["shaking_cpu_s"])
        mem = p["memory_mb"]
        host_mb = mem["host_base"] + mem["host"]
        out.update(seconds_per_step=per_step, engine_seconds_per_step=p["seconds_per_step"],
                   shaking_factor=p["shaking_factor"],
                   dem_steps_per_step=p["dem_steps_per_step"],
                   dem_steps=p["dem_steps_per_step"] * (n_macro + eq_steps), workers=p["workers"],
                   active_workers=p["active_workers"], revs_per_worker_max=p["revs_per_worker_max"],
                   checkpoint_seconds=p["checkpoint_s"], zones=p["zones"],
                   memory_mb=dict(worker=mem["worker"], host=host_mb, total=host_mb + p["active_workers"] * mem["worker"]),
                   notes=p["notes"])
        cost.close()
    phases["total_s"] = phases["start_s"] + phases["preparation_s"] + phases["equilibrium_s"] + phases["shaking_s"]
    out["phases"] = phases
    return out


def _row_seconds(model, c) -> float:
    """Seconds to record one results row (results.h5, flushed as a run flushes)."""
    with tempfile.TemporaryDirectory() as d:
        writer = ResultsWriter(Path(d) / "results.h5", model.mesh, history_nodes(model.mesh), c.text,
                               {"engine": c.engine})
        diag = diagnostics_of(model.material)
        t = time.perf_counter()
        for _ in range(ROWS_TIMED):
            writer.record(model, diag)
        writer.flush()
        seconds = (time.perf_counter() - t) / ROWS_TIMED
        writer.close()
    return seconds


def _hms(s: float) -> str:
    if s < 120:
        return f"{s:.1f} s"
    if s < 7200:
        return f"{s / 60:.1f} min"
    return f"{s / 3600:.1f} h"


def format_estimate(e: dict) -> str:
    ph = e["phases"]
    lines = [f"estimate: {e['config']} on {e['cores']} cores (engine {e['engine']})"]
    lines.append(f"  shaking: {e['macro_steps']} macro steps of {e['dt']:.3e} s to t = {e['duration']:g} s "
                 f"(the host's dt); equilibrium {e['equilibrium_steps']} steps ({e['equilibrium_how']})")
    if e.get("dem_steps"):
        lines.append(f"  DEM steps: {e['dem_steps_per_step']} per macro step ({len(e['zones'])} REVs), "
                     f"{e['dem_steps']:.3g} in all (shaking and equilibrium; preparation not counted)")
    lines.append(f"  checkpoints every {e['checkpoint_every']:g} s of simulated time: {e['checkpoints']} during "
                 f"shaking; results rows: {e['rows']}")
    per = f"{e['seconds_per_step'] * 1e3:.4g} ms per macro step"
    if "engine_seconds_per_step" in e:
        per += (f": REVs {e['engine_seconds_per_step'] * 1e3:.4g} ms, host {e['host_seconds_per_step'] * 1e3:.3g} ms; "
                f"a checkpoint {e['checkpoint_seconds']:.3g} s")
    lines.append("  predicted wall time:")
    lines.append(f"    start (workers, packings loaded, first checkpoint)  {_hms(ph['start_s'])}")
    lines.append(f"    preparation (packings not cached)                  {_hms(ph['preparation_s'])}")
    lines.append(f"    equilibrium                                        {_hms(ph['equilibrium_s'])}")
    lines.append(f"    shaking ({per})")
    lines.append(f"                                                       {_hms(ph['shaking_s'])}")
    if "shaking_at_rest_s" in ph:
        lines.append(f"      (REVs that flow cost x {e['shaking_factor']:.2f} per DEM step, as measured in a shaken column; "
                     f"REVs that stay quiet: {_hms(ph['shaking_at_rest_s'])})")
    lines.append(f"    total (figures and ParaView files after it not included) {_hms(ph['total_s'])}")
    lines.append(f"  CPU time, all processes: {_hms(e['cpu_s'])} ({e['cpu_s'] / 3600:.3g} core-hours)")
    m = e["memory_mb"]
    if "worker" in m:
        lines.append(f"  memory: {e['active_workers']} busy workers x {m['worker']:.0f} MB + host {m['host']:.0f} MB "
                     f"= {m['total'] / 1024:.2f} GB")
    else:
        lines.append(f"  memory: {m['total']:.0f} MB (this process, measured)")
    if e.get("zones"):
        lines.append("  zone  p' (kPa)  packing          n_sub  z     ms/macro step  preparation")
        for r in e["zones"]:
            lines.append(f"  {r['zone']:4d}  {r['p_Pa'] / 1e3:8.2f}  {r['source']:15s}  {r['n_sub']:5d}  "
                         f"{r['coordination']:.2f}  {r['macro_s'] * 1e3:13.3f}  {_hms(r['prep_s'])}")
    lines += [f"  note: {n}" for n in e.get("notes", [])]
    return "\n".join(lines)
