"""Every shipped config validates, and its motion file reads, before any work."""
from pathlib import Path

import numpy as np
import pytest

from conftest import REPO
from fvm.spec import config
from fvm.site.column import prepare_motion
from fvm.site.motion import AT_REST
from rev_yade.engine import initial_void_ratio

CONFIGS = sorted((REPO / "configs").glob("*.toml"))


@pytest.mark.parametrize("path", CONFIGS, ids=[p.name for p in CONFIGS])
def test_shipped_config_is_valid(path: Path):
    c = config.load(path)
    motion = prepare_motion(c)
    assert motion is None or motion.pga > 0
    if c.motion is not None and c.motion.pga is not None:
        assert motion.pga == pytest.approx(c.motion.pga * 9.80665, rel=1e-12)  # scaled after the baseline
    if motion is not None:   # starts and ends at rest: no step of acceleration at either end (issue 12);
        a, peak = np.abs(motion.acc), motion.pga   # a whole record's end already at rest is not ramped
        at_rest = 1e-9 if c.motion.window or c.motion.strongest else AT_REST
        assert a[0] <= at_rest * peak and a[-1] <= at_rest * peak
        ends = np.r_[motion.acc[:11], motion.acc[-11:]]
        assert np.abs(np.diff(ends)).max() < 0.05 * peak


def test_paper_configs_use_the_papers_record():
    for name in ("column_default_p2psand", "column_default_dem", "column_p2psand_dr60", "column_p2psand_dr25",
                 "column_dem_dr60", "column_dem_dr25"):
        c = config.load(REPO / "configs" / f"{name}.toml")
        assert c.motion.file.endswith("RSN765_LOMAP_G01090.AT2"), name
        assert "Gilroy Array #1" in prepare_motion(c).name


def test_rev_relative_density_goes_through_the_configured_void_ratio_limits():
    m = config.load(REPO / "configs/column_default_dem.toml").material
    assert "e_min" not in m and initial_void_ratio(m) == pytest.approx(1.0 - 0.6 * 0.4)   # the paper's e0
    assert initial_void_ratio({"relative_density": 0.25}) == pytest.approx(1.0 - 0.25 * 0.4)  # Toyoura
    own = {"relative_density": 0.6, "e_min": 0.557, "e_max": 0.969}   # a REV's own limits, if chosen
    assert initial_void_ratio(own) == pytest.approx(0.969 - 0.6 * (0.969 - 0.557))


@pytest.mark.parametrize("limits, message", [
    ("e_min = 0.557\ne_max = 0.5", r"\[material\] e_max = 0.5: must be > e_min = 0.557"),
    ("e_min = -0.1", r"\[material\] e_min = -0.1: must be > 0"),
])
def test_rev_bad_void_ratio_limits_are_named(tmp_path, limits, message):
    text = (REPO / "configs/column_default_dem.toml").read_text()
    path = tmp_path / "c.toml"
    path.write_text(text.replace("relative_density = 0.60", f"relative_density = 0.60\n{limits}"))
    with pytest.raises(config.ConfigError, match=message):
        config.load(path)


@pytest.mark.parametrize("variant, changed", [
    ("column_default_dem_at_rest", {"motion": {"pga": 0.0001}}),
    ("column_default_dem_damping0", {"material": {"damping": 0.0}}),
    ("column_default_dem_damping02", {"material": {"damping": 0.2}}),
])
def test_variants_are_the_default_dem_column_plus_their_changes(variant, changed):
    import tomllib

    from fvm.spec import sources
    base = tomllib.loads((REPO / "configs/column_default_dem.toml").read_text())
    data, text = sources.read(REPO / "configs" / f"{variant}.toml")
    expected = sources.merge(base, {**changed, "run": {"title": data["run"]["title"]}})
    assert data == expected and tomllib.loads(text) == expected   # the text it runs as reads back exactly


def test_set_overrides_one_key_and_is_validated_like_the_file(tmp_path):
    c = config.load(REPO / "configs/column_default_dem.toml", overrides=["material.damping=0.2", "run.engine=rev_yade"])
    assert c.material["damping"] == 0.2 and "--set material.damping=0.2" in c.text
    with pytest.raises(config.ConfigError, match=r"\[material\] unknown key 'dampin'"):
        config.load(REPO / "configs/column_default_dem.toml", overrides=["material.dampin=0.2"])
    with pytest.raises(config.ConfigError, match=r"\[motion\] pga = -1.0"):
        config.load(REPO / "configs/column_default_dem.toml", overrides=["motion.pga=-1.0"])
    with pytest.raises(config.ConfigError, match="expected table.key=value"):
        config.load(REPO / "configs/column_default_dem.toml", overrides=["material.damping"])


def test_extends_loops_and_missing_bases_are_named(tmp_path):
    (tmp_path / "a.toml").write_text('extends = "b.toml"\n')
    (tmp_path / "b.toml").write_text('extends = "a.toml"\n')
    with pytest.raises(config.ConfigError, match="extends itself"):
        config.load(tmp_path / "a.toml")
    (tmp_path / "c.toml").write_text('extends = "nope.toml"\n')
    with pytest.raises(config.ConfigError, match="nope.toml"):
        config.load(tmp_path / "c.toml")


def test_a_run_with_overrides_keeps_the_config_it_ran_and_resumes_from_it(tmp_path):
    from fvm.app import run
    from fvm.io import results
    base = tmp_path / "base.toml"
    base.write_text('[run]\nengine = "elastic"\nduration = 0.02\n[mesh]\nzones = 3\n[material]\nshear_modulus = 50e6\n')
    (tmp_path / "v.toml").write_text('extends = "base.toml"\n[material]\npoisson = 0.25\n')
    out = run.run(tmp_path / "v.toml", tmp_path / "out", overrides=["run.output_interval=0.005"])
    ran = config.load(out / "config.toml")
    assert ran.material == {"shear_modulus": 50e6, "poisson": 0.25} and ran.output_interval == 0.005
    assert results.read(out / "results.h5")["attrs"]["config"] == (out / "config.toml").read_text()
    run.run(None, out, resume=True)   # the run's own config.toml is all resume needs


@pytest.mark.parametrize("sets,message", [
    (["output.microstructure=1"], r"\[output\] microstructure = 1: must be true or false"),
    (["output.snapshots=[0.3, 0.1]"], r"\[output\] snapshots = \[0.3, 0.1\]: the times must be distinct and ascending"),
    (['output.snapshots=[0.0, "later"]'], r'\[output\] snapshots = \[0.0, .later.\]: must be a list of times'),
    (["output.snapshots=[0.0, 9.0]", "run.duration=1.0"], r"9 s is after the end of the run"),
    (["output.snapshots=[0.0]", "output.snapshot_zones=[0, 10]"], r"snapshot_zones = \[0, 10\]: .* in \[0, 10\)"),
    (["output.snapshot_zones=[1]"], r"snapshot_zones = \[1\]: needs \[output\] snapshots"),
    (["output.fabric=true"], r"\[output\] unknown key 'fabric'"),
    (["material.launcher='/no/such/yade'"], r"\[material\] launcher = '/no/such/yade'"),
    (["material.launcher='yade'", "material.backend='mpi'"], r"applies to backend \"local\" only"),
])
def test_output_and_launcher_keys_are_validated(sets, message):
    with pytest.raises(config.ConfigError, match=message):
        config.load(REPO / "configs/column_default_dem.toml", overrides=sets)


def test_output_defaults_and_a_valid_table():
    c = config.load(REPO / "configs/column_default_dem.toml")
    assert c.output == config.OutputConfig() and not c.output.microstructure and c.output.snapshots == ()
    c = config.load(REPO / "configs/column_default_dem.toml", overrides=[
        "output.microstructure=true", 'output.snapshots=[0.0, 0.25, "end"]', "output.snapshot_zones=[9, 0, 5]"])
    assert c.output == config.OutputConfig(True, (0.0, 0.25, "end"), (0, 5, 9))


def test_an_engine_without_the_capability_is_named_before_any_work():
    from fvm.app.snapshots import check_capabilities
    from fvm.material import LinearElastic
    out = config.OutputConfig(microstructure=True)
    with pytest.raises(config.ConfigError, match=r"\[output\] microstructure = true: engine 'elastic' has no"):
        check_capabilities(LinearElastic(1e8, 0.3), out, "elastic")
    with pytest.raises(config.ConfigError, match=r"\[output\] snapshots = \[0.0\]: engine 'elastic' takes no"):
        check_capabilities(LinearElastic(1e8, 0.3), config.OutputConfig(snapshots=(0.0,)), "elastic")
