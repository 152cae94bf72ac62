"""Run configuration (TOML), validated before any work starts, as typed sections.

Every error names the key and the value: ``ConfigError: [motion] pga = -0.8: must be > 0``.
Units: SI except where a key says otherwise (``pga`` in g). Each default has one owner: the
section's field (or the core constant it names). A config may ``extends`` another and
``--set table.key=value`` changes one key (:mod:`fvm.app.sources`). See configs/*.toml.
"""
from __future__ import annotations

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


@dataclass(frozen=True)
class MeshConfig:
    kind: str = "column"                   # 'column', 'box' or 'file'
    zones: int = 10                        # column: zones stacked along z
    zone_size: tuple = (1.0, 1.0, 1.0)     # column: m
    counts: tuple | None = None            # box: zones along x, y, z
    size: tuple | None = None              # box: m
    file: str | None = None                # file: absolute path


@dataclass(frozen=True)
class SoilConfig:
    density: float = 2000.0   # kg/m3 (saturated below the water table)
    k0: float = 0.5           # sigma'_h / sigma'_v


@dataclass(frozen=True)
class WaterConfig:
    table: float | None = None     # m (elevation); None: the surface
    biot_modulus: float = 2e9      # Pa; 0: no coupling
    biot_coefficient: float = 1.0
    density: float = WATER_DENSITY
    drainage: str = "undrained"    # or 'flow' (Darcy flow between zones, fvm.core.flow)
    permeability: float | tuple = 0.0          # flow: hydraulic conductivity k, m/s (or one per zone)
    anisotropy: tuple = (1.0, 1.0, 1.0)        # flow: factors on k along x, y, z
    drained: tuple = ()            # flow: face sets at the water table's pressure (others impermeable)
    inflow: dict = field(default_factory=dict)  # flow: face set -> flux into the domain, m/s


@dataclass(frozen=True)
class MotionConfig:
    file: str                          # absolute path
    units: str | None = None           # None: from the file
    pga: float | None = None           # g
    window: list | None = None         # [start, end] s
    strongest: float | None = None     # s
    taper: float = 0.2                 # s, cosine ramps at the ends of the window
    direction: str = "x"
    baseline: bool = True
    apply: str = "velocity"            # or 'acceleration'


@dataclass(frozen=True)
class BoundaryConfig:
    base: str = "rigid"                # or 'compliant'
    lateral: str = "tied"              # or 'pressure', 'fixed'
    rock_density: float | None = None  # compliant: kg/m3
    rock_vs: float | None = None       # compliant: m/s
    rock_vp: float | None = None       # compliant: m/s (default 2 rock_vs)


@dataclass(frozen=True)
class DampingConfig:
    kind: str = "none"                 # 'rayleigh', 'local' or 'none'
    ratio: float = 0.02                # rayleigh: critical-damping ratio
    frequency: float = 5.0             # rayleigh: Hz
    coefficient: float = LocalDamping.coefficient   # local


@dataclass(frozen=True)
class EquilibriumConfig:
    ratio: float = EQUILIBRIUM_RATIO
    max_steps: int = EQUILIBRIUM_MAX_STEPS


@dataclass(frozen=True)
class OutputConfig:
    """``[output]``: what a run writes beyond results.h5's standard rows (docs/microstructure.md)."""
    microstructure: bool = False        # the engine's microstructure in every results.h5 row (Microstructure)
    snapshots: tuple = ()               # times (s, >= 0, ascending) and/or "end": the engine's Snapshots
    snapshot_zones: tuple | None = None  # zone indices of the snapshots; None: every zone


@dataclass(frozen=True)
class RunConfig:
    """Everything a run needs; ``material`` is the engine's own table (validated by the engine)."""
    engine: str
    material: dict
    mesh: MeshConfig
    soil: SoilConfig
    boundary: BoundaryConfig
    damping: DampingConfig
    equilibrium: EquilibriumConfig
    water: WaterConfig | None = None
    motion: MotionConfig | None = None
    output: OutputConfig = field(default_factory=OutputConfig)
    title: str = ""
    duration: float | None = None          # s; None: the motion's
    output_interval: float = 0.01          # s
    checkpoint_minutes: float = 5.0
    checkpoint_every: float | None = None  # s of simulated time
    max_rewinds: int = 3                   # returns to the last checkpoint after a lost material (rule 10)
    safety_factor: float = SAFETY_FACTOR
    base_dir: Path = field(default_factory=Path.cwd)
    text: str = ""                         # the TOML text of the config as run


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
    R = RunConfig
    run_fields = dict(
        title=run.get("title", str, R.title),
        duration=run.get("duration", float, R.duration, *positive),
        output_interval=run.get("output_interval", float, R.output_interval, *positive),
        checkpoint_minutes=run.get("checkpoint_minutes", float, R.checkpoint_minutes, *positive),
        checkpoint_every=run.get("checkpoint_every", float, R.checkpoint_every, *positive),
        max_rewinds=run.get("max_rewinds", int, R.max_rewinds, lambda v: v >= 0, "must be >= 0"),
        safety_factor=run.get("time_step_safety", float, R.safety_factor, lambda v: 0 < v <= 1, "must be in (0, 1]"))
    run.finish()
    mesh = _mesh(top.sub("mesh"), base_dir)
    sections = dict(mesh=mesh, soil=_soil(top.sub("soil")),
                    water=_water(top.sub("water"), _zone_count(mesh)) if "water" in data else None,
                    motion=_motion(top.sub("motion"), base_dir) if "motion" in data else None,
                    boundary=_boundary(top.sub("boundary")), damping=_damping(top.sub("damping")),
                    equilibrium=_equilibrium(top.sub("equilibrium")),
                    output=_output(top.sub("output"), _zone_count(mesh), run_fields["duration"]))
    if sections["water"] is not None and sections["soil"].density <= sections["water"].density:
        raise ConfigError(f"[soil] density = {sections['soil'].density}: must exceed the water density "
                          f"{sections['water'].density} kg/m3 (saturated density)")
    material = data.get("material", {})
    if not isinstance(material, dict):
        raise ConfigError(f"[material] must be a table, got {material!r}")
    top.allow("material")
    engines[engine].validate(material)
    top.finish()
    if run_fields["duration"] is None and sections["motion"] is None:
        raise ConfigError("[run] duration is missing (needed when there is no [motion])")
    return RunConfig(engine=engine, material=material, base_dir=Path(base_dir), text=text, **run_fields, **sections)


def _mesh(t: Table, base_dir) -> MeshConfig:
    M = MeshConfig
    kind = t.choice("kind", ("column", "box", "file"), M.kind)
    if kind == "column":
        mesh = M(kind, zones=t.get("zones", int, M.zones, *positive), zone_size=_lengths(t, "zone_size", M.zone_size))
    elif kind == "box":
        counts = t.get("counts", list, MISSING, lambda v: len(v) == 3 and all(
            isinstance(c, int) and c > 0 for c in v), "must be three positive integers")
        size = _lengths(t, "size", MISSING)
        for axis, length, n in zip("xyz", size, counts):
            if not ZONE_SIZE[0] <= length / n <= ZONE_SIZE[1]:
                raise ConfigError(f"[mesh] size = {list(size)} with counts = {counts}: zone size "
                                  f"{length / n:g} m along {axis} is outside the plausible range "
                                  f"[{ZONE_SIZE[0]:g}, {ZONE_SIZE[1]:g}] m")
        mesh = M(kind, counts=tuple(counts), size=size)
    else:
        f = t.get("file", str)
        mesh = M(kind, file=str(data_files.resolve(f, base_dir)))
        if not Path(mesh.file).is_file():
            raise ConfigError(f"[mesh] file = {f!r}: file not found ({mesh.file})")
    t.finish()
    return mesh


def _soil(t: Table) -> SoilConfig:
    S = SoilConfig
    soil = S(density=t.get("density", float, S.density, *DENSITY), k0=t.get("k0", float, S.k0, *positive))
    t.finish()
    return soil


FACE_SETS = ("xmin", "xmax", "ymin", "ymax", "zmin", "zmax")   # of column and box meshes


def _zone_count(mesh: MeshConfig) -> int | None:
    if mesh.kind == "column":
        return mesh.zones
    return int(mesh.counts[0] * mesh.counts[1] * mesh.counts[2]) if mesh.kind == "box" else None


def _water(t: Table, n_zones: int | None = None) -> WaterConfig:
    W = WaterConfig
    water = dict(table=t.get("table", float, W.table),
                 biot_modulus=t.get("biot_modulus", float, W.biot_modulus,
                                    lambda v: v == 0 or BIOT[0] <= v <= BIOT[1],
                                    f"must be 0 (no coupling) or in the plausible range [{BIOT[0]:g}, {BIOT[1]:g}] Pa"),
                 biot_coefficient=t.get("biot_coefficient", float, W.biot_coefficient, *fraction),
                 density=t.get("density", float, W.density, *DENSITY),
                 drainage=t.choice("drainage", ("undrained", "flow"), W.drainage))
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
    f = t.get("file", str)
    motion_file = data_files.resolve(f, base_dir)
    if not motion_file.is_file():
        raise ConfigError(f"[motion] file = {f!r}: file not found ({motion_file})")
    motion = M(file=str(motion_file),
               units=t.choice("units", ("g", "m/s2", "cm/s2"), M.units),
               pga=t.get("pga", float, M.pga, lambda v: 0 < v <= PGA_MAX,
                         f"must be in (0, {PGA_MAX:g}] g (plausible range)"),
               window=t.get("window", list, M.window, lambda v: len(v) == 2 and 0 <= v[0] < v[1],
                            "must be [start, end] seconds with 0 <= start < end"),
               strongest=t.get("strongest", float, M.strongest, *positive),
               taper=t.get("taper", float, M.taper, *non_negative),
               direction=t.choice("direction", ("x", "y", "z"), M.direction),
               baseline=t.get("baseline", bool, M.baseline),
               apply=t.choice("apply", ("velocity", "acceleration"), M.apply))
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
    base = t.choice("base", ("rigid", "compliant"), B.base)
    lateral = t.choice("lateral", ("tied", "pressure", "fixed"), B.lateral)
    rock = {}
    if base == "compliant":
        rock["rock_density"] = t.get("rock_density", float, MISSING, *DENSITY)
        rock["rock_vs"] = t.get("rock_vs", float, MISSING, *positive)
        rock["rock_vp"] = t.get("rock_vp", float, 2.0 * rock["rock_vs"], *positive)
    t.finish()
    return B(base, lateral, **rock)


def _damping(t: Table) -> DampingConfig:
    D = DampingConfig
    kind = t.choice("kind", ("rayleigh", "local", "none"), D.kind)
    values = {}
    if kind == "rayleigh":
        values["ratio"] = t.get("ratio", float, D.ratio, lambda v: 0 <= v < 1, "must be in [0, 1)")
        values["frequency"] = t.get("frequency", float, D.frequency, *positive)
    elif kind == "local":
        values["coefficient"] = t.get("coefficient", float, D.coefficient, lambda v: 0 <= v < 1, "must be in [0, 1)")
    t.finish()
    return D(kind, **values)


def _equilibrium(t: Table) -> EquilibriumConfig:
    E = EquilibriumConfig
    eq = E(ratio=t.get("ratio", float, E.ratio, *positive), max_steps=t.get("max_steps", int, E.max_steps, *positive))
    t.finish()
    return eq


def _lengths(table: Table, key, default) -> tuple:
    """Three lengths (m); zone sizes must be plausible (ZONE_SIZE)."""
    value = table.get(key, list, default, lambda v: len(v) == 3 and all(
        isinstance(c, (int, float)) and not isinstance(c, bool) and c > 0 for c in v),
        "must be three numbers > 0 (m)")
    if key == "zone_size" and not all(ZONE_SIZE[0] <= c <= ZONE_SIZE[1] for c in value):
        raise ConfigError(f"[{table.name}] {key} = {value!r}: outside the plausible range "
                          f"[{ZONE_SIZE[0]:g}, {ZONE_SIZE[1]:g}] m")
    return tuple(float(c) for c in value)
