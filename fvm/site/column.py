"""The column builder: a validated config (``fvm.app.config.RunConfig``) made into a
:class:`~fvm.core.model.Model` at geostatic rest, its base motion, and the recorded nodes."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from ..core.boundary import (CompliantBase, Fixed, PrescribedAcceleration, PrescribedVelocity, Pressure, Tied,
                             column_levels)
from ..core.damping import LocalDamping, RayleighDamping
from ..core.flow import GAMMA_G, Drained, Flow, Inflow, SubstepError
from ..core.hydro import WATER_DENSITY, Undrained, geostatic
from ..core.mesh import box, column, read_mesh
from ..core.model import Model
from ..material.registry import available_engines
from ..material.schema import ZONE_SIZE, ConfigError
from .motion import G_STANDARD, read_motion


def build_mesh(c):
    m = c.mesh
    if m.kind == "column":
        return column(m.zones, tuple(m.zone_size))
    if m.kind == "box":
        return box(*m.counts, size=tuple(m.size))
    mesh = read_mesh(m.file)
    size = np.cbrt(mesh.zone_volumes())
    low, high = ZONE_SIZE
    if size.min() < low or size.max() > high:
        raise ConfigError(f"[mesh] file = {m.file!r}: zone sizes (cube root of volume) "
                          f"{size.min():.3g}..{size.max():.3g} m, outside the plausible range "
                          f"[{low:g}, {high:g}] m (is the mesh in metres?)")
    return mesh


def prepare_motion(c):
    """The input motion as configured, or None: the window (cosine ramps of ``taper`` s at its ends:
    inside an explicit ``window``, outside a ``strongest`` window, which is kept whole; on the whole
    record at an end that is not at rest or is quiet over the ramp, never over a pulse near an end at
    rest: ``GroundMotion.end_ramps``), then the baseline correction (its correction ramped over
    ``taper`` s at both ends, so that it keeps them at the record's acceleration), then the scaling,
    so that the applied motion's peak is the configured ``pga``."""
    if c.motion is None:
        return None
    mo = c.motion
    motion = read_motion(mo.file, units=mo.units)
    if mo.window is not None:
        motion = motion.window(*mo.window, taper=mo.taper)
    elif mo.strongest is not None:
        motion = motion.strongest_window(mo.strongest, taper=mo.taper)
    else:
        motion = motion.window(0.0, motion.duration, taper=mo.taper, ramp=motion.end_ramps(mo.taper))
    if mo.baseline:
        motion = motion.baseline_corrected(taper=motion.meta["taper"])
    if mo.pga is not None:
        motion = motion.scaled_to_pga(mo.pga * G_STANDARD)
    return motion


def describe_motion(motion) -> str:
    """One line naming the applied record: station and component, file, window, the ramp at each
    end, the applied PGA (g and m/s^2)."""
    if motion is None:
        return "none"
    text = f"{motion.name} ({Path(motion.source).name})"
    if "window" in motion.meta:
        t0, t1 = motion.meta["window"]
        ramps = motion.meta.get("ramps", (motion.meta["taper"],) * 2)
        where = [f"{r:g} s at the {end}" if r > 0 else f"none at the {end} (the record {end}s at rest)"
                 for r, end in zip(ramps, ("start", "end"))]
        text += f", record {t0:.3f}-{t1:.3f} s, taper: {', '.join(where)}"
    return text + f", PGA {motion.pga / G_STANDARD:.4g} g = {motion.pga:.4g} m/s2"


def history_nodes(mesh) -> np.ndarray:
    """One node per elevation on the vertical line closest to the plan centre, bottom to top."""
    xy = mesh.nodes[:, :2]
    centre = xy.mean(0)
    line = np.isclose(np.linalg.norm(xy - xy[np.argmin(np.linalg.norm(xy - centre, axis=1))], axis=1), 0)
    ids = np.nonzero(line)[0]
    return ids[np.argsort(mesh.nodes[ids, 2])]


def build_damping(d):
    """The host damping of a ``DampingConfig``, or None."""
    if d.kind == "rayleigh":
        return RayleighDamping(d.ratio, d.frequency)
    return LocalDamping(d.coefficient) if d.kind == "local" else None


def build_model(c, material=None) -> Model:
    """Mesh, material, water, damping, lateral boundaries and the geostatic initial state; the
    base is fixed (``attach_base_motion`` replaces it after equilibrium). ``material``: a stand-in
    for the engine's (its ``CostModel``, fvm.material.registry: the estimate), else the engine builds it."""
    mesh = build_mesh(c)
    engine = available_engines()[c.engine]
    if material is None:
        material = engine.build(c.material, mesh.n_zones)
    w = c.water
    hydro = None if w is None else build_hydro(w, mesh)
    model = Model(mesh, material, c.soil.density, hydro=hydro, damping=build_damping(c.damping),
                  safety_factor=c.safety_factor)
    lateral = c.boundary.lateral
    if lateral == "tied":
        model.add(Tied(column_levels(mesh)))
    elif lateral == "fixed":
        for axis in "xy":
            nodes = np.concatenate([mesh.node_sets[f"{axis}min"], mesh.node_sets[f"{axis}max"]])
            model.add(Fixed(nodes, (axis,)))
    # initial state
    z = mesh.zone_centroids()[:, 2]
    surface = float(mesh.nodes[:, 2].max())
    water_table = None if w is None else (surface if w.table is None else w.table)
    alpha = 1.0 if w is None else w.biot_coefficient

    def geostatic_at(elevation):
        return geostatic(elevation, surface, c.soil.density, c.soil.k0, water_table=water_table,
                         water_density=WATER_DENSITY if w is None else w.density, biot_coefficient=alpha)

    stress, pore = geostatic_at(z)
    if lateral == "pressure":  # constant lateral total stress sigma'_h + alpha p at each face's depth
        for axis in "xy":
            for side in ("min", "max"):
                faces = mesh.face_sets[f"{axis}{side}"]
                sv, p = geostatic_at(mesh.nodes[faces, 2].mean(1))
                model.add(Pressure(faces, -sv[:, 0, 0] + alpha * p))
    model.initialize(stress, pore, depth=surface - z, elevation=z, **engine.zone_data(c.material, mesh.n_zones))
    model.add(Fixed(base_nodes(mesh)))
    if isinstance(hydro, Flow):
        add_flow_boundaries(model, w, water_table)
    return model


def build_hydro(w, mesh):
    """The pore-pressure model of a ``WaterConfig``: :class:`Undrained`, or :class:`Flow` (drainage = "flow")."""
    if w.drainage != "flow":
        return Undrained(w.biot_modulus, w.biot_coefficient)
    k = np.asarray(w.permeability, float)
    if k.ndim and len(k) != mesh.n_zones:
        raise ConfigError(f"[water] permeability: {len(k)} values for a mesh of {mesh.n_zones} zones")
    surface = float(mesh.nodes[:, 2].max())
    if w.table is not None and w.table < surface - 1e-9:
        raise ConfigError(f"[water] table = {w.table:g}: drainage = \"flow\" needs the water table at or above "
                          f"the surface ({surface:g} m): zones are saturated (no unsaturated flow)")
    return Flow(mesh, w.biot_modulus, w.biot_coefficient, k, w.anisotropy, w.density)


def add_flow_boundaries(model, w, water_table):
    """Drained faces at the water table's hydrostatic pressure rho_w GAMMA_G (table - z_face), prescribed
    inflows; an explicit-scheme flow also checks its fluid sub-steps (ConfigError above the limit)."""
    sets = model.mesh.face_sets
    for name in (*w.drained, *w.inflow):
        if name not in sets:
            raise ConfigError(f"[water] face set {name!r}: not in this mesh (known: {', '.join(sorted(sets)) or 'none'})")
    for name in w.drained:
        faces = sets[name]
        z_face = model.x[faces, 2].mean(1)
        model.add(Drained(faces, w.density * GAMMA_G * np.maximum(water_table - z_face, 0.0)))
    for name, flux in w.inflow.items():
        model.add(Inflow(sets[name], flux))
    if model.hydro.scheme == "explicit":
        try:
            model.hydro.substeps(model.dt)
        except SubstepError as exc:
            raise ConfigError(f"[water] permeability = {_short(w.permeability)} m/s: {exc}") from None


def describe_flow(model) -> str | None:
    """The start-up line of a flowing run: mechanical dt against the diffusion limit, the fluid scheme."""
    hydro = model.hydro
    if not isinstance(hydro, Flow):
        return None
    limit = hydro.diffusion_limit()
    if not np.isfinite(limit):
        return f"flow: no flow (k = 0 everywhere): mechanical dt {model.dt:.3e} s, the undrained update only"
    head = f"flow: mechanical dt {model.dt:.3e} s / diffusion limit {limit:.3e} s = {model.dt / limit:.3g}: "
    if hydro.scheme == "explicit":
        return head + f"{hydro.substeps(model.dt)} explicit fluid sub-step(s) per step (limit {hydro.max_substeps})"
    return head + "one implicit (backward-Euler) fluid step per mechanical step, the undrained increment inside"


def _short(k):
    return f"{k:g}" if np.isscalar(k) else f"[{min(k):g} .. {max(k):g}]"


def base_nodes(mesh) -> np.ndarray:
    """Nodes of the base: the ``zmin`` set of structured meshes, else the lowest nodes."""
    if "zmin" in mesh.node_sets:
        return mesh.node_sets["zmin"]
    return np.nonzero(np.isclose(mesh.nodes[:, 2], mesh.nodes[:, 2].min()))[0]


def attach_base_motion(model: Model, motion, c, resumed: bool = False):
    """Replace the fixed base by the configured base condition carrying ``motion``
    (on resume the checkpoint already holds the base reactions and fixities)."""
    mesh = model.mesh
    base = base_nodes(mesh)
    if c.boundary.base == "rigid":
        if c.motion.apply == "acceleration":
            model.add(PrescribedAcceleration(base, c.motion.direction, motion.history("acceleration")))
        else:
            model.add(PrescribedVelocity(base, c.motion.direction, motion.history("velocity")))
        return
    # compliant: keep the static reactions as forces, free the base, add dashpots + outcrop stress
    if not resumed:
        reaction = -(model.internal_force + model.mass[:, None] * model.gravity + model.external_force)
        model.external_force[base] += reaction[base]
        model.fixed[base] = False
    b = c.boundary
    model.add(CompliantBase(mesh.face_sets["zmin"], b.rock_density, b.rock_vp, b.rock_vs,
                            c.motion.direction, motion.history("velocity")))
