"""A whole run from a validated config: build, equilibrate, shake, record, checkpoint, resume.

Output directory: config.toml (copy), results.h5 (see fvm.results), checkpoint.pkl, zones.xdmf,
final.vtu, figures/*.png, log.txt.
"""
from __future__ import annotations

import json
import os
import pickle
import shutil
import sys
import time as _time
from pathlib import Path

import numpy as np

from . import config as cfgmod
from .boundary import (CompliantBase, Fixed, PrescribedAcceleration, PrescribedVelocity, Pressure, Tied,
                       column_levels)
from .damping import LocalDamping, RayleighDamping
from .engines import available_engines
from .hydro import Undrained, geostatic
from .mesh import box, column, read_mesh
from .motion import G_STANDARD, read_motion
from .results import ResultsWriter, n_rows, write_paraview
from .solver import Model


DT_REFRESH_STEPS = 100


def build_mesh(c: cfgmod.RunConfig):
    m = c.mesh
    if m["kind"] == "column":
        return column(m["zones"], tuple(m["zone_size"]))
    if m["kind"] == "box":
        return box(*m["counts"], size=tuple(m["size"]))
    return read_mesh(m["file"])


def prepare_motion(c: cfgmod.RunConfig):
    """The input motion as configured (window, scaling, baseline), or None."""
    if c.motion is None:
        return None
    mo = c.motion
    motion = read_motion(mo["file"], units=mo["units"])
    if mo["window"] is not None:
        motion = motion.window(*mo["window"], taper=0.05)
    elif mo["strongest"] is not None:
        motion = motion.strongest_window(mo["strongest"], taper=0.05)
    if mo["pga"] is not None:
        motion = motion.scaled_to_pga(mo["pga"] * G_STANDARD)
    if mo["baseline"]:
        motion = motion.baseline_corrected()
    return motion


def history_nodes(mesh) -> np.ndarray:
    """One node per elevation on the vertical line closest to the plan centre, bottom to top."""
    xy = mesh.nodes[:, :2]
    centre = xy.mean(0)
    line = np.isclose(np.linalg.norm(xy - xy[np.argmin(np.linalg.norm(xy - centre, axis=1))], axis=1), 0)
    ids = np.nonzero(line)[0]
    return ids[np.argsort(mesh.nodes[ids, 2])]


def build_model(c: cfgmod.RunConfig) -> Model:
    mesh = build_mesh(c)
    material = available_engines()[c.engine].build(c.material, mesh.n_zones)
    hydro = None
    if c.water is not None:
        hydro = Undrained(c.water["biot_modulus"], c.water["biot_coefficient"])
    damping = {"rayleigh": lambda: RayleighDamping(c.damping["ratio"], c.damping["frequency"]),
               "local": lambda: LocalDamping(c.damping["coefficient"]), "none": lambda: None}[c.damping["kind"]]()
    model = Model(mesh, material, c.soil["density"], hydro=hydro, damping=damping, safety_factor=c.safety_factor)
    lateral = c.boundary["lateral"]
    if lateral == "tied":
        model.add(Tied(column_levels(mesh)))
    elif lateral == "fixed":
        for axis in "xy":
            nodes = np.concatenate([mesh.node_sets[f"{axis}min"], mesh.node_sets[f"{axis}max"]])
            model.add(Fixed(nodes, (axis,)))
    # initial state
    z = mesh.zone_centroids()[:, 2]
    surface = float(mesh.nodes[:, 2].max())
    water_table = None if c.water is None else (surface if c.water["table"] is None else c.water["table"])
    alpha = 1.0 if c.water is None else c.water["biot_coefficient"]

    def geostatic_at(elevation):
        return geostatic(elevation, surface, c.soil["density"], c.soil["k0"], water_table=water_table,
                         water_density=1000.0 if c.water is None else c.water["density"], biot_coefficient=alpha)

    stress, pore = geostatic_at(z)
    if lateral == "pressure":  # constant lateral total stress sigma'_h + alpha p at each face's depth
        for axis in "xy":
            for side in ("min", "max"):
                faces = mesh.face_sets[f"{axis}{side}"]
                sv, p = geostatic_at(mesh.nodes[faces, 2].mean(1))
                model.add(Pressure(faces, -sv[:, 0, 0] + alpha * p))
    model.initialize(stress, pore, depth=surface - z, elevation=z)
    model.add(Fixed(base_nodes(mesh)))
    return model


def base_nodes(mesh) -> np.ndarray:
    """Nodes of the base: the ``zmin`` set of structured meshes, else the lowest nodes."""
    if "zmin" in mesh.node_sets:
        return mesh.node_sets["zmin"]
    return np.nonzero(np.isclose(mesh.nodes[:, 2], mesh.nodes[:, 2].min()))[0]


def attach_base_motion(model: Model, motion, c: cfgmod.RunConfig, resumed: bool = False):
    """Replace the fixed base by the configured base condition carrying ``motion``
    (on resume the checkpoint already holds the base reactions and fixities)."""
    mesh = model.mesh
    base = base_nodes(mesh)
    if c.boundary["base"] == "rigid":
        if c.motion["apply"] == "acceleration":
            model.add(PrescribedAcceleration(base, c.motion["direction"], motion.history("acceleration")))
        else:
            model.add(PrescribedVelocity(base, c.motion["direction"], motion.history("velocity")))
        return
    # compliant: keep the static reactions as forces, free the base, add dashpots + outcrop stress
    if not resumed:
        reaction = -(model.internal_force + model.mass[:, None] * model.gravity + model.external_force)
        model.external_force[base] += reaction[base]
        model.fixed[base] = False
    b = c.boundary
    model.add(CompliantBase(mesh.face_sets["zmin"], b["rock_density"], b["rock_vp"], b["rock_vs"],
                            c.motion["direction"], motion.history("velocity")))


class Progress:
    """Progress line with ETA on stderr, at most every few seconds."""

    def __init__(self, label, total, unit="s", every=3.0):
        self.label, self.total, self.unit, self.every = label, total, unit, every
        self.start = self.last = _time.monotonic()

    def __call__(self, done, extra=""):
        now = _time.monotonic()
        if now - self.last < self.every and done < self.total:
            return
        self.last = now
        elapsed = now - self.start
        frac = min(1.0, done / self.total) if self.total else 1.0
        eta = elapsed * (1 - frac) / frac if frac > 0 else float("nan")
        print(f"[{self.label}] {frac:6.1%} {done:.4g}/{self.total:.4g} {self.unit}  elapsed {elapsed:6.1f} s"
              f"  ETA {eta:6.1f} s {extra}", file=sys.stderr, flush=True)


def _diagnostics(material):
    fn = getattr(material, "diagnostics", None)
    return fn() if fn is not None else None


def run(config_path, out_dir, resume: bool = False) -> Path:
    out = Path(out_dir)
    if resume:
        config_path = out / "config.toml"
    c = cfgmod.load(config_path)
    motion = prepare_motion(c)  # errors in the record surface before any work
    out.mkdir(parents=True, exist_ok=True)
    if not resume:
        shutil.copyfile(config_path, out / "config.toml")
    model = build_model(c)
    results_path, checkpoint_path = out / "results.h5", out / "checkpoint.pkl"
    nodes = history_nodes(model.mesh)
    if resume:
        if not checkpoint_path.is_file():
            raise FileNotFoundError(f"resume: no checkpoint in {out}")
        writer = ResultsWriter.reopen(results_path, nodes)
        state = load_checkpoint(checkpoint_path, model)
        writer.truncate(state["rows"])
        print(f"resumed at t = {model.time:.4f} s, step {model.n_steps}", file=sys.stderr)
    else:
        ratio = c.equilibrium["ratio"]
        prog = Progress("equilibrium", 1.0, unit="(log ratio)")
        clock = [(0, _time.perf_counter())]

        def progress(k, r):
            clock.append((k, _time.perf_counter()))
            prog(min(1.0, np.log(r) / np.log(ratio)) if r < 1 else 0.0, f"ratio {r:.2e}")

        steps = model.solve_equilibrium(ratio, c.equilibrium["max_steps"], progress=progress)
        (k0, t0), (k1, t1) = clock[-2], clock[-1]  # the last interval: past compilation and start-up
        seconds_per_step = (t1 - t0) / max(1, k1 - k0)
        if len(clock) < 3:
            print("(cost estimate below is an upper bound: it includes start-up)", file=sys.stderr)
        print(f"equilibrium after {steps} steps (unbalanced-force ratio < {ratio})", file=sys.stderr)
        writer = ResultsWriter(results_path, model.mesh, nodes, c.text, {"engine": c.engine})
        if motion is not None:
            writer.write_input(motion.time, motion.acc)
        writer.record(model, _diagnostics(model.material))
    if motion is not None:
        attach_base_motion(model, motion, c, resumed=resume)
    duration = c.duration if c.duration is not None else motion.duration
    if c.duration is not None and motion is not None:
        duration = min(c.duration, motion.duration)
    every = max(1, int(round(c.output_interval / model.dt)))
    if not resume:
        print(cost_estimate(model, duration, seconds_per_step), file=sys.stderr, flush=True)
    prog = Progress("shaking", duration)
    last_checkpoint = _time.monotonic()
    timing0 = _timing(model.material)
    start = _time.perf_counter()
    try:
        while model.time < duration - 0.5 * model.dt:
            model.step()
            if model.n_steps % DT_REFRESH_STEPS == 0:
                model.update_time_step()  # moduli change in nonlinear engines
            if model.n_steps % every == 0:
                writer.record(model, _diagnostics(model.material))
                prog(model.time)
                if _time.monotonic() - last_checkpoint > 60 * c.checkpoint_minutes:
                    writer.flush()
                    save_checkpoint(checkpoint_path, model, n_rows(results_path))
                    last_checkpoint = _time.monotonic()
    finally:  # an engine failure (e.g. a dead DEM worker) keeps every row recorded so far
        writer.close()
    save_checkpoint(checkpoint_path, model, n_rows(results_path))
    wall = _time.perf_counter() - start
    breakdown = wall_breakdown(wall, timing0, _timing(model.material))
    (out / "timing.json").write_text(json.dumps(breakdown, indent=1))
    print(f"shaking: {model.n_steps} steps of {model.dt:.3e} s in {describe_timing(breakdown)} wall", file=sys.stderr)
    model.material.close()
    write_paraview(results_path, out)
    from .plots import plot_run
    plot_run(results_path, out / "figures")
    return out


def _timing(material):
    fn = getattr(material, "timing", None)
    return fn() if fn is not None else None


def wall_breakdown(wall: float, before: dict | None, after: dict | None) -> dict:
    """Shaking wall time (s) split into the material's step calls and the rest (host: FVM, output,
    checkpoints), with each worker's busy share, from two `timing()` snapshots of the material."""
    out = {"shaking_s": wall}
    if before is None or after is None:
        return out
    material = after["step_wall"] - before["step_wall"]
    busy = np.asarray(after["worker_busy"]) - np.asarray(before["worker_busy"])
    share = busy / material if material > 0 else busy * 0
    out.update(material_s=material, host_s=wall - material, worker_busy_s=busy.tolist(), worker_share=share.tolist())
    return out


def describe_timing(t: dict) -> str:
    """A `wall_breakdown` (timing.json) in words: '237.4 s (material 236.6 s, workers busy 98%/90%)'."""
    if "shaking_s" not in t:
        return ""
    text = f"{t['shaking_s']:.1f} s"
    if "material_s" in t:
        busy = "/".join(f"{x:.0%}" for x in t["worker_share"])
        text += f" (material {t['material_s']:.1f} s, workers busy {busy})"
    return text


def cost_estimate(model: Model, duration: float, seconds_per_step: float) -> str:
    """One line: macro steps x measured cost per step (from equilibrium), and for DEM engines the
    REVs x DEM sub-steps behind it."""
    n = int(np.ceil((duration - model.time) / model.dt))
    line = (f"cost estimate: {n} macro steps of {model.dt:.3e} s x {seconds_per_step * 1e3:.3g} ms/step "
            f"(measured) = {n * seconds_per_step / 60:.1f} min")
    diag = _diagnostics(model.material) or {}
    if "n_sub" in diag:
        dem_steps = int(np.sum(diag["n_sub"])) * n
        line += f"; {len(diag['n_sub'])} REVs x {int(np.mean(diag['n_sub']))} DEM steps/macro step = {dem_steps:.3g} DEM steps"
    return line


def save_checkpoint(path, model: Model, rows: int):
    """Write the model's state; the material then continues from that very state (restored), so a
    resumed run is bit-identical to an unbroken one even for engines whose live state is not (a DEM
    scene reloaded from bytes differs from the live one by round-off, which chaos amplifies)."""
    state = {"rows": rows, "time": model.time, "n_steps": model.n_steps, "dt": model.dt,
             "x": model.x, "u": model.u, "v": model.v, "v_previous": model._v_previous,
             "acceleration": model.acceleration, "strain": model.strain, "tet_stress": model.tet_stress,
             "effective_stress": model.effective_stress, "internal_force": model.internal_force,
             "external_force": model.external_force, "fixed": model.fixed,
             "pore_pressure": None if model.hydro is None else model.hydro.pore_pressure,
             "material": model.material.state()}
    tmp = Path(str(path) + ".tmp")
    with open(tmp, "wb") as f:
        pickle.dump(state, f, protocol=pickle.HIGHEST_PROTOCOL)
    os.replace(tmp, path)
    model.material.restore(state["material"])


def load_checkpoint(path, model: Model) -> dict:
    with open(path, "rb") as f:
        state = pickle.load(f)
    for key in ("time", "n_steps", "dt"):
        setattr(model, key, state[key])
    for key in ("x", "u", "v", "acceleration", "strain", "tet_stress", "effective_stress", "internal_force",
                "external_force", "fixed"):
        setattr(model, key, np.array(state[key], copy=True))
    model._v_previous = np.array(state["v_previous"], copy=True)
    if model.hydro is not None:
        model.hydro.pore_pressure = np.array(state["pore_pressure"], copy=True)
    model.material.restore(state["material"])
    return state
