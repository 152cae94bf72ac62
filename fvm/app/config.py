"""Run configuration (TOML), validated before any work starts, as typed sections.

Every error names the key and the value: ``ConfigError: [motion] pga = -0.8: must be > 0``.
Units: SI except where a key says otherwise (``pga`` in g). Each default has one owner: the
section's field (or the core constant it names). A config may ``extends`` another and
``--set table.key=value`` changes one key (:mod:`fvm.app.sources`). See configs/*.toml.

Each key is a field of its section's dataclass with its TOML name, kind, unit, check and what it
needs or excludes in the field's metadata (:func:`key`); the parsers read keys through it, and
``docs/config.md`` is generated from it (:mod:`fvm.app.configdoc`), so the reference cannot drift.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path

from ..core.damping import LocalDamping
from ..core.hydro import WATER_DENSITY
from ..core.model import EQUILIBRIUM_MAX_STEPS, EQUILIBRIUM_RATIO, SAFETY_FACTOR
from ..io import data as data_files
from ..material.registry import available_engines
from ..material.schema import (BIOT, DENSITY, MISSING, PERMEABILITY, PGA_MAX, ZONE_SIZE, ConfigError, Table,
                               fraction, non_negative, positive)
from . import sources

__all__ = ["ConfigError", "RunConfig", "load", "parse"]

PGA_UNUSUAL = 1.5   # g: a [motion] pga above it is warned about (is it in m/s2?); few records exceed it


def key(kind, default=MISSING, *, doc="", unit="", check=None, choices=None, name=None, needs="", excludes="",
        shown=None):
    """A config key as a dataclass field: TOML ``name`` (default: the field's), ``kind`` (float, int,
    str, bool, list, dict), ``unit``, ``check`` (a (test, why) pair of fvm.material.schema) or
    ``choices``, what it ``needs`` (when it is read or required) and ``excludes``, ``shown``: the
    default as the reference prints it where the field's is not the key's (e.g. computed)."""
    meta = dict(kind=kind, doc=doc, unit=unit, check=check, choices=choices, name=name, needs=needs,
                excludes=excludes, shown=shown)
    if default is MISSING:
        return field(metadata=meta)
    if isinstance(default, (dict, list)):
        return field(default_factory=lambda: type(default)(default), metadata=meta)
    return field(default=default, metadata=meta)


def keys_of(cls) -> list:
    """The config keys of a section dataclass: its fields that carry :func:`key` metadata."""
    return [f for f in dataclasses.fields(cls) if "kind" in f.metadata]


def field_default(f):
    if f.default is not dataclasses.MISSING:
        return f.default
    if f.default_factory is not dataclasses.MISSING:
        return f.default_factory()
    return MISSING


def _read(t: Table, cls, attr: str, default=None, required: bool = False):
    """Key ``attr`` of section ``cls`` from table ``t`` through its metadata (check, choices, the
    unit and reason of a required key); ``default`` replaces the field's (``required``: none)."""
    f = next(f for f in dataclasses.fields(cls) if f.name == attr)
    m = f.metadata
    d = MISSING if required else (field_default(f) if default is None else default)
    need = "; ".join(x for x in (m["unit"], f"needed {m['needs']}" if m["needs"] else "") if x)
    if m["choices"]:
        return t.choice(m["name"] or attr, m["choices"], d, need)
    test, why = m["check"] or (None, "")
    return t.get(m["name"] or attr, m["kind"], d, test, why, need)


LENGTHS = (lambda v: len(v) == 3 and all(isinstance(c, (int, float)) and not isinstance(c, bool) and c > 0 for c in v),
           "must be three numbers > 0 (m)")
PGA_CHECK = (lambda v: 0 < v <= PGA_MAX, f"must be in (0, {PGA_MAX:g}] g (plausible range)")


@dataclass(frozen=True)
class MeshConfig:
    kind: str = key(str, "column", choices=("column", "box", "file"),
                    doc="`column`: zones stacked along z (one zone in plan); `box`: a structured block; `file`: "
                        "a mesh file meshio reads (hexahedra, tetrahedra)")
    zones: int = key(int, 10, check=positive, needs='with kind = "column"', excludes="[[layer]] (each layer gives its own)",
                     doc="zones stacked along z (zone 0 at the base); with [[layer]] the sum of the layers' zones")
    zone_size: tuple = key(list, (1.0, 1.0, 1.0), unit="m", check=LENGTHS, needs='with kind = "column"',
                           doc="[dx, dy, dz] of a column's zones, each in [0.001, 1000] m; with [[layer]]: dx, dy, and "
                               "dz the zone height of a layer that gives neither zones nor zone_size")
    counts: tuple | None = key(list, None, check=(None, "three integers > 0"), needs='with kind = "box" (required)',
                               doc="zones along x, y, z")
    size: tuple | None = key(list, None, unit="m", check=LENGTHS, needs='with kind = "box" (required)',
                             doc="box size along x, y, z (zone sizes in [0.001, 1000] m)")
    file: str | None = key(str, None, needs='with kind = "file" (required)',
                           doc="mesh file (in metres); path rule as [motion] file")


@dataclass(frozen=True)
class SoilConfig:
    density: float = key(float, 2000.0, unit="kg/m3", check=DENSITY,
                         doc="mass density (saturated below the water table); with [[layer]]: the layers' default")
    k0: float = key(float, 0.5, check=positive, doc="sigma'_h / sigma'_v of the geostatic state; with [[layer]]: "
                                                    "the layers' default")


@dataclass(frozen=True)
class LayerConfig:
    """One ``[[layer]]`` (given from the top down): its zones get its density, K0 and material."""
    thickness: float = key(float, check=positive, unit="m", needs="by every layer", doc="layer thickness")
    zones: int = key(int, 0, check=positive, excludes="zone_size", shown="thickness / zone_size",
                     doc="zones across the layer (each thickness / zones high)")
    zone_size: float | None = key(float, None, unit="m", check=positive, excludes="zones",
                                  shown="[mesh] zone_size[2]",
                                  doc="zone height; thickness must hold a whole number of them")
    density: float = key(float, 0.0, unit="kg/m3", check=DENSITY, shown="[soil] density",
                         doc="mass density (saturated below the water table, above it the moist density)")
    k0: float = key(float, 0.0, check=positive, shown="[soil] k0", doc="sigma'_h / sigma'_v in the layer")
    name: str = key(str, "", shown='"layer N"', doc="a label for reports (N counts from 1 at the top)")
    material: dict = key(dict, {}, shown="{}", doc="the engine's [material] keys for this layer, over the top "
                                                   "[material] table (which keys may differ: see below)")


@dataclass(frozen=True)
class WaterConfig:
    table: float | None = key(float, None, unit="m", shown="the surface",
                              doc="elevation of the water table; zones whose centre is above it are dry (no pore "
                                  "pressure, Biot modulus 0)")
    biot_modulus: float = key(float, 2e9, unit="Pa", check=(lambda v: v == 0 or BIOT[0] <= v <= BIOT[1],
                                                            f"must be 0 (no coupling) or in the plausible range "
                                                            f"[{BIOT[0]:g}, {BIOT[1]:g}] Pa"),
                              doc="Biot modulus M of the pore fluid and grains; 0: no coupling")
    biot_coefficient: float = key(float, 1.0, check=fraction, doc="Biot coefficient alpha")
    density: float = key(float, WATER_DENSITY, unit="kg/m3", check=DENSITY, doc="pore-water density")
    drainage: str = key(str, "undrained", choices=("undrained", "flow"),
                        doc='`undrained` (per zone), or `flow` (Darcy flow between zones, docs/flow.md)')
    permeability: float | tuple = key(float, 0.0, unit="m/s", needs='with drainage = "flow" (required there)',
                                      check=(None, f"0 or in [{PERMEABILITY[0]:g}, {PERMEABILITY[1]:g}]"),
                                      doc="hydraulic conductivity k, or a list of one per zone (bottom to top)")
    anisotropy: tuple = key(list, (1.0, 1.0, 1.0), name="permeability_anisotropy", needs='with drainage = "flow"',
                            doc="factors on k along x, y, z, each in [0.001, 1000]")
    drained: tuple = key(list, (), needs='with drainage = "flow"',
                         doc="face sets held at the water table's pressure (others impermeable)")
    inflow: dict = key(dict, {}, unit="m/s", needs='with drainage = "flow"',
                       doc="face set -> flux into the domain, each in [-1, 1] m/s")


@dataclass(frozen=True)
class MotionConfig:
    file: str = key(str, needs="with a [motion] table",
                    doc="the record: PEER AT2 (units from its header) or two-column text `time acceleration` "
                        "(optionally after one `NPTS DT` or title line). A path starting with ./ or ../ is "
                        "relative to the config's folder, an absolute path is taken as it is, any other is "
                        "relative to the data root (data/, or $GEOMS_DATA)")
    units: str | None = key(str, None, choices=("g", "m/s2", "cm/s2"), shown="from the file",
                            doc="units of the file's values: an AT2 header's units are used (a contradicting "
                                "value is an error); a text record is read as g unless this says otherwise "
                                "(a warning says so)")
    pga: float | None = key(float, None, unit="g", check=PGA_CHECK, shown="the record's own",
                            doc=f"peak of the applied acceleration, in g (not m/s2: above {PGA_UNUSUAL:g} g a "
                                "warning asks)")
    window: list | None = key(list, None, unit="s", excludes="strongest",
                              check=(lambda v: len(v) == 2 and 0 <= v[0] < v[1],
                                     "must be [start, end] seconds with 0 <= start < end"),
                              doc="[start, end] of the record to apply, with `taper` ramps inside it")
    strongest: float | None = key(float, None, unit="s", check=positive, excludes="window",
                                  doc="apply the window of this length with the largest Arias intensity, kept "
                                      "whole (the ramps lie outside it)")
    taper: float = key(float, 0.2, unit="s", check=non_negative, doc="half-cosine ramps at the ends of the window")
    direction: str = key(str, "x", choices=("x", "y", "z"),
                         doc="axis of the base motion: x or y horizontal (S-wave; needs lateral = \"tied\"), z "
                             "vertical (P-wave)")
    baseline: bool = key(bool, True, doc="baseline correction (velocity and displacement end at zero)")
    apply: str = key(str, "velocity", choices=("velocity", "acceleration"),
                     doc="what a rigid base prescribes (the compliant base always takes the velocity)")


@dataclass(frozen=True)
class BoundaryConfig:
    base: str = key(str, "rigid", choices=("rigid", "compliant"),
                    doc="`rigid`: the record is the base's own motion (a within motion); `compliant`: Lysmer "
                        "dashpots of an elastic rock half-space, the record taken as its outcrop motion "
                        "(incident wave = half of it)")
    lateral: str = key(str, "tied", choices=("tied", "pressure", "fixed"),
                       doc="`tied`: the nodes of each level move together (1-D column, carries shear: S- and "
                           "P-waves); `pressure`: constant total normal stress sigma'_h + alpha p at each face's "
                           "depth (free of shear: P-waves only); `fixed`: lateral faces fixed normal to themselves")
    rock_density: float | None = key(float, None, unit="kg/m3", check=DENSITY,
                                     needs='with base = "compliant" (required there: the rock under the column)',
                                     doc="density of the rock half-space")
    rock_vs: float | None = key(float, None, unit="m/s", check=positive,
                                needs='with base = "compliant" (required there: the rock under the column)',
                                doc="shear-wave speed of the rock (dashpot rho Vs on the shear directions)")
    rock_vp: float | None = key(float, None, unit="m/s", check=positive, needs='with base = "compliant"',
                                shown="2 rock_vs", doc="P-wave speed of the rock (dashpot rho Vp normal to the base)")


@dataclass(frozen=True)
class DampingConfig:
    kind: str = key(str, "none", choices=("rayleigh", "local", "none"), doc="host damping")
    ratio: float = key(float, 0.02, needs='with kind = "rayleigh"', check=(lambda v: 0 <= v < 1, "must be in [0, 1)"),
                       doc="critical-damping ratio at `frequency`")
    frequency: float = key(float, 5.0, unit="Hz", needs='with kind = "rayleigh"', check=positive,
                           doc="centre frequency of the Rayleigh damping")
    coefficient: float = key(float, LocalDamping.coefficient, needs='with kind = "local"',
                             check=(lambda v: 0 <= v < 1, "must be in [0, 1)"), doc="local (Cundall) damping coefficient")


@dataclass(frozen=True)
class EquilibriumConfig:
    ratio: float = key(float, EQUILIBRIUM_RATIO, check=positive, doc="unbalanced-force ratio to reach before shaking")
    max_steps: int = key(int, EQUILIBRIUM_MAX_STEPS, check=positive, doc="steps allowed to reach it")


@dataclass(frozen=True)
class OutputConfig:
    """``[output]``: what a run writes beyond results.h5's standard rows (docs/microstructure.md)."""
    microstructure: bool = key(bool, False, doc="the engine's microstructure (fabric, contacts, energy budget) "
                                                "in every results.h5 row; DEM engine only")
    snapshots: tuple = key(list, (), unit="s", shown="[]", doc='times (>= 0, ascending) and/or "end" of the '
                                                                "REV snapshots (YADE scene + VTU per zone)")
    snapshot_zones: tuple | None = key(list, None, shown="every zone", needs="with snapshots",
                                       doc="zone indices of the snapshots")


@dataclass(frozen=True)
class RunConfig:
    """Everything a run needs; ``material`` is the engine's own table (validated by the engine).
    ``layers``: the ``[[layer]]`` tables from the top down (empty: a uniform column), each with its
    material table merged over ``material``. ``warnings``: what the config's reader questions."""
    engine: str = key(str, "elastic", shown='"elastic"', doc="constitutive engine: elastic, p2psand, dm04, rev_yade "
                                                             "(its keys: [material] below)")
    material: dict = field(default_factory=dict)
    mesh: MeshConfig = field(default_factory=MeshConfig)
    soil: SoilConfig = field(default_factory=SoilConfig)
    boundary: BoundaryConfig = field(default_factory=BoundaryConfig)
    damping: DampingConfig = field(default_factory=DampingConfig)
    equilibrium: EquilibriumConfig = field(default_factory=EquilibriumConfig)
    water: WaterConfig | None = None
    motion: MotionConfig | None = None
    output: OutputConfig = field(default_factory=OutputConfig)
    title: str = key(str, "", doc="a title for reports")
    duration: float | None = key(float, None, unit="s", check=positive, needs="without [motion] (required there)",
                                 shown="the motion's", doc="end time of the shaking (at most the motion's)")
    output_interval: float = key(float, 0.01, unit="s", check=positive, doc="time between results.h5 rows")
    checkpoint_minutes: float = key(float, 5.0, unit="min", check=positive,
                                    doc="wall time between checkpoints, turned once into simulated time")
    checkpoint_every: float | None = key(float, None, unit="s", check=positive, shown="from checkpoint_minutes",
                                         doc="simulated time between checkpoints (fixes the schedule)")
    max_rewinds: int = key(int, 3, check=(lambda v: v >= 0, "must be >= 0"),
                           doc="returns to the last checkpoint after a lost material (a dead DEM worker)")
    safety_factor: float = key(float, SAFETY_FACTOR, name="time_step_safety",
                               check=(lambda v: 0 < v <= 1, "must be in (0, 1]"),
                               doc="dt = this x the critical time step")
    layers: tuple = ()
    warnings: tuple = ()
    base_dir: Path = field(default_factory=Path.cwd)
    text: str = ""                         # the TOML text of the config as run


RUN_KEYS = ("title", "duration", "output_interval", "checkpoint_minutes", "checkpoint_every", "max_rewinds",
            "safety_factor")


def load(path, base_dir=None, overrides=()) -> RunConfig:
    """Read and validate a config (with the files it ``extends`` and the ``overrides``,
    ``"table.key=value"``); files it names with ./ or ../ are relative to ``base_dir`` (default:
    the config's folder; ``resume`` passes the original one for the run's copy)."""
    path = Path(path)
    data, text = sources.read(path, overrides)
    return parse(data, base_dir=path.parent if base_dir is None else Path(base_dir), text=text)


def parse(data: dict, base_dir=Path("."), text: str = "") -> RunConfig:
    top = Table(data, "config")
    run = top.sub("run")
    engines = available_engines()
    engine = run.choice("engine", tuple(engines), "elastic")
    run_fields = {k: _read(run, RunConfig, k) for k in RUN_KEYS}
    run.finish()
    mesh = _mesh(top.sub("mesh"), base_dir, layered="layer" in data)
    soil = _soil(top.sub("soil"))
    material = data.get("material", {})
    if not isinstance(material, dict):
        raise ConfigError(f"[material] must be a table, got {material!r}")
    top.allow("material", "layer")
    layers = ()
    if "layer" in data:
        layers = _layers(data["layer"], mesh, soil, material, engines[engine])
        mesh = dataclasses.replace(mesh, zones=sum(la.zones for la in layers))
    else:
        engines[engine].validate(material)
    sections = dict(mesh=mesh, soil=soil,
                    water=_water(top.sub("water"), _zone_count(mesh)) if "water" in data else None,
                    motion=_motion(top.sub("motion"), base_dir) if "motion" in data else None,
                    boundary=_boundary(top.sub("boundary")), damping=_damping(top.sub("damping")),
                    equilibrium=_equilibrium(top.sub("equilibrium")),
                    output=_output(top.sub("output"), _zone_count(mesh), run_fields["duration"]))
    water = sections["water"]
    if water is not None:
        surface = sum(la.thickness for la in layers) if layers else None
        table = water.table if water.table is not None or surface is None else surface
        for i, la in enumerate(layers or [None]):
            rho = soil.density if la is None else la.density
            below = la is None or table > surface - sum(x.thickness for x in layers[:i + 1])
            if below and rho <= water.density:
                where = "[soil] density" if la is None else f"[layer {i + 1}] density"
                raise ConfigError(f"{where} = {rho}: must exceed the water density {water.density} kg/m3 "
                                  f"(saturated density)")
    top.finish()
    if run_fields["duration"] is None and sections["motion"] is None:
        raise ConfigError("[run] duration is missing (s; needed when there is no [motion])")
    warnings = _questions(mesh, sections["motion"], sections["boundary"])
    return RunConfig(engine=engine, material=material, base_dir=Path(base_dir), text=text, layers=layers,
                     warnings=tuple(warnings), **run_fields, **sections)


def _questions(mesh: MeshConfig, motion, boundary) -> list[str]:
    """Warnings about combinations a reader should question; ConfigError for those that cannot work."""
    out = []
    if motion is None:
        return out
    if motion.pga is not None and motion.pga > PGA_UNUSUAL:
        out.append(f"[motion] pga = {motion.pga:g} g ({motion.pga * 9.80665:.3g} m/s2): pga is in g, and few "
                   f"records exceed {PGA_UNUSUAL:g} g; for {motion.pga:g} m/s2 write pga = {motion.pga / 9.80665:.4g}")
    horizontal = motion.direction in ("x", "y")
    if horizontal and boundary.lateral == "pressure":
        why = (f'[motion] direction = "{motion.direction}" (horizontal shaking, an S-wave) with [boundary] lateral = '
               '"pressure": the lateral faces carry a normal stress only, no shear, so the complementary shear '
               f"stress tau_{motion.direction}z on the vertical faces is zero and the soil cannot be sheared simply: "
               'the column bends instead. Use lateral = "tied" (the nodes of each level move together), or '
               'direction = "z" for a P-wave')
        if mesh.kind == "column":
            raise ConfigError(why)
        out.append(why + " (a box: its interior may be far enough from the faces)")
    if horizontal and boundary.lateral == "fixed":
        why = (f'[motion] direction = "{motion.direction}" with [boundary] lateral = "fixed": the faces normal to '
               f"{motion.direction} are fixed along {motion.direction}, the shaking direction")
        if mesh.kind == "column":
            raise ConfigError(why + ': every node of a one-zone-wide column is on such a face, so nothing above the '
                                    'base can move with it. Use lateral = "tied"')
        out.append(why + " (a rigid container)")
    return out


def _mesh(t: Table, base_dir, layered: bool = False) -> MeshConfig:
    M = MeshConfig
    kind = _read(t, M, "kind")
    if layered and kind != "column":
        raise ConfigError(f'[mesh] kind = "{kind}" with [[layer]]: layers build a column (kind = "column")')
    if kind == "column":
        if layered and "zones" in t.data:
            raise ConfigError(f"[mesh] zones = {t.data['zones']!r}: not with [[layer]] (each layer gives its zones)")
        mesh = M(kind, zones=M.zones if layered else _read(t, M, "zones"), zone_size=_zone_size(t, "zone_size"))
    elif kind == "box":
        counts = t.get("counts", list, MISSING, lambda v: len(v) == 3 and all(
            isinstance(c, int) and c > 0 for c in v), "must be three positive integers",
            need='zones along x, y, z; needed with kind = "box"')
        size = tuple(float(c) for c in _read(t, M, "size", required=True))
        for axis, length, n in zip("xyz", size, counts):
            if not ZONE_SIZE[0] <= length / n <= ZONE_SIZE[1]:
                raise ConfigError(f"[mesh] size = {list(size)} with counts = {counts}: zone size "
                                  f"{length / n:g} m along {axis} is outside the plausible range "
                                  f"[{ZONE_SIZE[0]:g}, {ZONE_SIZE[1]:g}] m")
        mesh = M(kind, counts=tuple(counts), size=size)
    else:
        f = _read(t, M, "file", required=True)
        mesh = M(kind, file=str(data_files.resolve(f, base_dir)))
        if not Path(mesh.file).is_file():
            raise ConfigError(f"[mesh] file = {f!r}: file not found ({mesh.file})")
    t.finish()
    return mesh


def _soil(t: Table) -> SoilConfig:
    soil = SoilConfig(density=_read(t, SoilConfig, "density"), k0=_read(t, SoilConfig, "k0"))
    t.finish()
    return soil


def _layers(items, mesh: MeshConfig, soil: SoilConfig, material: dict, engine) -> tuple:
    """The [[layer]] tables (top down), each validated with its material table merged over the
    top [material] (the engine's validate; its errors prefixed with the layer)."""
    if not isinstance(items, list) or not items or not all(isinstance(x, dict) for x in items):
        raise ConfigError("[[layer]] must be one or more tables ([[layer]] headers), from the top down")
    L, layers = LayerConfig, []
    for i, item in enumerate(items):
        t = Table(item, f"layer {i + 1}")
        thickness = _read(t, L, "thickness", required=True)
        if "zones" in item and "zone_size" in item:
            raise ConfigError(f"[layer {i + 1}] zones and zone_size: give one of them, not both")
        if "zones" in item:
            zones = _read(t, L, "zones")
        else:
            dz = _read(t, L, "zone_size", default=mesh.zone_size[2])
            zones = round(thickness / dz)
            if zones < 1 or abs(zones * dz - thickness) > 1e-6 * thickness:
                raise ConfigError(f"[layer {i + 1}] thickness = {thickness:g} m with zone height {dz:g} m: not a "
                                  f"whole number of zones ({thickness / dz:.4g}); give zones or another zone_size")
        if not ZONE_SIZE[0] <= thickness / zones <= ZONE_SIZE[1]:
            raise ConfigError(f"[layer {i + 1}] thickness = {thickness:g} m in {zones} zones: zone height "
                              f"{thickness / zones:g} m outside the plausible range [{ZONE_SIZE[0]:g}, {ZONE_SIZE[1]:g}] m")
        own = _read(t, L, "material")
        merged = sources.merge(material, own)
        try:
            engine.validate(merged)
        except ConfigError as exc:
            raise ConfigError(f"[layer {i + 1}] {exc} (the layer's material: [material] with its [layer.material] "
                              f"over it)") from None
        layers.append(L(thickness=thickness, zones=int(zones), density=_read(t, L, "density", default=soil.density),
                        k0=_read(t, L, "k0", default=soil.k0), name=_read(t, L, "name", default=f"layer {i + 1}"),
                        material=merged))
        t.finish()
    return tuple(layers)


FACE_SETS = ("xmin", "xmax", "ymin", "ymax", "zmin", "zmax")   # of column and box meshes


def _zone_count(mesh: MeshConfig) -> int | None:
    if mesh.kind == "column":
        return mesh.zones
    return int(mesh.counts[0] * mesh.counts[1] * mesh.counts[2]) if mesh.kind == "box" else None


def _water(t: Table, n_zones: int | None = None) -> WaterConfig:
    W = WaterConfig
    water = {k: _read(t, W, k) for k in ("table", "biot_modulus", "biot_coefficient", "density", "drainage")}
    flow_keys = ("permeability", "permeability_anisotropy", "drained", "inflow")
    if water["drainage"] == "undrained":
        given = [k for k in flow_keys if k in t.data]
        if given:
            raise ConfigError(f"[water] {given[0]} = {t.data[given[0]]!r}: needs drainage = \"flow\" "
                              f"(drainage is \"undrained\")")
        t.finish()
        return W(**water)
    if water["biot_modulus"] == 0:
        raise ConfigError("[water] biot_modulus = 0.0 with drainage = \"flow\": flow needs a Biot modulus in "
                          f"[{BIOT[0]:g}, {BIOT[1]:g}] Pa")
    low, high = PERMEABILITY
    why = f"must be 0 or in the plausible range [{low:g}, {high:g}] m/s"
    if "permeability" not in t.data:
        raise ConfigError("[water] permeability is missing (m/s; needed with drainage = \"flow\")")
    t.allow("permeability")
    k = t.data["permeability"]
    ok = lambda v: isinstance(v, (int, float)) and not isinstance(v, bool) and (v == 0 or low <= v <= high)  # noqa: E731
    if isinstance(k, list):
        if n_zones is not None and len(k) != n_zones:
            raise ConfigError(f"[water] permeability = {k!r}: a list needs one value per zone ({n_zones}, "
                              f"bottom to top for a column), got {len(k)}")
        bad = [v for v in k if not ok(v)]
        if bad:
            raise ConfigError(f"[water] permeability = {bad[0]!r} (in the list): {why}")
        water["permeability"] = tuple(float(v) for v in k)
    elif ok(k):
        water["permeability"] = float(k)
    else:
        raise ConfigError(f"[water] permeability = {k!r}: {why} (a number, or a list of one per zone)")
    water["anisotropy"] = tuple(float(v) for v in t.get(
        "permeability_anisotropy", list, list(W.anisotropy), lambda v: len(v) == 3 and all(
            isinstance(c, (int, float)) and not isinstance(c, bool) and 1e-3 <= c <= 1e3 for c in v),
        "must be three factors on k along x, y, z, each in [0.001, 1000]"))
    water["drained"] = tuple(t.get("drained", list, [], lambda v: all(f in FACE_SETS for f in v),
                                   f"must be a list of face sets among {', '.join(FACE_SETS)}"))
    inflow = t.get("inflow", dict, {})
    for face, q in inflow.items():
        if face not in FACE_SETS:
            raise ConfigError(f"[water] inflow.{face}: unknown face set (known: {', '.join(FACE_SETS)})")
        if isinstance(q, bool) or not isinstance(q, (int, float)) or not abs(q) <= high:
            raise ConfigError(f"[water] inflow.{face} = {q!r}: must be a flux in [-{high:g}, {high:g}] m/s "
                              "(positive into the domain)")
        if face in water["drained"]:
            raise ConfigError(f"[water] inflow.{face}: the face is also drained; give it one condition")
    water["inflow"] = {f: float(q) for f, q in inflow.items()}
    t.finish()
    return W(**water)


def _motion(t: Table, base_dir) -> MotionConfig:
    M = MotionConfig
    f = _read(t, M, "file", required=True)
    motion_file = data_files.resolve(f, base_dir)
    if not motion_file.is_file():
        raise ConfigError(f"[motion] file = {f!r}: file not found ({motion_file})")
    motion = M(file=str(motion_file), **{k: _read(t, M, k) for k in (
        "units", "pga", "window", "strongest", "taper", "direction", "baseline", "apply")})
    t.finish()
    if motion.window is not None and motion.strongest is not None:
        raise ConfigError("[motion] window and strongest: give one of them, not both")
    return motion


def _output(t: Table, n_zones: int | None, duration: float | None) -> OutputConfig:
    O = OutputConfig
    number = lambda v: isinstance(v, (int, float)) and not isinstance(v, bool)  # noqa: E731
    times = t.get("snapshots", list, [], lambda v: all(v_ == "end" or number(v_) and v_ >= 0 for v_ in v),
                  'must be a list of times (s, >= 0) and/or "end", e.g. [0.0, 5.0, "end"]')
    numbers = [float(v) for v in times if v != "end"]
    if numbers != sorted(set(numbers)) or times.count("end") > 1:
        raise ConfigError(f"[output] snapshots = {times!r}: the times must be distinct and ascending, \"end\" at most once")
    if duration is not None and numbers and numbers[-1] > duration:
        raise ConfigError(f"[output] snapshots = {times!r}: {numbers[-1]:g} s is after the end of the run "
                          f"([run] duration = {duration:g} s)")
    zones = t.get("snapshot_zones", list, None, lambda v: len(v) > 0 and all(
        isinstance(z, int) and not isinstance(z, bool) and 0 <= z < (n_zones or 2**31) for z in v),
        "must be a non-empty list of zone indices" + (f" in [0, {n_zones})" if n_zones else " (>= 0)"))
    if zones is not None and not times:
        raise ConfigError(f"[output] snapshot_zones = {zones!r}: needs [output] snapshots (the times)")
    out = O(microstructure=t.get("microstructure", bool, O.microstructure),
            snapshots=tuple("end" if v == "end" else float(v) for v in times),
            snapshot_zones=None if zones is None else tuple(sorted(set(zones))))
    t.finish()
    return out


def _boundary(t: Table) -> BoundaryConfig:
    B = BoundaryConfig
    base, lateral = _read(t, B, "base"), _read(t, B, "lateral")
    rock = {}
    if base == "compliant":
        rock["rock_density"] = _read(t, B, "rock_density", required=True)
        rock["rock_vs"] = _read(t, B, "rock_vs", required=True)
        rock["rock_vp"] = _read(t, B, "rock_vp", default=2.0 * rock["rock_vs"])
    else:
        given = [k for k in ("rock_density", "rock_vs", "rock_vp") if k in t.data]
        if given:
            raise ConfigError(f'[boundary] {given[0]} = {t.data[given[0]]!r}: needs base = "compliant" (base is '
                              f'"{base}": the record is the base\'s own motion, there is no rock half-space)')
    t.finish()
    return B(base, lateral, **rock)


def _damping(t: Table) -> DampingConfig:
    D = DampingConfig
    kind = _read(t, D, "kind")
    names = {"rayleigh": ("ratio", "frequency"), "local": ("coefficient",)}.get(kind, ())
    values = {k: _read(t, D, k) for k in names}
    t.finish()
    return D(kind, **values)


def _equilibrium(t: Table) -> EquilibriumConfig:
    E = EquilibriumConfig
    eq = E(ratio=_read(t, E, "ratio"), max_steps=_read(t, E, "max_steps"))
    t.finish()
    return eq


def _zone_size(table: Table, key) -> tuple:
    """Three lengths (m); zone sizes must be plausible (ZONE_SIZE)."""
    value = _read(table, MeshConfig, key)
    if not all(ZONE_SIZE[0] <= c <= ZONE_SIZE[1] for c in value):
        raise ConfigError(f"[{table.name}] {key} = {value!r}: outside the plausible range "
                          f"[{ZONE_SIZE[0]:g}, {ZONE_SIZE[1]:g}] m")
    return tuple(float(c) for c in value)
