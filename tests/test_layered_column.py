"""Layered columns ([[layer]], issue 27): the geostatic state built per layer, per-layer material keys,
and a uniform column written as one layer giving today's results.h5 bit for bit."""
import hashlib
import tomllib

import h5py
import numpy as np
import pytest

from conftest import REPO
from fvm.spec import config, sources
from fvm.core.flow import GAMMA_G
from fvm.site.column import build_model

G = 9.81   # the host's gravity (fvm.core.model)


def one_layer(data: dict) -> dict:
    """A uniform column config rewritten as one [[layer]]: thickness, zones, density, K0 and material."""
    out = {k: v for k, v in data.items() if k not in ("soil", "material")}
    mesh = dict(out["mesh"])
    zones = mesh.pop("zones")
    out["mesh"] = mesh
    out["layer"] = [{"thickness": zones * mesh["zone_size"][2], "zones": zones, "density": data["soil"]["density"],
                     "k0": data["soil"]["k0"], "material": data["material"]}]
    return out


def datasets(path) -> dict:
    out = {}
    with h5py.File(path, "r") as f:
        f.visititems(lambda name, obj: out.__setitem__(name, hashlib.sha256(obj[()].tobytes()).hexdigest())
                     if isinstance(obj, h5py.Dataset) else None)
    return out


def test_a_uniform_column_written_as_one_layer_gives_todays_results_bit_for_bit(tmp_path):
    import fvm
    shipped = REPO / "configs/column_default_p2psand.toml"
    data = tomllib.loads(shipped.read_text())
    layered = one_layer(data)
    assert "layer" in layered and "zones" not in layered["mesh"]
    short = ["run.duration=0.1"]
    a = fvm.run(shipped, tmp_path / "today", overrides=short)
    b = fvm.run(layered, tmp_path / "layer", overrides=short, base_dir=shipped.parent)
    ha, hb = datasets(a / "results.h5"), datasets(b / "results.h5")
    assert len(ha) >= 20 and set(ha) == set(hb)
    assert {k for k in ha if ha[k] != hb[k]} == set()
    assert fvm.read(b)["attrs"]["layers"] and "layers" not in fvm.read(a)["attrs"]


def test_the_comparison_sees_a_changed_layer(tmp_path):
    """The hashes differ when the one layer's density differs by one part in 1e6 (the test can fail)."""
    data = one_layer(tomllib.loads((REPO / "configs/column_default_p2psand.toml").read_text()))
    c = config.parse(data, base_dir=REPO / "configs")
    data["layer"][0]["density"] *= 1 + 1e-6
    d = config.parse(data, base_dir=REPO / "configs")
    assert not np.array_equal(build_model(c).effective_stress, build_model(d).effective_stress)


THREE = """
[run]
engine = "p2psand"
duration = 0.01
[mesh]
zone_size = [1.0, 1.0, 1.0]
[soil]
density = 1950.0
k0 = 0.5
[material]
relative_density = 0.6
[[layer]]
name = "loose fill"
thickness = 3.0
zones = 3
density = 1800.0
k0 = 0.45
[layer.material]
relative_density = 0.3
[[layer]]
thickness = 4.0
[[layer]]
thickness = 3.0
zone_size = 0.5
density = 2050.0
k0 = 0.6
[layer.material]
relative_density = 0.8
[water]
table = 8.5
[boundary]
lateral = "pressure"
"""


def parse(text=THREE):
    return config.parse(tomllib.loads(text), base_dir=REPO / "configs", text=text)


def test_the_geostatic_state_is_built_per_layer():
    """sigma'_v = the integral of rho g over the layers above less the hydrostatic pore pressure below
    the table (at 8.5 m, inside the top layer), sigma'_h = K0 of the zone's layer times sigma'_v; zones
    above the table are dry; each layer's zones get its density and relative density."""
    c = parse()
    model = build_model(c)
    z = model.mesh.zone_centroids()[:, 2]
    assert model.mesh.n_zones == 6 + 4 + 3 and np.allclose(np.diff(model.mesh.nodes[model.mesh.node_sets["zmin"], 2]), 0)
    tops = np.array([10.0, 7.0, 3.0])              # layer tops (m), top down
    rho = np.array([1800.0, 1950.0, 2050.0])
    k0 = np.array([0.45, 0.5, 0.6])
    layer = np.searchsorted(-tops, -z, side="right") - 1
    bottoms = np.array([7.0, 3.0, 0.0])
    above = (np.clip(tops[None, :] - np.maximum(z[:, None], bottoms[None, :]), 0, None) * rho).sum(1)
    sigma_v = G * above
    p = 1000.0 * GAMMA_G * np.maximum(8.5 - z, 0)
    np.testing.assert_allclose(-model.effective_stress[:, 2, 2], sigma_v - p, rtol=1e-12)
    np.testing.assert_allclose(-model.effective_stress[:, 0, 0], k0[layer] * (sigma_v - p), rtol=1e-12)
    np.testing.assert_allclose(model.pore_pressure(), p, rtol=1e-12, atol=1e-9)
    assert np.array_equal(model.density, rho[layer])
    assert np.array_equal(model.hydro.biot_modulus == 0, z > 8.5) and (z > 8.5).sum() == 1
    np.testing.assert_allclose(model.material.E, 1.0 - np.array([0.3, 0.6, 0.8])[layer] * 0.4)


def test_three_equal_layers_are_the_uniform_column():
    """Three layers of the same soil give the uniform column's geostatic state (to round-off) and mesh."""
    uniform = build_model(parse(THREE.split("[[layer]]")[0].replace("[mesh]", "[mesh]\nzones = 10")
                                + "[water]\ntable = 8.5\n[boundary]\nlateral = \"pressure\"\n"))
    same = THREE.split("[[layer]]")[0] + "".join(f"[[layer]]\nthickness = {h}\n" for h in (3.0, 4.0, 3.0)) \
        + "[water]\ntable = 8.5\n[boundary]\nlateral = \"pressure\"\n"
    layered = build_model(parse(same))
    np.testing.assert_allclose(layered.mesh.nodes, uniform.mesh.nodes, rtol=0, atol=1e-12)
    np.testing.assert_allclose(layered.effective_stress, uniform.effective_stress, rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(layered.external_force, uniform.external_force, rtol=1e-12, atol=1e-9)


def test_layers_that_differ_in_more_than_the_per_zone_keys_get_a_material_each():
    text = THREE.replace("relative_density = 0.8", "relative_density = 0.8\nsubstep_strain = 2e-5")
    model = build_model(parse(text))
    from fvm.material.composite import ZoneGroups
    m = model.material
    assert isinstance(m, ZoneGroups) and [len(z) for z, _ in m.groups] == [7, 6]
    assert m.groups[1][1].substep_strain == 2e-5 and np.array_equal(m.groups[1][0], np.arange(6))
    model.run(model.time + 20 * model.dt)   # steps through both materials
    assert np.all(np.isfinite(model.effective_stress))


@pytest.mark.parametrize("change, message", [
    (("relative_density = 0.3", "relative_density = 30.0"),
     r"\[layer 1\] \[material\] relative_density = 30.0: must be in \[0, 1\]"),
    (("thickness = 3.0\nzone_size = 0.5", "thickness = 3.0\nzone_size = 0.7"),
     r"\[layer 3\] thickness = 3 m with zone height 0.7 m: not a whole number of zones"),
    (("thickness = 4.0", "thickness = 4.0\nzones = 2\nzone_size = 2.0"), r"\[layer 2\] zones and zone_size: give one"),
    (("zone_size = [1.0, 1.0, 1.0]", "zones = 10\nzone_size = [1.0, 1.0, 1.0]"),
     r"\[mesh\] zones = 10: not with \[\[layer\]\]"),
    (("thickness = 4.0", "thickness = 4.0\ndensity = 900.0"),
     r"\[layer 2\] density = 900.0: must exceed the water density"),
    (("thickness = 4.0", "thickness = 4.0\nvs = 200.0"), r"\[layer 2\] unknown key 'vs'"),
    (("thickness = 4.0", "depth = 4.0"), r"\[layer 2\] thickness is missing \(m; needed by every layer\)"),
])
def test_layer_errors_name_the_layer_and_the_key(change, message):
    assert change[0] in THREE
    with pytest.raises(config.ConfigError, match=message):
        parse(THREE.replace(*change, 1))


def test_a_layered_config_reads_back_from_its_text():
    c = parse()
    assert tomllib.loads(sources.dumps(tomllib.loads(THREE))) == tomllib.loads(THREE)
    assert [la.name for la in c.layers] == ["loose fill", "layer 2", "layer 3"] and c.mesh.zones == 13


@pytest.mark.slow
@pytest.mark.yade
def test_the_layered_dem_column_runs_with_a_pool_per_rev_config(tmp_path):
    """configs/column_layered_dem.toml (300-sphere REVs, Dr 0.45 / 0.60 / 0.75, the dense layer's REVs
    with their own damping: two pools) for its first 0.05 s: each zone's REV at its layer's void ratio."""
    import fvm
    out = fvm.run(REPO / "configs/column_layered_dem.toml", tmp_path / "dem", overrides=["run.duration=0.05"],
                  figures=False)
    d = fvm.read(out)
    n = d["zones/porosity"][0]
    e = n / (1 - n)
    target = np.r_[np.full(4, 0.70), np.full(3, 0.76), np.full(3, 0.82)]   # zones bottom to top
    assert np.abs(e - target).max() < 0.01, e
    assert np.all(np.isfinite(d["zones/effective_stress"])) and d["time"][-1] == pytest.approx(0.05, abs=0.006)
