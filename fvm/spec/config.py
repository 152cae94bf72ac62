"""Run configuration (TOML), validated before any work starts, into the typed sections of
:mod:`fvm.spec.sections`.

Every error names the key and the value: ``ConfigError: [motion] pga = -0.8: must be > 0``.
Units: SI except where a key says otherwise (``pga`` in g). A config may ``extends`` another and
``--set table.key=value`` changes one key (:mod:`fvm.spec.sources`). See configs/*.toml. The
parsers read each key through its field's metadata (:func:`fvm.spec.keys.read_key`).
"""
from __future__ import annotations

import dataclasses
from pathlib import Path

from ..material.registry import available_engines
from ..material.schema import MISSING, ConfigError, Table
from . import data as data_files
from . import sources
from .keys import read_key
from .ranges import BIOT, PERMEABILITY, PGA_UNUSUAL, ZONE_SIZE
from .sections import (BoundaryConfig, DampingConfig, EquilibriumConfig, LayerConfig, MeshConfig, MotionConfig,
                       OutputConfig, RUN_KEYS, RunConfig, SoilConfig, WaterConfig)

__all__ = ["ConfigError", "RunConfig", "load", "parse"]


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
    run_fields = {k: read_key(run, RunConfig, k) for k in RUN_KEYS}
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
    kind = read_key(t, M, "kind")
    if layered and kind != "column":
        raise ConfigError(f'[mesh] kind = "{kind}" with [[layer]]: layers build a column (kind = "column")')
    if kind == "column":
        if layered and "zones" in t.data:
            raise ConfigError(f"[mesh] zones = {t.data['zones']!r}: not with [[layer]] (each layer gives its zones)")
        mesh = M(kind, zones=M.zones if layered else read_key(t, M, "zones"), zone_size=_zone_size(t, "zone_size"))
    elif kind == "box":
        counts = t.get("counts", list, MISSING, lambda v: len(v) == 3 and all(
            isinstance(c, int) and c > 0 for c in v), "must be three positive integers",
            need='zones along x, y, z; needed with kind = "box"')
        size = tuple(float(c) for c in read_key(t, M, "size", required=True))
        for axis, length, n in zip("xyz", size, counts):
            if not ZONE_SIZE[0] <= length / n <= ZONE_SIZE[1]:
                raise ConfigError(f"[mesh] size = {list(size)} with counts = {counts}: zone size "
                                  f"{length / n:g} m along {axis} is outside the plausible range "
                                  f"[{ZONE_SIZE[0]:g}, {ZONE_SIZE[1]:g}] m")
        mesh = M(kind, counts=tuple(counts), size=size)
    else:
        f = read_key(t, M, "file", required=True)
        mesh = M(kind, file=str(data_files.resolve(f, base_dir)))
        if not Path(mesh.file).is_file():
            raise ConfigError(f"[mesh] file = {f!r}: file not found ({mesh.file})")
    t.finish()
    return mesh


def _soil(t: Table) -> SoilConfig:
    soil = SoilConfig(density=read_key(t, SoilConfig, "density"), k0=read_key(t, SoilConfig, "k0"))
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
        thickness = read_key(t, L, "thickness", required=True)
        if "zones" in item and "zone_size" in item:
            raise ConfigError(f"[layer {i + 1}] zones and zone_size: give one of them, not both")
        if "zones" in item:
            zones = read_key(t, L, "zones")
        else:
            dz = read_key(t, L, "zone_size", default=mesh.zone_size[2])
            zones = round(thickness / dz)
            if zones < 1 or abs(zones * dz - thickness) > 1e-6 * thickness:
                raise ConfigError(f"[layer {i + 1}] thickness = {thickness:g} m with zone height {dz:g} m: not a "
                                  f"whole number of zones ({thickness / dz:.4g}); give zones or another zone_size")
        if not ZONE_SIZE[0] <= thickness / zones <= ZONE_SIZE[1]:
            raise ConfigError(f"[layer {i + 1}] thickness = {thickness:g} m in {zones} zones: zone height "
                              f"{thickness / zones:g} m outside the plausible range [{ZONE_SIZE[0]:g}, {ZONE_SIZE[1]:g}] m")
        own = read_key(t, L, "material")
        merged = sources.merge(material, own)
        try:
            engine.validate(merged)
        except ConfigError as exc:
            raise ConfigError(f"[layer {i + 1}] {exc} (the layer's material: [material] with its [layer.material] "
                              f"over it)") from None
        layers.append(L(thickness=thickness, zones=int(zones), density=read_key(t, L, "density", default=soil.density),
                        k0=read_key(t, L, "k0", default=soil.k0), name=read_key(t, L, "name", default=f"layer {i + 1}"),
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
    water = {k: read_key(t, W, k) for k in ("table", "biot_modulus", "biot_coefficient", "density", "drainage")}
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
    f = read_key(t, M, "file", required=True)
    motion_file = data_files.resolve(f, base_dir)
    if not motion_file.is_file():
        raise ConfigError(f"[motion] file = {f!r}: file not found ({motion_file})")
    motion = M(file=str(motion_file), **{k: read_key(t, M, k) for k in (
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
    base, lateral = read_key(t, B, "base"), read_key(t, B, "lateral")
    rock = {}
    if base == "compliant":
        rock["rock_density"] = read_key(t, B, "rock_density", required=True)
        rock["rock_vs"] = read_key(t, B, "rock_vs", required=True)
        rock["rock_vp"] = read_key(t, B, "rock_vp", default=2.0 * rock["rock_vs"])
    else:
        given = [k for k in ("rock_density", "rock_vs", "rock_vp") if k in t.data]
        if given:
            raise ConfigError(f'[boundary] {given[0]} = {t.data[given[0]]!r}: needs base = "compliant" (base is '
                              f'"{base}": the record is the base\'s own motion, there is no rock half-space)')
    t.finish()
    return B(base, lateral, **rock)


def _damping(t: Table) -> DampingConfig:
    D = DampingConfig
    kind = read_key(t, D, "kind")
    names = {"rayleigh": ("ratio", "frequency"), "local": ("coefficient",)}.get(kind, ())
    values = {k: read_key(t, D, k) for k in names}
    t.finish()
    return D(kind, **values)


def _equilibrium(t: Table) -> EquilibriumConfig:
    E = EquilibriumConfig
    eq = E(ratio=read_key(t, E, "ratio"), max_steps=read_key(t, E, "max_steps"))
    t.finish()
    return eq


def _zone_size(table: Table, key) -> tuple:
    """Three lengths (m); zone sizes must be plausible (ZONE_SIZE)."""
    value = read_key(table, MeshConfig, key)
    if not all(ZONE_SIZE[0] <= c <= ZONE_SIZE[1] for c in value):
        raise ConfigError(f"[{table.name}] {key} = {value!r}: outside the plausible range "
                          f"[{ZONE_SIZE[0]:g}, {ZONE_SIZE[1]:g}] m")
    return tuple(float(c) for c in value)

