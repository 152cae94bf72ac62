"""docs/config.md and docs/results.md are generated (issue 27 items 2 and 5): stale files fail, and the
config reference lists every key the parser reads (the parser's own list of known keys, which an
unknown key's error gives, for each kind of section)."""
import re
import tomllib

import pytest

from conftest import REPO
from fvm.app import configdoc
from fvm.spec import config, keys
from fvm.io import datasets
from fvm.material.registry import available_engines, reference_of


def test_config_reference_is_generated_from_the_config_sections():
    assert (REPO / "docs/config.md").read_text() == configdoc.markdown(), \
        "docs/config.md is stale: python -m fvm.app.configdoc > docs/config.md"


def test_results_reference_is_generated_from_the_dataset_table():
    assert (REPO / "docs/results.md").read_text() == datasets.markdown(), \
        "docs/results.md is stale: python -m fvm.io.datasets > docs/results.md"


RECORD = "ground_motions/RSN765_LOMAP_G01090.AT2"
BASE = {"run": {"engine": "elastic", "duration": 0.1}, "mesh": {"zones": 3}, "material": {"shear_modulus": 5e7}}
VARIANTS = {   # section -> tables that make the parser read each of its keys
    "run": [{}],
    "mesh": [{"mesh": {"kind": "column"}}, {"mesh": {"kind": "box", "counts": [1, 1, 2], "size": [1.0, 1.0, 2.0]}}],
    "soil": [{}],
    "water": [{"water": {}}, {"water": {"drainage": "flow", "permeability": 1e-4}}],
    "motion": [{"motion": {"file": RECORD}}],
    "boundary": [{"boundary": {"base": "compliant", "rock_density": 2200.0, "rock_vs": 800.0}}],
    "damping": [{"damping": {"kind": "rayleigh"}}, {"damping": {"kind": "local"}}],
    "equilibrium": [{}],
    "layer 1": [{"layer": [{"thickness": 2.0}], "mesh": {}}],
}


def known_keys(section: str, tables: dict, engine_table: str | None = None) -> set[str]:
    """The keys the parser knows in ``section``: from the error an unknown key gets there."""
    data = {**BASE, **tables}
    data = {k: (dict(v) if isinstance(v, dict) else [dict(x) for x in v]) for k, v in data.items()}
    if section.startswith("layer"):
        data["layer"][0]["bogus_key"] = 1
    else:
        data.setdefault(engine_table or section, {})["bogus_key"] = 1
    with pytest.raises(config.ConfigError) as info:
        config.parse(data, base_dir=REPO / "configs")
    return set(re.search(r"\(known: ([^)]*)\)", str(info.value)).group(1).split(", "))


def documented(cls) -> set[str]:
    return {f.metadata["name"] or f.name for f in keys.keys_of(cls)}


@pytest.mark.parametrize("section", VARIANTS)
def test_every_key_the_parser_reads_is_in_the_reference(section):
    cls = {name.strip("[]"): c for name, c, _ in configdoc.SECTIONS}["layer" if section.startswith("layer") else section]
    listed = documented(cls) | ({"engine"} if section == "run" else set())
    for tables in VARIANTS[section]:
        missing = known_keys(section, tables) - listed - {"bogus_key"}
        assert not missing, f"[{section}] reads {sorted(missing)}, not in docs/config.md"


ENGINE_TABLES = {"elastic": {"shear_modulus": 5e7}, "p2psand": {"relative_density": 0.5},
                 "dm04": {"void_ratio": 0.8}, "rev_yade": {"relative_density": 0.5}}


@pytest.mark.parametrize("engine", sorted(ENGINE_TABLES))
def test_every_material_key_an_engine_reads_is_in_the_reference(engine):
    listed = {r["key"].split(".")[0] for r in reference_of(available_engines()[engine])}
    data = {**BASE, "run": {"engine": engine, "duration": 0.1}, "material": {**ENGINE_TABLES[engine], "bogus_key": 1}}
    with pytest.raises(config.ConfigError) as info:
        config.parse(data)
    known = set(re.search(r"\(known: ([^)]*)\)", str(info.value)).group(1).split(", ")) - {"bogus_key"}
    assert known <= listed, sorted(known - listed)


def test_the_reference_examples_are_valid_configs_and_the_layered_one_has_three_layers():
    for path in configdoc.EXAMPLES:
        c = config.load(REPO / path)
        assert tomllib.loads((REPO / path).read_text())
    layered = config.load(REPO / configdoc.EXAMPLES[0])
    assert len(layered.layers) == 3 and layered.boundary.base == "compliant" and layered.motion.direction == "x"
    assert config.load(REPO / configdoc.EXAMPLES[1]).motion.units == "m/s2"
    assert c.motion.file.endswith("gilroy1_090_ms2.txt")
