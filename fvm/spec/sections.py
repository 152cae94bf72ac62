"""The typed sections of a run configuration: one frozen dataclass per TOML table, each key a field
(fvm.spec.keys.key: unit, check, choices, needs, excludes, doc). Units SI except ``pga`` (g). Each
default has one owner: the field, or the core constant it names."""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from ..core.damping import LocalDamping
from ..core.hydro import WATER_DENSITY
from ..core.model import EQUILIBRIUM_MAX_STEPS, EQUILIBRIUM_RATIO, SAFETY_FACTOR
from ..material.schema import fraction, non_negative, positive
from .keys import key
from .ranges import BIOT, DENSITY, PERMEABILITY, PGA_MAX, PGA_UNUSUAL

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

