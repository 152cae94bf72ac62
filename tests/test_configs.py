"""Every shipped config validates, and its motion file reads, before any work."""
from pathlib import Path

import pytest

from conftest import REPO
from fvm import config, run
from rev_yade.engine import initial_void_ratio

CONFIGS = sorted((REPO / "configs").glob("*.toml"))


@pytest.mark.parametrize("path", CONFIGS, ids=[p.name for p in CONFIGS])
def test_shipped_config_is_valid(path: Path):
    c = config.load(path)
    motion = run.prepare_motion(c)
    assert motion is None or motion.pga > 0
    if c.motion is not None and c.motion["pga"] is not None:
        assert motion.pga == pytest.approx(c.motion["pga"] * 9.80665, rel=0.05)  # baseline keeps the PGA


def test_rev_relative_density_goes_through_the_configured_void_ratio_limits():
    c = config.load(REPO / "configs/column_default_dem.toml")
    m = c.material
    assert initial_void_ratio(m) == pytest.approx(m["e_max"] - m["relative_density"] * (m["e_max"] - m["e_min"]))
    assert initial_void_ratio({"relative_density": 0.25}) == pytest.approx(1.0 - 0.25 * 0.4)  # Toyoura


@pytest.mark.parametrize("old, new, message", [
    ("e_max = 0.969", "e_max = 0.5", r"\[material\] e_max = 0.5: must be > e_min = 0.557"),
    ("e_min = 0.557", "e_min = -0.1", r"\[material\] e_min = -0.1: must be > 0"),
])
def test_rev_bad_void_ratio_limits_are_named(tmp_path, old, new, message):
    text = (REPO / "configs/column_default_dem.toml").read_text()
    path = tmp_path / "c.toml"
    path.write_text(text.replace(old, new).replace("../../shared", str(REPO.parent / "shared")))
    with pytest.raises(config.ConfigError, match=message):
        config.load(path)
