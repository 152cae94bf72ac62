"""A whole run from a validated config: build, equilibrate, shake, record, checkpoint, resume.

Output directory: config.toml (the config as run), results.h5 (see fvm.io.results),
checkpoint.npz (data, never a pickle), zones.xdmf, final.vtu, figures/*.png, timing.json, and with
``[output] snapshots`` snapshots/ (fvm.app.snapshots). A
checkpoint is written when shaking starts and on the schedule (fvm.app.checkpoint); a material
that loses state it can rebuild (rule 10: a dead DEM worker) sends the run back to the last one
(``[run] max_rewinds``).
"""
from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

from ..core.model import Model
from ..io.paraview import write_paraview
from ..io.report import describe_timing
from ..io.results import ResultsWriter, n_rows
from ..material.protocol import MaterialLost, diagnostics_of, provenance_of, timing_of
from ..material.registry import available_engines, serve_worker
from ..site.column import (attach_base_motion, build_model, describe_flow, describe_motion, describe_record,
                           history_nodes, prepare_motion)
from ..spec import config as cfgmod
from . import checkpoint
from .progress import CostMeter, Progress, wall_breakdown
from .snapshots import SnapshotTaker, check_capabilities

DT_REFRESH_STEPS = 100   # the moduli of nonlinear engines change: dt recomputed every so many steps


class RunStopped(RuntimeError):
    """The run stopped on a signal after writing a safety checkpoint."""


def run(config_path, out_dir, resume: bool = False, overrides=(), figures: bool = True) -> Path:
    """Run ``config_path`` (a TOML file, or a validated ``RunConfig``: ``overrides`` then unused) into
    ``out_dir`` (``overrides``: ``"table.key=value"`` strings), or
    continue the run in ``out_dir`` from its checkpoint (``resume``). SIGTERM / SIGUSR1 are caught
    from the start: one that comes before shaking (packing preparation, equilibrium) stops the run
    at its first checkpoint, one during shaking at the end of the current step (exit code 4).
    ``figures``: draw figures/ at the end (``python -m fvm plot DIR`` draws them later)."""
    with checkpoint.SafetySignals() as signals:
        return _run(config_path, out_dir, resume, overrides, signals, figures)


def _run(config_path, out_dir, resume, overrides, signals, figures=True) -> Path:
    out = Path(out_dir)
    results_path, checkpoint_path = out / "results.h5", out / checkpoint.NAME
    if resume:
        checkpoint.find(out)   # there, of this version (an old pickled one is refused unopened)
        c = cfgmod.load(out / "config.toml", base_dir=results_attr(results_path, "config_dir"))
    elif isinstance(config_path, cfgmod.RunConfig):   # already read (fvm.run with a dict: fvm.app.api)
        c = config_path
    else:
        c = cfgmod.load(config_path, overrides=overrides)
    motion = prepare_motion(c)  # errors in the record surface before any work
    if not resume:   # what the record resolved to, and what the config's reader questions
        lines, warnings = describe_record(c, motion)
        print("\n".join(lines + [f"warning: {w}" for w in (*c.warnings, *warnings)]), file=sys.stderr)
    out.mkdir(parents=True, exist_ok=True)
    if not resume:
        (out / "config.toml").write_text(c.text)
    model = build_model(c)
    try:
        check_capabilities(model.material, c.output, c.engine)
    except BaseException:
        model.material.close()
        raise
    snaps = SnapshotTaker(out, c.output, model.material) if c.output.snapshots else None
    nodes = history_nodes(model.mesh)
    if resume:
        try:
            state = checkpoint.load(checkpoint_path, model)
        except BaseException:   # refused (or failed): release the workers, as a failed run does
            model.material.close()
            raise
        writer = ResultsWriter.reopen(results_path, nodes)
        writer.truncate(state["rows"])
        schedule = state["schedule"]
        print(f"resumed at t = {model.time:.4f} s, step {model.n_steps}", file=sys.stderr)
        if not state["exact"]:
            print("  (from a safety checkpoint, written without reloading the material: the continued run "
                  "matches an unbroken one within the engine's reload round-off, not bit for bit)", file=sys.stderr)
    else:
        ratio = c.equilibrium.ratio
        prog = Progress("equilibrium", 1.0, unit="(log ratio)")
        steps = model.solve_equilibrium(ratio, c.equilibrium.max_steps, progress=lambda k, r: prog(
            min(1.0, np.log(r) / np.log(ratio)) if r < 1 else 0.0, f"ratio {r:.2e}"))
        print(f"equilibrium after {steps} steps (unbalanced-force ratio < {ratio})", file=sys.stderr)
        every = c.checkpoint_every or checkpoint.derive_every(model, c.checkpoint_minutes, c.output_interval)
        schedule = checkpoint.Schedule(max(1, int(round(c.output_interval / model.dt))), every, model.time + every)
        origin = provenance_of(model.material)   # e.g. each DEM zone's packing (key, e, coordination)
        writer = ResultsWriter(results_path, model.mesh, nodes, c.text, {"engine": c.engine},
                               attrs={"config_dir": str(c.base_dir.resolve()),
                                      "checkpoint_every": every, "record_every_steps": schedule.record_every,
                                      "motion": describe_motion(motion),
                                      "record_time_offset": 0.0 if motion is None else motion.meta.get("window", (0.0,))[0],
                                      **({"layers": describe_layers(c)} if c.layers else {}),
                                      **({"provenance": json.dumps(origin)} if origin else {})})
        if motion is not None:
            writer.write_input(motion.time, motion.acc)
        if c.output.microstructure:   # the energy budget counts from the first row
            model.material.enable_microstructure()
        writer.record(model, diagnostics_of(model.material))
    if motion is not None:
        attach_base_motion(model, motion, c, resumed=resume)
    rewind = checkpoint.Rewinds(checkpoint_path, writer, c.max_rewinds,
                                json.loads(results_attr(results_path, "rewinds") or "[]"))
    lost = None
    if not resume:   # the first point a rewind (or resume) can return to; reloaded like every scheduled one
        writer.flush()
        try:
            checkpoint.save(checkpoint_path, model, n_rows(results_path), schedule, reload=True)
        except MaterialLost as exc:   # lost while reloading it: the file is written, the loop rewinds to it
            lost = exc
    if signals.requested:   # came before shaking: the checkpoint just written (or resumed from) is exact
        writer.close()
        model.material.close()
        raise RunStopped(f"{signals.requested} before shaking, at t = {model.time:.4f} s: checkpoint written; "
                         f"`python -m fvm resume {out}` continues")
    duration = c.duration if c.duration is not None else motion.duration
    if c.duration is not None and motion is not None:
        duration = min(c.duration, motion.duration)
    if motion is not None:   # the applied PGA and the ramps at each end (fvm.site.column.prepare_motion)
        print(f"motion: {describe_motion(motion)}", file=sys.stderr)
    print(describe_run(model, duration, schedule, c), file=sys.stderr, flush=True)
    prog = Progress("shaking", duration)
    meter = CostMeter(int(np.ceil((duration - model.time) / model.dt)))
    timing0 = timing_of(model.material)
    callbacks = [lambda m: meter.tick()] + ([snaps] if snaps else [])

    def record(model):   # a row every record_every steps; a checkpoint (and reload) when one is due
        if model.n_steps % schedule.record_every:
            return
        writer.record(model, diagnostics_of(model.material))
        prog(model.time)
        if schedule.due(model.time):
            schedule.advance(model.time)
            writer.flush()
            checkpoint.save(checkpoint_path, model, n_rows(results_path), schedule, reload=True)

    def stop_on_signal(model):
        if signals.requested:
            writer.flush()
            checkpoint.save(checkpoint_path, model, n_rows(results_path), schedule, reload=False)
            raise RunStopped(f"{signals.requested} at t = {model.time:.4f} s: safety checkpoint written "
                             f"(resume matches an unbroken run within the engine's reload round-off); "
                             f"`python -m fvm resume {out}` continues")
    try:
        while True:
            try:
                if lost is not None:   # the material lost state (rule 10): back to the last checkpoint
                    schedule = rewind(model, lost)
                if snaps:
                    snaps.back_to(model.time)
                    snaps(model)
                model.run(duration, *callbacks, record, stop_on_signal, dt_refresh=DT_REFRESH_STEPS)
                break
            except MaterialLost as exc:
                lost = exc
    except BaseException:   # stopped or failed: release the workers (MPI ranks wait for the host)
        model.material.close()
        raise
    finally:  # an engine failure (e.g. a dead DEM worker) keeps every row recorded so far
        writer.close()
    checkpoint.save(checkpoint_path, model, n_rows(results_path), schedule, reload=False)
    if snaps:
        snaps.finish(model)
    breakdown = {**meter.summary(), **wall_breakdown(meter.wall(), timing0, timing_of(model.material))}
    (out / "timing.json").write_text(json.dumps(breakdown, indent=1))
    print(f"shaking: {model.n_steps} steps of {model.dt:.3e} s in {describe_timing(breakdown)} wall", file=sys.stderr)
    model.material.close()
    write_paraview(results_path, out)
    if figures:   # (fvm.run(..., figures=False) in a parametric loop: `fvm plot DIR` draws them later)
        from ..io.plots import plot_run
        plot_run(results_path, out / "figures")
    return out


def serve_if_worker(config_path, out_dir, resume: bool = False, overrides=()) -> bool:
    """True after this process served as one of the engine's workers (e.g. an MPI rank above 0 of
    ``mpiexec -n N python -m fvm run``), False on the host. A worker first makes the host's checks
    (config, record, checkpoint on resume) so that an input error stops every rank alike."""
    out = Path(out_dir)
    if resume:
        checkpoint.find(out)
        c = cfgmod.load(out / "config.toml", base_dir=results_attr(out / "results.h5", "config_dir"))
    else:
        c = cfgmod.load(config_path, overrides=overrides)
    prepare_motion(c)
    return serve_worker(available_engines()[c.engine], c.material)


def describe_run(model: Model, duration: float, schedule: checkpoint.Schedule, c: cfgmod.RunConfig) -> str:
    """What the shaking will do: macro steps, DEM sub-steps (DEM engines), checkpoint schedule."""
    n = int(np.ceil((duration - model.time) / model.dt))
    line = f"shaking: {n} macro steps of {model.dt:.3e} s to t = {duration:g} s"
    diag = diagnostics_of(model.material) or {}
    if "n_sub" in diag:
        dem_steps = int(np.sum(diag["n_sub"])) * n
        line += (f"; {len(diag['n_sub'])} REVs x {int(np.mean(diag['n_sub']))} DEM steps/macro step = "
                 f"{dem_steps:.3g} DEM steps")
    source = "[run] checkpoint_every" if c.checkpoint_every else (
        f"derived from checkpoint_minutes = {c.checkpoint_minutes:g} at the nominal "
        f"{checkpoint.nominal_step_seconds(model) * 1e3:.3g} ms/step; set [run] checkpoint_every = "
        f"{schedule.every:g} to fix it")
    flow = describe_flow(model)
    line += "" if flow is None else f"\n{flow}"
    return line + f"\ncheckpoints every {schedule.every:g} s of simulated time ({source})"


def describe_layers(c) -> str:
    """The [[layer]] tables as JSON (results.h5 attribute ``layers``): name, top and bottom depth (m),
    zones, density, K0 and material keys of each, top down."""
    rows, top = [], 0.0
    for la in c.layers:
        rows.append(dict(name=la.name, top=top, bottom=top + la.thickness, zones=la.zones, density=la.density,
                         k0=la.k0, material=la.material))
        top += la.thickness
    return json.dumps(rows, default=str)


def results_attr(path, name):
    import h5py
    with h5py.File(path, "r") as f:
        return f.attrs.get(name)
