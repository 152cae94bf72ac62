"""Malformed inputs are rejected before any work, naming the problem; nothing written is damaged."""
import hashlib
import subprocess
import sys

import pytest

from conftest import DATA, REPO
from fvm.spec import config

GOOD = f"""
[run]
engine = "elastic"
duration = 0.05
[mesh]
zones = 3
[material]
shear_modulus = 50e6
poisson = 0.3
[motion]
file = "{DATA / 'ground_motions' / 'RSN763_LOMAP_GIL067.AT2'}"
pga = 0.5
"""


def with_change(old, new):
    assert old in GOOD
    return GOOD.replace(old, new)


BAD = [
    (with_change("pga = 0.5", "pga = -0.8"), r"\[motion\] pga = -0.8: must be in \(0, 5\] g"),
    # plausible ranges of physical inputs (issue 12)
    (with_change("pga = 0.5", "pga = 1e9"), r"\[motion\] pga = 1000000000.0: must be in \(0, 5\] g"),
    (with_change("zones = 3", "zones = 3\nzone_size = [1.0, 1.0, 1e-4]"),
     r"\[mesh\] zone_size = \[1.0, 1.0, 0.0001\]: outside the plausible range \[0.001, 1000\] m"),
    (with_change("zones = 3", "zones = 3\nzone_size = [2e3, 1.0, 1.0]"), r"\[mesh\] zone_size = .*\[0.001, 1000\] m"),
    (with_change('zones = 3', 'kind = "box"\ncounts = [2, 2, 2]\nsize = [1e4, 1.0, 1.0]'),
     r"\[mesh\] size = .* zone size 5000 m along x is outside the plausible range"),
    (GOOD + "\n[soil]\ndensity = 100.0\n", r"\[soil\] density = 100.0: outside the plausible range \[500, 5000\] kg/m3"),
    (GOOD + "\n[soil]\ndensity = 9000.0\n", r"\[soil\] density = 9000.0: outside the plausible range"),
    (GOOD + "\n[water]\nbiot_modulus = 1e12\n", r"\[water\] biot_modulus = 1000000000000.0: must be 0 \(no coupling\) "
                                                  r"or in the plausible range \[100000, 1e\+11\] Pa"),
    (GOOD + "\n[water]\nbiot_modulus = 1e3\n", r"\[water\] biot_modulus = 1000.0: .*\[100000, 1e\+11\] Pa"),
    (with_change("pga = 0.5", "pga = 0.5\ntaper = -0.1"), r"\[motion\] taper = -0.1: must be >= 0"),
    (with_change("pga = 0.5", "pga = 0"), r"\[motion\] pga = 0"),
    (with_change("zones = 3", "zones = 0"), r"\[mesh\] zones = 0: must be > 0"),
    (with_change('engine = "elastic"', 'engine = "flac"'), r"\[run\] engine = 'flac': must be one of"),
    (with_change("RSN763_LOMAP_GIL067.AT2", "NOPE.AT2"), r"\[motion\] file = .*NOPE.AT2.*not found"),
    (with_change("poisson = 0.3", "poisson = 0.6"), r"\[material\] poisson = 0.6"),
    (with_change("shear_modulus = 50e6", "shear_modulus = -1.0"), r"\[material\] shear_modulus = -1.0"),
    (with_change("zones = 3", "zones = 3\nzone_size = [1.0, 0.0, 1.0]"), r"\[mesh\] zone_size"),
    (with_change("zones = 3", "zones = 'ten'"), r"\[mesh\] zones = 'ten': must be an integer"),
    (with_change("[run]", "[run]\ndurations = 3.0"), r"\[run\] unknown key 'durations'"),
    (with_change("pga = 0.5", "pga = 0.5\nwindow = [5.0, 2.0]"), r"\[motion\] window = \[5.0, 2.0\]"),
    (GOOD + "\n[damping]\nkind = 'rayleigh'\nratio = 1.5\n", r"\[damping\] ratio = 1.5"),
    (GOOD + "\n[soil]\ndensity = 900.0\n[water]\ntable = 3.0\n", r"\[soil\] density = 900.0"),
    (GOOD + "\n[boundary]\nbase = 'compliant'\n", r"\[boundary\] rock_density is missing"),
    ("[run\nengine=", r"not valid TOML"),
]


@pytest.mark.parametrize("text, message", BAD, ids=[m[:30] for _, m in BAD])
def test_bad_config_rejected(tmp_path, text, message):
    path = tmp_path / "c.toml"
    path.write_text(text)
    with pytest.raises(config.ConfigError, match=message):
        config.load(path)


def test_data_files_resolve_against_the_data_root_or_the_config_folder(tmp_path, monkeypatch):
    record = DATA / "ground_motions" / "RSN765_LOMAP_G01090.AT2"
    text = GOOD.replace(str(DATA / "ground_motions" / "RSN763_LOMAP_GIL067.AT2"), "{file}")
    (tmp_path / "c.toml").write_text(text.format(file="ground_motions/RSN765_LOMAP_G01090.AT2"))
    assert config.load(tmp_path / "c.toml").motion.file == str(record)      # the repository's data/
    root = tmp_path / "elsewhere"
    (root / "ground_motions").mkdir(parents=True)
    (root / "ground_motions" / "RSN765_LOMAP_G01090.AT2").write_bytes(record.read_bytes())
    monkeypatch.setenv("GEOMS_DATA", str(root))
    assert config.load(tmp_path / "c.toml").motion.file == str(root / "ground_motions" / "RSN765_LOMAP_G01090.AT2")
    (tmp_path / "mine.AT2").write_bytes(record.read_bytes())
    (tmp_path / "c.toml").write_text(text.format(file="./mine.AT2"))           # next to the config
    assert config.load(tmp_path / "c.toml").motion.file == str(tmp_path / "mine.AT2")


def test_good_config_accepted(tmp_path):
    path = tmp_path / "c.toml"
    path.write_text(GOOD)
    c = config.load(path)
    assert c.motion.pga == 0.5 and c.mesh.zones == 3


@pytest.mark.parametrize("record, message", [
    ("PEER NGA\nLoma\nACCELERATION TIME SERIES IN UNITS OF G\nNPTS=   4, DT=   .0050 SEC\n 1. 2. 3.\n",
     "NPTS"),
    ("PEER NGA\nLoma\nACCELERATION TIME SERIES IN UNITS OF G\nNPTS=   2, DT=   -.0050 SEC\n 1. 2.\n", "DT"),
    ("PEER NGA\nLoma\nUNITS OF G\nNPTS=   2, DT=   .0050 SEC\n 1. abc\n", "abc"),
])
def test_bad_record_stops_the_run_before_work_and_keeps_old_results(tmp_path, record, message):
    out = tmp_path / "out"
    out.mkdir()
    old = out / "results.h5"
    old.write_bytes(b"previous results")
    digest = hashlib.sha256(old.read_bytes()).hexdigest()
    (tmp_path / "bad.AT2").write_text(record)
    cfg = tmp_path / "c.toml"
    cfg.write_text(GOOD.replace(str(DATA / "ground_motions" / "RSN763_LOMAP_GIL067.AT2"), str(tmp_path / "bad.AT2")))
    proc = subprocess.run([sys.executable, "-m", "fvm", "run", str(cfg), "--out", str(out)], cwd=REPO,
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2
    assert "bad.AT2" in proc.stderr and message in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1  # one line, no traceback
    assert hashlib.sha256(old.read_bytes()).hexdigest() == digest
    assert sorted(p.name for p in out.iterdir()) == ["results.h5"]
