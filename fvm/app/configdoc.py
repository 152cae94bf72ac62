"""docs/config.md, generated from the typed config sections (fvm.spec.sections: each key's metadata) and the
engines' reference tables (fvm.material.registry.reference_of), so that it cannot drift from them:
``python -m fvm.app.configdoc > docs/config.md``; tests/test_config_doc.py fails when it is stale and
when the parser reads a key the reference does not list.
"""
from __future__ import annotations

from pathlib import Path

from ..material.registry import available_engines, reference_of, zone_keys_of
from ..material.schema import MISSING
from ..spec.keys import field_default, keys_of
from ..spec.sections import (RUN_KEYS, BoundaryConfig, DampingConfig, EquilibriumConfig, LayerConfig, MeshConfig,
                             MotionConfig, OutputConfig, RunConfig, SoilConfig, WaterConfig)

REPO = Path(__file__).resolve().parents[2]
EXAMPLES = ("configs/example_layered_s_wave_compliant.toml", "configs/example_user_record_ms2.toml")
SECTIONS = [("run", RunConfig, ("engine",) + RUN_KEYS), ("mesh", MeshConfig, None), ("soil", SoilConfig, None),
            ("[layer]", LayerConfig, None), ("water", WaterConfig, None), ("motion", MotionConfig, None),
            ("boundary", BoundaryConfig, None), ("damping", DampingConfig, None),
            ("equilibrium", EquilibriumConfig, None), ("output", OutputConfig, None)]
KINDS = {float: "number", int: "integer", str: "string", bool: "boolean", list: "list", dict: "table"}

INTRO = """# Config reference

Generated from the typed config sections (`fvm/spec/sections.py`: every key is a field whose metadata
holds its unit, check and dependencies, and the parser reads it through them) and the engines'
reference tables, by `python -m fvm.app.configdoc > docs/config.md`; `tests/test_config_doc.py` fails
when this file is stale or when the parser reads a key it does not list.

A config is TOML. Units are SI (m, s, Pa, kg/m3) except `[motion] pga`, in g. `extends = "other.toml"`
(relative to the extending file) takes another config and replaces the keys given: tables merge key by
key, any other value (numbers, strings, lists, the `[[layer]]` array) is replaced whole. `--set
table.key=value` changes one key of a `run`, `check`, `compare` or `estimate`. Every value is checked
before any work; an error names the table, the key and the value (`[motion] pga = -0.8: must be in (0,
5] g (plausible range)`), a missing key its unit and why it is needed. `python -m fvm check CONFIG`
prints what the config resolves to (the record, its units, raw and scaled PGA, window, the host's dt
and steps, the layers) and the warnings (`warning: ...`): a text record read as g by default, a
`pga` above 1.5 g, a box shaken horizontally with a lateral condition that carries no shear.
Combinations that cannot work are errors, with the reason: horizontal shaking of a column with
`lateral = "pressure"` (the faces carry no shear) or `"fixed"` (its nodes cannot move along the
shaking).

**Files** (`[motion] file`, `[mesh] file`): a path starting with `./` or `../` is relative to the
config's folder, an absolute path is taken as it is, any other path is relative to the data root
(the repository's `data/`, or `$GEOMS_DATA`): `file = "ground_motions/RSN765_LOMAP_G01090.AT2"`.

**Records** (`[motion] file`): PEER AT2 (the NGA header `NPTS= 7999, DT= .0050 SEC` or the older
`4096 0.0100 NPTS, DT`; units from the header: `UNITS OF G`, `CM/S/S`, `M/S/S`), or two-column text
`time acceleration` (`#` comments; optionally after one `NPTS DT` line or one title line), read as
**g unless `[motion] units` says otherwise** (`check` warns when it is not given). The first sample is
put at t = 0. The window's record time is kept (results.h5 `record_time_offset`; figures are drawn in
record time).

**Base**: `base = "rigid"` prescribes the record as the base's own motion (a *within* motion);
`base = "compliant"` puts Lysmer dashpots of an elastic rock half-space (`rock_density`, `rock_vs`,
`rock_vp`) under the column and takes the record as the rock's **outcrop** motion (the incident wave is
half of it), as DEEPSOIL's and pystrata's elastic base do.
"""

LAYERS = """
**Layers** (`[[layer]]`, from the top down; numbered from 1 in messages): each gives its thickness and
zones (or zone height), its density and K0 (default `[soil]`'s) and a `[layer.material]` table over
the top `[material]` (which then holds what the layers share). `[mesh]` gives the plan size
(`zone_size[0:2]`) and, in `zone_size[2]`, the zone height of a layer that gives neither `zones` nor
`zone_size`; `[mesh] zones` is the layers' sum (not given). The geostatic state is built per layer:
sigma'_v(z) = the integral of rho g over the layers above less alpha times the hydrostatic pore pressure
below the water table (anywhere: zones whose centre is above it are dry, Biot modulus 0),
sigma'_h = K0(layer) sigma'_v. A uniform column written as one layer gives today's results.h5 bit for
bit (tests/test_layered_column.py).

*What may vary per layer.* Every key of the engine's `[material]` may. Layers that differ only in
the engine's per-zone keys (marked *per zone* below: the initial density) share one material, which
gets them zone by zone; layers that differ in any other key get a material each (fvm.material.
composite.ZoneGroups): for P2PSand and elasticity that costs nothing; for the DEM engine each such
layer gets its own REV pool (its own workers: `n_particles`, `scale`, `boundary`, `damping`, ... per
layer), stepped one after the other, with the `local` backend only (one MPI world serves one pool),
and `python -m fvm estimate` predicts one pool only (it refuses such a config).
"""


def _cell(text) -> str:
    return str(text).replace("|", "\\|").replace("\n", " ")


def _range(m) -> str:
    if m["choices"]:
        return ", ".join(f"`{c}`" for c in m["choices"])
    check = m["check"]
    why = check[1] if check else ""
    return why.removeprefix("must be ").replace("outside the plausible range", "plausible range")


def _default(f, m) -> str:
    if m["shown"] is not None:
        return m["shown"]
    d = field_default(f)
    if d is MISSING:
        return "required"
    if d is None:
        return "none"
    if isinstance(d, str):
        return f'"{d}"'
    if isinstance(d, tuple):
        return repr(list(d))
    return repr(d)


def section(name, cls, only=None) -> list[str]:
    head = f"## [{name}]" if not name.startswith("[") else f"## [{name}] (an array of tables)"
    lines = [head, "", "| key | type | unit | default | range / choices | needs | excludes | what |",
             "|---|---|---|---|---|---|---|---|"]
    fields = keys_of(cls)
    if only is not None:
        fields = [f for n in only for f in fields if f.name == n]
    for f in fields:
        m = f.metadata
        lines.append("| " + " | ".join(_cell(x) for x in (
            f"`{m['name'] or f.name}`", KINDS.get(m["kind"], m["kind"]), m["unit"], _default(f, m), _range(m),
            m["needs"], m["excludes"], m["doc"])) + " |")
    return lines


def engines() -> list[str]:
    lines = ["## [material]: the engine's own keys", "",
             "Validated by the engine named in `[run] engine`; *per zone*: layers that differ only in these share "
             "one material (see Layers).", ""]
    for name, engine in sorted(available_engines().items()):
        per_zone = zone_keys_of(engine)
        lines += [f"### engine `{name}`", "", "| key | type | unit | default | range | per zone | what |",
                  "|---|---|---|---|---|---|---|"]
        for r in reference_of(engine):
            lines.append("| " + " | ".join(_cell(x) for x in (
                f"`{r['key']}`", r["kind"], r["unit"], r["default"], r["range"],
                "yes" if r["per_zone"] else "", r["doc"])) + " |")
        if per_zone:
            lines.append(f"\nPer zone: {', '.join(f'`{k}`' for k in per_zone)}.")
        lines.append("")
    return lines


def markdown() -> str:
    out = [INTRO]
    for name, cls, only in SECTIONS:
        out += section(name, cls, only) + [""]
        if name == "[layer]":
            out += [LAYERS]
    out += engines()
    out += ["## Examples", ""]
    for path in EXAMPLES:
        out += [f"`{path}`:", "", "```toml", (REPO / path).read_text().rstrip(), "```", ""]
    return "\n".join(out).rstrip() + "\n"


if __name__ == "__main__":
    print(markdown(), end="")
