"""Whole runs through the CLI: results survive a kill; resume equals an unbroken run bit for bit
(every engine, DEM included: checkpoints reload the state they write, see fvm.run.save_checkpoint)."""
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from column_cases import DEM_MATERIAL
from conftest import DATA, REPO
from fvm import results, run

CONFIG = f"""
[run]
engine = "{{engine}}"
duration = {{duration}}
output_interval = 0.002
checkpoint_minutes = {{checkpoint}}
[mesh]
zones = 10
[material]
{{material}}
[water]
table = 10.0
biot_modulus = 2e8
[motion]
file = "{DATA / 'ground_motions' / 'RSN763_LOMAP_GIL067.AT2'}"
pga = 0.8
strongest = 6.0
[damping]
kind = "rayleigh"
ratio = 0.02
frequency = 5.0
{{extra}}
"""


MATERIALS = {"elastic": "shear_modulus = 30e6\npoisson = 0.3", "p2psand": "relative_density = 0.6",
             "rev_yade": DEM_MATERIAL}
# the DEM run uses the embedded default's packings (same zone stresses) and a short window
EXTRA = {"rev_yade": "[soil]\ndensity = 1950.0\nk0 = 0.5\n[equilibrium]\nratio = 1e-2\nmax_steps = 400"}
RESUME = {"elastic": (3.0, 300), "p2psand": (3.0, 300), "rev_yade": (0.03, 6)}  # duration (s), rows before kill


def start(tmp_path, name, duration, checkpoint, engine="elastic"):
    cfg = tmp_path / f"{name}.toml"
    cfg.write_text(CONFIG.format(duration=duration, checkpoint=checkpoint, engine=engine, material=MATERIALS[engine],
                                 extra=EXTRA.get(engine, "")))
    out = tmp_path / name
    env = {**os.environ, "HDF5_USE_FILE_LOCKING": "FALSE"}
    proc = subprocess.Popen([sys.executable, "-m", "fvm", "run", str(cfg), "--out", str(out)], cwd=REPO, env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    return cfg, out, proc


def kill_when(proc, condition, timeout=120):
    t0 = time.monotonic()
    while not condition():
        assert proc.poll() is None, f"run ended early: {proc.stderr.read()}"
        assert time.monotonic() - t0 < timeout
        time.sleep(0.05)
    proc.send_signal(signal.SIGKILL)
    proc.wait()


def rows(path):
    try:
        return results.n_rows(path)
    except (OSError, KeyError):
        return 0


def test_killed_run_leaves_readable_file(tmp_path):
    _, out, proc = start(tmp_path, "killed", 6.0, 60.0)
    kill_when(proc, lambda: rows(out / "results.h5") >= 400)
    data = results.read(out / "results.h5")
    n = len(data["time"])
    assert n >= 400 and np.all(np.diff(data["time"]) > 0)
    for key in ("nodes/acceleration", "zones/effective_stress", "zones/pore_pressure"):
        assert len(data[key]) == n and np.all(np.isfinite(data[key]))
    assert "[motion]" in data["attrs"]["config"]


@pytest.mark.parametrize("engine", ["elastic", "p2psand", pytest.param("rev_yade", marks=pytest.mark.yade)])
def test_resume_equals_unbroken_run(tmp_path, engine):
    duration, kill_rows = RESUME[engine]
    cfg, out, proc = start(tmp_path, "broken", duration, 1e-4, engine)  # checkpoint at every output row
    kill_when(proc, lambda: (out / "checkpoint.pkl").exists() and rows(out / "results.h5") >= kill_rows,
              timeout=900)  # DEM on a cold packing cache: preparation first
    killed_at = rows(out / "results.h5")
    run.run(None, out, resume=True)
    unbroken = run.run(cfg, tmp_path / "unbroken")
    a, b = results.read(out / "results.h5"), results.read(unbroken / "results.h5")
    assert 0 < killed_at < len(b["time"])
    for key in ("time", "nodes/acceleration", "nodes/displacement", "zones/effective_stress", "zones/strain",
                "zones/pore_pressure"):
        assert a[key].shape == b[key].shape, key
        assert np.array_equal(a[key], b[key]), key


def test_failure_hint_names_the_run_to_resume_only_when_it_has_a_checkpoint(tmp_path):
    from fvm.__main__ import _after_failure
    first, second = tmp_path / "a", tmp_path / "b"
    for d in (first, second):
        d.mkdir()
        (d / "config.toml").write_text("")
        time.sleep(0.01)
    (first / "checkpoint.pkl").write_bytes(b"")          # a finished earlier run of a compare
    assert "nothing to resume" in _after_failure(tmp_path) and str(second) in _after_failure(tmp_path)
    (second / "checkpoint.pkl").write_bytes(b"")
    assert f"fvm resume {second}" in _after_failure(tmp_path)
