"""The column builder: a run's spec (:class:`fvm.spec.sections.RunConfig`, validated) made into a
:class:`~fvm.core.model.Model` at geostatic rest, its base motion, and the recorded nodes."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from ..core.boundary import (CompliantBase, Fixed, PrescribedAcceleration, PrescribedVelocity, Pressure, Reactions,
                             Tied, column_levels)
from ..core.damping import LocalDamping, RayleighDamping
from ..core.flow import GAMMA_G, Drained, Flow, Inflow, SubstepError
from ..core.hydro import WATER_DENSITY, Undrained, geostatic
from ..core.mesh import box, column, read_mesh, stacked_column
from ..core.model import Model
from ..material.composite import ZoneGroups
from ..material.registry import available_engines, zone_keys_of
from ..material.schema import ConfigError
from ..spec.ranges import ZONE_SIZE
from ..spec.sections import DampingConfig, RunConfig, WaterConfig
from .motion import G_STANDARD, read_motion


def build_mesh(c: RunConfig):
    m = c.mesh
    if c.layers:
        return stacked_column(zone_heights(c), tuple(m.zone_size[:2]))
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


def prepare_motion(c: RunConfig):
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


UNITS_SUSPECT = 2.0   # g: a text record read as g (units defaulted) whose raw peak exceeds this is likely m/s2


def describe_record(c: RunConfig, motion) -> tuple[list[str], list[str]]:
    """What the config's record resolves to, as lines for ``check`` and the start of ``run``:
    file, format and where its units came from, samples and dt, raw PGA (and when), the window
    in record time, the applied motion (samples, duration, scale factor, PGA, direction, base);
    and the warnings it raises (a text record read as g by default)."""
    if motion is None:
        return [f"no [motion]: the column rests for [run] duration = {c.duration:g} s"], []
    mo, meta = c.motion, motion.meta
    raw = read_motion(mo.file, units=mo.units)
    units, source = meta["units_in_file"], meta.get("units_source", "given")
    said = {"header": "from the file's header", "given": "from [motion] units",
            "default": "by default: a text record is read as g unless [motion] units says otherwise"}[source]
    i_peak = int(np.argmax(np.abs(raw.acc)))
    peak_file = raw.pga / {"g": G_STANDARD, "m/s2": 1.0, "cm/s2": 0.01}[units]
    lines = [f"record: {mo.file}",
             f"  format {meta['format']}, units {units} ({said})",
             f"  {raw.npts} samples, dt {raw.dt:g} s, 0-{raw.duration:.3f} s; raw PGA "
             + (f"{peak_file:.4g} {units} = " if units == "cm/s2" else "")
             + f"{raw.pga / G_STANDARD:.4g} g = {raw.pga:.4g} m/s2 at t = {i_peak * raw.dt:.3f} s"]
    t0, t1 = meta.get("window", (0.0, motion.duration))
    how = (f"window [{mo.window[0]:g}, {mo.window[1]:g}] s" if mo.window is not None else
           f"the strongest {mo.strongest:g} s (kept whole)" if mo.strongest is not None else "the whole record")
    ramps = meta.get("ramps", (meta.get("taper", 0.0),) * 2)
    lines.append(f"  applied: {how}, record time {t0:.3f}-{t1:.3f} s, ramps {ramps[0]:g} s / {ramps[1]:g} s"
                 + (", baseline corrected" if mo.baseline else ""))
    scale = meta.get("scale_factor", 1.0)
    base = ("rigid base: the record is the base's own (within) motion" if c.boundary.base == "rigid" else
            "compliant base: the record is the rock's outcrop motion (incident wave = half of it)")
    wave = "vertical: P-wave" if mo.direction == "z" else f"horizontal along {mo.direction}: S-wave"
    applied = mo.apply if c.boundary.base == "rigid" else "velocity"
    lines.append(f"  {motion.npts} samples over {motion.duration:.3f} s, scaled x{scale:.4g} to PGA "
                 f"{motion.pga / G_STANDARD:.4g} g = {motion.pga:.4g} m/s2; {wave}, as {applied}; {base}")
    warnings = []
    if source == "default":
        text = (f"[motion] {Path(mo.file).name}: a two-column text record with no [motion] units is read as g "
                f"(raw peak {peak_file:.4g} g)")
        if mo.pga is None:
            likely = " - is it in m/s2 or cm/s2?" if peak_file > UNITS_SUSPECT else ""
            warnings.append(text + f"{likely}; write units = \"m/s2\" (or \"cm/s2\", \"g\") to say so")
        else:
            warnings.append(text + "; [motion] pga rescales it, so only the shape is used, but write units = "
                                   "\"g\", \"m/s2\" or \"cm/s2\" to say what the file holds")
    return lines, warnings


def describe_host(model, duration: float, c: RunConfig) -> str:
    """The host's time stepping: dt, macro steps to ``duration`` (s), rows of results."""
    n = int(np.ceil((duration - model.time) / model.dt))
    every = max(1, int(round(c.output_interval / model.dt)))
    return (f"host: {model.mesh.n_zones} zones, dt {model.dt:.4g} s (time_step_safety {c.safety_factor:g}), "
            f"{n} macro steps to t = {duration:g} s, a results row every {every} steps ({every * model.dt:.4g} s)")


def history_nodes(mesh) -> np.ndarray:
    """One node per elevation on the vertical line closest to the plan centre, bottom to top."""
    xy = mesh.nodes[:, :2]
    centre = xy.mean(0)
    line = np.isclose(np.linalg.norm(xy - xy[np.argmin(np.linalg.norm(xy - centre, axis=1))], axis=1), 0)
    ids = np.nonzero(line)[0]
    return ids[np.argsort(mesh.nodes[ids, 2])]


def build_damping(d: DampingConfig):
    """The host damping of ``[damping]``, or None."""
    if d.kind == "rayleigh":
        return RayleighDamping(d.ratio, d.frequency)
    return LocalDamping(d.coefficient) if d.kind == "local" else None


# ------------------------------------------------------------------ layers ([[layer]], top down)
def zone_heights(c: RunConfig) -> np.ndarray:
    """Zone heights (m) of a layered column, bottom to top."""
    return np.concatenate([np.full(la.zones, la.thickness / la.zones) for la in reversed(c.layers)])


def zone_layer(c: RunConfig) -> np.ndarray:
    """The layer (index into ``c.layers``, 0 = the top one) of every zone, bottom to top."""
    return np.concatenate([np.full(la.zones, i) for i, la in reversed(list(enumerate(c.layers)))])


def layer_of(c: RunConfig, elevation, surface) -> np.ndarray:
    """The layer index (0 = top) at each ``elevation`` (m) below ``surface`` (m): the layer holding it."""
    tops = surface - np.concatenate([[0.0], np.cumsum([la.thickness for la in c.layers])])[:-1]
    depth_index = np.searchsorted(-tops, -np.asarray(elevation, float), side="right") - 1
    return np.clip(depth_index, 0, len(c.layers) - 1)


def soil_profile(c: RunConfig, surface):
    """(density for vertical_stress, k0 as a function of elevation, zone densities): a layered
    column's per layer, a uniform one's scalars (kept scalar where all layers agree)."""
    if not c.layers:
        return c.soil.density, lambda z: c.soil.k0, c.soil.density
    rho = np.array([la.density for la in c.layers])
    k0 = np.array([la.k0 for la in c.layers])
    bottoms = surface - np.cumsum([la.thickness for la in c.layers])
    density = float(rho[0]) if np.all(rho == rho[0]) else [(float(b), float(r)) for b, r in zip(bottoms, rho)]
    k0_at = (lambda z: float(k0[0])) if np.all(k0 == k0[0]) else (lambda z: k0[layer_of(c, z, surface)])
    return density, k0_at, rho[zone_layer(c)] if np.ndim(density) else density


def material_groups(c: RunConfig, n_zones: int):
    """(groups, zone data) of a config: ``groups`` a list of (zones, material table), one per
    material to build; ``zone_data`` the engine's ``zone_data`` as [n_zones] arrays (NaN in zones
    of a group whose layers do not give the key). A uniform column is one group. A layered column's
    layers share one group where their tables differ only in the engine's per-zone keys
    (``zone_keys``, e.g. relative_density: one zone_data array); the others get a group each."""
    engine = available_engines()[c.engine]
    if not c.layers:
        return [(np.arange(n_zones), c.material)], engine.zone_data(c.material, n_zones)
    import json
    per_zone, groups = zone_layer(c), {}
    for i, la in enumerate(c.layers):
        data = engine.zone_data(la.material, la.zones)
        shared = {k: v for k, v in la.material.items() if k not in zone_keys_of(engine)}
        groups.setdefault(json.dumps([shared, sorted(data)], sort_keys=True, default=str), []).append((i, data))
    zone_data, out = {}, []
    for members in groups.values():
        for i, data in members:
            for k, v in data.items():
                zone_data.setdefault(k, np.full(n_zones, np.nan))[per_zone == i] = v
        zones = np.nonzero(np.isin(per_zone, [i for i, _ in members]))[0]
        out.append((zones, c.layers[members[0][0]].material))
    if len(out) > 1 and any(la.material.get("backend") == "mpi" for la in c.layers):
        raise ConfigError("[[layer]] with backend = \"mpi\": layers whose materials differ in keys other than "
                          f"{', '.join(zone_keys_of(engine)) or 'none'} need a material (a REV pool) each, which "
                          "the MPI backend cannot serve; make them differ only in those keys")
    return out, zone_data


def build_material(c: RunConfig, n_zones: int, make=None):
    """(material, zone data) of the config (:func:`material_groups`): ``make(table, n)`` builds one
    group's material (default the engine's ``build``; the estimate passes its cost models); several
    groups are one :class:`~fvm.material.composite.ZoneGroups`."""
    groups, zone_data = material_groups(c, n_zones)
    make = available_engines()[c.engine].build if make is None else make
    if len(groups) == 1:
        return make(groups[0][1], n_zones), zone_data
    return ZoneGroups([(zones, make(table, len(zones))) for zones, table in groups], n_zones), zone_data


def build_model(c: RunConfig, material=None, make=None) -> Model:
    """Mesh, material, water, damping, lateral boundaries and the geostatic initial state; the
    base is fixed (``attach_base_motion`` replaces it after equilibrium). ``material``: a stand-in
    for the engine's (its ``CostModel``, fvm.material.registry: the estimate); ``make``: a function
    ``(table, n_zones) -> material`` for each material of the config (:func:`build_material`);
    else the engine builds them."""
    mesh = build_mesh(c)
    if material is None:
        material, zone_data = build_material(c, mesh.n_zones, make)
    else:
        zone_data = material_groups(c, mesh.n_zones)[1]
    w = c.water
    surface = float(mesh.nodes[:, 2].max())
    density, k0_at, zone_density = soil_profile(c, surface)
    water_table = None if w is None else (surface if w.table is None else w.table)
    hydro = None if w is None else build_hydro(w, mesh, water_table)
    model = Model(mesh, material, zone_density, hydro=hydro, damping=build_damping(c.damping),
                  safety_factor=c.safety_factor)
    lateral = c.boundary.lateral
    if lateral == "tied":
        model.add(Tied(column_levels(mesh)))
    elif lateral == "fixed":
        for axis in "xy":
            nodes = np.concatenate([mesh.node_sets[f"{axis}min"], mesh.node_sets[f"{axis}max"]])
            model.add(Fixed(nodes, (axis,)))
    # initial state: sigma'_v the weight of the layers above less alpha p, sigma'_h = K0 (of the layer) sigma'_v
    z = mesh.zone_centroids()[:, 2]
    alpha = 1.0 if w is None else w.biot_coefficient

    def geostatic_at(elevation):
        return geostatic(elevation, surface, density, k0_at(elevation), water_table=water_table,
                         water_density=WATER_DENSITY if w is None else w.density, biot_coefficient=alpha)

    stress, pore = geostatic_at(z)
    if lateral == "pressure":  # constant lateral total stress sigma'_h + alpha p at each face's depth
        for axis in "xy":
            for side in ("min", "max"):
                faces = mesh.face_sets[f"{axis}{side}"]
                sv, p = geostatic_at(mesh.nodes[faces, 2].mean(1))
                model.add(Pressure(faces, -sv[:, 0, 0] + alpha * p))
    model.initialize(stress, pore, depth=surface - z, elevation=z, **zone_data)
    model.add(Fixed(base_nodes(mesh)))
    if isinstance(hydro, Flow):
        add_flow_boundaries(model, w, water_table)
    return model


def build_hydro(w: WaterConfig, mesh, water_table=None):
    """The pore-pressure model of ``[water]``: :class:`Undrained` (zones whose centre is above
    ``water_table`` (m) are dry: Biot modulus 0), or :class:`Flow` (drainage = "flow")."""
    if w.drainage != "flow":
        dry = np.zeros(mesh.n_zones, bool) if water_table is None else mesh.zone_centroids()[:, 2] > water_table
        return Undrained(np.where(dry, 0.0, w.biot_modulus) if dry.any() else w.biot_modulus, w.biot_coefficient)
    k = np.asarray(w.permeability, float)
    if k.ndim and len(k) != mesh.n_zones:
        raise ConfigError(f"[water] permeability: {len(k)} values for a mesh of {mesh.n_zones} zones")
    surface = float(mesh.nodes[:, 2].max())
    if w.table is not None and w.table < surface - 1e-9:
        raise ConfigError(f"[water] table = {w.table:g}: drainage = \"flow\" needs the water table at or above "
                          f"the surface ({surface:g} m): zones are saturated (no unsaturated flow)")
    return Flow(mesh, w.biot_modulus, w.biot_coefficient, k, w.anisotropy, w.density)


def add_flow_boundaries(model, w: WaterConfig, water_table):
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


def attach_base_motion(model: Model, motion, c: RunConfig, resumed: bool = False):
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
        model.add(Reactions(base))
    b = c.boundary
    model.add(CompliantBase(mesh.face_sets["zmin"], b.rock_density, b.rock_vp, b.rock_vs,
                            c.motion.direction, motion.history("velocity")))
